//! The world process: the floor, the robots' bodies, motors and encoders.
//!
//! Takes wheel commands on `robot/{id}/cmd`, publishes `world/state` (the truth) and
//! each robot's `robot/{id}/odometry`. In lockstep it is the clock: it announces step
//! k on `clock/tick` and waits for every live agent's command for step k (and the
//! camera's ack) before integrating; an agent that stays silent past the bounded wait
//! is marked absent and its robot stops.

use anyhow::{bail, Context, Result};
use clap::Parser;
use std::cell::RefCell;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use swarm::channel::{wait, Bus, Capacity, Heartbeat, Pub, SlicePub, Sub, Wake};
use swarm::msg::{self, names, Ack, Goal, Header, Odometry, RobotTruth, Tick, WheelCmd};
use swarm::run::RunSpec;
use swarm::time::{ns_to_s, s_to_ns};
use swarm::topology::{Mode, Topology};
use world::{Command, World};

#[derive(Parser)]
#[command(about = "The world process of a swarm run (started by the supervisor)")]
struct Args {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
}

fn main() -> ExitCode {
    swarm::run::exit_code("world", run(&Args::parse()))
}

struct Ports {
    state: SlicePub<RobotTruth, msg::WorldStateHeader>,
    odometry: Vec<Pub<Odometry>>,
    cmds: Vec<Sub<WheelCmd>>,
    tick: Pub<Tick>,
    ack: Sub<Ack>,
    status: RefCell<Heartbeat>,
    goal: Sub<Goal>,
}

fn run(args: &Args) -> Result<()> {
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    let bus = Bus::open(&spec, "world", Capacity::for_robots(topo.robots.len()))?;
    let n = topo.robots.len();
    let ports = Ports {
        state: bus.slice_publisher(names::WORLD_STATE, n)?,
        odometry: topo
            .robots
            .iter()
            .map(|r| bus.publisher(&names::odometry(r.id)))
            .collect::<Result<_, _>>()?,
        cmds: topo
            .robots
            .iter()
            .map(|r| bus.subscriber(&names::cmd(r.id)))
            .collect::<Result<_, _>>()?,
        tick: bus.publisher(names::CLOCK_TICK)?,
        ack: bus.subscriber(names::CLOCK_ACK)?,
        status: RefCell::new(Heartbeat::new(
            &bus,
            names::WORLD_STATUS,
            msg::SENDER_WORLD,
        )?),
        goal: bus.subscriber(names::DRIVER_GOAL)?,
    };
    let mut world = World::new(topo.seed, &topo.field, &topo.robots, topo.timing.physics_hz);
    ports.status.borrow_mut().phase(msg::phase::READY)?;
    if !wait_for_start(&bus, &ports)? {
        return Ok(());
    }
    ports.status.borrow_mut().phase(msg::phase::RUNNING)?;
    let outcome = match topo.timing.mode {
        Mode::Lockstep => lockstep(&bus, &ports, &topo, &mut world)?,
        Mode::Realtime => realtime(&bus, &ports, &topo, &mut world)?,
    };
    write_final(&spec, &topo, &world, &outcome)?;
    Ok(())
}

/// Waits for the supervisor's `driver/goal` RUN; false on a termination signal.
fn wait_for_start(bus: &Bus, ports: &Ports) -> Result<bool> {
    let ws = bus.waitset()?;
    let _g = ports.goal.attach(&ws)?;
    loop {
        if let Some(g) = ports.goal.latest()? {
            if g.kind == msg::goal_kind::RUN {
                return Ok(true);
            }
        }
        if wait(&ws, Duration::from_secs(1))? == Wake::Terminate {
            return Ok(false);
        }
    }
}

#[derive(Default, serde::Serialize)]
struct Outcome {
    steps: u64,
    /// Lockstep: (step, robot id) of every command that did not come in time.
    missed_commands: u64,
    /// Commands rejected as malformed (NaN, unknown kind).
    bad_commands: u64,
    terminated_early: bool,
}

