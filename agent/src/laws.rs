//! The four control laws of the rendezvous thesis (the robot's "Client").
//!
//! Each law is a plain function of [`LawInputs`]: the robot's own position
//! estimate, its in-neighbours' positions, the non-neighbours it sees, its
//! region, its zone offset and the run's [`Algorithm`]. It returns the
//! single-integrator velocity command `u` (m/s); [`crate::drive`] turns `u` into
//! wheel speeds. [`control`] picks the law named by `Algorithm::law`.
//!
//! Everything is in SI units. The potential gradients of law (3.2) are therefore
//! evaluated in metres: their relative weights (which decide the sign of their
//! sum) are those of the thesis' formulas with lengths in metres.
//!
//! Bad input is clamped, never a panic: a peer with a non-finite position is
//! ignored (a corrupt or lost message), and a non-finite own position or
//! offset gives a zero command (stand still rather than drive on garbage).

use nalgebra::{Point2, Vector2};
use swarm::geometry::Region;
use swarm::topology::{Algorithm, Law, ZoneOffset};

/// Another robot as this robot's law sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peer {
    /// The peer's robot id (breaks the tie when two robots coincide).
    pub id: u32,
    /// The peer's position (its own published estimate).
    pub position: Point2<f64>,
    /// The peer's zone offset `h_j`; read only by [`ZoneOffset::OffsetPoints`].
    pub offset: Vector2<f64>,
}

/// Everything a law reads.
#[derive(Debug, Clone, Copy)]
pub struct LawInputs<'a> {
    /// This robot's id.
    pub id: u32,
    /// This robot's position estimate `x_i`.
    pub position: Point2<f64>,
    /// This robot's zone offset `h_i` (law 3.1; ignored by the others).
    pub offset: Vector2<f64>,
    /// This robot's region `X_i`.
    pub region: &'a Region,
    /// The in-neighbours `N_i`.
    pub neighbours: &'a [Peer],
    /// Robots that are not in-neighbours but whose positions this robot knows
    /// (law 3.2 only; those farther than the vision radius are ignored by the
    /// law, so all known positions may be passed). Must not repeat a
    /// neighbour: it would be counted twice.
    pub others: &'a [Peer],
    /// The run's algorithm and its parameters.
    pub algorithm: &'a Algorithm,
}

/// The command of the law `inputs.algorithm.law`.
pub fn control(inputs: &LawInputs<'_>) -> Vector2<f64> {
    match inputs.algorithm.law {
        Law::Principal => principal(inputs),
        Law::Scaled => scaled(inputs),
        Law::ZoneOffset => zone_offset(inputs),
        Law::Avoidance => avoidance(inputs),
        // Seed 000's laws give a goal point, not a velocity: `formation` runs them.
        Law::LineExisting
        | Law::LineModified
        | Law::LineLeastSquares
        | Law::CircleExisting
        | Law::CircleModified
        | Law::CircleMerge
        | Law::CircleLimitedRange => Vector2::zeros(),
    }
}

/// (2.1) `u = alpha sum_j sgn(x_j - x_i) + (P(x_i) - x_i)`.
///
/// `beta_per_s` is ignored: this law's projection weight is 1.
pub fn principal(inputs: &LawInputs<'_>) -> Vector2<f64> {
    consensus(inputs, Vector2::zeros(), 1.0, ZoneOffset::AsPrinted)
}

/// (2.11) `u = alpha sum_j sgn(x_j - x_i) + beta (P(x_i) - x_i)`.
pub fn scaled(inputs: &LawInputs<'_>) -> Vector2<f64> {
    consensus(
        inputs,
        Vector2::zeros(),
        inputs.algorithm.beta_per_s,
        ZoneOffset::AsPrinted,
    )
}

/// (3.1) law (2.11) with every `x_i` replaced by `x_i + h_i`, the neighbours'
/// positions read as `Algorithm::zone_offset` says.
///
/// Eq. (3.1) prints `sgn(x_j - (x_i + h_i))` ([`ZoneOffset::AsPrinted`]): the
/// robot's offset point is drawn to its neighbours' *raw* positions. For two robots
/// with `h_1 != -h_2` the signum terms then never balance, and over an undirected
/// graph they no longer cancel in the team sum, so the team mean is not driven to
/// the optimum. Replacing `x_j` by `x_j + h_j` ([`ZoneOffset::OffsetPoints`]) makes
/// the offset points `z_i = x_i + h_i` run exactly law (2.11): they meet at the
/// optimum and the robots hold the formation `-h_i` around it (centred on it when
/// the offsets sum to zero, which is what the thesis says the method achieves).
///
/// The default is the formula as printed, because the project reproduces the
/// thesis; `OffsetPoints` is the self-consistent alternative.
pub fn zone_offset(inputs: &LawInputs<'_>) -> Vector2<f64> {
    consensus(
        inputs,
        inputs.offset,
        inputs.algorithm.beta_per_s,
        inputs.algorithm.zone_offset,
    )
}

