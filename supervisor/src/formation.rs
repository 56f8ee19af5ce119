//! Figures of merit of a line or circle formation (seed 000), from the robots' TRUE
//! positions as the supervisor samples them on `world/state`: the `formation` object
//! of `summary.json`, present only when the topology's law is a formation law.
//!
//! What sampling gives: the supervisor looks at `world/state` about every 10 ms of
//! wall-clock time and keeps the newest state, so a lockstep run that simulates faster
//! than real time is seen every so many simulated seconds (the summary says the
//! largest gap, `largest_sample_gap_s`), and a realtime one every 10 ms; samples
//! closer than `still_s / 200` of simulated time are skipped, so that the window a
//! stillness check looks over stays at most some 200 samples whatever the rate. Every
//! time is the state header's simulated time, never the wall clock's. Hence:
//! `time_to_form_s` is the first sample from which the team was formed to the end (it
//! may have formed up to one gap earlier); stillness is judged between samples (a
//! robot that went away and came back between two of them is not seen moving); and the
//! final figures are those of the world's last state, added at the end.
//!
//! How it fits together: `line` and `circle` hold the geometry (pure, in `swarm`);
//! [`Tracker`] takes the samples, keeps the window of the last `still_s` and judges the
//! [`Shape`] the swarm is asked for now ([`Tracker::set_shape`] when a command
//! switches it); [`Tracker::summary`] gives the figures of the last shape at the end.

pub use swarm::circles as circle;
pub use swarm::lines as line;

use nalgebra::Point2;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::VecDeque;
use swarm::topology::{Formation, Law, SensingKind, Topology};

/// A robot's true position at a sample.
pub type Position = (u32, Point2<f64>);

/// The shape a formation law asks of the swarm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Line,
    /// A circle of `radius_m` (`None`: no desired radius known, no ratio to it).
    Circle {
        radius_m: Option<f64>,
    },
}

impl Shape {
    /// The shape of `law` (`None` for a rendezvous law).
    pub fn of(law: Law, radius_m: Option<f64>) -> Option<Shape> {
        if law.is_line() {
            Some(Shape::Line)
        } else if law.is_circle() {
            Some(Shape::Circle { radius_m })
        } else {
            None
        }
    }

    /// The shape of the topology's law and radius.
    pub fn of_topology(topo: &Topology) -> Option<Shape> {
        let radius = topo.algorithm.formation.and_then(|f| f.radius_m);
        Shape::of(topo.algorithm.law, radius)
    }

    /// Whether the team at `points` is in the shape: its RMS distance to the fitted
    /// line or circle under `formed_rms_m` (no circle fits fewer than three robots,
    /// or robots on one line).
    fn holds(&self, points: &[Point2<f64>], formed_rms_m: f64) -> bool {
        match self {
            Shape::Line => line::fit_line(points)
                .is_some_and(|l| line::straightness_m(points, &l) < formed_rms_m),
            Shape::Circle { .. } => circle::fit_circle(points)
                .is_some_and(|c| circle::radial_rms_m(points, &c) < formed_rms_m),
        }
    }

    /// The figure the console's progress line shows for the team at `points`.
    pub fn progress(&self, points: &[Point2<f64>]) -> String {
        match self {
            Shape::Line => {
                let rms = line::fit_line(points).map(|l| line::straightness_m(points, &l));
                format!("line rms {}", or_dash(rms, 3, " m"))
            }
            Shape::Circle { .. } => match circle::fit_circle(points) {
                Some(c) => format!(
                    "circle r {:.3} m, rms {:.3} m",
                    c.radius,
                    circle::radial_rms_m(points, &c)
                ),
                None => "circle -".into(),
            },
        }
    }
}

/// The centre distance at which one robot's sensors can see another, for the
/// circle's `groups`: perfect sensing sees every centre within `perfect_range_m`;
/// a ring returns the nearest surface within `max_m` of the robot's rim, so two
/// robots see each other up to the longer ring's `max_m` plus both radii (the
/// largest body's, for a team of mixed bodies). `None` without `[sensing]` or beams.
pub fn sensing_range_m(topo: &Topology) -> Option<f64> {
    let s = topo.sensing?;
    match s.kind {
        SensingKind::Perfect => Some(s.perfect_range_m),
        SensingKind::Ring => {
            let reach = [s.sonar, s.infrared]
                .iter()
                .filter(|r| r.beams > 0)
                .map(|r| r.max_m)
                .fold(None, |a: Option<f64>, m| Some(a.map_or(m, |a| a.max(m))))?;
            let body = topo
                .robots
                .iter()
                .map(|r| r.params.body_radius_m)
                .fold(0.0, f64::max);
            Some(reach + 2.0 * body)
        }
    }
}

/// One sample: the simulated time and every robot's position, in id order.
#[derive(Debug, Clone)]
struct Sample {
    t: f64,
    robots: Vec<Position>,
}

