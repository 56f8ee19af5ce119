//! `ipc-bench`: round trips of 64 B to 1 MiB between two real processes, on one core
//! and across two, busy polling and blocking, for the swarm's channel layer, bare
//! iceoryx2 with the same settings, a Unix datagram socket, UDP over loopback and
//! one shared cache line (the floor); plus one publisher to 16 subscriber processes.
//!
//! How it fits together: `main` runs the matrix in rounds (every case once per round,
//! transports cycled innermost, so that the machine's noise hits all alike) and merges
//! each case's histograms over the rounds. A case starts its echo process(es) by
//! re-executing this binary with the hidden `__echo` sub-command ([`case::EchoArgs`]);
//! [`sys`] pins, guards and reaps them; [`iox`], [`sock`] and [`line`] hold both
//! sides of each transport; [`env`] owns the scratch iceoryx2 runs and removes them.

mod case;
mod env;
mod iox;
mod line;
mod sock;
mod sys;

use anyhow::{bail, Context, Result};
use case::{parse_payload, payload_name, Case, EchoArgs, Measure, Placement, Transport, Wait};
use clap::{Parser, Subcommand};
use hdrhistogram::Histogram;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Round trips over the swarm's channel layer, bare iceoryx2, Unix datagram and UDP
/// sockets, and one shared cache line; and one publisher to many subscribers.
#[derive(Debug, Parser)]
#[command(name = "ipc-bench", version)]
struct Cli {
    #[command(subcommand)]
    echo: Option<Hidden>,
    /// Transports to measure (default: all).
    #[arg(long, value_enum, value_delimiter = ',')]
    transport: Vec<Transport>,
    /// Payloads: 64, 1K, 64K, 1M (default: all).
    #[arg(long, value_parser = parse_payload, value_delimiter = ',')]
    payload: Vec<usize>,
    /// Placements: same, across (default: both).
    #[arg(long, value_enum, value_delimiter = ',')]
    placement: Vec<Placement>,
    /// Waits: busy, blocking (default: both).
    #[arg(long, value_enum, value_delimiter = ',')]
    wait: Vec<Wait>,
    /// Round trips recorded per 64 B case, over all rounds (1 KiB the same, 64 KiB a
    /// quarter, 1 MiB a twentieth; fan-out a tenth).
    #[arg(long)]
    iterations: Option<u64>,
    /// Rounds the matrix is run in (histograms merged).
    #[arg(long)]
    rounds: Option<u64>,
    /// A small run of the whole matrix (a smoke test).
    #[arg(long)]
    quick: bool,
    /// Subscriber processes of the fan-out (0: no fan-out).
    #[arg(long, default_value_t = 16)]
    subscribers: usize,
    /// Longest a busy case that shares a core records per round, seconds: busy
    /// fan-out and busy on one core, where the spinners take turns by time slice.
    #[arg(long)]
    busy_cap: Option<f64>,
    /// Only the fan-out.
    #[arg(long)]
    fanout_only: bool,
    /// Writes every row (and the machine, options, notes) as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum Hidden {
    /// One echo (or fan-out subscriber) process of a case.
    #[command(name = "__echo", hide = true)]
    Echo(EchoArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(Hidden::Echo(a)) = &cli.echo {
        return match echo_main(a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("ipc-bench echo ({} {}): {e:#}", a.transport.name(), a.key);
                ExitCode::FAILURE
            }
        };
    }
    match bench_main(&cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) if e.is::<sys::Interrupted>() => {
            eprintln!("ipc-bench: interrupted; children ended, shared memory removed");
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("ipc-bench: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn echo_main(a: &EchoArgs) -> Result<()> {
    sys::pin_to(a.cpu)?;
    match a.transport {
        Transport::Channel => iox::channel_echo(a),
        Transport::ChannelUnmeasured => {
            swarm::latency::set_enabled(false);
            iox::channel_echo(a)
        }
        Transport::Iceoryx2 => iox::bare_echo(a),
        Transport::Unix => sock::unix_echo(a),
        Transport::Udp => sock::udp_echo(a),
        Transport::Cacheline => line::line_echo(a),
    }
}

/// One printed and JSON row.
#[derive(Debug, Serialize)]
struct Row {
    kind: &'static str,
    transport: Transport,
    payload_bytes: usize,
    placement: Placement,
    wait: Wait,
    subscribers: usize,
    samples: u64,
    p50_us: f64,
    p99_us: f64,
    p999_us: f64,
    max_us: f64,
    /// p50 / p50 of the cache line, same payload, placement and wait.
    ratio_floor: Option<f64>,
    /// p50 / p50 of bare iceoryx2, same payload, placement and wait.
    ratio_iceoryx2: Option<f64>,
    /// Busy fan-out rounds cut short by the time cap.
    capped_rounds: u64,
    error: Option<String>,
}

#[derive(Debug, Serialize)]
struct Report {
    command: String,
    machine: Machine,
    rounds: u64,
    iterations: u64,
    prefixes: Vec<String>,
    notes: Vec<String>,
    rows: Vec<Row>,
    wall_s: f64,
    leftover_shm_files: Vec<String>,
}

#[derive(Debug, Serialize)]
struct Machine {
    nproc: usize,
    kernel: String,
    cpu_model: String,
}

fn machine(nproc: usize) -> Machine {
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .unwrap_or_default()
        .trim()
        .to_string();
    let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
        .unwrap_or_default()
        .lines()
        .find_map(|l| {
            l.strip_prefix("model name")
                .map(|r| r.trim_start_matches([' ', '\t', ':']).to_string())
        })
        .unwrap_or_default();
    Machine {
        nproc,
        kernel,
        cpu_model,
    }
}

/// Recorded round trips for `case` over all rounds, given the 64 B count.
fn total_iterations(base: u64, case: &Case) -> u64 {
    if case.subscribers > 1 {
        return (base / 10).max(10);
    }
    match case.payload {
        p if p >= 1 << 20 => (base / 20).max(10),
        p if p >= 64 << 10 => (base / 4).max(10),
        _ => base.max(10),
    }
}

struct Merged {
    hist: Histogram<u64>,
    capped: u64,
    error: Option<String>,
}

fn bench_main(cli: &Cli) -> Result<bool> {
    sys::take_termination_signals()?;
    let started = Instant::now();
    let cpus = sys::allowed_cpus();
    // SAFETY: sysconf has no preconditions.
    let nproc = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1) as usize;
    let cpu = cpus[0];
    sys::pin_to(cpu)?;
    let other = cpus.get(1).copied();
    let quick = cli.quick;
    let base = cli.iterations.unwrap_or(if quick { 200 } else { 20_000 });
    let rounds = cli.rounds.unwrap_or(if quick { 1 } else { 3 }).max(1);
    let cap = Duration::from_secs_f64(
        cli.busy_cap
            .unwrap_or(if quick { 0.2 } else { 0.5 })
            .max(0.001),
    );

    let mut notes = Vec::new();
    let (usnd, urcv, unix_chunk) = sock::probe_unix()?;
    notes.push(if unix_chunk >= 1 << 20 {
        format!("unix: SO_SNDBUF/SO_RCVBUF raised to {usnd}/{urcv} B (asked {} B): every payload is one datagram", sock::SOCK_BUF)
    } else {
        format!("unix: SO_SNDBUF/SO_RCVBUF raised to {usnd}/{urcv} B: the largest datagram that passes is {unix_chunk} B, so larger payloads are split into datagrams of {unix_chunk} B")
    });
    let (dsnd, drcv) = sock::probe_udp()?;
    let m = sock::UDP_MAX;
    notes.push(format!(
        "udp: one datagram carries at most {m} B: 64 KiB is split into 2 datagrams ({m} + {}), 1 MiB into 17 (16 x {m} + {}); SO_SNDBUF/SO_RCVBUF raised to {dsnd}/{drcv} B",
        (64 << 10) - m,
        (1 << 20) - 16 * m
    ));
    notes.push("every sender writes the whole payload on every message (in place in shared memory for iceoryx2 and the cache line, into its user buffer for sockets, which the kernel then copies in and out); every receiver reads the sequence number (word 0)".into());
    notes.push("cacheline: 64 B is one line ping-ponged (turn word + 7 words); larger payloads also write their other bytes in place in a shared region before handing over the turn".into());
    if other.is_none() {
        notes.push("only one CPU allowed: no across-core rows".into());
    }

    // The matrix, in round order: transports innermost.
    let pick = |v: &Vec<Transport>| -> Vec<Transport> {
        if v.is_empty() {
            Transport::ALL.to_vec()
        } else {
            Transport::ALL
                .iter()
                .copied()
                .filter(|t| v.contains(t))
                .collect()
        }
    };
    let transports = pick(&cli.transport);
    let payloads: Vec<usize> = if cli.payload.is_empty() {
        case::PAYLOADS.to_vec()
    } else {
        case::PAYLOADS
            .iter()
            .copied()
            .filter(|p| cli.payload.contains(p))
            .collect()
    };
    let placements: Vec<Placement> = [Placement::Same, Placement::Across]
        .into_iter()
        .filter(|p| cli.placement.is_empty() || cli.placement.contains(p))
        .filter(|p| *p == Placement::Same || other.is_some())
        .collect();
    let waits: Vec<Wait> = [Wait::Busy, Wait::Blocking]
        .into_iter()
        .filter(|w| cli.wait.is_empty() || cli.wait.contains(w))
        .collect();
    let mut cases = Vec::new();
    if !cli.fanout_only {
        for &payload in &payloads {
            for &placement in &placements {
                for &wait in &waits {
                    for &transport in &transports {
                        cases.push(Case {
                            transport,
                            payload,
                            placement,
                            wait,
                            subscribers: 1,
                        });
                    }
                }
            }
        }
    }
    if cli.subscribers > 1 {
        for &placement in &placements {
            for &wait in &waits {
                for &transport in &transports {
                    if matches!(transport, Transport::Channel | Transport::Iceoryx2) {
                        cases.push(Case {
                            transport,
                            payload: 64,
                            placement,
                            wait,
                            subscribers: cli.subscribers,
                        });
                    }
                }
            }
        }
    }
    if cases.is_empty() {
        bail!("the filters leave no case to run");
    }

    let _ = swarm::run::clear_stale_runs();
    let scratch = env::Scratch::create()?;
    let prefixes = vec![scratch.chan.prefix.clone(), scratch.bare.prefix.clone()];
    let mut merged: BTreeMap<Case, Merged> = BTreeMap::new();
    {
        let env = env::Env::open(
            &scratch,
            cpu,
            other.unwrap_or(cpu),
            unix_chunk,
            cli.subscribers.max(1),
        )?;
        eprintln!(
            "ipc-bench: {} cases x {rounds} rounds; iceoryx2 prefixes {} (channel layer), {} (bare)",
            cases.len(),
            prefixes[0],
            prefixes[1]
        );
        let mut n = 0usize;
        for round in 0..rounds {
            for case in &cases {
                n += 1;
                // The total split over the rounds, the remainder to the first ones.
                let total = total_iterations(base, case);
                let per_round = total / rounds + u64::from(round < total % rounds);
                let warmup = (per_round / 10).max(if quick { 20 } else { 100 });
                let shares_core = case.subscribers > 1 || case.placement == Placement::Same;
                let case_cap = (shares_core && case.wait == Wait::Busy).then_some(cap);
                let mut m = Measure::new(warmup, per_round, case_cap)?;
                let key = format!("r{round}c{n}");
                let r = match case.transport {
                    Transport::Channel => iox::channel_initiate(&env, case, &key, &mut m),
                    Transport::ChannelUnmeasured => {
                        swarm::latency::set_enabled(false);
                        let r = iox::channel_initiate(&env, case, &key, &mut m);
                        swarm::latency::set_enabled(true);
                        r
                    }
                    Transport::Iceoryx2 => iox::bare_initiate(&env, case, &key, &mut m),
                    Transport::Unix => sock::unix_initiate(&env, case, &key, &mut m),
                    Transport::Udp => sock::udp_initiate(&env, case, &key, &mut m),
                    Transport::Cacheline => line::line_initiate(&env, case, &key, &mut m),
                };
                let entry = merged.entry(*case).or_insert_with(|| Merged {
                    hist: case::new_histogram().expect("valid bounds"),
                    capped: 0,
                    error: None,
                });
                match r {
                    Ok(()) => {
                        entry.hist.add(&m.hist).context("merging histograms")?;
                        entry.capped += u64::from(m.capped);
                    }
                    Err(e) if e.is::<sys::Interrupted>() || sys::stopping() => {
                        return Err(e.context(sys::Interrupted));
                    }
                    Err(e) => {
                        eprintln!(
                            "ipc-bench: {} {} {} {}: {e:#}",
                            case.transport.name(),
                            payload_name(case.payload),
                            case.placement.name(),
                            case.wait.name()
                        );
                        entry.error.get_or_insert(format!("{e:#}"));
                    }
                }
            }
        }
    }
    // Every port and node is gone now; what iceoryx2 left is removed with `scratch`.
    let rows = rows(&merged);
    drop(scratch);
    let leftovers: Vec<String> = std::fs::read_dir(swarm::run::SHM_DIR)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| prefixes.iter().any(|p| n.starts_with(p.as_str())))
                .collect()
        })
        .unwrap_or_default();
    let report = Report {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        machine: machine(nproc),
        rounds,
        iterations: base,
        prefixes,
        notes,
        rows,
        wall_s: started.elapsed().as_secs_f64(),
        leftover_shm_files: leftovers,
    };
    print_report(&report);
    if let Some(path) = &cli.json {
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, json).with_context(|| format!("{}", path.display()))?;
    }
    Ok(report.rows.iter().all(|r| r.error.is_none()) && report.leftover_shm_files.is_empty())
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

