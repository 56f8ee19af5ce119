//! The camera as mounted in the room: where it is, where it truly looks, and where the
//! detector believes it looks.
//!
//! Frames. The world frame has `x, y` on the floor and `z` up. The *nominal* camera looks
//! straight down with its image `u` axis along world `+x` and its `v` axis along world
//! `-y` (so the picture shows the floor as a map with `+y` up): the camera axes in world
//! coordinates are `x_c = +x`, `y_c = -y`, `z_c = -z` (optical axis down), i.e.
//! `R_nominal = diag(1, -1, -1)`.
//!
//! The *true* camera is the nominal one turned by the mounting tilt, a rotation about the
//! fixed world axes: first `roll` about `x`, then `pitch` about `y`
//! (`R_tilt = R_y(pitch) R_x(roll)`, nalgebra's `from_euler_angles(roll, pitch, 0)`), so
//! `R_world_from_camera = R_tilt R_nominal`. A positive pitch turns the optical axis
//! towards `-x`, a positive roll towards `+y`.
//!
//! Markers lie in the plane `z = MARKER_PLANE_HEIGHT_M` (the top of a Create). Both the
//! projection and the detector's back-projection use this same plane, so an ideal camera
//! returns the truth exactly.

use crate::lens::{Distortion, Intrinsics};
use nalgebra::{Point2, Point3, Rotation3, Vector2, Vector3};
use swarm::topology::{CameraParams, Field};

pub use swarm::lens::MARKER_PLANE_HEIGHT_M;

/// The camera geometry, checked: only built from parameters it can image with.
#[derive(Debug, Clone)]
pub(crate) struct Rig {
    /// Optical centre in the world frame.
    centre: Point3<f64>,
    /// The true (tilted) orientation.
    world_from_camera: Rotation3<f64>,
    /// Distance from the optical centre down to the marker plane (`height_m - 0.07`).
    depth_m: f64,
    pub(crate) intrinsics: Intrinsics,
    distortion: Distortion,
    fold_radius: f64,
    width_px: f64,
    height_px: f64,
}

fn nominal() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_diagonal(&Vector3::new(
        1.0, -1.0, -1.0,
    )))
}

