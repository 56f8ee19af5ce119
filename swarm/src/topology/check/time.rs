//! `[time]`: the mode, the neighbours' poses, and the numbers through `check_timing`.

use super::messages::settings;
use super::units::show;
use super::{Checker, Span};
use crate::topology::defaults::IDEAL_CONTROL_PERIOD_S;
use crate::topology::limits::*;
use crate::topology::model::*;
use crate::topology::raw::*;

/// `neighbour_poses`: how many steps old the neighbours' poses are (`Timing::neighbour_lag_steps`).
const NEIGHBOUR_POSES: &[(&str, u64)] = &[("same-step", 0), ("previous-step", 1)];

impl Checker<'_> {
    pub(super) fn timing(
        &mut self,
        t: &S<RawTime>,
        default_period: Option<(f64, Option<Span>)>,
        default_lag: u64,
    ) -> Option<Timing> {
        let r = t.get_ref();
        let mode = match &r.mode {
            Some(m) => self.keyword(m, "time mode", Mode::NAMES),
            None => {
                let choices = settings("mode", Mode::NAMES);
                self.err(&t.span(), format!("time: missing {choices}"));
                None
            }
        };
        if r.duration.is_none() {
            self.err(
                &t.span(),
                "time: missing `duration`, the simulated seconds to run",
            );
        }
        let neighbour_lag = match &r.neighbour_poses {
            Some(v) => self.keyword(v, "neighbour pose timing", NEIGHBOUR_POSES),
            None => Some(default_lag),
        };
        // The numbers go through `check_timing` as written, the rule the supervisor's
        // command-line overrides obey too. What is missing (reported) or defaulted gets
        // a stand-in that raises no problem of its own.
        let raw = |v: &Option<S<f64>>| v.as_ref().map(|v| *v.get_ref());
        let duration = raw(&r.duration);
        let (period, period_span) = match (&r.control_period, &default_period) {
            (Some(p), _) => (Some(*p.get_ref()), Some(p.span())),
            (None, Some((p, span))) => (Some(*p), span.clone()),
            (None, None) => (None, None), // the robot model is broken: reported
        };
        let stand_in_period = match duration {
            Some(d) if d.is_finite() && d > 0.0 => d.min(MAX_CONTROL_PERIOD_S),
            _ => IDEAL_CONTROL_PERIOD_S,
        };
        let timing = Timing {
            mode: mode.unwrap_or(Mode::Lockstep),
            duration_s: duration.unwrap_or(MAX_DURATION_S),
            rate: raw(&r.rate).unwrap_or(1.0),
            control_period_s: period.unwrap_or(stand_in_period),
            physics_hz: raw(&r.physics_hz).unwrap_or(1000.0),
            lockstep_timeout_s: raw(&r.lockstep_timeout).unwrap_or(2.0),
            neighbour_lag_steps: neighbour_lag.unwrap_or(0),
        };
        let problems = check_timing(&timing);
        for p in &problems {
            let written = match p.key {
                TimingKey::Duration => &r.duration,
                TimingKey::Rate => &r.rate,
                TimingKey::ControlPeriod => &r.control_period,
                TimingKey::PhysicsHz => &r.physics_hz,
                TimingKey::LockstepTimeout => &r.lockstep_timeout,
            };
            let name = p.key.name();
            match (written, p.key) {
                (Some(v), _) => {
                    let got = self.got(&v.span(), p.key.unit());
                    self.err(&v.span(), format!("time.{name} {}, got {got}", p.rule));
                }
                (None, TimingKey::ControlPeriod) if period.is_some() => {
                    // The robot model's command period, where it is written if it is.
                    let (span, got) = match &period_span {
                        Some(s) => (s.clone(), self.got(s, "s")),
                        None => (t.span(), format!("{} s", show_number(p.value))),
                    };
                    self.err(
                        &span,
                        format!(
                            "time.control_period (by default the robot model's command_period) {}, got {got}",
                            p.rule
                        ),
                    );
                }
                // A stand-in for what is missing or broken, reported already.
                (None, _) => {}
            }
        }
        if !problems.is_empty() {
            return None;
        }
        let span = r.control_period.as_ref().map_or(t.span(), |p| p.span());
        let steps = timing.control_period_s * timing.physics_hz;
        if (steps - steps.round()).abs() > 1e-6 * steps {
            self.warn(
                &span,
                format!(
                    "time.control_period {} s is not a whole number of physics steps (1/{} s)",
                    show(timing.control_period_s),
                    show(timing.physics_hz)
                ),
            );
        }
        let mode = mode?;
        if let (Mode::Lockstep, Some(v)) = (mode, &r.rate) {
            self.warn(
                &v.span(),
                "time.rate applies only to realtime mode; a lockstep run goes as fast as it can",
            );
        }
        if let (Mode::Realtime, Some(v)) = (mode, &r.lockstep_timeout) {
            self.warn(
                &v.span(),
                "time.lockstep_timeout applies only to lockstep mode",
            );
        }
        // Every value was written and good, or defaulted.
        duration?;
        period?;
        Some(Timing {
            mode,
            neighbour_lag_steps: neighbour_lag?,
            ..timing
        })
    }

    /// A robot command period (written at `v`, named `what` in messages, `ctx` the robot)
    /// against the timing: the world takes commands at its substeps, so a shorter period
    /// is no period at all.
    pub(super) fn command_period_fits(
        &mut self,
        v: &S<f64>,
        what: &str,
        ctx: &str,
        t: &Timing,
    ) -> bool {
        let period = *v.get_ref();
        if period * t.physics_hz < 1.0 - 1e-9 {
            let got = self.got(&v.span(), "s");
            self.err(
                &v.span(),
                format!(
                    "{ctx}{what} must not be shorter than one physics step (1/{} s), got {got}",
                    show_number(t.physics_hz)
                ),
            );
            return false;
        }
        true
    }
}
