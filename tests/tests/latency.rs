//! The latency profile of real running swarms: `supervisor latency --json` while the
//! swarm runs, and `latency.json` when it is over. Assertions are on what the
//! measurement guarantees (every channel of the run listed with its counts, ordered
//! percentiles, lockstep's loss-free hops), never on how fast the machine is.

use e2e::{assert_nothing_left, ctl, run_dir, start_file, wait_running, workspace};
use serde_json::Value;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

fn latency_json(dir: &std::path::Path) -> Value {
    let out = ctl(dir, &["latency", "--json"]);
    assert!(
        out.status.success(),
        "supervisor latency failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("latency --json is JSON")
}

fn channel<'a>(report: &'a Value, name: &str) -> Option<&'a Value> {
    report["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .find(|c| c["channel"] == name)
}

fn n(v: &Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("no count {key} in {v:#}"))
}

/// Every channel a run of `file` has, and whether someone subscribes to it.
fn channels_of(file: &std::path::Path) -> Vec<(String, bool)> {
    let topo = swarm::topology::load(file).expect("the scenario loads");
    let mut out: Vec<(String, bool)> = [
        "world/state",
        "world/status",
        "clock/tick",
        "clock/ack",
        "driver/goal",
        "camera/frame",
        "camera/status",
        swarm::latency::STATS_CHANNEL,
    ]
    .iter()
    .map(|c| (c.to_string(), true))
    .collect();
    let heard: BTreeSet<u32> = topo
        .robots
        .iter()
        .flat_map(|r| topo.graph.in_neighbours(r.id))
        .collect();
    for r in &topo.robots {
        let id = r.id;
        out.push((format!("robot/{id}/pose"), heard.contains(&id)));
        for c in ["cmd", "odometry", "status"] {
            out.push((format!("robot/{id}/{c}"), true));
        }
    }
    out
}

