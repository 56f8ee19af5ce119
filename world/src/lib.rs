//! The world: the floor, the robots' bodies and motors, and their encoders.
//!
//! [`World`] holds every robot's true state and integrates it in fixed
//! substeps of `1 / physics_hz`. Each substep runs a pipeline of stages, each a
//! module with plain data in and out, named as physics engines name them:
//!
//! 1. **intake** ([`radio`] + command periods): commands that have come
//!    through the radio link take effect, a Create's only on its 15 ms command
//!    period boundaries;
//! 2. **drive** ([`drive`], [`encoder`]): wheel speeds approach their targets
//!    under the acceleration limit, the encoders count what the wheels turned,
//!    the body rolls along the exact arc of what the wheels gripped, and is
//!    kept inside the walls;
//! 3. **broad phase** ([`broad_phase`]): a counting sort of the robots into a
//!    uniform grid yields the candidate pairs;
//! 4. **narrow phase** ([`narrow_phase`]): exact disc tests turn candidates into
//!    a contact list (bodies within 10 cm of touching) and a near list (other
//!    pairs, for the closest approach). The lists hold until some robot has
//!    drifted a quarter of that margin, so stages 3 and 4 run every few dozen
//!    substeps, not every one (a Verlet list); and a rebuild that finds the
//!    same pairs (a jam's usual case) keeps the list and the solver's
//!    knowledge of it;
//! 5. **solver** ([`solver`]): projected Gauss-Seidel position projection,
//!    warm-started from each contact's last push, pushes overlapping bodies
//!    apart (half each) and back inside the walls. It visits only the
//!    contacts that a square-root-free check finds a visit would change by
//!    more than 0.2 mm, and the contacts of the bodies it then moved, until
//!    there are none: no overlap is left above 0.2 mm, far below the 1 mm
//!    allowed;
//! 6. **events** ([`events`]): which pairs touch, when a touch begins (counted
//!    once per touch: a gap within 0.5 mm begins it, past 2 mm ends it), the
//!    bumpers, the overlap left and the closest approach, exactly.
//!
//! Robot state is kept as a struct of arrays and every stage reuses its
//! buffers, so a substep allocates nothing. Ideal robots are points that move
//! exactly as commanded: no limits, no body, no radio, no noise; they take part
//! only in the closest approach.
//!
//! A **Nomad 200** (seed 000) has a synchronous drive: it translates along its
//! wheels' heading (the state's heading) and steers that heading, never
//! sideways, each motion under its own speed and acceleration limits
//! ([`Command::Synchro`]; the wheel arrays hold its speed and steering rate).
//! It takes commands on its command-period boundaries as a Create does, is a
//! disc in every contact, and integrates its own encoders onboard: its
//! odometry is a pose in its own start frame, with translation noise
//! ([`SensorReading::odom`]). Under `[sensing]` (formation laws) the world also
//! casts every robot's rings or its perfect sensor when asked ([`sensing`]),
//! and scores the agents' perceptions against the truth ([`perception`]).
//!
//! Cost (`cargo run --release -p world --bin world-bench`, one core of a busy
//! 2-core Xeon VM): 10 000 Creates packed and pushing into a jam, a substep
//! 0.65 to 0.68 ms median, 0.72 to 0.80 ms mean, 1.4 ms at the 99th
//! percentile (the one substep in 43 that rebuilds the contact list); 1 000,
//! 57 us median. Of the 10 000's substep the solver takes about half, the
//! drive a fifth and the events a sixth.
//!
//! All randomness comes from [`swarm::rng::Stream`]s keyed by the seed and the
//! robot's id (`"radio/<id>"`, `"encoder/<id>"`, `"slip/<id>"`, `"range/<id>"`), one per robot
//! per use, so two worlds built alike give bit-for-bit the same run.
//!
//! A world that replaces a dead one is built by [`World::resume`] from the
//! last state the dead one published ([`resume`] says what carries over and
//! what is lost); [`World::truth`] and [`World::snapshot`] give that state.
//!
//! ```
//! use nalgebra::{Point2, Vector2};
//! use swarm::geometry::Region;
//! use swarm::topology::{Field, RadioParams, RobotKind, RobotParams, RobotSpec};
//! use world::{Command, World};
//!
//! let params = RobotParams {
//!     kind: RobotKind::Ideal,
//!     body_radius_m: 0.0,
//!     wheel_base_m: 0.235,
//!     max_wheel_speed_m_s: 0.5,
//!     max_wheel_accel_m_s2: 1.0,
//!     command_period_s: 0.015,
//!     counts_per_rev: 508.8,
//!     wheel_diameter_m: 0.072,
//!     encoder_noise: 0.0,
//!     wheel_slip: 0.0,
//!     bump_ignore_s: 0.0,
//!     radio: RadioParams { delay_s: 0.0, jitter_s: 0.0, loss: 0.0 },
//!     steer: Default::default(),
//! };
//! let robot = RobotSpec {
//!     id: 1,
//!     start: Point2::new(1.0, 1.0),
//!     start_heading_rad: 0.0,
//!     region: Region::Circle { center: Point2::new(2.0, 2.0), radius: 0.5 },
//!     offset: Vector2::zeros(),
//!     params,
//! };
//! let field = Field { min: Point2::new(0.0, 0.0), max: Point2::new(4.0, 4.0) };
//! let mut world = World::new(7, &field, &[robot], 1000.0);
//! world.command(0, Command::Velocity { v: Vector2::new(0.1, 0.0) });
//! world.advance(2.0);
//! let state = world.state(0).unwrap();
//! assert!((state.pose.translation.x - 1.2).abs() < 1e-12);
//! ```

#![warn(missing_docs)]

pub mod broad_phase;
pub mod cpu;
pub mod drive;
pub mod encoder;
pub mod events;
pub mod narrow_phase;
pub mod outcome;
pub mod perception;
pub mod radio;
pub mod range;
pub mod resume;
pub mod sensing;
pub mod solver;

use nalgebra::{Isometry2, UnitComplex, Vector2};
use swarm::rng::Stream;
use swarm::topology::{Field, RobotKind, RobotSpec};

use broad_phase::Grid;
use narrow_phase::{Contacts, Walls, SKIN_M};
use radio::Radio;
use solver::{Bodies, Constraints, Solver};

