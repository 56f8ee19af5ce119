//! The Foxglove messages this recorder writes, field for field as the JSON schemas of
//! `@foxglove/schemas` name them (`assets/foxglove/*.json`). Every field the schema
//! requires is here and always written; a field it does not know is not, since
//! Foxglove silently ignores one (the test of these views rejects it too).

use serde::{Serialize, Serializer};

/// A Foxglove enum: its integer on the wire.
macro_rules! on_the_wire_as_u8 {
    ($t:ty) => {
        impl Serialize for $t {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_u8(*self as u8)
            }
        }
    };
}

/// A point in time: `foxglove` `time`, seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Time {
    pub sec: u64,
    pub nsec: u32,
}

impl Time {
    /// The time `ns` nanoseconds after zero.
    pub fn from_ns(ns: u64) -> Time {
        Time {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// A length of time: `foxglove` `duration`. Zero as a lifetime is "until replaced".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Duration {
    pub sec: i64,
    pub nsec: u32,
}

/// A coordinate to the micrometre (a unit quaternion's part to 1e-6): what a
/// person can see, in a third of the digits (`0.075`, not `0.07500000000000001`);
/// the views are a fifth of a recording and its JSON is the recorder's costliest
/// work (BENCHMARKS.md). The raw channels keep every bit.
fn micro<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    let r = (v * 1e6).round() / 1e6;
    s.serialize_f64(if r.is_finite() { r } else { *v })
}

/// `foxglove.Vector3`, also `foxglove.Point3` (the same fields).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Vector3 {
    #[serde(serialize_with = "micro")]
    pub x: f64,
    #[serde(serialize_with = "micro")]
    pub y: f64,
    #[serde(serialize_with = "micro")]
    pub z: f64,
}

/// `foxglove.Point3`.
pub type Point3 = Vector3;

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    #[serde(serialize_with = "micro")]
    pub x: f64,
    #[serde(serialize_with = "micro")]
    pub y: f64,
    #[serde(serialize_with = "micro")]
    pub z: f64,
    #[serde(serialize_with = "micro")]
    pub w: f64,
}

impl Quaternion {
    /// A turn of `yaw_rad` about the vertical (the heading on the floor).
    pub fn yaw(yaw_rad: f64) -> Quaternion {
        let (s, c) = (yaw_rad / 2.0).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    /// At `(x, y, z)`, facing `yaw_rad` on the floor.
    pub fn at(x: f64, y: f64, z: f64, yaw_rad: f64) -> Pose {
        Pose {
            position: Vector3 { x, y, z },
            orientation: Quaternion::yaw(yaw_rad),
        }
    }

    /// The frame's origin, unturned: primitives whose points are in the frame itself.
    pub fn identity() -> Pose {
        Pose::at(0.0, 0.0, 0.0, 0.0)
    }
}

/// `foxglove.Color`, each channel in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

impl Color {
    /// The same colour with opacity `a`.
    pub fn alpha(self, a: f64) -> Color {
        Color { a, ..self }
    }
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

/// `foxglove.ArrowPrimitive`: identity orientation points along `+x`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArrowPrimitive {
    pub pose: Pose,
    pub shaft_length: f64,
    pub shaft_diameter: f64,
    pub head_length: f64,
    pub head_diameter: f64,
    pub color: Color,
}

/// `foxglove.CubePrimitive`, also `foxglove.SpherePrimitive` (the same fields).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

/// `foxglove.SpherePrimitive`.
pub type SpherePrimitive = CubePrimitive;

/// `foxglove.CylinderPrimitive`: its axis along the pose's `z`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CylinderPrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

/// `foxglove.LineType`, an integer on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineType {
    /// 0-1, 1-2, ..., (n-1)-n.
    Strip = 0,
    /// A strip closed back to the first point.
    Loop = 1,
    /// Separate segments 0-1, 2-3, ...
    List = 2,
}

