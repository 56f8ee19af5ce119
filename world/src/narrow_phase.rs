//! Narrow phase: the exact disc-disc test on the broad phase's candidate
//! pairs, the persistent contact list, and the walls.
//!
//! `Contacts::rebuild` turns candidates into two lists of robot pairs: the
//! *contacts*, bodies within `r_a + r_b + SKIN_M` of each other, which the
//! solver keeps apart; and the *near* pairs, any other two robots (ideal
//! points too) within a grid cell, which only count toward the closest
//! approach. A body pair missing from the contact list was at least the skin
//! from touching at the rebuild. The world rebuilds once any robot has
//! drifted a quarter of the skin from where it was then, so two robots close
//! in by at most half the skin on their own; the other half is slack for the
//! solver's pushes. This is a Verlet list: with a 10 cm skin and Creates at
//! 0.5 m/s the broad and narrow phase run every 40 substeps or so, not every
//! one.
//!
//! What the solver and the events learn about a contact (its accumulated push,
//! whether it touches) lives on its list entry, and is carried across a
//! rebuild through the `ContactCache`. A rebuild that finds the same pairs
//! (the usual case in a jam, where the crowd is rebuilt for the few robots
//! still moving) keeps the list as it was, order and all, and so whatever
//! the solver knows of it.

use crate::broad_phase::Grid;
use swarm::topology::Field;

/// Robots per block of the contact list's order (see `Contacts::colour_pairs`).
pub(crate) const BLOCK_ROBOTS: u32 = 512;

