//! Harness for the end-to-end tests: runs the real supervisor binary, which starts
//! the real world, camera and agent processes over real shared memory, and checks
//! afterwards that nothing of the run is left: no process, no `/dev/shm` file.
//!
//! The binaries are the ones cargo built beside the test executable
//! (`target/<profile>/`); `cargo test --workspace` builds them because every
//! process crate has integration tests of its own.

pub mod foxglove_npm;
pub mod mcap_py;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

/// The directory of the running executable: for the bench binaries, `target/<profile>/`,
/// where the process binaries are too.
pub fn own_dir() -> PathBuf {
    std::env::current_exe()
        .expect("own path")
        .parent()
        .expect("a directory")
        .to_path_buf()
}

/// `target/<profile>/`, where cargo put the process binaries.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>/deps/<test>")
        .to_path_buf();
    for b in ["supervisor", "world", "camera", "agent", "recorder"] {
        assert!(
            dir.join(b).exists(),
            "{} is missing: run the tests with `cargo test --workspace`",
            dir.join(b).display()
        );
    }
    dir
}

/// A fresh run directory for one test.
pub fn run_dir(test: &str) -> PathBuf {
    let dir = bin_dir()
        .join("e2e-runs")
        .join(format!("{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("creating the run directory");
    dir
}

/// A `--duration` no test outlives, for lockstep runs (which go as fast as the
/// machine allows) that a test ends itself with `supervisor shutdown`: simulated
/// seconds, some thirty years.
pub const UNENDING: &str = "1000000000";

/// A running supervisor. Dropping it (also when a test panics) stops it: SIGTERM,
/// a grace period, SIGKILL; then the run is checked for leftovers.
pub struct Supervisor {
    child: Option<Child>,
    pub run_dir: PathBuf,
}

/// What a finished run left.
pub struct Finished {
    pub status: std::process::ExitStatus,
    pub stdout: String,
    pub stderr: String,
    pub run_dir: PathBuf,
}

impl Finished {
    /// `summary.json`, parsed.
    pub fn summary(&self) -> serde_json::Value {
        let path = self.run_dir.join("summary.json");
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e}\nstdout:\n{}\nstderr:\n{}",
                path.display(),
                self.stdout,
                self.stderr
            )
        });
        serde_json::from_str(&text).expect("summary.json is JSON")
    }
}

impl Supervisor {
    /// Starts `supervisor ARGS...` with its output captured to files in the run directory.
    pub fn start(args: &[&str], run_dir: &Path) -> Supervisor {
        Supervisor::start_program(&bin_dir().join("supervisor"), args, run_dir)
    }

    /// Starts `program ARGS...` (the supervisor, or a wrapper that starts it) as
    /// [`Supervisor::start`] does.
    pub fn start_program(program: &Path, args: &[&str], run_dir: &Path) -> Supervisor {
        let out = std::fs::File::create(run_dir.join("supervisor.out")).expect("stdout file");
        let err = std::fs::File::create(run_dir.join("supervisor.err")).expect("stderr file");
        let child = Command::new(program)
            .args(args)
            .current_dir(workspace())
            .env("SWARM_BIN_DIR", bin_dir())
            .env_remove("CARGO")
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .expect("starting the supervisor");
        Supervisor {
            child: Some(child),
            run_dir: run_dir.to_path_buf(),
        }
    }

