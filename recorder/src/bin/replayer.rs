//! The replayer: the one process of a replay run (`supervisor replay`). It publishes
//! a recording again on the run's channels, each message with its recorded header
//! (the publisher's own counter and stamp are set anew at send), at the recording's
//! pace scaled by the run's `--rate`, from the moment the supervisor starts the run.
//! The last state it publishes is marked the run's last, so that the supervisor ends
//! the run as a world's end would; with `--loop` it starts over until stopped.
//!
//! Not published again: the Foxglove views (made of the raw channels), and the
//! supervisor's `driver/goal` and `supervisor/event` (the replay run's supervisor
//! has its own: the replay's start and end).

use anyhow::{bail, Context, Result};
use clap::Parser;
use recorder::encode::{decode, decode_slice};
use recorder::load::Recording;
use recorder::read::Recorded;
use std::collections::HashMap;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use swarm::channel::{Bus, Capacity, Heartbeat, Pub, SlicePub};
use swarm::channels;
use swarm::msg::{
    self, Ack, Detection, FrameHeader, Odometry, PoseMsg, RangeHeader, RobotTruth, Sighting,
    Status, Tick, WheelCmd, WorldStateHeader,
};
use swarm::process::{Process, RecorderArgs, Role};
use swarm::run::RunSpec;

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    swarm::run::exit_code(&Process::Replay.to_string(), run(&RecorderArgs::parse()))
}

/// A publisher of one recorded channel.
enum Out {
    State(SlicePub<RobotTruth, WorldStateHeader>),
    Frame(SlicePub<Detection, FrameHeader>),
    Tick(Pub<Tick>),
    Ack(Pub<Ack>),
    Odometry(Pub<Odometry>),
    Cmd(Pub<WheelCmd>),
    Pose(Pub<PoseMsg>),
    Status(Pub<Status>),
    /// Formation laws: the rings, the perfect sensor, and the agents' perceptions.
    Range(SlicePub<f32, RangeHeader>),
    Sighted(SlicePub<Sighting, RangeHeader>),
    Perceived(SlicePub<Sighting, RangeHeader>),
}

/// The publisher of `topic` on `bus`, for slices of up to `robots` robots or
/// `beams` range readings; `None` for what is not published again.
fn open(bus: &Bus, topic: &str, robots: usize, beams: usize) -> Result<Option<Out>> {
    let robot = |leaf: &str| -> Option<u32> {
        topic
            .strip_prefix("robot/")?
            .strip_suffix(leaf)?
            .parse()
            .ok()
    };
    Ok(Some(match topic {
        "world/state" => Out::State(bus.publish_slice(&channels::WORLD_STATE, robots)?),
        "camera/frame" => Out::Frame(bus.publish_slice(&channels::CAMERA_FRAME, robots)?),
        "clock/tick" => Out::Tick(bus.publish(&channels::CLOCK_TICK)?),
        "clock/ack" => Out::Ack(bus.publish(&channels::CLOCK_ACK)?),
        "world/status" => Out::Status(bus.publish(&channels::status(Process::World))?),
        "camera/status" => Out::Status(bus.publish(&channels::status(Process::Camera))?),
        "recorder/status" => Out::Status(bus.publish(&channels::status(Process::Recorder))?),
        _ => {
            if let Some(id) = robot("/odometry") {
                Out::Odometry(bus.publish(&channels::ODOMETRY.of(id))?)
            } else if let Some(id) = robot("/cmd") {
                Out::Cmd(bus.publish(&channels::CMD.of(id))?)
            } else if let Some(id) = robot("/pose") {
                Out::Pose(bus.publish(&channels::POSE.of(id))?)
            } else if let Some(id) = robot("/range") {
                Out::Range(bus.publish_slice(&channels::RANGE.of(id), beams.max(1))?)
            } else if let Some(id) = robot("/sighted") {
                Out::Sighted(bus.publish_slice(&channels::SIGHTED.of(id), robots.max(1))?)
            } else if let Some(id) = robot("/perceived") {
                // Room for an agent that made out more robots than there are.
                Out::Perceived(bus.publish_slice(&channels::PERCEIVED.of(id), 4 * robots.max(1))?)
            } else if let Some(id) = robot("/status") {
                Out::Status(bus.publish(&channels::status(Process::Agent(id)))?)
            } else {
                return Ok(None);
            }
        }
    }))
}

