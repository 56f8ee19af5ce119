//! The recorder process: every channel of the run into `recording.mcap` (a restarted
//! recorder writes the next segment, `recording.2.mcap`, ...).
//!
//! Lockstep: it looks at every channel every few steps (`LOCKSTEP_POLL`), the tick
//! first, and acks the newest tick k on `recorder/ack`: every message published
//! before tick k is then in the recording. The world goes on while the recorder is
//! at most `swarm::channels::RECORDER_WINDOW` steps behind and waits beyond, so no
//! queue overflows and nothing is lost. Realtime: it polls every channel each `POLL`
//! and counts what it missed (gaps in the publishers' counters).
//!
//! A chunk is closed at least once a second (`FLUSH_EVERY`), and `recording.json`
//! rewritten with it: a SIGKILL loses at most that second. A write that fails (a
//! full disk) stops the recording, not the recorder: it goes on acking, so that
//! the swarm goes on, and the error is in `recording.json` for the summary.

use anyhow::{Context, Result};
use clap::Parser;
use recorder::segment::{file_name, Segment};
use recorder::tally::Tally;
use recorder::taps::{MsgTap, Sink, SliceTap, Tap, TapError};
use recorder::views::ViewWriter;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use swarm::channel::{Bus, Capacity, Heartbeat};
use swarm::channels;
use swarm::msg::{self, Ack, Header, Tick};
use swarm::process::{Process, RecorderArgs};
use swarm::report::{RecordingReport, SegmentReport, RECORDING_FILE};
use swarm::run::RunSpec;
use swarm::topology::{Mode, Topology};

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    swarm::run::exit_code(&Process::Recorder.to_string(), run(&RecorderArgs::parse()))
}

/// Realtime: how often every channel is looked at. Subscribers queue 16 messages: at
/// this period a channel may carry up to 3 kHz before any is lost.
const POLL: Duration = Duration::from_millis(5);
/// Lockstep: how often every channel is looked at. A step takes 100 us or more, and
/// the world goes on while the recorder is at most `RECORDER_WINDOW` steps behind:
/// looking every few steps keeps it off the step's critical path, with no wake-up to
/// cost the swarm, and takes in several steps a look (measured: 200 us cost the
/// recorder a tenth more CPU, BENCHMARKS.md).
const LOCKSTEP_POLL: Duration = Duration::from_micros(500);
/// A chunk is closed, and the report rewritten, at least this often.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Every channel of the run but the tick that `[record]` does not leave out.
fn taps(bus: &Bus, topo: &Topology) -> Result<Vec<Box<dyn Tap>>> {
    let mut all: Vec<Box<dyn Tap>> = vec![
        Box::new(
            SliceTap::new(bus, &channels::WORLD_STATE)?
                .viewed(|v, seg, now, m| v.state(seg, now, &m.header, &m.records)),
        ),
        SliceTap::open(bus, &channels::CAMERA_FRAME)?,
        MsgTap::open(bus, &channels::DRIVER_GOAL)?,
        Box::new(
            SliceTap::new(bus, &channels::SUPERVISOR_EVENT)?
                .viewed(|v, seg, now, m| v.event(seg, now, &m.header, &m.records)),
        ),
        MsgTap::open(bus, &channels::CLOCK_ACK)?,
    ];
    let mut processes = vec![Process::World, Process::Recorder];
    if topo.camera.enabled {
        processes.push(Process::Camera);
    }
    for r in &topo.robots {
        all.push(MsgTap::open(bus, &channels::ODOMETRY.of(r.id))?);
        all.push(Box::new(
            MsgTap::new(bus, &channels::POSE.of(r.id))?
                .viewed(|v, seg, now, p| v.pose(seg, now, p)),
        ));
        all.push(MsgTap::open(bus, &channels::CMD.of(r.id))?);
        processes.push(Process::Agent(r.id));
    }
    for p in processes {
        all.push(MsgTap::open(bus, &channels::status(p))?);
    }
    all.retain(|t| topo.record.records(t.channel()));
    Ok(all)
}