    /// The supervisor's pid.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().expect("running").id()
    }

    /// Waits for the supervisor to end, at most `limit` (then it is stopped and the test fails).
    pub fn wait(mut self, limit: Duration) -> Finished {
        let deadline = Instant::now() + limit;
        let mut child = self.child.take().expect("not waited yet");
        let status = loop {
            if let Some(s) = child.try_wait().expect("try_wait") {
                break s;
            }
            if Instant::now() > deadline {
                stop(&mut child);
                panic!(
                    "supervisor still running after {limit:?}; stderr:\n{}",
                    read(&self.run_dir.join("supervisor.err"))
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        Finished {
            status,
            stdout: read(&self.run_dir.join("supervisor.out")),
            stderr: read(&self.run_dir.join("supervisor.err")),
            run_dir: self.run_dir.clone(),
        }
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}

fn stop(child: &mut Child) {
    // SAFETY: plain kill(2) on our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            stop(&mut c);
        }
    }
}

/// Starts a scenario file of `topologies/` with extra flags, in a fresh run directory.
pub fn start_scenario(test: &str, file: &str, extra: &[&str]) -> Supervisor {
    let dir = run_dir(test);
    start_file(&dir, &workspace().join("topologies").join(file), extra)
}

/// Runs a scenario file of `topologies/` to the end with extra flags.
pub fn run_scenario(test: &str, file: &str, extra: &[&str], limit: Duration) -> Finished {
    let sup = start_scenario(test, file, extra);
    let dir = sup.run_dir.clone();
    let finished = sup.wait(limit);
    assert_nothing_left(&dir);
    finished
}

/// Waits (at most `limit`, else the test fails saying `what`) until `done()`.
pub fn wait_until(limit: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + limit;
    while !done() {
        assert!(Instant::now() < deadline, "{what} within {limit:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Waits until the supervisor says the swarm runs (every process ready, started).
pub fn wait_running(sup: &Supervisor) {
    let err = sup.run_dir.join("supervisor.err");
    wait_until(Duration::from_secs(120), "the swarm starts", || {
        std::fs::read_to_string(&err)
            .unwrap_or_default()
            .contains("ready: running")
    });
}

/// Processes whose command line names `needle`.
pub fn processes_naming(needle: &str) -> Vec<(u32, String)> {
    let mut found = Vec::new();
    let Ok(proc_dir) = std::fs::read_dir("/proc") else {
        return found;
    };
    for e in proc_dir.filter_map(|e| e.ok()) {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() {
            continue;
        }
        let Ok(raw) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmdline = String::from_utf8_lossy(&raw).replace('\0', " ");
        if cmdline.contains(needle) {
            found.push((pid, cmdline));
        }
    }
    found
}

/// Asserts that no process of the run in `dir` is alive and that none of its
/// shared-memory files is in `/dev/shm` (waiting a bounded time for exits). The run
/// must have started: its `run.json` (which names its prefix and root) must be
/// there, or the check fails; for a start that was refused, see
/// [`assert_no_run_started`].
pub fn assert_nothing_left(dir: &Path) {
    assert_no_process_naming(dir);
    let path = dir.join(swarm::run::RUN_FILE);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}: a run that started has a run.json; without it nothing can be checked.\nsupervisor stderr:\n{}",
            path.display(),
            read(&dir.join("supervisor.err"))
        )
    });
    let run: serde_json::Value = serde_json::from_str(&text).expect("run.json is JSON");
    let prefix = run["prefix"].as_str().expect("a prefix").to_string();
    assert!(!prefix.is_empty(), "run.json has an empty prefix: {run}");
    let left: Vec<String> = shm_names()
        .into_iter()
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    let root = run["root"].as_str().expect("a root");
    assert!(
        !Path::new(root).exists(),
        "iceoryx2 root {root} left behind"
    );
    let roots = roots_naming(dir);
    assert!(
        roots.is_empty(),
        "run roots naming {}: {roots:?}",
        dir.display()
    );
}

/// Asserts that no run was ever started under `dir` (a start the supervisor
/// refused, say): no `run.json` anywhere under it, no process naming it, and no run
/// root in `/dev/shm` (those name their run directory) pointing into it.
pub fn assert_no_run_started(dir: &Path) {
    assert_no_process_naming(dir);
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            assert!(
                e.file_name() != swarm::run::RUN_FILE,
                "{} exists: a run was started",
                p.display()
            );
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(p);
            }
        }
    }
    let roots = roots_naming(dir);
    assert!(
        roots.is_empty(),
        "run roots naming {}: {roots:?}",
        dir.display()
    );
}

