//! Tests of the whole pipeline through `World`'s public face (and, where a
//! number is not public, its fields).

use super::*;
use nalgebra::Point2;
use std::f64::consts::PI;
use swarm::geometry::Region;
use swarm::topology::{RadioParams, RobotParams};

pub(crate) const HZ: f64 = 500.0;
pub(crate) const H: f64 = 1.0 / HZ;

/// A Create with no noise, no slip, a perfect radio and no acceleration limit:
/// tests switch on what they look at.
pub(crate) fn create() -> RobotParams {
    RobotParams {
        steer: Default::default(),
        kind: RobotKind::Create,
        body_radius_m: 0.17,
        wheel_base_m: 0.235,
        max_wheel_speed_m_s: 0.5,
        max_wheel_accel_m_s2: 0.0,
        command_period_s: 0.015,
        counts_per_rev: 508.8,
        wheel_diameter_m: 0.072,
        encoder_noise: 0.0,
        wheel_slip: 0.0,
        bump_ignore_s: 0.0,
        radio: RadioParams {
            delay_s: 0.0,
            jitter_s: 0.0,
            loss: 0.0,
        },
    }
}

/// A Create as the lab had it: noisy, slipping, on a lossy jittery link.
pub(crate) fn lab_create() -> RobotParams {
    RobotParams {
        max_wheel_accel_m_s2: 1.0,
        encoder_noise: 0.02,
        wheel_slip: 0.03,
        radio: RadioParams {
            delay_s: 0.03,
            jitter_s: 0.01,
            loss: 0.1,
        },
        ..create()
    }
}

pub(crate) fn ideal() -> RobotParams {
    RobotParams {
        kind: RobotKind::Ideal,
        body_radius_m: 0.0,
        ..create()
    }
}

pub(crate) fn spec(id: u32, x: f64, y: f64, heading: f64, params: RobotParams) -> RobotSpec {
    RobotSpec {
        id,
        start: Point2::new(x, y),
        start_heading_rad: heading,
        region: Region::Circle {
            center: Point2::new(0.0, 0.0),
            radius: 1.0,
        },
        offset: Vector2::zeros(),
        params,
    }
}

pub(crate) fn field(w: f64, h: f64) -> Field {
    Field {
        min: Point2::new(0.0, 0.0),
        max: Point2::new(w, h),
    }
}

pub(crate) fn wheels(l: f64, r: f64) -> Command {
    Command::Wheels {
        left_m_s: l,
        right_m_s: r,
    }
}

fn one(params: RobotParams, x: f64, y: f64, heading: f64) -> World {
    World::new(1, &field(10.0, 10.0), &[spec(1, x, y, heading, params)], HZ)
}

fn pose_of(w: &World, i: usize) -> (f64, f64, f64) {
    let p = w.state(i).unwrap().pose;
    (p.translation.x, p.translation.y, p.rotation.angle())
}

fn brute_force_overlap(w: &World) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..w.len() {
        if !w.body[i] {
            continue;
        }
        for g in w.walls.gaps(w.x[i], w.y[i], w.radius[i]) {
            worst = worst.max(-g);
        }
        for j in i + 1..w.len() {
            if w.body[j] {
                let d = (w.x[i] - w.x[j]).hypot(w.y[i] - w.y[j]);
                worst = worst.max(w.radius[i] + w.radius[j] - d);
            }
        }
    }
    worst
}

#[test]
fn straight_line() {
    let mut w = one(create(), 1.0, 2.0, PI / 6.0);
    w.command(0, wheels(0.3, 0.3));
    w.advance(2.0);
    let (x, y, th) = pose_of(&w, 0);
    assert!((x - (1.0 + 0.6 * (PI / 6.0).cos())).abs() < 1e-12);
    assert!((y - (2.0 + 0.6 * (PI / 6.0).sin())).abs() < 1e-12);
    assert!((th - PI / 6.0).abs() < 1e-12);
    let st = w.state(0).unwrap();
    assert!((st.v_m_s - 0.3).abs() < 1e-9);
    assert!(st.omega_rad_s.abs() < 1e-12);
    assert!((st.velocity_m_s.norm() - 0.3).abs() < 1e-9);
}

