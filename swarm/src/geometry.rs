//! Convex regions, the exact Euclidean projection onto each, and the team optimum.
//!
//! Everything here is in metres. [`Region`] is a closed convex set of the floor
//! (disc, ellipse of any orientation, axis-aligned box, convex polygon).
//! [`Region::project`] is the `P_X` of the rendezvous laws (thesis eq. 2.2), and
//! [`Region::distance`], [`Region::contains`] are built on it. [`team_optimum`] is
//! the point the whole team should meet at, `argmin_x sum_i w_i dist(x, X_i)^2`;
//! [`solve_team_optimum`] gives the same point with the evidence of optimality
//! (objective, gradient norm, iterations).
//!
//! Regions come from topology files, so they may be malformed: [`Region::validate`]
//! says what is wrong. The other methods never panic on a malformed region; they
//! clamp it to the nearest sensible set, as each documents.
//!
//! ```
//! use nalgebra::Point2;
//! use swarm::geometry::{team_optimum, Region};
//!
//! let left = Region::Circle { center: Point2::new(-2.0, 0.0), radius: 1.0 };
//! let right = Region::Circle { center: Point2::new(2.0, 0.0), radius: 1.0 };
//! assert_eq!(left.project(&Point2::new(0.0, 0.0)), Point2::new(-1.0, 0.0));
//! let x = team_optimum(&[left, right], None);
//! assert!((x - Point2::new(0.0, 0.0)).norm() < 1e-12);
//! ```

use nalgebra::{Matrix2, Point2, Vector2};

/// A closed convex region of the floor, in metres.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Region {
    /// A disc.
    Circle {
        /// Centre of the disc.
        center: Point2<f64>,
        /// Radius, positive.
        radius: f64,
    },
    /// An ellipse with semi-axes `a` (along `orientation_rad`) and `b`.
    Ellipse {
        /// Centre of the ellipse.
        center: Point2<f64>,
        /// Semi-axis along the direction `orientation_rad`, positive.
        a: f64,
        /// Semi-axis perpendicular to it, positive; `a < b` is allowed.
        b: f64,
        /// Angle of the `a` axis from the x axis, counter-clockwise.
        orientation_rad: f64,
    },
    /// An axis-aligned box.
    Box {
        /// Lower-left corner.
        min: Point2<f64>,
        /// Upper-right corner.
        max: Point2<f64>,
    },
    /// A convex polygon, vertices counter-clockwise.
    Polygon {
        /// At least three distinct vertices in counter-clockwise order.
        vertices: Vec<Point2<f64>>,
    },
}

/// What is wrong with a [`Region`], from [`Region::validate`]. The messages are the
/// topology checker's: vertices are counted from 1 there, as a file's reader counts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A coordinate, length or angle is NaN or infinite.
    #[error("{what} is not a finite number")]
    NonFinite {
        /// Which number (`"center"`, `"radius"`, `"vertex 2"`, ...).
        what: String,
    },
    /// A radius or semi-axis is zero or negative.
    #[error("{what} must be positive, got {value}")]
    NonPositive {
        /// Which length (`"radius"`, `"a"`, `"b"`).
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A box whose `max` is not above its `min` on some axis (no area, or inside out).
    #[error("box max must be greater than min in both x and y")]
    InvertedBox {
        /// `'x'` or `'y'`.
        axis: char,
    },
    /// A polygon with fewer than three vertices.
    #[error("a polygon needs at least 3 vertices, got {count}")]
    TooFewVertices {
        /// How many it has.
        count: usize,
    },
    /// Two consecutive vertices are the same point (a repeat elsewhere leaves no area
    /// or is not convex).
    #[error("polygon vertices {} and {} are the same point", .first + 1, .second + 1)]
    RepeatedVertex {
        /// Index (from 0) of the first of the pair.
        first: usize,
        /// Index of the next vertex, the same point (0 after the last).
        second: usize,
    },
    /// All vertices lie on one line (up to rounding).
    #[error("the polygon encloses no area (its vertices are on one line)")]
    ZeroArea,
    /// The vertices are clockwise (the polygon would be convex reversed).
    #[error(
        "the polygon's vertices go clockwise: list them counter-clockwise (reverse their order)"
    )]
    Clockwise,
    /// The polygon turns the wrong way at a vertex.
    #[error("the polygon is not convex (at vertex {})", .index + 1)]
    NotConvex {
        /// Index (from 0) of the first vertex turning against the others.
        index: usize,
    },
    /// Every turn goes one way, but the boundary winds round more than once (a star).
    #[error("the polygon is not convex (it winds around more than once)")]
    SelfIntersecting,
}

/// The projection of a point together with `I - DP`, the Hessian of
/// `dist(x, X)^2 / 2` at the point (zero inside, `n n^T` on a flat face, `I` at a
/// corner, `n n^T + kd/(1+kd) t t^T` off a curved boundary of curvature `k`).
#[derive(Debug, Clone, Copy)]
struct Projection {
    point: Point2<f64>,
    hessian: Matrix2<f64>,
}

impl Projection {
    fn inside(p: Point2<f64>) -> Self {
        Projection {
            point: p,
            hessian: Matrix2::zeros(),
        }
    }
}

/// Relative tolerance of a polygon's area: for `validate`, twice the area must exceed
/// this times the squared distance of the furthest vertex from the origin (the area is
/// summed about the origin, and rounds in proportion); for the centroid to be the area
/// centroid, this times the squared size.
const POLYGON_REL_TOL: f64 = 1e-12;

/// A polygon's turn the wrong way at a vertex up to this is taken for rounding (a
/// collinear vertex), not a reflex corner.
const TURN_TOL_RAD: f64 = 1e-9;

impl Region {
    /// The point of the region closest to `p` (`p` itself, bit for bit, when inside).
    ///
    /// Exact up to rounding for every shape. The ellipse uses Eberly's
    /// formulation ("Distance from a point to an ellipse, an ellipsoid, or a
    /// hyperellipsoid") in its own frame, reflected to the first quadrant, with its
    /// root bracketed and found by safeguarded Newton steps: robust for points on
    /// or near the axes, at the centre, and for very flat ellipses. Never NaN for
    /// finite input (differences that overflow are redone at a smaller scale).
    ///
    /// Malformed regions are clamped, not rejected: a negative or NaN radius or
    /// semi-axis counts as zero (a disc shrinks to its centre, an ellipse to a
    /// segment or its centre); a box is the box spanned by its two corners
    /// whatever their order; a polygon with no vertex leaves `p` unchanged, one
    /// with one or two vertices is a point or a segment, and a clockwise polygon
    /// is handled as its counter-clockwise twin.
    pub fn project(&self, p: &Point2<f64>) -> Point2<f64> {
        self.projection(p).point
    }

    /// Euclidean distance from `p` to the region, zero inside.
    pub fn distance(&self, p: &Point2<f64>) -> f64 {
        (p - self.project(p)).norm()
    }

    /// Whether `p` is within `tol` metres of the region (a negative or NaN `tol`
    /// counts as zero, so `contains(p, 0.0)` is membership of the closed set).
    pub fn contains(&self, p: &Point2<f64>, tol: f64) -> bool {
        self.distance(p) <= tol.max(0.0)
    }

