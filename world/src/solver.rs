//! Solver: position projection that keeps bodies apart and inside the walls.
//!
//! Gauss-Seidel over the narrow phase's contacts: a pair overlapping by more
//! than [`SLOP_M`] is pushed apart along its normal until it just touches, each
//! body taking half (the Creates have equal masses), and each pushed body is
//! clamped back inside the walls at once. A full pass over all contacts is
//! followed by passes over the *active* ones only (those within
//! [`ACTIVE_MARGIN_M`] of touching in the full pass), since the far ones cannot
//! be reached by the small pushes of one substep; the next full pass checks
//! that. The solve ends with a full pass that moves nothing, whose gaps are
//! then exact for the final positions.
//!
//! The robots are kinematic: their wheels keep pushing. So the solver corrects
//! positions only; the velocity a body is seen to have is its displacement
//! over the substep, which is what lost its approaching normal component.

use crate::narrow_phase::Walls;

/// Overlap the solver leaves alone: 0.1 mm, a tenth of the 1 mm allowed.
pub(crate) const SLOP_M: f64 = 1e-4;
/// Contacts this close to touching after a full pass stay in the active set.
const ACTIVE_MARGIN_M: f64 = 2e-3;
/// Passes over the active set between two full passes.
const ACTIVE_PASSES: usize = 64;
/// Full passes before giving up (then the overlap is reported as it is).
const FULL_PASSES: usize = 32;

/// The solver's reusable buffers and the outcome of its last solve.
#[derive(Debug, Clone, Default)]
pub(crate) struct Solver {
    active: Vec<u32>,
    /// Per contact: centre distance minus radii after the solve (negative: overlap).
    pub(crate) gaps: Vec<f64>,
    /// Passes the last solve took (full and active).
    pub(crate) passes: u32,
}

/// The sorted-slot state the solver moves.
pub(crate) struct Bodies<'a> {
    pub(crate) x: &'a mut [f64],
    pub(crate) y: &'a mut [f64],
    pub(crate) radius: &'a [f64],
}

impl Bodies<'_> {
    /// Pushes pair `a`, `b` apart if it overlaps by more than `SLOP_M`.
    /// Returns the gap before the push and whether it pushed.
    #[inline]
    fn resolve(&mut self, a: usize, b: usize, walls: &Walls) -> (f64, bool) {
        let dx = self.x[b] - self.x[a];
        let dy = self.y[b] - self.y[a];
        let d2 = dx * dx + dy * dy;
        let sum = self.radius[a] + self.radius[b];
        let limit = sum - SLOP_M;
        if limit <= 0.0 || d2 >= limit * limit {
            return (d2.sqrt() - sum, false);
        }
        let d = d2.sqrt();
        let overlap = sum - d;
        // Coincident centres have no normal: any fixed one will do.
        let (nx, ny) = if d > 1e-12 {
            (dx / d, dy / d)
        } else {
            (1.0, 0.0)
        };
        let half = 0.5 * overlap;
        let (ax, ay) = walls.clamp(self.x[a] - half * nx, self.y[a] - half * ny, self.radius[a]);
        let (bx, by) = walls.clamp(self.x[b] + half * nx, self.y[b] + half * ny, self.radius[b]);
        self.x[a] = ax;
        self.y[a] = ay;
        self.x[b] = bx;
        self.y[b] = by;
        (-overlap, true)
    }
}

impl Solver {
    /// Resolves `contacts` (pairs of slots into `bodies`), which must already be
    /// inside the walls.
    pub(crate) fn solve(&mut self, bodies: &mut Bodies<'_>, contacts: &[[u32; 2]], walls: &Walls) {
        self.gaps.resize(contacts.len(), 0.0);
        self.passes = 0;
        for _ in 0..FULL_PASSES {
            self.active.clear();
            let mut pushed = false;
            for (p, &[a, b]) in contacts.iter().enumerate() {
                let (gap, moved) = bodies.resolve(a as usize, b as usize, walls);
                self.gaps[p] = gap;
                pushed |= moved;
                if gap < ACTIVE_MARGIN_M {
                    self.active.push(p as u32);
                }
            }
            self.passes += 1;
            if !pushed {
                return;
            }
            for _ in 0..ACTIVE_PASSES {
                let mut pushed = false;
                for &p in &self.active {
                    let [a, b] = contacts[p as usize];
                    pushed |= bodies.resolve(a as usize, b as usize, walls).1;
                }
                self.passes += 1;
                if !pushed {
                    break;
                }
            }
        }
        // Out of passes: measure what is left.
        for (p, &[a, b]) in contacts.iter().enumerate() {
            let (a, b) = (a as usize, b as usize);
            let d = (bodies.x[b] - bodies.x[a]).hypot(bodies.y[b] - bodies.y[a]);
            self.gaps[p] = d - bodies.radius[a] - bodies.radius[b];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use swarm::topology::Field;

    fn walls() -> Walls {
        Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(10.0, 10.0),
        })
    }

    #[test]
    fn overlapping_pair_is_split_evenly() {
        let (mut x, mut y, r) = (vec![5.0, 5.3], vec![5.0, 5.0], vec![0.17, 0.17]);
        let mut s = Solver::default();
        let mut b = Bodies {
            x: &mut x,
            y: &mut y,
            radius: &r,
        };
        s.solve(&mut b, &[[0, 1]], &walls());
        assert!((x[0] - (5.0 - 0.02)).abs() < 1e-12);
        assert!((x[1] - (5.3 + 0.02)).abs() < 1e-12);
        assert!(s.gaps[0].abs() < 1e-12);
    }

    #[test]
    fn pair_against_wall_ends_apart_and_inside() {
        // Robot 0 pressed against the -x wall, robot 1 overlapping it.
        let (mut x, mut y, r) = (vec![0.17, 0.4], vec![5.0, 5.0], vec![0.17, 0.17]);
        let mut s = Solver::default();
        let mut b = Bodies {
            x: &mut x,
            y: &mut y,
            radius: &r,
        };
        s.solve(&mut b, &[[0, 1]], &walls());
        assert_eq!(x[0], 0.17);
        assert!(
            x[1] - x[0] >= 0.34 - SLOP_M,
            "overlap {}",
            0.34 - (x[1] - x[0])
        );
    }

    #[test]
    fn slight_overlap_is_left_alone() {
        let (mut x, mut y, r) = (
            vec![5.0, 5.34 - SLOP_M / 2.0],
            vec![5.0, 5.0],
            vec![0.17, 0.17],
        );
        let mut s = Solver::default();
        let mut b = Bodies {
            x: &mut x,
            y: &mut y,
            radius: &r,
        };
        s.solve(&mut b, &[[0, 1]], &walls());
        assert_eq!(x, vec![5.0, 5.34 - SLOP_M / 2.0]);
        assert_eq!(s.passes, 1);
    }

    #[test]
    fn coincident_centres_separate() {
        let (mut x, mut y, r) = (vec![5.0, 5.0], vec![5.0, 5.0], vec![0.17, 0.17]);
        let mut s = Solver::default();
        let mut b = Bodies {
            x: &mut x,
            y: &mut y,
            radius: &r,
        };
        s.solve(&mut b, &[[0, 1]], &walls());
        assert!((x[1] - x[0] - 0.34).abs() < 1e-12);
    }
}
