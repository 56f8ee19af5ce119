//! Broad phase: which pairs of robots are near enough to be worth testing.
//!
//! A uniform grid over the field, rebuilt every substep by a counting sort of
//! the robots by cell. The sort also gathers positions and radii into arrays in
//! cell order (`x`, `y`, `radius`), which the narrow phase and the solver then
//! work on: neighbours are neighbours in memory too. No allocation after
//! construction.
//!
//! Cells are at least as wide as the largest contact distance, so any two
//! robots closer than a cell are in the same or adjacent cells. The grid has an
//! empty column on each side and an empty row on top, so that for a robot in
//! cell `(cx, cy)` the cells still to visit form two runs contiguous in the
//! sorted arrays: the rest of its own cell with cell `(cx+1, cy)`, and the
//! three cells `(cx-1..=cx+1, cy+1)`. Each pair is visited exactly once.
//! Robots outside the grid's extent are counted in its border cells; clamping
//! never separates two neighbours, it only makes those cells fuller.

use nalgebra::Point2;
use std::ops::Range;

/// The grid and the robots sorted into it.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    origin: Point2<f64>,
    cell_m: f64,
    inv_cell: f64,
    /// Data columns and rows (without padding).
    cols: usize,
    rows: usize,
    /// Cells per row including the two padding columns.
    stride: usize,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted slots of cell `c`.
    cell_start: Vec<u32>,
    cursor: Vec<u32>,
    cell_of: Vec<u32>,
    /// Sorted slot -> robot index, and robot index -> sorted slot.
    pub(crate) order: Vec<u32>,
    pub(crate) slot: Vec<u32>,
    /// Positions and radii in sorted order.
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) radius: Vec<f64>,
    /// Whether the robot in this slot has a body (takes part in contacts).
    pub(crate) body: Vec<bool>,
}

impl Grid {
    /// A grid over the rectangle `min..max` with cells at least `min_cell_m` wide,
    /// for `n` robots. Cells widen until there are at most `max(4 n, 64)` of them, so
    /// that memory and the per-substep clearing stay proportional to `n` however
    /// big the field. A degenerate rectangle gets one cell row or column.
    pub(crate) fn new(min: Point2<f64>, max: Point2<f64>, min_cell_m: f64, n: usize) -> Grid {
        let width = (max.x - min.x).max(0.0);
        let height = (max.y - min.y).max(0.0);
        let max_cells = (4 * n).max(64);
        let mut cell = if min_cell_m.is_finite() && min_cell_m > 0.0 {
            min_cell_m
        } else {
            1.0
        };
        cell = cell.max((width * height / max_cells as f64).sqrt());
        let dims = |cell: f64| {
            (
                ((width / cell).ceil() as usize).max(1),
                ((height / cell).ceil() as usize).max(1),
            )
        };
        let (mut cols, mut rows) = dims(cell);
        while cols.saturating_mul(rows) > max_cells {
            cell *= 1.5;
            (cols, rows) = dims(cell);
        }
        let stride = cols + 2;
        let cells = stride * (rows + 1);
        Grid {
            origin: min,
            cell_m: cell,
            inv_cell: 1.0 / cell,
            cols,
            rows,
            stride,
            cell_start: vec![0; cells + 1],
            cursor: vec![0; cells],
            cell_of: vec![0; n],
            order: vec![0; n],
            slot: vec![0; n],
            x: vec![0.0; n],
            y: vec![0.0; n],
            radius: vec![0.0; n],
            body: vec![false; n],
        }
    }

    /// Width of a cell: pairs closer than this are always visited.
    pub(crate) fn cell_m(&self) -> f64 {
        self.cell_m
    }

    #[inline]
    fn column_row(&self, x: f64, y: f64) -> (usize, usize) {
        // `as` truncates toward zero and saturates (anything negative or NaN
        // -> 0), which for the cells that exist is `floor`: no position can
        // index out of the grid, and no call to the library's `floor` (a
        // function call where the target has no rounding instruction).
        let cx = (((x - self.origin.x) * self.inv_cell) as usize).min(self.cols - 1);
        let cy = (((y - self.origin.y) * self.inv_cell) as usize).min(self.rows - 1);
        (cx, cy)
    }

    fn cell_index(&self, cx: usize, cy: usize) -> usize {
        cy * self.stride + cx + 1
    }

