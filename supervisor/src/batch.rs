//! `supervisor batch FILE --seeds 1-20`: the same scenario once per seed, as seed 000
//! ran 20 random starts, and a row of figures per run.
//!
//! Each run is a whole `supervisor run` of its own, a child process with its own run
//! directory (`DIR/seed-N/`) and so its own iceoryx2 prefix: runs share nothing but
//! the machine, and a run that fails is a row with its error, never a lost batch. As
//! many run at once as `--jobs`. Each run's topology is the file's text with the
//! `--set` changes and `seed = N` written in (`DIR/topologies/seed-N.toml`): writing
//! the seed into the text, not only `--seed N`, is what redraws what the checker draws
//! from it when it loads the file (`start = "random"`).
//!
//! After every run `batch.csv` and `batch.json` are written again (the runs not done
//! marked `pending` or `running`), so that even a killed batch leaves its rows. SIGINT
//! or SIGTERM to the batch is forwarded as SIGINT to every run, each of which ends
//! cleanly (its summary written, its shared memory removed); the runs not started are
//! then `interrupted`, and so is every run the signal stopped.
//!
//! How it fits together: `seeds` reads `--seeds`, `rows` turns what a run left into a
//! row, the totals, the CSV and the table (pure); this file prepares the topologies and
//! runs the children.

pub mod rows;
pub mod seeds;

use crate::children::{describe, own_group_and_parent};
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rows::{Ended, Kind, Row, Status, SummaryView, Totals};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};
use swarm::run::Overrides;
use swarm::topology::settings::with_settings;
use swarm::topology::Topology;

/// What `supervisor batch` was asked.
pub struct Args {
    pub file: PathBuf,
    pub seeds: String,
    pub jobs: Option<usize>,
    pub sets: Vec<String>,
    pub duration_s: Option<f64>,
    pub out: Option<PathBuf>,
    pub no_record: bool,
}

/// How long a run has to end after the batch forwarded a stop, before SIGKILL: a
/// `supervisor run` stops its swarm within a few seconds (`supervise::GRACE` per wave).
const STOP_GRACE: Duration = Duration::from_secs(30);
/// How often the batch looks at its children.
const POLL: Duration = Duration::from_millis(50);

/// The topology of one run: the file's text with `sets` and `seed = N` written in,
/// checked as the run will check it. `origin` names the file in errors.
pub fn topology_for(
    text: &str,
    origin: &str,
    sets: &[String],
    seed: u64,
    overrides: &Overrides,
) -> Result<(String, Topology)> {
    let mut all = sets.to_vec();
    all.push(format!("seed={seed}"));
    let changed = with_settings(text, &all).map_err(|e| anyhow!("{origin}: {e}"))?;
    let name = if sets.is_empty() {
        format!("{origin} (seed {seed})")
    } else {
        format!("{origin} with --set {} (seed {seed})", sets.join(" --set "))
    };
    let mut topo = swarm::topology::load_str(&changed, &name).map_err(|e| anyhow!("{e}"))?;
    overrides.apply(&mut topo);
    let problems = swarm::topology::check_timing(&topo.timing);
    if !problems.is_empty() {
        let each: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
        bail!("{name}: with --duration, {}", each.join("; "));
    }
    Ok((changed, topo))
}

/// What `batch.json` holds.
#[derive(Serialize)]
struct BatchReport<'a> {
    name: &'a str,
    file: String,
    law: String,
    formation: bool,
    seeds: String,
    jobs: usize,
    sets: &'a [String],
    duration_s: Option<f64>,
    record: bool,
    wall_time_s: f64,
    interrupted: bool,
    totals: Totals,
    runs: &'a [Row],
}

/// A run under way.
struct Running {
    index: usize,
    child: Child,
    started: Instant,
    /// When the batch forwarded the stop to it.
    stop_sent: Option<Instant>,
    killed: bool,
}