/// The lowest physics rate the world runs at: the topology's lower limit, which the
/// checker enforces (a world built by hand is raised to it).
pub use swarm::topology::MIN_PHYSICS_HZ;
/// Slack for comparing times built from whole substeps.
const TIME_EPS_S: f64 = 1e-9;

/// What an agent asks of its robot. Non-finite numbers are read as 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Wheel surface speeds. A Create saturates each to `+- max_wheel_speed`; an
    /// ideal robot moves as the unicycle `v = (l + r) / 2`, `omega = (r - l) / wheel_base`,
    /// and a Nomad translates and steers at that `v` and `omega` (under its limits).
    Wheels {
        /// Left wheel speed.
        left_m_s: f64,
        /// Right wheel speed.
        right_m_s: f64,
    },
    /// A velocity in the world frame. An ideal robot moves exactly so (`x' = u`)
    /// and keeps its heading. A Create cannot: it drives straight at the
    /// component of `v` along its heading when it takes the command; so does a
    /// Nomad (without steering).
    Velocity {
        /// The velocity.
        v: Vector2<f64>,
    },
    /// Synchronous drive (the Nomad 200): translate at `speed_m_s` along the
    /// wheels' heading while steering them at `steer_rad_s`, each saturated and
    /// rate-limited apart. A Create or an ideal robot drives the unicycle it asks
    /// for: wheels `speed -+ steer * wheel_base / 2`.
    Synchro {
        /// Translation speed along the heading (signed).
        speed_m_s: f64,
        /// Steering rate of the wheels (and so of the heading).
        steer_rad_s: f64,
    },
    /// Wheels to zero (a Create under its acceleration limit).
    Stop,
}

impl Command {
    /// A wheel command as it came on `robot/{id}/cmd`; `None` when malformed (a
    /// kind this world does not know, a number that is not finite).
    pub fn from_wire(c: &swarm::msg::WheelCmd) -> Option<Command> {
        use swarm::msg::CmdKind;
        let finite = [
            c.left_m_s,
            c.right_m_s,
            c.vx_m_s,
            c.vy_m_s,
            c.speed_m_s,
            c.steer_rad_s,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite {
            return None;
        }
        match c.kind() {
            Ok(CmdKind::Stop) => Some(Command::Stop),
            Ok(CmdKind::Wheels) => Some(Command::Wheels {
                left_m_s: c.left_m_s,
                right_m_s: c.right_m_s,
            }),
            Ok(CmdKind::Velocity) => Some(Command::Velocity {
                v: Vector2::new(c.vx_m_s, c.vy_m_s),
            }),
            Ok(CmdKind::Synchro) => Some(Command::Synchro {
                speed_m_s: c.speed_m_s,
                steer_rad_s: c.steer_rad_s,
            }),
            Err(_unknown) => None,
        }
    }

    fn sanitised(self) -> Command {
        let f = |x: f64| if x.is_finite() { x } else { 0.0 };
        match self {
            Command::Wheels {
                left_m_s,
                right_m_s,
            } => Command::Wheels {
                left_m_s: f(left_m_s),
                right_m_s: f(right_m_s),
            },
            Command::Velocity { v } => Command::Velocity {
                v: Vector2::new(f(v.x), f(v.y)),
            },
            Command::Synchro {
                speed_m_s,
                steer_rad_s,
            } => Command::Synchro {
                speed_m_s: f(speed_m_s),
                steer_rad_s: f(steer_rad_s),
            },
            Command::Stop => Command::Stop,
        }
    }
}

/// What a robot's own sensors report (the process sends it out as
/// [`swarm::msg::Odometry`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorReading {
    /// Left encoder, a wrapping 16-bit counter like the Create's.
    pub left_counts: u16,
    /// Right encoder.
    pub right_counts: u16,
    /// Set while the robot touches another robot or a wall.
    pub bumper: bool,
    /// The robot's own odometry pose. For an ideal robot its true pose; for a
    /// Create the identity (the agent integrates the noisy counts itself); for a
    /// Nomad its onboard dead reckoning, in its own start frame (origin where it
    /// started, x along its starting heading). A Nomad's counts are 0.
    pub odom: Isometry2<f64>,
}

impl SensorReading {
    /// As `robot/{id}/odometry` carries it, under `header`.
    pub fn to_wire(&self, header: swarm::msg::Header) -> swarm::msg::Odometry {
        swarm::msg::Odometry {
            header,
            left_counts: self.left_counts,
            right_counts: self.right_counts,
            bumper: u32::from(self.bumper),
            odom_x_m: self.odom.translation.vector.x,
            odom_y_m: self.odom.translation.vector.y,
            odom_heading_rad: self.odom.rotation.angle(),
        }
    }
}

/// A robot's true state, as the camera and the recorder see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// The robot's id.
    pub id: u32,
    /// Position and heading.
    pub pose: Isometry2<f64>,
    /// Speed along the heading (signed).
    pub v_m_s: f64,
    /// Turn rate.
    pub omega_rad_s: f64,
    /// World-frame velocity. For a Create, its displacement over the last
    /// substep divided by the substep: contacts have taken away what pushed
    /// into them. For an ideal robot, exactly the commanded motion.
    pub velocity_m_s: Vector2<f64>,
}

/// Figures about the last substep, for benchmarks and diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Body pairs in the contact list the solver works through.
    pub contact_pairs: usize,
    /// Whether the broad and narrow phase rebuilt the contact list.
    pub rebuilt: bool,
    /// Robot-robot pairs touching after the substep.
    pub touching_pairs: usize,
    /// Robot-wall touches after the substep.
    pub wall_touches: usize,
    /// Passes the solver made (each checks some contacts, most also visit).
    pub solver_passes: u32,
    /// Contacts the solver visited, over all its passes.
    pub solver_visits: usize,
    /// Contacts the solver checked (without a square root) for needing a
    /// visit, over all its passes.
    pub solver_checks: usize,
    /// Touches that began.
    pub began: u64,
    /// The largest overlap left after the substep.
    pub overlap_m: f64,
}

