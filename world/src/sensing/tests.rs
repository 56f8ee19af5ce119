use super::*;
use crate::tests::{field, spec};
use crate::Command;
use std::f64::consts::PI;
use swarm::topology::{RobotParams, RobotSpec};

const R: f64 = 9.0 * 0.0254;

fn nomad() -> RobotParams {
    RobotParams {
        encoder_noise: 0.0,
        ..RobotParams::nomad200()
    }
}

/// The Nomad's rings without noise, misses or sweep.
fn exact() -> Sensing {
    let mut s = Sensing::nomad200();
    s.sonar.noise = 0.0;
    s.infrared.noise = 0.0;
    s.sonar.min_m = 0.0;
    s.sweep_rad = 0.0;
    s
}

fn world(at: &[(f64, f64, f64)], sensing: Sensing) -> World {
    let robots: Vec<RobotSpec> = at
        .iter()
        .enumerate()
        .map(|(k, &(x, y, th))| spec(k as u32 + 1, x, y, th, nomad()))
        .collect();
    let mut w = World::new(3, &field(20.0, 10.0), &robots, 500.0);
    w.set_sensing(Some(sensing));
    w
}

fn cast(w: &mut World, i: usize) -> Vec<f32> {
    let mut out = Vec::new();
    w.range(i, &mut out).expect("rings on");
    out
}

#[test]
fn a_ring_sees_the_nearer_robot_and_not_the_one_behind_it() {
    let mut w = world(&[(2.0, 5.0, 0.0), (3.0, 5.0, 0.0), (4.5, 5.0, PI)], exact());
    let a = cast(&mut w, 0);
    assert_eq!(a.len(), 32, "16 sonars then 16 infrared");
    assert_eq!(a[0], (1.0 - 2.0 * R) as f32, "the nearer robot, rim to rim");
    // Robot 3 faces back: its beam 0 sees robot 2, robot 1 is hidden behind it.
    let c = cast(&mut w, 2);
    assert_eq!(c[0], (1.5 - 2.0 * R) as f32);
    // Robot 2 out of the way: robot 1 sees robot 3.
    w.set_pose(1, Isometry2::new(nalgebra::Vector2::new(3.0, 8.0), 0.0));
    let a = cast(&mut w, 0);
    assert_eq!(a[0], (2.5 - 2.0 * R) as f32);
    // The infrared (24 in) does not reach it; beam 16 is the infrared along the heading.
    assert_eq!(a[16], f32::INFINITY);
}

#[test]
fn walls_answer_where_no_robot_is_and_nothing_beyond_the_range() {
    let mut w = world(&[(2.0, 5.0, 0.0)], exact());
    let a = cast(&mut w, 0);
    // Beam 8 looks back at the left wall, 2 m from the centre.
    assert!((f64::from(a[8]) - (2.0 - R)).abs() < 1e-6, "{}", a[8]);
    // Beam 0 looks at the right wall, 18 m off: beyond the sonar's 6.5 m.
    assert_eq!(a[0], f32::INFINITY);
    // The infrared sees the left wall only when within its 24 in.
    assert_eq!(a[16 + 8], f32::INFINITY);
    w.set_pose(0, Isometry2::new(nalgebra::Vector2::new(0.6, 5.0), 0.0));
    let a = cast(&mut w, 0);
    assert!((f64::from(a[16 + 8]) - (0.6 - R)).abs() < 1e-6, "{}", a[24]);
}

#[test]
fn the_blind_zone_hides_what_is_too_near() {
    let mut s = exact();
    s.sonar.min_m = 17.0 * 0.0254;
    let at = [(2.0, 5.0, 0.0), (2.0 + 2.0 * R + 0.3, 5.0, 0.0)];
    let mut w = world(&at, s);
    let a = cast(&mut w, 0);
    assert_eq!(a[0], f32::INFINITY, "0.3 m is inside the 17 in blind zone");
    assert!(
        (f64::from(a[16]) - 0.3).abs() < 1e-6,
        "the infrared sees it"
    );
    let mut w = world(&at, exact());
    assert!((f64::from(cast(&mut w, 0)[0]) - 0.3).abs() < 1e-6);
}

/// Robot 1's sonar beam 0 over many casts at a robot 2 m off, under `s`.
fn beam0(s: Sensing, casts: usize) -> Vec<f32> {
    let mut w = world(&[(2.0, 5.0, 0.0), (4.0 + 2.0 * R, 5.0, 0.0)], s);
    (0..casts)
        .map(|_| {
            let r = cast(&mut w, 0)[0];
            w.advance(0.05);
            r
        })
        .collect()
}

