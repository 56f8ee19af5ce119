//! A fuzzer for the topology loader, run for a fixed wall-clock budget.
//!
//! Stable Rust has no `cargo fuzz`, so this is a test: a seeded generator makes inputs
//! from the scenario files of `topologies/` and from generated valid topologies (the
//! rendezvous laws' and seed 000's formation laws'), and
//! mutates them at three levels: the TOML tree (remove keys, duplicate tables, swap value
//! types, extreme numbers, unknown keys, units, robot ids, graph edges, degenerate
//! regions: the output is always valid TOML, so it reaches the checker), the lines of
//! the text (values, deletions, repeats, headers), and bytes (which mostly test the
//! parser). For every input:
//!
//! * `parse` (or `load`, for bytes that are not UTF-8) does not panic;
//! * every error has a position inside the input (line in `1..=lines + 1`, column from 1
//!   to one past the end of its line), a one-line message, and a caret;
//! * every topology that loads passes cheap sanity checks (finite numbers in range,
//!   robots sorted and unique, edges between robots, regions that the geometry accepts,
//!   a finite team optimum);
//! * a generated valid topology loads.
//!
//! A failing input is minimised (lines, then characters, while it fails the same way),
//! written to `$CARGO_TARGET_TMPDIR/topology-fuzz-failure.toml` and printed.
//!
//! `SWARM_FUZZ_SECS` sets the budget (default 20 s), `SWARM_FUZZ_SEED` the seed (a fixed
//! default, so that a failure repeats: the n-th input of a seed is always the same). It
//! prints how many inputs were tried and how many were valid TOML (reached the checker),
//! and requires that at least half of them were.

use std::cell::Cell;
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use swarm::geometry::{team_optimum, Region};
use swarm::topology::{
    check_timing, load, parse, RobotKind, Topology, TopologyError, MAX_ACCEL_M_S2,
    MAX_COUNTS_PER_PERIOD, MAX_DIAGNOSTICS, MAX_LENGTH_M, MAX_ROBOTS, MAX_ROBOT_ID, MAX_SPEED_M_S,
};
use toml::{Table, Value};

const FILE: &str = "fuzz.toml";

/// Default budget and seed.
const DEFAULT_SECS: f64 = 20.0;
const DEFAULT_SEED: u64 = 0x7090_f022_5eed_0001;

/// The least share of inputs that must be valid TOML.
const MIN_TOML_SHARE: f64 = 0.5;

// ---------------------------------------------------------------- randomness

/// SplitMix64: small, fast, and the same everywhere. Shared (a `Cell`), so that a draw
/// can be an argument of a call that takes the generator too.
struct Rng(Cell<u64>);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(Cell::new(seed))
    }

    fn next(&self) -> u64 {
        let state = self.0.get().wrapping_add(0x9e37_79b9_7f4a_7c15);
        self.0.set(state);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }

    /// True with probability `p`.
    fn chance(&self, p: f64) -> bool {
        self.unit() < p
    }

    /// Uniform in [0, 1).
    fn unit(&self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    fn pick<'a, T>(&self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

// ---------------------------------------------------------------- seeds

fn scenario_files() -> Vec<(String, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../topologies");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("reading topologies/")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("reading a scenario");
            (p.file_name().unwrap().to_string_lossy().into_owned(), text)
        })
        .collect();
    out.sort();
    assert!(out.len() >= 5, "the scenarios are the fuzzer's seeds");
    out
}

/// A float literal of TOML: Rust's shortest round-trip form, with a fraction or an
/// exponent, or an integer when `int` and the value is one.
fn lit(x: f64, int: bool) -> String {
    if int && x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else {
        format!("{x:?}")
    }
}

/// A random valid topology of one of seed 000's formation laws: Nomad 200s with rings
/// or ideal points with perfect sensing, started at random or at given points.
fn valid_formation_topology(rng: &Rng) -> String {
    let (unit, per) = *rng.pick(&[("m", 1.0), ("mm", 1e-3), ("in", 0.0254)]);
    let len = |rng: &Rng, m: f64| lit(m / per, rng.chance(0.3));
    let nomad = rng.chance(0.7);
    let law = *rng.pick(&[
        "line-existing",
        "line-modified",
        "line-least-squares",
        "circle-existing",
        "circle-modified",
        "circle-merge",
        "circle-limited-range",
    ]);
    let mut s = format!("name = \"f\"\nunits = \"{unit}\"\n");
    if rng.chance(0.7) {
        s += &format!("seed = {}\n", rng.next() >> 1);
    }
    s += &format!(
        "\n[time]\nmode = \"{}\"\nduration = {}\n",
        if rng.chance(0.7) {
            "lockstep"
        } else {
            "realtime"
        },
        lit(*rng.pick(&[10.0, 60.0, 600.0]), true)
    );
    let side = rng.range(6.0, 30.0);
    s += &format!(
        "\n[field]\nsize = [{}, {}]\n",
        len(rng, side),
        len(rng, side)
    );
    s += &format!(
        "\n[robot_model]\nkind = \"{}\"\n",
        if nomad { "nomad200" } else { "ideal" }
    );
    if nomad && rng.chance(0.3) {
        s += &format!(
            "max_steer_rate_deg_s = {}\n",
            lit(rng.range(10.0, 120.0), false)
        );
    }
    // The Nomad's 9 in body: d_o and r beyond it.
    let body = 0.2286;
    s += &format!(
        "\n[algorithm]\nlaw = \"{law}\"\nstep = {}\ncutoff = {}\n",
        len(rng, rng.range(0.05, 0.5)),
        len(rng, body * rng.range(1.1, 3.0))
    );
    if !nomad || rng.chance(0.3) {
        s += &format!(
            "avoid = \"{}\"\n",
            rng.pick(&["potential-field", "left-swerve", "none"])
        );
    }
    if law.starts_with("circle") {
        s += &format!("radius = {}\n", len(rng, body * rng.range(1.1, 15.0)));
    }
    if matches!(law, "circle-merge" | "circle-limited-range") && rng.chance(0.5) {
        s += &format!(
            "slow_speed = {}\nslow_iterations = {}\nmerge_sleep = {}\n",
            len(rng, rng.range(0.005, 0.1)),
            rng.below(10) + 1,
            lit(rng.range(1.0, 300.0), false)
        );
    }
    if law == "circle-limited-range" && rng.chance(0.5) {
        s += &format!(
            "wall_distance = {}\ngather_sleep = {}\n",
            len(rng, rng.range(0.3, 1.0)),
            lit(rng.range(10.0, 3000.0), false)
        );
    }
    if !nomad {
        s += "\n[sensing]\nkind = \"perfect\"\n";
        if rng.chance(0.5) {
            s += &format!("range = {}\n", len(rng, rng.range(1.0, 10.0)));
        }
    } else if rng.chance(0.4) {
        s += &format!(
            "\n[sensing]\nsonar = {{ beams = {}, max = {} }}\n",
            rng.below(32) + 1,
            len(rng, rng.range(1.0, 8.0))
        );
    }
    if rng.chance(0.4) {
        let a = rng.range(0.5, 5.0);
        s += &format!(
            "\n[activation]\nawake = [{}, {}]\nasleep = [{}, {}]\n",
            lit(a, false),
            lit(a + rng.range(0.0, 3.0), false),
            lit(rng.range(0.0, 2.0), false),
            lit(2.0 + rng.range(0.0, 3.0), false)
        );
    }
    let n = rng.below(8) + 1;
    let random = rng.chance(0.6);
    if random {
        s += &format!(
            "\n[random_start]\nregion = {{ box = {{ min = [{}, {}], max = [{}, {}] }} }}\nclearance = {}\n",
            len(rng, 1.0),
            len(rng, 1.0),
            len(rng, side - 1.0),
            len(rng, side - 1.0),
            len(rng, rng.range(0.0, 0.1))
        );
    }
    for i in 0..n {
        s += &format!("\n[[robot]]\nid = {}\n", i + 1);
        if random {
            s += "start = \"random\"\n";
        } else {
            // On a grid a metre apart, inside the field.
            let (x, y) = (1.0 + (i % 4) as f64, 1.0 + (i / 4) as f64);
            s += &format!("start = [{}, {}]\n", len(rng, x), len(rng, y));
        }
    }
    s
}

