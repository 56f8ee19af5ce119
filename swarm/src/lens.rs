//! The lens: pinhole intrinsics and Brown-Conrady distortion, and the exact inverse of
//! the distortion that a calibrated detector applies.
//!
//! Coordinates, as in OpenCV:
//!
//! * *normalised* image coordinates `n = (x_c / z_c, y_c / z_c)` of a point in the camera
//!   frame (the ideal pinhole image at unit focal length);
//! * *distorted* normalised coordinates `d = distort(n)`:
//!   with `r^2 = x^2 + y^2` and `radial = 1 + k1 r^2 + k2 r^4 + k3 r^6`,
//!   `d_x = x radial + 2 p1 x y + p2 (r^2 + 2 x^2)`,
//!   `d_y = y radial + p1 (r^2 + 2 y^2) + 2 p2 x y`;
//! * *pixels* `u = fx d_x + cx`, `v = fy d_y + cy` (no skew term).
//!
//! The polynomial is a model of the lens only up to the radius where its radial part
//! stops growing ([`Distortion::fold_radius`]); beyond it the polynomial folds back and
//! would map points far outside the field of view into the picture, so the camera treats
//! such points as not imaged at all.

use nalgebra::{Matrix2, Point2, Vector2};

/// Height above the floor of the plane the camera's markers lie in: the top of an
/// iRobot Create, where the lab stuck them. The camera images that plane, and the
/// recorder's view of the camera's footprint is drawn on it.
pub const MARKER_PLANE_HEIGHT_M: f64 = 0.07;

/// Pinhole intrinsics, in pixels: focal lengths and principal point (no skew).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along the image rows (u), in pixels.
    pub fx_px: f64,
    /// Focal length along the image columns (v), in pixels.
    pub fy_px: f64,
    /// Principal point, u.
    pub cx_px: f64,
    /// Principal point, v.
    pub cy_px: f64,
}

impl Intrinsics {
    /// Distorted normalised coordinates to pixels.
    pub fn to_pixel(&self, d: &Point2<f64>) -> Point2<f64> {
        Point2::new(self.fx_px * d.x + self.cx_px, self.fy_px * d.y + self.cy_px)
    }

    /// Pixels to distorted normalised coordinates (the inverse of [`Intrinsics::to_pixel`]).
    pub fn to_normalised(&self, px: &Point2<f64>) -> Point2<f64> {
        Point2::new(
            (px.x - self.cx_px) / self.fx_px,
            (px.y - self.cy_px) / self.fy_px,
        )
    }

    /// Finite focal lengths above zero and a finite principal point.
    pub fn is_valid(&self) -> bool {
        self.fx_px.is_finite()
            && self.fy_px.is_finite()
            && self.fx_px > 0.0
            && self.fy_px > 0.0
            && self.cx_px.is_finite()
            && self.cy_px.is_finite()
    }
}

/// Brown-Conrady lens distortion: radial `k1, k2, k3`, tangential `p1, p2`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Distortion {
    /// Radial, `r^2` term.
    pub k1: f64,
    /// Radial, `r^4` term.
    pub k2: f64,
    /// Radial, `r^6` term.
    pub k3: f64,
    /// Tangential (decentring), first.
    pub p1: f64,
    /// Tangential (decentring), second.
    pub p2: f64,
}

/// Newton's method stops when the residual is below this (normalised units; about
/// 1e-13 px at a focal length of 1400 px).
const UNDISTORT_TOLERANCE: f64 = 1e-16;
/// A residual above this after iterating means the inversion failed (about 1.4e-8 px).
const UNDISTORT_ACCEPT: f64 = 1e-11;
const UNDISTORT_MAX_ITERATIONS: usize = 60;

impl Distortion {
    /// All coefficients zero: `distort` is the identity.
    pub fn is_none(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0 && self.k3 == 0.0 && self.p1 == 0.0 && self.p2 == 0.0
    }

    /// All coefficients finite.
    pub fn is_valid(&self) -> bool {
        [self.k1, self.k2, self.k3, self.p1, self.p2]
            .iter()
            .all(|c| c.is_finite())
    }

    /// Ideal normalised coordinates to distorted normalised coordinates.
    pub fn distort(&self, n: &Point2<f64>) -> Point2<f64> {
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        Point2::new(
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        )
    }

    /// The Jacobian of [`Distortion::distort`] at `n`.
    fn jacobian(&self, n: &Point2<f64>) -> Matrix2<f64> {
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d radial / d(r^2), then by the chain rule d(r^2)/dx = 2x.
        let dradial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
        let (drx, dry) = (2.0 * x * dradial, 2.0 * y * dradial);
        Matrix2::new(
            radial + x * drx + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            x * dry + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            y * drx + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            radial + y * dry + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        )
    }

    /// The ideal normalised point that [`Distortion::distort`] maps to `d`, by Newton's
    /// method with backtracking started at `d`. `None` when it does not converge or the
    /// solution lies beyond [`Distortion::fold_radius`] (no real lens ray lands there).
    pub fn undistort(&self, d: &Point2<f64>) -> Option<Point2<f64>> {
        self.undistort_within(d, self.fold_radius())
    }

