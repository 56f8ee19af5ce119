//! What goes on the control socket: one JSON request line (`Request`), one JSON
//! answer (`Response`), and how a client shows a `status` answer (`table`).

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What a client asks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verb", rename_all = "kebab-case")]
pub enum Request {
    /// Every process's row.
    Status,
    /// Send `signal` to the process; its restart policy then applies.
    Kill { name: String, signal: i32 },
    /// Stop the process (SIGTERM, a grace period, SIGKILL) if it runs, then start a
    /// new one at once: always honoured, whatever the policy and its limits.
    Restart { name: String },
    /// Stop the process; it stays down until `start`.
    Stop { name: String },
    /// Start a process that is down.
    Start { name: String },
    /// End the run as Ctrl-C would.
    Shutdown,
    /// A driver's command to the running swarm (`supervisor drive`): `formation`
    /// (line, circle, rendezvous, hold, run), a law, a circle's radius as written
    /// (`28in`, `0.7m`, `28` in the run's file units), and when (simulated seconds;
    /// none: at once).
    Drive {
        formation: String,
        #[serde(default)]
        law: Option<String>,
        #[serde(default)]
        radius: Option<String>,
        #[serde(default)]
        at_s: Option<f64>,
    },
    /// The run's latency profile so far; `pairs`: with every (publisher, subscriber)
    /// pair of each channel.
    Latency {
        #[serde(default)]
        pairs: bool,
        /// Each live process's last snapshot period only, not the whole run.
        #[serde(default)]
        recent: bool,
    },
}

impl Request {
    /// A question that changes nothing (`status`, `latency`): clients asking the
    /// same at once can share one answer.
    pub fn is_query(&self) -> bool {
        matches!(self, Request::Status | Request::Latency { .. })
    }
}

/// One process as `status` shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub name: String,
    pub pid: Option<u32>,
    /// `starting`, `running`, `localising`, `paused` (the kernel has it stopped:
    /// SIGSTOP, Ctrl-Z, a debugger), `silent` (running, but no heartbeat for 2 s),
    /// `backoff`, `stopped` (by hand), `given-up`, `exited`.
    pub state: String,
    /// How long a `paused` or `silent` process has not been heard from, seconds.
    #[serde(default)]
    pub silent_s: Option<f64>,
    /// Who started the live process: `supervisor` or `hand`.
    pub started_by: Option<String>,
    pub uptime_s: Option<f64>,
    pub restarts: u32,
    /// `killed by SIGKILL`, `exited 1`, ...
    pub last_exit: Option<String>,
    /// Seconds since that exit.
    pub last_exit_ago_s: Option<f64>,
    /// The last lines its log had at that exit.
    pub last_exit_log: Vec<String>,
    /// Messages it sent per second, over its last second or so.
    pub msgs_per_s: Option<f64>,
    /// `CLOCK_MONOTONIC` of the live process's first message on its main channel.
    pub first_publish_mono_ns: Option<u64>,
}

/// The supervisor's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Response {
    pub ok: bool,
    pub message: String,
    #[serde(default)]
    pub processes: Vec<Row>,
    /// The run's simulated time.
    #[serde(default)]
    pub sim_time_s: f64,
    #[serde(default)]
    pub run_dir: PathBuf,
    /// The answer to `latency`.
    #[serde(default)]
    pub latency: Option<Box<crate::profile::Report>>,
}

impl Response {
    /// A refusal saying why.
    pub fn refuse(message: impl Into<String>) -> Response {
        Response {
            ok: false,
            message: message.into(),
            processes: Vec::new(),
            sim_time_s: 0.0,
            run_dir: PathBuf::new(),
            latency: None,
        }
    }

    /// An acceptance.
    pub fn done(message: impl Into<String>) -> Response {
        Response {
            ok: true,
            ..Response::refuse(message)
        }
    }
}

/// `12.3s`, `4m05s`, `2h13m`.
pub fn duration_text(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.1}s")
    } else if s < 3600.0 {
        format!("{}m{:02}s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!("{}h{:02}m", (s / 3600.0) as u64, (s % 3600.0 / 60.0) as u64)
    }
}

/// The `status` table.
pub fn table(r: &Response) -> String {
    let mut out = format!(
        "run {}  sim time {:.2} s\n",
        r.run_dir.display(),
        r.sim_time_s
    );
    let header = [
        "PROCESS",
        "PID",
        "STATE",
        "UPTIME",
        "RESTARTS",
        "MSG/S",
        "LAST EXIT",
    ];
    let rows: Vec<[String; 7]> = r
        .processes
        .iter()
        .map(|p| {
            let mut state = p.state.clone();
            if let Some(quiet) = p.silent_s {
                state = format!("{state} {}", duration_text(quiet));
            }
            if p.started_by.as_deref() == Some("hand") {
                state.push_str(" (by hand)");
            }
            [
                p.name.clone(),
                p.pid.map_or("-".into(), |x| x.to_string()),
                state,
                p.uptime_s.map_or("-".into(), duration_text),
                p.restarts.to_string(),
                p.msgs_per_s.map_or("-".into(), |x| format!("{x:.0}")),
                match (&p.last_exit, p.last_exit_ago_s) {
                    (Some(e), Some(ago)) => format!("{e} ({} ago)", duration_text(ago)),
                    (Some(e), None) => e.clone(),
                    _ => "-".into(),
                },
            ]
        })
        .collect();
    let mut widths = header.map(str::len);
    for row in &rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.len());
        }
    }
    let line = |cells: Vec<&str>| -> String {
        let mut s = String::new();
        for (i, (c, w)) in cells.iter().zip(widths).enumerate() {
            if i + 1 == cells.len() {
                s.push_str(c);
            } else {
                s.push_str(&format!("{c:<w$}  "));
            }
        }
        s.trim_end().to_string() + "\n"
    };
    out.push_str(&line(header.to_vec()));
    for row in &rows {
        out.push_str(&line(row.iter().map(String::as_str).collect()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_read_back_as_written() {
        for r in [
            Request::Status,
            Request::Kill {
                name: "agent-3".into(),
                signal: 9,
            },
            Request::Restart {
                name: "world".into(),
            },
            Request::Shutdown,
        ] {
            let text = serde_json::to_string(&r).unwrap();
            assert_eq!(serde_json::from_str::<Request>(&text).unwrap(), r);
        }
        assert_eq!(
            serde_json::to_string(&Request::Stop {
                name: "camera".into()
            })
            .unwrap(),
            r#"{"verb":"stop","name":"camera"}"#
        );
    }

    #[test]
    fn the_table_lines_up() {
        let mut r = Response::done("");
        r.processes.push(Row {
            name: "agent-12".into(),
            pid: Some(4242),
            state: "running".into(),
            silent_s: None,
            started_by: Some("hand".into()),
            uptime_s: Some(75.0),
            restarts: 3,
            last_exit: Some("killed by SIGKILL".into()),
            last_exit_ago_s: Some(80.0),
            last_exit_log: vec![],
            msgs_per_s: Some(1234.4),
            first_publish_mono_ns: None,
        });
        let t = table(&r);
        let lines: Vec<&str> = t.lines().collect();
        assert!(lines[1].starts_with("PROCESS   PID   STATE"), "{t}");
        assert!(lines[2].contains("running (by hand)  1m15s"), "{t}");
        assert!(lines[2].ends_with("killed by SIGKILL (1m20s ago)"), "{t}");
    }
}
