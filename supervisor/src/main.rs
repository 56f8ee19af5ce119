//! The supervisor: starts a swarm from one topology file, watches it, stops it and
//! reports what happened.

mod children;
mod summary;

use anyhow::{anyhow, bail, Context, Result};
use children::{describe, spawn, stop_all, Proc, Swarm};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};
use summary::{CameraReport, ExitStatus, FinalPose, WorldReport};
use swarm::channel::{Bus, Capacity, Pub, SliceSub, Sub};
use swarm::msg::{self, names, Goal, Header, RobotTruth, Status, WorldStateHeader};
use swarm::run::{Overrides, RunSpec};
use swarm::topology::{Mode, Topology};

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
    },
    /// Check a topology file and print what it describes.
    Check {
        /// The topology file.
        file: PathBuf,
    },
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
        } => {
            let overrides = Overrides {
                duration_s: duration,
                lockstep: mode.map(|m| matches!(m, ModeArg::Lockstep)),
                rate,
                seed,
            };
            run(&file, overrides, run_dir, quiet)
        }
        Cmd::Check { file } => check(&file),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("supervisor: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn load(file: &Path) -> Result<Topology> {
    let topo = swarm::topology::load(file).map_err(|e| anyhow!("{e}"))?;
    for w in &topo.warnings {
        eprintln!("{w}");
    }
    Ok(topo)
}

