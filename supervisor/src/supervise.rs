//! The supervision loop: one `poll(2)` over every live process's pidfd and output
//! pipe and the control socket, so that a death, a log line or a command is handled
//! the moment it happens; between them, every 10 ms at most, a look at the swarm's
//! channels (statuses, the world's state, the camera's frames).
//!
//! A death is handled in this order: the process is reaped and its last output
//! logged; the newest world state (or camera frame) is read before anything of the
//! dead process is cleaned up, for a replacement world (camera) to take up; iceoryx2
//! nodes of dead processes are cleaned; then the restart policy decides (a restart
//! asked by hand always wins), and the replacement starts at once or after its
//! back-off. A process whose name is held by another live process (an agent typed
//! in a terminal) is adopted, not started twice: its pidfd is watched like a child's.
//!
//! How it fits together: this file holds the loop (`start`, `follow`, `step`) and
//! carries out the decision on a death (`died`); the decisions themselves are pure,
//! in `policy` (a death) and `watch` (heartbeats, silences, a stuck swarm).
//! `lives` starts and adopts processes, `channels` reads what they publish, `end`
//! ends the run and hands over what the summary needs, and `control` is the
//! supervisor's side of the control verbs (`control::verbs`).

mod control;
mod end;
mod listen;
mod lives;

use crate::children::{describe, is_paused, signal_group, PidFd};
use crate::control::verbs::{self, Supervised};
use crate::control::Server;
use crate::formation::Tracker;
use crate::logs::{clock_stamp, Log};
use crate::policy::{self, Asked, Death, Decision, Restarts, RunPhase};
use crate::profile::Book;
use crate::summary::{DriverEntry, ExitStatus, FinalPose, RestartRecord};
use crate::watch::{self, Stall, STALL};
use anyhow::{bail, Result};
use indicatif::ProgressBar;
use std::collections::HashSet;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant, SystemTime};
use swarm::channel::{Bus, SlicePub, SliceSub, Sub};
use swarm::channels;
use swarm::goal::Command;
use swarm::msg::{
    self, Detection, FrameHeader, Goal, GoalCommand, GoalKind, GoalSource, Header, RobotTruth,
    Status, WorldStateHeader,
};
use swarm::process::{Process, Role};
use swarm::resume::WorldResume;
use swarm::run::{ProcessLock, RunSpec};
use swarm::time::monotonic_ns;
use swarm::topology::{Policy, Topology};

/// How long a process asked to stop has before SIGKILL.
pub const GRACE: Duration = Duration::from_secs(2);
/// Longest sleep between looks at the channels.
const TICK: Duration = Duration::from_millis(10);

/// Where a process is in its life.
#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Started, not heard from yet.
    Starting,
    /// Heard from.
    Running,
    /// Dead, restarting at `until`.
    Backoff { until: Instant },
    /// Stopped by hand: stays down until started.
    Stopped,
    /// Restarted too often: stays down until started or restarted by hand.
    GivenUp,
    /// Ended and not restarted (policy, or the run is ending).
    Exited,
}

/// Who started a live process.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Origin {
    Supervisor,
    Hand,
}

/// One life of a process.
struct Life {
    pid: u32,
    /// `None` for a process the supervisor did not start.
    child: Option<Child>,
    pidfd: PidFd,
    output: Option<File>,
    started: Instant,
    origin: Origin,
    /// Set when the supervisor asked it to stop: SIGKILL then.
    kill_at: Option<Instant>,
    /// The supervisor sent it SIGKILL after the grace: it did not leave when asked.
    killed: bool,
}

impl Life {
    /// SIGTERM (to a child's whole group) and SIGKILL after the grace. Then SIGCONT:
    /// a paused process (SIGSTOP, Ctrl-Z, a debugger) keeps SIGTERM pending until it
    /// runs again, and would otherwise be killed without writing its report.
    fn ask_to_leave(&mut self) {
        for sig in [libc::SIGTERM, libc::SIGCONT] {
            match self.child {
                Some(_) => signal_group(self.pid, sig),
                None => {
                    let _ = self.pidfd.signal(sig);
                }
            }
        }
        self.kill_at = Some(Instant::now() + GRACE);
    }
}

/// How a life ended.
#[derive(Debug, Clone)]
struct Exit {
    reason: String,
    success: bool,
    at: Instant,
    log: Vec<String>,
}

