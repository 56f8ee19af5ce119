//! Seed 000's circle laws (section 3), pure: from what a robot made out (its own
//! position and the others', in its own odometry frame) to where it goes. The caller
//! moves at most `v` towards a [`Plan::Go`] of the existing and modified circles
//! ([`crate::line::clip`]); merge-then-circle's pieces are put together over
//! activations by [`crate::formation::FormationBrain`].
//!
//! Readings of the scan that this code implements (ALGORITHMS.md, "Seed 000"):
//! - the existing circle's step 3 is cut in the scan ("a distance of ... desired
//!   radius"): we read it as "move `min(d - r, v)` toward `p_m` if `d >= r`, else
//!   `min(r - d, v)` away from it", i.e. towards the point of the circle of radius
//!   `r` about `p_m` on the ray from `p_m` through the robot;
//! - with one robot seen, `R_c = R_f` and `p_m` is that robot; with none, stay;
//! - merge-then-circle's step 1 is "the middle point between `R_f` and `R_c`" (the
//!   paper's step text; "the two closest robots" of its prose is step 4's);
//! - an empty space is a gap of at least [`EMPTY_GAP_RAD`] between the bearings of
//!   the robots within `reach` (each robot's bearing widened by the corridor a body
//!   needs to pass it), its direction the gap's middle;
//! - step 4 says "moves toward `R_c1` or `R_c2` until the distances to them are
//!   equal": the distances become equal only by moving toward the farther one, so
//!   that is what [`balance`] does, along its circle about its merge position (the
//!   move keeps its distance from where it merged, the circle's radius).

use crate::line::Plan;
use nalgebra::{Point2, Rotation2, Vector2};
use std::f64::consts::{PI, TAU};

/// The smallest gap between robots that counts as an empty space (our choice: a
/// quarter turn; a robot inside a merged cluster sees gaps of about 60 degrees
/// between its six neighbours, one on its edge a half turn or more).
pub const EMPTY_GAP_RAD: f64 = PI / 2.0;

/// Two scans see the same empty space when their directions are within this (our
/// choice). Bearings are in the odometry frame, which does not turn while the robot
/// sleeps.
pub const SAME_SPACE_RAD: f64 = PI / 6.0;

fn finite(p: &Point2<f64>) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

/// The robots seen, nearest first (ties keep their order).
fn by_distance(me: Point2<f64>, robots: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut s: Vec<Point2<f64>> = robots.iter().copied().filter(finite).collect();
    s.sort_by(|a, b| (a - me).norm_squared().total_cmp(&(b - me).norm_squared()));
    s
}

/// The point `r` from `centre` on the ray from `centre` through `me` (`me` on the
/// centre: along +x of the frame, any direction being as good).
pub fn onto_circle(me: Point2<f64>, centre: Point2<f64>, r: f64) -> Point2<f64> {
    let d = me - centre;
    let n = d.norm();
    let u = if n > 1e-12 {
        d / n
    } else {
        Vector2::new(1.0, 0.0)
    };
    centre + u * r
}

/// The existing circle's `p_m`: the midpoint of `R_c` and `R_f` (the robot itself
/// with one robot seen). `None` without any.
pub fn existing_centre(me: Point2<f64>, robots: &[Point2<f64>]) -> Option<Point2<f64>> {
    let s = by_distance(me, robots);
    let (c, f) = (s.first()?, s.last()?);
    Some(nalgebra::center(c, f))
}

/// The modified circle's `p_m`: the centroid of `R_f`, `R_c1` and `R_c2`; with fewer
/// than three robots seen, the existing circle's.
pub fn modified_centre(me: Point2<f64>, robots: &[Point2<f64>]) -> Option<Point2<f64>> {
    let s = by_distance(me, robots);
    if s.len() < 3 {
        return existing_centre(me, robots);
    }
    let (c1, c2, f) = (s[0], s[1], s[s.len() - 1]);
    Some(Point2::from((c1.coords + c2.coords + f.coords) / 3.0))
}

/// 3.1, Sugihara and Suzuki: towards (or away from) `p_m` until `r` from it.
pub fn existing(me: Point2<f64>, robots: &[Point2<f64>], r: f64) -> Plan {
    match existing_centre(me, robots) {
        Some(c) => Plan::Go(onto_circle(me, c, r)),
        None => Plan::Stay,
    }
}

/// 3.2: the same about the centroid of `R_f`, `R_c1` and `R_c2`.
pub fn modified(me: Point2<f64>, robots: &[Point2<f64>], r: f64) -> Plan {
    match modified_centre(me, robots) {
        Some(c) => Plan::Go(onto_circle(me, c, r)),
        None => Plan::Stay,
    }
}