#[test]
fn arc_is_exact_whatever_the_physics_rate() {
    // Constant wheels: the pose after 3 s is the same at 500 and 5000 Hz, and
    // equals the circle v = 0.3, omega = 0.2 / 0.235.
    let run = |hz: f64| {
        let mut w = World::new(
            1,
            &field(10.0, 10.0),
            &[spec(1, 5.0, 5.0, 0.4, create())],
            hz,
        );
        w.command(0, wheels(0.2, 0.4));
        w.advance(3.0);
        pose_of(&w, 0)
    };
    let (a, b) = (run(500.0), run(5000.0));
    let omega = 0.2 / 0.235;
    let exact = drive::arc(
        &Isometry2::new(Vector2::new(5.0, 5.0), 0.4),
        0.9,
        omega * 3.0,
    );
    for p in [a, b] {
        assert!(
            (p.0 - exact.translation.x).abs() < 1e-10,
            "{p:?} vs {exact}"
        );
        assert!((p.1 - exact.translation.y).abs() < 1e-10);
        let dth = (p.2 - exact.rotation.angle()).rem_euclid(2.0 * PI);
        assert!(dth.min(2.0 * PI - dth) < 1e-10);
    }
}

#[test]
fn spin_in_place() {
    let mut w = one(create(), 3.0, 3.0, 0.0);
    w.command(0, wheels(-0.2, 0.2));
    w.advance(1.0);
    let (x, y, th) = pose_of(&w, 0);
    assert!((x - 3.0).abs() < 1e-12 && (y - 3.0).abs() < 1e-12);
    let expect = 0.4 / 0.235; // (r - l) / b * t
    assert!((th - expect).abs() < 1e-12, "{th} vs {expect}");
    assert!((w.state(0).unwrap().omega_rad_s - 0.4 / 0.235).abs() < 1e-9);
}

#[test]
fn wheels_saturate_and_ramp_at_the_acceleration_limit() {
    let mut w = one(
        RobotParams {
            max_wheel_accel_m_s2: 1.0,
            ..create()
        },
        5.0,
        5.0,
        0.0,
    );
    w.command(0, wheels(2.0, -0.1));
    let mut prev = (0.0, 0.0);
    for k in 1..=400 {
        w.advance(H);
        let now = (w.wheel_l[0], w.wheel_r[0]);
        let expect_l = (k as f64 * 1.0 * H).min(0.5);
        assert!((now.0 - expect_l).abs() < 1e-12, "step {k}: {now:?}");
        assert!((now.0 - prev.0).abs() <= 1.0 * H + 1e-15);
        assert!((now.1 - (-(k as f64) * H).max(-0.1)).abs() < 1e-12);
        prev = now;
    }
    assert_eq!(w.wheel_l[0], 0.5, "saturated at max_wheel_speed");
    assert_eq!(w.wheel_r[0], -0.1);
}

#[test]
fn a_create_takes_commands_only_on_period_boundaries() {
    let mut w = one(create(), 5.0, 5.0, 0.0);
    w.advance(2.0 * H); // t = 0.004: between boundaries 0 and 0.015
    w.command(0, wheels(0.2, 0.2));
    // Boundaries at 0.015 fall inside the substep from 0.014: the first substep
    // starting at or after it starts at 0.016.
    while w.time_s() < 0.016 - 1e-12 {
        w.advance(H);
        assert_eq!(w.wheel_l[0], 0.0, "at t = {}", w.time_s());
    }
    assert_eq!(pose_of(&w, 0).0, 5.0);
    w.advance(H);
    assert_eq!(w.wheel_l[0], 0.2);
    // Two commands within one period: only the latest is taken.
    w.command(0, wheels(0.1, 0.1));
    w.advance(H);
    w.command(0, wheels(0.3, 0.3));
    while w.time_s() < 0.030 - 1e-12 {
        w.advance(H);
        assert_eq!(w.wheel_l[0], 0.2, "before the 0.030 boundary");
    }
    w.advance(H);
    assert_eq!(w.wheel_l[0], 0.3);
}

#[test]
fn radio_delay_holds_a_command_until_the_boundary_after_arrival() {
    let p = RobotParams {
        radio: RadioParams {
            delay_s: 0.05,
            jitter_s: 0.0,
            loss: 0.0,
        },
        ..create()
    };
    let mut w = one(p, 5.0, 5.0, 0.0);
    w.command(0, wheels(0.2, 0.2));
    // arrives at 0.05; boundaries 0.045, 0.060: taken at the substep from 0.060
    while w.time_s() < 0.060 - 1e-12 {
        w.advance(H);
        assert_eq!(w.wheel_l[0], 0.0, "at t = {}", w.time_s());
    }
    w.advance(H);
    assert_eq!(w.wheel_l[0], 0.2);
}

