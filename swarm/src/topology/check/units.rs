//! Numbers as written: their units, their scale to SI, their ranges (`limits`) and
//! how they are shown in messages.

use super::{Checker, Span};
use crate::topology::limits::*;
use crate::topology::model::*;
use crate::topology::raw::*;
use nalgebra::Point2;

#[derive(Clone, Copy, PartialEq)]
pub(super) enum Rule {
    Finite,
    Positive,
    NonNegative,
    /// In [0, 1].
    Fraction,
}

/// What kind of quantity a number is, for its unit in messages, its scale to SI and its
/// range (`limits`).
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Dim {
    /// Counts, fractions, factors, coefficients, 1/s: no conversion, and no range but
    /// the rule's (and the caller's).
    Plain(&'static str),
    /// In the file's unit: at most `MAX_LENGTH_M`, and if not 0, at least `MIN_LENGTH_M`
    /// (unless a coordinate, which may be anything in range).
    Length,
    /// At most `MAX_SPEED_M_S`, at least `MIN_LENGTH_M` per second.
    Speed,
    /// At most `MAX_ACCEL_M_S2`, at least `MIN_LENGTH_M` per second squared.
    Accel,
    /// Seconds: at most `MAX_DURATION_S`.
    Time,
    /// Hertz: a period from a microsecond (`MAX_PHYSICS_HZ`) to `MAX_DURATION_S`.
    Hz,
    /// Pixels: at most `MAX_PIXELS`.
    Px,
    /// Degrees: one turn either way at most.
    Deg,
}

impl Dim {
    /// The largest magnitude of this dimension in SI, and why, for messages.
    pub(super) fn max(self) -> Option<(f64, &'static str)> {
        match self {
            Dim::Plain(_) => None,
            Dim::Length => Some((
                MAX_LENGTH_M,
                "1000 km: the world's double-precision metres resolve a nanometre up to there",
            )),
            Dim::Speed => Some((
                MAX_SPEED_M_S,
                "360 km/h: faster bodies pass through each other between physics substeps",
            )),
            Dim::Accel => Some((MAX_ACCEL_M_S2, "about a thousand g")),
            Dim::Time => Some((
                MAX_DURATION_S,
                "about 31.7 years: simulated time counts whole nanoseconds in 64 bits",
            )),
            Dim::Hz => Some((MAX_PHYSICS_HZ, "a period of a microsecond")),
            Dim::Px => Some((MAX_PIXELS, "a hundred times the largest image")),
            Dim::Deg => Some((MAX_ANGLE_DEG, "one turn")),
        }
    }

    /// The smallest non-zero magnitude of this dimension in SI (for values that are not
    /// coordinates), and what it is, for messages.
    pub(super) fn min(self) -> Option<(f64, &'static str)> {
        match self {
            Dim::Length => Some((MIN_LENGTH_M, "a micrometre")),
            // As lengths: a micrometre a second (squared). Also what keeps a tiny value
            // in mm or inches from being 0 in metres, which the world reads as no wheel
            // speed, or no acceleration limit at all.
            Dim::Speed => Some((MIN_LENGTH_M, "a micrometre a second")),
            Dim::Accel => Some((MIN_LENGTH_M, "a micrometre a second squared")),
            Dim::Hz => Some((1.0 / MAX_DURATION_S, "a period of at most 1e9 s")),
            _ => None,
        }
    }
}

impl Checker<'_> {
    /// The value's text as written, with its unit: "-200 mm".
    pub(super) fn got(&self, span: &Span, unit: &str) -> String {
        let text = self.src.slice(span).trim();
        if unit.is_empty() {
            text.to_string()
        } else {
            format!("{text} {unit}")
        }
    }

    pub(super) fn unit_name(&self, dim: Dim) -> &'static str {
        let u = match self.unit {
            Unit::M => 0,
            Unit::Mm => 1,
            Unit::In => 2,
        };
        match dim {
            Dim::Plain(s) => s,
            Dim::Length => ["m", "mm", "in"][u],
            Dim::Speed => ["m/s", "mm/s", "in/s"][u],
            Dim::Accel => ["m/s^2", "mm/s^2", "in/s^2"][u],
            Dim::Time => "s",
            Dim::Hz => "Hz",
            Dim::Px => "px",
            Dim::Deg => "deg",
        }
    }

    fn scale(&self, dim: Dim) -> f64 {
        match dim {
            Dim::Length | Dim::Speed | Dim::Accel => self.unit.metres(),
            _ => 1.0,
        }
    }

    /// A length in SI shown in the file's unit, for messages.
    pub(super) fn show_len(&self, metres: f64) -> String {
        format!(
            "{} {}",
            show(metres / self.unit.metres()),
            self.unit_name(Dim::Length)
        )
    }

    /// Checks a number against `rule` and its dimension's range, and converts it to SI.
    /// `what` names it in messages.
    pub(super) fn num(&mut self, v: &S<f64>, what: &str, dim: Dim, rule: Rule) -> Option<f64> {
        let x = *v.get_ref();
        let problem = if !x.is_finite() {
            Some("must be a finite number".to_string())
        } else {
            match rule {
                Rule::Positive if x <= 0.0 => Some("must be positive".to_string()),
                Rule::NonNegative if x < 0.0 => Some("must not be negative".to_string()),
                Rule::Fraction if !(0.0..=1.0).contains(&x) => {
                    Some("must be between 0 and 1".to_string())
                }
                _ => self.out_of_range(x, dim, rule),
            }
        };
        match problem {
            Some(p) => {
                let got = self.got(&v.span(), self.unit_name(dim));
                self.err(&v.span(), format!("{what} {p}, got {got}"));
                None
            }
            None => Some(x * self.scale(dim)),
        }
    }

    /// What is wrong with `x`, a finite value as written that obeys `rule`, for its
    /// dimension's range (`limits`, in SI), in words: the bound is shown in the file's
    /// unit. The range is checked in SI, where a value that is not 0 as written may
    /// have underflowed to 0 (5e-324 mm is 0 m).
    fn out_of_range(&self, x: f64, dim: Dim, rule: Rule) -> Option<String> {
        let si = x * self.scale(dim);
        let unit = self.unit_name(dim);
        let in_file = |x: f64| {
            let shown = show_number(x / self.scale(dim));
            if unit.is_empty() {
                shown
            } else {
                format!("{shown} {unit}")
            }
        };
        if let Some((max, why)) = dim.max() {
            if si.abs() > max {
                return Some(if rule == Rule::Finite && si < 0.0 {
                    format!("must be at least {} ({why})", in_file(-max))
                } else {
                    format!("must be at most {} ({why})", in_file(max))
                });
            }
        }
        if let Some((min, what)) = dim.min() {
            let magnitude = rule != Rule::Finite; // a coordinate may be near 0
            if magnitude && x != 0.0 && si.abs() < min {
                let zero = if rule == Rule::Positive { "" } else { "0 or " };
                return Some(format!("must be {zero}at least {} ({what})", in_file(min)));
            }
        }
        None
    }

    pub(super) fn opt_num(
        &mut self,
        v: &Option<S<f64>>,
        what: &str,
        dim: Dim,
        rule: Rule,
    ) -> Option<Option<f64>> {
        match v {
            None => Some(None),
            Some(v) => self.num(v, what, dim, rule).map(Some),
        }
    }

    /// Both numbers of a `[a, b]`, each checked as [`Self::num`] does (so that both
    /// are reported), named `names`.
    pub(super) fn pair(
        &mut self,
        v: &Pair<f64>,
        names: [&str; 2],
        dim: Dim,
        rule: Rule,
    ) -> (Option<f64>, Option<f64>) {
        let a = self.num(&v.0, names[0], dim, rule);
        let b = self.num(&v.1, names[1], dim, rule);
        (a, b)
    }

    /// A finite `[x, y]` in the file's length unit, in metres.
    pub(super) fn point(&mut self, v: &S<Pair<f64>>, what: &str) -> Option<Point2<f64>> {
        let names = [format!("{what} x"), format!("{what} y")];
        let (x, y) = self.pair(
            v.get_ref(),
            [&names[0], &names[1]],
            Dim::Length,
            Rule::Finite,
        );
        Some(Point2::new(x?, y?))
    }
}

/// A number for messages: up to 6 decimals, trailing zeros dropped; in exponent form
/// if that would hide it or take more than ten digits.
pub(super) fn show(x: f64) -> String {
    if !x.is_finite() || x.abs() >= 1e9 || (x != 0.0 && x.abs() < 1e-6) {
        return show_number(x);
    }
    plain_number(x)
}

pub(super) fn show3(x: f64) -> String {
    let s = format!("{x:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
