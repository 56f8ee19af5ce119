//! The topology file: one TOML file that says everything about a run.
//!
//! [`load`] reads a file and [`parse`] its text; both check everything and give the SI
//! [`Topology`] (metres, seconds, radians, whatever units the file is written in), or a
//! [`TopologyError`] listing every problem found, each a [`Diagnostic`] that names the
//! file, line and column like a compiler:
//!
//! ```text
//! thesis.toml:12:49: robot 3: radius must be positive, got -200 mm
//!    |
//! 12 | region = { circle = { center = [1, 2], radius = -200 } }
//!    |                                                 ^^^^
//! ```
//!
//! Things that are legal but probably not meant (a graph with no spanning tree, a
//! directed graph that is unbalanced, a parameter the chosen law does not use) are
//! warnings in [`Topology::warnings`], each `file:line:col: warning: ...`.
//!
//! How the pieces fit: `raw` is serde's view of the file (every value with its byte
//! span), `check` turns it into the model of `model` and reports what is wrong (a file
//! per table of the format, one for numbers and one for the words of messages),
//! `graph` makes and analyses neighbour graphs, `defaults` holds the robot, camera and
//! restart defaults with their sources, and `error` turns byte spans into lines and
//! columns.
//!
//! # The format
//!
//! Keys are snake_case; keyword values (`"zone-offset"`) are as shown. An unknown key
//! anywhere is an error. Every length and speed is in the file's `units` (speeds in
//! units per second, accelerations per second squared); times are in seconds; angles
//! are in degrees, in keys ending in `_deg`.
//!
//! ```toml
//! name = "thesis-avoidance"   # required; letters, digits, '-', '_', '.': names the run's directory
//! seed = 7                    # default 0; every random draw is keyed by it
//! units = "mm"                # required: "m" | "mm" | "in"
//!
//! [time]                      # required
//! mode = "lockstep"           # required: "lockstep" | "realtime"
//! duration = 60               # required: simulated seconds, at least one control period, at most 1e9
//! rate = 1.0                  # realtime only: simulated seconds per wall second (default 1), 0.001 to 1000
//! control_period = 0.015      # default: the robot model's command_period (ideal: 0.01 s);
//!                             # at least one physics step, at most 10 s
//! physics_hz = 1000           # default 1000; 500 to 1e6
//! lockstep_timeout = 2.0      # default 2 s; 0.001 to 3600
//! neighbour_poses = "same-step"  # lockstep: the law at step k reads the neighbours' poses
//!                             # of step k ("same-step": default for ideal robots) or of
//!                             # step k-1 ("previous-step": default for Creates, whose
//!                             # poses cross a radio link in the lab)
//!
//! [field]                     # required: size = [w, h] from the origin, or min + size, or min + max
//! size = [4000, 3000]
//!
//! [robot_model]               # required
//! kind = "create"             # required: "create" | "ideal"
//! max_wheel_speed = 500       # any override of the kind's defaults (see below)
//! radio = { delay = 0.02, jitter = 0.005, loss = 0.01 }
//!
//! [camera]                    # optional: none is the same as an empty table
//! enabled = true              # false: no camera, agents run on odometry alone
//! perfect = false             # start from a perfect camera (true) or the C600 (false);
//!                             # default true for ideal robots, false for Creates
//! # height, position = [x, y], resolution = [1600, 1200], focal_px = 1400 (or [fx, fy]),
//! # principal_px = [cx, cy], distortion = [k1, k2, p1, p2, k3], tilt_deg = [roll, pitch],
//! # pixel_noise_px, marker_size, frame_rate_hz, latency, exposure, dropout_base,
//! # blur_limit_px, lights_off = [[t0, t1], ...]: each overrides the starting camera
//!
//! [algorithm]                 # required
//! law = "avoidance"           # required: "principal" (2.1) | "scaled" (2.11) | "zone-offset" (3.1) | "avoidance" (3.2)
//! alpha = 100                 # required: weight of the signum term, a speed
//! beta = 0.1                  # 1/s, 0 < beta <= 1; required except for "principal", where it is 1
//! lookahead = 170             # L of the unicycle conversion; default the body radius (ideal: 0.1 m)
//! vision_radius = 2000        # R: avoidance only, required there
//! safe_distance = 1000        # d_ij < R: avoidance only, required there
//! boundary_layer = 5          # optional: sgn(e) becomes e / width for |e| < width
//! zone_offset = "as-printed"  # zone-offset law: sgn(x_j - (x_i + h_i)) as eq. (3.1) prints it,
//!                             # or "offset-points": sgn((x_j + h_j) - (x_i + h_i))
//!
//! [[robot]]                   # one table per robot, at least one
//! id = 1                      # required: 0 to 65535 (it names the robot's marker), unique
//! start = [500, 500]          # required; the whole body inside the field, no overlap
//! heading_deg = 0             # default 0
//! region = { circle = { center = [3000, 2500], radius = 300 } }   # required, one of:
//! #   { ellipse = { center = [x, y], a = .., b = .., orientation_deg = 0 } }
//! #   { box = { min = [x, y], max = [x, y] } }
//! #   { polygon = { vertices = [[x, y], ...] } }   convex, counter-clockwise
//! offset = [20, 0]            # zone offset h_i (zone-offset law), default [0, 0]
//! model = { max_wheel_speed = 400 }   # this robot's overrides of [robot_model] (not `kind`)
//! supervision = { restart = "never" } # this robot's agent, over [supervision.agents] (below)
//!
//! [graph]                     # required: `shape` or `edges`
//! shape = "chain"             # "chain" | "ring" | "star" (with center = id) | "complete" | "disk" (with radius)
//! directed = false            # shapes: default false (both ways); true orients chain, ring, star
//! # edges = [[1, 2], [2, 1]]  # (from, to): `to` hears `from`; directed = false adds each reverse
//!
//! [supervision]               # optional; restart policies of the run's processes
//! restart = "on-failure"      # "always" | "on-failure" (default) | "never"
//! backoff = { first = 0, next = 0.1, factor = 2, max = 5, reset_after = 10 }  # seconds; any subset
//! intensity = { restarts = 10, within = 60 }  # at most 10 automatic restarts in 60 s, then given up
//! on_give_up = "continue"     # "continue" (default) | "end-run" (the world's default)
//! world = { restart = "always" }  # any of the keys above, over the keys above, for the world
//! camera = { }                #   ... for the camera
//! recorder = { }              #   ... for the recorder
//! agents = { }                #   ... for every agent (and a robot's `supervision` over these)
//!
//! [ipc]                       # optional; how the processes use the shared-memory transport
//! wake = "waitset"            # how a receiver waits: "waitset" (default: sleeps until
//!                             # notified) | "spin" (busy-polls: a core per waiting process)
//!                             # | "spin-then-wait" (polls up to spin_budget_us, then sleeps)
//! spin_budget_us = 50         # spin-then-wait only (default 50): 0 < budget <= 1000000
//! measure = true              # record each received message's latency in-band (default true)
//!
//! [record]                    # optional; what the recorder writes into recording.mcap
//! enabled = true              # default true; `supervisor run --no-record` turns it off
//! exclude = ["camera/frame"]  # channels left out; `*` stands for one level: "robot/*/odometry"
//! chunk_kib = 256             # a chunk is closed at this size, and at least once a second
//! ```
//!
//! Every number has a range (the constants of `limits`, re-exported here, say why):
//! lengths and coordinates up to [`MAX_LENGTH_M`] (1000 km) either way, and lengths
//! that are not 0 at least [`MIN_LENGTH_M`] (a micrometre); speeds up to
//! [`MAX_SPEED_M_S`], accelerations up to [`MAX_ACCEL_M_S2`]; times up to
//! [`MAX_DURATION_S`]; rates in hertz up to [`MAX_PHYSICS_HZ`]; pixels up to
//! [`MAX_PIXELS`]; angles one turn either way. Command periods and frame periods are at
//! least one physics step, and a Create's wheels turn fewer than
//! [`MAX_COUNTS_PER_PERIOD`] encoder counts in a control period. [`check_timing`] is the
//! rule of `[time]`, which the supervisor's command-line overrides obey too.
//!
//! Chains and rings take the robots in increasing order of id; a directed chain's robot
//! hears the one before it, a directed star's robots hear the centre. A disk graph
//! links robots whose start positions are at most `radius` apart, once, at the start.
//!
//! Robot model overrides (in `[robot_model]` or a robot's `model`): `body_radius`,
//! `wheel_base`, `wheel_diameter` (lengths), `max_wheel_speed` (speed), `max_wheel_accel`
//! (acceleration), `command_period`, `bump_ignore` (s), `counts_per_rev`,
//! `encoder_noise`, `wheel_slip` (fractions), `radio = { delay, jitter, loss }` (s, s,
//! probability). The defaults and their sources are in [`RobotParams::create`],
//! [`RobotParams::ideal`], [`CameraParams::logitech_c600`] and [`CameraParams::perfect`].
//!
//! Restart policies ([`Supervision`]) are laid key by key (`backoff`'s and `intensity`'s
//! keys one by one): the built-in [`DEFAULT_WORLD_POLICY`] for the world and
//! [`DEFAULT_POLICY`] for the others, then the keys of `[supervision]` itself, then
//! `[supervision.world]`, `.camera` or `.agents`, then a robot's own `supervision`. The
//! world ends the run when given up unless a file says otherwise, at the top or in
//! `world`. A file without `[supervision]` gets [`default_supervision`]. Backoff: the
//! first restart after a stable period waits `first`, the second `next`, then
//! `next * factor^(n-2)`, at most `max`; `reset_after` seconds up starts over at
//! `first` ([`Backoff::delay_s`]). Times are >= 0 (`within` > 0), `factor` >= 1,
//! `first` <= `max`, `restarts` an integer from 0 (give up at the first automatic
//! restart) to 1000000. A world with `restart = "never"` and `on_give_up = "continue"`
//! is an error: the run cannot continue without its world.

