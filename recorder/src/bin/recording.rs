//! `recording`: what a user does with a run's recording. The supervisor's `info` and
//! `plot` run it (`supervisor info RUN_DIR`), as `supervisor bench ipc` runs
//! ipc-bench: no process crate imports another.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use recorder::load::Recording;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(about = "A swarm run's recording: info, plot, check")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Channels, message counts, duration and sizes of a recording, and the run's
    /// name and seed.
    Info {
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
    },
    /// The run's pictures as PNG: paths, the team at a few instants, distance to
    /// the optimum, closest approach, estimation error.
    Plot {
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
        /// Simulated instants of the panels, in seconds (default: six, first to last).
        #[arg(long, value_delimiter = ',', value_name = "T1,T2,...")]
        at: Vec<f64>,
        /// Where the pictures go (default: `plots/` in the run directory).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// The recorded topology file and the command line's overrides it ran under, as
    /// JSON `{"text", "overrides"}` (for `supervisor replay`).
    Topology {
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
    },
    /// Replays a lockstep recording to a fresh agent process, fed only what its
    /// recorded self received, and compares every command it sends with the
    /// recorded one, bit for bit.
    Check {
        /// The agent: `agent-N`.
        process: String,
        /// A run directory (every segment) or one `.mcap` file.
        path: PathBuf,
        /// A change to the topology the agent runs under, `KEY=VALUE`
        /// (`algorithm.beta=0.2`); repeat for more.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
}

fn main() -> ExitCode {
    // A filter's output into a closed pipe (`| head`) ends it quietly, as any Unix
    // tool's, instead of a panic in `println!`.
    // SAFETY: setting a signal's disposition to the default before any thread exists.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Info { path } => info(&path).map(|()| ExitCode::SUCCESS),
        Cmd::Plot { path, at, out } => plot(&path, &at, out.as_deref()).map(|()| ExitCode::SUCCESS),
        Cmd::Topology { path } => topology(&path).map(|()| ExitCode::SUCCESS),
        Cmd::Check {
            process,
            path,
            sets,
        } => check(&process, &path, &sets),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("recording: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// A channel's figures across the segments.
#[derive(Default)]
struct Topic {
    messages: u64,
    bytes: u64,
    schema: String,
    encoding: String,
}

fn info(path: &Path) -> Result<()> {
    let rec = Recording::open(path)?;
    let topo = rec.topology();
    match &topo {
        Ok(t) => println!(
            "run:       {} (seed {}, {} robots, {})",
            t.name,
            t.seed,
            t.robots.len(),
            t.timing.mode.name()
        ),
        Err(e) => println!("run:       unknown ({e})"),
    }
    let mut topics: BTreeMap<&str, Topic> = BTreeMap::new();
    let (mut first, mut last) = (u64::MAX, 0u64);
    let (mut sim_first, mut sim_last) = (u64::MAX, 0u64);
    for m in rec.messages() {
        let t = topics.entry(&m.topic).or_default();
        t.messages += 1;
        t.bytes += m.data.len() as u64;
        if t.schema.is_empty() {
            t.schema.clone_from(&m.schema);
            t.encoding.clone_from(&m.encoding);
        }
        first = first.min(m.log_time_ns);
        last = last.max(m.log_time_ns);
        if m.topic == swarm::channels::WORLD_STATE.name() {
            sim_first = sim_first.min(m.publish_time_ns);
            sim_last = sim_last.max(m.publish_time_ns);
        }
    }
    for s in &rec.segments {
        let bytes = std::fs::metadata(&s.path).map_or(0, |m| m.len());
        println!(
            "segment:   {} ({}, {} messages{})",
            s.path.display(),
            size(bytes),
            s.messages.len(),
            if s.truncated {
                "; cut short: read to its last closed chunk"
            } else {
                ""
            }
        );
    }
    let total: u64 = topics.values().map(|t| t.messages).sum();
    println!("messages:  {total}");
    if total > 0 {
        println!(
            "duration:  {:.3} s wall clock ({} to {})",
            (last - first) as f64 / 1e9,
            utc(first),
            utc(last)
        );
    }
    if sim_first <= sim_last {
        println!(
            "simulated: {:.3} s to {:.3} s",
            sim_first as f64 / 1e9,
            sim_last as f64 / 1e9
        );
    }
    println!("channels:");
    let width = topics.keys().map(|k| k.len()).max().unwrap_or(0);
    for (name, t) in &topics {
        println!(
            "  {name:<width$}  {:>8} msgs  {:>9}  {} ({})",
            t.messages,
            size(t.bytes),
            t.schema,
            t.encoding
        );
    }
    Ok(())
}

fn plot(path: &Path, at: &[f64], out: Option<&Path>) -> Result<()> {
    let rec = Recording::open(path)?;
    let topo = rec.topology()?;
    let data = rec.run_data(topo)?;
    if data.truth.is_empty() {
        bail!("{} holds no world state: nothing to draw", path.display());
    }
    let out = match out {
        Some(o) => o.to_path_buf(),
        None if path.is_dir() => path.join("plots"),
        None => path.with_extension("plots"),
    };
    let pictures = recorder::plot::render(&data, at)?;
    let written = pictures
        .write(&out)
        .with_context(|| format!("writing the pictures into {}", out.display()))?;
    for p in &written {
        println!("{}", p.display());
    }
    for s in &pictures.skipped {
        println!("{}: not drawn ({})", s.name, s.why);
    }
    Ok(())
}

fn topology(path: &Path) -> Result<()> {
    let rec = Recording::open(path)?;
    // The topology must load as recorded: a replay runs under it.
    rec.topology()?;
    let text = rec
        .topology_text()
        .with_context(|| format!("{} has no topology attached", path.display()))?;
    let overrides = rec.spec().map(|s| s.overrides).unwrap_or_default();
    let answer = serde_json::json!({ "text": text, "overrides": overrides });
    println!("{answer}");
    Ok(())
}

/// Exit 0 when every command agrees, 1 when one differs.
fn check(process: &str, path: &Path, sets: &[String]) -> Result<ExitCode> {
    let exe = std::env::current_exe().context("locating the recording tool")?;
    let agent = exe.with_file_name("agent");
    if !agent.exists() {
        bail!(
            "{} is missing: build the agent (cargo build -p agent)",
            agent.display()
        );
    }
    let r = recorder::check::check(path, process, sets, &agent)?;
    let changed = if sets.is_empty() {
        String::new()
    } else {
        format!(" with {}", sets.join(", "))
    };
    match &r.first {
        None => {
            println!(
                "{}{changed}: all {} commands agree bit for bit with the recording",
                r.process, r.steps
            );
            Ok(ExitCode::SUCCESS)
        }
        Some(d) => {
            println!(
                "{}{changed}: {} of {} commands differ from the recording; the first at step {} (t = {:.3} s):",
                r.process, r.differing, r.steps, d.step, d.sim_time_s
            );
            for (field, replayed, recorded) in &d.fields {
                println!(
                    "  {field}: {replayed} replayed, {recorded} recorded ({:+.3e})",
                    replayed - recorded
                );
            }
            if let Some((step, field, by)) = r.largest {
                println!("  largest difference: {field} by {by:.3e} at step {step}");
            }
            Ok(ExitCode::from(1))
        }
    }
}

fn size(bytes: u64) -> String {
    if bytes >= 1 << 20 {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    } else if bytes >= 1 << 10 {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    } else {
        format!("{bytes} B")
    }
}

/// `2026-12-18T10:55:01.234Z` from nanoseconds since 1970.
fn utc(ns: u64) -> String {
    swarm::time::utc_stamp(std::time::UNIX_EPOCH + std::time::Duration::from_nanos(ns))
}