#[test]
fn echoes_are_lost_at_the_miss_rate() {
    let mut s = exact();
    s.sonar.miss = 0.3;
    let casts = 4000;
    let lost = beam0(s, casts).iter().filter(|r| r.is_infinite()).count();
    let rate = lost as f64 / casts as f64;
    // sd of the rate: sqrt(0.3 * 0.7 / 4000) = 0.0072.
    assert!((rate - 0.3).abs() < 0.03, "{rate}");
    assert!(
        beam0(exact(), 50).iter().all(|r| *r == 2.0),
        "none lost without misses"
    );
}

#[test]
fn readings_spread_by_the_noise_fraction_of_the_distance() {
    let mut s = exact();
    s.sonar.noise = 0.05;
    let r = beam0(s, 4000);
    let n = r.len() as f64;
    let mean = r.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let sd = (r
        .iter()
        .map(|&x| (f64::from(x) - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    // The true distance is 2 m: sd 0.1 m, the mean's own sd 1.6 mm.
    assert!((mean - 2.0).abs() < 0.008, "{mean}");
    assert!((sd / 0.1 - 1.0).abs() < 0.06, "{sd}");
    // Bit for bit again, from the robot's own stream.
    let mut s2 = exact();
    s2.sonar.noise = 0.05;
    assert_eq!(beam0(s2, 200), r[..200]);
}

#[test]
fn a_restarted_world_draws_other_noise() {
    let mut s = exact();
    s.sonar.noise = 0.05;
    let mut w = world(&[(2.0, 5.0, 0.0), (4.0, 5.0, 0.0)], s);
    let first = cast(&mut w, 0);
    let saved = w.snapshot(0);
    let robots: Vec<RobotSpec> = [(2.0, 5.0), (4.0, 5.0)]
        .iter()
        .enumerate()
        .map(|(k, &(x, y))| spec(k as u32 + 1, x, y, 0.0, nomad()))
        .collect();
    let mut b = World::resume(3, &field(20.0, 10.0), &robots, 500.0, &saved).unwrap();
    b.set_sensing(Some(s));
    assert_ne!(cast(&mut b, 0)[0], first[0], "restart 1's stream");
}

#[test]
fn the_turret_sweeps_back_and_forth_and_the_rings_turn_with_it() {
    // 45 deg/s: half a sweep is a whole number of substeps.
    let (sweep, rate) = (22.5f64.to_radians(), 45f64.to_radians());
    let t = sweep / rate;
    for (at, expect) in [
        (0.0, 0.0),
        (0.5 * t, 0.5 * sweep),
        (t, sweep),
        (1.5 * t, 0.5 * sweep),
        (2.0 * t, 0.0),
        (2.25 * t, 0.25 * sweep),
    ] {
        assert!((turret_rad(sweep, rate, at) - expect).abs() < 1e-12, "{at}");
    }
    assert_eq!(turret_rad(0.0, rate, 1.0), 0.0, "a fixed ring");
    // A robot between two sonars, with narrow cones: seen only as the turret
    // turns a beam onto it.
    let mut s = exact();
    s.sonar.half_angle_rad = 3f64.to_radians();
    // Short of the walls.
    s.sonar.max_m = 3.0;
    s.sweep_rad = sweep;
    s.turret_rate_rad_s = rate;
    let b = 11.25f64.to_radians();
    let mut w = world(
        &[
            (5.0, 5.0, 0.0),
            (5.0 + 2.0 * b.cos(), 5.0 + 2.0 * b.sin(), 0.0),
        ],
        s,
    );
    let mut out = Vec::new();
    let scan = w.range(0, &mut out).unwrap();
    assert_eq!(scan.turret_rad, 0.0);
    assert!(out[..16].iter().all(|r| r.is_infinite()), "{out:?}");
    w.advance(0.5 * t);
    let scan = w.range(0, &mut out).unwrap();
    assert!((scan.turret_rad - b).abs() < 1e-9, "{}", scan.turret_rad);
    assert!(
        (f64::from(out[0]) - (2.0 - 2.0 * R)).abs() < 1e-5,
        "{:?}",
        out[0]
    );
    let wire = scan.to_wire(swarm::msg::Header::default());
    assert_eq!(
        (wire.sonar, wire.infrared, wire.turret_rad),
        (16, 16, scan.turret_rad)
    );
}

#[test]
fn the_header_carries_the_odometry_pose_of_the_cast() {
    let mut w = world(&[(5.0, 5.0, 1.0)], exact());
    w.command(
        0,
        Command::Synchro {
            speed_m_s: 0.3,
            steer_rad_s: 0.2,
        },
    );
    w.advance(2.0);
    let mut out = Vec::new();
    let scan = w.range(0, &mut out).unwrap();
    assert_eq!(scan.odom, w.odometry(0).unwrap().odom);
    assert!(scan.odom.translation.vector.norm() > 0.3, "{}", scan.odom);
    let mut sightings = Vec::new();
    assert!(
        w.sighted(0, &mut sightings).is_none(),
        "not under ring sensing"
    );
}

#[test]
fn perfect_sensing_gives_every_robot_in_range_exactly_in_the_body_frame() {
    let mut s = exact();
    s.kind = SensingKind::Perfect;
    s.perfect_range_m = 3.0;
    // Robot 3 is behind robot 2 (seen all the same); robot 4 out of range.
    let mut w = world(
        &[
            (5.0, 5.0, PI / 2.0),
            (5.0, 6.0, 0.0),
            (5.0, 7.5, 0.0),
            (9.0, 5.0, 0.0),
        ],
        s,
    );
    let mut out = Vec::new();
    let scan = w.sighted(0, &mut out).unwrap();
    assert_eq!((scan.sonar, scan.infrared), (0, 0));
    let ids: Vec<u32> = out.iter().map(|s| s.id).collect();
    assert_eq!(ids, [2, 3]);
    // Heading +y: ahead is x in the body frame.
    assert!(
        (out[0].x_m - 1.0).abs() < 1e-12 && out[0].y_m.abs() < 1e-12,
        "{:?}",
        out[0]
    );
    assert!((out[1].x_m - 2.5).abs() < 1e-12 && out[1].y_m.abs() < 1e-12);
    let mut ranges = Vec::new();
    assert!(
        w.range(0, &mut ranges).is_none(),
        "not under perfect sensing"
    );
}

#[test]
fn ring_casting_through_the_grid_equals_all_pairs_on_a_crowd() {
    use crate::range::Ring;
    let n = 300;
    let mut rng = Stream::new(11, "test", "crowd");
    let at: Vec<(f64, f64, f64)> = (0..n)
        .map(|_| {
            (
                0.3 + 19.4 * rng.uniform(),
                0.3 + 9.4 * rng.uniform(),
                6.0 * rng.uniform(),
            )
        })
        .collect();
    let mut s = exact();
    s.sweep_rad = 22.5f64.to_radians();
    s.turret_rate_rad_s = 1.0;
    let mut w = world(&at, s);
    for i in 0..n {
        w.command(
            i,
            Command::Synchro {
                speed_m_s: 0.4,
                steer_rad_s: 0.5 - rng.uniform(),
            },
        );
    }
    let mut seen = 0;
    for round in 0..3 {
        // Moved on (the contact list kept for a while): the casts see the present.
        w.advance(0.3);
        let turret = w.turret_rad();
        let (lo, hi) = w.walls.bounds();
        for i in 0..n {
            let mut out = Vec::new();
            w.range(i, &mut out).unwrap();
            let me = Point2::new(w.x[i], w.y[i]);
            let heading = w.s[i].atan2(w.c[i]);
            let others: Vec<_> = (0..n)
                .filter(|&j| j != i)
                .map(|j| (Point2::new(w.x[j], w.y[j]), w.radius[j]))
                .collect();
            let mut all = Vec::new();
            for p in [s.sonar, s.infrared] {
                let ring = Ring {
                    beams: p.beams as usize,
                    first_rad: turret,
                    half_angle_rad: p.half_angle_rad,
                    max_m: p.max_m,
                };
                let mut raw = Vec::new();
                ring.cast(me, heading, R, &others, (lo, hi), &mut raw);
                all.extend(raw.iter().map(|d| d.map_or(f32::INFINITY, |d| d as f32)));
            }
            assert_eq!(out, all, "round {round}, robot {i}");
            seen += all.iter().filter(|r| r.is_finite()).count();
        }
    }
    assert!(seen > 10_000, "the beams met something: {seen}");
}
