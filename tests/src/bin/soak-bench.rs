//! A soak of the supervision on the wall clock: for M minutes of a realtime run, kill
//! random processes with SIGKILL (agents, the camera, the world) and stop and continue
//! others (SIGSTOP, a hold, SIGCONT), through the real supervisor with a relaxed
//! restart policy (no back-off, no intensity limit). Beside it, unless told not to,
//! the same run without faults, for what the scenario does by itself.
//!
//! cargo build --release --workspace && target/release/soak-bench [--minutes M] [--file F] [--seed N] [--no-baseline]
//!
//! Defaults: 10 minutes, topologies/thesis-avoidance.toml (law 3.2: no contact
//! without faults), seed 1. It says, and exits 1 unless all hold: every process
//! killed came back each time (a new pid that spoke), every paused one stayed; the
//! summary has every kill as a restart with its replacement, nothing given up, every
//! last life clean; no more contacts than the run without faults; nothing of either
//! run left in the process table or in `/dev/shm`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A restarted process must be back (a new pid that spoke) within this.
const BACK: Duration = Duration::from_secs(30);

struct Args {
    minutes: f64,
    file: PathBuf,
    seed: u64,
    baseline: bool,
}

fn args() -> Args {
    let mut a = Args {
        minutes: 10.0,
        file: PathBuf::from("topologies/thesis-avoidance.toml"),
        seed: 1,
        baseline: true,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || {
            it.next()
                .unwrap_or_else(|| die(&format!("{flag} wants a value")))
        };
        match flag.as_str() {
            "--minutes" => a.minutes = value().parse().unwrap_or_else(|_| die("--minutes N")),
            "--file" => a.file = PathBuf::from(value()),
            "--seed" => a.seed = value().parse().unwrap_or_else(|_| die("--seed N")),
            "--no-baseline" => a.baseline = false,
            other => die(&format!(
                "unknown argument {other:?} (--minutes M, --file F, --seed N, --no-baseline)"
            )),
        }
    }
    if !(a.minutes > 0.0 && a.minutes.is_finite()) {
        die("--minutes must be positive");
    }
    a
}

fn die(msg: &str) -> ! {
    eprintln!("soak-bench: {msg}");
    std::process::exit(2)
}

/// xorshift64*: the faults' order, repeatable from the seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn between_ms(&mut self, lo: u64, hi: u64) -> Duration {
        Duration::from_millis(lo + self.below(hi - lo + 1))
    }
}

struct Run {
    dir: PathBuf,
    bins: PathBuf,
}

impl Run {
    fn status(&self) -> Option<Value> {
        let out = Command::new(self.bins.join("supervisor"))
            .args(["status", "--json", "--run"])
            .arg(&self.dir)
            .stderr(Stdio::null())
            .output()
            .ok()?;
        out.status
            .success()
            .then(|| serde_json::from_slice(&out.stdout).ok())
            .flatten()
    }