/// The shared body of (2.1), (2.11) and (3.1): `h` is the own offset (zero for
/// the first two, which read the neighbours as printed whatever the algorithm's
/// `zone_offset`).
fn consensus(
    inputs: &LawInputs<'_>,
    h: Vector2<f64>,
    beta: f64,
    reading: ZoneOffset,
) -> Vector2<f64> {
    let me = inputs.position + h;
    if !finite_point(&me) {
        return Vector2::zeros();
    }
    let layer = inputs.algorithm.boundary_layer_m;
    let mut pull = Vector2::zeros();
    for peer in inputs
        .neighbours
        .iter()
        .filter(|p| finite_point(&p.position))
    {
        let there = match reading {
            ZoneOffset::AsPrinted => peer.position,
            ZoneOffset::OffsetPoints if peer.offset.iter().all(|c| c.is_finite()) => {
                peer.position + peer.offset
            }
            ZoneOffset::OffsetPoints => continue,
        };
        pull += signum(&(there - me), layer);
    }
    inputs.algorithm.alpha_m_s * pull + beta * projection_term(inputs.region, &me)
}

/// (3.2) `u = -alpha sgn(sum_j dV_ij/dx_i) + beta (P(x_i) - x_i)`, summed over
/// the in-neighbours (potential `V^2`, [`neighbour_gradient`]) and the other
/// robots this robot knows of (potential `V^1`, [`non_neighbour_gradient`],
/// zero beyond the vision radius).
///
/// With a boundary layer `w`, `sgn` becomes `clamp(g / w, -1, 1)` of the
/// gradient sum `g` as for the other laws; note that `g` is not a length
/// (the neighbour term is in 1/m), so `w` is compared with it as a number.
///
/// The avoidance term is `alpha` per coordinate however close the other robot
/// is, so it opposes the pull `beta |P(x) - x|` by at most `sqrt(2) alpha`: a
/// robot farther than `sqrt(2) alpha / beta` from its region is not held back
/// by anyone, and the sign of `g` is the repulsion's only while it outweighs
/// every other term (README, "When law 3.2 keeps robots apart").
pub fn avoidance(inputs: &LawInputs<'_>) -> Vector2<f64> {
    let me = inputs.position;
    if !finite_point(&me) {
        return Vector2::zeros();
    }
    let a = inputs.algorithm;
    let (d, r) = (a.safe_distance_m, a.vision_radius_m);
    let mut gradient = Vector2::zeros();
    for peer in inputs
        .neighbours
        .iter()
        .filter(|p| finite_point(&p.position))
    {
        gradient += neighbour_gradient(&separation(inputs.id, &me, peer), d, r);
    }
    for peer in inputs.others.iter().filter(|p| finite_point(&p.position)) {
        gradient += non_neighbour_gradient(&separation(inputs.id, &me, peer), d, r);
    }
    -a.alpha_m_s * signum(&gradient, a.boundary_layer_m)
        + a.beta_per_s * projection_term(inputs.region, &me)
}

/// Below this distance (m) two robots count as coincident: `e / |e|` has no
/// direction and [`separation`] picks one.
pub const COINCIDENT_M: f64 = 1e-9;

/// `e = x_i - x_j`, except that coincident robots get a deterministic
/// separation of length [`COINCIDENT_M`]: along +x for the lower id, -x for the
/// higher one, so that each pushes the other away in opposite directions.
/// (Equal ids, a configuration error, both go +x.)
pub fn separation(own_id: u32, own: &Point2<f64>, peer: &Peer) -> Vector2<f64> {
    let e = own - peer.position;
    if e.norm() >= COINCIDENT_M {
        e
    } else if own_id <= peer.id {
        Vector2::new(COINCIDENT_M, 0.0)
    } else {
        Vector2::new(-COINCIDENT_M, 0.0)
    }
}

/// Fraction of the band `R - d` below which `|s - R|` is clamped in the
/// neighbour gradient (see [`neighbour_gradient`]).
pub const NEIGHBOUR_CLAMP_FRACTION: f64 = 0.05;

/// Smallest clamp of `|s - R|` (m), for a degenerate band `R <= d`.
const NEIGHBOUR_CLAMP_MIN_M: f64 = 1e-3;

