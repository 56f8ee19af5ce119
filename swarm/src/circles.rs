//! Circles through points: the figures of a circle formation (seed 000, section 3)
//! that the summary and the pictures compute from the robots' true positions: the
//! least-squares circle, how far the robots are from it, how evenly they are spread
//! round it, how many separate groups they make, and how near their convex hull is to
//! a shape of constant width (the Reuleaux triangles that Sugihara and Suzuki's ideal
//! robots form instead of circles). Pure; degenerate teams (fewer than three robots,
//! robots on one line or one spot) give `None` where a figure has no meaning, never a
//! panic or a NaN from the geometry itself.

use nalgebra::{Matrix3, Point2, Vector2, Vector3};
use std::f64::consts::{PI, TAU};

/// A circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    pub centre: Point2<f64>,
    pub radius: f64,
}

/// The geometric least-squares circle of `points`: the one that minimises the sum of
/// squared distances `(|p - c| - r)^2`. Kasa's algebraic fit (least squares of
/// `|p|^2 + D x + E y + F`, linear) starts it; Levenberg-Marquardt on the geometric
/// distances refines it (Kasa's circle alone is pulled small on an arc). Worked in
/// coordinates centred on the centroid and scaled by the RMS distance to it, so that
/// its tolerances are relative.
///
/// `None` with fewer than three points, a coordinate that is not finite, all points
/// on one spot, or all on one line (to a relative 1e-12 of their spread: no circle
/// has them on it).
pub fn fit_circle(points: &[Point2<f64>]) -> Option<Circle> {
    if points.len() < 3 || points.iter().any(|p| !p.x.is_finite() || !p.y.is_finite()) {
        return None;
    }
    let n = points.len() as f64;
    let (centroid, [sxx, syy, sxy]) = crate::lines::scatter(points);
    let spread = sxx + syy;
    if !(spread > 0.0 && spread.is_finite()) {
        return None;
    }
    // The scatter's smaller eigenvalue over its trace: 0 for points on one line.
    let gap = (sxx - syy).hypot(2.0 * sxy);
    let minor = 0.5 * (spread - gap);
    if minor <= 1e-12 * spread {
        return None;
    }
    let scale = (spread / n).sqrt();
    let u: Vec<Vector2<f64>> = points.iter().map(|p| (p - centroid) / scale).collect();

    // Kasa: [u v 1] [D E F]^T = -(u^2 + v^2) in least squares.
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for q in &u {
        let row = Vector3::new(q.x, q.y, 1.0);
        ata += row * row.transpose();
        atb -= row * q.norm_squared();
    }
    let def = ata.lu().solve(&atb)?;
    let centre = Vector2::new(-def.x / 2.0, -def.y / 2.0);
    let r2 = centre.norm_squared() - def.z;
    if !(r2 > 0.0 && r2.is_finite()) {
        return None;
    }
    let start = Vector3::new(centre.x, centre.y, r2.sqrt());
    let fit = refine(&u, start);
    let circle = Circle {
        centre: centroid + Vector2::new(fit.x, fit.y) * scale,
        radius: fit.z.abs() * scale,
    };
    (circle.centre.iter().all(|c| c.is_finite()) && circle.radius.is_finite()).then_some(circle)
}

/// Sum of squared geometric distances of `u` to the circle `(a, b, r)`.
fn cost(u: &[Vector2<f64>], p: &Vector3<f64>) -> f64 {
    let c = Vector2::new(p.x, p.y);
    u.iter().map(|q| ((q - c).norm() - p.z).powi(2)).sum()
}

/// Levenberg-Marquardt from `start` (Marquardt's scaling by the diagonal); gives the
/// start back if no step improves on it.
fn refine(u: &[Vector2<f64>], start: Vector3<f64>) -> Vector3<f64> {
    let mut p = start;
    let mut now = cost(u, &p);
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let c = Vector2::new(p.x, p.y);
        let mut jtj = Matrix3::zeros();
        let mut jte = Vector3::zeros();
        for q in u {
            let d = q - c;
            let rho = d.norm();
            // A point at the centre pulls on the radius alone.
            let dir = if rho > 0.0 { d / rho } else { Vector2::zeros() };
            let j = Vector3::new(-dir.x, -dir.y, -1.0);
            jtj += j * j.transpose();
            jte += j * (rho - p.z);
        }
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj;
            for i in 0..3 {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = a.lu().solve(&(-jte)) else {
                lambda *= 10.0;
                continue;
            };
            let next = p + step;
            let then = cost(u, &next);
            if then.is_finite() && then < now {
                let small = step.norm() <= 1e-13 * (1.0 + p.norm());
                p = next;
                now = then;
                lambda = (lambda / 10.0).max(1e-12);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    p
}

/// RMS of the robots' distances to the circle, `|p - c| - r` (0 for none).
pub fn radial_rms_m(points: &[Point2<f64>], circle: &Circle) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    let sum: f64 = points
        .iter()
        .map(|p| ((p - circle.centre).norm() - circle.radius).powi(2))
        .sum();
    (sum / points.len() as f64).sqrt()
}

/// Coefficient of variation (population standard deviation over mean) of the angular
/// gaps between neighbours round `centre`, the gap from the last back to the first
/// included: 0 for robots evenly spread round it, whatever their distances. Their mean
/// is always `2 pi / n`. `None` with fewer than two points or a coordinate that is
/// not finite.
pub fn angular_cv(points: &[Point2<f64>], centre: Point2<f64>) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let mut angles: Vec<f64> = points
        .iter()
        .map(|p| (p.y - centre.y).atan2(p.x - centre.x))
        .collect();
    if angles.iter().any(|a| !a.is_finite()) {
        return None;
    }
    angles.sort_by(f64::total_cmp);
    let mut gaps: Vec<f64> = angles.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.push(TAU - (angles[angles.len() - 1] - angles[0]));
    let n = gaps.len() as f64;
    let mean = TAU / n;
    let var = gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / n;
    Some(var.sqrt() / mean)
}