/// One robot's constants, sanitised.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Model {
    ideal: bool,
    /// A synchronous drive (the Nomad 200). Its wheel arrays hold its translation
    /// speed (`wheel_l`, target `target_l`) and its steering rate (`wheel_r`,
    /// target `target_r`); `rolled_l` the distance its encoder counted this period.
    synchro: bool,
    /// Synchronous drive: the steering rate's limit, and its largest change in one
    /// substep (infinite: no acceleration limit).
    max_steer_rate_rad_s: f64,
    max_steer_delta_rad_s: f64,
    /// Body radius (0 for an ideal robot): the drive's wall clamp reads it
    /// here, not from a per-robot array.
    radius_m: f64,
    /// 1 / wheel base (0 for none: it cannot turn).
    inv_wheel_base_per_m: f64,
    max_wheel_speed_m_s: f64,
    /// Largest wheel speed change in one substep.
    max_wheel_delta_m_s: f64,
    /// 0: takes a command at every substep.
    command_period_s: f64,
    counts_per_m: f64,
    encoder_noise: f64,
    wheel_slip: f64,
    bump_ignore_s: f64,
}

fn non_negative(x: f64) -> f64 {
    if x.is_finite() {
        x.max(0.0)
    } else {
        0.0
    }
}

/// The floor and everything on it. See the crate documentation.
#[derive(Debug, Clone)]
pub struct World {
    /// The run's seed (the sensors' streams are keyed when sensing is set).
    seed: u64,
    hz: f64,
    h: f64,
    steps: u64,
    /// Substeps owed by `advance` but not yet run (fractional).
    owed_steps: f64,
    walls: Walls,
    /// The distinct models (usually one or two), and each robot's: a small
    /// table stays in cache where a copy per robot would be streamed every substep.
    models: Vec<Model>,
    model_of: Vec<u32>,
    ids: Vec<u32>,
    body: Vec<bool>,
    radius: Vec<f64>,
    // True pose: position and heading (cos, sin); position at the substep's start.
    x: Vec<f64>,
    y: Vec<f64>,
    c: Vec<f64>,
    s: Vec<f64>,
    px: Vec<f64>,
    py: Vec<f64>,
    // Wheels: actual speeds and targets (Creates), the held command (ideal).
    wheel_l: Vec<f64>,
    wheel_r: Vec<f64>,
    target_l: Vec<f64>,
    target_r: Vec<f64>,
    ideal_cmd: Vec<Command>,
    // Encoders: unwrapped counts, distance rolled this period, slip this period.
    counts_l: Vec<f64>,
    counts_r: Vec<f64>,
    rolled_l: Vec<f64>,
    rolled_r: Vec<f64>,
    slip_l: Vec<f64>,
    slip_r: Vec<f64>,
    /// Synchronous drives' onboard odometry: the dead-reckoned position in the
    /// world frame (its heading is the true one: nothing but the steering turns
    /// the wheels), and the world pose of the odometry frame's origin (the start
    /// pose); the odometry pose is `origin^-1 * (dead reckoned, heading)`.
    dead_x: Vec<f64>,
    dead_y: Vec<f64>,
    odom_origin: Vec<Isometry2<f64>>,
    /// The rings and the perfect sensors (formation laws), and the agents'
    /// perception figures.
    sensors: Option<Box<sensing::Sensors>>,
    perception: perception::Perception,
    /// Per model: the index of its next command-period boundary (all its
    /// Creates share them: they start together and count time, not steps),
    /// and whether this substep is on one.
    next_boundary: Vec<u64>,
    on_boundary: Vec<bool>,
    ignore_until_s: Vec<f64>,
    bumper: Vec<bool>,
    bumper_before: Vec<bool>,
    radios: Vec<Radio>,
    /// Each radio's [`Radio::next_arrival`], so that a command-period
    /// boundary need not look into the radios with nothing due.
    next_arrival: Vec<f64>,
    encoder_rng: Vec<Stream>,
    slip_rng: Vec<Stream>,
    // Pipeline stages and their buffers.
    grid: Grid,
    list: Contacts,
    /// Positions when the contact list was built, and whether it must be again.
    anchor_x: Vec<f64>,
    anchor_y: Vec<f64>,
    rebuild: bool,
    /// Largest squared drift from the anchors after the last drive stage
    /// (0 right after a rebuild).
    drift2: f64,
    solver: Solver,
    touches: events::Touches,
    // Run totals.
    contacts: u64,
    min_separation2: f64,
    max_overlap_m: f64,
    stats: StepStats,
    /// How many times the world was restarted before this one (0: never).
    restarts: u32,
}

impl World {
    /// A world with `robots` at their start poses, at rest, integrating at
    /// `physics_hz` (raised to [`MIN_PHYSICS_HZ`] if lower; NaN gives 1000 Hz).
    ///
    /// Robot parameters are clamped, not rejected: negative or non-finite
    /// lengths, speeds, periods and noise become 0, except that a non-positive
    /// or non-finite acceleration limit means no limit and a speed limit of 0
    /// (or less) stops the wheels. The walls are the edges of `field`
    /// (reversed bounds swapped; a non-finite bound is no wall).
    pub fn new(seed: u64, field: &Field, robots: &[RobotSpec], physics_hz: f64) -> World {
        World::keyed(seed, field, robots, physics_hz, 0)
    }