    /// Sorts the robots into cells (stable: by index within a cell) and gathers
    /// their positions, radii and body flags in that order.
    pub(crate) fn build(&mut self, x: &[f64], y: &[f64], radius: &[f64], body: &[bool]) {
        self.cell_start.fill(0);
        for i in 0..x.len() {
            let (cx, cy) = self.column_row(x[i], y[i]);
            let c = self.cell_index(cx, cy);
            self.cell_of[i] = c as u32;
            self.cell_start[c + 1] += 1;
        }
        for c in 1..self.cell_start.len() {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        self.cursor
            .copy_from_slice(&self.cell_start[..self.cell_start.len() - 1]);
        for i in 0..x.len() {
            let c = self.cell_of[i] as usize;
            let k = self.cursor[c] as usize;
            self.cursor[c] += 1;
            self.order[k] = i as u32;
            self.slot[i] = k as u32;
            self.x[k] = x[i];
            self.y[k] = y[i];
            self.radius[k] = radius[i];
            self.body[k] = body[i];
        }
    }

    /// Calls `f(a, b)` for every pair of sorted slots `a < b` in the same or
    /// adjacent cells, each pair once, in a deterministic order: the pairs of
    /// [`Self::for_each_neighbour_run`], one by one, for the tests.
    #[cfg(test)]
    pub(crate) fn for_each_neighbour_pair(&self, mut f: impl FnMut(u32, u32)) {
        self.for_each_neighbour_run(|a, same, up| {
            for b in same.chain(up) {
                f(a as u32, b as u32);
            }
        });
    }

    /// Calls `f(a, same, up)` for every sorted slot `a`, with the slots `b >
    /// a` in the same or adjacent cells (each pair once, in a deterministic
    /// order): `same`, the rest of its cell and the next cell of its row, and
    /// `up`, the three cells above. For callers that look up slot `a` once
    /// for all its partners.
    #[inline]
    pub(crate) fn for_each_neighbour_run(
        &self,
        mut f: impl FnMut(usize, Range<usize>, Range<usize>),
    ) {
        let start = &self.cell_start;
        for cy in 0..self.rows {
            for cx in 0..self.cols {
                let c = self.cell_index(cx, cy);
                let (lo, hi) = (start[c] as usize, start[c + 1] as usize);
                if lo == hi {
                    continue;
                }
                let same_row_end = start[c + 2] as usize;
                let up = c + self.stride;
                let (up_lo, up_hi) = (start[up - 1] as usize, start[up + 2] as usize);
                for a in lo..hi {
                    f(a, a + 1..same_row_end, up_lo..up_hi);
                }
            }
        }
    }

    /// Calls `f(slot)` for every sorted slot whose cell overlaps the square of
    /// half-width `reach` around `(x, y)`: every robot whose centre is within
    /// `reach`, and some farther (the caller measures). Each row of cells is one run
    /// of slots. For range sensing: the bodies a ring of beams may meet
    /// ([`crate::sensing`]).
    pub(crate) fn for_each_within(&self, x: f64, y: f64, reach: f64, mut f: impl FnMut(usize)) {
        let (cx0, cy0) = self.column_row(x - reach, y - reach);
        let (cx1, cy1) = self.column_row(x + reach, y + reach);
        for cy in cy0..=cy1 {
            let lo = self.cell_start[self.cell_index(cx0, cy)] as usize;
            let hi = self.cell_start[self.cell_index(cx1, cy) + 1] as usize;
            (lo..hi).for_each(&mut f);
        }
    }

    /// The smallest squared centre distance between two robots, if it is below
    /// `bound2`; otherwise `bound2`. Searches square rings of cells outward from
    /// each robot, stopping once a ring cannot hold anything closer than the best
    /// so far. For the substeps when no pair is within a cell of each other.
    pub(crate) fn closest_pair_d2(&self, bound2: f64) -> f64 {
        let mut best2 = bound2;
        let n = self.x.len();
        let max_ring = self.cols.max(self.rows);
        for a in 0..n {
            let (cx, cy) = self.column_row(self.x[a], self.y[a]);
            for ring in 0..=max_ring {
                if ring >= 1 {
                    let reach = (ring - 1) as f64 * self.cell_m;
                    if reach * reach >= best2 {
                        break;
                    }
                }
                let (x0, x1) = (cx as isize - ring as isize, cx as isize + ring as isize);
                let (y0, y1) = (cy as isize - ring as isize, cy as isize + ring as isize);
                let mut visit = |gx: isize, gy: isize| {
                    let c = self.cell_index(gx as usize, gy as usize);
                    for b in self.cell_start[c] as usize..self.cell_start[c + 1] as usize {
                        if b > a {
                            let dx = self.x[b] - self.x[a];
                            let dy = self.y[b] - self.y[a];
                            best2 = best2.min(dx * dx + dy * dy);
                        }
                    }
                };
                let (last_col, last_row) = (self.cols as isize - 1, self.rows as isize - 1);
                for gy in y0.max(0)..=y1.min(last_row) {
                    if gy == y0 || gy == y1 {
                        for gx in x0.max(0)..=x1.min(last_col) {
                            visit(gx, gy);
                        }
                    } else {
                        // Inside rows only the two end cells belong to the ring.
                        if x0 >= 0 {
                            visit(x0, gy);
                        }
                        if x1 <= last_col && x1 != x0 {
                            visit(x1, gy);
                        }
                    }
                }
            }
        }
        best2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm::rng::Stream;

    fn scatter(n: usize, side: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut s = Stream::new(seed, "test", "scatter");
        // some robots outside the grid on purpose
        let x = (0..n)
            .map(|_| s.uniform() * side * 1.2 - 0.1 * side)
            .collect();
        let y = (0..n)
            .map(|_| s.uniform() * side * 1.2 - 0.1 * side)
            .collect();
        (x, y)
    }

    fn grid_for(x: &[f64], y: &[f64], side: f64, cell: f64) -> Grid {
        let n = x.len();
        let mut g = Grid::new(Point2::origin(), Point2::new(side, side), cell, n);
        g.build(x, y, &vec![0.1; n], &vec![true; n]);
        g
    }

    #[test]
    fn visits_every_close_pair_exactly_once() {
        let (x, y) = scatter(600, 6.0, 1);
        let g = grid_for(&x, &y, 6.0, 0.35);
        let c2 = g.cell_m() * g.cell_m();
        let mut seen = std::collections::HashMap::new();
        g.for_each_neighbour_pair(|a, b| {
            assert!(a < b);
            let (i, j) = (g.order[a as usize], g.order[b as usize]);
            *seen.entry((i.min(j), i.max(j))).or_insert(0) += 1;
        });
        assert!(seen.values().all(|&k| k == 1), "a pair visited twice");
        let mut close = 0;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let d2 = (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2);
                if d2 < c2 {
                    close += 1;
                    assert!(seen.contains_key(&(i as u32, j as u32)), "missed {i} {j}");
                }
            }
        }
        assert!(close > 100, "test has too few close pairs: {close}");
    }