fn check(file: &Path) -> Result<ExitCode> {
    let topo = load(file)?;
    let opt = summary::optimum(&topo);
    let mode = mode_name(topo.timing.mode);
    println!(
        "{}: {} robots, {mode}, {} s, optimum at ({:.4}, {:.4}) m",
        topo.name,
        topo.robots.len(),
        topo.timing.duration_s,
        opt.x,
        opt.y
    );
    if let Some(w) = summary::weighted_optimum(&topo) {
        println!(
            "  the graph is unbalanced: weighted optimum at ({:.4}, {:.4}) m",
            w.x, w.y
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Where the world, camera and agent binaries are: `SWARM_BIN_DIR`, else beside this one.
/// Under `cargo run` the siblings are built first, so that they are never stale.
fn bin_dir() -> Result<PathBuf> {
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
        cmd.current_dir(manifest).args([
            "build", "--quiet", "-p", "world", "-p", "camera", "-p", "agent",
        ]);
        if release {
            cmd.arg("--release");
        }
        eprintln!("building world, camera and agent (cargo build -p world -p camera -p agent)");
        let status = cmd.status().context("building the swarm's processes")?;
        if !status.success() {
            bail!("building world, camera and agent failed");
        }
    }
    for b in ["world", "camera", "agent"] {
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
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // UTC date and time without a calendar crate: days since 1970 to y-m-d.
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    PathBuf::from("runs").join(format!(
        "{}-{y:04}{m:02}{d:02}-{:02}{:02}{:02}-{}",
        topo.name,
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        std::process::id()
    ))
}

/// Howard Hinnant's days-to-civil algorithm.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

struct Watch {
    state: SliceSub<RobotTruth, WorldStateHeader>,
    statuses: Vec<(String, Sub<Status>)>,
    goal: Pub<Goal>,
}

fn run(
    file: &Path,
    overrides: Overrides,
    run_dir: Option<PathBuf>,
    quiet: bool,
) -> Result<ExitCode> {
    let mut topo = load(file)?;
    overrides.apply(&mut topo);
    if !(topo.timing.duration_s > 0.0 && topo.timing.duration_s.is_finite()) {
        bail!("duration must be positive, got {}", topo.timing.duration_s);
    }
    if !(topo.timing.rate > 0.0 && topo.timing.rate.is_finite()) {
        bail!("rate must be positive, got {}", topo.timing.rate);
    }
    let bins = bin_dir()?;
    let wall_start = Instant::now();
    for stale in swarm::run::clear_stale_runs() {
        eprintln!("cleared shared memory left by a dead run ({stale})");
    }
    let run_dir = run_dir.unwrap_or_else(|| default_run_dir(&topo));
    std::fs::create_dir_all(&run_dir)
        .with_context(|| format!("creating run directory {}", run_dir.display()))?;
    let run_dir = run_dir.canonicalize()?;
    std::fs::copy(file, run_dir.join(swarm::run::TOPOLOGY_FILE))
        .with_context(|| format!("copying {} into the run directory", file.display()))?;
    let spec = RunSpec::create(&run_dir, overrides)?;
    let _cleanup = Cleanup(&spec);
    supervise(&spec, &topo, &bins, quiet, wall_start)
}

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
    wall_start: Instant,
) -> Result<ExitCode> {
    let bus = Bus::open(spec, "supervisor", Capacity::for_robots(topo.robots.len()))?;
    let mut statuses = vec![(
        "world".to_string(),
        bus.polled_subscriber(names::WORLD_STATUS)?,
    )];
    if topo.camera.enabled {
        statuses.push((
            "camera".to_string(),
            bus.polled_subscriber(names::CAMERA_STATUS)?,
        ));
    }
    for r in &topo.robots {
        statuses.push((
            format!("agent-{}", r.id),
            bus.polled_subscriber(&names::status(r.id))?,
        ));
    }
    let watch = Watch {
        state: bus.polled_slice_subscriber(names::WORLD_STATE)?,
        statuses,
        goal: bus.publisher(names::DRIVER_GOAL)?,
    };
    watch.goal.send(Goal {
        header: Header::new(0, 0, msg::SENDER_SUPERVISOR),
        kind: msg::goal_kind::HOLD,
        reserved: 0,
    })?;

    let run_arg = spec.run_dir.to_string_lossy().into_owned();
    let mut swarm = Swarm::default();
    let mut start = |name: &str, bin: &str, extra: &[String]| -> Result<()> {
        let mut args = vec!["--run".to_string(), run_arg.clone()];
        args.extend_from_slice(extra);
        swarm
            .procs
            .push(spawn(name, &bins.join(bin), &args, &spec.run_dir)?);
        Ok(())
    };
    start("world", "world", &[])?;
    if topo.camera.enabled {
        start("camera", "camera", &[])?;
    }
    for r in &topo.robots {
        start(
            &format!("agent-{}", r.id),
            "agent",
            &["--id".into(), r.id.to_string()],
        )?;
    }
    eprintln!(
        "started {} processes for {} ({} robots, {}); run directory {}",
        swarm.procs.len(),
        topo.name,
        topo.robots.len(),
        mode_name(topo.timing.mode),
        spec.run_dir.display()
    );

    let result = drive(&bus, &watch, topo, &mut swarm.procs, quiet);
    stop_all(&mut swarm.procs, Duration::from_secs(2));
    let procs = &swarm.procs;
    drop(watch);
    drop(bus);
    let exits: Vec<ExitStatus> = procs
        .iter()
        .map(|p| {
            let status = p.exit.expect("stop_all reaps every process");
            ExitStatus {
                process: p.name.clone(),
                status: describe(&status),
                success: status.success(),
            }
        })
        .collect();
    for p in procs {
        if let Some(s) = p.exit {
            if !s.success() {
                eprintln!(
                    "{} {}; last lines of {}:",
                    p.name,
                    describe(&s),
                    p.log.display()
                );
                for line in p.log_tail(5).lines() {
                    eprintln!("  | {line}");
                }
            }
        }
    }
    let ended = result?;
    let world: WorldReport =
        read_json(&spec.run_dir.join("world.json")).context("the world wrote no final report")?;
    let camera: CameraReport = if topo.camera.enabled {
        read_json(&spec.run_dir.join("camera.json")).unwrap_or_default()
    } else {
        CameraReport::default()
    };
    let s = summary::build(
        topo,
        &world,
        &camera,
        wall_start.elapsed().as_secs_f64(),
        exits,
    );
    let path = spec.run_dir.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&s)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    print_summary(&s, &path);
    Ok(match ended {
        Ended::Completed if s.exits.iter().all(|e| e.success) => ExitCode::SUCCESS,
        Ended::Completed => ExitCode::from(1),
        Ended::Interrupted => ExitCode::from(130),
    })
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

enum Ended {
    Completed,
    Interrupted,
}

/// Waits for every process to be ready, starts the swarm, follows it to the end.
fn drive(
    bus: &Bus,
    watch: &Watch,
    topo: &Topology,
    procs: &mut [Proc],
    quiet: bool,
) -> Result<Ended> {
    // Short polls while starting, so that start-up costs what the processes need.
    let poll = Duration::from_millis(2);
    let ready_deadline = Instant::now() + Duration::from_secs(60);
    let mut ready = vec![false; watch.statuses.len()];
    while !ready.iter().all(|r| *r) {
        for (i, (_, sub)) in watch.statuses.iter().enumerate() {
            if sub.latest()?.is_some_and(|s| s.phase == msg::phase::READY) {
                ready[i] = true;
            }
        }
        procs.iter_mut().for_each(|p| {
            p.reap();
        });
        if let Some(p) = procs.iter().find(|p| p.exit.is_some()) {
            bail!(
                "{} {} before the swarm started:\n{}",
                p.name,
                describe(&p.exit.expect("just reaped")),
                p.log_tail(8)
            );
        }
        if Instant::now() > ready_deadline {
            let missing: Vec<&str> = watch
                .statuses
                .iter()
                .zip(&ready)
                .filter(|(_, r)| !**r)
                .map(|((n, _), _)| n.as_str())
                .collect();
            bail!("not ready after 60 s: {missing:?}");
        }
        if !bus.sleep(poll) {
            return Ok(Ended::Interrupted);
        }
    }
    watch.goal.send(Goal {
        header: Header::new(1, 0, msg::SENDER_SUPERVISOR),
        kind: msg::goal_kind::RUN,
        reserved: 0,
    })?;
    eprintln!("all {} processes ready: running", procs.len());

    let opt = summary::optimum(topo);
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
    let poll = Duration::from_millis(10);
    let mut last_progress = Instant::now();
    let mut last_sim = 0u64;
    let stall = Duration::from_secs(60);
    let world_index = procs
        .iter()
        .position(|p| p.name == "world")
        .expect("world started");
    loop {
        let mut latest: Option<(f64, Vec<FinalPose>)> = None;
        watch.state.for_each(|h, robots| {
            latest = Some((
                h.header.sim_time_s(),
                robots
                    .iter()
                    .map(|r| FinalPose {
                        id: r.id,
                        x_m: r.x_m,
                        y_m: r.y_m,
                        heading_rad: r.heading_rad,
                    })
                    .collect(),
            ));
        })?;
        if let Some((t, poses)) = latest {
            let (_, err, _, _) = summary::merit(opt, &poses);
            bar.set_position((t * 1000.0) as u64);
            bar.set_message(format!(
                "{t:7.2}/{:.0} s  team to optimum {err:.3} m",
                topo.timing.duration_s
            ));
            let ns = swarm::time::s_to_ns(t);
            if ns != last_sim {
                last_sim = ns;
                last_progress = Instant::now();
            }
        }
        for p in procs.iter_mut() {
            if p.reap() && p.name != "world" && !p.exit.is_some_and(|s| s.success()) {
                let status = p.exit.expect("just reaped");
                bar.suspend(|| {
                    eprintln!(
                        "{} {} (pid {}) after {:.1} s; the swarm goes on without it",
                        p.name,
                        describe(&status),
                        p.child.id(),
                        p.started.elapsed().as_secs_f64()
                    )
                });
            }
        }
        if procs[world_index].exit.is_some() {
            bar.finish_and_clear();
            return Ok(Ended::Completed);
        }
        if last_progress.elapsed() > stall {
            bar.finish_and_clear();
            bail!("simulated time has not moved for {stall:?}: the swarm is stuck");
        }
        if !bus.sleep(poll) {
            bar.finish_and_clear();
            eprintln!("interrupted: stopping the swarm");
            return Ok(Ended::Interrupted);
        }
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    }
}

fn print_summary(s: &summary::Summary, path: &Path) {
    let mode = mode_name(s.mode);
    println!(
        "{}: {} robots, {mode}, {:.2} s simulated in {:.2} s wall ({:.1}x real time)",
        s.name,
        s.robots,
        s.sim_time_s,
        s.wall_time_s,
        s.sim_time_s / s.wall_time_s.max(1e-9)
    );
    println!(
        "  optimum ({:.4}, {:.4}) m, team mean ({:.4}, {:.4}) m: error {:.4} m, worst robot {:.4} m, spread {:.4} m",
        s.optimum[0], s.optimum[1], s.final_mean[0], s.final_mean[1], s.mean_error_m, s.max_robot_error_m, s.disagreement_m
    );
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
    let failed: Vec<String> = s
        .exits
        .iter()
        .filter(|e| !e.success)
        .map(|e| format!("{} {}", e.process, e.status))
        .collect();
    if failed.is_empty() {
        println!("  all {} processes exited cleanly", s.exits.len());
    } else {
        println!("  failures: {}", failed.join(", "));
    }
    println!("  summary: {}", path.display());
}
