//! In-band latency measurement: every subscriber of the run records, per channel and
//! per (publisher, subscriber) pair, the time from the publisher's monotonic stamp to
//! its receive in an HDR histogram, with counts and losses.
//!
//! The channel layer stamps every message at send ([`Header::publish_mono_ns`], and
//! [`Header::count`], the publisher's own counter on the channel) and records every
//! receive through a [`Probe`], so that no process code has to. End-to-end figures
//! (camera exposure to command, command to actuation) are recorded by the processes
//! through [`Probe::delay`].
//!
//! The hot path only takes an uncontended lock and adds one count to a histogram.
//! A thread of each process ([`start`]) takes the histograms of the last period out
//! by swapping them for empty ones (constant time under the lock), merges them into
//! the run's totals, and encodes a [`Snapshot`] that the process's main loop then
//! publishes as it is (one copy) on [`STATS_CHANNEL`] when its heartbeat is due.
//!
//! Clocks: every process reads the same `CLOCK_MONOTONIC`, so a delay is one
//! subtraction. Losses are gaps in the publisher's counter after the first message a
//! subscriber took from it (before that, it cannot tell a loss from a message sent
//! before it joined); a counter that goes back (or repeats) is a publisher that
//! restarted, not a loss. The sample a subscriber
//! finds waiting when it joins (iceoryx2's history) was published before the
//! subscriber existed: it is counted as `history`, not as a delay.

use crate::msg::Header;
use hdrhistogram::serialization::{Deserializer, Serializer, V2Serializer};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

/// The channel on which every process publishes its [`Snapshot`].
pub const STATS_CHANNEL: &str = "stats/latency";

/// The largest encoded snapshot a process publishes (the stats channel's samples
/// are allocated once at this size); a larger one goes without its histograms.
pub const STATS_MAX_BYTES: usize = 512 * 1024;

/// How often a process's statistics thread takes a snapshot.
pub const STATS_PERIOD: Duration = Duration::from_secs(1);

/// Significant digits of every histogram: values are kept within 1 %. Three digits
/// would take 8 times the memory per pair (a 32-robot swarm holds ~1500 pairs).
pub const SIGNIFICANT_DIGITS: u8 = 2;

/// How a subscriber takes its messages: what its delays mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Woken by the publisher: the delay is the transport's and the wake-up's.
    Woken,
    /// Looked at on the subscriber's own schedule: the delay includes the wait for
    /// it to look (the age of the message when used).
    Polled,
    /// A monitor that keeps only the newest: overwritten samples are `skipped`, not lost.
    Sampled,
    /// Not one hop: a delay across several processes (e.g. camera exposure to command).
    EndToEnd,
}

impl Kind {
    /// The short name shown in tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Woken => "woken",
            Kind::Polled => "polled",
            Kind::Sampled => "sampled",
            Kind::EndToEnd => "end-to-end",
        }
    }
}

/// End-to-end figure: camera exposure to the agent's command for its robot.
pub const E2E_EXPOSURE_TO_COMMAND: &str = "e2e/exposure-to-command";
/// End-to-end figure: an agent's command to the world applying it to the robot.
pub const E2E_COMMAND_TO_ACTUATION: &str = "e2e/command-to-actuation";
/// End-to-end figure: camera exposure to the world applying the command made from it
/// (the control loop's age of information).
pub const E2E_EXPOSURE_TO_ACTUATION: &str = "e2e/exposure-to-actuation";

/// One (publisher, subscriber) pair of a channel, as the subscriber sees it.
struct Pair {
    publisher: u32,
    /// Delays since the statistics thread last took them.
    interval: Histogram<u64>,
    received: u64,
    lost: u64,
    restarts: u64,
    history: u64,
    last_count: Option<u32>,
    first_mono_ns: u64,
    last_mono_ns: u64,
}

struct Channel {
    name: String,
    kind: Kind,
    pairs: Vec<Pair>,
}

/// Everything this process has measured. One per process.
struct Registry {
    process: String,
    channels: Vec<Channel>,
    sent: Vec<(String, Arc<AtomicU64>)>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    process: String::new(),
    channels: Vec::new(),
    sent: Vec::new(),
});

/// Off: probes record nothing and no snapshot is taken (`[ipc] measure = false`).
static ENABLED: AtomicBool = AtomicBool::new(true);

fn registry() -> MutexGuard<'static, Registry> {
    // A panic while holding the lock leaves only counters behind: still usable.
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

