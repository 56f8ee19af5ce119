//! The checked model of a topology file, in SI units (metres, seconds, radians)
//! whatever units the file was written in. Every process of a run reads this.

use crate::geometry::Region;
use nalgebra::{Point2, Vector2};
use serde::{Serialize, Serializer};
use std::fmt;

/// Gives an enum of plain variants its names in the topology file, written once:
/// `NAMES` (in the order messages list them), `name` and `Display`, and serde's names
/// (as a unit variant), so that the loader, its messages, the supervisor's output and
/// every JSON file spell a value alike.
macro_rules! names {
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value with its name in the topology file, in the order messages
            /// list them.
            pub const NAMES: &'static [(&'static str, $ty)] = &[$(($name, $ty::$variant)),+];

            /// The value's name in the topology file.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl Serialize for $ty {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_unit_variant(stringify!($ty), *self as u32, self.name())
            }
        }
    };
}

/// How simulated time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// The world integrates on the wall clock times `rate`; agents run on their own timers.
    Realtime,
    /// The world is the clock: step k waits for every live agent's command for step k.
    Lockstep,
}

names!(Mode {
    Lockstep => "lockstep",
    Realtime => "realtime",
});

/// The unit lengths are typed in, in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// metres
    M,
    /// millimetres
    Mm,
    /// inches
    In,
}

names!(Unit {
    M => "m",
    Mm => "mm",
    In => "in",
});

impl Unit {
    /// Metres per one of this unit.
    pub fn metres(self) -> f64 {
        match self {
            Unit::M => 1.0,
            Unit::Mm => 1e-3,
            Unit::In => 0.0254,
        }
    }
}

/// Which physical model the world gives a robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotKind {
    /// A point that moves exactly as commanded (x' = u): no limits, no body, no collisions.
    Ideal,
    /// An iRobot Create: differential drive, a round body, limited wheels, encoders.
    Create,
    /// A Nomad 200 (seed 000): synchronous drive (it translates along its wheels'
    /// heading and steers them; it cannot move sideways), a round body, a turret with
    /// rings of sonar and infrared range sensors.
    Nomad200,
}

names!(RobotKind {
    Create => "create",
    Nomad200 => "nomad200",
    Ideal => "ideal",
});

/// A synchronous drive's steering and turret (the Nomad 200); zero for other kinds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SteerParams {
    /// The wheels steer at most this fast.
    pub max_rate_rad_s: f64,
    /// Their steering rate changes at most this fast (0: no limit).
    pub max_accel_rad_s2: f64,
}

/// The Bluetooth command link between the lab computer and a robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RadioParams {
    /// Least delay from the agent's command to the robot acting on it.
    pub delay_s: f64,
    /// Each command waits `|N(0, jitter)|` more on top of `delay_s` (commands never
    /// overtake each other on the link).
    pub jitter_s: f64,
    /// Probability that a command is lost.
    pub loss: f64,
}

/// A robot's physical parameters (the model's defaults with the robot's overrides applied).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotParams {
    pub kind: RobotKind,
    /// Body radius (0 for an ideal point).
    pub body_radius_m: f64,
    /// Distance between the two wheels.
    pub wheel_base_m: f64,
    /// Each wheel's speed is limited to +- this.
    pub max_wheel_speed_m_s: f64,
    /// Each wheel's acceleration is limited to +- this.
    pub max_wheel_accel_m_s2: f64,
    /// The robot takes a new command only this often (the Create: 15 ms).
    pub command_period_s: f64,
    /// Encoder counts per wheel revolution (the Create: 508.8).
    pub counts_per_rev: f64,
    /// Wheel diameter (the Create: 72 mm).
    pub wheel_diameter_m: f64,
    /// Standard deviation of encoder noise, as a fraction of the distance a wheel rolled.
    pub encoder_noise: f64,
    /// Mean fraction of a wheel's commanded travel lost to slip.
    pub wheel_slip: f64,
    /// After a bump the robot ignores commands this long (0: it keeps taking them).
    pub bump_ignore_s: f64,
    /// The command link.
    pub radio: RadioParams,
    /// Synchronous drive only: the steering limits (`max_wheel_speed` and
    /// `max_wheel_accel` are then the translation's).
    pub steer: SteerParams,
}

