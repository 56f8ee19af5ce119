//! Encoders and slip: what the wheels say against what the body did.
//!
//! Each wheel's encoder counts what the wheel *turned*. Its ground travel is
//! that times `1 - slip`, with the slip fraction drawn per wheel once per
//! command period as `min(|N(wheel_slip, wheel_slip / 2)|, 1)`: the encoders
//! read more than the body moved, which is why dead reckoning drifts.
//!
//! The count is kept as an unwrapped `f64` so that fractions of a count carry
//! over (no drift by rounding), and read out as the Create does, a wrapping
//! 16-bit counter. Encoder noise is added once per command period (the
//! Create's sensor period) as `N(0, encoder_noise * distance rolled in the
//! period)`, so that its size does not depend on the physics rate; per-substep
//! draws would shrink with `1 / sqrt(physics_hz)`.

use swarm::rng::Stream;

/// Encoder counts per metre a wheel rolls.
pub(crate) fn counts_per_m(counts_per_rev: f64, wheel_diameter_m: f64) -> f64 {
    let c = counts_per_rev / (std::f64::consts::PI * wheel_diameter_m);
    if c.is_finite() && c > 0.0 {
        c
    } else {
        0.0
    }
}

/// The 16-bit reading of an unwrapped count: `floor(count) mod 65536`.
pub(crate) fn reading(count: f64) -> u16 {
    (count.floor() as i64).rem_euclid(1 << 16) as u16
}

/// One wheel's slip fraction for a command period (no draw when `mean` is 0).
pub(crate) fn slip_draw(stream: &mut Stream, mean: f64) -> f64 {
    stream.gaussian(mean, 0.5 * mean).abs().min(1.0)
}

/// Encoder noise, in metres, for `rolled_m` of travel (no draw when 0).
pub(crate) fn noise_m(stream: &mut Stream, fraction: f64, rolled_m: f64) -> f64 {
    stream.gaussian(0.0, fraction * rolled_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn create_encoder_scale() {
        // 508.8 counts per 72 mm wheel revolution: 2249.39 counts per metre.
        let c = counts_per_m(508.8, 0.072);
        assert!((c - 2249.39).abs() < 0.001, "{c}");
        assert_eq!(counts_per_m(508.8, 0.0), 0.0);
    }

    #[test]
    fn reading_wraps_both_ways() {
        assert_eq!(reading(0.0), 0);
        assert_eq!(reading(0.99), 0);
        assert_eq!(reading(65535.5), 65535);
        assert_eq!(reading(65536.0), 0);
        assert_eq!(reading(65537.2), 1);
        assert_eq!(reading(-0.5), 65535);
        assert_eq!(reading(-65536.0), 0);
    }

    #[test]
    fn slip_is_a_fraction_with_the_asked_mean() {
        let mut s = Stream::new(5, "world", "slip/1");
        let n = 100_000;
        let draws: Vec<f64> = (0..n).map(|_| slip_draw(&mut s, 0.05)).collect();
        assert!(draws.iter().all(|d| (0.0..=1.0).contains(d)));
        let mean = draws.iter().sum::<f64>() / n as f64;
        // |N(m, m/2)| has mean m + 0.85% (the fold): 0.0504, sd of the mean 8e-5
        assert!((mean - 0.05).abs() < 0.001, "{mean}");
        let mut s = Stream::new(5, "world", "slip/1");
        assert_eq!(slip_draw(&mut s, 0.0), 0.0);
        assert_eq!(
            s.next_u64(),
            Stream::new(5, "world", "slip/1").next_u64(),
            "no draw"
        );
    }
}
