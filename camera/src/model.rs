//! The capture pipeline: true robots in, one frame of detections out.
//!
//! [`CameraModel::capture`] runs these stages for each robot, in order:
//!
//! 1. **Projection** (the true camera). The marker is a square of side `marker_size_m`
//!    centred on the robot and aligned with its heading, lying in the plane
//!    `z = MARKER_PLANE_HEIGHT_M`. Its four corners go through the *tilted* pinhole
//!    (see the [`rig`](crate::rig) module for the frames), then through the Brown-Conrady
//!    distortion, then the intrinsics, to pixels; each pixel coordinate gets independent
//!    Gaussian noise of standard deviation `pixel_noise_px` (stream `"pixels"`, eight
//!    draws per robot per frame whatever happens to it, so one robot leaving the view
//!    does not change the noise of the others).
//! 2. **Field of view.** The marker counts only if all four noisy corners are inside
//!    `[0, width) x [0, height)`, and every corner is in front of the camera and inside
//!    the lens's fold radius (beyond it the distortion polynomial would fold far-away
//!    points back into the picture). Otherwise `out_of_view += 1`.
//! 3. **Lights.** When the exposure time is inside a `lights_off` interval
//!    (`start <= t < end`) nothing is detected: every marker in view counts as a
//!    dropout and the frame has `lights_off = true`, which tells the two causes apart.
//! 4. **Motion blur.** The marker smears over
//!    `blur_px = (|v| + |omega| r) * exposure_s * fx / D` pixels, where `r` is the
//!    marker's half-diagonal and `D` the depth from the optical centre to the marker
//!    plane (the translational smear plus the corners' rotational smear). It is missed
//!    with probability `dropout_base + (1 - dropout_base) * b`, with
//!    `b = clamp(blur_px / blur_limit_px, 0, 1)` (one uniform draw of stream
//!    `"dropout"` per robot per frame); a missed marker adds to `dropouts`.
//! 5. **Detection** (the detector's belief). The detector knows the intrinsics and the
//!    distortion (it was calibrated) but not the tilt: it undistorts each corner exactly
//!    ([`Distortion::undistort`](crate::lens::Distortion::undistort)), back-projects it
//!    onto the marker plane as if the camera looked straight down, and fits the marker
//!    square to the four floor points: position is the corners' mean, heading the
//!    least-squares rotation of the model square onto them (2-D Procrustes,
//!    `atan2(sum m_i x q_i, sum m_i . q_i)` over model corners `m_i` and centred
//!    measured corners `q_i`). Pixel noise thus becomes floor noise of standard
//!    deviation `sigma D / (2 fx)` per axis for the position and
//!    `sigma D / (fx s sqrt 2)` for the heading (`s` the marker side), and the tilt a
//!    systematic skew of about `D tan(pitch)` in `x` and `-D tan(roll)` in `y`.
//! 6. **Confidence.** `(1 - b) * side_px / (side_px + 4 sigma)`, where `side_px` is the
//!    mean edge length of the marker's noiseless pixel quadrilateral (its apparent
//!    size): it falls linearly with blur to 0 at the blur limit, and halves when the
//!    noise is a quarter of the marker's side. A perfect camera gives 1.
//! 7. **Latency.** `deliver_at_s = exposure_time_s + latency_s`.
//!
//! Frames are due at `k / frame_rate_hz`, `k = 0, 1, ...` ([`CameraModel::next_exposure_s`]).

use crate::rig::Rig;
use nalgebra::{Isometry2, Point2, Vector2};
use serde::{Deserialize, Serialize};
use swarm::rng::Stream;
use swarm::topology::CameraParams;

/// A robot as it truly is at the moment of exposure (from the world's ground truth).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrueRobot {
    /// The robot's (and its marker's) id.
    pub id: u32,
    /// Pose on the floor: metres, heading in radians.
    pub pose: Isometry2<f64>,
    /// Forward speed (its sign is irrelevant to blur).
    pub speed_m_s: f64,
    /// Turn rate (its sign is irrelevant to blur).
    pub omega_rad_s: f64,
}

