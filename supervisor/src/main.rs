//! The supervisor: starts a swarm from one topology file, watches it, stops it and
//! reports what happened.

mod batch;
mod children;
mod control;
mod formation;
mod logs;
mod policy;
mod profile;
mod summary;
mod supervise;
mod watch;

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use control::Request;
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Point2;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use summary::{CameraReport, WorldReport};
use supervise::{Ended, Outcome, Supervisor};
use swarm::channel::{Bus, Capacity};
use swarm::process::Process;
use swarm::run::{Overrides, ProcessLock, RunSpec};
use swarm::topology::Topology;

#[derive(Parser)]
#[command(
    version,
    about = "Starts, watches and stops a swarm of robot processes"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum BenchArg {
    /// The IPC transport benchmark (`ipc-bench`).
    Ipc,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Realtime,
    Lockstep,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the swarm a topology file describes.
    Run {
        /// The topology file.
        file: PathBuf,
        /// Simulated seconds to run (default: the file's).
        #[arg(long)]
        duration: Option<f64>,
        /// Time mode (default: the file's).
        #[arg(long, value_enum)]
        mode: Option<ModeArg>,
        /// Run directory (default: runs/<name>-<time>/).
        #[arg(long)]
        run_dir: Option<PathBuf>,
        /// Realtime: simulated seconds per wall-clock second (default: the file's).
        #[arg(long)]
        rate: Option<f64>,
        /// Seed of every random draw (default: the file's).
        #[arg(long)]
        seed: Option<u64>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// No recorder: no recording.mcap (as `[record] enabled = false`).
        #[arg(long)]
        no_record: bool,
        /// No pictures drawn from the recording at the end (`supervisor plot` draws
        /// them later).
        #[arg(long)]
        no_plot: bool,
    },
    /// Run a topology file once per seed (each a whole `supervisor run`, as many at
    /// once as --jobs) and write a row of figures per run: batch.csv and batch.json in
    /// the batch directory, then a table (formed k/N, median time to form, deadlocks,
    /// contacts, failures). Ctrl-C stops every run cleanly and keeps the rows done.
    Batch {
        /// The topology file.
        file: PathBuf,
        /// The seeds, one run each: `1-20`, `3`, `1,4,7`, `1-5,9`.
        #[arg(long, value_name = "LIST")]
        seeds: String,
        /// Runs at once (default: the number of cores).
        #[arg(long, short)]
        jobs: Option<usize>,
        /// A change to the topology of every run, `KEY=VALUE` (`algorithm.step=10`);
        /// repeat for more.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Simulated seconds of each run (default: the file's).
        #[arg(long)]
        duration: Option<f64>,
        /// Batch directory (default: runs/<name>-batch-<time>/).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// No recorder in the runs (as `[record] enabled = false`).
        #[arg(long)]
        no_record: bool,
    },
    /// Check a topology file and print what it describes.
    Check {
        /// The topology file.
        file: PathBuf,
    },
    /// Show every process of a running swarm: pid, state, uptime, restarts, last exit.
    Status {
        #[command(flatten)]
        run: RunArg,
        /// Print the answer as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Send a signal to a process (default SIGKILL); its restart policy then applies.
    Kill {
        /// `agent-3`, `world`, `camera`.
        name: String,
        /// `KILL`, `TERM`, `SIGSEGV`, `9`, ...
        #[arg(long, short, default_value = "KILL")]
        signal: String,
        #[command(flatten)]
        run: RunArg,
    },
    /// Stop a process and start a new one at once, whatever its policy and limits.
    Restart {
        name: String,
        #[command(flatten)]
        run: RunArg,
    },
    /// Stop a process (SIGTERM, then SIGKILL after 2 s); it stays down until `start`.
    Stop {
        name: String,
        #[command(flatten)]
        run: RunArg,
    },
    /// Start a process that is down.
    Start {
        name: String,
        #[command(flatten)]
        run: RunArg,
    },
    /// Print a process's log (timestamped, across its restarts).
    Logs {
        name: String,
        /// Keep printing what it writes, until the run ends.
        #[arg(long, short)]
        follow: bool,
        /// Only the last N lines.
        #[arg(long, short = 'n')]
        lines: Option<usize>,
        #[command(flatten)]
        run: RunArg,
    },
    /// Command the running swarm's formation, as the driver does: `line`, `circle
    /// --radius 28in`, `rendezvous`, `hold`, `run` (the topology's own algorithm).
    Drive {
        /// line, circle, rendezvous, hold, run.
        formation: String,
        /// The line or circle law (default: the run's own law when of that shape,
        /// else line-modified or circle-modified).
        #[arg(long)]
        law: Option<String>,
        /// A circle's radius: `28in`, `0.7m`, `700mm`, or `28` in the run's file units.
        #[arg(long)]
        radius: Option<String>,
        /// When, in simulated seconds (default: at once).
        #[arg(long)]
        at: Option<f64>,
        #[command(flatten)]
        run: RunArg,
    },
    /// End a running swarm as Ctrl-C would: summary written, every process stopped.
    Shutdown {
        #[command(flatten)]
        run: RunArg,
    },
    /// A benchmark: `bench ipc [ARGS...]` runs ipc-bench (round trips of the channel
    /// layer, bare iceoryx2, Unix and UDP sockets, a shared cache line); `bench ipc
    /// --help` for its options.
    // Every flag after WHAT is the benchmark's, `--help` included.
    #[command(disable_help_flag = true)]
    Bench {
        #[arg(value_enum)]
        what: BenchArg,
        /// The benchmark's own arguments.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Publishes a recording again on a fresh run's channels, with its timing scaled
    /// by --rate, so that `status`, `latency` and any subscriber see the run again.
    /// With --check agent-N: a fresh agent process fed only what its recorded self
    /// received, every command compared bit for bit with the recorded one; the first
    /// step that differs, and by how much (exit 0: all agree; 1: some differ).
    Replay {
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
        /// Instead of publishing: check this agent (`agent-N`) against the
        /// recording, command by command.
        #[arg(long, value_name = "agent-N")]
        check: Option<String>,
        /// Wall-clock speed against the recording's (2: half the time).
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Start at this simulated second of the recording.
        #[arg(long, value_name = "S")]
        from: Option<f64>,
        /// End at this simulated second of the recording.
        #[arg(long, value_name = "S")]
        to: Option<f64>,
        /// Over again from the start until stopped (Ctrl-C).
        #[arg(long = "loop")]
        looped: bool,
        /// Run directory of the replay (default: runs/<name>-replay-<time>/).
        #[arg(long)]
        run_dir: Option<PathBuf>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// A change to the topology the agent runs under, `KEY=VALUE`
        /// (`algorithm.beta=0.2`); repeat for more.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// A recording's channels, message counts, duration and sizes, and the run's
    /// name and seed (runs `recording info`).
    Info {
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
    },
    /// The run's pictures as PNG from its recording: paths, the team at a few
    /// instants, distance to the optimum, closest approach, estimation error (runs
    /// `recording plot`).
    Plot {
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
        /// Simulated instants of the panels, in seconds (default: six, first to last).
        #[arg(long, value_name = "T1,T2,...")]
        at: Option<String>,
        /// Where the pictures go (default: `plots/` in the run directory).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Latency of every channel: count, rate, p50 to max, losses. On a finished run,
    /// its latency.json.
    Latency {
        #[command(flatten)]
        run: RunArg,
        /// Redraw every SECS seconds (default 1) until the run ends.
        #[arg(long, short, value_name = "SECS", num_args = 0..=1, default_missing_value = "1")]
        watch: Option<f64>,
        /// Print the answer as JSON (every pair and its histogram included).
        #[arg(long)]
        json: bool,
        /// A line for every (publisher, subscriber) pair under its channel.
        #[arg(long)]
        pairs: bool,
        /// One row for each kind of robot channel (`robot/*/pose`) instead of one per robot.
        #[arg(long, short)]
        group: bool,
        /// Only the last second or so (each live process's last snapshot period),
        /// not the whole run: what the latency is now.
        #[arg(long)]
        recent: bool,
    },
}

/// Which running swarm a control command talks to.
#[derive(clap::Args)]
struct RunArg {
    /// The run directory (default: the one swarm running on this machine).
    #[arg(long = "run", value_name = "DIR")]
    dir: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Run {
            file,
            duration,
            mode,
            run_dir,
            rate,
            seed,
            quiet,
            no_record,
            no_plot,
        } => {
            let overrides = Overrides {
                duration_s: duration,
                lockstep: mode.map(|m| matches!(m, ModeArg::Lockstep)),
                rate,
                seed,
                record: no_record.then_some(false),
                replay: None,
            };
            run(&file, overrides, run_dir, quiet, !no_plot)
        }
        Cmd::Batch {
            file,
            seeds,
            jobs,
            sets,
            duration,
            out,
            no_record,
        } => batch::batch(batch::Args {
            file,
            seeds,
            jobs,
            sets,
            duration_s: duration,
            out,
            no_record,
        }),
        Cmd::Check { file } => check(&file),
        Cmd::Status { run, json } => status(&run, json),
        Cmd::Kill { name, signal, run } => children::parse_signal(&signal)
            .map_err(|e| anyhow!(e))
            .and_then(|signal| ask(&run, Request::Kill { name, signal })),
        Cmd::Restart { name, run } => ask(&run, Request::Restart { name }),
        Cmd::Stop { name, run } => ask(&run, Request::Stop { name }),
        Cmd::Start { name, run } => ask(&run, Request::Start { name }),
        Cmd::Shutdown { run } => ask(&run, Request::Shutdown),
        Cmd::Drive {
            formation,
            law,
            radius,
            at,
            run,
        } => ask(
            &run,
            Request::Drive {
                formation,
                law,
                radius,
                at_s: at,
            },
        ),
        Cmd::Bench { what, args } => bench(what, &args),
        Cmd::Info { path } => recording(&["info".into(), path.into()]),
        Cmd::Replay {
            path,
            check: Some(check),
            sets,
            ..
        } => {
            let mut args: Vec<std::ffi::OsString> = vec!["check".into(), check.into(), path.into()];
            for set in sets {
                args.extend(["--set".into(), set.into()]);
            }
            recording(&args)
        }
        Cmd::Replay {
            path,
            check: None,
            sets,
            rate,
            from,
            to,
            looped,
            run_dir,
            quiet,
        } => replay(
            swarm::run::Replay {
                recording: path,
                rate,
                from_s: from,
                to_s: to,
                looped,
            },
            &sets,
            run_dir,
            quiet,
        ),
        Cmd::Plot { path, at, out } => {
            let mut args: Vec<std::ffi::OsString> = vec!["plot".into(), path.into()];
            if let Some(at) = at {
                args.extend(["--at".into(), at.into()]);
            }
            if let Some(out) = out {
                args.extend(["--out".into(), out.into()]);
            }
            recording(&args)
        }
        Cmd::Latency {
            run,
            watch,
            json,
            pairs,
            group,
            recent,
        } => latency(&run, watch, json, pairs, group, recent),
        Cmd::Logs {
            name,
            follow,
            lines,
            run,
        } => show_logs(&run, &name, follow, lines),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("supervisor: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// The whole report on stdout, in order: the result line, then each warning on a line
/// of its own.
fn check(file: &Path) -> Result<ExitCode> {
    let topo = swarm::topology::load(file).map_err(|e| anyhow!("{e}"))?;
    let mode = topo.timing.mode.name();
    // A formation has no optimum: what it is told to form, and with what robots.
    let goal = match (topo.algorithm.formation, topo.sensing) {
        (Some(f), Some(s)) => format!(
            "law {}{}, v {:.4} m, d_o {:.4} m, {} sensing, avoidance {}",
            topo.algorithm.law,
            f.radius_m
                .map(|r| format!(" (r {r:.4} m)"))
                .unwrap_or_default(),
            f.step_m,
            f.cutoff_m,
            s.kind,
            f.avoid
        ),
        _ => {
            let opt = summary::optimum(&topo);
            format!("optimum at ({:.4}, {:.4}) m", opt.x, opt.y)
        }
    };
    let mut report = format!(
        "{}: {}, {mode}, {} s, {goal}\n",
        topo.name,
        robots_text(topo.robots.len()),
        topo.timing.duration_s,
    );
    if let Some(w) = summary::weighted_optimum(&topo) {
        report.push_str(&format!(
            "  the graph is unbalanced: weighted optimum at ({:.4}, {:.4}) m\n",
            w.x, w.y
        ));
    }
    // The driver's schedule, as its process will publish it.
    for c in swarm::goal::schedule(&topo.driver) {
        report.push_str(&format!(
            "  driver command {}: {}\n",
            c.number,
            c.describe()
        ));
    }
    for w in &topo.warnings {
        report.push_str(w.trim_end());
        report.push('\n');
    }
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(report.as_bytes())
        .and_then(|()| out.flush())
        .context("writing the report")?;
    Ok(ExitCode::SUCCESS)
}

/// Where the world, camera and agent binaries are: `SWARM_BIN_DIR`, else beside this one.
/// Under `cargo run` the siblings are built first, so that they are never stale.
/// The swarm's process binaries.
const PROCESSES: [&str; 4] = ["world", "camera", "agent", "recorder"];

fn bin_dir(packages: &[&str]) -> Result<PathBuf> {
    if let Some(dir) = std::env::var_os("SWARM_BIN_DIR") {
        return Ok(PathBuf::from(dir));
    }
    let exe = std::env::current_exe().context("locating the supervisor's executable")?;
    let dir = exe
        .parent()
        .ok_or_else(|| anyhow!("{} has no directory", exe.display()))?
        .to_path_buf();
    if let (Some(cargo), Some(manifest)) = (
        std::env::var_os("CARGO"),
        std::env::var_os("CARGO_MANIFEST_DIR"),
    ) {
        let release = dir.file_name().is_some_and(|n| n == "release");
        let mut cmd = std::process::Command::new(cargo);
        cmd.current_dir(manifest).args(["build", "--quiet"]);
        for p in packages {
            cmd.args(["-p", p]);
        }
        if release {
            cmd.arg("--release");
        }
        let names = packages.join(", ");
        eprintln!(
            "building {names} (cargo build -p {})",
            packages.join(" -p ")
        );
        let status = cmd.status().context("building the swarm's processes")?;
        if !status.success() {
            bail!("building {names} failed");
        }
    }
    for b in packages {
        if !dir.join(b).exists() {
            bail!(
                "{} is missing: build the swarm first (cargo build --release --workspace)",
                dir.join(b).display()
            );
        }
    }
    Ok(dir)
}

fn default_run_dir(topo: &Topology) -> PathBuf {
    stamped_dir(&topo.name)
}

/// `runs/<name>-<UTC date>-<time>-<pid>`.
fn stamped_dir(name: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // UTC date and time without a calendar crate: days since 1970 to y-m-d.
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = swarm::time::civil_from_days(days as i64);
    PathBuf::from("runs").join(format!(
        "{name}-{y:04}{m:02}{d:02}-{:02}{:02}{:02}-{}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        std::process::id()
    ))
}

fn run(
    file: &Path,
    overrides: Overrides,
    run_dir: Option<PathBuf>,
    quiet: bool,
    plot: bool,
) -> Result<ExitCode> {
    // First: a SIGINT or SIGTERM from now on ends the run cleanly. A parent that
    // starts runs (`supervisor batch`) starts them with both blocked until here.
    swarm::channel::handle_termination_signals();
    // `--seed` is written into the run's copy of the file, so that what the file
    // draws from its seed (`start = "random"`) is drawn from this one by every
    // process of the run, and by a replay of its recording.
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let text = match overrides.seed {
        Some(seed) => swarm::topology::settings::with_settings(&text, &[format!("seed={seed}")])
            .map_err(|e| anyhow!("{}: {e}", file.display()))?,
        None => text,
    };
    let mut topo = swarm::topology::load_str(&text, &file.display().to_string())
        .map_err(|e| anyhow!("{e}"))?;
    for w in &topo.warnings {
        eprintln!("{w}");
    }
    overrides.apply(&mut topo);
    let problems = swarm::topology::check_timing(&topo.timing);
    if !problems.is_empty() {
        let each: Vec<String> = problems.iter().map(|p| p.to_string()).collect();
        bail!("with the command line's overrides, {}", each.join("; "));
    }
    let bins = bin_dir(&PROCESSES)?;
    logs::Iceoryx2Log::install();
    let wall_start = Instant::now();
    for stale in swarm::run::clear_stale_runs() {
        eprintln!("cleared shared memory left by a dead run ({stale})");
    }
    let run_dir = run_dir.unwrap_or_else(|| default_run_dir(&topo));
    std::fs::create_dir_all(&run_dir)
        .with_context(|| format!("creating run directory {}", run_dir.display()))?;
    let run_dir = run_dir
        .canonicalize()
        .with_context(|| format!("resolving run directory {}", run_dir.display()))?;
    // A run directory belongs to one live supervisor: a second one would take over
    // the first one's processes, files and control socket.
    let _lock = match ProcessLock::acquire(&run_dir, SUPERVISOR_LOCK)? {
        Ok(lock) => lock,
        Err(pid) => bail!(
            "{} belongs to a running supervisor (pid {pid}); give this run another --run-dir, or end that one first (supervisor shutdown --run {})",
            run_dir.display(),
            run_dir.display()
        ),
    };
    clear_previous_results(&run_dir)?;
    let copy = run_dir.join(swarm::run::TOPOLOGY_FILE);
    swarm::report::write_atomic(&copy, text.as_bytes())
        .with_context(|| format!("copying {} into the run directory", file.display()))?;
    let spec = RunSpec::create(&run_dir, overrides)?;
    let _cleanup = Cleanup(&spec);
    logs::Iceoryx2Log::into_run(&run_dir)?;
    supervise(&spec, &topo, &bins, quiet, plot, wall_start)
}

/// What a run leaves in its directory that a later run there must not mix with its
/// own: a stale `world.json` would stand in for a world that died, the recorder would
/// add its segments to the old ones, and a stale summary go into the recording.
fn clear_previous_results(run_dir: &Path) -> Result<()> {
    let entries = std::fs::read_dir(run_dir)
        .with_context(|| format!("reading run directory {}", run_dir.display()))?;
    let mut cleared = 0;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let result = [
            SUMMARY_FILE,
            LATENCY_FILE,
            swarm::report::WORLD_FILE,
            swarm::report::CAMERA_FILE,
            swarm::report::RECORDING_FILE,
            swarm::report::RESERVE_FILE,
        ]
        .contains(&name.as_str())
            || (name.starts_with("recording") && name.ends_with(".mcap"));
        if result {
            std::fs::remove_file(entry.path()).with_context(|| {
                format!("removing the previous run's {}", entry.path().display())
            })?;
            cleared += 1;
        }
    }
    if cleared > 0 {
        eprintln!(
            "{}: the previous run's results were removed ({cleared} files)",
            run_dir.display()
        );
    }
    Ok(())
}

/// The run's summary in its directory.
const SUMMARY_FILE: &str = "summary.json";

/// The name the supervisor holds in its run directory's locks.
const SUPERVISOR_LOCK: &str = "supervisor";

/// Removes the run's shared memory when the run ends, however it ends (a panic
/// included: printing to a closed pipe, say), once every child has been reaped.
struct Cleanup<'a>(&'a RunSpec);

impl Drop for Cleanup<'_> {
    fn drop(&mut self) {
        self.0.remove_shared_memory();
        let left = self.0.shared_memory_files();
        if !left.is_empty() {
            eprintln!("warning: shared memory still present: {left:?}");
        }
    }
}

fn supervise(
    spec: &RunSpec,
    topo: &Topology,
    bins: &Path,
    quiet: bool,
    plot: bool,
    wall_start: Instant,
) -> Result<ExitCode> {
    swarm::latency::set_enabled(topo.ipc.measure);
    let bus = Bus::open(spec, "supervisor", Capacity::for_robots(topo.robots.len()))?;
    // The supervisor's node is the run's first: what it made is made private.
    spec.restrict_shared_memory()?;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((topo.timing.duration_s * 1000.0) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} sim {msg} [{bar:30}] {percent:>3}% wall {elapsed_precise}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut sup = Supervisor::new(spec, topo, &bus, bins, bar.clone(), wall_start)?;
    eprintln!(
        "started {} processes for {} ({}, {}); run directory {}",
        sup.len(),
        topo.name,
        robots_text(topo.robots.len()),
        topo.timing.mode.name(),
        spec.run_dir.display()
    );
    let result = match sup.start() {
        Ok(true) => {
            eprintln!(
                "all {} processes ready: running (control: supervisor status --run {})",
                sup.len(),
                spec.run_dir.display()
            );
            let opt = summary::optimum(topo);
            let shape = formation::Shape::of_topology(topo);
            sup.follow(|t, poses| {
                bar.set_position((t * 1000.0) as u64);
                let figure = if let Some(shape) = shape {
                    let points: Vec<Point2<f64>> =
                        poses.iter().map(|p| Point2::new(p.x_m, p.y_m)).collect();
                    shape.progress(&points)
                } else {
                    let (_, err, _, _) = summary::merit(opt, poses);
                    format!("team to optimum {err:.3} m")
                };
                bar.set_message(format!("{t:7.2}/{:.0} s  {figure}", topo.timing.duration_s));
            })
        }
        Ok(false) => Ok(Ended::Interrupted),
        Err(e) => Err(e),
    };
    bar.finish_and_clear();
    if matches!(result, Ok(Ended::Interrupted)) {
        eprintln!("interrupted: stopping the swarm");
    }
    sup.stop_swarm()?;
    let ending = Ending {
        spec,
        topo,
        wall_start,
        world_fallback: sup.last_world_state().map(WorldReport::from_state),
        camera_fallback: sup.last_camera_report(),
        formation: sup.formation(),
    };
    // The recorder closes the recording with the summary in it (MCAP metadata
    // `summary`): the summary as the swarm's end left it, the recorder running.
    let path = spec.run_dir.join(SUMMARY_FILE);
    if sup.recording() {
        if let Ok(mut early) = ending.summary(sup.outcome(), false) {
            // Alive, and not by hand: it is about to close the file this goes into.
            let recorder = Process::Recorder.to_string();
            for e in early.exits.iter_mut().filter(|e| e.process == recorder) {
                e.status = "closing the recording".to_string();
            }
            // Rewritten below: a failure here is told there.
            let _ = swarm::report::write_json(&path, &early);
        }
    }
    let outcome = sup.stop_recorder()?;
    // What a recorder killed at the end left of its reserve.
    let _ = std::fs::remove_file(spec.run_dir.join(swarm::report::RESERVE_FILE));
    for (name, reason, tail, log) in sup.failure_tails() {
        eprintln!("{name} {reason}; last lines of {}:", log.display());
        for line in tail {
            eprintln!("  | {line}");
        }
    }
    let latency = sup.latency_report(false)?;
    drop(sup);
    drop(bus);
    let ended = result?;
    let clean = outcome.exits.iter().all(|e| e.success) && outcome.given_up.is_empty();
    // A replay has no world nor camera to report: its figures are the replayed
    // last state's, as the supervisor read it.
    let mut s = ending.summary(outcome, spec.overrides.replay.is_none())?;
    if plot && s.recording.as_ref().is_some_and(|r| !r.files.is_empty()) {
        s.pictures = draw_pictures(bins, &spec.run_dir);
    }
    // The summary reaches the terminal whatever becomes of the files (a full disk):
    // the run's results are never lost with them.
    let latency_path = spec.run_dir.join(LATENCY_FILE);
    let mut unwritten = Vec::new();
    for (file, written) in [
        (&path, swarm::report::write_json(&path, &s)),
        (
            &latency_path,
            swarm::report::write_json(&latency_path, &latency),
        ),
    ] {
        if let Err(e) = written {
            unwritten.push((file.clone(), e));
        }
    }
    let written = |p: &Path| !unwritten.iter().any(|(u, _)| u == p);
    print_summary(&s, &path, written(&path));
    print_latency(&latency, &latency_path, written(&latency_path));
    if !unwritten.is_empty() {
        for (_, e) in &unwritten {
            eprintln!("supervisor: error: {e}");
        }
        let names: Vec<String> = unwritten
            .iter()
            .map(|(p, _)| p.display().to_string())
            .collect();
        eprintln!(
            "supervisor: the run's results above are not all on disk ({} missing)",
            names.join(", ")
        );
        return Ok(ExitCode::from(2));
    }
    Ok(match ended {
        Ended::Completed | Ended::Shutdown if clean => ExitCode::SUCCESS,
        Ended::Completed | Ended::Shutdown => ExitCode::from(1),
        Ended::GaveUp(name) => {
            eprintln!("the run ended because {name} is down for good");
            ExitCode::from(1)
        }
        Ended::Interrupted => ExitCode::from(130),
    })
}

/// What a run's summary is made of once its swarm has stopped.
struct Ending<'a> {
    spec: &'a RunSpec,
    topo: &'a Topology,
    wall_start: Instant,
    /// The last world state the supervisor read, for a world that left no report.
    world_fallback: Option<WorldReport>,
    /// The camera's totals from its last frame, for a camera that left no report.
    camera_fallback: Option<CameraReport>,
    /// Formation laws: the sampled true positions and the activations seen.
    formation: Option<(formation::Tracker, Vec<formation::Activations>)>,
}

impl Ending<'_> {
    /// The summary of the run with `outcome`; `say` tells on the console what
    /// stands in for a missing report.
    fn summary(&self, outcome: Outcome, say: bool) -> Result<summary::Summary> {
        let (spec, topo) = (self.spec, self.topo);
        // Without the world's own report (it was given up, say), the last state the
        // supervisor read stands in: the summary is made either way.
        let world: WorldReport = match read_json(&spec.run_dir.join(swarm::report::WORLD_FILE)) {
            Ok(w) => w,
            Err(e) => match &self.world_fallback {
                Some(w) => {
                    if say {
                        eprintln!("the world wrote no final report ({e:#}); using the last state it published");
                    }
                    w.clone()
                }
                None => return Err(e.context("the world wrote no final report")),
            },
        };
        let camera: CameraReport = if topo.camera.enabled {
            match read_json(&spec.run_dir.join(swarm::report::CAMERA_FILE)) {
                Ok(c) => c,
                Err(e) => {
                    if say {
                        eprintln!(
                            "the camera wrote no final report ({e:#}); using the totals of its last frame"
                        );
                    }
                    self.camera_fallback.clone().unwrap_or_default()
                }
            }
        } else {
            CameraReport::default()
        };
        let mut s = summary::build(
            topo,
            &world,
            &camera,
            self.wall_start.elapsed().as_secs_f64(),
            outcome.exits,
            outcome.restarts,
            outcome.given_up,
        );
        s.timeline = outcome.timeline;
        if let Some((tracker, activations)) = &self.formation {
            let mut tracker = tracker.clone();
            let last = world
                .robots
                .iter()
                .map(|r| (r.id, Point2::new(r.x_m, r.y_m)));
            tracker.finish(world.sim_time_s, last.collect());
            let mut f = tracker.summary(world.contacts, activations.clone());
            f.perception = world.perception.clone();
            s.formation = Some(f);
        }
        if topo.record.enabled {
            let file = spec.run_dir.join(swarm::report::RECORDING_FILE);
            s.recording = Some(
                match swarm::report::read_json::<swarm::report::RecordingReport>(&file) {
                    Ok(r) => summary::Recording::of(&r),
                    Err(e) => {
                        summary::Recording::missing(format!("the recorder left no report: {e}"))
                    }
                },
            );
        }
        Ok(s)
    }
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    Ok(swarm::report::read_json(path)?)
}

/// `supervisor status`.
fn status(run: &RunArg, json: bool) -> Result<ExitCode> {
    let dir = control::find_run(run.dir.as_deref())?;
    let r = control::request(&dir, &Request::Status)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{}", control::table(&r));
    }
    Ok(ExitCode::SUCCESS)
}