/// `supervisor batch`.
pub fn batch(args: Args) -> Result<ExitCode> {
    let seeds = seeds::parse(&args.seeds).map_err(|e| anyhow!(e))?;
    let jobs = match args.jobs {
        Some(0) => bail!("--jobs must be at least 1"),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
    .min(seeds.len());
    let text = std::fs::read_to_string(&args.file)
        .with_context(|| format!("reading {}", args.file.display()))?;
    let origin = args.file.display().to_string();
    let overrides = Overrides {
        duration_s: args.duration_s,
        record: args.no_record.then_some(false),
        ..Overrides::default()
    };
    // Every run's topology, checked before any starts: a bad --set or --duration is
    // the batch's error, not twenty failed rows.
    let mut runs = Vec::with_capacity(seeds.len());
    let mut first = None;
    for &seed in &seeds {
        let (changed, topo) = topology_for(&text, &origin, &args.sets, seed, &overrides)?;
        first.get_or_insert(topo);
        runs.push((seed, changed));
    }
    let topo = first.ok_or_else(|| anyhow!("--seeds {:?} names no seed", args.seeds))?;
    for w in &topo.warnings {
        eprintln!("{w}");
    }
    let kind = Kind::of(topo.algorithm.law);
    let formation = kind.is_formation();
    let name = topo.name.clone();
    let law = topo.algorithm.law.name().to_string();
    let bins = crate::bin_dir(&crate::PROCESSES)?;
    let exe = std::env::current_exe().context("locating the supervisor's executable")?;
    swarm::channel::handle_termination_signals();

    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| crate::stamped_dir(&format!("{name}-batch")));
    let topologies = dir.join("topologies");
    std::fs::create_dir_all(&topologies)
        .with_context(|| format!("creating batch directory {}", dir.display()))?;
    let dir = dir
        .canonicalize()
        .with_context(|| format!("resolving batch directory {}", dir.display()))?;
    let mut rows = Vec::with_capacity(runs.len());
    for (seed, changed) in &runs {
        let file = dir.join("topologies").join(format!("seed-{seed}.toml"));
        swarm::report::write_atomic(&file, changed.as_bytes())?;
        let run_dir = dir.join(format!("seed-{seed}"));
        rows.push(Row::pending(
            *seed,
            run_dir.display().to_string(),
            file.display().to_string(),
        ));
    }
    eprintln!(
        "batch of {} runs of {name} (seeds {}), {jobs} at a time; batch directory {}",
        rows.len(),
        seeds::describe(&seeds),
        dir.display()
    );

    let start = Instant::now();
    let bar = ProgressBar::new(rows.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} runs {pos}/{len} done, {msg}, elapsed {elapsed_precise}",
        )
        .expect("a valid template"),
    );
    let write = |rows: &[Row], interrupted: bool| -> Result<()> {
        let report = BatchReport {
            name: &name,
            file: origin.clone(),
            law: law.clone(),
            formation,
            seeds: seeds::describe(&seeds),
            jobs,
            sets: &args.sets,
            duration_s: args.duration_s,
            record: !args.no_record,
            wall_time_s: start.elapsed().as_secs_f64(),
            interrupted,
            totals: rows::totals(rows, kind),
            runs: rows,
        };
        swarm::report::write_atomic(&dir.join("batch.csv"), rows::csv(rows, kind).as_bytes())?;
        swarm::report::write_json(&dir.join("batch.json"), &report)?;
        Ok(())
    };
    write(&rows, false)?;

    let mut running: Vec<Running> = Vec::new();
    let mut next = 0;
    let mut interrupted = false;
    loop {
        if !interrupted && swarm::channel::termination_requested() {
            interrupted = true;
            bar.suspend(|| {
                eprintln!(
                    "interrupted: stopping {} running runs; the others are not started",
                    running.len()
                )
            });
            for r in &mut running {
                signal(&r.child, libc::SIGINT);
                r.stop_sent = Some(Instant::now());
            }
        }
        while !interrupted && running.len() < jobs && next < rows.len() {
            let row = &mut rows[next];
            match start_run(&exe, &bins, row, &args) {
                Ok(child) => {
                    row.status = Status::Running;
                    running.push(Running {
                        index: next,
                        child,
                        started: Instant::now(),
                        stop_sent: None,
                        killed: false,
                    });
                }
                Err(e) => {
                    let ended = Ended {
                        exit: "not started".into(),
                        success: false,
                        stopped: false,
                        wall_time_s: 0.0,
                    };
                    row.finish(&ended, Err(format!("{e:#}")), "", formation);
                    bar.inc(1);
                }
            }
            next += 1;
        }
        let mut finished = false;
        let mut i = 0;
        while i < running.len() {
            let r = &mut running[i];
            let status = match r.child.try_wait() {
                Ok(Some(status)) => Some(describe_ended(&status)),
                Ok(None) => None,
                Err(e) => Some((format!("could not be waited for: {e}"), false)),
            };
            let Some((exit, success)) = status else {
                if r.stop_sent.is_some_and(|t| t.elapsed() > STOP_GRACE) && !r.killed {
                    // Its own children get SIGTERM from their parent-death signal.
                    signal(&r.child, libc::SIGKILL);
                    r.killed = true;
                }
                i += 1;
                continue;
            };
            let r = running.swap_remove(i);
            let failed = rows.iter().filter(|r| r.status == Status::Failed).count();
            bar.set_message(format!("{} running, {failed} failed", running.len()));
            let row = &mut rows[r.index];
            let ended = Ended {
                exit,
                success,
                stopped: r.stop_sent.is_some(),
                wall_time_s: r.started.elapsed().as_secs_f64(),
            };
            let run_dir = PathBuf::from(&row.run_dir);
            row.finish(
                &ended,
                read_summary(&run_dir),
                &tail(&run_dir.join("supervisor.err")),
                formation,
            );
            bar.inc(1);
            let said = match &row.error {
                Some(e) => format!("seed {} {}: {e}", row.seed, row.status.name()),
                None => format!(
                    "seed {} {} ({:.1} s)",
                    row.seed,
                    row.status.name(),
                    ended.wall_time_s
                ),
            };
            bar.suspend(|| eprintln!("{said}"));
            finished = true;
        }
        if finished {
            if let Err(e) = write(&rows, interrupted) {
                bar.suspend(|| eprintln!("supervisor: error: {e:#}"));
            }
        }
        if running.is_empty() && (interrupted || next == rows.len()) {
            break;
        }
        let failed = rows.iter().filter(|r| r.status == Status::Failed).count();
        bar.set_message(format!("{} running, {failed} failed", running.len()));
        bar.tick();
        std::thread::sleep(POLL);
    }
    bar.finish_and_clear();
    for row in rows.iter_mut().filter(|r| r.status == Status::Pending) {
        row.status = Status::Interrupted;
        row.error = Some("not started: the batch was interrupted".into());
    }
    // A run killed before it could clean up (after STOP_GRACE) leaves its shared
    // memory; its owner is dead, so this removes it.
    for stale in swarm::run::clear_stale_runs() {
        eprintln!("cleared shared memory left by a dead run ({stale})");
    }
    let totals = rows::totals(&rows, kind);
    let written = write(&rows, interrupted);
    println!(
        "{name}: {} runs (seeds {}, {law}), {jobs} at a time, {:.1} s wall",
        rows.len(),
        seeds::describe(&seeds),
        start.elapsed().as_secs_f64()
    );
    print!("{}", rows::table(&rows, &totals, kind));
    match written {
        Ok(()) => println!(
            "  rows: {}, {}",
            dir.join("batch.csv").display(),
            dir.join("batch.json").display()
        ),
        Err(e) => {
            eprintln!("supervisor: error: the batch's rows are not on disk: {e:#}");
            return Ok(ExitCode::from(2));
        }
    }
    Ok(if interrupted {
        ExitCode::from(130)
    } else if totals.ok == totals.runs {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Starts `supervisor run` for `row`, its output into files in its run directory.
fn start_run(exe: &Path, bins: &Path, row: &Row, args: &Args) -> Result<Child> {
    let run_dir = PathBuf::from(&row.run_dir);
    std::fs::create_dir_all(&run_dir)
        .with_context(|| format!("creating run directory {}", run_dir.display()))?;
    // A summary left by an earlier batch in the same directory is not this run's.
    let old = run_dir.join(crate::SUMMARY_FILE);
    match std::fs::remove_file(&old) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(anyhow!("removing {}: {e}", old.display())),
    }
    let file = |name: &str| {
        let path = run_dir.join(name);
        std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))
    };
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(&row.topology)
        .arg("--seed")
        .arg(row.seed.to_string())
        .arg("--run-dir")
        .arg(&run_dir)
        .args(["--quiet", "--no-plot"]);
    if let Some(d) = args.duration_s {
        cmd.arg("--duration").arg(d.to_string());
    }
    if args.no_record {
        cmd.arg("--no-record");
    }
    // The binaries were found (and built, under cargo) once, by the batch.
    cmd.env("SWARM_BIN_DIR", bins)
        .env_remove("CARGO")
        .stdin(Stdio::null())
        .stdout(file("supervisor.out")?)
        .stderr(file("supervisor.err")?);
    own_group_and_parent(&mut cmd);
    cmd.spawn()
        .with_context(|| format!("starting {} run", exe.display()))
}

