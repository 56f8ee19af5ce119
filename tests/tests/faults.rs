//! Faults a hostile tester found, each pinned on real processes: a paused process
//! (SIGSTOP, then SIGCONT) stays in the run, which ends as it would have without the
//! pause; a second supervisor on a live run directory is refused; a one-robot
//! lockstep run ends with its figures; a full disk loses nothing the terminal can
//! show and leaves nothing in `/dev/shm`; clients that never read their answers hold
//! up neither `status` nor a restart.
//!
//! Assertions are on what the system guarantees (lockstep results bit for bit,
//! exit codes, what is on record), with bounded waits; the one bound on a duration
//! is the issue's own: `status` answers within a second beside hostile clients,
//! where it took twenty before.

use e2e::{
    assert_nothing_left, bin_dir, ctl, is_back, kill, number as f, patient_topology, pid_of,
    proc_state, roots_naming, row, run_dir, shm_files, shut_down, start_file, status, wait_running,
    wait_status, wait_steady, wait_until, workspace, Finished, Supervisor,
};
use serde_json::Value;
use std::io::Write;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(900);
/// Bound on anything the test waits for (the swarm's own waits are milliseconds).
const BACK: Duration = Duration::from_secs(60);

/// Every process's pid, by name.
fn pids(s: &Value) -> Vec<(String, u64)> {
    s["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .map(|p| {
            (
                p["name"].as_str().expect("a name").to_string(),
                p["pid"].as_u64().unwrap_or(0),
            )
        })
        .collect()
}

/// A run that ended by itself: its exit code 0, every process's last life clean,
/// nothing left behind.
fn completed(done: &Finished) -> Value {
    assert_nothing_left(&done.run_dir);
    done.assert_ended(0, &[])
}

/// Stops `pid` and waits until the kernel has it stopped.
fn stop(pid: u64) {
    kill(pid, libc::SIGSTOP);
    wait_until(BACK, "the process stopped", || {
        proc_state(pid as u32) == Some('T')
    });
}

/// Stops `pid`, waits until the kernel has it stopped, holds it for `hold`,
/// continues it and waits until it runs again.
fn pause(pid: u64, hold: Duration) {
    stop(pid);
    std::thread::sleep(hold);
    kill(pid, libc::SIGCONT);
    wait_until(BACK, "the process running again", || {
        proc_state(pid as u32) != Some('T')
    });
}

const VICTIMS: [&str; 3] = ["world", "camera", "agent-2"];

#[test]
fn stopping_and_continuing_any_process_in_lockstep_changes_nothing() {
    // No pause of this test comes near the bounded wait (a patient run's), so that
    // the run must end bit for bit as the same run without pauses.
    let dir = run_dir("pause-lockstep-ref");
    let file = patient_topology(&dir, "thesis-avoidance.toml", "");
    let reference = completed(&start_file(&dir, &file, &["--duration", "1200"]).wait(LIMIT));

    let dir = run_dir("pause-lockstep");
    let file = patient_topology(&dir, "thesis-avoidance.toml", "");
    let sup = start_file(&dir, &file, &["--duration", "1200"]);
    wait_running(&sup);
    let before = pids(&status(&dir));
    for round in 0..60 {
        let victim = VICTIMS[round % 3];
        let s = status(&dir);
        let t0 = f(&s, "sim_time_s");
        let pid = pid_of(&s, victim);
        stop(pid);
        if round < VICTIMS.len() {
            // Shown as paused while it is, not as running with a frozen rate.
            let s = status(&dir);
            assert_eq!(row(&s, victim)["state"], "paused", "{s:#}");
            assert!(row(&s, victim)["msgs_per_s"].is_null(), "{s:#}");
        }
        std::thread::sleep(Duration::from_millis(20));
        kill(pid, libc::SIGCONT);
        // The run goes on past where it stood: the victim is back at work.
        wait_status(&dir, BACK, "simulated time moving on", |s| {
            f(s, "sim_time_s") > t0 && row(s, victim)["state"] == "running"
        });
    }
    assert_eq!(pids(&status(&dir)), before, "nobody left or was replaced");
    let paused = completed(&sup.wait(LIMIT));
    assert!(paused["restarts"].as_array().unwrap().is_empty());
    assert_eq!(
        e2e::without_wall_clock(paused),
        e2e::without_wall_clock(reference)
    );
}

