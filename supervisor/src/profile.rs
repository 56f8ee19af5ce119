//! The run's latency profile: every process's [`Snapshot`]s (from the stats channel,
//! and the supervisor's own), merged per channel and per (publisher, subscriber)
//! pair into the table `supervisor latency` shows and `latency.json` keeps.
//!
//! A snapshot holds what one life of a process measured since it started; the book
//! keeps the newest of every life, so that a dead process's figures stay in the
//! run's totals after its replacement starts (minus its last period when killed).

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use swarm::latency::{decode_histogram, encode_histogram, Kind, Percentiles, Snapshot};

/// The newest snapshot of every life of every process, and the one before it (for
/// rates).
#[derive(Default)]
pub struct Book {
    lives: BTreeMap<(String, u32), Life>,
    /// Snapshots that did not parse: (count, the last error).
    bad: (u64, String),
}

struct Life {
    newest: Snapshot,
    previous: Option<Snapshot>,
}

impl Book {
    /// Takes one encoded snapshot from the stats channel.
    pub fn add_encoded(&mut self, bytes: &[u8]) {
        match serde_json::from_slice::<Snapshot>(bytes) {
            Ok(s) => self.add(s),
            Err(e) => {
                self.bad.0 += 1;
                self.bad.1 = e.to_string();
            }
        }
    }

    /// Takes one snapshot (a later one of the same life replaces the earlier).
    pub fn add(&mut self, s: Snapshot) {
        let key = (s.process.clone(), s.pid);
        match self.lives.get_mut(&key) {
            Some(life) if life.newest.taken_mono_ns <= s.taken_mono_ns => {
                life.previous = Some(std::mem::replace(&mut life.newest, s));
            }
            Some(_) => {}
            None => {
                self.lives.insert(
                    key,
                    Life {
                        newest: s,
                        previous: None,
                    },
                );
            }
        }
    }

    /// The profile of the run so far, or with `recent` of each live process's last
    /// snapshot period only (its newest snapshot minus the one before); `own` is the
    /// supervisor's snapshot taken now (kept like the others', for its rates).
    pub fn report(&mut self, own: Snapshot, recent: bool) -> Report {
        self.add(own);
        let lives = self.lives.values().collect::<Vec<_>>();
        let mut pairs: BTreeMap<(String, String, String), PairAcc> = BTreeMap::new();
        let mut sent: BTreeMap<String, u64> = BTreeMap::new();
        let mut bad = self.bad.clone();
        let now = swarm::time::monotonic_ns();
        for life in &lives {
            let s = &life.newest;
            // This life's last two snapshots, while it lives: rates, the recent window.
            let live = s.taken_mono_ns + RATE_WINDOW_NS >= now;
            let prev = life.previous.as_ref().filter(|_| live);
            if recent && prev.is_none() {
                continue;
            }
            for p in &s.pairs {
                let q = prev.and_then(|prev| {
                    prev.pairs
                        .iter()
                        .find(|q| q.channel == p.channel && q.publisher == p.publisher)
                });
                let acc = pairs
                    .entry((p.channel.clone(), p.publisher.clone(), p.subscriber.clone()))
                    .or_insert_with(|| PairAcc::new(p.kind));
                let before = |f: fn(&swarm::latency::PairSnapshot) -> u64| match (recent, q) {
                    (true, Some(q)) => f(q),
                    _ => 0,
                };
                acc.received += p.received.saturating_sub(before(|q| q.received));
                acc.lost += p.lost.saturating_sub(before(|q| q.lost));
                acc.restarts += p.restarts.saturating_sub(before(|q| q.restarts));
                acc.history += p.history.saturating_sub(before(|q| q.history));
                let h = decode_histogram(&p.histogram).and_then(|mut h| {
                    if let (true, Some(q)) = (recent, q) {
                        h.subtract(decode_histogram(&q.histogram)?)
                            .map_err(|e| format!("{e:?}"))?;
                    }
                    Ok(h)
                });
                match h {
                    Ok(h) => {
                        let _ = acc.histogram.add(&h);
                    }
                    Err(e) => {
                        bad.0 += 1;
                        bad.1 = format!("{} from {}: {e}", p.channel, s.process);
                    }
                }
                if let (Some(prev), Some(q)) = (prev, q) {
                    let dt = s.taken_mono_ns.saturating_sub(prev.taken_mono_ns) as f64 * 1e-9;
                    if dt > 0.0 {
                        acc.rate_hz += p.received.saturating_sub(q.received) as f64 / dt;
                    }
                }
            }
            for c in &s.sent {
                let before = match (recent, prev) {
                    (true, Some(prev)) => prev
                        .sent
                        .iter()
                        .find(|d| d.channel == c.channel)
                        .map_or(0, |d| d.sent),
                    _ => 0,
                };
                *sent.entry(c.channel.clone()).or_default() += c.sent.saturating_sub(before);
            }
        }
        let mut channels: BTreeMap<String, ChannelRow> = BTreeMap::new();
        for ((channel, publisher, subscriber), acc) in pairs {
            let row = channels
                .entry(channel.clone())
                .or_insert_with(|| ChannelRow::new(&channel, acc.kind));
            row.add(&acc);
            row.pairs.push(PairRow {
                publisher,
                subscriber,
                kind: acc.kind,
                received: acc.received,
                rate_hz: acc.rate_hz,
                lost: acc.lost,
                restarts: acc.restarts,
                history: acc.history,
                latency: Percentiles::of(&acc.histogram),
                histogram: encode_histogram(&acc.histogram),
            });
        }
        for (channel, n) in sent {
            // A port nobody used (the clock's, in realtime) is no channel of the run.
            if n == 0 && !channels.contains_key(&channel) {
                continue;
            }
            channels
                .entry(channel.clone())
                .or_insert_with(|| ChannelRow::new(&channel, Kind::Polled))
                .sent = n;
        }
        let mut channels: Vec<ChannelRow> =
            channels.into_values().map(ChannelRow::finish).collect();
        channels.sort_by_key(order);
        Report {
            recent,
            processes: lives.len(),
            channels,
            bad_snapshots: bad.0,
            last_bad_snapshot: (bad.0 > 0).then_some(bad.1),
        }
    }
}