/// The figures at the newest sample.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Verdict {
    still: bool,
    /// In the shape: straight, or round.
    in_shape: bool,
    formed: bool,
}

/// How many samples a window of `still_s` holds at most (see the module's doc).
const WINDOW_SAMPLES: f64 = 200.0;

/// Takes the sampled true positions of a run and judges, at each, whether the shape
/// is formed: the RMS distance to the fitted line or circle under `formed_rms_m`, and
/// every robot still (within `still_m` of where it is now at every sample of the last
/// `still_s`).
#[derive(Debug, Clone)]
pub struct Tracker {
    shape: Shape,
    /// The topology's radius: a circle asked for without one has it.
    radius_m: Option<f64>,
    /// When [`Tracker::set_shape`] last took effect (the newest sample's time then);
    /// `None`: the shape is the topology's, from the start.
    shape_since: Option<f64>,
    /// [`sensing_range_m`].
    sensing_range_m: Option<f64>,
    formed_rms_m: f64,
    still_m: f64,
    still_s: f64,
    /// The samples of the last `still_s`, and the newest one before it (so that the
    /// window is known to span `still_s`).
    window: VecDeque<Sample>,
    verdict: Option<Verdict>,
    /// The first sample of the present unbroken stretch of formed samples.
    formed_since: Option<f64>,
    samples: u64,
    largest_gap_s: f64,
    /// Every sample's time since the shape took effect and whether the team was in
    /// it then (under `formed_rms`), for the share of the second half it was.
    in_shape: Vec<(f64, bool)>,
}

impl Tracker {
    /// A line's tracker with the criteria of `f`.
    #[cfg(test)]
    pub fn new(f: &Formation) -> Tracker {
        Tracker::with_shape(f, Shape::Line, None)
    }

    /// The tracker of the topology's formation law (`None` for a rendezvous law).
    pub fn of(topo: &Topology) -> Option<Tracker> {
        let f = topo.algorithm.formation?;
        let shape = Shape::of_topology(topo)?;
        Some(Tracker::with_shape(&f, shape, sensing_range_m(topo)))
    }

    /// A tracker judging `shape` with the criteria of `f`; `sensing_range_m` splits a
    /// circle's robots into groups ([`sensing_range_m`]).
    pub fn with_shape(f: &Formation, shape: Shape, sensing_range_m: Option<f64>) -> Tracker {
        Tracker {
            shape,
            radius_m: f.radius_m,
            shape_since: None,
            sensing_range_m,
            formed_rms_m: f.formed_rms_m,
            still_m: f.still_m,
            still_s: f.still_s,
            window: VecDeque::new(),
            verdict: None,
            formed_since: None,
            samples: 0,
            largest_gap_s: 0.0,
            in_shape: Vec::new(),
        }
    }

    /// The shape judged now.
    #[cfg(test)]
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The swarm is asked for `law`'s shape from now on (the supervisor calls it when
    /// a command switching the law takes effect, before it samples the next state): a
    /// circle of `radius_m`, or of the topology's radius when `None`. The judgement
    /// starts afresh from the newest sample: not formed, and not still until every
    /// robot has stood `still_s` from there (robots still in the old shape are not a
    /// deadlock of the new one); the share in shape counts from there. The summary's
    /// figures are then the new shape's. Returns false, changing nothing, for a law
    /// that is no formation law.
    // The driver's law switches call it (`supervise.rs`, when a command takes effect).
    pub fn set_shape(&mut self, law: Law, radius_m: Option<f64>) -> bool {
        let Some(shape) = Shape::of(law, radius_m.or(self.radius_m)) else {
            return false;
        };
        self.shape = shape;
        while self.window.len() > 1 {
            self.window.pop_front();
        }
        self.formed_since = None;
        self.in_shape.clear();
        self.shape_since = self.window.back().map(|s| s.t);
        if self.window.back().is_some() {
            let verdict = self.judge();
            let t = self.window.back().map_or(0.0, |s| s.t);
            self.in_shape.push((t, verdict.in_shape));
            self.verdict = Some(verdict);
        }
        true
    }

    /// Whether a state at simulated time `t` is worth a sample (asked before the
    /// positions are copied out): far enough from the last one, or before it.
    pub fn wants(&self, t: f64) -> bool {
        match self.window.back() {
            None => t.is_finite(),
            Some(last) => t.is_finite() && (t < last.t || t - last.t >= self.min_gap_s()),
        }
    }

    fn min_gap_s(&self) -> f64 {
        self.still_s / WINDOW_SAMPLES
    }

