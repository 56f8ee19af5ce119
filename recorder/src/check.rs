//! `replay --check agent-N`: a fresh agent process fed only what its recorded self
//! received (goals, ticks, its odometry, camera frames, its in-neighbours' poses),
//! one lockstep step at a time, and every command it sends compared with the
//! recorded one, bit for bit.
//!
//! The feed keeps the recorded run's order where it matters: before tick k the agent
//! has every frame delivered by t(k), its odometry of step k and its neighbours'
//! poses of step k (the same-step law reads them; the previous-step law those of
//! k - 1, which are in too); it answers tick k before tick k + 1 is sent, as the
//! world's barrier made it. The agent reads its topology from a run directory of
//! its own (the recording's topology, with `--set` changes), so a changed law is
//! checked against the old behaviour.

use crate::encode::{decode, decode_slice};
use crate::load::Recording;
use crate::RecordError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use swarm::channel::{Bus, Capacity};
use swarm::channels;
use swarm::msg::{Detection, FrameHeader, Goal, GoalCommand, Odometry, PoseMsg, Tick, WheelCmd};
use swarm::process::{Process, Role};
use swarm::run::RunSpec;
use swarm::topology::settings::with_settings;
use swarm::topology::{Mode, Topology};

/// What the recording holds for one agent, step by step.
struct Feed {
    goals: Vec<(Goal, Vec<GoalCommand>)>,
    ticks: Vec<Tick>,
    odometry: BTreeMap<u64, Odometry>,
    /// (delivery time, frame), in recorded order.
    frames: Vec<(FrameHeader, Vec<Detection>)>,
    neighbours: Vec<(u32, BTreeMap<u64, PoseMsg>)>,
    commands: BTreeMap<u64, WheelCmd>,
}

/// One command that differs from the recorded one.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    pub step: u64,
    pub sim_time_s: f64,
    /// (field, replayed, recorded), the fields that differ.
    pub fields: Vec<(&'static str, f64, f64)>,
}

/// How the check went.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    pub process: String,
    /// Steps whose command was compared.
    pub steps: u64,
    /// Steps whose command differs.
    pub differing: u64,
    pub first: Option<Difference>,
    /// The greatest difference of any field, over the run.
    pub largest: Option<(u64, &'static str, f64)>,
}

/// Why a check could not be run.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error("{0}")]
    Bad(String),
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    #[error(transparent)]
    Channel(#[from] swarm::channel::ChannelError),
}

fn bad(s: impl Into<String>) -> CheckError {
    CheckError::Bad(s.into())
}

/// The agent `name` names in `topo`, or why not.
pub fn agent_of(name: &str, topo: &Topology) -> Result<u32, CheckError> {
    let agents: Vec<String> = topo
        .robots
        .iter()
        .map(|r| Process::Agent(r.id).to_string())
        .collect();
    match Process::parse(name) {
        Some(Process::Agent(id)) if topo.robots.iter().any(|r| r.id == id) => Ok(id),
        Some(Process::Agent(_)) => Err(bad(format!(
            "{name} is not an agent of this run; its agents are {}",
            agents.join(", ")
        ))),
        _ => Err(bad(format!(
            "{name:?} is not an agent: --check takes agent-N (this run's: {})",
            agents.join(", ")
        ))),
    }
}

fn feed(rec: &Recording, topo: &Topology, id: u32) -> Result<Feed, RecordError> {
    let mut f = Feed {
        goals: Vec::new(),
        ticks: Vec::new(),
        odometry: BTreeMap::new(),
        frames: Vec::new(),
        neighbours: topo
            .graph
            .in_neighbours(id)
            .into_iter()
            .map(|j| (j, BTreeMap::new()))
            .collect(),
        commands: BTreeMap::new(),
    };
    let odometry = channels::ODOMETRY.of(id);
    let cmd = channels::CMD.of(id);
    let poses: Vec<String> = f
        .neighbours
        .iter()
        .map(|(j, _)| channels::POSE.of(*j).name().to_string())
        .collect();
    for m in rec.messages() {
        let t = m.topic.as_str();
        if t == channels::DRIVER_GOAL.name() {
            let s = decode_slice::<GoalCommand, Goal>(m)?;
            f.goals.push((s.header, s.records));
        } else if t == channels::CLOCK_TICK.name() {
            let tick: Tick = decode(m)?;
            // A restarted world announces a step again: the first announcement counts.
            if f.ticks
                .last()
                .is_none_or(|l| tick.header.seq > l.header.seq)
            {
                f.ticks.push(tick);
            }
        } else if t == odometry.name() {
            let o: Odometry = decode(m)?;
            f.odometry.entry(o.header.seq).or_insert(o);
        } else if t == channels::CAMERA_FRAME.name() {
            let s = decode_slice::<Detection, FrameHeader>(m)?;
            f.frames.push((s.header, s.records));
        } else if t == cmd.name() {
            let c: WheelCmd = decode(m)?;
            f.commands.entry(c.header.seq).or_insert(c);
        } else if let Some(i) = poses.iter().position(|p| p == t) {
            let p: PoseMsg = decode(m)?;
            f.neighbours[i].1.entry(p.header.seq).or_insert(p);
        }
    }
    Ok(f)
}

