//! The world process: the floor, the robots' bodies, motors and encoders.
//!
//! Takes wheel commands on `robot/{id}/cmd`, publishes `world/state` (the truth) and
//! each robot's `robot/{id}/odometry`; under `[sensing]` (formation laws) with each
//! odometry reading the robot's rings (`robot/{id}/range`) or perfect sensor
//! (`robot/{id}/sighted`), and it takes the agents' `robot/{id}/perceived` in
//! (polled, each step) for the perception figures of `world.json`. In lockstep it is the clock: it announces step
//! k on `clock/tick` and waits for every live agent's command for step k (and the
//! camera's ack) before integrating; an agent that stays silent past the bounded wait
//! is marked absent and its robot stops.
//!
//! `--resume FILE` replaces a world that died: it takes up the last state the dead
//! one published (kept by the supervisor; see [`world::resume`] for what carries
//! over), does not wait for the start, and re-announces that step k: state k and,
//! in lockstep, tick k again (with `restarts` one more), then runs on from k as
//! usual, waiting for step k's commands. The agents answered step k, or were
//! answering it, when the world died; an agent answers a re-announced tick again.
//! Commands the dead world had taken but not yet delivered (radio delay) are lost.

use anyhow::{anyhow, bail, Context, Result};
use clap::Parser;
use std::cell::RefCell;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use swarm::channel::{wait, Bus, Capacity, Heartbeat, Pub, SlicePub, SliceSub, Sub, Wake};
use swarm::channels;
use swarm::latency::{self, Kind, Probe};
use swarm::msg::{
    self, Ack, Goal, GoalCommand, Header, Odometry, RangeHeader, RobotTruth, Sighting, Tick,
    WheelCmd,
};
use swarm::process::{Process, Role, WorldArgs};
use swarm::resume::WorldResume;
use swarm::run::RunSpec;
use swarm::time::{ns_to_s, s_to_ns, Pacer};
use swarm::topology::{Mode, SensingKind, Topology};
use swarm::wake::Waker;
use world::outcome::{Outcome, Start};
use world::{Command, World};

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    swarm::run::exit_code(&Process::World.to_string(), run(&WorldArgs::parse()))
}

struct Ports {
    state: SlicePub<RobotTruth, msg::WorldStateHeader>,
    odometry: Vec<Pub<Odometry>>,
    /// Under `[sensing]`: per robot, its rings' or its perfect sensor's readings
    /// (one of the two is empty), and its agent's perceptions.
    range: Vec<SlicePub<f32, RangeHeader>>,
    sighted: Vec<SlicePub<Sighting, RangeHeader>>,
    perceived: Vec<SliceSub<Sighting, RangeHeader>>,
    /// The readings of one robot, reused.
    readings: RefCell<(Vec<f32>, Vec<Sighting>)>,
    cmds: Vec<Sub<WheelCmd>>,
    tick: Pub<Tick>,
    ack: Sub<Ack>,
    /// Lockstep with a recorder: its acks (everything before tick k is recorded).
    recorder_ack: Option<Sub<Ack>>,
    status: RefCell<Heartbeat>,
    goal: SliceSub<GoalCommand, Goal>,
    /// End-to-end: an agent's command (and the exposure behind it) to its actuation.
    actuation: Probe,
    control_loop: Probe,
}

