//! Narrow phase: the exact disc-disc test on the broad phase's candidate pairs,
//! and the walls.
//!
//! Out of it come two lists of sorted-slot pairs: the *contacts*, bodies within
//! `r_a + r_b + skin` of each other, which the solver keeps apart; and the
//! *near* pairs, any other two robots (ideal points too) within a grid cell,
//! which only count toward the closest approach. The skin makes a pair a
//! contact before it touches, so that the solver sees a pair that one of its
//! own pushes drives into overlap.

use crate::broad_phase::Grid;
use swarm::topology::Field;

/// Contact distance margin: larger than any push the solver gives in a substep.
pub(crate) const SKIN_M: f64 = 0.01;

/// The field's walls, as the interval a disc's centre must stay in.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Walls {
    pub(crate) min_x: f64,
    pub(crate) max_x: f64,
    pub(crate) min_y: f64,
    pub(crate) max_y: f64,
}

impl Walls {
    /// The edges of `field`. Reversed bounds are swapped; a non-finite bound is
    /// no wall at all.
    pub(crate) fn new(field: &Field) -> Walls {
        let low = |v: f64| if v.is_finite() { v } else { f64::NEG_INFINITY };
        let high = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
        let (ax, bx) = (low(field.min.x), high(field.max.x));
        let (ay, by) = (low(field.min.y), high(field.max.y));
        Walls {
            min_x: ax.min(bx),
            max_x: ax.max(bx),
            min_y: ay.min(by),
            max_y: ay.max(by),
        }
    }

    /// `v` clamped so that a disc of radius `r` stays between `lo` and `hi`; a
    /// field narrower than the disc puts it in the middle.
    #[inline]
    fn clamp_axis(v: f64, r: f64, lo: f64, hi: f64) -> f64 {
        let (a, b) = (lo + r, hi - r);
        if a <= b {
            v.clamp(a, b)
        } else {
            0.5 * (lo + hi)
        }
    }

    /// The centre of a disc of radius `r` at `(x, y)` pushed back inside.
    #[inline]
    pub(crate) fn clamp(&self, x: f64, y: f64, r: f64) -> (f64, f64) {
        (
            Self::clamp_axis(x, r, self.min_x, self.max_x),
            Self::clamp_axis(y, r, self.min_y, self.max_y),
        )
    }

    /// Gaps between a disc and the four walls, in the order -x, +x, -y, +y
    /// (negative: overlapping).
    #[inline]
    pub(crate) fn gaps(&self, x: f64, y: f64, r: f64) -> [f64; 4] {
        [
            x - r - self.min_x,
            self.max_x - x - r,
            y - r - self.min_y,
            self.max_y - y - r,
        ]
    }
}

/// The narrow phase's output buffers, reused every substep.
#[derive(Debug, Clone, Default)]
pub(crate) struct Pairs {
    /// Body-body pairs within contact distance plus skin (sorted slots).
    pub(crate) contacts: Vec<[u32; 2]>,
    /// Every other pair within a grid cell (sorted slots).
    pub(crate) near: Vec<[u32; 2]>,
}

impl Pairs {
    /// Runs the disc tests on every broad-phase candidate of `grid`.
    pub(crate) fn collect(&mut self, grid: &Grid) {
        self.contacts.clear();
        self.near.clear();
        let cell2 = grid.cell_m() * grid.cell_m();
        let (x, y, r, body) = (&grid.x, &grid.y, &grid.radius, &grid.body);
        grid.for_each_neighbour_pair(|a, b| {
            let (ai, bi) = (a as usize, b as usize);
            let dx = x[bi] - x[ai];
            let dy = y[bi] - y[ai];
            let d2 = dx * dx + dy * dy;
            if d2 >= cell2 {
                return;
            }
            let reach = r[ai] + r[bi] + SKIN_M;
            if body[ai] && body[bi] && d2 < reach * reach {
                self.contacts.push([a, b]);
            } else {
                self.near.push([a, b]);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    fn field(x0: f64, y0: f64, x1: f64, y1: f64) -> Field {
        Field {
            min: Point2::new(x0, y0),
            max: Point2::new(x1, y1),
        }
    }

    #[test]
    fn clamp_keeps_disc_inside_and_centres_in_narrow_field() {
        let w = Walls::new(&field(0.0, 0.0, 2.0, 1.0));
        assert_eq!(w.clamp(-1.0, 0.5, 0.2), (0.2, 0.5));
        assert_eq!(w.clamp(1.9, 0.95, 0.2), (1.8, 0.8));
        assert_eq!(w.clamp(1.0, 0.5, 0.2), (1.0, 0.5));
        let narrow = Walls::new(&field(0.0, 0.0, 0.3, 5.0));
        assert_eq!(narrow.clamp(0.0, 1.0, 0.2).0, 0.15);
        assert_eq!(
            w.gaps(0.2, 0.5, 0.2),
            [0.0, 2.0 - 0.2 - 0.2, 0.5 - 0.2, 1.0 - 0.5 - 0.2]
        );
    }

    #[test]
    fn reversed_and_open_fields() {
        let w = Walls::new(&field(2.0, 1.0, 0.0, 0.0));
        assert_eq!((w.min_x, w.max_x, w.min_y, w.max_y), (0.0, 2.0, 0.0, 1.0));
        let open = Walls::new(&field(f64::NEG_INFINITY, f64::NAN, 1.0, 1.0));
        assert_eq!(open.min_x, f64::NEG_INFINITY);
        assert_eq!(open.min_y, f64::NEG_INFINITY);
        assert_eq!(open.clamp(-50.0, -50.0, 0.2), (-50.0, -50.0));
    }

    #[test]
    fn contacts_and_near_pairs_are_told_apart() {
        let mut g = Grid::new(Point2::origin(), Point2::new(4.0, 4.0), 0.5, 4);
        // 0-1 bodies 0.345 apart (contact, within skin), 1-2 bodies 0.45 apart
        // (near), 2-3 a body and an ideal point 0.1 apart (near).
        let x = [1.0, 1.345, 1.795, 1.895];
        g.build(
            &x,
            &[1.0; 4],
            &[0.17, 0.17, 0.17, 0.0],
            &[true, true, true, false],
        );
        let mut p = Pairs::default();
        p.collect(&g);
        let robots = |v: &Vec<[u32; 2]>| {
            let mut v: Vec<(u32, u32)> = v
                .iter()
                .map(|[a, b]| {
                    let (i, j) = (g.order[*a as usize], g.order[*b as usize]);
                    (i.min(j), i.max(j))
                })
                .collect();
            v.sort_unstable();
            v
        };
        assert_eq!(robots(&p.contacts), vec![(0, 1)]);
        assert_eq!(robots(&p.near), vec![(1, 2), (2, 3)]);
    }
}
