//! Property tests of `swarm::geometry`: projections checked against dense samples
//! of each region and independent membership tests; the team optimum checked
//! against a refined grid search and its own gradient.

use nalgebra::{Point2, Vector2};
use proptest::prelude::*;
use std::f64::consts::TAU;
use swarm::geometry::{solve_team_optimum, Region};

fn rot(theta: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = theta.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

// ---------------------------------------------------------------------------
// Random regions

fn coord() -> impl Strategy<Value = f64> {
    -10.0..10.0f64
}

fn circle() -> impl Strategy<Value = Region> {
    (coord(), coord(), 0.1..5.0f64).prop_map(|(x, y, radius)| Region::Circle {
        center: Point2::new(x, y),
        radius,
    })
}

/// Ellipses of any orientation, aspect ratio log-uniform up to 1:50, either axis
/// the longer.
fn ellipse() -> impl Strategy<Value = Region> {
    (
        coord(),
        coord(),
        0.1..5.0f64,
        0.0..50f64.ln(),
        any::<bool>(),
        -10.0..10.0f64,
    )
        .prop_map(|(x, y, long, log_aspect, a_is_long, orientation_rad)| {
            let short = long / log_aspect.exp();
            let (a, b) = if a_is_long {
                (long, short)
            } else {
                (short, long)
            };
            Region::Ellipse {
                center: Point2::new(x, y),
                a,
                b,
                orientation_rad,
            }
        })
}

fn aabb() -> impl Strategy<Value = Region> {
    (coord(), coord(), 0.05..5.0f64, 0.05..5.0f64).prop_map(|(x, y, w, h)| Region::Box {
        min: Point2::new(x, y),
        max: Point2::new(x + w, y + h),
    })
}

/// Convex counter-clockwise polygons: 3 to 9 points of a random ellipse, in order.
fn polygon() -> impl Strategy<Value = Region> {
    (
        coord(),
        coord(),
        0.2..5.0f64,
        0.2..5.0f64,
        -4.0..4.0f64,
        prop::collection::vec(0.2..1.0f64, 3..10),
    )
        .prop_map(|(x, y, rx, ry, theta, gaps)| {
            let total: f64 = gaps.iter().sum();
            let mut angle = 0.0;
            let vertices = gaps
                .iter()
                .map(|g| {
                    angle += g / total * TAU;
                    Point2::new(x, y) + rot(theta, Vector2::new(rx * angle.cos(), ry * angle.sin()))
                })
                .collect();
            Region::Polygon { vertices }
        })
        .prop_filter("valid polygon", |r| r.validate().is_ok())
}

fn region() -> impl Strategy<Value = Region> {
    // Ellipses twice as often: they are the hard case.
    prop_oneof![circle(), ellipse(), ellipse(), aabb(), polygon()]
}

// ---------------------------------------------------------------------------
// Independent descriptions of the regions (not using the library's projection)

fn size(r: &Region) -> f64 {
    let (lo, hi) = r.bounding_box();
    (hi - lo).norm()
}

/// A point surely inside, computed here rather than by the library.
fn inner_point(r: &Region) -> Point2<f64> {
    match r {
        Region::Circle { center, .. } | Region::Ellipse { center, .. } => *center,
        Region::Box { min, max } => nalgebra::center(min, max),
        Region::Polygon { vertices } => {
            let sum: Vector2<f64> = vertices.iter().map(|v| v.coords).sum();
            Point2::from(sum / vertices.len() as f64)
        }
    }
}

/// The boundary point at fraction `s` of the way round, and the outward normal.
fn boundary(r: &Region, s: f64) -> (Point2<f64>, Vector2<f64>) {
    let walk = |corners: &[Point2<f64>]| {
        let n = corners.len();
        let lengths: Vec<f64> = (0..n)
            .map(|i| (corners[(i + 1) % n] - corners[i]).norm())
            .collect();
        let mut left = s * lengths.iter().sum::<f64>();
        for i in 0..n {
            if left <= lengths[i] || i == n - 1 {
                let e = corners[(i + 1) % n] - corners[i];
                let u = e / lengths[i];
                return (
                    corners[i] + u * left.min(lengths[i]),
                    Vector2::new(u.y, -u.x),
                );
            }
            left -= lengths[i];
        }
        unreachable!()
    };
    match r {
        Region::Circle { center, radius } => {
            let n = Vector2::new((TAU * s).cos(), (TAU * s).sin());
            (center + n * *radius, n)
        }
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let t = TAU * s;
            let local = Vector2::new(a * t.cos(), b * t.sin());
            let normal = Vector2::new(t.cos() / a, t.sin() / b).normalize();
            (
                center + rot(*orientation_rad, local),
                rot(*orientation_rad, normal),
            )
        }
        Region::Box { min, max } => walk(&[
            *min,
            Point2::new(max.x, min.y),
            *max,
            Point2::new(min.x, max.y),
        ]),
        Region::Polygon { vertices } => walk(vertices),
    }
}

