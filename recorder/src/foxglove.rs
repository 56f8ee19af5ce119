//! The run as Foxglove shows it: JSON messages under Foxglove's well-known schema
//! names, so that a recording opened in Foxglove draws the field and the robots
//! moving, lists the supervisor's events and plots the run's figures.
//!
//! Everything here is a pure function of the topology and of messages of the run;
//! the recorder process decides what to write when. The views and their topics:
//!
//! | topic | schema | what, and when to write it |
//! |---|---|---|
//! | [`TOPIC_SCENE_FIXED`] | `foxglove.SceneUpdate` | [`Views::fixed_scene`]: field, regions, team optimum, the camera's view; once at the start of each segment |
//! | [`TOPIC_SCENE_ROBOTS`] | `foxglove.SceneUpdate` | [`Views::robots_scene`]: each robot's body, heading and id; per world state |
//! | [`truth_topic`]`(id)` | `foxglove.PosesInFrame` | [`truth`]: the robot's true pose; per world state |
//! | [`estimate_topic`]`(id)` | `foxglove.PosesInFrame` | [`estimate`]: the agent's own estimate; per `robot/{id}/pose` |
//! | [`TOPIC_LOG`] | `foxglove.Log` | [`log`]: a supervisor's lifecycle event |
//! | [`TOPIC_FIGURES`] | `swarm.Figures` | [`Views::figures`]: the run's numbers; per world state |
//!
//! "Per" is at most that often: a lockstep run of 0.5 ms steps has 2,000 world states
//! a simulated second, and a viewer needs about 30. Thinned by simulated time (a
//! state when 1/30 s has passed since the last one written, and the last state), the
//! views cost some kilobytes a state (the fixed scene: tens of kilobytes, once).
//!
//! Each robot's estimate and truth are apart, one pose per message, on topics named
//! after the robot: each agent publishes its estimate on its own channel at its own
//! times, so a message per `PoseMsg` needs no state and keeps its own time, and
//! Foxglove's Plot panel can set `estimate_topic(3)`'s `.poses[0].position.x` beside
//! `truth_topic(3)`'s. The scene already shows every true pose together.
//!
//! All positions are in the frame [`FRAME_ID`], the field's (metres, `z` up): the
//! only frame, so Foxglove's 3D panel takes it as its display frame without a
//! transform. Times are simulated time. A number that is not finite (a robot's pose
//! from a faulty publisher) is never written: JSON has no NaN, and serde would
//! write null where the schema wants a number; the robot, pose or figure is left
//! out instead.
//!
//! Each view's schema is [`Schema`]: the name, `jsonschema`, and the schema text
//! (Foxglove's vendored from npm's `@foxglove/schemas`, see
//! `assets/foxglove/README.md`; `swarm.Figures` this project's own).
//!
//! ```
//! use recorder::foxglove::{Views, SCENE_UPDATE};
//! let topology = swarm::topology::load(std::path::Path::new(concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../topologies/thesis-circles.toml"
//! )))
//! .unwrap();
//! let views = Views::new(&topology);
//! let scene = views.fixed_scene(0);
//! assert_eq!(SCENE_UPDATE.name, "foxglove.SceneUpdate");
//! assert!(scene.entities.iter().any(|e| e.id == "camera/view"));
//! let json = serde_json::to_vec(&scene).unwrap();
//! # assert!(!json.is_empty());
//! ```

mod figures;
mod footprint;
mod scene;
mod types;

pub use figures::Figures;
pub use footprint::{camera_footprint, MARKER_PLANE_HEIGHT_M, SAMPLES_PER_SIDE};
pub use scene::region_outline;
pub use types::*;

use crate::segment::{Encoding, Segment};
use crate::RecordError;
use nalgebra::{Point2, Vector2};
use std::collections::HashMap;
use swarm::msg::{PoseMsg, RobotTruth, WorldStateHeader};
use swarm::topology::Topology;

/// The frame of every view: the field's.
pub const FRAME_ID: &str = "field";

/// The fixed part of the scene.
pub const TOPIC_SCENE_FIXED: &str = "foxglove/scene/fixed";
/// The robots.
pub const TOPIC_SCENE_ROBOTS: &str = "foxglove/scene/robots";
/// The supervisor's events.
pub const TOPIC_LOG: &str = "foxglove/log";
/// The run's figures.
pub const TOPIC_FIGURES: &str = "foxglove/figures";

