//! The agent binary on bad input: a clear error and a failing exit code, never a panic.

use std::process::Command;
use swarm::run::{RunSpec, TOPOLOGY_FILE};

#[test]
fn a_missing_run_directory_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args(["--run", "/nonexistent/run-dir", "--id", "1"])
        .output()
        .expect("running agent");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/nonexistent/run-dir/run.json"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn an_id_that_is_not_in_the_topology_names_the_ids_there() {
    let dir = std::env::temp_dir().join(format!("agent-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let topo = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../topologies/thesis-circles.toml"
    );
    std::fs::copy(topo, dir.join(TOPOLOGY_FILE)).unwrap();
    let run = RunSpec::create(&dir, Default::default()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_agent"))
        .args(["--run", dir.to_str().unwrap(), "--id", "99"])
        .output()
        .expect("running agent");
    run.remove_shared_memory();
    std::fs::remove_dir_all(&dir).unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("robot id 99 is not in"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
