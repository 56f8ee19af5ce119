//! The payload of every channel, defined once.
//!
//! Each type is `#[repr(C)]`, `ZeroCopySend` with a stable `#[type_name]` (so that two
//! builds of the same layout meet in shared memory and two different layouts refuse to),
//! and serde-derived so a recorder can encode it. Every message starts with a [`Header`].
//! Variable-length payloads (world state, camera frame) travel as a slice of fixed
//! records after a fixed user header, loaned from shared memory and written in place.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// A kind carried on the wire as a `u32`. The message keeps the `u32`: a publisher
/// may write any value into shared memory, and an enum holding an undefined one is
/// undefined behaviour. Readers convert with `TryFrom<u32>`, which hands an unknown
/// value back as the error.
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $($(#[$vmeta:meta])* $variant:ident = $value:literal,)*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u32)]
        pub enum $name {
            $($(#[$vmeta])* $variant = $value,)*
        }

        impl $name {
            /// Every kind, in the order of their wire values.
            pub const ALL: &[$name] = &[$($name::$variant),*];
        }

        impl TryFrom<u32> for $name {
            /// The unknown wire value.
            type Error = u32;

            fn try_from(wire: u32) -> Result<Self, u32> {
                match wire {
                    $($value => Ok($name::$variant),)*
                    unknown => Err(unknown),
                }
            }
        }

        impl From<$name> for u32 {
            fn from(kind: $name) -> u32 {
                kind as u32
            }
        }
    };
}

/// The common header of every message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Header/1")]
#[repr(C)]
pub struct Header {
    /// Sender's own message counter on this channel (lockstep: the step).
    pub seq: u64,
    /// Simulated time the content refers to, in nanoseconds.
    pub sim_time_ns: u64,
    /// Sender's `CLOCK_MONOTONIC` at publish, in nanoseconds (for latency).
    pub publish_mono_ns: u64,
    /// Sender: a robot id, or one of the `SENDER_*` constants.
    pub sender: u32,
    /// The publisher's own count of messages on this channel, 1 for its first; the
    /// channel layer sets it at send. A gap is a loss, a step back a restart.
    pub count: u32,
}

/// Sender id of the world process.
pub const SENDER_WORLD: u32 = 0x1_0000;
/// Sender id of the camera process.
pub const SENDER_CAMERA: u32 = 0x1_0001;
/// Sender id of the supervisor.
pub const SENDER_SUPERVISOR: u32 = 0x1_0002;
/// Sender id of the recorder.
pub const SENDER_RECORDER: u32 = 0x1_0003;
/// Sender id of a replay's own messages (what it replays keeps its senders).
pub const SENDER_REPLAY: u32 = 0x1_0004;
/// Sender id of the driver process.
pub const SENDER_DRIVER: u32 = 0x1_0005;

impl Header {
    /// A header; the channel layer stamps its publish time and count at send.
    pub fn new(seq: u64, sim_time_ns: u64, sender: u32) -> Self {
        Header {
            seq,
            sim_time_ns,
            publish_mono_ns: 0,
            sender,
            count: 0,
        }
    }

    /// Simulated time in seconds.
    pub fn sim_time_s(&self) -> f64 {
        self.sim_time_ns as f64 * 1e-9
    }
}

/// `world/state` fixed part (user header); the robots follow as `[RobotTruth]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::WorldStateHeader/2")]
#[repr(C)]
pub struct WorldStateHeader {
    pub header: Header,
    /// Contact events so far.
    pub contacts: u64,
    /// Smallest centre distance between two robots seen so far (metres).
    pub min_separation_m: f64,
    /// Largest overlap of two bodies after resolution so far (metres).
    pub max_overlap_m: f64,
    /// Lockstep: commands that did not come within the bounded wait, so far.
    pub missed_commands: u64,
    /// Commands refused as malformed, so far.
    pub bad_commands: u64,
    /// 1 on the last state of the run.
    pub last: u32,
    /// How many times the world was restarted in this run before this state.
    pub restarts: u32,
}

/// One robot's true state, as only the world, the camera and the supervisor may see it.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::RobotTruth/3")]
#[repr(C)]
pub struct RobotTruth {
    pub id: u32,
    /// 1 while touching another robot or a wall.
    pub bumper: u32,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    /// Forward speed and turn rate.
    pub v_m_s: f64,
    pub omega_rad_s: f64,
    /// The wheel encoders' raw 16-bit counts (as odometry reports them), so that a
    /// restarted world goes on counting where the dead one stopped.
    pub left_counts: u32,
    pub right_counts: u32,
    /// The pose the robot's own odometry gives (as `robot/{id}/odometry` carries it:
    /// a Nomad's dead reckoning in its start frame), so that a restarted world goes
    /// on from it.
    #[serde(default)]
    pub odom_x_m: f64,
    #[serde(default)]
    pub odom_y_m: f64,
    #[serde(default)]
    pub odom_heading_rad: f64,
    /// The run's perception figures of this robot so far (formation laws), carried
    /// to a restarted world as the other totals are.
    #[serde(default)]
    pub perception: PerceptionTotals,
}

/// How well one robot's agent made out the others (`robot/{id}/perceived` against
/// the truth), totals over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::PerceptionTotals/1")]
#[repr(C)]
pub struct PerceptionTotals {
    /// Perceptions taken in (one per decision).
    pub scans: u64,
    /// Robots reported, and of them those matched to a true robot within the gate.
    pub sightings: u64,
    pub matched: u64,
    /// True robots within sensing range that no sighting matched.
    pub missed: u64,
    /// Sightings that matched no robot.
    pub ghosts: u64,
    /// Over the matched sightings: the sum, the sum of squares and the largest of the
    /// distance from the sensed centre to the true one.
    pub error_sum_m: f64,
    pub error_sq_sum_m2: f64,
    pub error_max_m: f64,
}

impl PerceptionTotals {
    /// Both together: sums added, the larger maximum.
    pub fn merged(&self, o: &PerceptionTotals) -> PerceptionTotals {
        PerceptionTotals {
            scans: self.scans.saturating_add(o.scans),
            sightings: self.sightings.saturating_add(o.sightings),
            matched: self.matched.saturating_add(o.matched),
            missed: self.missed.saturating_add(o.missed),
            ghosts: self.ghosts.saturating_add(o.ghosts),
            error_sum_m: self.error_sum_m + o.error_sum_m,
            error_sq_sum_m2: self.error_sq_sum_m2 + o.error_sq_sum_m2,
            error_max_m: self.error_max_m.max(o.error_max_m),
        }
    }
}

/// `robot/{id}/odometry`: what the robot's own sensors report.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Odometry/1")]
#[repr(C)]
pub struct Odometry {
    pub header: Header,
    /// Encoder counts, 16-bit and wrapping, like the Create's.
    pub left_counts: u16,
    pub right_counts: u16,
    /// 1 while the bumper is pressed.
    pub bumper: u32,
    /// An ideal robot's exact odometer pose (zero for a Create: it has only counts).
    pub odom_x_m: f64,
    pub odom_y_m: f64,
    pub odom_heading_rad: f64,
}

/// `robot/{id}/range` fixed part (user header): one cast of the robot's sensor
/// rings; the readings follow as `[f32]`, the `sonar` sonar beams first, then the
/// `infrared` ones, each ring's beam 0 along the turret's heading, counter-clockwise.
/// A reading is the distance from the robot's rim to the nearest surface inside the
/// beam's cone (metres); infinity for no echo.
///
/// `robot/{id}/sighted` carries the same header (no beams) with `[Sighting]` under
/// `sensing = "perfect"`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::RangeHeader/1")]
#[repr(C)]
pub struct RangeHeader {
    pub header: Header,
    /// The turret's angle from the wheels' heading at the cast (the rings turn with it).
    pub turret_rad: f64,
    /// The robot's own odometry pose at the cast, in its odometry frame: what the agent
    /// needs to put the readings into that frame.
    pub odom_x_m: f64,
    pub odom_y_m: f64,
    pub odom_heading_rad: f64,
    /// Readings of each ring in the slice.
    pub sonar: u32,
    pub infrared: u32,
}

/// One robot as perfect sensing gives it: exactly, in the sensing robot's body frame
/// (x along its heading), without occlusion.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Sighting/1")]
#[repr(C)]
pub struct Sighting {
    /// The robot seen (for the perception figures; the formation laws do not read it).
    pub id: u32,
    pub reserved: u32,
    pub x_m: f64,
    pub y_m: f64,
}

wire_enum! {
    /// What a wheel command asks for ([`WheelCmd::kind`]).
    pub enum CmdKind {
        /// Stop both wheels.
        Stop = 0,
        /// Drive the wheels at `left_m_s`, `right_m_s`.
        Wheels = 1,
        /// Ideal robots: move with velocity (`vx_m_s`, `vy_m_s`).
        Velocity = 2,
        /// Synchronous drive (the Nomad 200): translate at `speed_m_s` along the
        /// wheels' heading while steering them at `steer_rad_s`.
        Synchro = 3,
    }
}

/// `robot/{id}/cmd`: the agent's command for its robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::WheelCmd/2")]
#[repr(C)]
pub struct WheelCmd {
    /// `header.seq` is the step this command answers (lockstep).
    pub header: Header,
    /// A [`CmdKind`] on the wire; read it with [`WheelCmd::kind`].
    pub kind: u32,
    pub reserved: u32,
    pub left_m_s: f64,
    pub right_m_s: f64,
    pub vx_m_s: f64,
    pub vy_m_s: f64,
    /// [`CmdKind::Synchro`]: translation speed and steering rate.
    pub speed_m_s: f64,
    pub steer_rad_s: f64,
    /// Monotonic time the camera exposure behind this command was taken (0: none yet).
    pub exposure_mono_ns: u64,
}

impl WheelCmd {
    /// A command of `kind`, every value zero.
    pub fn new(header: Header, kind: CmdKind) -> Self {
        WheelCmd {
            header,
            kind: kind.into(),
            ..Default::default()
        }
    }

    /// What the command asks for, or the unknown value its publisher wrote.
    pub fn kind(&self) -> Result<CmdKind, u32> {
        CmdKind::try_from(self.kind)
    }

    /// Sets what the command asks for.
    pub fn set_kind(&mut self, kind: CmdKind) {
        self.kind = kind.into();
    }
}

/// `camera/frame` fixed part (user header); detections follow as `[Detection]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::FrameHeader/1")]
#[repr(C)]
pub struct FrameHeader {
    /// `header.sim_time_ns` is the delivery time; `header.seq` the frame number.
    pub header: Header,
    /// Simulated mid-exposure time.
    pub exposure_sim_ns: u64,
    /// Monotonic clock at the exposure (for age-of-information figures).
    pub exposure_mono_ns: u64,
    pub exposure_s: f64,
    /// Markers in view but missed in this frame.
    pub dropouts: u32,
    /// Markers outside the field of view in this frame.
    pub out_of_view: u32,
    /// 1 when the lights were off.
    pub lights_off: u32,
    pub reserved: u32,
    /// Totals since the camera started.
    pub total_frames: u64,
    pub total_detections: u64,
    pub total_dropouts: u64,
}

/// One marker seen in a frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Detection/1")]
#[repr(C)]
pub struct Detection {
    /// Marker id (the robot's id).
    pub id: u32,
    /// 0..1.
    pub confidence: f32,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

/// `robot/{id}/pose`: the agent's estimate of its own pose.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::PoseMsg/2")]
#[repr(C)]
pub struct PoseMsg {
    /// `header.seq` is the step (lockstep) or the agent's cycle.
    pub header: Header,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    /// Seconds since the last camera fix was fused (infinity: never).
    pub since_fix_s: f64,
    /// 0 while the agent has no estimate yet (the pose fields are then meaningless):
    /// it still answers every step, so that lockstep neighbours need not wait.
    pub valid: u32,
    pub reserved: u32,
}

wire_enum! {
    /// Phases a process reports on its status channel ([`Status::phase`]). 0 on the
    /// wire is none yet (a heartbeat sent before the first phase).
    pub enum Phase {
        /// Ports created, waiting for the start.
        Ready = 1,
        /// Waiting for a first pose fix.
        Localising = 2,
        /// Running its control law.
        Running = 3,
        /// Leaving.
        Stopping = 4,
        /// Formation laws: asleep between activations.
        Asleep = 5,
        /// Formation laws: awake, still, taking in its rings (sweeping the turret).
        Sensing = 6,
        /// Formation laws: moving towards the goal of this activation.
        Moving = 7,
        /// Formation laws: moving, with an obstacle pushing it off its way.
        Avoiding = 8,
        /// Formation laws: awake, and its goal is where it stands.
        AtGoal = 9,
        /// Merge-then-circle (and the limited range at the centre): awake, merging
        /// into one cluster (step 1) until slow for `N` activations.
        Merging = 10,
        /// Merge-then-circle: merged, asleep `T` so that all have merged (step 2).
        MergedAsleep = 11,
        /// Merge-then-circle: looking for an empty space, asleep `T` between its two
        /// looks, or moving out into the space (step 3).
        SeekingSpace = 12,
        /// Merge-then-circle: on the circle, evening out its two neighbours'
        /// distances each time it wakes (step 4).
        Balancing = 13,
        /// The limited range: straight on until a wall (step 1).
        ToWall = 14,
        /// The limited range: along the walls counter-clockwise, no corner yet.
        WallCorner0 = 15,
        /// The limited range: along the walls past the first corner.
        WallCorner1 = 16,
        /// The limited range: along the walls past the second corner.
        WallCorner2 = 17,
        /// The limited range: to the field's centre, the midpoint of its first and
        /// third corners (steps 3 and 4).
        ToCentre = 18,
        /// The limited range: asleep at the centre until all have arrived (step 4).
        Gathering = 19,
    }
}

/// `robot/{id}/status`, `world/status`, `camera/status`: phase and heartbeat.
///
/// Sent on every change of phase, on the process's first published message, and
/// every [`crate::channel::HEARTBEAT`] while it runs: the supervisor reads from it who
/// is alive (also a process it did not start), how busy it is, and how long a
/// replacement took to speak.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Status/3")]
#[repr(C)]
pub struct Status {
    pub header: Header,
    /// A [`Phase`] on the wire; read it with [`Status::phase`].
    pub phase: u32,
    /// The process id, so that the supervisor knows who answered.
    pub pid: u32,
    /// `CLOCK_MONOTONIC` when the process opened its node.
    pub started_mono_ns: u64,
    /// `CLOCK_MONOTONIC` of its first message on its main channel (an agent's pose,
    /// the world's state, the camera's frame); 0 until then.
    pub first_publish_mono_ns: u64,
    /// Messages this process has sent so far, on every channel.
    pub sent: u64,
    /// A count the process keeps of its own work, carried in every status so that
    /// a lost one loses nothing: a formation agent's activations (0 for the others).
    pub progress: u64,
}

impl Status {
    /// The phase announced, or the value its publisher wrote if it is none.
    pub fn phase(&self) -> Result<Phase, u32> {
        Phase::try_from(self.phase)
    }
}

/// `supervisor/event`: a lifecycle event of a process (started, exited, killed,
/// restarted, given up), its words as the process's log has them in the records (UTF-8).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::EventHeader/1")]
#[repr(C)]
pub struct EventHeader {
    /// `header.sim_time_ns`: the simulated time of the newest state the supervisor read.
    pub header: Header,
    /// The process, as [`crate::process::Process::wire`] writes it.
    pub process_kind: u32,
    pub process_id: u32,
    /// Foxglove's log levels: 2 info, 3 warning, 4 error.
    pub level: u32,
    pub reserved: u32,
}

/// The longest event text on the wire, in bytes.
pub const MAX_EVENT_BYTES: usize = 512;

wire_enum! {
    /// What a command on `driver/goal` asks ([`GoalCommand::kind`]).
    pub enum GoalKind {
        /// Hold still where the robots are.
        Hold = 0,
        /// Run the topology's own algorithm (its law, its regions).
        Run = 1,
        /// Take a line formation, with the command's line law.
        Line = 2,
        /// Take a circle formation, with the command's circle law and radius.
        Circle = 3,
        /// Rendezvous (the thesis's laws): run, and take the command's new regions.
        Rendezvous = 4,
    }
}

wire_enum! {
    /// Who published a `driver/goal` message ([`Goal::source`]).
    pub enum GoalSource {
        /// The supervisor: the start (hold, then run) and `supervisor drive`.
        Supervisor = 1,
        /// The driver process: the topology's `[[driver]]` schedule.
        Driver = 2,
    }
}

wire_enum! {
    /// A region's shape on the wire ([`GoalCommand::region`]).
    pub enum RegionShape {
        /// No region: the record is the command alone.
        Absent = 0,
        /// A disc: centre `p[0], p[1]`, radius `p[2]`.
        Circle = 1,
        /// An ellipse: centre `p[0], p[1]`, semi-axes `p[2]` and `p[3]`, the first
        /// at `p[4]` radians from the x axis.
        Ellipse = 2,
        /// An axis-aligned box: lower-left `p[0], p[1]`, upper-right `p[2], p[3]`.
        Box = 3,
    }
}

/// `driver/goal` header: one publisher's whole list of commands so far, the records
/// ([`GoalCommand`]) after it. Each message carries the whole list, so that the
/// channel's history (its last message, per publisher) is all that a restarted agent
/// needs to learn every command again; the agents take each (source, number) once.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Goal/2")]
#[repr(C)]
pub struct Goal {
    pub header: Header,
    /// A [`GoalSource`] on the wire; read it with [`Goal::source`].
    pub source: u32,
    pub reserved: u32,
}

impl Goal {
    /// The header of a list from `source`.
    pub fn new(header: Header, source: GoalSource) -> Self {
        Goal {
            header,
            source: source.into(),
            reserved: 0,
        }
    }

    /// Who sent it, or the unknown value its publisher wrote.
    pub fn source(&self) -> Result<GoalSource, u32> {
        GoalSource::try_from(self.source)
    }
}

/// The whole swarm, in [`GoalCommand::robot`]: the record carries no region.
pub const GOAL_ALL_ROBOTS: u32 = u32::MAX;

/// One record of `driver/goal`: a command, or one robot's new region of a rendezvous
/// command (the records of one command share its number and all but the region).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::GoalCommand/1")]
#[repr(C)]
pub struct GoalCommand {
    /// The command's number within its source, from 1.
    pub number: u32,
    /// A [`GoalKind`] on the wire; read it with [`GoalCommand::kind`].
    pub kind: u32,
    /// The law, as `Law::wire` writes it (0: the default of the kind).
    pub law: u32,
    /// The robot whose region this record carries, or [`GOAL_ALL_ROBOTS`].
    pub robot: u32,
    /// The simulated time it takes effect (0: at once).
    pub at_ns: u64,
    /// The simulated time of the newest state its publisher knew when it issued it:
    /// the order of commands "at once" for an agent that learns them late.
    pub issued_ns: u64,
    /// A circle's radius (metres); 0 for the law's own (the topology's).
    pub radius_m: f64,
    /// A [`RegionShape`] on the wire, and its numbers (metres, radians).
    pub region: u32,
    pub reserved: u32,
    pub p: [f64; 5],
}

impl GoalCommand {
    /// What it asks, or the unknown value its publisher wrote.
    pub fn kind(&self) -> Result<GoalKind, u32> {
        GoalKind::try_from(self.kind)
    }

    /// Its region's shape, or the unknown value its publisher wrote.
    pub fn region_shape(&self) -> Result<RegionShape, u32> {
        RegionShape::try_from(self.region)
    }

    /// When it is due: its time, or (at once) when it was issued.
    pub fn due_ns(&self) -> u64 {
        if self.at_ns == 0 {
            self.issued_ns
        } else {
            self.at_ns
        }
    }
}

/// `clock/tick`: the step to compute (lockstep only).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Tick/1")]
#[repr(C)]
pub struct Tick {
    /// `header.seq` is the step k, `header.sim_time_ns` its time.
    pub header: Header,
    /// Length of the step.
    pub dt_ns: u64,
    /// 1 on the last step: answer nothing, leave.
    pub last: u32,
    pub reserved: u32,
}

/// `clock/ack`: a non-agent participant (the camera) has finished step k.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("swarm::Ack/2")]
#[repr(C)]
pub struct Ack {
    pub header: Header,
    /// The next step whose state this participant needs to see (`u64::MAX`: none).
    /// The world wakes it, and waits for it, only on such steps.
    pub next_step: u64,
}

/// A message that starts with a [`Header`]: the channel layer stamps it at send and
/// measures it at receive.
pub trait Stamped {
    /// The message's header.
    fn header(&self) -> &Header;
    /// The message's header, to stamp.
    fn header_mut(&mut self) -> &mut Header;
}

impl Stamped for Header {
    fn header(&self) -> &Header {
        self
    }
    fn header_mut(&mut self) -> &mut Header {
        self
    }
}

macro_rules! stamped {
    ($($t:ty),*) => {$(
        impl Stamped for $t {
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    )*};
}

stamped!(
    WorldStateHeader,
    Odometry,
    RangeHeader,
    WheelCmd,
    FrameHeader,
    PoseMsg,
    Status,
    Goal,
    Tick,
    Ack,
    EventHeader
);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind goes to its wire value and back; every other value comes back as
    /// the error. `ALL` is checked against the written values, so that a variant
    /// left out of it (or a value changed) fails here.
    fn round_trips<T>(all: &[T], wire: &[u32])
    where
        T: Copy + PartialEq + std::fmt::Debug + TryFrom<u32, Error = u32>,
        u32: From<T>,
    {
        let values: Vec<u32> = all.iter().map(|&k| u32::from(k)).collect();
        assert_eq!(values, wire, "the wire values changed");
        for &k in all {
            assert_eq!(T::try_from(u32::from(k)), Ok(k));
        }
        for unknown in (0..=16).chain([u32::MAX - 1, u32::MAX]) {
            if !wire.contains(&unknown) {
                assert_eq!(T::try_from(unknown), Err(unknown));
            }
        }
    }

    #[test]
    fn command_kinds_round_trip_and_unknown_ones_are_errors() {
        round_trips(CmdKind::ALL, &[0, 1, 2, 3]);
    }

    #[test]
    fn goal_kinds_round_trip_and_unknown_ones_are_errors() {
        round_trips(GoalKind::ALL, &[0, 1, 2, 3, 4]);
        round_trips(GoalSource::ALL, &[1, 2]);
        round_trips(RegionShape::ALL, &[0, 1, 2, 3]);
    }

    #[test]
    fn phases_round_trip_and_unknown_ones_are_errors() {
        round_trips(
            Phase::ALL,
            &[
                1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
            ],
        );
        // A heartbeat before the first phase carries 0.
        assert_eq!(Phase::try_from(0), Err(0));
    }

    #[test]
    fn accessors_read_the_wire_value() {
        let h = Header::new(3, 0, 1);
        let mut cmd = WheelCmd::new(h, CmdKind::Wheels);
        assert_eq!((cmd.kind, cmd.kind()), (1, Ok(CmdKind::Wheels)));
        cmd.set_kind(CmdKind::Velocity);
        assert_eq!(cmd.kind(), Ok(CmdKind::Velocity));
        cmd.kind = 7;
        assert_eq!(cmd.kind(), Err(7));
        // The default command is a stop, as the zeroed message always was.
        assert_eq!(WheelCmd::default().kind(), Ok(CmdKind::Stop));

        let goal = Goal::new(h, GoalSource::Driver);
        assert_eq!((goal.source, goal.source()), (2, Ok(GoalSource::Driver)));
        assert_eq!(Goal { source: 9, ..goal }.source(), Err(9));
        let c = GoalCommand {
            kind: GoalKind::Circle.into(),
            at_ns: 5,
            issued_ns: 3,
            ..Default::default()
        };
        assert_eq!(
            (c.kind(), c.region_shape(), c.due_ns()),
            (Ok(GoalKind::Circle), Ok(RegionShape::Absent), 5)
        );
        assert_eq!(GoalCommand { at_ns: 0, ..c }.due_ns(), 3);

        let status = Status {
            phase: Phase::Localising.into(),
            ..Default::default()
        };
        assert_eq!(status.phase(), Ok(Phase::Localising));
        assert_eq!(Status::default().phase(), Err(0));
    }
}
