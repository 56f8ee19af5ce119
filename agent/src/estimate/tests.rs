use super::*;
use std::f64::consts::PI;
use swarm::topology::{RadioParams, RobotKind};

fn create() -> RobotParams {
    RobotParams {
        steer: Default::default(),
        kind: RobotKind::Create,
        body_radius_m: 0.17,
        wheel_base_m: 0.26,
        max_wheel_speed_m_s: 0.5,
        max_wheel_accel_m_s2: 1.0,
        command_period_s: 0.015,
        counts_per_rev: 508.8,
        wheel_diameter_m: 0.072,
        encoder_noise: 0.01,
        wheel_slip: 0.0,
        bump_ignore_s: 0.0,
        radio: RadioParams {
            delay_s: 0.0,
            jitter_s: 0.0,
            loss: 0.0,
        },
    }
}

fn per_count() -> f64 {
    PI * 0.072 / 508.8
}

fn counts(t: f64, left: u16, right: u16) -> OdometryReading {
    OdometryReading {
        t_s: t,
        left_counts: left,
        right_counts: right,
        bumper: false,
        exact_pose: None,
    }
}

fn exact(t: f64, pose: Isometry2<f64>) -> OdometryReading {
    OdometryReading {
        exact_pose: Some(pose),
        ..counts(t, 0, 0)
    }
}

fn seen(t: f64, pose: Isometry2<f64>) -> Fix {
    Fix {
        exposure_s: t,
        pose,
        confidence: 1.0,
    }
}

fn pose(x: f64, y: f64, heading: f64) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(x, y), heading)
}

/// Distance in position plus in heading.
fn error(a: &Isometry2<f64>, b: &Isometry2<f64>) -> f64 {
    (a.translation.vector - b.translation.vector).norm()
        + (a.rotation.inverse() * b.rotation).angle().abs()
}

#[test]
fn count_delta_crosses_the_wrap_both_ways() {
    assert_eq!(count_delta(65530, 4), 10);
    assert_eq!(count_delta(3, 65533), -6);
    assert_eq!(count_delta(100, 100), 0);
    assert_eq!(count_delta(0, 32767), 32767);
}

#[test]
fn wrap_around_gives_the_right_distance() {
    let mut e = Estimator::new(&create(), Some(Isometry2::identity()));
    e.odometry(&counts(0.0, 65530, 65530)).unwrap();
    e.odometry(&counts(0.1, 4, 4)).unwrap();
    let x = e.pose().unwrap().translation.x;
    assert!((x - 10.0 * per_count()).abs() < 1e-12, "{x}");
    // And back across it.
    e.odometry(&counts(0.2, 65533, 65533)).unwrap();
    let x = e.pose().unwrap().translation.x;
    assert!((x - 3.0 * per_count()).abs() < 1e-12, "{x}");
}

#[test]
fn straight_dead_reckoning_follows_the_heading() {
    let start = pose(1.0, 2.0, PI / 4.0);
    let mut e = Estimator::new(&create(), Some(start));
    e.odometry(&counts(0.0, 1000, 1000)).unwrap();
    for k in 1..=100u16 {
        e.odometry(&counts(f64::from(k) * 0.015, 1000 + 20 * k, 1000 + 20 * k))
            .unwrap();
    }
    let d = 2000.0 * per_count();
    let expected = pose(1.0 + d / 2f64.sqrt(), 2.0 + d / 2f64.sqrt(), PI / 4.0);
    assert!(error(&e.pose().unwrap(), &expected) < 1e-12);
}

#[test]
fn arc_dead_reckoning_follows_the_circle() {
    let mut e = Estimator::new(&create(), Some(Isometry2::identity()));
    e.odometry(&counts(0.0, 0, 0)).unwrap();
    // 150 steps of (10, 14) counts: constant curvature, so composing the
    // steps must land on the closed-form circle.
    let steps = 150u16;
    for k in 1..=steps {
        e.odometry(&counts(f64::from(k) * 0.015, 10 * k, 14 * k))
            .unwrap();
    }
    let (l, r) = (1500.0 * per_count(), 2100.0 * per_count());
    let b = 0.26;
    let turn = (r - l) / b;
    let radius = b / 2.0 * (l + r) / (r - l);
    let expected = pose(radius * turn.sin(), radius * (1.0 - turn.cos()), turn);
    let got = e.pose().unwrap();
    assert!(error(&got, &expected) < 1e-12, "{got} vs {expected}");
    // A single arc of the same wheel travel lands on the same pose.
    assert!(error(&arc(l, r, b), &expected) < 1e-12);
}

