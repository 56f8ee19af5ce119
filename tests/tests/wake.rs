//! The receivers' wake-up strategy (`[ipc] wake`) end to end: it changes how the
//! processes wait, never what they compute. The same lockstep run under each strategy
//! ends alike to the last bit; a spinning swarm still runs in realtime, and still
//! stops when told to.

use e2e::{assert_nothing_left, run_dir, shut_down, start_file, topology_with, wait_running};
use serde_json::Value;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(900);

const STRATEGIES: [(&str, &str); 4] = [
    ("waitset", "[ipc]\nwake = \"waitset\""),
    ("spin", "[ipc]\nwake = \"spin\""),
    (
        "spin-then-wait",
        "[ipc]\nwake = \"spin-then-wait\"\nspin_budget_us = 50",
    ),
    // A budget far beyond a step: it spins through every wait but the stalls.
    (
        "spin-then-wait-long",
        "[ipc]\nwake = \"spin-then-wait\"\nspin_budget_us = 20000",
    ),
];

/// Runs `base` of `topologies/` with `extra` appended (made [`e2e::patient`] if
/// `patient`), to its end; its summary.
fn run(test: &str, base: &str, extra: &str, flags: &[&str], patient: bool) -> Value {
    let dir = run_dir(test);
    let file = if patient {
        e2e::patient_topology(&dir, base, extra)
    } else {
        topology_with(&dir, base, extra)
    };
    let done = start_file(&dir, &file, flags).wait(LIMIT);
    assert_nothing_left(&dir);
    done.assert_ended(0, &[])
}

#[test]
fn every_strategy_runs_the_same_lockstep_run_to_the_same_end() {
    let flags = ["--mode", "lockstep", "--duration", "6"];
    let runs: Vec<(&str, Value)> = STRATEGIES
        .iter()
        .map(|(name, extra)| {
            let test = format!("wake-{name}");
            (
                *name,
                run(&test, "thesis-avoidance.toml", extra, &flags, true),
            )
        })
        .collect();
    let (_, first) = &runs[0];
    // The run did something worth comparing: robots moved, frames were taken.
    assert_eq!(first["sim_time_s"], 6.0, "{first:#}");
    assert!(
        first["camera_frames"].as_f64().unwrap_or(0.0) > 0.0,
        "{first:#}"
    );
    assert_eq!(first["missed_commands"], 0, "{first:#}");
    for (name, s) in &runs[1..] {
        // Poses are printed with shortest round-trip formatting: equal text, equal bits.
        assert_eq!(s["final_poses"], first["final_poses"], "{name}");
        assert_eq!(s["contacts"], first["contacts"], "{name}");
        assert_eq!(
            e2e::without_wall_clock(s.clone()),
            e2e::without_wall_clock(first.clone()),
            "{name} against waitset"
        );
    }
}

#[test]
fn a_spinning_swarm_runs_in_realtime_to_its_end() {
    let s = run(
        "wake-spin-rt",
        "thesis-circles.toml",
        "[ipc]\nwake = \"spin\"",
        &["--mode", "realtime", "--rate", "1", "--duration", "3"],
        false,
    );
    assert_eq!(s["mode"], "realtime");
    assert!(s["sim_time_s"].as_f64().expect("sim time") >= 3.0, "{s:#}");
}

#[test]
fn a_spinning_swarm_stops_when_told_to() {
    // Every process spins in its waits (lockstep, long): each must still notice the
    // supervisor's SIGTERM by itself, or it is killed and its exit is not a success.
    let dir = run_dir("wake-spin-stop");
    let file = topology_with(&dir, "thesis-avoidance.toml", "[ipc]\nwake = \"spin\"");
    let sup = start_file(
        &dir,
        &file,
        &["--mode", "lockstep", "--duration", e2e::UNENDING],
    );
    wait_running(&sup);
    // Simulated time has moved: every process is in its spinning loop.
    e2e::wait_status(&dir, Duration::from_secs(120), "the swarm runs", |s| {
        s["sim_time_s"].as_f64().unwrap_or(0.0) > 0.5
    });
    // Every process exited 0 by itself (a killed one is `killed by SIGKILL`).
    shut_down(sup);
}