fn run(args: &WorldArgs) -> Result<()> {
    let resume: Option<(&std::path::Path, WorldResume)> = match &args.resume {
        Some(path) => Some((
            path,
            read_state(path).context("reading the state to resume")?,
        )),
        None => None,
    };
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    // Input first: a state that does not fit fails before the run's ports open.
    let (mut world, start) = match &resume {
        None => (
            World::new(topo.seed, &topo.field, &topo.robots, topo.timing.physics_hz),
            Start::default(),
        ),
        Some((path, from)) => {
            resumed(&topo, from).with_context(|| format!("resuming from {}", path.display()))?
        }
    };
    world.set_sensing(topo.sensing);
    // One world per run, whoever starts it.
    let _lock = swarm::run::lock_or_exit(&spec.run_dir, &Process::World.to_string())?;
    swarm::latency::set_enabled(topo.ipc.measure);
    let bus = Bus::open(
        &spec,
        &Process::World.to_string(),
        Capacity::for_robots(topo.robots.len()),
    )?;
    let n = topo.robots.len();
    let kind = topo.sensing.map(|s| s.kind);
    let beams = topo
        .sensing
        .map_or(0, |s| (s.sonar.beams + s.infrared.beams) as usize);
    let ports = Ports {
        state: bus.publish_slice(&channels::WORLD_STATE, n)?,
        odometry: topo
            .robots
            .iter()
            .map(|r| bus.publish(&channels::ODOMETRY.of(r.id)))
            .collect::<Result<_, _>>()?,
        range: match kind {
            Some(SensingKind::Ring) => topo
                .robots
                .iter()
                .map(|r| bus.publish_slice(&channels::RANGE.of(r.id), beams.max(1)))
                .collect::<Result<_, _>>()?,
            _ => Vec::new(),
        },
        sighted: match kind {
            Some(SensingKind::Perfect) => topo
                .robots
                .iter()
                .map(|r| bus.publish_slice(&channels::SIGHTED.of(r.id), n.max(1)))
                .collect::<Result<_, _>>()?,
            _ => Vec::new(),
        },
        perceived: match kind {
            Some(_) => topo
                .robots
                .iter()
                .map(|r| bus.subscribe_slice(&channels::PERCEIVED.of(r.id), Role::World))
                .collect::<Result<_, _>>()?,
            None => Vec::new(),
        },
        readings: RefCell::new((Vec::with_capacity(beams), Vec::with_capacity(n))),
        cmds: topo
            .robots
            .iter()
            .map(|r| bus.subscribe(&channels::CMD.of(r.id), Role::World))
            .collect::<Result<_, _>>()?,
        tick: bus.publish(&channels::CLOCK_TICK)?,
        ack: bus.subscribe(&channels::CLOCK_ACK, Role::World)?,
        recorder_ack: (topo.record.enabled && topo.timing.mode == Mode::Lockstep)
            .then(|| bus.subscribe(&channels::RECORDER_ACK, Role::World))
            .transpose()?,
        status: RefCell::new(Heartbeat::new(&bus, Process::World)?),
        goal: bus.subscribe_slice(&channels::DRIVER_GOAL, Role::World)?,
        actuation: Probe::new(latency::E2E_COMMAND_TO_ACTUATION, Kind::EndToEnd),
        control_loop: Probe::new(latency::E2E_EXPOSURE_TO_ACTUATION, Kind::EndToEnd),
    };
    ports.status.borrow_mut().phase(msg::Phase::Ready)?;
    // A resumed world was started long ago: the goal it would wait for was sent
    // to the dead one.
    if resume.is_none() && !wait_for_start(&bus, &ports)? {
        return Ok(());
    }
    ports.status.borrow_mut().phase(msg::Phase::Running)?;
    let outcome = match topo.timing.mode {
        Mode::Lockstep => lockstep(&bus, &ports, &topo, &mut world, start)?,
        Mode::Realtime => realtime(&bus, &ports, &topo, &mut world, start)?,
    };
    write_final(&spec, &world, &outcome)?;
    Ok(())
}

/// A state saved by [`swarm::resume::write`]. serde_json writes a non-finite number
/// as `null`, which it then refuses to read as one; the closest approach is infinite
/// until the first substep (so in every state 0): its `null` is read as none yet.
fn read_state(path: &std::path::Path) -> Result<WorldResume> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut value: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
    if let Some(m) = value.pointer_mut("/header/min_separation_m") {
        if m.is_null() {
            // Negative: World::resume takes it for no approach measured yet.
            *m = serde_json::json!(-1.0);
        }
    }
    serde_json::from_value(value).with_context(|| format!("{}", path.display()))
}

