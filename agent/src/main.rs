//! The agent process: one robot's Server (its pose estimate from camera and
//! encoders) and Client (the control law), as in the thesis's architecture.
//!
//! Hears only what a real robot would: its own odometry, the camera's detections,
//! the poses of its in-neighbours in the graph, the driver's goal and (lockstep) the
//! clock. Publishes its pose estimate and its wheel commands.

mod formation_loop;

use agent::frames::FrameQueue;
use agent::Brain;
use anyhow::{anyhow, Result};
use clap::Parser;
use std::cell::RefCell;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use swarm::channel::{Bus, Capacity, Heartbeat, Pub, SliceSub, Sub, Wake};
use swarm::channels;
use swarm::goal::{Book, Command};
use swarm::latency::{Kind, Probe};
use swarm::msg::{
    self, Detection, FrameHeader, Goal, GoalCommand, GoalKind, Odometry, PoseMsg, Tick, WheelCmd,
};
use swarm::process::{AgentArgs, Process, Role};
use swarm::run::RunSpec;
use swarm::time::{ns_to_s, Pacer};
use swarm::topology::{Mode, Topology};
use swarm::wake::{WaitSet, Waker};

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    let args = AgentArgs::parse();
    swarm::run::exit_code(&Process::Agent(args.id).to_string(), run(&args))
}

struct Ports {
    odometry: Sub<Odometry>,
    frames: SliceSub<Detection, FrameHeader>,
    neighbours: Vec<(u32, Sub<PoseMsg>)>,
    tick: Sub<Tick>,
    goal: RefCell<Goals>,
    pose: Pub<PoseMsg>,
    cmd: Pub<WheelCmd>,
    status: RefCell<Heartbeat>,
    /// End-to-end: the camera's exposure to the command made with it.
    exposure_to_command: Probe,
}

fn run(args: &AgentArgs) -> Result<()> {
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    let me = topo
        .robot(args.id)
        .ok_or_else(|| {
            anyhow!(
                "robot id {} is not in {} (ids: {:?})",
                args.id,
                spec.run_dir.join(swarm::run::TOPOLOGY_FILE).display(),
                topo.robots.iter().map(|r| r.id).collect::<Vec<_>>()
            )
        })?
        .clone();
    let id = me.id;
    // One agent per robot, whoever starts it: a second one (typed by hand while the
    // supervisor's runs, say) leaves at once.
    let process = Process::Agent(id);
    let _lock = swarm::run::lock_or_exit(&spec.run_dir, &process.to_string())?;
    swarm::latency::set_enabled(topo.ipc.measure);
    let bus = Bus::open(
        &spec,
        &process.to_string(),
        Capacity::for_robots(topo.robots.len()),
    )?;
    if topo.algorithm.law.is_formation() {
        return formation_loop::run(&bus, &topo, &me, Heartbeat::new(&bus, process)?);
    }
    let ports = Ports {
        odometry: bus.subscribe(&channels::ODOMETRY.of(id), Role::Agent)?,
        frames: bus.subscribe_slice(&channels::CAMERA_FRAME, Role::Agent)?,
        neighbours: topo
            .graph
            .in_neighbours(id)
            .into_iter()
            .map(|j| {
                bus.subscribe(&channels::POSE.of(j), Role::Agent)
                    .map(|s| (j, s))
            })
            .collect::<Result<_, _>>()?,
        tick: bus.subscribe(&channels::CLOCK_TICK, Role::Agent)?,
        goal: RefCell::new(Goals::open(&bus, &topo, id)?),
        pose: bus.publish(&channels::POSE.of(id))?,
        cmd: bus.publish(&channels::CMD.of(id))?,
        status: RefCell::new(Heartbeat::new(&bus, process)?),
        exposure_to_command: Probe::new(swarm::latency::E2E_EXPOSURE_TO_COMMAND, Kind::EndToEnd),
    };
    let mut brain = Brain::new(&topo, &me);
    ports.status.borrow_mut().phase(msg::Phase::Ready)?;
    let result = match topo.timing.mode {
        Mode::Lockstep => lockstep(&bus, &ports, &topo, &mut brain),
        Mode::Realtime => realtime(&bus, &ports, &topo, &mut brain),
    };
    let _ = ports.status.borrow_mut().phase(msg::Phase::Stopping);
    result
}

