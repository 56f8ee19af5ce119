//! Every channel of a run, declared once: its name, its payload, and how each
//! process that reads it reads it. The processes open their ports from these
//! declarations ([`Bus::publish`](crate::channel::Bus::publish),
//! [`Bus::subscribe`](crate::channel::Bus::subscribe)), so whether a publisher
//! notifies follows from its readers instead of being decided again in each
//! `main.rs`: it notifies when some reader is woken. Adding a channel is a
//! declaration here plus its users.
//!
//! The latency snapshots (`stats/latency`) are apart: every process publishes them
//! and only a monitor reads them, on a service sized for that
//! ([`Bus::stats_publisher`](crate::channel::Bus::stats_publisher)).

use crate::msg::{
    Ack, Detection, EventHeader, FrameHeader, Goal, GoalCommand, Odometry, PoseMsg, RangeHeader,
    RobotTruth, Sighting, Status, Tick, WheelCmd, WorldStateHeader,
};
use crate::process::Process;
use crate::process::Role::{self, Agent, Camera, Recorder, Supervisor, World};
use std::borrow::Cow;
use std::marker::PhantomData;

/// How a process reads a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reading {
    /// Sleeps in a WaitSet until a message comes (its publishers notify), and takes
    /// every message.
    Woken,
    /// Looks when it needs to, and takes every message.
    Polled,
    /// A monitor: looks when it needs to and keeps only the newest message (its
    /// overwritten samples are skipped, not lost, in the latency figures).
    Sampled,
    /// Sleeps until a message comes, and keeps only the newest.
    WokenSampled,
}

impl Reading {
    /// Whether the reader sleeps on the channel (has a listener).
    pub fn woken(self) -> bool {
        matches!(self, Reading::Woken | Reading::WokenSampled)
    }

    /// Whether the reader keeps only the newest message.
    pub fn sampled(self) -> bool {
        matches!(self, Reading::Sampled | Reading::WokenSampled)
    }
}

/// The payload of a channel of one header `H` followed by records `T` (a slice).
pub struct Slice<T, H>(PhantomData<fn() -> (T, H)>);

/// A channel with payload `M` (a message, or a [`Slice`]).
pub struct Channel<M: ?Sized> {
    name: Cow<'static, str>,
    readers: &'static [(Role, Reading)],
    _payload: PhantomData<fn() -> Box<M>>,
}

impl<M: ?Sized> Channel<M> {
    const fn fixed(name: &'static str, readers: &'static [(Role, Reading)]) -> Channel<M> {
        Channel {
            name: Cow::Borrowed(name),
            readers,
            _payload: PhantomData,
        }
    }

    /// The iceoryx2 service name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether its publishers notify: some reader is woken.
    pub fn wakes(&self) -> bool {
        self.readers.iter().any(|(_, r)| r.woken())
    }

    /// How `role` reads it; `None` when it is not one of its readers.
    pub fn reading(&self, role: Role) -> Option<Reading> {
        self.readers
            .iter()
            .find(|(who, _)| *who == role)
            .map(|(_, r)| *r)
    }

    /// Who reads it, and how.
    pub fn readers(&self) -> &'static [(Role, Reading)] {
        self.readers
    }
}

/// A channel each robot has one of, `robot/{id}/...`.
pub struct PerRobot<M: ?Sized> {
    leaf: &'static str,
    readers: &'static [(Role, Reading)],
    _payload: PhantomData<fn() -> Box<M>>,
}

impl<M: ?Sized> PerRobot<M> {
    const fn new(leaf: &'static str, readers: &'static [(Role, Reading)]) -> PerRobot<M> {
        PerRobot {
            leaf,
            readers,
            _payload: PhantomData,
        }
    }

    /// Robot `id`'s channel.
    pub fn of(&self, id: u32) -> Channel<M> {
        Channel {
            name: Cow::Owned(format!("robot/{id}/{}", self.leaf)),
            readers: self.readers,
            _payload: PhantomData,
        }
    }
}

use Reading::{Polled, Sampled, Woken, WokenSampled};

/// `world/state`: every robot's true pose, each step (lockstep) or period. The
/// camera sleeps on it and photographs the newest; the supervisor samples it for
/// `status`, the progress bar and a replacement world's state. The world wakes the
/// camera only on the steps it asked for ([`Ack::next_step`]).
pub const WORLD_STATE: Channel<Slice<RobotTruth, WorldStateHeader>> = Channel::fixed(
    "world/state",
    &[
        (Camera, WokenSampled),
        (Supervisor, Sampled),
        (Recorder, Polled),
    ],
);

/// `camera/frame`: the detections of one frame. Agents look for the frames due at
/// their step; the supervisor samples the newest (a replacement camera's totals).
pub const CAMERA_FRAME: Channel<Slice<Detection, FrameHeader>> = Channel::fixed(
    "camera/frame",
    &[(Agent, Polled), (Supervisor, Sampled), (Recorder, Polled)],
);

/// `driver/goal`: the commands of the supervisor (hold, run, `supervisor drive`) and
/// of the driver process (the `[[driver]]` schedule), each publisher's whole list in
/// every message (see [`Goal`]). The world sleeps on it until the supervisor's run;
/// agents look at it each step and take each command at its time.
pub const DRIVER_GOAL: Channel<Slice<GoalCommand, Goal>> = Channel::fixed(
    "driver/goal",
    &[(World, Woken), (Agent, Polled), (Recorder, Polled)],
);

/// `clock/tick` (lockstep): the step to compute; agents sleep on it. The recorder
/// looks at it with every channel, a few times a step.
pub const CLOCK_TICK: Channel<Tick> =
    Channel::fixed("clock/tick", &[(Agent, Woken), (Recorder, Polled)]);