impl Rig {
    /// The rig, or `None` when the parameters cannot image anything: non-finite or
    /// non-positive focal lengths, non-finite principal point, distortion, tilt or
    /// position, the optical centre not above the marker plane, or an empty image.
    pub(crate) fn new(p: &CameraParams) -> Option<Rig> {
        let intrinsics = Intrinsics {
            fx_px: p.fx_px,
            fy_px: p.fy_px,
            cx_px: p.cx_px,
            cy_px: p.cy_px,
        };
        let distortion = Distortion {
            k1: p.k1,
            k2: p.k2,
            k3: p.k3,
            p1: p.p1,
            p2: p.p2,
        };
        let depth_m = p.height_m - MARKER_PLANE_HEIGHT_M;
        let finite = [
            p.position.x,
            p.position.y,
            p.tilt_roll_rad,
            p.tilt_pitch_rad,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !(intrinsics.is_valid()
            && distortion.is_valid()
            && finite
            && depth_m.is_finite()
            && depth_m > 0.0
            && p.width_px > 0
            && p.height_px > 0)
        {
            return None;
        }
        let tilt = Rotation3::from_euler_angles(p.tilt_roll_rad, p.tilt_pitch_rad, 0.0);
        Some(Rig {
            centre: Point3::new(p.position.x, p.position.y, p.height_m),
            world_from_camera: tilt * nominal(),
            depth_m,
            intrinsics,
            distortion,
            fold_radius: distortion.fold_radius(),
            width_px: f64::from(p.width_px),
            height_px: f64::from(p.height_px),
        })
    }

    /// Distance from the optical centre down to the marker plane.
    pub(crate) fn depth_m(&self) -> f64 {
        self.depth_m
    }

    /// The true camera: a point of the marker plane to its (distorted, noiseless) pixel.
    /// `None` when the point is behind the camera or beyond the lens's fold radius.
    pub(crate) fn project(&self, p: &Point2<f64>) -> Option<Point2<f64>> {
        let world = Point3::new(p.x, p.y, MARKER_PLANE_HEIGHT_M);
        let c = self
            .world_from_camera
            .inverse_transform_vector(&(world - self.centre));
        let in_front = c.z > 0.0; // false for NaN too
        if !in_front {
            return None;
        }
        let n = Point2::new(c.x / c.z, c.y / c.z);
        let inside_fold = n.coords.norm() < self.fold_radius;
        if !inside_fold {
            return None;
        }
        Some(self.intrinsics.to_pixel(&self.distortion.distort(&n)))
    }

    /// Inside the image `[0, width) x [0, height)`.
    pub(crate) fn in_image(&self, px: &Point2<f64>) -> bool {
        px.x >= 0.0 && px.x < self.width_px && px.y >= 0.0 && px.y < self.height_px
    }

    /// The detector's belief: undistort exactly, then intersect the ray of an *untilted*
    /// camera with the marker plane. `None` when the pixel has no ray.
    pub(crate) fn back_project(&self, px: &Point2<f64>) -> Option<Point2<f64>> {
        let n = self
            .distortion
            .undistort_within(&self.intrinsics.to_normalised(px), self.fold_radius)?;
        // Nominal ray (n.x, n.y, 1) in the camera is (n.x, -n.y, -1) in the world; it meets
        // the plane after travelling depth_m downwards.
        Some(Point2::new(
            self.centre.x + self.depth_m * n.x,
            self.centre.y - self.depth_m * n.y,
        ))
    }

    /// The truth: where the true (tilted) ray of a pixel meets the marker plane. `None`
    /// when it has no ray or the ray does not go down.
    fn sight_line(&self, px: &Point2<f64>) -> Option<Point2<f64>> {
        let n = self
            .distortion
            .undistort_within(&self.intrinsics.to_normalised(px), self.fold_radius)?;
        let dir = self.world_from_camera * Vector3::new(n.x, n.y, 1.0);
        let downwards = dir.z < 0.0;
        if !downwards {
            return None;
        }
        let t = -self.depth_m / dir.z;
        Some(Point2::new(
            self.centre.x + t * dir.x,
            self.centre.y + t * dir.y,
        ))
    }

    /// See [`floor_footprint`].
    fn footprint(&self) -> Option<(Point2<f64>, Point2<f64>)> {
        let (w, h) = (self.width_px, self.height_px);
        // About one sample per pixel along each border, corners included (capped for
        // absurd image sizes), so that a curved (distorted) border's extreme is found to
        // a small fraction of a pixel.
        let along = |len: f64| {
            let n = len.ceil().clamp(1.0, 10_000.0) as usize;
            (0..=n).map(move |i| len * i as f64 / n as f64)
        };
        let mut x_min = f64::NEG_INFINITY;
        let mut x_max = f64::INFINITY;
        let mut y_min = f64::NEG_INFINITY;
        let mut y_max = f64::INFINITY;
        // Image left (u = 0) is world -x; image top (v = 0) is world +y (for small tilts).
        for v in along(h) {
            if let Some(p) = self.sight_line(&Point2::new(0.0, v)) {
                x_min = x_min.max(p.x);
            }
            if let Some(p) = self.sight_line(&Point2::new(w, v)) {
                x_max = x_max.min(p.x);
            }
        }
        for u in along(w) {
            if let Some(p) = self.sight_line(&Point2::new(u, 0.0)) {
                y_max = y_max.min(p.y);
            }
            if let Some(p) = self.sight_line(&Point2::new(u, h)) {
                y_min = y_min.max(p.y);
            }
        }
        (x_min.is_finite() && x_max.is_finite() && y_min.is_finite() && y_max.is_finite())
            .then(|| (Point2::new(x_min, y_min), Point2::new(x_max, y_max)))
    }
}

/// The axis-aligned rectangle of the marker plane that the true camera (tilt and
/// distortion included, noise not) sees entirely, as `(min, max)`.
///
/// A marker is fully in view when its centre is at least its half-diagonal
/// (`marker_size_m / sqrt 2`) inside this rectangle. Each side is the innermost point of
/// the matching image border as seen on the plane (found to a small fraction of a pixel
/// by sampling every pixel of the border), so the rectangle is always in view; it is the
/// largest such rectangle for an untilted camera, and with tilt (the view a trapezoid)
/// may fall short of it by a second-order amount, about 1 mm per side for 3 degrees at
/// 3 m. It assumes the horizon is out of the picture.
///
/// Clamps rather than fails: parameters that cannot image anything (see
/// [`CameraModel::new`](crate::CameraModel::new)), or a rectangle that would be empty,
/// give the degenerate rectangle `(position, position)`.
pub fn floor_footprint(params: &CameraParams) -> (Point2<f64>, Point2<f64>) {
    Rig::new(params)
        .and_then(|rig| rig.footprint())
        .filter(|(min, max)| min.x <= max.x && min.y <= max.y)
        .unwrap_or((params.position, params.position))
}

/// The lowest camera height (`height_m`: optical centre above the floor) at which a camera
/// with these intrinsics, distortion and tilt at `params.position` sees every marker
/// centred anywhere in `field`, i.e. the field grown by the marker's half-diagonal lies in
/// [`floor_footprint`]. The lowest such height gives the finest floor resolution.
///
/// `None` when no height works (the field is not under the camera's view cone, e.g. a
/// strong tilt away from it) or the parameters cannot image anything.
///
/// The footprint scales linearly about the nadir with the depth to the marker plane (a
/// ray's floor point is `position + depth * direction`), so the answer is exact: each
/// side of the footprint at unit depth gives a bound on the depth.
pub fn height_to_fit(params: &CameraParams, field: &Field) -> Option<f64> {
    let mut unit = params.clone();
    unit.height_m = MARKER_PLANE_HEIGHT_M + 1.0;
    unit.position = Point2::origin();
    let (a, b) = Rig::new(&unit)?.footprint()?;
    let margin = if params.marker_size_m.is_finite() {
        params.marker_size_m.abs() / std::f64::consts::SQRT_2
    } else {
        return None;
    };
    let need_min = field.min - params.position - Vector2::repeat(margin);
    let need_max = field.max - params.position + Vector2::repeat(margin);
    let (mut lo, mut hi) = (0.0_f64, f64::INFINITY);
    // depth * a <= need_min and depth * b >= need_max, per axis.
    for (coef, need, at_most) in [
        (a.x, need_min.x, true),
        (a.y, need_min.y, true),
        (b.x, need_max.x, false),
        (b.y, need_max.y, false),
    ] {
        if !need.is_finite() {
            return None;
        }
        // Normalise to depth * coef <= need.
        let (coef, need) = if at_most {
            (coef, need)
        } else {
            (-coef, -need)
        };
        if coef < 0.0 {
            lo = lo.max(need / coef);
        } else if coef > 0.0 {
            hi = hi.min(need / coef);
        } else if need < 0.0 {
            return None;
        }
    }
    (lo <= hi && lo > 0.0).then_some(lo + MARKER_PLANE_HEIGHT_M)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The lab's Logitech C600 at 3 m, ideal lens and mount.
    pub(crate) fn c600() -> CameraParams {
        CameraParams::ideal_c600(Point2::new(0.0, 0.0), 3.0)
    }

    pub(crate) fn webcam_lens(p: &mut CameraParams) {
        p.k1 = 0.08;
        p.k2 = -0.25;
        p.k3 = 0.1;
        p.p1 = 1e-3;
        p.p2 = -5e-4;
    }

    #[test]
    fn untilted_nadir_projects_to_principal_point_and_back() {
        let mut p = c600();
        p.position = Point2::new(1.5, -0.5);
        let rig = Rig::new(&p).unwrap();
        let px = rig.project(&p.position).unwrap();
        assert_eq!(px, Point2::new(800.0, 600.0));
        // +x is image right, +y is image up (smaller v).
        let right = rig.project(&Point2::new(1.6, -0.5)).unwrap();
        let up = rig.project(&Point2::new(1.5, -0.4)).unwrap();
        assert!(right.x > 800.0 && (right.y - 600.0).abs() < 1e-12);
        assert!(up.y < 600.0 && (up.x - 800.0).abs() < 1e-12);
        let back = rig.back_project(&right).unwrap();
        assert!((back - Point2::new(1.6, -0.5)).norm() < 1e-12);
    }

    #[test]
    fn tilted_nadir_seen_where_the_closed_form_says() {
        // Derivation (module doc frames): the nadir direction (0, 0, -1) in the tilted
        // camera is R_nom^T R_x(-roll) R_y(-pitch) (0, 0, -1)
        //   = (sin pitch, sin roll cos pitch, cos roll cos pitch),
        // so the untilted detector puts it at
        //   (x + D tan(pitch) / cos(roll), y - D tan(roll)).
        let mut p = c600();
        p.position = Point2::new(0.3, 0.2);
        p.tilt_roll_rad = 0.02;
        p.tilt_pitch_rad = -0.03;
        let rig = Rig::new(&p).unwrap();
        let d = p.height_m - MARKER_PLANE_HEIGHT_M;
        let seen = rig
            .back_project(&rig.project(&p.position).unwrap())
            .unwrap();
        let expected = Point2::new(
            0.3 + d * (-0.03_f64).tan() / 0.02_f64.cos(),
            0.2 - d * 0.02_f64.tan(),
        );
        assert!((seen - expected).norm() < 1e-12, "{seen:?} vs {expected:?}");
    }

    #[test]
    fn footprint_of_ideal_camera_is_the_pinhole_rectangle() {
        let mut p = c600();
        p.position = Point2::new(1.0, 2.0);
        let d = 3.0 - MARKER_PLANE_HEIGHT_M;
        let (min, max) = floor_footprint(&p);
        let expected_min = Point2::new(1.0 - 800.0 / 1400.0 * d, 2.0 - 600.0 / 1400.0 * d);
        let expected_max = Point2::new(1.0 + 800.0 / 1400.0 * d, 2.0 + 600.0 / 1400.0 * d);
        assert!((min - expected_min).norm() < 1e-12, "{min:?}");
        assert!((max - expected_max).norm() < 1e-12, "{max:?}");
    }

    /// Every point of the footprint rectangle (a grid including its edges) is imaged.
    fn assert_footprint_in_image(p: &CameraParams) {
        let rig = Rig::new(p).unwrap();
        let (min, max) = floor_footprint(p);
        assert!(max.x - min.x > 1.0 && max.y - min.y > 1.0);
        // Shrink by a nanometre: the rectangle's edges touch the image border.
        let shrink = 1e-9;
        for i in 0..=50 {
            for j in 0..=50 {
                let q = Point2::new(
                    min.x + shrink + (max.x - min.x - 2.0 * shrink) * i as f64 / 50.0,
                    min.y + shrink + (max.y - min.y - 2.0 * shrink) * j as f64 / 50.0,
                );
                let px = rig.project(&q).expect("imaged");
                assert!(rig.in_image(&px), "{q:?} -> {px:?}");
            }
        }
        // And it is the largest: a little beyond each side is out of the image.
        // Some point of each side, pushed out by 5 mm, leaves the image: the rectangle is
        // at most that much short of the largest (about 1 mm at these tilts, see
        // `floor_footprint`).
        let beyond = 5e-3;
        let outside = |q: Point2<f64>| rig.project(&q).is_none_or(|px| !rig.in_image(&px));
        let side_leaves =
            |f: &dyn Fn(f64) -> Point2<f64>| (0..=200).any(|k| outside(f(k as f64 / 200.0)));
        assert!(side_leaves(&|s| Point2::new(
            min.x - beyond,
            min.y + s * (max.y - min.y)
        )));
        assert!(side_leaves(&|s| Point2::new(
            max.x + beyond,
            min.y + s * (max.y - min.y)
        )));
        assert!(side_leaves(&|s| Point2::new(
            min.x + s * (max.x - min.x),
            min.y - beyond
        )));
        assert!(side_leaves(&|s| Point2::new(
            min.x + s * (max.x - min.x),
            max.y + beyond
        )));
    }

    #[test]
    fn footprint_is_in_view_with_tilt_and_distortion() {
        let mut p = c600();
        p.tilt_roll_rad = 0.03;
        p.tilt_pitch_rad = -0.05;
        assert_footprint_in_image(&p);
        webcam_lens(&mut p);
        assert_footprint_in_image(&p);
        p.k1 = -0.2; // strong barrel: the border bows
        assert_footprint_in_image(&p);
    }

    #[test]
    fn height_to_fit_is_the_least_height_that_covers_the_field() {
        let field = Field {
            min: Point2::new(-2.0, -1.5),
            max: Point2::new(2.5, 1.5),
        };
        let mut p = c600();
        p.position = Point2::new(0.2, 0.1);
        p.tilt_pitch_rad = 0.02;
        webcam_lens(&mut p);
        let h = height_to_fit(&p, &field).expect("fits");
        let margin = p.marker_size_m / std::f64::consts::SQRT_2;
        let covers = |h: f64| {
            let mut q = p.clone();
            q.height_m = h;
            let (min, max) = floor_footprint(&q);
            min.x <= field.min.x - margin + 1e-9
                && min.y <= field.min.y - margin + 1e-9
                && max.x >= field.max.x + margin - 1e-9
                && max.y >= field.max.y + margin - 1e-9
        };
        assert!(covers(h), "height {h}");
        assert!(!covers(h - 1e-3), "height {h} is not the least");
        // Sanity: the y extent (3 m + margins, 600/1400 of the depth either way) decides.
        assert!(h > 3.0 && h < 5.0, "{h}");
    }

    #[test]
    fn height_to_fit_fails_cleanly() {
        let field = Field {
            min: Point2::new(-1.0, -1.0),
            max: Point2::new(1.0, 1.0),
        };
        let mut p = c600();
        p.fx_px = f64::NAN;
        assert_eq!(height_to_fit(&p, &field), None);
        assert_eq!(floor_footprint(&p), (p.position, p.position));
        // Tilted 60 degrees: the view cone (half-angle about 30 degrees) misses the nadir
        // side of the field on one side, so no height sees the whole field.
        let mut p = c600();
        p.tilt_pitch_rad = 60_f64.to_radians();
        assert_eq!(height_to_fit(&p, &field), None);
    }
}