    /// Adds the positions at simulated time `t`. A time before the last sample (a
    /// replay started over, `--loop`) starts the judgement afresh; a time equal to it
    /// replaces it.
    pub fn add(&mut self, t: f64, mut robots: Vec<Position>) {
        if !t.is_finite() {
            return;
        }
        robots.sort_by_key(|r| r.0);
        match self.window.back() {
            Some(last) if t < last.t => {
                self.window.clear();
                self.formed_since = None;
                self.shape_since = self.shape_since.filter(|s| *s <= t);
            }
            Some(last) if t == last.t => {
                self.window.pop_back();
            }
            Some(last) => self.largest_gap_s = self.largest_gap_s.max(t - last.t),
            None => {}
        }
        self.samples += 1;
        self.window.push_back(Sample { t, robots });
        // Keep one sample at or before t - still_s: the window then spans still_s.
        while self.window.len() >= 2 && self.window[1].t <= t - self.still_s {
            self.window.pop_front();
        }
        let verdict = self.judge();
        if self.in_shape.last().is_some_and(|(last, _)| t < *last) {
            self.in_shape.clear();
        }
        if self.in_shape.last().is_some_and(|(last, _)| t == *last) {
            self.in_shape.pop();
        }
        self.in_shape.push((t, verdict.in_shape));
        if verdict.formed {
            self.formed_since.get_or_insert(t);
        } else {
            self.formed_since = None;
        }
        self.verdict = Some(verdict);
    }

    /// Adds the world's last state (its final report) at `t`, however close to the
    /// last sample, unless it is older than that.
    pub fn finish(&mut self, t: f64, robots: Vec<Position>) {
        if self.window.back().is_none_or(|last| t >= last.t) {
            self.add(t, robots);
        }
    }

    fn judge(&self) -> Verdict {
        let newest = self.window.back().expect("judged after a sample");
        let spans = self
            .window
            .front()
            .is_some_and(|s| s.t <= newest.t - self.still_s);
        // A team of none is not judged still: it would be a deadlock of nobody.
        let still = spans
            && !newest.robots.is_empty()
            && self
                .window
                .iter()
                .all(|s| moved_at_most(&s.robots, &newest.robots) < self.still_m);
        let points: Vec<Point2<f64>> = newest.robots.iter().map(|r| r.1).collect();
        let in_shape = self.shape.holds(&points, self.formed_rms_m);
        Verdict {
            still,
            in_shape,
            formed: still && in_shape,
        }
    }

    /// The figures of the run: those of the newest sample, with `contacts` and the
    /// robots' `activations` as the run counted them. `None` figures without a sample
    /// (the world never published a state).
    pub fn summary(&self, contacts: u64, activations: Vec<Activations>) -> FormationSummary {
        let newest = self.window.back();
        let points: Vec<Point2<f64>> = newest
            .map(|s| s.robots.iter().map(|r| r.1).collect())
            .unwrap_or_default();
        let verdict = self.verdict.unwrap_or(Verdict {
            still: false,
            in_shape: false,
            formed: false,
        });
        // The second half of the run (since the shape was asked for) as sampled: after
        // the shape has had time to form.
        let share = newest.and_then(|n| {
            let from = self.shape_since.unwrap_or(0.0);
            let half = from + 0.5 * (n.t - from);
            let late: Vec<bool> = self
                .in_shape
                .iter()
                .filter(|(t, _)| *t >= half)
                .map(|(_, s)| *s)
                .collect();
            (!late.is_empty())
                .then(|| late.iter().filter(|s| **s).count() as f64 / late.len() as f64)
        });
        let (line, circle) = match self.shape {
            Shape::Line => {
                let fit = line::fit_line(&points);
                let l = LineSummary {
                    straightness_m: fit.map(|l| line::straightness_m(&points, &l)),
                    spacing_cv: fit.and_then(|l| line::spacing_cv(&points, &l)),
                    line_angle_deg: fit.and_then(|l| line::angle_deg(&l)),
                    straight_share: share,
                };
                (Some(l), None)
            }
            Shape::Circle { radius_m } => {
                let mut c = CircleSummary::of(&points, radius_m, self.sensing_range_m);
                c.round_share = share;
                (None, Some(c))
            }
        };
        FormationSummary {
            line,
            circle,
            formed: verdict.formed,
            time_to_form_s: self.formed_since.filter(|_| verdict.formed),
            deadlock: verdict.still && !verdict.formed,
            contacts,
            activations,
            sampled_to_s: newest.map(|s| s.t),
            samples: self.samples,
            largest_sample_gap_s: self.largest_gap_s,
            perception: None,
            shape_since_s: self.shape_since,
        }
    }
}

/// The largest distance a robot of `then` is from itself in `now` (robots in id
/// order; one missing from either is not judged).
fn moved_at_most(then: &[Position], now: &[Position]) -> f64 {
    let mut most: f64 = 0.0;
    for (id, p) in then {
        if let Ok(i) = now.binary_search_by_key(id, |r| r.0) {
            most = most.max((now[i].1 - p).norm());
        }
    }
    most
}

/// A number with `digits` decimals and its unit, or `-` for none.
fn or_dash(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}{unit}"))
}