#[test]
fn radio_loss_follows_the_robots_own_stream() {
    let p = RobotParams {
        command_period_s: 0.0, // take a command at every substep
        radio: RadioParams {
            delay_s: 0.0,
            jitter_s: 0.0,
            loss: 0.4,
        },
        ..create()
    };
    let seed = 99;
    let mut w = World::new(seed, &field(10.0, 10.0), &[spec(7, 5.0, 5.0, 0.0, p)], HZ);
    // With no jitter each command draws exactly one uniform: lost if below 0.4.
    let mut fate = Stream::new(seed, "world", "radio/7");
    let mut expect = 0.0;
    let mut lost = 0;
    for k in 0..300 {
        let speed = 0.001 * (k % 100) as f64;
        w.command(0, wheels(speed, speed));
        if fate.uniform() < 0.4 {
            lost += 1;
        } else {
            expect = speed;
        }
        w.advance(H);
        assert_eq!(w.wheel_l[0], expect, "command {k}");
    }
    assert!((90..150).contains(&lost), "lost {lost} of 300");
}

#[test]
fn everything_lost_never_moves() {
    let p = RobotParams {
        radio: RadioParams {
            delay_s: 0.0,
            jitter_s: 0.0,
            loss: 1.0,
        },
        ..create()
    };
    let mut w = one(p, 5.0, 5.0, 0.0);
    for _ in 0..100 {
        w.command(0, wheels(0.3, 0.3));
        w.advance(0.01);
    }
    assert_eq!(pose_of(&w, 0), (5.0, 5.0, 0.0));
}

#[test]
fn encoder_counts_wrap_across_65535() {
    // Spin in place at 0.5 m/s per wheel for 60 s: 30 m, about 67 500 counts.
    let mut w = one(create(), 5.0, 5.0, 0.0);
    w.command(0, wheels(-0.5, 0.5));
    let cpm = 508.8 / (PI * 0.072);
    let (mut wrapped_up, mut wrapped_down) = (false, false);
    let mut last = w.odometry(0).unwrap();
    for k in 1..=600 {
        w.advance(0.1);
        let o = w.odometry(0).unwrap();
        let rolled = 0.5 * 0.1 * k as f64;
        let expect = rolled * cpm;
        // exact unless the true count sits within rounding of an integer
        if (expect - expect.round()).abs() > 1e-6 {
            assert_eq!(
                o.right_counts,
                encoder::reading(expect),
                "t = {}",
                w.time_s()
            );
            assert_eq!(o.left_counts, encoder::reading(-expect));
        }
        wrapped_up |= last.right_counts > 65000 && o.right_counts < 1000;
        wrapped_down |= last.left_counts < 1000 && o.left_counts > 65000;
        last = o;
    }
    assert!(wrapped_up, "right counter never wrapped 65535 -> 0");
    assert!(wrapped_down, "left counter never wrapped 0 -> 65535");
}

#[test]
fn counts_match_distance_rolled_without_noise() {
    let mut w = one(
        RobotParams {
            max_wheel_accel_m_s2: 0.5,
            ..create()
        },
        1.0,
        5.0,
        0.0,
    );
    w.command(0, wheels(0.35, 0.35));
    w.advance(4.0);
    w.command(0, Command::Stop);
    w.advance(2.0);
    let travelled = pose_of(&w, 0).0 - 1.0;
    assert!(travelled > 1.0, "it drove: {travelled}");
    let cpm = 508.8 / (PI * 0.072);
    let o = w.odometry(0).unwrap();
    assert_eq!(o.left_counts, encoder::reading(travelled * cpm));
    assert_eq!(o.right_counts, o.left_counts);
    // fractions carried: the unwrapped count is exact, not rounded per substep
    assert!((w.counts_l[0] - travelled * cpm).abs() < 1e-6);
}