    /// A point surely inside: the centre of a disc, ellipse or box, the area
    /// centroid of a polygon (the vertex mean if its area is zero, the origin if it
    /// has no vertex).
    pub fn centroid(&self) -> Point2<f64> {
        match self {
            Region::Circle { center, .. } | Region::Ellipse { center, .. } => *center,
            Region::Box { min, max } => nalgebra::center(min, max),
            Region::Polygon { vertices } => polygon_centroid(vertices),
        }
    }

    /// The tightest axis-aligned box `(min, max)` holding the region (clamped as in
    /// [`Region::project`]; the origin twice for a polygon with no vertex).
    pub fn bounding_box(&self) -> (Point2<f64>, Point2<f64>) {
        match self {
            Region::Circle { center, radius } => {
                let r = Vector2::repeat(radius.max(0.0));
                (center - r, center + r)
            }
            Region::Ellipse {
                center,
                a,
                b,
                orientation_rad,
            } => {
                let (a, b) = (a.max(0.0), b.max(0.0));
                let (s, c) = orientation_rad.sin_cos();
                let half = Vector2::new((a * c).hypot(b * s), (a * s).hypot(b * c));
                (center - half, center + half)
            }
            Region::Box { min, max } => (min.inf(max), min.sup(max)),
            Region::Polygon { vertices } => match vertices.split_first() {
                None => (Point2::origin(), Point2::origin()),
                Some((first, rest)) => rest
                    .iter()
                    .fold((*first, *first), |(lo, hi), v| (lo.inf(v), hi.sup(v))),
            },
        }
    }

    /// Checks that the region is what its variant promises: finite numbers,
    /// positive radius and semi-axes, `min < max` for a box, and for a polygon at
    /// least three vertices, no two consecutive ones the same, non-zero area,
    /// counter-clockwise, convex (collinear vertices are allowed; a turn the wrong way
    /// by up to a nanoradian is taken for rounding) and winding once. This is the
    /// topology checker's rule: what it accepts, the geometry accepts.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let finite_point = |p: &Point2<f64>, what: &str| {
            if p.iter().all(|c| c.is_finite()) {
                Ok(())
            } else {
                Err(GeometryError::NonFinite { what: what.into() })
            }
        };
        let positive = |v: f64, what: &'static str| {
            if !v.is_finite() {
                Err(GeometryError::NonFinite { what: what.into() })
            } else if v <= 0.0 {
                Err(GeometryError::NonPositive { what, value: v })
            } else {
                Ok(())
            }
        };
        match self {
            Region::Circle { center, radius } => {
                finite_point(center, "center")?;
                positive(*radius, "radius")
            }
            Region::Ellipse {
                center,
                a,
                b,
                orientation_rad,
            } => {
                finite_point(center, "center")?;
                positive(*a, "a")?;
                positive(*b, "b")?;
                if orientation_rad.is_finite() {
                    Ok(())
                } else {
                    Err(GeometryError::NonFinite {
                        what: "orientation_rad".into(),
                    })
                }
            }
            Region::Box { min, max } => {
                finite_point(min, "min")?;
                finite_point(max, "max")?;
                if min.x >= max.x {
                    Err(GeometryError::InvertedBox { axis: 'x' })
                } else if min.y >= max.y {
                    Err(GeometryError::InvertedBox { axis: 'y' })
                } else {
                    Ok(())
                }
            }
            Region::Polygon { vertices } => {
                for (i, v) in vertices.iter().enumerate() {
                    finite_point(v, &format!("vertex {i}"))?;
                }
                validate_polygon(vertices)
            }
        }
    }

    /// The projection and the Hessian of `dist^2 / 2` there.
    fn projection(&self, p: &Point2<f64>) -> Projection {
        match self {
            Region::Circle { center, radius } => project_circle(center, radius.max(0.0), p),
            Region::Ellipse {
                center,
                a,
                b,
                orientation_rad,
            } => project_ellipse(center, a.max(0.0), b.max(0.0), *orientation_rad, p),
            Region::Box { min, max } => project_box(&min.inf(max), &min.sup(max), p),
            Region::Polygon { vertices } => project_polygon(vertices, p),
        }
    }
}

fn project_circle(center: &Point2<f64>, radius: f64, p: &Point2<f64>) -> Projection {
    let d = p - center;
    let rho = d.norm();
    if rho <= radius {
        return Projection::inside(*p);
    }
    if !rho.is_finite() && finite(p) && finite(center) {
        // p - center overflowed: redo it at a scale where it cannot (exact, powers of two).
        return rescaled(p, center, |p, c| project_circle(c, radius * TINY, p));
    }
    let n = d / rho;
    let t = Vector2::new(-n.y, n.x);
    // D P = (radius / rho) t t^T for the disc.
    let hessian = n * n.transpose() + t * t.transpose() * (1.0 - radius / rho);
    Projection {
        point: center + n * radius,
        hessian,
    }
}

/// 2^-600: scaling by it is exact and brings any finite difference into range.
const TINY: f64 = f64::from_bits((1023 - 600) << 52);

/// Projects after scaling `p` and the region's anchor down by [`TINY`], then scales
/// back. Only used when a difference of coordinates overflowed, so the region's
/// lengths (scaled by the caller) are negligible or exactly representable.
fn rescaled(
    p: &Point2<f64>,
    anchor: &Point2<f64>,
    f: impl Fn(&Point2<f64>, &Point2<f64>) -> Projection,
) -> Projection {
    let small = f(&(p * TINY), &(anchor * TINY));
    Projection {
        point: small.point / TINY,
        hessian: small.hessian,
    }
}

fn project_box(lo: &Point2<f64>, hi: &Point2<f64>, p: &Point2<f64>) -> Projection {
    // max then min, not f64::clamp, which panics on NaN bounds.
    let q = Point2::new(p.x.max(lo.x).min(hi.x), p.y.max(lo.y).min(hi.y));
    if q == *p {
        return Projection::inside(*p);
    }
    let flag = |moved: bool| if moved { 1.0 } else { 0.0 };
    Projection {
        point: q,
        hessian: Matrix2::new(flag(q.x != p.x), 0.0, 0.0, flag(q.y != p.y)),
    }
}

