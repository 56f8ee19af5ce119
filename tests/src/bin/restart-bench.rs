//! From `kill -9` of an agent to its replacement's first published pose, through the
//! real supervisor, beside the floor: spawning and exec-ing a trivial binary
//! (`/bin/true`, to its exit) measured in the same run, interleaved with the kills.
//!
//! cargo build --release --workspace && target/release/restart-bench [KILLS] [FILE] [MODE]
//!
//! Defaults: 60 kills, topologies/thesis-avoidance.toml, lockstep. The agents'
//! back-off is set to zero and their intensity limit lifted, so that every kill
//! measures what the default policy does to the first death after a stable period
//! (an immediate restart), not a back-off delay.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid, writable timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

fn stats(name: &str, v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let median = v[v.len() / 2];
    println!(
        "{name:<44} n={:<3} median {:>7.2} ms  p90 {:>7.2} ms  max {:>7.2} ms",
        v.len(),
        median * 1e3,
        v[v.len() * 9 / 10] * 1e3,
        v[v.len() - 1] * 1e3
    );
    median
}

fn main() {
    let mut args = std::env::args().skip(1);
    let kills: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(60);
    let file = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "topologies/thesis-avoidance.toml".into()),
    );
    let mode = args.next().unwrap_or_else(|| "lockstep".into());
    let bins = e2e::own_dir();
    let scratch = bins.join("bench-runs");
    let dir = scratch.join(format!("restart-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("run directory");
    let text = std::fs::read_to_string(&file).expect("reading the topology");
    let topo = dir.join("bench.toml");
    std::fs::write(
        &topo,
        format!(
            "{text}\n[supervision]\nagents = {{ backoff = {{ first = 0, next = 0 }}, intensity = {{ restarts = 100000, within = 1 }} }}\n"
        ),
    )
    .expect("writing the topology");
    let mut sup = Command::new(bins.join("supervisor"))
        .args([
            "run",
            topo.to_str().expect("utf-8"),
            "--quiet",
            "--mode",
            &mode,
        ])
        .args(["--duration", "100000", "--run-dir"])
        .arg(&dir)
        .env("SWARM_BIN_DIR", &bins)
        .env_remove("CARGO")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting the supervisor");
    let status = |dir: &PathBuf| -> serde_json::Value {
        let out = Command::new(bins.join("supervisor"))
            .args(["status", "--json", "--run"])
            .arg(dir)
            .output()
            .expect("supervisor status");
        serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null)
    };
    let agents: Vec<String> = {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let s = status(&dir);
            let names: Vec<String> = s["processes"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter(|p| p["first_publish_mono_ns"].is_u64())
                        .filter_map(|p| p["name"].as_str().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default();
            if !names.is_empty() && names.len() == s["processes"].as_array().map_or(0, |a| a.len())
            {
                break names
                    .into_iter()
                    .filter(|n| n.starts_with("agent-"))
                    .collect();
            }
            assert!(Instant::now() < deadline, "the swarm did not start: {s:#}");
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    let mut restart = Vec::new();
    let mut floor = Vec::new();
    for k in 0..kills {
        let t = Instant::now();
        let status_true = Command::new("/bin/true").status().expect("/bin/true");
        assert!(status_true.success());
        floor.push(t.elapsed().as_secs_f64());
        let name = &agents[k % agents.len()];
        let s = status(&dir);
        let row = s["processes"]
            .as_array()
            .and_then(|a| a.iter().find(|p| p["name"] == name.as_str()).cloned())
            .expect("the agent's row");
        let pid = row["pid"].as_u64().expect("a live agent");
        let t0 = monotonic_ns();
        // SAFETY: kill(2) on an agent of this bench's own run.
        unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
        std::thread::sleep(Duration::from_millis(20));
        let deadline = Instant::now() + Duration::from_secs(30);
        let first = loop {
            let s = status(&dir);
            let r = s["processes"]
                .as_array()
                .and_then(|a| a.iter().find(|p| p["name"] == name.as_str()).cloned())
                .unwrap_or_default();
            if r["pid"].as_u64().is_some_and(|p| p != pid) {
                if let Some(t) = r["first_publish_mono_ns"].as_u64() {
                    break t;
                }
            }
            assert!(Instant::now() < deadline, "{name} did not come back: {s:#}");
            std::thread::sleep(Duration::from_millis(5));
        };
        restart.push(first.saturating_sub(t0) as f64 * 1e-9);
        // Let the swarm settle between kills.
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = Command::new(bins.join("supervisor"))
        .args(["shutdown", "--run"])
        .arg(&dir)
        .output();
    let _ = sup.wait();
    let summary: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let mut noticed: Vec<f64> = summary["restarts"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|r| r["death_to_first_message_s"].as_f64())
                .collect()
        })
        .unwrap_or_default();
    println!(
        "{} ({mode}), {kills} kills of its agents in turn",
        file.display()
    );
    let m = stats("SIGKILL -> replacement's first pose", &mut restart);
    let f = stats("floor: spawn + exec + exit of /bin/true", &mut floor);
    if !noticed.is_empty() {
        stats(
            "supervisor's record: death seen -> first pose",
            &mut noticed,
        );
    }
    println!("median ratio restart / floor: {:.1}", m / f);
    let _ = std::fs::remove_dir_all(&dir);
}
