//! Neighbour graphs: the named shapes of a topology file, and what the shape of a graph
//! means for the rendezvous (does the team meet at one point, and at which).
//!
//! An edge `(from, to)` means `to` hears `from`: information flows from `from` to `to`.
//! The team can agree on one meeting point only if some robot's information reaches every
//! other robot (the graph has a spanning tree rooted there). If the graph is directed and
//! some robot is heard by more or fewer robots than it hears, the team's meeting point
//! minimises a weighted sum of squared distances, weighted by the left Perron eigenvector
//! of the graph's Laplacian ([`Graph::consensus_weights`]), not the plain sum.

use super::model::{Graph, RobotSpec};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// A named graph shape. Robots are taken in increasing order of id.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// `id_1 - id_2 - ... - id_n`; directed: each hears the one before it.
    Chain,
    /// A chain closed from the last back to the first (three robots or more).
    Ring,
    /// Every robot linked to the `center`; directed: the others hear the centre.
    Star {
        /// The hub's id.
        center: u32,
    },
    /// Every ordered pair (no direction to choose).
    Complete,
    /// Robots whose start positions are at most `radius_m` apart hear each other. The
    /// graph is fixed at the start; it does not follow the robots.
    Disk {
        /// Link distance, metres.
        radius_m: f64,
    },
}