fn finite(p: &Point2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

fn cross(u: &Vector2<f64>, v: &Vector2<f64>) -> f64 {
    u.x * v.y - u.y * v.x
}

/// Twice the signed area (positive counter-clockwise), taken about the first vertex
/// to keep rounding relative to the polygon's size rather than its position.
fn twice_signed_area(vertices: &[Point2<f64>]) -> f64 {
    let Some(v0) = vertices.first() else {
        return 0.0;
    };
    vertices
        .windows(2)
        .map(|w| cross(&(w[0] - v0), &(w[1] - v0)))
        .sum()
}

fn polygon_centroid(vertices: &[Point2<f64>]) -> Point2<f64> {
    let Some(v0) = vertices.first() else {
        return Point2::origin();
    };
    let mut area2 = 0.0;
    let mut moment = Vector2::zeros();
    for w in vertices.windows(2) {
        let (u, v) = (w[0] - v0, w[1] - v0);
        let c = cross(&u, &v);
        area2 += c;
        moment += (u + v) * c;
    }
    let (lo, hi) = Region::Polygon {
        vertices: vertices.to_vec(),
    }
    .bounding_box();
    let size = (hi - lo).norm();
    if area2.abs() > POLYGON_REL_TOL * size * size {
        v0 + moment / (3.0 * area2)
    } else {
        let sum: Vector2<f64> = vertices.iter().map(|v| v - v0).sum();
        v0 + sum / vertices.len() as f64
    }
}

fn project_polygon(vertices: &[Point2<f64>], p: &Point2<f64>) -> Projection {
    let n = vertices.len();
    if n == 0 {
        return Projection::inside(*p);
    }
    // The orientation decides which side is inside; zero area means the polygon
    // is only its boundary (a segment), so nothing is strictly inside.
    let area2 = twice_signed_area(vertices);
    let orientation = area2.signum();
    let edges = || (0..n).map(move |i| (vertices[i], vertices[(i + 1) % n]));
    if area2 != 0.0 && edges().all(|(a, b)| orientation * cross(&(b - a), &(p - a)) >= 0.0) {
        return Projection::inside(*p);
    }
    let mut best: Option<(f64, Projection)> = None;
    for (a, b) in edges() {
        let e = b - a;
        let len2 = e.norm_squared();
        let t = (p - a).dot(&e) / len2;
        // NaN (a zero-length edge, or overflow) means the edge's first vertex.
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let q = a + e * t;
        let d2 = (p - q).norm_squared();
        if best.as_ref().is_none_or(|(bd, _)| d2 < *bd) {
            let hessian = if t > 0.0 && t < 1.0 {
                let u = e / len2.sqrt();
                let normal = Vector2::new(u.y, -u.x);
                normal * normal.transpose()
            } else {
                Matrix2::identity()
            };
            best = Some((d2, Projection { point: q, hessian }));
        }
    }
    match best {
        Some((d2, proj)) if d2 > 0.0 => proj,
        // On the boundary of a degenerate polygon: p is in the set.
        _ => Projection::inside(*p),
    }
}

fn validate_polygon(v: &[Point2<f64>]) -> Result<(), GeometryError> {
    let n = v.len();
    if n < 3 {
        return Err(GeometryError::TooFewVertices { count: n });
    }
    for i in 0..n {
        if v[i] == v[(i + 1) % n] {
            return Err(GeometryError::RepeatedVertex {
                first: i,
                second: (i + 1) % n,
            });
        }
    }
    let area2: f64 = (0..n)
        .map(|i| v[i].coords.perp(&v[(i + 1) % n].coords))
        .sum();
    let scale: f64 = v
        .iter()
        .map(|p| p.coords.norm_squared())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    if area2.abs() <= POLYGON_REL_TOL * scale {
        return Err(GeometryError::ZeroArea);
    }
    // Each vertex's turn; a convex polygon turns one way only, once around in total
    // (the turns of a closed polygon add up to whole turns, up to rounding).
    let turns: Vec<f64> = (0..n)
        .map(|i| {
            let e1 = v[i] - v[(i + n - 1) % n];
            let e2 = v[(i + 1) % n] - v[i];
            e1.perp(&e2).atan2(e1.dot(&e2))
        })
        .collect();
    let total: f64 = turns.iter().sum();
    let tau = std::f64::consts::TAU;
    let once = |sense: f64| (total - sense * tau).abs() < 1e-6;
    if turns.iter().all(|&t| t >= -TURN_TOL_RAD) && once(1.0) {
        return Ok(());
    }
    if turns.iter().all(|&t| t <= TURN_TOL_RAD) && once(-1.0) {
        return Err(GeometryError::Clockwise);
    }
    let ccw = area2 > 0.0;
    match turns.iter().position(|&t| {
        if ccw {
            t < -TURN_TOL_RAD
        } else {
            t > TURN_TOL_RAD
        }
    }) {
        Some(index) => Err(GeometryError::NotConvex { index }),
        None => Err(GeometryError::SelfIntersecting),
    }
}

fn project_ellipse(
    center: &Point2<f64>,
    a: f64,
    b: f64,
    orientation_rad: f64,
    p: &Point2<f64>,
) -> Projection {
    let d = p - center;
    if !finite(&Point2::from(d)) && finite(p) && finite(center) {
        return rescaled(p, center, |p, c| {
            project_ellipse(c, a * TINY, b * TINY, orientation_rad, p)
        });
    }
    let (s, c) = orientation_rad.sin_cos();
    let to_world = |u: f64, v: f64| Vector2::new(c * u - s * v, s * u + c * v);
    // Coordinates in the ellipse's frame, u along the `a` axis.
    let (u, v) = (c * d.x + s * d.y, -s * d.x + c * d.y);
    if a == 0.0 || b == 0.0 {
        return project_segment_local(center, a, b, u, v, p, &to_world);
    }
    let (ua, vb) = (u / a, v / b);
    if ua * ua + vb * vb <= 1.0 {
        return Projection::inside(*p);
    }
    // Eberly's method wants the longer semi-axis first and the first quadrant.
    let swapped = a < b;
    let (e0, e1, y0, y1) = if swapped { (b, a, v, u) } else { (a, b, u, v) };
    let (x0, x1) = ellipse_closest_first_quadrant(e0, e1, y0.abs(), y1.abs());
    let (x0, x1) = (x0.copysign(y0), x1.copysign(y1));
    let (xu, xv) = if swapped { (x1, x0) } else { (x0, x1) };

    // Outward normal from the gradient of the implicit function; more accurate
    // than p - x when p is very close to the boundary.
    let grad = Vector2::new(xu / (a * a), xv / (b * b));
    let gn = grad.norm();
    let hessian = if gn > 0.0 && gn.is_finite() {
        let n_local = grad / gn;
        let curvature = 1.0 / (a * a * b * b * gn * gn * gn);
        let dist = (Vector2::new(u - xu, v - xv)).norm();
        let kd = curvature * dist;
        let n = to_world(n_local.x, n_local.y);
        let t = Vector2::new(-n.y, n.x);
        let tangential = if kd.is_finite() { kd / (1.0 + kd) } else { 1.0 };
        n * n.transpose() + t * t.transpose() * tangential
    } else {
        Matrix2::identity()
    };
    Projection {
        point: center + to_world(xu, xv),
        hessian,
    }
}

/// An ellipse with a zero semi-axis: the segment along the other one (or the centre).
fn project_segment_local(
    center: &Point2<f64>,
    a: f64,
    b: f64,
    u: f64,
    v: f64,
    p: &Point2<f64>,
    to_world: &impl Fn(f64, f64) -> Vector2<f64>,
) -> Projection {
    let (xu, xv) = (u.max(-a).min(a), v.max(-b).min(b));
    if xu == u && xv == v {
        return Projection::inside(*p);
    }
    // Moving along an axis of positive length is free; the other is clamped.
    let free = |len: f64, coord: f64| len > 0.0 && coord.abs() < len;
    let eu = to_world(1.0, 0.0);
    let ev = to_world(0.0, 1.0);
    let mut hessian = Matrix2::zeros();
    if !free(a, u) {
        hessian += eu * eu.transpose();
    }
    if !free(b, v) {
        hessian += ev * ev.transpose();
    }
    Projection {
        point: center + to_world(xu, xv),
        hessian,
    }
}

/// Closest point of the ellipse `(x0/e0)^2 + (x1/e1)^2 = 1` to `(y0, y1)`, for
/// `e0 >= e1 > 0`, `y0, y1 >= 0` and `(y0, y1)` outside the ellipse.
///
/// Eberly's formulation: the closest point is `(r0 y0 / (s + r0), y1 / (s + 1))`
/// with `r0 = (e0/e1)^2` and `s` the root of
/// `F(s) = (r0 z0/(s + r0))^2 + (z1/(s + 1))^2 - 1`, `z = y / e`. `F` is convex and
/// decreasing on `s > -1` and `F(0) > 0` outside, so the root is positive and
/// bracketed by `[max(0, z1 - 1, r0 z0 - r0), |(r0 z0, z1)| - 1]` (each term alone
/// bounds it). Eberly bisects the bracket; here Newton steps from its left end,
/// which by convexity stay left of the root and converge to it monotonically,
/// take the place of the midpoint when they fall inside the bracket (a handful of
/// steps instead of ~60 halvings), and bisection remains the fallback.
fn ellipse_closest_first_quadrant(e0: f64, e1: f64, y0: f64, y1: f64) -> (f64, f64) {
    if y1 == 0.0 {
        // Outside on the major axis: the vertex (the evolute case is inside).
        return (e0, 0.0);
    }
    if y0 == 0.0 {
        return (0.0, e1);
    }
    let z1 = y1 / e1;
    let ratio = e0 / e1;
    let r0 = ratio * ratio;
    let n0 = ratio * (y0 / e1); // r0 * z0 without overflowing first
    let value_and_slope = |s: f64| {
        let (d0, d1) = (s + r0, s + 1.0);
        let (q0, q1) = (n0 / d0, z1 / d1);
        let (q0, q1) = (q0 * q0, q1 * q1);
        (q0 + q1 - 1.0, -2.0 * (q0 / d0 + q1 / d1))
    };
    let mut lo = (z1 - 1.0).max(n0 - r0).max(0.0);
    let mut hi = n0.hypot(z1) - 1.0;
    let mut s = lo;
    // Halving alone would end within ~2100 steps over the whole double range.
    for _ in 0..2200 {
        let (g, slope) = value_and_slope(s);
        if g > 0.0 {
            lo = s;
        } else if g < 0.0 {
            hi = s;
        } else {
            break;
        }
        let newton = s - g / slope;
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let resolution = 0.5 * f64::EPSILON * (1.0 + next);
        let done = (next - s).abs() <= resolution || hi - lo <= resolution;
        s = next;
        if done {
            break;
        }
    }
    // r0 / (s + r0) <= 1 keeps r0 * y0 from overflowing.
    (y0 * (r0 / (s + r0)), y1 / (s + 1.0))
}

/// The team optimum and the evidence that it is one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamOptimum {
    /// The meeting point.
    pub point: Point2<f64>,
    /// `sum_i w_i dist(point, X_i)^2`, in square metres.
    pub objective: f64,
    /// Norm of the gradient `2 sum_i w_i (point - P_i(point))` there.
    pub gradient_norm: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Whether `gradient_norm <= 2 W S * 1e-13`, with `W` the total weight and `S`
    /// the largest coordinate of the regions' bounding boxes (the fixed-point step
    /// `|x - sum_i w_i P_i(x) / W|` is then at most `1e-13 S`).
    pub converged: bool,
}