/// A life whose newest snapshot is older than this is gone: it has no rate.
const RATE_WINDOW_NS: u64 = 2_500_000_000;

/// Hops first, in the order of the control loop, then the end-to-end figures.
fn order(r: &ChannelRow) -> (bool, String) {
    (r.kind == Kind::EndToEnd, natural(&r.channel))
}

/// `robot/2/pose` before `robot/10/pose`.
fn natural(name: &str) -> String {
    name.split('/')
        .map(|part| match part.parse::<u64>() {
            Ok(n) => format!("{n:010}"),
            Err(_) => part.to_string(),
        })
        .collect::<Vec<_>>()
        .join("/")
}

struct PairAcc {
    kind: Kind,
    received: u64,
    lost: u64,
    restarts: u64,
    history: u64,
    rate_hz: f64,
    histogram: Histogram<u64>,
}

impl PairAcc {
    fn new(kind: Kind) -> PairAcc {
        PairAcc {
            kind,
            received: 0,
            lost: 0,
            restarts: 0,
            history: 0,
            rate_hz: 0.0,
            histogram: empty(),
        }
    }
}

fn empty() -> Histogram<u64> {
    Histogram::new(swarm::latency::SIGNIFICANT_DIGITS).expect("valid significant digits")
}

/// One (publisher, subscriber) pair of a channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairRow {
    pub publisher: String,
    pub subscriber: String,
    pub kind: Kind,
    pub received: u64,
    /// Messages per second over the subscriber's last snapshot period.
    pub rate_hz: f64,
    pub lost: u64,
    pub restarts: u64,
    pub history: u64,
    pub latency: Percentiles,
    /// Base64 HdrHistogram V2 of the delays in nanoseconds.
    pub histogram: String,
}