    /// [`new`](Self::new) drawing from the streams of restart `restart` (0:
    /// the first world of the run, whose streams carry no restart mark).
    fn keyed(
        seed: u64,
        field: &Field,
        robots: &[RobotSpec],
        physics_hz: f64,
        restart: u32,
    ) -> World {
        let hz = if physics_hz.is_nan() {
            1000.0
        } else {
            physics_hz.clamp(MIN_PHYSICS_HZ, 1e9)
        };
        let h = 1.0 / hz;
        let n = robots.len();
        let per_robot: Vec<Model> = robots
            .iter()
            .map(|r| {
                let p = &r.params;
                let accel = p.max_wheel_accel_m_s2;
                let ideal = p.kind == RobotKind::Ideal;
                let synchro = p.kind == RobotKind::Nomad200;
                let steer_accel = p.steer.max_accel_rad_s2;
                Model {
                    ideal,
                    synchro,
                    max_steer_rate_rad_s: non_negative(p.steer.max_rate_rad_s),
                    max_steer_delta_rad_s: if steer_accel.is_finite() && steer_accel > 0.0 {
                        steer_accel * h
                    } else {
                        f64::INFINITY
                    },
                    radius_m: if ideal {
                        0.0
                    } else {
                        non_negative(p.body_radius_m)
                    },
                    inv_wheel_base_per_m: {
                        let b = non_negative(p.wheel_base_m);
                        if b > 0.0 {
                            1.0 / b
                        } else {
                            0.0
                        }
                    },
                    max_wheel_speed_m_s: non_negative(p.max_wheel_speed_m_s),
                    max_wheel_delta_m_s: if accel.is_finite() && accel > 0.0 {
                        accel * h
                    } else {
                        f64::INFINITY
                    },
                    command_period_s: non_negative(p.command_period_s),
                    counts_per_m: encoder::counts_per_m(p.counts_per_rev, p.wheel_diameter_m),
                    encoder_noise: non_negative(p.encoder_noise),
                    wheel_slip: non_negative(p.wheel_slip).min(1.0),
                    bump_ignore_s: non_negative(p.bump_ignore_s),
                }
            })
            .collect();
        let (models, model_of) = distinct(&per_robot);
        let body: Vec<bool> = per_robot.iter().map(|m| !m.ideal).collect();
        let radius: Vec<f64> = per_robot.iter().map(|m| m.radius_m).collect();
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let x: Vec<f64> = robots.iter().map(|r| finite(r.start.x)).collect();
        let y: Vec<f64> = robots.iter().map(|r| finite(r.start.y)).collect();
        let heading: Vec<(f64, f64)> = robots
            .iter()
            .map(|r| {
                let (s, c) = finite(r.start_heading_rad).sin_cos();
                (c, s)
            })
            .collect();
        let walls = Walls::new(field);
        let max_radius = radius.iter().copied().fold(0.0, f64::max);
        let (grid_min, grid_max) = grid_extent(&walls, &x, &y);
        let grid = Grid::new(grid_min, grid_max, 2.0 * max_radius + SKIN_M, n);
        let stream =
            |use_: &str, id: u32| Stream::new(seed, "world", &stream_name(use_, id, restart));
        let zeros = vec![0.0; n];
        let odom_origin = (0..n)
            .map(|i| {
                Isometry2::from_parts(
                    Vector2::new(x[i], y[i]).into(),
                    UnitComplex::from_cos_sin_unchecked(heading[i].0, heading[i].1),
                )
            })
            .collect();
        World {
            seed,
            hz,
            h,
            steps: 0,
            owed_steps: 0.0,
            walls,
            ids: robots.iter().map(|r| r.id).collect(),
            body,
            radius,
            px: x.clone(),
            py: y.clone(),
            dead_x: x.clone(),
            dead_y: y.clone(),
            x,
            y,
            c: heading.iter().map(|h| h.0).collect(),
            s: heading.iter().map(|h| h.1).collect(),
            wheel_l: zeros.clone(),
            wheel_r: zeros.clone(),
            target_l: zeros.clone(),
            target_r: zeros.clone(),
            ideal_cmd: vec![Command::Stop; n],
            counts_l: zeros.clone(),
            counts_r: zeros.clone(),
            rolled_l: zeros.clone(),
            rolled_r: zeros.clone(),
            slip_l: zeros.clone(),
            slip_r: zeros,
            odom_origin,
            sensors: None,
            perception: perception::Perception::new(n),
            next_boundary: vec![0; models.len()],
            on_boundary: vec![false; models.len()],
            ignore_until_s: vec![f64::NEG_INFINITY; n],
            bumper: vec![false; n],
            bumper_before: vec![false; n],
            next_arrival: vec![f64::INFINITY; n],
            radios: robots
                .iter()
                .map(|r| Radio::new(&r.params.radio, stream("radio", r.id)))
                .collect(),
            encoder_rng: robots.iter().map(|r| stream("encoder", r.id)).collect(),
            slip_rng: robots.iter().map(|r| stream("slip", r.id)).collect(),
            models,
            model_of,
            drift2: 0.0,
            grid,
            list: Contacts::new(n),
            anchor_x: vec![0.0; n],
            anchor_y: vec![0.0; n],
            rebuild: true,
            solver: Solver::default(),
            touches: events::Touches::new(n),
            contacts: 0,
            min_separation2: f64::INFINITY,
            max_overlap_m: 0.0,
            stats: StepStats::default(),
            restarts: restart,
        }
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are no robots.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The index of the robot with this id.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.ids.iter().position(|&i| i == id)
    }

    /// The physics rate in use.
    pub fn physics_hz(&self) -> f64 {
        self.hz
    }

    /// Sends `cmd` to robot `index` at the current time. A Create's command goes
    /// through its radio link (maybe lost, else delayed) and takes effect on its
    /// first command-period boundary after arrival, the latest arrived command
    /// winning; an ideal robot's takes effect at once. An index past the end is
    /// ignored.
    pub fn command(&mut self, index: usize, cmd: Command) {
        if index >= self.len() {
            return;
        }
        let cmd = cmd.sanitised();
        let m = *self.model(index);
        if m.ideal {
            // Held as the wheels it amounts to, which the drive knows.
            self.ideal_cmd[index] = match cmd {
                Command::Synchro {
                    speed_m_s,
                    steer_rad_s,
                } => {
                    let (left_m_s, right_m_s) = unicycle_wheels(&m, speed_m_s, steer_rad_s);
                    Command::Wheels {
                        left_m_s,
                        right_m_s,
                    }
                }
                other => other,
            };
        } else {
            let now = self.time_s();
            self.radios[index].send(now, cmd);
            self.next_arrival[index] = self.radios[index].next_arrival();
        }
    }

    /// The world itself stops robot `index` (no agent drives it): the wheels
    /// go to zero under the acceleration limit, whatever is in flight is
    /// dropped. A later [`command`](Self::command) drives it again. An index
    /// past the end is ignored.
    pub fn stop(&mut self, index: usize) {
        if index >= self.len() {
            return;
        }
        self.ideal_cmd[index] = Command::Stop;
        self.radios[index].clear();
        self.next_arrival[index] = f64::INFINITY;
        self.target_l[index] = 0.0;
        self.target_r[index] = 0.0;
    }

