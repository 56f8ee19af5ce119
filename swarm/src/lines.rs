//! Lines through points: the total-least-squares fit that seed 000's least-squares
//! law runs in each robot's frame, and the figures of a line formation that the
//! summary and the pictures compute from the robots' true positions.

use nalgebra::{Point2, Vector2};

/// The line `x cos(theta) + y sin(theta) = r` through `points` that minimises the sum
/// of squared perpendicular distances (no singularity for a vertical line): its unit
/// normal `(cos theta, sin theta)` and `r`. `None` for fewer than two distinct points
/// or a non-finite coordinate.
pub fn fit_line(points: &[Point2<f64>]) -> Option<(Vector2<f64>, f64)> {
    let n = points.len();
    if n < 2 || !points.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
        return None;
    }
    let c = points.iter().fold(Vector2::zeros(), |s, p| s + p.coords) / n as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p.coords - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    if sxx + syy <= 1e-24 {
        return None;
    }
    // The direction of most spread is at 0.5 atan2(2 sxy, sxx - syy); the normal is
    // perpendicular to it.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy) + std::f64::consts::FRAC_PI_2;
    let normal = Vector2::new(theta.cos(), theta.sin());
    Some((normal, normal.dot(&c)))
}

/// How well a team stands on a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFigures {
    /// RMS perpendicular distance to the fitted line (metres).
    pub straightness_m: f64,
    /// Coefficient of variation of the gaps between neighbours along the line (0:
    /// evenly spread); 0 for fewer than three robots.
    pub spacing_cv: f64,
    /// The line's direction, in degrees in [0, 180).
    pub angle_deg: f64,
}

/// The figures of `points` (`None` for fewer than two distinct points).
pub fn line_figures(points: &[Point2<f64>]) -> Option<LineFigures> {
    let (n, r) = fit_line(points)?;
    let m = points.len() as f64;
    let straightness = (points
        .iter()
        .map(|p| (n.dot(&p.coords) - r).powi(2))
        .sum::<f64>()
        / m)
        .sqrt();
    let along = Vector2::new(-n.y, n.x);
    let mut s: Vec<f64> = points.iter().map(|p| along.dot(&p.coords)).collect();
    s.sort_by(f64::total_cmp);
    let gaps: Vec<f64> = s.windows(2).map(|w| w[1] - w[0]).collect();
    let spacing_cv = if gaps.len() < 2 {
        0.0
    } else {
        let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
        let var = gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / gaps.len() as f64;
        if mean > 0.0 {
            var.sqrt() / mean
        } else {
            0.0
        }
    };
    let angle = along.y.atan2(along.x).to_degrees().rem_euclid(180.0);
    Some(LineFigures {
        straightness_m: straightness,
        spacing_cv,
        angle_deg: angle,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    #[test]
    fn a_straight_evenly_spread_line_scores_zero_whatever_its_direction() {
        for angle in [0.0f64, 30.0, 90.0, 135.0] {
            let u = Vector2::new(angle.to_radians().cos(), angle.to_radians().sin());
            let pts: Vec<_> = (0..6).map(|k| p(1.0, 2.0) + u * (k as f64 * 0.7)).collect();
            let f = line_figures(&pts).unwrap();
            assert!(
                f.straightness_m < 1e-12 && f.spacing_cv < 1e-9,
                "{angle}: {f:?}"
            );
            let d = (f.angle_deg - angle).abs();
            assert!(d < 1e-9 || (d - 180.0).abs() < 1e-9, "{angle}: {f:?}");
        }
    }

    #[test]
    fn known_gaps_and_offsets_give_known_figures() {
        // Gaps 1 and 3 along x: mean 2, sd 1, CV 0.5; offsets +-0.1 alternate.
        let f = line_figures(&[p(0.0, 0.1), p(1.0, -0.1), p(4.0, 0.1), p(4.0, -0.1)]).unwrap();
        assert!((f.straightness_m - 0.1).abs() < 1e-3, "{f:?}");
        // The last two at one place along the line: gaps 1, 3, 0.
        let gaps = [1.0f64, 3.0, 0.0];
        let mean = 4.0 / 3.0;
        let sd = (gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
        assert!((f.spacing_cv - sd / mean).abs() < 1e-2, "{f:?}");
    }

    #[test]
    fn too_few_or_bad_points_give_none_never_nan() {
        assert_eq!(line_figures(&[]), None);
        assert_eq!(line_figures(&[p(1.0, 1.0)]), None);
        assert_eq!(line_figures(&[p(1.0, 1.0), p(1.0, 1.0)]), None);
        assert_eq!(line_figures(&[p(f64::NAN, 1.0), p(1.0, 1.0)]), None);
        let f = line_figures(&[p(0.0, 0.0), p(0.0, 5.0)]).unwrap();
        assert!(f.straightness_m < 1e-12 && f.spacing_cv == 0.0, "{f:?}");
        assert!((f.angle_deg - 90.0).abs() < 1e-9);
    }
}
