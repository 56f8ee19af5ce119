//! Runs the real binary: the whole matrix with `--quick`, and an interrupted and a
//! killed run. Checks rows and their numbers' order, that no shared-memory file of
//! the bench's prefixes is left in /dev/shm, and that no echo process survives.
//! No wall-clock thresholds.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_ipc-bench");

/// Echo processes started by the bench `pid` that are still alive.
fn echoes_of(pid: u32) -> Vec<u32> {
    let marker = format!("--parent\0{pid}\0");
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|p| {
            let cmd = std::fs::read(format!("/proc/{p}/cmdline")).unwrap_or_default();
            let cmd = String::from_utf8_lossy(&cmd);
            cmd.contains("__echo") && cmd.contains(&marker)
        })
        .collect()
}

/// /dev/shm entries of the bench's iceoryx2 prefixes (files and run roots).
fn shm_of(prefixes: &[String]) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            prefixes.iter().any(|p| {
                let id = p.trim_end_matches('_');
                n.starts_with(p.as_str()) || *n == format!("swarm-run-{id}")
            })
        })
        .collect()
}

fn tmp_json(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("ipc-bench-test-{tag}-{}.json", std::process::id()))
}

#[test]
fn quick_matrix_has_every_row_sane_and_leaves_nothing_behind() {
    let json = tmp_json("quick");
    let child = Command::new(BIN)
        .args(["--quick", "--json"])
        .arg(&json)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let pid = child.id();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "exit {:?}\n{text}", out.status);

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let _ = std::fs::remove_file(&json);
    let rows = report["rows"].as_array().unwrap();
    // 6 transports x 4 payloads x 2 placements x 2 waits, and 2 x 2 x 2 fan-out.
    let rtt: Vec<_> = rows.iter().filter(|r| r["kind"] == "rtt").collect();
    let fan: Vec<_> = rows.iter().filter(|r| r["kind"] == "fanout").collect();
    assert_eq!(rtt.len(), 96, "{text}");
    assert_eq!(fan.len(), 8, "{text}");
    for t in [
        "channel",
        "channel-unmeasured",
        "iceoryx2",
        "unix",
        "udp",
        "cacheline",
    ] {
        for p in [64, 1024, 65536, 1048576] {
            for pl in ["same", "across"] {
                for w in ["busy", "blocking"] {
                    let n = rtt
                        .iter()
                        .filter(|r| {
                            r["transport"] == t
                                && r["payload_bytes"] == p
                                && r["placement"] == pl
                                && r["wait"] == w
                        })
                        .count();
                    assert_eq!(n, 1, "row {t} {p} {pl} {w}");
                }
            }
        }
    }
    for r in rows {
        assert!(r["error"].is_null(), "{r}");
        let f = |k: &str| r[k].as_f64().unwrap();
        assert!(r["samples"].as_u64().unwrap() > 0, "{r}");
        assert!(f("p50_us") > 0.0, "{r}");
        assert!(f("p50_us") <= f("p99_us"), "{r}");
        assert!(f("p99_us") <= f("p999_us"), "{r}");
        assert!(f("p999_us") <= f("max_us"), "{r}");
        // Every row has its ratio to bare iceoryx2; the floor's ratio to itself is 1.
        assert!(r["ratio_iceoryx2"].as_f64().unwrap() > 0.0, "{r}");
        if r["transport"] == "cacheline" {
            assert_eq!(r["ratio_floor"].as_f64(), Some(1.0), "{r}");
        }
        if r["transport"] == "iceoryx2" {
            assert_eq!(r["ratio_iceoryx2"].as_f64(), Some(1.0), "{r}");
        }
    }
    // Every row is printed in the table.
    let table_rows = text
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| transport"))
        .count();
    assert_eq!(table_rows, 104, "{text}");

    let prefixes: Vec<String> = report["prefixes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    assert_eq!(prefixes.len(), 2);
    assert_ne!(prefixes[0], prefixes[1]);
    assert!(report["leftover_shm_files"].as_array().unwrap().is_empty());
    assert_eq!(shm_of(&prefixes), Vec::<String>::new());
    assert_eq!(echoes_of(pid), Vec::<u32>::new());
    assert!(!std::env::temp_dir()
        .join(format!("ipc-bench-{pid}"))
        .exists());
}

/// Starts a bench whose children spin (busy fan-out of 16 subscribers) and returns
/// it with its prefixes, read from its first line on stderr.
fn start_busy_fanout() -> (std::process::Child, Vec<String>) {
    let mut child = Command::new(BIN)
        .args([
            "--fanout-only",
            "--wait",
            "busy",
            "--iterations",
            "100000000",
            "--busy-cap",
            "600",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    let prefixes: Vec<String> = line
        .split_whitespace()
        .filter(|w| w.starts_with("sw") && w.ends_with('_'))
        .map(str::to_string)
        .collect();
    assert_eq!(prefixes.len(), 2, "{line}");
    // Drain the rest of stderr so that the bench never blocks on it.
    std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
    (child, prefixes)
}

/// Waits until the bench has all its echoes up (so the signal lands mid-case).
fn wait_for_echoes(pid: u32, n: usize) {
    let start = Instant::now();
    while echoes_of(pid).len() < n {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "echoes never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn ctrl_c_ends_children_and_removes_shared_memory() {
    let (mut child, prefixes) = start_busy_fanout();
    let pid = child.id();
    wait_for_echoes(pid, 16);
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(pid as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status}");
    assert_eq!(echoes_of(pid), Vec::<u32>::new());
    assert_eq!(shm_of(&prefixes), Vec::<String>::new());
    assert!(!std::env::temp_dir()
        .join(format!("ipc-bench-{pid}"))
        .exists());
}

#[test]
fn a_killed_bench_takes_its_children_along() {
    let (mut child, prefixes) = start_busy_fanout();
    let pid = child.id();
    wait_for_echoes(pid, 16);
    child.kill().unwrap();
    child.wait().unwrap();
    // The kernel delivers the parent-death signal as the bench exits; reaping by
    // init may take a moment.
    let start = Instant::now();
    while !echoes_of(pid).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(60), "echoes survived");
        std::thread::sleep(Duration::from_millis(20));
    }
    // A SIGKILLed bench cannot clean up: the next run removes its remains
    // (`clear_stale_runs`); do it here so the test leaves nothing.
    let _ = swarm::run::clear_stale_runs();
    let _ = std::fs::remove_dir_all(std::env::temp_dir().join(format!("ipc-bench-{pid}")));
    for n in shm_of(&prefixes) {
        let p = PathBuf::from("/dev/shm").join(n);
        let _ = std::fs::remove_file(&p);
        let _ = std::fs::remove_dir_all(&p);
    }
}