/// Contact margin: how far from touching a pair may be and still be in the
/// contact list, which sets how often the lists are rebuilt. (At 10 000 robots
/// 3 cm meant a rebuild every 14 substeps, 5 cm every 23, 10 cm every 43, for
/// the same list: a jam's next neighbours are 25 cm further off.)
pub(crate) const SKIN_M: f64 = 0.1;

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

    /// The box's corners for the range beams: a missing wall (infinite) far
    /// enough that no beam reaches it, and finite, so that the segments along
    /// it are too.
    pub(crate) fn bounds(&self) -> (nalgebra::Point2<f64>, nalgebra::Point2<f64>) {
        const FAR_M: f64 = 1e12;
        let f = |v: f64| v.clamp(-FAR_M, FAR_M);
        (
            nalgebra::Point2::new(f(self.min_x), f(self.min_y)),
            nalgebra::Point2::new(f(self.max_x), f(self.max_y)),
        )
    }

    /// `v` clamped so that a disc of radius `r` stays between `lo` and `hi`; a
    /// field narrower than the disc puts it in the middle.
    #[inline]
    fn clamp_axis(v: f64, r: f64, lo: f64, hi: f64) -> f64 {
        let (a, b) = (lo + r, hi - r);
        // Comparisons, not `f64::clamp`: this runs for every body every substep.
        if a > b {
            0.5 * (lo + hi)
        } else if v < a {
            a
        } else if v > b {
            b
        } else {
            v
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

/// The contact and near lists, persistent between rebuilds.
#[derive(Debug, Clone)]
pub(crate) struct Contacts {
    /// Body pairs within contact reach at the rebuild (robot indices, lower
    /// first), in the grid's order so that neighbours follow each other.
    pub(crate) pairs: Vec<[u32; 2]>,
    /// Per contact: the centre distance at which it touches (`r_a + r_b`).
    pub(crate) reach: Vec<f64>,
    /// Per contact: the solver's accumulated push (its warm start).
    pub(crate) push: Vec<f64>,
    /// Per contact: whether it touched after the last substep.
    pub(crate) touching: Vec<bool>,
    /// Every other pair within a grid cell at the rebuild (robot indices).
    pub(crate) near: Vec<[u32; 2]>,
    /// Per robot: a body within the skin of a wall at the rebuild. Only these
    /// can reach a wall before the next one, so only these are clamped.
    pub(crate) walled: Vec<bool>,
    /// The robots with `walled` set.
    pub(crate) walled_list: Vec<u32>,
    /// The most contacts any one robot has.
    pub(crate) max_degree: u32,
    degree: Vec<u32>,
    cache: ContactCache,
    // Colouring: per robot the colours its contacts have, per contact its
    // run (block and colour), and where each run of `pairs` starts: block
    // `b`'s colour `c` at `colour_start[64 b + c]`.
    colours_used: Vec<u64>,
    colour: Vec<u32>,
    colour_start: Vec<u32>,
    /// The contacts in (lower, higher) order, and the pairs found at a
    /// rebuild (then sorted so), to compare.
    sorted: Vec<[u32; 2]>,
    fresh: Vec<[u32; 2]>,
    uncoloured: Vec<[u32; 2]>,
    row_start: Vec<u32>,
    row_cursor: Vec<u32>,
}

impl Contacts {
    /// Empty lists for `n` robots.
    pub(crate) fn new(n: usize) -> Contacts {
        Contacts {
            pairs: Vec::new(),
            reach: Vec::new(),
            push: Vec::new(),
            touching: Vec::new(),
            near: Vec::new(),
            walled: vec![false; n],
            walled_list: Vec::new(),
            max_degree: 0,
            degree: vec![0; n],
            colours_used: vec![0; n],
            colour: Vec::new(),
            colour_start: vec![0; 65],
            sorted: Vec::new(),
            fresh: Vec::new(),
            uncoloured: Vec::new(),
            row_start: Vec::new(),
            row_cursor: Vec::new(),
            cache: ContactCache::new(n),
        }
    }

    /// Rebuilds the lists from the broad phase's candidates in `grid` (built on
    /// the current positions), keeping each surviving contact's push and touch.
    /// `radius` is by robot index. Returns whether the contact list or the
    /// walled set changed: in a jam they mostly do not (the crowd is
    /// rebuilt for the few robots still moving), and then the list is kept
    /// as it was, in the same order, with whatever the solver knows of it.
    pub(crate) fn rebuild(&mut self, grid: &Grid, walls: &Walls, radius: &[f64]) -> bool {
        self.fresh.clear();
        self.near.clear();
        let cell2 = grid.cell_m() * grid.cell_m();
        let (x, y, r, body, order) = (&grid.x, &grid.y, &grid.radius, &grid.body, &grid.order);
        let (fresh, near) = (&mut self.fresh, &mut self.near);
        grid.for_each_neighbour_run(|a, same, up| {
            let (xa, ya, ra, ia) = (x[a], y[a], r[a], order[a]);
            let body_a = body[a];
            let mut test = |b: usize| {
                let (dx, dy) = (x[b] - xa, y[b] - ya);
                let d2 = dx * dx + dy * dy;
                if d2 >= cell2 {
                    return;
                }
                let j = order[b];
                let pair = [ia.min(j), ia.max(j)];
                let reach = ra + r[b] + SKIN_M;
                if body_a && body[b] && d2 < reach * reach {
                    fresh.push(pair);
                } else {
                    near.push(pair);
                }
            };
            // Two loops, not a chain: its bookkeeping costs in this one.
            for b in same {
                test(b);
            }
            for b in up {
                test(b);
            }
        });
        // The same pairs if as many were found as are listed and every
        // listed pair passes the same test: then the sort can be spared.
        let (slot, listed) = (&grid.slot, &self.pairs);
        let same = fresh.len() == listed.len()
            && listed.iter().zip(&self.reach).all(|(&[i, j], &reach)| {
                let (a, b) = (slot[i as usize] as usize, slot[j as usize] as usize);
                let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
                let reach = reach + SKIN_M;
                dx * dx + dy * dy < reach * reach
            });
        if !same {
            self.sort_fresh(radius.len());
        }
        let mut walls_changed = false;
        self.walled_list.clear();
        for (k, &i) in grid.order.iter().enumerate() {
            let gaps = walls.gaps(x[k], y[k], r[k]);
            let walled = body[k] && gaps.iter().any(|&g| g < SKIN_M);
            walls_changed |= self.walled[i as usize] != walled;
            self.walled[i as usize] = walled;
            if walled {
                self.walled_list.push(i);
            }
        }
        self.walled_list.sort_unstable();
        if same {
            return walls_changed;
        }
        std::mem::swap(&mut self.sorted, &mut self.fresh);
        for (p, &pair) in self.pairs.iter().enumerate() {
            if self.push[p] > 0.0 || self.touching[p] {
                self.cache.record(pair, self.push[p], self.touching[p]);
            }
        }
        self.cache.commit();
        self.colour_pairs(radius.len());
        self.degree.fill(0);
        for &[i, j] in &self.pairs {
            self.degree[i as usize] += 1;
            self.degree[j as usize] += 1;
        }
        self.max_degree = self.degree.iter().copied().max().unwrap_or(0);
        self.reach.clear();
        self.push.clear();
        self.touching.clear();
        for &[lo, hi] in &self.pairs {
            let (push, touching) = self.cache.get(lo, hi).unwrap_or((0.0, false));
            self.reach.push(radius[lo as usize] + radius[hi as usize]);
            self.push.push(push);
            self.touching.push(touching);
        }
        true
    }
}

impl Contacts {
    /// Sorts the contacts by (lower, higher) robot index: a counting sort on the
    /// lower, then each row (a disc's few partners) by insertion. The order
    /// then depends only on which pairs there are, not on how the robots lay
    /// in the grid, so a rebuild that keeps the same pairs keeps the solver's
    /// order, and the warm-started solve goes on as if nothing happened. (With
    /// the grid's order instead, the solve after a rebuild took 11 to 13 passes
    /// against 4 or 5, as a new order redistributes the pushes of a jam.)
    fn sort_fresh(&mut self, n: usize) {
        self.row_start.clear();
        self.row_start.resize(n + 1, 0);
        for &[lo, _] in &self.fresh {
            self.row_start[lo as usize + 1] += 1;
        }
        for i in 1..self.row_start.len() {
            self.row_start[i] += self.row_start[i - 1];
        }
        std::mem::swap(&mut self.fresh, &mut self.uncoloured);
        self.fresh.clear();
        self.fresh.resize(self.uncoloured.len(), [0, 0]);
        self.row_cursor.clear();
        self.row_cursor.extend_from_slice(&self.row_start[..n]);
        for &pair in &self.uncoloured {
            let k = &mut self.row_cursor[pair[0] as usize];
            self.fresh[*k as usize] = pair;
            *k += 1;
        }
        for i in 0..n {
            let row = &mut self.fresh[self.row_start[i] as usize..self.row_start[i + 1] as usize];
            for a in 1..row.len() {
                let mut b = a;
                while b > 0 && row[b - 1][1] > row[b][1] {
                    row.swap(b - 1, b);
                    b -= 1;
                }
            }
        }
    }

    /// Orders the contacts by block and colour: a greedy colouring in which
    /// no two contacts of one colour share a body (at most 64 colours; a disc
    /// has at most six touching neighbours of its size, so 64 is never reached
    /// in practice, and past it contacts just share the last colour), then the
    /// contacts sorted stably into runs by [`BLOCK_ROBOTS`] block of their
    /// lower robot and by colour. Within a run the Gauss-Seidel steps are
    /// independent, so the processor can overlap them instead of waiting for
    /// each square root and store in turn; and a block's runs go over the same
    /// few hundred robots, whose positions then stay in the nearest cache
    /// (where runs over the whole crowd would go through it once a colour).
    /// Within a run the sorted order is kept.
    fn colour_pairs(&mut self, n: usize) {
        self.colours_used.fill(0);
        self.colour.clear();
        let blocks = n.div_ceil(BLOCK_ROBOTS as usize).max(1);
        self.colour_start.clear();
        self.colour_start.resize(64 * blocks + 1, 0);
        for &[i, j] in &self.sorted {
            let used = self.colours_used[i as usize] | self.colours_used[j as usize];
            let c = (!used).trailing_zeros().min(63);
            self.colours_used[i as usize] |= 1 << c;
            self.colours_used[j as usize] |= 1 << c;
            let run = 64 * (i / BLOCK_ROBOTS) + c;
            self.colour.push(run);
            self.colour_start[run as usize + 1] += 1;
        }
        for c in 1..self.colour_start.len() {
            self.colour_start[c] += self.colour_start[c - 1];
        }
        self.pairs.clear();
        self.pairs.resize(self.sorted.len(), [0, 0]);
        self.row_cursor.clear();
        self.row_cursor
            .extend_from_slice(&self.colour_start[..self.colour_start.len() - 1]);
        for (&pair, &run) in self.sorted.iter().zip(&self.colour) {
            let k = &mut self.row_cursor[run as usize];
            self.pairs[*k as usize] = pair;
            *k += 1;
        }
    }
}

/// A contact's state across a rebuild of the lists: the solver's accumulated
/// push and whether the pair touches. Kept by lower robot index in compressed
/// rows, so that a lookup scans the few partners one disc can have, whatever
/// order the new list comes in.
#[derive(Debug, Clone)]
pub(crate) struct ContactCache {
    /// Partners of robot `i` (all `> i`) are at `start[i]..start[i + 1]`.
    start: Vec<u32>,
    partner: Vec<u32>,
    push: Vec<f64>,
    touching: Vec<bool>,
    cursor: Vec<u32>,
    next: Vec<([u32; 2], f64, bool)>,
}

impl ContactCache {
    /// An empty cache for `n` robots.
    pub(crate) fn new(n: usize) -> ContactCache {
        ContactCache {
            start: vec![0; n + 1],
            partner: Vec::new(),
            push: Vec::new(),
            touching: Vec::new(),
            cursor: vec![0; n],
            next: Vec::new(),
        }
    }

    /// Last substep's push and touch state of pair `lo < hi`.
    #[inline]
    pub(crate) fn get(&self, lo: u32, hi: u32) -> Option<(f64, bool)> {
        let (s, e) = (
            self.start[lo as usize] as usize,
            self.start[lo as usize + 1] as usize,
        );
        self.partner[s..e]
            .iter()
            .position(|&p| p == hi)
            .map(|k| (self.push[s + k], self.touching[s + k]))
    }

    /// Records pair `lo < hi` for the next substep (call [`Self::commit`] after the last).
    #[inline]
    pub(crate) fn record(&mut self, pair: [u32; 2], push: f64, touching: bool) {
        self.next.push((pair, push, touching));
    }

    /// Replaces the cache with what was recorded since the last commit.
    pub(crate) fn commit(&mut self) {
        self.start.fill(0);
        for &([lo, _], _, _) in &self.next {
            self.start[lo as usize + 1] += 1;
        }
        for i in 1..self.start.len() {
            self.start[i] += self.start[i - 1];
        }
        self.cursor
            .copy_from_slice(&self.start[..self.start.len() - 1]);
        let len = self.next.len();
        self.partner.resize(len, 0);
        self.push.resize(len, 0.0);
        self.touching.resize(len, false);
        for &([lo, hi], push, touching) in &self.next {
            let k = &mut self.cursor[lo as usize];
            let slot = *k as usize;
            *k += 1;
            self.partner[slot] = hi;
            self.push[slot] = push;
            self.touching[slot] = touching;
        }
        self.next.clear();
    }

    /// Pairs recorded at the last commit.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.partner.len()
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
    fn contacts_and_near_pairs_are_told_apart_and_state_survives_rebuild() {
        let mut g = Grid::new(Point2::origin(), Point2::new(4.0, 4.0), 0.5, 4);
        // 0-1 bodies 0.36 apart (contact, within skin), 1-2 bodies 0.45 apart
        // (near), 2-3 a body and an ideal point 0.1 apart (near).
        let x = [1.0, 1.36, 1.81, 1.91];
        let (y, r, body) = ([1.0; 4], [0.17, 0.17, 0.17, 0.0], [true, true, true, false]);
        g.build(&x, &y, &r, &body);
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(4.0, 4.0),
        });
        let mut c = Contacts::new(4);
        c.rebuild(&g, &walls, &r);
        let sorted = |v: &Vec<[u32; 2]>| {
            let mut v = v.clone();
            v.sort_unstable();
            v
        };
        assert_eq!(c.pairs, vec![[0, 1]]);
        assert_eq!(c.reach, vec![0.34]);
        assert_eq!(c.max_degree, 1);
        assert_eq!(
            (c.push.clone(), c.touching.clone()),
            (vec![0.0], vec![false])
        );
        assert_eq!(c.walled, vec![false; 4]);
        assert_eq!(sorted(&c.near), vec![[1, 2], [2, 3]]);
        // The solver and events wrote state; robot 2 moves next to robot 1.
        c.push[0] = 0.25;
        c.touching[0] = true;
        // and the -x wall is within the skin of robot 0
        let walls = Walls::new(&Field {
            min: Point2::new(0.81, 0.0),
            max: Point2::new(4.0, 4.0),
        });
        g.build(&[1.0, 1.36, 1.7, 1.91], &y, &r, &body);
        c.rebuild(&g, &walls, &r);
        assert_eq!(c.walled, vec![true, false, false, false]);
        assert_eq!(c.walled_list, vec![0]);
        assert_eq!(sorted(&c.pairs), vec![[0, 1], [1, 2]]);
        let k = c.pairs.iter().position(|p| *p == [0, 1]).unwrap();
        assert_eq!((c.push[k], c.touching[k]), (0.25, true));
        assert_eq!((c.push[1 - k], c.touching[1 - k]), (0.0, false));
    }

    #[test]
    fn contact_order_is_sorted_coloured_and_independent_of_the_grid() {
        // A jittered hexagonal patch of touching Creates, listed twice from
        // grids of different cell sizes (so traversed in different orders).
        let mut rng = swarm::rng::Stream::new(3, "test", "patch");
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for k in 0..200 {
            let (c, r) = ((k % 20) as f64, (k / 20) as f64);
            x.push(0.5 + 0.345 * (c + 0.5 * (r % 2.0)) + 0.003 * rng.uniform());
            y.push(0.5 + 0.345 * 0.866 * r + 0.003 * rng.uniform());
        }
        let (r, body) = (vec![0.17; 200], vec![true; 200]);
        let walls = Walls::new(&Field {
            min: Point2::new(0.0, 0.0),
            max: Point2::new(8.0, 5.0),
        });
        let list = |cell: f64| {
            let mut g = Grid::new(Point2::origin(), Point2::new(8.0, 5.0), cell, 200);
            g.build(&x, &y, &r, &body);
            let mut c = Contacts::new(200);
            c.rebuild(&g, &walls, &r);
            c
        };
        let (a, b) = (list(0.39), list(0.8));
        assert!(a.pairs.len() > 400, "{}", a.pairs.len());
        assert_eq!(
            a.pairs, b.pairs,
            "the order is the pair set's, not the grid's"
        );
        // Each colour's run shares no body, and is sorted.
        let runs = a.colour_start.windows(2).filter(|w| w[1] > w[0]).count();
        assert!((3..=12).contains(&runs), "{runs} colours");
        for w in a.colour_start.windows(2) {
            let run = &a.pairs[w[0] as usize..w[1] as usize];
            let mut bodies: Vec<u32> = run.iter().flatten().copied().collect();
            bodies.sort_unstable();
            assert!(
                bodies.windows(2).all(|b| b[0] < b[1]),
                "a body twice in a colour"
            );
            assert!(
                run.windows(2).all(|p| p[0] < p[1]),
                "unsorted within a colour"
            );
        }
        assert_eq!(*a.colour_start.last().unwrap() as usize, a.pairs.len());
    }

    #[test]
    fn a_rebuild_that_finds_the_same_pairs_keeps_the_list() {
        // A patch listed, its contacts given state; the robots then shift (as
        // a jam creeps) without making or breaking a pair: the rebuild keeps
        // the list as it was, order and state. One more pair: a new list.
        let n = 60;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for k in 0..n {
            let (c, r) = ((k % 10) as f64, (k / 10) as f64);
            x.push(1.0 + 0.35 * (c + 0.5 * (r % 2.0)));
            y.push(1.0 + 0.35 * 0.866 * r);
        }
        let (r, body) = (vec![0.17; n], vec![true; n]);
        let walls = Walls::new(&field(0.0, 0.0, 8.0, 5.0));
        let mut g = Grid::new(Point2::origin(), Point2::new(8.0, 5.0), 0.44, n);
        let mut c = Contacts::new(n);
        g.build(&x, &y, &r, &body);
        assert!(c.rebuild(&g, &walls, &r), "the first list is new");
        for (p, push) in c.push.iter_mut().enumerate() {
            *push = p as f64;
        }
        let (pairs, push) = (c.pairs.clone(), c.push.clone());
        for (k, xi) in x.iter_mut().enumerate() {
            *xi += 0.01 * (k % 3) as f64;
        }
        g.build(&x, &y, &r, &body);
        assert!(!c.rebuild(&g, &walls, &r), "same pairs, same walls");
        assert_eq!((&c.pairs, &c.push), (&pairs, &push));
        x[0] = x[1] - 0.3;
        x[11] = x[1] - 0.05;
        g.build(&x, &y, &r, &body);
        assert!(c.rebuild(&g, &walls, &r));
        assert_ne!(c.pairs.len(), pairs.len());
        // Every surviving pair kept its state.
        for (p, pair) in c.pairs.iter().enumerate() {
            if let Some(old) = pairs.iter().position(|q| q == pair) {
                assert_eq!(c.push[p], push[old]);
            }
        }
    }

    #[test]
    fn cache_finds_what_was_recorded_in_any_order() {
        let mut c = ContactCache::new(5);
        for (pair, push) in [([3, 4], 0.3), ([0, 2], 0.1), ([0, 1], 0.2), ([2, 3], 0.0)] {
            c.record(pair, push, push > 0.0);
        }
        c.commit();
        assert_eq!(c.len(), 4);
        assert_eq!(c.get(0, 1), Some((0.2, true)));
        assert_eq!(c.get(0, 2), Some((0.1, true)));
        assert_eq!(c.get(2, 3), Some((0.0, false)));
        assert_eq!(c.get(3, 4), Some((0.3, true)));
        assert_eq!(c.get(1, 2), None);
        c.commit();
        assert_eq!(
            c.get(0, 1),
            None,
            "a commit with nothing recorded empties it"
        );
    }
}