/// One marker the detector found: the camera's own record, before it is written out
/// as a [`swarm::msg::Detection`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sighting {
    /// The marker's (robot's) id.
    pub id: u32,
    /// The detector's estimate of the robot's pose on the floor plane (metres; heading in
    /// radians, in `(-pi, pi]`).
    pub pose: Isometry2<f64>,
    /// How much to trust it, in `[0, 1]` (see the module doc).
    pub confidence: f32,
}

impl Sighting {
    /// As `camera/frame` carries it.
    pub fn to_wire(&self) -> swarm::msg::Detection {
        swarm::msg::Detection {
            id: self.id,
            confidence: self.confidence,
            x_m: self.pose.translation.vector.x,
            y_m: self.pose.translation.vector.y,
            heading_rad: self.pose.rotation.angle(),
        }
    }
}

/// One frame's output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Simulated time of mid-exposure: the instant the detections describe.
    pub exposure_time_s: f64,
    /// Simulated time at which the detections become available.
    pub deliver_at_s: f64,
    /// Exposure duration used for blur.
    pub exposure_s: f64,
    /// Markers found, in the order of the robots given.
    pub detections: Vec<Sighting>,
    /// Markers in view but missed (blur, base dropout rate, lights off).
    pub dropouts: u32,
    /// Markers not fully in the image.
    pub out_of_view: u32,
    /// The exposure fell in a lights-off interval (then every marker in view is a dropout).
    pub lights_off: bool,
}

/// Confidence halves when the corner noise is `1 / NOISE_CONFIDENCE` of the marker side.
const NOISE_CONFIDENCE: f64 = 4.0;

/// The overhead camera and its marker detector; holds its random streams and the frame
/// schedule.
#[derive(Debug, Clone)]
pub struct CameraModel {
    /// `None`: the camera cannot see (disabled or unusable parameters).
    rig: Option<Rig>,
    marker_size_m: f64,
    pixel_noise_px: f64,
    exposure_s: f64,
    latency_s: f64,
    dropout_base: f64,
    blur_limit_px: f64,
    lights_off: Vec<(f64, f64)>,
    /// 0 when no frames are ever due.
    frame_rate_hz: f64,
    next_index: u64,
    pixels: Stream,
    dropout: Stream,
}

/// `x` if finite and at least 0, else `fallback`.
fn non_negative_or(x: f64, fallback: f64) -> f64 {
    if x.is_finite() && x >= 0.0 {
        x
    } else {
        fallback
    }
}

impl CameraModel {
    /// The camera of `params`, its noise drawn from streams `"pixels"` and `"dropout"` of
    /// process `"camera"` of the run seeded `seed`.
    ///
    /// Never fails; it clamps what it cannot use:
    /// * `enabled = false`, or geometry that cannot image (non-finite or non-positive
    ///   focal lengths, non-finite principal point, distortion, tilt or position, the
    ///   optical centre not above the marker plane, an empty image, a marker size not
    ///   finite and positive): the camera is blind, every robot is out of view, and (if
    ///   disabled) no frame is ever due;
    /// * `frame_rate_hz` not finite and positive: no frame is ever due;
    /// * `pixel_noise_px`: its absolute value, NaN as 0;
    /// * `exposure_s`, `latency_s`: negative or non-finite as 0;
    /// * `dropout_base`: clamped to `[0, 1]`, NaN as 0;
    /// * `blur_limit_px`: NaN as infinite (no limit); 0 or below as 0 (any motion is
    ///   missed);
    /// * lights-off intervals with `end <= start` or a NaN are empty.
    pub fn new(params: &CameraParams, seed: u64) -> Self {
        Self::restarted(params, seed, 0)
    }