/// `supervisor bench ipc ARGS`: becomes the benchmark (its output, its exit status,
/// Ctrl-C reaching it directly).
fn bench(what: BenchArg, args: &[String]) -> Result<ExitCode> {
    use std::os::unix::process::CommandExt;
    let bin = match what {
        BenchArg::Ipc => "ipc-bench",
    };
    let dir = bin_dir(&[bin])?;
    let err = std::process::Command::new(dir.join(bin)).args(args).exec();
    Err(anyhow!("running {}: {err}", dir.join(bin).display()))
}

/// `supervisor replay`: a run whose one process publishes the recording again; its
/// topology and overrides are the recording's (`recording topology`).
fn replay(
    mut what: swarm::run::Replay,
    sets: &[String],
    run_dir: Option<PathBuf>,
    quiet: bool,
) -> Result<ExitCode> {
    if !sets.is_empty() {
        bail!("--set changes what an agent computes: it goes with --check agent-N");
    }
    if !(what.rate > 0.0 && what.rate.is_finite()) {
        bail!("--rate must be a positive number, got {}", what.rate);
    }
    what.recording = what
        .recording
        .canonicalize()
        .with_context(|| format!("{}", what.recording.display()))?;
    let dir = bin_dir(&["recorder"])?;
    let out = std::process::Command::new(dir.join("recording"))
        .arg("topology")
        .arg(&what.recording)
        .output()
        .context("running the recording tool")?;
    if !out.status.success() {
        bail!(
            "{}",
            String::from_utf8_lossy(&out.stderr)
                .trim()
                .trim_start_matches("recording: error: ")
        );
    }
    let found: RecordedTopology =
        serde_json::from_slice(&out.stdout).context("reading the recording tool's answer")?;
    let file = std::env::temp_dir().join(format!("swarm-replay-{}.toml", std::process::id()));
    std::fs::write(&file, &found.text).with_context(|| format!("writing {}", file.display()))?;
    let mut overrides = found.overrides;
    overrides.record = Some(false);
    overrides.replay = Some(what);
    let result = run(&file, overrides, run_dir, quiet, false);
    let _ = std::fs::remove_file(&file);
    result
}

