//! Clocks: the monotonic clock that stamps messages, and simulated time in whole
//! nanoseconds so that lockstep steps add up exactly.

/// `CLOCK_MONOTONIC` in nanoseconds: the same clock in every process of the machine,
/// so a receiver can subtract a sender's stamp.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// `2026-12-13T06:05:22.123Z`.
pub fn utc_stamp(t: std::time::SystemTime) -> String {
    let d = t.duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    let secs = d.as_secs();
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, day) = civil_from_days(days as i64);
    format!(
        "{y:04}-{m:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        d.subsec_millis()
    )
}

/// Howard Hinnant's days-to-civil algorithm: days since 1970-01-01 to (y, m, d).
pub fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// Seconds to whole nanoseconds (rounded), for simulated time.
pub fn s_to_ns(s: f64) -> u64 {
    if s <= 0.0 || !s.is_finite() {
        0
    } else {
        (s * 1e9).round() as u64
    }
}

/// Nanoseconds to seconds.
pub fn ns_to_s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// A realtime loop's schedule on the wall clock: period k ends at `origin + k *
/// period`, so that jitter in one period is made up in the next ones.
///
/// A loop that finds itself more than [`Pacer::MAX_LAG`] periods behind was paused
/// (SIGSTOP, Ctrl-Z, a debugger) or starved by its host: it does not run the missed
/// periods back to back, which would integrate the floor, or send commands, with
/// nobody able to answer in between. The schedule starts again from now instead,
/// and the slip is reported: simulated time stood still while the process did.
#[derive(Debug, Clone)]
pub struct Pacer {
    period_ns: u64,
    origin: std::time::Instant,
    /// Periods scheduled since `origin`.
    count: u64,
}

/// A period's end, as [`Pacer::next`] gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deadline {
    /// When the period ends.
    pub at: std::time::Instant,
    /// How far behind the schedule was when it started again from now (`None`: on
    /// schedule, or behind by at most [`Pacer::MAX_LAG`] periods, made up).
    pub slipped: Option<std::time::Duration>,
}

impl Pacer {
    /// Periods a loop may fall behind and still make them up.
    pub const MAX_LAG: u64 = 5;

    /// A schedule of `period` from `now` (at least 1 ns).
    pub fn new(period: std::time::Duration, now: std::time::Instant) -> Pacer {
        Pacer {
            period_ns: u64::try_from(period.as_nanos()).unwrap_or(u64::MAX).max(1),
            origin: now,
            count: 0,
        }
    }

    /// The end of the next period, the clock reading `now`.
    pub fn next(&mut self, now: std::time::Instant) -> Deadline {
        self.count += 1;
        let at = self.origin
            + std::time::Duration::from_nanos(self.period_ns.saturating_mul(self.count));
        let behind = now.saturating_duration_since(at);
        let lag = std::time::Duration::from_nanos(self.period_ns.saturating_mul(Self::MAX_LAG));
        if behind <= lag {
            return Deadline { at, slipped: None };
        }
        self.origin = now;
        self.count = 1;
        Deadline {
            at: now + std::time::Duration::from_nanos(self.period_ns),
            slipped: Some(behind),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    const P: Duration = Duration::from_millis(15);

    #[test]
    fn periods_follow_the_origin_and_jitter_is_made_up() {
        let t0 = Instant::now();
        let mut p = Pacer::new(P, t0);
        assert_eq!(p.next(t0).at, t0 + P);
        // Late by two periods: still on the old schedule, made up by short periods.
        let d = p.next(t0 + 4 * P);
        assert_eq!(
            d,
            Deadline {
                at: t0 + 2 * P,
                slipped: None
            }
        );
        assert_eq!(p.next(t0 + 4 * P).at, t0 + 3 * P);
    }

    #[test]
    fn a_pause_starts_the_schedule_again_from_now() {
        let t0 = Instant::now();
        let mut p = Pacer::new(P, t0);
        p.next(t0);
        // Paused 100 ms: seven periods behind, more than MAX_LAG.
        let now = t0 + P + Duration::from_millis(100);
        let d = p.next(now);
        assert_eq!(d.at, now + P);
        assert_eq!(d.slipped, Some(Duration::from_millis(100) - P));
        assert_eq!(p.next(now + P).at, now + 2 * P);
    }

    #[test]
    fn exactly_max_lag_behind_is_made_up() {
        let t0 = Instant::now();
        let mut p = Pacer::new(P, t0);
        let d = p.next(t0 + P + P * Pacer::MAX_LAG as u32);
        assert_eq!(d.slipped, None);
        assert_eq!(d.at, t0 + P);
    }
}
