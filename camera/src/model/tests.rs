use super::*;
use crate::rig::tests::{c600, webcam_lens};
use crate::rig::MARKER_PLANE_HEIGHT_M;
use std::f64::consts::PI;

fn robot(id: u32, x: f64, y: f64, heading: f64) -> TrueRobot {
    TrueRobot {
        id,
        pose: Isometry2::new(Vector2::new(x, y), heading),
        speed_m_s: 0.0,
        omega_rad_s: 0.0,
    }
}

/// `a - b` wrapped into `[-pi, pi)`.
fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(2.0 * PI) - PI
}

/// Depth from the optical centre to the marker plane for the C600 at 3 m.
const D: f64 = 3.0 - MARKER_PLANE_HEIGHT_M;

/// A grid of robots over most of the view, headings all round the circle (some beyond pi).
fn grid() -> Vec<TrueRobot> {
    let mut v = Vec::new();
    for i in 0..7 {
        for j in 0..5 {
            let id = (i * 5 + j) as u32;
            let x = -1.4 + 0.45 * i as f64;
            let y = -1.0 + 0.5 * j as f64;
            v.push(robot(id, x, y, -3.0 + 0.37 * id as f64));
        }
    }
    v
}

fn assert_truth(params: &CameraParams, tol_m: f64) {
    let robots = grid();
    let mut cam = CameraModel::new(params, 1);
    let frame = cam.capture(0.0, &robots);
    assert_eq!(frame.out_of_view, 0);
    assert_eq!(frame.dropouts, 0);
    assert_eq!(frame.detections.len(), robots.len());
    for (d, r) in frame.detections.iter().zip(&robots) {
        assert_eq!(d.id, r.id);
        let dp = (d.pose.translation.vector - r.pose.translation.vector).norm();
        let dh = angle_diff(d.pose.rotation.angle(), r.pose.rotation.angle()).abs();
        assert!(dp < tol_m, "robot {}: position off by {dp}", r.id);
        assert!(dh < tol_m, "robot {}: heading off by {dh}", r.id);
        assert_eq!(d.confidence, 1.0);
    }
}

#[test]
fn perfect_camera_returns_the_truth() {
    let mut p = c600();
    p.position = Point2::new(0.1, -0.05);
    assert_truth(&p, 1e-9);
}

#[test]
fn calibrated_distortion_alone_returns_the_truth() {
    let mut p = c600();
    webcam_lens(&mut p);
    assert_truth(&p, 1e-9);
}

/// The frame of a noiseless camera with one robot, or its single detection.
fn detect_one(params: &CameraParams, r: TrueRobot) -> Sighting {
    let frame = CameraModel::new(params, 1).capture(0.0, &[r]);
    assert_eq!(frame.detections.len(), 1, "{frame:?}");
    frame.detections[0]
}

/// The marker's corners on the plane, as world offsets from the nadir.
fn corner_offsets(r: &TrueRobot, size: f64, nadir: Point2<f64>) -> Vec<Vector2<f64>> {
    let h = size / 2.0;
    [(h, h), (h, -h), (-h, -h), (-h, h)]
        .iter()
        .map(|&(a, b)| r.pose * Point2::new(a, b) - nadir)
        .collect()
}