/// The first segment number free in `run_dir`.
fn next_segment(run_dir: &Path) -> u32 {
    (1..)
        .find(|n| !run_dir.join(file_name(*n)).exists())
        .unwrap_or(1)
}

/// This life's segment and what it has written, beside the earlier lives'.
struct Recording {
    segment: Option<Segment>,
    /// The Foxglove views of this segment.
    views: ViewWriter,
    tally: Tally,
    report: RecordingReport,
    /// Index of this life's entry in `report.segments`.
    mine: usize,
    path: std::path::PathBuf,
    flushed: Instant,
}

impl Recording {
    fn open(spec: &RunSpec, topo: &Topology) -> Result<Recording> {
        let run_dir = &spec.run_dir;
        let report_path = run_dir.join(RECORDING_FILE);
        // The earlier lives' segments; a report that cannot be read is started afresh
        // (the segments themselves are still read by everything downstream).
        let mut report: RecordingReport =
            swarm::report::read_json(&report_path).unwrap_or_default();
        let n = next_segment(run_dir);
        let file = file_name(n);
        report.segments.retain(|s| s.file != file);
        let mut entry = SegmentReport {
            file: file.clone(),
            ..SegmentReport::default()
        };
        let segment = match Self::create(&run_dir.join(&file), spec, topo) {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("recorder: {e:#}; nothing is recorded, the swarm goes on");
                entry.error = Some(format!("{e:#}"));
                None
            }
        };
        report.segments.push(entry);
        let mine = report.segments.len() - 1;
        if segment.is_some() && n > 1 {
            eprintln!("recorder: restarted, writing {file}");
        }
        Ok(Recording {
            segment,
            views: ViewWriter::new(topo),
            tally: Tally::default(),
            report,
            mine,
            path: report_path,
            flushed: Instant::now(),
        })
    }

    fn create(path: &Path, spec: &RunSpec, topo: &Topology) -> Result<Segment> {
        let mut s = Segment::create(path, topo.record.chunk_bytes, FLUSH_EVERY)?;
        let topology = std::fs::read(spec.run_dir.join(swarm::run::TOPOLOGY_FILE))
            .context("reading the run's topology.toml")?;
        s.attach(swarm::run::TOPOLOGY_FILE, "application/toml", &topology)?;
        let run = std::fs::read_to_string(spec.run_dir.join(swarm::run::RUN_FILE))
            .context("reading the run's run.json")?;
        let mut meta = BTreeMap::new();
        meta.insert("json".to_string(), run);
        meta.insert("name".to_string(), topo.name.clone());
        meta.insert("seed".to_string(), topo.seed.to_string());
        s.metadata("run", meta)?;
        s.flush()?;
        Ok(s)
    }

    /// Takes the tick in, then every other channel (what was published before the
    /// tick is queued by then); the newest tick taken.
    fn take(
        &mut self,
        tick: &MsgTap<Tick>,
        record_ticks: bool,
        taps: &[Box<dyn Tap>],
    ) -> Result<Option<u64>> {
        let now_ns = wall_ns();
        let mut failed = None;
        let mut take = |rec: &mut Recording, t: &dyn Tap, write: bool| {
            let mut sink = Sink {
                segment: if write && failed.is_none() {
                    rec.segment.as_mut()
                } else {
                    None
                },
                views: Some(&mut rec.views),
                tally: &mut rec.tally,
                now_ns,
            };
            match t.take(&mut sink) {
                Ok(n) => Ok(n),
                Err(TapError::Channel(e)) => Err(e),
                Err(TapError::Write(e)) => {
                    // Nothing more goes into this segment; the tally goes on.
                    failed = Some(e);
                    Ok(None)
                }
            }
        };
        let newest = take(self, tick, record_ticks)?;
        for t in taps {
            take(self, &**t, true)?;
        }
        if let Some(e) = failed {
            self.stop_writing(format!("{e}"));
        }
        Ok(newest)
    }

    fn stop_writing(&mut self, why: String) {
        eprintln!("recorder: {why}; the recording stops here, the swarm goes on");
        self.segment = None;
        self.report.segments[self.mine].error = Some(why);
        self.write_report();
    }

    /// Closes the chunk and rewrites the report, once a `FLUSH_EVERY`.
    fn flush_if_due(&mut self) {
        if self.flushed.elapsed() < FLUSH_EVERY {
            return;
        }
        self.flushed = Instant::now();
        if let Some(s) = self.segment.as_mut() {
            if let Err(e) = s.flush() {
                self.stop_writing(format!("{e}"));
                return;
            }
        }
        self.write_report();
    }

    fn write_report(&mut self) {
        let entry = &mut self.report.segments[self.mine];
        entry.messages = self.tally.messages();
        entry.lost = self.tally.lost();
        entry.channels = self.tally.channels().clone();
        if let Some(s) = &self.segment {
            entry.bytes = std::fs::metadata(s.path()).map_or(0, |m| m.len());
        }
        if let Err(e) = swarm::report::write_json(&self.path, &self.report) {
            eprintln!("recorder: {e}");
        }
    }

    /// Writes the summary (if the supervisor has written it by now) and the footer.
    fn finish(mut self, run_dir: &Path) {
        if let Some(mut s) = self.segment.take() {
            if let Ok(text) = std::fs::read_to_string(run_dir.join("summary.json")) {
                let mut meta = BTreeMap::new();
                meta.insert("json".to_string(), text);
                if let Err(e) = s.metadata("summary", meta) {
                    eprintln!("recorder: {e}");
                }
            }
            match s.finish() {
                Ok(bytes) => {
                    let entry = &mut self.report.segments[self.mine];
                    entry.complete = true;
                    entry.bytes = bytes;
                }
                Err(e) => self.report.segments[self.mine].error = Some(format!("{e}")),
            }
        }
        self.write_report();
    }
}