/// What `recording topology` answers: the recorded topology file and the overrides
/// it ran under.
#[derive(serde::Deserialize)]
struct RecordedTopology {
    text: String,
    overrides: Overrides,
}

/// The run's pictures from its recording (`recording plot`): the files drawn. A
/// failure is said and costs the run nothing.
fn draw_pictures(bins: &Path, run_dir: &Path) -> Vec<String> {
    let tool = bins.join("recording");
    match std::process::Command::new(&tool)
        .arg("plot")
        .arg(run_dir)
        .output()
    {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|l| l.ends_with(".png"))
            .map(str::to_string)
            .collect(),
        Ok(out) => {
            eprintln!(
                "supervisor: no pictures: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
            Vec::new()
        }
        Err(e) => {
            eprintln!("supervisor: no pictures: running {}: {e}", tool.display());
            Vec::new()
        }
    }
}

/// `info` and `plot`: the recorder crate's `recording` tool, beside the supervisor.
fn recording(args: &[std::ffi::OsString]) -> Result<ExitCode> {
    use std::os::unix::process::CommandExt;
    let dir = bin_dir(&["recorder", "agent"])?;
    let tool = dir.join("recording");
    let err = std::process::Command::new(&tool).args(args).exec();
    Err(anyhow!("running {}: {err}", tool.display()))
}