    /// [`Distortion::undistort`] with the fold radius computed once by the caller.
    pub fn undistort_within(&self, d: &Point2<f64>, fold: f64) -> Option<Point2<f64>> {
        if !(d.x.is_finite() && d.y.is_finite()) {
            return None;
        }
        let mut n = *d;
        let mut residual = self.distort(&n) - d;
        let mut norm = residual.norm();
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            if norm <= UNDISTORT_TOLERANCE {
                break;
            }
            let step = solve2(&self.jacobian(&n), &residual)?;
            // Halve the step until the residual shrinks: keeps Newton from leaping onto
            // the folded branch when started far from the solution.
            let mut scale = 1.0;
            let mut improved = false;
            for _ in 0..30 {
                let candidate = n - step * scale;
                let r = self.distort(&candidate) - d;
                let rn = r.norm();
                if rn < norm {
                    n = candidate;
                    residual = r;
                    norm = rn;
                    improved = true;
                    break;
                }
                scale *= 0.5;
            }
            if !improved {
                break; // at the floating-point floor
            }
        }
        let accept = UNDISTORT_ACCEPT * (1.0 + d.coords.norm());
        (norm <= accept && n.coords.norm() < fold).then_some(n)
    }

    /// The normalised radius at which the radial polynomial `r (1 + k1 r^2 + k2 r^4 +
    /// k3 r^6)` stops increasing (infinite when it keeps increasing up to 89.9 degrees off
    /// axis). Tangential terms are small and not considered.
    pub fn fold_radius(&self) -> f64 {
        if self.k1 == 0.0 && self.k2 == 0.0 && self.k3 == 0.0 {
            return f64::INFINITY;
        }
        // d/dr of the radial map, as a polynomial in u = r^2.
        let slope = |u: f64| 1.0 + u * (3.0 * self.k1 + u * (5.0 * self.k2 + u * 7.0 * self.k3));
        // Scan in viewing angle so that the whole hemisphere is covered at an even pitch.
        const STEPS: usize = 8990;
        let u_at = |i: usize| (i as f64 * 0.01_f64.to_radians()).tan().powi(2);
        let mut prev = 0.0;
        for i in 1..=STEPS {
            let u = u_at(i);
            if slope(u) <= 0.0 {
                let (mut lo, mut hi) = (prev, u);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if slope(mid) <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return lo.sqrt();
            }
            prev = u;
        }
        f64::INFINITY
    }
}

/// Solves `a x = b` for a 2x2 system; `None` when singular.
fn solve2(a: &Matrix2<f64>, b: &Vector2<f64>) -> Option<Vector2<f64>> {
    let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some(Vector2::new(
        (a[(1, 1)] * b.x - a[(0, 1)] * b.y) / det,
        (a[(0, 0)] * b.y - a[(1, 0)] * b.x) / det,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A webcam-like lens: mild barrel/pincushion mix and slight decentring.
    fn webcam() -> Distortion {
        Distortion {
            k1: 0.08,
            k2: -0.25,
            k3: 0.1,
            p1: 1e-3,
            p2: -5e-4,
        }
    }

    fn c600() -> Intrinsics {
        Intrinsics {
            fx_px: 1400.0,
            fy_px: 1400.0,
            cx_px: 800.0,
            cy_px: 600.0,
        }
    }

    #[test]
    fn pixel_round_trip_through_undistortion_is_exact() {
        let (k, lens) = (c600(), webcam());
        let mut worst: f64 = 0.0;
        for i in 0..=40 {
            for j in 0..=30 {
                let px = Point2::new(i as f64 * 40.0, j as f64 * 40.0);
                let n = lens
                    .undistort(&k.to_normalised(&px))
                    .expect("every pixel of the image has a ray");
                let back = k.to_pixel(&lens.distort(&n));
                worst = worst.max((back - px).norm());
            }
        }
        assert!(worst < 1e-9, "worst round trip error {worst} px");
    }

    #[test]
    fn ideal_point_round_trip_is_exact() {
        let lens = webcam();
        for i in -10..=10 {
            for j in -10..=10 {
                let n = Point2::new(i as f64 * 0.06, j as f64 * 0.05);
                let back = lens.undistort(&lens.distort(&n)).unwrap();
                assert!((back - n).norm() < 1e-13, "{n:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let lens = webcam();
        let n = Point2::new(0.3, -0.2);
        let j = lens.jacobian(&n);
        let h = 1e-6;
        for (col, dn) in [Vector2::new(h, 0.0), Vector2::new(0.0, h)]
            .iter()
            .enumerate()
        {
            let fd = (lens.distort(&(n + dn)) - lens.distort(&(n - dn))) / (2.0 * h);
            assert!((fd.x - j[(0, col)]).abs() < 1e-8);
            assert!((fd.y - j[(1, col)]).abs() < 1e-8);
        }
    }

    #[test]
    fn no_distortion_is_identity_both_ways() {
        let lens = Distortion::default();
        let n = Point2::new(0.123456789, -0.987654321);
        assert_eq!(lens.distort(&n), n);
        assert_eq!(lens.undistort(&n), Some(n));
        assert_eq!(lens.fold_radius(), f64::INFINITY);
    }

    #[test]
    fn fold_radius_of_pure_barrel_is_analytic() {
        // r (1 + k1 r^2) stops growing where 1 + 3 k1 r^2 = 0.
        let lens = Distortion {
            k1: -0.3,
            ..Distortion::default()
        };
        let expected = (1.0_f64 / 0.9).sqrt();
        assert!((lens.fold_radius() - expected).abs() < 1e-12);
        // A point beyond the fold distorts to a radius the lens also gives a point inside
        // the fold; undistortion returns the real (inner) ray or nothing, never the outer.
        let outer = Point2::new(1.5, 0.0);
        let d = lens.distort(&outer);
        if let Some(n) = lens.undistort(&d) {
            assert!(n.x < expected);
        }
    }

    #[test]
    fn garbage_in_gives_none() {
        let lens = webcam();
        assert_eq!(lens.undistort(&Point2::new(f64::NAN, 0.0)), None);
        assert_eq!(lens.undistort(&Point2::new(f64::INFINITY, 0.0)), None);
    }
}