fn publish(ports: &Ports, world: &World, step: u64, last: bool, wake_camera: bool) -> Result<()> {
    let t_ns = s_to_ns(world.time_s());
    let header = msg::WorldStateHeader {
        header: Header::new(step, t_ns, msg::SENDER_WORLD),
        contacts: world.contacts(),
        min_separation_m: world.min_separation_m(),
        max_overlap_m: world.max_overlap_m(),
        missed_commands: 0,
        bad_commands: 0,
        last: u32::from(last),
        restarts: 0,
    };
    let truth: Vec<RobotTruth> = (0..world.len()).map(|i| robot_truth(world, i)).collect();
    ports
        .state
        .send_maybe_waking(header, truth.len(), |i| truth[i], wake_camera)?;
    for (i, p) in ports.odometry.iter().enumerate() {
        let Some(o) = world.odometry(i) else {
            continue;
        };
        p.send(Odometry {
            header: Header::new(step, t_ns, truth[i].id),
            left_counts: o.left_counts,
            right_counts: o.right_counts,
            bumper: u32::from(o.bumper),
            odom_x_m: o.odom.translation.vector.x,
            odom_y_m: o.odom.translation.vector.y,
            odom_heading_rad: o.odom.rotation.angle(),
        })?;
    }
    ports.status.borrow_mut().published()?;
    Ok(())
}

/// The truth of robot `i` as `world/state` carries it.
fn robot_truth(world: &World, i: usize) -> RobotTruth {
    let r = world.state(i).expect("index below world.len()");
    let odometry = world.odometry(i);
    let bumper = odometry.as_ref().is_some_and(|o| o.bumper);
    let (left_counts, right_counts) = odometry
        .map(|o| (u32::from(o.left_counts), u32::from(o.right_counts)))
        .unwrap_or_default();
    RobotTruth {
        id: r.id,
        bumper: u32::from(bumper),
        x_m: r.pose.translation.vector.x,
        y_m: r.pose.translation.vector.y,
        heading_rad: r.pose.rotation.angle(),
        v_m_s: r.v_m_s,
        omega_rad_s: r.omega_rad_s,
        left_counts,
        right_counts,
    }
}

/// A wheel command as the world's model takes it; `None` when malformed.
fn to_command(c: &WheelCmd) -> Option<Command> {
    let finite = [c.left_m_s, c.right_m_s, c.vx_m_s, c.vy_m_s]
        .iter()
        .all(|v| v.is_finite());
    if !finite {
        return None;
    }
    match c.kind {
        msg::cmd_kind::STOP => Some(Command::Stop),
        msg::cmd_kind::WHEELS => Some(Command::Wheels {
            left_m_s: c.left_m_s,
            right_m_s: c.right_m_s,
        }),
        msg::cmd_kind::VELOCITY => Some(Command::Velocity {
            v: nalgebra::Vector2::new(c.vx_m_s, c.vy_m_s),
        }),
        _ => None,
    }
}