#[test]
fn latency_json_lists_every_channel_of_a_running_swarm_with_its_counts() {
    let dir = run_dir("latency-live");
    let file = e2e::patient_topology(&dir, "thesis-avoidance.toml", "");
    let sup = start_file(&dir, &file, &["--duration", e2e::UNENDING]);
    wait_running(&sup);
    let expected = channels_of(&file);
    // Snapshots come every second from each process: wait (bounded) until every
    // channel has been both sent on and, where someone listens, received.
    let deadline = Instant::now() + Duration::from_secs(120);
    let report = loop {
        let r = latency_json(&dir);
        let missing: Vec<&str> = expected
            .iter()
            .filter(|(name, heard)| {
                channel(&r, name).is_none_or(|c| {
                    // The stats channel's own sent count is the processes', not
                    // the supervisor's: it is only received here.
                    (n(c, "sent") == 0 && name != swarm::latency::STATS_CHANNEL)
                        || (*heard && n(c, "received") == 0)
                })
            })
            .map(|(name, _)| name.as_str())
            .collect();
        if missing.is_empty() {
            break r;
        }
        assert!(
            Instant::now() < deadline,
            "channels without counts after 120 s: {missing:?}\n{r:#}"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    for (name, heard) in &expected {
        let c = channel(&report, name).unwrap();
        if !heard {
            continue;
        }
        let q = &c["latency"];
        assert!(n(q, "count") > 0, "{name} has no delay: {c:#}");
        let (p50, p99, max) = (
            q["p50_us"].as_f64().unwrap(),
            q["p99_us"].as_f64().unwrap(),
            q["max_us"].as_f64().unwrap(),
        );
        assert!(0.0 < p50 && p50 <= p99 && p99 <= max, "{name}: {q:#}");
        // Lockstep: the world announces step k+1 only once every agent answered k,
        // having read everything of step k: its hops lose nothing.
        if name.starts_with("clock/") || name.ends_with("/cmd") || name.ends_with("/pose") {
            assert_eq!(n(c, "lost"), 0, "{name} lost messages: {c:#}");
        }
        // Every pair names a real publisher and subscriber of the run.
        for p in c["pairs"].as_array().unwrap() {
            assert!(!p["publisher"].as_str().unwrap().is_empty());
            assert!(!p["subscriber"].as_str().unwrap().is_empty());
        }
    }
    // The last second only: what it is now. Each live process's newest snapshot
    // minus the one before: never more than the whole run's, and less once the
    // process had ticks in the period before its last (bounded wait for that).
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let out = ctl(&dir, &["latency", "--json", "--recent"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let recent: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(recent["recent"], true);
        let whole = latency_json(&dir);
        let ticks = |r: &Value| channel(r, "clock/tick").map_or(0, |c| n(c, "received"));
        let (now, all) = (ticks(&recent), ticks(&whole));
        assert!(now <= all, "recent {now} ticks, whole run {all}");
        if now > 0 && now < all {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no recent tick below the run's after 120 s: {recent:#}\n{whole:#}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    // The table of the same answer, for people.
    let table = String::from_utf8_lossy(&ctl(&dir, &["latency", "--group"]).stdout).into_owned();
    assert!(table.contains("robot/*/pose"), "{table}");

    // A live view follows the run and ends with it: once it has drawn a table, the
    // run is shut down.
    let watch = Watch::start(&dir);
    watch.wait_for("robot/*/pose", Duration::from_secs(60));
    let done = e2e::shut_down(sup);
    let watched = watch.finish(Duration::from_secs(60));
    assert!(watched.contains("the run ended"), "{watched}");
    // The run's record: latency.json, also what `latency` shows of a finished run.
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("latency.json")).unwrap()).unwrap();
    let pose = channel(&file, "robot/1/pose").expect("robot/1/pose in latency.json");
    assert!(n(pose, "received") >= n(channel(&report, "robot/1/pose").unwrap(), "received"));
    let after = latency_json(&dir);
    assert_eq!(after, file);
    assert!(done.stdout.contains("latency ("), "{}", done.stdout);
}

/// `supervisor latency --watch` on a run, its output read as it comes.
struct Watch {
    child: std::process::Child,
    text: std::sync::Arc<std::sync::Mutex<String>>,
    reader: std::thread::JoinHandle<()>,
}

impl Watch {
    fn start(dir: &std::path::Path) -> Watch {
        let mut child = std::process::Command::new(e2e::bin_dir().join("supervisor"))
            .args(["latency", "--watch", "0.2", "--group", "--run"])
            .arg(dir)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("supervisor latency --watch");
        // Read as it writes: a full pipe would stall it.
        let mut stdout = child.stdout.take().unwrap();
        let text = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let reader = std::thread::spawn({
            let text = text.clone();
            move || {
                use std::io::Read;
                let mut buf = [0u8; 4096];
                while let Ok(k) = stdout.read(&mut buf) {
                    if k == 0 {
                        break;
                    }
                    text.lock()
                        .unwrap()
                        .push_str(&String::from_utf8_lossy(&buf[..k]));
                }
            }
        });
        Watch {
            child,
            text,
            reader,
        }
    }

    /// Waits (at most `limit`) until the output holds `what`.
    fn wait_for(&self, what: &str, limit: Duration) {
        e2e::wait_until(limit, &format!("the watch prints {what:?}"), || {
            self.text.lock().unwrap().contains(what)
        });
    }

    /// Its whole output once it exits by itself (killed, and the test failed, past `limit`).
    fn finish(mut self, limit: Duration) -> String {
        let deadline = Instant::now() + limit;
        while self.child.try_wait().expect("waiting").is_none() {
            if Instant::now() > deadline {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!("still running after {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let status = self.child.wait().expect("waiting");
        assert!(status.success(), "latency --watch: {status}");
        self.reader.join().unwrap();
        let text = self.text.lock().unwrap().clone();
        text
    }
}

#[test]
fn latency_of_a_directory_that_is_no_run_is_a_clear_error() {
    let dir = workspace().join("target").join("no-such-run");
    let out = ctl(&dir, &["latency"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is not a run directory"), "{err}");
}

#[test]
fn thirty_two_agents_in_lockstep_lose_no_message_on_any_hop() {
    // The load case's swarm (35 processes on this machine's cores), on the world's
    // clock: the world announces step k+1 only when every agent answered step k,
    // having taken its tick, odometry and neighbours' poses of step k, so no queue
    // can overflow however slow the machine is.
    let dir = run_dir("latency-32");
    let file = e2e::patient_topology(&dir, "load-32.toml", "");
    let sup = start_file(&dir, &file, &["--mode", "lockstep", "--duration", "3"]);
    let done = sup.wait(Duration::from_secs(600));
    assert_nothing_left(&dir);
    assert!(done.status.success(), "{}", done.stderr);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("latency.json")).unwrap()).unwrap();
    // Every process's last word is in, though the run was over before most of them
    // published a periodic snapshot: 32 agents, the world, the camera, the supervisor
    // (the recorder takes no figures: the profile is the swarm's hops).
    assert_eq!(report["processes"], 35, "{report:#}");
    let mut hops = 0;
    for c in report["channels"].as_array().unwrap() {
        let name = c["channel"].as_str().unwrap();
        if ["/pose", "/cmd", "/odometry"]
            .iter()
            .any(|s| name.ends_with(s))
            || name == "clock/tick"
        {
            hops += 1;
            assert_eq!(n(c, "lost"), 0, "{name} lost messages: {c:#}");
            assert!(n(c, "received") > 0 || name.ends_with("/pose"), "{c:#}");
        }
    }
    // 32 robots x (pose, cmd, odometry) and the tick.
    assert_eq!(hops, 32 * 3 + 1);
}

/// Runs `thesis-avoidance.toml` with `extra` appended, in lockstep for `duration`
/// simulated seconds, to its end; (summary, latency.json, world.json, stdout).
fn lockstep_run(test: &str, extra: &str, duration: &str) -> (Value, Value, Value, String) {
    let dir = run_dir(test);
    let file = e2e::patient_topology(&dir, "thesis-avoidance.toml", extra);
    let sup = start_file(&dir, &file, &["--mode", "lockstep", "--duration", duration]);
    let done = sup.wait(Duration::from_secs(600));
    assert_nothing_left(&dir);
    let summary = done.assert_ended(0, &[]);
    let read = |name: &str| -> Value {
        let path = dir.join(name);
        serde_json::from_str(
            &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
        )
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    };
    (
        summary,
        read("latency.json"),
        read("world.json"),
        done.stdout,
    )
}

fn names<'a>(v: &'a Value, key: &str) -> Vec<&'a str> {
    v["pairs"]
        .as_array()
        .expect("pairs")
        .iter()
        .map(|p| p[key].as_str().expect("a name"))
        .collect()
}

#[test]
fn a_lockstep_run_records_its_end_to_end_latency() {
    let (summary, report, world, stdout) = lockstep_run("latency-e2e", "", "10");
    assert_eq!(summary["missed_commands"], 0, "{summary:#}");
    assert!(summary["restarts"].as_array().unwrap().is_empty());
    // Every process's last word: the world, the camera, four agents, the supervisor
    // (the recorder takes no figures).
    assert_eq!(report["processes"], 7, "{report:#}");
    let steps = world["steps"].as_u64().expect("world.json steps");
    assert!(steps > 0, "{world:#}");
    let e2e = |name: &str| {
        let c = channel(&report, name).unwrap_or_else(|| panic!("no {name}: {report:#}"));
        assert_eq!(c["kind"], "end-to-end", "{c:#}");
        let q = &c["latency"];
        assert!(n(q, "count") > 0, "{name} has no figure: {c:#}");
        assert_eq!(n(q, "count"), n(c, "received"), "{name}: {c:#}");
        let p = |k: &str| q[k].as_f64().unwrap();
        assert!(
            0.0 < p("p50_us")
                && p("p50_us") <= p("p90_us")
                && p("p90_us") <= p("p99_us")
                && p("p99_us") <= p("p999_us")
                && p("p999_us") <= p("max_us"),
            "{name}: {q:#}"
        );
        assert_eq!(n(c, "lost"), 0, "{name}: {c:#}");
        c
    };
    let agents = ["agent-1", "agent-2", "agent-3", "agent-4"];
    // The world applies every agent's command of every step but the last (lockstep,
    // no command missed): one command-to-actuation figure each.
    let actuation = e2e("e2e/command-to-actuation");
    assert_eq!(names(actuation, "publisher"), agents, "{actuation:#}");
    assert_eq!(
        names(actuation, "subscriber"),
        ["world"; 4],
        "{actuation:#}"
    );
    for p in actuation["pairs"].as_array().unwrap() {
        assert_eq!(n(p, "received"), steps, "one per step: {p:#}");
    }
    // Each agent's commands that had a camera fix behind them, and the world's
    // actuation of those same commands.
    let command = e2e("e2e/exposure-to-command");
    assert_eq!(names(command, "publisher"), ["camera"; 4], "{command:#}");
    assert_eq!(names(command, "subscriber"), agents, "{command:#}");
    let control_loop = e2e("e2e/exposure-to-actuation");
    assert_eq!(
        names(control_loop, "publisher"),
        ["camera"],
        "{control_loop:#}"
    );
    assert_eq!(
        names(control_loop, "subscriber"),
        ["world"],
        "{control_loop:#}"
    );
    assert_eq!(
        n(control_loop, "received"),
        n(command, "received"),
        "every command with an exposure behind it was applied once"
    );
    assert!(n(command, "received") <= 4 * steps);
    // The summary's table shows them.
    for name in [
        "e2e/command-to-actuation",
        "e2e/exposure-to-actuation",
        "e2e/exposure-to-command",
    ] {
        assert!(
            stdout.lines().any(|l| l.trim_start().starts_with(name)),
            "{name} not in the table:\n{stdout}"
        );
    }
}

#[test]
fn with_measure_false_no_latency_is_recorded() {
    let (summary, report, _, stdout) = lockstep_run("latency-off", "[ipc]\nmeasure = false", "10");
    assert_eq!(summary["missed_commands"], 0, "{summary:#}");
    // No process publishes a snapshot (no statistics thread, no last word): the
    // profile holds the supervisor's own alone, and it received nothing measured.
    assert_eq!(report["processes"], 1, "{report:#}");
    assert_eq!(report["bad_snapshots"], 0, "{report:#}");
    for c in report["channels"].as_array().unwrap() {
        let name = c["channel"].as_str().unwrap();
        assert!(!name.starts_with("e2e/"), "{c:#}");
        assert_ne!(name, swarm::latency::STATS_CHANNEL, "{c:#}");
        assert_eq!(n(c, "received"), 0, "{c:#}");
        assert_eq!(n(&c["latency"], "count"), 0, "{c:#}");
        assert!(c["pairs"].as_array().unwrap().is_empty(), "{c:#}");
    }
    // Nothing to show: the summary prints no latency table.
    assert!(!stdout.contains("latency ("), "{stdout}");
    // The run itself is the same one: measuring changes no result.
    let (measured, _, _, _) = lockstep_run("latency-on", "", "10");
    assert_eq!(summary["final_poses"], measured["final_poses"]);
}

#[test]
fn supervisor_bench_ipc_is_the_transport_benchmark() {
    let out = std::process::Command::new(e2e::bin_dir().join("supervisor"))
        .args(["bench", "ipc", "--help"])
        .env("SWARM_BIN_DIR", e2e::bin_dir())
        .env_remove("CARGO")
        .output()
        .expect("supervisor bench ipc --help");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("--transport") && text.contains("--payload"),
        "{text}"
    );
}
