//! The recorder in real runs: every channel of a lockstep run in `recording.mcap`,
//! as an independent reader (PyPI's `mcap`) counts it; a recorder killed mid-run
//! restarted onto a second segment, both readable, with at most about a second lost.

use e2e::{
    ctl, is_back, pid_of, run_dir, shut_down, start_file, status, wait_running, wait_status,
    workspace,
};
use serde_json::Value;
use std::path::Path;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

const LIMIT: Duration = Duration::from_secs(900);

fn read(path: &Path) -> Value {
    e2e::mcap_py::read(Path::new(env!("CARGO_TARGET_TMPDIR")), path)
}

fn count(v: &Value, topic: &str) -> u64 {
    v["messages"][topic].as_u64().unwrap_or(0)
}

/// The publisher's counter runs 1, 2, ... n without a gap on `topic`: n.
fn contiguous(v: &Value, topic: &str) -> u64 {
    let seqs: Vec<u64> = v["sequences"][topic]
        .as_array()
        .unwrap_or_else(|| panic!("{topic} is in the recording: {v}"))
        .iter()
        .map(|s| s.as_u64().expect("a sequence"))
        .collect();
    let expected: Vec<u64> = (1..=seqs.len() as u64).collect();
    assert_eq!(
        seqs, expected,
        "{topic}: every message its publisher counted"
    );
    seqs.len() as u64
}