fn empty_histogram() -> Histogram<u64> {
    // Auto-resizing from a small range: memory follows the largest delay seen.
    Histogram::new(SIGNIFICANT_DIGITS).expect("2 significant digits are valid")
}

/// Adds one delay, growing the histogram to it (clamping only past its largest
/// trackable value, hours).
fn record(h: &mut Histogram<u64>, delay_ns: u64) {
    let v = delay_ns.max(1);
    if h.record(v).is_err() {
        h.saturating_record(v);
    }
}

/// Turns recording on or off for this process (on by default).
pub fn set_enabled(on: bool) {
    ENABLED.store(on, Ordering::Relaxed);
}

/// True while probes record.
pub fn enabled() -> bool {
    ENABLED.load(Ordering::Relaxed)
}

/// A subscriber's (or an end-to-end figure's) handle on its channel's statistics.
#[derive(Debug, Clone, Copy)]
pub struct Probe {
    channel: usize,
    created_mono_ns: u64,
}

impl Probe {
    /// Registers a subscriber of `channel`, receiving as `kind`, in this process's
    /// statistics (each probe counts on its own: two subscribers of one channel see
    /// each its own losses).
    pub fn new(channel: &str, kind: Kind) -> Probe {
        let mut r = registry();
        r.channels.push(Channel {
            name: channel.to_string(),
            kind,
            pairs: Vec::new(),
        });
        Probe {
            channel: r.channels.len() - 1,
            created_mono_ns: crate::time::monotonic_ns(),
        }
    }

    /// A message with `header` was taken now.
    pub fn received(&self, header: &Header) {
        if enabled() {
            self.received_at(header, crate::time::monotonic_ns());
        }
    }

    /// A message with `header` was taken at `now_ns` (monotonic).
    pub fn received_at(&self, header: &Header, now_ns: u64) {
        let mut r = registry();
        let pair = r.channels[self.channel].pair(header.sender);
        pair.took(now_ns);
        let count = header.count;
        let first = pair.last_count.is_none();
        if let Some(last) = pair.last_count {
            let step = count.wrapping_sub(last);
            if step == 0 || step > u32::MAX / 2 {
                pair.restarts += 1;
            } else {
                pair.lost += u64::from(step - 1);
            }
        }
        pair.last_count = Some(count);
        if first && header.publish_mono_ns < self.created_mono_ns {
            pair.history += 1;
            return;
        }
        record(
            &mut pair.interval,
            now_ns.saturating_sub(header.publish_mono_ns),
        );
    }

    /// An end-to-end delay of `delay_ns` from `publisher` (a sender id).
    pub fn delay(&self, publisher: u32, delay_ns: u64) {
        if !enabled() {
            return;
        }
        let now = crate::time::monotonic_ns();
        let mut r = registry();
        let pair = r.channels[self.channel].pair(publisher);
        pair.took(now);
        record(&mut pair.interval, delay_ns);
    }
}

impl Pair {
    /// One more message (or end-to-end figure) taken at `now_ns`.
    fn took(&mut self, now_ns: u64) {
        self.received += 1;
        self.last_mono_ns = now_ns;
        if self.first_mono_ns == 0 {
            self.first_mono_ns = now_ns;
        }
    }
}

impl Channel {
    fn pair(&mut self, publisher: u32) -> &mut Pair {
        let i = match self.pairs.iter().position(|p| p.publisher == publisher) {
            Some(i) => i,
            None => {
                self.pairs.push(Pair {
                    publisher,
                    interval: empty_histogram(),
                    received: 0,
                    lost: 0,
                    restarts: 0,
                    history: 0,
                    last_count: None,
                    first_mono_ns: 0,
                    last_mono_ns: 0,
                });
                self.pairs.len() - 1
            }
        };
        &mut self.pairs[i]
    }
}

/// A publisher's count of messages sent on its channel (lock-free).
#[derive(Debug, Clone)]
pub struct SendCounter(Arc<AtomicU64>);

impl SendCounter {
    /// Registers `channel` as published by this process.
    pub fn new(channel: &str) -> SendCounter {
        let mut r = registry();
        if let Some((_, c)) = r.sent.iter().find(|(n, _)| n == channel) {
            return SendCounter(c.clone());
        }
        let c = Arc::new(AtomicU64::new(0));
        r.sent.push((channel.to_string(), c.clone()));
        SendCounter(c)
    }