/// One channel: its pairs merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelRow {
    pub channel: String,
    /// How its subscribers take it (`mixed` when they differ).
    pub kind: Kind,
    pub mixed: bool,
    pub publishers: usize,
    pub subscribers: usize,
    /// The processes that subscribe.
    pub subscriber_names: Vec<String>,
    /// Messages its publishers sent (0 for an end-to-end figure).
    pub sent: u64,
    /// Messages its subscribers took, over every pair.
    pub received: u64,
    pub rate_hz: f64,
    /// Gaps in a publisher's counter seen by woken or polled subscribers: lost.
    pub lost: u64,
    /// Gaps seen by a monitor that keeps only the newest: skipped on purpose.
    pub skipped: u64,
    pub restarts: u64,
    pub history: u64,
    pub latency: Percentiles,
    /// Base64 HdrHistogram V2 of every pair's delays together.
    pub histogram: String,
    pub pairs: Vec<PairRow>,
    #[serde(skip)]
    merged: Option<Histogram<u64>>,
}

impl ChannelRow {
    fn new(channel: &str, kind: Kind) -> ChannelRow {
        ChannelRow {
            channel: channel.to_string(),
            kind,
            mixed: false,
            publishers: 0,
            subscribers: 0,
            subscriber_names: Vec::new(),
            sent: 0,
            received: 0,
            rate_hz: 0.0,
            lost: 0,
            skipped: 0,
            restarts: 0,
            history: 0,
            latency: Percentiles::default(),
            histogram: String::new(),
            pairs: Vec::new(),
            merged: Some(empty()),
        }
    }

    fn add(&mut self, p: &PairAcc) {
        if self.pairs.is_empty() {
            self.kind = p.kind;
        } else if self.kind != p.kind {
            self.mixed = true;
            // A monitor does not make a channel sampled for the others.
            if self.kind == Kind::Sampled {
                self.kind = p.kind;
            }
        }
        self.received += p.received;
        self.rate_hz += p.rate_hz;
        if p.kind == Kind::Sampled {
            self.skipped += p.lost;
        } else {
            self.lost += p.lost;
        }
        self.restarts += p.restarts;
        self.history += p.history;
        if let Some(h) = &mut self.merged {
            let _ = h.add(&p.histogram);
        }
    }

    fn finish(mut self) -> ChannelRow {
        let pubs: std::collections::BTreeSet<&str> =
            self.pairs.iter().map(|p| p.publisher.as_str()).collect();
        let subs: std::collections::BTreeSet<&str> =
            self.pairs.iter().map(|p| p.subscriber.as_str()).collect();
        self.publishers = pubs.len();
        self.subscribers = subs.len();
        self.subscriber_names = subs.iter().map(|s| s.to_string()).collect();
        if let Some(h) = self.merged.take() {
            self.latency = Percentiles::of(&h);
            self.histogram = encode_histogram(&h);
        }
        self
    }
}

/// The run's latency profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Only each live process's last snapshot period (else the whole run).
    #[serde(default)]
    pub recent: bool,
    /// Process lives whose figures are in (the supervisor's included).
    pub processes: usize,
    pub channels: Vec<ChannelRow>,
    /// Snapshots or histograms that did not decode (none, normally).
    pub bad_snapshots: u64,
    pub last_bad_snapshot: Option<String>,
}

impl Report {
    /// Channels of the same kind for every robot (`robot/3/pose`) merged into one row
    /// (`robot/*/pose`), their percentiles over all of their delays.
    pub fn grouped(&self) -> Report {
        let mut groups: BTreeMap<String, Vec<&ChannelRow>> = BTreeMap::new();
        for c in &self.channels {
            groups.entry(group_name(&c.channel)).or_default().push(c);
        }
        let mut channels = Vec::new();
        for (name, rows) in groups {
            if rows.len() == 1 && rows[0].channel == name {
                channels.push(rows[0].clone());
                continue;
            }
            let mut g = ChannelRow::new(&name, rows[0].kind);
            let mut pubs = 0;
            let mut subs = std::collections::BTreeSet::new();
            for r in &rows {
                g.mixed |= r.mixed || r.kind != g.kind;
                g.sent += r.sent;
                g.received += r.received;
                g.rate_hz += r.rate_hz;
                g.lost += r.lost;
                g.skipped += r.skipped;
                g.restarts += r.restarts;
                g.history += r.history;
                pubs += r.publishers;
                subs.extend(r.subscriber_names.iter().cloned());
                if let (Some(h), Ok(rh)) = (&mut g.merged, decode_histogram(&r.histogram)) {
                    let _ = h.add(&rh);
                }
            }
            let mut g = g.finish();
            g.subscriber_names = subs.iter().cloned().collect();
            g.publishers = pubs;
            g.subscribers = subs.len();
            channels.push(g);
        }
        channels.sort_by_key(order);
        Report {
            channels,
            ..self.clone()
        }
    }