/// 3.3, step 1: the midpoint of `R_f` and `R_c` (the robot seen with one).
pub fn merge_goal(me: Point2<f64>, robots: &[Point2<f64>]) -> Plan {
    match existing_centre(me, robots) {
        Some(c) => Plan::Go(c),
        None => Plan::Stay,
    }
}

/// What one scan says of the space around a robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Space {
    /// An empty space in this direction (odometry frame, radians), this wide.
    Empty {
        /// The gap's middle.
        bearing: f64,
        /// The gap's width.
        width: f64,
    },
    /// Robots all round within `reach`: no gap of [`EMPTY_GAP_RAD`].
    Surrounded,
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// The largest empty space seen from `me`: robots farther than `reach` do not count;
/// each nearer one blocks its bearing widened by `asin(2 r_o / distance)`, the
/// corridor a body of radius `r_o` needs to pass it. No robot within reach: the
/// whole turn is empty, its middle away from the nearest robot seen (+x when none).
pub fn empty_space(me: Point2<f64>, robots: &[Point2<f64>], reach: f64, body_radius: f64) -> Space {
    let s = by_distance(me, robots);
    let mut blocked: Vec<(f64, f64)> = s
        .iter()
        .filter(|p| (*p - me).norm() <= reach && (*p - me).norm() > 1e-9)
        .map(|p| {
            let d = p - me;
            let half = (2.0 * body_radius / d.norm()).min(1.0).asin();
            (d.y.atan2(d.x), half)
        })
        .collect();
    if blocked.is_empty() {
        let bearing = match s.first() {
            Some(p) if (p - me).norm() > 1e-9 => wrap((p - me).y.atan2((p - me).x) + PI),
            _ => 0.0,
        };
        return Space::Empty {
            bearing,
            width: TAU,
        };
    }
    blocked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = blocked.len();
    let mut best: Option<(f64, f64)> = None;
    for i in 0..n {
        let (b0, h0) = blocked[i];
        let (b1, h1) = blocked[(i + 1) % n];
        // Counter-clockwise from robot i's bearing to the next one's.
        let mut span = (b1 - b0).rem_euclid(TAU);
        if n == 1 {
            span = TAU;
        }
        let free = span - h0 - h1;
        if free > best.map_or(f64::NEG_INFINITY, |b| b.1) {
            best = Some((wrap(b0 + h0 + 0.5 * free), free));
        }
    }
    match best {
        Some((bearing, width)) if width >= EMPTY_GAP_RAD => Space::Empty { bearing, width },
        _ => Space::Surrounded,
    }
}

/// Whether two scans saw the same empty space.
pub fn same_space(a: Space, b: Space) -> bool {
    match (a, b) {
        (Space::Empty { bearing: x, .. }, Space::Empty { bearing: y, .. }) => {
            wrap(x - y).abs() <= SAME_SPACE_RAD
        }
        _ => false,
    }
}

/// The point `distance` from `me` along `bearing`.
pub fn toward(me: Point2<f64>, bearing: f64, distance: f64) -> Point2<f64> {
    me + Vector2::new(bearing.cos(), bearing.sin()) * distance
}

/// 3.3, step 4: `R_c1` and `R_c2` the closest robots on either side of the line
/// through the merge position `merged` and the present position `me`; towards the
/// farther of the two, along the circle about `merged` through `me`, at most `v`
/// of arc, until the two distances are equal (within `tolerance`). Stay when one
/// side has no robot, or the robot stands on its merge position (no line).
pub fn balance(
    me: Point2<f64>,
    merged: Point2<f64>,
    robots: &[Point2<f64>],
    v: f64,
    tolerance: f64,
) -> Plan {
    let axis = me - merged;
    let rho = axis.norm();
    if rho <= 1e-9 {
        return Plan::Stay;
    }
    let side = |p: &Point2<f64>| axis.perp(&(p - merged));
    let s = by_distance(me, robots);
    let (Some(left), Some(right)) = (
        s.iter().find(|p| side(p) > 0.0),
        s.iter().find(|p| side(p) < 0.0),
    ) else {
        return Plan::Stay;
    };
    let (dl, dr) = ((left - me).norm(), (right - me).norm());
    if (dl - dr).abs() <= tolerance {
        return Plan::Stay;
    }
    // Counter-clockwise about `merged` is towards the left side.
    let sign = if dl > dr { 1.0 } else { -1.0 };
    // Where on the circle the two distances are equal: the circle meets the
    // bisector of the two robots; the nearest such point the way it turns, else
    // a whole `v`.
    let theta0 = axis.y.atan2(axis.x);
    let at = |a: f64| merged + Vector2::new(a.cos(), a.sin()) * rho;
    let diff = |a: f64| (at(a) - left).norm() - (at(a) - right).norm();
    let max_turn = (v / rho).min(PI);
    let start = diff(theta0);
    let steps = 64;
    let mut turn = max_turn;
    for k in 1..=steps {
        let a = theta0 + sign * max_turn * k as f64 / steps as f64;
        if diff(a).signum() != start.signum() {
            // Refine between the last two samples.
            let (mut lo, mut hi) = (
                max_turn * (k - 1) as f64 / steps as f64,
                max_turn * k as f64 / steps as f64,
            );
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if diff(theta0 + sign * mid).signum() == start.signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            turn = 0.5 * (lo + hi);
            break;
        }
    }
    Plan::Go(at(theta0 + sign * turn))
}