fn rows(merged: &BTreeMap<Case, Merged>) -> Vec<Row> {
    let p50 = |c: &Case| -> Option<u64> {
        merged
            .get(c)
            .filter(|m| m.error.is_none() && !m.hist.is_empty())
            .map(|m| m.hist.value_at_quantile(0.5))
    };
    let mut out = Vec::new();
    // Table order: round trips by payload, placement, wait, transport; then fan-out.
    let mut keys: Vec<&Case> = merged.keys().collect();
    keys.sort_by_key(|c| (c.subscribers, c.payload, c.placement, c.wait, c.transport));
    for c in keys {
        let m = &merged[c];
        let ok = m.error.is_none() && !m.hist.is_empty();
        let h = &m.hist;
        let mine = p50(c);
        let floor = p50(&Case {
            transport: Transport::Cacheline,
            ..*c
        });
        let bare = p50(&Case {
            transport: Transport::Iceoryx2,
            ..*c
        });
        let ratio = |base: Option<u64>| match (mine, base) {
            (Some(a), Some(b)) if b > 0 => Some(a as f64 / b as f64),
            _ => None,
        };
        out.push(Row {
            kind: if c.subscribers > 1 { "fanout" } else { "rtt" },
            transport: c.transport,
            payload_bytes: c.payload,
            placement: c.placement,
            wait: c.wait,
            subscribers: c.subscribers,
            samples: if ok { h.len() } else { 0 },
            p50_us: if ok {
                us(h.value_at_quantile(0.5))
            } else {
                0.0
            },
            p99_us: if ok {
                us(h.value_at_quantile(0.99))
            } else {
                0.0
            },
            p999_us: if ok {
                us(h.value_at_quantile(0.999))
            } else {
                0.0
            },
            max_us: if ok { us(h.max()) } else { 0.0 },
            ratio_floor: ratio(floor),
            ratio_iceoryx2: ratio(bare),
            capped_rounds: m.capped,
            error: m.error.clone(),
        });
    }
    out
}

