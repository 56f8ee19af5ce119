//! The limited-range circle's walls (seed 000, 3.4), pure: which ring readings are
//! walls, where the nearest wall in a direction is, and one activation's move along
//! the field's edge counter-clockwise (the wall on the robot's right), in the robot's
//! odometry frame.
//!
//! A beam returns the distance from the rim to the nearest surface in its cone. For a
//! flat wall `D` from the robot's centre, whose normal is `delta` off the beam's axis,
//! that is `D - r_o cos(delta)` while the normal is inside the cone (a flat run
//! centred on the normal), and beyond, along the cone's edge nearer the normal,
//! `(D - r_o cos(delta)) / cos(|delta| - half)`. So a wall is fitted: the normal's
//! bearing (on a one-degree grid) and `D` for which the readings around it, turned
//! back into `D` by that model, agree best (least absolute deviation from their
//! median). The nearest reading alone, or the middle of the readings near it, is
//! thrown off by the noise: the infrared's 5% at a foot is as much as the rise of a
//! reading 30 degrees off the normal.

use crate::perceive::Sample;
use nalgebra::{Point2, Vector2};
use std::f64::consts::{PI, TAU};

/// A ring reading that is not a robot: its beam's bearing (odometry frame) and the
/// distance from the robot's centre to the surface it met.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallReading {
    /// The beam's axis.
    pub bearing: f64,
    /// Centre to surface (body radius plus the reading).
    pub distance: f64,
    /// The beam's half-cone.
    pub half_angle: f64,
    /// The body radius (the sensor sits on the rim).
    pub rim: f64,
}

/// A wall seen: its unit normal, pointing from the wall to the robot, and the
/// robot's centre's distance from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// From the wall towards the robot.
    pub normal: Vector2<f64>,
    /// Centre to wall.
    pub distance: f64,
}

/// The half-width of the sector in which the wall beside the robot is looked for:
/// its normal within 30 degrees of the robot's right. Wider, the wall ahead at a
/// corner (a quarter turn off) fits as the wall beside at the sector's edge, and the
/// robot turns round the corner a step at a time without counting it.
const SIDE_HALF_RAD: f64 = PI / 6.0;

/// The half-width of the sector ahead in which a corner's wall is looked for: narrow
/// enough that the wall beside, `wall_distance` off, reads farther than
/// `wall_distance` in it (the 12.5-degree sonar cone's edge at 32.5 degrees meets a
/// wall beside at 1.9 times its distance).
const AHEAD_HALF_RAD: f64 = PI / 9.0;

/// The readings of `samples` (taken from `centre` by a robot of `body_radius`, beams
/// of half-cone `half_angle`) that
/// no robot of `robots` explains: finite, and their surface point farther than two
/// body radii from every robot's centre (a reading on a robot's flank, placed on
/// the beam's axis, lies up to about a radius beyond its surface).
pub fn wall_readings(
    samples: &[Sample],
    centre: Point2<f64>,
    body_radius: f64,
    half_angle: f64,
    robots: &[Point2<f64>],
) -> Vec<WallReading> {
    samples
        .iter()
        .filter(|s| s.range.is_finite() && s.bearing.is_finite())
        .filter_map(|s| {
            let distance = body_radius + s.range;
            let at = centre + Vector2::new(s.bearing.cos(), s.bearing.sin()) * distance;
            let on_robot = robots.iter().any(|r| (r - at).norm() < 2.0 * body_radius);
            (!on_robot).then_some(WallReading {
                bearing: s.bearing,
                distance,
                half_angle,
                rim: body_radius,
            })
        })
        .collect()
}

fn off(a: f64, b: f64) -> f64 {
    ((a - b + PI).rem_euclid(TAU) - PI).abs()
}

/// The readings farther than this from a candidate normal do not enter its fit (the
/// wall beside a corner's wall would).
const FIT_HALF_RAD: f64 = PI / 4.0;

