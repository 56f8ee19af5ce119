//! The agent process of a formation law (seed 000): it hears only its own robot (its
//! odometry and its rings, or perfect sensing's sightings), the driver's goal and
//! (lockstep) the clock; it sends its commands, and what it made out of each scan
//! for the world's perception figures. No camera, no neighbours, no pose to anyone.

use agent::formation::{FormationBrain, Perceived};
use anyhow::Result;
use std::cell::RefCell;
use std::time::{Duration, Instant};
use swarm::channel::{Bus, Heartbeat, Pub, SlicePub, SliceSub, Sub, Wake};
use swarm::channels;
use swarm::goal::Command;
use swarm::msg::{self, GoalKind, Odometry, RangeHeader, Sighting, Tick, WheelCmd};
use swarm::process::{Process, Role};
use swarm::time::Pacer;
use swarm::topology::{Mode, RobotSpec, SensingKind, Topology};
use swarm::wake::Waker;

struct Ports {
    odometry: Sub<Odometry>,
    range: Option<SliceSub<f32, RangeHeader>>,
    sighted: Option<SliceSub<Sighting, RangeHeader>>,
    tick: Sub<Tick>,
    goal: RefCell<crate::Goals>,
    cmd: Pub<WheelCmd>,
    perceived: SlicePub<Sighting, RangeHeader>,
    status: RefCell<Heartbeat>,
}

/// Runs robot `me`'s formation agent until the run ends.
pub fn run(bus: &Bus, topo: &Topology, me: &RobotSpec, status: Heartbeat) -> Result<()> {
    let id = me.id;
    let Some(mut brain) = FormationBrain::new(topo, me) else {
        anyhow::bail!("{} is not a formation law's topology", topo.name);
    };
    let perfect = topo.sensing.map(|s| s.kind) == Some(SensingKind::Perfect);
    let ports = Ports {
        odometry: bus.subscribe(&channels::ODOMETRY.of(id), Role::Agent)?,
        range: (!perfect)
            .then(|| bus.subscribe_slice(&channels::RANGE.of(id), Role::Agent))
            .transpose()?,
        sighted: perfect
            .then(|| bus.subscribe_slice(&channels::SIGHTED.of(id), Role::Agent))
            .transpose()?,
        tick: bus.subscribe(&channels::CLOCK_TICK, Role::Agent)?,
        goal: RefCell::new(crate::Goals::open(bus, topo, id)?),
        cmd: bus.publish(&channels::CMD.of(id))?,
        perceived: bus.publish_slice(&channels::PERCEIVED.of(id), topo.robots.len().max(1))?,
        status: RefCell::new(status),
    };
    ports.status.borrow_mut().phase(msg::Phase::Ready)?;
    let result = match topo.timing.mode {
        Mode::Lockstep => lockstep(bus, &ports, topo, &mut brain),
        Mode::Realtime => realtime(bus, &ports, topo, &mut brain),
    };
    eprintln!(
        "{}: {} activations, {} clusters not taken for robots",
        Process::Agent(id),
        brain.activations,
        brain.rejected
    );
    let _ = ports.status.borrow_mut().phase(msg::Phase::Stopping);
    result
}

/// Takes in the robot's sensors.
fn sense(ports: &Ports, brain: &mut FormationBrain) -> Result<()> {
    ports.odometry.for_each(|o| brain.on_odometry(&o))?;
    if let Some(r) = &ports.range {
        r.for_each(|h, d| brain.on_range(h, d))?;
    }
    if let Some(s) = &ports.sighted {
        s.for_each(|h, d| brain.on_sighted(h, d))?;
    }
    Ok(())
}

/// Decides and sends the step's command (and the scan's sightings, if it decided).
fn act(
    ports: &Ports,
    brain: &mut FormationBrain,
    seq: u64,
    now_ns: u64,
    running: bool,
) -> Result<WheelCmd> {
    let (cmd, perceived) = brain.step(seq, now_ns, running);
    // The sightings before the command: a lockstep world has them in when its
    // barrier lets the step go, so it compares them with the same state every run.
    if let Some(Perceived { header, robots }) = perceived {
        ports
            .perceived
            .send_with(header, robots.len(), |i| robots[i])?;
    }
    ports.cmd.send(cmd)?;
    let mut status = ports.status.borrow_mut();
    status.set_progress(brain.activations);
    status.published()?;
    let want = if running {
        brain.phase()
    } else {
        msg::Phase::Ready
    };
    if status.current() != Some(want) {
        status.phase(want)?;
    }
    Ok(cmd)
}