/// The world and the start of its loop resumed from `from`: it must be a state of
/// this topology at a step of its control period (and, in lockstep, not past the end).
fn resumed(topo: &Topology, from: &WorldResume) -> Result<(World, Start)> {
    let world = World::resume(
        topo.seed,
        &topo.field,
        &topo.robots,
        topo.timing.physics_hz,
        from,
    )
    .map_err(|e| anyhow!("{e}"))?;
    let k = from.header.header.seq;
    let dt_ns = s_to_ns(topo.timing.control_period_s);
    let t_ns = s_to_ns(world.time_s());
    let substep_ns = s_to_ns(1.0 / world.physics_hz()).max(1);
    let expected = k.saturating_mul(dt_ns);
    if t_ns.abs_diff(expected) > substep_ns {
        bail!(
            "step {k} at {} s does not fit the control period of {} s (step {k} is at {} s)",
            ns_to_s(t_ns),
            topo.timing.control_period_s,
            ns_to_s(expected)
        );
    }
    let steps = s_to_ns(topo.timing.duration_s).div_ceil(dt_ns.max(1));
    if topo.timing.mode == Mode::Lockstep && k > steps {
        bail!("step {k} is past the run's last step {steps}");
    }
    eprintln!(
        "world: restart {} resumes at step {k} (t = {} s)",
        world.restarts(),
        ns_to_s(t_ns)
    );
    Ok((world, Start::resuming(from)))
}

/// Waits for the supervisor's `driver/goal` RUN; false on a termination signal.
fn wait_for_start(bus: &Bus, ports: &Ports) -> Result<bool> {
    let ws = bus.waitset()?;
    let _g = ports.goal.attach(&ws)?;
    loop {
        let mut start = false;
        ports
            .goal
            .for_each(|g, recs| start |= swarm::goal::is_start(g, recs))?;
        if start {
            return Ok(true);
        }
        if wait(&ws, Duration::from_secs(1))? == Wake::Terminate {
            return Ok(false);
        }
    }
}

fn publish(
    ports: &Ports,
    world: &mut World,
    step: u64,
    last: bool,
    wake_camera: bool,
    outcome: &Outcome,
) -> Result<()> {
    let header = outcome.state_header(world, step, last);
    let t_ns = header.header.sim_time_ns;
    let truth: Vec<RobotTruth> = (0..world.len()).filter_map(|i| world.truth(i)).collect();
    ports
        .state
        .send_maybe_waking(header, truth.len(), |i| truth[i], wake_camera)?;
    for (i, p) in ports.odometry.iter().enumerate() {
        let Some(o) = world.odometry(i) else {
            continue;
        };
        p.send(o.to_wire(Header::new(step, t_ns, truth[i].id)))?;
    }
    let mut readings = ports.readings.borrow_mut();
    let (ranges, sightings) = &mut *readings;
    for (i, p) in ports.range.iter().enumerate() {
        if let Some(scan) = world.range(i, ranges) {
            let h = scan.to_wire(Header::new(step, t_ns, truth[i].id));
            p.send_with(h, ranges.len(), |k| ranges[k])?;
        }
    }
    for (i, p) in ports.sighted.iter().enumerate() {
        if let Some(scan) = world.sighted(i, sightings) {
            let h = scan.to_wire(Header::new(step, t_ns, truth[i].id));
            p.send_with(h, sightings.len(), |k| sightings[k])?;
        }
    }
    ports.status.borrow_mut().published()?;
    Ok(())
}

/// Takes in every agent's perceptions that came since the last look.
fn take_perceived(ports: &Ports, world: &mut World) -> Result<()> {
    for (i, sub) in ports.perceived.iter().enumerate() {
        sub.for_each(|h, sightings| world.perceived(i, h, sightings))?;
    }
    Ok(())
}

