//! Seed 000's three line laws (section 2), each a pure function from what a robot
//! sensed (its own position and the others', in its own frame) to where it goes in
//! this activation. The caller moves at most `v` towards the answer ([`clip`]).
//!
//! Readings of the scan that this code implements (ALGORITHMS.md, "Seed 000"):
//! - distances to obstacles (`d_o`) run from a robot's centre to the obstacle's
//!   surface, so that `d_min = r_o + d_o` is the centre distance at which no
//!   repulsion acts on either robot, as the paper says of it;
//! - "between `R_c` and `R_f`" is the foot `p` strictly inside the segment;
//! - the end robot that sees one other "positions itself `d_o` away from it" in the
//!   same measure: its centre `d_min` from the other's, along the line joining them;
//! - the least-squares line minimises the perpendicular distances (the normal form
//!   `x cos(theta) + y sin(theta) = r` the paper uses to avoid the slope's
//!   singularity), through every robot seen and the robot itself.

use nalgebra::{Point2, Vector2};

/// Where a law sends the robot in this activation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plan {
    /// Nowhere: it sees too few robots to run the law.
    Stay,
    /// Towards this point.
    Go(Point2<f64>),
    /// The modified line's detour: first to `first` (on the perpendicular at `R_c`),
    /// then, once there, to `then` (`p_d`).
    Via {
        /// The intermediate point.
        first: Point2<f64>,
        /// `p_d`.
        then: Point2<f64>,
    },
}

/// The modified line's distances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spacing {
    /// `d_o`, the repulsion's cut-off.
    pub cutoff_m: f64,
    /// `r_o`, the robots' radius.
    pub radius_m: f64,
}

impl Spacing {
    /// `d_min = r_o + d_o`, equation (2).
    pub fn d_min(&self) -> f64 {
        self.radius_m + self.cutoff_m
    }
}

/// The closest robot `R_c` and the furthest `R_f` (ties: the first in `others`).
/// `None` without any robot seen.
pub fn closest_and_furthest(
    me: Point2<f64>,
    others: &[Point2<f64>],
) -> Option<(Point2<f64>, Point2<f64>)> {
    let d = |p: &Point2<f64>| (p - me).norm_squared();
    let mut it = others.iter().filter(|p| p.x.is_finite() && p.y.is_finite());
    let first = *it.next()?;
    let (mut c, mut f) = (first, first);
    for p in it {
        if d(p) < d(&c) {
            c = *p;
        }
        if d(p) > d(&f) {
            f = *p;
        }
    }
    Some((c, f))
}