    /// Puts robot `index` at `pose` (to restore a saved state), keeping its
    /// wheel speeds. A body is pushed out of walls and other bodies at the next
    /// substep. A non-finite pose or an index past the end is ignored.
    pub fn set_pose(&mut self, index: usize, pose: Isometry2<f64>) {
        let t = pose.translation.vector;
        let (c, s) = (pose.rotation.cos_angle(), pose.rotation.sin_angle());
        if index >= self.len()
            || !(t.x.is_finite() && t.y.is_finite() && c.is_finite() && s.is_finite())
        {
            return;
        }
        self.x[index] = t.x;
        self.y[index] = t.y;
        self.px[index] = t.x;
        self.py[index] = t.y;

        let norm = c.hypot(s);
        (self.c[index], self.s[index]) = if norm > 0.0 {
            (c / norm, s / norm)
        } else {
            (1.0, 0.0)
        };
        self.rebuild = true;
        if let Some(s) = self.sensors.as_deref_mut() {
            s.moved();
        }
    }

    /// Integrates `dt_s` of time in whole substeps; the fraction of a substep
    /// left over is carried to the next call, so any `dt_s` may be passed and a
    /// multiple of the substep advances exactly that many. Non-positive or
    /// non-finite `dt_s` does nothing.
    pub fn advance(&mut self, dt_s: f64) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        if self.sensors.is_some() {
            // The truth as it was published (the process publishes between
            // advances), for the agents' perceptions of it that come in later.
            let t_ns = swarm::time::s_to_ns(self.time_s());
            self.perception
                .remember(t_ns, &self.x, &self.y, &self.c, &self.s);
        }
        self.owed_steps += dt_s * self.hz;
        let whole = (self.owed_steps + 1e-9).floor();
        self.owed_steps -= whole;
        if self.owed_steps < 1e-9 {
            self.owed_steps = 0.0;
        }
        for _ in 0..whole as u64 {
            self.substep();
        }
    }

    /// Simulated time: the number of substeps run times the substep.
    pub fn time_s(&self) -> f64 {
        self.steps as f64 / self.hz
    }

    /// Every robot's true state after the last substep, in the order given to
    /// [`new`](Self::new). Computed as iterated, so that a caller stepping
    /// faster than it publishes pays for states only when it publishes.
    pub fn poses(&self) -> impl ExactSizeIterator<Item = RobotState> + '_ {
        (0..self.len()).map(|i| self.state_of(i))
    }

    /// Robot `index`'s true state, or `None` past the end.
    pub fn state(&self, index: usize) -> Option<RobotState> {
        (index < self.len()).then(|| self.state_of(index))
    }

    /// What robot `index`'s own sensors report, or `None` past the end.
    pub fn odometry(&self, index: usize) -> Option<SensorReading> {
        if index >= self.len() {
            return None;
        }
        Some(SensorReading {
            left_counts: encoder::reading(self.counts_l[index]),
            right_counts: encoder::reading(self.counts_r[index]),
            // (A Nomad's counts stay 0: it reports its pose.)
            bumper: self.bumper[index],
            odom: if self.model(index).ideal {
                self.pose(index)
            } else if self.model(index).synchro {
                let dead = Isometry2::from_parts(
                    Vector2::new(self.dead_x[index], self.dead_y[index]).into(),
                    UnitComplex::from_cos_sin_unchecked(self.c[index], self.s[index]),
                );
                self.odom_origin[index].inv_mul(&dead)
            } else {
                Isometry2::identity()
            },
        })
    }

    /// Touches begun so far: a robot pair or a robot and a wall coming into
    /// contact counts once, however long it lasts.
    pub fn contacts(&self) -> u64 {
        self.contacts
    }

    /// The smallest centre distance between two robots at any substep so far
    /// (ideal robots included; infinite with fewer than two robots).
    pub fn min_separation_m(&self) -> f64 {
        self.min_separation2.sqrt()
    }

    /// The largest overlap of two bodies, or of a body and a wall, left after
    /// the solver at any substep so far (0 if none).
    pub fn max_overlap_m(&self) -> f64 {
        self.max_overlap_m
    }

    /// Figures about the last substep.
    pub fn last_step(&self) -> StepStats {
        self.stats
    }

    #[inline]
    fn model(&self, i: usize) -> &Model {
        &self.models[self.model_of[i] as usize]
    }

    fn pose(&self, i: usize) -> Isometry2<f64> {
        Isometry2::from_parts(
            Vector2::new(self.x[i], self.y[i]).into(),
            UnitComplex::from_cos_sin_unchecked(self.c[i], self.s[i]),
        )
    }

    fn state_of(&self, i: usize) -> RobotState {
        let heading = Vector2::new(self.c[i], self.s[i]);
        let velocity = match (self.model(i).ideal, self.ideal_cmd[i]) {
            (true, Command::Velocity { v }) => v,
            (true, Command::Wheels { .. }) => heading * self.ideal_speed(i),
            // (Synchro is held as wheels, see `command`.)
            (true, Command::Stop | Command::Synchro { .. }) => Vector2::zeros(),
            (false, _) => Vector2::new(self.x[i] - self.px[i], self.y[i] - self.py[i]) * self.hz,
        };
        RobotState {
            id: self.ids[i],
            pose: self.pose(i),
            v_m_s: velocity.dot(&heading),
            omega_rad_s: self.omega(i),
            velocity_m_s: velocity,
        }
    }

    /// Robot `i`'s turn rate over the last substep, from its wheels as the
    /// drive left them (exactly what the drive turned it by).
    fn omega(&self, i: usize) -> f64 {
        // An ideal robot driven by velocity had its wheels zeroed: 0.
        let m = self.model(i);
        if m.synchro {
            return self.wheel_r[i];
        }
        let (_, _, ground_l, ground_r) = self.wheel_travel(i, m);
        (ground_r - ground_l) * m.inv_wheel_base_per_m * self.hz
    }

    fn ideal_speed(&self, i: usize) -> f64 {
        0.5 * (self.wheel_l[i] + self.wheel_r[i])
    }

    /// One substep through the whole pipeline.
    fn substep(&mut self) {
        let t = self.time_s();

        self.intake(t);
        self.drive();
        // Broad and narrow phase only when the contact list may have gone stale.
        let rebuilt = self.rebuild || self.drift2 > (0.25 * SKIN_M).powi(2);
        if rebuilt {
            self.grid.build(&self.x, &self.y, &self.radius, &self.body);
            if self.list.rebuild(&self.grid, &self.walls, &self.radius) {
                self.solver.forget();
            }
            self.anchor_x.copy_from_slice(&self.x);
            self.anchor_y.copy_from_slice(&self.y);
            self.rebuild = false;
            self.drift2 = 0.0;
        }
        let mut bodies = Bodies {
            x: &mut self.x,
            y: &mut self.y,
            radius: &self.radius,
            walled: &self.list.walled,
        };
        let mut constraints = Constraints {
            pairs: &self.list.pairs,
            reach: &self.list.reach,
            push: &mut self.list.push,
            max_degree: self.list.max_degree,
        };
        self.solver
            .solve(&mut bodies, &mut constraints, &self.walls);
        self.events(t + self.h, rebuilt);
        self.steps += 1;
    }

    /// Intake: each Create on a command-period boundary draws its encoder noise
    /// for the period that ended and its slip for the one starting, and takes
    /// the latest command that has arrived (unless a bump has it ignoring).
    fn intake(&mut self, t: f64) {
        let mut any = false;
        for (k, m) in self.models.iter().enumerate() {
            let boundary = self.next_boundary[k] as f64 * m.command_period_s;
            let on = !m.ideal && t + TIME_EPS_S >= boundary;
            self.on_boundary[k] = on;
            if on {
                self.next_boundary[k] = if m.command_period_s > 0.0 {
                    ((t + TIME_EPS_S) / m.command_period_s).floor() as u64 + 1
                } else {
                    0
                };
            }
            any |= on;
        }
        if !any {
            // Most substeps of a 15 ms period: no robot to look at.
            return;
        }
        for i in 0..self.len() {
            let k = self.model_of[i] as usize;
            if !self.on_boundary[k] {
                continue;
            }
            let m = self.models[k];
            let enc = &mut self.encoder_rng[i];
            if m.synchro {
                // The translation encoder's error over the period, along the heading.
                let d = encoder::noise_m(enc, m.encoder_noise, self.rolled_l[i]);
                self.dead_x[i] += d * self.c[i];
                self.dead_y[i] += d * self.s[i];
            } else {
                self.counts_l[i] +=
                    encoder::noise_m(enc, m.encoder_noise, self.rolled_l[i]) * m.counts_per_m;
                self.counts_r[i] +=
                    encoder::noise_m(enc, m.encoder_noise, self.rolled_r[i]) * m.counts_per_m;
            }
            self.rolled_l[i] = 0.0;
            self.rolled_r[i] = 0.0;
            let slip = &mut self.slip_rng[i];
            self.slip_l[i] = encoder::slip_draw(slip, m.wheel_slip);
            self.slip_r[i] = encoder::slip_draw(slip, m.wheel_slip);
            if self.next_arrival[i] > t + TIME_EPS_S {
                continue;
            }
            let Some(cmd) = self.radios[i].take_latest(t) else {
                continue;
            };
            self.next_arrival[i] = self.radios[i].next_arrival();
            if t < self.ignore_until_s[i] {
                continue;
            }
            (self.target_l[i], self.target_r[i]) = targets(&m, cmd, self.c[i], self.s[i]);
        }
    }

    /// How far robot `i`'s wheels rolled over the last substep, and how far
    /// they took it over the ground, from its wheel speeds as the drive set
    /// them: see [`wheel_travel`].
    fn wheel_travel(&self, i: usize, m: &Model) -> (f64, f64, f64, f64) {
        wheel_travel(
            self.wheel_l[i],
            self.wheel_r[i],
            self.slip_l[i],
            self.slip_r[i],
            self.h,
            m.ideal,
        )
    }

    /// Drive: wheels, encoders, slip and the arc, then the walls. Also finds
    /// how far the robots have drifted since the contact list was built.
    ///
    /// The positions the substep starts from become the previous ones by a
    /// swap of the buffers, not a copy: the drive writes every robot's new
    /// position. This and the turn rate worked out when asked for (not
    /// stored) spare three of the arrays it streams through. The arrays are
    /// cut to the robot count first, so that indexing them needs no bounds
    /// checks.
    fn drive(&mut self) {
        let h = self.h;
        let n = self.len();
        std::mem::swap(&mut self.x, &mut self.px);
        std::mem::swap(&mut self.y, &mut self.py);
        let (x, y, px, py) = (
            &mut self.x[..n],
            &mut self.y[..n],
            &self.px[..n],
            &self.py[..n],
        );
        let (c, s) = (&mut self.c[..n], &mut self.s[..n]);
        let (wheel_l, wheel_r) = (&mut self.wheel_l[..n], &mut self.wheel_r[..n]);
        let (target_l, target_r) = (&self.target_l[..n], &self.target_r[..n]);
        let (slip_l, slip_r) = (&self.slip_l[..n], &self.slip_r[..n]);
        let (counts_l, counts_r) = (&mut self.counts_l[..n], &mut self.counts_r[..n]);
        let (rolled_l, rolled_r) = (&mut self.rolled_l[..n], &mut self.rolled_r[..n]);
        let (anchor_x, anchor_y) = (&self.anchor_x[..n], &self.anchor_y[..n]);
        let (model_of, ideal_cmd) = (&self.model_of[..n], &self.ideal_cmd[..n]);
        let (dead_x, dead_y) = (&mut self.dead_x[..n], &mut self.dead_y[..n]);
        let mut drift2 = 0.0f64;
        for i in 0..n {
            let m = &self.models[model_of[i] as usize];
            let (x0, y0) = (px[i], py[i]);
            if m.synchro {
                // Translation and steering, each under its own limits; the body
                // rolls the arc of constant speed and steering rate, always along
                // its heading.
                let v = drive::approach(wheel_l[i], target_l[i], m.max_wheel_delta_m_s);
                let w = drive::approach(wheel_r[i], target_r[i], m.max_steer_delta_rad_s);
                (wheel_l[i], wheel_r[i]) = (v, w);
                let (rolled, turn) = (v * h, w * h);
                rolled_l[i] += rolled.abs();
                // The odometer integrates what the encoder counted along the same
                // arc; the body what the wheels gripped.
                let (dx, dy, _, _) =
                    drive::arc_step(dead_x[i], dead_y[i], c[i], s[i], rolled, turn);
                (dead_x[i], dead_y[i]) = (dx, dy);
                let (nx, ny, nc, ns) =
                    drive::arc_step(x0, y0, c[i], s[i], rolled * (1.0 - slip_l[i]), turn);
                (c[i], s[i]) = (nc, ns);
                let (nx, ny) = self.walls.clamp(nx, ny, m.radius_m);
                (x[i], y[i]) = (nx, ny);
                let (ex, ey) = (nx - anchor_x[i], ny - anchor_y[i]);
                drift2 = drift2.max(ex * ex + ey * ey);
                continue;
            }
            if m.ideal {
                match ideal_cmd[i] {
                    Command::Velocity { v } => {
                        x[i] = x0 + v.x * h;
                        y[i] = y0 + v.y * h;
                        wheel_l[i] = 0.0;
                        wheel_r[i] = 0.0;
                        let (dx, dy) = (x[i] - anchor_x[i], y[i] - anchor_y[i]);
                        drift2 = drift2.max(dx * dx + dy * dy);
                        continue;
                    }
                    Command::Wheels {
                        left_m_s,
                        right_m_s,
                    } => {
                        wheel_l[i] = left_m_s;
                        wheel_r[i] = right_m_s;
                    }
                    // (Synchro is held as wheels, see `command`.)
                    Command::Stop | Command::Synchro { .. } => {
                        wheel_l[i] = 0.0;
                        wheel_r[i] = 0.0;
                    }
                }
            } else {
                wheel_l[i] = drive::approach(wheel_l[i], target_l[i], m.max_wheel_delta_m_s);
                wheel_r[i] = drive::approach(wheel_r[i], target_r[i], m.max_wheel_delta_m_s);
            }
            let (l, r, ground_l, ground_r) =
                wheel_travel(wheel_l[i], wheel_r[i], slip_l[i], slip_r[i], h, m.ideal);
            counts_l[i] += l * m.counts_per_m;
            counts_r[i] += r * m.counts_per_m;
            rolled_l[i] += l.abs();
            rolled_r[i] += r.abs();
            let turn = (ground_r - ground_l) * m.inv_wheel_base_per_m;
            let (nx, ny, nc, ns) =
                drive::arc_step(x0, y0, c[i], s[i], 0.5 * (ground_l + ground_r), turn);
            (c[i], s[i]) = (nc, ns);
            let (nx, ny) = if m.ideal {
                (nx, ny)
            } else {
                self.walls.clamp(nx, ny, m.radius_m)
            };
            (x[i], y[i]) = (nx, ny);
            let (dx, dy) = (nx - anchor_x[i], ny - anchor_y[i]);
            let d2 = dx * dx + dy * dy;
            if d2 > drift2 {
                drift2 = d2;
            }
        }
        self.drift2 = drift2;
    }

    /// Events: touches, bumpers, the overlap left, bump-ignore windows and the
    /// closest approach.
    fn events(&mut self, t_end: f64, rebuilt: bool) {
        std::mem::swap(&mut self.bumper, &mut self.bumper_before);
        let scene = events::Scene {
            pairs: &self.list.pairs,
            reach: &self.list.reach,
            x: &self.x,
            y: &self.y,
            radius: &self.radius,
            walled_list: &self.list.walled_list,
            walled: &self.list.walled,
            rebuilt,
            walls: &self.walls,
        };
        let out = self
            .touches
            .update(&scene, &mut self.list.touching, &mut self.bumper);
        self.contacts += out.began;
        self.max_overlap_m = self.max_overlap_m.max(out.overlap_m);
        // Only robots that ignore commands after a bump need the scan.
        if self.models.iter().any(|m| m.bump_ignore_s > 0.0) {
            for i in 0..self.len() {
                if self.bumper[i] && !self.bumper_before[i] {
                    let ignore = self.model(i).bump_ignore_s;
                    if ignore > 0.0 {
                        self.ignore_until_s[i] = t_end + ignore;
                    }
                }
            }
        }
        self.measure_separation(out.closest2);
        self.stats = StepStats {
            contact_pairs: self.list.pairs.len(),
            rebuilt,
            touching_pairs: self.touches.pairs,
            wall_touches: self.touches.wall_touches,
            solver_passes: self.solver.passes,
            solver_visits: self.solver.visits,
            solver_checks: self.solver.checks,
            began: out.began,
            overlap_m: out.overlap_m,
        };
    }

    /// The closest approach. Every pair within a grid cell at the last rebuild
    /// is in the contact or near list; one that is not has closed in by at most
    /// twice the largest drift since. Only when no listed pair is that close
    /// (robots far apart) does it take the ring search over a fresh grid.
    fn measure_separation(&mut self, contacts_closest2: f64) {
        let mut best2 = self.min_separation2.min(contacts_closest2);
        for &[i, j] in &self.list.near {
            let (i, j) = (i as usize, j as usize);
            let (dx, dy) = (self.x[j] - self.x[i], self.y[j] - self.y[i]);
            best2 = best2.min(dx * dx + dy * dy);
        }
        if self.len() >= 2 {
            // No robot has drifted further than the drive left it, plus what
            // the solver moved it (a bound, spared a pass over the robots).
            let drift = self.drift2.sqrt() + self.solver.max_move2.sqrt();
            let unlisted = (self.grid.cell_m() - 2.0 * drift).max(0.0);
            if best2 >= unlisted * unlisted {
                self.grid.build(&self.x, &self.y, &self.radius, &self.body);
                best2 = self.grid.closest_pair_d2(best2);
            }
        }
        self.min_separation2 = best2;
    }
}

