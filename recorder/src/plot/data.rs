//! What the pictures show, as plain numbers: the states in time order, each robot's
//! true and estimated path, the optimum, and the series over time. Only the
//! topology's robots are plotted (a pose of an id the topology does not have is
//! left out). A coordinate that is not finite or beyond [`MAX_COORD_M`], or a time
//! beyond [`MAX_TIME_S`], is garbage, not a measurement: such a pose or state counts
//! as not recorded, so that every number the drawing sees is of a sane size.

use super::{PlotError, RunData, DEFAULT_PANELS};
use nalgebra::Point2;
use swarm::geometry::{team_optimum, Region};
use swarm::msg::RobotTruth;

/// Ten times the largest coordinate the world can hold (1000 km, `limits.rs`).
pub(super) const MAX_COORD_M: f64 = 1e7;
/// A thousand times the longest run (1e9 s, `limits.rs`).
pub(super) const MAX_TIME_S: f64 = 1e12;

/// Whether a coordinate is one the run could have.
pub(super) fn sane_m(x: f64) -> bool {
    x.abs() <= MAX_COORD_M
}

fn sane_s(t: f64) -> bool {
    t.abs() <= MAX_TIME_S
}

/// A quantity over simulated time: (s, value) in time order.
pub(super) type Series = Vec<(f64, f64)>;

/// One `world/state`.
#[derive(Debug, Clone, Copy)]
pub(super) struct State<'a> {
    pub t_s: f64,
    pub robots: &'a [RobotTruth],
}

impl State<'_> {
    /// Robot `id`'s position and heading, if it is in this state with finite numbers.
    pub fn pose(&self, id: u32) -> Option<(Point2<f64>, f64)> {
        let r = self.robots.iter().find(|r| r.id == id)?;
        let p = Point2::new(r.x_m, r.y_m);
        let sane = p.iter().all(|c| sane_m(*c)) && r.heading_rad.is_finite();
        sane.then_some((p, r.heading_rad))
    }

    pub fn position(&self, id: u32) -> Option<Point2<f64>> {
        self.pose(id).map(|(p, _)| p)
    }
}

/// One robot of the topology, as the pictures need it.
#[derive(Debug, Clone)]
pub(super) struct Robot {
    pub id: u32,
    /// Its place among the robots sorted by id: its colour.
    pub index: usize,
    pub body_radius_m: f64,
    pub region: Region,
}

/// The run, ready to draw.
pub(super) struct Scene<'a> {
    pub run: &'a RunData,
    /// At least one, in time order.
    pub states: Vec<State<'a>>,
    /// Sorted by id.
    pub robots: Vec<Robot>,
    /// `argmin_x sum_i dist(x, X_i)^2` (the summary's `optimum`); `None` without
    /// robots or when the regions give no finite point.
    pub optimum: Option<Point2<f64>>,
    /// A directed, unbalanced graph only: the optimum of the consensus-weighted sum,
    /// where linear consensus takes the team (the summary's `weighted_optimum`).
    pub weighted: Option<Point2<f64>>,
    /// Whether some robot's information reaches all the others; without it the team
    /// has no common meeting point and the optimum is only a reference.
    pub spanning_tree: bool,
    /// A formation law's run (seed 000): no regions, no optimum, no graph.
    pub formation: bool,
    /// A circle law's run: the circle is judged, not a line.
    pub circle: bool,
    /// A circle law's desired radius `r` (the topology's).
    pub desired_radius_m: Option<f64>,
}

