//! The ranges of the topology's numbers: what the simulation can represent, and what a
//! file can mean. Every number of a file is checked against these (in SI units, after
//! conversion), and so are the supervisor's command-line overrides of `[time]`
//! ([`check_timing`]), so that a run never starts from a value that the world's f64
//! metres or its u64 nanoseconds of simulated time cannot carry.
//!
//! The reasons, in short: simulated time counts whole nanoseconds in a `u64` (584 years
//! at most, [`crate::time::s_to_ns`]); the world integrates positions in f64 metres in
//! substeps of `1 / physics_hz`; the world waits and sleeps in `std::time::Duration`s,
//! which a huge f64 second count overflows (a panic, not an error).

use super::model::Timing;
use std::fmt;

/// The longest run, and the longest of any other time in a file (delays, latencies,
/// back-offs, lights-off times), in seconds: 1e9 s, about 31.7 years. In nanoseconds
/// that is 1e18, a factor 18 below `u64::MAX` (1.8e19 ns, 584 years), which leaves room
/// for the sums the processes make (a frame's exposure plus its latency, a step's time
/// plus a radio delay, a resumed step times the period) without wrapping. At 1e9 s an
/// f64 still resolves 0.12 us, finer than the shortest physics substep (1 us).
pub const MAX_DURATION_S: f64 = 1e9;

/// The physics rate below which the world's integration is too coarse for the Create's
/// 15 ms command period and wheel accelerations.
pub const MIN_PHYSICS_HZ: f64 = 500.0;

/// The fastest physics: a 1 us substep. Simulated time counts whole nanoseconds, so a
/// substep is still 1000 of them (the rounding of a step's time stays under 0.05%), and
/// a substep already costs the world about a microsecond per robot: a faster rate only
/// makes a run slower without changing what it computes.
pub const MAX_PHYSICS_HZ: f64 = 1e6;

/// The longest control period (and robot command period), in seconds. A mobile robot's
/// controller acts many times a second (the Create takes a command every 15 ms); the
/// world integrates a whole period in one go, without looking at its channels or its
/// signals, so a longer one would make it deaf for that long (at 1 MHz physics, 10 s is
/// already 1e7 substeps).
pub const MAX_CONTROL_PERIOD_S: f64 = 10.0;

/// Realtime rates (simulated seconds per wall-clock second) from 1/1000 to 1000. Each
/// control period gets `control_period / rate` of wall clock: at 1000 the Create's 15 ms
/// period gets 15 us, less than one wake-up and message hop between processes (tens of
/// microseconds, README), so a faster run is not paced any more (lockstep runs go as
/// fast as they can). At 1/1000 a period takes 15 s of wall clock: slower is a pause,
/// not a run (`supervisor stop` pauses). The bounds also keep every wall-clock wait a
/// `Duration` can hold.
pub const MIN_RATE: f64 = 1e-3;
/// See [`MIN_RATE`].
pub const MAX_RATE: f64 = 1e3;

/// The lockstep timeout, from 1 ms (the world waits in 1 ms slices: a shorter timeout
/// would be 1 ms anyway) to an hour (a bounded wait for a silent agent that lasts longer
/// is a hang).
pub const MIN_LOCKSTEP_TIMEOUT_S: f64 = 1e-3;
/// See [`MIN_LOCKSTEP_TIMEOUT_S`].
pub const MAX_LOCKSTEP_TIMEOUT_S: f64 = 3600.0;

/// The largest length or coordinate, in metres: 1000 km. The world integrates positions
/// in f64 metres; at 1e6 m an f64 resolves 1.2e-10 m (2.3e-10 m at the far corner of a
/// field that starts there), so a substep's move of a nanometre (1 mm/s at the fastest
/// physics) still counts everywhere, and squared distances (1e12 m^2) stay exact to far
/// below a millimetre. A field of 1e308 m overflows its own centre and area.
pub const MAX_LENGTH_M: f64 = 1e6;

/// The smallest non-zero length, in metres: a micrometre, far below anything a robot or
/// its region measures (the world resolves contacts to 0.2 mm), and far enough above
/// zero that ratios of lengths (an ellipse's a / b, a field over a body) stay within
/// 1e12, well inside an f64's 16 digits.
pub const MIN_LENGTH_M: f64 = 1e-6;

