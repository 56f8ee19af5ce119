//! `[graph]`: a named shape or a list of edges, and the warnings about what the graph
//! means for the rendezvous.

use super::robots::Robot;
use super::units::{show3, Dim, Rule};
use super::{Checker, Span};
use crate::topology::graph::Shape;
use crate::topology::model::*;
use crate::topology::raw::*;

/// Above this many robots the consensus weights of an unbalanced graph are not computed
/// (an SVD of the n x n Laplacian).
const MAX_ROBOTS_FOR_WEIGHTS: usize = 256;

/// A shape as `graph.shape` names it, before its parameters are read.
#[derive(Clone, Copy, PartialEq)]
enum Named {
    Chain,
    Ring,
    Star,
    Complete,
    Disk,
}

/// The names of `graph.shape`.
const SHAPES: &[(&str, Named)] = &[
    ("chain", Named::Chain),
    ("ring", Named::Ring),
    ("star", Named::Star),
    ("complete", Named::Complete),
    ("disk", Named::Disk),
];

impl Checker<'_> {
    pub(super) fn graph(&mut self, g: &S<RawGraph>, robots: Option<&[Robot]>) -> Option<Graph> {
        let r = g.get_ref();
        let ids: Option<Vec<u32>> = robots.map(|rs| rs.iter().map(|r| r.spec.id).collect());
        // Unknown robots are reported only when all robots were read.
        let known = |id: i64| -> Option<Option<u32>> {
            let ids = ids.as_ref()?;
            Some(u32::try_from(id).ok().filter(|i| ids.contains(i)))
        };
        let directed = r.directed.as_ref().map(|d| *d.get_ref());
        let graph = match (&r.shape, &r.edges) {
            (Some(_), Some(e)) => {
                self.err(&e.span(), "graph: give either `shape` or `edges`, not both");
                return None;
            }
            (None, None) => {
                let shapes: Vec<String> = SHAPES.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                self.err(
                    &g.span(),
                    format!(
                        "graph: missing `shape` ({}) or `edges = [[from, to], ...]`",
                        shapes.join(", ")
                    ),
                );
                return None;
            }
            (None, Some(e)) => {
                if let Some(c) = &r.center {
                    self.err(&c.span(), "graph.center applies only to shape = \"star\"");
                }
                if let Some(c) = &r.radius {
                    self.err(&c.span(), "graph.radius applies only to shape = \"disk\"");
                }
                let mut edges = Vec::new();
                let mut listed = std::collections::HashSet::new();
                let mut ok = true;
                for pair in e.get_ref() {
                    let (a, b) = (&pair.get_ref().0, &pair.get_ref().1);
                    if a.get_ref() == b.get_ref() {
                        self.err(
                            &pair.span(),
                            format!(
                                "graph edge [{0}, {0}] is a self-loop: a robot always knows its own pose",
                                a.get_ref()
                            ),
                        );
                        ok = false;
                        continue;
                    }
                    let end = |me: &mut Self, v: &S<i64>| -> Option<u32> {
                        let id = known(*v.get_ref())?;
                        if id.is_none() {
                            me.err(
                                &v.span(),
                                format!(
                                    "graph edge names robot {}, which is not in the file",
                                    v.get_ref()
                                ),
                            );
                        }
                        id
                    };
                    let from = end(self, a);
                    let to = end(self, b);
                    let (Some(from), Some(to)) = (from, to) else {
                        ok = false;
                        continue;
                    };
                    if !listed.insert((from, to)) {
                        self.warn(
                            &pair.span(),
                            format!("graph edge [{from}, {to}] is listed twice"),
                        );
                    }
                    edges.push((from, to));
                    if directed == Some(false) {
                        edges.push((to, from));
                    }
                }
                if !ok {
                    return None;
                }
                edges.sort_unstable();
                edges.dedup();
                Graph { edges }
            }
            (Some(shape), None) => {
                let kind = self.keyword(shape, "graph shape", SHAPES)?;
                if kind != Named::Star {
                    if let Some(c) = &r.center {
                        self.err(&c.span(), "graph.center applies only to shape = \"star\"");
                        return None;
                    }
                }
                if kind != Named::Disk {
                    if let Some(c) = &r.radius {
                        self.err(&c.span(), "graph.radius applies only to shape = \"disk\"");
                        return None;
                    }
                }
                let undirected = matches!(kind, Named::Complete | Named::Disk);
                if undirected && directed == Some(true) {
                    let span = r.directed.as_ref().map_or(g.span(), |d| d.span());
                    self.err(
                        &span,
                        format!(
                            "a {} graph has no direction: remove `directed`",
                            self.src.slice(&shape.span()).trim_matches('"')
                        ),
                    );
                    return None;
                }
                let shape = match kind {
                    Named::Chain => Shape::Chain,
                    Named::Ring => Shape::Ring,
                    Named::Star => {
                        let Some(c) = &r.center else {
                            self.err(&g.span(), "graph: a star needs `center = <robot id>`");
                            return None;
                        };
                        let Some(center) = known(*c.get_ref())? else {
                            self.err(
                                &c.span(),
                                format!(
                                    "graph.center names robot {}, which is not in the file",
                                    c.get_ref()
                                ),
                            );
                            return None;
                        };
                        Shape::Star { center }
                    }
                    Named::Complete => Shape::Complete,
                    Named::Disk => {
                        let Some(rad) = &r.radius else {
                            self.err(
                                &g.span(),
                                "graph: a disk graph needs `radius`, the link distance",
                            );
                            return None;
                        };
                        Shape::Disk {
                            radius_m: self.num(rad, "graph.radius", Dim::Length, Rule::Positive)?,
                        }
                    }
                };
                let specs: Vec<RobotSpec> = robots?.iter().map(|r| r.spec.clone()).collect();
                Graph::from_shape(shape, &specs, directed.unwrap_or(false))
            }
        };
        self.graph_warnings(&graph, ids.as_deref()?, &g.span());
        Some(graph)
    }

    fn graph_warnings(&mut self, graph: &Graph, ids: &[u32], span: &Span) {
        if !graph.has_spanning_tree(ids) {
            let groups: Vec<String> = graph
                .isolated_groups(ids)
                .iter()
                .map(|g| {
                    format!(
                        "{{{}}}",
                        g.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
                    )
                })
                .collect();
            self.warn(
                span,
                format!(
                    "the graph has no spanning tree: no robot's pose reaches all the others (following edges from -> to), so the team need not meet at one point; these groups hear no one outside themselves: {}",
                    groups.join(", ")
                ),
            );
        }
        let unbalanced = graph.unbalanced(ids);
        if !unbalanced.is_empty() {
            let mut who: Vec<String> = unbalanced
                .iter()
                .take(6)
                .map(|(id, hears, heard)| {
                    format!("robot {id} hears {hears} but is heard by {heard}")
                })
                .collect();
            if unbalanced.len() > 6 {
                who.push(format!("and {} more", unbalanced.len() - 6));
            }
            let weights = if ids.len() > MAX_ROBOTS_FOR_WEIGHTS {
                format!(
                    "the weights are not computed for more than {MAX_ROBOTS_FOR_WEIGHTS} robots"
                )
            } else {
                match graph.consensus_weights(ids) {
                    Some(w) => {
                        let mut sorted = ids.to_vec();
                        sorted.sort_unstable();
                        let list: Vec<String> = sorted
                            .iter()
                            .zip(&w)
                            .map(|(id, w)| format!("{id}: {}", show3(*w)))
                            .collect();
                        format!(
                            "weights (the left Perron eigenvector of the Laplacian) {}",
                            list.join(", ")
                        )
                    }
                    None => {
                        "the weights are not defined, as the graph has no spanning tree".to_string()
                    }
                }
            };
            self.warn(
                span,
                format!(
                    "the graph is directed and unbalanced ({}): the team minimises a weighted sum of squared distances to the regions, not the plain sum; {weights}",
                    who.join("; ")
                ),
            );
        }
    }
}