/// The sizes of the groups `points` make when two robots `range` apart or nearer are
/// of one group (the connected components of that graph), largest first; empty for
/// no point. A point with a coordinate that is not finite is a group of its own.
pub fn group_sizes(points: &[Point2<f64>], range: f64) -> Vec<usize> {
    let n = points.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            if (points[i] - points[j]).norm() <= range {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a] = b;
            }
        }
    }
    let mut sizes = vec![0usize; n];
    for i in 0..n {
        let r = root(&mut parent, i);
        sizes[r] += 1;
    }
    sizes.retain(|s| *s > 0);
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes
}

/// The convex hull of `points`, counter-clockwise, without repeated or collinear
/// vertices (Andrew's monotone chain); points with a coordinate that is not finite
/// are left out. One or two vertices when all lie on one spot or one line.
pub fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p: Vec<Point2<f64>> = points
        .iter()
        .filter(|p| p.x.is_finite() && p.y.is_finite())
        .copied()
        .collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: Point2<f64>, a: Point2<f64>, b: Point2<f64>| (a - o).perp(&(b - o));
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in ordered {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        // Each chain's last point is the other's first.
        hull.pop();
    }
    hull
}

/// The least and the greatest width of a set of points: the distances between two
/// parallel lines that hold them, over every direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Widths {
    pub min_m: f64,
    pub max_m: f64,
}

impl Widths {
    /// The least width over the greatest: 1 for a shape of constant width (a circle,
    /// a Reuleaux triangle), `cos(pi / n)` for a regular polygon of even `n` sides.
    pub fn ratio(&self) -> f64 {
        self.min_m / self.max_m
    }
}

/// The widths of `points`' convex hull. The least is normal to one of the hull's
/// edges and the greatest is its diameter, so both are found over the hull's edges
/// and pairs of vertices (brute force: a team has tens of robots). `None` when all
/// are on one spot (no width at all); points on one line have least width 0.
pub fn widths(points: &[Point2<f64>]) -> Option<Widths> {
    let hull = convex_hull(points);
    let mut max_m: f64 = 0.0;
    for (i, a) in hull.iter().enumerate() {
        for b in &hull[i + 1..] {
            max_m = max_m.max((a - b).norm());
        }
    }
    if max_m <= 0.0 {
        return None;
    }
    if hull.len() < 3 {
        return Some(Widths { min_m: 0.0, max_m });
    }
    let mut min_m = f64::INFINITY;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let edge = (b - a).normalize();
        let far = hull
            .iter()
            .map(|q| edge.perp(&(q - a)).abs())
            .fold(0.0, f64::max);
        min_m = min_m.min(far);
    }
    Some(Widths { min_m, max_m })
}

/// The width ratio of `n` points evenly spread on a circle (a regular polygon):
/// `cos(pi / n)` for even `n`, `cos(pi / 2n)` for odd; `None` for fewer than two. A
/// circle formation's own figure; one nearer to 1 with a radial RMS that is not small
/// is a shape of constant width that is not a circle (a Reuleaux triangle).
pub fn regular_width_ratio(n: usize) -> Option<f64> {
    match n {
        0 | 1 => None,
        n if n % 2 == 0 => Some((PI / n as f64).cos()),
        n => Some((PI / (2 * n) as f64).cos()),
    }
}

/// How a team stands on a circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleFigures {
    /// [`fit_circle`].
    pub circle: Option<Circle>,
    /// [`radial_rms_m`] to that circle.
    pub radial_rms_m: Option<f64>,
    /// [`angular_cv`] round its centre.
    pub angular_cv: Option<f64>,
    /// [`widths`] of the team's convex hull.
    pub widths: Option<Widths>,
}