fn run(args: &RecorderArgs) -> Result<()> {
    let spec = RunSpec::load(&args.run)?;
    let topo = spec.topology()?;
    let n = topo.robots.len();
    let name = Process::Recorder.to_string();
    let _lock = swarm::run::lock_or_exit(&spec.run_dir, &name)?;
    // The latency profile is the swarm's hops: a monitor that looks every 500 us
    // would put its own message ages into every channel's row. What the recorder
    // missed it counts itself (`tally.rs`).
    swarm::latency::set_enabled(false);
    let bus = Bus::open(&spec, &name, Capacity::for_robots(n))?;
    let taps = taps(&bus, &topo)?;
    // The tick is taken whatever `exclude` says: the lockstep acks hang on it (it is
    // written only if recorded).
    let tick = MsgTap::new(&bus, &channels::CLOCK_TICK)?;
    let record_ticks = topo.record.records(channels::CLOCK_TICK.name());
    let ack = bus.publish(&channels::RECORDER_ACK)?;
    let mut status = Heartbeat::new(&bus, Process::Recorder)?;
    let mut rec = Recording::open(&spec, &topo)?;
    status.phase(msg::Phase::Ready)?;
    // It waits for nobody: recording starts now, before the swarm is started.
    status.phase(msg::Phase::Running)?;

    let lockstep = topo.timing.mode == Mode::Lockstep;
    let dt_ns = swarm::time::s_to_ns(topo.timing.control_period_s);
    let poll = if lockstep { LOCKSTEP_POLL } else { POLL };
    let mut done = false;
    while !done {
        if !bus.sleep(poll) {
            // What is queued still goes in: the last state, the last commands.
            done = true;
        }
        let taken_before = rec.tally.messages();
        let newest = rec.take(&tick, record_ticks, &taps)?;
        // Every new tick is acked, an earlier step's too: a restarted world
        // announces again the step it resumes.
        if let Some(k) = newest.filter(|_| lockstep) {
            ack.send(Ack {
                header: Header::new(k, k * dt_ns, msg::SENDER_RECORDER),
                next_step: k + 1,
            })?;
        }
        // Its output is the recording: a round that took messages in is its
        // "message" (the first one tells the supervisor when a restart rejoined).
        if rec.tally.messages() > taken_before {
            status.published()?;
        } else {
            status.beat()?;
        }
        rec.flush_if_due();
    }
    rec.finish(&spec.run_dir);
    Ok(())
}