/// Publishes `m` again; `last` marks a state the run's last.
fn send(out: &Out, m: &Recorded, last: Option<bool>) -> Result<()> {
    match out {
        Out::State(p) => {
            let mut s = decode_slice::<RobotTruth, WorldStateHeader>(m)?;
            if let Some(l) = last {
                s.header.last = u32::from(l);
            }
            p.send_with(s.header, s.records.len(), |i| s.records[i])?;
        }
        Out::Frame(p) => {
            let s = decode_slice::<Detection, FrameHeader>(m)?;
            p.send_with(s.header, s.records.len(), |i| s.records[i])?;
        }
        Out::Tick(p) => p.send(decode(m)?)?,
        Out::Ack(p) => p.send(decode(m)?)?,
        Out::Odometry(p) => p.send(decode(m)?)?,
        Out::Cmd(p) => p.send(decode(m)?)?,
        Out::Pose(p) => p.send(decode(m)?)?,
        Out::Status(p) => p.send(decode(m)?)?,
        Out::Range(p) => {
            let s = decode_slice::<f32, RangeHeader>(m)?;
            p.send_with(s.header, s.records.len(), |i| s.records[i])?;
        }
        Out::Sighted(p) | Out::Perceived(p) => {
            let s = decode_slice::<Sighting, RangeHeader>(m)?;
            p.send_with(s.header, s.records.len(), |i| s.records[i])?;
        }
    }
    Ok(())
}

fn run(args: &RecorderArgs) -> Result<()> {
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    let Some(what) = spec.overrides.replay.clone() else {
        bail!(
            "{} is not a replay run (its run.json names no recording)",
            spec.run_dir.display()
        );
    };
    let name = Process::Replay.to_string();
    let _lock = swarm::run::lock_or_exit(&spec.run_dir, &name)?;
    let rec = Recording::open(&what.recording)
        .with_context(|| format!("opening the recording {}", what.recording.display()))?;
    let from_ns = what.from_s.map_or(0, swarm::time::s_to_ns);
    let to_ns = what.to_s.map_or(u64::MAX, swarm::time::s_to_ns);
    let chosen: Vec<&Recorded> = rec
        .messages()
        .filter(|m| (from_ns..=to_ns).contains(&m.publish_time_ns))
        .collect();
    let last_state = chosen
        .iter()
        .rposition(|m| m.topic == channels::WORLD_STATE.name());
    if chosen.is_empty() || last_state.is_none() {
        bail!(
            "{} holds no world state to replay between the times asked",
            what.recording.display()
        );
    }

    swarm::latency::set_enabled(topo.ipc.measure);
    let bus = Bus::open(&spec, &name, Capacity::for_robots(topo.robots.len()))?;
    let beams = topo
        .sensing
        .map_or(0, |s| (s.sonar.beams + s.infrared.beams) as usize);
    let mut outs: HashMap<&str, Option<Out>> = HashMap::new();
    for m in &chosen {
        if !outs.contains_key(m.topic.as_str()) {
            outs.insert(&m.topic, open(&bus, &m.topic, topo.robots.len(), beams)?);
        }
    }
    let goal = bus.subscribe_slice(&channels::DRIVER_GOAL, Role::Agent)?;
    let mut status = Heartbeat::new(&bus, Process::Replay)?;
    status.phase(msg::Phase::Ready)?;
    // The supervisor starts the run once every process is ready.
    let mut started = false;
    while !started {
        goal.for_each(|g, recs| started |= swarm::goal::is_start(g, recs))?;
        if started {
            break;
        }
        if !bus.sleep(Duration::from_millis(5)) {
            return Ok(());
        }
        status.beat()?;
    }
    status.phase(msg::Phase::Running)?;
    let first_log = chosen.iter().map(|m| m.log_time_ns).min().unwrap_or(0);
    loop {
        let began = Instant::now();
        for (i, m) in chosen.iter().enumerate() {
            let Some(Some(out)) = outs.get(m.topic.as_str()) else {
                continue;
            };
            let offset = m.log_time_ns.saturating_sub(first_log) as f64 / 1e9 / what.rate;
            let due = began + Duration::from_secs_f64(offset);
            let now = Instant::now();
            if due > now && !bus.sleep(due - now) {
                return Ok(());
            }
            // The last state ends the run, unless it loops; no other state does.
            let last = (m.topic == channels::WORLD_STATE.name())
                .then_some(Some(i) == last_state && !what.looped);
            send(out, m, last)?;
            status.published()?;
        }
        if !what.looped {
            return Ok(());
        }
    }
}