/// The overhead camera and its marker detector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraParams {
    /// No camera at all: agents run on odometry alone.
    pub enabled: bool,
    /// Optical centre above the floor: position on the floor plane and height.
    pub position: Point2<f64>,
    pub height_m: f64,
    /// Image size in pixels.
    pub width_px: u32,
    pub height_px: u32,
    /// Intrinsics: focal lengths and principal point, in pixels.
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    /// Brown-Conrady distortion: radial k1, k2, k3 and tangential p1, p2.
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub p1: f64,
    pub p2: f64,
    /// Mounting tilt (roll about x, pitch about y) that the detector's calibration does not know.
    pub tilt_roll_rad: f64,
    pub tilt_pitch_rad: f64,
    /// Standard deviation of a marker corner's pixel position.
    pub pixel_noise_px: f64,
    /// Side of the square fiducial marker on top of each robot.
    pub marker_size_m: f64,
    pub frame_rate_hz: f64,
    /// From exposure to delivery of a frame's detections.
    pub latency_s: f64,
    pub exposure_s: f64,
    /// Probability that a marker in view is missed with no motion.
    pub dropout_base: f64,
    /// Motion blur (pixels) at which a marker is always missed; misses grow linearly to it.
    pub blur_limit_px: f64,
    /// Intervals of simulated time with the lights off: no detection at all.
    pub lights_off: Vec<(f64, f64)>,
}

/// The control laws of the rendezvous thesis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// (2.1) `u = alpha sum sgn(x_j - x_i) + (P(x_i) - x_i)`
    Principal,
    /// (2.11) as (2.1) with `beta (P(x_i) - x_i)`
    Scaled,
    /// (3.1) as (2.11) with every `x_i` replaced by `x_i + h_i`
    ZoneOffset,
    /// (3.2) `u = -alpha sgn(sum dV_ij/dx_i) + beta (P(x_i) - x_i)`
    Avoidance,
    /// Seed 000, 2.1: Sugihara and Suzuki's line, towards the foot of the
    /// perpendicular on the line through the closest and the furthest robot.
    LineExisting,
    /// Seed 000, 2.2: the modified line (room check, midpoint, `p_d`).
    LineModified,
    /// Seed 000, 2.3: towards the least-squares line of every robot seen and itself.
    LineLeastSquares,
    /// Seed 000, 3.1: Sugihara and Suzuki's circle, to distance `r` from the midpoint
    /// of the furthest and the closest robot.
    CircleExisting,
    /// Seed 000, 3.2: as the existing circle, from the centroid of the furthest and
    /// the two closest robots.
    CircleModified,
    /// Seed 000, 3.3: merge into one cluster, sleep, move `r` into empty space, then
    /// balance the distances to the two neighbours (circles wider than the sonars see).
    CircleMerge,
    /// Seed 000, 3.4: to a wall, round three corners of the field, to its centre,
    /// sleep, then the latter half of merge-then-circle.
    CircleLimitedRange,
}

names!(Law {
    Principal => "principal",
    Scaled => "scaled",
    ZoneOffset => "zone-offset",
    Avoidance => "avoidance",
    LineExisting => "line-existing",
    LineModified => "line-modified",
    LineLeastSquares => "line-least-squares",
    CircleExisting => "circle-existing",
    CircleModified => "circle-modified",
    CircleMerge => "circle-merge",
    CircleLimitedRange => "circle-limited-range",
});

impl Law {
    /// The law on the wire (`driver/goal`): its place in [`Law::NAMES`] from 1; 0 is
    /// no law named.
    pub fn wire(self) -> u32 {
        Law::NAMES
            .iter()
            .position(|(_, l)| *l == self)
            .map_or(0, |i| i as u32 + 1)
    }