/// `driver/goal` as an agent reads it: every publisher's list, each command taken
/// once at its time (`swarm::goal::Book`).
pub(crate) struct Goals {
    sub: SliceSub<GoalCommand, Goal>,
    book: Book,
    /// The topology has a `[[driver]]` schedule: a lockstep agent waits for it
    /// before its first step, so that it takes the schedule at the same steps in
    /// every run (the driver hands its list to late subscribers every 2 ms).
    wait_for_driver: bool,
    /// How long it waits for the driver's list at most.
    timeout: Duration,
    id: u32,
}

impl Goals {
    pub(crate) fn open(bus: &Bus, topo: &Topology, id: u32) -> Result<Goals> {
        Ok(Goals {
            sub: bus.subscribe_slice(&channels::DRIVER_GOAL, Role::Agent)?,
            book: Book::default(),
            wait_for_driver: !topo.driver.is_empty(),
            timeout: Duration::from_secs_f64(topo.timing.lockstep_timeout_s),
            id,
        })
    }

    /// The commands to take at `now_ns`, in order; `lockstep`: first waits for the
    /// driver's list (bounded) if the run has one.
    pub(crate) fn due(&mut self, bus: &Bus, now_ns: u64, lockstep: bool) -> Result<Vec<Command>> {
        let book = &mut self.book;
        self.sub.for_each(|g, recs| book.learn(g, recs))?;
        if lockstep && self.wait_for_driver && !self.book.heard_driver {
            let deadline = Instant::now() + self.timeout;
            while !self.book.heard_driver {
                if Instant::now() >= deadline {
                    eprintln!(
                        "{}: no driver schedule after {:?}: going on without it until it comes",
                        Process::Agent(self.id),
                        self.timeout
                    );
                    break;
                }
                if !bus.sleep(Duration::from_millis(1)) {
                    break;
                }
                let book = &mut self.book;
                self.sub.for_each(|g, recs| book.learn(g, recs))?;
            }
            self.wait_for_driver = false;
        }
        Ok(self.book.due(now_ns))
    }
}

/// Says in the agent's log which command it took, and when.
pub(crate) fn log_taken(id: u32, c: &Command, step: u64, now_ns: u64) {
    eprintln!(
        "{}: took {:?} command {}: {} (step {step}, t = {:.3} s)",
        Process::Agent(id),
        c.source,
        c.number,
        c.describe(),
        ns_to_s(now_ns)
    );
}

/// A rendezvous agent takes a command: hold, or run (with its new region, if the
/// command has one for it); whether it runs now.
fn take_rendezvous(brain: &mut Brain, c: &Command, step: u64, now_ns: u64) -> bool {
    let id = brain.id();
    if let Some((_, r)) = c.regions.iter().find(|(r, _)| *r == id) {
        brain.set_region(r.clone());
    }
    // A line or circle is a formation agent's (the checker refuses them here; a
    // `supervisor drive line` to a rendezvous run is refused by the supervisor).
    let running = !matches!(c.kind, GoalKind::Hold);
    // The supervisor's start (hold, run) is in every run: not worth a line.
    if c.source != msg::GoalSource::Supervisor || c.number > 2 {
        log_taken(id, c, step, now_ns);
    }
    running
}

/// Reads the sensors of one cycle, publishes the pose estimate (if any).
fn sense(
    ports: &Ports,
    brain: &mut Brain,
    frames: &mut FrameQueue,
    seq: u64,
    now_ns: u64,
) -> Result<()> {
    ports.odometry.for_each(|o| brain.on_odometry(&o))?;
    ports.frames.for_each(|h, d| frames.push(h, d))?;
    while let Some(f) = frames.pop_due(now_ns) {
        brain.on_frame(ns_to_s(f.exposure_ns), f.exposure_mono_ns, &f.detections);
    }
    ports.pose.send(brain.pose_msg(seq, now_ns))?;
    ports.status.borrow_mut().published()?;
    Ok(())
}

fn act(
    ports: &Ports,
    brain: &mut Brain,
    seq: u64,
    limit: u64,
    now_ns: u64,
    running: bool,
) -> Result<WheelCmd> {
    let cmd = brain.command(seq, limit, now_ns, running);
    ports.cmd.send(cmd)?;
    if cmd.exposure_mono_ns != 0 {
        let age = swarm::time::monotonic_ns().saturating_sub(cmd.exposure_mono_ns);
        ports.exposure_to_command.delay(msg::SENDER_CAMERA, age);
    }
    Ok(cmd)
}