/// The file a finished run keeps its latency profile in.
const LATENCY_FILE: &str = "latency.json";

/// `supervisor latency`: asks the live run, or reads a finished run's latency.json.
fn latency(
    run: &RunArg,
    watch: Option<f64>,
    json: bool,
    pairs: bool,
    group: bool,
    recent: bool,
) -> Result<ExitCode> {
    let dir = control::find_run(run.dir.as_deref())?;
    let shape = |r: profile::Report| if group { r.grouped() } else { r };
    let ask = || -> Result<Option<(f64, profile::Report)>> {
        match control::request(
            &dir,
            &Request::Latency {
                pairs: pairs || json,
                recent,
            },
        ) {
            Ok(r) if r.ok => Ok(r.latency.map(|l| (r.sim_time_s, *l))),
            Ok(r) => bail!("{}", r.message),
            Err(_) if !dir.join(control::SOCKET).exists() => Ok(None),
            Err(e) => Err(e),
        }
    };
    let Some(period) = watch else {
        let (live, report) = match ask()? {
            Some((t, r)) => (Some(t), r),
            None if recent => bail!("the run in {} is over: nothing is recent", dir.display()),
            None => {
                let path = dir.join(LATENCY_FILE);
                let r: profile::Report = read_json(&path).with_context(|| {
                    format!("the run in {} is over and left no profile", dir.display())
                })?;
                (None, r)
            }
        };
        let report = shape(report);
        if json {
            println!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            match live {
                Some(t) if recent => {
                    println!("{} at sim {t:.2} s, the last second:", dir.display())
                }
                Some(t) => println!("{} at sim {t:.2} s:", dir.display()),
                None => println!("{} (finished; {LATENCY_FILE}):", dir.display()),
            }
            print!("{}", report.table(pairs));
        }
        return Ok(ExitCode::SUCCESS);
    };
    if !(period > 0.0 && period.is_finite()) {
        bail!("--watch wants a positive number of seconds, got {period}");
    }
    loop {
        let Some((t, report)) = ask()? else {
            println!(
                "the run ended; its profile is in {}",
                dir.join(LATENCY_FILE).display()
            );
            return Ok(ExitCode::SUCCESS);
        };
        let report = shape(report);
        // Clear the screen, then the table: a live view in any terminal.
        print!("\x1b[2J\x1b[H");
        if json {
            println!("{}", serde_json::to_string(&report)?);
        } else {
            let window = if recent { ", the last second" } else { "" };
            println!(
                "{} at sim {t:.2} s{window} (every {period} s; Ctrl-C to stop):",
                dir.display()
            );
            print!("{}", report.table(pairs));
        }
        std::thread::sleep(Duration::from_secs_f64(period));
    }
}