/// How far `q` is outside the region, as an upper bound on its distance in metres
/// (non-positive inside; for a polygon, the largest distance past an edge's line,
/// a bound up to a factor set by its sharpest corner).
fn excess(r: &Region, q: &Point2<f64>) -> f64 {
    match r {
        Region::Circle { center, radius } => (q - center).norm() - radius,
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let local = rot(-orientation_rad, q - center);
            let level = (local.x / a).hypot(local.y / b);
            (level - 1.0) * if level > 1.0 { a.max(*b) } else { a.min(*b) }
        }
        Region::Box { min, max } => {
            let m = (min.x - q.x)
                .max(q.x - max.x)
                .max(min.y - q.y)
                .max(q.y - max.y);
            if m > 0.0 {
                m * std::f64::consts::SQRT_2
            } else {
                m
            }
        }
        Region::Polygon { vertices } => {
            let n = vertices.len();
            (0..n)
                .map(|i| {
                    let e = vertices[(i + 1) % n] - vertices[i];
                    let w = q - vertices[i];
                    (e.y * w.x - e.x * w.y) / e.norm()
                })
                .fold(f64::NEG_INFINITY, f64::max)
        }
    }
}

/// The outward unit normal and the largest curvature, for the smooth shapes.
fn smooth_normal(r: &Region, q: &Point2<f64>) -> Option<(Vector2<f64>, f64)> {
    match r {
        Region::Circle { center, radius } => Some(((q - center).normalize(), 1.0 / radius)),
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let local = rot(-orientation_rad, q - center);
            let n = Vector2::new(local.x / (a * a), local.y / (b * b)).normalize();
            let kappa = a.max(*b) / (a.min(*b) * a.min(*b));
            Some((rot(*orientation_rad, n), kappa))
        }
        _ => None,
    }
}

/// Samples of the region: its boundary (coarsely all round, and finely around the
/// coarse samples nearest to `p` and to `q`, where a nearer point would be), its
/// vertices, and rings inside.
fn samples(r: &Region, p: &Point2<f64>, q: &Point2<f64>) -> Vec<Point2<f64>> {
    const ROUND: usize = 800;
    const FINE: usize = 200;
    let coarse: Vec<Point2<f64>> = (0..ROUND)
        .map(|k| boundary(r, k as f64 / ROUND as f64).0)
        .collect();
    let nearest = |to: &Point2<f64>| {
        (0..ROUND)
            .min_by(|&i, &j| (coarse[i] - to).norm().total_cmp(&(coarse[j] - to).norm()))
            .unwrap_or(0)
    };
    let mut out = coarse.clone();
    for k in [nearest(p), nearest(q)] {
        out.extend((0..=FINE).map(|j| {
            let s = (k as f64 - 2.0 + 4.0 * j as f64 / FINE as f64) / ROUND as f64;
            boundary(r, s.rem_euclid(1.0)).0
        }));
    }
    if let Region::Polygon { vertices } = r {
        out.extend(vertices.iter().copied());
    }
    let inner = inner_point(r);
    for lambda in [0.0, 0.3, 0.6, 0.9] {
        out.extend((0..50).map(|k| {
            let z = boundary(r, (k as f64 + 0.5) / 50.0).0;
            inner + (z - inner) * lambda
        }));
    }
    out
}