/// The newest tick announced, or `None` when it is one already answered that a
/// restarted world announces again: it gets the same answer, sent here.
pub(crate) fn newest_tick(
    ticks: &Sub<Tick>,
    cmd: &Pub<WheelCmd>,
    answered: &mut Option<(Tick, WheelCmd)>,
    id: u32,
) -> Result<Option<Option<Tick>>> {
    let mut tick = None;
    ticks.for_each(|t| tick = Some(t))?;
    if let (Some(t), Some((done, sent))) = (tick, *answered) {
        if t.header.seq == done.header.seq
            && t.header.publish_mono_ns != done.header.publish_mono_ns
        {
            eprintln!(
                "{}: step {} announced again (the world restarted): same answer",
                Process::Agent(id),
                t.header.seq
            );
            cmd.send(sent)?;
            *answered = Some((t, sent));
            return Ok(None);
        }
    }
    Ok(Some(tick))
}

/// Waits (at most a second) for the next tick; `stalled` runs after a wait of
/// [`STALLED`] or more.
pub(crate) fn wait_for_tick(
    waker: &Waker,
    ws: &WaitSet,
    ticks: &Sub<Tick>,
    stalled: impl FnOnce() -> Result<()>,
) -> Result<Wake> {
    let began = Instant::now();
    let woke = waker.wait(ws, began + Duration::from_secs(1), || ticks.has_samples())?;
    if woke != Wake::Terminate && began.elapsed() >= STALLED {
        stalled()?;
    }
    Ok(woke)
}

/// A lockstep wait this long means the swarm is stalled (on a dead process, say):
/// steps take tens of microseconds. Waits are long (short WaitSet timeouts measured
/// 15 to 20% slower lockstep); the world wakes the agents every millisecond of a stall.
const STALLED: Duration = Duration::from_millis(1);

/// After a stalled wait: our newest pose to subscribers that joined since (iceoryx2
/// hands history over only from the publisher's side, and wakes nobody for it, so
/// they are woken too), and a heartbeat if one is due.
fn idle(ports: &Ports) -> Result<()> {
    ports.pose.update_connections()?;
    ports.pose.notify()?;
    ports.status.borrow_mut().beat()?;
    Ok(())
}

/// The phase the supervisor sees: localising until the first pose fix, then running.
fn phase(ports: &Ports, brain: &Brain, running: bool) -> Result<()> {
    let want = match (running, brain.pose().is_some()) {
        (false, _) => msg::Phase::Ready,
        (true, false) => msg::Phase::Localising,
        (true, true) => msg::Phase::Running,
    };
    let mut status = ports.status.borrow_mut();
    if status.current() != Some(want) {
        status.phase(want)?;
    }
    Ok(())
}

fn lockstep(bus: &Bus, ports: &Ports, topo: &Topology, brain: &mut Brain) -> Result<()> {
    // Half the world's bounded wait: an agent that waits out a dead neighbour must
    // still answer the world in time, or the world takes it for dead as well.
    let timeout = Duration::from_secs_f64(topo.timing.lockstep_timeout_s.max(0.002) / 2.0);
    let lag = topo.timing.neighbour_lag_steps;
    let tick_ws = bus.waitset()?;
    let _tg = ports.tick.attach(&tick_ws)?;
    let nb_ws = bus.waitset()?;
    let mut nb_guards = Vec::new();
    for (_, s) in &ports.neighbours {
        nb_guards.push(s.attach(&nb_ws)?);
    }
    let waker = Waker::new(bus, topo.ipc.wake);
    let mut frames = FrameQueue::new();
    let mut next_step: Option<u64> = None;
    let mut running = false;
    let mut absent: std::collections::BTreeSet<u32> = Default::default();
    // The last command sent and the tick it answered: a restarted world announces
    // its first step again, and gets the same answer.
    let mut answered: Option<(Tick, WheelCmd)> = None;
    loop {
        // The newest tick; an agent that joins late starts from it.
        let Some(tick) = newest_tick(&ports.tick, &ports.cmd, &mut answered, brain.id())? else {
            continue;
        };
        let Some(t) = tick.filter(|t| next_step.is_none_or(|k| t.header.seq >= k)) else {
            // While the world is stalled (on a dead agent, say), hand our newest pose to
            // neighbours that restarted meanwhile, and keep beating.
            if wait_for_tick(&waker, &tick_ws, &ports.tick, || idle(ports))? == Wake::Terminate {
                return Ok(());
            }
            continue;
        };
        let k = t.header.seq;
        if t.last != 0 {
            return Ok(());
        }
        let now_ns = t.header.sim_time_ns;
        sense(ports, brain, &mut frames, k, now_ns)?;
        // same-step: the law reads the neighbours' poses of this very step, as a
        // synchronous discrete-time simulation would; previous-step: those of step
        // k - 1, which the world's barrier guarantees are in, so no wait.
        let Some(limit) = k.checked_sub(lag) else {
            answered = Some((t, act(ports, brain, k, 0, now_ns, false)?));
            next_step = Some(k + 1);
            continue;
        };
        // A neighbour silent past the bounded wait (its agent died, say) is not
        // waited for again until it answers: the swarm goes on without it.
        let deadline = Instant::now() + timeout;
        loop {
            for (j, s) in &ports.neighbours {
                s.for_each(|p| brain.on_neighbour(*j, &p))?;
            }
            let missing = brain.missing_at(limit);
            absent.retain(|j| missing.contains(j));
            if missing.iter().all(|j| absent.contains(j)) {
                break;
            }
            let now = Instant::now();
            if now >= deadline {
                for j in missing {
                    if absent.insert(j) {
                        eprintln!(
                            "{}: neighbour {j} silent at step {limit} for {timeout:?}: going on without it",
                            Process::Agent(brain.id())
                        );
                    }
                }
                break;
            }
            let heard = || ports.neighbours.iter().any(|(_, s)| s.has_samples());
            if nb_guards.is_empty() || waker.wait(&nb_ws, deadline, heard)? == Wake::Terminate {
                return Ok(());
            }
            if now.elapsed() >= STALLED {
                idle(ports)?;
            }
        }
        for c in ports.goal.borrow_mut().due(bus, now_ns, true)? {
            running = take_rendezvous(brain, &c, k, now_ns);
        }
        answered = Some((t, act(ports, brain, k, limit, now_ns, running)?));
        next_step = Some(k + 1);
        phase(ports, brain, running)?;
    }
}

