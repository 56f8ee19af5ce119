//! `supervisor check` on every shipped scenario, and clear errors on bad invocations.

use std::process::Command;

fn supervisor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_supervisor"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("running supervisor")
}

#[test]
fn every_shipped_scenario_checks() {
    let mut n = 0;
    for e in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../topologies")).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            let out = supervisor(&["check", path.to_str().unwrap()]);
            let stdout = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(stdout.contains("robots"), "{stdout}");
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} scenario files");
}

#[test]
fn a_missing_file_is_named() {
    let out = supervisor(&["run", "no/such/file.toml"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no/such/file.toml"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
