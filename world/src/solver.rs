//! Solver: position projection that keeps bodies apart and inside the walls.
//!
//! Projected Gauss-Seidel over the narrow phase's contact list, on the
//! robots' positions in place. Each contact keeps
//! an accumulated *push* `lambda >= 0`, the separation the solver has put
//! between the pair along its normal (each body taking half: the Creates have
//! equal masses; a body pushed into a wall is clamped back at once). A pass
//! visits every contact and changes its push by `max(overlap, -lambda)`: an
//! overlapping pair is pushed until it just touches, a pair pushed further
//! than needed is let back, but never pulled together.
//!
//! Why accumulate: a crowd driving into itself is jammed, and every substep
//! the wheels drive each body about a millimetre into its neighbours. Plain
//! Gauss-Seidel moves a correction one contact per pass, so a jam `k` robots
//! deep needs on the order of `k` passes every substep (800 for a crowd of
//! 10 000, measured). Starting each contact from last substep's push (warm
//! starting, as rigid-body engines do with impulses) puts the crowd back
//! almost where the solution is, and a few passes finish it. (Re-applying
//! instead each body's whole last correction is cheaper, but wrong: what a
//! wall clamped is owned by no push, is never taken back, and becomes a
//! phantom velocity.)
//!
//! After the first full pass only the *active* contacts (within 1 cm of
//! touching, or pushed) are visited, until no push changes by more than the
//! tolerance; then another full pass, unless the pushes since were too small
//! to have closed any inactive contact's centimetre. The robots are
//! kinematic, their wheels keep pushing: so the solver corrects positions
//! only, and the velocity a body is seen to have is its displacement over the
//! substep, which has lost its approaching normal component.

use crate::narrow_phase::Walls;

/// Passes stop once no contact's push changes by more than this: 0.2 mm, a
/// fifth of the 1 mm overlap allowed. (In the 10 000-robot bench 0.1 mm costs
/// 4.7 passes a substep and leaves 0.10 mm; 0.2 mm, 3.2 passes and 0.17 mm.)
pub(crate) const TOLERANCE_M: f64 = 2e-4;
/// Contacts this close to touching in a full pass stay in the active set.
const ACTIVE_MARGIN_M: f64 = 1e-2;
/// Passes before giving up (then the overlap is reported as it is).
const MAX_PASSES: u32 = 500;

/// The solver's reusable buffers and the outcome of its last solve.
#[derive(Debug, Clone, Default)]
pub(crate) struct Solver {
    active: Vec<u32>,
    /// Passes the last solve took.
    pub(crate) passes: u32,
}

/// The state the solver moves, by robot index.
pub(crate) struct Bodies<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) y: &'a mut [f64],
    pub(crate) radius: &'a [f64],
    /// Which bodies may reach a wall (the others are not clamped).
    pub(crate) walled: &'a [bool],
}

/// The contact list the solver works through: robot pairs, their touching
/// distance, and their accumulated pushes (read as the warm start, written).
pub(crate) struct Constraints<'a> {
    pub(crate) pairs: &'a [[u32; 2]],
    pub(crate) reach: &'a [f64],
    pub(crate) push: &'a mut [f64],
    /// The most contacts any one body has.
    pub(crate) max_degree: u32,
}

impl Bodies<'_> {
    /// Moves `a` and `b` apart by `delta` (together if negative) along the unit
    /// normal `n` from `a` to `b`, half each, keeping both inside the walls.
    #[inline]
    fn separate(&mut self, a: usize, b: usize, n: (f64, f64), delta: f64, walls: &Walls) {
        let half = 0.5 * delta;
        let (mut ax, mut ay) = (self.x[a] - half * n.0, self.y[a] - half * n.1);
        let (mut bx, mut by) = (self.x[b] + half * n.0, self.y[b] + half * n.1);
        if self.walled[a] {
            (ax, ay) = walls.clamp(ax, ay, self.radius[a]);
        }
        if self.walled[b] {
            (bx, by) = walls.clamp(bx, by, self.radius[b]);
        }
        self.x[a] = ax;
        self.y[a] = ay;
        self.x[b] = bx;
        self.y[b] = by;
    }

    /// Unit normal from `a` to `b` (a fixed one for coincident centres) and
    /// the centre distance.
    #[inline]
    fn normal(&self, a: usize, b: usize) -> ((f64, f64), f64) {
        let dx = self.x[b] - self.x[a];
        let dy = self.y[b] - self.y[a];
        let d = (dx * dx + dy * dy).sqrt();
        if d > 1e-12 {
            ((dx / d, dy / d), d)
        } else {
            ((1.0, 0.0), d)
        }
    }

    /// One Gauss-Seidel step on contact `a`-`b`. Returns whether it belongs in
    /// the active set (near touching or pushed) and how much its push changed.
    #[inline]
    fn step(
        &mut self,
        a: usize,
        b: usize,
        reach: f64,
        push: &mut f64,
        walls: &Walls,
    ) -> (bool, f64) {
        let dx = self.x[b] - self.x[a];
        let dy = self.y[b] - self.y[a];
        let d2 = dx * dx + dy * dy;
        if *push == 0.0 && d2 >= reach * reach {
            // Apart and not pushed: nothing to do, and no square root to take.
            let margin = reach + ACTIVE_MARGIN_M;
            return (d2 < margin * margin, 0.0);
        }
        let d = d2.sqrt();
        // max(overlap, -push), by comparison: `f64::max`'s NaN handling costs
        // in this, the hottest loop, and positions are never NaN.
        let overlap = reach - d;
        let delta = if overlap > -*push { overlap } else { -*push };
        if delta != 0.0 {
            let n = if d > 1e-12 {
                let inv = 1.0 / d;
                (dx * inv, dy * inv)
            } else {
                (1.0, 0.0)
            };
            self.separate(a, b, n, delta, walls);
            *push += delta;
        }
        (true, delta.abs())
    }
}