fn fmt_ratio(r: Option<f64>) -> String {
    r.map_or_else(|| "-".into(), |r| format!("{r:.2}"))
}

fn print_report(r: &Report) {
    println!(
        "ipc-bench: {} CPUs, Linux {}, {}; {} rounds, {} round trips per 64 B case; {:.0} s",
        r.machine.nproc, r.machine.kernel, r.machine.cpu_model, r.rounds, r.iterations, r.wall_s
    );
    for n in &r.notes {
        println!("note: {n}");
    }
    println!();
    println!("Round trips (RTT, microseconds; x floor = p50 / p50 of cacheline, x iceoryx2 = p50 / p50 of bare iceoryx2, same payload, placement and wait)");
    println!();
    let header = "| transport | payload | placement | wait | samples | p50 | p99 | p99.9 | max | x floor | x iceoryx2 |";
    let sep = "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|";
    let mut fan = false;
    println!("{header}\n{sep}");
    for row in &r.rows {
        if row.kind == "fanout" && !fan {
            fan = true;
            println!();
            println!("Fan-out: one publisher to {} subscriber processes, 64 B; time until the last subscriber's answer is back (microseconds)", row.subscribers);
            println!();
            println!("| transport | subscribers | placement | wait | samples | p50 | p99 | p99.9 | max | x iceoryx2 |");
            println!("|---|---:|---|---|---:|---:|---:|---:|---:|---:|");
        }
        let nums = if let Some(e) = &row.error {
            format!("FAILED: {e} | | | |")
        } else {
            let capped = if row.capped_rounds > 0 {
                " (capped)"
            } else {
                ""
            };
            format!(
                "{}{capped} | {:.2} | {:.2} | {:.2} | {:.2}",
                row.samples, row.p50_us, row.p99_us, row.p999_us, row.max_us
            )
        };
        if fan {
            println!(
                "| {} | {} | {} | {} | {} | {} |",
                row.transport.name(),
                row.subscribers,
                row.placement.name(),
                row.wait.name(),
                nums,
                fmt_ratio(row.ratio_iceoryx2)
            );
        } else {
            println!(
                "| {} | {} | {} | {} | {} | {} | {} |",
                row.transport.name(),
                payload_name(row.payload_bytes),
                row.placement.name(),
                row.wait.name(),
                nums,
                fmt_ratio(row.ratio_floor),
                fmt_ratio(row.ratio_iceoryx2)
            );
        }
    }
    if !r.leftover_shm_files.is_empty() {
        println!("\nLEFT IN /dev/shm: {:?}", r.leftover_shm_files);
    }
    print_summary(&r.rows);
    println!("\niceoryx2 prefixes: {}", r.prefixes.join(" "));
}