/// Robot `id`'s true pose.
pub fn truth_topic(id: u32) -> String {
    format!("foxglove/robot/{id}/truth")
}

/// Robot `id`'s estimate of its pose.
pub fn estimate_topic(id: u32) -> String {
    format!("foxglove/robot/{id}/estimate")
}

/// A view's MCAP schema: its name and JSON Schema text (encoding `jsonschema`,
/// messages `json`: [`Encoding::Json`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schema {
    pub name: &'static str,
    pub data: &'static str,
}

impl Schema {
    /// MCAP's `schema.encoding`.
    pub const ENCODING: &'static str = "jsonschema";

    /// The id of channel `topic` of `segment`, carrying this view as JSON.
    pub fn channel(&self, segment: &mut Segment, topic: &str) -> Result<u16, RecordError> {
        segment.channel(topic, self.name, Encoding::Json, self.data.as_bytes())
    }
}

/// `foxglove.SceneUpdate`, of npm's `@foxglove/schemas` 2.1.0.
pub const SCENE_UPDATE: Schema = Schema {
    name: "foxglove.SceneUpdate",
    data: include_str!("../assets/foxglove/SceneUpdate.json"),
};
/// `foxglove.PosesInFrame`, of npm's `@foxglove/schemas` 2.1.0.
pub const POSES_IN_FRAME: Schema = Schema {
    name: "foxglove.PosesInFrame",
    data: include_str!("../assets/foxglove/PosesInFrame.json"),
};
/// `foxglove.Log`, of npm's `@foxglove/schemas` 2.1.0.
pub const LOG: Schema = Schema {
    name: "foxglove.Log",
    data: include_str!("../assets/foxglove/Log.json"),
};
/// `swarm.Figures`: this project's, for [`Figures`].
pub const FIGURES: Schema = Schema {
    name: "swarm.Figures",
    data: include_str!("../assets/swarm/Figures.json"),
};

/// Every view's schema.
pub const SCHEMAS: [Schema; 4] = [SCENE_UPDATE, POSES_IN_FRAME, LOG, FIGURES];

/// Height of the poses above the floor: over a Create's top, so that Foxglove's
/// arrows are not inside the drawn bodies.
const POSE_Z_M: f64 = 0.1;

/// What the views of a run need from its topology, worked out once (the team optimum
/// is an iterative solve).
#[derive(Debug, Clone)]
pub struct Views {
    topology: Topology,
    optimum: Option<Point2<f64>>,
    /// By robot id: its place in the topology (its colour), zone offset and radius.
    robots: HashMap<u32, (usize, Vector2<f64>, f64)>,
}

impl Views {
    /// The views of a run of `topology`.
    pub fn new(topology: &Topology) -> Views {
        let regions: Vec<_> = topology.robots.iter().map(|r| r.region.clone()).collect();
        let optimum = (!regions.is_empty())
            .then(|| swarm::geometry::team_optimum(&regions, None))
            .filter(|p| p.iter().all(|c| c.is_finite()));
        let robots = topology
            .robots
            .iter()
            .enumerate()
            .map(|(i, r)| (r.id, (i, r.offset, r.params.body_radius_m)))
            .collect();
        Views {
            topology: topology.clone(),
            optimum,
            robots,
        }
    }

    /// The team optimum of the regions (`None` without robots).
    pub fn optimum(&self) -> Option<Point2<f64>> {
        self.optimum
    }