/// One process of the run, through all its lives.
struct Proc {
    process: Process,
    name: String,
    program: PathBuf,
    policy: Policy,
    log: Log,
    state: State,
    life: Option<Life>,
    asked: Asked,
    restarts: u32,
    /// Automatic restarts, for the back-off and the intensity limit.
    history: Restarts,
    exit: Option<Exit>,
    /// The death being recovered from: index into the run's restart records.
    recovering: Option<usize>,
    status_sub: Sub<Status>,
    status: Option<Status>,
    dead_pids: HashSet<u32>,
    rate_mark: Option<(Instant, u64)>,
    msgs_per_s: Option<f64>,
    /// When the live process's status was last heard.
    heard_at: Option<Instant>,
    /// The phase of the newest status read, and the transitions into `sensing` seen
    /// (a formation robot's activations, a lower bound: see `formation::Activations`).
    phase: Option<msg::Phase>,
    sensings: u64,
    /// Each life's (pid's) newest [`msg::Status::progress`]: a formation agent's
    /// own count of its activations.
    progress: std::collections::BTreeMap<u32, u64>,
}

/// How the run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ended {
    /// The world ran to the end of the scenario.
    Completed,
    /// Ctrl-C or SIGTERM.
    Interrupted,
    /// `supervisor shutdown`.
    Shutdown,
    /// A process was given up whose policy ends the run.
    GaveUp(String),
}

/// A command's row of the summary's timeline.
fn entry(c: &Command, issued_ns: u64, topo: &Topology) -> DriverEntry {
    let own = topo.algorithm.law;
    let shape = match c.kind {
        GoalKind::Run if own.is_formation() => Some((own, None)),
        _ => c.law_or(own).map(|l| (l, c.radius_m)),
    };
    DriverEntry {
        shape,
        source: match c.source {
            GoalSource::Supervisor => "supervisor",
            GoalSource::Driver => "driver",
        }
        .into(),
        number: c.number,
        command: c.describe(),
        at_s: (c.at_ns != 0).then_some(c.at_ns as f64 / 1e9),
        issued_s: issued_ns as f64 / 1e9,
        took_effect_s: None,
    }
}

/// How serious a lifecycle event is (Foxglove's log levels).
#[derive(Debug, Clone, Copy)]
enum Level {
    Info = 2,
    Warning = 3,
    Error = 4,
}

/// What the run leaves for its summary.
pub struct Outcome {
    pub exits: Vec<ExitStatus>,
    pub restarts: Vec<RestartRecord>,
    pub given_up: Vec<String>,
    pub timeline: Vec<DriverEntry>,
}

/// The supervisor of one run.
pub struct Supervisor<'a> {
    spec: &'a RunSpec,
    bus: &'a Bus,
    procs: Vec<Proc>,
    server: Server,
    state_sub: SliceSub<RobotTruth, WorldStateHeader>,
    frame_sub: SliceSub<Detection, FrameHeader>,
    /// `driver/goal`: the supervisor's own list (hold, run, `supervisor drive`),
    /// sent whole each time (see `swarm::goal`).
    goal: SlicePub<GoalCommand, Goal>,
    commands: Vec<Command>,
    /// The driver's schedule and `supervisor drive`'s commands, for the summary.
    timeline: Vec<DriverEntry>,
    topo: &'a Topology,
    /// `supervisor/event`: every lifecycle line of a process's log, for the recording.
    events: SlicePub<u8, msg::EventHeader>,
    last_state: Option<WorldResume>,
    last_frame: Option<FrameHeader>,
    camera_restarts: u32,
    /// The swarm was started (before, a death ends the run: it cannot start).
    started: bool,
    /// The last state of the run was published: nothing is restarted any more.
    ending: bool,
    end: Option<Ended>,
    records: Vec<RestartRecord>,
    run_start: Instant,
    bar: ProgressBar,
    /// Every process's latency snapshots, from the stats channel.
    stats_sub: SliceSub<u8, Header>,
    book: Book,
    own_stats_at: Instant,
    /// Formation laws: the true positions sampled for the figures of merit.
    formation: Option<Tracker>,
}