#[test]
fn turning_in_place() {
    let mut e = Estimator::new(&create(), Some(Isometry2::identity()));
    e.odometry(&counts(0.0, 0, 0)).unwrap();
    e.odometry(&counts(0.1, 65436, 100)).unwrap(); // left -100, right +100
    let p = e.pose().unwrap();
    assert!(p.translation.vector.norm() < 1e-15);
    assert!((p.rotation.angle() - 200.0 * per_count() / 0.26).abs() < 1e-12);
}

/// A unicycle truth: 0.3 m/s turning 0.5 rad/s, from (0.5, -0.2, 1.0).
fn truth(t: f64) -> Isometry2<f64> {
    let (s, turn) = (0.3 * t, 0.5 * t);
    if turn == 0.0 {
        return pose(0.5, -0.2, 1.0);
    }
    let radius = s / turn;
    pose(0.5, -0.2, 1.0) * pose(radius * turn.sin(), radius * (1.0 - turn.cos()), turn)
}
#[test]
fn late_fix_replaces_a_wrong_prior_and_replays_since_exposure() {
    // The exact odometer lives in its own frame.
    let odometer_frame = pose(-3.0, 7.0, 2.0);
    let wrong = pose(1.5, 1.0, -0.5);
    let mut e = Estimator::new(&create(), Some(wrong));
    let t = |k: u32| f64::from(k) * 0.015;
    for k in 0..=66 {
        e.odometry(&exact(t(k), odometer_frame * truth(t(k))))
            .unwrap();
    }
    let now = t(66);
    assert!(error(&e.pose().unwrap(), &truth(now)) > 0.5);
    // Exposed at step 60 (0.09 s ago), delivered now; the camera is perfect.
    let fusion = e.fix(&seen(t(60), truth(t(60)))).unwrap();
    assert_eq!(fusion, Fusion::Replaced);
    assert!(error(&e.pose().unwrap(), &truth(now)) < 1e-9);
    // And further odometry keeps it exact.
    for k in 67..=100 {
        e.odometry(&exact(t(k), odometer_frame * truth(t(k))))
            .unwrap();
    }
    assert!(error(&e.pose().unwrap(), &truth(t(100))) < 1e-9);
}

#[test]
fn exposure_between_readings_is_interpolated() {
    // Straight at 0.4 m/s along heading 0.3: interpolation is exact on a line.
    let line = |t: f64| pose(0.4 * t * 0.3f64.cos(), 0.4 * t * 0.3f64.sin(), 0.3);
    let mut e = Estimator::new(&create(), None);
    for k in 0..=40 {
        e.odometry(&exact(f64::from(k) * 0.015, line(f64::from(k) * 0.015)))
            .unwrap();
    }
    assert_eq!(e.pose(), None);
    let t_e = 0.5 - 0.1 - 0.004; // between two readings
    e.fix(&seen(t_e, line(t_e))).unwrap();
    assert!(error(&e.pose().unwrap(), &line(0.6)) < 1e-12);
}

#[test]
fn perfect_fixes_keep_a_perfect_estimate() {
    let mut e = Estimator::new(&create(), None);
    let t = |k: u32| f64::from(k) * 0.01;
    for k in 0..=300 {
        e.odometry(&exact(t(k), truth(t(k)))).unwrap();
        if k >= 10 && k % 3 == 0 {
            e.fix(&seen(t(k - 10), truth(t(k - 10)))).unwrap();
        }
    }
    assert!(error(&e.pose().unwrap(), &truth(t(300))) < 1e-9);
}

/// Straight along +x at 0.3 m/s; the counts read `scale` times the true travel.
fn drive_straight(e: &mut Estimator, from: u32, to: u32, scale: f64) {
    for k in from..=to {
        let t = f64::from(k) * 0.015;
        let c = (0.3 * t * scale / per_count()).round() as i64;
        let c = c.rem_euclid(65536) as u16;
        e.odometry(&counts(t, c, c)).unwrap();
    }
}

fn straight(t: f64) -> Isometry2<f64> {
    pose(0.3 * t, 0.0, 0.0)
}