#[test]
fn slip_and_noise_make_encoders_overstate_travel() {
    let p = RobotParams {
        wheel_slip: 0.05,
        encoder_noise: 0.01,
        ..create()
    };
    let mut w = one(p, 1.0, 5.0, 0.0);
    w.command(0, wheels(0.3, 0.3));
    w.advance(20.0);
    let cpm = 508.8 / (PI * 0.072);
    let moved = (w.x[0] - 1.0).hypot(w.y[0] - 5.0);
    let counted = 0.5 * (w.counts_l[0] + w.counts_r[0]) / cpm;
    // The wheels turned 6 m; the body went about 5% less.
    assert!((counted - 6.0).abs() < 0.05, "encoders say {counted}");
    let lost = 1.0 - moved / counted;
    assert!((0.04..0.06).contains(&lost), "slip lost {lost}");
    // and the two wheels slipped differently: the robot turned
    assert!(pose_of(&w, 0).2.abs() > 1e-4);
}

#[test]
fn counts_stay_exact_across_substep_size() {
    let run = |hz: f64| {
        let mut w = World::new(
            3,
            &field(10.0, 10.0),
            &[spec(1, 1.0, 5.0, 0.0, create())],
            hz,
        );
        w.command(0, wheels(0.123, 0.321));
        w.advance(3.0);
        (w.counts_l[0], w.counts_r[0])
    };
    let (a, b) = (run(500.0), run(2000.0));
    assert!((a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6);
}

/// `n` Creates on a jittered grid in a `side` field, each aimed at a random
/// point near a corner, pushing for `seconds`: a crowd against each other and
/// two walls. Checks the overlap by brute force after every substep.
fn crowd(n: usize, side: f64, seconds: f64, params: RobotParams) -> World {
    let mut rng = Stream::new(5, "test", "crowd");
    let per_row = (n as f64).sqrt().ceil() as usize;
    let spacing = (side - 0.4) / per_row as f64;
    let robots: Vec<RobotSpec> = (0..n)
        .map(|k| {
            let x = 0.2 + spacing * ((k % per_row) as f64 + 0.5) + 0.02 * (rng.uniform() - 0.5);
            let y = 0.2 + spacing * ((k / per_row) as f64 + 0.5) + 0.02 * (rng.uniform() - 0.5);
            let (gx, gy) = (0.3 + 0.5 * rng.uniform(), 0.3 + 0.5 * rng.uniform());
            spec(k as u32, x, y, (gy - y).atan2(gx - x), params.clone())
        })
        .collect();
    let mut w = World::new(5, &field(side, side), &robots, HZ);
    for i in 0..n {
        w.command(i, wheels(0.5, 0.5));
    }
    let steps = (seconds * HZ) as usize;
    let mut closest2 = f64::INFINITY;
    for k in 0..steps {
        w.advance(H);
        let o = brute_force_overlap(&w);
        assert!(o <= 1e-3, "overlap {o} m at step {k}");
        closest2 = closest2.min(brute_force_closest2(&w));
    }
    assert_eq!(w.min_separation_m(), closest2.sqrt(), "closest approach");
    w
}

fn brute_force_closest2(w: &World) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..w.len() {
        for j in i + 1..w.len() {
            let (dx, dy) = (w.x[j] - w.x[i], w.y[j] - w.y[i]);
            best = best.min(dx * dx + dy * dy);
        }
    }
    best
}

#[test]
fn crowd_pushed_into_a_corner_never_overlaps_more_than_a_millimetre() {
    let w = crowd(80, 4.0, 10.0, create());
    assert!(w.max_overlap_m() <= 1e-3, "{}", w.max_overlap_m());
    assert!(
        w.contacts() > 100,
        "the crowd did crowd: {} contacts",
        w.contacts()
    );
    // Jammed bodies rest at a gap of about zero for seconds: each touch counts
    // once (about 280 here), not once per substep it lasts (17 000 without the
    // release hysteresis).
    assert!(w.contacts() < 5 * 80, "{} contacts", w.contacts());
    assert!(w.last_step().touching_pairs > 50, "{:?}", w.last_step());
    // The crowd reaches the walls and is pressed against them. (A warm start
    // that re-applied each body's whole last correction failed this: a wall's
    // clamp, owned by no contact's push, was never taken back and became a
    // phantom velocity that held the crowd 6 cm off the walls.)
    assert!(w.last_step().wall_touches > 5, "{:?}", w.last_step());
    // jammed: bodies pushed into each other at 0.5 m/s move far slower
    let mean_speed: f64 = w.poses().map(|s| s.velocity_m_s.norm()).sum::<f64>() / 80.0;
    assert!(mean_speed < 0.2, "{mean_speed}");
    assert!(w.min_separation_m() >= 0.34 - 1e-3);
}

