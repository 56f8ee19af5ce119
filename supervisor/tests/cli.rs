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

#[test]
fn a_control_command_on_a_directory_that_is_no_run_says_so() {
    let out = supervisor(&["status", "--run", "/no/such/run"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("/no/such/run is not a run directory"),
        "{stderr}"
    );
}

#[test]
fn an_unknown_signal_is_refused_with_the_known_ones() {
    let out = supervisor(&[
        "kill",
        "agent-1",
        "--signal",
        "KIL",
        "--run",
        "/no/such/run",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("unknown signal \"KIL\""), "{stderr}");
    assert!(stderr.contains("KILL"), "{stderr}");
}

#[test]
fn logs_of_a_finished_run_are_read_without_its_supervisor() {
    let dir = std::env::temp_dir().join(format!("swarm-cli-logs-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("logs")).unwrap();
    std::fs::write(dir.join("run.json"), "{}").unwrap();
    std::fs::write(
        dir.join("logs/agent-1.log"),
        "2026-12-13T06:00:00.000Z agent-1[7] one\n2026-12-13T06:00:00.001Z agent-1[7] two\n",
    )
    .unwrap();
    let d = dir.to_str().unwrap();
    let out = supervisor(&["logs", "agent-1", "-n", "1", "--run", d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "2026-12-13T06:00:00.001Z agent-1[7] two\n"
    );
    let out = supervisor(&["logs", "agent-2", "--run", d]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("logs of this run: agent-1"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_prints_its_whole_report_on_stdout_in_order() {
    // The ellipses' graph is unbalanced by design: a result line, the weighted optimum
    // and one warning.
    let out = supervisor(&["check", "topologies/thesis-ellipses.toml"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "",
        "nothing on stderr"
    );
    assert!(stdout.ends_with('\n'), "{stdout:?}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 3, "{stdout}");
    assert!(
        lines[0].starts_with("thesis-ellipses: 4 robots"),
        "{stdout}"
    );
    assert!(lines[1].contains("weighted optimum"), "{stdout}");
    assert!(
        lines[2].starts_with("topologies/thesis-ellipses.toml:")
            && lines[2].contains(": warning: the graph is directed and unbalanced"),
        "{stdout}"
    );
}

#[test]
fn overrides_obey_the_limits_of_the_file() {
    let file = "topologies/thesis-avoidance.toml";
    for (flags, says) in [
        (
            &["--duration", "1e308"][..],
            "time.duration must be at most 1e9 s",
        ),
        (
            &["--duration", "nan"],
            "time.duration must be a finite number",
        ),
        (
            &["--duration", "0"],
            "time.duration must be positive, got 0 s",
        ),
        (
            &["--duration", "0.001"],
            "time.duration must be at least one control period (0.015 s)",
        ),
        (&["--rate", "0"], "time.rate must be at least 0.001, got 0"),
        (
            &["--rate", "1e9", "--mode", "realtime"],
            "time.rate must be at most 1000",
        ),
        (&["--rate", "inf"], "time.rate must be a finite number"),
    ] {
        let mut args = vec!["run", file, "--quiet"];
        args.extend_from_slice(flags);
        let out = supervisor(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {stderr}");
        assert!(
            stderr.contains("with the command line's overrides") && stderr.contains(says),
            "{flags:?}: {stderr}"
        );
        // Refused before anything is built or started.
        assert!(
            !stderr.contains("building") && !stderr.contains("started"),
            "{stderr}"
        );
    }
}