/// A random valid topology: every choice is inside the checker's ranges, with margins,
/// and the robots start apart inside the field.
fn valid_topology(rng: &Rng) -> String {
    let (unit, per) = *rng.pick(&[("m", 1.0), ("mm", 1e-3), ("in", 0.0254)]);
    // A length in metres, written in the file's unit.
    let len = |rng: &Rng, m: f64| lit(m / per, rng.chance(0.3));
    let mut s = String::new();
    let name: String = (0..rng.below(12) + 1)
        .map(|i| {
            let set = if i == 0 {
                "abcdefghijklmnopqrstuvwxyz0123456789"
            } else {
                "abcdefghijklmnopqrstuvwxyz0123456789-_."
            };
            set.as_bytes()[rng.below(set.len())] as char
        })
        .collect();
    s += &format!("name = \"{name}\"\n");
    if rng.chance(0.7) {
        s += &format!("seed = {}\n", rng.next() >> 1);
    }
    s += &format!("units = \"{unit}\"\n\n");

    let create = rng.chance(0.6);
    let physics = *rng.pick(&[500.0, 1000.0, 2000.0, 4000.0]);
    let given_period = rng.chance(0.6);
    let period = if given_period {
        (rng.below(40) + 1) as f64 / physics
    } else if create {
        0.015
    } else {
        0.01
    };
    let realtime = rng.chance(0.4);
    s += "[time]\n";
    s += &format!(
        "mode = \"{}\"\n",
        if realtime { "realtime" } else { "lockstep" }
    );
    let duration = period.max(*rng.pick(&[1.0, 10.0, 60.0, 180.0, 1000.0]));
    s += &format!("duration = {}\n", lit(duration, true));
    if given_period {
        s += &format!("control_period = {}\n", lit(period, false));
    }
    if physics != 1000.0 || rng.chance(0.3) {
        s += &format!("physics_hz = {}\n", lit(physics, rng.chance(0.5)));
    }
    if realtime && rng.chance(0.5) {
        s += &format!("rate = {}\n", lit(rng.range(0.1, 10.0), false));
    }
    if !realtime && rng.chance(0.3) {
        s += &format!("lockstep_timeout = {}\n", lit(rng.range(0.01, 10.0), false));
    }
    if rng.chance(0.3) {
        s += &format!(
            "neighbour_poses = \"{}\"\n",
            rng.pick(&["same-step", "previous-step"])
        );
    }

    let (w, h) = (rng.range(3.0, 30.0), rng.range(3.0, 30.0));
    let (x0, y0) = if rng.chance(0.3) {
        (rng.range(-100.0, 100.0), rng.range(-100.0, 100.0))
    } else {
        (0.0, 0.0)
    };
    s += "\n[field]\n";
    if x0 == 0.0 && y0 == 0.0 {
        s += &format!("size = [{}, {}]\n", len(rng, w), len(rng, h));
    } else if rng.chance(0.5) {
        s += &format!("min = [{}, {}]\n", len(rng, x0), len(rng, y0));
        s += &format!("size = [{}, {}]\n", len(rng, w), len(rng, h));
    } else {
        s += &format!("min = [{}, {}]\n", len(rng, x0), len(rng, y0));
        s += &format!("max = [{}, {}]\n", len(rng, x0 + w), len(rng, y0 + h));
    }

    s += "\n[robot_model]\n";
    s += &format!("kind = \"{}\"\n", if create { "create" } else { "ideal" });
    if create && rng.chance(0.3) {
        s += &format!("max_wheel_speed = {}\n", len(rng, rng.range(0.1, 1.0)));
        s += &format!(
            "max_wheel_accel = {}\n",
            lit(rng.range(0.5, 5.0) / per, false)
        );
        s += &format!("wheel_base = {}\n", len(rng, rng.range(0.1, 0.4)));
        s += &format!(
            "counts_per_rev = {}\n",
            lit(rng.range(100.0, 2000.0), false)
        );
        s += &format!("wheel_diameter = {}\n", len(rng, rng.range(0.03, 0.1)));
        s += &format!("encoder_noise = {}\n", lit(rng.range(0.0, 0.05), false));
        s += &format!("wheel_slip = {}\n", lit(rng.range(0.0, 0.05), false));
        s += &format!("bump_ignore = {}\n", lit(rng.range(0.0, 0.5), false));
        s += &format!(
            "radio = {{ delay = {}, jitter = {}, loss = {} }}\n",
            lit(rng.range(0.0, 0.1), false),
            lit(rng.range(0.0, 0.01), false),
            lit(rng.range(0.0, 0.1), false)
        );
        if given_period {
            // At least one physics step.
            let cp = (rng.below(20) + 1) as f64 / physics;
            s += &format!("command_period = {}\n", lit(cp, false));
        }
    }

    if rng.chance(0.5) {
        s += "\n[camera]\n";
        if rng.chance(0.3) {
            s += &format!("perfect = {}\n", rng.chance(0.5));
        }
        if rng.chance(0.1) {
            s += "enabled = false\n";
        }
        if rng.chance(0.5) {
            s += &format!(
                "tilt_deg = [{}, {}]\n",
                lit(rng.range(-5.0, 5.0), false),
                lit(rng.range(-5.0, 5.0), false)
            );
        }
        let frame_rate = rng.range(1.0, 60.0);
        if rng.chance(0.5) {
            s += &format!("frame_rate_hz = {}\n", lit(frame_rate, false));
            s += &format!(
                "exposure = {}\n",
                lit(rng.range(0.0, 0.5) / frame_rate, false)
            );
        }
        if rng.chance(0.3) {
            s += &format!("latency = {}\n", lit(rng.range(0.0, 0.5), false));
            s += &format!("pixel_noise_px = {}\n", lit(rng.range(0.0, 2.0), false));
            s += &format!("dropout_base = {}\n", lit(rng.range(0.0, 0.1), false));
            s += &format!("blur_limit_px = {}\n", lit(rng.range(1.0, 20.0), false));
            s += &format!("marker_size = {}\n", len(rng, rng.range(0.05, 0.3)));
        }
        if rng.chance(0.3) {
            s += &format!("height = {}\n", len(rng, rng.range(2.0, 40.0)));
            s += &format!(
                "position = [{}, {}]\n",
                len(rng, x0 + w / 2.0),
                len(rng, y0 + h / 2.0)
            );
        }
        if rng.chance(0.2) {
            let (rw, rh) = (rng.below(3000) + 100, rng.below(3000) + 100);
            s += &format!("resolution = [{rw}, {rh}]\n");
            s += &format!(
                "principal_px = [{}, {}]\n",
                lit(rw as f64 * rng.range(0.3, 0.7), false),
                lit(rh as f64 * rng.range(0.3, 0.7), false)
            );
            s += &format!("focal_px = {}\n", lit(rng.range(300.0, 3000.0), false));
            s += "distortion = [-0.05, 0.01, 0.0, 0.0, 0.0]\n";
        }
        if rng.chance(0.2) {
            let t0 = rng.range(0.0, 10.0);
            s += &format!(
                "lights_off = [[{}, {}]]\n",
                lit(t0, false),
                lit(t0 + rng.range(0.1, 5.0), false)
            );
        }
    }

    let law = *rng.pick(&["principal", "scaled", "zone-offset", "avoidance"]);
    s += "\n[algorithm]\n";
    s += &format!("law = \"{law}\"\n");
    s += &format!("alpha = {}\n", len(rng, rng.range(0.01, 1.0)));
    if law != "principal" {
        s += &format!("beta = {}\n", lit(rng.range(0.01, 1.0), false));
    }
    if law == "avoidance" {
        let vision = rng.range(0.5, 3.0);
        s += &format!("vision_radius = {}\n", len(rng, vision));
        s += &format!(
            "safe_distance = {}\n",
            len(rng, vision * rng.range(0.1, 0.9))
        );
    }
    if law == "zone-offset" && rng.chance(0.5) {
        s += &format!(
            "zone_offset = \"{}\"\n",
            rng.pick(&["as-printed", "offset-points"])
        );
    }
    if rng.chance(0.3) {
        s += &format!("lookahead = {}\n", len(rng, rng.range(0.05, 0.5)));
    }
    if rng.chance(0.2) {
        s += &format!("boundary_layer = {}\n", len(rng, rng.range(0.001, 0.1)));
    }

    // Robots on a grid 0.5 m apart, their bodies inside the field.
    let cols = ((w - 0.6) / 0.5).floor() as usize + 1;
    let rows = ((h - 0.6) / 0.5).floor() as usize + 1;
    let most = (cols * rows).min(if rng.chance(0.05) { 40 } else { 6 });
    let n = rng.below(most) + 1;
    let mut slots: Vec<usize> = (0..cols * rows).collect();
    let mut ids: Vec<u32> = Vec::new();
    while ids.len() < n {
        let id = if rng.chance(0.7) {
            rng.below(20) as u32
        } else {
            rng.below(MAX_ROBOT_ID as usize + 1) as u32
        };
        if !ids.contains(&id) {
            ids.push(id);
        }
    }
    for &id in &ids {
        let slot = slots.swap_remove(rng.below(slots.len()));
        let (sx, sy) = (
            x0 + 0.3 + 0.5 * (slot % cols) as f64,
            y0 + 0.3 + 0.5 * (slot / cols) as f64,
        );
        s += "\n[[robot]]\n";
        s += &format!("id = {id}\n");
        s += &format!("start = [{}, {}]\n", len(rng, sx), len(rng, sy));
        if rng.chance(0.5) {
            s += &format!("heading_deg = {}\n", lit(rng.range(-180.0, 180.0), false));
        }
        let (cx, cy) = (x0 + rng.range(1.0, w - 1.0), y0 + rng.range(1.0, h - 1.0));
        let r = rng.range(0.1, 0.9);
        let region = match rng.below(4) {
            0 => format!(
                "{{ circle = {{ center = [{}, {}], radius = {} }} }}",
                len(rng, cx),
                len(rng, cy),
                len(rng, r)
            ),
            1 => format!(
                "{{ ellipse = {{ center = [{}, {}], a = {}, b = {}, orientation_deg = {} }} }}",
                len(rng, cx),
                len(rng, cy),
                len(rng, r),
                len(rng, r * rng.range(0.2, 1.0)),
                lit(rng.range(-180.0, 180.0), false)
            ),
            2 => format!(
                "{{ box = {{ min = [{}, {}], max = [{}, {}] }} }}",
                len(rng, cx - r),
                len(rng, cy - r / 2.0),
                len(rng, cx + r),
                len(rng, cy + r / 2.0)
            ),
            _ => {
                let k = rng.below(6) + 3;
                let turn = rng.range(0.0, std::f64::consts::TAU);
                let vs: Vec<String> = (0..k)
                    .map(|i| {
                        let a = turn + std::f64::consts::TAU * i as f64 / k as f64;
                        format!(
                            "[{}, {}]",
                            len(rng, cx + r * a.cos()),
                            len(rng, cy + r * a.sin())
                        )
                    })
                    .collect();
                format!("{{ polygon = {{ vertices = [{}] }} }}", vs.join(", "))
            }
        };
        s += &format!("region = {region}\n");
        if law == "zone-offset" && rng.chance(0.5) {
            s += &format!(
                "offset = [{}, {}]\n",
                len(rng, rng.range(-0.3, 0.3)),
                len(rng, rng.range(-0.3, 0.3))
            );
        }
        if create && rng.chance(0.1) {
            s += &format!(
                "model = {{ max_wheel_speed = {} }}\n",
                len(rng, rng.range(0.1, 0.5))
            );
        }
        if rng.chance(0.1) {
            s += "supervision = { restart = \"never\" }\n";
        }
    }

    s += "\n[graph]\n";
    let directed = rng.chance(0.3);
    match rng.below(6) {
        0 => s += "shape = \"chain\"\n",
        1 => s += "shape = \"ring\"\n",
        2 => s += &format!("shape = \"star\"\ncenter = {}\n", rng.pick(&ids)),
        3 => s += "shape = \"complete\"\n",
        4 => {
            s += &format!(
                "shape = \"disk\"\nradius = {}\n",
                len(rng, rng.range(0.5, 5.0))
            )
        }
        _ if n >= 2 => {
            let edges: Vec<String> = (0..rng.below(2 * n) + 1)
                .map(|_| {
                    let a = rng.below(n);
                    let b = (a + 1 + rng.below(n - 1)) % n;
                    format!("[{}, {}]", ids[a], ids[b])
                })
                .collect();
            s += &format!("edges = [{}]\n", edges.join(", "));
        }
        _ => s += "shape = \"chain\"\n",
    }
    if directed && !s.contains("\"complete\"") && !s.contains("\"disk\"") {
        s += "directed = true\n";
    }

    if rng.chance(0.3) {
        s += "\n[supervision]\n";
        let first = rng.range(0.0, 1.0);
        s += &format!(
            "restart = \"{}\"\n",
            rng.pick(&["always", "on-failure", "never"])
        );
        s += &format!(
            "backoff = {{ first = {}, next = {}, factor = {}, max = {}, reset_after = {} }}\n",
            lit(first, false),
            lit(rng.range(0.0, 1.0), false),
            lit(rng.range(1.0, 3.0), false),
            lit(first + rng.range(0.0, 10.0), false),
            lit(rng.range(0.0, 60.0), false)
        );
        s += &format!(
            "intensity = {{ restarts = {}, within = {} }}\n",
            rng.below(100),
            lit(rng.range(1.0, 600.0), false)
        );
        s += &format!("on_give_up = \"{}\"\n", rng.pick(&["continue", "end-run"]));
        // Without its world the run cannot go on: give up the run with it.
        s += "world = { on_give_up = \"end-run\" }\n";
        if rng.chance(0.5) {
            s += "agents = { restart = \"always\" }\n";
        }
    }

    if rng.chance(0.2) {
        s += "\n[ipc]\n";
        match rng.below(3) {
            0 => s += "wake = \"waitset\"\n",
            1 => s += "wake = \"spin\"\n",
            _ => {
                s += "wake = \"spin-then-wait\"\n";
                s += &format!("spin_budget_us = {}\n", lit(rng.range(1.0, 1000.0), false));
            }
        }
        s += &format!("measure = {}\n", rng.chance(0.5));
    }
    s
}