/// What a command on a boundary sets robot model `m`'s targets to, heading `(c,
/// s)`: a Create's wheel speeds, a synchronous drive's translation speed and
/// steering rate, each saturated to its limit.
///
/// A synchronous drive takes a Create's commands as the motion they ask for:
/// `Wheels` as the unicycle `v = (l + r) / 2`, `omega = (r - l) / wheel_base`
/// (no wheel base: no steering), `Velocity` as a Create does, its component
/// along the heading without steering.
fn targets(m: &Model, cmd: Command, c: f64, s: f64) -> (f64, f64) {
    let (l, r) = match cmd {
        Command::Wheels {
            left_m_s,
            right_m_s,
        } => (left_m_s, right_m_s),
        Command::Velocity { v } => {
            let ahead = v.x * c + v.y * s;
            (ahead, ahead)
        }
        Command::Synchro {
            speed_m_s,
            steer_rad_s,
        } if !m.synchro => unicycle_wheels(m, speed_m_s, steer_rad_s),
        Command::Synchro {
            speed_m_s,
            steer_rad_s,
        } => {
            return (
                drive::saturate(speed_m_s, m.max_wheel_speed_m_s),
                drive::saturate(steer_rad_s, m.max_steer_rate_rad_s),
            )
        }
        Command::Stop => (0.0, 0.0),
    };
    if m.synchro {
        let v = 0.5 * (l + r);
        let w = (r - l) * m.inv_wheel_base_per_m;
        return (
            drive::saturate(v, m.max_wheel_speed_m_s),
            drive::saturate(w, m.max_steer_rate_rad_s),
        );
    }
    (
        drive::saturate(l, m.max_wheel_speed_m_s),
        drive::saturate(r, m.max_wheel_speed_m_s),
    )
}