    /// The law [`Law::wire`] wrote; `None` for 0 or an unknown value.
    pub fn from_wire(wire: u32) -> Option<Law> {
        let i = usize::try_from(wire.checked_sub(1)?).ok()?;
        Law::NAMES.get(i).map(|(_, l)| *l)
    }

    /// Whether it is one of seed 000's formation laws (randomly activated robots that
    /// sense each other with range sensors), not one of the rendezvous thesis's.
    pub fn is_formation(self) -> bool {
        self.is_line() || self.is_circle()
    }

    /// One of seed 000's line laws.
    pub fn is_line(self) -> bool {
        matches!(
            self,
            Law::LineExisting | Law::LineModified | Law::LineLeastSquares
        )
    }

    /// One of seed 000's circle laws (they need a radius).
    pub fn is_circle(self) -> bool {
        matches!(
            self,
            Law::CircleExisting | Law::CircleModified | Law::CircleMerge | Law::CircleLimitedRange
        )
    }

    /// A law of merge-then-circle's family (they need `[algorithm]`'s merge keys).
    pub fn merges(self) -> bool {
        matches!(self, Law::CircleMerge | Law::CircleLimitedRange)
    }
}

/// How a formation robot keeps off the others while it moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Avoid {
    /// Seed 000's potential field: every obstacle nearer than `d_o` pushes, the goal
    /// pulls.
    PotentialField,
    /// Seed 000's first attempt: swerve to the left of an obstacle ahead.
    LeftSwerve,
    /// None at all (seed 000's very first run: collisions).
    None,
}

names!(Avoid {
    PotentialField => "potential-field",
    LeftSwerve => "left-swerve",
    None => "none",
});

/// The parameters of seed 000's formation laws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Formation {
    /// `v`: the largest distance a robot moves in one activation.
    pub step_m: f64,
    /// `d_o`: the cut-off of the repulsion, from the robot's centre to an obstacle's
    /// surface.
    pub cutoff_m: f64,
    /// How it keeps off the others while it moves.
    pub avoid: Avoid,
    /// A goal nearer than this is reached.
    pub goal_tolerance_m: f64,
    /// Figures of merit: the line is formed when its RMS distance to the fitted line
    /// is under `formed_rms_m` and no robot moved more than `still_m` for `still_s`.
    pub formed_rms_m: f64,
    pub still_m: f64,
    pub still_s: f64,
    /// `r`: the circle laws' desired radius (`None` for the line laws).
    pub radius_m: Option<f64>,
    /// Merge-then-circle's and the limited range's own parameters.
    pub merge: Merge,
}

/// Merge-then-circle's parameters (seed 000, 3.3 and 3.4). The paper gives the slow
/// speed; `N` and `T` it found "empirically" and does not give.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Merge {
    /// Slower than this for `slow_iterations` activations: merged (the paper's 1 in/s).
    pub slow_speed_m_s: f64,
    /// `N`.
    pub slow_iterations: u32,
    /// `T`: each sleep of the circle half.
    pub sleep_s: f64,
    /// The limited range: the distance kept from a wall while following it.
    pub wall_distance_m: f64,
    /// The limited range: the sleep at the field's centre until all have arrived (the
    /// paper's worst-case bound).
    pub gather_sleep_s: f64,
}

impl Merge {
    /// Our defaults where the paper gives none: three slow activations, a minute's
    /// sleep, two feet from the walls, ten minutes at the centre.
    pub fn defaults() -> Merge {
        let inch = 0.0254;
        Merge {
            slow_speed_m_s: inch,
            slow_iterations: 3,
            sleep_s: 60.0,
            wall_distance_m: 24.0 * inch,
            gather_sleep_s: 600.0,
        }
    }
}