/// The largest speed (a wheel's limit, the law's `alpha`), in m/s: 100 m/s (360 km/h).
/// A ground robot is far slower (the Create: 0.5 m/s); a faster one moves further in a
/// substep of the slowest physics (20 cm at 500 Hz) than the world's contact margin
/// (10 cm), and bodies would pass through each other between substeps.
pub const MAX_SPEED_M_S: f64 = 100.0;

/// The largest wheel acceleration, in m/s^2: 1e4 (a thousand g), which takes a wheel to
/// [`MAX_SPEED_M_S`] in 10 ms. Anything above it is no limit at all.
pub const MAX_ACCEL_M_S2: f64 = 1e4;

/// The largest pixel quantity (focal length, principal point, pixel noise, blur limit):
/// 1e7 px, a hundred times the largest image (100 000 px a side).
pub const MAX_PIXELS: f64 = 1e7;

/// The largest angle, in degrees, either way: one turn. A heading of 1e300 degrees is
/// finite, but its sine is noise.
pub const MAX_ANGLE_DEG: f64 = 360.0;

/// The most encoder counts per wheel revolution: a million, beyond any wheel encoder (the
/// Create's: 508.8).
pub const MAX_COUNTS_PER_REV: f64 = 1e6;

/// The largest magnitude of a Brown-Conrady distortion coefficient: a real lens's are
/// well under 1 (the C600 is given -0.05); 100 bends the field's corners past the image.
pub const MAX_DISTORTION: f64 = 100.0;

/// The encoders report a 16-bit count that the agents unwrap from one odometry reading
/// to the next (each control period): a wheel must turn fewer counts than this in a
/// period, or its travel is lost in the wrap.
pub const MAX_COUNTS_PER_PERIOD: f64 = i16::MAX as f64;

/// Which value of [`Timing`] a [`TimingProblem`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimingKey {
    Duration,
    Rate,
    ControlPeriod,
    PhysicsHz,
    LockstepTimeout,
}

impl TimingKey {
    /// The key's name in `[time]`.
    pub fn name(self) -> &'static str {
        match self {
            TimingKey::Duration => "duration",
            TimingKey::Rate => "rate",
            TimingKey::ControlPeriod => "control_period",
            TimingKey::PhysicsHz => "physics_hz",
            TimingKey::LockstepTimeout => "lockstep_timeout",
        }
    }

    /// The unit of its value, for messages ("" for the rate).
    pub fn unit(self) -> &'static str {
        match self {
            TimingKey::Rate => "",
            TimingKey::PhysicsHz => "Hz",
            _ => "s",
        }
    }
}

/// A value of a [`Timing`] out of its range.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingProblem {
    /// Which value.
    pub key: TimingKey,
    /// The value, as in the timing.
    pub value: f64,
    /// What it must be, as a phrase after the key's name: "must be positive".
    pub rule: String,
}

impl fmt::Display for TimingProblem {
    /// `time.duration must be at most 1e9 s (...), got 1e308 s`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = match self.key.unit() {
            "" => String::new(),
            u => format!(" {u}"),
        };
        write!(
            f,
            "time.{} {}, got {}{unit}",
            self.key.name(),
            self.rule,
            show_number(self.value)
        )
    }
}