/// How many times a robot woke, as far as the run knows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Activations {
    pub id: u32,
    pub count: u64,
    /// `agent`: the agent's own count, carried in every status it sends
    /// (`Status::progress`), each life's newest summed over its lives (a life killed
    /// loses what it did after its last status, a quarter of a second at most).
    /// `status`, for an agent that reports none: transitions into the `sensing` phase
    /// the supervisor saw on its status channel, a lower bound (phases that change
    /// faster than it polls, or more often than its queue holds, are not all seen).
    pub source: String,
}

/// A field that must be in the JSON (`null` or a value), so that a flattened
/// `Option` of the struct holding it reads as `None` from a summary without it (a
/// line's summary has no circle, a circle's no line).
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    Option::<T>::deserialize(d)
}

/// `summary.json`'s `formation`: seed 000's figures of merit, in metres, seconds and
/// degrees, from the robots' true positions: the line's figures for a line law, the
/// circle's for a circle law (the shape asked for last, [`Tracker::set_shape`]), then
/// those of both. See the module's doc for what sampling gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormationSummary {
    /// Line laws: the line's figures.
    #[serde(flatten)]
    pub line: Option<LineSummary>,
    /// Circle laws: the circle's figures.
    #[serde(flatten)]
    pub circle: Option<CircleSummary>,
    /// In the shape (RMS distance to the fitted line or circle under `formed_rms`), and
    /// no robot moved `still` over the last `still_for`, at the end.
    pub formed: bool,
    /// The first sampled simulated time from which it was formed to the end; `null` if
    /// not formed at the end. It includes the `still_for` it takes to be judged still.
    pub time_to_form_s: Option<f64>,
    /// Not formed, and no robot moved `still` over the last `still_for`: the team stopped
    /// short of the shape.
    pub deadlock: bool,
    /// Contacts between bodies (the world's count).
    pub contacts: u64,
    pub activations: Vec<Activations>,
    /// The simulated time of the last sample (the world's last state).
    pub sampled_to_s: Option<f64>,
    pub samples: u64,
    /// The largest simulated time between two samples: how fine the times above are.
    pub largest_sample_gap_s: f64,
    /// What the robots made out of their scans against the truth (the world's
    /// figures: sightings, errors, robots missed, ghosts), the swarm's and each robot's.
    pub perception: Option<swarm::report::PerceptionReport>,
    /// A run whose law a command switched: the simulated time of the sample from
    /// which the last shape was judged (absent when it is the topology's throughout).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape_since_s: Option<f64>,
}

/// A line's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LineSummary {
    /// RMS perpendicular distance of the robots to their total-least-squares line.
    #[serde(deserialize_with = "present")]
    pub straightness_m: Option<f64>,
    /// Coefficient of variation of the gaps between neighbours along that line
    /// (`null` with one robot or all at one place along the line).
    pub spacing_cv: Option<f64>,
    /// The line's direction, 0 to 180 degrees from the x axis (`null` when the team has
    /// no direction: one robot, all on one spot).
    pub line_angle_deg: Option<f64>,
    /// The share of the samples in the run's second half whose straightness was under
    /// `formed_rms`: a line that holds its shape while its robots still shuffle
    /// within what their sonars tell them is straight most of the time, not
    /// `formed` (still).
    pub straight_share: Option<f64>,
}

/// A circle's figures (`swarm::circles`). Every ratio is `null` where what it divides
/// by is missing; the fit's figures are `null` for fewer than three robots or robots
/// on one line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CircleSummary {
    /// The centre of the geometric least-squares circle through the robots.
    #[serde(deserialize_with = "present")]
    pub circle_centre_m: Option<[f64; 2]>,
    pub circle_radius_m: Option<f64>,
    /// `r`, the radius asked for.
    pub desired_radius_m: Option<f64>,
    /// The fitted radius over `r` (the paper's circles came out short: 20 in of 28).
    pub radius_ratio: Option<f64>,
    /// RMS of the robots' distances to the fitted circle.
    pub radial_rms_m: Option<f64>,
    /// That RMS over the fitted radius (the shape's roundness whatever its size).
    pub radial_rms_ratio: Option<f64>,
    /// Coefficient of variation of the angular gaps between neighbours round the
    /// fitted centre: 0 for evenly spread.
    pub angular_cv: Option<f64>,
    /// How many separate groups the robots make: two robots are of one group when
    /// their centres are within `sensing_range_m` (a chain of such pairs is one group).
    pub groups: Option<usize>,
    /// Each group's robots, largest first.
    pub group_sizes: Vec<usize>,
    /// The centre distance at which a robot's sensors see another
    /// ([`sensing_range_m`]).
    pub sensing_range_m: Option<f64>,
    /// The least over the greatest width of the robots' convex hull (their centres):
    /// 1 for a shape of constant width.
    pub width_ratio: Option<f64>,
    /// The width ratio of as many robots evenly spread on a circle (`cos(pi / n)`, `n`
    /// even; `cos(pi / 2n)`, odd): a circle formation's own. Above it with a radial RMS
    /// that is not small: a shape of constant width that is not a circle (a Reuleaux
    /// triangle).
    pub regular_width_ratio: Option<f64>,
    /// The hull's least width over the fitted circle's diameter.
    pub min_width_over_diameter: Option<f64>,
    /// The share of the samples in the second half (since the circle was asked for)
    /// whose radial RMS was under `formed_rms`.
    pub round_share: Option<f64>,
}

