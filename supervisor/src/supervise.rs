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

use crate::children::{describe, is_paused, signal_group, signal_name, spawn, PidFd};
use crate::control::{Request, Response, Row, Server};
use crate::logs::{clock_stamp, Log};
use crate::policy::{self, Asked, Death, Decision, Restarts, RunPhase};
use crate::profile::{Book, Report};
use crate::summary::{ExitStatus, FinalPose, RestartRecord};
use anyhow::{bail, Result};
use indicatif::ProgressBar;
use std::collections::HashSet;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Child;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};
use swarm::channel::{Bus, Pub, SliceSub, Sub};
use swarm::msg::{
    self, names, Detection, FrameHeader, Goal, Header, RobotTruth, Status, WorldStateHeader,
};
use swarm::resume::{CameraResume, WorldResume};
use swarm::run::{ProcessLock, RunSpec, EXIT_ALREADY_RUNNING};
use swarm::time::monotonic_ns;
use swarm::topology::{Policy, Restart, Topology};

/// How long a process asked to stop has before SIGKILL.
pub const GRACE: Duration = Duration::from_secs(2);
/// Longest sleep between looks at the channels.
const TICK: Duration = Duration::from_millis(10);
/// Simulated time standing still this long, with the world up, is a stuck swarm.
const STALL: Duration = Duration::from_secs(60);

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
    name: String,
    program: PathBuf,
    args: Vec<String>,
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

/// What the run leaves for its summary.
pub struct Outcome {
    pub exits: Vec<ExitStatus>,
    pub restarts: Vec<RestartRecord>,
    pub given_up: Vec<String>,
}

