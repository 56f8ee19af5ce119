//! The thesis's Driver end to end: the real supervisor starts the driver process
//! with the swarm, the driver publishes the topology's `[[driver]]` schedule on
//! `driver/goal`, and every agent takes each command at its time; `supervisor
//! drive` sends commands to a running swarm. Runs are lockstep and patient: what a
//! test asserts of a run is what that run always does, however loaded the machine.

use e2e::{
    assert_nothing_left, ctl, is_back, kill, number as f, patient_topology, pid_of, run_dir,
    run_patient, start_file, status, wait_status, wait_until,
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

/// The driver takes six Nomads from the modified line to a circle at 200 s and
/// back to a line at 500 s: the timeline has both commands at their times, every
/// agent took them, and the line stands again at the end.
#[test]
fn the_driver_takes_a_line_to_a_circle_and_back() {
    let done = run_patient("driver-line", "driver-line-circle.toml", &[], LIMIT);
    let s = done.assert_ended(0, &[]);
    let t = timeline(&s);
    assert_eq!(t.len(), 2, "{s:#}");
    for (e, at, what) in [(&t[0], 200.0, "circle"), (&t[1], 500.0, "line")] {
        assert_eq!(e["source"], "driver", "{e:#}");
        assert_eq!(f(e, "at_s"), at, "{e:#}");
        assert!(e["command"].as_str().unwrap().starts_with(what), "{e:#}");
        // The first state the supervisor sampled at or after the time: within one
        // sampling gap of it, however loaded the machine.
        let eff = f(e, "took_effect_s");
        let gap = f(&s["formation"], "largest_sample_gap_s");
        assert!(eff >= at && eff <= at + gap + 1e-9, "{e:#}, gap {gap} s");
    }
    for id in 1..=6 {
        assert!(took(
            &done.run_dir,
            id,
            "circle (circle-modified, r = 0.711 m) at 200 s"
        ));
        assert!(took(
            &done.run_dir,
            id,
            "line (line-modified) at 500 s (step 10000,"
        ));
        assert!(
            took(&done.run_dir, id, "(step 4000,"),
            "the circle at the step of 200 s"
        );
    }
    let fm = &s["formation"];
    assert!(
        f(fm, "straightness_m") < 2.0 * INCH,
        "the line again: {s:#}"
    );
}

/// The same run to just before the circle: the modified line stands (the world's
/// figures of its last state).
#[test]
fn the_line_stands_before_the_driver_s_circle() {
    let done = run_patient(
        "driver-before",
        "driver-line-circle.toml",
        &["--duration", "199"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    assert!(f(&s["formation"], "straightness_m") < 2.0 * INCH, "{s:#}");
    // Nothing taken yet: the first command is due at 200 s.
    let t = timeline(&s);
    assert!(t.iter().all(|e| e["took_effect_s"].is_null()), "{s:#}");
}

/// The same run to 499 s, the end of the circle: the robots stand on a circle about
/// the 28 in asked, in one group, and the figures judge the circle from the command.
#[test]
fn the_driver_s_circle_has_its_radius() {
    let done = run_patient(
        "driver-circle",
        "driver-line-circle.toml",
        &["--duration", "499"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let c = &s["formation"];
    assert!(f(c, "shape_since_s") >= 200.0, "{s:#}");
    assert_eq!(c["groups"], 1, "{s:#}");
    let ratio = f(c, "radius_ratio");
    assert!(ratio > 0.75 && ratio < 1.25, "{s:#}");
    // Round to within a sixth of its radius (the Nomads' circle from a line, 300 s
    // after the command).
    assert!(f(c, "radial_rms_ratio") < 0.16, "{s:#}");
    assert_eq!(s["contacts"], 0, "{s:#}");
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
    e2e::wait_running(&sup);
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
    // A circle below the Nomads' 9 in body is refused, and so is an unknown
    // formation (with the known ones).
    let out = ctl(&dir, &["drive", "circle", "--radius", "5in"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("must be more than the robots' body radius"),
        "{err}"
    );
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
    // And in the recording: each command a line of the Foxglove log, as the
    // independent reader finds it.
    let lines = dir.join("views.jsonl");
    e2e::mcap_py::read_with(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        &dir.join("recording.mcap"),
        Some(&lines),
    );
    let logged: Vec<String> = std::fs::read_to_string(&lines)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["schema"] == "foxglove.Log")
        .filter_map(|v| v["message"]["message"].as_str().map(String::from))
        .collect();
    for text in [
        "supervisor command 3: hold at once",
        "supervisor command 4: line (line-existing) at once",
    ] {
        assert!(
            logged.iter().any(|l| l.contains(text)),
            "{text} not in the recorded log: {logged:#?}"
        );
    }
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
    assert!(
        err.contains("is not a run directory") && !err.contains("panicked"),
        "{err}"
    );
}

/// A killed agent learns the commands again from the channel's history and takes
/// those due, in order; a killed driver publishes the same schedule again and no
/// agent takes a command twice.
#[test]
fn a_restarted_agent_learns_the_schedule_again_and_a_restarted_driver_changes_nothing() {
    let dir = run_dir("driver-restart");
    let file = patient_topology(&dir, "driver-line-circle.toml", "");
    let sup = start_file(&dir, &file, &[]);
    e2e::wait_running(&sup);
    // Past the circle's time (200 s), so that every agent took it before the kill.
    wait_status(&dir, LIMIT, "past the circle's time", |s| {
        f(s, "sim_time_s") >= 250.0
    });
    for name in ["agent-3", "driver"] {
        let before = pid_of(&status(&dir), name);
        kill(before, libc::SIGKILL);
        wait_until(Duration::from_secs(120), "back", || {
            is_back(&status(&dir), name, Some(before))
        });
    }
    let done = sup.wait(LIMIT);
    assert_nothing_left(&dir);
    let s = done.assert_ended(0, &[]);
    let log = |id: u32| {
        std::fs::read_to_string(dir.join("logs").join(format!("agent-{id}.log"))).unwrap()
    };
    let count = |text: &str, what: &str| text.matches(what).count();
    // Robot 3: the circle in its first life, again in its second; the line once.
    assert_eq!(
        count(&log(3), "took Driver command 1: circle"),
        2,
        "{}",
        log(3)
    );
    assert_eq!(
        count(&log(3), "took Driver command 2: line"),
        1,
        "{}",
        log(3)
    );
    for id in [1, 2, 4, 5, 6] {
        assert_eq!(count(&log(id), "took Driver command 1"), 1, "{}", log(id));
        assert_eq!(count(&log(id), "took Driver command 2"), 1, "{}", log(id));
    }
    // The kills make this run another than seed 1's undisturbed one: what holds is
    // that the figures judge the line again, from its command.
    assert!(f(&s["formation"], "shape_since_s") >= 500.0, "{s:#}");
    assert!(s["formation"]["straightness_m"].is_number(), "{s:#}");
}

/// Rendezvous: at 10 s the driver gives every robot a new region, each half a metre
/// down and left of its own; the team's meeting point moves with them (the sum of
/// distances to translated discs is least at the translated point), and the team
/// ends there, not at the topology's optimum.
#[test]
fn a_rendezvous_command_moves_the_meeting_point() {
    let dir = run_dir("driver-rendezvous");
    let mut extra =
        String::from("\n[[driver]]\nat = 10\nformation = \"rendezvous\"\nregions = [\n");
    for (id, x, y) in [(1, 4.5, 4.0), (2, 1.5, 4.5), (3, 2.0, 1.5), (4, 4.0, 2.0)] {
        extra += &format!(
            "  {{ robot = {id}, region = {{ circle = {{ center = [{}, {}], radius = 0.3 }} }} }},\n",
            x - 0.5,
            y - 0.5
        );
    }
    extra += "]\n";
    let file = patient_topology(&dir, "ideal-rendezvous.toml", &extra);
    // 14 s after the command: over four of the team mean's time constants (1/beta).
    let done = start_file(&dir, &file, &["--duration", "24"]).wait(LIMIT);
    assert_nothing_left(&dir);
    let s = done.assert_ended(0, &[]);
    let o: Vec<f64> = s["optimum"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let m: Vec<f64> = s["final_mean"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let moved = (
        (m[0] - (o[0] - 0.5)).hypot(m[1] - (o[1] - 0.5)),
        (m[0] - o[0]).hypot(m[1] - o[1]),
    );
    assert!(
        moved.0 < 0.05 && moved.1 > 0.6,
        "mean {m:?}, optimum {o:?}: {s:#}"
    );
    for id in 1..=4 {
        assert!(took(
            &dir,
            id,
            "rendezvous (new regions for robots 1, 2, 3, 4) at 10 s"
        ));
    }
}