#[test]
fn a_lockstep_run_records_every_message_of_every_channel() {
    let dir = run_dir("record-lockstep");
    let file = workspace().join("topologies/thesis-avoidance.toml");
    let done = start_file(&dir, &file, &["--mode", "lockstep", "--duration", "6"]).wait(LIMIT);
    let summary = done.assert_ended(0, &[]);
    let rec = &summary["recording"];
    assert_eq!(
        rec["files"],
        serde_json::json!(["recording.mcap"]),
        "{rec:#}"
    );
    assert_eq!(rec["complete"], true, "{rec:#}");
    assert_eq!(rec["lost"], 0, "{rec:#}");

    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let views = dir.join("views.jsonl");
    let v = e2e::mcap_py::read_with(tmp, &dir.join("recording.mcap"), Some(&views));
    assert_eq!(v["truncated"], false);
    assert_eq!(v["attachments"], serde_json::json!(["topology.toml"]));
    // The run and its summary travel with the recording: `run.json` as it was, and
    // the summary as the swarm's end left it (before the recording was closed).
    let meta = &v["metadata"];
    let run: Value = serde_json::from_str(meta["run"]["json"].as_str().expect("run.json")).unwrap();
    let run_file: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(run, run_file);
    assert_eq!(meta["run"]["name"], "thesis-avoidance");
    let inside: Value =
        serde_json::from_str(meta["summary"]["json"].as_str().expect("the summary")).unwrap();
    for key in [
        "name",
        "seed",
        "sim_time_s",
        "final_mean",
        "mean_error_m",
        "contacts",
        "restarts",
    ] {
        assert_eq!(
            inside[key], summary[key],
            "{key} in the recording's summary"
        );
    }
    assert_eq!(
        inside["recording"]["complete"], false,
        "written before the footer"
    );
    let exits = inside["exits"].as_array().unwrap();
    let recorder = exits.iter().find(|e| e["process"] == "recorder").unwrap();
    assert_eq!(recorder["status"], "closing the recording", "{recorder}");
    assert!(exits
        .iter()
        .filter(|e| e["process"] != "recorder")
        .all(|e| e["success"] == true));
    let world: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("world.json")).unwrap()).unwrap();
    // States, ticks and odometry of steps 0..=last, each its publisher's count.
    let steps = world["steps"].as_u64().expect("the world's last step") + 1;
    assert!(steps > 300, "{world}");
    for topic in ["world/state", "clock/tick"] {
        assert_eq!(contiguous(&v, topic), steps, "{topic}");
    }
    for id in 1..=4 {
        assert_eq!(contiguous(&v, &format!("robot/{id}/odometry")), steps);
        // An agent answers every step but the last.
        let cmd = contiguous(&v, &format!("robot/{id}/cmd"));
        assert_eq!(cmd, steps - 1, "robot {id}'s commands");
        contiguous(&v, &format!("robot/{id}/pose"));
        contiguous(&v, &format!("robot/{id}/status"));
    }
    assert_eq!(
        contiguous(&v, "camera/frame"),
        summary["camera_frames"].as_u64().unwrap()
    );
    // The summary's counts are the reader's, channel by channel.
    let channels = rec["channels"].as_object().expect("per channel counts");
    for (topic, c) in channels {
        assert_eq!(c["messages"].as_u64(), Some(count(&v, topic)), "{topic}");
    }
    let raw = v["messages"]
        .as_object()
        .unwrap()
        .keys()
        .filter(|t| !t.starts_with("foxglove/"))
        .count();
    assert_eq!(
        channels.len(),
        raw,
        "every channel of the run, and the views beside them"
    );
    assert!(v["schemas"]["world/state"]
        .as_str()
        .unwrap()
        .starts_with("swarm::WorldStateHeader/"));
    assert_eq!(v["encodings"]["robot/1/cmd"], "bincode");

    // The Foxglove views, as the independent reader found them, are valid under the
    // schemas npm publishes (Foxglove's) and the project's own (`swarm.Figures`).
    for (topic, schema) in [
        ("foxglove/scene/fixed", "foxglove.SceneUpdate"),
        ("foxglove/scene/robots", "foxglove.SceneUpdate"),
        ("foxglove/robot/1/truth", "foxglove.PosesInFrame"),
        ("foxglove/robot/4/estimate", "foxglove.PosesInFrame"),
        ("foxglove/figures", "swarm.Figures"),
    ] {
        assert_eq!(v["schemas"][topic], schema, "{topic}");
        assert_eq!(v["encodings"][topic], "json", "{topic}");
    }
    // The processes' lifecycle: every start (the recorder is ready before the
    // others start) and every exit but the recorder's own, each as a foxglove.Log.
    let events = count(&v, "supervisor/event");
    assert!(
        events >= 12,
        "{events} lifecycle events: {:#}",
        v["messages"]
    );
    assert_eq!(count(&v, "foxglove/log"), events);
    assert_eq!(v["schemas"]["foxglove/log"], "foxglove.Log");
    // Thinned to at most 10 per simulated second, and the last state.
    let scenes = count(&v, "foxglove/scene/robots");
    assert!(
        scenes > 40 && (scenes as f64) <= 6.0 * 10.0 + 2.0,
        "{scenes}"
    );
    let lines = std::fs::read_to_string(&views).unwrap();
    let sent = lines.lines().count();
    let own = workspace().join("recorder/assets/swarm/Figures.json");
    let r = e2e::foxglove_npm::node(tmp, "validate", &[own.display().to_string()], &lines);
    assert_eq!(r["validated"].as_u64(), Some(sent as u64), "{r}");
    assert_eq!(r["failures"], serde_json::json!([]), "{r}");
    assert!(sent as u64 > scenes * 3, "{sent}");

    // The pictures were drawn at the end, from the recording.
    let pictures: Vec<&str> = summary["pictures"]
        .as_array()
        .expect("the pictures' paths")
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(pictures.len(), 5, "{pictures:?}");
    for p in &pictures {
        assert!(Path::new(p).starts_with(dir.join("plots")), "{p}");
        let bytes = std::fs::read(p).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{p}");
    }
    // `supervisor info` counts what the independent reader counts.
    let info = ctl_out(&["info", dir.to_str().unwrap()]);
    let line = info
        .lines()
        .find(|l| l.trim_start().starts_with("world/state "))
        .unwrap_or_else(|| panic!("{info}"));
    assert!(line.contains(&format!(" {steps} msgs")), "{line}");
    assert!(info.contains("run:       thesis-avoidance (seed"), "{info}");

    // Every agent, replayed alone from what its recorded self received, sends the
    // very commands it sent.
    for id in 1..=4 {
        let agent = format!("agent-{id}");
        let said = ctl_out(&["replay", dir.to_str().unwrap(), "--check", &agent]);
        assert!(
            said.contains(&format!(
                "{agent}: all {} commands agree bit for bit",
                steps - 1
            )),
            "{said}"
        );
    }
    // A changed law departs, and the check says where.
    let changed = supervisor(&[
        "replay",
        dir.to_str().unwrap(),
        "--check",
        "agent-2",
        "--set",
        "algorithm.beta=0.2",
    ]);
    let said = String::from_utf8_lossy(&changed.stdout);
    assert_eq!(changed.status.code(), Some(1), "{said}");
    assert!(said.contains("agent-2 with algorithm.beta=0.2: "), "{said}");
    assert!(
        said.contains("commands differ from the recording; the first at step "),
        "{said}"
    );
    // What is not an agent is refused by name.
    let camera = supervisor(&["replay", dir.to_str().unwrap(), "--check", "camera"]);
    let err = String::from_utf8_lossy(&camera.stderr);
    assert_eq!(camera.status.code(), Some(2), "{err}");
    assert!(
        err.contains("\"camera\" is not an agent: --check takes agent-N"),
        "{err}"
    );
    assert!(!dir.join("checks").exists(), "the checks' runs are removed");
}

