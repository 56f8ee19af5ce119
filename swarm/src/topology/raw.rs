//! The file as written: serde's view of each table, in the file's units, every value
//! with its byte span. Nothing here is checked beyond its TOML type; `check` does the rest.
//!
//! Keys that the format requires are still `Option` here, so that the checker can report
//! every missing key at once (serde stops at the first) with a message that says what the
//! key is for.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::fmt;
use std::marker::PhantomData;
use toml::Spanned;

/// A value with its byte span in the file.
pub(crate) type S<T> = Spanned<T>;

/// Exactly two values in an array, `[x, y]`, each with its span.
#[derive(Debug, Clone)]
pub(crate) struct Pair<T>(pub S<T>, pub S<T>);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Pair<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Pair<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an array of exactly two values, like [x, y]")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Pair<T>, A::Error> {
                let a = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let b = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                let mut n = 2;
                while seq.next_element::<de::IgnoredAny>()?.is_some() {
                    n += 1;
                }
                if n != 2 {
                    return Err(de::Error::invalid_length(n, &self));
                }
                Ok(Pair(a, b))
            }
        }
        d.deserialize_seq(V(PhantomData))
    }
}

/// `focal_px = 1400` (fx = fy) or `focal_px = [1400, 1405]`.
#[derive(Debug, Clone)]
pub(crate) enum Focal {
    Both(f64),
    Each(S<f64>, S<f64>),
}

impl<'de> Deserialize<'de> for Focal {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Focal;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number of pixels, or [fx, fy]")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Focal, E> {
                Ok(Focal::Both(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Focal, E> {
                Ok(Focal::Both(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Focal, E> {
                Ok(Focal::Both(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Focal, A::Error> {
                let Pair(a, b) =
                    Pair::<f64>::deserialize(de::value::SeqAccessDeserializer::new(seq))?;
                Ok(Focal::Each(a, b))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[time]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTime {
    pub mode: Option<S<String>>,
    pub duration: Option<S<f64>>,
    pub rate: Option<S<f64>>,
    pub control_period: Option<S<f64>>,
    pub physics_hz: Option<S<f64>>,
    pub lockstep_timeout: Option<S<f64>>,
    pub neighbour_poses: Option<S<String>>,
}

/// `[ipc]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawIpc {
    pub wake: Option<S<String>>,
    pub spin_budget_us: Option<S<f64>>,
    pub measure: Option<S<bool>>,
}

/// `[record]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRecord {
    pub enabled: Option<S<bool>>,
    pub exclude: Option<S<Vec<S<String>>>>,
    pub chunk_kib: Option<S<i64>>,
}

/// `[field]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawField {
    pub size: Option<S<Pair<f64>>>,
    pub min: Option<S<Pair<f64>>>,
    pub max: Option<S<Pair<f64>>>,
}

/// `radio = { ... }`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRadio {
    pub delay: Option<S<f64>>,
    pub jitter: Option<S<f64>>,
    pub loss: Option<S<f64>>,
}

/// `[robot_model]`, and a robot's `model = { ... }` overrides (where `kind` is refused).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawModel {
    pub kind: Option<S<String>>,
    pub body_radius: Option<S<f64>>,
    pub wheel_base: Option<S<f64>>,
    pub max_wheel_speed: Option<S<f64>>,
    pub max_wheel_accel: Option<S<f64>>,
    pub command_period: Option<S<f64>>,
    pub counts_per_rev: Option<S<f64>>,
    pub wheel_diameter: Option<S<f64>>,
    pub encoder_noise: Option<S<f64>>,
    pub wheel_slip: Option<S<f64>>,
    pub bump_ignore: Option<S<f64>>,
    pub radio: Option<S<RawRadio>>,
    pub max_steer_rate_deg_s: Option<S<f64>>,
    pub max_steer_accel_deg_s2: Option<S<f64>>,
}

/// `[camera]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCamera {
    pub enabled: Option<S<bool>>,
    pub perfect: Option<S<bool>>,
    pub height: Option<S<f64>>,
    pub position: Option<S<Pair<f64>>>,
    pub resolution: Option<S<Pair<i64>>>,
    pub focal_px: Option<S<Focal>>,
    pub principal_px: Option<S<Pair<f64>>>,
    pub distortion: Option<S<Vec<S<f64>>>>,
    pub tilt_deg: Option<S<Pair<f64>>>,
    pub pixel_noise_px: Option<S<f64>>,
    pub marker_size: Option<S<f64>>,
    pub frame_rate_hz: Option<S<f64>>,
    pub latency: Option<S<f64>>,
    pub exposure: Option<S<f64>>,
    pub dropout_base: Option<S<f64>>,
    pub blur_limit_px: Option<S<f64>>,
    pub lights_off: Option<S<Vec<S<Pair<f64>>>>>,
}

/// `[algorithm]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAlgorithm {
    pub law: Option<S<String>>,
    pub alpha: Option<S<f64>>,
    pub beta: Option<S<f64>>,
    pub lookahead: Option<S<f64>>,
    pub vision_radius: Option<S<f64>>,
    pub safe_distance: Option<S<f64>>,
    pub boundary_layer: Option<S<f64>>,
    pub zone_offset: Option<S<String>>,
    pub step: Option<S<f64>>,
    pub cutoff: Option<S<f64>>,
    pub avoid: Option<S<String>>,
    pub goal_tolerance: Option<S<f64>>,
    pub formed_rms: Option<S<f64>>,
    pub still: Option<S<f64>>,
    pub still_for: Option<S<f64>>,
    pub radius: Option<S<f64>>,
    pub slow_speed: Option<S<f64>>,
    pub slow_iterations: Option<S<i64>>,
    pub merge_sleep: Option<S<f64>>,
    pub wall_distance: Option<S<f64>>,
    pub gather_sleep: Option<S<f64>>,
}

/// `sonar = { ... }` and `infrared = { ... }` of `[sensing]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRing {
    pub beams: Option<S<i64>>,
    pub cone_deg: Option<S<f64>>,
    pub min: Option<S<f64>>,
    pub max: Option<S<f64>>,
    pub noise: Option<S<f64>>,
    pub miss: Option<S<f64>>,
}

/// `[sensing]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSensing {
    pub kind: Option<S<String>>,
    pub sonar: Option<S<RawRing>>,
    pub infrared: Option<S<RawRing>>,
    pub sweep_deg: Option<S<f64>>,
    pub turret_rate_deg_s: Option<S<f64>>,
    pub range: Option<S<f64>>,
}

/// `[activation]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawActivation {
    pub awake: Option<S<Pair<f64>>>,
    pub asleep: Option<S<Pair<f64>>>,
}