// ---------------------------------------------------------------- pools

const KEYWORDS: &[&str] = &[
    "m",
    "mm",
    "in",
    "lockstep",
    "realtime",
    "create",
    "ideal",
    "principal",
    "scaled",
    "zone-offset",
    "avoidance",
    "as-printed",
    "offset-points",
    "chain",
    "ring",
    "star",
    "complete",
    "disk",
    "same-step",
    "previous-step",
    "always",
    "on-failure",
    "never",
    "continue",
    "end-run",
    "waitset",
    "spin",
    "spin-then-wait",
    // near misses and oddities
    "",
    " ",
    "M",
    "cm",
    "lock-step",
    "Ideal",
    "zone_offset",
    "é",
    "a\nb",
    "tab\there",
    "\u{0}",
    ".hidden",
    "../x",
    "x",
];

/// Keys of the format that [`TABLE_KEYS`] does not list as a table's own: the top
/// level, regions, graph, supervision and ipc.
const OTHER_KEYS: &[&str] = &[
    "name",
    "seed",
    "units",
    "time",
    "field",
    "robot_model",
    "camera",
    "algorithm",
    "robot",
    "graph",
    "supervision",
    "ipc",
    "record",
    "mode",
    "neighbour_poses",
    "radio",
    "enabled",
    "perfect",
    "law",
    "zone_offset",
    "region",
    "model",
    "circle",
    "ellipse",
    "box",
    "polygon",
    "a",
    "b",
    "orientation_deg",
    "vertices",
    "shape",
    "edges",
    "backoff",
    "intensity",
    "world",
    "agents",
    "wake",
    "measure",
];

/// Every key of the format, to put where it does not belong: [`OTHER_KEYS`] and every
/// table's own, once each.
fn keys() -> &'static [&'static str] {
    static KEYS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| {
        let mut all: Vec<&'static str> = OTHER_KEYS.to_vec();
        for (_, keys) in TABLE_KEYS {
            for k in keys.iter() {
                if !all.contains(k) {
                    all.push(k);
                }
            }
        }
        all
    })
}

const MODEL_KEYS: &[&str] = &[
    "kind",
    "body_radius",
    "wheel_base",
    "max_wheel_speed",
    "max_wheel_accel",
    "command_period",
    "counts_per_rev",
    "wheel_diameter",
    "encoder_noise",
    "wheel_slip",
    "bump_ignore",
];

/// The tables of the format, by path, and their keys.
const TABLE_KEYS: &[(&str, &[&str])] = &[
    (
        "time",
        &[
            "duration",
            "rate",
            "control_period",
            "physics_hz",
            "lockstep_timeout",
        ],
    ),
    ("field", &["size", "min", "max"]),
    ("robot_model", MODEL_KEYS),
    ("robot_model.radio", &["delay", "jitter", "loss"]),
    (
        "camera",
        &[
            "height",
            "position",
            "resolution",
            "focal_px",
            "principal_px",
            "distortion",
            "tilt_deg",
            "pixel_noise_px",
            "marker_size",
            "frame_rate_hz",
            "latency",
            "exposure",
            "dropout_base",
            "blur_limit_px",
            "lights_off",
        ],
    ),
    (
        "algorithm",
        &[
            "alpha",
            "beta",
            "lookahead",
            "vision_radius",
            "safe_distance",
            "boundary_layer",
        ],
    ),
    ("graph", &["radius", "center", "directed"]),
    ("ipc", &["spin_budget_us"]),
    ("record", &["chunk_kib", "exclude", "enabled"]),
    (
        "supervision.backoff",
        &["first", "next", "factor", "max", "reset_after"],
    ),
    ("supervision.intensity", &["restarts", "within"]),
    ("supervision.world", &["restart", "on_give_up"]),
    ("supervision.recorder", &["restart", "on_give_up"]),
    ("robot", &["id", "heading_deg", "start", "offset"]),
    ("robot.model", MODEL_KEYS),
];

/// The bounds the checker enforces, in metres and in the other units, to land on and
/// just beside.
fn limit_values() -> Vec<f64> {
    use swarm::topology::*;
    let mut v = vec![
        MAX_LENGTH_M,
        MIN_LENGTH_M,
        MAX_DURATION_S,
        MIN_PHYSICS_HZ,
        MAX_PHYSICS_HZ,
        MAX_CONTROL_PERIOD_S,
        MIN_RATE,
        MAX_RATE,
        MIN_LOCKSTEP_TIMEOUT_S,
        MAX_LOCKSTEP_TIMEOUT_S,
        MAX_SPEED_M_S,
        MAX_ACCEL_M_S2,
        MAX_PIXELS,
        MAX_ANGLE_DEG,
        MAX_COUNTS_PER_REV,
        MAX_DISTORTION,
        MAX_SPIN_BUDGET_S * 1e6,
        1.0 / MIN_PHYSICS_HZ,
        1.0 / MAX_PHYSICS_HZ,
        45.0,
        1.0,
        MAX_ROBOT_ID as f64,
    ];
    for x in v.clone() {
        v.push(x / 1e-3);
        v.push(x / 0.0254);
    }
    v
}

fn extreme_float(rng: &Rng) -> f64 {
    const FLOATS: &[f64] = &[
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.5,
        2.0,
        3.0,
        1e-300,
        5e-324,
        f64::MIN_POSITIVE,
        1e-9,
        1e-6,
        1e-3,
        0.015,
        1e3,
        1e6,
        1e9,
        1e10,
        1e19,
        1e300,
        1e308,
        f64::MAX,
        -1e308,
        f64::MIN,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        9007199254740993.0,
        -1e-300,
    ];
    match rng.below(4) {
        0 => {
            let l = *rng.pick(&limit_values());
            match rng.below(5) {
                0 => l,
                1 => l.next_up(),
                2 => l.next_down(),
                3 => -l,
                _ => l * 1.000001,
            }
        }
        1 => rng.range(-1e4, 1e4),
        _ => *rng.pick(FLOATS),
    }
}