impl Solver {
    /// Resolves the contacts `c` between `bodies` (which must already be inside
    /// the walls), warm-started from and leaving their accumulated pushes.
    pub(crate) fn solve(
        &mut self,
        bodies: &mut Bodies<'_>,
        c: &mut Constraints<'_>,
        walls: &Walls,
    ) {
        self.passes = 0;
        for (p, &[a, b]) in c.pairs.iter().enumerate() {
            if c.push[p] > 0.0 {
                let (n, _) = bodies.normal(a as usize, b as usize);
                bodies.separate(a as usize, b as usize, n, c.push[p], walls);
            }
        }
        while self.passes < MAX_PASSES {
            self.active.clear();
            let mut worst = 0.0f64;
            for (p, &[a, b]) in c.pairs.iter().enumerate() {
                let (active, change) =
                    bodies.step(a as usize, b as usize, c.reach[p], &mut c.push[p], walls);
                if change > worst {
                    worst = change;
                }
                if active {
                    self.active.push(p as u32);
                }
            }
            self.passes += 1;
            if worst <= TOLERANCE_M {
                break;
            }
            // How far a body may have moved since its inactive contacts were
            // checked: per pass, at most one push change (at most `worst`,
            // half of it its own) per contact it has.
            let per_change = 0.5 * c.max_degree as f64;
            let mut moved = per_change * worst;
            while self.passes < MAX_PASSES {
                let mut worst = 0.0f64;
                for &p in &self.active {
                    let p = p as usize;
                    let [a, b] = c.pairs[p];
                    let (_, change) =
                        bodies.step(a as usize, b as usize, c.reach[p], &mut c.push[p], walls);
                    if change > worst {
                        worst = change;
                    }
                }
                self.passes += 1;
                moved += per_change * worst;
                if worst <= TOLERANCE_M {
                    break;
                }
            }
            if 2.0 * moved < ACTIVE_MARGIN_M {
                // No inactive contact's two bodies can have closed its gap:
                // a full pass to check them would find nothing to do.
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use swarm::topology::Field;

    /// Solves one pair of Creates at `x` (y = 5) in a 10 m field, starting
    /// from `push`: returns the new positions, push and passes.
    fn solve_pair(x: [f64; 2], push: f64) -> ([f64; 2], f64, u32) {
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(10.0, 10.0),
        });
        let (mut x, mut y) = (x, [5.0, 5.0]);
        let walled = [x[0] < 0.5, x[1] < 0.5];
        let mut bodies = Bodies {
            x: &mut x,
            y: &mut y,
            radius: &[0.17, 0.17],
            walled: &walled,
        };
        let mut push = [push];
        let mut c = Constraints {
            pairs: &[[0, 1]],
            reach: &[0.34],
            push: &mut push,
            max_degree: 1,
        };
        let mut s = Solver::default();
        s.solve(&mut bodies, &mut c, &walls);
        (x, push[0], s.passes)
    }

    #[test]
    fn overlapping_pair_is_split_evenly() {
        let (x, push, _) = solve_pair([5.0, 5.3], 0.0);
        assert!((x[0] - (5.0 - 0.02)).abs() < 1e-12);
        assert!((x[1] - (5.3 + 0.02)).abs() < 1e-12);
        assert!((push - 0.04).abs() < 1e-12);
        assert!((x[1] - x[0] - 0.34).abs() < 1e-12);
    }

    #[test]
    fn pair_against_wall_ends_apart_and_inside() {
        // Robot 0 pressed against the -x wall, robot 1 overlapping it.
        let (x, _, _) = solve_pair([0.17, 0.4], 0.0);
        assert_eq!(x[0], 0.17);
        let overlap = 0.34 - (x[1] - x[0]);
        assert!(overlap <= TOLERANCE_M, "overlap {overlap}");
    }

    #[test]
    fn warm_start_finishes_a_steady_contact_in_one_pass() {
        // Robot 1 drove 1 mm into robot 0, which rests on the -x wall; last
        // substep the same took a push of 2 mm (1 mm of it lost to the wall).
        let (x, push, passes) = solve_pair([0.17, 0.509], 0.002);
        assert_eq!(passes, 1);
        assert!((x[1] - 0.51).abs() < 1e-12);
        assert!((push - 0.002).abs() < 1e-12);
        // The same without the warm start: the push has to be found again.
        let (x, _, passes) = solve_pair([0.17, 0.509], 0.0);
        assert!(passes > 3, "{passes}");
        assert!(0.34 - (x[1] - x[0]) <= TOLERANCE_M);
    }

    #[test]
    fn a_stale_push_is_taken_back_but_never_pulls() {
        // Last substep's push would now over-separate a pair that is already
        // 1 cm apart: the solver takes it all back and leaves them as they were.
        let (x, push, _) = solve_pair([5.0, 5.35], 0.004);
        assert_eq!(push, 0.0);
        assert!((x[1] - x[0] - 0.35).abs() < 1e-12);
    }

    #[test]
    fn coincident_centres_separate() {
        let (x, _, _) = solve_pair([5.0, 5.0], 0.0);
        assert!((x[1] - x[0] - 0.34).abs() < 1e-12);
    }
}