/// `[random_start]`: where `start = "random"` robots are put.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRandomStart {
    pub region: Option<S<RawRegion>>,
    pub clearance: Option<S<f64>>,
}

/// A robot's `start`: `[x, y]`, or `"random"`.
#[derive(Debug, Clone)]
pub(crate) enum RawStart {
    At(Pair<f64>),
    Word(String),
}

impl<'de> Deserialize<'de> for RawStart {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawStart;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("[x, y] or \"random\"")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawStart, E> {
                Ok(RawStart::Word(v.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<RawStart, A::Error> {
                Pair::<f64>::deserialize(de::value::SeqAccessDeserializer::new(seq))
                    .map(RawStart::At)
            }
        }
        d.deserialize_any(V)
    }
}

/// `region = { circle = { ... } }` and the other shapes.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub(crate) enum RawRegion {
    Circle {
        center: S<Pair<f64>>,
        radius: S<f64>,
    },
    Ellipse {
        center: S<Pair<f64>>,
        a: S<f64>,
        b: S<f64>,
        orientation_deg: Option<S<f64>>,
    },
    Box {
        min: S<Pair<f64>>,
        max: S<Pair<f64>>,
    },
    Polygon {
        vertices: S<Vec<S<Pair<f64>>>>,
    },
}

/// One `[[robot]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub id: Option<S<i64>>,
    pub start: Option<S<RawStart>>,
    pub heading_deg: Option<S<f64>>,
    pub region: Option<S<RawRegion>>,
    pub offset: Option<S<Pair<f64>>>,
    pub model: Option<S<RawModel>>,
    /// Accepted here and read from the robot's tree by `check`, key by key (as
    /// `[supervision]` is), so that a problem in it does not hide the robot's others.
    #[allow(dead_code)]
    pub supervision: Option<de::IgnoredAny>,
}

/// `[graph]`
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGraph {
    pub shape: Option<S<String>>,
    pub directed: Option<S<bool>>,
    pub center: Option<S<i64>>,
    pub radius: Option<S<f64>>,
    pub edges: Option<S<Vec<S<Pair<i64>>>>>,
}

/// `backoff = { ... }` of a restart policy: seconds, and a factor.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBackoff {
    pub first: Option<S<f64>>,
    pub next: Option<S<f64>>,
    pub factor: Option<S<f64>>,
    pub max: Option<S<f64>>,
    pub reset_after: Option<S<f64>>,
}

/// `intensity = { restarts = n, within = s }` of a restart policy.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawIntensity {
    pub restarts: Option<S<i64>>,
    pub within: Option<S<f64>>,
}

/// One `[[driver]]` command.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawDriver {
    pub at: Option<S<f64>>,
    pub formation: Option<S<String>>,
    pub law: Option<S<String>>,
    pub radius: Option<S<f64>>,
    pub regions: Option<S<Vec<S<RawDriverRegion>>>>,
}

/// One robot's new region in a `[[driver]]` rendezvous command.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawDriverRegion {
    pub robot: S<i64>,
    pub region: S<RawRegion>,
}
