//! The camera between its ports: the model, the frames it holds for their latency,
//! its totals and the state it handled last. It is handed the world's states and
//! the monotonic clock, and answers what to publish; the process does the I/O.
//!
//! In lockstep it acks each state it handles, with the next step it needs to see,
//! so that the world wakes it only then ([`next_needed_step`]). A state no newer
//! than one handled (a restarted world re-announces its last step, maybe an earlier
//! one) takes and delivers nothing and is acked again.

use crate::{CameraModel, Frame, TrueRobot};
use std::collections::VecDeque;
use swarm::msg::{self, Ack, FrameHeader, Header};
use swarm::report::CameraReport;
use swarm::resume::CameraResume;
use swarm::time::s_to_ns;

/// The camera between its ports.
pub struct Shutter {
    model: CameraModel,
    lockstep: bool,
    dt_s: f64,
    /// Frames taken, awaiting delivery, with the monotonic clock at exposure.
    pending: VecDeque<(Frame, u64)>,
    totals: CameraReport,
    /// The last frame's number.
    seq: u64,
    /// Simulated time of the newest state handled.
    handled_ns: Option<u64>,
}

/// What handling one state came to: frames to publish now, in order, and (lockstep)
/// the ack to send after them.
pub struct Handled {
    /// Frames to publish now, in order, with their headers.
    pub frames: Vec<(FrameHeader, Frame)>,
    /// Lockstep: the ack of the state, to send after the frames.
    pub ack: Option<Ack>,
}

impl Shutter {
    /// A camera with `model`, going on from `resume`'s totals and frame number if given.
    pub fn new(
        model: CameraModel,
        lockstep: bool,
        dt_s: f64,
        resume: Option<&CameraResume>,
    ) -> Self {
        let mut totals = CameraReport::default();
        let mut seq = 0;
        if let Some(r) = resume {
            let h = &r.header;
            totals.frames = h.total_frames;
            totals.detections = h.total_detections;
            totals.dropouts = h.total_dropouts;
            totals.restarts = r.restarts;
            seq = h.header.seq;
        }
        Shutter {
            model,
            lockstep,
            dt_s,
            pending: VecDeque::new(),
            totals,
            seq,
            handled_ns: None,
        }
    }

    /// The totals so far (`camera.json` at the end).
    pub fn totals(&self) -> &CameraReport {
        &self.totals
    }

    /// Simulated time of the newest state handled; `None` before the first.
    pub fn handled_ns(&self) -> Option<u64> {
        self.handled_ns
    }

    /// When a frame due at `deliver_at_s` and handed out while handling step `k` is
    /// delivered. Lockstep: not before just after tick k. Agents answer tick k while
    /// the camera handles state k, and release the frames delivered by t(k): a frame
    /// due by then (a camera without latency) would reach some agents at tick k and
    /// others at k + 1, as the processes happen to be scheduled. Delivered after tick
    /// k, every agent takes it at tick k + 1, before which the world waits for this
    /// step's ack.
    fn delivery_ns(&self, deliver_at_s: f64, k: u64) -> u64 {
        let due = s_to_ns(deliver_at_s);
        if self.lockstep {
            due.max(k.saturating_mul(s_to_ns(self.dt_s)).saturating_add(1))
        } else {
            due
        }
    }