impl Graph {
    /// The graph of `shape` over `robots`. `directed` orients chains, rings and stars;
    /// complete and disk graphs are always both ways. Edges come sorted and without
    /// repeats; a star whose centre is not among the robots has no edges.
    pub fn from_shape(shape: Shape, robots: &[RobotSpec], directed: bool) -> Self {
        let mut sorted: Vec<&RobotSpec> = robots.iter().collect();
        sorted.sort_by_key(|r| r.id);
        sorted.dedup_by_key(|r| r.id);
        let ids: Vec<u32> = sorted.iter().map(|r| r.id).collect();
        let mut edges = Vec::new();
        let mut link = |a: u32, b: u32, both: bool| {
            if a != b {
                edges.push((a, b));
                if both {
                    edges.push((b, a));
                }
            }
        };
        match shape {
            Shape::Chain | Shape::Ring => {
                for w in ids.windows(2) {
                    link(w[0], w[1], !directed);
                }
                if shape == Shape::Ring && ids.len() > 2 {
                    link(ids[ids.len() - 1], ids[0], !directed);
                }
            }
            Shape::Star { center } => {
                if ids.contains(&center) {
                    for &id in &ids {
                        link(center, id, !directed);
                    }
                }
            }
            Shape::Complete => {
                for &a in &ids {
                    for &b in &ids {
                        link(a, b, false);
                    }
                }
            }
            Shape::Disk { radius_m } => {
                for (i, a) in sorted.iter().enumerate() {
                    for b in &sorted[i + 1..] {
                        if (a.start - b.start).norm() <= radius_m {
                            link(a.id, b.id, true);
                        }
                    }
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        Graph { edges }
    }

    /// Edges between robots of `ids` only, as index pairs into `ids` (sorted, deduplicated).
    fn indexed(&self, ids: &[u32]) -> (Vec<u32>, Vec<(usize, usize)>) {
        let mut ids = ids.to_vec();
        ids.sort_unstable();
        ids.dedup();
        let index: BTreeMap<u32, usize> = ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
        let mut e: Vec<(usize, usize)> = self
            .edges
            .iter()
            .filter(|(a, b)| a != b)
            .filter_map(|(a, b)| Some((*index.get(a)?, *index.get(b)?)))
            .collect();
        e.sort_unstable();
        e.dedup();
        (ids, e)
    }

    /// The strongly connected components (groups of robots that all hear each other,
    /// directly or not) of the graph over sorted `ids`, each sorted, in order of their
    /// smallest id, and whether each is a source (hears no robot outside itself).
    /// Kosaraju's algorithm, iterative: linear in robots plus edges.
    fn components(&self, ids: &[u32]) -> (Vec<u32>, Vec<(Vec<u32>, bool)>) {
        let (ids, edges) = self.indexed(ids);
        let n = ids.len();
        let mut out = vec![Vec::new(); n];
        let mut inc = vec![Vec::new(); n];
        for &(a, b) in &edges {
            out[a].push(b);
            inc[b].push(a);
        }
        // Post-order of a depth-first search along the edges.
        let mut order = Vec::with_capacity(n);
        let mut seen = vec![false; n];
        for s in 0..n {
            if seen[s] {
                continue;
            }
            seen[s] = true;
            let mut stack = vec![(s, 0usize)];
            while let Some(top) = stack.last_mut() {
                let v = top.0;
                if let Some(&w) = out[v].get(top.1) {
                    top.1 += 1;
                    if !seen[w] {
                        seen[w] = true;
                        stack.push((w, 0));
                    }
                } else {
                    order.push(v);
                    stack.pop();
                }
            }
        }
        // Against the edges, in reverse post-order: each search is one component.
        let mut comp = vec![usize::MAX; n];
        let mut count = 0;
        for &s in order.iter().rev() {
            if comp[s] != usize::MAX {
                continue;
            }
            comp[s] = count;
            let mut stack = vec![s];
            while let Some(v) = stack.pop() {
                for &w in &inc[v] {
                    if comp[w] == usize::MAX {
                        comp[w] = count;
                        stack.push(w);
                    }
                }
            }
            count += 1;
        }
        let mut members = vec![Vec::new(); count];
        for (v, &c) in comp.iter().enumerate() {
            members[c].push(ids[v]);
        }
        let mut source = vec![true; count];
        for &(a, b) in &edges {
            if comp[a] != comp[b] {
                source[comp[b]] = false;
            }
        }
        let mut groups: Vec<(Vec<u32>, bool)> = members.into_iter().zip(source).collect();
        groups.sort_by_key(|(m, _)| m[0]); // ids are sorted, so m[0] is the smallest
        (ids, groups)
    }

    /// The robots of `ids` whose information reaches all the others (the possible roots
    /// of a spanning tree), sorted. Empty when the graph has no spanning tree.
    pub fn roots(&self, ids: &[u32]) -> Vec<u32> {
        let mut sources = self.isolated_groups(ids);
        if sources.len() == 1 {
            sources.pop().unwrap_or_default()
        } else {
            Vec::new()
        }
    }

    /// Whether some robot's information reaches every other robot of `ids`.
    pub fn has_spanning_tree(&self, ids: &[u32]) -> bool {
        ids.is_empty() || self.isolated_groups(ids).len() == 1
    }

    /// The groups of robots that hear nobody outside their group (the source strongly
    /// connected components), each sorted, in order of their smallest id. One group
    /// exactly when the graph has a spanning tree; its robots are then the roots.
    pub fn isolated_groups(&self, ids: &[u32]) -> Vec<Vec<u32>> {
        self.components(ids)
            .1
            .into_iter()
            .filter(|(_, source)| *source)
            .map(|(m, _)| m)
            .collect()
    }

    /// The robots of `ids` that hear a different number of robots than hear them
    /// (in-degree != out-degree), with (hears, heard by), sorted by id. Empty for a
    /// balanced graph, which every undirected graph is.
    pub fn unbalanced(&self, ids: &[u32]) -> Vec<(u32, usize, usize)> {
        let (ids, edges) = self.indexed(ids);
        let mut hears = vec![0usize; ids.len()];
        let mut heard = vec![0usize; ids.len()];
        for &(a, b) in &edges {
            heard[a] += 1;
            hears[b] += 1;
        }
        (0..ids.len())
            .filter(|&i| hears[i] != heard[i])
            .map(|i| (ids[i], hears[i], heard[i]))
            .collect()
    }

    /// The weights `w` (summing to 1, in the order of sorted `ids`) with `w^T L = 0`, where
    /// `L = D_in - A` is the Laplacian of the graph (`A[i][j] = 1` when `i` hears `j`): the
    /// weighted mean `sum w_i x_i` that the consensus term keeps, so the team's meeting
    /// point minimises `sum_i w_i dist(x, X_i)^2`. All `1/n` for a balanced graph; zero
    /// for robots outside the root group. `None` when the graph has no spanning tree
    /// (the weights are then not unique) or the decomposition fails. Cubic in the number
    /// of robots (an SVD).
    pub fn consensus_weights(&self, ids: &[u32]) -> Option<Vec<f64>> {
        if !self.has_spanning_tree(ids) {
            return None;
        }
        let (ids, edges) = self.indexed(ids);
        let n = ids.len();
        if n == 0 {
            return None;
        }
        let mut l = DMatrix::<f64>::zeros(n, n);
        for &(from, to) in &edges {
            l[(to, from)] -= 1.0;
            l[(to, to)] += 1.0;
        }
        // The left null vector of L is the right null vector of L^T.
        let svd = l.transpose().try_svd(false, true, 1e-12, 10_000)?;
        let v_t = svd.v_t.as_ref()?;
        let (k, _) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))?;
        let v = v_t.row(k);
        let sum: f64 = v.iter().sum();
        if sum.abs() < 1e-12 {
            return None;
        }
        Some(
            v.iter()
                .map(|x| {
                    let w = x / sum;
                    if w.abs() < 1e-12 {
                        0.0
                    } else {
                        w
                    }
                })
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(edges: &[(u32, u32)]) -> Graph {
        Graph {
            edges: edges.to_vec(),
        }
    }

    #[test]
    fn weights_of_a_balanced_graph_are_equal() {
        let ring = g(&[(1, 2), (2, 3), (3, 1)]);
        let w = ring.consensus_weights(&[1, 2, 3]).unwrap();
        for x in w {
            assert!((x - 1.0 / 3.0).abs() < 1e-12);
        }
    }

    #[test]
    fn weights_of_an_unbalanced_graph_satisfy_wl_zero() {
        // 1 <-> 2, 1 -> 3, 3 -> 2: 3 hears only 1 and is heard by 2.
        let gr = g(&[(1, 2), (2, 1), (1, 3), (3, 2)]);
        let w = gr.consensus_weights(&[1, 2, 3]).unwrap();
        // Check w^T L = 0 by hand: column j of L: L[j][j] = in-degree(j), L[i][j] = -1 if i hears j.
        let ids = [1u32, 2, 3];
        for (j, &idj) in ids.iter().enumerate() {
            let mut s = 0.0;
            for (i, &idi) in ids.iter().enumerate() {
                let lij = if i == j {
                    gr.in_neighbours(idi).len() as f64
                } else if gr.in_neighbours(idi).contains(&idj) {
                    -1.0
                } else {
                    0.0
                };
                s += w[i] * lij;
            }
            assert!(s.abs() < 1e-12, "column {j}: {s}");
        }
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Robot 1 is heard by two robots and hears one: it weighs most. By hand: (1/2, 1/4, 1/4).
        assert!((w[0] - 0.5).abs() < 1e-12, "{w:?}");
        assert!((w[1] - 0.25).abs() < 1e-12 && (w[2] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn a_directed_star_weighs_only_its_centre() {
        let star = g(&[(1, 2), (1, 3)]);
        let w = star.consensus_weights(&[1, 2, 3]).unwrap();
        assert_eq!(w, vec![1.0, 0.0, 0.0]);
        assert_eq!(star.roots(&[1, 2, 3]), vec![1]);
    }

    #[test]
    fn roots_are_the_source_component() {
        // 1 <-> 2 feed 3, which feeds 4; 5 is on its own.
        let gr = g(&[(1, 2), (2, 1), (2, 3), (3, 4)]);
        assert_eq!(gr.roots(&[1, 2, 3, 4]), vec![1, 2]);
        assert!(gr.has_spanning_tree(&[1, 2, 3, 4]));
        assert!(!gr.has_spanning_tree(&[1, 2, 3, 4, 5]));
        assert_eq!(
            gr.isolated_groups(&[1, 2, 3, 4, 5]),
            vec![vec![1, 2], vec![5]]
        );
        // A long directed chain (no recursion to overflow).
        let chain = Graph {
            edges: (0..100_000).map(|i| (i, i + 1)).collect(),
        };
        let ids: Vec<u32> = (0..=100_000).collect();
        assert_eq!(chain.roots(&ids), vec![0]);
    }

    #[test]
    fn two_islands_have_no_spanning_tree_and_no_weights() {
        let gr = g(&[(1, 2), (2, 1), (3, 4), (4, 3)]);
        assert!(!gr.has_spanning_tree(&[1, 2, 3, 4]));
        assert_eq!(
            gr.isolated_groups(&[1, 2, 3, 4]),
            vec![vec![1, 2], vec![3, 4]]
        );
        assert_eq!(gr.consensus_weights(&[1, 2, 3, 4]), None);
    }
}