impl CircleSummary {
    /// The figures of the team at `points` against a desired radius `radius_m`;
    /// `sensing_range_m` splits it into groups. `round_share` is left `None` (it needs
    /// the samples: [`Tracker::summary`] fills it).
    pub fn of(
        points: &[Point2<f64>],
        radius_m: Option<f64>,
        sensing_range_m: Option<f64>,
    ) -> CircleSummary {
        let f = circle::circle_figures(points);
        let fitted = f.circle.map(|c| c.radius);
        let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        };
        let group_sizes = sensing_range_m
            .map(|r| circle::group_sizes(points, r))
            .unwrap_or_default();
        CircleSummary {
            circle_centre_m: f.circle.map(|c| [c.centre.x, c.centre.y]),
            circle_radius_m: fitted,
            desired_radius_m: radius_m,
            radius_ratio: ratio(fitted, radius_m),
            radial_rms_m: f.radial_rms_m,
            radial_rms_ratio: ratio(f.radial_rms_m, fitted),
            angular_cv: f.angular_cv,
            groups: sensing_range_m
                .filter(|_| !points.is_empty())
                .map(|_| group_sizes.len()),
            group_sizes,
            sensing_range_m,
            width_ratio: f.widths.map(|w| w.ratio()),
            regular_width_ratio: circle::regular_width_ratio(points.len()),
            min_width_over_diameter: ratio(f.widths.map(|w| w.min_m), fitted.map(|r| 2.0 * r)),
            round_share: None,
        }
    }
}