    /// The state `h` with the robots `truth`, at monotonic time `mono_ns`: takes a
    /// frame if one is due, hands out every held frame due (lockstep: by the next
    /// step), and acks the step (lockstep). A state no newer than one handled already
    /// takes and hands out nothing, and is acked again.
    pub fn handle(
        &mut self,
        h: &msg::WorldStateHeader,
        truth: &[TrueRobot],
        mono_ns: u64,
    ) -> Handled {
        let t = h.header.sim_time_s();
        let again = self.handled_ns.is_some_and(|t0| h.header.sim_time_ns <= t0);
        let mut out = Handled {
            frames: Vec::new(),
            ack: None,
        };
        if !again {
            self.handled_ns = Some(h.header.sim_time_ns);
            if t + 1e-12 >= self.model.next_exposure_s() {
                let frame = self.model.capture(t, truth);
                self.pending.push_back((frame, mono_ns));
            }
            // Lockstep: everything due by the next step goes out now, before the ack;
            // agents release a frame only once their clock reaches its delivery time.
            let horizon = if self.lockstep { t + self.dt_s } else { t };
            while self
                .pending
                .front()
                .is_some_and(|(f, _)| f.deliver_at_s <= horizon + 1e-12)
            {
                let (f, mono) = self.pending.pop_front().expect("front exists");
                let delivery_ns = self.delivery_ns(f.deliver_at_s, h.header.seq);
                let totals = &mut self.totals;
                totals.frames += 1;
                totals.detections += f.detections.len() as u64;
                totals.dropouts += u64::from(f.dropouts);
                totals.out_of_view += u64::from(f.out_of_view);
                totals.lights_off_frames += u64::from(f.lights_off);
                self.seq += 1;
                let header = FrameHeader {
                    header: Header::new(self.seq, delivery_ns, msg::SENDER_CAMERA),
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
                out.frames.push((header, f));
            }
        }
        if self.lockstep {
            let next_step = next_needed_step(
                h.header.seq,
                self.dt_s,
                self.model.next_exposure_s(),
                self.pending.front().map(|(f, _)| f.deliver_at_s),
            );
            out.ack = Some(Ack {
                header: Header::new(h.header.seq, h.header.sim_time_ns, msg::SENDER_CAMERA),
                next_step,
            });
        }
        out
    }
}

/// The first step after `k` whose state the camera must handle: the one at or after
/// its next exposure, or the one before which its next held frame is due (frames due
/// by t(k+1) go out while handling step k). Erring early only costs a wake-up.
pub fn next_needed_step(
    k: u64,
    dt_s: f64,
    next_exposure_s: f64,
    next_delivery_s: Option<f64>,
) -> u64 {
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
    use super::*;
    use nalgebra::{Isometry2, Vector2};
    use swarm::topology::CameraParams;

    const DT: f64 = 0.015;

    /// A noisy 30 Hz camera with 0.1 s latency over the origin: the lab's C600.
    fn params() -> CameraParams {
        CameraParams {
            pixel_noise_px: 0.5,
            latency_s: 0.1,
            dropout_base: 0.2,
            ..crate::rig::tests::c600()
        }
    }

    fn robots() -> Vec<TrueRobot> {
        (0..3)
            .map(|i| TrueRobot {
                id: i,
                pose: Isometry2::new(Vector2::new(0.3 * f64::from(i), -0.2), 0.1),
                speed_m_s: 0.0,
                omega_rad_s: 0.0,
            })
            .collect()
    }

    /// Lockstep state `k`.
    fn state(k: u64) -> msg::WorldStateHeader {
        msg::WorldStateHeader {
            header: Header {
                seq: k,
                sim_time_ns: k * s_to_ns(DT),
                ..Header::default()
            },
            ..Default::default()
        }
    }

    /// Frames and acks of handling `steps` in order, publish stamps left out.
    fn handle_all(shutter: &mut Shutter, steps: &[u64]) -> (Vec<(u64, u64, Frame)>, Vec<Ack>) {
        let (mut frames, mut acks) = (Vec::new(), Vec::new());
        for &k in steps {
            let out = shutter.handle(&state(k), &robots(), 0);
            for (h, f) in out.frames {
                frames.push((h.header.seq, h.total_frames, f));
            }
            let mut ack = out.ack.expect("lockstep acks every state handled");
            ack.header.publish_mono_ns = 0;
            acks.push(ack);
        }
        (frames, acks)
    }

    #[test]
    fn a_state_handled_again_takes_and_delivers_nothing_and_is_acked_again() {
        let camera = || Shutter::new(CameraModel::new(&params(), 3), true, DT, None);
        let straight: Vec<u64> = (0..60).collect();
        // The world restarts after step 30 and re-announces it; after step 45 it
        // restarts from an older state, step 40 (the supervisor had not read the
        // newer ones yet).
        let mut replayed: Vec<u64> = (0..=30).collect();
        replayed.extend(30..=45);
        replayed.extend(40..60);
        let (a, acks_a) = handle_all(&mut camera(), &straight);
        let mut twice = camera();
        let (b, acks_b) = handle_all(&mut twice, &replayed);
        assert!(a.len() > 10, "{} frames", a.len());
        assert_eq!(a, b, "the same frames, numbered alike");
        // Every state handled is acked, again ones too, with the next step needed
        // as it was.
        assert_eq!(acks_b.len(), replayed.len());
        assert_eq!(acks_b[31], acks_b[30], "step 30 acked again alike");
        for (ack, &k) in acks_b.iter().zip(&replayed) {
            assert_eq!(ack.header.seq, k);
            assert!(ack.next_step > k);
        }
        assert_eq!(acks_a[..31], acks_b[..31]);
        assert_eq!(acks_a[46..], acks_b[53..], "steps 46 to 59");
        let totals = |s: &Shutter| (s.totals.frames, s.totals.detections, s.totals.dropouts);
        let mut straight_camera = camera();
        handle_all(&mut straight_camera, &straight);
        assert_eq!(totals(&twice), totals(&straight_camera));
    }

    #[test]
    fn a_restarted_camera_numbers_on_and_takes_a_frame_at_once() {
        let resume = CameraResume {
            header: FrameHeader {
                header: Header {
                    seq: 7,
                    ..Header::default()
                },
                total_frames: 7,
                total_detections: 19,
                total_dropouts: 2,
                ..FrameHeader::default()
            },
            restarts: 1,
        };
        let model = CameraModel::restarted(&params(), 3, 1);
        let mut shutter = Shutter::new(model, true, DT, Some(&resume));
        // Restarted at step 67 (1.005 s): a frame then, delivered at 1.105 s, while
        // handling step 73 (by t(74) = 1.11 s).
        let (frames, acks) = handle_all(&mut shutter, &(67..74).collect::<Vec<_>>());
        assert_eq!(acks[0].next_step, 69, "next exposure 1.0333 s, at t(69)");
        assert_eq!(frames.len(), 1);
        let (seq, total, f) = &frames[0];
        assert_eq!((*seq, *total), (8, 8));
        assert_eq!(f.exposure_time_s, state(67).header.sim_time_s());
        let t = &shutter.totals;
        assert_eq!(t.detections, 19 + f.detections.len() as u64);
        assert_eq!(t.dropouts, 2 + u64::from(f.dropouts));
        assert_eq!(t.restarts, 1);
    }

    #[test]
    fn in_lockstep_a_frame_without_latency_is_delivered_after_the_tick_of_its_step() {
        let instant = CameraParams {
            latency_s: 0.0,
            ..params()
        };
        let mut shutter = Shutter::new(CameraModel::new(&instant, 3), true, DT, None);
        let out = shutter.handle(&state(40), &robots(), 0);
        let (h, f) = &out.frames[0];
        assert_eq!(f.exposure_time_s, state(40).header.sim_time_s());
        let tick = |k: u64| k * s_to_ns(DT);
        // Agents answering tick 40 do not take it (nothing orders them and the
        // camera), those answering tick 41 all do.
        assert!(h.header.sim_time_ns > tick(40), "{}", h.header.sim_time_ns);
        assert!(h.header.sim_time_ns <= tick(41));
        // With latency, the due time stands; in realtime, always.
        let late = Shutter::new(CameraModel::new(&params(), 3), true, DT, None);
        assert_eq!(late.delivery_ns(0.7, 40), s_to_ns(0.7));
        let realtime = Shutter::new(CameraModel::new(&instant, 3), false, DT, None);
        assert_eq!(realtime.delivery_ns(0.6, 40), s_to_ns(0.6));
    }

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
