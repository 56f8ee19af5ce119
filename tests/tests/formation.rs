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

#[test]
fn a_modified_line_forms_with_no_contact() {
    let done = run_patient("line-modified", "line-modified.toml", &[], LIMIT);
    let s = done.assert_ended(0, &[]);
    let fm = formation(&s);
    assert_eq!(fm["formed"], true, "{s:#}");
    assert_eq!(s["contacts"], 0, "{s:#}");
    assert!(f(fm, "straightness_m") < 2.0 * 0.0254, "{s:#}");
    assert_eq!(fm["deadlock"], false, "{s:#}");
}

#[test]
fn lockstep_formation_runs_repeat_bit_for_bit() {
    let args = ["--duration", "90"];
    let a = run_patient("line-repeat-a", "line-least-squares.toml", &args, LIMIT);
    let b = run_patient("line-repeat-b", "line-least-squares.toml", &args, LIMIT);
    let (sa, sb) = (a.assert_ended(0, &[]), b.assert_ended(0, &[]));
    assert_eq!(sa["final_poses"], sb["final_poses"]);
    assert_eq!(sa["formation"], sb["formation"]);
    assert_eq!(e2e::without_wall_clock(sa), e2e::without_wall_clock(sb));
}

#[test]
fn a_killed_agent_is_restarted_and_the_line_still_forms() {
    let dir = run_dir("line-kill");
    let file = e2e::patient_topology(&dir, "line-modified.toml", "");
    let sup = start_file(&dir, &file, &[]);
    // Killed while the swarm is on its way: a few simulated seconds in.
    wait_status(&dir, Duration::from_secs(300), "some simulated time", |s| {
        s["sim_time_s"].as_f64().is_some_and(|t| t >= 5.0)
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
    assert_eq!(formation(&s)["formed"], true, "{s:#}");
}