impl<'a> Scene<'a> {
    pub fn new(run: &'a RunData) -> Result<Self, PlotError> {
        let mut states: Vec<State> = run
            .truth
            .iter()
            .filter(|(t, _)| sane_s(*t))
            .map(|(t, robots)| State { t_s: *t, robots })
            .collect();
        if states.is_empty() {
            return Err(PlotError::Empty(format!(
                "none of the {} world states has a time the run could have",
                run.truth.len()
            )));
        }
        states.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        let mut specs: Vec<_> = run.topology.robots.iter().collect();
        specs.sort_by_key(|r| r.id);
        let robots: Vec<Robot> = specs
            .iter()
            .enumerate()
            .map(|(index, r)| Robot {
                id: r.id,
                index,
                body_radius_m: sane_or_zero(r.params.body_radius_m),
                region: r.region.clone(),
            })
            .collect();
        let ids: Vec<u32> = robots.iter().map(|r| r.id).collect();
        let regions: Vec<Region> = robots.iter().map(|r| r.region.clone()).collect();
        let finite = |p: Point2<f64>| p.iter().all(|c| c.is_finite()).then_some(p);
        let formation = run.topology.algorithm.law.is_formation();
        let optimum = (!regions.is_empty() && !formation)
            .then(|| team_optimum(&regions, None))
            .and_then(finite);
        let graph = &run.topology.graph;
        let weighted = if formation || graph.unbalanced(&ids).is_empty() {
            None
        } else {
            graph
                .consensus_weights(&ids)
                .map(|w| team_optimum(&regions, Some(&w)))
                .and_then(finite)
        };
        Ok(Scene {
            run,
            states,
            spanning_tree: formation || graph.has_spanning_tree(&ids),
            robots,
            optimum,
            weighted,
            formation,
            circle: run.topology.algorithm.law.is_circle(),
            desired_radius_m: run
                .topology
                .algorithm
                .formation
                .and_then(|f| f.radius_m)
                .filter(|r| *r > 0.0 && sane_m(*r)),
        })
    }