fn supervisor(args: &[&str]) -> std::process::Output {
    std::process::Command::new(e2e::bin_dir().join("supervisor"))
        .args(args)
        .output()
        .unwrap()
}

/// `supervisor ARGS`' output; it must succeed.
fn ctl_out(args: &[&str]) -> String {
    let out = supervisor(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A realtime run at the wall clock's pace for `duration` simulated seconds, and `extra`.
fn realtime<'a>(duration: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["--mode", "realtime", "--rate", "1", "--duration", duration];
    args.extend_from_slice(extra);
    args
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

#[test]
fn a_killed_recorder_is_restarted_onto_a_second_segment_with_at_most_a_second_lost() {
    let dir = run_dir("record-kill");
    let file = workspace().join("topologies/thesis-circles.toml");
    let sup = start_file(&dir, &file, &realtime(e2e::UNENDING, &[]));
    wait_running(&sup);
    // Running for a while: the first segment has chunks on disk.
    wait_status(&dir, Duration::from_secs(120), "two seconds in", |s| {
        s["sim_time_s"].as_f64().unwrap_or(0.0) > 2.0
    });
    let before = pid_of(&status(&dir), "recorder");
    let killed_at = wall_ns();
    let said = String::from_utf8_lossy(&ctl(&dir, &["kill", "recorder"]).stdout).into_owned();
    assert!(said.contains("sent SIGKILL to recorder"), "{said}");
    wait_status(&dir, Duration::from_secs(120), "recorder back", |s| {
        is_back(s, "recorder", Some(before))
    });
    let sim_at_back = status(&dir)["sim_time_s"].as_f64().unwrap();
    wait_status(&dir, Duration::from_secs(120), "two more seconds", |s| {
        s["sim_time_s"].as_f64().unwrap_or(0.0) > sim_at_back + 2.0
    });
    let summary = shut_down(sup).summary();
    let rec = &summary["recording"];
    assert_eq!(
        rec["files"],
        serde_json::json!(["recording.mcap", "recording.2.mcap"]),
        "{rec:#}"
    );
    // The killed life left a segment without footer; the reader still reads it.
    let first = read(&dir.join("recording.mcap"));
    let second = read(&dir.join("recording.2.mcap"));
    assert_eq!(first["truncated"], true);
    assert_eq!(second["truncated"], false);
    assert!(count(&first, "world/state") > 0 && count(&second, "world/state") > 0);
    let first_last = first["log_time"][1].as_u64().unwrap();
    let second_first = second["log_time"][0].as_u64().unwrap();
    assert!(first_last < killed_at && killed_at < second_first);
    // What the kill cost: what the dead recorder had not flushed (a chunk is closed
    // at least once a second, at its next look at the channels, every 5 ms).
    let lost_s = (killed_at - first_last) as f64 / 1e9;
    assert!(
        lost_s <= 1.5,
        "{lost_s:.3} s of messages before the kill are missing"
    );
    // A realtime recording cannot be checked step by step: a clear error.
    let check = supervisor(&["replay", dir.to_str().unwrap(), "--check", "agent-1"]);
    let err = String::from_utf8_lossy(&check.stderr);
    assert_eq!(check.status.code(), Some(2), "{err}");
    assert!(err.contains("is a realtime recording"), "{err}");
    eprintln!(
        "recorder killed: {lost_s:.3} s before the kill lost, {:.3} s between segments",
        (second_first - first_last) as f64 / 1e9
    );
}

/// `supervisor info`'s wall-clock duration of the recording in `dir`, in seconds.
fn recorded_wall_s(dir: &Path) -> f64 {
    let info = ctl_out(&["info", dir.to_str().unwrap()]);
    let line = info
        .lines()
        .find(|l| l.starts_with("duration:"))
        .unwrap_or_else(|| panic!("{info}"));
    line["duration:".len()..]
        .split_whitespace()
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{line}"))
}

#[test]
fn a_realtime_recording_replayed_at_twice_its_rate_is_seen_again_on_every_channel() {
    let dir = run_dir("record-rt");
    let file = workspace().join("topologies/thesis-circles.toml");
    let done = start_file(&dir, &file, &realtime("3", &["--no-plot"])).wait(LIMIT);
    let original = done.assert_ended(0, &[]);
    let recorded_s = recorded_wall_s(&dir);
    assert!(recorded_s > 2.0, "{recorded_s}");

    let replay_dir = run_dir("replay-rt");
    let sup = e2e::Supervisor::start(
        &[
            "replay",
            dir.to_str().unwrap(),
            "--rate",
            "2",
            "--quiet",
            "--run-dir",
            replay_dir.to_str().unwrap(),
        ],
        &replay_dir,
    );
    let replayed = sup.wait(LIMIT);
    e2e::assert_nothing_left(&replay_dir);
    assert!(replayed.status.success(), "{}", replayed.stderr);
    let summary = replayed.summary();
    // The run seen again: the same last state, so the same final poses.
    assert_eq!(summary["final_poses"], original["final_poses"]);
    assert_eq!(summary["sim_time_s"], original["sim_time_s"]);
    // Paced by the recording's clock at twice its rate: never faster than that.
    let wall = summary["wall_time_s"].as_f64().unwrap();
    assert!(
        wall >= recorded_s / 2.0 - 0.05,
        "{wall} s for {recorded_s} s recorded"
    );
    eprintln!("replay at rate 2: {wall:.2} s wall for {recorded_s:.2} s recorded");
    // `supervisor latency` of the replay lists every channel recorded, each message
    // of it sent again.
    let latency: Value =
        serde_json::from_str(&std::fs::read_to_string(replay_dir.join("latency.json")).unwrap())
            .unwrap();
    let sent: std::collections::BTreeMap<&str, u64> = latency["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["channel"].as_str().unwrap(),
                c["sent"].as_u64().unwrap_or(0),
            )
        })
        .collect();
    let recorded = original["recording"]["channels"].as_object().unwrap();
    for (channel, c) in recorded {
        if channel == "driver/goal" || channel == "supervisor/event" {
            continue; // the replay's own supervisor publishes its goal and its events
        }
        assert_eq!(
            sent.get(channel.as_str()).copied(),
            c["messages"].as_u64(),
            "{channel}"
        );
    }
}