/// Waits (bounded) until no process names `dir` on its command line.
fn assert_no_process_naming(dir: &Path) {
    let needle = dir.to_string_lossy().into_owned();
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut alive = processes_naming(&needle);
    while !alive.is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
        alive = processes_naming(&needle);
    }
    assert!(
        alive.is_empty(),
        "processes of the run still alive: {alive:?}"
    );
}

/// The names in `/dev/shm`.
fn shm_names() -> Vec<String> {
    std::fs::read_dir(swarm::run::SHM_DIR)
        .expect("/dev/shm is readable")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

/// Run roots (and roots being made) in `/dev/shm` whose `run_dir` file points into `dir`.
pub fn roots_naming(dir: &Path) -> Vec<PathBuf> {
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    shm_names()
        .into_iter()
        .filter(|n| n.starts_with("swarm-run-") || n.starts_with("swarm-stage-"))
        .map(|n| Path::new(swarm::run::SHM_DIR).join(n))
        .filter(|root| {
            std::fs::read(root.join("run_dir"))
                .is_ok_and(|raw| Path::new(&*String::from_utf8_lossy(&raw)).starts_with(&dir))
        })
        .collect()
}

/// The processes of the run in `dir`, as its topology names them: `world`, `camera`
/// (when it has one), `agent-N` for every robot, `recorder` (when it records).
pub fn process_names(dir: &Path) -> Vec<String> {
    let spec = swarm::run::RunSpec::load(dir).expect("the run's run.json");
    let topo = spec.topology().expect("the run's topology");
    let mut names = vec!["world".to_string()];
    if topo.camera.enabled {
        names.push("camera".into());
    }
    names.extend(topo.robots.iter().map(|r| format!("agent-{}", r.id)));
    if !topo.driver.is_empty() {
        names.push("driver".into());
    }
    if topo.record.enabled {
        names.push("recorder".into());
    }
    names
}

/// A summary without what depends on the wall clock or the run directory, for runs
/// that repeat to the last bit: its duration, the recording's counts (statuses beat
/// in wall-clock time, so their number is the wall clock's), the pictures' paths.
pub fn without_wall_clock(mut s: serde_json::Value) -> serde_json::Value {
    let o = s.as_object_mut().expect("a summary is an object");
    o.remove("wall_time_s");
    o.remove("recording");
    // Paths into the run's own directory.
    o.remove("pictures");
    s
}

/// A process whose last life is expected to end otherwise than `exited 0`.
#[derive(Debug, Clone, Copy)]
pub struct LastLife<'a> {
    pub process: &'a str,
    /// Its `status` in `summary.json`'s `exits`: `killed by SIGKILL`, ...
    pub status: &'a str,
    pub success: bool,
}

impl Finished {
    /// Asserts how the run ended: the supervisor's exit code is `code`, and
    /// `summary.json` lists every process of the run in `exits`, each `exited 0`
    /// and a success but those in `unusual`, which ended as said. Returns the summary.
    pub fn assert_ended(&self, code: i32, unusual: &[LastLife]) -> serde_json::Value {
        assert_eq!(
            self.status.code(),
            Some(code),
            "the supervisor's exit status ({}); stderr:\n{}",
            self.status,
            self.stderr
        );
        let summary = self.summary();
        let exits = summary["exits"].as_array().expect("exits in summary.json");
        let listed: Vec<&str> = exits
            .iter()
            .map(|e| e["process"].as_str().expect("a process name"))
            .collect();
        assert_eq!(
            listed,
            process_names(&self.run_dir),
            "every process of the run, once: {summary:#}"
        );
        for u in unusual {
            assert!(
                listed.contains(&u.process),
                "{} is not a process of the run",
                u.process
            );
        }
        for e in exits {
            let name = e["process"].as_str().unwrap();
            let (status, success) = unusual
                .iter()
                .find(|u| u.process == name)
                .map_or(("exited 0", true), |u| (u.status, u.success));
            assert_eq!(e["status"], status, "{name}'s last life: {e}");
            assert_eq!(e["success"], success, "{name}'s last life: {e}");
        }
        // The README's rule for a run that completed or was shut down: 0 when every
        // process exited cleanly (and none was given up), 1 otherwise.
        if code == 0 {
            assert!(
                exits.iter().all(|e| e["success"] == true),
                "exit 0 with a failed process: {summary:#}"
            );
            assert_eq!(summary["given_up"], serde_json::json!([]), "{summary:#}");
        }
        summary
    }
}