/// The foot of the perpendicular from `me` to the line through `a` and `b`, and
/// where it lies along `a -> b` (0 at `a`, 1 at `b`); `None` when `a` and `b` are
/// the same point (no line).
pub fn foot(me: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> Option<(Point2<f64>, f64)> {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2.is_nan() || len2 <= 1e-18 {
        return None;
    }
    let t = (me - a).dot(&ab) / len2;
    Some((a + ab * t, t))
}

/// 2.1, Sugihara and Suzuki: towards the foot of the perpendicular on the line
/// through `R_c` and `R_f`.
pub fn existing(me: Point2<f64>, others: &[Point2<f64>]) -> Plan {
    match closest_and_furthest(me, others).and_then(|(c, f)| foot(me, c, f)) {
        Some((p, _)) => Plan::Go(p),
        None => Plan::Stay,
    }
}

/// 2.2, the modified line: to the midpoint `p_m` of `R_c` and `R_f` when the foot is
/// between them with room (`|R_c R_f| >= 2 d_o`); else to `p_d`, `d_min` beyond `R_c`
/// on the line away from `R_f`, by the point `d_min` from `R_c` on the perpendicular
/// at `R_c` (the one nearer) when the foot is between them (straight there meets
/// `R_c` head on). One robot seen: stand `d_min` from it. None: stay (the paper's
/// search is "not implemented" there either).
pub fn modified(me: Point2<f64>, others: &[Point2<f64>], s: Spacing) -> Plan {
    let Some((c, f)) = closest_and_furthest(me, others) else {
        return Plan::Stay;
    };
    let Some((_, t)) = foot(me, c, f) else {
        // One robot seen (or all at one point): an end of the segment.
        let away = me - c;
        let n = away.norm();
        let dir = if n > 1e-12 {
            away / n
        } else {
            Vector2::new(1.0, 0.0)
        };
        return Plan::Go(c + dir * s.d_min());
    };
    let cf = f - c;
    let between = t > 0.0 && t < 1.0;
    if between && cf.norm() >= 2.0 * s.cutoff_m {
        return Plan::Go(nalgebra::center(&c, &f));
    }
    let u = cf / cf.norm();
    let p_d = c - u * s.d_min();
    if !between {
        return Plan::Go(p_d);
    }
    let n = Vector2::new(-u.y, u.x);
    let (q1, q2) = (c + n * s.d_min(), c - n * s.d_min());
    let first = if (q1 - me).norm_squared() <= (q2 - me).norm_squared() {
        q1
    } else {
        q2
    };
    Plan::Via { first, then: p_d }
}

/// 2.3: towards the foot of the perpendicular on the least-squares line through
/// every robot seen and itself; no room check. Stay when the points have no
/// direction (all at one spot).
pub fn least_squares(me: Point2<f64>, others: &[Point2<f64>]) -> Plan {
    let mut all: Vec<Point2<f64>> = others
        .iter()
        .copied()
        .filter(|p| p.x.is_finite() && p.y.is_finite())
        .collect();
    if all.is_empty() {
        return Plan::Stay;
    }
    all.push(me);
    match swarm::lines::fit_line(&all) {
        Some(l) if l.oriented => Plan::Go(l.foot(me)),
        _ => Plan::Stay,
    }
}

/// At most `v` from `me` towards `goal` ("moves min(d, v) toward p").
pub fn clip(me: Point2<f64>, goal: Point2<f64>, v: f64) -> Point2<f64> {
    let d = goal - me;
    let n = d.norm();
    if n <= v || n == 0.0 {
        goal
    } else {
        me + d * (v / n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm::lines::fit_line;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    const S: Spacing = Spacing {
        cutoff_m: 18.0,
        radius_m: 9.0,
    };

    fn near(a: Point2<f64>, b: Point2<f64>) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn the_existing_line_goes_to_the_foot_on_the_closest_furthest_line() {
        // R_c at (10, 0), R_f at (100, 0): the foot of (50, 30) is (50, 0).
        let plan = existing(p(50.0, 30.0), &[p(100.0, 0.0), p(10.0, 0.0), p(60.0, 5.0)]);
        // The closest is (60, 5), the furthest (100, 0): the line is through them.
        let (c, f) =
            closest_and_furthest(p(50.0, 30.0), &[p(100.0, 0.0), p(10.0, 0.0), p(60.0, 5.0)])
                .unwrap();
        assert_eq!((c, f), (p(60.0, 5.0), p(100.0, 0.0)));
        let Plan::Go(g) = plan else {
            panic!("{plan:?}")
        };
        let (want, _) = foot(p(50.0, 30.0), c, f).unwrap();
        assert!(near(g, want));
        // The goal is on the line: perpendicular to it from the robot.
        assert!(((g - p(50.0, 30.0)).dot(&(f - c))).abs() < 1e-9);
        // One robot seen: no line.
        assert_eq!(existing(p(0.0, 0.0), &[p(1.0, 1.0)]), Plan::Stay);
        assert_eq!(existing(p(0.0, 0.0), &[]), Plan::Stay);
    }

    /// Figure 3(f)'s deadlock: the robot's goal, the foot on the line through its
    /// closest and furthest neighbours, lies inside its closest neighbour's
    /// repulsive range (within d_o of its body), so the pull and the push meet there.
    #[test]
    fn the_existing_line_sends_a_crowded_robot_into_its_neighbours_repulsion() {
        // Two robots one above the other, 20 in apart (the paper's "two-robot group");
        // our robot beside the lower one, which is its closest.
        let me = p(30.0, 45.0);
        let upper = p(0.0, 40.0);
        let farther = p(0.0, 60.0);
        let Plan::Go(g) = existing(me, &[upper, farther]) else {
            panic!()
        };
        // Its goal is 0 in from the upper robot's centre: inside its body, let alone d_o.
        let from_surface = (g - upper).norm() - S.radius_m;
        assert!(
            from_surface < S.cutoff_m,
            "goal {g} is {from_surface} from the surface"
        );
        // The modified line sends it to p_d instead, clear of the repulsion.
        match modified(me, &[upper, farther], S) {
            Plan::Via { first, then } => {
                assert!(((then - upper).norm() - S.d_min()).abs() < 1e-9);
                assert!(then.y < upper.y, "p_d is on the side away from R_f: {then}");
                assert!((then - farther).norm() > (upper - farther).norm());
                assert!(((first - upper).norm() - S.d_min()).abs() < 1e-9);
                assert!(
                    (first - upper).dot(&(farther - upper)).abs() < 1e-9,
                    "on the perpendicular"
                );
                assert!(
                    first.x > 0.0,
                    "the perpendicular point nearer the robot: {first}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_modified_line_goes_to_the_midpoint_when_there_is_room() {
        // Foot between R_c (0,0) and R_f (100, 0), 100 >= 2 d_o = 36: midpoint.
        let me = p(30.0, 20.0);
        assert_eq!(
            modified(me, &[p(0.0, 0.0), p(100.0, 0.0)], S),
            Plan::Go(p(50.0, 0.0))
        );
        // Other robots in between do not matter ("even with other robots in between").
        let me = p(45.0, 20.0);
        let crowd = [p(10.0, 0.0), p(100.0, 0.0), p(40.0, 0.0)];
        let (c, f) = closest_and_furthest(me, &crowd).unwrap();
        assert_eq!((c, f), (p(40.0, 0.0), p(100.0, 0.0)));
        assert_eq!(modified(me, &crowd, S), Plan::Go(p(70.0, 0.0)));
        // No room: R_c and R_f 30 apart (< 36): p_d beyond R_c, by the perpendicular.
        assert!(matches!(
            modified(p(10.0, 5.0), &[p(0.0, 0.0), p(30.0, 0.0)], S),
            Plan::Via { .. }
        ));
    }

    #[test]
    fn the_modified_line_goes_straight_to_p_d_when_the_foot_is_outside() {
        // The robot beyond R_c: foot at t < 0.
        let me = p(-20.0, 10.0);
        let Plan::Go(g) = modified(me, &[p(0.0, 0.0), p(100.0, 0.0)], S) else {
            panic!()
        };
        assert!(near(g, p(-S.d_min(), 0.0)), "{g}");
    }

    #[test]
    fn an_end_robot_stands_d_min_from_the_only_robot_it_sees() {
        let Plan::Go(g) = modified(p(0.0, 100.0), &[p(0.0, 0.0)], S) else {
            panic!()
        };
        assert!(near(g, p(0.0, S.d_min())), "{g}");
        assert_eq!(modified(p(0.0, 0.0), &[], S), Plan::Stay);
        // Standing on it: any direction, never NaN.
        let Plan::Go(g) = modified(p(0.0, 0.0), &[p(0.0, 0.0)], S) else {
            panic!()
        };
        assert!(g.x.is_finite() && ((g - p(0.0, 0.0)).norm() - S.d_min()).abs() < 1e-9);
    }

    #[test]
    fn the_least_squares_line_fits_vertical_and_slanted_lines() {
        // Vertical: x = 5, where y = ax + b has no slope.
        let (n, r) = fit_line(&[p(5.0, 0.0), p(5.0, 10.0), p(5.0, 20.0)])
            .unwrap()
            .normal_form();
        assert!((n.x.abs() - 1.0).abs() < 1e-12 && (r / n.x - 5.0).abs() < 1e-12);
        let me = p(8.0, 3.0);
        let others = [p(5.0, 0.0), p(5.0, 10.0), p(5.0, 20.0)];
        let Plan::Go(g) = least_squares(me, &others) else {
            panic!()
        };
        // Self is in the fit: the goal is the foot on the line through all four.
        let mut all = others.to_vec();
        all.push(me);
        let (n, r) = fit_line(&all).unwrap().normal_form();
        assert!((n.dot(&g.coords) - r).abs() < 1e-9, "on the line: {g}");
        let step = g - me;
        assert!(
            (step.x * n.y - step.y * n.x).abs() < 1e-9,
            "along the normal: {g}"
        );
        assert!(g.x > 5.0 && g.x < 8.0, "{g}");
        // y = x through noisy points: the normal is (1, -1)/sqrt 2 (or its opposite).
        let (n, _) = fit_line(&[p(0.0, 0.0), p(1.0, 1.1), p(2.0, 1.9), p(3.0, 3.0)])
            .unwrap()
            .normal_form();
        assert!((n.x + n.y).abs() < 0.05, "{n}");
        assert!(!fit_line(&[p(1.0, 1.0), p(1.0, 1.0)]).unwrap().oriented);
        assert_eq!(least_squares(p(0.0, 0.0), &[]), Plan::Stay);
    }

    /// The same start, two laws, two lines: the modified line is the one through the
    /// closest and furthest robots; the least-squares one goes through them all.
    #[test]
    fn the_least_squares_and_modified_lines_differ_from_the_same_start() {
        let me = p(0.0, 0.0);
        let others = [p(20.0, 30.0), p(60.0, -10.0), p(90.0, 40.0), p(-40.0, 50.0)];
        let (Plan::Go(a), Plan::Go(b)) = (least_squares(me, &others), modified(me, &others, S))
        else {
            panic!()
        };
        assert!((a - b).norm() > 1.0, "{a} vs {b}");
    }

    #[test]
    fn a_move_is_at_most_v() {
        assert_eq!(clip(p(0.0, 0.0), p(3.0, 4.0), 10.0), p(3.0, 4.0));
        assert!(near(clip(p(0.0, 0.0), p(30.0, 40.0), 10.0), p(6.0, 8.0)));
        assert_eq!(clip(p(1.0, 1.0), p(1.0, 1.0), 0.0), p(1.0, 1.0));
    }
}
