//! The thesis's Driver end to end: the real supervisor starts the driver process
//! with the swarm, the driver publishes the topology's `[[driver]]` schedule on
//! `driver/goal`, and every agent takes each command at its time; `supervisor
//! drive` sends commands to a running swarm. Runs are lockstep and patient: what a
//! test asserts of a run is what that run always does, however loaded the machine.

use e2e::{
    assert_nothing_left, ctl, number as f, patient_topology, run_dir, run_patient, start_file,
    wait_status,
};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(900);
const INCH: f64 = 0.0254;

fn timeline(s: &serde_json::Value) -> Vec<serde_json::Value> {
    s["timeline"]
        .as_array()
        .expect("a timeline in the summary")
        .clone()
}

/// Each agent's log says which command it took, at which simulated time.
fn took(dir: &std::path::Path, robot: u32, what: &str) -> bool {
    let log = std::fs::read_to_string(dir.join("logs").join(format!("agent-{robot}.log")))
        .expect("the agent's log");
    log.lines()
        .any(|l| l.contains("took Driver command") && l.contains(what))
}

/// The driver takes six ideal points from the modified line to a circle at 150 s and
/// back to a line at 300 s: the timeline has both commands at their times, every
/// agent took them, and the line stands again at the end.
#[test]
fn the_driver_takes_a_line_to_a_circle_and_back() {
    let done = run_patient("driver-line", "driver-line-circle.toml", &[], LIMIT);
    let s = done.assert_ended(0, &[]);
    let t = timeline(&s);
    assert_eq!(t.len(), 2, "{s:#}");
    for (e, at, what) in [(&t[0], 150.0, "circle"), (&t[1], 300.0, "line")] {
        assert_eq!(e["source"], "driver", "{e:#}");
        assert_eq!(f(e, "at_s"), at, "{e:#}");
        assert!(e["command"].as_str().unwrap().starts_with(what), "{e:#}");
        let eff = f(e, "took_effect_s");
        assert!(eff >= at && eff < at + 5.0, "{e:#}");
    }
    for id in 1..=6 {
        assert!(took(
            &done.run_dir,
            id,
            "circle (circle-modified, r = 0.711 m) at 150 s"
        ));
        assert!(took(&done.run_dir, id, "line at 300 s"));
        assert!(
            took(&done.run_dir, id, "(step 3000,"),
            "the circle at the step of 150 s"
        );
    }
    let fm = &s["formation"];
    assert!(
        f(fm, "straightness_m") < 2.0 * INCH,
        "the line again: {s:#}"
    );
}

/// The same run to 299 s, the end of the circle: the robots stand on the circle of
/// r = 28 in about their centroid. (Passes once the circle laws are merged: until
/// then a circle law's robot stays where it is.)
#[test]
fn the_driver_s_circle_has_its_radius() {
    let done = run_patient(
        "driver-circle",
        "driver-line-circle.toml",
        &["--duration", "299"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let poses = s["final_poses"].as_array().unwrap();
    let (cx, cy) = poses.iter().fold((0.0, 0.0), |(x, y), p| {
        (x + f(p, "x_m") / 6.0, y + f(p, "y_m") / 6.0)
    });
    for p in poses {
        let r = (f(p, "x_m") - cx).hypot(f(p, "y_m") - cy);
        assert!((r - 28.0 * INCH).abs() < 2.0 * INCH, "r = {r} m: {s:#}");
    }
}

/// Lockstep: the same driven run twice ends in the same world, bit for bit.
#[test]
fn a_driven_lockstep_run_repeats_bit_for_bit() {
    let a = run_patient(
        "driver-rep-a",
        "driver-line-circle.toml",
        &["--duration", "200"],
        LIMIT,
    );
    let b = run_patient(
        "driver-rep-b",
        "driver-line-circle.toml",
        &["--duration", "200"],
        LIMIT,
    );
    let (sa, sb) = (a.assert_ended(0, &[]), b.assert_ended(0, &[]));
    assert_eq!(sa["final_poses"], sb["final_poses"]);
    assert_eq!(sa["contacts"], sb["contacts"]);
}

/// `supervisor drive hold`, then `drive line`, against a running lockstep swarm:
/// both answered, both in the summary's timeline after the driver's schedule.
#[test]
fn drive_hold_then_line_reach_a_running_swarm() {
    let dir = run_dir("driver-live");
    let file = patient_topology(&dir, "driver-line-circle.toml", "");
    let sup = start_file(&dir, &file, &[]);
    wait_status(&dir, LIMIT, "simulated time past 20 s", |s| {
        f(s, "sim_time_s") > 20.0
    });
    for args in [
        &["drive", "hold"][..],
        &["drive", "line", "--law", "line-existing"],
    ] {
        let out = ctl(&dir, args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // A circle below the body size is refused (ideal points have none: any radius
    // is more); an unknown formation is refused with the known ones.
    let out = ctl(&dir, &["drive", "square"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unknown formation") && err.contains("circle"),
        "{err}"
    );
    let out = ctl(&dir, &["drive", "rendezvous"]);
    assert!(!out.status.success(), "rendezvous in a formation run");
    assert!(ctl(&dir, &["shutdown"]).status.success());
    let done = sup.wait(LIMIT);
    assert_nothing_left(&dir);
    let s = done.summary();
    let t = timeline(&s);
    let live: Vec<&serde_json::Value> = t.iter().filter(|e| e["source"] == "supervisor").collect();
    assert_eq!(live.len(), 2, "{s:#}");
    assert!(
        live[0]["command"].as_str().unwrap().starts_with("hold"),
        "{s:#}"
    );
    assert!(
        live[1]["command"]
            .as_str()
            .unwrap()
            .starts_with("line (line-existing)"),
        "{s:#}"
    );
    assert!(live.iter().all(|e| e["took_effect_s"].is_number()), "{s:#}");
    for id in 1..=6 {
        let log = std::fs::read_to_string(dir.join("logs").join(format!("agent-{id}.log")))
            .expect("the agent's log");
        assert!(
            log.contains("took Supervisor command 3: hold at once"),
            "{log}"
        );
        assert!(
            log.contains("took Supervisor command 4: line (line-existing) at once"),
            "{log}"
        );
    }
}

/// `supervisor drive circle` with no swarm running: a clear error, non-zero exit.
#[test]
fn drive_without_a_swarm_is_a_clear_error() {
    let dir = run_dir("driver-none");
    let out = ctl(&dir, &["drive", "circle", "--radius", "28in"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.trim().is_empty() && !err.contains("panicked"), "{err}");
}
