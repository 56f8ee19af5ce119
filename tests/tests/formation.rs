//! Seed 000's line formation end to end: the real supervisor starts the real world
//! (Nomad 200 bodies, sonar and infrared rings) and one agent process per robot,
//! each seeing only its own rings; the assertions are on `summary.json`, whose
//! figures come from the robots' true positions.
//!
//! Lockstep runs of one seed repeat bit for bit, so what a test asserts of a seed's
//! run is what that run always does, however loaded the machine (the runs are
//! patient: no bounded wait expires on a slow machine).

use e2e::{
    is_back, kill, number as f, pid_of, run_dir, run_patient, start_file, status, wait_status,
    wait_until,
};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(900);

fn formation(s: &serde_json::Value) -> &serde_json::Value {
    let f = &s["formation"];
    assert!(f.is_object(), "a formation object in the summary: {s:#}");
    f
}

/// The paper's contrast: on the ideal point robots it was written for (perfect
/// sensing, no bodies), Sugihara and Suzuki's line forms. Seed 1 forms at about a
/// minute; the run is lockstep, so it always does.
#[test]
fn the_existing_line_forms_on_ideal_points() {
    let done = run_patient(
        "line-ideal",
        "line-existing-ideal.toml",
        &["--duration", "150"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let fm = formation(&s);
    assert_eq!(fm["formed"], true, "{s:#}");
    assert!(f(fm, "time_to_form_s") < 150.0, "{s:#}");
    assert!(f(fm, "straightness_m") < 2.0 * 0.0254, "{s:#}");
    assert_eq!(fm["deadlock"], false, "{s:#}");
    assert_eq!(s["contacts"], 0, "{s:#}");
    // Perfect sensing: every sighting exact, none missed.
    let p = &fm["perception"]["overall"];
    assert!(
        f(p, "sightings") > 0.0 && p["missed"] == 0 && p["ghosts"] == 0,
        "{p:#}"
    );
    // Exact but a step old: the sightings are of the step before the decision, and
    // another point moves at most 20 in/s x 50 ms = 1 in in a step.
    assert!(f(p, "error_max_m") <= 0.0254 + 1e-9, "{p:#}");
}

/// Seed 000's modified line on six Nomads with sonar and infrared rings: the robots
/// end on a line, evenly spaced, without touching, as the paper's Figure 4 shows.
/// These are the world's figures of the last state (the same in every lockstep run
/// of seed 1), not the supervisor's samples: the robots keep shuffling within what
/// their sonars tell them (so not `formed`, which asks them still), and the line
/// holds through it.
#[test]
fn a_modified_line_forms_on_nomads_with_no_contact() {
    let done = run_patient(
        "line-modified",
        "line-modified.toml",
        &["--duration", "300"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    let fm = formation(&s);
    assert_eq!(s["contacts"], 0, "{s:#}");
    assert!(f(fm, "straightness_m") < 2.0 * 0.0254, "{s:#}");
    assert!(f(fm, "spacing_cv") < 0.1, "evenly spread: {s:#}");
    // What the agents made out of their rings, against the truth.
    let p = &fm["perception"]["overall"];
    assert!(f(p, "scans") >= 6.0, "every robot scanned: {p:#}");
    assert_eq!(
        p["ghosts"], 0,
        "the field's walls are beyond the sonars: {p:#}"
    );
    // Placed to within a few inches (a 16-beam ring alone places a robot 100 in
    // away only within about 20 in).
    assert!(f(p, "mean_error_m") < 0.1, "{p:#}");
    assert!(
        fm["activations"]
            .as_array()
            .unwrap()
            .iter()
            .all(|a| f(a, "count") >= 2.0),
        "{fm:#}"
    );
}

#[test]
fn lockstep_formation_runs_repeat_bit_for_bit() {
    let args = ["--duration", "90"];
    let a = run_patient("line-repeat-a", "line-least-squares.toml", &args, LIMIT);
    let b = run_patient("line-repeat-b", "line-least-squares.toml", &args, LIMIT);
    let (sa, sb) = (a.assert_ended(0, &[]), b.assert_ended(0, &[]));
    assert_eq!(sa["final_poses"], sb["final_poses"]);
    // The world's figures repeat to the bit; what the supervisor sampled on the wall
    // clock (formed, time to form, activations seen, the samples) need not.
    for key in [
        "straightness_m",
        "spacing_cv",
        "line_angle_deg",
        "contacts",
        "perception",
    ] {
        assert_eq!(sa["formation"][key], sb["formation"][key], "{key}");
    }
    let strip = |mut s: serde_json::Value| {
        s.as_object_mut().unwrap().remove("formation");
        e2e::without_wall_clock(s)
    };
    assert_eq!(strip(sa), strip(sb));
}

#[test]
fn a_killed_agent_is_restarted_and_the_line_still_stands() {
    let dir = run_dir("line-kill");
    let file = e2e::patient_topology(&dir, "line-modified.toml", "");
    // Patient: the world waits for the replacement however long it takes, so the
    // kill lands within the run however fast it goes.
    let sup = start_file(&dir, &file, &["--duration", "600"]);
    e2e::wait_running(&sup);
    // Seed 1's line stands from about 120 s (`a_modified_line_forms_on_nomads_...`):
    // killed in the middle of the run, robot 3 comes back asleep, knowing nothing,
    // wakes, finds its neighbours and takes its place again.
    wait_status(&dir, Duration::from_secs(300), "the line formed", |s| {
        s["sim_time_s"].as_f64().is_some_and(|t| t >= 200.0)
    });
    let before = pid_of(&status(&dir), "agent-3");
    kill(before, libc::SIGKILL);
    wait_until(Duration::from_secs(120), "agent-3 back", || {
        is_back(&status(&dir), "agent-3", Some(before))
    });
    let done = sup.wait(LIMIT);
    e2e::assert_nothing_left(&dir);
    let s = done.assert_ended(0, &[]);
    let restarts = s["restarts"].as_array().expect("restarts");
    assert!(
        restarts
            .iter()
            .any(|r| r["process"] == "agent-3" && r["reason"] == "killed by SIGKILL"),
        "{s:#}"
    );
    // The run went on to its end with the replacement, and the line with it: evenly
    // spread at the end, and straight (under `formed_rms`) most of the second half.
    // (At one instant a line of shuffling robots may be a little over: the kill
    // makes this run another than seed 1's undisturbed one.)
    let fm = formation(&s);
    assert!(f(fm, "spacing_cv") < 0.1, "{s:#}");
    assert!(f(fm, "straight_share") >= 0.5, "{s:#}");
    let a3 = fm["activations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["id"] == 3)
        .expect("robot 3's activations");
    assert!(f(a3, "count") >= 2.0, "{fm:#}");
    assert!(
        f(&s, "sim_time_s") >= 599.9,
        "the run went to its end: {s:#}"
    );
}
