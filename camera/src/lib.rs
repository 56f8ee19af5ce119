//! The overhead webcam of the rendezvous lab and its fiducial-marker detector, as a pure
//! model: true robot poses in, late and imperfect detections out.
//!
//! The lab (thesis ch. 4.3) had a Logitech C600 (1600x1200) on the ceiling looking down
//! at ARToolkit markers on the robots, modelled as a pinhole. Its errors were bad
//! lighting, skew from an improperly fixed camera, a limited field of view, frame-rate
//! lag and motion blur. This crate reproduces each of them from first principles:
//!
//! * [`lens`]: the pinhole intrinsics and Brown-Conrady distortion, with the exact
//!   (Newton) undistortion a calibrated detector applies;
//! * [`rig`]: where the camera hangs, how its unknown mounting tilt turns it, and how
//!   the detector (which believes it untilted) maps pixels back to the floor; also
//!   [`floor_footprint`] and [`height_to_fit`] for placing a camera;
//! * [`model`]: the capture pipeline, stage by stage (projection, field of view,
//!   lights, motion blur, detection, confidence, latency), in [`CameraModel::capture`].
//!
//! A [`CameraModel`] is built from the topology's
//! [`CameraParams`](swarm::topology::CameraParams) and the run's seed. The camera
//! process asks it when the next frame is due ([`CameraModel::next_exposure_s`]), hands
//! it the world's ground truth as [`TrueRobot`]s at that time, and publishes the
//! resulting [`Frame`] of [`Sighting`]s at its `deliver_at_s`. Nothing here does I/O,
//! keeps a clock or panics on bad input; all randomness comes from
//! [`swarm::rng::Stream`], so the same seed gives the same frames.
//!
//! ```
//! use camera::{CameraModel, TrueRobot};
//! use nalgebra::{Isometry2, Point2, Vector2};
//! use swarm::topology::CameraParams;
//!
//! let params = CameraParams {
//!     enabled: true,
//!     position: Point2::new(0.0, 0.0),
//!     height_m: 3.0,
//!     width_px: 1600,
//!     height_px: 1200,
//!     fx_px: 1400.0,
//!     fy_px: 1400.0,
//!     cx_px: 800.0,
//!     cy_px: 600.0,
//!     k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0,
//!     tilt_roll_rad: 0.0,
//!     tilt_pitch_rad: 0.0,
//!     pixel_noise_px: 0.0,
//!     marker_size_m: 0.1,
//!     frame_rate_hz: 30.0,
//!     latency_s: 0.1,
//!     exposure_s: 1.0 / 60.0,
//!     dropout_base: 0.0,
//!     blur_limit_px: f64::INFINITY,
//!     lights_off: vec![],
//! };
//! let mut cam = CameraModel::new(&params, 42);
//! let robot = TrueRobot {
//!     id: 3,
//!     pose: Isometry2::new(Vector2::new(0.5, -0.2), 0.3),
//!     speed_m_s: 0.0,
//!     omega_rad_s: 0.0,
//! };
//! let t = cam.next_exposure_s();
//! let frame = cam.capture(t, &[robot]);
//! assert_eq!(frame.deliver_at_s, t + 0.1);
//! assert!((frame.detections[0].pose.translation.vector - robot.pose.translation.vector).norm() < 1e-9);
//! assert_eq!(cam.next_exposure_s(), 1.0 / 30.0);
//! ```

#![warn(missing_docs)]

/// The lens model, shared with the recorder's view of the camera's footprint.
pub use swarm::lens;
pub mod model;
pub mod rig;
pub mod shutter;

pub use model::{CameraModel, Frame, Sighting, TrueRobot};
pub use rig::{floor_footprint, height_to_fit, MARKER_PLANE_HEIGHT_M};
