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
