//! Drive: how wheel speeds become body motion.
//!
//! A differential-drive body whose wheels keep constant speeds over a substep
//! rolls along a circular arc (or a straight segment). [`arc`] moves a pose
//! along that arc exactly; the world's inner loop uses the scalar
//! `arc_step` on its struct-of-arrays storage, with the heading kept as a
//! unit complex number so that one `sin_cos` per robot per substep suffices.

use nalgebra::{Isometry2, UnitComplex, Vector2};

/// The pose reached from `pose` by rolling `distance_m` along the body's heading
/// while turning by `turn_rad`, on the arc of constant curvature that joins
/// them (a straight segment when `turn_rad` is 0).
///
/// With wheel speeds `l`, `r` held for `dt` on a wheel base `b`: `distance_m =
/// (l + r) / 2 * dt` and `turn_rad = (r - l) / b * dt`. Exact, not a
/// discretisation: two half steps land where one whole step does.
pub fn arc(pose: &Isometry2<f64>, distance_m: f64, turn_rad: f64) -> Isometry2<f64> {
    let (c, s) = (pose.rotation.cos_angle(), pose.rotation.sin_angle());
    let (x, y, c, s) = arc_step(
        pose.translation.x,
        pose.translation.y,
        c,
        s,
        distance_m,
        turn_rad,
    );
    Isometry2::from_parts(
        Vector2::new(x, y).into(),
        UnitComplex::from_cos_sin_unchecked(c, s),
    )
}

/// [`arc`] on scalars: position `(x, y)`, heading `(c, s) = (cos, sin)`.
///
/// The chord of an arc of length `d` turning by `phi` has length
/// `d * sinc(phi / 2)` and points along the heading turned by `phi / 2`; this
/// form stays well conditioned as `phi -> 0`, unlike `(v / omega) (sin - sin)`.
#[inline]
pub(crate) fn arc_step(
    x: f64,
    y: f64,
    c: f64,
    s: f64,
    distance_m: f64,
    turn_rad: f64,
) -> (f64, f64, f64, f64) {
    let half = 0.5 * turn_rad;
    let (sh, ch, sinc) = half_turn(half);
    let chord = distance_m * sinc;
    // Heading turned by half: direction of the chord.
    let (mc, ms) = (c * ch - s * sh, s * ch + c * sh);
    let nx = x + chord * mc;
    let ny = y + chord * ms;
    // Turned by half again: the new heading; renormalised so that rounding in
    // repeated products cannot make the heading drift off the unit circle. Its
    // norm is 1 to within rounding, so one Newton step for 1/sqrt is exact.
    let (nc, ns) = (mc * ch - ms * sh, ms * ch + mc * sh);
    let k = 1.5 - 0.5 * (nc * nc + ns * ns);
    (nx, ny, nc * k, ns * k)
}

/// `(sin x, cos x, sin(x) / x)`. A substep turns a Create by a few
/// milliradians, where short Taylor polynomials are exact to rounding and much
/// cheaper than the library's general `sin` and `cos`. The polynomials are in
/// Horner form with each factor `1 / (k (k + 1))` a constant: written as
/// divisions they cost a division each (the compiler may not turn `a / 6.0`
/// into `a * (1.0 / 6.0)`, which rounds differently), and the divider was
/// most of the drive's time.
#[inline]
fn half_turn(x: f64) -> (f64, f64, f64) {
    const S1: f64 = 1.0 / 6.0;
    const S2: f64 = 1.0 / 20.0;
    const S3: f64 = 1.0 / 42.0;
    const S4: f64 = 1.0 / 72.0;
    const S5: f64 = 1.0 / 110.0;
    const C1: f64 = 1.0 / 2.0;
    const C2: f64 = 1.0 / 12.0;
    const C3: f64 = 1.0 / 30.0;
    const C4: f64 = 1.0 / 56.0;
    const C5: f64 = 1.0 / 90.0;
    let x2 = x * x;
    let ax = x.abs();
    if ax < SHORT_POLY_BELOW {
        // Next terms x^8 / 9! and x^8 / 8! are below 1e-23.
        let sinc = 1.0 - x2 * S1 * (1.0 - x2 * S2 * (1.0 - x2 * S3));
        let cos = 1.0 - x2 * C1 * (1.0 - x2 * C2 * (1.0 - x2 * C3));
        (x * sinc, cos, sinc)
    } else if ax < POLY_BELOW {
        // Next terms x^12 / 13! and x^12 / 12! are below 1e-24.
        let sinc =
            1.0 - x2 * S1 * (1.0 - x2 * S2 * (1.0 - x2 * S3 * (1.0 - x2 * S4 * (1.0 - x2 * S5))));
        let cos =
            1.0 - x2 * C1 * (1.0 - x2 * C2 * (1.0 - x2 * C3 * (1.0 - x2 * C4 * (1.0 - x2 * C5))));
        (x * sinc, cos, sinc)
    } else {
        let (s, c) = x.sin_cos();
        (s, c, s / x)
    }
}

/// Below this half-turn [`half_turn`] uses its short polynomials (a Create
/// spinning at full wheel speed turns 8.5 mrad in a 2 ms substep: a half-turn
/// of 4.3 mrad)...
const SHORT_POLY_BELOW: f64 = 5e-3;
/// ... and below this its long ones.
const POLY_BELOW: f64 = 0.05;

/// `current` moved toward `target` by at most `max_delta` (the acceleration
/// limit over one substep; `f64::INFINITY` for none).
#[inline]
pub(crate) fn approach(current: f64, target: f64, max_delta: f64) -> f64 {
    let gap = target - current;
    // Reach the target exactly, not within rounding of `current + gap`.
    if gap.abs() <= max_delta {
        target
    } else {
        current + max_delta.copysign(gap)
    }
}