#[test]
fn the_lab_crowd_too_never_overlaps() {
    // Noise, slip, a lossy jittery radio and bump-ignore do not break contacts.
    let w = crowd(
        60,
        3.5,
        6.0,
        RobotParams {
            bump_ignore_s: 0.5,
            ..lab_create()
        },
    );
    assert!(w.max_overlap_m() <= 1e-3);
    assert!(w.contacts() > 50, "{}", w.contacts());
}

#[test]
fn a_packed_crowd_overlaps_by_no_more_than_the_solver_tolerance() {
    // The bench's crowd, small: Creates 1 cm apart on a hexagonal grid, all
    // driving at the centre with the lab's noise. After every substep no two
    // bodies overlap by more than the solver's tolerance (a fifth of the
    // millimetre allowed), checked by brute force.
    let (cols, rows) = (18, 18);
    let robots: Vec<RobotSpec> = (0..cols * rows)
        .map(|k| {
            let (c, r) = ((k % cols) as f64, (k / cols) as f64);
            let x = 0.5 + 0.35 * (c + 0.5 * (r % 2.0));
            let y = 0.5 + 0.35 * 0.866 * r;
            spec(k as u32, x, y, (3.0 - y).atan2(3.5 - x), lab_create())
        })
        .collect();
    let mut w = World::new(3, &field(7.5, 6.5), &robots, HZ);
    for i in 0..w.len() {
        w.command(i, wheels(0.5, 0.5));
    }
    let mut worst = 0.0f64;
    for _ in 0..1500 {
        w.advance(H);
        worst = worst.max(brute_force_overlap(&w));
    }
    assert!(worst <= solver::TOLERANCE_M + 1e-12, "overlap {worst}");
    // The same as the brute force's, but for `hypot`'s rounding.
    assert!(
        (w.max_overlap_m() - worst).abs() < 1e-15,
        "{}",
        w.max_overlap_m()
    );
    assert!(w.last_step().touching_pairs > 500, "{:?}", w.last_step());
}

#[test]
fn fast_robots_do_not_slip_through_the_contact_list() {
    // 10 m/s: 2 cm a substep each, near the list's 5 cm skin. Head-on pairs
    // and a row driven at a wall, checked by brute force every substep.
    let fast = RobotParams {
        max_wheel_speed_m_s: 10.0,
        ..create()
    };
    let mut robots = Vec::new();
    for k in 0..6 {
        let y = 1.0 + 0.5 * k as f64;
        robots.push(spec(2 * k, 1.0, y, 0.0, fast.clone()));
        robots.push(spec(
            2 * k + 1,
            5.0 + 0.1 * k as f64,
            y + 0.05 * k as f64,
            PI,
            fast.clone(),
        ));
    }
    let mut w = World::new(1, &field(10.0, 5.0), &robots, HZ);
    for i in 0..w.len() {
        w.command(i, wheels(10.0, 10.0));
    }
    for k in 0..1000 {
        w.advance(H);
        let o = brute_force_overlap(&w);
        assert!(o <= 1e-3, "overlap {o} m at step {k}");
    }
    assert!(
        w.contacts() >= 12,
        "pairs met and hit the walls: {}",
        w.contacts()
    );
}

#[test]
fn head_on_pair_and_wall_touch_count_once_per_touch() {
    let robots = [
        spec(1, 2.0, 5.0, 0.0, create()),
        spec(2, 3.0, 5.0, PI, create()),
    ];
    let mut w = World::new(1, &field(10.0, 10.0), &robots, HZ);
    w.command(0, wheels(0.3, 0.3));
    w.command(1, wheels(0.3, 0.3));
    w.advance(1.0); // 0.66 m gap closes in 1.1 s
    assert_eq!(w.contacts(), 0);
    assert!(!w.odometry(0).unwrap().bumper);
    w.advance(2.0); // touching and pushing for 1.9 s
    assert_eq!(w.contacts(), 1);
    assert!(w.odometry(0).unwrap().bumper && w.odometry(1).unwrap().bumper);
    let gap = (w.x[1] - w.x[0]) - 0.34;
    assert!(gap.abs() <= 1e-3, "gap {gap}");
    assert!(
        w.state(0).unwrap().velocity_m_s.norm() < 1e-9,
        "stalled against each other"
    );
    // back off, then meet again: a second touch
    w.command(0, wheels(-0.3, -0.3));
    w.command(1, wheels(-0.3, -0.3));
    w.advance(0.5);
    assert!(!w.odometry(0).unwrap().bumper);
    w.command(0, wheels(0.3, 0.3));
    w.command(1, wheels(0.3, 0.3));
    w.advance(1.0);
    assert_eq!(w.contacts(), 2);
    // robot 1 backs into the +x wall at 10 m, then pushes there
    w.command(0, Command::Stop);
    w.command(1, wheels(-0.5, -0.5));
    w.advance(20.0);
    assert_eq!(w.contacts(), 3);
    assert!((w.x[1] - (10.0 - 0.17)).abs() < 1e-12);
    assert!(w.odometry(1).unwrap().bumper);
    assert!(!w.odometry(0).unwrap().bumper);
}