/// A control verb: prints the supervisor's answer; exit 1 if it refused.
fn ask(run: &RunArg, request: Request) -> Result<ExitCode> {
    let dir = control::find_run(run.dir.as_deref())?;
    let r = control::request(&dir, &request)?;
    if r.ok {
        println!("{}", r.message);
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("supervisor: {}", r.message);
        Ok(ExitCode::from(1))
    }
}

/// `supervisor logs NAME [--follow]`: reads the log file itself, so it works also
/// after the run (`--run DIR` of a finished run).
fn show_logs(run: &RunArg, name: &str, follow: bool, lines: Option<usize>) -> Result<ExitCode> {
    use std::io::{Read, Seek, Write};
    let dir = match &run.dir {
        Some(d) => d.clone(),
        None => control::find_run(None)?,
    };
    let path = dir.join("logs").join(format!("{name}.log"));
    let mut file = std::fs::File::open(&path).map_err(|e| {
        let known: Vec<String> = std::fs::read_dir(dir.join("logs"))
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .filter_map(|e| {
                        e.file_name()
                            .to_string_lossy()
                            .strip_suffix(".log")
                            .map(str::to_string)
                    })
                    .collect()
            })
            .unwrap_or_default();
        anyhow!(
            "{}: {e} (logs of this run: {})",
            path.display(),
            if known.is_empty() {
                "none".into()
            } else {
                known.join(", ")
            }
        )
    })?;
    let mut text = String::new();
    file.read_to_string(&mut text)?;
    let all: Vec<&str> = text.lines().collect();
    let from = lines.map_or(0, |n| all.len().saturating_sub(n));
    let mut out = std::io::stdout().lock();
    for l in &all[from..] {
        writeln!(out, "{l}")?;
    }
    out.flush()?;
    if !follow {
        return Ok(ExitCode::SUCCESS);
    }
    let spec = RunSpec::load(&dir)?;
    let mut pos = file.stream_position()?;
    loop {
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(pos);
        if len > pos {
            file.seek(std::io::SeekFrom::Start(pos))?;
            let mut more = Vec::new();
            file.read_to_end(&mut more)?;
            pos += more.len() as u64;
            out.write_all(&more)?;
            out.flush()?;
        } else if !swarm::run::live_runs()
            .iter()
            .any(|r| r.owner_pid == spec.owner_pid)
        {
            return Ok(ExitCode::SUCCESS);
        } else {
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

/// The end of the summary: the run's latency, one row per kind of channel.
fn print_latency(r: &profile::Report, path: &Path, written: bool) {
    let g = r.grouped();
    let shown: Vec<_> = g
        .channels
        .iter()
        .filter(|c| c.latency.count > 0 && !c.channel.starts_with("stats/"))
        .collect();
    if shown.is_empty() {
        return;
    }
    if written {
        println!(
            "latency ({}; `supervisor latency --run DIR` for every channel):",
            path.display()
        );
    } else {
        println!("latency ({} could not be written):", path.display());
    }
    println!(
        "  {:<26} {:<10} {:>9} {:>9} {:>9} {:>9} {:>6}",
        "channel", "kind", "p50", "p99", "p99.9", "max", "lost"
    );
    for c in shown {
        let d = profile::duration_us;
        println!(
            "  {:<26} {:<10} {:>9} {:>9} {:>9} {:>9} {:>6}",
            c.channel,
            c.kind.as_str(),
            d(c.latency.p50_us),
            d(c.latency.p99_us),
            d(c.latency.p999_us),
            d(c.latency.max_us),
            c.lost
        );
    }
}

/// `1 robot`, `4 robots`.
fn robots_text(n: usize) -> String {
    if n == 1 {
        "1 robot".into()
    } else {
        format!("{n} robots")
    }
}

fn print_recording(r: &summary::Recording, run_dir: &Path) {
    let files: Vec<String> = r
        .files
        .iter()
        .map(|f| run_dir.join(f).display().to_string())
        .collect();
    if !files.is_empty() {
        println!(
            "  recording: {} ({:.1} MiB, {} messages, {} lost{})",
            files.join(", "),
            r.bytes as f64 / (1024.0 * 1024.0),
            r.messages,
            r.lost,
            if r.complete {
                ""
            } else {
                "; a segment was cut short"
            }
        );
    }
    for e in &r.errors {
        println!("  recording: error: {e}");
    }
}

/// A number with `digits` decimals and its unit, or `-` for none.
fn or_dash(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}{unit}"))
}

fn print_formation(f: &formation::FormationSummary) {
    println!("  {}", f.shape_text());
    if let Some(p) = &f.perception {
        let o = &p.overall;
        println!(
            "  perception: {} scans, {} robots made out ({} matched, error mean {}, max {}), {} in range not made out, {} ghosts",
            o.totals.scans,
            o.totals.sightings,
            o.totals.matched,
            or_dash(o.mean_error_m, 3, " m"),
            or_dash(Some(o.totals.error_max_m), 3, " m"),
            o.totals.missed,
            o.totals.ghosts
        );
    }
    let total: u64 = f.activations.iter().map(|a| a.count).sum();
    println!(
        "  activations {total} ({} robots), {} samples of the true positions, largest gap {:.3} s",
        f.activations.len(),
        f.samples,
        f.largest_sample_gap_s
    );
}

fn print_summary(s: &summary::Summary, path: &Path, written: bool) {
    let mode = s.mode.name();
    println!(
        "{}: {}, {mode}, {:.2} s simulated in {:.2} s wall ({:.1}x real time)",
        s.name,
        robots_text(s.robots),
        s.sim_time_s,
        s.wall_time_s,
        s.sim_time_s / s.wall_time_s.max(1e-9)
    );
    if let Some(f) = &s.formation {
        print_formation(f);
    } else {
        println!(
            "  optimum ({:.4}, {:.4}) m, team mean ({:.4}, {:.4}) m: error {:.4} m, worst robot {:.4} m, spread {:.4} m",
            s.optimum[0], s.optimum[1], s.final_mean[0], s.final_mean[1], s.mean_error_m, s.max_robot_error_m, s.disagreement_m
        );
    }
    if let Some(w) = s.weighted_optimum {
        println!(
            "  (the graph is unbalanced: the consensus-weighted optimum is ({:.4}, {:.4}) m)",
            w[0], w[1]
        );
    }
    println!(
        "  closest approach {}, contacts {}, missed commands {}",
        s.min_separation_m
            .map(|d| format!("{d:.3} m"))
            .unwrap_or_else(|| "-".into()),
        s.contacts,
        s.missed_commands
    );
    println!(
        "  camera: {} frames, {} detections, {} dropouts",
        s.camera_frames, s.detections, s.dropouts
    );
    if let Some(r) = &s.recording {
        print_recording(r, path.parent().unwrap_or(Path::new(".")));
    }
    if let Some(first) = s.pictures.first() {
        let dir = Path::new(first).parent().unwrap_or(Path::new("."));
        let names: Vec<&str> = s
            .pictures
            .iter()
            .filter_map(|p| Path::new(p).file_name().and_then(|n| n.to_str()))
            .collect();
        println!("  pictures: {}/ ({})", dir.display(), names.join(", "));
    }
    let failed: Vec<String> = s
        .exits
        .iter()
        .filter(|e| !e.success)
        .map(|e| format!("{} {}", e.process, e.status))
        .collect();
    if !s.restarts.is_empty() {
        let mut times: Vec<f64> = s
            .restarts
            .iter()
            .filter_map(|r| r.death_to_first_message_s)
            .collect();
        times.sort_by(f64::total_cmp);
        let median = times
            .get(times.len() / 2)
            .map_or("-".into(), |t| format!("{:.1} ms", t * 1e3));
        println!(
            "  restarts: {} (death to first message: median {median}, worst {})",
            s.restarts.len(),
            times
                .last()
                .map_or("-".into(), |t| format!("{:.1} ms", t * 1e3))
        );
    }
    if !s.given_up.is_empty() {
        println!("  given up: {}", s.given_up.join(", "));
    }
    if failed.is_empty() {
        println!("  all {} processes exited cleanly", s.exits.len());
    } else {
        println!("  failures: {}", failed.join(", "));
    }
    if written {
        println!("  summary: {}", path.display());
    } else {
        println!("  summary: {} could not be written", path.display());
    }
}