/// How a run's process ended, and whether that is a success.
fn describe_ended(status: &std::process::ExitStatus) -> (String, bool) {
    (describe(status), status.success())
}

/// `kill(2)` to a child not yet reaped (its pid cannot have been reused).
fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on our own unreaped child.
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

/// The run's summary, or why there is none.
fn read_summary(run_dir: &Path) -> Result<SummaryView, String> {
    let path = run_dir.join(crate::SUMMARY_FILE);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("no summary: {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The last 64 KiB of a file (a run's stderr), lossily.
fn tail(path: &Path) -> String {
    use std::io::{Read, Seek, SeekFrom};
    const MOST: u64 = 64 * 1024;
    let Ok(mut f) = std::fs::File::open(path) else {
        return String::new();
    };
    let len = f.metadata().map_or(0, |m| m.len());
    let _ = f.seek(SeekFrom::Start(len.saturating_sub(MOST)));
    let mut bytes = Vec::new();
    let _ = f.read_to_end(&mut bytes);
    String::from_utf8_lossy(&bytes).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> String {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../topologies")
            .join(name);
        std::fs::read_to_string(path).expect("a shipped topology")
    }

    #[test]
    fn each_run_has_its_seed_and_the_sets_written_into_its_topology() {
        let text = shipped("ideal-rendezvous.toml");
        let sets = vec!["algorithm.beta=0.2".to_string()];
        let (changed, topo) =
            topology_for(&text, "ideal.toml", &sets, 7, &Overrides::default()).unwrap();
        assert_eq!(topo.seed, 7);
        assert_eq!(topo.algorithm.beta_per_s, 0.2);
        // What the run itself will load from the written file.
        let again = swarm::topology::load_str(&changed, "again").unwrap();
        assert_eq!((again.seed, again.algorithm.beta_per_s), (7, 0.2));
    }

    #[test]
    fn a_random_start_is_drawn_from_the_runs_own_seed() {
        let text = shipped("line-modified.toml");
        let starts = |seed| {
            let (_, topo) = topology_for(&text, "line.toml", &[], seed, &Overrides::default())
                .expect("line-modified loads");
            topo.robots.iter().map(|r| r.start).collect::<Vec<_>>()
        };
        assert_eq!(starts(1), starts(1));
        assert_ne!(starts(1), starts(2));
    }

    #[test]
    fn a_key_that_does_not_exist_and_a_bad_duration_are_errors_naming_the_setting() {
        let text = shipped("ideal-rendezvous.toml");
        let err = topology_for(
            &text,
            "ideal.toml",
            &["algorithm.bogus=1".into()],
            1,
            &Overrides::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("--set algorithm.bogus=1") && err.contains("bogus"),
            "{err}"
        );
        let err = topology_for(&text, "ideal.toml", &["x".into()], 1, &Overrides::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("expected KEY=VALUE"), "{err}");
        let overrides = Overrides {
            duration_s: Some(-1.0),
            ..Overrides::default()
        };
        let err = topology_for(&text, "ideal.toml", &[], 1, &overrides)
            .unwrap_err()
            .to_string();
        assert!(err.contains("with --duration"), "{err}");
    }
}
