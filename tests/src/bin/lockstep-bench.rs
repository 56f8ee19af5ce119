//! How many times faster than real time lockstep scenarios run: each variant is run
//! several times, interleaved (so that the machine's noise hits all alike), through
//! the real supervisor; prints the median and best ratio of simulated to wall time.
//!
//! cargo build --release --workspace && target/release/lockstep-bench [RUNS] [FILE[:VARIANT]...]
//!
//! VARIANT `same-step` or `previous-step` runs the file with `neighbour_poses` set so;
//! `no-record` runs it without its recorder.

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5);
    let mut cases: Vec<String> = args.collect();
    if cases.is_empty() {
        cases = vec![
            "topologies/thesis-avoidance.toml".into(),
            "topologies/thesis-avoidance.toml:same-step".into(),
        ];
    }
    let bins = e2e::own_dir();
    let scratch = bins.join("bench-runs");
    std::fs::create_dir_all(&scratch).expect("scratch directory");
    let mut results: Vec<Vec<(f64, f64)>> = vec![Vec::new(); cases.len()];
    for round in 0..runs {
        for (i, case) in cases.iter().enumerate() {
            let (file, variant) = case.split_once(':').unwrap_or((case, ""));
            let file = prepare(Path::new(file), variant, &scratch, i);
            let dir = scratch.join(format!("run-{i}-{round}"));
            let _ = std::fs::remove_dir_all(&dir);
            let out = Command::new(bins.join("supervisor"))
                .args([
                    "run",
                    file.to_str().expect("utf-8"),
                    "--mode",
                    "lockstep",
                    "--quiet",
                    // The pictures are drawn after the run: a figure of their own.
                    "--no-plot",
                ])
                .arg("--run-dir")
                .arg(&dir)
                .env("SWARM_BIN_DIR", &bins)
                .env_remove("CARGO")
                .output()
                .expect("running the supervisor");
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary");
            let s: serde_json::Value = serde_json::from_str(&text).expect("json");
            let sim = s["sim_time_s"].as_f64().expect("sim time");
            let wall = s["wall_time_s"].as_f64().expect("wall time");
            results[i].push((sim, wall));
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    println!(
        "{:<56} {:>6} {:>10} {:>10} {:>10}",
        "scenario", "runs", "sim s", "median x", "best x"
    );
    for (case, r) in cases.iter().zip(&results) {
        let mut ratios: Vec<f64> = r.iter().map(|(s, w)| s / w).collect();
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        let best = ratios[ratios.len() - 1];
        println!(
            "{case:<56} {:>6} {:>10.1} {median:>10.1} {best:>10.1}",
            r.len(),
            r[0].0
        );
    }
}

/// The scenario file to run: `file` itself, or a copy with the variant applied.
fn prepare(file: &Path, variant: &str, scratch: &Path, i: usize) -> PathBuf {
    match variant {
        "" => file.to_path_buf(),
        "same-step" | "previous-step" => {
            let text = std::fs::read_to_string(file).expect("scenario file");
            let line = format!("[time]\nneighbour_poses = \"{variant}\"");
            let text = text.replacen("[time]", &line, 1);
            let copy = scratch.join(format!("variant-{i}.toml"));
            std::fs::write(&copy, text).expect("variant file");
            copy
        }
        "no-record" => {
            let text = std::fs::read_to_string(file).expect("scenario file");
            let copy = scratch.join(format!("variant-{i}.toml"));
            std::fs::write(&copy, format!("{text}\n[record]\nenabled = false\n"))
                .expect("variant file");
            copy
        }
        other => panic!("unknown variant {other:?} (known: same-step, previous-step, no-record)"),
    }
}