/// One ring of range sensors on the turret.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RingParams {
    /// Evenly spaced beams, beam 0 along the turret's heading (0: no such ring).
    pub beams: u32,
    /// Half the beam's cone.
    pub half_angle_rad: f64,
    /// Nearer than this (from the rim), no echo: the blind zone.
    pub min_m: f64,
    /// Farther than this, no echo.
    pub max_m: f64,
    /// Standard deviation of a reading, as a fraction of the distance.
    pub noise: f64,
    /// Probability that an echo is lost (a specular reflection sent it away).
    pub miss: f64,
}

/// What formation robots perceive of each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensingKind {
    /// The rings: the nearest surface in each beam, noisy, a nearer robot hiding a
    /// farther one.
    Ring,
    /// Every robot within `perfect_range_m`, exactly, without occlusion (the ideal
    /// robots of Sugihara and Suzuki).
    Perfect,
}

names!(SensingKind {
    Ring => "ring",
    Perfect => "perfect",
});

/// `[sensing]`: the rings and the turret (formation laws only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensing {
    pub kind: SensingKind,
    pub sonar: RingParams,
    pub infrared: RingParams,
    /// The turret sweeps the rings back and forth over this angle (0: fixed), at
    /// `turret_rate_rad_s`, so that a robot still for one sweep has scanned the gaps
    /// between its beams.
    pub sweep_rad: f64,
    pub turret_rate_rad_s: f64,
    /// Perfect sensing's range.
    pub perfect_range_m: f64,
}

impl Sensing {
    /// How long one sweep over `sweep_rad` takes (0 for a fixed ring).
    pub fn sweep_s(&self) -> f64 {
        if self.sweep_rad > 0.0 && self.turret_rate_rad_s > 0.0 {
            self.sweep_rad / self.turret_rate_rad_s
        } else {
            0.0
        }
    }
}

/// `[activation]`: how long a formation robot stays awake and asleep, each drawn
/// uniformly in `[min, max]` from the robot's own stream of the run's seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Activation {
    pub awake_s: (f64, f64),
    pub asleep_s: (f64, f64),
}

/// The algorithm every agent runs, and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Algorithm {
    pub law: Law,
    /// Weight of the signum term (a speed).
    pub alpha_m_s: f64,
    /// Weight of the projection term (1/s); 1 for the principal law.
    pub beta_per_s: f64,
    /// Look-ahead distance `L` of the unicycle conversion.
    pub lookahead_m: f64,
    /// Law 3.2: radius of vision `R`.
    pub vision_radius_m: f64,
    /// Law 3.2: the distance `d_ij` kept between robots.
    pub safe_distance_m: f64,
    /// Optional boundary layer: `sgn(e)` becomes `e / width` for `|e| < width`. Off by default.
    pub boundary_layer_m: Option<f64>,
    /// Law 3.1: how the neighbour's position is read.
    pub zone_offset: ZoneOffset,
    /// Formation laws only: their parameters.
    pub formation: Option<Formation>,
}

/// How law (3.1) reads the neighbour's position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ZoneOffset {
    /// `sgn(x_j - (x_i + h_i))`, exactly as eq. (3.1) prints it.
    #[default]
    AsPrinted,
    /// `sgn((x_j + h_j) - (x_i + h_i))`: the offset points run law (2.11) and meet at
    /// the optimum; the robots hold the formation `-h_i` around it.
    OffsetPoints,
}

names!(ZoneOffset {
    AsPrinted => "as-printed",
    OffsetPoints => "offset-points",
});

/// One robot of the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotSpec {
    pub id: u32,
    pub start: Point2<f64>,
    pub start_heading_rad: f64,
    pub region: Region,
    /// Zone offset `h_i` (law 3.1); zero otherwise.
    pub offset: Vector2<f64>,
    /// The model's parameters with this robot's overrides applied.
    pub params: RobotParams,
}

/// The rectangular field; its walls are its edges.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Field {
    pub min: Point2<f64>,
    pub max: Point2<f64>,
}