#[test]
fn a_bumped_robot_ignores_commands_for_bump_ignore_s() {
    let p = RobotParams {
        bump_ignore_s: 1.0,
        ..create()
    };
    let mut w = one(p, 9.5, 5.0, 0.0);
    w.command(0, wheels(0.3, 0.3)); // touches the wall at 9.83 after 1.1 s
    w.advance(1.2);
    assert_eq!(w.contacts(), 1);
    let bumped_at = w.ignore_until_s[0] - 1.0;
    assert!((1.1..1.2).contains(&bumped_at));
    w.command(0, wheels(-0.3, -0.3));
    w.advance(0.5);
    assert_eq!(w.wheel_l[0], 0.3, "ignored while bumped");
    w.advance(bumped_at + 1.0 - w.time_s());
    w.command(0, wheels(-0.3, -0.3));
    w.advance(0.02);
    assert_eq!(w.wheel_l[0], -0.3, "heard again after the window");
}

#[test]
fn stop_ramps_the_wheels_down_and_drops_what_is_in_flight() {
    let p = RobotParams {
        max_wheel_accel_m_s2: 1.0,
        radio: RadioParams {
            delay_s: 0.1,
            jitter_s: 0.0,
            loss: 0.0,
        },
        ..create()
    };
    let mut w = one(p, 5.0, 5.0, 0.0);
    w.command(0, wheels(0.4, 0.4));
    w.advance(1.0);
    assert_eq!(w.wheel_l[0], 0.4);
    w.command(0, wheels(0.4, 0.4)); // in flight when the world stops the robot
    w.stop(0);
    w.advance(H);
    assert!((w.wheel_l[0] - (0.4 - H)).abs() < 1e-12, "accel limited");
    w.advance(1.0);
    assert_eq!(w.wheel_l[0], 0.0);
    assert_eq!(w.state(0).unwrap().velocity_m_s, Vector2::zeros());
}

#[test]
fn determinism_same_seed_same_bits_other_seed_other_run() {
    let run = |seed: u64| {
        let robots: Vec<RobotSpec> = (0..30)
            .map(|k| {
                let (x, y) = (0.5 + 0.4 * (k % 6) as f64, 0.5 + 0.4 * (k / 6) as f64);
                spec(k, x, y, 0.3 * k as f64, lab_create())
            })
            .collect();
        let mut w = World::new(seed, &field(3.0, 3.0), &robots, HZ);
        for step in 0..300 {
            if step % 10 == 0 {
                for i in 0..30 {
                    let t = (step + i) as f64 * 0.01;
                    w.command(i, wheels(0.4 * t.sin(), 0.4 * t.cos()));
                }
            }
            w.advance(H * 2.0);
        }
        let states: Vec<_> = w.poses().collect();
        let odo: Vec<_> = (0..30).map(|i| w.odometry(i).unwrap()).collect();
        (states, odo, w.contacts(), w.min_separation_m().to_bits())
    };
    let (a, b, c) = (run(42), run(42), run(43));
    assert!(a.2 > 0, "contacts happened");
    for (sa, sb) in a.0.iter().zip(&b.0) {
        let bits = |s: &RobotState| {
            [
                s.pose.translation.x,
                s.pose.translation.y,
                s.pose.rotation.re,
                s.velocity_m_s.x,
            ]
            .map(f64::to_bits)
        };
        assert_eq!(bits(sa), bits(sb));
    }
    assert_eq!(a.1, b.1);
    assert_eq!((a.2, a.3), (b.2, b.3));
    assert_ne!(a.1, c.1, "another seed, other noise");
}

