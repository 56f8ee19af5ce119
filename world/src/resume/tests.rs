//! A world resumed from its own published truth against the world that went on.

use super::*;
use crate::tests::{create, field, ideal, lab_create, spec, wheels, H, HZ};
use std::f64::consts::PI;
use swarm::rng::Stream;
use swarm::topology::RobotParams;

/// A lockstep control period.
const DT: f64 = 0.015;

/// Three robots far from the walls and from each other.
fn team(params: &RobotParams) -> Vec<RobotSpec> {
    vec![
        spec(3, 2.0, 2.0, 0.3, params.clone()),
        spec(7, 6.0, 2.0, 2.0, params.clone()),
        spec(9, 4.0, 7.0, -1.0, params.clone()),
    ]
}

/// Robot `i`'s command at step `k`: arcs that change a little every step,
/// at most 0.3 m/s a wheel (so that no resumed wheel saturates).
fn command_for(i: usize, k: u64) -> Command {
    let base = 0.1 + 0.05 * i as f64;
    let turn = 0.1 * (0.1 * k as f64 + i as f64).sin();
    wheels(base - turn, base + turn)
}

/// Lockstep steps `from..to`: every robot's command, then one period.
fn drive(w: &mut World, from: u64, to: u64) {
    for k in from..to {
        for i in 0..w.len() {
            w.command(i, command_for(i, k));
        }
        w.advance(DT);
    }
}

fn resume(robots: &[RobotSpec], from: &WorldResume) -> Result<World, ResumeError> {
    World::resume(1, &field(10.0, 10.0), robots, HZ, from)
}

fn distance(a: &RobotTruth, b: &RobotTruth) -> f64 {
    (a.x_m - b.x_m).hypot(a.y_m - b.y_m)
}

/// The signed change of a 16-bit count, as an agent reads it.
fn count_delta(a: u32, b: u32) -> i16 {
    (b as u16).wrapping_sub(a as u16) as i16
}

#[test]
fn a_resumed_world_publishes_the_truth_it_resumed_from() {
    for params in [create(), lab_create(), ideal()] {
        let robots = team(&params);
        let mut original = World::new(1, &field(10.0, 10.0), &robots, HZ);
        drive(&mut original, 0, 40);
        let saved = original.snapshot(40);
        let resumed = resume(&robots, &saved).unwrap();
        assert_eq!(resumed.time_s(), original.time_s());
        assert_eq!(resumed.restarts(), 1);
        let again = resumed.snapshot(40);
        assert_eq!(
            again.header,
            WorldStateHeader {
                restarts: 1,
                ..saved.header
            }
        );
        for (a, b) in saved.robots.iter().zip(&again.robots) {
            assert_eq!((a.id, a.bumper), (b.id, b.bumper));
            assert_eq!((a.x_m, a.y_m), (b.x_m, b.y_m), "position exactly");
            // Rounding only: the heading through its sine and cosine, the speed
            // through a displacement over one substep (x ~ 5 m: 1e-15 / 2 ms).
            assert!((a.heading_rad - b.heading_rad).abs() < 1e-15, "{a:?} {b:?}");
            assert!((a.v_m_s - b.v_m_s).abs() < 1e-11, "{a:?} {b:?}");
            assert!((a.omega_rad_s - b.omega_rad_s).abs() < 1e-12, "{a:?} {b:?}");
            assert!(a.v_m_s.abs() > 0.05, "the robots were moving: {a:?}");
            assert_eq!(
                (a.left_counts, a.right_counts),
                (b.left_counts, b.right_counts),
                "counts exactly"
            );
        }
    }
}

#[test]
fn a_noiseless_world_goes_on_as_if_it_had_never_stopped() {
    // With an acceleration limit (the wheels are mid-ramp at the resume) but
    // no noise, slip or radio delay, only the published rounding and the
    // counts' lost fractions set the resumed world apart.
    let params = RobotParams {
        max_wheel_accel_m_s2: 1.0,
        ..create()
    };
    let mut robots = team(&params);
    robots.push(spec(11, 8.0, 8.0, 0.5, ideal()));
    let mut original = World::new(1, &field(10.0, 10.0), &robots, HZ);
    drive(&mut original, 0, 40);
    let mut resumed = resume(&robots, &original.snapshot(40)).unwrap();
    for k in 40..110 {
        drive(&mut original, k, k + 1);
        drive(&mut resumed, k, k + 1);
        for (a, b) in original
            .snapshot(k)
            .robots
            .iter()
            .zip(&resumed.snapshot(k).robots)
        {
            assert!(distance(a, b) < 1e-9, "step {k}: {a:?} {b:?}");
            assert!((a.heading_rad - b.heading_rad).abs() < 1e-9, "step {k}");
            // A count's fraction was lost: at most one count apart.
            assert!(count_delta(a.left_counts, b.left_counts).abs() <= 1);
            assert!(count_delta(a.right_counts, b.right_counts).abs() <= 1);
        }
    }
}