    /// One more sent; returns the publisher's counter for the message's header.
    pub fn next(&self) -> u32 {
        (self.0.fetch_add(1, Ordering::Relaxed) + 1) as u32
    }
}

/// Messages this process has sent so far, on every channel.
pub fn sent_total() -> u64 {
    registry()
        .sent
        .iter()
        .map(|(_, c)| c.load(Ordering::Relaxed))
        .sum()
}

pub use crate::process::sender_name;

/// One pair's figures in a [`Snapshot`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairSnapshot {
    pub channel: String,
    pub kind: Kind,
    /// The publishing process (`agent-3`, `world`, ...).
    pub publisher: String,
    /// The subscribing process.
    pub subscriber: String,
    /// Messages taken (history included).
    pub received: u64,
    /// Gaps in the publisher's counter: overwritten before they were taken.
    pub lost: u64,
    /// Times the publisher's counter went back: it restarted.
    pub restarts: u64,
    /// Samples found waiting on joining (iceoryx2 history): not a delay.
    pub history: u64,
    pub first_mono_ns: u64,
    pub last_mono_ns: u64,
    /// The delays, nanoseconds, as a base64 HdrHistogram V2 blob: the
    /// format of HdrHistogram's own log files, readable by its tools.
    pub histogram: String,
}

/// A publisher's sent count in a [`Snapshot`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SentSnapshot {
    pub channel: String,
    pub sent: u64,
}

/// Everything one process measured since it started, as published on [`STATS_CHANNEL`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub process: String,
    pub pid: u32,
    /// Monotonic time the snapshot was taken.
    pub taken_mono_ns: u64,
    pub pairs: Vec<PairSnapshot>,
    pub sent: Vec<SentSnapshot>,
    /// The histograms were left out to fit [`STATS_MAX_BYTES`] (counts only).
    #[serde(default)]
    pub truncated: bool,
}

/// Encodes a histogram as base64 HdrHistogram V2 (uncompressed: half the cost of deflate to encode).
pub fn encode_histogram(h: &Histogram<u64>) -> String {
    use base64::Engine as _;
    let mut bytes = Vec::new();
    // Writing into a Vec fails only on a histogram too large to encode: say so, empty.
    if V2Serializer::new().serialize(h, &mut bytes).is_err() {
        bytes.clear();
    }
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// Decodes [`encode_histogram`]'s text; says what is wrong with a bad one.
pub fn decode_histogram(text: &str) -> Result<Histogram<u64>, String> {
    use base64::Engine as _;
    if text.is_empty() {
        return Ok(empty_histogram());
    }
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(text)
        .map_err(|e| format!("histogram is not base64: {e}"))?;
    Deserializer::new()
        .deserialize(&mut bytes.as_slice())
        .map_err(|e| format!("histogram does not decode: {e:?}"))
}

/// The statistics thread's state: the run's totals per pair.
struct Totals {
    /// (channel index, publisher) → delays so far.
    histograms: Vec<((usize, u32), Histogram<u64>)>,
    /// Emptied histograms to hand back to the hot path.
    spare: Vec<Histogram<u64>>,
}

impl Totals {
    fn new() -> Totals {
        Totals {
            histograms: Vec::new(),
            spare: Vec::new(),
        }
    }

    /// Takes the interval histograms out of the registry (a swap each, under the
    /// lock), adds them to the totals outside it, and builds the snapshot.
    fn snapshot(&mut self) -> Snapshot {
        struct Taken {
            key: (usize, u32),
            channel: String,
            kind: Kind,
            received: u64,
            lost: u64,
            restarts: u64,
            history: u64,
            first: u64,
            last: u64,
            interval: Histogram<u64>,
        }
        let (process, taken, sent) = {
            let mut r = registry();
            let mut taken = Vec::new();
            for (ci, c) in r.channels.iter_mut().enumerate() {
                for p in &mut c.pairs {
                    let fresh = self.spare.pop().unwrap_or_else(empty_histogram);
                    taken.push(Taken {
                        key: (ci, p.publisher),
                        channel: c.name.clone(),
                        kind: c.kind,
                        received: p.received,
                        lost: p.lost,
                        restarts: p.restarts,
                        history: p.history,
                        first: p.first_mono_ns,
                        last: p.last_mono_ns,
                        interval: std::mem::replace(&mut p.interval, fresh),
                    });
                }
            }
            let sent: Vec<SentSnapshot> = r
                .sent
                .iter()
                .map(|(n, c)| SentSnapshot {
                    channel: n.clone(),
                    sent: c.load(Ordering::Relaxed),
                })
                .collect();
            (r.process.clone(), taken, sent)
        };
        let mut pairs = Vec::with_capacity(taken.len());
        for mut t in taken {
            let total = match self.histograms.iter_mut().find(|(k, _)| *k == t.key) {
                Some((_, h)) => h,
                None => {
                    self.histograms.push((t.key, empty_histogram()));
                    &mut self.histograms.last_mut().expect("just pushed").1
                }
            };
            // Both auto-resize: adding cannot fail on range.
            let _ = total.add(&t.interval);
            t.interval.reset();
            let histogram = encode_histogram(total);
            self.spare.push(t.interval);
            pairs.push(PairSnapshot {
                channel: t.channel,
                kind: t.kind,
                publisher: sender_name(t.key.1),
                subscriber: process.clone(),
                received: t.received,
                lost: t.lost,
                restarts: t.restarts,
                history: t.history,
                first_mono_ns: t.first,
                last_mono_ns: t.last,
                histogram,
            });
        }
        Snapshot {
            process,
            pid: std::process::id(),
            taken_mono_ns: crate::time::monotonic_ns(),
            pairs,
            sent,
            truncated: false,
        }
    }
}

/// `s` as published: JSON of at most [`STATS_MAX_BYTES`], without the histograms
/// if they do not fit.
pub fn encode(s: &Snapshot) -> Vec<u8> {
    let bytes = serde_json::to_vec(s).unwrap_or_default();
    if bytes.len() <= STATS_MAX_BYTES {
        return bytes;
    }
    let mut counts = s.clone();
    counts.truncated = true;
    for p in &mut counts.pairs {
        p.histogram.clear();
    }
    serde_json::to_vec(&counts).unwrap_or_default()
}

static TOTALS: Mutex<Option<Totals>> = Mutex::new(None);
static OUTBOX: Mutex<Option<Vec<u8>>> = Mutex::new(None);
static OUTBOX_FULL: AtomicBool = AtomicBool::new(false);
static STARTED: std::sync::Once = std::sync::Once::new();

fn totals() -> MutexGuard<'static, Option<Totals>> {
    TOTALS.lock().unwrap_or_else(|e| e.into_inner())
}