/// The figures of `points` on their fitted circle.
pub fn circle_figures(points: &[Point2<f64>]) -> CircleFigures {
    let circle = fit_circle(points);
    CircleFigures {
        circle,
        radial_rms_m: circle.map(|c| radial_rms_m(points, &c)),
        angular_cv: circle.and_then(|c| angular_cv(points, c.centre)),
        widths: widths(points),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on_circle(n: usize, centre: (f64, f64), r: f64, phase: f64) -> Vec<Point2<f64>> {
        (0..n)
            .map(|i| {
                let a = phase + TAU * i as f64 / n as f64;
                Point2::new(centre.0 + r * a.cos(), centre.1 + r * a.sin())
            })
            .collect()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn a_regular_hexagon_is_on_its_circle_evenly_spread_with_width_ratio_cos_30() {
        let p = on_circle(6, (3.0, -2.0), 0.7, 0.3);
        let f = circle_figures(&p);
        let c = f.circle.unwrap();
        assert!(
            close(c.centre.x, 3.0, 1e-12) && close(c.centre.y, -2.0, 1e-12),
            "{c:?}"
        );
        assert!(close(c.radius, 0.7, 1e-12), "{c:?}");
        assert!(f.radial_rms_m.unwrap() < 1e-12);
        assert!(f.angular_cv.unwrap() < 1e-12);
        let w = f.widths.unwrap();
        assert!(close(w.max_m, 1.4, 1e-12) && close(w.min_m, 1.4 * (PI / 6.0).cos(), 1e-12));
        assert!(close(w.ratio(), regular_width_ratio(6).unwrap(), 1e-12));
        assert!(close(
            regular_width_ratio(6).unwrap(),
            3f64.sqrt() / 2.0,
            1e-15
        ));
    }

    #[test]
    fn regular_polygons_have_the_width_ratio_said() {
        for n in 2..=13 {
            let w = widths(&on_circle(n, (0.0, 0.0), 1.0, 0.1)).unwrap();
            assert!(
                close(w.ratio(), regular_width_ratio(n).unwrap(), 1e-12),
                "{n}: {w:?}"
            );
        }
        assert_eq!(regular_width_ratio(1), None);
    }

    #[test]
    fn an_arc_with_noise_is_fitted_geometrically_not_pulled_small() {
        // A quarter circle of radius 2 with alternating radial errors of 1 cm: the
        // geometric fit's radius and centre stay within them.
        let p: Vec<Point2<f64>> = (0..12)
            .map(|i| {
                let a = 0.5 * PI * i as f64 / 11.0;
                let r = 2.0 + if i % 2 == 0 { 0.01 } else { -0.01 };
                Point2::new(1.0 + r * a.cos(), r * a.sin())
            })
            .collect();
        let c = fit_circle(&p).unwrap();
        assert!(close(c.radius, 2.0, 0.005), "{c:?}");
        assert!(
            close(c.centre.x, 1.0, 0.01) && close(c.centre.y, 0.0, 0.01),
            "{c:?}"
        );
        // Its radial RMS is a minimum: moving the centre or the radius makes it worse.
        let rms = radial_rms_m(&p, &c);
        for d in [
            Vector2::new(1e-4, 0.0),
            Vector2::new(0.0, 1e-4),
            Vector2::new(-1e-4, 0.0),
            Vector2::new(0.0, -1e-4),
        ] {
            let moved = Circle {
                centre: c.centre + d,
                ..c
            };
            assert!(radial_rms_m(&p, &moved) > rms);
        }
        for dr in [1e-4, -1e-4] {
            let other = Circle {
                radius: c.radius + dr,
                ..c
            };
            assert!(radial_rms_m(&p, &other) > rms);
        }
    }

    #[test]
    fn a_reuleaux_like_team_is_nearly_of_constant_width_but_not_round() {
        // The triangle's three corners at 1 from the centre and the middles of the three
        // arcs (each centred on the opposite corner, of radius the side sqrt(3)).
        let s = 3f64.sqrt();
        let mut p = Vec::new();
        for i in 0..3 {
            let a = PI / 2.0 + TAU * i as f64 / 3.0;
            let corner = Point2::new(a.cos(), a.sin());
            p.push(corner);
            p.push(corner - corner.coords * s);
        }
        let f = circle_figures(&p);
        let w = f.widths.unwrap();
        // The corners are the side apart, as is each corner from the opposite arc.
        assert!(close(w.max_m, s, 1e-12), "{w:?}");
        assert!(close(w.ratio(), (PI / 12.0).cos(), 1e-12), "{w:?}");
        assert!(w.ratio() > regular_width_ratio(6).unwrap() + 0.09);
        // On a circle it is not: the corners at 1, the arcs' middles at s - 1.
        let c = f.circle.unwrap();
        assert!(c.centre.coords.norm() < 1e-9, "{c:?}");
        assert!(close(c.radius, s / 2.0, 1e-9), "{c:?}");
        assert!(close(
            f.radial_rms_m.unwrap() / c.radius,
            (1.0 - s / 2.0) / (s / 2.0),
            1e-9
        ));
        assert!(f.angular_cv.unwrap() < 1e-12, "evenly spread in angle");
    }

    #[test]
    fn the_angular_cv_of_known_gaps() {
        // Gaps of 90, 90 and 180 degrees: mean 120, deviation sqrt(1800) degrees.
        let p = [
            Point2::new(1.0, 0.0),
            Point2::new(0.0, 1.0),
            Point2::new(-1.0, 0.0),
        ];
        let cv = angular_cv(&p, Point2::origin()).unwrap();
        assert!(close(cv, 1800f64.sqrt() / 120.0, 1e-12), "{cv}");
        assert_eq!(angular_cv(&p[..1], Point2::origin()), None);
        let two = angular_cv(&p[..2], Point2::origin()).unwrap();
        assert!(close(two, 90.0 / 180.0, 1e-12), "{two}");
    }

    #[test]
    fn two_far_groups_are_two_and_a_chain_is_one() {
        let mut p = on_circle(4, (0.0, 0.0), 1.0, 0.0);
        p.extend(on_circle(3, (20.0, 0.0), 1.0, 0.0));
        assert_eq!(group_sizes(&p, 6.0), [4, 3]);
        assert_eq!(group_sizes(&p, 19.0), [7]);
        // Exactly at the range: one group.
        let chain: Vec<Point2<f64>> = (0..5).map(|i| Point2::new(2.0 * i as f64, 0.0)).collect();
        assert_eq!(group_sizes(&chain, 2.0), [5]);
        assert_eq!(group_sizes(&chain, 1.999), [1, 1, 1, 1, 1]);
        assert!(group_sizes(&[], 1.0).is_empty());
        let nan = [Point2::new(f64::NAN, 0.0), Point2::new(0.0, 0.0)];
        assert_eq!(group_sizes(&nan, 1.0), [1, 1]);
    }

    #[test]
    fn degenerate_teams_give_none_and_never_panic() {
        let p = |xy: &[(f64, f64)]| {
            xy.iter()
                .map(|&(x, y)| Point2::new(x, y))
                .collect::<Vec<_>>()
        };
        assert_eq!(fit_circle(&[]), None);
        assert_eq!(fit_circle(&p(&[(0.0, 0.0), (1.0, 1.0)])), None);
        let line = p(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (5.0, 5.0)]);
        assert_eq!(fit_circle(&line), None);
        let same = p(&[(1.0, 1.0), (1.0, 1.0), (1.0, 1.0)]);
        assert_eq!(fit_circle(&same), None);
        assert_eq!(
            fit_circle(&p(&[(0.0, 0.0), (1.0, f64::NAN), (2.0, 1.0)])),
            None
        );
        let f = circle_figures(&line);
        assert_eq!((f.circle, f.radial_rms_m, f.angular_cv), (None, None, None));
        // On a line: no least width, the greatest is the line's length.
        let w = f.widths.unwrap();
        assert_eq!(w.min_m, 0.0);
        assert!(close(w.max_m, 50f64.sqrt(), 1e-12));
        assert_eq!(widths(&same), None);
        assert_eq!(widths(&[]), None);
        assert_eq!(convex_hull(&same).len(), 1);
        // Three points make a circle: the one through them.
        let c = fit_circle(&p(&[(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)])).unwrap();
        assert!(
            c.centre.coords.norm() < 1e-12 && close(c.radius, 1.0, 1e-12),
            "{c:?}"
        );
        // A robot at the centre of the others: a fit, finite figures.
        let mut hub = on_circle(5, (0.0, 0.0), 1.0, 0.0);
        hub.push(Point2::origin());
        let f = circle_figures(&hub);
        assert!(f.circle.unwrap().radius.is_finite() && f.angular_cv.unwrap().is_finite());
    }

    #[test]
    fn the_hull_is_counter_clockwise_without_inner_or_collinear_points() {
        let p = [
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(2.0, 0.0),
            Point2::new(2.0, 2.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 2.0),
            Point2::new(0.0, 2.0),
        ];
        let h = convex_hull(&p);
        assert_eq!(
            h,
            [
                Point2::new(0.0, 0.0),
                Point2::new(2.0, 0.0),
                Point2::new(2.0, 2.0),
                Point2::new(0.0, 2.0)
            ]
        );
        let w = widths(&p).unwrap();
        assert!(close(w.min_m, 2.0, 1e-12) && close(w.max_m, 8f64.sqrt(), 1e-12));
    }
}