/// Rotates `v` by `a` (for tests and callers turning bearings).
pub fn rotate(v: Vector2<f64>, a: f64) -> Vector2<f64> {
    Rotation2::new(a) * v
}

#[cfg(test)]
mod tests {
    use super::*;

    const IN: f64 = 0.0254;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    fn goal(plan: Plan) -> Point2<f64> {
        match plan {
            Plan::Go(g) => g,
            other => panic!("{other:?}"),
        }
    }

    /// Six robots on a circle of 28 in, as Figure 7(f) ends: under the existing law a
    /// robot's `p_m` is the midpoint of its neighbour and the robot opposite, not the
    /// circle's centre, so it moves; under the modified law (centroid of three)
    /// `p_m` is nearer the centre.
    #[test]
    fn on_a_circle_of_six_the_modified_centre_is_nearer_the_true_centre() {
        let r = 28.0 * IN;
        let ring: Vec<Point2<f64>> = (0..6)
            .map(|k| {
                let a = TAU * k as f64 / 6.0;
                p(r * a.cos(), r * a.sin())
            })
            .collect();
        let me = ring[0];
        let others = &ring[1..];
        let e = existing_centre(me, others).unwrap();
        let m = modified_centre(me, others).unwrap();
        // The existing: R_c is a neighbour (ring[1] or ring[5], equally near), R_f the
        // opposite ring[3]: their midpoint is r/2 from the centre.
        let mid = |k: usize| nalgebra::center(&ring[k], &ring[3]);
        assert!(
            (e - mid(1)).norm() < 1e-12 || (e - mid(5)).norm() < 1e-12,
            "{e}"
        );
        assert!((e.coords.norm() - 0.5 * r).abs() < 1e-9, "{e}");
        // The modified: the centroid of both neighbours and the opposite robot is the
        // circle's centre itself.
        assert!(m.coords.norm() < 1e-9, "{m}");
        // On the circle of radius r about p_m, the goal is r from p_m.
        let g = goal(existing(me, others, r));
        assert!(((g - e).norm() - r).abs() < 1e-12);
        // Beyond r from p_m: the goal is towards p_m (min(d - r, v) toward it).
        let far = p(3.0, 0.0);
        let g = goal(existing(far, &[p(0.0, 0.0)], r));
        assert!((g - p(r, 0.0)).norm() < 1e-12, "{g}");
        // Nearer than r: away from it.
        let g = goal(modified(p(0.1, 0.0), &[p(0.0, 0.0)], r));
        assert!((g - p(r, 0.0)).norm() < 1e-12, "{g}");
        assert_eq!(existing(me, &[], r), Plan::Stay);
        assert_eq!(modified(me, &[], r), Plan::Stay);
    }

    /// Figure 10: four and five robots. With fewer than three seen, the modified law is
    /// the existing one; with three or more, the centroid.
    #[test]
    fn the_modified_circle_falls_back_to_the_existing_one_below_three_robots() {
        let me = p(0.0, 0.0);
        let two = [p(1.0, 0.0), p(0.0, 2.0)];
        assert_eq!(modified_centre(me, &two), existing_centre(me, &two));
        assert_eq!(existing_centre(me, &two), Some(p(0.5, 1.0)));
        let four = [p(1.0, 0.0), p(0.0, 2.0), p(-3.0, 0.0), p(0.0, -1.5)];
        // R_c1 (1, 0), R_c2 (0, -1.5), R_f (-3, 0).
        let c = modified_centre(me, &four).unwrap();
        assert!((c - p(-2.0 / 3.0, -0.5)).norm() < 1e-12, "{c}");
        assert_eq!(existing_centre(me, &four), Some(p(-1.0, 0.0)));
    }