/// This process's snapshot now, taken on the caller's thread.
pub fn snapshot() -> Snapshot {
    totals().get_or_insert_with(Totals::new).snapshot()
}

/// Names this process in its statistics (the subscriber of its pairs).
pub fn set_process(process: &str) {
    registry().process = process.to_string();
}

/// When recording is on, starts the thread that takes a snapshot every
/// [`STATS_PERIOD`] for [`take_encoded`] (once per process).
pub fn start() {
    if !enabled() {
        return;
    }
    STARTED.call_once(|| {
        let spawned = std::thread::Builder::new()
            .name("latency-stats".into())
            .spawn(|| loop {
                std::thread::sleep(STATS_PERIOD);
                let encoded = encode(&snapshot());
                *OUTBOX.lock().unwrap_or_else(|e| e.into_inner()) = Some(encoded);
                OUTBOX_FULL.store(true, Ordering::Release);
            });
        // Without the thread the process runs unmeasured, as with `measure = false`.
        if let Err(e) = spawned {
            eprintln!("{}: no latency statistics: {e}", registry().process);
            set_enabled(false);
        }
    });
}

/// The newest snapshot the thread encoded (JSON), if one is waiting. One atomic load
/// when none is.
pub fn take_encoded() -> Option<Vec<u8>> {
    if !OUTBOX_FULL.swap(false, Ordering::Acquire) {
        return None;
    }
    OUTBOX.lock().unwrap_or_else(|e| e.into_inner()).take()
}

/// A snapshot taken now, encoded (for a process's last word before it leaves).
pub fn encode_now() -> Option<Vec<u8>> {
    enabled().then(|| encode(&snapshot()))
}

/// Percentiles of a histogram, in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
    pub mean_us: f64,
}