impl<'a> Supervisor<'a> {
    /// Opens the channels and the control socket; starts nothing yet.
    pub fn new(
        spec: &'a RunSpec,
        topo: &'a Topology,
        bus: &'a Bus,
        bins: &Path,
        bar: ProgressBar,
        run_start: Instant,
    ) -> Result<Supervisor<'a>> {
        let mut procs = Vec::new();
        let mut add = |process: Process| -> Result<()> {
            let name = process.to_string();
            let policy = *topo
                .supervision
                .policy(process)
                .expect("every process of the topology has a policy");
            procs.push(Proc {
                log: Log::open(&spec.run_dir, &name)?,
                process,
                name,
                program: bins.join(process.program()),
                policy,
                state: State::Exited,
                life: None,
                asked: Asked::Nothing,
                restarts: 0,
                history: Restarts::default(),
                exit: None,
                recovering: None,
                status_sub: bus.subscribe(&channels::status(process), Role::Supervisor)?,
                status: None,
                dead_pids: HashSet::new(),
                rate_mark: None,
                msgs_per_s: None,
                heard_at: None,
                phase: None,
                sensings: 0,
                progress: Default::default(),
            });
            Ok(())
        };
        if spec.overrides.replay.is_some() {
            // A replay run has one process: the recording published again.
            add(Process::Replay)?;
        } else {
            add(Process::World)?;
            if topo.camera.enabled {
                add(Process::Camera)?;
            }
            for r in &topo.robots {
                add(Process::Agent(r.id))?;
            }
            if !topo.driver.is_empty() {
                add(Process::Driver)?;
            }
            if topo.record.enabled {
                add(Process::Recorder)?;
            }
        }
        let goal = bus.publish_slice(&channels::DRIVER_GOAL, swarm::goal::MAX_GOAL_RECORDS)?;
        let timeline = if spec.overrides.replay.is_some() {
            Vec::new()
        } else {
            swarm::goal::schedule(&topo.driver)
                .iter()
                .map(|c| entry(c, 0, topo))
                .collect()
        };
        let mut sup = Supervisor {
            spec,
            bus,
            procs,
            server: Server::bind(&spec.run_dir)?,
            state_sub: bus.subscribe_slice(&channels::WORLD_STATE, Role::Supervisor)?,
            frame_sub: bus.subscribe_slice(&channels::CAMERA_FRAME, Role::Supervisor)?,
            goal,
            commands: Vec::new(),
            timeline,
            topo,
            events: bus.publish_slice(&channels::SUPERVISOR_EVENT, msg::MAX_EVENT_BYTES)?,
            last_state: None,
            last_frame: None,
            camera_restarts: 0,
            started: false,
            ending: false,
            end: None,
            records: Vec::new(),
            run_start,
            bar,
            stats_sub: bus.stats_subscriber()?,
            book: Book::default(),
            own_stats_at: Instant::now(),
            formation: Tracker::of(topo),
        };
        // Held until every process is ready.
        sup.command(GoalKind::Hold, None, None, 0)?;
        Ok(sup)
    }

    /// Adds a command to the supervisor's list and publishes the whole list; a
    /// command after the start's hold and run goes into the timeline, the log and the
    /// recording (`supervisor/event`). What it said, or why not.
    pub(crate) fn command(
        &mut self,
        kind: GoalKind,
        law: Option<swarm::topology::Law>,
        radius_m: Option<f64>,
        at_ns: u64,
    ) -> Result<String> {
        let issued_ns = self
            .last_state
            .as_ref()
            .map_or(0, |s| s.header.header.sim_time_ns);
        let c = Command {
            source: GoalSource::Supervisor,
            number: self.commands.len() as u32 + 1,
            kind,
            law,
            radius_m,
            at_ns,
            issued_ns,
            regions: Vec::new(),
        };
        let mut list = self.commands.clone();
        list.push(c.clone());
        let records = swarm::goal::list_records(&list).map_err(anyhow::Error::msg)?;
        self.goal.send_copy_waking(
            Goal::new(
                Header::new(list.len() as u64, issued_ns, msg::SENDER_SUPERVISOR),
                GoalSource::Supervisor,
            ),
            &records,
        )?;
        self.commands = list;
        let text = format!("supervisor command {}: {}", c.number, c.describe());
        if c.number > 2 {
            self.timeline.push(entry(&c, issued_ns, self.topo));
            self.say(text.clone());
            self.driver_event(&text);
        }
        Ok(text)
    }

    /// A driver command's line in the recording: as a lifecycle event of the driver.
    fn driver_event(&mut self, text: &str) {
        self.publish_event(Process::Driver, Level::Info, text);
    }

    /// A line on `supervisor/event` about `process`, stamped with the simulated time
    /// of the newest state read (a recording that cannot take it loses the line, not
    /// the run).
    fn publish_event(&mut self, process: Process, level: Level, text: &str) {
        let (process_kind, process_id) = process.wire();
        let sim_time_ns = self
            .last_state
            .as_ref()
            .map_or(0, |s| s.header.header.sim_time_ns);
        let header = msg::EventHeader {
            header: Header::new(0, sim_time_ns, msg::SENDER_SUPERVISOR),
            process_kind,
            process_id,
            level: level as u32,
            reserved: 0,
        };
        let bytes = &text.as_bytes()[..text.len().min(msg::MAX_EVENT_BYTES)];
        let _ = self.events.send_copy(header, bytes);
    }

    /// The commands due by the state at `sim_ns` took effect (as far as the
    /// supervisor's samples tell); a new shape resets the formation figures.
    fn took_effect(&mut self, sim_ns: u64) {
        let t = sim_ns as f64 / 1e9;
        let mut changed = Vec::new();
        for e in self
            .timeline
            .iter_mut()
            .filter(|e| e.took_effect_s.is_none())
        {
            let due = e.at_s.unwrap_or(e.issued_s);
            if t + 1e-12 >= due {
                e.took_effect_s = Some(t);
                changed.push((e.command.clone(), e.shape));
            }
        }
        for (text, shape) in changed {
            let text = format!("took effect by t = {t:.3} s: {text}");
            self.driver_event(&text);
            // The figures judge the shape asked for from now on.
            if let (Some(tracker), Some((law, radius))) = (self.formation.as_mut(), shape) {
                tracker.set_shape(law, radius);
            }
        }
    }

    /// The number of processes.
    pub fn len(&self) -> usize {
        self.procs.len()
    }

    fn say(&self, text: String) {
        let line = format!("{} {text}", clock_stamp(SystemTime::now()));
        self.bar.suspend(|| eprintln!("{line}"));
    }

    /// Starts every process, waits until all are ready, and starts the swarm.
    /// A process that dies before the start ends the run with its log's tail.
    pub fn start(&mut self) -> Result<bool> {
        let deadline = Instant::now() + Duration::from_secs(60);
        // The recorder first, and ready before the others start: their "started"
        // events and first messages are then in the recording.
        let recorder = self
            .procs
            .iter()
            .position(|p| p.process == Process::Recorder);
        if let Some(r) = recorder {
            self.launch(r, Origin::Supervisor)?;
            while self.procs[r].status.is_none_or(|s| s.phase().is_err())
                && self.procs[r].exit.is_none()
                && Instant::now() < deadline
            {
                self.step(Duration::from_millis(2))?;
            }
        }
        for i in (0..self.procs.len()).filter(|i| Some(*i) != recorder) {
            self.launch(i, Origin::Supervisor)?;
        }
        loop {
            self.step(Duration::from_millis(2))?;
            if let Some(p) = self.procs.iter().find(|p| p.exit.is_some()) {
                let e = p.exit.as_ref().expect("just found");
                bail!(
                    "{} {} before the swarm started:\n{}",
                    p.name,
                    e.reason,
                    e.log.join("\n")
                );
            }
            if self.end.is_some() {
                return Ok(false);
            }
            let ready = |p: &Proc| {
                p.status.is_some_and(|s| {
                    matches!(s.phase(), Ok(msg::Phase::Ready | msg::Phase::Running))
                })
            };
            if self.procs.iter().all(ready) {
                break;
            }
            if Instant::now() > deadline {
                let missing: Vec<&str> = self
                    .procs
                    .iter()
                    .filter(|p| !ready(p))
                    .map(|p| p.name.as_str())
                    .collect();
                bail!("not ready after 60 s: {missing:?}");
            }
        }
        self.started = true;
        self.command(GoalKind::Run, None, None, 0)?;
        Ok(true)
    }

    /// Follows the run to its end; `progress` is called with each new world state.
    pub fn follow(&mut self, mut progress: impl FnMut(f64, &[FinalPose])) -> Result<Ended> {
        let mut stall = Stall::new(Instant::now());
        loop {
            self.step(TICK)?;
            if let Some(end) = self.end.take() {
                return Ok(end);
            }
            let now = Instant::now();
            // Poses are copied out only when simulated time moved.
            let sim_ns = self
                .last_state
                .as_ref()
                .map(|s| s.header.header.sim_time_ns);
            if let Some(t) = sim_ns {
                self.took_effect(t);
            }
            if stall.sim_time(sim_ns, now) {
                if let Some((t, poses)) = self.final_poses() {
                    progress(t, &poses);
                }
            }
            let all_running = self.procs[0].life.is_some()
                && self.procs.iter().all(|p| p.state == State::Running);
            let paused = || {
                self.procs
                    .iter()
                    .filter_map(|p| p.life.as_ref())
                    .any(|l| is_paused(l.pid))
            };
            if stall.stuck(all_running, now, paused) {
                bail!("simulated time has not moved for {STALL:?}: the swarm is stuck");
            }
        }
    }

    /// One turn of the loop: waits up to `timeout` for a death, output or a command,
    /// handles what came, then looks at the channels and the back-off timers.
    fn step(&mut self, timeout: Duration) -> Result<()> {
        let now = Instant::now();
        let mut timeout = timeout;
        for p in &self.procs {
            if let State::Backoff { until } = p.state {
                timeout = timeout.min(until.saturating_duration_since(now));
            }
            if let Some(k) = p.life.as_ref().and_then(|l| l.kill_at) {
                timeout = timeout.min(k.saturating_duration_since(now));
            }
        }
        self.server.prune();
        // pollfds: [control..., (pidfd, output?) per live process]
        let mut fds: Vec<libc::pollfd> = self
            .server
            .interests()
            .into_iter()
            .map(|w| libc::pollfd {
                fd: w.fd,
                events: w.events,
                revents: 0,
            })
            .collect();
        let control_fds = fds.len();
        let mut owners = Vec::new();
        for (i, p) in self.procs.iter().enumerate() {
            if let Some(l) = &p.life {
                fds.push(libc::pollfd {
                    fd: l.pidfd.raw(),
                    events: libc::POLLIN,
                    revents: 0,
                });
                owners.push((i, true));
                if let Some(o) = &l.output {
                    use std::os::fd::AsRawFd;
                    fds.push(libc::pollfd {
                        fd: o.as_raw_fd(),
                        events: libc::POLLIN,
                        revents: 0,
                    });
                    owners.push((i, false));
                }
            }
        }
        // SAFETY: poll(2) over `fds.len()` initialised entries. EINTR (a signal) is
        // fine: the termination flag is checked below.
        unsafe {
            libc::poll(
                fds.as_mut_ptr(),
                fds.len() as libc::nfds_t,
                timeout.as_millis().min(i32::MAX as u128) as i32,
            );
        }
        let mut deaths = Vec::new();
        for (f, &(i, is_pidfd)) in fds[control_fds..].iter().zip(&owners) {
            if f.revents == 0 {
                continue;
            }
            if is_pidfd {
                deaths.push(i);
            } else {
                self.drain_output(i);
            }
        }
        for i in deaths {
            self.died(i)?;
        }
        if fds[..control_fds].iter().any(|f| f.revents != 0) {
            self.server.flush();
            let requests = self.server.poll();
            let answers = verbs::answer_all(self, requests);
            self.server.answer(answers);
        }
        self.look()?;
        let now = Instant::now();
        for i in 0..self.procs.len() {
            if let State::Backoff { until } = self.procs[i].state {
                if now >= until {
                    self.launch(i, Origin::Supervisor)?;
                }
            }
            if let Some(l) = &mut self.procs[i].life {
                if l.kill_at.is_some_and(|k| now >= k) {
                    l.kill_at = None;
                    l.killed = true;
                    let _ = l.pidfd.signal(libc::SIGKILL);
                }
            }
        }
        if self.bus.terminating() && self.end.is_none() {
            self.end = Some(Ended::Interrupted);
        }
        Ok(())
    }

    /// A lifecycle event of process `i`: into its log, and onto `supervisor/event`
    /// (a recording that cannot take it loses the line, not the run).
    fn lifecycle(&mut self, i: usize, level: Level, text: &str) {
        let p = &mut self.procs[i];
        p.log.event(text);
        let process = p.process;
        self.publish_event(process, level, text);
    }

    /// Process `i` ended: reap, log, keep what a replacement needs, clean, decide.
    fn died(&mut self, i: usize) -> Result<()> {
        let died_mono_ns = monotonic_ns();
        let Some(mut life) = self.procs[i].life.take() else {
            return Ok(());
        };
        let (reason, success, code) = match life.child.as_mut() {
            Some(c) => match c.wait() {
                Ok(status) => (describe(&status), status.success(), status.code()),
                Err(e) => (format!("could not be reaped: {e}"), false, None),
            },
            None => {
                let asked = self.ending || self.procs[i].asked != Asked::Nothing;
                let (reason, success) = policy::adopted_exit(life.killed, asked, GRACE);
                (reason, success, None)
            }
        };
        let p = &mut self.procs[i];
        if let Some(out) = &mut life.output {
            p.log.drain(life.pid, out);
        }
        let up = life.started.elapsed();
        let level = if success { Level::Info } else { Level::Warning };
        let text = format!("{reason} after {:.1} s", up.as_secs_f64());
        self.lifecycle(i, level, &text);
        let p = &mut self.procs[i];
        p.dead_pids.insert(life.pid);
        let exit = Exit {
            reason: reason.clone(),
            success,
            at: Instant::now(),
            log: p.log.tail(5),
        };
        p.exit = Some(exit);
        p.msgs_per_s = None;
        let name = p.name.clone();
        // What the dead process published last, before its memory is cleaned up.
        self.look_at_outputs()?;
        self.bus.cleanup_dead_nodes();

        let p = &mut self.procs[i];
        if policy::gave_way(code, life.origin == Origin::Supervisor) {
            if let Some(pid) = ProcessLock::holder(&self.spec.run_dir, &name) {
                return self.adopt(i, pid);
            }
        }
        let asked = std::mem::replace(&mut p.asked, Asked::Nothing);
        let death = Death {
            success,
            uptime: up,
            asked,
            // A replay run's one process plays the world's part: its end is the run's.
            world: matches!(p.process, Process::World | Process::Replay),
            run: RunPhase::of(self.started, self.end.is_some(), self.ending),
        };
        let policy = p.policy;
        let now = Instant::now();
        let pid = life.pid;
        let upt = up.as_secs_f64();
        match policy::decide(&policy, &mut p.history, &death, now) {
            Decision::Ends { completes_run } => {
                p.state = State::Exited;
                if completes_run {
                    self.end = Some(Ended::Completed);
                }
                Ok(())
            }
            Decision::Stopped => {
                p.state = State::Stopped;
                self.say(format!(
                    "{name} (pid {pid}) {reason}: stopped by hand, stays down"
                ));
                Ok(())
            }
            Decision::RestartAsked => {
                self.say(format!("{name} (pid {pid}) {reason}: restarting, as asked"));
                self.record(i, died_mono_ns, &reason, "hand", pid, 0.0);
                self.launch(i, Origin::Hand)
            }
            Decision::StaysDown { ends_run } => {
                p.state = State::Exited;
                self.say(format!(
                    "{name} (pid {pid}) {reason} after {upt:.1} s; stays down (restart = {})",
                    policy.restart.name()
                ));
                if ends_run {
                    self.end = Some(Ended::GaveUp(name));
                }
                Ok(())
            }
            Decision::GivenUp { restarts, ends_run } => {
                p.state = State::GivenUp;
                let text = format!(
                    "{name} (pid {pid}) {reason}: given up after {restarts} restarts within {:.0} s{}",
                    policy.intensity.window_s,
                    if ends_run {
                        "; the run ends"
                    } else {
                        "; the run goes on without it"
                    }
                );
                self.lifecycle(i, Level::Error, &text);
                self.say(text);
                if ends_run {
                    self.end = Some(Ended::GaveUp(name));
                }
                Ok(())
            }
            Decision::Restart { delay } => {
                let delay_s = delay.as_secs_f64();
                self.say(format!(
                    "{name} (pid {pid}) {reason} after {upt:.1} s; restarting{}",
                    if delay_s > 0.0 {
                        format!(" in {delay_s:.2} s")
                    } else {
                        " now".to_string()
                    }
                ));
                self.record(i, died_mono_ns, &reason, "policy", pid, delay_s);
                if delay.is_zero() {
                    self.launch(i, Origin::Supervisor)
                } else {
                    self.procs[i].state = State::Backoff { until: now + delay };
                    Ok(())
                }
            }
        }
    }

    fn record(
        &mut self,
        i: usize,
        died_mono_ns: u64,
        reason: &str,
        by: &str,
        pid: u32,
        delay: f64,
    ) {
        let sim_time_s = self.sim_time_s();
        let p = &mut self.procs[i];
        p.restarts += 1;
        self.records.push(RestartRecord {
            process: p.name.clone(),
            died_at_s: self.run_start.elapsed().as_secs_f64(),
            sim_time_s,
            reason: reason.to_string(),
            by: by.to_string(),
            old_pid: pid,
            new_pid: None,
            delay_s: delay,
            death_to_first_message_s: None,
            died_mono_ns,
        });
        p.recovering = Some(self.records.len() - 1);
    }
}