impl FormationSummary {
    /// The console's line for the shape: formed or not, and its main figures.
    pub fn shape_text(&self) -> String {
        let state = match (self.formed, self.time_to_form_s, self.deadlock) {
            (true, Some(t), _) => format!("formed at {t:.1} s"),
            (true, None, _) => "formed".into(),
            (false, _, true) => "not formed: deadlock (every robot still)".into(),
            (false, _, false) => "not formed".into(),
        };
        let since = self
            .shape_since_s
            .map_or(String::new(), |t| format!(" (asked for from {t:.1} s)"));
        match (&self.line, &self.circle) {
            (_, Some(c)) => format!(
                "circle{since}: {state}; radius {} ({} of {}), radial RMS {} ({} of it), angular CV {}, groups {}, width ratio {} (evenly on a circle {}), round {} of the second half",
                or_dash(c.circle_radius_m, 3, " m"),
                or_dash(c.radius_ratio.map(|r| 100.0 * r), 0, "%"),
                or_dash(c.desired_radius_m, 3, " m"),
                or_dash(c.radial_rms_m, 4, " m"),
                or_dash(c.radial_rms_ratio.map(|r| 100.0 * r), 1, "%"),
                or_dash(c.angular_cv, 3, ""),
                c.groups.map_or("-".into(), |g| g.to_string()),
                or_dash(c.width_ratio, 3, ""),
                or_dash(c.regular_width_ratio, 3, ""),
                or_dash(c.round_share.map(|s| 100.0 * s), 0, "%"),
            ),
            (Some(l), None) => format!(
                "line{since}: {state}; straightness {}, spacing CV {}, angle {}, straight {} of the second half",
                or_dash(l.straightness_m, 4, " m"),
                or_dash(l.spacing_cv, 3, ""),
                or_dash(l.line_angle_deg, 1, " deg"),
                or_dash(l.straight_share.map(|s| 100.0 * s), 0, "%"),
            ),
            (None, None) => format!("formation: {state}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn criteria() -> Formation {
        Formation {
            step_m: 0.3,
            cutoff_m: 0.45,
            avoid: swarm::topology::Avoid::PotentialField,
            goal_tolerance_m: 0.01,
            formed_rms_m: 0.05,
            still_m: 0.02,
            still_s: 10.0,
            radius_m: None,
            merge: swarm::topology::Merge::defaults(),
        }
    }

    /// Three robots along y = slope * x (+ offset on robot 2).
    fn team(slope: f64, offset: f64) -> Vec<Position> {
        (1..=3)
            .map(|id| {
                let x = id as f64;
                let dy = if id == 2 { offset } else { 0.0 };
                (id, Point2::new(x, slope * x + dy))
            })
            .collect()
    }

    #[test]
    fn a_line_is_formed_once_still_for_still_s_and_its_time_is_the_first_such_sample() {
        let mut t = Tracker::new(&criteria());
        // Moving into a line until 20 s (robot 2 closing on it), then still.
        for k in 0..=60 {
            let s = k as f64;
            let offset = (1.0 - s / 20.0).max(0.0);
            t.add(s, team(0.0, offset));
        }
        let f = t.summary(3, Vec::new());
        assert!(f.formed && !f.deadlock, "{f:?}");
        // Still from 20 s on: judged still (and formed) at 30 s.
        assert_eq!(f.time_to_form_s, Some(30.0));
        let l = f.line.as_ref().unwrap();
        assert!(l.straightness_m.unwrap() < 1e-12);
        assert_eq!(l.line_angle_deg, Some(0.0));
        assert!(f.circle.is_none());
        assert_eq!(f.contacts, 3);
        assert_eq!((f.samples, f.largest_sample_gap_s), (61, 1.0));
        assert_eq!(f.sampled_to_s, Some(60.0));
    }

    #[test]
    fn a_line_that_holds_while_its_robots_shuffle_is_straight_not_formed() {
        let mut t = Tracker::new(&criteria());
        // Straight from 10 s of 60 (robot 2 within 4 cm of the line, under 5 cm of
        // RMS), every robot shuffling 6 cm (more than `still`) along it; off the line
        // at 40 s and 41 s.
        for k in 0..=60 {
            let s = k as f64;
            let off = if s < 10.0 || s == 40.0 || s == 41.0 {
                1.0
            } else {
                0.04 * (k % 2) as f64
            };
            let shuffle = 0.06 * (k % 2) as f64;
            let robots = team(0.0, off)
                .into_iter()
                .map(|(id, p)| (id, p + nalgebra::Vector2::new(shuffle, 0.0)))
                .collect();
            t.add(s, robots);
        }
        let f = t.summary(0, Vec::new());
        assert!(!f.formed && !f.deadlock, "{f:?}");
        // The second half (30 s on): 31 samples, two of them off the line.
        let share = f.line.unwrap().straight_share.unwrap();
        assert!((share - 29.0 / 31.0).abs() < 1e-12, "{share}");
    }

    #[test]
    fn a_team_still_off_a_line_is_a_deadlock_and_one_moving_is_neither() {
        let mut t = Tracker::new(&criteria());
        for k in 0..=30 {
            t.add(k as f64, team(1.0, 0.5));
        }
        let f = t.summary(0, Vec::new());
        assert!(
            !f.formed && f.deadlock && f.time_to_form_s.is_none(),
            "{f:?}"
        );
        assert!(f.line.unwrap().straightness_m.unwrap() > 0.05);

        // Still in a line but robot 3 drifting 1 cm a second: never still.
        let mut t = Tracker::new(&criteria());
        for k in 0..=30 {
            let mut robots = team(0.0, 0.0);
            robots[2].1.y += 0.01 * k as f64;
            t.add(k as f64, robots);
        }
        let f = t.summary(0, Vec::new());
        assert!(!f.formed && !f.deadlock, "{f:?}");
    }

    #[test]
    fn formed_must_last_to_the_end_and_a_run_shorter_than_still_s_is_not_still() {
        let mut t = Tracker::new(&criteria());
        for k in 0..=30 {
            t.add(k as f64, team(0.0, 0.0));
        }
        // Knocked off the line at 31 s, and still there.
        for k in 31..=35 {
            t.add(k as f64, team(0.0, 0.5));
        }
        let f = t.summary(0, Vec::new());
        assert!(
            !f.formed && !f.deadlock && f.time_to_form_s.is_none(),
            "{f:?}"
        );

        let mut t = Tracker::new(&criteria());
        for k in 0..=9 {
            t.add(k as f64, team(0.0, 0.0));
        }
        let f = t.summary(0, Vec::new());
        assert!(!f.formed && !f.deadlock, "{f:?}");
    }

    #[test]
    fn samples_closer_than_the_window_needs_are_not_wanted_and_time_going_back_starts_afresh() {
        let mut t = Tracker::new(&criteria());
        assert!(t.wants(0.0) && !t.wants(f64::NAN));
        t.add(0.0, team(0.0, 0.0));
        // still_s / 200 = 0.05 s.
        assert!(!t.wants(0.01) && t.wants(0.05));
        for k in 1..=30 {
            t.add(k as f64, team(0.0, 0.0));
        }
        assert!(t.summary(0, Vec::new()).formed);
        // A replay looped back to the start: not still any more until still_s again.
        assert!(t.wants(0.0));
        t.add(0.0, team(0.0, 0.0));
        assert!(!t.summary(0, Vec::new()).formed);
    }

    #[test]
    fn no_sample_gives_no_figures_and_no_panic() {
        let t = Tracker::new(&criteria());
        let f = t.summary(0, Vec::new());
        let l = f.line.clone().unwrap();
        assert_eq!(
            (l.straightness_m, l.spacing_cv, l.line_angle_deg, f.samples),
            (None, None, None, 0)
        );
        assert!(!f.formed && !f.deadlock);
        // A team with no robot at all.
        let mut t = Tracker::new(&criteria());
        t.add(0.0, Vec::new());
        t.add(20.0, Vec::new());
        let f = t.summary(0, Vec::new());
        assert_eq!(f.line.unwrap().straightness_m, None);
        assert!(!f.formed && !f.deadlock);
    }

    /// `n` robots evenly round a circle of `r` about (1, 2), ids from 1.
    fn ring(n: usize, r: f64) -> Vec<Position> {
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                (
                    i as u32 + 1,
                    Point2::new(1.0 + r * a.cos(), 2.0 + r * a.sin()),
                )
            })
            .collect()
    }