fn extreme_int(rng: &Rng) -> i64 {
    const INTS: &[i64] = &[
        0,
        1,
        -1,
        2,
        3,
        4,
        65535,
        65536,
        -65536,
        1024,
        1025,
        1_000_000,
        1_000_001,
        4_294_967_296,
        i64::MAX,
        i64::MIN,
        i32::MAX as i64,
    ];
    if rng.chance(0.3) {
        rng.below(10) as i64
    } else {
        *rng.pick(INTS)
    }
}

fn pair(a: f64, b: f64) -> Value {
    Value::Array(vec![Value::Float(a), Value::Float(b)])
}

fn table(entries: Vec<(&str, Value)>) -> Value {
    Value::Table(
        entries
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
    )
}

/// A region, often a degenerate one.
fn odd_region(rng: &Rng) -> Value {
    let c = pair(rng.range(0.0, 3000.0), rng.range(0.0, 3000.0));
    let shape = match rng.below(10) {
        0 => table(vec![(
            "circle",
            table(vec![
                ("center", c),
                ("radius", Value::Float(extreme_float(rng))),
            ]),
        )]),
        1 => table(vec![(
            "ellipse",
            table(vec![
                ("center", c),
                ("a", Value::Float(extreme_float(rng))),
                ("b", Value::Float(extreme_float(rng))),
                ("orientation_deg", Value::Float(extreme_float(rng))),
            ]),
        )]),
        2 => {
            // A box, maybe flat or inverted.
            let (x, y) = (rng.range(0.0, 3000.0), rng.range(0.0, 3000.0));
            let (dx, dy) = (
                *rng.pick(&[0.0, -1.0, 1.0, 1e-12, 1e308]),
                *rng.pick(&[0.0, 5.0, -5.0]),
            );
            table(vec![(
                "box",
                table(vec![("min", pair(x, y)), ("max", pair(x + dx, y + dy))]),
            )])
        }
        3 => {
            // Repeated, collinear, clockwise, too few or very many vertices.
            let k = *rng.pick(&[0usize, 1, 2, 3, 4, 5, 50, 2000]);
            let r = *rng.pick(&[1.0, 100.0, 1e-9, 1e300]);
            let mut vs: Vec<Value> = (0..k)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / k.max(1) as f64;
                    pair(1000.0 + r * a.cos(), 1000.0 + r * a.sin())
                })
                .collect();
            match rng.below(5) {
                0 if !vs.is_empty() => {
                    let i = rng.below(vs.len());
                    let v = vs[i].clone();
                    vs.insert(i, v);
                }
                1 => vs.reverse(),
                2 => {
                    vs = (0..k).map(|i| pair(i as f64, 2.0 * i as f64)).collect();
                }
                3 if !vs.is_empty() => {
                    let i = rng.below(vs.len());
                    vs[i] = pair(f64::NAN, 0.0);
                }
                _ => {}
            }
            table(vec![(
                "polygon",
                table(vec![("vertices", Value::Array(vs))]),
            )])
        }
        4 => table(vec![]),
        5 => table(vec![
            (
                "circle",
                table(vec![("center", c.clone()), ("radius", Value::Float(1.0))]),
            ),
            ("box", table(vec![("min", c.clone()), ("max", c)])),
        ]),
        6 => Value::String("circle".into()),
        7 => table(vec![("circle", Value::Float(1.0))]),
        8 => table(vec![("triangle", table(vec![]))]),
        _ => table(vec![(
            "circle",
            table(vec![
                ("center", Value::Array(vec![Value::Float(1.0)])),
                ("radius", Value::String("1".into())),
            ]),
        )]),
    };
    shape
}

/// A value of any type, from the pools.
fn any_value(rng: &Rng, depth: usize) -> Value {
    match rng.below(if depth > 2 { 6 } else { 9 }) {
        0 | 1 => Value::Float(extreme_float(rng)),
        2 => Value::Integer(extreme_int(rng)),
        3 => Value::String(rng.pick(KEYWORDS).to_string()),
        4 => Value::Boolean(rng.chance(0.5)),
        5 => match rng.below(3) {
            0 => Value::Datetime("1979-05-27T07:32:00Z".parse().unwrap()),
            1 => Value::String("x".repeat(rng.below(300))),
            _ => Value::String(format!("{}", extreme_float(rng))),
        },
        6 => {
            let n = *rng.pick(&[0usize, 1, 2, 2, 2, 3, 5]);
            Value::Array((0..n).map(|_| any_value(rng, depth + 1)).collect())
        }
        7 => odd_region(rng),
        _ => {
            let n = rng.below(3);
            Value::Table(
                (0..n)
                    .map(|_| (rng.pick(keys()).to_string(), any_value(rng, depth + 1)))
                    .collect(),
            )
        }
    }
}

// ---------------------------------------------------------------- tree mutations

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Every path to a value of the tree (tables and arrays included), depth first.
fn paths(t: &Table) -> Vec<Vec<Seg>> {
    fn walk(v: &Value, here: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
        out.push(here.clone());
        match v {
            Value::Table(t) => {
                for (k, v) in t {
                    here.push(Seg::Key(k.clone()));
                    walk(v, here, out);
                    here.pop();
                }
            }
            Value::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    here.push(Seg::Index(i));
                    walk(v, here, out);
                    here.pop();
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    let mut here = Vec::new();
    for (k, v) in t {
        here.push(Seg::Key(k.clone()));
        walk(v, &mut here, &mut out);
        here.pop();
    }
    out
}

fn at_path<'a>(t: &'a mut Table, path: &[Seg]) -> Option<&'a mut Value> {
    let (first, rest) = path.split_first()?;
    let Seg::Key(k) = first else { return None };
    let mut v = t.get_mut(k)?;
    for s in rest {
        v = match (s, v) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(v)
}

/// The table holding the value at `path` (the root for a top-level key), and its key.
fn parent_table<'a>(t: &'a mut Table, path: &[Seg]) -> Option<(&'a mut Table, String)> {
    let (last, init) = path.split_last()?;
    let Seg::Key(k) = last else { return None };
    if init.is_empty() {
        return Some((t, k.clone()));
    }
    match at_path(t, init)? {
        Value::Table(p) => Some((p, k.clone())),
        _ => None,
    }
}

/// A key one slip away from `k`.
fn near_miss(rng: &Rng, k: &str) -> String {
    let mut c: Vec<char> = k.chars().collect();
    if c.is_empty() {
        return "x".into();
    }
    match rng.below(5) {
        0 => {
            c.remove(rng.below(c.len()));
        }
        1 if c.len() > 1 => {
            let i = rng.below(c.len() - 1);
            c.swap(i, i + 1);
        }
        2 => c = k.to_uppercase().chars().collect(),
        3 => c = k.replace('_', "-").chars().collect(),
        _ => c.push('s'),
    }
    c.into_iter().collect()
}

/// Robots for a `robot` array: `n` of them with distinct ids, starts `step` apart in
/// rows of 40 and regions inside a field of `40 step` x `26 step`.
fn many_robots(n: usize, step: f64) -> Value {
    Value::Array(
        (0..n)
            .map(|i| {
                table(vec![
                    ("id", Value::Integer(i as i64 + 1)),
                    (
                        "start",
                        pair(
                            step * (0.5 + (i % 40) as f64),
                            step * (0.5 + (i / 40) as f64),
                        ),
                    ),
                    (
                        "region",
                        table(vec![(
                            "circle",
                            table(vec![
                                ("center", pair(20.0 * step, 13.0 * step)),
                                ("radius", Value::Float(step)),
                            ]),
                        )]),
                    ),
                ])
            })
            .collect(),
    )
}

