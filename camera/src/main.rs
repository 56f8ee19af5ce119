//! The camera process: the lab's overhead webcam and its marker detector.
//!
//! Reads the truth on `world/state`, takes a frame when one is due, and publishes
//! its detections on `camera/frame` once the camera's latency has passed (in lockstep:
//! at the step boundary the delivery falls in). In lockstep it acks each world step on
//! `clock/ack` so that the world knows every frame due by the next step is out.
//!
//! `--resume FILE` replaces a camera that died: its frame numbers and totals go on
//! from the dead one's last frame, its noise is that of its restart, and it takes a
//! frame at the first state it sees. Frames the dead camera had taken but not yet
//! delivered (its latency) are lost.
//!
//! A state the camera has handled already (a restarted world re-announces its last
//! step, maybe an earlier one than the camera saw) is not captured or delivered
//! again; in lockstep it is acked again, as the world waits for that.
//!
//! Asked to leave, it handles the states already queued first, so that its totals at
//! the end of a lockstep run do not depend on whether it or the supervisor's request
//! came first after the world's last state.

use anyhow::{Context, Result};
use camera::shutter::Shutter;
use camera::{CameraModel, TrueRobot};
use clap::Parser;
use nalgebra::{Isometry2, Vector2};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use swarm::channel::{Bus, Capacity, Heartbeat, Wake};
use swarm::channels;
use swarm::msg;
use swarm::process::{CameraArgs, Process, Role};
use swarm::resume::CameraResume;
use swarm::run::RunSpec;
use swarm::time::monotonic_ns;
use swarm::topology::Mode;
use swarm::wake::Waker;

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    swarm::run::exit_code(&Process::Camera.to_string(), run(&CameraArgs::parse()))
}

/// Until the first state comes, the camera looks this often: the world hands its last
/// state to a camera that joined late without waking it (iceoryx2 delivers history
/// from the publisher's side, on its next send or connection update).
const FIRST_STATE_POLL: Duration = Duration::from_millis(5);

fn run(args: &CameraArgs) -> Result<()> {
    let resume: Option<CameraResume> = match &args.resume {
        Some(path) => Some(swarm::resume::read(path).context("reading the camera to resume")?),
        None => None,
    };
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    let n = topo.robots.len();
    // One camera per run, whoever starts it.
    let _lock = swarm::run::lock_or_exit(&spec.run_dir, &Process::Camera.to_string())?;
    swarm::latency::set_enabled(topo.ipc.measure);
    let bus = Bus::open(&spec, &Process::Camera.to_string(), Capacity::for_robots(n))?;
    // It samples the truth at its exposures: the states between them it skips.
    let state = bus.subscribe_slice(&channels::WORLD_STATE, Role::Camera)?;
    let frames = bus.publish_slice(&channels::CAMERA_FRAME, n)?;
    let ack = bus.publish(&channels::CLOCK_ACK)?;
    let mut status = Heartbeat::new(&bus, Process::Camera)?;
    let lockstep = topo.timing.mode == Mode::Lockstep;
    let restart = resume.as_ref().map_or(0, |r| r.restarts);
    let mut shutter = Shutter::new(
        CameraModel::restarted(&topo.camera, topo.seed, restart),
        lockstep,
        topo.timing.control_period_s,
        resume.as_ref(),
    );
    if let Some(r) = &resume {
        eprintln!(
            "camera: restart {restart} goes on after frame {} ({} frames so far)",
            r.header.header.seq, r.header.total_frames
        );
    }

    status.phase(msg::Phase::Ready)?;

    let ws = bus.waitset()?;
    let _g = state.attach(&ws)?;
    // A camera that spins sees every state, not only those the world woke it for; it
    // handles them alike: no frame is due on the others, so it only acks them too.
    let waker = Waker::new(&bus, topo.ipc.wake);
    let mut robots: Vec<TrueRobot> = Vec::with_capacity(n);
    let mut done = false;
    let mut first = true;
    while !done {
        if !first {
            let sleep = if shutter.handled_ns().is_some() {
                Duration::from_secs(1)
            } else {
                FIRST_STATE_POLL
            };
            let until = Instant::now() + sleep;
            // Asked to leave, it still handles the states already queued: at the end
            // of a lockstep run the supervisor asks as soon as the world has left, and
            // the world's last state (the frame it may bring) is then in the queue,
            // whether or not the camera got to it first.
            if waker.wait(&ws, until, || state.has_samples())? == Wake::Terminate {
                done = true;
            }
            status.beat()?;
        }
        first = false;
        let mut states: Vec<(msg::WorldStateHeader, Vec<TrueRobot>)> = Vec::new();
        state.for_each(|h, truth| {
            robots.clear();
            robots.extend(truth.iter().map(|r| TrueRobot {
                id: r.id,
                pose: Isometry2::new(Vector2::new(r.x_m, r.y_m), r.heading_rad),
                speed_m_s: r.v_m_s.abs(),
                omega_rad_s: r.omega_rad_s,
            }));
            states.push((*h, robots.clone()));
        })?;
        // Lockstep: the world wakes the camera only on the steps it asked for, and
        // the newest state is then that step's; the others queued are not needed.
        if lockstep && states.len() > 1 {
            states.drain(..states.len() - 1);
        }
        for (h, truth) in states {
            let handled = shutter.handle(&h, &truth, monotonic_ns());
            for (header, f) in &handled.frames {
                frames.send_with(*header, f.detections.len(), |i| f.detections[i].to_wire())?;
                status.published()?;
            }
            status.beat()?;
            if let Some(a) = handled.ack {
                ack.send(a)?;
            }
            if h.last != 0 {
                done = true;
            }
        }
    }
    swarm::report::write_json(
        &spec.run_dir.join(swarm::report::CAMERA_FILE),
        shutter.totals(),
    )?;
    Ok(())
}