mod check;
mod defaults;
mod error;
pub mod graph;
#[cfg(test)]
mod ipc_tests;
mod limits;
mod model;
mod raw;
pub mod settings;

pub use check::{MAX_DIAGNOSTICS, MAX_ROBOTS, MAX_ROBOT_ID, MAX_SPIN_BUDGET_S};
pub use defaults::{
    default_supervision, field_centre, CAMERA_MARGIN, DEFAULT_POLICY, DEFAULT_WORLD_POLICY,
    IDEAL_CONTROL_PERIOD_S,
};
pub use error::{Diagnostic, TopologyError};
pub use limits::*;
pub use model::*;

use std::path::Path;

/// Reads and checks the topology file at `path`. Errors name the file as `path` shows.
/// Parses and checks the text of a topology file; `name` is the file its
/// diagnostics name (a recording's attachment, say).
pub fn load_str(text: &str, name: &str) -> Result<Topology, TopologyError> {
    parse(text, name)
}

pub fn load(path: &Path) -> Result<Topology, TopologyError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| TopologyError {
        diagnostics: vec![Diagnostic {
            file: file.clone(),
            line: 0,
            column: 0,
            message: format!("cannot read the topology file: {e}"),
            source_line: String::new(),
            caret: 0,
            width: 0,
        }],
        suppressed: 0,
    })?;
    match std::str::from_utf8(&bytes) {
        Ok(text) => parse(text, &file),
        Err(e) => {
            // Point at the first bad byte: everything before it is valid text.
            let good = std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or("");
            let map = error::SourceMap::new(&file, good);
            let end = good.len();
            let mut d = map.diagnostic(&(end..end), "the file is not valid UTF-8 text".into());
            d.width = 1;
            Err(TopologyError {
                diagnostics: vec![d],
                suppressed: 0,
            })
        }
    }
}