#[test]
fn a_lab_world_goes_on_without_a_jump() {
    // Noise, slip and a lossy jittery radio: the resumed world draws other
    // noise and lost what was in flight, but every robot carries on from
    // where it was at the speed it had.
    let robots = team(&lab_create());
    let mut original = World::new(1, &field(10.0, 10.0), &robots, HZ);
    drive(&mut original, 0, 40);
    let saved = original.snapshot(40);
    let mut resumed = resume(&robots, &saved).unwrap();
    let mut before = saved.robots.clone();
    for _ in 0..(DT / H).round() as usize {
        resumed.advance(H);
        for (i, at_resume) in saved.robots.iter().enumerate() {
            let now = resumed.truth(i).unwrap();
            // At most a substep's travel at the wheels' limit, 0.5 m/s: no jump.
            assert!(distance(&before[i], &now) <= 0.5 * H * (1.0 + 1e-9));
            // and at the speed it had: its wheels did not start from rest
            // (a lab Create takes 0.1 s to reach 0.1 m/s from rest)
            assert!(
                (now.v_m_s - at_resume.v_m_s).abs() < 0.05,
                "{now:?} against {at_resume:?}"
            );
            before[i] = now;
        }
    }
    for (at_resume, now) in saved.robots.iter().zip(&before) {
        // an agent dead-reckoning across the resume: the counts went on from
        // the published ones by about what the wheels rolled (the slip makes
        // the counts overstate the travel, and the noise is 2% of it)
        let rolled = distance(at_resume, now);
        let counts = f64::from(count_delta(at_resume.left_counts, now.left_counts))
            + f64::from(count_delta(at_resume.right_counts, now.right_counts));
        let per_m = 508.8 / (PI * 0.072);
        let counted = 0.5 * counts / per_m;
        assert!(
            (counted - rolled).abs() < 0.1 * rolled + 2.0 / per_m,
            "counted {counted} m, rolled {rolled} m"
        );
    }
}

#[test]
fn a_touch_in_progress_is_not_counted_again() {
    // A head-on pair pushing against each other and a robot pushing into the
    // +x wall, all for a while: resumed, they go on touching, and count no
    // new touch.
    let robots = [
        spec(1, 2.0, 5.0, 0.0, create()),
        spec(2, 3.0, 5.0, PI, create()),
        spec(3, 9.0, 2.0, 0.0, create()),
    ];
    let mut original = World::new(1, &field(10.0, 10.0), &robots, HZ);
    for i in 0..3 {
        original.command(i, wheels(0.3, 0.3));
    }
    original.advance(3.0);
    let saved = original.snapshot(200);
    assert_eq!(saved.header.contacts, 2, "one pair, one wall");
    assert!(saved.robots.iter().all(|r| r.bumper == 1));
    let mut resumed = resume(&robots, &saved).unwrap();
    assert_eq!(resumed.touches.pairs, 1, "the pair touches at once");
    assert_eq!(resumed.touches.wall_touches, 1, "and the wall");
    for w in [&mut original, &mut resumed] {
        for i in 0..3 {
            w.command(i, wheels(0.3, 0.3));
        }
        w.advance(1.0);
        assert_eq!(w.contacts(), 2, "no touch begun in the second after");
        assert_eq!(w.last_step().touching_pairs, 1);
        assert_eq!(w.last_step().wall_touches, 1);
    }
    // and a touch that does begin after the resume counts: the pair backs
    // off and meets again
    for v in [-0.3, 0.3] {
        resumed.command(0, wheels(v, v));
        resumed.command(1, wheels(v, v));
        resumed.advance(0.5);
    }
    assert_eq!(resumed.contacts(), 3);
}

#[test]
fn command_period_boundaries_resume_where_they_were() {
    // Periods that are and are not multiples of the substep, and none.
    let periods = [0.015, 0.007, 0.0];
    let robots: Vec<RobotSpec> = periods
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let params = RobotParams {
                command_period_s: p,
                ..create()
            };
            spec(i as u32, 1.0 + 2.0 * i as f64, 5.0, 0.0, params)
        })
        .collect();
    for hz in [HZ, 1000.0, 777.0] {
        let mut original = World::new(1, &field(10.0, 10.0), &robots, hz);
        for n in 0..120u64 {
            let saved = original.snapshot(n);
            let resumed = World::resume(1, &field(10.0, 10.0), &robots, hz, &saved).unwrap();
            assert_eq!(resumed.steps, n);
            assert_eq!(
                resumed.next_boundary, original.next_boundary,
                "{hz} Hz, after {n} substeps"
            );
            original.advance(1.0 / hz);
        }
    }
}