    /// The camera of `params` as [`new`](Self::new) builds it, for a camera process
    /// restarted `restart` times in the run: its streams are `"pixels/restart-<n>"`
    /// and `"dropout/restart-<n>"` (restart 0 is [`new`](Self::new)'s), so that it
    /// draws fresh noise rather than the run's first again, the same in every run
    /// with as many restarts. Its first frame is due at once: it takes one at the
    /// first time it is given.
    pub fn restarted(params: &CameraParams, seed: u64, restart: u32) -> Self {
        let stream = |name: &str| {
            if restart == 0 {
                Stream::new(seed, "camera", name)
            } else {
                Stream::new(seed, "camera", &format!("{name}/restart-{restart}"))
            }
        };
        let marker_ok = params.marker_size_m.is_finite() && params.marker_size_m > 0.0;
        let rig = if params.enabled && marker_ok {
            Rig::new(params)
        } else {
            None
        };
        let frame_rate_hz =
            if params.enabled && params.frame_rate_hz.is_finite() && params.frame_rate_hz > 0.0 {
                params.frame_rate_hz
            } else {
                0.0
            };
        let pixel_noise_px = if params.pixel_noise_px.is_nan() {
            0.0
        } else {
            params.pixel_noise_px.abs()
        };
        let dropout_base = if params.dropout_base.is_nan() {
            0.0
        } else {
            params.dropout_base.clamp(0.0, 1.0)
        };
        let blur_limit_px = if params.blur_limit_px.is_nan() {
            f64::INFINITY
        } else {
            params.blur_limit_px.max(0.0)
        };
        CameraModel {
            rig,
            marker_size_m: params.marker_size_m,
            pixel_noise_px,
            exposure_s: non_negative_or(params.exposure_s, 0.0),
            latency_s: non_negative_or(params.latency_s, 0.0),
            dropout_base,
            blur_limit_px,
            lights_off: params
                .lights_off
                .iter()
                .copied()
                .filter(|(a, b)| a < b)
                .collect(),
            frame_rate_hz,
            next_index: 0,
            pixels: stream("pixels"),
            dropout: stream("dropout"),
        }
    }

    /// Simulated time of the next frame due (`+inf` when none ever is).
    pub fn next_exposure_s(&self) -> f64 {
        self.frame_time(self.next_index)
    }

    fn frame_time(&self, k: u64) -> f64 {
        if self.frame_rate_hz > 0.0 && k < u64::MAX {
            k as f64 / self.frame_rate_hz
        } else {
            // No rate, or the schedule ran past any representable frame (t = +inf).
            f64::INFINITY
        }
    }

    /// Moves the schedule to the first frame strictly after `t_s` (never backwards, so an
    /// early call leaves the due frame due).
    fn advance_schedule(&mut self, t_s: f64) {
        if self.frame_rate_hz <= 0.0 || t_s.is_nan() {
            return;
        }
        // `as` saturates: negative times give 0, huge ones u64::MAX.
        let mut k = ((t_s * self.frame_rate_hz).floor() as u64).saturating_add(1);
        // The product can round across an integer; settle on the least k with time > t.
        for _ in 0..4 {
            if k > 0 && self.frame_time(k - 1) > t_s {
                k -= 1;
            } else if self.frame_time(k) <= t_s && k < u64::MAX {
                k += 1;
            } else {
                break;
            }
        }
        self.next_index = self.next_index.max(k);
    }

    fn lights_off_at(&self, t_s: f64) -> bool {
        self.lights_off.iter().any(|&(a, b)| a <= t_s && t_s < b)
    }

    /// The marker's corners in the robot frame: front-left, front-right, back-right,
    /// back-left.
    fn model_corners(&self) -> [Vector2<f64>; 4] {
        let h = 0.5 * self.marker_size_m;
        [
            Vector2::new(h, h),
            Vector2::new(h, -h),
            Vector2::new(-h, -h),
            Vector2::new(-h, h),
        ]
    }

    /// Blur as a fraction of the blur limit, in `[0, 1]`; non-finite motion counts as 1.
    fn blur_fraction(&self, rig: &Rig, robot: &TrueRobot) -> f64 {
        let half_diagonal = self.marker_size_m / std::f64::consts::SQRT_2;
        let smear_m =
            (robot.speed_m_s.abs() + robot.omega_rad_s.abs() * half_diagonal) * self.exposure_s;
        let blur_px = smear_m * rig.intrinsics.fx_px / rig.depth_m();
        if !blur_px.is_finite() {
            1.0
        } else if blur_px <= 0.0 {
            0.0
        } else if blur_px >= self.blur_limit_px {
            1.0
        } else {
            blur_px / self.blur_limit_px
        }
    }