impl Percentiles {
    /// The percentiles of `h` (nanoseconds).
    pub fn of(h: &Histogram<u64>) -> Percentiles {
        if h.is_empty() {
            return Percentiles::default();
        }
        let us = |ns: u64| ns as f64 / 1e3;
        Percentiles {
            count: h.len(),
            p50_us: us(h.value_at_quantile(0.50)),
            p90_us: us(h.value_at_quantile(0.90)),
            p99_us: us(h.value_at_quantile(0.99)),
            p999_us: us(h.value_at_quantile(0.999)),
            max_us: us(h.max()),
            mean_us: h.mean() / 1e3,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(sender: u32, count: u32, publish_mono_ns: u64) -> Header {
        Header {
            seq: u64::from(count),
            sim_time_ns: 0,
            publish_mono_ns,
            sender,
            count,
        }
    }

    fn pair_of<'a>(s: &'a Snapshot, channel: &str, publisher: &str) -> &'a PairSnapshot {
        s.pairs
            .iter()
            .find(|p| p.channel == channel && p.publisher == publisher)
            .unwrap_or_else(|| panic!("{channel} from {publisher} not in {s:?}"))
    }

    // One test: the registry is the process's, shared by every test thread.
    #[test]
    fn known_delays_gaps_restarts_and_history() {
        let base = crate::time::monotonic_ns() + 1_000_000_000;
        let probe = Probe {
            created_mono_ns: base,
            ..Probe::new("test/known", Kind::Woken)
        };
        // 1..=1000 us: p50 is 500 us, p90 900, p99 990, p99.9 999, max 1000.
        for i in 1..=1000u32 {
            let publish = base + u64::from(i) * 10_000_000;
            probe.received_at(&header(7, i, publish), publish + u64::from(i) * 1000);
        }
        let s = snapshot();
        let p = pair_of(&s, "test/known", "agent-7");
        assert_eq!((p.received, p.lost, p.restarts, p.history), (1000, 0, 0, 0));
        let h = decode_histogram(&p.histogram).unwrap();
        let q = Percentiles::of(&h);
        assert_eq!(q.count, 1000);
        // Within the histogram's resolution (2 significant digits: 1 %).
        for (got, want) in [
            (q.p50_us, 500.0),
            (q.p90_us, 900.0),
            (q.p99_us, 990.0),
            (q.p999_us, 999.0),
            (q.max_us, 1000.0),
        ] {
            assert!((got - want).abs() <= want * 0.01, "{got} vs {want}");
        }

        // Counter 1001 then 1005: three lost. Then 1 again: the publisher restarted.
        let t = base + 20_000_000_000;
        probe.received_at(&header(7, 1001, t), t + 1000);
        probe.received_at(&header(7, 1005, t), t + 1000);
        probe.received_at(&header(7, 1, t), t + 1000);
        probe.received_at(&header(7, 2, t), t + 1000);
        let s = snapshot();
        let p = pair_of(&s, "test/known", "agent-7");
        assert_eq!((p.received, p.lost, p.restarts), (1004, 3, 1));
        // The totals keep the earlier period's delays.
        assert_eq!(decode_histogram(&p.histogram).unwrap().len(), 1004);

        // A sample published before the subscriber existed is history, not a delay.
        let late = Probe::new("test/history", Kind::Polled);
        late.received_at(
            &header(crate::msg::SENDER_WORLD, 41, 5),
            crate::time::monotonic_ns(),
        );
        let s = snapshot();
        let p = pair_of(&s, "test/history", "world");
        assert_eq!((p.received, p.history, p.lost), (1, 1, 0));
        assert!(decode_histogram(&p.histogram).unwrap().is_empty());

        // End-to-end delays go in as given.
        let e2e = Probe::new("test/e2e", Kind::EndToEnd);
        e2e.delay(crate::msg::SENDER_CAMERA, 15_000_000);
        let s = snapshot();
        let p = pair_of(&s, "test/e2e", "camera");
        let h = decode_histogram(&p.histogram).unwrap();
        assert_eq!(h.len(), 1);
        assert!((h.max() as f64 - 15e6).abs() <= 15e6 * 0.01);

        // Sent counts: the header's counter is the count so far.
        let c = SendCounter::new("test/sent");
        assert_eq!((c.next(), c.next()), (1, 2));
        assert!(snapshot()
            .sent
            .iter()
            .any(|s| s.channel == "test/sent" && s.sent == 2));
    }

    #[test]
    fn a_bad_histogram_text_is_an_error() {
        assert!(decode_histogram("not base64!").is_err());
        assert!(decode_histogram("aGVsbG8=").is_err());
    }
}
