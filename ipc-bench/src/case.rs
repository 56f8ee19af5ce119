//! What one measurement is (transport, payload, placement, wait), what both sides
//! share (the payload's content, the echo's arguments) and the timing loop.

use crate::sys::{now_ns, Kid};
use anyhow::{bail, Result};
use clap::ValueEnum;
use hdrhistogram::Histogram;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Duration;

/// A way to move a message from one process to another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transport {
    /// `swarm::channel` as the swarm's processes use it.
    Channel,
    /// The same with the in-band latency recording off (`[ipc] measure = false`):
    /// the difference is the cost of measuring.
    #[serde(rename = "channel-unmeasured")]
    ChannelUnmeasured,
    /// iceoryx2 ports with the channel layer's service settings, no wrapper.
    Iceoryx2,
    /// A Unix datagram socket.
    Unix,
    /// UDP over 127.0.0.1.
    Udp,
    /// One shared 64-byte line (plus the payload written in place): the floor.
    Cacheline,
}

impl Transport {
    /// All transports, in table order.
    pub const ALL: [Transport; 6] = [
        Transport::Channel,
        Transport::ChannelUnmeasured,
        Transport::Iceoryx2,
        Transport::Unix,
        Transport::Udp,
        Transport::Cacheline,
    ];

    /// Its name on the command line and in the table.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Channel => "channel",
            Transport::ChannelUnmeasured => "channel-unmeasured",
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Unix => "unix",
            Transport::Udp => "udp",
            Transport::Cacheline => "cacheline",
        }
    }
}

/// Where the two sides run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// Both pinned to CPU 0.
    Same,
    /// CPU 0 and CPU 1.
    Across,
}

impl Placement {
    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Same => "same",
            Placement::Across => "across",
        }
    }
}

/// How a receiver waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Wait {
    /// Non-blocking receive in a loop with `spin_loop`.
    Busy,
    /// The transport's sleep and wake-up.
    Blocking,
}

impl Wait {
    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Wait::Busy => "busy",
            Wait::Blocking => "blocking",
        }
    }
}

/// One row of the matrix: `subscribers` is 1 for a round trip, more for fan-out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Case {
    /// The transport.
    pub transport: Transport,
    /// Payload bytes per message (each way).
    pub payload: usize,
    /// Placement.
    pub placement: Placement,
    /// Wait.
    pub wait: Wait,
    /// Processes answering each message.
    pub subscribers: usize,
}

/// The payloads of the matrix.
pub const PAYLOADS: [usize; 4] = [64, 1024, 64 * 1024, 1024 * 1024];

/// Parses `64`, `1K`, `1KiB`, `64K`, `1M`, `1048576`.
pub fn parse_payload(s: &str) -> Result<usize, String> {
    let t = s.trim().to_ascii_lowercase();
    let t = t.trim_end_matches("ib").trim_end_matches('b');
    let (num, mul) = match t.strip_suffix('k') {
        Some(n) => (n, 1024),
        None => match t.strip_suffix('m') {
            Some(n) => (n, 1024 * 1024),
            None => (t, 1),
        },
    };
    let n: usize = num
        .parse()
        .map_err(|_| format!("{s:?}: not a payload size"))?;
    let bytes = n * mul;
    if PAYLOADS.contains(&bytes) {
        Ok(bytes)
    } else {
        Err(format!("{s:?}: payload must be one of 64, 1K, 64K, 1M"))
    }
}

/// `64 B`, `1 KiB`, `64 KiB`, `1 MiB`.
pub fn payload_name(bytes: usize) -> String {
    if bytes >= 1024 * 1024 && bytes.is_multiple_of(1024 * 1024) {
        format!("{} MiB", bytes / (1024 * 1024))
    } else if bytes >= 1024 && bytes.is_multiple_of(1024) {
        format!("{} KiB", bytes / 1024)
    } else {
        format!("{bytes} B")
    }
}

/// The sequence number that tells an echo to leave.
pub const STOP_SEQ: u64 = u64::MAX;

/// Word `i` of the message with sequence number `seq`. Every transport's sender
/// writes the whole payload this way on every message (its content has to be made
/// by someone); word 0 is the sequence number, the one thing every receiver reads.
#[inline(always)]
pub fn word(i: usize, seq: u64) -> u64 {
    if i == 0 {
        seq
    } else {
        i as u64
    }
}

/// A fixed-size message of `N` words with sequence number `seq`.
#[inline(always)]
pub fn message<const N: usize>(seq: u64) -> [u64; N] {
    let mut m = [0u64; N];
    for (i, w) in m.iter_mut().enumerate() {
        *w = word(i, seq);
    }
    m
}