#[test]
fn pitch_skews_positions_by_the_derived_amount() {
    // A pitch theta about y turns the optical axis to -x. The ray to a plane point at
    // offset (X, Y) from the nadir is, in the tilted camera, (cX + sD, -Y, cD - sX); the
    // untilted detector puts the point at D (cX + sD, Y) / (cD - sX), i.e. at
    // x' = D tan(atan(X / D) + theta): near the centre a shift of D tan(theta) in x.
    let theta = 1.0_f64.to_radians();
    let mut p = c600();
    p.tilt_pitch_rad = theta;
    let (s, c) = theta.sin_cos();
    for &(x, y, h) in &[(0.0, 0.0, 0.0), (0.8, 0.3, 1.0), (-1.2, -0.6, -2.5)] {
        let r = robot(0, x, y, h);
        let seen = detect_one(&p, r);
        let mapped: Vec<Vector2<f64>> = corner_offsets(&r, p.marker_size_m, p.position)
            .iter()
            .map(|o| Vector2::new(c * o.x + s * D, o.y) * D / (c * D - s * o.x))
            .collect();
        let expected = mapped.iter().sum::<Vector2<f64>>() / 4.0;
        let got = seen.pose.translation.vector - p.position.coords;
        assert!((got - expected).norm() < 1e-9, "{got:?} vs {expected:?}");
    }
    // Near the centre, the shift is D tan(theta) (51 mm here) to within the marker's
    // second-order perspective term (s/2)^2 tan(theta) / D, about 15 micrometres.
    let seen = detect_one(&p, robot(0, 0.0, 0.0, 0.0));
    let shift = seen.pose.translation.vector;
    assert!((shift.x - D * theta.tan()).abs() < 2e-5, "{shift:?}");
    assert!(shift.y.abs() < 1e-12, "{shift:?}");
    // Further out the skew grows: D (tan(phi + theta) - tan(phi)) > D tan(theta).
    // At x = 1.2 m, sec^2(phi) = 1.17 makes it 17 % larger.
    let out = detect_one(&p, robot(0, 1.2, 0.0, 0.0));
    assert!(out.pose.translation.x - 1.2 > 1.15 * shift.x, "{out:?}");
}

#[test]
fn roll_skews_positions_by_the_derived_amount() {
    // A roll psi about x turns the optical axis to +y. The ray to offset (X, Y) is, in
    // the tilted camera, (X, sD - cY, sY + cD); the detector puts the point at
    // D (X, cY - sD) / (sY + cD): near the centre a shift of -D tan(psi) in y.
    let psi = -0.8_f64.to_radians();
    let mut p = c600();
    p.tilt_roll_rad = psi;
    let (s, c) = psi.sin_cos();
    for &(x, y, h) in &[(0.0, 0.0, 0.4), (1.1, -0.7, 2.0), (-0.5, 0.9, -1.0)] {
        let r = robot(0, x, y, h);
        let seen = detect_one(&p, r);
        let mapped: Vec<Vector2<f64>> = corner_offsets(&r, p.marker_size_m, p.position)
            .iter()
            .map(|o| Vector2::new(o.x, c * o.y - s * D) * D / (s * o.y + c * D))
            .collect();
        let expected = mapped.iter().sum::<Vector2<f64>>() / 4.0;
        let got = seen.pose.translation.vector - p.position.coords;
        assert!((got - expected).norm() < 1e-9, "{got:?} vs {expected:?}");
    }
    let seen = detect_one(&p, robot(0, 0.0, 0.0, 0.0));
    let shift = seen.pose.translation.vector;
    assert!((shift.y + D * psi.tan()).abs() < 2e-5, "{shift:?}");
    assert!(shift.y > 0.04, "negative roll shifts +y: {shift:?}");
}

#[test]
fn pixel_noise_becomes_the_derived_floor_noise() {
    let sigma = 1.5;
    let mut p = c600();
    p.pixel_noise_px = sigma;
    let truth = robot(7, 0.4, -0.3, 0.7);
    let mut cam = CameraModel::new(&p, 99);
    let n = 5000;
    let (mut ex, mut ey, mut eh) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        let f = cam.capture(k as f64 / 30.0, &[truth]);
        let d = f.detections[0];
        ex.push(d.pose.translation.x - 0.4);
        ey.push(d.pose.translation.y + 0.3);
        eh.push(angle_diff(d.pose.rotation.angle(), 0.7));
    }
    let stats = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|e| (e - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, var.sqrt())
    };
    // Untilted and undistorted, a pixel is D / fx metres on the plane; the mean of four
    // corners halves the noise; the Procrustes heading has std sigma_m / (s sqrt 2).
    let sigma_m = sigma * D / 1400.0;
    let expect_pos = sigma_m / 2.0;
    let expect_head = sigma_m / (p.marker_size_m * 2.0_f64.sqrt());
    // Standard error of a sample std is std / sqrt(2n) (1 %); of a mean, std / sqrt(n).
    let se = 1.0 / (2.0 * n as f64).sqrt();
    for (name, v, expect) in [
        ("x", &ex, expect_pos),
        ("y", &ey, expect_pos),
        ("heading", &eh, expect_head),
    ] {
        let (m, sd) = stats(v);
        assert!(
            (sd / expect - 1.0).abs() < 4.0 * se,
            "{name}: std {sd}, expected {expect}"
        );
        assert!(
            m.abs() < 4.0 * expect / (n as f64).sqrt(),
            "{name}: bias {m}"
        );
    }
}