#[test]
fn robot_order_does_not_change_a_robots_draws() {
    // The same robot, alone or listed after others far away, rolls the same.
    let solo = {
        let mut w = World::new(
            8,
            &field(20.0, 20.0),
            &[spec(4, 2.0, 2.0, 0.0, lab_create())],
            HZ,
        );
        w.command(0, wheels(0.3, 0.2));
        w.advance(3.0);
        (w.state(0).unwrap(), w.odometry(0).unwrap())
    };
    assert!(solo.0.pose.translation.x > 2.1, "it moved");
    let crowd = {
        let robots = [
            spec(9, 15.0, 15.0, 0.0, lab_create()),
            spec(2, 18.0, 15.0, 1.0, lab_create()),
            spec(4, 2.0, 2.0, 0.0, lab_create()),
        ];
        let mut w = World::new(8, &field(20.0, 20.0), &robots, HZ);
        w.command(0, wheels(0.1, 0.1));
        w.command(2, wheels(0.3, 0.2));
        w.advance(3.0);
        (w.state(2).unwrap(), w.odometry(2).unwrap())
    };
    assert_eq!(solo, crowd);
}

#[test]
fn ideal_robots_pass_through_each_other_exactly_as_commanded() {
    let robots = [
        spec(1, 1.0, 1.0, 0.0, ideal()),
        spec(2, 3.0, 1.0, 0.0, ideal()),
    ];
    let mut w = World::new(1, &field(4.0, 4.0), &robots, HZ);
    let (u0, u1) = (Vector2::new(0.25, 0.0), Vector2::new(-0.25, 0.0));
    w.command(0, Command::Velocity { v: u0 });
    w.command(1, Command::Velocity { v: u1 });
    for k in 1..=3000 {
        w.advance(H);
        let t = k as f64 * H;
        let p0 = w.state(0).unwrap().pose.translation.vector;
        let p1 = w.state(1).unwrap().pose.translation.vector;
        assert!((p0 - (Vector2::new(1.0, 1.0) + u0 * t)).norm() < 1e-12);
        assert!((p1 - (Vector2::new(3.0, 1.0) + u1 * t)).norm() < 1e-12);
    }
    assert_eq!(w.state(0).unwrap().velocity_m_s, u0);
    assert_eq!(
        w.state(1).unwrap().pose.rotation.angle(),
        0.0,
        "heading kept"
    );
    assert_eq!(w.contacts(), 0);
    assert!(!w.odometry(0).unwrap().bumper);
    assert!(
        w.min_separation_m() < 1e-9,
        "they met: {}",
        w.min_separation_m()
    );
    let o = w.odometry(1).unwrap();
    assert_eq!(o.odom, w.state(1).unwrap().pose);
}

#[test]
fn ideal_robot_on_wheels_is_a_unicycle_and_leaves_the_field() {
    let mut w = World::new(1, &field(1.0, 1.0), &[spec(1, 0.9, 0.5, 0.0, ideal())], HZ);
    w.command(0, wheels(2.0, 2.0)); // no saturation for ideal robots
    w.advance(1.0);
    assert!((pose_of(&w, 0).0 - 2.9).abs() < 1e-12, "through the wall");
    w.command(0, wheels(-0.1, 0.1));
    w.advance(1.0);
    let (x, _, th) = pose_of(&w, 0);
    assert!((x - 2.9).abs() < 1e-12);
    assert!((th - 0.2 / 0.235).abs() < 1e-12);
    let cpm = 508.8 / (PI * 0.072);
    assert_eq!(
        w.odometry(0).unwrap().right_counts,
        encoder::reading(2.1 * cpm)
    );
}

#[test]
fn velocity_command_drives_a_create_along_its_heading() {
    let mut w = one(create(), 2.0, 2.0, PI / 2.0);
    w.command(
        0,
        Command::Velocity {
            v: Vector2::new(1.0, 0.2),
        },
    );
    w.advance(1.0);
    let (x, y, _) = pose_of(&w, 0);
    assert!((x - 2.0).abs() < 1e-12);
    assert!((y - 2.2).abs() < 1e-12);
}

#[test]
fn time_is_exact_in_lockstep_and_carries_fractions_in_realtime() {
    let mut w = one(create(), 5.0, 5.0, 0.0);
    for _ in 0..1000 {
        w.advance(0.02);
    }
    assert_eq!(w.steps, 10_000);
    assert_eq!(w.time_s(), 20.0);
    let mut w = one(create(), 5.0, 5.0, 0.0);
    for _ in 0..1000 {
        w.advance(0.0007);
    }
    assert_eq!(w.steps, 350); // 0.7 s at 500 Hz
    w.advance(-1.0);
    w.advance(f64::NAN);
    assert_eq!(w.steps, 350);
}

