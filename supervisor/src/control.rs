//! The control channel of a running supervisor: a Unix stream socket,
//! `<run>/control.sock`, readable and writable by its owner alone (mode 0600, and
//! every peer's uid checked), one JSON request line and one JSON answer per
//! connection. `supervisor status|kill|restart|stop|start|shutdown` are its clients;
//! they find the run by `--run DIR`, or as the one live run on the machine.

use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, BufReader, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The socket's name in the run directory.
pub const SOCKET: &str = "control.sock";

/// Longest request accepted.
const MAX_REQUEST: usize = 64 * 1024;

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

/// A path the socket calls accept: Unix socket paths are limited to 107 bytes, so
/// a deep run directory is reached through its descriptor in `/proc/self/fd`.
struct SocketPath {
    path: PathBuf,
    _dir: Option<std::fs::File>,
}

fn socket_path(run_dir: &Path) -> Result<SocketPath> {
    let direct = run_dir.join(SOCKET);
    if direct.as_os_str().len() < 100 {
        return Ok(SocketPath {
            path: direct,
            _dir: None,
        });
    }
    let dir = std::fs::File::open(run_dir)
        .with_context(|| format!("opening run directory {}", run_dir.display()))?;
    Ok(SocketPath {
        path: PathBuf::from(format!("/proc/self/fd/{}/{SOCKET}", dir.as_raw_fd())),
        _dir: Some(dir),
    })
}

/// The uid of a connected peer.
fn peer_uid(stream: &UnixStream) -> Option<u32> {
    let mut cred = libc::ucred {
        pid: 0,
        uid: 0,
        gid: 0,
    };
    let mut len = std::mem::size_of::<libc::ucred>() as libc::socklen_t;
    // SAFETY: getsockopt(2) writes at most `len` bytes into `cred`.
    let r = unsafe {
        libc::getsockopt(
            stream.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_PEERCRED,
            (&mut cred as *mut libc::ucred).cast(),
            &mut len,
        )
    };
    (r == 0).then_some(cred.uid)
}

/// The listening side, owned by `supervisor run`.
pub struct Server {
    listener: UnixListener,
    path: PathBuf,
    clients: Vec<Client>,
}

struct Client {
    stream: UnixStream,
    request: Vec<u8>,
    since: std::time::Instant,
    /// The client closed its end before a whole request.
    gone: bool,
}

/// A client that has not sent a whole request by then is dropped.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);