/// One structural edit of the tree.
fn mutate_tree(rng: &Rng, t: &mut Table) {
    let all = paths(t);
    if all.is_empty() {
        t.insert(rng.pick(keys()).to_string(), any_value(rng, 0));
        return;
    }
    let path = all[rng.below(all.len())].clone();
    match rng.below(19) {
        // Remove a key (or an array element).
        0 | 1 => {
            if let Some((p, k)) = parent_table(t, &path) {
                p.remove(&k);
            } else if let (Some(Seg::Index(i)), Some(Value::Array(a))) =
                (path.last(), at_path(t, &path[..path.len() - 1]))
            {
                a.remove(*i);
            }
        }
        // Replace any value by any other (a type swap, most of the time).
        2 | 3 => {
            if let Some(v) = at_path(t, &path) {
                *v = any_value(rng, 0);
            }
        }
        // Extreme numbers where numbers are.
        4..=6 => {
            if let Some(v) = at_path(t, &path) {
                match v {
                    Value::Float(x) => {
                        *x = match rng.below(4) {
                            0 => *x * 10f64.powi(rng.below(640) as i32 - 320),
                            1 => -*x,
                            _ => extreme_float(rng),
                        }
                    }
                    Value::Integer(i) => {
                        if rng.chance(0.5) {
                            *i = extreme_int(rng);
                        } else {
                            *v = Value::Float(extreme_float(rng));
                        }
                    }
                    Value::Array(a) => {
                        for x in a.iter_mut() {
                            if rng.chance(0.5) {
                                *x = Value::Float(extreme_float(rng));
                            }
                        }
                    }
                    _ => *v = Value::Float(extreme_float(rng)),
                }
            }
        }
        // Another keyword where a string is.
        7 => {
            if let Some(v) = at_path(t, &path) {
                *v = Value::String(rng.pick(KEYWORDS).to_string());
            }
        }
        // An unknown key: a near miss of one there, or a key of another table.
        8 => {
            let target = match at_path(t, &path) {
                Some(Value::Table(p)) => Some(p),
                _ => None,
            };
            let value = any_value(rng, 1);
            let new_key = if rng.chance(0.1) {
                rng.pick(KEYWORDS).to_string() // "", "a\nb", "\0", ...
            } else {
                rng.pick(keys()).to_string()
            };
            match target {
                Some(p) => {
                    let k = match p.keys().next() {
                        Some(first) if rng.chance(0.5) => near_miss(rng, first),
                        _ => new_key,
                    };
                    p.insert(k, value);
                }
                None => {
                    let k = near_miss(rng, &new_key);
                    t.insert(k, value);
                }
            }
        }
        // Duplicate an array element (a second robot with the same id, say) or move a
        // table under another key.
        9 => {
            if let Some(Value::Array(a)) = at_path(t, &path) {
                if !a.is_empty() {
                    let i = rng.below(a.len());
                    let copy = a[i].clone();
                    a.insert(rng.below(a.len() + 1), copy);
                }
            } else if let Some(v) = at_path(t, &path).cloned() {
                let other = all[rng.below(all.len())].clone();
                if let Some((p, k)) = parent_table(t, &other) {
                    p.insert(k, v);
                }
            }
        }
        // Empty the nearest array or table, or truncate an array.
        10 => {
            if let Some(v) = at_path(t, &path) {
                match v {
                    Value::Array(a) => a.truncate(rng.below(a.len() + 1)),
                    Value::Table(p) => p.clear(),
                    _ => *v = Value::Array(vec![]),
                }
            }
        }
        // The units change under the numbers.
        11 => {
            t.insert(
                "units".into(),
                Value::String(rng.pick(&["m", "mm", "in", "cm", ""]).to_string()),
            );
        }
        // Robot ids: duplicates, out of range, not integers.
        12 => {
            if let Some(Value::Array(robots)) = t.get_mut("robot") {
                if !robots.is_empty() {
                    let i = rng.below(robots.len());
                    let id = match rng.below(4) {
                        0 => Value::Integer(extreme_int(rng)),
                        1 => Value::Float(extreme_float(rng)),
                        2 => robots[rng.below(robots.len())]
                            .get("id")
                            .cloned()
                            .unwrap_or(Value::Integer(1)),
                        _ => Value::String("1".into()),
                    };
                    if let Value::Table(r) = &mut robots[i] {
                        r.insert("id".into(), id);
                    }
                }
            }
        }
        // Graph edges to missing robots, self-loops, shapes with the wrong keys.
        13 => {
            let ids: Vec<i64> = match t.get("robot") {
                Some(Value::Array(rs)) => rs
                    .iter()
                    .filter_map(|r| r.get("id").and_then(Value::as_integer))
                    .collect(),
                _ => vec![],
            };
            let id = |rng: &Rng| -> Value {
                if !ids.is_empty() && rng.chance(0.7) {
                    Value::Integer(*rng.pick(&ids))
                } else {
                    Value::Integer(extreme_int(rng))
                }
            };
            let graph = match rng.below(5) {
                0 => {
                    let edges: Vec<Value> = (0..rng.below(6))
                        .map(|_| {
                            let a = id(rng);
                            let b = if rng.chance(0.2) { a.clone() } else { id(rng) };
                            Value::Array(vec![a, b])
                        })
                        .collect();
                    table(vec![("edges", Value::Array(edges))])
                }
                1 => table(vec![
                    ("shape", Value::String("star".into())),
                    ("center", id(rng)),
                ]),
                2 => table(vec![
                    ("shape", Value::String("disk".into())),
                    ("radius", Value::Float(extreme_float(rng))),
                ]),
                3 => table(vec![
                    (
                        "shape",
                        Value::String(rng.pick(&["complete", "disk", "chain"]).to_string()),
                    ),
                    ("directed", Value::Boolean(true)),
                    ("center", id(rng)),
                ]),
                _ => table(vec![
                    ("shape", Value::String("ring".into())),
                    ("edges", Value::Array(vec![])),
                ]),
            };
            t.insert("graph".into(), graph);
        }
        // Degenerate regions.
        14 => {
            if let Some(Value::Array(robots)) = t.get_mut("robot") {
                if !robots.is_empty() {
                    let i = rng.below(robots.len());
                    let region = odd_region(rng);
                    if let Value::Table(r) = &mut robots[i] {
                        r.insert("region".into(), region);
                    }
                }
            }
        }
        // A key the table knows, with an extreme value: the checks of each key's range
        // and of how keys go together (encoders, periods, the camera's height).
        15..=17 => {
            let (table_path, keys) = *rng.pick(TABLE_KEYS);
            let value = if rng.chance(0.7) {
                Value::Float(extreme_float(rng))
            } else {
                any_value(rng, 1)
            };
            let key = rng.pick(keys).to_string();
            let robots = match t.get_mut("robot") {
                Some(Value::Array(a)) if !a.is_empty() => Some(a),
                _ => None,
            };
            match (table_path, robots) {
                ("robot", Some(a)) | ("robot.model", Some(a)) => {
                    let i = rng.below(a.len());
                    if let Value::Table(r) = &mut a[i] {
                        let target = if table_path == "robot" {
                            r
                        } else {
                            match r
                                .entry("model")
                                .or_insert_with(|| Value::Table(Table::new()))
                            {
                                Value::Table(m) => m,
                                _ => return,
                            }
                        };
                        target.insert(key, value);
                    }
                }
                ("robot", None) | ("robot.model", None) => {}
                (name, _) => {
                    let mut at: &mut Table = t;
                    for part in name.split('.') {
                        at = match at.entry(part).or_insert_with(|| Value::Table(Table::new())) {
                            Value::Table(next) => next,
                            _ => return,
                        };
                    }
                    at.insert(key, value);
                }
            }
        }
        // A crowd in a field it fits: no robots, a few, the most there may be, one
        // too many (rarely: a thousand robots take a while).
        _ => {
            let n = if rng.chance(0.2) {
                *rng.pick(&[MAX_ROBOTS, MAX_ROBOTS + 1])
            } else {
                *rng.pick(&[0usize, 1, 2, 40, 200])
            };
            let step = match t.get("units").and_then(Value::as_str) {
                Some("mm") => 500.0,
                Some("in") => 20.0,
                _ => 0.5,
            };
            t.insert("robot".into(), many_robots(n, step));
            t.insert(
                "field".into(),
                table(vec![("size", pair(40.0 * step, 26.0 * step))]),
            );
        }
    }
}

// ---------------------------------------------------------------- text mutations

/// Literals as text, some of them not TOML at all.
const LITERALS: &[&str] = &[
    "0",
    "-0.0",
    "1",
    "-1",
    "1e308",
    "1e309",
    "nan",
    "+inf",
    "-inf",
    "1_000",
    "0x10",
    "0o7",
    "0b1",
    "1e-400",
    "9223372036854775808",
    "-9223372036854775809",
    "1979-05-27",
    "07:32:00",
    "\"\"",
    "'lit'",
    "\"\"\"multi\nline\"\"\"",
    "'''x\ny'''",
    "[]",
    "{}",
    "[1, 2]",
    "[1, 2, 3]",
    "[[1, 1]]",
    "{ a = 1 }",
    "true",
    "\"\\u0000\"",
    "\"a\\nb\"",
    "65536",
    "1.5",
    ".5",
    "5.",
    "\"mm\"",
    "\"ideal\"",
    "\"star\"",
];

/// One edit of the text by lines: a value, a line deleted, repeated, moved, commented
/// out, a header doubled, a key added.
fn mutate_lines(rng: &Rng, text: &str) -> String {
    let mut lines: Vec<String> = text.split('\n').map(str::to_string).collect();
    let i = rng.below(lines.len());
    match rng.below(8) {
        0 | 1 => {
            if let Some((key, _)) = lines[i].split_once(" = ") {
                let v = if rng.chance(0.5) {
                    rng.pick(LITERALS).to_string()
                } else {
                    lit(extreme_float(rng), false).replace("NaN", "nan")
                };
                lines[i] = format!("{key} = {v}");
            }
        }
        2 => {
            lines.remove(i);
        }
        3 => {
            let copy = lines[i].clone();
            let at = rng.below(lines.len() + 1);
            lines.insert(at, copy);
        }
        4 => {
            let j = rng.below(lines.len());
            lines.swap(i, j);
        }
        5 => lines[i].insert(0, '#'),
        6 => {
            let l = &lines[i];
            lines[i] = if l.starts_with("[[") {
                l.replacen("[[", "[", 1).replacen("]]", "]", 1)
            } else if l.starts_with('[') {
                format!("[{l}]")
            } else {
                format!(
                    "{} = {}",
                    near_miss(rng, l.split(' ').next().unwrap_or("k")),
                    "1"
                )
            };
        }
        _ => {
            let line = format!(
                "{} = {}",
                rng.pick(keys()),
                if rng.chance(0.5) {
                    rng.pick(LITERALS).to_string()
                } else {
                    lit(extreme_float(rng), true).replace("NaN", "nan")
                }
            );
            lines.insert(rng.below(lines.len() + 1), line);
        }
    }
    lines.join("\n")
}

