//! Figures of merit of a line formation (seed 000), from the robots' TRUE positions
//! as the supervisor samples them on `world/state`: the `formation` object of
//! `summary.json`, present only when the topology's law is a formation law.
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
//! How it fits together: `line` holds the geometry (pure); [`Tracker`] takes the
//! samples and keeps the window of the last `still_s`; [`Tracker::summary`] gives the
//! figures at the end.

pub use swarm::lines as line;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use swarm::topology::Formation;

/// A robot's true position at a sample.
pub type Position = (u32, Point2<f64>);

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
    straight: bool,
    formed: bool,
}

/// How many samples a window of `still_s` holds at most (see the module's doc).
const WINDOW_SAMPLES: f64 = 200.0;

/// Takes the sampled true positions of a run and judges, at each, whether the line is
/// formed: straightness under `formed_rms_m`, and every robot still (within
/// `still_m` of where it is now at every sample of the last `still_s`).
#[derive(Debug, Clone)]
pub struct Tracker {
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
    /// Every sample's time and whether the team was straight then (under
    /// `formed_rms`), for the share of the run's second half it was.
    straight: Vec<(f64, bool)>,
}

impl Tracker {
    pub fn new(f: &Formation) -> Tracker {
        Tracker {
            formed_rms_m: f.formed_rms_m,
            still_m: f.still_m,
            still_s: f.still_s,
            window: VecDeque::new(),
            verdict: None,
            formed_since: None,
            samples: 0,
            largest_gap_s: 0.0,
            straight: Vec::new(),
        }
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
        if self.straight.last().is_some_and(|(last, _)| t < *last) {
            self.straight.clear();
        }
        self.straight.push((t, verdict.straight));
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
        let straight = line::fit_line(&points)
            .is_some_and(|l| line::straightness_m(&points, &l) < self.formed_rms_m);
        Verdict {
            still,
            straight,
            formed: still && straight,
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
        let fit = line::fit_line(&points);
        let verdict = self.verdict.unwrap_or(Verdict {
            still: false,
            straight: false,
            formed: false,
        });
        // The second half of the run as sampled: after the line has had time to form.
        let straight_share = newest.and_then(|n| {
            let half = 0.5 * n.t;
            let late: Vec<bool> = self
                .straight
                .iter()
                .filter(|(t, _)| *t >= half)
                .map(|(_, s)| *s)
                .collect();
            (!late.is_empty())
                .then(|| late.iter().filter(|s| **s).count() as f64 / late.len() as f64)
        });
        FormationSummary {
            straightness_m: fit.map(|l| line::straightness_m(&points, &l)),
            spacing_cv: fit.and_then(|l| line::spacing_cv(&points, &l)),
            line_angle_deg: fit.and_then(|l| line::angle_deg(&l)),
            formed: verdict.formed,
            time_to_form_s: self.formed_since.filter(|_| verdict.formed),
            deadlock: verdict.still && !verdict.formed,
            contacts,
            activations,
            sampled_to_s: newest.map(|s| s.t),
            samples: self.samples,
            largest_sample_gap_s: self.largest_gap_s,
            straight_share,
            perception: None,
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

/// `summary.json`'s `formation`: seed 000's figures of merit, in metres, seconds and
/// degrees, from the robots' true positions. See the module's doc for what sampling
/// gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormationSummary {
    /// RMS perpendicular distance of the robots to their total-least-squares line.
    pub straightness_m: Option<f64>,
    /// Coefficient of variation of the gaps between neighbours along that line
    /// (`null` with one robot or all at one place along the line).
    pub spacing_cv: Option<f64>,
    /// The line's direction, 0 to 180 degrees from the x axis (`null` when the team has
    /// no direction: one robot, all on one spot).
    pub line_angle_deg: Option<f64>,
    /// Straightness under `formed_rms`, and no robot moved `still` over the last
    /// `still_for`, at the end.
    pub formed: bool,
    /// The first sampled simulated time from which it was formed to the end; `null` if
    /// not formed at the end. It includes the `still_for` it takes to be judged still.
    pub time_to_form_s: Option<f64>,
    /// Not formed, and no robot moved `still` over the last `still_for`: the team stopped
    /// short of a line.
    pub deadlock: bool,
    /// Contacts between bodies (the world's count).
    pub contacts: u64,
    pub activations: Vec<Activations>,
    /// The simulated time of the last sample (the world's last state).
    pub sampled_to_s: Option<f64>,
    pub samples: u64,
    /// The largest simulated time between two samples: how fine the times above are.
    pub largest_sample_gap_s: f64,
    /// The share of the samples in the run's second half whose straightness was under
    /// `formed_rms`: a line that holds its shape while its robots still shuffle
    /// within what their sonars tell them is straight most of the time, not
    /// `formed` (still).
    pub straight_share: Option<f64>,
    /// What the robots made out of their scans against the truth (the world's
    /// figures: sightings, errors, robots missed, ghosts), the swarm's and each robot's.
    pub perception: Option<swarm::report::PerceptionReport>,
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
        assert!(f.straightness_m.unwrap() < 1e-12);
        assert_eq!(f.line_angle_deg, Some(0.0));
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
        let share = f.straight_share.unwrap();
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
        assert!(f.straightness_m.unwrap() > 0.05);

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
        assert_eq!(
            (f.straightness_m, f.spacing_cv, f.line_angle_deg, f.samples),
            (None, None, None, 0)
        );
        assert!(!f.formed && !f.deadlock);
        // A team with no robot at all.
        let mut t = Tracker::new(&criteria());
        t.add(0.0, Vec::new());
        t.add(20.0, Vec::new());
        let f = t.summary(0, Vec::new());
        assert_eq!(f.straightness_m, None);
        assert!(!f.formed && !f.deadlock);
    }
}
