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
