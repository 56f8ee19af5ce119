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
//!
//! The normal draws take the bits of the robot's own [`Stream`] through a
//! ziggurat (Marsaglia and Tsang's, 256 layers) rather than the stream's
//! polar method: on a command-period boundary every Create of a crowd draws
//! four, and the polar method's logarithm and square root made that
//! substep half again as long as the others at 10 000 robots. Ninety-nine
//! draws in a hundred here cost one 64-bit draw, a multiplication and a
//! comparison.

use std::sync::OnceLock;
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
    gaussian(stream, mean, 0.5 * mean).abs().min(1.0)
}

/// Encoder noise, in metres, for `rolled_m` of travel (no draw when 0).
pub(crate) fn noise_m(stream: &mut Stream, fraction: f64, rolled_m: f64) -> f64 {
    gaussian(stream, 0.0, fraction * rolled_m)
}

/// A normal draw with this mean and standard deviation; exactly `mean`
/// without a draw when `std` is 0, as [`Stream::gaussian`], so that turning
/// noise off does not shift the stream.
fn gaussian(stream: &mut Stream, mean: f64, std: f64) -> f64 {
    if std == 0.0 {
        mean
    } else {
        mean + std * standard_normal(stream)
    }
}

/// Where the ziggurat's tail starts, and the area of each of its layers.
const ZIGGURAT_R: f64 = 3.654_152_885_361_009;
const ZIGGURAT_AREA: f64 = 4.928_673_233_99e-3;

/// The ziggurat's layers: `x[i]` the right edge of layer `i` (decreasing,
/// from the base strip's `x[0]` through `x[1] = R` to `x[256] = 0`), `f[i]`
/// the (unnormalised) density `exp(-x^2 / 2)` there.
struct Ziggurat {
    x: [f64; 257],
    f: [f64; 257],
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: OnceLock<Ziggurat> = OnceLock::new();
    TABLES.get_or_init(|| {
        let density = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; 257];
        x[0] = ZIGGURAT_AREA / density(ZIGGURAT_R);
        x[1] = ZIGGURAT_R;
        for i in 2..256 {
            // The layer above has the same area: x[i] (f(x[i]) - f(x[i-1])) = A.
            x[i] = (-2.0 * (ZIGGURAT_AREA / x[i - 1] + density(x[i - 1])).ln()).sqrt();
        }
        Ziggurat {
            x,
            f: x.map(density),
        }
    })
}

/// A standard normal draw from `stream`'s bits. Each try takes one 64-bit
/// draw: its low 8 bits pick a layer, its top 53 a point across it; the
/// point is taken at once if it lies under every part of the density in its
/// layer, else tested against the density itself (or, in the base strip,
/// replaced by a draw from the tail).
pub(crate) fn standard_normal(stream: &mut Stream) -> f64 {
    let z = ziggurat();
    loop {
        let bits = stream.next_u64();
        let i = (bits & 0xff) as usize;
        // Uniform on [-1, 1), exactly: 53 bits times 2^-52, less 1.
        let u = (bits >> 11) as f64 * (1.0 / (1u64 << 52) as f64) - 1.0;
        let x = u * z.x[i];
        if x.abs() < z.x[i + 1] {
            return x;
        }
        if i == 0 {
            return normal_tail(stream, u < 0.0);
        }
        let y = z.f[i + 1] + (z.f[i] - z.f[i + 1]) * stream.uniform();
        if y < (-0.5 * x * x).exp() {
            return x;
        }
    }
}

/// A draw from the normal tail beyond the ziggurat's `R` (Marsaglia's
/// method), negated if `negative`.
fn normal_tail(stream: &mut Stream, negative: bool) -> f64 {
    loop {
        let x = -(1.0 - stream.uniform()).ln() / ZIGGURAT_R;
        let y = -(1.0 - stream.uniform()).ln();
        if 2.0 * y >= x * x {
            let t = ZIGGURAT_R + x;
            return if negative { -t } else { t };
        }
    }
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
    fn ziggurat_layers_close_at_the_mode() {
        // The top layer, built from the bottom up, must end at f(0) = 1
        // with the same area as the others.
        let z = ziggurat();
        let top = z.x[255] * (1.0 - z.f[255]);
        assert!((top - ZIGGURAT_AREA).abs() < 1e-9, "{top}");
        assert!(z.x.windows(2).all(|w| w[0] > w[1]));
    }

    #[test]
    fn standard_normal_has_the_normal_moments_and_tails() {
        let mut s = Stream::new(9, "world", "encoder/1");
        let n = 1_000_000;
        let xs: Vec<f64> = (0..n).map(|_| standard_normal(&mut s)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let m2 = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let m4 = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n as f64;
        // Standard errors: 0.001 for the mean, 0.0014 for the variance,
        // about 0.025 for the fourth moment (3).
        assert!(mean.abs() < 0.005, "mean {mean}");
        assert!((m2 - 1.0).abs() < 0.007, "variance {m2}");
        assert!((m4 - 3.0).abs() < 0.12, "fourth moment {m4}");
        let beyond = |t: f64| xs.iter().filter(|x| x.abs() > t).count() as f64 / n as f64;
        // P(|Z| > 1) = 0.3173, > 2 = 0.0455, > 3 = 0.0027, > R = 0.00026: the
        // tail draws are right too (sd of each fraction at most 0.0005).
        for (t, p) in [
            (1.0, 0.3173),
            (2.0, 0.0455),
            (3.0, 0.0027),
            (ZIGGURAT_R, 0.000258),
        ] {
            let got = beyond(t);
            assert!(
                (got - p).abs() < 4.0 * (p * (1.0 - p) / n as f64).sqrt() + 1e-5,
                "P(|Z| > {t}) = {got}, not {p}"
            );
        }
        let negative = xs.iter().filter(|&&x| x < 0.0).count() as f64 / n as f64;
        assert!((negative - 0.5).abs() < 0.002, "{negative}");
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