#[test]
fn late_fix_corrects_a_drifted_estimate() {
    let mut e = Estimator::new(&create(), None);
    drive_straight(&mut e, 0, 10, 1.05);
    assert_eq!(e.fix(&seen(0.0, straight(0.0))), Ok(Fusion::Replaced));
    // Three seconds out of view: 5% too far.
    drive_straight(&mut e, 11, 207, 1.05);
    let now = 207.0 * 0.015;
    let t_e = 200.0 * 0.015;
    let x_then = e
        .odometry_at(t_e)
        .map(|s| e.correction.unwrap() * s.odom)
        .unwrap();
    let err_then = x_then.translation.x - straight(t_e).translation.x;
    assert!(err_then > 0.04, "{err_then}");
    let replay = e.pose().unwrap().translation.x - x_then.translation.x;
    let before = e.uncertainty().unwrap();
    let Ok(Fusion::Blended {
        position_gain: k, ..
    }) = e.fix(&seen(t_e, straight(t_e)))
    else {
        panic!("not blended");
    };
    assert!(k > 0.5 && k < 1.0, "{k}");
    // At the exposure the error shrank by (1 - K); the odometry since is replayed on top.
    let x = e.pose().unwrap().translation.x;
    let expected = straight(t_e).translation.x + (1.0 - k) * err_then + replay;
    assert!((x - expected).abs() < 1e-12, "{x} vs {expected}");
    assert!((x - straight(now).translation.x).abs() < 0.5 * err_then);
    assert!(e.uncertainty().unwrap().position_m < before.position_m);
}

#[test]
fn gain_grows_with_time_alone_and_with_confidence() {
    let gain_after = |steps: u32, confidence: f64| {
        let mut e = Estimator::new(&create(), None);
        drive_straight(&mut e, 0, 1, 1.0);
        e.fix(&seen(0.0, straight(0.0))).unwrap();
        drive_straight(&mut e, 2, steps, 1.0);
        let t_e = f64::from(steps) * 0.015;
        match e.fix(&Fix {
            confidence,
            ..seen(t_e, straight(t_e))
        }) {
            Ok(Fusion::Blended {
                position_gain,
                heading_gain,
            }) => (position_gain, heading_gain),
            other => panic!("{other:?}"),
        }
    };
    let (short, short_h) = gain_after(10, 1.0);
    let (long, long_h) = gain_after(200, 1.0);
    let (unsure, unsure_h) = gain_after(200, 0.2);
    assert!(0.0 < short && short < long && long < 1.0, "{short} {long}");
    assert!(0.0 < short_h && short_h < long_h && long_h < 1.0);
    assert!(unsure < long && unsure_h < long_h, "{unsure} {long}");
}

#[test]
fn heading_is_blended_on_the_circle() {
    let mut e = Estimator::new(&create(), None);
    e.odometry(&exact(0.0, Isometry2::identity())).unwrap();
    let a = 179f64.to_radians();
    e.fix(&seen(0.0, pose(0.0, 0.0, a))).unwrap();
    for k in 1..=100 {
        e.odometry(&exact(f64::from(k) * 0.015, Isometry2::identity()))
            .unwrap();
    }
    let Ok(Fusion::Blended {
        heading_gain: k, ..
    }) = e.fix(&seen(1.0, pose(0.0, 0.0, -a)))
    else {
        panic!("not blended");
    };
    assert!(k > 0.0);
    // From 179 degrees the short way to -179 is +2 degrees, through 180.
    let turned = (UnitComplex::new(a).inverse() * e.pose().unwrap().rotation).angle();
    assert!((turned - k * 2f64.to_radians()).abs() < 1e-12, "{turned}");
}

#[test]
fn out_of_view_it_coasts_on_odometry() {
    let mut e = Estimator::new(&create(), None);
    let t = |k: u32| f64::from(k) * 0.015;
    e.odometry(&exact(0.0, truth(0.0))).unwrap();
    e.fix(&seen(0.0, truth(0.0))).unwrap();
    let mut last = e.uncertainty().unwrap();
    for k in 1..=400 {
        e.odometry(&exact(t(k), truth(t(k)))).unwrap();
        let u = e.uncertainty().unwrap();
        assert!(u.position_m > last.position_m && u.heading_rad > last.heading_rad);
        last = u;
    }
    assert!(error(&e.pose().unwrap(), &truth(t(400))) < 1e-9);
    assert_eq!(e.time_s(), Some(t(400)));
}

#[test]
fn without_prior_or_fix_there_is_no_pose() {
    let mut e = Estimator::new(&create(), None);
    assert_eq!(e.pose(), None);
    assert_eq!(e.uncertainty(), None);
    drive_straight(&mut e, 0, 50, 1.0);
    assert_eq!(e.pose(), None);
    // The motion before the first fix is not lost either: the fix
    // at 0 is replayed to now.
    e.fix(&seen(0.0, straight(0.0))).unwrap();
    let x = e.pose().unwrap().translation.x;
    assert!((x - straight(50.0 * 0.015).translation.x).abs() < per_count());
}