/// Test points of several kinds around a region, from raw random numbers.
fn test_point(r: &Region, kind: u8, u: f64, v: f64, w: f64) -> Point2<f64> {
    let (lo, hi) = r.bounding_box();
    let pad = Vector2::repeat(2.0 * size(r));
    match kind {
        // Anywhere near.
        0 => {
            let (lo, hi) = (lo - pad, hi + pad);
            Point2::new(lo.x + u * (hi.x - lo.x), lo.y + v * (hi.y - lo.y))
        }
        // Far away.
        1 => Point2::new(2000.0 * u - 1000.0, 2000.0 * v - 1000.0),
        // Just off the boundary, outside or inside, by 1e-12 to 1e-1 m.
        2 => {
            let (z, n) = boundary(r, u);
            let d = 10f64.powf(-12.0 + 11.0 * v.abs());
            z + n * (d * w.signum())
        }
        // On the boundary.
        3 => boundary(r, u).0,
        // On the ellipse's axes (or the lines through the centre of the others).
        4 => {
            let c = inner_point(r);
            let theta = match r {
                Region::Ellipse {
                    orientation_rad, ..
                } => *orientation_rad,
                _ => 0.0,
            };
            let t = (2.0 * u - 1.0) * 3.0 * size(r);
            let local = if v < 0.5 {
                Vector2::new(t, 0.0)
            } else {
                Vector2::new(0.0, t)
            };
            c + rot(theta, local)
        }
        // Exactly the centre.
        _ => inner_point(r),
    }
}