/// The three statements BENCHMARKS.md makes, computed from the rows.
fn print_summary(rows: &[Row]) {
    let p50 = |t: Transport, payload: usize, pl: Placement, w: Wait| {
        rows.iter()
            .find(|r| {
                r.kind == "rtt"
                    && r.transport == t
                    && r.payload_bytes == payload
                    && r.placement == pl
                    && r.wait == w
                    && r.error.is_none()
            })
            .map(|r| r.p50_us)
    };
    let cells = [
        (Placement::Across, Wait::Busy),
        (Placement::Across, Wait::Blocking),
        (Placement::Same, Wait::Blocking),
        (Placement::Same, Wait::Busy),
    ];
    println!();
    println!("Summary (p50):");
    for (pl, w) in cells {
        for (t, what) in [
            (Transport::Channel, "channel layer"),
            (
                Transport::ChannelUnmeasured,
                "channel layer, not measuring,",
            ),
        ] {
            let mut parts = Vec::new();
            for p in case::PAYLOADS {
                if let (Some(c), Some(b)) = (p50(t, p, pl, w), p50(Transport::Iceoryx2, p, pl, w)) {
                    parts.push(format!(
                        "{} {:+.1}%",
                        payload_name(p),
                        (c / b - 1.0) * 100.0
                    ));
                }
            }
            if !parts.is_empty() {
                println!(
                    "- {what} over bare iceoryx2, {} {}: {} (goal: under 10%)",
                    pl.name(),
                    w.name(),
                    parts.join(", ")
                );
            }
        }
    }
    let mut parts = Vec::new();
    let mut met = true;
    for p in case::PAYLOADS {
        if let (Some(u), Some(b)) = (
            p50(Transport::Unix, p, Placement::Across, Wait::Busy),
            p50(Transport::Iceoryx2, p, Placement::Across, Wait::Busy),
        ) {
            met &= u / b >= 20.0;
            parts.push(format!("{} {:.1}x", payload_name(p), u / b));
        }
    }
    if !parts.is_empty() {
        println!(
            "- bare iceoryx2 faster than the Unix socket, across busy: {} (goal: 20x: {})",
            parts.join(", "),
            if met { "met" } else { "not met" }
        );
    }
    for t in [Transport::Iceoryx2, Transport::Channel, Transport::Unix] {
        let mut parts = Vec::new();
        for p in case::PAYLOADS {
            if let (Some(x), Some(f)) = (
                p50(t, p, Placement::Across, Wait::Busy),
                p50(Transport::Cacheline, p, Placement::Across, Wait::Busy),
            ) {
                parts.push(format!("{} {:.1}x", payload_name(p), x / f));
            }
        }
        if !parts.is_empty() {
            println!(
                "- {} over the floor (cacheline), across busy: {}",
                t.name(),
                parts.join(", ")
            );
        }
    }
}