/// The wall whose normal lies within `half` of `direction` (a unit vector), fitted
/// to the readings as the module says; `None` with fewer than three readings about
/// every candidate. A robot the rings did not make out fits as a wall as well (a
/// disc a foot off reads much as a wall does over the cones): a robot following
/// another closely along a wall can take it for a corner.
pub fn nearest_wall(readings: &[WallReading], direction: Vector2<f64>, half: f64) -> Option<Wall> {
    let dir = direction.y.atan2(direction.x);
    let near: Vec<&WallReading> = readings
        .iter()
        .filter(|w| off(w.bearing, dir) <= half + FIT_HALF_RAD)
        .collect();
    let steps = (half.to_degrees().ceil() as i64).max(0);
    let mut best: Option<(f64, f64, f64)> = None;
    let mut ds = Vec::new();
    for k in -steps..=steps {
        let psi = dir + (k as f64).to_radians().clamp(-half, half);
        ds.clear();
        for w in &near {
            let delta = off(w.bearing, psi);
            if delta > FIT_HALF_RAD {
                continue;
            }
            let range = w.distance - w.rim;
            ds.push(range * (delta - w.half_angle).max(0.0).cos() + w.rim * delta.cos());
        }
        if ds.len() < 3 {
            continue;
        }
        ds.sort_by(f64::total_cmp);
        let d = ds[ds.len() / 2];
        let cost = ds.iter().map(|x| (x - d).abs()).sum::<f64>() / ds.len() as f64;
        if best.is_none_or(|b| cost < b.2) {
            best = Some((psi, d, cost));
        }
    }
    let (psi, distance, _) = best?;
    Some(Wall {
        normal: -Vector2::new(psi.cos(), psi.sin()),
        distance,
    })
}

/// Whether a wall ahead goes on to the left, as the next wall at a corner does: the
/// readings 30 to 70 degrees left of its normal (out of reach of the wall beside)
/// read, by the cone's model, within a fifth and two inches of its distance. Another
/// robot ahead along the wall, which the rings did not make out (a robot against a
/// wall is one cluster with it), fits as a wall ahead as well, but beside it, to the
/// left, is the open field.
pub fn extends_left(readings: &[WallReading], wall: &Wall) -> bool {
    let psi = (-wall.normal).y.atan2(-wall.normal.x);
    let mut ds: Vec<f64> = readings
        .iter()
        .filter_map(|w| {
            let delta = (w.bearing - psi + PI).rem_euclid(TAU) - PI;
            (30f64.to_radians()..=70f64.to_radians())
                .contains(&delta)
                .then(|| {
                    let range = w.distance - w.rim;
                    range * (delta - w.half_angle).max(0.0).cos() + w.rim * delta.cos()
                })
        })
        .collect();
    if ds.len() < 3 {
        return false;
    }
    ds.sort_by(f64::total_cmp);
    (ds[ds.len() / 2] - wall.distance).abs() <= 0.2 * wall.distance + 0.0508
}

/// `v` turned a quarter clockwise.
pub fn right_of(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(v.y, -v.x)
}

/// `v` turned a quarter counter-clockwise.
pub fn left_of(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// One activation's move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Where to go (at most about `v` away).
    pub goal: Point2<f64>,
    /// The way along the wall from now on (unit).
    pub along: Vector2<f64>,
    /// It stands at a corner: a wall ahead `wall_distance` off (and has turned left).
    pub corner: bool,
}

/// Step 1: straight along `heading` (unit) until a wall ahead is `wall_distance` off
/// (within `tolerance`); there, the wall on its right from now on.
pub fn to_wall(
    me: Point2<f64>,
    heading: Vector2<f64>,
    readings: &[WallReading],
    wall_distance: f64,
    v: f64,
    tolerance: f64,
) -> Step {
    match nearest_wall(readings, heading, AHEAD_HALF_RAD) {
        Some(w) if w.distance <= wall_distance + tolerance => Step {
            goal: me,
            along: right_of(w.normal),
            corner: true,
        },
        Some(w) => Step {
            goal: me + heading * v.min(w.distance - wall_distance),
            along: heading,
            corner: false,
        },
        None => Step {
            goal: me + heading * v,
            along: heading,
            corner: false,
        },
    }
}

