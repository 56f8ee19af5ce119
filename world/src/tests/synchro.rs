//! The Nomad 200's synchronous drive and its onboard odometry.

use super::*;

/// A Nomad 200 without encoder noise: tests switch on what they look at.
pub(crate) fn nomad() -> RobotParams {
    RobotParams {
        encoder_noise: 0.0,
        ..RobotParams::nomad200()
    }
}

/// The same without any acceleration limit.
fn free_nomad() -> RobotParams {
    RobotParams {
        max_wheel_accel_m_s2: 0.0,
        steer: swarm::topology::SteerParams {
            max_accel_rad_s2: 0.0,
            ..nomad().steer
        },
        ..nomad()
    }
}

fn synchro(speed_m_s: f64, steer_rad_s: f64) -> Command {
    Command::Synchro {
        speed_m_s,
        steer_rad_s,
    }
}

fn lone(params: RobotParams, x: f64, y: f64, heading: f64) -> World {
    World::new(1, &field(20.0, 20.0), &[spec(1, x, y, heading, params)], HZ)
}

fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(2.0 * PI) - PI
}

#[test]
fn a_nomad_rolls_the_arc_of_its_speed_and_steering_rate() {
    let mut w = lone(free_nomad(), 5.0, 5.0, 0.4);
    w.command(0, synchro(0.3, 0.5));
    w.advance(3.0);
    let exact = drive::arc(&Isometry2::new(Vector2::new(5.0, 5.0), 0.4), 0.9, 1.5);
    let (x, y, th) = pose_of(&w, 0);
    assert!((x - exact.translation.x).abs() < 1e-10, "{x} {exact}");
    assert!((y - exact.translation.y).abs() < 1e-10);
    assert!(angle_diff(th, exact.rotation.angle()).abs() < 1e-10);
    let st = w.state(0).unwrap();
    assert!((st.omega_rad_s - 0.5).abs() < 1e-12, "{st:?}");
    assert!((st.v_m_s - 0.3).abs() < 1e-3, "{st:?}");
}

#[test]
fn a_nomad_cannot_move_sideways() {
    let mut w = lone(nomad(), 10.0, 10.0, 0.0);
    // Sideways asked every way a command can ask it.
    w.command(
        0,
        Command::Velocity {
            v: Vector2::new(0.0, 0.4),
        },
    );
    w.advance(1.0);
    let (x, y, _) = pose_of(&w, 0);
    assert_eq!(
        (x, y),
        (10.0, 10.0),
        "a velocity across the heading moves it not"
    );
    let mut rng = Stream::new(3, "test", "sideways");
    for k in 0..400 {
        if k % 25 == 0 {
            w.command(0, synchro(rng.uniform() - 0.5, 4.0 * (rng.uniform() - 0.5)));
        }
        let before = w.state(0).unwrap().pose;
        w.advance(H);
        let after = w.state(0).unwrap().pose;
        let d = after.translation.vector - before.translation.vector;
        // The chord of the substep's arc lies along its mean heading.
        let mean = before.rotation.angle()
            + 0.5 * angle_diff(after.rotation.angle(), before.rotation.angle());
        let across = -mean.sin() * d.x + mean.cos() * d.y;
        // (Rounding of positions near 10 m is about 1e-15.)
        assert!(across.abs() < 1e-13, "substep {k}: {across} sideways");
    }
}

#[test]
fn translation_speed_and_acceleration_are_limited() {
    let p = nomad();
    let (vmax, a) = (p.max_wheel_speed_m_s, p.max_wheel_accel_m_s2);
    let mut w = lone(p, 2.0, 10.0, 0.0);
    w.command(0, synchro(5.0, 0.0));
    let mut prev = 0.0;
    for k in 1..=600 {
        w.advance(H);
        let v = w.wheel_l[0];
        assert!(v - prev <= a * H + 1e-12, "step {k}: {prev} -> {v}");
        assert!(v <= vmax, "step {k}: {v}");
        assert!(
            (v - (k as f64 * a * H).min(vmax)).abs() < 1e-9,
            "step {k}: {v}"
        );
        prev = v;
    }
    assert_eq!(w.wheel_l[0], vmax);
    assert_eq!(w.wheel_r[0], 0.0, "steering untouched");
}