    fn circle_tracker(range: Option<f64>) -> Tracker {
        let f = Formation {
            radius_m: Some(0.7),
            ..criteria()
        };
        Tracker::with_shape(
            &f,
            Shape::Circle {
                radius_m: f.radius_m,
            },
            range,
        )
    }

    #[test]
    fn a_circle_is_formed_once_round_and_still_and_its_figures_are_those_of_its_shape() {
        let mut t = circle_tracker(Some(3.0));
        // Closing on a circle of 0.56 m (80% of the 0.7 asked) until 20 s, then still.
        for k in 0..=60 {
            let s = k as f64;
            let r = 0.56 + 0.5 * (1.0 - s / 20.0).max(0.0);
            let mut robots = ring(6, r);
            robots[0].1.x += 0.3 * (1.0 - s / 20.0).max(0.0);
            t.add(s, robots);
        }
        let f = t.summary(0, Vec::new());
        assert!(f.formed && !f.deadlock, "{f:?}");
        assert_eq!(f.time_to_form_s, Some(30.0));
        assert!(f.line.is_none() && f.shape_since_s.is_none());
        let c = f.circle.unwrap();
        let [x, y] = c.circle_centre_m.unwrap();
        assert!((x - 1.0).abs() < 1e-9 && (y - 2.0).abs() < 1e-9, "{c:?}");
        assert!((c.circle_radius_m.unwrap() - 0.56).abs() < 1e-9);
        assert!((c.radius_ratio.unwrap() - 0.8).abs() < 1e-9);
        assert!(c.radial_rms_m.unwrap() < 1e-9 && c.radial_rms_ratio.unwrap() < 1e-9);
        assert!(c.angular_cv.unwrap() < 1e-9);
        assert_eq!((c.groups, c.group_sizes.as_slice()), (Some(1), &[6][..]));
        let cos30 = 3f64.sqrt() / 2.0;
        assert!((c.width_ratio.unwrap() - cos30).abs() < 1e-9);
        assert!((c.regular_width_ratio.unwrap() - cos30).abs() < 1e-12);
        assert!((c.min_width_over_diameter.unwrap() - cos30).abs() < 1e-9);
        // Round from 20 s: the whole second half.
        assert_eq!(c.round_share, Some(1.0));
    }

    #[test]
    fn two_far_circles_are_two_groups_and_no_circle() {
        let mut robots = ring(3, 0.5);
        robots.extend(
            ring(3, 0.5)
                .into_iter()
                .map(|(id, p)| (id + 3, p + nalgebra::Vector2::new(10.0, 0.0))),
        );
        let mut t = circle_tracker(Some(3.0));
        for k in 0..=30 {
            t.add(k as f64, robots.clone());
        }
        let f = t.summary(0, Vec::new());
        // Still, and far from one circle: a deadlock of the circle law.
        assert!(!f.formed && f.deadlock, "{f:?}");
        let c = f.circle.unwrap();
        assert_eq!((c.groups, c.group_sizes.as_slice()), (Some(2), &[3, 3][..]));
        // One circle through both: 5 m across, the robots bunched at two ends of it.
        assert!(
            c.radius_ratio.unwrap() > 7.0 && c.radial_rms_m.unwrap() > 0.3,
            "{c:?}"
        );
        assert!(
            c.angular_cv.unwrap() > 1.0 && c.width_ratio.unwrap() < 0.1,
            "{c:?}"
        );
        assert_eq!(c.round_share, Some(0.0));
        // Without a sensing range no groups are told.
        let c = CircleSummary::of(&[Point2::new(0.0, 0.0)], Some(1.0), None);
        assert_eq!(
            (c.groups, c.circle_radius_m, c.radius_ratio),
            (None, None, None)
        );
        assert!(c.group_sizes.is_empty());
    }