#[test]
fn stopping_and_continuing_any_process_in_realtime_keeps_the_run_and_its_figures() {
    let dir = run_dir("pause-realtime");
    let file = workspace().join("topologies/thesis-circles.toml");
    // As `creates_in_realtime_converge_within_the_duration`, paused 60 times.
    let sup = start_file(&dir, &file, &["--mode", "realtime", "--rate", "1"]);
    wait_running(&sup);
    let before = pids(&status(&dir));
    for round in 0..60 {
        let victim = VICTIMS[round % 3];
        let pid = pid_of(&status(&dir), victim);
        // Longer than the world's 5 periods of slack (75 ms) plus one period:
        // a paused world always resumes its schedule from now.
        pause(pid, Duration::from_millis(200));
    }
    let s = status(&dir);
    assert_eq!(pids(&s), before, "nobody left or was replaced: {s:#}");
    let s = completed(&sup.wait(LIMIT));
    assert!(s["restarts"].as_array().unwrap().is_empty(), "{s:#}");
    // The scenario's criterion, as without pauses (its law has no avoidance: its
    // robots touch near the optimum, paused or not).
    assert!(f(&s, "mean_error_m") <= 0.10, "{s:#}");
    assert_eq!(s["missed_commands"], 0, "{s:#}");
    // The world, paused, went on from its schedule started again, not by racing
    // through the periods it missed.
    let world = std::fs::read_to_string(dir.join("logs/world.log")).unwrap();
    assert!(
        world.contains("behind the wall clock"),
        "the world's pauses are in its log:\n{world}"
    );
}

#[test]
fn a_process_paused_when_asked_to_leave_still_leaves_cleanly() {
    // The supervisor follows its SIGTERM with a SIGCONT, so that a paused process can
    // leave; and the SIGCONT does not erase the request (see swarm's
    // `termination_signals` test for the order in which a running one catches them).
    let dir = run_dir("pause-then-leave");
    let file = workspace().join("topologies/thesis-circles.toml");
    let sup = start_file(&dir, &file, &["--duration", "3600"]);
    wait_running(&sup);
    wait_steady(&dir);
    // `stop` of one paused agent: it leaves, and cleanly.
    let agent = pid_of(&status(&dir), "agent-2");
    stop(agent);
    let out = ctl(&dir, &["stop", "agent-2"]);
    assert!(out.status.success(), "{out:?}");
    let s = wait_status(&dir, BACK, "agent-2 stopped", |s| {
        row(s, "agent-2")["state"] == "stopped"
    });
    assert_eq!(row(&s, "agent-2")["last_exit"], "exited 0", "{s:#}");
    // The end of the run with the world, the camera and an agent paused: each leaves
    // within the grace, with its report, not killed after it.
    for name in ["world", "camera", "agent-1"] {
        stop(pid_of(&s, name));
    }
    let out = ctl(&dir, &["shutdown"]);
    assert!(out.status.success(), "{out:?}");
    let done = sup.wait(LIMIT);
    assert_nothing_left(&dir);
    let summary = done.assert_ended(0, &[]);
    assert!(dir.join("world.json").is_file(), "{summary:#}");
    assert!(dir.join("camera.json").is_file(), "{summary:#}");
}

#[test]
fn a_second_supervisor_on_a_live_run_directory_is_refused_and_the_first_goes_on() {
    let dir = run_dir("two-supervisors");
    let file = workspace().join("topologies/thesis-circles.toml");
    let sup = start_file(&dir, &file, &["--duration", "3600"]);
    wait_running(&sup);
    let run_json = std::fs::read(dir.join("run.json")).unwrap();
    let topology = std::fs::read(dir.join("topology.toml")).unwrap();
    let before = pids(&status(&dir));
    let out = Command::new(bin_dir().join("supervisor"))
        .arg("run")
        .arg(workspace().join("topologies/thesis-ellipses.toml"))
        .arg("--run-dir")
        .arg(&dir)
        .arg("--quiet")
        .env("SWARM_BIN_DIR", bin_dir())
        .output()
        .expect("a second supervisor");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let canonical = dir.canonicalize().unwrap();
    assert!(
        err.contains(&format!(
            "{} belongs to a running supervisor (pid {})",
            canonical.display(),
            sup.pid()
        )),
        "{err}"
    );
    // The first run's files and processes are as they were.
    assert_eq!(std::fs::read(dir.join("run.json")).unwrap(), run_json);
    assert_eq!(std::fs::read(dir.join("topology.toml")).unwrap(), topology);
    assert_eq!(pids(&status(&dir)), before);
    assert_eq!(roots_naming(&canonical).len(), 1, "one run root");
    // Every shared-memory file of the run is its owner's alone.
    let run: Value = serde_json::from_slice(&run_json).unwrap();
    let files = shm_files(run["prefix"].as_str().unwrap());
    assert!(!files.is_empty());
    for file in files {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&file).unwrap().permissions().mode();
        assert_eq!(mode & 0o077, 0, "{} is mode {mode:o}", file.display());
    }
    let s = shut_down(sup).summary();
    assert!(s["restarts"].as_array().unwrap().is_empty());
}