/// The supervisor of one run.
pub struct Supervisor<'a> {
    spec: &'a RunSpec,
    bus: &'a Bus,
    procs: Vec<Proc>,
    server: Server,
    state_sub: SliceSub<RobotTruth, WorldStateHeader>,
    frame_sub: SliceSub<Detection, FrameHeader>,
    goal: Pub<Goal>,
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
        let run_arg = spec.run_dir.to_string_lossy().into_owned();
        let mut procs = Vec::new();
        let mut add = |name: String, bin: &str, extra: Vec<String>, status: &str| -> Result<()> {
            let mut args = vec!["--run".to_string(), run_arg.clone()];
            args.extend(extra);
            let policy = *topo
                .supervision
                .policy(&name)
                .expect("every process of the topology has a policy");
            procs.push(Proc {
                log: Log::open(&spec.run_dir, &name)?,
                name,
                program: bins.join(bin),
                args,
                policy,
                state: State::Exited,
                life: None,
                asked: Asked::Nothing,
                restarts: 0,
                history: Restarts::default(),
                exit: None,
                recovering: None,
                status_sub: bus.polled_subscriber(status)?,
                status: None,
                dead_pids: HashSet::new(),
                rate_mark: None,
                msgs_per_s: None,
                heard_at: None,
            });
            Ok(())
        };
        add("world".into(), "world", vec![], names::WORLD_STATUS)?;
        if topo.camera.enabled {
            add("camera".into(), "camera", vec![], names::CAMERA_STATUS)?;
        }
        for r in &topo.robots {
            add(
                format!("agent-{}", r.id),
                "agent",
                vec!["--id".into(), r.id.to_string()],
                &names::status(r.id),
            )?;
        }
        let goal = bus.publisher(names::DRIVER_GOAL)?;
        goal.send(Goal {
            header: Header::new(0, 0, msg::SENDER_SUPERVISOR),
            kind: msg::GoalKind::Hold.into(),
            reserved: 0,
        })?;
        Ok(Supervisor {
            spec,
            bus,
            procs,
            server: Server::bind(&spec.run_dir)?,
            state_sub: bus.polled_slice_subscriber(names::WORLD_STATE)?.sampled(),
            frame_sub: bus.polled_slice_subscriber(names::CAMERA_FRAME)?.sampled(),
            goal,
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
        })
    }

    /// Takes the latency snapshots that came, and every period one of its own (so
    /// that its pairs have a last period too).
    fn read_stats(&mut self) -> Result<()> {
        let book = &mut self.book;
        self.stats_sub
            .for_each(|_, bytes| book.add_encoded(bytes))?;
        if self.own_stats_at.elapsed() >= swarm::latency::STATS_PERIOD {
            self.own_stats_at = Instant::now();
            self.book.add(swarm::latency::snapshot());
        }
        Ok(())
    }

    /// The run's latency profile so far (after `stop_all`: the whole run's, every
    /// process's last word included).
    pub fn latency_report(&mut self, recent: bool) -> Result<Report> {
        self.read_stats()?;
        Ok(self.book.report(swarm::latency::snapshot(), recent))
    }

    /// The number of processes.
    pub fn len(&self) -> usize {
        self.procs.len()
    }

    /// The newest world state read: what the summary falls back on when the world
    /// could not write its own report (it was given up, say).
    pub fn last_world_state(&self) -> Option<&WorldResume> {
        self.last_state.as_ref()
    }

    /// The camera's totals as its newest frame said them: what the summary falls back
    /// on when the camera could not write its own report.
    pub fn last_camera_report(&self) -> Option<crate::summary::CameraReport> {
        self.last_frame
            .as_ref()
            .map(crate::summary::CameraReport::from_frame)
    }

    /// The newest world state read, as poses.
    pub fn final_poses(&self) -> Option<(f64, Vec<FinalPose>)> {
        let s = self.last_state.as_ref()?;
        Some((
            s.header.header.sim_time_s(),
            s.robots.iter().map(FinalPose::of).collect(),
        ))
    }

    fn say(&self, text: String) {
        let line = format!("{} {text}", clock_stamp(SystemTime::now()));
        self.bar.suspend(|| eprintln!("{line}"));
    }

    /// Starts every process, waits until all are ready, and starts the swarm.
    /// A process that dies before the start ends the run with its log's tail.
    pub fn start(&mut self) -> Result<bool> {
        for i in 0..self.procs.len() {
            self.launch(i, Origin::Supervisor)?;
        }
        let deadline = Instant::now() + Duration::from_secs(60);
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
        self.goal.send(Goal {
            header: Header::new(1, 0, msg::SENDER_SUPERVISOR),
            kind: msg::GoalKind::Run.into(),
            reserved: 0,
        })?;
        Ok(true)
    }

    /// Follows the run to its end; `progress` is called with each new world state.
    pub fn follow(&mut self, mut progress: impl FnMut(f64, &[FinalPose])) -> Result<Ended> {
        let mut last_sim = u64::MAX;
        let mut last_move = Instant::now();
        loop {
            self.step(TICK)?;
            if let Some(end) = self.end.take() {
                return Ok(end);
            }
            // Poses are copied out only when simulated time moved.
            let now_sim = self
                .last_state
                .as_ref()
                .map(|s| s.header.header.sim_time_ns);
            if let Some(ns) = now_sim.filter(|ns| *ns != last_sim) {
                last_sim = ns;
                last_move = Instant::now();
                if let Some((t, poses)) = self.final_poses() {
                    progress(t, &poses);
                }
            }
            let world_up = self.procs[0].life.is_some();
            if !world_up || self.procs.iter().any(|p| p.state != State::Running) {
                last_move = Instant::now();
            }
            if last_move.elapsed() > STALL {
                // A paused process (a debugger, Ctrl-Z) holds the swarm up on purpose.
                let paused = self
                    .procs
                    .iter()
                    .filter_map(|p| p.life.as_ref())
                    .any(|l| is_paused(l.pid));
                if !paused {
                    bail!("simulated time has not moved for {STALL:?}: the swarm is stuck");
                }
                last_move = Instant::now();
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
            // Clients that asked the same question at once share one answer (a burst
            // of `latency --pairs` costs one report, not one each).
            let mut asked: Vec<(Request, Arc<[u8]>)> = Vec::new();
            let mut answers = Vec::with_capacity(requests.len());
            for (c, r) in requests {
                let text = match r {
                    Ok(r) if r.is_query() => match asked.iter().find(|(q, _)| *q == r) {
                        Some((_, text)) => text.clone(),
                        None => {
                            let text = Server::encode(&self.handle(r.clone()));
                            asked.push((r, text.clone()));
                            text
                        }
                    },
                    Ok(r) => Server::encode(&self.handle(r)),
                    Err(e) => Server::encode(&Response::refuse(e)),
                };
                answers.push((c, text));
            }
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

    fn drain_output(&mut self, i: usize) {
        let p = &mut self.procs[i];
        if let Some(l) = &mut p.life {
            if let Some(out) = &mut l.output {
                if p.log.drain(l.pid, out) {
                    l.output = None;
                }
            }
        }
    }

    /// The channels: the newest world state and camera frame (kept for a
    /// replacement), each process's status (who is alive, how busy, when a
    /// replacement first spoke); the goal handed to processes that joined.
    fn look(&mut self) -> Result<()> {
        self.look_at_outputs()?;
        self.read_stats()?;
        self.goal.update_connections()?;
        let now = Instant::now();
        for i in 0..self.procs.len() {
            let mut heard = None;
            let p = &mut self.procs[i];
            p.status_sub.for_each(|s| {
                if !p.dead_pids.contains(&s.pid) {
                    heard = Some(s);
                }
            })?;
            let Some(s) = heard else { continue };
            let live_pid = p.life.as_ref().map(|l| l.pid);
            if live_pid == Some(s.pid) {
                self.heard(i, s, now);
            } else if live_pid.is_none() && s.phase() != Ok(msg::Phase::Stopping) {
                // Someone started it by hand while it was down.
                if PidFd::open(s.pid).is_ok_and(|fd| !fd.ended()) {
                    self.adopt(i, s.pid)?;
                    self.heard(i, s, now);
                }
            }
        }
        Ok(())
    }

    fn heard(&mut self, i: usize, s: Status, now: Instant) {
        let p = &mut self.procs[i];
        if p.state == State::Starting {
            p.state = State::Running;
        }
        p.heard_at = Some(now);
        match p.rate_mark {
            Some((t, n)) if now.duration_since(t) >= Duration::from_secs(1) => {
                p.msgs_per_s = Some(s.sent.saturating_sub(n) as f64 / (now - t).as_secs_f64());
                p.rate_mark = Some((now, s.sent));
            }
            None => p.rate_mark = Some((now, s.sent)),
            _ => {}
        }
        p.status = Some(s);
        if s.first_publish_mono_ns != 0 {
            if let Some(r) = p.recovering.take() {
                let rec = &mut self.records[r];
                rec.death_to_first_message_s =
                    Some(s.first_publish_mono_ns.saturating_sub(rec.died_mono_ns) as f64 * 1e-9);
                let text = format!(
                    "{} (pid {}) is back: first message {:.1} ms after the death",
                    rec.process,
                    s.pid,
                    rec.death_to_first_message_s.unwrap_or(0.0) * 1e3
                );
                self.say(text);
            }
        }
    }

    /// Starts process `i` (or adopts the live process that already holds its name).
    fn launch(&mut self, i: usize, origin: Origin) -> Result<()> {
        let name = self.procs[i].name.clone();
        if let Some(pid) = ProcessLock::holder(&self.spec.run_dir, &name) {
            if pid != 0 && PidFd::open(pid).is_ok_and(|fd| !fd.ended()) {
                return self.adopt(i, pid);
            }
        }
        let mut args = self.procs[i].args.clone();
        if let Some(resume) = self.resume_file(&name)? {
            args.push("--resume".into());
            args.push(resume.to_string_lossy().into_owned());
        }
        let p = &mut self.procs[i];
        let s = spawn(&name, &p.program, &args)?;
        let pid = s.child.id();
        let again = p.exit.is_some();
        p.log.event(&format!(
            "{} pid {pid}{}",
            if again { "restarted as" } else { "started as" },
            match origin {
                Origin::Hand => " (asked by hand)",
                Origin::Supervisor => "",
            }
        ));
        p.life = Some(Life {
            pid,
            child: Some(s.child),
            pidfd: s.pidfd,
            output: Some(s.output),
            started: Instant::now(),
            origin: Origin::Supervisor,
            kill_at: None,
            killed: false,
        });
        p.state = State::Starting;
        p.status = None;
        p.rate_mark = None;
        p.msgs_per_s = None;
        p.heard_at = None;
        if let Some(r) = p.recovering {
            self.records[r].new_pid = Some(pid);
        }
        if again {
            self.say(format!("{name} restarted: pid {pid}"));
        }
        Ok(())
    }

    /// A replacement world or camera takes up where the dead one was.
    fn resume_file(&mut self, name: &str) -> Result<Option<PathBuf>> {
        let dir = self.spec.run_dir.join("resume");
        match name {
            "world" if self.procs[0].exit.is_some() => {
                let Some(state) = &self.last_state else {
                    return Ok(None);
                };
                std::fs::create_dir_all(&dir)?;
                let path = dir.join("world.json");
                swarm::resume::write(&path, state)?;
                Ok(Some(path))
            }
            "camera" => {
                let Some(header) = self.last_frame else {
                    return Ok(None);
                };
                self.camera_restarts += 1;
                std::fs::create_dir_all(&dir)?;
                let path = dir.join("camera.json");
                swarm::resume::write(
                    &path,
                    &CameraResume {
                        header,
                        restarts: self.camera_restarts,
                    },
                )?;
                Ok(Some(path))
            }
            _ => Ok(None),
        }
    }

    /// Watches a live process that someone else started.
    fn adopt(&mut self, i: usize, pid: u32) -> Result<()> {
        let pidfd = PidFd::open(pid)?;
        let p = &mut self.procs[i];
        p.log.event(&format!(
            "pid {pid} joined: started outside the supervisor (its output stays in its own terminal)"
        ));
        p.life = Some(Life {
            pid,
            child: None,
            pidfd,
            output: None,
            started: Instant::now(),
            origin: Origin::Hand,
            kill_at: None,
            killed: false,
        });
        p.state = State::Starting;
        p.status = None;
        p.rate_mark = None;
        p.msgs_per_s = None;
        p.heard_at = None;
        if let Some(r) = p.recovering {
            self.records[r].new_pid = Some(pid);
            self.records[r].by = "hand".into();
        }
        let name = p.name.clone();
        self.say(format!(
            "{name}: pid {pid}, started by hand, joined the run; not starting another"
        ));
        Ok(())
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
            // Not our child: its status went to its own parent. Asked to stop, it did,
            // unless it had to be killed.
            None if life.killed => (
                format!(
                    "killed by SIGKILL after the grace of {:.0} s (started by hand)",
                    GRACE.as_secs_f64()
                ),
                false,
                None,
            ),
            None => (
                "ended (started by hand: its exit status went to its own parent)".to_string(),
                self.ending || self.procs[i].asked != Asked::Nothing,
                None,
            ),
        };
        let p = &mut self.procs[i];
        if let Some(out) = &mut life.output {
            p.log.drain(life.pid, out);
        }
        let up = life.started.elapsed();
        p.log
            .event(&format!("{reason} after {:.1} s", up.as_secs_f64()));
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
        if code == Some(i32::from(EXIT_ALREADY_RUNNING)) && life.origin == Origin::Supervisor {
            if let Some(pid) = ProcessLock::holder(&self.spec.run_dir, &name) {
                return self.adopt(i, pid);
            }
        }
        let asked = std::mem::replace(&mut p.asked, Asked::Nothing);
        let run = if !self.started {
            RunPhase::Starting
        } else if self.end.is_some() {
            RunPhase::Ending
        } else if self.ending {
            RunPhase::LastState
        } else {
            RunPhase::Running
        };
        let death = Death {
            success,
            uptime: up,
            asked,
            world: name == "world",
            run,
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
                    restart_name(policy.restart)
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
                p.log.event(&text);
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

    fn look_at_outputs(&mut self) -> Result<()> {
        let mut newest = None;
        self.state_sub.for_each(|h, robots| {
            newest = Some(WorldResume {
                header: *h,
                robots: robots.to_vec(),
            });
        })?;
        if let Some(s) = newest {
            if s.header.last != 0 {
                self.ending = true;
            }
            self.last_state = Some(s);
        }
        let mut frame = None;
        self.frame_sub.for_each(|h, _| frame = Some(*h))?;
        if frame.is_some() {
            self.last_frame = frame;
        }
        Ok(())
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
        let p = &mut self.procs[i];
        p.restarts += 1;
        self.records.push(RestartRecord {
            process: p.name.clone(),
            died_at_s: self.run_start.elapsed().as_secs_f64(),
            sim_time_s: self
                .last_state
                .as_ref()
                .map_or(0.0, |s| s.header.header.sim_time_s()),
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

    fn find(&self, name: &str) -> Result<usize, Response> {
        self.procs
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.procs.iter().map(|p| p.name.as_str()).collect();
                Response::refuse(format!(
                    "no process {name:?} in this run (processes: {})",
                    names.join(", ")
                ))
            })
    }

    /// Asks the live process `i` to stop: SIGTERM now, SIGKILL after the grace.
    fn terminate(&mut self, i: usize) {
        if let Some(l) = &mut self.procs[i].life {
            l.ask_to_leave();
        }
    }

    /// One control request.
    fn handle(&mut self, r: Request) -> Response {
        match r {
            Request::Status => self.status(),
            Request::Latency { pairs, recent } => match self.latency_report(recent) {
                Ok(report) => {
                    let mut r = Response::done("");
                    r.run_dir = self.spec.run_dir.clone();
                    r.sim_time_s = self.sim_time_s();
                    r.latency = Some(Box::new(if pairs {
                        report
                    } else {
                        report.without_pairs()
                    }));
                    r
                }
                Err(e) => Response::refuse(format!("reading the statistics: {e:#}")),
            },
            Request::Shutdown => {
                self.end = Some(Ended::Shutdown);
                self.say("shutdown asked over the control socket".into());
                Response::done("shutting the swarm down")
            }
            Request::Kill { name, signal } => match self.find(&name) {
                Err(e) => e,
                Ok(i) => match &self.procs[i].life {
                    None => Response::refuse(format!("{name} is not running")),
                    Some(l) => match l.pidfd.signal(signal) {
                        Ok(()) => Response::done(format!(
                            "sent {} to {name} (pid {})",
                            signal_name(signal),
                            l.pid
                        )),
                        Err(e) => Response::refuse(format!("signalling {name}: {e}")),
                    },
                },
            },
            Request::Restart { name } => match self.find(&name) {
                Err(e) => e,
                Ok(i) => {
                    if self.ending {
                        return Response::refuse("the run is ending");
                    }
                    let p = &mut self.procs[i];
                    // A restart by hand is never refused: it clears the limits too.
                    p.history.clear();
                    if p.life.is_some() {
                        p.asked = Asked::Restart;
                        self.terminate(i);
                        Response::done(format!("restarting {name}"))
                    } else {
                        match self.launch(i, Origin::Hand) {
                            Ok(()) => Response::done(format!("started {name}")),
                            Err(e) => Response::refuse(format!("starting {name}: {e:#}")),
                        }
                    }
                }
            },
            Request::Stop { name } => match self.find(&name) {
                Err(e) => e,
                Ok(i) => {
                    let p = &mut self.procs[i];
                    if p.life.is_some() {
                        p.asked = Asked::Stop;
                        self.terminate(i);
                        Response::done(format!("stopping {name}"))
                    } else {
                        let was = state_name(p);
                        p.state = State::Stopped;
                        Response::done(format!("{name} was {was}; it stays down"))
                    }
                }
            },
            Request::Start { name } => match self.find(&name) {
                Err(e) => e,
                Ok(i) => {
                    if self.ending {
                        return Response::refuse("the run is ending");
                    }
                    if let Some(l) = &self.procs[i].life {
                        return Response::refuse(format!(
                            "{name} is already running (pid {})",
                            l.pid
                        ));
                    }
                    self.procs[i].history.clear();
                    match self.launch(i, Origin::Hand) {
                        Ok(()) => Response::done(format!("started {name}")),
                        Err(e) => Response::refuse(format!("starting {name}: {e:#}")),
                    }
                }
            },
        }
    }

    /// The newest simulated time the world published.
    fn sim_time_s(&self) -> f64 {
        self.last_state
            .as_ref()
            .map_or(0.0, |s| s.header.header.sim_time_s())
    }

    fn status(&self) -> Response {
        let now = Instant::now();
        let mut r = Response::done("");
        r.run_dir = self.spec.run_dir.clone();
        r.sim_time_s = self.sim_time_s();
        r.processes = self
            .procs
            .iter()
            .map(|p| {
                let (state, silent_s) = shown_state(p, now);
                Row {
                    name: p.name.clone(),
                    pid: p.life.as_ref().map(|l| l.pid),
                    state,
                    silent_s,
                    started_by: p.life.as_ref().map(|l| match l.origin {
                        Origin::Hand => "hand".to_string(),
                        Origin::Supervisor => "supervisor".to_string(),
                    }),
                    uptime_s: p.life.as_ref().map(|l| (now - l.started).as_secs_f64()),
                    restarts: p.restarts,
                    last_exit: p.exit.as_ref().map(|e| e.reason.clone()),
                    last_exit_ago_s: p.exit.as_ref().map(|e| (now - e.at).as_secs_f64()),
                    last_exit_log: p.exit.as_ref().map(|e| e.log.clone()).unwrap_or_default(),
                    // A rate last measured before a silence is not the rate now.
                    msgs_per_s: p.msgs_per_s.filter(|_| silent_s.is_none()),
                    first_publish_mono_ns: p
                        .status
                        .map(|s| s.first_publish_mono_ns)
                        .filter(|t| *t != 0),
                }
            })
            .collect();
        r
    }

    /// Ends the run: SIGTERM to every live process (a child's whole group), a grace
    /// period while their output is still logged, SIGKILL to what is left, every
    /// child reaped. Returns how each process ended.
    pub fn stop_all(&mut self) -> Result<Outcome> {
        self.ending = true;
        for p in &mut self.procs {
            if let Some(l) = &mut p.life {
                l.ask_to_leave();
            }
        }
        let deadline = Instant::now() + GRACE + Duration::from_secs(1);
        while self.procs.iter().any(|p| p.life.is_some()) && Instant::now() < deadline {
            self.step(TICK)?;
        }
        for p in &mut self.procs {
            if let Some(l) = &mut p.life {
                if l.child.is_some() {
                    signal_group(l.pid, libc::SIGKILL);
                }
            }
        }
        for i in 0..self.procs.len() {
            if self.procs[i]
                .life
                .as_ref()
                .is_some_and(|l| l.child.is_some())
            {
                self.died(i)?;
            }
        }
        Ok(Outcome {
            exits: self
                .procs
                .iter()
                .map(|p| {
                    let (status, success) = match (&p.life, &p.exit) {
                        (Some(_), _) => ("still running (started by hand)".to_string(), false),
                        (None, Some(e)) => (e.reason.clone(), e.success),
                        (None, None) => ("never started".to_string(), false),
                    };
                    ExitStatus {
                        process: p.name.clone(),
                        status,
                        success,
                        restarts: p.restarts,
                        state: state_name(p),
                    }
                })
                .collect(),
            restarts: std::mem::take(&mut self.records),
            given_up: self
                .procs
                .iter()
                .filter(|p| p.state == State::GivenUp)
                .map(|p| p.name.clone())
                .collect(),
        })
    }

    /// The log tail of every process whose last life failed, for the console.
    pub fn failure_tails(&self) -> Vec<(String, String, Vec<String>, PathBuf)> {
        self.procs
            .iter()
            .filter_map(|p| {
                let e = p.exit.as_ref()?;
                (!e.success && !e.log.is_empty()).then(|| {
                    (
                        p.name.clone(),
                        e.reason.clone(),
                        e.log.clone(),
                        p.log.path().to_path_buf(),
                    )
                })
            })
            .collect()
    }
}

impl Drop for Supervisor<'_> {
    /// A supervisor that fails (or panics) leaves no process behind.
    fn drop(&mut self) {
        for p in &mut self.procs {
            if let Some(l) = &mut p.life {
                if let Some(c) = &mut l.child {
                    signal_group(l.pid, libc::SIGKILL);
                    let _ = c.wait();
                }
            }
        }
    }
}

fn restart_name(r: Restart) -> &'static str {
    match r {
        Restart::Always => "always",
        Restart::OnFailure => "on-failure",
        Restart::Never => "never",
    }
}

/// A running process not heard from this long is shown `silent`: each beats every
/// 250 ms, and at least every second while it waits on a stalled swarm.
const SILENT: Duration = Duration::from_secs(2);

/// The state `status` shows, and how long a live process has been silent if it is
/// paused or silent: `paused` when the kernel has it stopped (SIGSTOP, Ctrl-Z, a
/// debugger), `silent` when it runs but has not beaten for [`SILENT`].
fn shown_state(p: &Proc, now: Instant) -> (String, Option<f64>) {
    let Some(l) = &p.life else {
        return (state_name(p), None);
    };
    let quiet = now.duration_since(p.heard_at.unwrap_or(l.started));
    if is_paused(l.pid) {
        return ("paused".into(), Some(quiet.as_secs_f64()));
    }
    if p.state == State::Running && quiet >= SILENT {
        return ("silent".into(), Some(quiet.as_secs_f64()));
    }
    (state_name(p), None)
}

fn state_name(p: &Proc) -> String {
    match p.state {
        State::Starting => "starting",
        State::Running => match p.status.map(|s| s.phase()) {
            Some(Ok(msg::Phase::Localising)) => "localising",
            Some(Ok(msg::Phase::Stopping)) => "stopping",
            _ => "running",
        },
        State::Backoff { .. } => "backoff",
        State::Stopped => "stopped",
        State::GivenUp => "given-up",
        State::Exited => "exited",
    }
    .to_string()
}