#[test]
fn a_run_in_a_used_directory_records_itself_alone() {
    let dir = run_dir("record-reused");
    let file = workspace().join("topologies/thesis-avoidance.toml");
    let args = ["--mode", "lockstep", "--duration", "1"];
    let first = start_file(&dir, &file, &args)
        .wait(LIMIT)
        .assert_ended(0, &[]);
    // A leftover of a dead run besides: a later segment and a stale world report.
    std::fs::copy(dir.join("recording.mcap"), dir.join("recording.2.mcap")).unwrap();
    let again = start_file(&dir, &file, &["--mode", "lockstep", "--duration", "2"]).wait(LIMIT);
    assert!(
        again
            .stderr
            .contains("the previous run's results were removed (7 files)"),
        "{}",
        again.stderr
    );
    let summary = again.assert_ended(0, &[]);
    let rec = &summary["recording"];
    assert_eq!(
        rec["files"],
        serde_json::json!(["recording.mcap"]),
        "{rec:#}"
    );
    assert!(!dir.join("recording.2.mcap").exists());
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let v = e2e::mcap_py::read(tmp, &dir.join("recording.mcap"));
    // This run's 2 s only: its ticks counted from 1, as many as its steps.
    let world: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("world.json")).unwrap()).unwrap();
    assert_ne!(summary["sim_time_s"], first["sim_time_s"]);
    assert_eq!(world["sim_time_s"], summary["sim_time_s"], "{world}");
    assert_eq!(
        contiguous(&v, "clock/tick"),
        world["steps"].as_u64().unwrap() + 1
    );
    let inside: Value =
        serde_json::from_str(v["metadata"]["summary"]["json"].as_str().unwrap()).unwrap();
    assert_eq!(
        inside["sim_time_s"], summary["sim_time_s"],
        "this run's summary, not the last one's"
    );
}