/// Applies robot `i`'s command; `now` (monotonic) is the step's actuation time, read
/// once for all robots.
fn apply(
    world: &mut World,
    ports: &Ports,
    topo: &Topology,
    (i, c): (usize, &WheelCmd),
    now: u64,
    outcome: &mut Outcome,
) {
    ports.actuation.delay(
        c.header.sender,
        now.saturating_sub(c.header.publish_mono_ns),
    );
    if c.exposure_mono_ns != 0 {
        ports
            .control_loop
            .delay(msg::SENDER_CAMERA, now.saturating_sub(c.exposure_mono_ns));
    }
    match Command::from_wire(c) {
        Some(cmd) => world.command(i, cmd),
        None => {
            if outcome.bad_command() {
                eprintln!(
                    "world: robot {}: malformed command (kind {}, values {:?}): robot stopped",
                    topo.robots[i].id,
                    c.kind,
                    [c.left_m_s, c.right_m_s, c.vx_m_s, c.vy_m_s]
                );
            }
            world.stop(i);
        }
    }
}

/// Lockstep: how often a world still waiting for a step's answers hands its newest
/// state, tick and odometry to subscribers that joined since its last send. iceoryx2
/// delivers history only from the publisher's side, so an agent or a camera restarted
/// while the world waits would otherwise see nothing until the bounded wait ran out.
/// The first hand-over comes this long into the wait: steps answered sooner (all of
/// them, normally) never pay for it.
const HAND_OVER: Duration = Duration::from_millis(1);

/// Delivers the newest state, tick and odometry to late subscribers, and beats.
fn hand_over(ports: &Ports) -> Result<()> {
    ports.state.update_connections()?;
    ports.tick.update_connections()?;
    // History arrives without a wake-up: wake the agents, so that one restarted
    // meanwhile finds the tick it is to answer (the others find nothing new).
    ports.tick.notify()?;
    for o in &ports.odometry {
        o.update_connections()?;
    }
    for r in &ports.range {
        r.update_connections()?;
    }
    for s in &ports.sighted {
        s.update_connections()?;
    }
    ports.status.borrow_mut().beat()?;
    Ok(())
}