/// The fields of two commands that differ (bit for bit).
fn compare(replayed: &WheelCmd, recorded: &WheelCmd) -> Vec<(&'static str, f64, f64)> {
    let mut out = Vec::new();
    let mut field = |name, a: f64, b: f64| {
        if a.to_bits() != b.to_bits() {
            out.push((name, a, b));
        }
    };
    field("kind", f64::from(replayed.kind), f64::from(recorded.kind));
    field("left_m_s", replayed.left_m_s, recorded.left_m_s);
    field("right_m_s", replayed.right_m_s, recorded.right_m_s);
    field("vx_m_s", replayed.vx_m_s, recorded.vx_m_s);
    field("vy_m_s", replayed.vy_m_s, recorded.vy_m_s);
    out
}

/// A fresh run directory for the checked agent, beside the recording's, removed
/// when dropped (with the run's shared memory).
struct Scratch {
    dir: PathBuf,
    spec: Option<RunSpec>,
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if let Some(s) = &self.spec {
            s.remove_shared_memory();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
        // `checks/` itself, once no other check is in it.
        if let Some(parent) = self.dir.parent() {
            let _ = std::fs::remove_dir(parent);
        }
    }
}

/// How long the agent may take over one step (or to start) before the check gives up.
const STEP_LIMIT: Duration = Duration::from_secs(30);

/// Runs the check of `name` against the recording at `path`: `agent` is the agent
/// program, `sets` the topology changes.
pub fn check(
    path: &Path,
    name: &str,
    sets: &[String],
    agent: &Path,
) -> Result<CheckReport, CheckError> {
    let rec = Recording::open(path)?;
    let original = rec.topology()?;
    if original.timing.mode != Mode::Lockstep {
        return Err(bad(format!(
            "{} is a realtime recording: a check replays lockstep steps, whose every command the agent must repeat; record the run with --mode lockstep",
            path.display()
        )));
    }
    let id = agent_of(name, &original)?;
    let text = rec
        .topology_text()
        .ok_or_else(|| RecordError::NoTopology(rec.path.clone()))?;
    let changed = with_settings(&text, sets).map_err(|e| bad(e.to_string()))?;
    let topo = swarm::topology::load_str(&changed, "the topology with --set")
        .map_err(|e| bad(format!("{e}")))?;
    let f = feed(&rec, &original, id)?;
    if f.ticks.is_empty() || f.commands.is_empty() {
        return Err(bad(format!(
            "{} holds no ticks or no commands of {name}: nothing to check",
            path.display()
        )));
    }

    let base = if path.is_dir() {
        path
    } else {
        path.parent().unwrap_or(Path::new("."))
    };
    let dir = base
        .join("checks")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| CheckError::Io(dir.display().to_string(), e))?;
    let mut scratch = Scratch {
        dir: dir.clone(),
        spec: None,
    };
    let topo_file = dir.join(swarm::run::TOPOLOGY_FILE);
    std::fs::write(&topo_file, &changed)
        .map_err(|e| CheckError::Io(topo_file.display().to_string(), e))?;
    let mut overrides = rec.spec().map(|s| s.overrides).unwrap_or_default();
    overrides.record = Some(false);
    let spec = RunSpec::create(&dir, overrides)
        .map_err(|e| CheckError::Io(dir.display().to_string(), e))?;
    scratch.spec = Some(spec.clone());

    // Every port is closed before the scratch run's shared memory is removed.
    let report = run_agent(&spec, &topo, &f, id, name, agent, &dir);
    drop(scratch);
    report
}

