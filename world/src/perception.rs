//! Perception figures (formation laws): how well each agent made out the others.
//!
//! An agent publishes `robot/{id}/perceived` when it decides: the robots it made
//! out of its scan (`Sighting`s, in its body frame at that moment; it stands still
//! while it scans), under a `RangeHeader` whose `sim_time_ns` is when it decided.
//! The world compares them with the truth at that time (the last states it
//! published are remembered; an older time is compared with the oldest kept):
//!
//! * each sighting is put into the world frame by the sensing robot's true pose and
//!   matched to the nearest true robot centre, itself left out, within the gate
//!   ([`gate_m`]: two body radii); its error is the distance between the two
//!   centres. A sighting matching nobody is a **ghost**;
//! * a true robot within sensing range (the sonar's reach from the rim to its
//!   surface; under perfect sensing, its centre within the perfect range) that no
//!   sighting matched is **missed**: occluded robots count, since the figure is
//!   what the perception lacks, whatever the cause.
//!
//! The totals ([`PerceptionTotals`]) are kept per robot; the run's are their sums
//! (and the largest error). They travel in each robot's `RobotTruth`, so that a
//! restarted world carries them on.
//!
//! The matching is a scan of every robot per sighting: agents perceive once an
//! activation (seconds apart), not every step.

use crate::World;
use std::collections::VecDeque;
use swarm::msg::{PerceptionTotals, RangeHeader, Sighting};
use swarm::topology::SensingKind;

/// How many published states are remembered: a realtime agent decides on a
/// state a period or two old.
const REMEMBERED: usize = 16;

/// One published state's positions and headings.
#[derive(Debug, Clone, Default)]
struct Remembered {
    t_ns: u64,
    x: Vec<f64>,
    y: Vec<f64>,
    c: Vec<f64>,
    s: Vec<f64>,
}

/// The totals and the remembered truth.
#[derive(Debug, Clone)]
pub(crate) struct Perception {
    pub(crate) totals: Vec<PerceptionTotals>,
    remembered: VecDeque<Remembered>,
}

impl Perception {
    pub(crate) fn new(n: usize) -> Perception {
        Perception {
            totals: vec![PerceptionTotals::default(); n],
            remembered: VecDeque::new(),
        }
    }

    /// Remembers the state at `t_ns` (reusing the oldest's buffers).
    pub(crate) fn remember(&mut self, t_ns: u64, x: &[f64], y: &[f64], c: &[f64], s: &[f64]) {
        if self.remembered.back().is_some_and(|r| r.t_ns == t_ns) {
            self.remembered.pop_back();
        }
        let mut r = if self.remembered.len() >= REMEMBERED {
            self.remembered.pop_front().unwrap_or_default()
        } else {
            Remembered::default()
        };
        r.t_ns = t_ns;
        for (to, from) in [(&mut r.x, x), (&mut r.y, y), (&mut r.c, c), (&mut r.s, s)] {
            to.clear();
            to.extend_from_slice(from);
        }
        self.remembered.push_back(r);
    }
}

/// The gate of a sighting by a robot of body radius `radius_m`: two body radii
/// (an ideal robot's, with no body, two of the largest body's; at least 5 cm).
pub fn gate_m(radius_m: f64, max_radius_m: f64) -> f64 {
    let r = if radius_m > 0.0 {
        radius_m
    } else {
        max_radius_m
    };
    (2.0 * r).max(0.05)
}

impl World {
    /// Takes robot `index`'s perception (`robot/{id}/perceived`: `header` and the
    /// robots it made out) into its totals. Ignored past the end or without
    /// sensing.
    pub fn perceived(&mut self, index: usize, header: &RangeHeader, sightings: &[Sighting]) {
        let n = self.len();
        let Some(sensing) = self.sensing().copied() else {
            return;
        };
        if index >= n {
            return;
        }
        let max_radius = self.radius.iter().copied().fold(0.0, f64::max);
        let t_ns = header.header.sim_time_ns;
        // The state published at that time, else the nearest remembered; the
        // present one if none is.
        // The present state counts too: a lockstep agent's sightings of step k come
        // in before the world advances past it (and remembers it).
        let now_ns = swarm::time::s_to_ns(self.time_s());
        let kept = self
            .perception
            .remembered
            .iter()
            .min_by_key(|r| r.t_ns.abs_diff(t_ns))
            .filter(|r| r.t_ns.abs_diff(t_ns) < now_ns.abs_diff(t_ns));
        let (x, y, c, s): (&[f64], &[f64], &[f64], &[f64]) = match kept {
            Some(r) if r.x.len() == n => (&r.x, &r.y, &r.c, &r.s),
            _ => (&self.x, &self.y, &self.c, &self.s),
        };
        let gate = gate_m(self.radius[index], max_radius);
        let mut matched = vec![false; n];
        let mut t = self.perception.totals[index];
        t.scans += 1;
        for sight in sightings {
            t.sightings += 1;
            let wx = x[index] + c[index] * sight.x_m - s[index] * sight.y_m;
            let wy = y[index] + s[index] * sight.x_m + c[index] * sight.y_m;
            let nearest = (0..n)
                .filter(|&j| j != index)
                .map(|j| (j, (x[j] - wx).hypot(y[j] - wy)))
                .filter(|&(_, d)| d <= gate)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest {
                Some((j, d)) => {
                    matched[j] = true;
                    t.matched += 1;
                    t.error_sum_m += d;
                    t.error_sq_sum_m2 += d * d;
                    t.error_max_m = t.error_max_m.max(d);
                }
                None => t.ghosts += 1,
            }
        }
        let rim = self.radius[index];
        for j in (0..n).filter(|&j| j != index && !matched[j]) {
            let d = (x[j] - x[index]).hypot(y[j] - y[index]);
            let within = match sensing.kind {
                SensingKind::Ring => d - rim - self.radius[j] <= sensing.sonar.max_m,
                SensingKind::Perfect => d <= sensing.perfect_range_m,
            };
            t.missed += u64::from(within);
        }
        self.perception.totals[index] = t;
    }

    /// Remembers the present truth as a published state's (what `advance`
    /// does before it integrates).
    #[cfg(test)]
    pub(crate) fn remember_now_for_tests(&mut self) {
        let t_ns = swarm::time::s_to_ns(self.time_s());
        self.perception
            .remember(t_ns, &self.x, &self.y, &self.c, &self.s);
    }

    /// Robot `index`'s perception totals so far, or `None` past the end.
    pub fn perception(&self, index: usize) -> Option<PerceptionTotals> {
        self.perception.totals.get(index).copied()
    }
}

#[cfg(test)]
mod tests;