#[test]
fn a_lone_robot_in_lockstep_reaches_its_region_and_has_no_closest_approach() {
    let dir = run_dir("one-robot");
    let file = dir.join("one-robot.toml");
    std::fs::write(
        &file,
        r#"# One Create alone: no pair of robots, so no closest approach.
name = "one-robot"
seed = 3
units = "mm"

[time]
mode = "lockstep"
duration = 120

[field]
size = [4000, 4000]

[robot_model]
kind = "create"

[algorithm]
law = "scaled"
alpha = 20
beta = 0.1
lookahead = 170

[[robot]]
id = 1
start = [1000, 1000]
region = { circle = { center = [2500, 2500], radius = 300 } }

[graph]
edges = []
"#,
    )
    .unwrap();
    let done = start_file(&dir, &file, &[]).wait(LIMIT);
    let s = completed(&done);
    // The world's own report was read (before, its null closest approach was not).
    assert!(
        !done.stderr.contains("wrote no final report"),
        "{}",
        done.stderr
    );
    assert!(
        done.stdout
            .starts_with("one-robot: 1 robot, lockstep, 120.00 s simulated"),
        "{}",
        done.stdout
    );
    assert!(s["min_separation_m"].is_null(), "{s:#}");
    assert_eq!(s["robots"], 1);
    // In its region (a 300 mm circle about the optimum).
    assert!(f(&s, "max_robot_error_m") <= 0.30, "{s:#}");
    let world: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("world.json")).unwrap()).unwrap();
    assert!(world["min_separation_m"].is_null(), "{world:#}");
}

/// A run whose directory is a tmpfs of `size` (`4k`, `1m`): the supervisor runs in
/// a mount namespace of its own (`unshare --mount`), so the mount goes with it
/// whatever happens; when it ends, the script copies the run directory out to
/// `<test dir>/copy` for the test to look at.
struct TinyDisk {
    sup: Supervisor,
    /// The run directory, as the supervisor sees it.
    run: PathBuf,
    copy: PathBuf,
}