fn apply(world: &mut World, topo: &Topology, i: usize, c: &WheelCmd, outcome: &mut Outcome) {
    match to_command(c) {
        Some(cmd) => world.command(i, cmd),
        None => {
            outcome.bad_commands += 1;
            if outcome.bad_commands <= 10 {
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

/// Lockstep: how long the world polls for the step's last commands before it sleeps.
/// The agents answer within tens of microseconds of each other, and a WaitSet wake-up
/// costs about as much again; a short spin saves a sleep and a wake per step at the
/// price of at most this much of one core.
const SPIN: Duration = Duration::from_micros(50);

fn lockstep(bus: &Bus, ports: &Ports, topo: &Topology, world: &mut World) -> Result<Outcome> {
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

    let mut outcome = Outcome::default();
    let mut absent = vec![false; n];
    let mut pending: Vec<Option<WheelCmd>> = vec![None; n];
    // The camera tells in each ack which step it needs next (its next exposure or
    // delivery); on the others it is neither woken nor waited for.
    let mut camera_next: u64 = 0;
    let mut camera_absent = false;
    for k in 0..=steps {
        let last = k == steps;
        let camera_step = camera && (camera_absent || k >= camera_next);
        publish(ports, world, k, last, camera_step || last)?;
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
        let deadline = Instant::now() + timeout;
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
            ports.ack.for_each(|a| {
                if a.header.seq == k {
                    camera_done = true;
                    camera_next = a.next_step;
                    if camera_absent {
                        camera_absent = false;
                        eprintln!("world: camera answers again at step {k}");
                    }
                }
            })?;
            let waiting = (0..n).any(|i| pending[i].is_none() && !absent[i]) || !camera_done;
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
                break;
            }
            let spin_until = now + SPIN;
            let mut arrived = false;
            while Instant::now() < spin_until {
                if ports
                    .cmds
                    .iter()
                    .enumerate()
                    .any(|(i, c)| pending[i].is_none() && c.has_samples())
                    || (!camera_done && ports.ack.has_samples())
                {
                    arrived = true;
                    break;
                }
                std::hint::spin_loop();
            }
            if arrived {
                continue;
            }
            if wait(&ws, deadline - now)? == Wake::Terminate {
                outcome.terminated_early = true;
                return Ok(outcome);
            }
        }
        for (i, p) in pending.iter().enumerate() {
            match p {
                Some(c) => apply(world, topo, i, c, &mut outcome),
                None => world.stop(i),
            }
        }
        world.advance(dt);
    }
    Ok(outcome)
}

fn realtime(bus: &Bus, ports: &Ports, topo: &Topology, world: &mut World) -> Result<Outcome> {
    let dt = topo.timing.control_period_s;
    let rate = topo.timing.rate;
    if !(rate > 0.0 && rate.is_finite()) {
        bail!("realtime rate must be positive, got {rate}");
    }
    let wall_period = Duration::from_secs_f64(dt / rate);
    let mut outcome = Outcome::default();
    let start = Instant::now();
    let mut k: u64 = 0;
    loop {
        let last = world.time_s() + 1e-9 >= topo.timing.duration_s;
        publish(ports, world, k, last, true)?;
        outcome.steps = k;
        if last {
            break;
        }
        k += 1;
        let next = start + wall_period.mul_f64(k as f64);
        let now = Instant::now();
        if next > now && !bus.sleep(next - now) {
            outcome.terminated_early = true;
            break;
        }
        if bus.terminating() {
            outcome.terminated_early = true;
            break;
        }
        for (i, sub) in ports.cmds.iter().enumerate() {
            if let Some(c) = sub.latest()? {
                apply(world, topo, i, &c, &mut outcome);
            }
        }
        world.advance(dt);
    }
    Ok(outcome)
}

/// `world.json` in the run directory: the final truth, for the supervisor's summary.
fn write_final(spec: &RunSpec, topo: &Topology, world: &World, outcome: &Outcome) -> Result<()> {
    let robots: Vec<serde_json::Value> = (0..world.len())
        .map(|i| robot_truth(world, i))
        .map(|r| {
            serde_json::json!({
                "id": r.id, "x_m": r.x_m, "y_m": r.y_m, "heading_rad": r.heading_rad,
            })
        })
        .collect();
    let doc = serde_json::json!({
        "sim_time_s": ns_to_s(s_to_ns(world.time_s())),
        "steps": outcome.steps,
        "contacts": world.contacts(),
        "min_separation_m": world.min_separation_m(),
        "max_overlap_m": world.max_overlap_m(),
        "missed_commands": outcome.missed_commands,
        "bad_commands": outcome.bad_commands,
        "terminated_early": outcome.terminated_early,
        "robots": robots,
        "mode": topo.timing.mode,
    });
    let path = spec.run_dir.join("world.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