/// Waits (at most two minutes) until every live process of the run in `dir` is
/// steady: the supervisor has heard its heartbeat twice a second apart (its
/// `msgs_per_s`), so it has been in its loop, past its start-up, for a second.
/// (A stop while a process starts is a test of its own,
/// `a_process_told_to_stop_while_it_starts_exits_cleanly`.)
pub fn wait_steady(dir: &Path) {
    wait_status(
        dir,
        Duration::from_secs(120),
        "every live process steady",
        |s| {
            s["processes"]
                .as_array()
                .expect("processes")
                .iter()
                .filter(|p| p["pid"].is_u64())
                .all(|p| p["msgs_per_s"].is_number())
        },
    );
}

/// Ends a running swarm with `supervisor shutdown` once every live process is
/// steady ([`wait_steady`]), waits for the supervisor (at most two minutes), checks
/// it left nothing, and that it exited 0 with every process's last life `exited 0`
/// (see [`shut_down_expecting`]). Returns what it left.
pub fn shut_down(sup: Supervisor) -> Finished {
    shut_down_expecting(sup, 0, &[])
}

/// As [`shut_down`], for a run whose supervisor must exit with `code` and whose
/// processes in `unusual` ended as said.
pub fn shut_down_expecting(sup: Supervisor, code: i32, unusual: &[LastLife]) -> Finished {
    let dir = sup.run_dir.clone();
    wait_steady(&dir);
    let out = ctl(&dir, &["shutdown"]);
    assert!(
        out.status.success(),
        "supervisor shutdown failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "shutting the swarm down"
    );
    let done = sup.wait(Duration::from_secs(120));
    assert_nothing_left(&dir);
    assert!(
        done.stderr
            .contains("shutdown asked over the control socket"),
        "{}",
        done.stderr
    );
    done.assert_ended(code, unusual);
    done
}

/// `supervisor VERB ARGS... --run DIR`, run to its end.
pub fn ctl(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(bin_dir().join("supervisor"))
        .args(args)
        .arg("--run")
        .arg(dir)
        .stdin(Stdio::null())
        .output()
        .expect("running a supervisor control command")
}