/// A full disk: the run directory on a 3 MiB tmpfs of a mount namespace of its own
/// (`unshare`, so that no mount outlives the test), copied out before the namespace
/// ends. The lockstep recording fills it about 15 s into the run, whatever the load.
#[test]
fn a_full_disk_stops_the_recording_and_says_why_and_the_swarm_runs_on() {
    let dir = run_dir("record-full-disk");
    let (disk, out) = (dir.join("disk"), dir.join("out"));
    std::fs::create_dir_all(&disk).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    let file = workspace().join("topologies/thesis-avoidance.toml");
    let supervisor = e2e::bin_dir().join("supervisor");
    let script = format!(
        "mount -t tmpfs -o size=3m tmpfs {disk} && {sup} run {file} --mode lockstep --duration 60 --no-plot --quiet --run-dir {disk}/run; rc=$?; cp -r {disk}/run/. {out}/; exit $rc",
        disk = disk.display(),
        sup = supervisor.display(),
        file = file.display(),
        out = out.display(),
    );
    let args = ["--user", "--map-root-user", "--mount", "sh", "-c", &script];
    let ran = e2e::Supervisor::start_program(Path::new("unshare"), &args, &dir).wait(LIMIT);
    let said = format!("{}{}", ran.stdout, ran.stderr);
    assert_eq!(ran.status.code(), Some(0), "{said}");
    let read = |name: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(name)).expect(name)).unwrap()
    };
    let summary = read("summary.json");
    let world = read("world.json");
    // The swarm ran its whole minute, every process to a clean exit.
    assert_eq!(summary["sim_time_s"], world["sim_time_s"]);
    assert!(world["sim_time_s"].as_f64().unwrap() >= 60.0, "{world}");
    for e in summary["exits"].as_array().unwrap() {
        assert_eq!(e["success"], true, "{e}");
    }
    // The summary says why the recording stopped.
    let rec = &summary["recording"];
    assert_eq!(rec["complete"], false, "{rec:#}");
    let errors = rec["errors"].as_array().unwrap();
    assert_eq!(errors.len(), 1, "{rec:#}");
    assert!(
        errors[0]
            .as_str()
            .unwrap()
            .contains("No space left on device"),
        "{rec:#}"
    );
    assert!(said.contains("No space left on device"), "{said}");
    assert!(
        !out.join("recording.reserve").exists(),
        "the reserve given back"
    );
    // What the file holds, the report counts: channel by channel, to the message.
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let v = e2e::mcap_py::read(tmp, &out.join("recording.mcap"));
    assert_eq!(v["truncated"], true, "no footer on a full disk");
    let channels = rec["channels"].as_object().expect("per channel counts");
    assert!(channels.len() > 20, "{rec:#}");
    for (topic, c) in channels {
        assert_eq!(v["messages"][topic], c["messages"], "{topic}");
    }
    let ticks = v["messages"]["clock/tick"].as_u64().unwrap();
    assert!(
        ticks > 300 && ticks < world["steps"].as_u64().unwrap(),
        "{ticks} ticks on disk"
    );
}