    pub fn first(&self) -> &State<'a> {
        &self.states[0]
    }

    pub fn last(&self) -> &State<'a> {
        &self.states[self.states.len() - 1]
    }

    /// The state nearest in time to `t_s` (the earlier of two as near).
    pub fn nearest(&self, t_s: f64) -> &State<'a> {
        let i = self.states.partition_point(|s| s.t_s < t_s);
        match (i.checked_sub(1), self.states.get(i)) {
            (Some(before), Some(after)) if t_s - self.states[before].t_s <= after.t_s - t_s => {
                &self.states[before]
            }
            (_, Some(after)) => after,
            (Some(before), None) => &self.states[before],
            (None, None) => self.first(),
        }
    }

    /// The states the panels show: the nearest to each of `at`, or
    /// [`DEFAULT_PANELS`] spread evenly from the first to the last.
    pub fn instants(&self, at: &[f64]) -> Vec<State<'a>> {
        if !at.is_empty() {
            return at.iter().map(|t| *self.nearest(*t)).collect();
        }
        let (t0, t1) = (self.first().t_s, self.last().t_s);
        (0..DEFAULT_PANELS)
            .map(|k| {
                let f = k as f64 / (DEFAULT_PANELS - 1) as f64;
                *self.nearest(t0 + (t1 - t0) * f)
            })
            .collect()
    }

    /// Robot `id`'s true positions, in time order.
    pub fn truth_path(&self, id: u32) -> Vec<Point2<f64>> {
        self.states.iter().filter_map(|s| s.position(id)).collect()
    }

    /// Robot `id`'s estimated positions, in the order recorded.
    pub fn estimate_path(&self, id: u32) -> Vec<Point2<f64>> {
        self.estimates(id).map(|(_, p)| p).collect()
    }

    fn estimates(&self, id: u32) -> impl Iterator<Item = (f64, Point2<f64>)> + '_ {
        self.run
            .estimates
            .get(&id)
            .into_iter()
            .flatten()
            .filter(|(t, m)| sane_s(*t) && sane_m(m.x_m) && sane_m(m.y_m))
            .map(|(t, m)| (*t, Point2::new(m.x_m, m.y_m)))
    }

    /// Whether any robot of the topology has an estimate to plot.
    pub fn has_estimates(&self) -> bool {
        self.robots
            .iter()
            .any(|r| self.estimates(r.id).next().is_some())
    }

    /// The positions of the topology's robots that state `s` has, sane.
    fn positions(&self, s: &State) -> Vec<Point2<f64>> {
        self.robots
            .iter()
            .filter_map(|r| s.position(r.id))
            .collect()
    }

    /// Over time, the distance from the mean of the robots' positions (those in the
    /// state) to `target`.
    pub fn mean_distance(&self, target: Point2<f64>) -> Vec<(f64, f64)> {
        self.states
            .iter()
            .filter_map(|s| {
                let ps = self.positions(s);
                let n = ps.len() as f64;
                let sum = ps
                    .iter()
                    .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords);
                (!ps.is_empty()).then(|| (s.t_s, (sum / n - target.coords).norm()))
            })
            .collect()
    }

    /// Over time, the team's RMS distance to the line fitted through it.
    pub fn straightness(&self) -> Vec<(f64, f64)> {
        self.states
            .iter()
            .filter_map(|s| {
                let ps = self.positions(s);
                (ps.len() >= 2)
                    .then(|| swarm::lines::line_figures(&ps))
                    .flatten()
                    .map(|f| (s.t_s, f.straightness_m))
            })
            .collect()
    }

    /// Over time, robot `id`'s distance to the line fitted through the team.
    pub fn line_distance(&self, id: u32) -> Vec<(f64, f64)> {
        self.states
            .iter()
            .filter_map(|s| {
                let p = s.position(id)?;
                let line = swarm::lines::fit_line(&self.positions(s)).filter(|l| l.oriented)?;
                let (n, r) = line.normal_form();
                Some((s.t_s, (n.dot(&p.coords) - r).abs()))
            })
            .collect()
    }

    /// The geometric least-squares circle through the robots of state `s` (`None`
    /// for fewer than three, or all on one line).
    pub fn fitted_circle(&self, s: &State) -> Option<swarm::circles::Circle> {
        swarm::circles::fit_circle(&self.positions(s)).filter(|c| sane_m(c.radius))
    }

    /// Over time, the fitted circle's radius and the team's RMS distance to it.
    pub fn roundness(&self) -> (Series, Series) {
        let (mut radius, mut rms) = (Vec::new(), Vec::new());
        for s in &self.states {
            if let Some(c) = self.fitted_circle(s) {
                radius.push((s.t_s, c.radius));
                rms.push((s.t_s, swarm::circles::radial_rms_m(&self.positions(s), &c)));
            }
        }
        (radius, rms)
    }

    /// Over time, robot `id`'s distance from the centre of the circle fitted through
    /// the team.
    pub fn centre_distance(&self, id: u32) -> Vec<(f64, f64)> {
        self.states
            .iter()
            .filter_map(|s| {
                let p = s.position(id)?;
                let c = self.fitted_circle(s)?;
                Some((s.t_s, (p - c.centre).norm()))
            })
            .collect()
    }

    /// Over time, robot `id`'s distance to `target`.
    pub fn robot_distance(&self, id: u32, target: Point2<f64>) -> Vec<(f64, f64)> {
        self.states
            .iter()
            .filter_map(|s| s.position(id).map(|p| (s.t_s, (p - target).norm())))
            .collect()
    }

    /// Over time, the smallest distance between two robots' centres, in the states
    /// with two robots or more.
    pub fn closest_approach(&self) -> Vec<(f64, f64)> {
        self.states
            .iter()
            .filter_map(|s| {
                let ps = self.positions(s);
                let mut least: Option<f64> = None;
                for (i, a) in ps.iter().enumerate() {
                    for b in &ps[i + 1..] {
                        let d = (a - b).norm();
                        least = Some(least.map_or(d, |l| l.min(d)));
                    }
                }
                least.map(|d| (s.t_s, d))
            })
            .collect()
    }

    /// Over time, robot `id`'s estimation error: its estimate's distance from its
    /// true position in the state nearest in time.
    pub fn errors(&self, id: u32) -> Vec<(f64, f64)> {
        self.estimates(id)
            .filter_map(|(t, p)| {
                let truth = self.nearest(t).position(id)?;
                Some((t, (p - truth).norm()))
            })
            .collect()
    }

    /// The centre distances at which two robots touch (`r_i + r_j`), distinct to a
    /// tenth of a millimetre, ascending; empty for point robots.
    pub fn contact_distances(&self) -> Vec<f64> {
        let mut d: Vec<f64> = Vec::new();
        for (i, a) in self.robots.iter().enumerate() {
            for b in &self.robots[i + 1..] {
                let c = a.body_radius_m + b.body_radius_m;
                if c > 0.0 && !d.iter().any(|x| (x - c).abs() < 1e-4) {
                    d.push(c);
                }
            }
        }
        d.sort_by(f64::total_cmp);
        d
    }
}

