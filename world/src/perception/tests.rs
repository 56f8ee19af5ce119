use super::*;
use crate::tests::{field, spec};
use crate::Command;
use swarm::msg::Header;
use swarm::topology::{RobotParams, RobotSpec, Sensing};

const R: f64 = 9.0 * 0.0254;

fn robots(at: &[(f64, f64, f64)]) -> Vec<RobotSpec> {
    at.iter()
        .enumerate()
        .map(|(k, &(x, y, th))| {
            let p = RobotParams {
                encoder_noise: 0.0,
                ..RobotParams::nomad200()
            };
            spec(k as u32 + 1, x, y, th, p)
        })
        .collect()
}

fn world(at: &[(f64, f64, f64)], kind: SensingKind) -> World {
    let mut w = World::new(3, &field(30.0, 30.0), &robots(at), 500.0);
    let mut s = Sensing::nomad200();
    s.kind = kind;
    s.perfect_range_m = 5.0;
    w.set_sensing(Some(s));
    w
}

fn header(t_ns: u64) -> RangeHeader {
    RangeHeader {
        header: Header::new(0, t_ns, 1),
        ..Default::default()
    }
}

fn sight(id: u32, x: f64, y: f64) -> Sighting {
    Sighting {
        id,
        reserved: 0,
        x_m: x,
        y_m: y,
    }
}

#[test]
fn exact_sightings_match_every_robot_without_error() {
    let at = [
        (5.0, 5.0, 0.7),
        (6.0, 5.5, 0.0),
        (4.0, 7.0, 2.0),
        (8.0, 8.0, 0.0),
    ];
    let mut w = world(&at, SensingKind::Perfect);
    let mut seen = Vec::new();
    for i in 0..at.len() {
        let scan = w.sighted(i, &mut seen).unwrap();
        w.perceived(i, &scan.to_wire(Header::new(0, 0, 0)), &seen);
    }
    for i in 0..at.len() {
        let t = w.perception(i).unwrap();
        assert_eq!((t.scans, t.ghosts, t.missed), (1, 0, 0), "{t:?}");
        assert_eq!(t.sightings, t.matched);
        assert!(t.error_max_m < 1e-12, "{t:?}");
    }
    assert_eq!(
        w.perception(0).unwrap().matched,
        3,
        "all within 5 m of robot 1"
    );
}

#[test]
fn an_error_a_ghost_and_a_miss_are_each_counted() {
    // Robot 1 at the origin of its frame facing +x; robot 2 one metre ahead,
    // robot 3 two metres to its left (within the sonar's reach), robot 4 far off.
    let at = [
        (5.0, 5.0, 0.0),
        (6.0, 5.0, 0.0),
        (5.0, 7.0, 0.0),
        (25.0, 25.0, 0.0),
    ];
    let mut w = world(&at, SensingKind::Ring);
    let sightings = [sight(0, 1.1, 0.0), sight(0, -2.0, -2.0)];
    w.perceived(0, &header(0), &sightings);
    let t = w.perception(0).unwrap();
    assert_eq!(
        (t.scans, t.sightings, t.matched, t.ghosts),
        (1, 2, 1, 1),
        "{t:?}"
    );
    assert_eq!(
        t.missed, 1,
        "robot 3 within range and unmatched; robot 4 out of range"
    );
    assert!((t.error_sum_m - 0.1).abs() < 1e-12 && (t.error_max_m - 0.1).abs() < 1e-12);
    assert!((t.error_sq_sum_m2 - 0.01).abs() < 1e-12);
    // The gate is two body radii: a sighting farther off is a ghost.
    assert!((gate_m(R, R) - 2.0 * R).abs() < 1e-15);
    w.perceived(0, &header(0), &[sight(0, 1.0 + 2.0 * R + 0.01, 0.0)]);
    assert_eq!(w.perception(0).unwrap().ghosts, 2);
}

#[test]
fn a_perception_is_judged_against_the_truth_of_when_it_was_decided() {
    let at = [(5.0, 5.0, 0.0), (7.0, 5.0, 0.0)];
    let mut w = world(&at, SensingKind::Perfect);
    let mut seen = Vec::new();
    let scan = w.sighted(0, &mut seen).unwrap();
    // Robot 2 drives off for four steps before robot 1's perception comes in.
    w.command(
        1,
        Command::Synchro {
            speed_m_s: 0.5,
            steer_rad_s: 0.0,
        },
    );
    for _ in 0..4 {
        w.advance(0.05);
    }
    assert!(w.state(1).unwrap().pose.translation.x > 7.01);
    w.perceived(0, &scan.to_wire(Header::new(0, 0, 0)), &seen);
    let t = w.perception(0).unwrap();
    assert_eq!(t.matched, 1);
    assert!(t.error_max_m < 1e-12, "compared with step 0's truth: {t:?}");
    // Stamped now, the same sighting is off by what robot 2 drove.
    let now = swarm::time::s_to_ns(w.time_s());
    w.remember_now_for_tests();
    w.perceived(0, &header(now), &seen);
    let moved = w.state(1).unwrap().pose.translation.x - 7.0;
    let t = w.perception(0).unwrap();
    assert!((t.error_max_m - moved).abs() < 1e-9, "{t:?} vs {moved}");
}

#[test]
fn perception_totals_survive_a_restart_and_reach_the_report() {
    let at = [(5.0, 5.0, 0.0), (6.0, 5.0, 0.0)];
    let mut w = world(&at, SensingKind::Ring);
    w.perceived(0, &header(0), &[sight(2, 1.05, 0.0), sight(0, -3.0, 0.0)]);
    w.perceived(1, &header(0), &[]);
    // (A state of step 0 has no closest approach yet, which JSON cannot carry.)
    w.advance(0.05);
    let saved = w.snapshot(1);
    let text = serde_json::to_string(&saved).unwrap();
    let saved: swarm::resume::WorldResume = serde_json::from_str(&text).unwrap();
    let mut b = World::resume(3, &field(30.0, 30.0), &robots(&at), 500.0, &saved).unwrap();
    b.set_sensing(w.sensing().copied());
    for i in 0..2 {
        assert_eq!(b.perception(i), w.perception(i));
    }
    let report = crate::outcome::Outcome::default().report(&b);
    let p = report.perception.expect("figures under [sensing]");
    assert_eq!((p.overall.totals.scans, p.overall.totals.ghosts), (2, 1));
    assert_eq!(p.overall.totals.missed, 1, "robot 2 missed robot 1");
    assert!((p.overall.mean_error_m.unwrap() - 0.05).abs() < 1e-12);
    assert_eq!(p.robots.len(), 2);
    // Without sensing, no figures.
    let plain = World::new(3, &field(30.0, 30.0), &robots(&at), 500.0);
    assert!(crate::outcome::Outcome::default()
        .report(&plain)
        .perception
        .is_none());
}