#[test]
fn marker_partly_outside_the_image_is_not_detected() {
    let p = c600();
    // The image's right border is at x = D 800 / 1400 on the plane; the marker's half
    // side is 5 cm.
    let edge = D * 800.0 / 1400.0;
    let mut cam = CameraModel::new(&p, 1);
    let inside = robot(1, edge - 0.06, 0.0, 0.0);
    let straddles = robot(2, edge - 0.04, 0.0, 0.0);
    let centre_out = robot(3, edge + 0.2, 0.0, 0.0);
    let f = cam.capture(0.0, &[inside, straddles, centre_out]);
    assert_eq!(f.detections.len(), 1);
    assert_eq!(f.detections[0].id, 1);
    assert_eq!(f.out_of_view, 2);
    assert_eq!(f.dropouts, 0);
    // Turned 45 degrees the same marker reaches further out (half-diagonal 7.07 cm).
    let turned = robot(4, edge - 0.06, 0.0, PI / 4.0);
    let f = cam.capture(0.1, &[turned]);
    assert_eq!((f.detections.len(), f.out_of_view), (0, 1));
}

#[test]
fn far_markers_do_not_fold_back_into_a_barrel_lens() {
    // r (1 - 0.3 r^2) peaks at r = 1.054 and falls back to 0.49 at r = 1.5: a marker that
    // far out would land inside the image if the polynomial were trusted past its fold.
    let mut p = c600();
    p.k1 = -0.3;
    let far = robot(1, 1.5 * D, 0.0, 0.0);
    let rig = Rig::new(&p).unwrap();
    let naive = rig.intrinsics.to_pixel(
        &crate::lens::Distortion {
            k1: -0.3,
            ..Default::default()
        }
        .distort(&Point2::new(1.5, 0.0)),
    );
    assert!(rig.in_image(&naive), "the test needs a folding point");
    let f = CameraModel::new(&p, 1).capture(0.0, &[far, robot(2, 0.3, 0.2, 1.0)]);
    assert_eq!(f.out_of_view, 1);
    assert_eq!(f.detections.len(), 1);
    assert_eq!(f.detections[0].id, 2);
}

fn moving(id: u32, x: f64, speed: f64, omega: f64) -> TrueRobot {
    TrueRobot {
        speed_m_s: speed,
        omega_rad_s: omega,
        ..robot(id, x, 0.0, 0.0)
    }
}

#[test]
fn dropout_rate_grows_with_speed_and_is_certain_at_the_blur_limit() {
    let mut p = c600();
    p.dropout_base = 0.05;
    p.blur_limit_px = 10.0;
    p.exposure_s = 1.0 / 30.0;
    // blur_px = v * exposure * fx / D: 1 px is v = D / (exposure fx).
    let v_per_px = D / (p.exposure_s * 1400.0);
    let blurs = [0.0, 2.0, 5.0, 8.0, 10.0, 25.0];
    let robots: Vec<TrueRobot> = blurs
        .iter()
        .enumerate()
        .map(|(i, b)| moving(i as u32, -1.2 + 0.45 * i as f64, b * v_per_px, 0.0))
        .collect();
    let mut cam = CameraModel::new(&p, 5);
    let n = 4000;
    let mut seen = vec![0u32; robots.len()];
    let mut dropouts = 0u32;
    for k in 0..n {
        let f = cam.capture(k as f64 / 30.0, &robots);
        dropouts += f.dropouts;
        for d in &f.detections {
            seen[d.id as usize] += 1;
        }
    }
    let mut previous = -1.0;
    let mut missed_total = 0.0;
    for (i, b) in blurs.iter().enumerate() {
        let expected = 0.05 + 0.95 * (b / 10.0_f64).min(1.0);
        let missed = 1.0 - f64::from(seen[i]) / f64::from(n);
        missed_total += missed * f64::from(n);
        let se = (expected * (1.0 - expected) / f64::from(n)).sqrt();
        assert!(
            (missed - expected).abs() <= 4.0 * se,
            "blur {b} px: missed {missed}, expected {expected}"
        );
        assert!(missed > previous || expected == 1.0);
        previous = missed;
        if expected == 1.0 {
            assert_eq!(
                seen[i], 0,
                "blur {b} px at or past the limit is always missed"
            );
        }
    }
    assert_eq!(f64::from(dropouts), missed_total);
}