/// Timing of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    pub mode: Mode,
    /// Simulated seconds to run.
    pub duration_s: f64,
    /// Realtime only: simulated seconds per wall-clock second.
    pub rate: f64,
    /// Agents compute a command this often (lockstep: one world step).
    pub control_period_s: f64,
    /// The world integrates physics at this rate (at least 500 Hz).
    pub physics_hz: f64,
    /// Lockstep: how long the world waits for a missing agent's command before stopping its robot.
    pub lockstep_timeout_s: f64,
    /// Lockstep: the law at step k uses the neighbours' poses of step k - this
    /// (0: `same-step`, synchronous as in a discrete-time simulation, the default for
    /// ideal robots; 1: `previous-step`, one control period of communication delay as
    /// over the lab's radio, and one wake-up less per step, the default for Creates).
    pub neighbour_lag_steps: u64,
}

/// The neighbour graph: `in_neighbours[i]` lists the robot ids robot `robots[i]` hears.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Graph {
    /// Directed edges (from, to): `to` hears `from`'s pose.
    pub edges: Vec<(u32, u32)>,
}

impl Graph {
    /// The ids whose poses robot `id` receives.
    pub fn in_neighbours(&self, id: u32) -> Vec<u32> {
        let mut v: Vec<u32> = self
            .edges
            .iter()
            .filter(|(_, to)| *to == id)
            .map(|(from, _)| *from)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}

/// A whole checked topology file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Topology {
    pub name: String,
    pub seed: u64,
    pub units: Unit,
    pub timing: Timing,
    pub field: Field,
    pub camera: CameraParams,
    pub algorithm: Algorithm,
    /// Sorted by id.
    pub robots: Vec<RobotSpec>,
    pub graph: Graph,
    /// How the supervisor restarts what ends.
    pub supervision: Supervision,
    /// How the processes use the shared-memory transport (`[ipc]`).
    pub ipc: Ipc,
    /// What the recorder writes (`[record]`).
    pub record: Record,
    /// Formation laws only: the sensor rings (`[sensing]`) and the random activation
    /// (`[activation]`).
    pub sensing: Option<Sensing>,
    pub activation: Option<Activation>,
    /// The driver's schedule (`[[driver]]`), in increasing time; empty: no driver.
    pub driver: Vec<DriverCommand>,
    /// Things that are legal but probably not what was meant.
    #[serde(skip)]
    pub warnings: Vec<String>,
}

/// What a `[[driver]]` command asks the swarm to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drive {
    /// Hold still where the robots are.
    Hold,
    /// The topology's own algorithm.
    Run,
    /// A line, with a line law.
    Line,
    /// A circle, with a circle law and its radius.
    Circle,
    /// Rendezvous, with new regions for some robots.
    Rendezvous,
}

names!(Drive {
    Line => "line",
    Circle => "circle",
    Rendezvous => "rendezvous",
    Hold => "hold",
    Run => "run",
});

/// One command of the driver's schedule, checked against the topology.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriverCommand {
    /// Simulated time it takes effect, seconds (after the start).
    pub at_s: f64,
    pub formation: Drive,
    /// Line and circle: the law (the topology's own when it is of the shape, else
    /// line-modified or circle-modified).
    pub law: Option<Law>,
    /// Circle: the radius (metres; `None`: the topology's own circle radius).
    pub radius_m: Option<f64>,
    /// Rendezvous: new regions, by robot id.
    pub regions: Vec<(u32, Region)>,
}

/// When the supervisor restarts a process that ended by itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Restart {
    /// Whatever the exit (but never once the run is ending).
    Always,
    /// After a non-zero exit or a death by signal; a clean exit stays down.
    OnFailure,
    /// Never by itself; a restart asked by hand still is.
    Never,
}

names!(Restart {
    Always => "always",
    OnFailure => "on-failure",
    Never => "never",
});

