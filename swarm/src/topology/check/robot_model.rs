//! `[robot_model]` and each robot's `model`: the kind, the overrides of its defaults,
//! and whether the wheel encoders fit a control period.

use super::messages::settings;
use super::robots::Robot;
use super::units::{show, Dim, Rule};
use super::{Checker, Span};
use crate::topology::limits::*;
use crate::topology::model::*;
use crate::topology::raw::*;

/// Where a model table sets the keys that decide how many encoder counts a wheel turns
/// in a control period.
#[derive(Clone, Default)]
pub(super) struct EncoderSpans {
    max_wheel_speed: Option<Span>,
    counts_per_rev: Option<Span>,
    wheel_diameter: Option<Span>,
}

impl EncoderSpans {
    pub(super) fn of(m: &RawModel) -> EncoderSpans {
        EncoderSpans {
            max_wheel_speed: m.max_wheel_speed.as_ref().map(|v| v.span()),
            counts_per_rev: m.counts_per_rev.as_ref().map(|v| v.span()),
            wheel_diameter: m.wheel_diameter.as_ref().map(|v| v.span()),
        }
    }

    /// The first key written, in that order.
    pub(super) fn first(&self) -> Option<Span> {
        self.max_wheel_speed
            .clone()
            .or_else(|| self.counts_per_rev.clone())
            .or_else(|| self.wheel_diameter.clone())
    }
}