#[test]
fn turning_blurs_like_the_corners_move() {
    // Spinning at omega smears the corners by omega r exposure (r the half-diagonal):
    // choose omega for exactly the blur limit, and half of it for half the limit.
    let mut p = c600();
    p.blur_limit_px = 6.0;
    p.exposure_s = 0.02;
    let r = p.marker_size_m / 2.0_f64.sqrt();
    let omega_limit = 6.0 * D / (1400.0 * p.exposure_s * r);
    let mut cam = CameraModel::new(&p, 3);
    let robots = [
        moving(0, 0.0, 0.0, omega_limit),
        moving(1, 0.5, 0.0, -0.5 * omega_limit),
    ];
    let n = 2000;
    let mut seen = [0u32; 2];
    for k in 0..n {
        for d in cam.capture(k as f64 * 0.1, &robots).detections {
            seen[d.id as usize] += 1;
        }
    }
    assert_eq!(seen[0], 0);
    let missed = 1.0 - f64::from(seen[1]) / f64::from(n);
    let se = (0.25 / f64::from(n)).sqrt();
    assert!((missed - 0.5).abs() < 4.0 * se, "missed {missed}");
}

#[test]
fn confidence_falls_with_blur_and_with_noise() {
    let mut p = c600();
    p.blur_limit_px = 10.0;
    p.exposure_s = 1.0 / 30.0;
    let v_per_px = D / (p.exposure_s * 1400.0);
    // Find frames where both markers survive; their confidences are (1 - b) exactly.
    let robots = [
        moving(0, 0.0, 0.0, 0.0),
        moving(1, 0.5, 2.0 * v_per_px, 0.0),
        moving(2, -0.5, 6.0 * v_per_px, 0.0),
    ];
    let mut cam = CameraModel::new(&p, 11);
    let mut found = [None; 3];
    for k in 0..200 {
        for d in cam.capture(f64::from(k), &robots).detections {
            found[d.id as usize] = Some(d.confidence);
        }
    }
    let c: Vec<f32> = found.iter().map(|c| c.expect("seen once")).collect();
    assert_eq!(c[0], 1.0);
    assert!((c[1] - 0.8).abs() < 1e-6, "{c:?}");
    assert!((c[2] - 0.4).abs() < 1e-6, "{c:?}");

    // Noise: the marker is s fx / D = 47.8 px across; sigma a quarter of that halves it.
    let side_px = 0.1 * 1400.0 / D;
    let mut p = c600();
    let still = [robot(0, 0.2, 0.1, 0.3)];
    let mut mean_conf = |sigma: f64| {
        p.pixel_noise_px = sigma;
        let mut cam = CameraModel::new(&p, 4);
        let n = 400;
        (0..n)
            .map(|k| f64::from(cam.capture(f64::from(k), &still).detections[0].confidence))
            .sum::<f64>()
            / f64::from(n)
    };
    let (c0, c1, c2) = (mean_conf(0.0), mean_conf(1.0), mean_conf(side_px / 4.0));
    assert_eq!(c0, 1.0);
    assert!(c1 < c0 && c2 < c1, "{c0} {c1} {c2}");
    assert!((c2 - 0.5).abs() < 1e-6, "{c2}");
}

