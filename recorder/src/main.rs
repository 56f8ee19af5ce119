//! The recorder process: every channel of the run into `recording.mcap` (a restarted
//! recorder writes the next segment, `recording.2.mcap`, ...).
//!
//! Lockstep: it looks at every channel every half window of steps (`Pace`), the tick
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
use recorder::taps::{MsgTap, Sink, SliceTap, Tap};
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
use swarm::topology::{Mode, SensingKind, Topology};

fn main() -> ExitCode {
    swarm::channel::handle_termination_signals();
    // A file-size limit (`ulimit -f`) is a failed write, as a full disk is, not the
    // recorder's death.
    // SAFETY: ignoring a signal installs no handler code.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    swarm::run::exit_code(&Process::Recorder.to_string(), run(&RecorderArgs::parse()))
}

/// Realtime: how often every channel is looked at. The recorder's subscribers
/// queue `swarm::channel::RECORDER_BUFFER` (128) messages: at this period a channel
/// may carry up to 12 kHz before any is lost.
const POLL: Duration = Duration::from_millis(10);
/// Lockstep: the shortest and the longest time between looks. The world goes on
/// while the recorder is at most `RECORDER_WINDOW` steps behind: the recorder looks
/// about every half window of steps (`Pace`), so that it takes in many steps a
/// look, with no wake-up to cost the swarm, and the world seldom waits for it.
const LOCKSTEP_POLL_MIN: Duration = Duration::from_micros(200);
const LOCKSTEP_POLL_MAX: Duration = Duration::from_millis(5);
/// A chunk is closed, and the report rewritten, at least this often.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// How long a lockstep recorder sleeps between looks: half a window of the steps
/// the world made lately.
struct Pace {
    poll: Duration,
    last: Option<(u64, Instant)>,
}

impl Pace {
    fn new() -> Pace {
        Pace {
            poll: Duration::from_millis(1),
            last: None,
        }
    }

    /// The next sleep, after a look that found `newest` the newest tick.
    fn next(&mut self, newest: Option<u64>, now: Instant) -> Duration {
        if let Some(k) = newest {
            if let Some((prev, at)) = self.last.filter(|(prev, _)| k > *prev) {
                let per_step = now.duration_since(at) / (k - prev) as u32;
                let half = (channels::RECORDER_WINDOW / 2) as u32;
                self.poll = (per_step * half).clamp(LOCKSTEP_POLL_MIN, LOCKSTEP_POLL_MAX);
            }
            self.last = Some((k, now));
        }
        self.poll
    }
}

/// Every channel of the run but the tick that `[record]` does not leave out.
fn taps(bus: &Bus, topo: &Topology) -> Result<Vec<Box<dyn Tap>>> {
    let mut all: Vec<Box<dyn Tap>> = vec![
        Box::new(SliceTap::new(bus, &channels::WORLD_STATE)?.viewed(ViewWriter::state)),
        SliceTap::open(bus, &channels::CAMERA_FRAME)?,
        SliceTap::open(bus, &channels::DRIVER_GOAL)?,
        Box::new(SliceTap::new(bus, &channels::SUPERVISOR_EVENT)?.viewed(ViewWriter::event)),
        MsgTap::open(bus, &channels::CLOCK_ACK)?,
    ];
    let mut processes = vec![Process::World, Process::Recorder];
    if topo.camera.enabled {
        processes.push(Process::Camera);
    }
    if !topo.driver.is_empty() {
        processes.push(Process::Driver);
    }
    for r in &topo.robots {
        all.push(MsgTap::open(bus, &channels::ODOMETRY.of(r.id))?);
        all.push(Box::new(
            MsgTap::new(bus, &channels::POSE.of(r.id))?.viewed(ViewWriter::pose),
        ));
        all.push(MsgTap::open(bus, &channels::CMD.of(r.id))?);
        // Formation laws: the rings or the perfect sensor, and what the agent made
        // of them.
        match topo.sensing.map(|s| s.kind) {
            Some(SensingKind::Ring) => all.push(SliceTap::open(bus, &channels::RANGE.of(r.id))?),
            Some(SensingKind::Perfect) => {
                all.push(SliceTap::open(bus, &channels::SIGHTED.of(r.id))?)
            }
            None => {}
        }
        if topo.sensing.is_some() {
            all.push(SliceTap::open(bus, &channels::PERCEIVED.of(r.id))?);
        }
        processes.push(Process::Agent(r.id));
    }
    for p in processes {
        all.push(MsgTap::open(bus, &channels::status(p))?);
    }
    all.retain(|t| topo.record.records(t.channel()));
    Ok(all)
}

/// Space the recorder holds on the run's disk while it writes
/// (`swarm::report::RESERVE_FILE`).
const RESERVE_BYTES: usize = 256 * 1024;

/// Takes the reserve (written out, not sparse: blocks the disk really gives).
fn reserve(run_dir: &Path) -> Option<std::path::PathBuf> {
    let path = run_dir.join(swarm::report::RESERVE_FILE);
    match std::fs::write(&path, vec![0u8; RESERVE_BYTES]) {
        Ok(()) => Some(path),
        Err(e) => {
            let _ = std::fs::remove_file(&path);
            eprintln!("recorder: no space reserved for the report ({e})");
            None
        }
    }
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
    /// Lane 0 the tick, then one per tap.
    tally: Tally,
    /// The segment's MCAP channel id per tally lane.
    ids: Vec<Option<u16>>,
    /// The encoding buffer of every message.
    buf: Vec<u8>,
    report: RecordingReport,
    /// Index of this life's entry in `report.segments`.
    mine: usize,
    path: std::path::PathBuf,
    /// This life's segment file.
    file: std::path::PathBuf,
    /// When the report was last rewritten.
    reported: Instant,
    /// The space held for the report (`swarm::report::RESERVE_FILE`).
    reserve: Option<std::path::PathBuf>,
}