/// Opens the replay's ports in the scratch run, starts the agent, drives it.
fn run_agent(
    spec: &RunSpec,
    topo: &Topology,
    f: &Feed,
    id: u32,
    name: &str,
    agent: &Path,
    dir: &Path,
) -> Result<CheckReport, CheckError> {
    let bus = Bus::open(spec, "replay", Capacity::for_robots(topo.robots.len()))?;
    let goal = bus.publish_slice(&channels::DRIVER_GOAL, swarm::goal::MAX_GOAL_RECORDS)?;
    let tick = bus.publish(&channels::CLOCK_TICK)?;
    let odometry = bus.publish(&channels::ODOMETRY.of(id))?;
    let frames = bus.publish_slice(&channels::CAMERA_FRAME, topo.robots.len())?;
    let mut poses = Vec::new();
    for (j, _) in &f.neighbours {
        poses.push(bus.publish(&channels::POSE.of(*j))?);
    }
    let cmd = bus.subscribe(&channels::CMD.of(id), Role::World)?;
    let status = bus.subscribe(&channels::status(Process::Agent(id)), Role::Supervisor)?;

    let log_path = dir.join("agent.log");
    let log = std::fs::File::create(&log_path)
        .map_err(|e| CheckError::Io(log_path.display().to_string(), e))?;
    let err_log = log
        .try_clone()
        .map_err(|e| CheckError::Io(log_path.display().to_string(), e))?;
    let mut child = std::process::Command::new(agent)
        .args(Process::Agent(id).args(dir, None))
        .stdout(log)
        .stderr(err_log)
        .spawn()
        .map_err(|e| CheckError::Io(agent.display().to_string(), e))?;
    let result = drive(
        f, &tick, &goal, &odometry, &frames, &poses, &cmd, &status, name,
    );
    // Asked to leave in any case (the last tick ends it; a failed check does not).
    // SAFETY: signalling our own child by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let _ = child.wait();
    let mut report = result.map_err(|e| {
        let log = std::fs::read_to_string(&log_path).unwrap_or_default();
        match e {
            CheckError::Bad(m) => bad(format!("{m}\n{name}'s output:\n{log}")),
            other => other,
        }
    })?;
    report.process = name.to_string();
    Ok(report)
}

#[allow(clippy::too_many_arguments)]
fn drive(
    f: &Feed,
    tick: &swarm::channel::Pub<Tick>,
    goal: &swarm::channel::SlicePub<GoalCommand, Goal>,
    odometry: &swarm::channel::Pub<Odometry>,
    frames: &swarm::channel::SlicePub<Detection, FrameHeader>,
    poses: &[swarm::channel::Pub<PoseMsg>],
    cmd: &swarm::channel::Sub<WheelCmd>,
    status: &swarm::channel::Sub<swarm::msg::Status>,
    name: &str,
) -> Result<CheckReport, CheckError> {
    // The agent has its ports once it says it is ready: then nothing sent is missed.
    let deadline = Instant::now() + STEP_LIMIT;
    while status.latest()?.is_none() {
        if Instant::now() > deadline {
            return Err(bad(format!("{name} did not start within {STEP_LIMIT:?}")));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // Every list as recorded, each source's in its header: the agent's book keeps
    // them apart as its recorded self's did.
    for (g, recs) in &f.goals {
        goal.send_copy_waking(*g, recs)?;
    }
    let mut report = CheckReport {
        process: String::new(),
        steps: 0,
        differing: 0,
        first: None,
        largest: None,
    };
    let mut next_frame = 0;
    for t in &f.ticks {
        let k = t.header.seq;
        while let Some((h, d)) = f.frames.get(next_frame) {
            if h.header.sim_time_ns > t.header.sim_time_ns {
                break;
            }
            frames.send_copy(*h, d)?;
            next_frame += 1;
        }
        if let Some(o) = f.odometry.get(&k) {
            odometry.send(*o)?;
        }
        for ((_, recorded), p) in f.neighbours.iter().zip(poses) {
            if let Some(m) = recorded.get(&k) {
                p.send(*m)?;
            }
        }
        tick.send(*t)?;
        if t.last != 0 {
            break;
        }
        let Some(recorded) = f.commands.get(&k) else {
            continue;
        };
        let deadline = Instant::now() + STEP_LIMIT;
        let replayed = loop {
            let mut got = None;
            cmd.for_each(|c| {
                if c.header.seq == k {
                    got = Some(c);
                }
            })?;
            if let Some(c) = got {
                break c;
            }
            if Instant::now() > deadline {
                return Err(bad(format!(
                    "{name} sent no command for step {k} within {STEP_LIMIT:?}"
                )));
            }
            std::thread::sleep(Duration::from_micros(50));
        };
        report.steps += 1;
        let fields = compare(&replayed, recorded);
        if fields.is_empty() {
            continue;
        }
        report.differing += 1;
        for (field, a, b) in &fields {
            let d = (a - b).abs();
            if report.largest.is_none_or(|(_, _, m)| d > m) {
                report.largest = Some((k, field, d));
            }
        }
        if report.first.is_none() {
            report.first = Some(Difference {
                step: k,
                sim_time_s: t.header.sim_time_s(),
                fields,
            });
        }
    }
    Ok(report)
}