/// Pieces of TOML's syntax to drop into the bytes.
const PIECES: &[&str] = &[
    "",
    "0",
    "-1",
    "nan",
    "inf",
    "1e308",
    "\"",
    "'",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    ",",
    "=",
    "\n",
    "\r\n",
    "\r",
    "\t",
    "#",
    ".",
    "é",
    "\u{feff}",
    "\u{0}",
    "\\",
    "[[robot]]\n",
    "id = 1\n",
    "[graph]\n",
    "\"\"\"",
    "true",
    "1979-05-27",
];

/// One edit of the bytes; may leave them invalid UTF-8.
fn mutate_bytes(rng: &Rng, bytes: &mut Vec<u8>) {
    let at = rng.below(bytes.len() + 1);
    match rng.below(7) {
        0 => {
            let end = (at + rng.below(16)).min(bytes.len());
            bytes.drain(at..end);
        }
        1 => {
            let piece = rng.pick(PIECES).as_bytes().to_vec();
            let end = (at + rng.below(4)).min(bytes.len());
            bytes.splice(at..end, piece);
        }
        2 => {
            if at < bytes.len() {
                bytes[at] ^= 1 << rng.below(8);
            }
        }
        3 => bytes.truncate(at),
        4 => {
            let end = (at + rng.below(64)).min(bytes.len());
            let chunk = bytes[at..end].to_vec();
            let to = rng.below(bytes.len() + 1);
            bytes.splice(to..to, chunk);
        }
        5 => {
            let b = *rng.pick(&[0xffu8, 0xc3, 0x80, 0xe2, 0xed, 0xa0]);
            bytes.insert(at, b);
        }
        _ => {
            let b = (rng.next() & 0x7f) as u8;
            bytes.insert(at, b);
        }
    }
}

// ---------------------------------------------------------------- cases

/// An input and where it came from.
struct Case {
    bytes: Vec<u8>,
    /// Which family of mutation made it.
    family: &'static str,
    /// A generated valid topology, unmutated: it must load.
    must_load: bool,
}

fn make_case(rng: &Rng, scenarios: &[(String, String)]) -> Case {
    let (base, generated) = if rng.chance(0.1) {
        (valid_formation_topology(rng), true)
    } else if rng.chance(0.3) {
        (valid_topology(rng), true)
    } else {
        (rng.pick(scenarios).1.clone(), false)
    };
    let roll = rng.below(100);
    if roll < 8 {
        return Case {
            bytes: base.into_bytes(),
            family: if generated { "generated" } else { "scenario" },
            must_load: true,
        };
    }
    if roll < 58 {
        let mut t: Table = base.parse().expect("a seed is TOML");
        for _ in 0..rng.below(4) + 1 {
            mutate_tree(rng, &mut t);
        }
        let mut text = if rng.chance(0.5) {
            toml::to_string(&t)
        } else {
            toml::to_string_pretty(&t)
        }
        .unwrap_or_default();
        if rng.chance(0.1) {
            text = mutate_lines(rng, &text);
        }
        return Case {
            bytes: text.into_bytes(),
            family: "tree",
            must_load: false,
        };
    }
    if roll < 83 {
        let mut text = base;
        for _ in 0..rng.below(3) + 1 {
            text = mutate_lines(rng, &text);
        }
        return Case {
            bytes: text.into_bytes(),
            family: "lines",
            must_load: false,
        };
    }
    let mut bytes = base.into_bytes();
    for _ in 0..rng.below(4) + 1 {
        mutate_bytes(rng, &mut bytes);
    }
    Case {
        bytes,
        family: "bytes",
        must_load: false,
    }
}

// ---------------------------------------------------------------- the properties

/// What happened to one input.
struct Verdict {
    /// It was valid TOML, so the checker proper saw it.
    toml: bool,
    loaded: bool,
    /// Each error's message, for the tally.
    messages: Vec<String>,
}

/// The panic messages caught, by the hook installed for the run.
static PANIC: Mutex<Option<String>> = Mutex::new(None);

fn panic_text() -> String {
    PANIC
        .lock()
        .map(|mut p| p.take())
        .ok()
        .flatten()
        .unwrap_or_else(|| "(no message)".into())
}

/// A temporary file for inputs that are not UTF-8 (only `load` takes bytes).
fn scratch_file() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("topology-fuzz-{}.toml", std::process::id()))
}

/// Runs the loader on `bytes` and checks every property; `Err` names the one broken,
/// starting with a word that says which kind it is.
fn examine(bytes: &[u8], must_load: bool) -> Result<Verdict, String> {
    let (text, file, result) = match std::str::from_utf8(bytes) {
        Ok(text) => {
            let r = catch_unwind(AssertUnwindSafe(|| parse(text, FILE)));
            (text.to_string(), FILE.to_string(), r)
        }
        Err(_) => {
            let path = scratch_file();
            std::fs::write(&path, bytes).map_err(|e| format!("io: {e}"))?;
            let r = catch_unwind(AssertUnwindSafe(|| load(&path)));
            (
                String::from_utf8_lossy(bytes).into_owned(),
                path.display().to_string(),
                r,
            )
        }
    };
    let result = result.map_err(|_| format!("panic: the loader panicked: {}", panic_text()))?;
    // The same text gives the same answer (checked now and then: it costs a second load).
    if bytes.len().is_multiple_of(16) {
        if let Ok(text) = std::str::from_utf8(bytes) {
            let again = catch_unwind(AssertUnwindSafe(|| parse(text, FILE)))
                .map_err(|_| format!("panic: the loader panicked: {}", panic_text()))?;
            if again != result {
                return Err("determinism: two loads of one text differ".into());
            }
        }
    }
    let toml = std::str::from_utf8(bytes).is_ok() && text.parse::<Table>().is_ok();
    match result {
        Ok(t) => {
            if !toml {
                return Err("consistency: loaded a file that is not TOML".into());
            }
            catch_unwind(AssertUnwindSafe(|| sane(&t, &file)))
                .map_err(|_| format!("panic: a sanity check panicked: {}", panic_text()))??;
            Ok(Verdict {
                toml,
                loaded: true,
                messages: Vec::new(),
            })
        }
        Err(e) => {
            if must_load {
                return Err(format!("refused: a valid topology was refused:\n{e}"));
            }
            catch_unwind(AssertUnwindSafe(|| positions(&e, &text, &file)))
                .map_err(|_| format!("panic: showing the error panicked: {}", panic_text()))??;
            let syntax = e
                .diagnostics
                .iter()
                .any(|d| d.message.starts_with("TOML syntax"));
            if toml && syntax {
                return Err(format!("consistency: a syntax error in valid TOML:\n{e}"));
            }
            Ok(Verdict {
                toml,
                loaded: false,
                messages: e.diagnostics.iter().map(|d| d.message.clone()).collect(),
            })
        }
    }
}

/// Every error has a position inside the text, a one-line message and a caret.
fn positions(e: &TopologyError, text: &str, file: &str) -> Result<(), String> {
    if e.diagnostics.is_empty() {
        return Err("position: an error without a diagnostic".into());
    }
    if e.suppressed > 0 && e.diagnostics.len() < MAX_DIAGNOSTICS {
        return Err(format!(
            "position: {} problems left out beside only {} kept",
            e.suppressed,
            e.diagnostics.len()
        ));
    }
    if e.diagnostics.len() > MAX_DIAGNOSTICS {
        return Err(format!(
            "position: {} diagnostics, more than {MAX_DIAGNOSTICS}",
            e.diagnostics.len()
        ));
    }
    let lines: Vec<&str> = text.split('\n').collect();
    let n_lines = text.lines().count();
    for d in &e.diagnostics {
        let show = || format!("{d}\n(from {:?})", d.message);
        if d.file != file {
            return Err(format!("position: names file {:?}: {}", d.file, show()));
        }
        if !(1..=n_lines + 1).contains(&d.line) || d.column < 1 {
            return Err(format!(
                "position: line {} column {} outside the input ({n_lines} lines): {}",
                d.line,
                d.column,
                show()
            ));
        }
        let line_chars = lines.get(d.line - 1).map_or(0, |l| l.chars().count());
        if d.column > line_chars + 1 {
            return Err(format!(
                "position: column {} past the end of line {} ({line_chars} characters): {}",
                d.column,
                d.line,
                show()
            ));
        }
        if d.message.is_empty() || d.message.contains(['\n', '\r']) {
            return Err(format!("message: not one line: {}", show()));
        }
        // serde's and toml's own words for what the file calls tables, numbers and
        // date-times, and their private names.
        for internal in [
            "$__",
            "got map",
            "a map",
            "f64",
            "i64",
            "u32",
            "u64",
            "struct ",
            "enum ",
            "variant",
            "overflowed",
            "sequence",
        ] {
            if d.message.contains(internal)
                && !d.message.starts_with("TOML syntax")
                && !text.contains(internal)
            {
                return Err(format!("message: says {internal:?}: {}", show()));
            }
        }
        if d.message.contains("internal error") {
            return Err(format!("message: the checker's safety net: {}", show()));
        }
        if d.source_line.contains('\n') || d.caret < 1 || d.width < 1 {
            return Err(format!("position: a bad caret display: {}", show()));
        }
        let prefix = format!("{file}:{}:{}: ", d.line, d.column);
        if !d.headline().starts_with(&prefix) {
            return Err(format!("position: headline {:?}", d.headline()));
        }
    }
    let order: Vec<(usize, usize)> = e.diagnostics.iter().map(|d| (d.line, d.column)).collect();
    if order.windows(2).any(|w| w[0] > w[1]) {
        return Err(format!("position: not in file order: {order:?}"));
    }
    let _ = e.to_string();
    Ok(())
}

