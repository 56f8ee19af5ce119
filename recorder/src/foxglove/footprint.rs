//! Where the overhead camera sees: the outline of its image on the plane of the
//! markers, for the scene.
//!
//! The camera's pose (`camera/src/rig.rs`) is a process crate's, which the recorder
//! may not import, so it is redone here from the same `CameraParams` and the same
//! conventions; the lens is the camera's own (`swarm::lens`): the nominal camera looks straight down
//! with image `u` along world `+x` and `v` along world `-y` (`R_nominal = diag(1, -1,
//! -1)`), the true one is turned by the mounting tilt `R_y(pitch) R_x(roll)`, and the
//! markers lie at [`MARKER_PLANE_HEIGHT_M`]. Each of [`SAMPLES_PER_SIDE`] pixels along
//! each image border is undistorted (Brown-Conrady, inverted by Newton's method), turned into the true ray and met with the marker plane. So the outline
//! is the true one, tilt and lens included, up to its sampling: between two samples
//! it is a chord of the (slightly curved, under distortion) border. A sample whose
//! undistortion does not converge, lies beyond the lens's fold (where the radial
//! polynomial stops growing, which the camera treats as not imaged) or whose ray does
//! not go down is left out.

use nalgebra::{Matrix3, Point2, Rotation3, Vector3};
use swarm::lens::{Distortion, Intrinsics};
use swarm::topology::CameraParams;

pub use swarm::lens::MARKER_PLANE_HEIGHT_M;

/// Samples along each of the image's four borders, corners included once.
pub const SAMPLES_PER_SIDE: usize = 32;