impl Server {
    /// Listens on `<run_dir>/control.sock` (a stale socket of a dead run is replaced).
    pub fn bind(run_dir: &Path) -> Result<Server> {
        let sp = socket_path(run_dir)?;
        let _ = std::fs::remove_file(run_dir.join(SOCKET));
        let listener = UnixListener::bind(&sp.path)
            .with_context(|| format!("listening on {}", run_dir.join(SOCKET).display()))?;
        let path = run_dir.join(SOCKET);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600))
            .with_context(|| format!("making {} private", path.display()))?;
        listener.set_nonblocking(true)?;
        Ok(Server {
            listener,
            path,
            clients: Vec::new(),
        })
    }

    /// Descriptors to poll for reading: the listener and every client.
    pub fn fds(&self) -> Vec<i32> {
        std::iter::once(self.listener.as_raw_fd())
            .chain(self.clients.iter().map(|c| c.stream.as_raw_fd()))
            .collect()
    }

    /// Accepts new clients and reads what the others sent; returns the complete
    /// requests, each with the index to answer.
    pub fn poll(&mut self) -> Vec<(usize, Result<Request, String>)> {
        while let Ok((stream, _)) = self.listener.accept() {
            // SAFETY: geteuid(2) cannot fail.
            let me = unsafe { libc::geteuid() };
            if peer_uid(&stream) != Some(me) {
                continue;
            }
            if stream.set_nonblocking(true).is_ok() {
                self.clients.push(Client {
                    stream,
                    request: Vec::new(),
                    since: std::time::Instant::now(),
                    gone: false,
                });
            }
        }
        let mut ready = Vec::new();
        for (i, c) in self.clients.iter_mut().enumerate() {
            let mut buf = [0u8; 4096];
            loop {
                match c.stream.read(&mut buf) {
                    Ok(0) => {
                        c.gone = true;
                        break;
                    }
                    Ok(n) => c.request.extend_from_slice(&buf[..n]),
                    Err(_) => break,
                }
                if c.request.len() > MAX_REQUEST {
                    break;
                }
            }
            if let Some(end) = c.request.iter().position(|b| *b == b'\n') {
                let line = String::from_utf8_lossy(&c.request[..end]).into_owned();
                ready.push((
                    i,
                    serde_json::from_str(&line).map_err(|e| format!("bad request {line:?}: {e}")),
                ));
            } else if c.request.len() > MAX_REQUEST {
                ready.push((i, Err("request too long".into())));
            }
        }
        ready
    }

    /// Drops clients that left, or stalled, without a whole request: each holds a
    /// descriptor. Call between a `poll` and the next, not between `poll` and `answer`.
    pub fn prune(&mut self) {
        self.clients
            .retain(|c| !c.gone && c.since.elapsed() < REQUEST_TIMEOUT);
    }

    /// Answers the clients `answers` name and closes their connections.
    pub fn answer(&mut self, answers: Vec<(usize, Response)>) {
        let mut done = Vec::new();
        for (i, response) in answers {
            if let Some(c) = self.clients.get_mut(i) {
                let mut text = serde_json::to_string(&response).unwrap_or_default();
                text.push('\n');
                // A client that does not read is dropped, not waited for long.
                let _ = c.stream.set_nonblocking(false);
                let _ = c.stream.set_write_timeout(Some(Duration::from_millis(200)));
                let _ = c.stream.write_all(text.as_bytes());
                done.push(i);
            }
        }
        done.sort_unstable();
        for i in done.into_iter().rev() {
            self.clients.remove(i);
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Sends `request` to the supervisor of `run_dir` and returns its answer.
pub fn request(run_dir: &Path, request: &Request) -> Result<Response> {
    let sp = socket_path(run_dir)?;
    let mut stream = UnixStream::connect(&sp.path).with_context(|| {
        format!(
            "connecting to {} (is the run's supervisor alive?)",
            run_dir.join(SOCKET).display()
        )
    })?;
    stream.set_read_timeout(Some(Duration::from_secs(30)))?;
    let mut line = serde_json::to_string(request)?;
    line.push('\n');
    stream.write_all(line.as_bytes())?;
    let mut answer = String::new();
    BufReader::new(stream)
        .read_line(&mut answer)
        .context("reading the supervisor's answer")?;
    if answer.is_empty() {
        bail!("the supervisor closed the connection without answering");
    }
    serde_json::from_str(&answer).map_err(|e| anyhow!("bad answer {answer:?}: {e}"))
}

/// The run to talk to: `--run DIR`, or the one live run on this machine.
pub fn find_run(explicit: Option<&Path>) -> Result<PathBuf> {
    if let Some(dir) = explicit {
        if !dir.join(swarm::run::RUN_FILE).exists() {
            bail!(
                "{} is not a run directory (no {})",
                dir.display(),
                swarm::run::RUN_FILE
            );
        }
        return Ok(dir.to_path_buf());
    }
    let runs = swarm::run::live_runs();
    match runs.as_slice() {
        [] => bail!("no swarm is running on this machine (start one with `supervisor run FILE`)"),
        [one] => Ok(one.run_dir.clone()),
        many => {
            let list: Vec<String> = many
                .iter()
                .map(|r| format!("  {} (supervisor pid {})", r.run_dir.display(), r.owner_pid))
                .collect();
            bail!(
                "{} swarms are running; say which with --run DIR:\n{}",
                many.len(),
                list.join("\n")
            )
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
    fn a_request_reaches_the_server_and_the_answer_comes_back_even_from_a_deep_directory() {
        let deep = std::env::temp_dir()
            .join(format!("swarm-control-{}", std::process::id()))
            .join("a-directory-name-long-enough-that-the-socket-path-passes-the-unix-limit")
            .join("and-some-more-of-it");
        std::fs::create_dir_all(&deep).unwrap();
        let mut server = Server::bind(&deep).unwrap();
        let mode = std::fs::metadata(deep.join(SOCKET))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o600);
        let dir = deep.clone();
        let client = std::thread::spawn(move || request(&dir, &Request::Status));
        let mut answered = false;
        for _ in 0..5000 {
            let ready = server.poll();
            if let Some((i, req)) = ready.into_iter().next() {
                assert_eq!(req, Ok(Request::Status));
                server.answer(vec![(i, Response::done("fine"))]);
                answered = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert!(answered, "the request never came");
        let response = client.join().unwrap().unwrap();
        assert!(response.ok);
        assert_eq!(response.message, "fine");
        drop(server);
        assert!(!deep.join(SOCKET).exists());
        let _ = std::fs::remove_dir_all(deep.parent().unwrap().parent().unwrap());
    }

    #[test]
    fn a_client_that_leaves_or_stalls_without_a_request_is_dropped() {
        let dir = std::env::temp_dir().join(format!("swarm-control-drop-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut server = Server::bind(&dir).unwrap();
        let half = UnixStream::connect(dir.join(SOCKET)).unwrap();
        (&half).write_all(b"{\"verb\":").unwrap();
        drop(half);
        let _stalled = UnixStream::connect(dir.join(SOCKET)).unwrap();
        let mut seen = 0;
        for _ in 0..1000 {
            assert!(server.poll().is_empty(), "no whole request came");
            seen = seen.max(server.clients.len());
            server.prune();
            if seen == 2 && server.clients.len() == 1 {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(seen, 2, "both clients were accepted");
        assert_eq!(server.clients.len(), 1, "the one that left is dropped");
        server.clients[0].since -= REQUEST_TIMEOUT;
        server.prune();
        assert!(
            server.clients.is_empty(),
            "the stalled one is dropped in time"
        );
        drop(server);
        let _ = std::fs::remove_dir_all(&dir);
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