/// Relative gradient tolerance of [`TeamOptimum::converged`].
const GRADIENT_REL_TOL: f64 = 1e-13;
/// Cap on Newton iterations; well-posed instances take fewer than 20.
const MAX_ITERATIONS: usize = 200;
/// Rounds of Newton iterations, each but the first after a flat-direction search.
const POLISH_ROUNDS: usize = 4;

/// `argmin_x sum_i w_i dist(x, X_i)^2` (all weights 1 when `weights` is `None`).
///
/// The origin for an empty slice (and when every weight is zero): the objective
/// is then zero everywhere. When the regions share a point the minimum is zero and
/// the result is one point of the intersection, the same on every call. Weights
/// follow [`solve_team_optimum`].
pub fn team_optimum(regions: &[Region], weights: Option<&[f64]>) -> Point2<f64> {
    solve_team_optimum(regions, weights).point
}

/// [`team_optimum`] with its objective, gradient norm and iteration count.
///
/// Weight `i` is `weights[i]`; a missing weight (short slice) counts as 1, extra
/// weights are ignored, and a negative or non-finite weight counts as 0.
///
/// The objective is convex with gradient `2 sum_i w_i (x - P_i(x))` and generalised
/// Hessian `2 sum_i w_i (I - DP_i(x))`, known in closed form from each region's
/// curvature. The solver starts from the weighted mean of the regions' centroids
/// and takes semismooth Newton steps with a backtracking line search, falling back
/// to the fixed-point step `x <- sum_i w_i P_i(x) / W` (gradient descent with the
/// safe step `1/2W`). It goes on until the gradient is exactly zero (inside every
/// region) or no step improves the objective or the gradient any more, then, if
/// the objective is not zero, searches along the Hessian's flattest direction by
/// objective values (see `flat_direction_search`) and resumes, at most 4 times and
/// 200 Newton iterations in all; most instances take 2 to 6.
///
/// Accuracy: the error in the point is about `gradient_norm / mu`, `mu` the
/// objective's curvature at the optimum, and `gradient_norm` ends at rounding
/// level, ~`2W S eps`. That is far below 1e-9 m for metre-scale regions except
/// when two of them are nearly tangent: for a gap `g` the curvature along the
/// common tangent is only ~`2W k g` (`k` the boundaries' curvature), and a rounding
/// of the data by `eps S` already moves the optimum by `eps S / (k g)`, about
/// 1e-9 m for `g` = 1e-6 m, `k` = 1/m, `S` = 5 m. Where regions overlap, the
/// result is in all of them (to rounding), even for overlaps of a nanometre.
///
/// A region with non-finite numbers gives an unspecified result (possibly NaN);
/// call [`Region::validate`] first.
pub fn solve_team_optimum(regions: &[Region], weights: Option<&[f64]>) -> TeamOptimum {
    let terms: Vec<(&Region, f64)> = regions
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let w = weights.and_then(|w| w.get(i)).copied().unwrap_or(1.0);
            (r, if w.is_finite() && w > 0.0 { w } else { 0.0 })
        })
        .filter(|(_, w)| *w > 0.0)
        .collect();
    let total: f64 = terms.iter().map(|(_, w)| w).sum();
    if terms.is_empty() || !(total > 0.0 && total.is_finite()) {
        return TeamOptimum {
            point: Point2::origin(),
            objective: 0.0,
            gradient_norm: 0.0,
            iterations: 0,
            converged: true,
        };
    }
    let scale = terms
        .iter()
        .map(|(r, _)| {
            let (lo, hi) = r.bounding_box();
            lo.coords.amax().max(hi.coords.amax())
        })
        .fold(f64::MIN_POSITIVE, f64::max);
    let tol = 2.0 * total * scale * GRADIENT_REL_TOL;

    let start: Vector2<f64> = terms.iter().map(|(r, w)| r.centroid().coords * *w).sum();
    let mut x = Point2::from(start / total);
    let mut e = evaluate(&terms, &x);
    let mut iterations = 0;
    for _ in 0..POLISH_ROUNDS {
        // Iterate on below `tol` while steps still pay: where regions barely
        // overlap, more steps land inside all of them, where the gradient is 0.
        while iterations < MAX_ITERATIONS && e.gradient != Vector2::zeros() {
            iterations += 1;
            match next_iterate(&terms, total, scale, &x, &e) {
                Some((xn, en)) if xn != x => {
                    x = xn;
                    e = en;
                }
                _ => break,
            }
        }
        if e.objective == 0.0 {
            break;
        }
        match flat_direction_search(&terms, total, scale, &x, &e) {
            Some((xn, en)) => {
                x = xn;
                e = en;
            }
            None => break,
        }
    }
    let gradient_norm = e.gradient.norm();
    TeamOptimum {
        point: x,
        objective: e.objective,
        gradient_norm,
        iterations,
        converged: gradient_norm <= tol,
    }
}