on_the_wire_as_u8!(LineType);

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinePrimitive {
    #[serde(rename = "type")]
    pub kind: LineType,
    pub pose: Pose,
    /// Metres (pixels if `scale_invariant`).
    pub thickness: f64,
    pub scale_invariant: bool,
    pub points: Vec<Point3>,
    pub color: Color,
    /// Per-point colours (empty: `color` for all).
    pub colors: Vec<Color>,
    /// Indices into `points` (empty: all in order).
    pub indices: Vec<u32>,
}

/// `foxglove.TriangleListPrimitive`: every three points a triangle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TriangleListPrimitive {
    pub pose: Pose,
    pub points: Vec<Point3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextPrimitive {
    pub pose: Pose,
    /// Always faces the viewer.
    pub billboard: bool,
    pub font_size: f64,
    /// `font_size` in pixels rather than metres.
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

/// `foxglove.ModelPrimitive`: never sent (no meshes here), so it has no value; it
/// types the list the schema requires to be present.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum NoModel {}

/// `foxglove.SceneEntity`: primitives drawn together under one id. An entity with the
/// id of one already shown on the same topic replaces it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    /// Zero: shown until replaced or deleted.
    pub lifetime: Duration,
    /// Moves with its frame after it was received (the only frame here is fixed).
    pub frame_locked: bool,
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Vec<ArrowPrimitive>,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Vec<SpherePrimitive>,
    pub cylinders: Vec<CylinderPrimitive>,
    pub lines: Vec<LinePrimitive>,
    pub triangles: Vec<TriangleListPrimitive>,
    pub texts: Vec<TextPrimitive>,
    pub models: Vec<NoModel>,
}

impl SceneEntity {
    /// An empty entity `id` in `frame_id` at `timestamp`, shown until replaced.
    pub fn new(timestamp: Time, frame_id: &str, id: String) -> SceneEntity {
        SceneEntity {
            timestamp,
            frame_id: frame_id.to_string(),
            id,
            lifetime: Duration::default(),
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.SceneEntityDeletionType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeletionType {
    /// The entity of the same topic with the given id.
    MatchingId = 0,
    /// Every entity of the same topic.
    All = 1,
}

on_the_wire_as_u8!(DeletionType);

/// `foxglove.SceneEntityDeletion`: entities older than `timestamp` go.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntityDeletion {
    pub timestamp: Time,
    #[serde(rename = "type")]
    pub kind: DeletionType,
    /// For [`DeletionType::MatchingId`]; ignored otherwise.
    pub id: String,
}

/// `foxglove.SceneUpdate`: deletions are applied before the entities are added.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.PosesInFrame`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PosesInFrame {
    pub timestamp: Time,
    pub frame_id: String,
    pub poses: Vec<Pose>,
}

/// `foxglove.LogLevel`, an integer on the wire (0, unknown, is never sent).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Debug = 1,
    Info = 2,
    Warning = 3,
    Error = 4,
    Fatal = 5,
}

on_the_wire_as_u8!(Level);

/// `foxglove.Log`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Log {
    pub timestamp: Time,
    pub level: Level,
    pub message: String,
    /// The process.
    pub name: String,
    /// The source file and line: empty and 0 (the event is not a line of code).
    pub file: String,
    pub line: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_are_written_to_the_micrometre_and_huge_ones_whole() {
        let v = Vector3 {
            x: 0.075_000_000_000_000_01,
            y: -1.234_567_890_1,
            z: f64::MAX,
        };
        let json = serde_json::to_string(&v).unwrap();
        assert!(
            json.starts_with(r#"{"x":0.075,"y":-1.234568,"z":"#),
            "{json}"
        );
        let back: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(
            back["z"].as_f64(),
            Some(f64::MAX),
            "not rounded to infinity"
        );
        let q = serde_json::to_string(&Quaternion::yaw(std::f64::consts::FRAC_PI_4)).unwrap();
        assert_eq!(q, r#"{"x":0.0,"y":0.0,"z":0.382683,"w":0.92388}"#);
    }
}