#[test]
fn a_fix_older_than_the_history() {
    let mut e = Estimator::new(&create(), None);
    // 3 s of odometry: the history reaches back HISTORY_S.
    drive_straight(&mut e, 0, 200, 1.0);
    // The first fix ever is too old: used at the oldest reading kept.
    let oldest = e.history[0].t_s;
    assert!(oldest > 0.5 && oldest <= 3.0 - HISTORY_S);
    assert_eq!(e.fix(&seen(0.1, straight(0.1))), Ok(Fusion::Replaced));
    let shortfall = straight(oldest).translation.x - straight(0.1).translation.x;
    let x = e.pose().unwrap().translation.x;
    assert!((x - (straight(3.0).translation.x - shortfall)).abs() < per_count());
    // With an estimate running, a stale one is refused and changes nothing.
    e.fix(&seen(2.9, straight(2.9))).unwrap();
    drive_straight(&mut e, 201, 400, 1.0);
    let before = e.pose();
    assert_eq!(
        e.fix(&seen(3.0, pose(9.0, 9.0, 1.0))),
        Err(FixError::OlderThanHistory)
    );
    assert_eq!(e.pose(), before);
}

#[test]
fn bad_fixes_are_refused() {
    let mut e = Estimator::new(&create(), None);
    drive_straight(&mut e, 0, 100, 1.0);
    let d = seen(1.0, straight(1.0));
    let nan = Fix {
        pose: pose(f64::NAN, 0.0, 0.0),
        ..d
    };
    assert_eq!(e.fix(&nan), Err(FixError::NotFinite));
    let late = Fix {
        exposure_s: f64::INFINITY,
        ..d
    };
    assert_eq!(e.fix(&late), Err(FixError::NotFinite));
    for c in [0.0, -1.0, f64::NAN] {
        let unsure = Fix { confidence: c, ..d };
        assert_eq!(e.fix(&unsure), Err(FixError::NoConfidence));
    }
    assert_eq!(e.pose(), None);
    e.fix(&d).unwrap();
    let before = e.pose();
    assert_eq!(e.fix(&seen(0.9, straight(0.9))), Err(FixError::OutOfOrder));
    assert_eq!(e.pose(), before);
}

#[test]
fn bad_odometry_is_refused() {
    let mut e = Estimator::new(&create(), Some(Isometry2::identity()));
    e.odometry(&counts(1.0, 0, 0)).unwrap();
    assert_eq!(
        e.odometry(&counts(0.5, 100, 100)),
        Err(OdometryError::TimeWentBack)
    );
    assert_eq!(
        e.odometry(&counts(f64::NAN, 100, 100)),
        Err(OdometryError::NotFinite)
    );
    let bad = exact(2.0, pose(f64::INFINITY, 0.0, 0.0));
    assert_eq!(e.odometry(&bad), Err(OdometryError::NotFinite));
    assert_eq!(e.pose(), Some(Isometry2::identity()));
    // The baseline is still the reading at 1.0.
    e.odometry(&counts(2.0, 10, 10)).unwrap();
    assert!((e.pose().unwrap().translation.x - 10.0 * per_count()).abs() < 1e-12);
}

#[test]
fn bumper_makes_the_drift_grow_faster() {
    let run = |bumper: bool| {
        let mut e = Estimator::new(&create(), Some(Isometry2::identity()));
        for k in 0..=100u16 {
            e.odometry(&OdometryReading {
                bumper,
                ..counts(f64::from(k) * 0.015, 10 * k, 10 * k)
            })
            .unwrap();
        }
        assert_eq!(e.bumper(), bumper);
        e.uncertainty().unwrap().position_m
    };
    assert!(run(true) > run(false));
}

#[test]
fn unusable_encoder_parameters_ignore_the_counts() {
    let mut p = create();
    p.counts_per_rev = 0.0;
    let mut e = Estimator::new(&p, Some(Isometry2::identity()));
    e.odometry(&counts(0.0, 0, 0)).unwrap();
    e.odometry(&counts(0.1, 100, 200)).unwrap();
    assert_eq!(e.pose(), Some(Isometry2::identity()));
    // Exact odometer poses still move it.
    e.odometry(&exact(0.2, pose(0.0, 0.0, 0.0))).unwrap();
    e.odometry(&exact(0.3, pose(0.1, 0.0, 0.0))).unwrap();
    assert!((e.pose().unwrap().translation.x - 0.1).abs() < 1e-15);
}