/// A wheel speed command made safe: NaN becomes 0, and the speed is saturated
/// to `+- max_m_s` (as the Create's firmware does).
#[inline]
pub(crate) fn saturate(speed_m_s: f64, max_m_s: f64) -> f64 {
    if speed_m_s.is_nan() {
        0.0
    } else {
        speed_m_s.clamp(-max_m_s, max_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn pose(x: f64, y: f64, th: f64) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(x, y), th)
    }

    /// Euler integration in `n` tiny steps: the reference the exact arc must match.
    fn fine(p: &Isometry2<f64>, d: f64, phi: f64, n: usize) -> Isometry2<f64> {
        let (mut x, mut y, mut th) = (p.translation.x, p.translation.y, p.rotation.angle());
        let (dd, dp) = (d / n as f64, phi / n as f64);
        for _ in 0..n {
            // midpoint heading: second order, so 1e6 steps give ~1e-13 error
            let m = th + 0.5 * dp;
            x += dd * m.cos();
            y += dd * m.sin();
            th += dp;
        }
        pose(x, y, th)
    }

    #[test]
    fn arc_matches_fine_step_reference() {
        let start = pose(0.3, -1.2, 0.7);
        for &(d, phi) in &[(0.5, 1.0), (0.2, -2.5), (-0.4, 0.3), (0.01, 6.0)] {
            let exact = arc(&start, d, phi);
            let reference = fine(&start, d, phi, 1_000_000);
            let err = (exact.translation.vector - reference.translation.vector).norm();
            assert!(err < 1e-9, "d={d} phi={phi} err={err}");
            let dth = (exact.rotation.angle() - reference.rotation.angle()).abs();
            assert!(dth < 1e-9, "heading err {dth}");
        }
    }

    #[test]
    fn arc_is_a_quarter_circle() {
        // Radius 1, quarter turn from the origin heading +x ends at (1, 1) heading +y.
        let p = arc(&pose(0.0, 0.0, 0.0), PI / 2.0, PI / 2.0);
        assert!((p.translation.x - 1.0).abs() < 1e-15);
        assert!((p.translation.y - 1.0).abs() < 1e-15);
        assert!((p.rotation.angle() - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn halves_compose_to_whole() {
        let start = pose(1.0, 2.0, -0.4);
        let whole = arc(&start, 0.8, 1.3);
        let halves = arc(&arc(&start, 0.4, 0.65), 0.4, 0.65);
        assert!((whole.translation.vector - halves.translation.vector).norm() < 1e-15);
    }

    #[test]
    fn straight_line_and_tiny_turn_limit() {
        let start = pose(0.0, 0.0, 0.3);
        let p = arc(&start, 2.0, 0.0);
        assert!((p.translation.x - 2.0 * 0.3f64.cos()).abs() < 1e-15);
        assert!((p.translation.y - 2.0 * 0.3f64.sin()).abs() < 1e-15);
        assert_eq!(p.rotation.angle(), start.rotation.angle());
        // Small turns and either side of the polynomial switch: the chord matches
        // the textbook `R (sin(th + phi) - sin th)` form (accurate to ~1e-12 here).
        for phi in [2e-4, 2.0 * POLY_BELOW * 0.999, 2.0 * POLY_BELOW * 1.001] {
            let p = arc(&start, 1.0, phi);
            let r = 1.0 / phi;
            let x = r * ((0.3 + phi).sin() - 0.3f64.sin());
            let y = -r * ((0.3 + phi).cos() - 0.3f64.cos());
            assert!(
                (p.translation.x - x).abs() < 1e-10,
                "{}",
                p.translation.x - x
            );
            assert!(
                (p.translation.y - y).abs() < 1e-10,
                "{}",
                p.translation.y - y
            );
        }
    }

    #[test]
    fn half_turn_polynomials_match_the_library() {
        for k in 0..=2000 {
            // both polynomials and either side of each switch
            let x = POLY_BELOW * (k as f64 / 2000.0).powi(2) * if k % 2 == 0 { 1.0 } else { -1.0 };
            let (s, c, sinc) = half_turn(x);
            assert!(
                (s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs(),
                "sin {x}"
            );
            assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON, "cos {x}");
            if x != 0.0 {
                assert!((sinc - x.sin() / x).abs() <= 4.0 * f64::EPSILON, "sinc {x}");
            }
        }
        assert_eq!(half_turn(0.0), (0.0, 1.0, 1.0));
    }

    #[test]
    fn spin_in_place_keeps_position() {
        let start = pose(0.5, 0.5, 0.0);
        let p = arc(&start, 0.0, PI);
        assert_eq!(p.translation.vector, start.translation.vector);
        assert!((p.rotation.angle().abs() - PI).abs() < 1e-12);
    }

    #[test]
    fn approach_and_saturate() {
        assert_eq!(approach(0.0, 1.0, 0.1), 0.1);
        assert_eq!(approach(0.0, -1.0, 0.1), -0.1);
        assert_eq!(approach(0.95, 1.0, 0.1), 1.0);
        assert_eq!(approach(0.0, 1.0, f64::INFINITY), 1.0);
        assert_eq!(saturate(0.7, 0.5), 0.5);
        assert_eq!(saturate(-0.7, 0.5), -0.5);
        assert_eq!(saturate(f64::NAN, 0.5), 0.0);
        assert_eq!(saturate(f64::INFINITY, 0.5), 0.5);
    }
}