#[test]
fn steering_rate_and_acceleration_are_limited_apart_from_translation() {
    let p = nomad();
    let (wmax, alpha) = (p.steer.max_rate_rad_s, p.steer.max_accel_rad_s2);
    let mut w = lone(p, 10.0, 10.0, 0.0);
    w.command(0, synchro(0.0, -10.0));
    for k in 1..=600 {
        w.advance(H);
        let expect = -(k as f64 * alpha * H).min(wmax);
        assert!(
            (w.wheel_r[0] - expect).abs() < 1e-9,
            "step {k}: {}",
            w.wheel_r[0]
        );
        assert_eq!(w.wheel_l[0], 0.0, "no translation asked");
    }
    let (x, y, th) = pose_of(&w, 0);
    assert_eq!((x, y), (10.0, 10.0), "it steers in place");
    // 0.5 s ramping up to 60 deg/s, then 0.7 s at it.
    let expect = -(wmax * 1.2 - 0.5 * wmax * wmax / alpha);
    assert!((th - expect).abs() < 1e-2, "{th} vs {expect}");
    // No steering acceleration limit: the rate is there at once.
    let mut w = lone(free_nomad(), 10.0, 10.0, 0.0);
    w.command(0, synchro(0.1, 0.3));
    w.advance(H);
    assert_eq!((w.wheel_l[0], w.wheel_r[0]), (0.1, 0.3));
}

#[test]
fn a_nomad_takes_commands_on_its_command_period_boundaries() {
    let mut w = lone(free_nomad(), 10.0, 10.0, 0.0);
    w.advance(0.01);
    w.command(0, synchro(0.2, 0.0));
    w.advance(0.038);
    assert_eq!(w.wheel_l[0], 0.0, "not before the 50 ms boundary");
    w.advance(0.004);
    assert_eq!(w.wheel_l[0], 0.2, "taken at 50 ms");
}

#[test]
fn a_create_command_to_a_nomad_asks_the_motion_it_would_give_a_unicycle() {
    let p = free_nomad();
    let b = p.wheel_base_m;
    let mut w = lone(p.clone(), 10.0, 10.0, PI / 3.0);
    // A velocity: its component along the heading, no steering.
    w.command(
        0,
        Command::Velocity {
            v: Vector2::new(0.2, 0.0),
        },
    );
    w.advance(H);
    assert!((w.wheel_l[0] - 0.1).abs() < 1e-12, "{}", w.wheel_l[0]);
    assert_eq!(w.wheel_r[0], 0.0);
    w.advance(0.05 - H);
    w.command(0, wheels(0.1, 0.2));
    w.advance(H);
    assert!((w.wheel_l[0] - 0.15).abs() < 1e-15);
    assert!((w.wheel_r[0] - 0.1 / b).abs() < 1e-12);
    w.command(0, Command::Stop);
    w.advance(0.05);
    assert_eq!((w.wheel_l[0], w.wheel_r[0]), (0.0, 0.0));
    // Saturated to the Nomad's own limits.
    w.command(0, wheels(-3.0, 3.0));
    w.advance(0.05);
    assert_eq!((w.wheel_l[0], w.wheel_r[0]), (0.0, p.steer.max_rate_rad_s));
}

#[test]
fn a_synchro_command_drives_a_create_and_an_ideal_robot_as_their_unicycle() {
    let mut w = one(create(), 5.0, 5.0, 0.0);
    w.command(0, synchro(0.2, 0.5));
    w.advance(0.015);
    let half = 0.5 * 0.5 * 0.235;
    assert!((w.wheel_l[0] - (0.2 - half)).abs() < 1e-12);
    assert!((w.wheel_r[0] - (0.2 + half)).abs() < 1e-12);
    let mut w = one(ideal(), 5.0, 5.0, 0.0);
    w.command(0, synchro(0.2, 0.5));
    w.advance(2.0);
    let exact = drive::arc(&Isometry2::new(Vector2::new(5.0, 5.0), 0.0), 0.4, 1.0);
    let (x, y, th) = pose_of(&w, 0);
    assert!((x - exact.translation.x).abs() < 1e-9 && (y - exact.translation.y).abs() < 1e-9);
    assert!((th - 1.0).abs() < 1e-9, "{th}");
}

#[test]
fn a_nomads_odometry_is_its_dead_reckoning_in_its_own_start_frame() {
    let start = Isometry2::new(Vector2::new(3.0, 4.0), 2.0);
    let mut w = lone(nomad(), 3.0, 4.0, 2.0);
    let o = w.odometry(0).unwrap();
    assert_eq!(o.odom, Isometry2::identity(), "it starts at its own origin");
    for (v, steer) in [(0.3, 0.4), (-0.2, 0.0), (0.4, -0.9)] {
        w.command(0, synchro(v, steer));
        w.advance(1.5);
        let truth = w.state(0).unwrap().pose;
        let o = w.odometry(0).unwrap();
        let expect = start.inv_mul(&truth);
        assert!(
            (o.odom.translation.vector - expect.translation.vector).norm() < 1e-9,
            "{o:?} vs {expect}"
        );
        assert!(angle_diff(o.odom.rotation.angle(), expect.rotation.angle()).abs() < 1e-12);
        assert_eq!((o.left_counts, o.right_counts), (0, 0));
    }
    // Against a wall the body stops, the odometer counts on: what the wheels turned.
    let mut w = lone(nomad(), 19.0, 10.0, 0.0);
    w.command(0, synchro(0.4, 0.0));
    w.advance(5.0);
    let (x, _, _) = pose_of(&w, 0);
    let o = w.odometry(0).unwrap();
    assert!((x - (20.0 - 0.2286)).abs() < 1e-9, "{x}");
    assert!(o.odom.translation.x > 1.5, "{o:?}");
    assert!(o.bumper, "the bumper is pressed");
}