/// The wheel speeds of a differential drive that translates at `speed` while
/// turning at `steer` (no wheel base: it cannot turn).
fn unicycle_wheels(m: &Model, speed: f64, steer: f64) -> (f64, f64) {
    let half = if m.inv_wheel_base_per_m > 0.0 {
        0.5 * steer / m.inv_wheel_base_per_m
    } else {
        0.0
    };
    (speed - half, speed + half)
}

/// The name of robot `id`'s random stream for `use_` in restart `restart`:
/// `"encoder/3"` in the first world, `"encoder/3/restart-2"` in the second
/// restart's, so a resumed world draws fresh noise, the same in every run.
fn stream_name(use_: &str, id: u32, restart: u32) -> String {
    if restart == 0 {
        format!("{use_}/{id}")
    } else {
        format!("{use_}/{id}/restart-{restart}")
    }
}

/// How far a robot's wheels rolled over a substep `h` at speeds `wheel_l`,
/// `wheel_r`, and how far they took it over the ground, less the slip (an
/// ideal robot does not slip): `(rolled_l, rolled_r, ground_l, ground_r)`.
#[inline(always)]
fn wheel_travel(
    wheel_l: f64,
    wheel_r: f64,
    slip_l: f64,
    slip_r: f64,
    h: f64,
    ideal: bool,
) -> (f64, f64, f64, f64) {
    let (l, r) = (wheel_l * h, wheel_r * h);
    if ideal {
        (l, r, l, r)
    } else {
        (l, r, l * (1.0 - slip_l), r * (1.0 - slip_r))
    }
}