/// `clock/ack` (lockstep): the camera has finished a step; the world sleeps on it.
pub const CLOCK_ACK: Channel<Ack> =
    Channel::fixed("clock/ack", &[(World, Woken), (Recorder, Polled)]);

/// `recorder/ack` (lockstep): the recorder has taken in everything published before
/// tick k (`header.seq` = k). The world goes on while the recorder is at most
/// [`RECORDER_WINDOW`] steps behind and waits for it beyond, so that no recorder
/// queue overflows however fast the swarm runs, and the recorder is not on the
/// step's critical path. Polled: a wake-up of the world per ack cost the swarm more
/// than the recording itself (BENCHMARKS.md); the world, seldom behind, looks again
/// every [`RECORDER_RECHECK`] while it waits.
pub const RECORDER_ACK: Channel<Ack> = Channel::fixed("recorder/ack", &[(World, Polled)]);

/// How often a world waiting for the recorder looks at `recorder/ack` again.
pub const RECORDER_RECHECK: std::time::Duration = std::time::Duration::from_micros(100);

/// How many steps the recorder may lag behind the world in lockstep: each channel
/// carries at most a message per step, and the recorder's subscribers queue
/// `channel::RECORDER_BUFFER`. Wide, so that it takes in many steps a look: a
/// look every step or two cost the swarm a fifth of its speed, the look's own
/// work aside (BENCHMARKS.md).
pub const RECORDER_WINDOW: u64 = 96;
const _: () = assert!(RECORDER_WINDOW as usize + 8 <= crate::channel::RECORDER_BUFFER);

/// `supervisor/event`: the processes' lifecycle (started, exited, killed, restarted,
/// given up), as their logs say it; the recorder writes it down (and as
/// `foxglove.Log`).
pub const SUPERVISOR_EVENT: Channel<Slice<u8, EventHeader>> =
    Channel::fixed("supervisor/event", &[(Recorder, Polled)]);

/// `robot/{id}/odometry`: the robot's own sensors; its agent looks each step.
pub const ODOMETRY: PerRobot<Odometry> =
    PerRobot::new("odometry", &[(Agent, Polled), (Recorder, Polled)]);

/// `robot/{id}/range` (robots of a formation law under `sensing = "ring"`): the
/// sonar and infrared rings, cast by the world with each odometry reading; its
/// agent looks each step.
pub const RANGE: PerRobot<Slice<f32, RangeHeader>> =
    PerRobot::new("range", &[(Agent, Polled), (Recorder, Polled)]);

/// `robot/{id}/sighted` (under `sensing = "perfect"`): every robot within range,
/// exactly, in the robot's body frame.
pub const SIGHTED: PerRobot<Slice<Sighting, RangeHeader>> =
    PerRobot::new("sighted", &[(Agent, Polled), (Recorder, Polled)]);

/// `robot/{id}/perceived` (formation laws): the robots an agent made out of its last
/// scan, in its body frame at the scan (the header's odometry pose), published when
/// it decides its goal. The world compares them with the truth for the run's
/// perception figures; nothing in the swarm steers by them.
pub const PERCEIVED: PerRobot<Slice<Sighting, RangeHeader>> =
    PerRobot::new("perceived", &[(World, Polled), (Recorder, Polled)]);

/// `robot/{id}/cmd`: the agent's wheel command; the world sleeps on every robot's.
pub const CMD: PerRobot<WheelCmd> = PerRobot::new("cmd", &[(World, Woken), (Recorder, Polled)]);

/// `robot/{id}/pose`: the agent's pose estimate; its out-neighbours sleep on it.
pub const POSE: PerRobot<PoseMsg> = PerRobot::new("pose", &[(Agent, Woken), (Recorder, Polled)]);

/// A process's phase and heartbeat (`world/status`, `camera/status`,
/// `robot/{id}/status`, `recorder/status`): the supervisor polls every one, and the
/// recorder records them.
pub fn status(of: Process) -> Channel<Status> {
    const READERS: &[(Role, Reading)] = &[(Supervisor, Polled), (Recorder, Polled)];
    match of {
        Process::World => Channel::fixed("world/status", READERS),
        Process::Camera => Channel::fixed("camera/status", READERS),
        Process::Recorder => Channel::fixed("recorder/status", READERS),
        Process::Replay => Channel::fixed("replay/status", READERS),
        Process::Driver => Channel::fixed("driver/status", READERS),
        Process::Agent(id) => PerRobot::new("status", READERS).of(id),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_publisher_notifies_exactly_when_some_reader_sleeps_on_the_channel() {
        assert!(WORLD_STATE.wakes() && CMD.of(1).wakes() && POSE.of(1).wakes());
        assert!(DRIVER_GOAL.wakes() && CLOCK_TICK.wakes() && CLOCK_ACK.wakes());
        assert!(!CAMERA_FRAME.wakes() && !ODOMETRY.of(1).wakes());
        assert!(!status(Process::World).wakes());
        assert_eq!(DRIVER_GOAL.reading(Agent), Some(Polled));
        assert_eq!(DRIVER_GOAL.reading(Camera), None);
    }

    #[test]
    fn names_are_the_services_of_a_run() {
        assert_eq!(CMD.of(7).name(), "robot/7/cmd");
        assert_eq!(status(Process::Agent(7)).name(), "robot/7/status");
        assert_eq!(status(Process::Camera).name(), "camera/status");
        assert_eq!(WORLD_STATE.name(), "world/state");
    }
}