#[test]
fn min_separation_is_found_when_robots_are_far_apart() {
    let robots = [
        spec(1, 1.0, 1.0, 0.0, ideal()),
        spec(2, 7.0, 9.0, 0.0, ideal()),
        spec(3, 4.0, 5.0, 0.0, create()),
    ];
    let mut w = World::new(1, &field(10.0, 10.0), &robots, HZ);
    assert_eq!(w.min_separation_m(), f64::INFINITY, "no substep yet");
    w.advance(H);
    assert_eq!(w.min_separation_m(), 5.0);
    let mut alone = one(create(), 1.0, 1.0, 0.0);
    alone.advance(1.0);
    assert_eq!(alone.min_separation_m(), f64::INFINITY);
}

#[test]
fn set_pose_restores_and_bodies_are_pushed_apart_next_substep() {
    let robots = [
        spec(1, 2.0, 2.0, 0.0, create()),
        spec(2, 5.0, 5.0, 0.0, create()),
    ];
    let mut w = World::new(1, &field(10.0, 10.0), &robots, HZ);
    w.set_pose(1, Isometry2::new(Vector2::new(2.1, 2.0), 1.0));
    assert_eq!(w.state(1).unwrap().pose.translation.x, 2.1);
    w.set_pose(1, Isometry2::new(Vector2::new(f64::NAN, 2.0), 1.0));
    w.set_pose(5, Isometry2::identity());
    assert_eq!(
        w.state(1).unwrap().pose.translation.x,
        2.1,
        "bad input ignored"
    );
    w.advance(H);
    assert!(w.x[1] - w.x[0] >= 0.34 - 1e-4);
    assert_eq!(w.contacts(), 1);
}

#[test]
fn bad_input_is_clamped_or_ignored() {
    let mut w = one(create(), 5.0, 5.0, 0.0);
    w.command(3, Command::Stop);
    w.stop(3);
    assert!(w.odometry(3).is_none());
    w.command(0, wheels(f64::NAN, f64::INFINITY));
    w.advance(1.0);
    assert_eq!(pose_of(&w, 0), (5.0, 5.0, 0.0));
    let mut w = World::new(1, &field(1.0, 1.0), &[], f64::NAN);
    assert_eq!(w.physics_hz(), 1000.0);
    assert!(w.is_empty());
    w.advance(0.1);
    assert_eq!(w.poses().len(), 0);
    assert_eq!(w.min_separation_m(), f64::INFINITY);
    // A field with no walls at all, and robots outside any grid cell.
    let open = Field {
        min: Point2::new(f64::NEG_INFINITY, f64::NAN),
        max: Point2::new(f64::INFINITY, f64::INFINITY),
    };
    let robots = [
        spec(1, -1e6, 3.0, 0.0, create()),
        spec(2, 1e6, 3.0, PI, create()),
    ];
    let mut w = World::new(1, &open, &robots, 10.0);
    w.command(0, wheels(0.5, 0.5));
    w.advance(1.0);
    assert!((w.state(0).unwrap().pose.translation.x + 1e6 - 0.5).abs() < 1e-6);
    assert!((w.min_separation_m() - (2e6 - 0.5)).abs() < 1e-6);
    let w = World::new(1, &field(1.0, 1.0), &[], 10.0);
    assert_eq!(w.physics_hz(), MIN_PHYSICS_HZ);
}

#[test]
fn a_sensor_reading_goes_on_the_wire_under_its_header() {
    let r = SensorReading {
        left_counts: 65_535,
        right_counts: 7,
        bumper: true,
        odom: Isometry2::new(Vector2::new(1.5, -2.0), -0.5),
    };
    let header = swarm::msg::Header::new(12, 180_000_000, 4);
    let o = r.to_wire(header);
    assert_eq!(o.header, header);
    assert_eq!((o.left_counts, o.right_counts, o.bumper), (65_535, 7, 1));
    assert_eq!((o.odom_x_m, o.odom_y_m), (1.5, -2.0));
    assert!((o.odom_heading_rad + 0.5).abs() < 1e-12);
}

mod synchro;