/// The echo side's arguments (the hidden `__echo` sub-command).
#[derive(Debug, Clone, clap::Args)]
pub struct EchoArgs {
    /// Transport.
    #[arg(long, value_enum)]
    pub transport: Transport,
    /// Payload bytes.
    #[arg(long)]
    pub payload: usize,
    /// Wait.
    #[arg(long, value_enum)]
    pub wait: Wait,
    /// CPU to pin to.
    #[arg(long)]
    pub cpu: usize,
    /// Names this case's services and sockets.
    #[arg(long)]
    pub key: String,
    /// This echo's number among the subscribers.
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    /// Subscribers of the case (sizes the services).
    #[arg(long, default_value_t = 1)]
    pub subscribers: usize,
    /// Run directory of the iceoryx2 transports.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Socket path to bind (unix).
    #[arg(long)]
    pub bind: Option<String>,
    /// Peer address: socket path (unix) or port (udp).
    #[arg(long)]
    pub peer: Option<String>,
    /// Shared memory file descriptor (cacheline).
    #[arg(long)]
    pub fd: Option<i32>,
    /// Datagram size the sender splits into (unix, udp).
    #[arg(long, default_value_t = 65507)]
    pub chunk: usize,
    /// Socket buffer size asked for.
    #[arg(long, default_value_t = 4 << 20)]
    pub sock_buf: usize,
    /// The bench's pid (for finding strays).
    #[arg(long)]
    pub parent: u32,
}

impl EchoArgs {
    /// True when waiting blocks.
    pub fn blocking(&self) -> bool {
        self.wait == Wait::Blocking
    }
}

/// How long a child may take to say it is ready.
pub const READY_TIMEOUT: Duration = Duration::from_secs(20);
/// How long a child may take to leave once told.
pub const STOP_GRACE: Duration = Duration::from_secs(5);

/// The arguments of an echo for `case`, numbered `index`, on `cpu`.
pub fn echo_args(case: &Case, key: &str, index: usize, cpu: usize) -> Vec<String> {
    vec![
        "__echo".into(),
        "--transport".into(),
        case.transport.name().into(),
        "--payload".into(),
        case.payload.to_string(),
        "--wait".into(),
        case.wait.name().into(),
        "--cpu".into(),
        cpu.to_string(),
        "--key".into(),
        key.into(),
        "--index".into(),
        index.to_string(),
        "--subscribers".into(),
        case.subscribers.to_string(),
        "--parent".into(),
        std::process::id().to_string(),
    ]
}

/// Starts `n` children with `args(i)` and waits until each is ready; returns them
/// with what each said.
pub fn spawn_ready(n: usize, args: impl Fn(usize) -> Vec<String>) -> Result<Vec<(Kid, String)>> {
    let mut kids = Vec::with_capacity(n);
    for i in 0..n {
        kids.push(Kid::spawn(&args(i))?);
    }
    let mut out = Vec::with_capacity(n);
    for mut k in kids {
        let info = k.ready(READY_TIMEOUT)?;
        out.push((k, info));
    }
    Ok(out)
}

/// Ends every child that was told to stop.
pub fn finish_all(kids: Vec<(Kid, String)>) -> Result<()> {
    let mut first = Ok(());
    for (k, _) in kids {
        let r = k.finish(STOP_GRACE);
        if first.is_ok() {
            first = r;
        }
    }
    first
}

/// The initiator's timing loop: warm-up round trips are discarded, the others go
/// into an HDR histogram of nanoseconds (3 significant digits).
pub struct Measure {
    /// Round trips not recorded.
    pub warmup: u64,
    /// Round trips recorded (at most).
    pub iterations: u64,
    /// Stop recording after this long (busy fan-out, which may starve).
    pub cap: Option<Duration>,
    /// Round-trip times, ns.
    pub hist: Histogram<u64>,
    /// True when `cap` cut the run short.
    pub capped: bool,
}

impl Measure {
    /// A loop of `warmup` + `iterations` round trips.
    pub fn new(warmup: u64, iterations: u64, cap: Option<Duration>) -> Result<Measure> {
        Ok(Measure {
            warmup,
            iterations,
            cap,
            hist: new_histogram()?,
            capped: false,
        })
    }

    /// Runs `rt(seq)` (one round trip of message `seq`, from 1) and times each. The
    /// cap bounds the recording, a fifth of it the warm-up, so a capped case still
    /// records.
    pub fn run(&mut self, mut rt: impl FnMut(u64) -> Result<()>) -> Result<()> {
        let cap = self.cap.map(|c| c.as_nanos() as u64);
        let mut seq = 0;
        let start = now_ns();
        for _ in 0..self.warmup {
            seq += 1;
            rt(seq)?;
            if cap.is_some_and(|c| now_ns() - start > c / 5) {
                break;
            }
        }
        let start = now_ns();
        for i in 0..self.iterations {
            seq += 1;
            let t0 = now_ns();
            rt(seq)?;
            let t1 = now_ns();
            self.hist.saturating_record(t1 - t0);
            if cap.is_some_and(|c| t1 - start > c) && i + 1 < self.iterations {
                self.capped = true;
                break;
            }
        }
        if self.hist.is_empty() {
            bail!("no round trip recorded");
        }
        Ok(())
    }
}

/// A histogram from 1 ns to 100 s, 3 significant digits.
pub fn new_histogram() -> Result<Histogram<u64>> {
    Ok(Histogram::new_with_bounds(1, 100_000_000_000, 3)?)
}