/// Objective, gradient and generalised Hessian of the team objective at a point.
struct Evaluation {
    objective: f64,
    gradient: Vector2<f64>,
    hessian: Matrix2<f64>,
}

fn evaluate(terms: &[(&Region, f64)], x: &Point2<f64>) -> Evaluation {
    let mut e = Evaluation {
        objective: 0.0,
        gradient: Vector2::zeros(),
        hessian: Matrix2::zeros(),
    };
    for (region, w) in terms {
        let proj = region.projection(x);
        let r = x - proj.point;
        e.objective += w * r.norm_squared();
        e.gradient += r * (2.0 * w);
        e.hessian += proj.hessian * (2.0 * w);
    }
    e
}

/// One globalised Newton step from `x`, or `None` when nothing improves on it.
fn next_iterate(
    terms: &[(&Region, f64)],
    total: f64,
    scale: f64,
    x: &Point2<f64>,
    e: &Evaluation,
) -> Option<(Point2<f64>, Evaluation)> {
    let g = &e.gradient;
    let gn = g.norm();
    // Once the objective's decrease is below its rounding, Armijo cannot see it:
    // then accept a step that does not raise the objective beyond rounding and
    // halves the gradient. Each distance d_i is good to a few ulps of `scale`, so
    // the objective to 2 sum_i w_i d_i * 4 eps scale <= 8 eps scale sqrt(W f).
    let slack = 8.0 * f64::EPSILON * (e.objective + scale * (total * e.objective).sqrt());
    let acceptable = |en: &Evaluation, slope: f64| {
        en.objective <= e.objective + 1e-4 * slope
            || (en.objective <= e.objective + slack && en.gradient.norm() <= 0.5 * gn)
    };
    let mut step = newton_direction(&e.hessian, g, total);
    for _ in 0..30 {
        let xn = x + step;
        let en = evaluate(terms, &xn);
        if acceptable(&en, g.dot(&step)) {
            return Some((xn, en));
        }
        step *= 0.5;
    }
    // The fixed-point step never raises the objective (in exact arithmetic).
    let xn = x - g / (2.0 * total);
    let en = evaluate(terms, &xn);
    let improves = en.objective < e.objective
        || (en.objective <= e.objective + slack && en.gradient.norm() < gn);
    improves.then_some((xn, en))
}

/// Eigenvalues and unit eigenvectors of the symmetric part of a 2x2 matrix, the
/// larger first.
fn symmetric_eigen(h: &Matrix2<f64>) -> [(f64, Vector2<f64>); 2] {
    let (p, q, r) = (h[(0, 0)], 0.5 * (h[(0, 1)] + h[(1, 0)]), h[(1, 1)]);
    let phi = 0.5 * (2.0 * q).atan2(p - r);
    let (s, c) = phi.sin_cos();
    // Rayleigh quotients rather than the closed form: no cancellation for the small one.
    let rayleigh = |v: Vector2<f64>| (p * v.x * v.x + 2.0 * q * v.x * v.y + r * v.y * v.y, v);
    [rayleigh(Vector2::new(c, s)), rayleigh(Vector2::new(-s, c))]
}

/// `-H^+ g` on the well-conditioned eigen-directions of the 2x2 PSD `H`, and the
/// safe gradient step `-g / 2W` on the others (where `H` is singular, the
/// objective is locally flat or kinked and the Newton model says nothing).
fn newton_direction(h: &Matrix2<f64>, g: &Vector2<f64>, total: f64) -> Vector2<f64> {
    let cutoff = 2.0 * total * 1e-12;
    symmetric_eigen(h)
        .iter()
        .map(|(lambda, v)| {
            let lambda = if *lambda > cutoff {
                *lambda
            } else {
                2.0 * total
            };
            v * (-v.dot(g) / lambda)
        })
        .sum()
}