    fn row<'a>(s: &'a Value, name: &str) -> &'a Value {
        s["processes"]
            .as_array()
            .and_then(|p| p.iter().find(|r| r["name"] == name))
            .unwrap_or(&Value::Null)
    }

    fn names(s: &Value) -> Vec<String> {
        s["processes"]
            .as_array()
            .map(|p| {
                p.iter()
                    .filter_map(|r| r["name"].as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// `supervisor run` of `file` (with the relaxed policy) for `duration_s` simulated
/// seconds in realtime; `faults` is called once it runs, and returns when done.
fn run(
    bins: &Path,
    dir: &Path,
    file: &Path,
    duration_s: f64,
    faults: impl FnOnce(&Run) -> Faults,
) -> (Value, std::process::ExitStatus, Faults, String) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).expect("a run directory");
    let text = std::fs::read_to_string(file).expect("reading the topology");
    let topo = dir.join("soak.toml");
    std::fs::write(
        &topo,
        format!(
            "{text}\n[supervision]\nbackoff = {{ first = 0, next = 0 }}\nintensity = {{ restarts = 100000, within = 1 }}\n"
        ),
    )
    .expect("writing the topology");
    let err = dir.join("supervisor.err");
    let mut sup = Command::new(bins.join("supervisor"))
        .arg("run")
        .arg(&topo)
        .args(["--quiet", "--mode", "realtime", "--duration"])
        .arg(duration_s.to_string())
        .arg("--run-dir")
        .arg(dir)
        .env("SWARM_BIN_DIR", bins)
        .env_remove("CARGO")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err).expect("stderr file"))
        .spawn()
        .expect("starting the supervisor");
    let r = Run {
        dir: dir.to_path_buf(),
        bins: bins.to_path_buf(),
    };
    let began = Instant::now();
    while !std::fs::read_to_string(&err)
        .unwrap_or_default()
        .contains("ready: running")
    {
        if began.elapsed() > Duration::from_secs(120) || sup.try_wait().ok().flatten().is_some() {
            let _ = sup.kill();
            die(&format!(
                "the swarm did not start:\n{}",
                std::fs::read_to_string(&err).unwrap_or_default()
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let done = faults(&r);
    let status = sup.wait().expect("waiting for the supervisor");
    let summary: Value = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let stderr = std::fs::read_to_string(&err).unwrap_or_default();
    (summary, status, done, stderr)
}

/// What the faults did and saw.
#[derive(Default)]
struct Faults {
    /// (process, old pid, seconds to a new pid that spoke, as the test saw it).
    kills: Vec<(String, u64, Option<f64>)>,
    /// (process, pid, hold, whether the same pid ran on).
    pauses: Vec<(String, u64, Duration, bool)>,
}

fn signal(pid: u64, sig: i32) {
    // SAFETY: kill(2) on a process of this bench's run.
    unsafe { libc::kill(pid as libc::pid_t, sig) };
}

fn inflict(r: &Run, rng: &mut Rng, until: Instant) -> Faults {
    let mut f = Faults::default();
    let Some(s) = r.status() else {
        return f;
    };
    let names = Run::names(&s);
    let agents: Vec<&String> = names.iter().filter(|n| n.starts_with("agent-")).collect();
    while Instant::now() < until {
        std::thread::sleep(rng.between_ms(300, 1500));
        let Some(s) = r.status() else { break };
        let roll = rng.below(100);
        let victim = match roll {
            0..=59 => agents[rng.below(agents.len() as u64) as usize].clone(),
            60..=69 => "camera".to_string(),
            70..=79 => "world".to_string(),
            _ => names[rng.below(names.len() as u64) as usize].clone(),
        };
        let Some(pid) = Run::row(&s, &victim)["pid"].as_u64() else {
            continue;
        };
        if roll < 80 {
            let t = Instant::now();
            signal(pid, libc::SIGKILL);
            let mut back = None;
            while t.elapsed() < BACK {
                if let Some(s) = r.status() {
                    let row = Run::row(&s, &victim);
                    if row["pid"].as_u64().is_some_and(|p| p != pid)
                        && row["first_publish_mono_ns"].as_u64().is_some()
                    {
                        back = Some(t.elapsed().as_secs_f64());
                        break;
                    }
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            f.kills.push((victim, pid, back));
        } else {
            let hold = rng.between_ms(50, 500);
            signal(pid, libc::SIGSTOP);
            let t = Instant::now();
            while e2e::proc_state(pid as u32) != Some('T') && t.elapsed() < BACK {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(hold);
            signal(pid, libc::SIGCONT);
            std::thread::sleep(Duration::from_millis(200));
            let stayed = r
                .status()
                .is_some_and(|s| Run::row(&s, &victim)["pid"].as_u64() == Some(pid));
            f.pauses.push((victim, pid, hold, stayed));
        }
    }
    f
}

/// Processes or shared memory of the run in `dir` still there.
fn leftovers(dir: &Path) -> Vec<String> {
    let mut left = Vec::new();
    let needle = dir.to_string_lossy().into_owned();
    if let Ok(procs) = std::fs::read_dir("/proc") {
        for e in procs.filter_map(|e| e.ok()) {
            if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
                let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
                if cmd.contains(&needle) && !cmd.contains("soak-bench") {
                    left.push(format!(
                        "process {}: {cmd}",
                        e.file_name().to_string_lossy()
                    ));
                }
            }
        }
    }
    let prefix = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .and_then(|v| v["prefix"].as_str().map(str::to_string));
    match prefix {
        None => left.push(format!("{}/run.json: unreadable", dir.display())),
        Some(prefix) => {
            if let Ok(shm) = std::fs::read_dir("/dev/shm") {
                for e in shm.filter_map(|e| e.ok()) {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if name.starts_with(&prefix) || name.ends_with(prefix.trim_end_matches('_')) {
                        left.push(format!("/dev/shm/{name}"));
                    }
                }
            }
        }
    }
    left
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let a = args();
    let bins = e2e::own_dir();
    let scratch = bins.join("bench-runs");
    let wall = Duration::from_secs_f64(a.minutes * 60.0);
    // The faults stop a little before the end, so that the last replacements speak.
    let duration_s = a.minutes * 60.0 + 20.0;
    let mut ok = true;
    let mut fail = |what: String| {
        println!("FAIL: {what}");
        ok = false;
    };

    let baseline = a.baseline.then(|| {
        let dir = scratch.join(format!("soak-baseline-{}", std::process::id()));
        println!(
            "baseline: {} for {duration_s} s simulated, realtime, no faults",
            a.file.display()
        );
        let (s, status, _, _) = run(&bins, &dir, &a.file, duration_s, |_| Faults::default());
        (s, status, dir)
    });

    let dir = scratch.join(format!("soak-{}", std::process::id()));
    println!(
        "soak: {} for {duration_s} s simulated, realtime, faults for {} min (seed {})",
        a.file.display(),
        a.minutes,
        a.seed
    );
    let mut rng = Rng(a.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let (s, status, faults, stderr) = run(&bins, &dir, &a.file, duration_s, |r| {
        inflict(r, &mut rng, Instant::now() + wall)
    });

    // What the bench saw.
    let kinds = ["agent", "camera", "world"];
    for kind in kinds {
        let mut back: Vec<f64> = faults
            .kills
            .iter()
            .filter(|(v, _, _)| v.starts_with(kind))
            .filter_map(|(_, _, b)| *b)
            .collect();
        let n = faults
            .kills
            .iter()
            .filter(|(v, _, _)| v.starts_with(kind))
            .count();
        if n == 0 {
            continue;
        }
        println!(
            "kills of {kind:<6} {n:>4}, back {:>4}; SIGKILL to a new pid that spoke, as seen by polling status: median {:.0} ms, p90 {:.0} ms, max {:.0} ms",
            back.len(),
            percentile(&mut back, 0.5) * 1e3,
            percentile(&mut back, 0.9) * 1e3,
            percentile(&mut back, 1.0) * 1e3
        );
        if back.len() != n {
            fail(format!(
                "{} {kind} kills not followed by a replacement within {BACK:?}",
                n - back.len()
            ));
        }
    }
    let stayed = faults.pauses.iter().filter(|p| p.3).count();
    let mut holds: Vec<f64> = faults.pauses.iter().map(|p| p.2.as_secs_f64()).collect();
    if !holds.is_empty() {
        println!(
            "pauses {:>4} (held {:.0} to {:.0} ms), the same pid running on after: {stayed}",
            faults.pauses.len(),
            percentile(&mut holds, 0.0) * 1e3,
            percentile(&mut holds, 1.0) * 1e3
        );
    }
    if stayed != faults.pauses.len() {
        fail(format!(
            "{} paused processes left",
            faults.pauses.len() - stayed
        ));
    }

    // What the supervisor recorded.
    if s.is_null() {
        fail(format!("no summary.json; the supervisor said:\n{stderr}"));
    } else {
        let restarts = s["restarts"].as_array().cloned().unwrap_or_default();
        let mut to_first: Vec<f64> = restarts
            .iter()
            .filter_map(|r| r["death_to_first_message_s"].as_f64())
            .collect();
        println!(
            "summary: {} restarts ({} with a first message: death to it median {:.1} ms, p90 {:.1} ms, max {:.1} ms), given up {}, exit status {:?}",
            restarts.len(),
            to_first.len(),
            percentile(&mut to_first, 0.5) * 1e3,
            percentile(&mut to_first, 0.9) * 1e3,
            percentile(&mut to_first, 1.0) * 1e3,
            s["given_up"],
            status.code()
        );
        if restarts.len() != faults.kills.len() {
            fail(format!(
                "{} kills but {} restarts on record",
                faults.kills.len(),
                restarts.len()
            ));
        }
        for (r, (victim, pid, _)) in restarts.iter().zip(&faults.kills) {
            if r["process"] != victim.as_str() || r["old_pid"].as_u64() != Some(*pid) {
                fail(format!(
                    "restart on record {r} is not the kill of {victim} (pid {pid})"
                ));
            }
            if !r["new_pid"].is_u64() || !r["death_to_first_message_s"].is_f64() {
                fail(format!("a restart without a replacement that spoke: {r}"));
            }
        }
        if s["given_up"].as_array().is_none_or(|g| !g.is_empty()) {
            fail(format!("given up: {}", s["given_up"]));
        }
        if status.code() != Some(0) {
            fail(format!("the supervisor exited {status}:\n{stderr}"));
        }
        let fig = |s: &Value| {
            format!(
                "sim {:.1} s in {:.1} s wall, contacts {}, closest approach {:.3} m, team to optimum {:.4} m, missed commands {}",
                s["sim_time_s"].as_f64().unwrap_or(f64::NAN),
                s["wall_time_s"].as_f64().unwrap_or(f64::NAN),
                s["contacts"],
                s["min_separation_m"].as_f64().unwrap_or(f64::NAN),
                s["mean_error_m"].as_f64().unwrap_or(f64::NAN),
                s["missed_commands"],
            )
        };
        println!("with faults:    {}", fig(&s));
        if let Some((b, bstatus, _)) = &baseline {
            println!("without faults: {}", fig(b));
            if bstatus.code() != Some(0) {
                fail(format!("the baseline run exited {bstatus}"));
            }
            let (c, cb) = (s["contacts"].as_u64(), b["contacts"].as_u64());
            if c.is_none() || cb.is_none() || c > cb {
                fail(format!("contacts with faults {c:?}, without {cb:?}"));
            }
        }
    }
    let mut left = leftovers(&dir);
    if let Some((_, _, bdir)) = &baseline {
        left.extend(leftovers(bdir));
    }
    if left.is_empty() {
        println!("nothing left: no process, no /dev/shm file of either run");
    } else {
        fail(format!("left behind: {left:?}"));
    }
    std::process::exit(if ok { 0 } else { 1 });
}
