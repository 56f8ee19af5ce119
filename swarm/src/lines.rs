//! Lines through points: the total-least-squares line that seed 000's least-squares
//! law fits in each robot's frame, and the figures of a line formation that the
//! summary and the pictures compute from the robots' true positions: how far the
//! robots are from the line, how evenly they are spaced along it. Degenerate teams
//! (one robot, robots on one spot) give `None` where a figure has no meaning, never
//! NaN from the geometry itself.

use nalgebra::{Point2, Vector2};

/// A line through `centroid` along the unit vector `direction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub centroid: Point2<f64>,
    pub direction: Vector2<f64>,
    /// Whether the scatter has a direction at all: false for one robot, robots on one
    /// spot, or a scatter alike in every direction (a square's corners), where
    /// `direction` is then along x by convention and the angle means nothing.
    pub oriented: bool,
}

/// The centroid of `points` (not empty) and their scatter about it: the sums of
/// `dx^2`, `dy^2` and `dx dy`. The line's and the circle's fits start from it.
pub fn scatter(points: &[Point2<f64>]) -> (Point2<f64>, [f64; 3]) {
    let n = points.len() as f64;
    let centroid = Point2::from(points.iter().map(|p| p.coords).sum::<Vector2<f64>>() / n);
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = p - centroid;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    (centroid, [sxx, syy, sxy])
}

/// The total-least-squares line of `points`: the one that minimises the sum of
/// squared perpendicular distances, i.e. the principal axis of their scatter
/// (`x cos(theta) + y sin(theta) = r` of the seed's least-squares law, with no
/// singularity for vertical lines). `None` without points.
pub fn fit_line(points: &[Point2<f64>]) -> Option<Line> {
    if points.is_empty() {
        return None;
    }
    let (centroid, [sxx, syy, sxy]) = scatter(points);
    // The major eigenvector of [[sxx, sxy], [sxy, syy]] is at this angle; the gap
    // between the eigenvalues says whether there is a major one.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let gap = (sxx - syy).hypot(2.0 * sxy);
    let oriented = gap > 1e-12 * (sxx + syy) && gap > 0.0;
    let direction = if oriented {
        Vector2::new(theta.cos(), theta.sin())
    } else {
        Vector2::x()
    };
    Some(Line {
        centroid,
        direction,
        oriented,
    })
}

/// RMS perpendicular distance of `points` to `line` (0 for none).
pub fn straightness_m(points: &[Point2<f64>], line: &Line) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let normal = Vector2::new(-line.direction.y, line.direction.x);
    let sum: f64 = points
        .iter()
        .map(|p| (p - line.centroid).dot(&normal).powi(2))
        .sum();
    (sum / points.len() as f64).sqrt()
}

/// Coefficient of variation (population standard deviation over mean) of the gaps
/// between neighbours ordered along `line`. `None` with fewer than two points or when
/// all lie at one place along the line (no mean gap to divide by); two points give 0.
pub fn spacing_cv(points: &[Point2<f64>], line: &Line) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let mut along: Vec<f64> = points
        .iter()
        .map(|p| (p - line.centroid).dot(&line.direction))
        .collect();
    along.sort_by(f64::total_cmp);
    let gaps: Vec<f64> = along.windows(2).map(|w| w[1] - w[0]).collect();
    let n = gaps.len() as f64;
    let mean = gaps.iter().sum::<f64>() / n;
    // NaN positions make a NaN mean: no figure either.
    if mean.is_nan() || mean <= 0.0 {
        return None;
    }
    let var = gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / n;
    Some(var.sqrt() / mean)
}

/// The line's direction in degrees in `[0, 180)` from the x axis (a line has no
/// sense); `None` when the scatter has no direction ([`Line::oriented`]).
pub fn angle_deg(line: &Line) -> Option<f64> {
    if !line.oriented {
        return None;
    }
    let deg = line.direction.y.atan2(line.direction.x).to_degrees();
    let deg = deg.rem_euclid(180.0);
    // rem_euclid may round up to the modulus itself.
    Some(if deg >= 180.0 { 0.0 } else { deg })
}

impl Line {
    /// The line as `x cos(theta) + y sin(theta) = r` (the form seed 000's
    /// least-squares law uses): its unit normal and `r`.
    pub fn normal_form(&self) -> (Vector2<f64>, f64) {
        let n = Vector2::new(-self.direction.y, self.direction.x);
        (n, n.dot(&self.centroid.coords))
    }

    /// The foot of the perpendicular from `p`.
    pub fn foot(&self, p: Point2<f64>) -> Point2<f64> {
        self.centroid + self.direction * (p - self.centroid).dot(&self.direction)
    }
}

/// How well a team stands on a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFigures {
    /// RMS perpendicular distance to the fitted line (metres).
    pub straightness_m: f64,
    /// [`spacing_cv`].
    pub spacing_cv: Option<f64>,
    /// [`angle_deg`].
    pub angle_deg: Option<f64>,
}