/// Delays before consecutive restarts of one process: `first` for the first one
/// after a stable period, `next` for the second, then `next * factor^(n-2)`, at
/// most `max`. A process that stayed up `reset_after` seconds starts over at `first`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Backoff {
    pub first_s: f64,
    pub next_s: f64,
    pub factor: f64,
    pub max_s: f64,
    pub reset_after_s: f64,
}

impl Backoff {
    /// The delay before restart number `n` (0-based) since the last stable period.
    pub fn delay_s(&self, n: u32) -> f64 {
        match n {
            0 => self.first_s,
            n => (self.next_s * self.factor.powi(n as i32 - 1)).min(self.max_s),
        }
    }
}

/// At most `max_restarts` automatic restarts of one process within `window_s`
/// seconds; one more and the process is given up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intensity {
    pub max_restarts: u32,
    pub window_s: f64,
}

/// What a given-up process does to the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GiveUp {
    /// The run goes on without it.
    Continue,
    /// The run ends (as a failure).
    EndRun,
}

names!(GiveUp {
    Continue => "continue",
    EndRun => "end-run",
});

/// One process's restart policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Policy {
    pub restart: Restart,
    pub backoff: Backoff,
    pub intensity: Intensity,
    pub on_give_up: GiveUp,
}

/// Every process's restart policy, resolved: built-in defaults, then `[supervision]`,
/// then `[supervision.world|camera|agents]`, then a robot's own `supervision`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Supervision {
    pub world: Policy,
    pub camera: Policy,
    pub recorder: Policy,
    /// Keyed by robot id; every robot has one.
    pub agents: std::collections::BTreeMap<u32, Policy>,
}

impl Supervision {
    /// The policy of `process`; `None` for an agent of a robot not in the topology.
    pub fn policy(&self, process: crate::process::Process) -> Option<&Policy> {
        use crate::process::Process;
        match process {
            Process::World => Some(&self.world),
            Process::Camera => Some(&self.camera),
            Process::Recorder => Some(&self.recorder),
            // A replay that fails is not started again from the beginning.
            Process::Replay => Some(&crate::topology::defaults::REPLAY_POLICY),
            // The driver only publishes: restarted like the camera, it publishes the
            // same schedule again (the agents take each command once).
            Process::Driver => Some(&crate::topology::defaults::DEFAULT_POLICY),
            Process::Agent(id) => self.agents.get(&id),
        }
    }
}

/// How a receiver waits for messages (`[ipc] wake`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WakeStrategy {
    /// Sleep in an iceoryx2 WaitSet until a publisher's notification: no CPU while
    /// waiting, a wake-up (a few microseconds, a context switch) per message.
    Waitset,
    /// Busy-poll the ports: the lowest latency, and a whole core per waiting process,
    /// which starves the machine when processes outnumber cores.
    Spin,
    /// Busy-poll up to `budget_s`, then sleep in the WaitSet.
    SpinThenWait {
        /// How long to poll before sleeping, 0 < budget <= 1 s.
        budget_s: f64,
    },
}

/// A [`WakeStrategy`] without its budget: what `[ipc] wake` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeKind {
    /// [`WakeStrategy::Waitset`].
    Waitset,
    /// [`WakeStrategy::Spin`].
    Spin,
    /// [`WakeStrategy::SpinThenWait`].
    SpinThenWait,
}

names!(WakeKind {
    Waitset => "waitset",
    Spin => "spin",
    SpinThenWait => "spin-then-wait",
});

impl WakeStrategy {
    /// The strategy without its budget.
    pub fn kind(self) -> WakeKind {
        match self {
            WakeStrategy::Waitset => WakeKind::Waitset,
            WakeStrategy::Spin => WakeKind::Spin,
            WakeStrategy::SpinThenWait { .. } => WakeKind::SpinThenWait,
        }
    }

    /// The strategy's name in the topology file.
    pub fn name(self) -> &'static str {
        self.kind().name()
    }
}