fn sane_or_zero(x: f64) -> f64 {
    if x > 0.0 && sane_m(x) {
        x
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm::msg::PoseMsg;

    fn truth(id: u32, x: f64, y: f64) -> RobotTruth {
        RobotTruth {
            id,
            x_m: x,
            y_m: y,
            ..Default::default()
        }
    }

    fn run(truth: Vec<(f64, Vec<RobotTruth>)>) -> RunData {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../topologies/ideal-rendezvous.toml"
        );
        let topology = swarm::topology::load(path.as_ref()).expect("the topology loads");
        RunData {
            topology,
            truth,
            estimates: Default::default(),
        }
    }

    #[test]
    fn states_are_taken_in_time_order_without_the_non_finite_ones() {
        let r = run(vec![
            (2.0, vec![truth(1, 2.0, 0.0)]),
            (f64::NAN, vec![]),
            (0.0, vec![truth(1, 0.0, 0.0)]),
            (1.0, vec![truth(1, 1.0, 0.0)]),
        ]);
        let s = Scene::new(&r).expect("three states");
        let times: Vec<f64> = s.states.iter().map(|s| s.t_s).collect();
        assert_eq!(times, [0.0, 1.0, 2.0]);
        let xs: Vec<f64> = s.truth_path(1).iter().map(|p| p.x).collect();
        assert_eq!(xs, [0.0, 1.0, 2.0]);
        let only_nan = run(vec![(f64::NAN, vec![])]);
        assert!(matches!(Scene::new(&only_nan), Err(PlotError::Empty(_))));
    }

    #[test]
    fn the_nearest_state_is_the_closer_one_and_the_earlier_on_a_tie() {
        let r = run(vec![(0.0, vec![]), (1.0, vec![]), (2.0, vec![])]);
        let s = Scene::new(&r).expect("states");
        let near = |t: f64| s.nearest(t).t_s;
        assert_eq!(
            [near(-5.0), near(0.4), near(0.5), near(0.6), near(9.0)],
            [0.0, 0.0, 0.0, 1.0, 2.0]
        );
        let default: Vec<f64> = s.instants(&[]).iter().map(|s| s.t_s).collect();
        assert_eq!(default, [0.0, 0.0, 1.0, 1.0, 2.0, 2.0]);
    }

    #[test]
    fn series_are_measured_against_a_brute_force() {
        let state = vec![truth(1, 0.0, 0.0), truth(2, 3.0, 4.0), truth(3, 0.0, 1.0)];
        let mut r = run(vec![(0.0, state), (1.0, vec![truth(1, 1.0, 1.0)])]);
        r.truth[1].1.push(truth(99, 1.0, 1.0)); // not in the topology: left out
        let mut pose = PoseMsg {
            x_m: 0.3,
            y_m: 0.4,
            valid: 1,
            ..Default::default()
        };
        r.estimates.insert(1, vec![(0.2, pose)]);
        pose.x_m = f64::NAN;
        r.estimates.get_mut(&1).expect("robot 1").push((0.9, pose));
        let s = Scene::new(&r).expect("states");
        assert_eq!(s.closest_approach(), [(0.0, 1.0)]);
        let target = Point2::new(1.0, 0.0);
        let mean = s.mean_distance(target);
        assert!((mean[0].1 - (Point2::new(1.0, 5.0 / 3.0) - target).norm()).abs() < 1e-12);
        assert!((mean[1].1 - 1.0).abs() < 1e-12);
        assert_eq!(s.robot_distance(2, target), [(0.0, 20f64.sqrt())]);
        assert_eq!(s.errors(1), [(0.2, 0.5)]);
        assert!(s.errors(2).is_empty() && s.has_estimates());
        // Point robots never touch.
        assert!(s.contact_distances().is_empty());
    }
}