/// Cheap properties of a topology that loaded.
fn sane(t: &Topology, file: &str) -> Result<(), String> {
    let fail = |what: String| Err(format!("sanity: {what}"));
    let finite = |x: f64| x.is_finite();
    if t.robots.is_empty() || t.robots.len() > MAX_ROBOTS {
        return fail(format!("{} robots", t.robots.len()));
    }
    if t.robots.windows(2).any(|w| w[0].id >= w[1].id) {
        return fail("robots not sorted by id, or an id twice".into());
    }
    if t.robots.iter().any(|r| i64::from(r.id) > MAX_ROBOT_ID) {
        return fail("a robot id out of range".into());
    }
    let problems = check_timing(&t.timing);
    if !problems.is_empty() {
        return fail(format!("timing out of range: {problems:?}"));
    }
    let f = &t.field;
    let in_range = |x: f64| x.is_finite() && x.abs() <= 2.0 * MAX_LENGTH_M;
    let corners_ok = [f.min.x, f.min.y, f.max.x, f.max.y]
        .iter()
        .all(|&x| in_range(x));
    if !(corners_ok && f.min.x < f.max.x && f.min.y < f.max.y) {
        return fail(format!("field {f:?}"));
    }
    for r in &t.robots {
        let p = &r.params;
        let ok = finite(r.start.x)
            && finite(r.start.y)
            && finite(r.start_heading_rad)
            && finite(r.offset.x)
            && finite(r.offset.y)
            && r.start.x - p.body_radius_m >= f.min.x - 1e-9
            && r.start.x + p.body_radius_m <= f.max.x + 1e-9
            && r.start.y - p.body_radius_m >= f.min.y - 1e-9
            && r.start.y + p.body_radius_m <= f.max.y + 1e-9
            && finite(p.body_radius_m)
            && p.body_radius_m >= 0.0
            && finite(p.wheel_base_m)
            && p.wheel_base_m > 0.0
            && p.max_wheel_speed_m_s > 0.0
            && p.max_wheel_accel_m_s2 > 0.0
            && finite(p.command_period_s)
            && p.command_period_s > 0.0
            && finite(p.counts_per_rev)
            && p.counts_per_rev > 0.0
            && finite(p.wheel_diameter_m)
            && p.wheel_diameter_m > 0.0
            && (0.0..=1.0).contains(&p.encoder_noise)
            && (0.0..=1.0).contains(&p.wheel_slip)
            && (0.0..=1.0).contains(&p.radio.loss)
            && finite(p.radio.delay_s)
            && finite(p.radio.jitter_s)
            && finite(p.bump_ignore_s);
        if !ok {
            return fail(format!("robot {}: {r:?}", r.id));
        }
        if p.kind == RobotKind::Create {
            if !(finite(p.max_wheel_speed_m_s) && finite(p.max_wheel_accel_m_s2)) {
                return fail(format!("robot {}: a Create without wheel limits", r.id));
            }
            let counts = p.counts_per_rev / (std::f64::consts::PI * p.wheel_diameter_m)
                * p.max_wheel_speed_m_s
                * t.timing.control_period_s;
            if counts > MAX_COUNTS_PER_PERIOD {
                return fail(format!("robot {}: {counts} encoder counts a period", r.id));
            }
        }
        let (lo, hi) = r.region.bounding_box();
        let lengths = [
            r.start.x,
            r.start.y,
            r.offset.x,
            r.offset.y,
            lo.x,
            lo.y,
            hi.x,
            hi.y,
            p.body_radius_m,
            p.wheel_base_m,
            p.wheel_diameter_m,
        ];
        if lengths.iter().any(|x| x.abs() > 2.0 * MAX_LENGTH_M) {
            return fail(format!("robot {}: a length out of range: {r:?}", r.id));
        }
        if p.kind == RobotKind::Create
            && !(p.max_wheel_speed_m_s <= MAX_SPEED_M_S && p.max_wheel_accel_m_s2 <= MAX_ACCEL_M_S2)
        {
            return fail(format!("robot {}: wheel limits out of range: {p:?}", r.id));
        }
        if let Err(e) = r.region.validate() {
            return fail(format!(
                "robot {}: the geometry refuses its region: {e}",
                r.id
            ));
        }
        let q = r.region.project(&r.start);
        if !(finite(q.x) && finite(q.y)) {
            return fail(format!("robot {}: projection of its start {q:?}", r.id));
        }
    }
    let c = &t.camera;
    let camera_ok = [
        c.position.x,
        c.position.y,
        c.height_m,
        c.fx_px,
        c.fy_px,
        c.cx_px,
        c.cy_px,
        c.k1,
        c.k2,
        c.k3,
        c.p1,
        c.p2,
        c.tilt_roll_rad,
        c.tilt_pitch_rad,
        c.pixel_noise_px,
        c.marker_size_m,
        c.frame_rate_hz,
        c.latency_s,
        c.exposure_s,
        c.dropout_base,
    ]
    .iter()
    .all(|&x| finite(x))
        && c.height_m >= swarm::topology::MIN_LENGTH_M
        && c.height_m <= MAX_LENGTH_M
        && c.fx_px >= 1.0
        && c.fy_px >= 1.0
        && c.position.x.abs() <= MAX_LENGTH_M
        && c.position.y.abs() <= MAX_LENGTH_M
        && c.frame_rate_hz > 0.0
        && c.frame_rate_hz <= t.timing.physics_hz * (1.0 + 1e-12)
        && c.width_px > 0
        && c.height_px > 0
        && !c.blur_limit_px.is_nan()
        && c.lights_off
            .iter()
            .all(|(a, b)| finite(*a) && finite(*b) && a < b);
    if !camera_ok {
        return fail(format!("camera {c:?}"));
    }
    let a = &t.algorithm;
    if a.law.is_formation() {
        // Seed 000's laws: their own parameters, the rendezvous ones unused.
        let f = a.formation;
        let ok = f.is_some_and(|f| {
            [
                f.step_m,
                f.cutoff_m,
                f.goal_tolerance_m,
                f.formed_rms_m,
                f.still_m,
                f.still_s,
            ]
            .iter()
            .all(|x| finite(*x) && *x > 0.0)
        }) && t.sensing.is_some()
            && t.activation.is_some_and(|v| {
                v.awake_s.0 > 0.0 && v.awake_s.0 <= v.awake_s.1 && v.asleep_s.0 <= v.asleep_s.1
            });
        if !ok {
            return fail(format!("formation algorithm {a:?}, {:?}", t.activation));
        }
        // A circle law has its radius, more than every body's; merge-then-circle's
        // keys are always filled in.
        let f = f.expect("checked above");
        let radius_ok = match f.radius_m {
            Some(r) => {
                a.law.is_circle()
                    && finite(r)
                    && t.robots.iter().all(|b| r > b.params.body_radius_m)
            }
            None => !a.law.is_circle(),
        };
        let m = f.merge;
        let merge_ok = [
            m.slow_speed_m_s,
            m.sleep_s,
            m.wall_distance_m,
            m.gather_sleep_s,
        ]
        .iter()
        .all(|x| finite(*x) && *x > 0.0)
            && (1..=1000).contains(&m.slow_iterations);
        if !(radius_ok && merge_ok) {
            return fail(format!("circle parameters {f:?} of {}", a.law.name()));
        }
    } else if !(finite(a.alpha_m_s)
        && a.alpha_m_s > 0.0
        && a.beta_per_s > 0.0
        && a.beta_per_s <= 1.0
        && finite(a.lookahead_m)
        && a.lookahead_m > 0.0
        && finite(a.vision_radius_m)
        && finite(a.safe_distance_m)
        && a.boundary_layer_m.is_none_or(|b| finite(b) && b > 0.0)
        && a.alpha_m_s <= MAX_SPEED_M_S
        && a.lookahead_m <= MAX_LENGTH_M
        && a.vision_radius_m <= MAX_LENGTH_M)
    {
        return fail(format!("algorithm {a:?}"));
    }
    if a.law == swarm::topology::Law::Avoidance && a.safe_distance_m >= a.vision_radius_m {
        return fail(format!("avoidance with d >= R: {a:?}"));
    }
    let ids: Vec<u32> = t.robots.iter().map(|r| r.id).collect();
    for &(from, to) in &t.graph.edges {
        if from == to || !ids.contains(&from) || !ids.contains(&to) {
            return fail(format!("graph edge ({from}, {to})"));
        }
    }
    let s = &t.supervision;
    if s.agents.keys().copied().collect::<Vec<_>>() != ids {
        return fail("supervision: not one policy per robot".into());
    }
    for p in std::iter::once(&s.world)
        .chain(std::iter::once(&s.camera))
        .chain(s.agents.values())
    {
        let b = &p.backoff;
        let ok = [
            b.first_s,
            b.next_s,
            b.max_s,
            b.reset_after_s,
            p.intensity.window_s,
        ]
        .iter()
        .all(|&x| finite(x) && x >= 0.0)
            && b.first_s <= b.max_s
            && finite(b.factor)
            && b.factor >= 1.0
            && p.intensity.window_s > 0.0;
        if !ok {
            return fail(format!("supervision policy {p:?}"));
        }
    }
    for w in &t.warnings {
        if w.contains(['\n', '\r'])
            || !w.starts_with(&format!("{file}:"))
            || !w.contains(": warning: ")
        {
            return fail(format!("warning {w:?}"));
        }
    }
    // What `supervisor check` computes: the team optimum, and the weighted one of an
    // unbalanced graph.
    let regions: Vec<Region> = t.robots.iter().map(|r| r.region.clone()).collect();
    let o = team_optimum(&regions, None);
    if !(finite(o.x) && finite(o.y)) {
        return fail(format!("the team optimum {o:?}"));
    }
    if ids.len() <= 256 && !t.graph.unbalanced(&ids).is_empty() {
        if let Some(w) = t.graph.consensus_weights(&ids) {
            if !w.iter().all(|x| finite(*x) && *x >= -1e-9) {
                return fail(format!("consensus weights {w:?}"));
            }
            let o = team_optimum(&regions, Some(&w));
            if !(finite(o.x) && finite(o.y)) {
                return fail(format!("the weighted team optimum {o:?}"));
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- minimising

/// The kind of a failure: the word before its first colon.
fn kind(failure: &str) -> &str {
    failure.split(':').next().unwrap_or("")
}

/// The smallest input found (by removing lines, then characters, then bytes) that
/// still fails the same way, within a few seconds.
fn minimise(bytes: &[u8], must_load: bool, failure: &str) -> Vec<u8> {
    let want = kind(failure).to_string();
    let fails = |b: &[u8]| matches!(examine(b, must_load), Err(f) if kind(&f) == want);
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut best = bytes.to_vec();
    // Pieces: lines, then single bytes.
    for by_lines in [true, false] {
        let mut chunk = best.len().max(1);
        while chunk >= 1 && Instant::now() < deadline {
            let pieces: Vec<Vec<u8>> = if by_lines {
                best.split_inclusive(|b| *b == b'\n')
                    .map(<[u8]>::to_vec)
                    .collect()
            } else {
                best.iter().map(|b| vec![*b]).collect()
            };
            let mut i = 0;
            let mut improved = false;
            while i < pieces.len() && Instant::now() < deadline {
                let end = (i + chunk).min(pieces.len());
                let candidate: Vec<u8> = pieces[..i]
                    .iter()
                    .chain(&pieces[end..])
                    .flatten()
                    .copied()
                    .collect();
                if candidate.len() < best.len() && fails(&candidate) {
                    best = candidate;
                    improved = true;
                    break;
                }
                i += chunk;
            }
            if !improved {
                if chunk == 1 {
                    break;
                }
                chunk /= 2;
            } else {
                chunk = chunk.min(best.len().max(1));
            }
        }
    }
    best
}

// ---------------------------------------------------------------- the run

#[derive(Default)]
struct Tally {
    tried: u64,
    toml: u64,
    loaded: u64,
    by_family: BTreeMap<&'static str, (u64, u64, u64)>,
    /// Time spent on each family's inputs.
    time: BTreeMap<&'static str, Duration>,
    /// How often each kind of error message came, by its first words.
    messages: BTreeMap<String, u64>,
}

/// A message's kind: its first ten words, with numbers as `N`, quoted and bracketed text
/// as `...` and the robot it is about left out.
fn message_kind(m: &str) -> String {
    let mut out = String::new();
    let mut chars = m.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '0'..='9' => {
                while chars
                    .peek()
                    .is_some_and(|c| c.is_ascii_digit() || *c == '.' || *c == 'e')
                {
                    chars.next();
                }
                out.push('N');
            }
            '"' | '`' | '[' | '{' => {
                let close = match c {
                    '[' => ']',
                    '{' => '}',
                    q => q,
                };
                for d in chars.by_ref() {
                    if d == close {
                        break;
                    }
                }
                out.push_str("...");
            }
            c => out.push(c),
        }
    }
    let out = out
        .strip_prefix("robot N: ")
        .or_else(|| out.strip_prefix("...robot... #N: "))
        .unwrap_or(&out)
        .to_string();
    out.split_whitespace()
        .take(10)
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn the_topology_loader_survives_fuzzing() {
    let secs: f64 = std::env::var("SWARM_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SECS);
    let seed: u64 = std::env::var("SWARM_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(DEFAULT_SEED);
    let show = std::env::var("SWARM_FUZZ_SHOW").ok();
    let scenarios = scenario_files();
    let rng = Rng::new(seed);
    let mut tally = Tally::default();

    // Panics are caught and reported with their input; keep their messages off stderr.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        let text = match (
            info.payload().downcast_ref::<&str>(),
            info.payload().downcast_ref::<String>(),
        ) {
            (Some(s), _) => s.to_string(),
            (_, Some(s)) => s.clone(),
            _ => "(a panic)".into(),
        };
        let at = info
            .location()
            .map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
        if let Ok(mut p) = PANIC.lock() {
            *p = Some(format!("{text}{at}"));
        }
    }));

    let started = Instant::now();
    let budget = Duration::from_secs_f64(secs);
    let mut failure: Option<(Case, String)> = None;
    while started.elapsed() < budget {
        let case = make_case(&rng, &scenarios);
        tally.tried += 1;
        let t0 = Instant::now();
        let verdict = examine(&case.bytes, case.must_load);
        *tally.time.entry(case.family).or_default() += t0.elapsed();
        match verdict {
            Ok(v) => {
                let f = tally.by_family.entry(case.family).or_default();
                f.0 += 1;
                if v.toml {
                    tally.toml += 1;
                    f.1 += 1;
                }
                if v.loaded {
                    tally.loaded += 1;
                    f.2 += 1;
                }
                for m in &v.messages {
                    let k = message_kind(m);
                    // SWARM_FUZZ_SHOW=TEXT: the first input of each kind of message that
                    // holds TEXT, to see what makes it.
                    if let Some(want) = &show {
                        if m.contains(want.as_str()) && !tally.messages.contains_key(&k) {
                            println!(
                                "--- input {} gives: {m}\n{}\n---",
                                tally.tried,
                                String::from_utf8_lossy(&case.bytes)
                            );
                        }
                    }
                    *tally.messages.entry(k).or_default() += 1;
                }
            }
            Err(f) => {
                failure = Some((case, f));
                break;
            }
        }
    }
    let elapsed = started.elapsed();
    let report = |tally: &Tally| {
        println!(
            "topology fuzz: seed {seed}, {:.1} s: {} inputs tried, {} valid TOML (reached the checker, {:.1}%), {} loaded",
            elapsed.as_secs_f64(),
            tally.tried,
            tally.toml,
            100.0 * tally.toml as f64 / tally.tried.max(1) as f64,
            tally.loaded
        );
        for (family, (n, toml, loaded)) in &tally.by_family {
            let t = tally.time.get(family).copied().unwrap_or_default();
            println!(
                "  {family:>9}: {n} tried, {toml} valid TOML, {loaded} loaded, {:.1} s",
                t.as_secs_f64()
            );
        }
        let mut kinds: Vec<(&String, &u64)> = tally.messages.iter().collect();
        kinds.sort_by(|a, b| b.1.cmp(a.1));
        println!(
            "  {} kinds of error message; the most frequent:",
            kinds.len()
        );
        // SWARM_FUZZ_VERBOSE=1: every kind, to see what the fuzzer reaches.
        let shown = if std::env::var_os("SWARM_FUZZ_VERBOSE").is_some() {
            kinds.len()
        } else {
            25
        };
        for (k, n) in kinds.iter().take(shown) {
            println!("    {n:>8}  {k}");
        }
    };

    if let Some((case, f)) = failure {
        let small = minimise(&case.bytes, case.must_load, &f);
        let again = examine(&small, case.must_load)
            .err()
            .unwrap_or_else(|| f.clone());
        std::panic::set_hook(default_hook);
        let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("topology-fuzz-failure.toml");
        let _ = std::fs::write(&path, &small);
        let _ = std::fs::remove_file(scratch_file());
        report(&tally);
        panic!(
            "input {} of seed {seed} ({}) fails: {f}\n\nminimised ({} bytes, written to {}):\n{}\n\nit fails: {again}",
            tally.tried,
            case.family,
            small.len(),
            path.display(),
            String::from_utf8_lossy(&small)
        );
    }
    std::panic::set_hook(default_hook);
    let _ = std::fs::remove_file(scratch_file());
    report(&tally);
    let share = tally.toml as f64 / tally.tried.max(1) as f64;
    assert!(
        share >= MIN_TOML_SHARE,
        "only {:.1}% of the inputs were valid TOML: the fuzzer tests the parser, not the checker",
        100.0 * share
    );
}

/// The formation generator's output loads and is sane, whatever the seed: otherwise
/// the fuzzer would mutate files that were refused before any mutation.
#[test]
fn generated_formation_topologies_load() {
    let rng = Rng::new(DEFAULT_SEED);
    for i in 0..300 {
        let text = valid_formation_topology(&rng);
        match parse(&text, FILE) {
            Ok(t) => {
                assert!(t.algorithm.law.is_formation(), "{i}: {text}");
                if let Err(e) = sane(&t, FILE) {
                    panic!("{i}: {e}\n{text}");
                }
            }
            Err(e) => panic!("{i}: a generated formation topology was refused:\n{e}\n{text}"),
        }
    }
}