/// Checks the text of a topology file; `file_name` names it in messages. Never panics.
///
/// ```
/// let text = r#"
/// name = "two"
/// units = "mm"
/// [time]
/// mode = "lockstep"
/// duration = 10
/// [field]
/// size = [2000, 2000]
/// [robot_model]
/// kind = "ideal"
/// [algorithm]
/// law = "scaled"
/// alpha = 200
/// beta = 0.5
/// [[robot]]
/// id = 1
/// start = [500, 500]
/// region = { circle = { center = [1500, 1500], radius = 200 } }
/// [[robot]]
/// id = 2
/// start = [1500, 500]
/// region = { box = { min = [0, 1000], max = [400, 2000] } }
/// [graph]
/// shape = "chain"
/// "#;
/// let t = swarm::topology::parse(text, "two.toml").unwrap();
/// assert_eq!(t.field.max.x, 2.0);
/// assert_eq!(t.graph.in_neighbours(2), vec![1]);
///
/// let bad = text.replace("radius = 200", "radius = -200");
/// let e = swarm::topology::parse(&bad, "two.toml").unwrap_err();
/// assert_eq!(
///     e.diagnostics[0].headline(),
///     "two.toml:18:55: robot 1: radius must be positive, got -200 mm"
/// );
/// ```
pub fn parse(text: &str, file_name: &str) -> Result<Topology, TopologyError> {
    check::parse(text, file_name)
}
