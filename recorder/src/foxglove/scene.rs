//! The 3D scene: what is fixed for the run (field, regions, team optimum, the camera's
//! view) and what moves (the robots).
//!
//! Foxglove keeps a scene's entities per topic, each until an entity of the same id on
//! that topic replaces it, so the two parts go on two topics: the fixed part once
//! (and on seeking, Foxglove shows a topic's last message before the new time, which
//! for that topic is the one), the robots with every state, each state's update
//! deleting the previous robots first (a robot missing from a state, or with no
//! finite pose, is then not left behind).

use super::footprint::{camera_footprint, MARKER_PLANE_HEIGHT_M};
use super::types::*;
use super::FRAME_ID;
use nalgebra::{Point2, Vector2};
use swarm::geometry::Region;
use swarm::msg::RobotTruth;

/// Points on the outline of a disc or an ellipse.
const CURVE_POINTS: usize = 72;

/// Heights of the flat layers, so that each shows above the one below.
const REGION_FILL_Z_M: f64 = 0.001;
const OUTLINE_Z_M: f64 = 0.002;

/// Drawn height of a robot with a body (the camera's marker plane: the Create's top).
const BODY_HEIGHT_M: f64 = MARKER_PLANE_HEIGHT_M;
/// An ideal robot is a point: it is drawn as a disc of this radius, this thin.
const POINT_ROBOT_RADIUS_M: f64 = 0.05;
const POINT_ROBOT_HEIGHT_M: f64 = 0.01;

const LINE_M: f64 = 0.01;

const FIELD_FLOOR: Color = Color {
    r: 0.93,
    g: 0.93,
    b: 0.9,
    a: 1.0,
};
const FIELD_WALL: Color = Color {
    r: 0.25,
    g: 0.25,
    b: 0.25,
    a: 1.0,
};
const OPTIMUM: Color = Color {
    r: 0.85,
    g: 0.1,
    b: 0.1,
    a: 1.0,
};
const CAMERA_VIEW: Color = Color {
    r: 0.1,
    g: 0.45,
    b: 0.9,
    a: 1.0,
};
const BUMPED: Color = Color {
    r: 0.9,
    g: 0.15,
    b: 0.1,
    a: 1.0,
};
const LABEL: Color = Color {
    r: 0.05,
    g: 0.05,
    b: 0.05,
    a: 1.0,
};

/// Robot colours, by the robot's place in the topology (Tableau's ten).
const PALETTE: [(f64, f64, f64); 10] = [
    (0.122, 0.467, 0.706),
    (1.0, 0.498, 0.055),
    (0.173, 0.627, 0.173),
    (0.580, 0.404, 0.741),
    (0.549, 0.337, 0.294),
    (0.890, 0.467, 0.761),
    (0.498, 0.498, 0.498),
    (0.737, 0.741, 0.133),
    (0.090, 0.745, 0.812),
    (0.839, 0.153, 0.157),
];

/// The colour of the robot at `index` in the topology.
pub(super) fn robot_color(index: usize) -> Color {
    let (r, g, b) = PALETTE[index % PALETTE.len()];
    Color { r, g, b, a: 1.0 }
}

fn point3(p: &Point2<f64>, z: f64) -> Point3 {
    Point3 { x: p.x, y: p.y, z }
}

fn finite(points: &[Point2<f64>]) -> bool {
    points.iter().all(|p| p.x.is_finite() && p.y.is_finite())
}

/// A closed outline of `points` at height `z`.
fn outline(points: &[Point2<f64>], z: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        kind: LineType::Loop,
        pose: Pose::identity(),
        thickness: LINE_M,
        scale_invariant: false,
        points: points.iter().map(|p| point3(p, z)).collect(),
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// The inside of a convex outline, as a fan of triangles from its centroid (point 0;
/// indexed, so that each outline point is written once).
fn fill(
    points: &[Point2<f64>],
    centre: &Point2<f64>,
    z: f64,
    color: Color,
) -> TriangleListPrimitive {
    let n = points.len() as u32;
    TriangleListPrimitive {
        pose: Pose::identity(),
        points: std::iter::once(centre)
            .chain(points)
            .map(|p| point3(p, z))
            .collect(),
        color,
        colors: Vec::new(),
        indices: (0..n).flat_map(|i| [0, i + 1, (i + 1) % n + 1]).collect(),
    }
}

/// The boundary of a region, counter-clockwise: a polygon's own vertices, a box's
/// corners, 72 points of a disc's or an ellipse's curve.
pub fn region_outline(region: &Region) -> Vec<Point2<f64>> {
    let curve = |f: &dyn Fn(f64) -> Point2<f64>| {
        (0..CURVE_POINTS)
            .map(|i| f(std::f64::consts::TAU * i as f64 / CURVE_POINTS as f64))
            .collect()
    };
    match region {
        Region::Circle { center, radius } => {
            curve(&|t| center + Vector2::new(t.cos(), t.sin()) * *radius)
        }
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let (s, c) = orientation_rad.sin_cos();
            curve(&|t| {
                let (x, y) = (a * t.cos(), b * t.sin());
                center + Vector2::new(c * x - s * y, s * x + c * y)
            })
        }
        Region::Box { min, max } => vec![
            *min,
            Point2::new(max.x, min.y),
            *max,
            Point2::new(min.x, max.y),
        ],
        Region::Polygon { vertices } => vertices.clone(),
    }
}

