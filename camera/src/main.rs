//! The camera process: the lab's overhead webcam and its marker detector.
//!
//! Reads the truth on `world/state`, takes a frame when one is due, and publishes
//! its detections on `camera/frame` once the camera's latency has passed (in lockstep:
//! at the step boundary the delivery falls in). In lockstep it acks each world step on
//! `clock/ack` so that the world knows every frame due by the next step is out.

use anyhow::{Context, Result};
use camera::{CameraModel, Frame, TrueRobot};
use clap::Parser;
use nalgebra::{Isometry2, Vector2};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use swarm::channel::{wait, Bus, Capacity, Heartbeat, Wake};
use swarm::msg::{self, names, Ack, Detection, FrameHeader, Header, RobotTruth};
use swarm::run::RunSpec;
use swarm::time::{monotonic_ns, s_to_ns};
use swarm::topology::Mode;

#[derive(Parser)]
#[command(about = "The camera process of a swarm run (started by the supervisor)")]
struct Args {
    /// The run directory.
    #[arg(long)]
    run: PathBuf,
}

fn main() -> ExitCode {
    swarm::run::exit_code("camera", run(&Args::parse()))
}

#[derive(Default, serde::Serialize)]
struct Totals {
    frames: u64,
    detections: u64,
    dropouts: u64,
    out_of_view: u64,
    lights_off_frames: u64,
}

fn run(args: &Args) -> Result<()> {
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    let n = topo.robots.len();
    let bus = Bus::open(&spec, "camera", Capacity::for_robots(n))?;
    let state = bus.slice_subscriber::<RobotTruth, msg::WorldStateHeader>(names::WORLD_STATE)?;
    let frames = bus.slice_publisher::<Detection, FrameHeader>(names::CAMERA_FRAME, n)?;
    let ack = bus.publisher::<Ack>(names::CLOCK_ACK)?;
    let mut status = Heartbeat::new(&bus, names::CAMERA_STATUS, msg::SENDER_CAMERA)?;
    let lockstep = topo.timing.mode == Mode::Lockstep;
    let dt = topo.timing.control_period_s;
    let mut model = CameraModel::new(&topo.camera, topo.seed);

    status.phase(msg::phase::READY)?;

    let ws = bus.waitset()?;
    let _g = state.attach(&ws)?;
    let mut pending: VecDeque<(Frame, u64)> = VecDeque::new();
    let mut totals = Totals::default();
    let mut robots: Vec<TrueRobot> = Vec::with_capacity(n);
    let mut done = false;
    while !done {
        if wait(&ws, Duration::from_secs(1))? == Wake::Terminate {
            break;
        }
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
            let t = h.header.sim_time_s();
            if t + 1e-12 >= model.next_exposure_s() {
                let frame = model.capture(t, &truth);
                pending.push_back((frame, monotonic_ns()));
            }
            // Lockstep: everything due by the next step goes out now, before the ack;
            // agents release a frame only once their clock reaches its delivery time.
            let horizon = if lockstep { t + dt } else { t };
            while pending
                .front()
                .is_some_and(|(f, _)| f.deliver_at_s <= horizon + 1e-12)
            {
                let (f, mono) = pending.pop_front().expect("front exists");
                totals.frames += 1;
                totals.detections += f.detections.len() as u64;
                totals.dropouts += u64::from(f.dropouts);
                totals.out_of_view += u64::from(f.out_of_view);
                totals.lights_off_frames += u64::from(f.lights_off);
                let header = FrameHeader {
                    header: Header::new(totals.frames, s_to_ns(f.deliver_at_s), msg::SENDER_CAMERA),
                    exposure_sim_ns: s_to_ns(f.exposure_time_s),
                    exposure_mono_ns: mono,
                    exposure_s: f.exposure_s,
                    dropouts: f.dropouts,
                    out_of_view: f.out_of_view,
                    lights_off: u32::from(f.lights_off),
                    reserved: 0,
                    total_frames: totals.frames,
                    total_detections: totals.detections,
                    total_dropouts: totals.dropouts,
                };
                frames.send_with(header, f.detections.len(), |i| {
                    let d = &f.detections[i];
                    Detection {
                        id: d.id,
                        confidence: d.confidence,
                        x_m: d.pose.translation.vector.x,
                        y_m: d.pose.translation.vector.y,
                        heading_rad: d.pose.rotation.angle(),
                    }
                })?;
                status.published()?;
            }
            status.beat()?;
            if lockstep {
                let next_step = next_needed_step(
                    h.header.seq,
                    dt,
                    model.next_exposure_s(),
                    pending.front().map(|(f, _)| f.deliver_at_s),
                );
                ack.send(Ack {
                    header: Header::new(h.header.seq, h.header.sim_time_ns, msg::SENDER_CAMERA),
                    next_step,
                })?;
            }
            if h.last != 0 {
                done = true;
            }
        }
    }
    let path = spec.run_dir.join("camera.json");
    std::fs::write(&path, serde_json::to_string_pretty(&totals)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The first step after `k` whose state the camera must handle: the one at or after
/// its next exposure, or the one before which its next held frame is due (frames due
/// by t(k+1) go out while handling step k). Erring early only costs a wake-up.
fn next_needed_step(k: u64, dt_s: f64, next_exposure_s: f64, next_delivery_s: Option<f64>) -> u64 {
    let step_at_or_after = |t: f64| -> u64 {
        let s = ((t - 1e-9) / dt_s).ceil();
        if s.is_finite() && s >= 0.0 {
            s as u64
        } else if s.is_finite() {
            0
        } else {
            u64::MAX
        }
    };
    let exposure = step_at_or_after(next_exposure_s);
    let delivery = next_delivery_s.map_or(u64::MAX, |d| step_at_or_after(d).saturating_sub(1));
    exposure.min(delivery).max(k + 1)
}

#[cfg(test)]
mod tests {
    use super::next_needed_step;

    #[test]
    fn the_needed_step_is_the_first_that_reaches_the_exposure_or_the_delivery() {
        let dt = 0.015;
        // Exposure at 0.2 s: t(13) = 0.195 < 0.2 <= t(14).
        assert_eq!(next_needed_step(0, dt, 0.2, None), 14);
        // Exposure exactly on a step: 0.06 s = t(4).
        assert_eq!(next_needed_step(0, dt, 0.06, None), 4);
        // Delivery at 0.1 s is due by t(7) = 0.105, so it goes out while handling step 6.
        assert_eq!(next_needed_step(0, dt, 1.0, Some(0.1)), 6);
        // Never earlier than the next step, and never for a camera with nothing to do.
        assert_eq!(next_needed_step(9, dt, 0.06, Some(0.0)), 10);
        assert_eq!(next_needed_step(9, dt, f64::INFINITY, None), u64::MAX);
    }
}