fn spread(params: RobotParams, n: usize) -> World {
    let robots: Vec<RobotSpec> = (0..n)
        .map(|k| spec(k as u32, 1.0, 1.0 + 2.0 * k as f64, 0.0, params.clone()))
        .collect();
    World::new(5, &field(100.0, 2.0 * n as f64 + 2.0), &robots, HZ)
}

#[test]
fn odometry_noise_is_the_encoder_noise_fraction_of_each_periods_travel() {
    let (n, f) = (400, 0.01);
    let p = RobotParams {
        encoder_noise: f,
        ..free_nomad()
    };
    let mut w = spread(p, n);
    for i in 0..n {
        w.command(i, synchro(0.4, 0.0));
    }
    w.advance(10.0);
    // Each 50 ms period adds N(0, f * 0.02 m) along the heading; the first
    // boundary takes the command, 199 periods rolled, the last still open.
    let sd = f * 0.02 * 199f64.sqrt();
    let (mut sum, mut sum2) = (0.0, 0.0);
    for i in 0..n {
        let truth = w.state(i).unwrap().pose.translation.x - 1.0;
        let o = w.odometry(i).unwrap().odom;
        assert!(
            o.translation.y.abs() < 1e-12,
            "no error across a straight run"
        );
        let e = o.translation.x - truth;
        sum += e;
        sum2 += e * e;
    }
    let mean = sum / n as f64;
    let measured = (sum2 / n as f64 - mean * mean).sqrt();
    assert!(mean.abs() < 4.0 * sd / (n as f64).sqrt(), "mean {mean}");
    assert!((measured / sd - 1.0).abs() < 0.12, "sd {measured} vs {sd}");
    // Repeats bit for bit; a restart's streams draw other noise.
    let again = {
        let mut v = spread(
            RobotParams {
                encoder_noise: f,
                ..free_nomad()
            },
            n,
        );
        for i in 0..n {
            v.command(i, synchro(0.4, 0.0));
        }
        v.advance(10.0);
        v
    };
    for i in 0..n {
        assert_eq!(w.odometry(i), again.odometry(i));
    }
}

#[test]
fn a_restarted_world_carries_a_nomads_odometry_on() {
    let robots = [
        spec(1, 3.0, 4.0, 0.7, nomad()),
        spec(2, 8.0, 4.0, -2.0, nomad()),
    ];
    let f = field(20.0, 20.0);
    let mut a = World::new(1, &f, &robots, HZ);
    a.command(0, synchro(0.3, 0.4));
    a.command(1, synchro(-0.2, -0.3));
    a.advance(2.0);
    let saved = a.snapshot(40);
    let text = serde_json::to_string(&saved).unwrap();
    let saved: swarm::resume::WorldResume = serde_json::from_str(&text).unwrap();
    let mut b = World::resume(1, &f, &robots, HZ, &saved).unwrap();
    for i in 0..2 {
        let (oa, ob) = (a.odometry(i).unwrap().odom, b.odometry(i).unwrap().odom);
        assert!(
            (oa.translation.vector - ob.translation.vector).norm() < 1e-12,
            "{oa} {ob}"
        );
        assert!(angle_diff(oa.rotation.angle(), ob.rotation.angle()).abs() < 1e-12);
        let (sa, sb) = (a.state(i).unwrap(), b.state(i).unwrap());
        assert!(
            (sa.v_m_s - sb.v_m_s).abs() < 1e-9 && (sa.omega_rad_s - sb.omega_rad_s).abs() < 1e-12
        );
    }
    // Both drive on alike (no noise): the resumed odometry goes on in the same
    // frame. (Commanded again: the speed a state carries is the body's, a chord's,
    // not quite the wheels'.)
    for w in [&mut a, &mut b] {
        w.command(0, synchro(0.3, 0.4));
        w.command(1, synchro(-0.2, -0.3));
    }
    a.advance(3.0);
    b.advance(3.0);
    for i in 0..2 {
        let (oa, ob) = (a.odometry(i).unwrap().odom, b.odometry(i).unwrap().odom);
        assert!(
            (oa.translation.vector - ob.translation.vector).norm() < 1e-9,
            "{oa} {ob}"
        );
        let (pa, pb) = (a.state(i).unwrap().pose, b.state(i).unwrap().pose);
        assert!((pa.translation.vector - pb.translation.vector).norm() < 1e-9);
    }
}