fn on_tiny_disk(test: &str, size: &str, extra: &[&str]) -> TinyDisk {
    let dir = run_dir(test);
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let run = disk.join("run");
    let copy = dir.join("copy");
    let file = workspace().join("topologies/thesis-circles.toml");
    let script = format!(
        "mount -t tmpfs -o size={size} swarm-test {disk} || exit 99\n\
         mkdir {run}\n\
         \"$0\" run {file} --run-dir {run} --quiet \"$@\"\n\
         rc=$?\n\
         cp -a {run} {copy}\n\
         exit $rc",
        disk = disk.display(),
        run = run.display(),
        file = file.display(),
        copy = copy.display(),
    );
    let supervisor = bin_dir().join("supervisor");
    let mut args = vec![
        "--mount",
        "--propagation",
        "private",
        "sh",
        "-c",
        &script,
        supervisor.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let sup = Supervisor::start_program(Path::new("/usr/bin/unshare"), &args, &dir);
    TinyDisk { sup, run, copy }
}

/// Files the supervisor left in the copied run directory: no temporary file, and
/// every JSON file whole.
fn assert_files_whole(copy: &Path) {
    for e in std::fs::read_dir(copy).expect("the run directory was copied") {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp-"), "a temporary file was left: {name}");
        if name.ends_with(".json") {
            let text = std::fs::read_to_string(e.path()).unwrap();
            assert!(
                serde_json::from_str::<Value>(&text).is_ok(),
                "{name} is not whole: {text:?}"
            );
        }
    }
}

#[test]
fn a_run_directory_too_small_for_the_topology_is_refused_naming_the_file_and_leaves_nothing() {
    let t = on_tiny_disk("disk-4k", "4k", &["--duration", "5"]);
    let done = t.sup.wait(BACK);
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    assert!(
        done.stderr.contains(&format!(
            "writing {}/topology.toml: No space left on device",
            t.run.display()
        )),
        "{}",
        done.stderr
    );
    assert!(roots_naming(&t.run).is_empty(), "left in /dev/shm");
    assert!(e2e::processes_naming(t.run.to_str().unwrap()).is_empty());
    assert_files_whole(&t.copy);
}

#[test]
fn a_disk_that_fills_during_the_run_loses_no_figure_from_the_terminal_and_leaves_nothing() {
    // Unrecorded: a recorder gives back the space it holds when its writes fail, and
    // the summary would then be written (`recording.rs` has that run).
    let t = on_tiny_disk("disk-full", "1m", &["--duration", "6", "--no-record"]);
    wait_running(&t.sup);
    // The supervisor's view of the tmpfs, through its mount namespace.
    let inside = PathBuf::from(format!("/proc/{}/root", t.sup.pid()))
        .join(t.run.strip_prefix("/").expect("an absolute run directory"));
    let run: Value =
        serde_json::from_str(&std::fs::read_to_string(inside.join("run.json")).unwrap()).unwrap();
    let prefix = run["prefix"].as_str().unwrap().to_string();
    // Fill what is left of the disk.
    let mut filler = std::fs::File::create(inside.join("filler")).unwrap();
    let chunk = vec![0u8; 4096];
    let full = loop {
        if let Err(e) = filler.write_all(&chunk) {
            break e;
        }
    };
    assert_eq!(full.raw_os_error(), Some(libc::ENOSPC), "{full}");
    drop(filler);
    let done = t.sup.wait(LIMIT);
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    // The summary is on the terminal, whole.
    assert!(
        done.stdout
            .starts_with("thesis-circles: 4 robots, realtime, 6."),
        "{}",
        done.stdout
    );
    for line in ["closest approach", "camera:", "latency ("] {
        assert!(done.stdout.contains(line), "{line} in:\n{}", done.stdout);
    }
    // The camera could not write its report: its last frame's totals stand in.
    assert!(!done.stdout.contains("camera: 0 frames"), "{}", done.stdout);
    assert!(
        done.stdout.contains(&format!(
            "summary: {}/summary.json could not be written",
            t.run.display()
        )),
        "{}",
        done.stdout
    );
    // Each file it could not write is named.
    for file in ["summary.json", "latency.json"] {
        let said = format!(
            "writing {}/{file}: No space left on device",
            t.run.display()
        );
        assert!(done.stderr.contains(&said), "{said} in:\n{}", done.stderr);
    }
    assert!(shm_files(&prefix).is_empty(), "left in /dev/shm");
    assert!(roots_naming(&t.run).is_empty(), "a root left in /dev/shm");
    assert!(e2e::processes_naming(t.run.to_str().unwrap()).is_empty());
    assert_files_whole(&t.copy);
}

/// Connects to the control socket of `dir` (through the directory's descriptor:
/// a socket path has at most 107 bytes).
fn connect(dir: &Path) -> UnixStream {
    let d = std::fs::File::open(dir).unwrap();
    use std::os::fd::AsRawFd;
    let path = format!("/proc/self/fd/{}/control.sock", d.as_raw_fd());
    UnixStream::connect(path).expect("connecting to the control socket")
}

/// `supervisor latency --pairs`'s request: the largest answer there is.
const LATENCY_PAIRS: &[u8] = b"{\"verb\":\"latency\",\"pairs\":true}\n";

#[test]
fn clients_that_never_read_their_answers_hold_up_neither_status_nor_a_restart() {
    let dir = run_dir("hostile-clients");
    let file = workspace().join("topologies/load-32.toml");
    let sup = start_file(&dir, &file, &["--duration", "3600"]);
    wait_running(&sup);
    // The answer must outgrow a socket's send buffer, or no write could block.
    let buffer: usize = std::fs::read_to_string("/proc/sys/net/core/wmem_default")
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let ask = || {
        use std::io::Read;
        let mut c = connect(&dir);
        c.write_all(LATENCY_PAIRS).unwrap();
        let mut answer = Vec::new();
        c.read_to_end(&mut answer).unwrap();
        answer.len()
    };
    // Half as much again, so that every hostile client's answer outgrows it.
    wait_until(
        BACK,
        "a latency profile larger than a socket buffer",
        || ask() > buffer * 3 / 2,
    );
    let hostile: Vec<UnixStream> = (0..50)
        .map(|_| {
            let mut c = connect(&dir);
            c.write_all(LATENCY_PAIRS).unwrap();
            c
        })
        .collect();
    let asked = Instant::now();
    let s = status(&dir);
    let took = asked.elapsed();
    assert!(took < Duration::from_secs(1), "status took {took:?}");
    // A death is handled at once, and its line reaches the terminal.
    let pid = pid_of(&s, "agent-7");
    kill(pid, libc::SIGKILL);
    wait_status(&dir, BACK, "agent-7 back", |s| {
        is_back(s, "agent-7", Some(pid))
    });
    let said = format!("agent-7 (pid {pid}) killed by SIGKILL");
    let err = std::fs::read_to_string(dir.join("supervisor.err")).unwrap();
    assert!(err.contains(&said), "{said} in:\n{err}");
    drop(hostile);
    let s = shut_down(sup).summary();
    assert_eq!(s["restarts"].as_array().unwrap().len(), 1);
}