/// The state `status` shows, and how long a live process has been quiet if it is
/// shown `paused` or `silent` (`watch::quiet`).
fn shown_state(p: &Proc, now: Instant) -> (String, Option<f64>) {
    let Some(l) = &p.life else {
        return (state_name(p), None);
    };
    let quiet = now.duration_since(p.heard_at.unwrap_or(l.started));
    match watch::quiet(is_paused(l.pid), p.state == State::Running, quiet) {
        Some(shown) => (shown.into(), Some(quiet.as_secs_f64())),
        None => (state_name(p), None),
    }
}

fn state_name(p: &Proc) -> String {
    match p.state {
        State::Starting => "starting",
        State::Running => running_phase(p.status.map(|s| s.phase())),
        State::Backoff { .. } => "backoff",
        State::Stopped => "stopped",
        State::GivenUp => "given-up",
        State::Exited => "exited",
    }
    .to_string()
}

/// What a running process shows of the phase its status announced: the formation
/// robots' activation phases, or a rendezvous agent localising or leaving; `running`
/// otherwise (running its law, not heard yet, or an unknown phase).
fn running_phase(phase: Option<Result<msg::Phase, u32>>) -> &'static str {
    use msg::Phase;
    match phase {
        Some(Ok(Phase::Localising)) => "localising",
        Some(Ok(Phase::Stopping)) => "stopping",
        Some(Ok(Phase::Asleep)) => "asleep",
        Some(Ok(Phase::Sensing)) => "sensing",
        Some(Ok(Phase::Moving)) => "moving",
        Some(Ok(Phase::Avoiding)) => "avoiding",
        Some(Ok(Phase::AtGoal)) => "at goal",
        Some(Ok(Phase::Merging)) => "merging",
        Some(Ok(Phase::MergedAsleep)) => "merged, asleep",
        Some(Ok(Phase::SeekingSpace)) => "seeking space",
        Some(Ok(Phase::Balancing)) => "balancing",
        Some(Ok(Phase::ToWall)) => "to wall",
        Some(Ok(Phase::WallCorner0)) => "on wall",
        Some(Ok(Phase::WallCorner1)) => "on wall, 1 corner",
        Some(Ok(Phase::WallCorner2)) => "on wall, 2 corners",
        Some(Ok(Phase::ToCentre)) => "to centre",
        Some(Ok(Phase::Gathering)) => "gathering",
        Some(Ok(Phase::Ready | Phase::Running) | Err(_)) | None => "running",
    }
}

#[cfg(test)]
mod tests {
    use super::running_phase;
    use swarm::msg::Phase;

    #[test]
    fn status_shows_the_formation_phases_by_name() {
        let shown: Vec<&str> = Phase::ALL
            .iter()
            .map(|&p| running_phase(Some(Ok(p))))
            .collect();
        assert_eq!(
            shown,
            [
                "running",
                "localising",
                "running",
                "stopping",
                "asleep",
                "sensing",
                "moving",
                "avoiding",
                "at goal",
                "merging",
                "merged, asleep",
                "seeking space",
                "balancing",
                "to wall",
                "on wall",
                "on wall, 1 corner",
                "on wall, 2 corners",
                "to centre",
                "gathering"
            ]
        );
        assert_eq!(running_phase(Some(Err(42))), "running");
        assert_eq!(running_phase(None), "running");
    }
}