    /// The same report without per-pair rows (for a short answer).
    pub fn without_pairs(&self) -> Report {
        let mut r = self.clone();
        for c in &mut r.channels {
            c.pairs.clear();
        }
        r
    }

    /// The table `supervisor latency` prints; `pairs` adds a line per pair.
    pub fn table(&self, pairs: bool) -> String {
        let mut out = String::new();
        out.push_str(&format!(
            "{:<28} {:<10} {:>4} {:>4} {:>10} {:>10} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>6}\n",
            "channel",
            "kind",
            "pubs",
            "subs",
            "sent",
            "received",
            "rate/s",
            "p50",
            "p90",
            "p99",
            "p99.9",
            "max",
            "lost"
        ));
        for c in &self.channels {
            let kind = if c.mixed {
                format!("{}+", c.kind.as_str())
            } else {
                c.kind.as_str().to_string()
            };
            out.push_str(&line(
                &c.channel,
                &kind,
                Some((c.publishers, c.subscribers)),
                (c.kind != Kind::EndToEnd).then_some(c.sent),
                c.received,
                c.rate_hz,
                &c.latency,
                &lost_text(c.lost, c.skipped),
            ));
            if pairs {
                for p in &c.pairs {
                    out.push_str(&line(
                        &format!("  {} > {}", p.publisher, p.subscriber),
                        p.kind.as_str(),
                        None,
                        None,
                        p.received,
                        p.rate_hz,
                        &p.latency,
                        &if p.kind == Kind::Sampled {
                            lost_text(0, p.lost)
                        } else {
                            lost_text(p.lost, 0)
                        },
                    ));
                }
            }
        }
        if self.bad_snapshots > 0 {
            out.push_str(&format!(
                "{} statistics did not decode; the last: {}\n",
                self.bad_snapshots,
                self.last_bad_snapshot.as_deref().unwrap_or("?")
            ));
        }
        out
    }
}

fn lost_text(lost: u64, skipped: u64) -> String {
    if skipped > 0 {
        format!("{lost} ({skipped} skipped)")
    } else {
        lost.to_string()
    }
}

#[allow(clippy::too_many_arguments)]
fn line(
    name: &str,
    kind: &str,
    ports: Option<(usize, usize)>,
    sent: Option<u64>,
    received: u64,
    rate: f64,
    q: &Percentiles,
    lost: &str,
) -> String {
    let (pubs, subs) = match ports {
        Some((p, s)) => (p.to_string(), s.to_string()),
        None => (String::new(), String::new()),
    };
    let d = |us: f64| {
        if q.count == 0 {
            "-".to_string()
        } else {
            duration_us(us)
        }
    };
    format!(
        "{:<28} {:<10} {:>4} {:>4} {:>10} {:>10} {:>8.1} {:>9} {:>9} {:>9} {:>9} {:>9} {:>6}\n",
        name,
        kind,
        pubs,
        subs,
        sent.map(|s| s.to_string()).unwrap_or_default(),
        received,
        rate,
        d(q.p50_us),
        d(q.p90_us),
        d(q.p99_us),
        d(q.p999_us),
        d(q.max_us),
        lost
    )
}

/// `850ns`, `12.3us`, `4.56ms`, `1.20s`.
pub fn duration_us(us: f64) -> String {
    if us < 1.0 {
        format!("{:.0}ns", us * 1e3)
    } else if us < 100.0 {
        format!("{us:.1}us")
    } else if us < 1e3 {
        format!("{us:.0}us")
    } else if us < 1e6 {
        format!("{:.2}ms", us / 1e3)
    } else {
        format!("{:.2}s", us / 1e6)
    }
}

