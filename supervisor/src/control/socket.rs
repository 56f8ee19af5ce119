//! The socket: `<run>/control.sock`, readable and writable by its owner alone (mode
//! 0600, and every peer's uid checked), one request and one answer per connection;
//! the supervisor's non-blocking [`Server`] and the clients' [`request`].

use super::protocol::{Request, Response};
use anyhow::{anyhow, bail, Context, Result};
use std::io::{BufRead, BufReader, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The socket's name in the run directory.
pub const SOCKET: &str = "control.sock";

/// Longest request accepted.
const MAX_REQUEST: usize = 64 * 1024;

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

/// The listening side, owned by `supervisor run`. Nothing it does blocks the
/// supervisor's loop: requests are read and answers written without blocking, as far
/// as each socket takes them, and a client that does not read its answer in time is
/// dropped (a slow or hostile client cannot delay a restart or another's `status`).
pub struct Server {
    listener: UnixListener,
    path: PathBuf,
    clients: Vec<Client>,
}

struct Client {
    stream: UnixStream,
    request: Vec<u8>,
    since: Instant,
    /// The client closed its end before a whole request.
    gone: bool,
    /// The answer, and how much of it the socket has taken.
    answer: Option<(Arc<[u8]>, usize)>,
}

/// A client that has not sent a whole request by then is dropped.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);
/// A client that has not read its whole answer by then, counted from the request,
/// is dropped.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(10);
/// Connections held at once; more are closed as they come, so that descriptors and
/// memory stay bounded whatever clients do.
const MAX_CLIENTS: usize = 64;

/// How to poll one of the server's descriptors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interest {
    pub fd: i32,
    /// `POLLIN` or `POLLOUT`.
    pub events: i16,
}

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

    /// Descriptors to poll: the listener and each client, for its request or, once
    /// answered, for room to write the rest of its answer.
    pub fn interests(&self) -> Vec<Interest> {
        std::iter::once(Interest {
            fd: self.listener.as_raw_fd(),
            events: libc::POLLIN,
        })
        .chain(self.clients.iter().map(|c| Interest {
            fd: c.stream.as_raw_fd(),
            events: if c.answer.is_some() {
                libc::POLLOUT
            } else {
                libc::POLLIN
            },
        }))
        .collect()
    }

    /// Accepts new clients and reads what the others sent; returns the complete
    /// requests, each with the index to answer.
    pub fn poll(&mut self) -> Vec<(usize, Result<Request, String>)> {
        while let Ok((stream, _)) = self.listener.accept() {
            // SAFETY: geteuid(2) cannot fail.
            let me = unsafe { libc::geteuid() };
            if peer_uid(&stream) != Some(me) || self.clients.len() >= MAX_CLIENTS {
                continue;
            }
            if stream.set_nonblocking(true).is_ok() {
                self.clients.push(Client {
                    stream,
                    request: Vec::new(),
                    since: Instant::now(),
                    gone: false,
                    answer: None,
                });
            }
        }
        let mut ready = Vec::new();
        for (i, c) in self.clients.iter_mut().enumerate() {
            if c.answer.is_some() || c.gone {
                continue;
            }
            let mut buf = [0u8; 4096];
            loop {
                match c.stream.read(&mut buf) {
                    Ok(0) => {
                        c.gone = true;
                        break;
                    }
                    Ok(n) => c.request.extend_from_slice(&buf[..n]),
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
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

    /// Drops clients that left, or stalled, without a whole request, and those that
    /// did not read their answer in time: each holds a descriptor. Call between a
    /// `poll` and the next, not between `poll` and `answer`.
    pub fn prune(&mut self) {
        self.clients.retain(|c| {
            let limit = if c.answer.is_some() {
                ANSWER_TIMEOUT
            } else {
                REQUEST_TIMEOUT
            };
            !(c.gone && c.answer.is_none()) && c.since.elapsed() < limit
        });
    }

    /// Gives each client `answers` names its answer (encoded once by
    /// [`Server::encode`], shared by clients that asked the same) and writes what
    /// the sockets take now; the rest goes out as they drain ([`Server::flush`]).
    pub fn answer(&mut self, answers: Vec<(usize, Arc<[u8]>)>) {
        for (i, text) in answers {
            if let Some(c) = self.clients.get_mut(i) {
                c.answer = Some((text, 0));
            }
        }
        self.flush();
    }

    /// An answer as it goes on the wire: one JSON line.
    pub fn encode(response: &Response) -> Arc<[u8]> {
        let mut text = serde_json::to_vec(response).unwrap_or_default();
        text.push(b'\n');
        text.into()
    }

    /// Writes what the sockets take of the pending answers, without blocking;
    /// closes the connections whose answer is out, or whose client is gone.
    pub fn flush(&mut self) {
        self.clients.retain_mut(|c| {
            let Some((text, sent)) = &mut c.answer else {
                return true;
            };
            while *sent < text.len() {
                match c.stream.write(&text[*sent..]) {
                    Ok(0) => return false,
                    Ok(n) => *sent += n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return true,
                    Err(_) => return false,
                }
            }
            false
        });
    }

    /// Connections held now (for tests).
    #[cfg(test)]
    fn clients(&self) -> usize {
        self.clients.len()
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

#[cfg(test)]
mod tests {
    use super::*;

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
                server.answer(vec![(i, Server::encode(&Response::done("fine")))]);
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
            seen = seen.max(server.clients());
            server.prune();
            if seen == 2 && server.clients() == 1 {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(seen, 2, "both clients were accepted");
        assert_eq!(server.clients(), 1, "the one that left is dropped");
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
    fn a_client_that_never_reads_its_answer_holds_up_nobody_and_is_dropped_in_time() {
        let dir = std::env::temp_dir().join(format!("swarm-control-slow-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut server = Server::bind(&dir).unwrap();
        let take = |server: &mut Server| loop {
            if let Some((i, r)) = server.poll().into_iter().next() {
                assert_eq!(r, Ok(Request::Status));
                return i;
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        // Far more than a socket buffer holds: a blocking write would never return.
        let big: Arc<[u8]> = vec![b'x'; 16 << 20].into();
        let mut hostile = Vec::new();
        for _ in 0..3 {
            let mut c = UnixStream::connect(dir.join(SOCKET)).unwrap();
            c.write_all(b"{\"verb\":\"status\"}\n").unwrap();
            let i = take(&mut server);
            server.answer(vec![(i, big.clone())]);
            hostile.push(c);
        }
        assert_eq!(server.clients(), 3, "their answers are still pending");
        let wanting = server.interests();
        assert!(wanting[1..].iter().all(|w| w.events == libc::POLLOUT));
        // Another client is answered in full meanwhile.
        let d = dir.clone();
        let reader = std::thread::spawn(move || request(&d, &Request::Status));
        let i = take(&mut server);
        server.answer(vec![(i, Server::encode(&Response::done("here")))]);
        let got = reader.join().unwrap().unwrap();
        assert_eq!(got.message, "here");
        assert_eq!(server.clients(), 3, "the answered one is closed");
        for c in &mut server.clients {
            c.since -= ANSWER_TIMEOUT;
        }
        server.prune();
        assert_eq!(server.clients(), 0, "the ones that never read are dropped");
        drop(hostile);
        drop(server);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn connections_past_the_limit_are_closed_at_once() {
        let dir = std::env::temp_dir().join(format!("swarm-control-many-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut server = Server::bind(&dir).unwrap();
        let held: Vec<UnixStream> = (0..MAX_CLIENTS + 5)
            .map(|_| UnixStream::connect(dir.join(SOCKET)).unwrap())
            .collect();
        server.poll();
        assert_eq!(server.clients(), MAX_CLIENTS);
        // The last ones were closed: reading gives end of file, not a wait.
        let mut last = &held[held.len() - 1];
        last.set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        let mut buf = [0u8; 1];
        assert_eq!(last.read(&mut buf).unwrap(), 0);
        drop(server);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