impl Recording {
    fn open(spec: &RunSpec, topo: &Topology, taps: &[Box<dyn Tap>]) -> Result<Recording> {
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
        let reserve = segment.as_ref().and_then(|_| reserve(run_dir));
        let mut tally = Tally::default();
        let tick = channels::CLOCK_TICK;
        tally.lane(tick.name(), topo.record.records(tick.name()));
        for t in taps {
            tally.lane(t.channel(), true);
        }
        Ok(Recording {
            segment,
            views: ViewWriter::new(topo),
            tally,
            ids: Vec::new(),
            buf: Vec::new(),
            report,
            mine,
            path: report_path,
            file: run_dir.join(&file),
            reported: Instant::now(),
            reserve,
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
        let mut sink = Sink {
            segment: self.segment.as_mut(),
            views: &mut self.views,
            tally: &mut self.tally,
            ids: &mut self.ids,
            buf: &mut self.buf,
            now_ns: wall_ns(),
            failed: None,
        };
        let segment = if record_ticks {
            None
        } else {
            sink.segment.take()
        };
        let newest = tick.take(&mut sink, 0)?;
        sink.segment = sink.segment.take().or(segment);
        for (i, t) in taps.iter().enumerate() {
            t.take(&mut sink, i + 1)?;
        }
        if let Some(e) = sink.failed {
            // Nothing more goes into this segment.
            self.stop_writing(format!("{e}"));
        }
        Ok(newest)
    }

    fn stop_writing(&mut self, why: String) {
        eprintln!("recorder: {why}; the recording stops here, the swarm goes on");
        // Dropping the writer tries to finish the file, which on a full disk fails
        // too: what was flushed before stays readable.
        self.segment = None;
        self.release_reserve();
        self.count_what_is_on_disk();
        self.report.segments[self.mine].error = Some(why);
        self.write_report();
    }

    /// After a failed write: the counts of what a reader finds in the file. The last
    /// successful flush's are not always those: a write that fails after a whole
    /// chunk went out (in the message index that follows it) leaves that chunk
    /// readable.
    fn count_what_is_on_disk(&mut self) {
        let Ok(read) = recorder::read::read_segment(&self.file) else {
            return;
        };
        let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
        for m in &read.messages {
            *counts.entry(m.topic.as_str()).or_default() += 1;
        }
        let entry = &mut self.report.segments[self.mine];
        for (topic, c) in entry.channels.iter_mut() {
            c.messages = counts.get(topic.as_str()).copied().unwrap_or(0);
        }
        entry.messages = entry.channels.values().map(|c| c.messages).sum();
    }

    /// Closes the chunk when it is full or a `FLUSH_EVERY` old; rewrites the report
    /// once a `FLUSH_EVERY`.
    fn flush_if_due(&mut self) {
        if let Some(s) = self.segment.as_mut() {
            match s.flush_if_due() {
                Ok(true) => self.on_disk(),
                Ok(false) => {}
                Err(e) => {
                    self.stop_writing(format!("{e}"));
                    return;
                }
            }
        }
        if self.reported.elapsed() >= FLUSH_EVERY {
            self.reported = Instant::now();
            self.write_report();
        }
    }

    /// Everything tallied is on disk now: the report's counts are the tally's. A
    /// write that fails later leaves them those of what readers find in the file.
    fn on_disk(&mut self) {
        let entry = &mut self.report.segments[self.mine];
        entry.messages = self.tally.messages();
        entry.lost = self.tally.lost();
        entry.channels = self.tally.channels();
    }

    fn release_reserve(&mut self) {
        if let Some(path) = self.reserve.take() {
            let _ = std::fs::remove_file(path);
        }
    }

    fn write_report(&mut self) {
        let entry = &mut self.report.segments[self.mine];
        if let Ok(m) = std::fs::metadata(&self.file) {
            entry.bytes = m.len();
        }
        if let Err(e) = swarm::report::write_json(&self.path, &self.report) {
            eprintln!("recorder: {e}");
        }
    }

    /// Writes the summary (if the supervisor has written it by now) and the footer.
    fn finish(mut self, run_dir: &Path) {
        // The footer and the summary go into the space held for them.
        self.release_reserve();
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
                    self.on_disk();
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
    let mut rec = Recording::open(&spec, &topo, &taps)?;
    status.phase(msg::Phase::Ready)?;
    // It waits for nobody: recording starts now, before the swarm is started.
    status.phase(msg::Phase::Running)?;

    let lockstep = topo.timing.mode == Mode::Lockstep;
    let dt_ns = swarm::time::s_to_ns(topo.timing.control_period_s);
    let mut pace = Pace::new();
    let mut poll = if lockstep { pace.poll } else { POLL };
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
        if lockstep {
            if let Some(k) = newest {
                ack.send(Ack {
                    header: Header::new(k, k * dt_ns, msg::SENDER_RECORDER),
                    next_step: k + 1,
                })?;
            }
            poll = pace.next(newest, Instant::now());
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