/// When the gradient is lost in rounding but the objective is not zero, a search
/// along the flattest direction of the Hessian by objective values alone.
///
/// This is the case of regions that barely overlap: from just outside the tip of
/// their thin lens of intersection the residuals `x - P_i(x)` nearly cancel, so the
/// gradient (of order `d theta`, `theta` the angle at the tip) drowns in the
/// rounding of the projections, while the objective (of order `d^2`) is still
/// exact to many digits and falls to zero inside the lens. Steps double from
/// `1e-12 scale` along both senses of the direction; the first that lowers the
/// objective beyond rounding is kept and pushed on while it keeps doing so.
fn flat_direction_search(
    terms: &[(&Region, f64)],
    total: f64,
    scale: f64,
    x: &Point2<f64>,
    e: &Evaluation,
) -> Option<(Point2<f64>, Evaluation)> {
    let slack = 8.0 * f64::EPSILON * (e.objective + scale * (total * e.objective).sqrt());
    let [_, (_, flat)] = symmetric_eigen(&e.hessian);
    for dir in [flat, -flat] {
        let mut best: Option<(Point2<f64>, Evaluation)> = None;
        let mut h = 1e-12 * scale;
        // 2^50 * 1e-12 > 1000: well past any region of the problem.
        for _ in 0..50 {
            let xn = x + dir * h;
            let en = evaluate(terms, &xn);
            let f_best = best.as_ref().map_or(e.objective, |(_, b)| b.objective);
            if en.objective < f_best - slack {
                let done = en.objective == 0.0;
                best = Some((xn, en));
                if done {
                    break;
                }
            } else if best.is_some() {
                break;
            }
            h *= 2.0;
        }
        if best.is_some() {
            return best;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, FRAC_PI_6, PI};

    fn pt(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    fn circle(x: f64, y: f64, radius: f64) -> Region {
        Region::Circle {
            center: pt(x, y),
            radius,
        }
    }

    fn ellipse(x: f64, y: f64, a: f64, b: f64, orientation_rad: f64) -> Region {
        Region::Ellipse {
            center: pt(x, y),
            a,
            b,
            orientation_rad,
        }
    }

    fn close(p: Point2<f64>, q: Point2<f64>, tol: f64) -> bool {
        (p - q).norm() <= tol
    }

    /// A point of the ellipse at parameter `t` and the point `d` out along its
    /// normal: the projection of the latter is the former, whatever the solver.
    fn ellipse_point_and_offset(region: &Region, t: f64, d: f64) -> (Point2<f64>, Point2<f64>) {
        let Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } = region
        else {
            unreachable!()
        };
        let (s, c) = orientation_rad.sin_cos();
        let rot = |u: f64, v: f64| Vector2::new(c * u - s * v, s * u + c * v);
        let (u, v) = (a * t.cos(), b * t.sin());
        let n = Vector2::new(u / (a * a), v / (b * b)).normalize();
        let on = center + rot(u, v);
        (on, on + rot(n.x, n.y) * d)
    }

    // Thesis figure 2.2 (a): a robot outside its disc goes to the disc's rim along
    // the line to the centre; (b): inside, it stays put.
    #[test]
    fn circle_outside_projects_along_the_radius() {
        let c = circle(1.0, 2.0, 0.5);
        assert!(close(c.project(&pt(4.0, 6.0)), pt(1.3, 2.4), 1e-15));
        assert!(close(c.project(&pt(1.0, -3.0)), pt(1.0, 1.5), 1e-15));
        assert!((c.distance(&pt(4.0, 6.0)) - 4.5).abs() < 1e-14);
    }

    #[test]
    fn circle_inside_boundary_and_centre_are_fixed() {
        let c = circle(1.0, 2.0, 0.5);
        for p in [pt(1.1, 2.2), pt(1.5, 2.0), pt(1.0, 2.0)] {
            assert_eq!(c.project(&p), p);
            assert_eq!(c.distance(&p), 0.0);
        }
    }

    // Thesis figure 2.3 (a): outside an ellipse, the foot of the normal; (b) inside, itself.
    #[test]
    fn ellipse_outside_on_the_axes() {
        let e = ellipse(0.0, 0.0, 2.0, 1.0, 0.0);
        assert_eq!(e.project(&pt(4.0, 0.0)), pt(2.0, 0.0));
        assert_eq!(e.project(&pt(-4.0, 0.0)), pt(-2.0, 0.0));
        assert_eq!(e.project(&pt(0.0, 3.0)), pt(0.0, 1.0));
        assert_eq!(e.project(&pt(0.0, -3.0)), pt(0.0, -1.0));
        // Just off the axis, still the vertex to rounding.
        assert!(close(e.project(&pt(4.0, 1e-300)), pt(2.0, 0.0), 1e-15));
        assert!(close(e.project(&pt(-1e-300, 3.0)), pt(0.0, 1.0), 1e-15));
    }

    #[test]
    fn ellipse_outside_is_the_foot_of_the_normal() {
        for (region, t, d) in [
            (ellipse(0.0, 0.0, 2.0, 1.0, 0.0), 0.7, 1.5),
            (ellipse(1.0, -2.0, 3.0, 0.5, FRAC_PI_6), 2.0, 0.3),
            (ellipse(-1.0, 4.0, 0.4, 2.5, -1.2), -2.5, 4.0),
            (ellipse(0.5, 0.5, 5.0, 0.1, 2.0), 1.55, 0.02),
            (ellipse(0.5, 0.5, 5.0, 0.1, 2.0), 0.05, 10.0),
            (ellipse(0.0, 0.0, 1.0, 1.0 / 50.0, FRAC_PI_3), 3.0, 1e-9),
        ] {
            let (on, off) = ellipse_point_and_offset(&region, t, d);
            let got = region.project(&off);
            assert!(close(got, on, 1e-12), "{region:?} t={t}: {got} vs {on}");
            assert!((region.distance(&off) - d).abs() < 1e-12);
        }
    }

    #[test]
    fn ellipse_inside_on_axis_and_centre_are_fixed() {
        let e = ellipse(3.0, -1.0, 2.0, 1.0, 0.4);
        let (on, _) = ellipse_point_and_offset(&e, 1.0, 0.0);
        for p in [
            pt(3.0, -1.0),
            pt(3.3, -0.8),
            // On the major axis, inside, inside the evolute.
            pt(3.0 + 1.9 * 0.4f64.cos(), -1.0 + 1.9 * 0.4f64.sin()),
            on,
        ] {
            assert_eq!(e.project(&p), p);
        }
    }

    #[test]
    fn very_flat_ellipse() {
        let b = 1e-6;
        let e = ellipse(0.0, 0.0, 1.0, b, 0.0);
        assert_eq!(e.project(&pt(2.0, 0.0)), pt(1.0, 0.0));
        // Above the middle: nearly straight down onto the rim (the normal tilts by
        // b^2 x / y ~ 3e-7, which a vertical drop would get wrong).
        let (on, off) = ellipse_point_and_offset(&e, 0.3f64.acos(), 1.0);
        let got = e.project(&off);
        assert!(close(got, on, 1e-12), "{got} vs {on}");
        assert!((got.x - 0.3).abs() < 1e-9);
        // Beyond the tip, slightly off the axis.
        let got = e.project(&pt(1.5, 1e-7));
        assert!(close(got, pt(1.0, 0.0), 1e-9), "{got}");
        assert!(got.x <= 1.0 && got.x.is_finite() && got.y.is_finite());
        let flat = ellipse(2.0, 1.0, 1e-4, 10.0, 1.0);
        for (t, d) in [(0.0, 1.0), (0.3, 0.5), (FRAC_PI_2, 3.0), (1.5, 1e-3)] {
            let (on, off) = ellipse_point_and_offset(&flat, t, d);
            assert!(close(flat.project(&off), on, 1e-11), "t={t}");
        }
    }

    #[test]
    fn round_ellipse_is_the_circle() {
        let e = ellipse(1.0, 1.0, 2.0, 2.0, 0.7);
        let c = circle(1.0, 1.0, 2.0);
        for p in [
            pt(5.0, 1.0),
            pt(1.0, -7.0),
            pt(-3.0, 4.0),
            pt(1.0, 3.0 + 1e-12),
        ] {
            assert!(close(e.project(&p), c.project(&p), 1e-14), "{p}");
        }
    }

    #[test]
    fn a_shorter_than_b_equals_the_quarter_turned_ellipse() {
        let tall = ellipse(0.0, 0.0, 1.0, 3.0, 0.3);
        let wide = ellipse(0.0, 0.0, 3.0, 1.0, 0.3 + FRAC_PI_2);
        for p in [pt(4.0, 1.0), pt(-0.2, 5.0), pt(2.0, -2.0)] {
            assert!(close(tall.project(&p), wide.project(&p), 1e-13), "{p}");
        }
    }

    #[test]
    fn huge_and_tiny_inputs_stay_finite() {
        let regions = [
            circle(-1e308, 0.0, 1.0),
            ellipse(-1e308, 1e308, 3.0, 0.01, 1.0),
            ellipse(0.0, 0.0, 1e-200, 1e-201, 1.0),
            Region::Box {
                min: pt(-1e308, -1.0),
                max: pt(1.0, 1.0),
            },
            Region::Polygon {
                vertices: vec![pt(-1e308, 0.0), pt(1e308, 0.0), pt(0.0, 1e308)],
            },
        ];
        for r in &regions {
            for p in [
                pt(1e308, -1e308),
                pt(0.0, 0.0),
                pt(1e-300, 0.0),
                pt(3.0, 1e-310),
            ] {
                let q = r.project(&p);
                assert!(finite(&q), "{r:?} {p} -> {q}");
            }
        }
    }

    #[test]
    fn box_clamps_each_coordinate() {
        let b = Region::Box {
            min: pt(-1.0, 0.0),
            max: pt(2.0, 1.0),
        };
        assert_eq!(b.project(&pt(0.5, 0.5)), pt(0.5, 0.5));
        assert_eq!(b.project(&pt(5.0, 0.5)), pt(2.0, 0.5));
        assert_eq!(b.project(&pt(-3.0, -3.0)), pt(-1.0, 0.0));
        // Corners given in the wrong order span the same box.
        let swapped = Region::Box {
            min: pt(2.0, 1.0),
            max: pt(-1.0, 0.0),
        };
        assert_eq!(swapped.project(&pt(5.0, 0.5)), pt(2.0, 0.5));
        assert!(swapped.validate().is_err());
    }

    #[test]
    fn polygon_projects_onto_edges_and_vertices() {
        let tri = Region::Polygon {
            vertices: vec![pt(0.0, 0.0), pt(4.0, 0.0), pt(0.0, 3.0)],
        };
        assert_eq!(tri.project(&pt(1.0, 1.0)), pt(1.0, 1.0));
        assert_eq!(tri.project(&pt(2.0, 0.0)), pt(2.0, 0.0));
        assert!(close(tri.project(&pt(1.0, -2.0)), pt(1.0, 0.0), 1e-15));
        assert!(close(tri.project(&pt(6.0, -1.0)), pt(4.0, 0.0), 1e-15));
        // Off the hypotenuse 3x + 4y = 12, along its normal (3, 4)/5.
        let foot = pt(2.0, 1.5);
        let got = tri.project(&(foot + Vector2::new(3.0, 4.0) * 0.2));
        assert!(close(got, foot, 1e-14), "{got}");
        // Clockwise input is handled as the same set.
        let cw = Region::Polygon {
            vertices: vec![pt(0.0, 0.0), pt(0.0, 3.0), pt(4.0, 0.0)],
        };
        assert_eq!(cw.project(&pt(1.0, 1.0)), pt(1.0, 1.0));
        assert!(close(cw.project(&pt(1.0, -2.0)), pt(1.0, 0.0), 1e-15));
        // Degenerate polygons are what is left: a segment, a point, nothing.
        let seg = Region::Polygon {
            vertices: vec![pt(0.0, 0.0), pt(2.0, 0.0)],
        };
        assert_eq!(seg.project(&pt(1.0, 1.0)), pt(1.0, 0.0));
        assert_eq!(seg.project(&pt(1.0, 0.0)), pt(1.0, 0.0));
        let one = Region::Polygon {
            vertices: vec![pt(1.0, 1.0)],
        };
        assert_eq!(one.project(&pt(5.0, 5.0)), pt(1.0, 1.0));
        let none = Region::Polygon { vertices: vec![] };
        assert_eq!(none.project(&pt(5.0, 5.0)), pt(5.0, 5.0));
    }

    #[test]
    fn contains_uses_the_tolerance_in_metres() {
        let c = circle(0.0, 0.0, 1.0);
        assert!(c.contains(&pt(1.0, 0.0), 0.0));
        assert!(!c.contains(&pt(1.1, 0.0), 0.05));
        assert!(c.contains(&pt(1.1, 0.0), 0.11));
        assert!(!c.contains(&pt(1.1, 0.0), f64::NAN));
    }

    #[test]
    fn centroid_is_inside_and_bounding_box_is_tight() {
        let e = ellipse(1.0, 2.0, 3.0, 1.0, FRAC_PI_2);
        let (lo, hi) = e.bounding_box();
        assert!(close(lo, pt(0.0, -1.0), 1e-15) && close(hi, pt(2.0, 5.0), 1e-15));
        let e = ellipse(0.0, 0.0, 2.0, 1.0, PI / 4.0);
        let (lo, hi) = e.bounding_box();
        let half = (2.5f64).sqrt();
        assert!(close(lo, pt(-half, -half), 1e-15) && close(hi, pt(half, half), 1e-15));
        let poly = Region::Polygon {
            vertices: vec![pt(0.0, 0.0), pt(3.0, 0.0), pt(3.0, 1.0), pt(0.0, 1.0)],
        };
        assert!(close(poly.centroid(), pt(1.5, 0.5), 1e-15));
        assert_eq!(poly.bounding_box(), (pt(0.0, 0.0), pt(3.0, 1.0)));
        let tri = Region::Polygon {
            vertices: vec![pt(0.0, 0.0), pt(3.0, 0.0), pt(0.0, 3.0)],
        };
        assert!(close(tri.centroid(), pt(1.0, 1.0), 1e-15));
        for r in [e, poly, tri, circle(1.0, 1.0, 0.1)] {
            assert!(r.contains(&r.centroid(), 0.0));
        }
    }

    #[test]
    fn validate_names_each_defect() {
        use GeometryError as E;
        let poly = |v: &[(f64, f64)]| Region::Polygon {
            vertices: v.iter().map(|&(x, y)| pt(x, y)).collect(),
        };
        let ok: [Region; 6] = [
            circle(0.0, 0.0, 1.0),
            ellipse(0.0, 0.0, 1.0, 2.0, 7.0),
            Region::Box {
                min: pt(0.0, 0.0),
                max: pt(1e-9, 1.0),
            },
            poly(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]),
            // A collinear vertex is still a convex polygon.
            poly(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (0.0, 1.0)]),
            // So is one a tenth of a nanometre off the line (a turn of -4e-10 rad).
            poly(&[(0.0, 0.0), (0.5, 1e-10), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]),
        ];
        for r in &ok {
            assert_eq!(r.validate(), Ok(()), "{r:?}");
        }
        let cases: Vec<(Region, E)> = vec![
            (
                circle(f64::NAN, 0.0, 1.0),
                E::NonFinite {
                    what: "center".into(),
                },
            ),
            (
                circle(0.0, 0.0, 0.0),
                E::NonPositive {
                    what: "radius",
                    value: 0.0,
                },
            ),
            (
                ellipse(0.0, 0.0, 1.0, -2.0, 0.0),
                E::NonPositive {
                    what: "b",
                    value: -2.0,
                },
            ),
            (
                ellipse(0.0, 0.0, 1.0, 2.0, f64::INFINITY),
                E::NonFinite {
                    what: "orientation_rad".into(),
                },
            ),
            (
                Region::Box {
                    min: pt(0.0, 2.0),
                    max: pt(1.0, 1.0),
                },
                E::InvertedBox { axis: 'y' },
            ),
            (
                // A box of no area is refused too.
                Region::Box {
                    min: pt(0.0, 0.0),
                    max: pt(0.0, 1.0),
                },
                E::InvertedBox { axis: 'x' },
            ),
            (
                poly(&[(0.0, 0.0), (1.0, 0.0)]),
                E::TooFewVertices { count: 2 },
            ),
            (
                poly(&[(0.0, 0.0), (1.0, 0.0), (f64::NAN, 1.0)]),
                E::NonFinite {
                    what: "vertex 2".into(),
                },
            ),
            (
                poly(&[(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 1.0)]),
                E::RepeatedVertex {
                    first: 1,
                    second: 2,
                },
            ),
            (
                poly(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, 0.0)]),
                E::RepeatedVertex {
                    first: 3,
                    second: 0,
                },
            ),
            // A vertex repeated further on leaves no area, or is not convex.
            (
                poly(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 0.0)]),
                E::ZeroArea,
            ),
            (poly(&[(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]), E::ZeroArea),
            (poly(&[(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)]), E::Clockwise),
            (
                poly(&[(0.0, 0.0), (2.0, 0.0), (1.0, 0.5), (2.0, 2.0), (0.0, 2.0)]),
                E::NotConvex { index: 2 },
            ),
            (
                // A pentagram: every turn is a left turn, but it winds twice.
                poly(
                    &(0..5)
                        .map(|k| {
                            let t = f64::from(2 * k) * 2.0 * PI / 5.0;
                            (t.cos(), t.sin())
                        })
                        .collect::<Vec<_>>(),
                ),
                E::SelfIntersecting,
            ),
        ];
        for (r, e) in cases {
            assert_eq!(r.validate(), Err(e), "{r:?}");
        }
    }

    /// The topology checker shows these as they are, vertices counted from 1.
    #[test]
    fn validate_speaks_as_the_topology_checker() {
        let words = [
            (
                GeometryError::RepeatedVertex {
                    first: 3,
                    second: 0,
                },
                "polygon vertices 4 and 1 are the same point",
            ),
            (
                GeometryError::NotConvex { index: 2 },
                "the polygon is not convex (at vertex 3)",
            ),
            (
                GeometryError::InvertedBox { axis: 'y' },
                "box max must be greater than min in both x and y",
            ),
        ];
        for (e, text) in words {
            assert_eq!(e.to_string(), text);
        }
    }

    #[test]
    fn optimum_of_nothing_is_the_origin() {
        assert_eq!(team_optimum(&[], None), Point2::origin());
        let c = [circle(3.0, 3.0, 1.0)];
        assert_eq!(team_optimum(&c, Some(&[0.0])), Point2::origin());
        assert_eq!(team_optimum(&c, Some(&[f64::NAN])), Point2::origin());
    }

    #[test]
    fn optimum_of_two_discs_is_weighted_between_them() {
        let discs = [circle(-3.0, 0.0, 1.0), circle(3.0, 0.0, 1.0)];
        // minimise w1 (x + 2)^2 + w2 (x - 2)^2 on the axis: x = 2 (w2 - w1) / (w1 + w2).
        for (w, x) in [([1.0, 1.0], 0.0), ([1.0, 3.0], 1.0), ([3.0, 1.0], -1.0)] {
            let sol = solve_team_optimum(&discs, Some(&w));
            assert!(close(sol.point, pt(x, 0.0), 1e-12), "{w:?}: {sol:?}");
            assert!(sol.converged);
        }
        // A short weight slice: the missing weight is 1.
        assert!(close(
            team_optimum(&discs, Some(&[3.0])),
            pt(-1.0, 0.0),
            1e-12
        ));
    }

    #[test]
    fn optimum_of_three_symmetric_regions_is_the_centre() {
        let regions: Vec<Region> = (0..3)
            .map(|k| {
                let t = f64::from(k) * 2.0 * PI / 3.0;
                ellipse(4.0 * t.cos(), 4.0 * t.sin(), 2.0, 0.5, t + 0.3)
            })
            .collect();
        let sol = solve_team_optimum(&regions, None);
        assert!(close(sol.point, pt(0.0, 0.0), 1e-12), "{sol:?}");
        assert!(sol.converged && sol.iterations < 30);
    }

    #[test]
    fn optimum_of_overlapping_regions_is_in_all_of_them() {
        let regions = [
            circle(0.0, 0.0, 1.0),
            ellipse(1.5, 0.0, 1.0, 0.2, 0.0),
            Region::Box {
                min: pt(0.9, -1.0),
                max: pt(3.0, 1.0),
            },
        ];
        let sol = solve_team_optimum(&regions, None);
        assert_eq!(sol.objective, 0.0, "{sol:?}");
        for r in &regions {
            assert!(r.contains(&sol.point, 0.0));
        }
        // And the same point every time.
        assert_eq!(team_optimum(&regions, None), sol.point);
    }

    #[test]
    fn optimum_of_exactly_tangent_regions_is_the_touching_point() {
        // A disc resting on an ellipse at parameter t. The objective grows only like
        // the fourth power of the offset along the tangent, and a rounding of the
        // data by eps (overlap or gap of 1e-16) moves the touching point by
        // ~sqrt(1e-16): the result is in both regions to rounding, and within 1e-6
        // of the touching point.
        for t in [0.3f64, 1.1, 2.0, 4.0] {
            let e = ellipse(0.0, 0.0, 2.0, 1.0, 0.0);
            let (z, centre) = ellipse_point_and_offset(&e, t, 0.5);
            let c = circle(centre.x, centre.y, 0.5);
            let sol = solve_team_optimum(&[e.clone(), c.clone()], Some(&[1.0, 3.0]));
            assert!(e.distance(&sol.point) < 1e-14 && c.distance(&sol.point) < 1e-14);
            assert!(close(sol.point, z, 1e-6), "t={t}: {sol:?} vs {z}");
        }
    }

    #[test]
    fn optimum_of_nearly_tangent_discs() {
        // Separated by a 1 µm gap: the optimum is the middle of the gap, where the
        // objective's curvature across the line of centres is only ~1e-6.
        let gap = 1e-6;
        let discs = [
            circle(-1.0 - gap / 2.0, 0.3, 1.0),
            circle(1.0 + gap / 2.0, 0.3, 1.0),
        ];
        let sol = solve_team_optimum(&discs, None);
        assert!(close(sol.point, pt(0.0, 0.3), 1e-9), "{sol:?}");
        // Overlapping by 1 nm: any point of the thin lens is optimal.
        let discs = [
            circle(-1.0 + 5e-10, 0.3, 1.0),
            circle(1.0 - 5e-10, 0.3, 1.0),
        ];
        let sol = solve_team_optimum(&discs, None);
        assert!(sol.objective <= 1e-24, "{sol:?}");
        for d in &discs {
            assert!(d.distance(&sol.point) <= 1e-12);
        }
    }
}