/// Every value of `t` out of its range, in the order of [`TimingKey`]; empty if all is
/// well. The one rule for a run's timing: the topology checker applies it to the file's
/// `[time]`, and the supervisor to the timing its command-line overrides make.
///
/// ```
/// use swarm::topology::{check_timing, Mode, Timing, TimingKey};
/// let mut t = Timing {
///     mode: Mode::Lockstep,
///     duration_s: 60.0,
///     rate: 1.0,
///     control_period_s: 0.015,
///     physics_hz: 1000.0,
///     lockstep_timeout_s: 2.0,
///     neighbour_lag_steps: 1,
/// };
/// assert!(check_timing(&t).is_empty());
/// t.duration_s = 1e308;
/// let p = check_timing(&t);
/// assert_eq!(p[0].key, TimingKey::Duration);
/// assert!(p[0].to_string().starts_with("time.duration must be at most 1e9 s"));
/// ```
pub fn check_timing(t: &Timing) -> Vec<TimingProblem> {
    let mut out = Vec::new();
    let mut problem = |key: TimingKey, value: f64, rule: Option<String>| match rule {
        Some(rule) => {
            out.push(TimingProblem { key, value, rule });
            false
        }
        None => true,
    };
    let physics_ok = problem(
        TimingKey::PhysicsHz,
        t.physics_hz,
        range(
            t.physics_hz,
            MIN_PHYSICS_HZ,
            MAX_PHYSICS_HZ,
            "",
            "(a substep of a microsecond: simulated time counts whole nanoseconds)",
        ),
    );
    let period = t.control_period_s;
    let mut period_rule = positive(period, MAX_CONTROL_PERIOD_S, "s", "");
    if period_rule.is_none() && physics_ok && period * t.physics_hz < 1.0 - 1e-9 {
        period_rule = Some(format!(
            "must not be shorter than one physics step (1/{} s)",
            show_number(t.physics_hz)
        ));
    }
    let period_ok = period_rule.is_none();
    let duration = t.duration_s;
    let mut duration_rule = positive(
        duration,
        MAX_DURATION_S,
        "s",
        "(about 31.7 years: simulated time counts whole nanoseconds in 64 bits, 584 years at most, with room for sums)",
    );
    if duration_rule.is_none() && period_ok && duration < period {
        duration_rule = Some(format!(
            "must be at least one control period ({} s), or the run would take no step",
            show_number(period)
        ));
    }
    problem(TimingKey::Duration, duration, duration_rule);
    problem(
        TimingKey::Rate,
        t.rate,
        range(
            t.rate,
            MIN_RATE,
            MAX_RATE,
            "",
            "(simulated seconds per wall-clock second)",
        ),
    );
    problem(TimingKey::ControlPeriod, period, period_rule);
    problem(
        TimingKey::LockstepTimeout,
        t.lockstep_timeout_s,
        range(
            t.lockstep_timeout_s,
            MIN_LOCKSTEP_TIMEOUT_S,
            MAX_LOCKSTEP_TIMEOUT_S,
            "s",
            "(the world waits in 1 ms slices; a longer wait is a hang)",
        ),
    );
    out.sort_by_key(|p| p.key as u8);
    out
}

/// What is wrong with `x` for a value that must be finite, positive and at most `max`.
fn positive(x: f64, max: f64, unit: &str, why: &str) -> Option<String> {
    if !x.is_finite() {
        Some("must be a finite number".into())
    } else if x <= 0.0 {
        Some("must be positive".into())
    } else if x > max {
        Some(at_most(max, unit, why))
    } else {
        None
    }
}

/// What is wrong with `x` for a value that must be finite and in `[min, max]`.
fn range(x: f64, min: f64, max: f64, unit: &str, why: &str) -> Option<String> {
    if !x.is_finite() {
        Some("must be a finite number".into())
    } else if x < min {
        Some(format!(
            "must be at least {}{}",
            show_number(min),
            with_unit(unit)
        ))
    } else if x > max {
        Some(at_most(max, unit, why))
    } else {
        None
    }
}

fn at_most(max: f64, unit: &str, why: &str) -> String {
    let why = if why.is_empty() {
        String::new()
    } else {
        format!(" {why}")
    };
    format!(
        "must be at most {}{}{why}",
        show_number(max),
        with_unit(unit)
    )
}

fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// A number for messages: plain with up to 6 decimals (trailing zeros dropped) from 1e-3
/// to 1e6, else in exponent form with up to 7 significant digits (`1e9`, `2.5e-7`),
/// never 300 digits long.
pub(crate) fn show_number(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        // Seven significant digits, trailing zeros dropped: 1e9, 3.937008e-5.
        let e = format!("{x:.6e}");
        let (mantissa, exponent) = e.split_once('e').unwrap_or((&e, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    plain_number(x)
}

/// `x` with up to 6 decimals, trailing zeros dropped (`0.015`, `20`, never `-0`).
pub(crate) fn plain_number(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::Mode;

    fn timing() -> Timing {
        Timing {
            mode: Mode::Realtime,
            duration_s: 60.0,
            rate: 1.0,
            control_period_s: 0.015,
            physics_hz: 1000.0,
            lockstep_timeout_s: 2.0,
            neighbour_lag_steps: 1,
        }
    }

    #[test]
    fn numbers_are_shown_short() {
        assert_eq!(show_number(1e9), "1e9");
        assert_eq!(show_number(1e308), "1e308");
        assert_eq!(show_number(0.015), "0.015");
        assert_eq!(show_number(1e-6), "1e-6");
        assert_eq!(show_number(-0.0), "0");
        assert_eq!(show_number(1000.0), "1000");
        assert_eq!(show_number(999999.5), "999999.5");
        assert_eq!(show_number(1e6), "1e6");
        assert_eq!(show_number(1e-6 / 0.0254), "3.937008e-5");
        assert_eq!(show_number(-2.5e-7), "-2.5e-7");
        assert_eq!(show_number(f64::NAN), "NaN");
        assert_eq!(show_number(f64::NEG_INFINITY), "-inf");
    }

    #[test]
    fn every_bound_of_the_timing() {
        assert!(check_timing(&timing()).is_empty());
        let keys =
            |t: &Timing| -> Vec<TimingKey> { check_timing(t).iter().map(|p| p.key).collect() };
        type Edit = fn(&mut Timing);
        let cases: [(Edit, TimingKey); 12] = [
            (|t| t.duration_s = 1e308, TimingKey::Duration),
            (|t| t.duration_s = f64::NAN, TimingKey::Duration),
            (|t| t.duration_s = 0.0, TimingKey::Duration),
            (|t| t.duration_s = 0.01, TimingKey::Duration),
            (|t| t.rate = 1e-4, TimingKey::Rate),
            (|t| t.rate = f64::INFINITY, TimingKey::Rate),
            (|t| t.control_period_s = 11.0, TimingKey::ControlPeriod),
            (|t| t.control_period_s = 0.0009, TimingKey::ControlPeriod),
            (|t| t.physics_hz = 2e6, TimingKey::PhysicsHz),
            (|t| t.physics_hz = 499.0, TimingKey::PhysicsHz),
            (|t| t.lockstep_timeout_s = 1e-4, TimingKey::LockstepTimeout),
            (|t| t.lockstep_timeout_s = 1e300, TimingKey::LockstepTimeout),
        ];
        for (edit, key) in cases {
            let mut t = timing();
            edit(&mut t);
            assert_eq!(keys(&t), vec![key], "{t:?}");
        }
        // The bounds themselves are good.
        let mut t = timing();
        t.duration_s = MAX_DURATION_S;
        t.rate = MAX_RATE;
        t.physics_hz = MAX_PHYSICS_HZ;
        t.control_period_s = MAX_CONTROL_PERIOD_S;
        t.lockstep_timeout_s = MAX_LOCKSTEP_TIMEOUT_S;
        assert!(check_timing(&t).is_empty(), "{:?}", check_timing(&t));
        let mut t = timing();
        t.rate = MIN_RATE;
        t.physics_hz = MIN_PHYSICS_HZ;
        t.control_period_s = 1.0 / MIN_PHYSICS_HZ;
        t.duration_s = t.control_period_s;
        t.lockstep_timeout_s = MIN_LOCKSTEP_TIMEOUT_S;
        assert!(check_timing(&t).is_empty(), "{:?}", check_timing(&t));
    }

    #[test]
    fn problems_read_as_the_checker_writes() {
        let mut t = timing();
        t.duration_s = 1e308;
        t.rate = 0.0;
        let p = check_timing(&t);
        assert_eq!(
            p[0].to_string(),
            "time.duration must be at most 1e9 s (about 31.7 years: simulated time counts whole nanoseconds in 64 bits, 584 years at most, with room for sums), got 1e308 s"
        );
        assert_eq!(p[1].to_string(), "time.rate must be at least 0.001, got 0");
    }
}