impl Checker<'_> {
    pub(super) fn kind(&mut self, m: &S<RawModel>) -> Option<RobotKind> {
        match &m.get_ref().kind {
            Some(k) => self.keyword(k, "robot kind", RobotKind::NAMES),
            None => {
                let choices = settings("kind", RobotKind::NAMES);
                self.err(&m.span(), format!("robot_model: missing {choices}"));
                None
            }
        }
    }

    /// Applies the overrides of `r` to `p`; false if any was bad. `prefix` names the table
    /// in messages, `ctx` the robot.
    pub(super) fn overrides(
        &mut self,
        p: &mut RobotParams,
        r: &RawModel,
        prefix: &str,
        ctx: &str,
    ) -> bool {
        let mut ok = true;
        let mut set = |c: &mut Self,
                       v: &Option<S<f64>>,
                       key: &str,
                       dim: Dim,
                       rule: Rule,
                       out: &mut f64| {
            if let Some(v) = v {
                let what = format!("{ctx}{prefix}{key}");
                let x = c.num(v, &what, dim, rule).and_then(|x| {
                        // Two keys have a range narrower than their dimension's.
                        let (max, why) = match key {
                            "command_period" => (
                                MAX_CONTROL_PERIOD_S,
                                "the robot takes a command this often; the world integrates a period in one go",
                            ),
                            "counts_per_rev" => (MAX_COUNTS_PER_REV, "beyond any wheel encoder"),
                            _ => return Some(x),
                        };
                        if x <= max {
                            return Some(x);
                        }
                        let got = c.got(&v.span(), c.unit_name(dim));
                        let unit = match c.unit_name(dim) {
                            "" => String::new(),
                            u => format!(" {u}"),
                        };
                        c.err(
                            &v.span(),
                            format!("{what} must be at most {}{unit} ({why}), got {got}", show_number(max)),
                        );
                        None
                    });
                match x {
                    Some(x) => *out = x,
                    None => ok = false,
                }
            }
        };
        set(
            self,
            &r.body_radius,
            "body_radius",
            Dim::Length,
            Rule::NonNegative,
            &mut p.body_radius_m,
        );
        set(
            self,
            &r.wheel_base,
            "wheel_base",
            Dim::Length,
            Rule::Positive,
            &mut p.wheel_base_m,
        );
        set(
            self,
            &r.max_wheel_speed,
            "max_wheel_speed",
            Dim::Speed,
            Rule::Positive,
            &mut p.max_wheel_speed_m_s,
        );
        set(
            self,
            &r.max_wheel_accel,
            "max_wheel_accel",
            Dim::Accel,
            Rule::Positive,
            &mut p.max_wheel_accel_m_s2,
        );
        set(
            self,
            &r.command_period,
            "command_period",
            Dim::Time,
            Rule::Positive,
            &mut p.command_period_s,
        );
        set(
            self,
            &r.counts_per_rev,
            "counts_per_rev",
            Dim::Plain(""),
            Rule::Positive,
            &mut p.counts_per_rev,
        );
        set(
            self,
            &r.wheel_diameter,
            "wheel_diameter",
            Dim::Length,
            Rule::Positive,
            &mut p.wheel_diameter_m,
        );
        set(
            self,
            &r.encoder_noise,
            "encoder_noise",
            Dim::Plain(""),
            Rule::Fraction,
            &mut p.encoder_noise,
        );
        set(
            self,
            &r.wheel_slip,
            "wheel_slip",
            Dim::Plain(""),
            Rule::Fraction,
            &mut p.wheel_slip,
        );
        set(
            self,
            &r.bump_ignore,
            "bump_ignore",
            Dim::Time,
            Rule::NonNegative,
            &mut p.bump_ignore_s,
        );
        if let Some(radio) = &r.radio {
            let rr = radio.get_ref();
            set(
                self,
                &rr.delay,
                "radio.delay",
                Dim::Time,
                Rule::NonNegative,
                &mut p.radio.delay_s,
            );
            set(
                self,
                &rr.jitter,
                "radio.jitter",
                Dim::Time,
                Rule::NonNegative,
                &mut p.radio.jitter_s,
            );
            set(
                self,
                &rr.loss,
                "radio.loss",
                Dim::Plain(""),
                Rule::Fraction,
                &mut p.radio.loss,
            );
        }
        for (v, key, out) in [
            (&r.max_steer_rate_deg_s, "max_steer_rate_deg_s", &mut p.steer.max_rate_rad_s),
            (&r.max_steer_accel_deg_s2, "max_steer_accel_deg_s2", &mut p.steer.max_accel_rad_s2),
        ] {
            let Some(v) = v else { continue };
            if p.kind != RobotKind::Nomad200 {
                self.err(&v.span(), format!("{ctx}{prefix}{key} is a synchronous drive's (kind = \"nomad200\"), not a {}'s", p.kind.name()));
                ok = false;
                continue;
            }
            match self.num(v, &format!("{ctx}{prefix}{key}"), Dim::Plain("deg/s"), Rule::Positive) {
                Some(x) => *out = x.to_radians(),
                None => ok = false,
            }
        }
        ok
    }

    /// Each Create's wheels turn fewer encoder counts in a control period than the 16-bit
    /// odometry can unwrap. Reported once where the cause is written: the robot's own
    /// model, else `[robot_model]`, else the control period.
    pub(super) fn encoders_fit(
        &mut self,
        robots: &[Robot],
        t: &Timing,
        team: &EncoderSpans,
        period_span: Option<Span>,
    ) {
        let mut said: Vec<Span> = Vec::new();
        for r in robots {
            let p = &r.spec.params;
            if p.kind != RobotKind::Create {
                continue;
            }
            let counts_per_m = p.counts_per_rev / (std::f64::consts::PI * p.wheel_diameter_m);
            let counts = counts_per_m * p.max_wheel_speed_m_s * t.control_period_s;
            if counts.is_nan() || counts <= MAX_COUNTS_PER_PERIOD {
                continue;
            }
            let (span, ctx) = match (r.encoder_spans.first(), team.first(), period_span.clone()) {
                (Some(s), _, _) => (s, format!("robot {}: ", r.spec.id)),
                (None, Some(s), _) | (None, None, Some(s)) => (s, String::new()),
                (None, None, None) => (r.id_span.clone(), format!("robot {}: ", r.spec.id)),
            };
            if said.contains(&span) {
                continue;
            }
            said.push(span.clone());
            let speed = p.max_wheel_speed_m_s / self.unit.metres();
            self.err(
                &span,
                format!(
                    "{ctx}the wheel encoders would wrap: at max_wheel_speed {} {} a wheel turns {} counts in a control period ({} s), more than the {} that the 16-bit odometry can unwrap; lower max_wheel_speed, counts_per_rev or the control period, or widen the wheel",
                    show(speed),
                    self.unit_name(Dim::Speed),
                    show_number(counts.round()),
                    show(t.control_period_s),
                    MAX_COUNTS_PER_PERIOD
                ),
            );
        }
    }
}