/// Step 2, one activation: along the wall on its right (re-aimed along the wall it
/// sees there, and `wall_distance` from it), at most `v` ahead and never nearer
/// than `wall_distance` to a wall ahead; at a corner (a wall ahead within
/// `wall_distance` and `tolerance`) it stays and turns left.
pub fn follow(
    me: Point2<f64>,
    along: Vector2<f64>,
    readings: &[WallReading],
    wall_distance: f64,
    v: f64,
    tolerance: f64,
) -> Step {
    let side = nearest_wall(readings, right_of(along), SIDE_HALF_RAD);
    let along = match side {
        Some(w) if right_of(w.normal).dot(&along) > 0.0 => right_of(w.normal),
        _ => along,
    };
    let lateral = side.map_or(Vector2::zeros(), |w| {
        w.normal * (wall_distance - w.distance)
    });
    match nearest_wall(readings, along, AHEAD_HALF_RAD) {
        Some(w) if w.distance <= wall_distance + tolerance && extends_left(readings, &w) => Step {
            goal: me + lateral,
            along: left_of(along),
            corner: true,
        },
        ahead => {
            let room = ahead.map_or(f64::INFINITY, |w| w.distance - wall_distance);
            Step {
                goal: me + lateral + along * v.min(room),
                along,
                corner: false,
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Isometry2, Rotation2};

    const IN: f64 = 0.0254;
    const R: f64 = 9.0 * IN;

    /// A rectangle's walls, each a point on it and its inward normal.
    pub(crate) fn rect(w: f64, h: f64, frame: &Isometry2<f64>) -> Vec<(Point2<f64>, Vector2<f64>)> {
        [
            (Point2::new(0.0, 0.0), Vector2::new(0.0, 1.0)),
            (Point2::new(w, 0.0), Vector2::new(-1.0, 0.0)),
            (Point2::new(w, h), Vector2::new(0.0, -1.0)),
            (Point2::new(0.0, h), Vector2::new(1.0, 0.0)),
        ]
        .iter()
        .map(|(p, n)| (frame * p, frame.rotation * n))
        .collect()
    }

    /// The reading of a beam along `bearing` (half-cone `half`) from the rim of a
    /// robot at `me` in the walls `walls`: per wall, its perpendicular distance when
    /// the perpendicular is in the cone, else along the cone's nearer edge; the
    /// nearest wall's, within 255 in.
    pub(crate) fn reading(
        me: Point2<f64>,
        bearing: f64,
        half: f64,
        walls: &[(Point2<f64>, Vector2<f64>)],
    ) -> f64 {
        let u = Vector2::new(bearing.cos(), bearing.sin());
        let o = me + u * R;
        let mut best = f64::INFINITY;
        for (p, n) in walls {
            let h = (o - p).dot(n);
            let to_wall = -n;
            let a = off(u.y.atan2(u.x), to_wall.y.atan2(to_wall.x));
            let d = if a <= half {
                h
            } else if a - half < PI / 2.0 {
                h / (a - half).cos()
            } else {
                f64::INFINITY
            };
            best = best.min(d);
        }
        if best <= 255.0 * IN {
            best
        } else {
            f64::INFINITY
        }
    }

    /// A sweep's readings: 16 beams turned over a whole gap, every degree.
    pub(crate) fn sweep(me: Point2<f64>, walls: &[(Point2<f64>, Vector2<f64>)]) -> Vec<Sample> {
        (0..360)
            .map(|k| {
                let bearing = (k as f64).to_radians();
                Sample {
                    bearing,
                    range: reading(me, bearing, 12.5f64.to_radians(), walls),
                }
            })
            .collect()
    }

    fn walls_seen(me: Point2<f64>, walls: &[(Point2<f64>, Vector2<f64>)]) -> Vec<WallReading> {
        wall_readings(&sweep(me, walls), me, R, 12.5f64.to_radians(), &[])
    }

    #[test]
    fn a_wall_is_fitted_to_its_readings_even_noisy_ones() {
        // The field's own frame turned by 30 degrees and shifted: the robot's frame.
        let frame = Isometry2::new(Vector2::new(1.0, -2.0), 30f64.to_radians());
        let walls = rect(720.0 * IN, 720.0 * IN, &frame);
        let me = frame * Point2::new(100.0 * IN, 30.0 * IN);
        let seen = walls_seen(me, &walls);
        let down = frame.rotation * Vector2::new(0.0, -1.0);
        let w = nearest_wall(&seen, down, SIDE_HALF_RAD).expect("the bottom wall");
        assert!((w.distance - 30.0 * IN).abs() < 1e-9, "{}", w.distance / IN);
        assert!((w.normal - (-down)).norm() < 1e-6, "{}", w.normal);
        // The infrared's 5% noise, 15 in from the rim: the normal within 3 degrees.
        let me = frame * Point2::new(100.0 * IN, 24.0 * IN);
        let mut seed = 12345u64;
        let noisy: Vec<Sample> = sweep(me, &walls)
            .into_iter()
            .map(|mut x| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
                x.range *= 1.0 + 0.05 * 3f64.sqrt() * (2.0 * u - 1.0);
                x
            })
            .collect();
        let seen = wall_readings(&noisy, me, R, 12.5f64.to_radians(), &[]);
        let w = nearest_wall(&seen, down, SIDE_HALF_RAD).expect("the bottom wall");
        let err = w.normal.dot(&-down).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(err < 3.0, "{err} degrees off");
        assert!(
            (w.distance - 24.0 * IN).abs() < 1.0 * IN,
            "{}",
            w.distance / IN
        );
        // Nothing that way within range: none.
        let far = frame * Point2::new(360.0 * IN, 360.0 * IN);
        assert!(nearest_wall(&walls_seen(far, &walls), down, SIDE_HALF_RAD).is_none());
    }

    /// The reading of a beam along `bearing` (half-cone `half`) from the rim of a robot
    /// at `me` towards a disc of radius `R` at `c`: the disc's nearest point when it
    /// is in the cone, else along the cone's nearer edge while that meets the disc.
    fn disc_reading(me: Point2<f64>, bearing: f64, half: f64, c: Point2<f64>) -> f64 {
        let u = Vector2::new(bearing.cos(), bearing.sin());
        let o = me + u * R;
        let d = c - o;
        let a = off(bearing, d.y.atan2(d.x));
        if a <= half {
            return d.norm() - R;
        }
        let edge = a - half;
        let (along, miss) = (d.norm() * edge.cos(), d.norm() * edge.sin());
        if miss < R && along > 0.0 {
            along - (R * R - miss * miss).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// A robot ahead along the wall, against it (so not made out), is no corner: the
    /// robot waits behind it; the field's corner is one.
    #[test]
    fn a_robot_ahead_along_the_wall_is_no_corner() {
        let walls = rect(720.0 * IN, 720.0 * IN, &Isometry2::identity());
        let (wd, v, tol) = (24.0 * IN, 12.0 * IN, 1.0 * IN);
        let me = Point2::new(300.0 * IN, 24.0 * IN);
        // Its surface wall_distance ahead.
        let other = Point2::new(me.x + wd + R, me.y);
        let half = 12.5f64.to_radians();
        let samples: Vec<Sample> = (0..360)
            .map(|k| {
                let bearing = (k as f64).to_radians();
                let range =
                    reading(me, bearing, half, &walls).min(disc_reading(me, bearing, half, other));
                Sample { bearing, range }
            })
            .collect();
        let seen = wall_readings(&samples, me, R, half, &[]);
        let w =
            nearest_wall(&seen, Vector2::new(1.0, 0.0), AHEAD_HALF_RAD).expect("the robot ahead");
        assert!(
            w.distance <= wd + tol,
            "taken for a wall at {} in",
            w.distance / IN
        );
        assert!(!extends_left(&seen, &w));
        let s = follow(me, Vector2::new(1.0, 0.0), &seen, wd, v, tol);
        assert!(!s.corner);
        assert!(
            (s.goal - me).norm() < 2.0 * IN,
            "waits: {} in",
            (s.goal - me).norm() / IN
        );
        // The corner itself goes on to the left.
        let me = Point2::new(696.0 * IN, 24.0 * IN);
        let seen = walls_seen(me, &walls);
        let w = nearest_wall(&seen, Vector2::new(1.0, 0.0), AHEAD_HALF_RAD).unwrap();
        assert!(extends_left(&seen, &w));
    }

    #[test]
    fn readings_on_a_robot_are_not_walls() {
        let me = Point2::new(0.0, 0.0);
        let other = Point2::new(1.0, 0.0);
        // A beam along +x meets the other's surface, 2 r_o nearer than its centre.
        let s = [
            Sample {
                bearing: 0.0,
                range: 1.0 - 2.0 * R,
            },
            Sample {
                bearing: PI / 2.0,
                range: 0.5,
            },
            Sample {
                bearing: PI,
                range: f64::INFINITY,
            },
        ];
        let w = wall_readings(&s, me, R, 0.2, &[other]);
        assert_eq!(w.len(), 1);
        assert_eq!(w[0].bearing, PI / 2.0);
        assert!((w[0].distance - (0.5 + R)).abs() < 1e-12);
        assert_eq!(wall_readings(&s, me, R, 0.2, &[]).len(), 2);
    }

    #[test]
    fn along_a_wall_it_keeps_its_distance_and_turns_left_at_a_corner() {
        let frame = Isometry2::identity();
        let walls = rect(720.0 * IN, 720.0 * IN, &frame);
        let (wd, v, tol) = (24.0 * IN, 12.0 * IN, 1.0 * IN);
        // 30 in from the bottom wall, heading east: 6 in back towards it, 12 on.
        let me = Point2::new(100.0 * IN, 30.0 * IN);
        let s = follow(
            me,
            Vector2::new(1.0, 0.0),
            &walls_seen(me, &walls),
            wd,
            v,
            tol,
        );
        assert!(!s.corner);
        assert!(
            (s.goal - Point2::new(112.0 * IN, 24.0 * IN)).norm() < 1e-6,
            "{}",
            s.goal / IN
        );
        // 30 in short of the east wall: only the 6 in left to its wall distance.
        let me = Point2::new(690.0 * IN, 24.0 * IN);
        let s = follow(
            me,
            Vector2::new(1.0, 0.0),
            &walls_seen(me, &walls),
            wd,
            v,
            tol,
        );
        assert!(
            !s.corner && (s.goal.x - 696.0 * IN).abs() < 1e-6,
            "{}",
            s.goal / IN
        );
        // At it: a corner, now north.
        let me = Point2::new(696.0 * IN, 24.0 * IN);
        let s = follow(
            me,
            Vector2::new(1.0, 0.0),
            &walls_seen(me, &walls),
            wd,
            v,
            tol,
        );
        assert!(s.corner);
        assert!(
            (s.along - Vector2::new(0.0, 1.0)).norm() < 1e-6,
            "{}",
            s.along
        );
    }

    /// Steps 1 to 3 from a start inside a field the robot's frame sees turned: straight
    /// to a wall, along the walls past three corners, the midpoint of its first and
    /// third corner positions is the field's centre.
    #[test]
    fn the_first_and_third_corners_put_the_centre_of_a_turned_field() {
        let frame = Isometry2::new(Vector2::new(-3.0, 1.0), -50f64.to_radians());
        let (w, h) = (720.0 * IN, 480.0 * IN);
        let walls = rect(w, h, &frame);
        let (wd, v, tol) = (24.0 * IN, 12.0 * IN, 1.0 * IN);
        let mut me = frame * Point2::new(200.0 * IN, 300.0 * IN);
        // Heading "south-west" in the field.
        let heading = frame.rotation * Rotation2::new(-2.0) * Vector2::new(1.0, 0.0);
        let mut along = None;
        for _ in 0..200 {
            let s = to_wall(me, heading, &walls_seen(me, &walls), wd, v, tol);
            me = s.goal;
            if s.corner {
                along = Some(s.along);
                break;
            }
        }
        let mut along = along.expect("reached a wall");
        let mut corners = Vec::new();
        for _ in 0..1000 {
            let s = follow(me, along, &walls_seen(me, &walls), wd, v, tol);
            assert!(
                (s.goal - me).norm() <= v + 12.0 * IN,
                "a step of {}",
                (s.goal - me).norm()
            );
            me = s.goal;
            along = s.along;
            if s.corner {
                corners.push(me);
                if corners.len() == 3 {
                    break;
                }
            }
        }
        assert_eq!(corners.len(), 3, "{corners:?}");
        let centre = nalgebra::center(&corners[0], &corners[2]);
        let truth = frame * Point2::new(w / 2.0, h / 2.0);
        assert!(
            (centre - truth).norm() < 1.0 * IN,
            "{} in off",
            (centre - truth).norm() / IN
        );
        // Each corner position is wall_distance from both walls: 2 corners apart is a
        // diagonal of the field shrunk by twice the wall distance.
        let diag = ((w - 2.0 * wd).powi(2) + (h - 2.0 * wd).powi(2)).sqrt();
        assert!(((corners[2] - corners[0]).norm() - diag).abs() < 1.0 * IN);
    }
}