/// `supervisor status --json`: every process's row, and the run's simulated time.
pub fn status(dir: &Path) -> serde_json::Value {
    let out = ctl(dir, &["status", "--json"]);
    assert!(
        out.status.success(),
        "supervisor status failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("status --json is JSON")
}

/// The row of process `name` in a status answer.
pub fn row<'a>(status: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    status["processes"]
        .as_array()
        .expect("processes")
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no process {name} in {status:#}"))
}

/// Waits (at most `limit`) until `done(status)` holds; returns that status.
pub fn wait_status(
    dir: &Path,
    limit: Duration,
    what: &str,
    mut done: impl FnMut(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let deadline = Instant::now() + limit;
    loop {
        let s = status(dir);
        if done(&s) {
            return s;
        }
        assert!(Instant::now() < deadline, "{what} within {limit:?}: {s:#}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The number `key` of a JSON object (a summary, a status row); the test fails
/// naming it if there is none.
pub fn number(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v:#}"))
}

/// The pid of process `name` in a status answer; the test fails if it has none.
pub fn pid_of(status: &serde_json::Value, name: &str) -> u64 {
    row(status, name)["pid"]
        .as_u64()
        .unwrap_or_else(|| panic!("{name} has no pid: {status:#}"))
}

/// True when process `name` runs with a live pid other than `not` and has spoken.
pub fn is_back(status: &serde_json::Value, name: &str, not: Option<u64>) -> bool {
    let r = row(status, name);
    r["pid"].as_u64().is_some()
        && r["pid"].as_u64() != not
        && r["first_publish_mono_ns"].as_u64().is_some()
}

/// A topology file in `dir`: `base` of `topologies/` with `extra` appended.
pub fn topology_with(dir: &Path, base: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(workspace().join("topologies").join(base))
        .expect("reading a scenario");
    let path = dir.join(format!("with-{base}"));
    std::fs::write(&path, format!("{text}\n{extra}\n")).expect("writing a topology");
    path
}

/// The `lockstep_timeout` of a [`patient`] run, seconds.
pub const PATIENT_TIMEOUT_S: u32 = 600;

/// `text`, a topology file, made a patient lockstep run: `mode = "lockstep"` and a
/// `lockstep_timeout` of [`PATIENT_TIMEOUT_S`] in its `[time]` table. Lockstep's
/// bounded waits are on the wall clock (an agent silent for the timeout is marked
/// absent, a silent neighbour or camera is not waited for): on a loaded machine a
/// default 2 s one may expire, and the run is then another run. The runs a test
/// compares to the bit, or whose counts it checks exactly, wait patiently instead.
pub fn patient(text: &str) -> String {
    let mut out = Vec::new();
    let mut in_time = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            in_time = t.starts_with("[time]");
            out.push(line.to_string());
            if in_time {
                out.push(format!("lockstep_timeout = {PATIENT_TIMEOUT_S}"));
            }
            continue;
        }
        if in_time && t.starts_with("lockstep_timeout") {
            continue;
        }
        if in_time && t.starts_with("mode") {
            out.push("mode = \"lockstep\"".into());
            continue;
        }
        out.push(line.to_string());
    }
    assert!(
        out.iter().any(|l| l.starts_with("lockstep_timeout")),
        "no [time] table in the topology"
    );
    out.join("\n") + "\n"
}

/// A topology file in `dir`: a [`patient`] `base` of `topologies/` with `extra` appended.
pub fn patient_topology(dir: &Path, base: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(workspace().join("topologies").join(base))
        .expect("reading a scenario");
    let path = dir.join(format!("patient-{base}"));
    std::fs::write(&path, format!("{}\n{extra}\n", patient(&text))).expect("writing a topology");
    path
}

/// Runs a [`patient`] `base` of `topologies/` with extra flags to its end, in a
/// fresh run directory, and checks it left nothing.
pub fn run_patient(test: &str, base: &str, extra: &[&str], limit: Duration) -> Finished {
    let dir = run_dir(test);
    let file = patient_topology(&dir, base, "");
    let finished = start_file(&dir, &file, extra).wait(limit);
    assert_nothing_left(&dir);
    finished
}

/// Starts `supervisor run FILE --run-dir DIR --quiet EXTRA...`.
pub fn start_file(dir: &Path, file: &Path, extra: &[&str]) -> Supervisor {
    let mut args = vec![
        "run",
        file.to_str().expect("utf-8 path"),
        "--run-dir",
        dir.to_str().expect("utf-8 path"),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    Supervisor::start(&args, dir)
}

/// Sends `sig` to `pid`.
pub fn kill(pid: u64, sig: i32) {
    // SAFETY: plain kill(2) on a process of this test's run.
    unsafe { libc::kill(pid as libc::pid_t, sig) };
}

/// Whether process `pid` exists (a zombie counts as gone).
pub fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rfind(')')
                .and_then(|i| s[i + 2..].chars().next())
                .map(|state| state != 'Z' && state != 'X')
        })
        .unwrap_or(false)
}

/// The kernel's state letter of process `pid` (`R`, `S`, `T` for stopped, ...).
pub fn proc_state(pid: u32) -> Option<char> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    s[s.rfind(')')? + 1..]
        .split_whitespace()
        .next()?
        .chars()
        .next()
}

/// Files in `/dev/shm` whose name starts with `prefix`.
pub fn shm_files(prefix: &str) -> Vec<PathBuf> {
    shm_names()
        .into_iter()
        .filter(|n| n.starts_with(prefix))
        .map(|n| Path::new(swarm::run::SHM_DIR).join(n))
        .collect()
}