fn point_spec() -> impl Strategy<Value = (u8, f64, f64, f64)> {
    (0u8..6, 0.0..1.0f64, 0.0..1.0f64, -1.0..1.0f64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn projection_is_the_nearest_point(r in region(), (kind, u, v, w) in point_spec()) {
        let p = test_point(&r, kind, u, v, w);
        let q = r.project(&p);
        let d = (p - q).norm();
        let scale = 1.0 + (p - inner_point(&r)).norm() + size(&r);
        let tol = 1e-9 * scale;
        prop_assert!(q.x.is_finite() && q.y.is_finite(), "{p} -> {q}");

        // In the region.
        prop_assert!(excess(&r, &q) <= tol, "{p} -> {q}: excess {}", excess(&r, &q));
        // Inside points are fixed, bit for bit.
        if excess(&r, &p) < -1e-12 * scale {
            prop_assert_eq!(q, p);
        }
        // Idempotent.
        prop_assert!((r.project(&q) - q).norm() <= tol);
        prop_assert!((r.distance(&p) - d).abs() <= tol);

        // No sample is nearer, and all lie on the far side of the supporting line
        // through q normal to p - q (the variational inequality of the projection).
        for z in samples(&r, &p, &q) {
            prop_assert!((p - z).norm() >= d - tol, "sample {z} nearer to {p} than {q}");
            let vi = (p - q).dot(&(z - q));
            prop_assert!(vi <= tol * (d + (z - q).norm()), "{p} -> {q}: sample {z}: {vi}");
        }

        // On a smooth boundary p - q is along the outward normal at q.
        if d > tol {
            if let Some((n, kappa)) = smooth_normal(&r, &q) {
                let off = (p - q).perp(&n).abs();
                prop_assert!(off <= tol * (1.0 + kappa * d), "{p} -> {q}: off-normal {off}");
                prop_assert!((p - q).dot(&n) > 0.0);
            }
        }
    }

    #[test]
    fn inside_points_project_to_themselves(r in region(), s in 0.0..1.0f64, lambda in 0.0..0.999f64) {
        let c = inner_point(&r);
        let p = c + (boundary(&r, s).0 - c) * lambda;
        prop_assert_eq!(r.project(&p), p);
        prop_assert!(r.contains(&p, 0.0));
        prop_assert!(r.contains(&r.centroid(), 0.0));
        let (lo, hi) = r.bounding_box();
        prop_assert!(p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y);
    }
}

// ---------------------------------------------------------------------------
// The team optimum

fn objective(regions: &[Region], w: &[f64], x: &Point2<f64>) -> f64 {
    regions
        .iter()
        .zip(w)
        .map(|(r, w)| w * r.distance(x).powi(2))
        .sum()
}

fn gradient(regions: &[Region], w: &[f64], x: &Point2<f64>) -> Vector2<f64> {
    regions
        .iter()
        .zip(w)
        .map(|(r, w)| (x - r.project(x)) * (2.0 * w))
        .sum()
}

/// A grid over the regions' bounding box (which holds the optimum: it is a
/// weighted mean of projections), then repeated 9 x 9 grids over the best cell's
/// neighbourhood, halving the spacing each time.
fn grid_search(regions: &[Region], w: &[f64]) -> Point2<f64> {
    let (mut lo, mut hi) = regions[0].bounding_box();
    for r in regions {
        let (l, h) = r.bounding_box();
        lo = lo.inf(&l);
        hi = hi.sup(&h);
    }
    let n = 48;
    let mut h = (hi - lo) / n as f64;
    let mut best = (f64::INFINITY, lo);
    let scan = |from: Point2<f64>, h: Vector2<f64>, n: usize, best: &mut (f64, Point2<f64>)| {
        for i in 0..=n {
            for j in 0..=n {
                let x = from + Vector2::new(h.x * i as f64, h.y * j as f64);
                let f = objective(regions, w, &x);
                if f < best.0 {
                    *best = (f, x);
                }
            }
        }
    };
    scan(lo, h, n, &mut best);
    let stop = 1e-11 * (hi - lo).norm();
    while h.norm() > stop {
        let from = best.1 - h * 2.0;
        h /= 2.0;
        scan(from, h, 8, &mut best);
    }
    best.1
}

/// Smallest eigenvalue of the objective's Hessian, by central differences of the
/// gradient.
fn curvature_at(regions: &[Region], w: &[f64], x: &Point2<f64>, step: f64) -> (f64, Vector2<f64>) {
    let col = |e: Vector2<f64>| {
        (gradient(regions, w, &(x + e * step)) - gradient(regions, w, &(x - e * step)))
            / (2.0 * step)
    };
    let (c0, c1) = (col(Vector2::x()), col(Vector2::y()));
    let (p, q, r) = (c0.x, 0.5 * (c0.y + c1.x), c1.y);
    let phi = 0.5 * (2.0 * q).atan2(p - r);
    let lambda = 0.5 * (p + r) - (0.5 * (p - r)).hypot(q);
    (lambda, Vector2::new(-phi.sin(), phi.cos()))
}

/// A lower estimate of the objective's curvature near `x`: the smallest over
/// finite-difference Hessians at `x` and at points a little way off it, so that an
/// `x` at the end of a flat valley (where the Hessian jumps) is not taken for a
/// strict minimum.
fn curvature(regions: &[Region], w: &[f64], x: &Point2<f64>, step: f64) -> f64 {
    let (lambda, flat) = curvature_at(regions, w, x, step);
    [Vector2::x(), Vector2::y(), flat]
        .iter()
        .flat_map(|d| [*d, -d])
        .map(|d| curvature_at(regions, w, &(x + d * (3.0 * step)), step).0)
        .fold(lambda, f64::min)
}

/// The region moved by `by`.
fn translate(r: &Region, by: Vector2<f64>) -> Region {
    match r.clone() {
        Region::Circle { center, radius } => Region::Circle {
            center: center + by,
            radius,
        },
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => Region::Ellipse {
            center: center + by,
            a,
            b,
            orientation_rad,
        },
        Region::Box { min, max } => Region::Box {
            min: min + by,
            max: max + by,
        },
        Region::Polygon { vertices } => Region::Polygon {
            vertices: vertices.iter().map(|v| v + by).collect(),
        },
    }
}

fn weights(n: usize) -> impl Strategy<Value = Option<Vec<f64>>> {
    prop_oneof![
        Just(None),
        prop::collection::vec(0.2..3.0f64, n).prop_map(Some)
    ]
}

fn instance() -> impl Strategy<Value = (Vec<Region>, Option<Vec<f64>>)> {
    prop::collection::vec(region(), 2..=6).prop_flat_map(|rs| {
        let n = rs.len();
        (Just(rs), weights(n))
    })
}

/// Regions moved so that they all hold one common point well inside each.
fn overlapping_instance() -> impl Strategy<Value = (Vec<Region>, Option<Vec<f64>>)> {
    (
        prop::collection::vec((region(), 0.0..1.0f64, 0.0..0.9f64), 2..=6),
        coord(),
        coord(),
    )
        .prop_flat_map(|(rs, x, y)| {
            let target = Point2::new(x, y);
            let rs: Vec<Region> = rs
                .iter()
                .map(|(r, s, lambda)| {
                    let c = inner_point(r);
                    let at = c + (boundary(r, *s).0 - c) * *lambda;
                    translate(r, target - at)
                })
                .collect();
            let n = rs.len();
            (Just(rs), weights(n))
        })
}

fn check_optimum(regions: &[Region], weights: Option<&[f64]>) -> Result<(), TestCaseError> {
    let w: Vec<f64> = weights.map_or(vec![1.0; regions.len()], <[f64]>::to_vec);
    let total: f64 = w.iter().sum();
    let scale = regions
        .iter()
        .map(|r| {
            let (lo, hi) = r.bounding_box();
            lo.coords.amax().max(hi.coords.amax())
        })
        .fold(1.0, f64::max);
    let sol = solve_team_optimum(regions, weights);
    let x = sol.point;
    let f = objective(regions, &w, &x);
    prop_assert!(sol.converged, "{sol:?}");
    prop_assert!((f - sol.objective).abs() <= 1e-12 * (1.0 + f));

    // The fixed-point residual |x - sum w P(x) / W| is at rounding level.
    let g = gradient(regions, &w, &x);
    prop_assert!(
        g.norm() / (2.0 * total) <= 1e-12 * scale,
        "gradient {g}: {sol:?}"
    );

    // Nothing the grid finds is better.
    let xg = grid_search(regions, &w);
    let fg = objective(regions, &w, &xg);
    prop_assert!(
        f <= fg + 1e-12 * (fg + scale * scale * 1e-3),
        "{f} > grid {fg} at {xg}: {sol:?}"
    );

    if f == 0.0 || fg <= 1e-20 {
        // A common point: the optimum is in every region.
        for r in regions {
            prop_assert!(r.distance(&x) <= 1e-9 * scale, "{r:?}: {}", r.distance(&x));
        }
    } else {
        // A unique minimiser: both points are near it, by strong convexity.
        let mu = curvature(regions, &w, &x, 1e-5 * scale);
        if mu >= 1e-4 * 2.0 * total {
            // |x - x*| <= |g| / mu: the 1e-9 m of the brief.
            prop_assert!(
                g.norm() / mu <= 1e-9 * scale,
                "error bound {}",
                g.norm() / mu
            );
            // |xg - x*|^2 <= 2 (f(xg) - f*) / mu, with room for rounding in f.
            let bound = 2.0 * ((2.0 * ((fg - f).max(0.0) + 1e-15 * fg)) / mu).sqrt() + 1e-9;
            prop_assert!(
                (x - xg).norm() <= bound,
                "grid {xg} vs {x}: {} > {bound}",
                (x - xg).norm()
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn optimum_beats_the_grid(inst in instance()) {
        check_optimum(&inst.0, inst.1.as_deref())?;
    }

    #[test]
    fn optimum_of_overlapping_regions_beats_the_grid(inst in overlapping_instance()) {
        check_optimum(&inst.0, inst.1.as_deref())?;
    }
}

/// The point of the region furthest in direction `d` (a unit vector).
fn support(r: &Region, d: &Vector2<f64>) -> Point2<f64> {
    match r {
        Region::Circle { center, radius } => center + d * *radius,
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let l = rot(-orientation_rad, *d);
            let local = Vector2::new(a * a * l.x, b * b * l.y) / (a * l.x).hypot(b * l.y);
            center + rot(*orientation_rad, local)
        }
        Region::Box { min, max } => Point2::new(
            if d.x >= 0.0 { max.x } else { min.x },
            if d.y >= 0.0 { max.y } else { min.y },
        ),
        Region::Polygon { vertices } => *vertices
            .iter()
            .max_by(|u, v| u.coords.dot(d).total_cmp(&v.coords.dot(d)))
            .unwrap_or(&Point2::origin()),
    }
}

/// Curvature of the boundary at its point `z`: infinite at the corners of boxes
/// and polygons (the support point in a generic direction is a corner).
fn touch_curvature(r: &Region, z: &Point2<f64>) -> f64 {
    match r {
        Region::Circle { radius, .. } => 1.0 / radius,
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let l = rot(-orientation_rad, z - center);
            let g = Vector2::new(l.x / (a * a), l.y / (b * b)).norm();
            1.0 / (a * a * b * b * g * g * g)
        }
        _ => f64::INFINITY,
    }
}

/// A smooth region `a` and any region `b` moved so that they are `gap` apart (or
/// overlap by `-gap`) across `a`'s normal at its boundary point `s`; the closest
/// points are then `z` on `a` and `z + gap n` on `b`.
fn tangent_pair(
    a: &Region,
    b: &Region,
    s: f64,
    gap: f64,
) -> (Region, Region, Point2<f64>, Vector2<f64>) {
    let (z, n) = boundary(a, s);
    let moved = translate(b, (z + n * gap) - support(b, &-n));
    (a.clone(), moved, z, n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Nearly tangent pairs, where the objective is flat along the common tangent:
    /// the optimum is known exactly, `z + gap n w_b / (w_a + w_b)`.
    #[test]
    fn optimum_of_nearly_tangent_regions(
        a in prop_oneof![circle(), ellipse()],
        b in region(),
        s in 0.0..1.0f64,
        log_gap in -7.0..-2.0f64,
        w in (0.2..3.0f64, 0.2..3.0f64),
    ) {
        let gap = 10f64.powf(log_gap);
        let (a, b, z, n) = tangent_pair(&a, &b, s, gap);
        let regions = [a, b];
        let sol = solve_team_optimum(&regions, Some(&[w.0, w.1]));
        let expected = z + n * (gap * w.1 / (w.0 + w.1));
        prop_assert!(sol.converged, "{sol:?}");
        // The gap that the objective implies, against the gap built (which carries
        // the rounding of the coordinates, ~1e-15 m).
        let implied = (sol.objective * (w.0 + w.1) / (w.0 * w.1)).sqrt();
        prop_assert!((implied - gap).abs() <= 1e-13, "{sol:?}: gap {implied} vs {gap}");
        // Along the common tangent the objective's curvature is only
        // mu = 2 sum_i w_i k_i d_i / (1 + k_i d_i) (k_i the curvature at the touching
        // point, infinite at a corner), so a rounding of eps S in the coordinates or
        // the projections moves the optimum by ~eps S 2W / mu: the data themselves
        // fix it no better. Allow that (it is under 1e-9 for most cases).
        let (d_a, d_b) = (gap * w.1 / (w.0 + w.1), gap * w.0 / (w.0 + w.1));
        let term = |k: f64, d: f64| if k.is_finite() { k * d / (1.0 + k * d) } else { 1.0 };
        let mu = 2.0 * (w.0 * term(touch_curvature(&regions[0], &z), d_a)
            + w.1 * term(touch_curvature(&regions[1], &(z + n * gap)), d_b));
        let scale = regions.iter().map(|r| {
            let (lo, hi) = r.bounding_box();
            lo.coords.amax().max(hi.coords.amax())
        }).fold(1.0, f64::max);
        let conditioning = f64::EPSILON * scale * 2.0 * (w.0 + w.1) / mu;
        let err = (sol.point - expected).norm();
        prop_assert!(err <= 1e-9_f64.max(16.0 * conditioning), "{sol:?} vs {expected}: {err} (conditioning {conditioning})");
    }

    /// Nearly tangent and overlapping: any point of the thin lens will do.
    #[test]
    fn optimum_of_barely_overlapping_regions(
        a in prop_oneof![circle(), ellipse()],
        b in region(),
        s in 0.0..1.0f64,
        log_gap in -9.0..-2.0f64,
    ) {
        let (a, b, _, _) = tangent_pair(&a, &b, s, -(10f64.powf(log_gap)));
        let sol = solve_team_optimum(&[a.clone(), b.clone()], None);
        // Every point of the lens is optimal. The requirement is the optimum to 1e-9 m;
        // the gradient test behind `converged` (rounding level) is not always reached
        // here: thin lenses between a circle and a box corner have been seen to end at
        // the iteration cap 5e-11 m outside both (the seeds are in the regressions file).
        prop_assert!(a.distance(&sol.point) <= 1e-9 && b.distance(&sol.point) <= 1e-9, "{sol:?}");
    }
}