fn lockstep(
    bus: &Bus,
    ports: &Ports,
    topo: &Topology,
    world: &mut World,
    start: Start,
) -> Result<Outcome> {
    let dt = topo.timing.control_period_s;
    let dt_ns = s_to_ns(dt);
    if dt_ns == 0 {
        bail!("control period {dt} s is too short");
    }
    let steps = s_to_ns(topo.timing.duration_s).div_ceil(dt_ns);
    let n = topo.robots.len();
    let camera = topo.camera.enabled;
    let timeout = Duration::from_secs_f64(topo.timing.lockstep_timeout_s.max(0.001));

    let ws = bus.waitset()?;
    let mut guards = Vec::with_capacity(n + 1);
    for c in &ports.cmds {
        guards.push(c.attach(&ws)?);
    }
    guards.push(ports.ack.attach(&ws)?);
    let waker = Waker::new(bus, topo.ipc.wake);

    let mut outcome = Outcome::from(start);
    // The recorder acks the newest tick it has taken in with everything published
    // before it; the world waits only when it is more than RECORDER_WINDOW steps
    // behind, so that no recorder queue overflows. Silent past the timeout, it is not
    // waited for until it answers.
    let mut recorder_absent = false;
    let mut recorder_acked: Option<u64> = None;
    let mut absent = vec![false; n];
    let mut pending: Vec<Option<WheelCmd>> = vec![None; n];
    // The camera tells in each ack which step it needs next (its next exposure or
    // delivery); on the others it is neither woken nor waited for. A resumed world
    // does not know it: it wakes the camera on its first step and waits for its ack.
    let mut camera_next: u64 = 0;
    let mut camera_absent = false;
    for k in start.step..=steps {
        let last = k == steps;
        let camera_step = camera && (camera_absent || k >= camera_next);
        publish(ports, world, k, last, camera_step || last, &outcome)?;
        ports.tick.send(Tick {
            header: Header::new(k, k * dt_ns, msg::SENDER_WORLD),
            dt_ns,
            last: u32::from(last),
            reserved: 0,
        })?;
        outcome.steps = k;
        if last {
            break;
        }
        pending.iter_mut().for_each(|p| *p = None);
        let mut camera_done = !camera_step || camera_absent;
        let behind = |acked: Option<u64>| {
            k > channels::RECORDER_WINDOW && acked.is_none_or(|a| a < k - channels::RECORDER_WINDOW)
        };
        let mut recorder_done =
            ports.recorder_ack.is_none() || recorder_absent || !behind(recorder_acked);
        let began = Instant::now();
        let deadline = began + timeout;
        let mut next_hand_over = began + HAND_OVER;
        loop {
            for (i, sub) in ports.cmds.iter().enumerate() {
                sub.for_each(|c| {
                    if c.header.seq == k {
                        pending[i] = Some(c);
                    }
                })?;
                if pending[i].is_some() && absent[i] {
                    absent[i] = false;
                    eprintln!(
                        "world: robot {}: agent answers again at step {k}",
                        topo.robots[i].id
                    );
                }
            }
            // The newest ack says what the camera needs next, whichever step it
            // answers (one restarted meanwhile answers the state it found); an ack
            // of a later step is the dead world's camera's, answered before this
            // world resumed at an earlier one.
            ports.ack.for_each(|a| {
                if a.header.seq > k {
                    return;
                }
                camera_next = a.next_step;
                camera_done |= a.header.seq == k;
                if camera_absent {
                    camera_absent = false;
                    eprintln!("world: camera answers again at step {k}");
                }
            })?;
            if let Some(r) = &ports.recorder_ack {
                r.for_each(|a| {
                    // The newest: a restarted world may be at an earlier step than
                    // the acks it finds.
                    recorder_acked = Some(a.header.seq);
                    if recorder_absent {
                        recorder_absent = false;
                        eprintln!("world: recorder answers again at step {k}");
                    }
                })?;
                recorder_done |= !behind(recorder_acked);
            }
            let waiting = (0..n).any(|i| pending[i].is_none() && !absent[i])
                || !camera_done
                || !recorder_done;
            if !waiting {
                break;
            }
            let now = Instant::now();
            if now >= deadline {
                for i in 0..n {
                    if pending[i].is_none() && !absent[i] {
                        absent[i] = true;
                        outcome.missed_commands += 1;
                        eprintln!(
                            "world: robot {}: no command for step {k} within {:?}: robot stopped until its agent answers",
                            topo.robots[i].id, timeout
                        );
                    }
                }
                if !camera_done {
                    camera_absent = true;
                    eprintln!(
                        "world: camera: no ack for step {k} within {timeout:?}: not waited for until it answers"
                    );
                }
                if !recorder_done {
                    recorder_absent = true;
                    eprintln!(
                        "world: recorder: no ack for step {k} within {timeout:?}: not waited for until it answers"
                    );
                }
                break;
            }
            if now >= next_hand_over {
                hand_over(ports)?;
                next_hand_over = now + HAND_OVER;
            }
            // Only the ports still awaited: a spinning world is not held up by
            // commands that came twice, nor by acks of steps it does not wait for.
            let arrived = || {
                ports
                    .cmds
                    .iter()
                    .enumerate()
                    .any(|(i, c)| pending[i].is_none() && c.has_samples())
                    || (!camera_done && ports.ack.has_samples())
                    || (!recorder_done
                        && ports.recorder_ack.as_ref().is_some_and(|r| r.has_samples()))
            };
            // The recorder's acks wake nobody: while it is awaited the world looks
            // again every RECORDER_RECHECK.
            let mut until = deadline.min(next_hand_over);
            if !recorder_done {
                until = until.min(now + channels::RECORDER_RECHECK);
            }
            if waker.wait(&ws, until, arrived)? == Wake::Terminate {
                outcome.terminated_early = true;
                return Ok(outcome);
            }
        }
        take_perceived(ports, world)?;
        let now = swarm::time::monotonic_ns();
        for (i, p) in pending.iter().enumerate() {
            match p {
                Some(c) => apply(world, ports, topo, (i, c), now, &mut outcome),
                None => world.stop(i),
            }
        }
        world.advance(dt);
    }
    Ok(outcome)
}