/// Takes the commands due at `now_ns`: hold; run (the topology's own law); a line or
/// a circle (its law, its radius), from wherever the robot stands. Whether it runs.
fn take_due(
    bus: &Bus,
    ports: &Ports,
    topo: &Topology,
    brain: &mut FormationBrain,
    (step, now_ns): (u64, u64),
    lockstep: bool,
    was: bool,
) -> Result<bool> {
    let mut running = was;
    for c in ports.goal.borrow_mut().due(bus, now_ns, lockstep)? {
        running = take(topo, brain, &c, running);
        if c.source != msg::GoalSource::Supervisor || c.number > 2 {
            crate::log_taken(brain.id(), &c, step, now_ns);
        }
    }
    Ok(running)
}

/// One command: whether the robot runs after it.
fn take(topo: &Topology, brain: &mut FormationBrain, c: &Command, was: bool) -> bool {
    let own = topo.algorithm.law;
    match c.kind {
        GoalKind::Hold => false,
        GoalKind::Run => {
            let radius = topo.algorithm.formation.and_then(|f| f.radius_m);
            brain.take(own, radius);
            true
        }
        GoalKind::Line | GoalKind::Circle => {
            let law = c.law_or(own).expect("a line or circle has a law");
            // No radius given: the topology's own, when the law is its own.
            let radius = c.radius_m.or_else(|| {
                (law == own)
                    .then(|| topo.algorithm.formation.and_then(|f| f.radius_m))
                    .flatten()
            });
            brain.take(law, radius);
            true
        }
        // The checker refuses rendezvous in a formation run, the supervisor a
        // `drive rendezvous` to one: a robot that gets one anyway goes on as it was.
        GoalKind::Rendezvous => {
            eprintln!(
                "{}: rendezvous command {} ignored: a formation robot has no region",
                swarm::process::Process::Agent(brain.id()),
                c.number
            );
            was
        }
    }
}

fn lockstep(bus: &Bus, ports: &Ports, topo: &Topology, brain: &mut FormationBrain) -> Result<()> {
    let tick_ws = bus.waitset()?;
    let _tg = ports.tick.attach(&tick_ws)?;
    let waker = Waker::new(bus, topo.ipc.wake);
    let mut next_step: Option<u64> = None;
    let mut is_running = false;
    // A restarted world announces its first step again, and gets the same answer.
    let mut answered: Option<(Tick, WheelCmd)> = None;
    loop {
        let Some(tick) = crate::newest_tick(&ports.tick, &ports.cmd, &mut answered, brain.id())?
        else {
            continue;
        };
        let Some(t) = tick.filter(|t| next_step.is_none_or(|k| t.header.seq >= k)) else {
            let beat = || Ok(ports.status.borrow_mut().beat()?);
            if crate::wait_for_tick(&waker, &tick_ws, &ports.tick, beat)? == Wake::Terminate {
                return Ok(());
            }
            continue;
        };
        if t.last != 0 {
            return Ok(());
        }
        let k = t.header.seq;
        sense(ports, brain)?;
        let now = (k, t.header.sim_time_ns);
        is_running = take_due(bus, ports, topo, brain, now, true, is_running)?;
        answered = Some((t, act(ports, brain, k, t.header.sim_time_ns, is_running)?));
        next_step = Some(k + 1);
    }
}

fn realtime(bus: &Bus, ports: &Ports, topo: &Topology, brain: &mut FormationBrain) -> Result<()> {
    let wall = Duration::from_secs_f64(topo.timing.control_period_s / topo.timing.rate.max(1e-9));
    let mut pacer = Pacer::new(wall, Instant::now());
    let mut cycle: u64 = 0;
    let mut is_running = false;
    let mut clock_ns = 0u64;
    loop {
        ports.odometry.for_each(|o| {
            clock_ns = clock_ns.max(o.header.sim_time_ns);
            brain.on_odometry(&o);
        })?;
        if let Some(r) = &ports.range {
            r.for_each(|h, d| brain.on_range(h, d))?;
        }
        if let Some(s) = &ports.sighted {
            s.for_each(|h, d| brain.on_sighted(h, d))?;
        }
        is_running = take_due(
            bus,
            ports,
            topo,
            brain,
            (cycle, clock_ns),
            false,
            is_running,
        )?;
        act(ports, brain, cycle, clock_ns, is_running)?;
        cycle += 1;
        let next = pacer.next(Instant::now()).at;
        let now = Instant::now();
        if !(next <= now || bus.sleep(next - now)) || bus.terminating() {
            return Ok(());
        }
    }
}