/// `robot/3/pose` → `robot/*/pose`; other names stay.
fn group_name(channel: &str) -> String {
    let parts: Vec<&str> = channel.split('/').collect();
    match parts.as_slice() {
        ["robot", id, rest @ ..] if id.parse::<u32>().is_ok() => {
            format!("robot/*/{}", rest.join("/"))
        }
        _ => channel.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm::latency::{PairSnapshot, SentSnapshot};

    fn snapshot(process: &str, pid: u32, at: u64, delays_us: &[u64], lost: u64) -> Snapshot {
        let mut h = empty();
        for d in delays_us {
            h.record(d * 1000).unwrap();
        }
        Snapshot {
            process: process.into(),
            pid,
            taken_mono_ns: at,
            pairs: vec![PairSnapshot {
                channel: "robot/1/pose".into(),
                kind: Kind::Woken,
                publisher: "agent-1".into(),
                subscriber: process.into(),
                received: delays_us.len() as u64,
                lost,
                restarts: 0,
                history: 0,
                first_mono_ns: 1,
                last_mono_ns: at,
                histogram: encode_histogram(&h),
            }],
            sent: vec![SentSnapshot {
                channel: "robot/2/pose".into(),
                sent: 7,
            }],
            truncated: false,
        }
    }

    fn own() -> Snapshot {
        Snapshot {
            process: "supervisor".into(),
            pid: 1,
            taken_mono_ns: 0,
            pairs: vec![],
            sent: vec![],
            truncated: false,
        }
    }

    #[test]
    fn lives_add_up_and_a_later_snapshot_replaces_the_earlier() {
        let mut book = Book::default();
        let t = swarm::time::monotonic_ns();
        book.add(snapshot("agent-2", 10, t - 2_000_000_000, &[10, 20], 0));
        book.add(snapshot(
            "agent-2",
            10,
            t - 1_000_000_000,
            &[10, 20, 30, 40],
            1,
        ));
        // An older snapshot of the same life changes nothing.
        book.add(snapshot("agent-2", 10, t - 3_000_000_000, &[10], 0));
        // The replacement after a restart: a new life, added to the dead one's.
        book.add(snapshot("agent-2", 11, t, &[50], 0));
        let r = book.report(own(), false);
        let pose = r
            .channels
            .iter()
            .find(|c| c.channel == "robot/1/pose")
            .unwrap();
        assert_eq!((pose.received, pose.lost, pose.latency.count), (5, 1, 5));
        assert!((pose.latency.max_us - 50.0).abs() <= 0.5);
        // Two snapshots of one life 1 s apart with 2 more messages: 2 per second.
        assert!((pose.rate_hz - 2.0).abs() < 1e-9);
        // A channel only sent on is listed with its count.
        let sent = r
            .channels
            .iter()
            .find(|c| c.channel == "robot/2/pose")
            .unwrap();
        assert_eq!((sent.sent, sent.received), (14, 0));
        let g = r.grouped();
        let all = g
            .channels
            .iter()
            .find(|c| c.channel == "robot/*/pose")
            .unwrap();
        assert_eq!((all.sent, all.received, all.latency.count), (14, 5, 5));
        assert!(r.table(true).contains("agent-1 > agent-2"));
        // The last period of each live life: agent-2's pid 10 took 30 and 40 us in
        // its last second; pid 11 has one snapshot only (no period yet), the
        // supervisor's own no pairs.
        let recent = book.report(own(), true);
        let pose = recent
            .channels
            .iter()
            .find(|c| c.channel == "robot/1/pose")
            .unwrap();
        assert_eq!((pose.received, pose.lost, pose.latency.count), (2, 1, 2));
        assert!(
            (pose.latency.p50_us - 30.0).abs() <= 0.5,
            "{:?}",
            pose.latency
        );
    }

    #[test]
    fn a_bad_snapshot_is_counted_not_fatal() {
        let mut book = Book::default();
        book.add_encoded(b"{not json");
        let r = book.report(own(), false);
        assert_eq!(r.bad_snapshots, 1);
        assert!(r.table(false).contains("did not decode"));
    }

    #[test]
    fn channel_names_sort_naturally_and_group() {
        assert!(natural("robot/2/pose") < natural("robot/10/pose"));
        assert_eq!(group_name("robot/12/cmd"), "robot/*/cmd");
        assert_eq!(group_name("clock/tick"), "clock/tick");
        assert_eq!(duration_us(0.85), "850ns");
        assert_eq!(duration_us(4560.0), "4.56ms");
    }
}