/// The field's floor and walls.
pub(super) fn field_entity(t: Time, field: &swarm::topology::Field) -> Option<SceneEntity> {
    let corners = [
        field.min,
        Point2::new(field.max.x, field.min.y),
        field.max,
        Point2::new(field.min.x, field.max.y),
    ];
    if !finite(&corners) {
        return None;
    }
    let mut e = SceneEntity::new(t, FRAME_ID, "field".into());
    let centre = nalgebra::center(&field.min, &field.max);
    let size = field.max - field.min;
    e.cubes.push(CubePrimitive {
        // Its top face is the floor, z = 0.
        pose: Pose::at(centre.x, centre.y, -0.005, 0.0),
        size: Vector3 {
            x: size.x.abs(),
            y: size.y.abs(),
            z: 0.01,
        },
        color: FIELD_FLOOR,
    });
    e.lines.push(LinePrimitive {
        thickness: 2.0 * LINE_M,
        ..outline(&corners, OUTLINE_Z_M, FIELD_WALL)
    });
    Some(e)
}

/// Robot `id`'s region, outlined and lightly filled in its colour.
pub(super) fn region_entity(
    t: Time,
    id: u32,
    region: &Region,
    color: Color,
) -> Option<SceneEntity> {
    let points = region_outline(region);
    let centre = region.centroid();
    if points.len() < 3 || !finite(&points) || !finite(&[centre]) {
        return None;
    }
    let mut e = SceneEntity::new(t, FRAME_ID, format!("region/{id}"));
    e.triangles
        .push(fill(&points, &centre, REGION_FILL_Z_M, color.alpha(0.15)));
    e.lines.push(outline(&points, OUTLINE_Z_M, color));
    e.texts.push(TextPrimitive {
        pose: Pose::at(centre.x, centre.y, OUTLINE_Z_M, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: color.alpha(0.8),
        text: format!("region {id}"),
    });
    Some(e)
}

/// The team optimum: a small red sphere with a cross under it.
pub(super) fn optimum_entity(t: Time, optimum: &Point2<f64>) -> Option<SceneEntity> {
    if !finite(&[*optimum]) {
        return None;
    }
    let mut e = SceneEntity::new(t, FRAME_ID, "optimum".into());
    e.spheres.push(SpherePrimitive {
        pose: Pose::at(optimum.x, optimum.y, 0.02, 0.0),
        size: Vector3 {
            x: 0.04,
            y: 0.04,
            z: 0.04,
        },
        color: OPTIMUM,
    });
    let arm = 0.08;
    let cross = [
        optimum + Vector2::new(-arm, 0.0),
        optimum + Vector2::new(arm, 0.0),
        optimum + Vector2::new(0.0, -arm),
        optimum + Vector2::new(0.0, arm),
    ];
    e.lines.push(LinePrimitive {
        kind: LineType::List,
        ..outline(&cross, OUTLINE_Z_M, OPTIMUM)
    });
    e.texts.push(TextPrimitive {
        pose: Pose::at(optimum.x, optimum.y, 0.06, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: OPTIMUM,
        text: "team optimum".into(),
    });
    Some(e)
}

/// The camera's view of the marker plane (see [`camera_footprint`]), outlined at
/// that height.
pub(super) fn camera_entity(
    t: Time,
    camera: &swarm::topology::CameraParams,
) -> Option<SceneEntity> {
    let points = camera_footprint(camera)?;
    let mut e = SceneEntity::new(t, FRAME_ID, "camera/view".into());
    e.lines.push(outline(
        &points,
        MARKER_PLANE_HEIGHT_M,
        CAMERA_VIEW.alpha(0.8),
    ));
    Some(e)
}

/// What a robot is drawn as: its body radius (0: an ideal point) and colour.
#[derive(Debug, Clone, Copy)]
pub(super) struct Look {
    pub radius_m: f64,
    pub color: Color,
}

/// One robot: its body (a cylinder; red while its bumper is pressed), an arrow along
/// its heading and its id. `None` if its pose is not finite.
pub(super) fn robot_entity(t: Time, robot: &RobotTruth, look: Look) -> Option<SceneEntity> {
    let pose = [robot.x_m, robot.y_m, robot.heading_rad];
    if !pose.iter().all(|v| v.is_finite()) {
        return None;
    }
    let body = look.radius_m.is_finite() && look.radius_m > 0.0;
    let (radius, height) = if body {
        (look.radius_m, BODY_HEIGHT_M)
    } else {
        (POINT_ROBOT_RADIUS_M, POINT_ROBOT_HEIGHT_M)
    };
    let mut e = SceneEntity::new(t, FRAME_ID, format!("robot/{}", robot.id));
    e.cylinders.push(CylinderPrimitive {
        pose: Pose::at(robot.x_m, robot.y_m, height / 2.0, robot.heading_rad),
        size: Vector3 {
            x: 2.0 * radius,
            y: 2.0 * radius,
            z: height,
        },
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: if robot.bumper != 0 {
            BUMPED
        } else {
            look.color
        },
    });
    e.arrows.push(ArrowPrimitive {
        pose: Pose::at(robot.x_m, robot.y_m, height + 0.005, robot.heading_rad),
        shaft_length: 0.8 * radius,
        shaft_diameter: 0.15 * radius,
        head_length: 0.5 * radius,
        head_diameter: 0.4 * radius,
        color: LABEL,
    });
    e.texts.push(TextPrimitive {
        pose: Pose::at(robot.x_m, robot.y_m, height + 0.05, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: LABEL,
        text: robot.id.to_string(),
    });
    Some(e)
}

/// Deletes every entity of the topic older than `t`.
pub(super) fn delete_all(t: Time) -> SceneEntityDeletion {
    SceneEntityDeletion {
        timestamp: t,
        kind: DeletionType::All,
        id: String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every outline point lies on its region's boundary: in it (to rounding) and
    /// not strictly inside (a point pushed a millimetre outwards from the centroid
    /// is out).
    #[test]
    fn outlines_lie_on_the_boundary_of_every_shape() {
        let regions = [
            Region::Circle {
                center: Point2::new(1.0, 2.0),
                radius: 0.4,
            },
            Region::Ellipse {
                center: Point2::new(-1.0, 0.5),
                a: 0.6,
                b: 0.2,
                orientation_rad: 0.7,
            },
            Region::Box {
                min: Point2::new(0.0, 0.0),
                max: Point2::new(1.0, 0.5),
            },
            Region::Polygon {
                vertices: vec![
                    Point2::new(0.0, 0.0),
                    Point2::new(1.0, 0.0),
                    Point2::new(1.2, 0.8),
                    Point2::new(0.3, 1.0),
                ],
            },
        ];
        for region in &regions {
            assert_eq!(region.validate(), Ok(()));
            let centre = region.centroid();
            let points = region_outline(region);
            assert!(points.len() >= 4, "{region:?}");
            for p in &points {
                assert!(region.contains(p, 1e-12), "{p:?} of {region:?}");
                let out = p + (p - centre).normalize() * 1e-3;
                assert!(!region.contains(&out, 0.0), "{p:?} of {region:?}");
            }
            let e = region_entity(Time::default(), 1, region, robot_color(0)).expect("drawn");
            let fan = &e.triangles[0];
            assert_eq!(fan.points.len(), points.len() + 1);
            assert_eq!(fan.indices.len(), 3 * points.len());
            assert!(fan.indices.iter().all(|&i| (i as usize) < fan.points.len()));
        }
    }

    #[test]
    fn a_robot_without_a_finite_pose_is_not_drawn() {
        let look = Look {
            radius_m: 0.17,
            color: robot_color(0),
        };
        let mut r = RobotTruth {
            id: 3,
            x_m: 1.0,
            y_m: 1.0,
            ..Default::default()
        };
        assert!(robot_entity(Time::default(), &r, look).is_some());
        r.heading_rad = f64::NAN;
        assert!(robot_entity(Time::default(), &r, look).is_none());
    }
}