/// The camera's view of the marker plane: the image border's points there, in order
/// round the image (top-left, along the top, down the right, ...). `None` for a
/// disabled camera, parameters that cannot image (non-finite or non-positive focal
/// lengths, an empty image, the optical centre not above the markers, a non-finite
/// number) or fewer than three points seen.
pub fn camera_footprint(camera: &CameraParams) -> Option<Vec<Point2<f64>>> {
    let depth_m = camera.height_m - MARKER_PLANE_HEIGHT_M;
    let numbers = [
        camera.position.x,
        camera.position.y,
        camera.cx_px,
        camera.cy_px,
        camera.k1,
        camera.k2,
        camera.k3,
        camera.p1,
        camera.p2,
        camera.tilt_roll_rad,
        camera.tilt_pitch_rad,
    ];
    let usable = camera.enabled
        && numbers.iter().all(|v| v.is_finite())
        && depth_m.is_finite()
        && depth_m > 0.0
        && camera.fx_px.is_finite()
        && camera.fy_px.is_finite()
        && camera.fx_px > 0.0
        && camera.fy_px > 0.0
        && camera.width_px > 0
        && camera.height_px > 0;
    if !usable {
        return None;
    }
    // The camera's own lens model: Newton's inverse, none beyond the fold.
    let lens = Distortion {
        k1: camera.k1,
        k2: camera.k2,
        k3: camera.k3,
        p1: camera.p1,
        p2: camera.p2,
    };
    let fold = lens.fold_radius();
    let intrinsics = Intrinsics {
        fx_px: camera.fx_px,
        fy_px: camera.fy_px,
        cx_px: camera.cx_px,
        cy_px: camera.cy_px,
    };
    let nominal = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let tilt = Rotation3::from_euler_angles(camera.tilt_roll_rad, camera.tilt_pitch_rad, 0.0);
    let world_from_camera = tilt.matrix() * nominal;
    let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
    let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)];
    let points: Vec<Point2<f64>> = (0..4)
        .flat_map(|side| {
            let (a, b) = (corners[side], corners[(side + 1) % 4]);
            (0..SAMPLES_PER_SIDE).map(move |i| {
                let s = i as f64 / SAMPLES_PER_SIDE as f64;
                (a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1))
            })
        })
        .filter_map(|(u, v)| {
            let d = intrinsics.to_normalised(&Point2::new(u, v));
            let n = lens.undistort_within(&d, fold)?;
            let ray = world_from_camera * Vector3::new(n.x, n.y, 1.0);
            let downwards = ray.z < 0.0;
            if !downwards {
                return None;
            }
            let t = depth_m / -ray.z;
            let p = Point2::new(camera.position.x + t * ray.x, camera.position.y + t * ray.y);
            p.iter().all(|c| c.is_finite()).then_some(p)
        })
        .collect();
    (points.len() >= 3).then_some(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lab's Logitech C600 at 3 m, ideal lens and mount (as the camera's tests).
    fn c600() -> CameraParams {
        CameraParams::ideal_c600(Point2::new(1.0, 2.0), 3.0)
    }

    /// The forward model written out apart from the code under test: a point of the
    /// marker plane to its pixel, through the tilted pinhole and the lens.
    fn pixel_of(c: &CameraParams, p: &Point2<f64>) -> Point2<f64> {
        let nominal = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        let r =
            Rotation3::from_euler_angles(c.tilt_roll_rad, c.tilt_pitch_rad, 0.0).matrix() * nominal;
        let v = Vector3::new(
            p.x - c.position.x,
            p.y - c.position.y,
            MARKER_PLANE_HEIGHT_M - c.height_m,
        );
        let cam = r.transpose() * v;
        // The camera's forward lens model; the code under test inverts it.
        let lens = Distortion {
            k1: c.k1,
            k2: c.k2,
            k3: c.k3,
            p1: c.p1,
            p2: c.p2,
        };
        let d = lens.distort(&Point2::new(cam.x / cam.z, cam.y / cam.z));
        Point2::new(c.fx_px * d.x + c.cx_px, c.fy_px * d.y + c.cy_px)
    }

    #[test]
    fn an_ideal_camera_sees_the_pinhole_rectangle() {
        let c = c600();
        let points = camera_footprint(&c).expect("a footprint");
        assert_eq!(points.len(), 4 * SAMPLES_PER_SIDE);
        let d = 3.0 - MARKER_PLANE_HEIGHT_M;
        let (hx, hy) = (800.0 / 1400.0 * d, 600.0 / 1400.0 * d);
        // The image's top-left corner is the floor's far left (-x, +y).
        assert!((points[0] - Point2::new(1.0 - hx, 2.0 + hy)).norm() < 1e-12);
        let (lo, hi) = points.iter().fold(
            (
                Point2::new(f64::MAX, f64::MAX),
                Point2::new(f64::MIN, f64::MIN),
            ),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        assert!(
            (lo - Point2::new(1.0 - hx, 2.0 - hy)).norm() < 1e-12,
            "{lo:?}"
        );
        assert!(
            (hi - Point2::new(1.0 + hx, 2.0 + hy)).norm() < 1e-12,
            "{hi:?}"
        );
    }

    #[test]
    fn every_point_is_imaged_on_the_border_with_tilt_and_distortion() {
        let mut c = c600();
        c.tilt_roll_rad = 0.03;
        c.tilt_pitch_rad = -0.05;
        (c.k1, c.k2, c.k3, c.p1, c.p2) = (0.08, -0.25, 0.1, 1e-3, -5e-4);
        // With k1 = -0.2 the lens folds at a distorted radius of about 0.66, short of
        // the image corners' 0.71: the samples round each corner (about seven, as the
        // camera's fold radius falls) image nothing, and only they go.
        let all = 4 * SAMPLES_PER_SIDE;
        for (k1, fewest, most) in [
            (0.08, all, all),
            (-0.05, all, all),
            (-0.2, all - 4 * 8, all - 4 * 6),
        ] {
            c.k1 = k1;
            let points = camera_footprint(&c).expect("a footprint");
            assert!(
                (fewest..=most).contains(&points.len()),
                "k1 {k1}: {} points seen",
                points.len()
            );
            for p in &points {
                let px = pixel_of(&c, p);
                let off_border = [px.x, px.y, 1600.0 - px.x, 1200.0 - px.y]
                    .iter()
                    .map(|e| e.abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(off_border < 1e-4, "k1 {k1}: {p:?} images at {px:?}");
            }
        }
    }

    #[test]
    fn a_camera_that_cannot_image_has_no_footprint() {
        let mut c = c600();
        c.enabled = false;
        assert_eq!(camera_footprint(&c), None);
        let mut c = c600();
        c.fx_px = f64::NAN;
        assert_eq!(camera_footprint(&c), None);
        let mut c = c600();
        c.height_m = MARKER_PLANE_HEIGHT_M;
        assert_eq!(camera_footprint(&c), None);
        // Tilted past the horizon: no ray of the image goes down.
        let mut c = c600();
        c.tilt_pitch_rad = std::f64::consts::PI;
        assert_eq!(camera_footprint(&c), None);
    }
}