    #[test]
    fn sorted_arrays_are_a_permutation() {
        let (x, y) = scatter(300, 5.0, 2);
        let g = grid_for(&x, &y, 5.0, 0.35);
        let mut order = g.order.clone();
        order.sort_unstable();
        assert_eq!(order, (0..300).collect::<Vec<u32>>());
        for k in 0..300 {
            assert_eq!(g.x[k], x[g.order[k] as usize]);
            assert_eq!(g.y[k], y[g.order[k] as usize]);
        }
    }

    #[test]
    fn closest_pair_matches_brute_force() {
        for seed in 0..5 {
            let (x, y) = scatter(40, 10.0, seed);
            let g = grid_for(&x, &y, 10.0, 0.35);
            let mut brute = f64::INFINITY;
            for i in 0..x.len() {
                for j in i + 1..x.len() {
                    brute = brute.min((x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2));
                }
            }
            assert_eq!(g.closest_pair_d2(f64::INFINITY), brute);
            assert_eq!(
                g.closest_pair_d2(brute * 0.5),
                brute * 0.5,
                "bound respected"
            );
        }
    }

    #[test]
    fn huge_field_keeps_cells_bounded() {
        let g = Grid::new(Point2::origin(), Point2::new(1e6, 1e-3), 0.35, 10);
        assert!(g.cell_start.len() <= 64 * 2 + 200);
        let g = Grid::new(Point2::origin(), Point2::new(1e4, 1e4), 0.35, 10);
        assert!(g.cols * g.rows <= 64);
    }
}