    /// Takes one frame at simulated time `t_s` of the robots as they are at `t_s`, and
    /// moves the schedule to the first frame due after `t_s`.
    ///
    /// The caller calls it when `t_s >= next_exposure_s()`; a late call skips the frames
    /// it missed, an early one still takes a frame (and the due one stays due).
    pub fn capture(&mut self, t_s: f64, robots: &[TrueRobot]) -> Frame {
        self.advance_schedule(t_s);
        let mut frame = Frame {
            exposure_time_s: t_s,
            deliver_at_s: t_s + self.latency_s,
            exposure_s: self.exposure_s,
            detections: Vec::new(),
            dropouts: 0,
            out_of_view: 0,
            lights_off: self.lights_off_at(t_s),
        };
        let Some(rig) = self.rig.clone() else {
            frame.out_of_view = u32::try_from(robots.len()).unwrap_or(u32::MAX);
            return frame;
        };
        let model = self.model_corners();
        for robot in robots {
            // 1. Projection, with every noise draw made whatever the outcome.
            let mut imaged = true;
            let mut ideal = [Point2::origin(); 4];
            let mut corners = [Point2::origin(); 4];
            for ((corner, clean), m) in corners.iter_mut().zip(&mut ideal).zip(&model) {
                let noise = Vector2::new(
                    self.pixels.gaussian(0.0, self.pixel_noise_px),
                    self.pixels.gaussian(0.0, self.pixel_noise_px),
                );
                match rig.project(&(robot.pose * Point2::from(*m))) {
                    Some(px) => {
                        *clean = px;
                        *corner = px + noise;
                    }
                    None => imaged = false,
                }
            }
            let draw = self.dropout.uniform();
            // 2. Field of view.
            if !(imaged && corners.iter().all(|c| rig.in_image(c))) {
                frame.out_of_view = frame.out_of_view.saturating_add(1);
                continue;
            }
            // 3. Lights.
            if frame.lights_off {
                frame.dropouts = frame.dropouts.saturating_add(1);
                continue;
            }
            // 4. Motion blur.
            let blur = self.blur_fraction(&rig, robot);
            let p_miss = self.dropout_base + (1.0 - self.dropout_base) * blur;
            if draw < p_miss {
                frame.dropouts = frame.dropouts.saturating_add(1);
                continue;
            }
            // 5. Detection; 6. confidence.
            match detect(&rig, &model, &corners) {
                Some(pose) => frame.detections.push(Sighting {
                    id: robot.id,
                    pose,
                    confidence: self.confidence(blur, &ideal),
                }),
                None => frame.dropouts = frame.dropouts.saturating_add(1),
            }
        }
        frame
    }

    /// From the blur fraction and the marker's noiseless pixel corners.
    fn confidence(&self, blur: f64, corners: &[Point2<f64>; 4]) -> f32 {
        let side_px = (0..4)
            .map(|i| (corners[(i + 1) % 4] - corners[i]).norm())
            .sum::<f64>()
            / 4.0;
        let noise = side_px / (side_px + NOISE_CONFIDENCE * self.pixel_noise_px);
        let c = (1.0 - blur) * noise;
        if c.is_nan() {
            0.0
        } else {
            c.clamp(0.0, 1.0) as f32
        }
    }
}

/// The detector: pixel corners to the floor pose of the marker, believing the camera
/// untilted. `None` when a corner has no ray (cannot happen for in-image corners of a
/// lens that is monotonic across the image).
fn detect(
    rig: &Rig,
    model: &[Vector2<f64>; 4],
    corners: &[Point2<f64>; 4],
) -> Option<Isometry2<f64>> {
    let mut floor = [Point2::origin(); 4];
    for (f, c) in floor.iter_mut().zip(corners) {
        *f = rig.back_project(c)?;
    }
    let centre = floor.iter().map(|p| p.coords).sum::<Vector2<f64>>() / 4.0;
    let (mut cross, mut dot) = (0.0, 0.0);
    for (m, f) in model.iter().zip(&floor) {
        let q = f.coords - centre;
        cross += m.x * q.y - m.y * q.x;
        dot += m.dot(&q);
    }
    Some(Isometry2::new(centre, cross.atan2(dot)))
}

#[cfg(test)]
mod tests;