#[test]
fn lights_off_hides_every_marker() {
    let mut p = c600();
    p.lights_off = vec![(1.0, 2.0), (5.0, 4.0)]; // the second is empty (end before start)
    let robots = [
        robot(0, 0.0, 0.0, 0.0),
        robot(1, 0.5, 0.5, 1.0),
        robot(2, 9.0, 0.0, 0.0),
    ];
    let mut cam = CameraModel::new(&p, 1);
    for (t, dark) in [
        (0.5, false),
        (1.0, true),
        (1.5, true),
        (1.999, true),
        (2.0, false),
        (4.5, false),
    ] {
        let f = cam.capture(t, &robots);
        assert_eq!(f.lights_off, dark, "t = {t}");
        assert_eq!(
            f.out_of_view, 1,
            "the far robot is out of view, dark or not"
        );
        if dark {
            assert!(f.detections.is_empty());
            assert_eq!(f.dropouts, 2);
        } else {
            assert_eq!(f.detections.len(), 2);
            assert_eq!(f.dropouts, 0);
        }
    }
}

#[test]
fn delivery_is_exposure_plus_latency() {
    let mut p = c600();
    p.latency_s = 0.125;
    p.exposure_s = 0.01;
    let mut cam = CameraModel::new(&p, 1);
    for t in [0.0, 0.1, 7.3] {
        let f = cam.capture(t, &[robot(0, 0.0, 0.0, 0.0)]);
        assert_eq!(f.exposure_time_s, t);
        assert_eq!(f.deliver_at_s, t + 0.125);
        assert_eq!(f.exposure_s, 0.01);
    }
}

#[test]
fn frames_come_at_the_frame_rate() {
    let p = c600(); // 30 Hz
    let mut cam = CameraModel::new(&p, 1);
    assert_eq!(cam.next_exposure_s(), 0.0);
    for k in 0..3000u32 {
        let t = cam.next_exposure_s();
        assert_eq!(t, f64::from(k) / 30.0, "frame {k}");
        cam.capture(t, &[]);
    }
    // A late caller skips the frames it missed; an early one leaves the due frame due.
    let mut cam = CameraModel::new(&p, 1);
    cam.capture(0.105, &[]);
    assert_eq!(cam.next_exposure_s(), 4.0 / 30.0);
    cam.capture(0.11, &[]);
    assert_eq!(cam.next_exposure_s(), 4.0 / 30.0);
    // Exactly on a frame time (where t * rate may round either way) moves to the next.
    for k in [3u32, 7, 10, 29, 31, 1000] {
        let t = f64::from(k) / 30.0;
        cam.capture(t, &[]);
        assert_eq!(
            cam.next_exposure_s(),
            f64::from(k + 1) / 30.0,
            "after frame {k}"
        );
    }
    // No rate, no frames.
    let mut q = c600();
    q.frame_rate_hz = 0.0;
    assert_eq!(CameraModel::new(&q, 1).next_exposure_s(), f64::INFINITY);
}

fn noisy() -> CameraParams {
    let mut p = c600();
    webcam_lens(&mut p);
    p.tilt_roll_rad = 0.01;
    p.tilt_pitch_rad = -0.015;
    p.pixel_noise_px = 0.7;
    p.dropout_base = 0.1;
    p.blur_limit_px = 8.0;
    p.latency_s = 0.08;
    p.lights_off = vec![(0.5, 0.6)];
    p
}

#[test]
fn the_same_seed_gives_the_same_frames() {
    let p = noisy();
    let robots: Vec<TrueRobot> = grid()
        .into_iter()
        .map(|r| TrueRobot {
            speed_m_s: 0.2,
            omega_rad_s: 0.5,
            ..r
        })
        .collect();
    let run = |seed: u64| {
        let mut cam = CameraModel::new(&p, seed);
        (0..60)
            .map(|_| {
                let t = cam.next_exposure_s();
                cam.capture(t, &robots)
            })
            .collect::<Vec<Frame>>()
    };
    let a = run(8);
    assert_eq!(a, run(8));
    assert_ne!(a, run(9));
    assert!(a.iter().any(|f| f.dropouts > 0) && a.iter().any(|f| f.lights_off));
}