/// `dV^2_ij/dx_i` of a neighbour at separation `e = x_i - x_j` (`s = |e|`),
/// with safe distance `d` and vision radius `r`:
///
/// - `s > d`: `e/s (s - d) / (s - R)^2`, an attraction that grows without
///   bound as `s -> R` (the swarm holds its neighbours inside `R`). The pole is
///   clamped: the denominator is `max(R - s, eps)^2` with
///   `eps = max(NEIGHBOUR_CLAMP_FRACTION (R - d), 1 mm)`, so the term is finite,
///   keeps growing with `s` up to `R - eps`, and beyond it (a neighbour out of
///   sight) grows only linearly instead of fading as `(s - R)^-1` would: a
///   lost neighbour pulls hardest, not least.
/// - `s <= d`: `20 e/s (s - d)/s`, a repulsion that grows without bound as
///   `s -> 0` (the thesis' `20 (x_i - x_j)/|x_i - x_j| * (|x_i - x_j| - d)/|x_i - x_j|`).
pub fn neighbour_gradient(e: &Vector2<f64>, d: f64, r: f64) -> Vector2<f64> {
    let s = e.norm();
    if !(s.is_finite() && s > 0.0 && d.is_finite() && r.is_finite()) {
        return Vector2::zeros();
    }
    let unit = e / s;
    if s > d {
        let eps = (NEIGHBOUR_CLAMP_FRACTION * (r - d)).max(NEIGHBOUR_CLAMP_MIN_M);
        let gap = (r - s).max(eps);
        unit * ((s - d) / (gap * gap))
    } else {
        repulsion(&unit, s, d)
    }
}

/// `dV^1_ij/dx_i` of a non-neighbour at separation `e = x_i - x_j` (`s = |e|`):
///
/// - `s > R`: 0 (out of sight);
/// - `d < s <= R`: `e/s (pi/(R - d)) sin(pi (s - d)/(R - d))`. The thesis
///   prints `2 pi e sin(2 pi (s - d))/s`, which is a half period of sine over
///   the band of its figure 3.3 (`d = 2`, `R = 2.5`) and meaningless in other
///   units. This reading is the derivative of `1 - cos(pi (s - d)/(R - d))`:
///   the same half period stretched over `(d, R)`, identical to the printed
///   term for a band 0.5 wide. It is the figure's shape: the potential rises a
///   little from its minimum at `d` and is flat beyond `R`, so a non-neighbour
///   in the band is drawn gently towards distance `d`.
/// - `s <= d`: `20 e/s (s - d)/s`, the same repulsion as a neighbour's (the
///   printed fraction is garbled; this is the reading that repels inside `d`).
pub fn non_neighbour_gradient(e: &Vector2<f64>, d: f64, r: f64) -> Vector2<f64> {
    let s = e.norm();
    if !(s.is_finite() && s > 0.0 && d.is_finite() && r.is_finite()) || s > r {
        return Vector2::zeros();
    }
    let unit = e / s;
    if s > d {
        let band = r - d;
        unit * (std::f64::consts::PI / band * (std::f64::consts::PI * (s - d) / band).sin())
    } else {
        repulsion(&unit, s, d)
    }
}

/// `20 e/s (s - d)/s` for `s <= d`: negative along `e`, so `-sgn` of it
/// pushes the robot away.
fn repulsion(unit: &Vector2<f64>, s: f64, d: f64) -> Vector2<f64> {
    unit * (20.0 * (s - d) / s)
}

/// `P(x) - x`, or zero if the projection is not finite.
fn projection_term(region: &Region, x: &Point2<f64>) -> Vector2<f64> {
    let v = region.project(x) - x;
    if v.iter().all(|c| c.is_finite()) {
        v
    } else {
        Vector2::zeros()
    }
}

/// `sgn` per coordinate, `sgn(0) = 0`; with a boundary layer `w > 0`,
/// `clamp(e / w, -1, 1)` per coordinate instead (a non-positive or non-finite
/// `w` means no layer).
pub fn signum(e: &Vector2<f64>, boundary_layer: Option<f64>) -> Vector2<f64> {
    match boundary_layer {
        Some(w) if w > 0.0 && w.is_finite() => e.map(|c| (c / w).clamp(-1.0, 1.0)),
        _ => e.map(|c| {
            if c > 0.0 {
                1.0
            } else if c < 0.0 {
                -1.0
            } else {
                0.0
            }
        }),
    }
}

fn finite_point(p: &Point2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

#[cfg(test)]
mod tests;