    /// The scene's fixed part at `time_ns`: the field (`field`), each robot's region
    /// (`region/{id}`), the team optimum (`optimum`) and, with a camera that images,
    /// its view of the marker plane (`camera/view`). Its entities last until replaced.
    pub fn fixed_scene(&self, time_ns: u64) -> SceneUpdate {
        let t = Time::from_ns(time_ns);
        let topology = &self.topology;
        let regions =
            topology.robots.iter().enumerate().filter_map(|(i, r)| {
                scene::region_entity(t, r.id, &r.region, scene::robot_color(i))
            });
        let entities = scene::field_entity(t, &topology.field)
            .into_iter()
            .chain(regions)
            .chain(self.optimum.and_then(|p| scene::optimum_entity(t, &p)))
            .chain(scene::camera_entity(t, &topology.camera))
            .collect();
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    /// The robots of one world state (`robot/{id}`), at its simulated time, after a
    /// deletion of the robots of the states before. Robots without a finite pose are
    /// left out; a robot the topology does not know is drawn grey as a point.
    pub fn robots_scene(&self, state: &WorldStateHeader, robots: &[RobotTruth]) -> SceneUpdate {
        let t = Time::from_ns(state.header.sim_time_ns);
        let entities = robots
            .iter()
            .filter_map(|r| {
                let look = match self.robots.get(&r.id) {
                    Some(&(i, _, radius_m)) => scene::Look {
                        radius_m,
                        color: scene::robot_color(i),
                    },
                    None => scene::Look {
                        radius_m: 0.0,
                        color: scene::robot_color(6),
                    },
                };
                scene::robot_entity(t, r, look)
            })
            .collect();
        SceneUpdate {
            deletions: vec![scene::delete_all(t)],
            entities,
        }
    }

    /// The figures of one world state (see [`Figures`]).
    pub fn figures(&self, state: &WorldStateHeader, robots: &[RobotTruth]) -> Figures {
        let placed: Vec<_> = robots
            .iter()
            .filter_map(|r| {
                let (offset, radius) = self
                    .robots
                    .get(&r.id)
                    .map_or((Vector2::zeros(), 0.0), |&(_, h, radius)| (h, radius));
                figures::Placed::of(r, offset, radius)
            })
            .collect();
        figures::figures(state, &placed, self.optimum)
    }
}

/// One pose at `time_ns`, if its numbers are finite.
fn one_pose(time_ns: u64, x_m: f64, y_m: f64, heading_rad: f64) -> Option<PosesInFrame> {
    [x_m, y_m, heading_rad]
        .iter()
        .all(|v| v.is_finite())
        .then(|| PosesInFrame {
            timestamp: Time::from_ns(time_ns),
            frame_id: FRAME_ID.to_string(),
            poses: vec![Pose::at(x_m, y_m, POSE_Z_M, heading_rad)],
        })
}

/// A robot's true pose at `time_ns` (the world state's simulated time), for
/// [`truth_topic`]; `None` if not finite.
pub fn truth(time_ns: u64, robot: &RobotTruth) -> Option<PosesInFrame> {
    one_pose(time_ns, robot.x_m, robot.y_m, robot.heading_rad)
}

/// An agent's estimate of its pose at its own simulated time, for
/// [`estimate_topic`]; `None` while it has none (`valid == 0`) or if not finite.
pub fn estimate(msg: &PoseMsg) -> Option<PosesInFrame> {
    if msg.valid == 0 {
        return None;
    }
    one_pose(msg.header.sim_time_ns, msg.x_m, msg.y_m, msg.heading_rad)
}

/// A supervisor's event about `process` (`world`, `agent-3`, ...) at `time_ns` (the
/// clock the recording's log times use). Suggested levels: started `Info`,
/// restarted or killed `Warning`, given up `Error` (`Fatal` when it ends the run).
pub fn log(time_ns: u64, level: Level, process: &str, message: &str) -> Log {
    Log {
        timestamp: Time::from_ns(time_ns),
        level,
        message: message.to_string(),
        name: process.to_string(),
        file: String::new(),
        line: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        assert_eq!(Time::from_ns(3_000_000_007), Time { sec: 3, nsec: 7 });
        assert_eq!(Time::from_ns(u64::MAX).nsec, 709_551_615);
    }

    #[test]
    fn an_estimate_not_yet_made_or_not_finite_is_not_shown() {
        let mut p = PoseMsg {
            x_m: 1.0,
            valid: 1,
            ..Default::default()
        };
        assert!(estimate(&p).is_some());
        p.valid = 0;
        assert!(estimate(&p).is_none());
        p.valid = 1;
        p.y_m = f64::INFINITY;
        assert!(estimate(&p).is_none());
    }

    #[test]
    fn the_schemas_are_json_and_named_by_their_title() {
        for s in SCHEMAS {
            let v: serde_json::Value = serde_json::from_str(s.data).unwrap_or_default();
            assert_eq!(v["title"], s.name, "{}", s.name);
        }
    }
}