impl Serialize for WakeStrategy {
    /// As serde's derive would, kebab-case, with the names of [`WakeKind`].
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStructVariant;
        let kind = self.kind();
        match *self {
            WakeStrategy::SpinThenWait { budget_s } => {
                let mut v =
                    s.serialize_struct_variant("WakeStrategy", kind as u32, kind.name(), 1)?;
                v.serialize_field("budget_s", &budget_s)?;
                v.end()
            }
            _ => s.serialize_unit_variant("WakeStrategy", kind as u32, kind.name()),
        }
    }
}

/// The default spin budget of `spin-then-wait`: 50 us.
pub const DEFAULT_SPIN_BUDGET_S: f64 = 50e-6;

/// How the processes use the shared-memory transport.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ipc {
    /// How every waiting receiver waits.
    pub wake: WakeStrategy,
    /// Record each received message's latency in-band (default true).
    pub measure: bool,
}

/// What the recorder writes into `recording.mcap` (`[record]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Record {
    /// Whether the run has a recorder (default true; `supervisor run --no-record`).
    pub enabled: bool,
    /// Channels left out: names (`camera/frame`), `*` standing for one level
    /// (`robot/*/odometry`).
    pub exclude: Vec<String>,
    /// How large a chunk grows before it is closed (it is closed at least once a
    /// second whatever its size).
    pub chunk_bytes: u64,
}

/// The default chunk: 256 KiB, about a second of a 10-robot lockstep run.
pub const DEFAULT_CHUNK_BYTES: u64 = 256 * 1024;

impl Default for Record {
    fn default() -> Self {
        Record {
            enabled: true,
            exclude: Vec::new(),
            chunk_bytes: DEFAULT_CHUNK_BYTES,
        }
    }
}

impl Record {
    /// Whether `channel` is recorded.
    pub fn records(&self, channel: &str) -> bool {
        !self.exclude.iter().any(|p| channel_matches(p, channel))
    }
}

/// Whether `channel` matches `pattern`, level by level, `*` matching any one level.
pub fn channel_matches(pattern: &str, channel: &str) -> bool {
    let (mut p, mut c) = (pattern.split('/'), channel.split('/'));
    loop {
        match (p.next(), c.next()) {
            (None, None) => return true,
            (Some(a), Some(b)) if a == "*" || a == b => {}
            _ => return false,
        }
    }
}

impl Default for Ipc {
    /// `waitset`, measured: what a file without `[ipc]` gets.
    fn default() -> Self {
        Ipc {
            wake: WakeStrategy::Waitset,
            measure: true,
        }
    }
}

impl Topology {
    /// The robot with this id.
    pub fn robot(&self, id: u32) -> Option<&RobotSpec> {
        self.robots.iter().find(|r| r.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn json<T: Serialize>(v: T) -> String {
        serde_json::to_string(&v).unwrap()
    }

    /// JSON files (`summary.json`, the control socket's answers) spell values as the
    /// topology file does.
    #[test]
    fn serde_spells_values_by_their_names() {
        assert_eq!(json(Mode::Lockstep), r#""lockstep""#);
        assert_eq!(json(Unit::Mm), r#""mm""#);
        assert_eq!(json(RobotKind::Create), r#""create""#);
        assert_eq!(json(Law::ZoneOffset), r#""zone-offset""#);
        assert_eq!(json(ZoneOffset::OffsetPoints), r#""offset-points""#);
        assert_eq!(json(Restart::OnFailure), r#""on-failure""#);
        assert_eq!(json(GiveUp::EndRun), r#""end-run""#);
        assert_eq!(json(WakeStrategy::Spin), r#""spin""#);
        assert_eq!(
            json(WakeStrategy::SpinThenWait { budget_s: 0.5 }),
            r#"{"spin-then-wait":{"budget_s":0.5}}"#
        );
        assert_eq!(Law::ZoneOffset.to_string(), "zone-offset");
    }
}
