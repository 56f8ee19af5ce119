//! `supervisor batch` end to end: a scenario run once per seed, each a whole swarm of
//! its own, a row per run in `batch.csv` and `batch.json`, and nothing left behind,
//! also when a run dies or the batch is interrupted. Short runs only (a batch of
//! twenty formation runs is a benchmark, not a test).

use e2e::{
    assert_no_run_started, assert_nothing_left, kill, processes_naming, run_dir, wait_until,
    workspace, Supervisor, UNENDING,
};
use std::path::Path;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(600);

fn batch(dir: &Path, extra: &[&str]) -> Supervisor {
    let file = workspace().join("topologies/ideal-rendezvous.toml");
    let mut args = vec![
        "batch",
        file.to_str().expect("utf-8 path"),
        "--out",
        dir.to_str().expect("utf-8 path"),
    ];
    args.extend_from_slice(extra);
    Supervisor::start(&args, dir)
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The batch's rows, from `batch.json`.
fn runs(dir: &Path) -> Vec<serde_json::Value> {
    json(&dir.join("batch.json"))["runs"]
        .as_array()
        .expect("runs")
        .clone()
}

/// No process names the batch directory (the batch, its runs, their swarms).
fn no_process_left(dir: &Path) {
    let needle = dir.to_string_lossy().into_owned();
    wait_until(
        Duration::from_secs(30),
        "every process of the batch gone",
        || processes_naming(&needle).is_empty(),
    );
}

/// Waits until the run of `seed` has its swarm running.
fn wait_run(dir: &Path, seed: u64) {
    let err = dir.join(format!("seed-{seed}")).join("supervisor.err");
    wait_until(Duration::from_secs(120), "the run's swarm starts", || {
        std::fs::read_to_string(&err)
            .unwrap_or_default()
            .contains("ready: running")
    });
}

#[test]
fn a_batch_runs_every_seed_as_a_swarm_of_its_own_and_writes_a_row_each() {
    let dir = run_dir("batch");
    // A noisy camera: the runs draw from their seeds, so their figures differ.
    let done = batch(
        &dir,
        &[
            "--seeds",
            "1-3",
            "--jobs",
            "2",
            "--duration",
            "0.5",
            "--set",
            "camera.perfect=false",
        ],
    )
    .wait(LIMIT);
    assert!(done.status.success(), "{}{}", done.stdout, done.stderr);
    let csv = std::fs::read_to_string(dir.join("batch.csv")).expect("batch.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "a header and three rows:\n{csv}");
    assert!(lines[0].starts_with("seed,status,exit,"), "{csv}");
    for (line, seed) in lines[1..].iter().zip(1..) {
        assert!(
            line.starts_with(&format!("{seed},ok,exited 0,")),
            "{line}\n{csv}"
        );
    }
    let rows = runs(&dir);
    let mut errors = Vec::new();
    for (row, seed) in rows.iter().zip(1u64..) {
        assert_eq!(row["seed"], seed, "{row:#}");
        assert_eq!(row["status"], "ok", "{row:#}");
        let run = dir.join(format!("seed-{seed}"));
        // Its own run, under its own seed, with the change written into its topology.
        let summary = json(&run.join("summary.json"));
        assert_eq!(summary["seed"], seed, "{summary:#}");
        let topology = std::fs::read_to_string(run.join("topology.toml")).expect("topology");
        assert!(topology.contains(&format!("seed = {seed}\n")), "{topology}");
        assert!(topology.contains("perfect = false"), "{topology}");
        assert!(dir.join(format!("topologies/seed-{seed}.toml")).exists());
        errors.push(
            row["rendezvous"]["mean_error_m"]
                .as_f64()
                .expect("a figure"),
        );
        assert_nothing_left(&run);
    }
    assert!(
        errors.iter().any(|e| *e != errors[0]),
        "three seeds of a noisy camera gave the same figures: {errors:?}"
    );
    let totals = &json(&dir.join("batch.json"))["totals"];
    assert_eq!(
        (totals["ok"].as_u64(), totals["failed"].as_u64()),
        (Some(3), Some(0))
    );
    assert!(done.stdout.contains("ok 3/3"), "{}", done.stdout);
    no_process_left(&dir);
}

#[test]
fn a_run_that_dies_is_a_row_and_an_interrupted_batch_stops_its_runs_cleanly() {
    let dir = run_dir("batch-interrupted");
    let sup = batch(
        &dir,
        &["--seeds", "1-3", "--jobs", "1", "--duration", UNENDING],
    );
    // Seed 1's supervisor killed outright: a failed row, and the batch goes on.
    wait_run(&dir, 1);
    let owner = json(&dir.join("seed-1/run.json"))["owner_pid"]
        .as_u64()
        .expect("an owner");
    kill(owner, libc::SIGKILL);
    // Seed 2 runs next; the batch is interrupted while it does.
    wait_run(&dir, 2);
    kill(sup.pid() as u64, libc::SIGINT);
    let done = sup.wait(LIMIT);
    assert_eq!(
        done.status.code(),
        Some(130),
        "{}{}",
        done.stdout,
        done.stderr
    );
    let rows = runs(&dir);
    let got: Vec<(u64, &str, Option<&str>)> = rows
        .iter()
        .map(|r| {
            (
                r["seed"].as_u64().expect("seed"),
                r["status"].as_str().expect("status"),
                r["exit"].as_str(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            (1, "failed", Some("killed by SIGKILL")),
            (2, "interrupted", Some("exited 130")),
            (3, "interrupted", None),
        ],
        "{rows:#?}"
    );
    let why = rows[0]["error"].as_str().expect("an error");
    assert!(why.contains("no summary"), "{why}");
    // The interrupted run ended cleanly: its summary written, its processes left.
    let s = json(&dir.join("seed-2/summary.json"));
    assert!(
        s["exits"]
            .as_array()
            .expect("exits")
            .iter()
            .all(|e| e["success"] == true),
        "{s:#}"
    );
    let csv = std::fs::read_to_string(dir.join("batch.csv")).expect("batch.csv");
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(done.stdout.contains("interrupted 2"), "{}", done.stdout);
    // The killed run's swarm left too (its parent-death signal), and the batch removed
    // the shared memory its supervisor could not.
    assert_nothing_left(&dir.join("seed-1"));
    assert_nothing_left(&dir.join("seed-2"));
    assert_no_run_started(&dir.join("seed-3"));
    no_process_left(&dir);
}

#[test]
fn bad_batch_arguments_are_clear_errors_and_start_nothing() {
    for (test, extra, said) in [
        (
            "batch-bad-seeds",
            &["--seeds", "5-1"][..],
            "--seeds \"5-1\": \"5-1\" goes down",
        ),
        (
            "batch-bad-jobs",
            &["--seeds", "1", "--jobs", "0"][..],
            "--jobs must be at least 1",
        ),
        (
            "batch-bad-key",
            &["--seeds", "1-2", "--set", "algorithm.bogus=1"][..],
            "unknown key `bogus` in [algorithm]",
        ),
    ] {
        let dir = run_dir(test);
        let done = batch(&dir, extra).wait(LIMIT);
        assert_eq!(done.status.code(), Some(2), "{test}: {}", done.stderr);
        assert!(done.stderr.contains(said), "{test}: {}", done.stderr);
        assert!(!dir.join("batch.csv").exists(), "{test}");
        assert_no_run_started(&dir);
    }
}
