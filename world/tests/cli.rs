//! The world binary on bad input: a clear error and a failing exit code, never a panic.

use std::process::Command;

#[test]
fn a_missing_run_directory_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_world"))
        .args(["--run", "/nonexistent/run-dir"])
        .output()
        .expect("running world");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/nonexistent/run-dir/run.json"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// A run directory with the thesis's avoidance topology and a `run.json` (the world
/// fails on its resume file before it opens any port, so no supervisor is needed).
fn run_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("world-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("run directory");
    let topology = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../topologies/thesis-avoidance.toml"
    );
    std::fs::copy(topology, dir.join("topology.toml")).expect("topology copy");
    let spec = serde_json::json!({
        "prefix": "swcli_", "root": dir.join("root"), "run_dir": dir, "owner_pid": 1,
        "overrides": {"duration_s": null, "lockstep": null, "rate": null, "seed": null},
    });
    std::fs::write(dir.join("run.json"), spec.to_string()).expect("run.json");
    dir
}

/// The world's stderr when resuming from `state` (written as the supervisor does).
fn resume_error(name: &str, state: &swarm::resume::WorldResume) -> String {
    let dir = run_dir(name);
    let file = dir.join("resume.json");
    swarm::resume::write(&file, state).expect("resume file");
    let out = Command::new(env!("CARGO_BIN_EXE_world"))
        .arg("--run")
        .arg(&dir)
        .arg("--resume")
        .arg(&file)
        .output()
        .expect("running world");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains(&*file.to_string_lossy()), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
    stderr
}

/// A state of the avoidance topology's four robots at step `seq`, time `t_ns`.
fn state(seq: u64, t_ns: u64) -> swarm::resume::WorldResume {
    let mut header = swarm::msg::WorldStateHeader::default();
    header.header.seq = seq;
    header.header.sim_time_ns = t_ns;
    let robots = (1..=4)
        .map(|id| swarm::msg::RobotTruth {
            id,
            x_m: f64::from(id),
            y_m: 1.0,
            ..Default::default()
        })
        .collect();
    swarm::resume::WorldResume { header, robots }
}

#[test]
fn a_missing_or_malformed_resume_file_is_a_clear_error() {
    let dir = run_dir("malformed");
    let file = dir.join("resume.json");
    for content in [None, Some("{\"header\": 3}")] {
        if let Some(c) = content {
            std::fs::write(&file, c).expect("resume file");
        }
        let out = Command::new(env!("CARGO_BIN_EXE_world"))
            .arg("--run")
            .arg(&dir)
            .arg("--resume")
            .arg(&file)
            .output()
            .expect("running world");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(&*file.to_string_lossy()), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_resume_file_of_another_topology_is_a_clear_error() {
    let mut other = state(0, 0);
    other.robots[2].id = 99;
    // as in every state 0: no approach measured yet (serde_json writes it as null,
    // which must not make the file unreadable)
    other.header.min_separation_m = f64::INFINITY;
    let stderr = resume_error("other", &other);
    assert!(
        stderr.contains("robot 99 is in the resumed state but not in the topology"),
        "{stderr}"
    );
    // step 10 of 15 ms steps is at 0.15 s, not 1 s
    let stderr = resume_error("time", &state(10, 1_000_000_000));
    assert!(
        stderr.contains("step 10 at 1 s does not fit the control period of 0.015 s"),
        "{stderr}"
    );
    // 180 s of 15 ms steps: 12 000
    let stderr = resume_error("late", &state(20_000, 300_000_000_000));
    assert!(
        stderr.contains("step 20000 is past the run's last step 12000"),
        "{stderr}"
    );
}

#[test]
fn ring_bench_times_a_small_swarm_and_refuses_what_it_does_not_know() {
    let out = Command::new(env!("CARGO_BIN_EXE_ring-bench"))
        .args(["--frobnicate"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("usage: ring-bench"));
    let out = Command::new(env!("CARGO_BIN_EXE_ring-bench"))
        .args(["3", "--steps", "2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("3 nomads") && text.contains("rings"),
        "{text}"
    );
}