/// The figures of `points` on their fitted line (`None` without points).
pub fn line_figures(points: &[Point2<f64>]) -> Option<LineFigures> {
    let l = fit_line(points)?;
    Some(LineFigures {
        straightness_m: straightness_m(points, &l),
        spacing_cv: spacing_cv(points, &l),
        angle_deg: angle_deg(&l),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(xy: &[(f64, f64)]) -> Vec<Point2<f64>> {
        xy.iter().map(|&(x, y)| Point2::new(x, y)).collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn robots_on_a_slanted_line_are_perfectly_straight_and_their_angle_is_the_slope() {
        // y = 0.5 x + 1, unevenly ordered.
        let p = pts(&[(3.0, 2.5), (0.0, 1.0), (1.0, 1.5), (2.0, 2.0)]);
        let l = fit_line(&p).unwrap();
        assert!(straightness_m(&p, &l) < 1e-12);
        assert!(close(angle_deg(&l).unwrap(), 0.5f64.atan().to_degrees()));
        assert!(close(spacing_cv(&p, &l).unwrap(), 0.0));
    }

    #[test]
    fn straightness_is_the_rms_distance_to_the_fitted_line() {
        // Along x, the ends 0.1 above and the middle two 0.1 below: no slope, the fit
        // is y = 0, every distance 0.1.
        let p = pts(&[(0.0, 0.1), (1.0, -0.1), (2.0, -0.1), (3.0, 0.1)]);
        let l = fit_line(&p).unwrap();
        assert!(close(straightness_m(&p, &l), 0.1), "{l:?}");
        assert!(close(angle_deg(&l).unwrap(), 0.0));
    }

    #[test]
    fn the_spacing_cv_of_known_gaps() {
        // Gaps 1 and 3: mean 2, population deviation 1, CV 0.5.
        let p = pts(&[(0.0, 0.0), (1.0, 0.0), (4.0, 0.0)]);
        let l = fit_line(&p).unwrap();
        assert!(close(spacing_cv(&p, &l).unwrap(), 0.5));
        // Gaps 1, 1, 4: mean 2, deviation sqrt(2), whatever the order given.
        let p = pts(&[(6.0, 0.0), (0.0, 0.0), (2.0, 0.0), (1.0, 0.0)]);
        let l = fit_line(&p).unwrap();
        assert!(close(spacing_cv(&p, &l).unwrap(), 2f64.sqrt() / 2.0));
    }

    #[test]
    fn a_vertical_line_has_no_singularity() {
        let p = pts(&[(2.0, -1.0), (2.0, 5.0), (2.0, 0.0), (2.0, 1.0)]);
        let l = fit_line(&p).unwrap();
        assert!(straightness_m(&p, &l) < 1e-12);
        assert!(close(angle_deg(&l).unwrap(), 90.0));
        // Gaps 1, 1, 4.
        assert!(close(spacing_cv(&p, &l).unwrap(), 2f64.sqrt() / 2.0));
        // Nearly vertical either way: near 90, both sides of it.
        let tilted = |dx: f64| {
            let p = pts(&[(0.0, 0.0), (dx, 1.0), (2.0 * dx, 2.0)]);
            angle_deg(&fit_line(&p).unwrap()).unwrap()
        };
        assert!(tilted(0.01) < 90.0 && tilted(0.01) > 89.0);
        assert!(tilted(-0.01) > 90.0 && tilted(-0.01) < 91.0);
    }

    #[test]
    fn two_robots_make_a_straight_evenly_spaced_line() {
        let p = pts(&[(0.0, 0.0), (-1.0, -1.0)]);
        let l = fit_line(&p).unwrap();
        assert!(straightness_m(&p, &l) < 1e-12);
        assert_eq!(spacing_cv(&p, &l), Some(0.0));
        assert!(close(angle_deg(&l).unwrap(), 45.0));
    }

    #[test]
    fn one_robot_coincident_robots_and_none_give_no_nan_and_no_panic() {
        let one = pts(&[(1.0, 2.0)]);
        let l = fit_line(&one).unwrap();
        assert_eq!(straightness_m(&one, &l), 0.0);
        assert_eq!(spacing_cv(&one, &l), None);
        assert_eq!(angle_deg(&l), None);

        let same = pts(&[(1.0, 2.0), (1.0, 2.0), (1.0, 2.0)]);
        let l = fit_line(&same).unwrap();
        assert!(l.direction.iter().all(|c| c.is_finite()));
        assert_eq!(straightness_m(&same, &l), 0.0);
        assert_eq!(spacing_cv(&same, &l), None);
        assert_eq!(angle_deg(&l), None);

        // A square has no principal direction: no angle, but finite figures.
        let square = pts(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        let l = fit_line(&square).unwrap();
        assert_eq!(angle_deg(&l), None);
        assert!(close(straightness_m(&square, &l), 0.5));
        assert!(spacing_cv(&square, &l).unwrap().is_finite());

        assert!(fit_line(&[]).is_none());
    }

    #[test]
    fn the_normal_form_and_the_foot_agree_with_the_line() {
        let p = pts(&[(0.0, 1.0), (2.0, 2.0), (4.0, 3.0)]);
        let l = fit_line(&p).unwrap();
        let (n, r) = l.normal_form();
        for q in &p {
            assert!((n.dot(&q.coords) - r).abs() < 1e-12);
        }
        let f = l.foot(Point2::new(2.0, 7.0));
        assert!((n.dot(&f.coords) - r).abs() < 1e-12);
        assert!((f - Point2::new(2.0, 7.0)).dot(&l.direction).abs() < 1e-12);
        let figures = line_figures(&p).unwrap();
        assert!(figures.straightness_m < 1e-12 && figures.spacing_cv == Some(0.0));
    }
}