/// The distinct models among `per_robot` and each robot's index into them.
/// Past 64 distinct ones (robots overridden one by one) new ones are not
/// looked up, only appended, to keep construction linear.
fn distinct(per_robot: &[Model]) -> (Vec<Model>, Vec<u32>) {
    let mut models: Vec<Model> = Vec::new();
    let index = per_robot
        .iter()
        .map(|m| {
            let found = models.iter().take(64).position(|d| d == m);
            found.unwrap_or_else(|| {
                models.push(*m);
                models.len() - 1
            }) as u32
        })
        .collect();
    (models, index)
}

/// The rectangle the broad-phase grid covers: the walls where they exist,
/// else the start positions' extent, with a margin.
fn grid_extent(
    walls: &Walls,
    x: &[f64],
    y: &[f64],
) -> (nalgebra::Point2<f64>, nalgebra::Point2<f64>) {
    let span = |lo: f64, hi: f64, v: &[f64]| {
        let vmin = v.iter().copied().fold(f64::INFINITY, f64::min);
        let vmax = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = if lo.is_finite() {
            lo
        } else if vmin.is_finite() {
            vmin - 1.0
        } else {
            0.0
        };
        let hi = if hi.is_finite() {
            hi
        } else if vmax.is_finite() {
            vmax + 1.0
        } else {
            lo + 1.0
        };
        (lo, hi.max(lo))
    };
    let (x0, x1) = span(walls.min_x, walls.max_x, x);
    let (y0, y1) = span(walls.min_y, walls.max_y, y);
    (nalgebra::Point2::new(x0, y0), nalgebra::Point2::new(x1, y1))
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod wire_tests {
    use super::*;
    use swarm::msg::{self, Header, WheelCmd};

    /// The process counts every command refused here in `bad_commands` and stops
    /// the robot ([`crate::outcome::Outcome::bad_command`]): an unknown kind is one,
    /// as a NaN speed is.
    #[test]
    fn a_command_of_unknown_kind_is_malformed() {
        let wheels = WheelCmd {
            left_m_s: 0.1,
            right_m_s: 0.2,
            ..WheelCmd::new(Header::default(), msg::CmdKind::Wheels)
        };
        assert_eq!(
            Command::from_wire(&wheels),
            Some(Command::Wheels {
                left_m_s: 0.1,
                right_m_s: 0.2
            })
        );
        assert_eq!(
            Command::from_wire(&WheelCmd::new(Header::default(), msg::CmdKind::Stop)),
            Some(Command::Stop)
        );
        let synchro = WheelCmd {
            speed_m_s: 0.3,
            steer_rad_s: -0.2,
            ..WheelCmd::new(Header::default(), msg::CmdKind::Synchro)
        };
        assert_eq!(
            Command::from_wire(&synchro),
            Some(Command::Synchro {
                speed_m_s: 0.3,
                steer_rad_s: -0.2
            })
        );
        let nan = WheelCmd {
            steer_rad_s: f64::NAN,
            ..synchro
        };
        assert_eq!(Command::from_wire(&nan), None);
        for kind in [4, 7, u32::MAX] {
            assert_eq!(
                Command::from_wire(&WheelCmd { kind, ..wheels }),
                None,
                "kind {kind}"
            );
        }
        let nan = WheelCmd {
            left_m_s: f64::NAN,
            ..wheels
        };
        assert_eq!(Command::from_wire(&nan), None);
    }
}