fn realtime(
    bus: &Bus,
    ports: &Ports,
    topo: &Topology,
    world: &mut World,
    start: Start,
) -> Result<Outcome> {
    let dt = topo.timing.control_period_s;
    let rate = topo.timing.rate;
    if !(rate > 0.0 && rate.is_finite()) {
        bail!("realtime rate must be positive, got {rate}");
    }
    let wall_period = Duration::from_secs_f64(dt / rate);
    let mut outcome = Outcome::from(start);
    // Paced from the (resumed) step on: a restart does not make up the wall time lost,
    // nor does a world that was paused (see `Pacer`).
    let mut pacer = Pacer::new(wall_period, Instant::now());
    let mut k = start.step;
    let mut heard = vec![k; ports.cmds.len()];
    let mut silent = vec![false; ports.cmds.len()];
    let ws = bus.waitset()?;
    let mut guards = Vec::with_capacity(ports.cmds.len());
    for c in &ports.cmds {
        guards.push(c.attach(&ws)?);
    }
    let waker = Waker::new(bus, topo.ipc.wake);
    // Each robot's newest command of the period, taken as it comes (so that its
    // latency is the transport's, not the period's), applied at the period's end.
    let mut newest: Vec<Option<WheelCmd>> = vec![None; ports.cmds.len()];
    loop {
        let last = world.time_s() + 1e-9 >= topo.timing.duration_s;
        publish(ports, world, k, last, true, &outcome)?;
        outcome.steps = k;
        if last {
            break;
        }
        k += 1;
        let next = pacer.next(Instant::now());
        if let Some(behind) = next.slipped {
            eprintln!(
                "world: {:.3} s behind the wall clock at step {k} (paused, or starved of CPU): simulated time resumes from now",
                behind.as_secs_f64()
            );
        }
        if !take_commands_until(&waker, &ws, ports, next.at, &mut newest)? || bus.terminating() {
            outcome.terminated_early = true;
            break;
        }
        take_perceived(ports, world)?;
        let now = swarm::time::monotonic_ns();
        for (i, c) in newest.iter_mut().enumerate() {
            if let Some(c) = c.take() {
                if silent[i] {
                    silent[i] = false;
                    eprintln!(
                        "world: robot {}: agent answers again at step {k}",
                        topo.robots[i].id
                    );
                }
                heard[i] = k;
                apply(world, ports, topo, (i, &c), now, &mut outcome);
            } else if !silent[i] && k.saturating_sub(heard[i]) > REALTIME_SILENCE_STEPS {
                // Its agent died (or hangs): a robot nobody drives stops, as in lockstep.
                silent[i] = true;
                world.stop(i);
                eprintln!(
                    "world: robot {}: no command for {REALTIME_SILENCE_STEPS} periods: robot stopped until its agent answers",
                    topo.robots[i].id
                );
            }
        }
        world.advance(dt);
    }
    Ok(outcome)
}

/// Realtime: keeps each robot's newest command in `newest` as commands come, until
/// `until` (and what is queued then); false on a termination signal.
fn take_commands_until(
    waker: &Waker,
    ws: &swarm::wake::WaitSet,
    ports: &Ports,
    until: Instant,
    newest: &mut [Option<WheelCmd>],
) -> Result<bool> {
    loop {
        for (sub, slot) in ports.cmds.iter().zip(newest.iter_mut()) {
            sub.for_each(|c| *slot = Some(c))?;
        }
        if Instant::now() >= until {
            return Ok(true);
        }
        let arrived = || ports.cmds.iter().any(|c| c.has_samples());
        if waker.wait(ws, until, arrived)? == Wake::Terminate {
            return Ok(false);
        }
    }
}

/// Realtime: control periods without a command after which a robot is stopped. Agents
/// send one per period; ten missed in a row is a dead or stuck agent, not jitter.
const REALTIME_SILENCE_STEPS: u64 = 10;

/// `world.json` in the run directory ([`swarm::report::WorldReport`]): the final
/// truth, for the supervisor's summary.
fn write_final(spec: &RunSpec, world: &World, outcome: &Outcome) -> Result<()> {
    let report = outcome.report(world);
    swarm::report::write_json(&spec.run_dir.join(swarm::report::WORLD_FILE), &report)?;
    Ok(())
}