#[test]
fn a_restarted_camera_draws_fresh_noise_and_takes_a_frame_at_once() {
    let p = noisy();
    let robots = grid();
    // Frames from 10.005 s on, as a camera restarted then would take them.
    let run = |restart: u32| {
        let mut cam = CameraModel::restarted(&p, 8, restart);
        assert_eq!(cam.next_exposure_s(), 0.0, "due at once");
        let mut t = 10.005;
        (0..20)
            .map(|_| {
                let f = cam.capture(t, &robots);
                t = cam.next_exposure_s();
                f
            })
            .collect::<Vec<Frame>>()
    };
    let first = run(1);
    assert_eq!(first[0].exposure_time_s, 10.005);
    // then back on the frame grid: 301 / 30 s
    assert_eq!(first[1].exposure_time_s, 301.0 / 30.0);
    assert_eq!(first, run(1), "the same restart: the same frames");
    assert_ne!(first, run(2));
    assert_ne!(first, run(0), "not the run's first noise");
    let fresh = CameraModel::new(&p, 8);
    let zero = CameraModel::restarted(&p, 8, 0);
    assert_eq!(
        fresh.pixels.clone().next_u64(),
        zero.pixels.clone().next_u64()
    );
}

#[test]
fn bad_parameters_and_inputs_do_not_panic() {
    let robots = [robot(0, 0.0, 0.0, 0.0)];
    let mut disabled = c600();
    disabled.enabled = false;
    let mut cam = CameraModel::new(&disabled, 1);
    assert_eq!(cam.next_exposure_s(), f64::INFINITY);
    let f = cam.capture(0.0, &robots);
    assert_eq!((f.detections.len(), f.out_of_view), (0, 1));

    let breakers: [fn(&mut CameraParams); 7] = [
        |p| p.fx_px = 0.0,
        |p| p.fy_px = f64::NAN,
        |p| p.height_m = 0.05, // below the marker plane
        |p| p.width_px = 0,
        |p| p.k2 = f64::INFINITY,
        |p| p.tilt_pitch_rad = f64::NAN,
        |p| p.marker_size_m = -0.1,
    ];
    for (i, b) in breakers.iter().enumerate() {
        let mut p = c600();
        b(&mut p);
        let f = CameraModel::new(&p, 1).capture(0.0, &robots);
        assert_eq!((f.detections.len(), f.out_of_view), (0, 1), "breaker {i}");
    }

    // Odd but usable values are clamped and the camera still works.
    let mut p = c600();
    p.pixel_noise_px = f64::NAN;
    p.dropout_base = -3.0;
    p.blur_limit_px = f64::NAN;
    p.latency_s = -1.0;
    p.exposure_s = f64::NAN;
    p.frame_rate_hz = f64::INFINITY;
    let mut cam = CameraModel::new(&p, 1);
    let f = cam.capture(0.0, &robots);
    assert_eq!(f.detections.len(), 1);
    assert_eq!((f.deliver_at_s, f.exposure_s), (0.0, 0.0));
    assert_eq!(cam.next_exposure_s(), f64::INFINITY);

    // Garbage robots: out of view, or (finite pose, garbage motion) missed.
    let mut cam = CameraModel::new(&c600(), 1);
    let weird = [
        robot(0, f64::NAN, 0.0, 0.0),
        robot(1, 0.0, f64::INFINITY, 0.0),
        TrueRobot {
            speed_m_s: f64::NAN,
            ..robot(2, 0.0, 0.0, 0.0)
        },
    ];
    let f = cam.capture(f64::NAN, &weird);
    assert_eq!(f.out_of_view, 2);
    assert_eq!(f.dropouts, 1);
    assert!(f.detections.is_empty());
    let f = cam.capture(f64::INFINITY, &robots);
    assert_eq!(f.detections.len(), 1);
    assert_eq!(cam.next_exposure_s(), f64::INFINITY);
}

#[test]
fn a_sighting_goes_on_the_wire_as_it_was_seen() {
    let s = Sighting {
        id: 9,
        pose: Isometry2::new(Vector2::new(0.5, -0.25), 3.0),
        confidence: 0.75,
    };
    let d = s.to_wire();
    assert_eq!((d.id, d.confidence), (9, 0.75));
    assert_eq!((d.x_m, d.y_m), (0.5, -0.25));
    assert!((d.heading_rad - 3.0).abs() < 1e-12);
}