    #[test]
    fn a_switch_of_shape_judges_the_new_one_afresh_from_the_newest_sample() {
        let mut t = Tracker::new(&criteria());
        for k in 0..=30 {
            t.add(k as f64, team(0.0, 0.0));
        }
        assert!(t.summary(0, Vec::new()).formed);
        assert!(!t.set_shape(Law::Principal, None), "no formation law");
        assert_eq!(t.shape(), Shape::Line);
        assert!(t.set_shape(Law::CircleModified, Some(0.7)));
        assert_eq!(
            t.shape(),
            Shape::Circle {
                radius_m: Some(0.7)
            }
        );
        // Still in the line: neither formed nor a deadlock of the circle yet.
        let f = t.summary(0, Vec::new());
        assert!(!f.formed && !f.deadlock, "{f:?}");
        assert!(f.line.is_none() && f.circle.is_some());
        assert_eq!(f.shape_since_s, Some(30.0));
        // Three robots on a line make no circle; still there 10 s on, a deadlock.
        for k in 31..=40 {
            t.add(k as f64, team(0.0, 0.0));
        }
        let f = t.summary(0, Vec::new());
        assert!(!f.formed && f.deadlock, "{f:?}");
        // Onto a circle at 45 s, still from then: formed at 55 s.
        for k in 41..=60 {
            t.add(k as f64, ring(3, (k.min(45) - 40) as f64 * 0.14));
        }
        let f = t.summary(0, Vec::new());
        assert!(f.formed, "{f:?}");
        assert_eq!(f.time_to_form_s, Some(55.0));
        let c = f.circle.unwrap();
        assert!((c.radius_ratio.unwrap() - 1.0).abs() < 1e-9, "{c:?}");
        // Second half since 30 s: 45 s on, all round.
        assert_eq!(c.round_share, Some(1.0));
        // A circle law without a radius has the topology's.
        let mut t = circle_tracker(None);
        t.set_shape(Law::LineExisting, None);
        t.set_shape(Law::CircleExisting, None);
        assert_eq!(
            t.shape(),
            Shape::Circle {
                radius_m: Some(0.7)
            }
        );
    }

    #[test]
    fn a_line_summary_keeps_its_keys_and_a_circle_summary_has_the_circles() {
        let mut t = Tracker::new(&criteria());
        t.add(0.0, team(0.0, 0.0));
        let line = serde_json::to_value(t.summary(1, Vec::new())).unwrap();
        let mut keys: Vec<&str> = line
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "activations",
                "contacts",
                "deadlock",
                "formed",
                "largest_sample_gap_s",
                "line_angle_deg",
                "perception",
                "sampled_to_s",
                "samples",
                "spacing_cv",
                "straight_share",
                "straightness_m",
                "time_to_form_s"
            ]
        );
        let back: FormationSummary = serde_json::from_value(line).unwrap();
        assert!(back.line.is_some() && back.circle.is_none());
        assert_eq!(back, t.summary(1, Vec::new()));

        let mut t = circle_tracker(Some(3.0));
        t.add(0.0, ring(5, 0.7));
        t.set_shape(Law::CircleMerge, None);
        let circle = serde_json::to_value(t.summary(1, Vec::new())).unwrap();
        let o = circle.as_object().unwrap();
        for key in [
            "circle_centre_m",
            "circle_radius_m",
            "radius_ratio",
            "radial_rms_ratio",
            "angular_cv",
            "groups",
            "width_ratio",
            "formed",
            "time_to_form_s",
            "deadlock",
            "contacts",
            "shape_since_s",
        ] {
            assert!(o.contains_key(key), "{key}: {circle:#}");
        }
        assert!(!o.contains_key("straightness_m") && !o.contains_key("spacing_cv"));
        let back: FormationSummary = serde_json::from_value(circle).unwrap();
        assert!(back.line.is_none() && back.circle.is_some());
        assert_eq!(back, t.summary(1, Vec::new()));
        // Nothing sampled: the circle's keys are there, null.
        let none = serde_json::to_value(circle_tracker(None).summary(0, Vec::new())).unwrap();
        assert!(none["circle_centre_m"].is_null() && none["groups"].is_null());
    }

    #[test]
    fn the_sensing_range_is_the_rings_reach_from_rim_to_surface_or_perfect_sensings() {
        let topo = |file: &str| {
            swarm::topology::load(
                &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../topologies")
                    .join(file),
            )
            .expect("the shipped topology loads")
        };
        let inch = 0.0254;
        // Nomads: the sonar's 255 in from the rim, two radii of 9 in.
        let rings = sensing_range_m(&topo("line-modified.toml")).unwrap();
        assert!((rings - (255.0 + 18.0) * inch).abs() < 1e-9, "{rings}");
        // Ideal points: perfect sensing's range (the sonar's by default), centre to centre.
        let perfect = sensing_range_m(&topo("line-existing-ideal.toml")).unwrap();
        assert!((perfect - 255.0 * inch).abs() < 1e-9, "{perfect}");
        assert_eq!(sensing_range_m(&topo("ideal-rendezvous.toml")), None);
        assert!(Tracker::of(&topo("ideal-rendezvous.toml")).is_none());
        assert_eq!(
            Tracker::of(&topo("line-modified.toml")).unwrap().shape(),
            Shape::Line
        );
    }
}