#[test]
fn a_resumed_world_draws_fresh_noise_the_same_every_time() {
    let robots = team(&lab_create());
    let mut original = World::new(1, &field(10.0, 10.0), &robots, HZ);
    drive(&mut original, 0, 40);
    let saved = original.snapshot(40);
    let run = |from: &WorldResume| {
        let mut w = resume(&robots, from).unwrap();
        drive(&mut w, 40, 80);
        w.snapshot(80).robots
    };
    assert_eq!(run(&saved), run(&saved), "same restart: bit for bit");
    let later = WorldResume {
        header: WorldStateHeader {
            restarts: 1,
            ..saved.header
        },
        ..saved.clone()
    };
    assert_ne!(run(&saved), run(&later), "another restart: other noise");
    // and not the run's first noise again
    let first = World::new(1, &field(10.0, 10.0), &robots, HZ);
    let resumed = resume(&robots, &saved).unwrap();
    for (i, robot) in robots.iter().enumerate() {
        for (a, b) in [
            (&first.encoder_rng[i], &resumed.encoder_rng[i]),
            (&first.slip_rng[i], &resumed.slip_rng[i]),
        ] {
            assert_ne!(a.clone().next_u64(), b.clone().next_u64());
        }
        let id = robot.id;
        let mut keyed = Stream::new(1, "world", &format!("encoder/{id}/restart-1"));
        assert_eq!(
            resumed.encoder_rng[i].clone().next_u64(),
            keyed.next_u64(),
            "keyed by the restart"
        );
    }
}

#[test]
fn a_state_that_does_not_fit_the_topology_is_a_clear_error() {
    let robots = team(&create());
    let mut w = World::new(1, &field(10.0, 10.0), &robots, HZ);
    drive(&mut w, 0, 5);
    let saved = w.snapshot(5);
    let edited = |edit: &dyn Fn(&mut Vec<RobotTruth>)| {
        let mut s = saved.clone();
        edit(&mut s.robots);
        resume(&robots, &s).err()
    };
    let cases: Vec<(Option<ResumeError>, &str)> = vec![
        (
            edited(&|r| r.push(RobotTruth { id: 99, ..r[0] })),
            "robot 99 is in the resumed state but not in the topology",
        ),
        (
            edited(&|r| {
                r.remove(1);
            }),
            "robot 7 of the topology is missing from the resumed state",
        ),
        (
            edited(&|r| r.push(r[0])),
            "robot 3 is in the resumed state twice",
        ),
        (
            edited(&|r| r[2].x_m = f64::NAN),
            "robot 9: x_m is not a finite number",
        ),
        (
            edited(&|r| r[0].omega_rad_s = f64::INFINITY),
            "robot 3: omega_rad_s is not a finite number",
        ),
        (
            edited(&|r| r[1].right_counts = 65_536),
            "robot 7: encoder count 65536 does not fit 16 bits",
        ),
    ];
    for (error, message) in cases {
        assert_eq!(error.expect("refused").to_string(), message);
    }
}

#[test]
fn counters_that_cannot_be_are_clamped() {
    let robots = team(&create());
    let w = World::new(1, &field(10.0, 10.0), &robots, HZ);
    let mut saved = w.snapshot(0);
    saved.header.min_separation_m = f64::NAN;
    saved.header.max_overlap_m = -1.0;
    saved.header.header.sim_time_ns = u64::MAX;
    saved.header.restarts = u32::MAX;
    let mut resumed = resume(&robots, &saved).unwrap();
    assert_eq!(resumed.min_separation_m(), f64::INFINITY);
    assert_eq!(resumed.max_overlap_m(), 0.0);
    assert_eq!(resumed.restarts(), u32::MAX);
    resumed.advance(DT);
    assert!(resumed.min_separation_m() > 3.0, "measured afresh");
}

#[test]
fn an_ideal_robot_resumes_its_unicycle_motion() {
    let robots = [spec(4, 5.0, 5.0, 0.2, ideal())];
    let mut original = World::new(1, &field(10.0, 10.0), &robots, HZ);
    original.command(0, wheels(0.2, 0.3));
    original.advance(1.0);
    let mut resumed = resume(&robots, &original.snapshot(0)).unwrap();
    // no command since: it holds its wheels, as the original does
    original.advance(1.0);
    resumed.advance(1.0);
    let (a, b) = (original.truth(0).unwrap(), resumed.truth(0).unwrap());
    assert!(distance(&a, &b) < 1e-12, "{a:?} {b:?}");
    assert!((a.heading_rad - b.heading_rad).abs() < 1e-12);
}