fn realtime(bus: &Bus, ports: &Ports, topo: &Topology, brain: &mut Brain) -> Result<()> {
    let period = topo.timing.control_period_s;
    let wall = Duration::from_secs_f64(period / topo.timing.rate.max(1e-9));
    let nb_ws = bus.waitset()?;
    let mut nb_guards = Vec::new();
    for (_, s) in &ports.neighbours {
        nb_guards.push(s.attach(&nb_ws)?);
    }
    let waker = Waker::new(bus, topo.ipc.wake);
    let mut frames = FrameQueue::new();
    // A paused agent does not send the cycles it missed back to back (see `Pacer`).
    let mut pacer = Pacer::new(wall, Instant::now());
    let mut cycle: u64 = 0;
    let mut running = false;
    loop {
        // The agent's clock is the newest simulated time it has heard of.
        let now_ns = brain.clock_ns();
        sense(ports, brain, &mut frames, cycle, now_ns)?;
        for (j, s) in &ports.neighbours {
            s.for_each(|p| brain.on_neighbour(*j, &p))?;
        }
        for c in ports.goal.borrow_mut().due(bus, now_ns, false)? {
            running = take_rendezvous(brain, &c, cycle, now_ns);
        }
        act(ports, brain, cycle, u64::MAX, now_ns, running)?;
        phase(ports, brain, running)?;
        cycle += 1;
        let next = pacer.next(Instant::now()).at;
        let on_time = if nb_guards.is_empty() {
            // Nobody to hear: a plain sleep (an empty WaitSet cannot be waited on).
            let now = Instant::now();
            next <= now || bus.sleep(next - now)
        } else {
            hear_neighbours_until(&waker, &nb_ws, ports, brain, next)?
        };
        if !on_time || bus.terminating() {
            return Ok(());
        }
    }
}

/// Realtime, between cycles: hands the neighbours' poses to the brain as they come
/// (so that a pose's latency is the transport's, not the control period's), until
/// `until`; false on a termination signal. The law reads them at the next cycle, as
/// it read the poses queued by then before.
fn hear_neighbours_until(
    waker: &Waker,
    ws: &WaitSet,
    ports: &Ports,
    brain: &mut Brain,
    until: Instant,
) -> Result<bool> {
    loop {
        for (j, s) in &ports.neighbours {
            s.for_each(|p| brain.on_neighbour(*j, &p))?;
        }
        if Instant::now() >= until {
            return Ok(true);
        }
        let heard = || ports.neighbours.iter().any(|(_, s)| s.has_samples());
        if waker.wait(ws, until, heard)? == Wake::Terminate {
            return Ok(false);
        }
    }
}