    #[test]
    fn merging_goes_to_the_middle_of_the_closest_and_furthest() {
        let me = p(0.0, 0.0);
        assert_eq!(
            merge_goal(me, &[p(2.0, 0.0), p(0.0, 10.0), p(-4.0, 4.0)]),
            Plan::Go(p(1.0, 5.0))
        );
        assert_eq!(merge_goal(me, &[p(2.0, 2.0)]), Plan::Go(p(2.0, 2.0)));
        assert_eq!(merge_goal(me, &[]), Plan::Stay);
    }

    /// A merged cluster of seven (one in the middle, six round it, Figure 11(d)): the
    /// one in the middle is surrounded, one on the edge sees the space outwards.
    #[test]
    fn a_robot_inside_a_cluster_is_surrounded_and_one_on_its_edge_sees_outwards() {
        let (ro, r) = (9.0 * IN, 28.0 * IN);
        let reach = r + 18.0 * IN + ro;
        let spacing = 2.0 * ro + 9.0 * IN;
        let ring: Vec<Point2<f64>> = (0..6)
            .map(|k| {
                let a = TAU * k as f64 / 6.0;
                p(spacing * a.cos(), spacing * a.sin())
            })
            .collect();
        assert_eq!(
            empty_space(p(0.0, 0.0), &ring, reach, ro),
            Space::Surrounded
        );
        // Ring robot 0 at +x: the others are all to its left (-x side).
        let mut others = ring[1..].to_vec();
        others.push(p(0.0, 0.0));
        let Space::Empty { bearing, width } = empty_space(ring[0], &others, reach, ro) else {
            panic!()
        };
        assert!(wrap(bearing).abs() < 1e-9, "outwards: {bearing}");
        assert!(width > EMPTY_GAP_RAD && width < PI, "{width}");
        // Robots beyond reach do not count: alone in its reach, the whole turn,
        // away from the nearest robot.
        let Space::Empty { bearing, width } = empty_space(p(0.0, 0.0), &[p(0.0, 10.0)], reach, ro)
        else {
            panic!()
        };
        assert!((bearing + PI / 2.0).abs() < 1e-9 && width == TAU);
        // One robot within reach: the gap is the rest of the turn, opposite it.
        let Space::Empty { bearing, .. } = empty_space(p(0.0, 0.0), &[p(0.5, 0.0)], reach, ro)
        else {
            panic!()
        };
        assert!((wrap(bearing).abs() - PI).abs() < 1e-9, "{bearing}");
    }

    #[test]
    fn two_scans_agree_on_a_space_within_the_tolerance_across_the_half_turn() {
        let e = |b: f64| Space::Empty {
            bearing: b,
            width: PI,
        };
        assert!(same_space(e(3.1), e(-3.1)));
        assert!(same_space(e(0.0), e(SAME_SPACE_RAD * 0.9)));
        assert!(!same_space(e(0.0), e(SAME_SPACE_RAD * 1.1)));
        assert!(!same_space(e(0.0), Space::Surrounded));
        assert!(!same_space(Space::Surrounded, Space::Surrounded));
    }

    /// Step 4 on a ring of five about the merge point (Figure 11(e)): the robot nearer
    /// its left neighbour moves along its circle towards the farther, right one, and
    /// stops where the distances are equal.
    #[test]
    fn balancing_moves_towards_the_farther_neighbour_along_the_circle() {
        let rho = 1.0;
        let at = |deg: f64| p(rho * deg.to_radians().cos(), rho * deg.to_radians().sin());
        let merged = p(0.0, 0.0);
        // Neighbours at 60 and -90 degrees, the robot at 0: 60 is nearer.
        let others = [at(60.0), at(-90.0), at(180.0)];
        let g = goal(balance(at(0.0), merged, &others, 10.0, 1e-6));
        // On its circle, and clockwise (towards -90) to the bisector: -15 degrees.
        assert!(((g - merged).norm() - rho).abs() < 1e-9);
        let a = g.y.atan2(g.x).to_degrees();
        assert!((a + 15.0).abs() < 1e-6, "{a}");
        assert!(((g - others[0]).norm() - (g - others[1]).norm()).abs() < 1e-6);
        // At most v of arc.
        let g = goal(balance(at(0.0), merged, &others, 0.1, 1e-6));
        assert!(
            ((g - at(0.0)).norm() - 2.0 * (0.05f64).sin()).abs() < 1e-9,
            "{g}"
        );
        // Balanced already: stay; nobody on one side: stay.
        assert_eq!(
            balance(at(0.0), merged, &[at(60.0), at(-60.0)], 1.0, 1e-6),
            Plan::Stay
        );
        assert_eq!(
            balance(at(0.0), merged, &[at(60.0), at(120.0)], 1.0, 1e-6),
            Plan::Stay
        );
        assert_eq!(balance(merged, merged, &others, 1.0, 1e-6), Plan::Stay);
    }
}
