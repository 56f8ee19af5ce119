//! The profiler's load case: 32 agent processes at the Create's 15 ms period on the
//! wall clock (topologies/load-32.toml), once per receivers' wake-up strategy, through
//! the real supervisor. Per strategy: per-hop p50 / p99 / p99.9 and losses from the
//! run's latency.json, missed periods, and the CPU the whole swarm used (from the
//! supervisor's reaped children), so that the cost of busy polling shows.
//!
//! cargo build --release --workspace && target/release/load-bench [SECONDS] [FILE]
//!
//! Defaults: 30 s per strategy, topologies/load-32.toml.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

const STRATEGIES: [(&str, &str); 3] = [
    ("waitset", "[ipc]\nwake = \"waitset\"\n"),
    (
        "spin-then-wait 50us",
        "[ipc]\nwake = \"spin-then-wait\"\nspin_budget_us = 50\n",
    ),
    ("spin", "[ipc]\nwake = \"spin\"\n"),
];

/// CPU seconds (user + system) of this process's reaped children so far.
fn children_cpu_s() -> f64 {
    // SAFETY: getrusage(2) into a zeroed, writable struct.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

fn channel<'a>(report: &'a Value, name: &str) -> Option<&'a Value> {
    report["channels"]
        .as_array()?
        .iter()
        .find(|c| c["channel"] == name)
}

fn run(bins: &Path, dir: &Path, topo: &Path, seconds: f64) -> (Value, Value, f64, f64) {
    let cpu_before = children_cpu_s();
    let began = Instant::now();
    let status = Command::new(bins.join("supervisor"))
        .args(["run", topo.to_str().expect("utf-8"), "--quiet"])
        .args(["--duration", &seconds.to_string(), "--run-dir"])
        .arg(dir)
        .env("SWARM_BIN_DIR", bins)
        .env_remove("CARGO")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("running the supervisor");
    let wall = began.elapsed().as_secs_f64();
    let cpu = children_cpu_s() - cpu_before;
    assert!(status.success(), "the run in {} failed", dir.display());
    let read = |f: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(f)).expect(f)).expect(f)
    };
    // The grouped view, as `supervisor latency --group` prints it.
    let out = Command::new(bins.join("supervisor"))
        .args(["latency", "--group", "--json", "--run"])
        .arg(dir)
        .output()
        .expect("supervisor latency");
    let latency: Value = serde_json::from_slice(&out.stdout).expect("latency --json");
    (latency, read("summary.json"), cpu, wall)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(30.0);
    let file = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "topologies/load-32.toml".into()),
    );
    let bins = e2e::own_dir();
    let base = std::fs::read_to_string(&file).expect("reading the topology");
    let scratch = bins.join("bench-runs");
    println!(
        "{} on {} cores, {seconds} s per strategy",
        file.display(),
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!(
        "{:<20} {:<17} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7}",
        "strategy", "hop", "p50", "p99", "p99.9", "max", "lost", "cores"
    );
    for (name, ipc) in STRATEGIES {
        let dir = scratch.join(format!(
            "load-{}-{}",
            name.replace(' ', "-"),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("run directory");
        let topo = dir.join("load.toml");
        std::fs::write(&topo, format!("{base}\n{ipc}")).expect("writing the topology");
        let (latency, summary, cpu, wall) = run(&bins, &dir, &topo, seconds);
        let cores = cpu / wall;
        for hop in [
            "robot/*/pose",
            "robot/*/cmd",
            "robot/*/odometry",
            "camera/frame",
            "world/state",
            "e2e/exposure-to-actuation",
        ] {
            let Some(c) = channel(&latency, hop) else {
                continue;
            };
            let q = &c["latency"];
            let us = |k: &str| format!("{:.1}us", q[k].as_f64().unwrap_or(0.0));
            println!(
                "{:<20} {:<17} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7.2}",
                name,
                hop,
                us("p50_us"),
                us("p99_us"),
                us("p999_us"),
                us("max_us"),
                c["lost"].as_u64().unwrap_or(0),
                cores
            );
        }
        println!(
            "{:<20} missed commands {}, wall {wall:.1} s, swarm CPU {cpu:.1} s ({cores:.2} of the cores)",
            name, summary["missed_commands"]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
