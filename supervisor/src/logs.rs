//! One log file per process, `<run>/logs/<name>.log`, kept across its restarts:
//! every line the process writes, stamped with the wall-clock time it reached the
//! supervisor and the pid that wrote it, and the supervisor's own lifecycle lines
//! (`--- started pid 4242 ---`, `--- killed by SIGKILL after 3.2 s ---`) between them.
//!
//! ```text
//! 2026-12-13T06:05:22.123Z agent-3[4242] agent-3: neighbour 2 silent at step 812 ...
//! 2026-12-13T06:05:22.140Z agent-3[-] --- killed by SIGKILL after 3.2 s ---
//! ```

use std::fs::File;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// Longest line kept whole; a longer one is cut there (a runaway process cannot make
/// the supervisor hold unbounded memory).
const MAX_LINE: usize = 16 * 1024;

/// The log of one process.
pub struct Log {
    name: String,
    path: PathBuf,
    file: File,
    partial: Vec<u8>,
}

impl Log {
    /// Opens (appends to) `<run>/logs/<name>.log`.
    pub fn open(run_dir: &Path, name: &str) -> io::Result<Log> {
        let dir = run_dir.join("logs");
        std::fs::create_dir_all(&dir)?;
        let path = dir.join(format!("{name}.log"));
        let file = File::options()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        Ok(Log {
            name: name.to_string(),
            path,
            file,
            partial: Vec::new(),
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A lifecycle line of the supervisor's.
    pub fn event(&mut self, text: &str) {
        self.line(None, format!("--- {text} ---").as_bytes());
    }

    fn line(&mut self, pid: Option<u32>, bytes: &[u8]) {
        let who = pid.map_or("-".to_string(), |p| p.to_string());
        let mut out =
            format!("{} {}[{who}] ", utc_stamp(SystemTime::now()), self.name).into_bytes();
        out.extend_from_slice(bytes);
        out.push(b'\n');
        // A full disk must not stop the swarm: the line is lost, the run goes on.
        let _ = self.file.write_all(&out);
    }

    /// Output of process `pid`: complete lines are written, the rest kept for later.
    pub fn output(&mut self, pid: u32, bytes: &[u8]) {
        self.partial.extend_from_slice(bytes);
        while let Some(end) = self.partial.iter().position(|b| *b == b'\n') {
            let rest = self.partial.split_off(end + 1);
            let mut line = std::mem::replace(&mut self.partial, rest);
            line.pop();
            self.line(Some(pid), &line);
        }
        if self.partial.len() > MAX_LINE {
            let line = std::mem::take(&mut self.partial);
            self.line(Some(pid), &line);
        }
    }

    /// Reads everything `pipe` holds now into the log; true at end of file (every
    /// writer is gone), when the unfinished last line is written too.
    pub fn drain(&mut self, pid: u32, pipe: &mut File) -> bool {
        let mut buf = [0u8; 8192];
        loop {
            match pipe.read(&mut buf) {
                Ok(0) => {
                    if !self.partial.is_empty() {
                        let line = std::mem::take(&mut self.partial);
                        self.line(Some(pid), &line);
                    }
                    return true;
                }
                Ok(n) => self.output(pid, &buf[..n]),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => return false,
            }
        }
    }

    /// The last `lines` lines the process wrote (lifecycle lines left out), without
    /// their stamps.
    pub fn tail(&self, lines: usize) -> Vec<String> {
        tail_of(&self.path, lines)
    }
}

/// iceoryx2's own messages in the supervisor ("Lost chunk", "No config file was
/// loaded", ...): into the run's `logs/supervisor.log`, in the format of the other
/// logs, not onto the terminal, which shows the run's lifecycle alone (`--quiet`
/// means quiet). The other processes' messages reach their logs through their
/// output pipes already. Until the log file is opened they are held (at most
/// [`HELD_MAX`] bytes).
pub struct Iceoryx2Log {
    sink: std::sync::Mutex<Sink>,
}

enum Sink {
    Held(Vec<u8>),
    File(File),
}

/// What [`Iceoryx2Log`] holds before its file is open.
const HELD_MAX: usize = 64 * 1024;

/// The name of the supervisor's own log in `<run>/logs/`.
pub const SUPERVISOR_LOG: &str = "supervisor";

static ICEORYX2_LOG: Iceoryx2Log = Iceoryx2Log::new();

impl Iceoryx2Log {
    const fn new() -> Iceoryx2Log {
        Iceoryx2Log {
            sink: std::sync::Mutex::new(Sink::Held(Vec::new())),
        }
    }

    /// Makes iceoryx2 log through this process's [`Iceoryx2Log`]; call before the
    /// first iceoryx2 call (iceoryx2 takes one logger, the first time it logs).
    pub fn install() {
        iceoryx2::prelude::set_logger(&ICEORYX2_LOG);
    }

    /// From now on into `<run>/logs/supervisor.log`, what was held first.
    pub fn into_run(run_dir: &Path) -> io::Result<PathBuf> {
        ICEORYX2_LOG.open_in(run_dir)
    }

    fn open_in(&self, run_dir: &Path) -> io::Result<PathBuf> {
        let dir = run_dir.join("logs");
        std::fs::create_dir_all(&dir)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", dir.display())))?;
        let path = dir.join(format!("{SUPERVISOR_LOG}.log"));
        let mut file = File::options()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
        let mut sink = self.sink.lock().unwrap_or_else(|e| e.into_inner());
        if let Sink::Held(held) = &*sink {
            let _ = file.write_all(held);
        }
        *sink = Sink::File(file);
        Ok(path)
    }
}

impl iceoryx2_log::Log for Iceoryx2Log {
    fn log(
        &self,
        level: iceoryx2_log::LogLevel,
        origin: std::fmt::Arguments,
        message: std::fmt::Arguments,
    ) {
        let line = format!(
            "{} {SUPERVISOR_LOG}[{}] iceoryx2 {level:?}: {origin}: {message}\n",
            utc_stamp(SystemTime::now()),
            std::process::id()
        )
        .into_bytes();
        let mut sink = self.sink.lock().unwrap_or_else(|e| e.into_inner());
        match &mut *sink {
            Sink::Held(held) if held.len() + line.len() <= HELD_MAX => held.extend(line),
            Sink::Held(_) => {}
            // A full disk loses the line, as in the processes' logs.
            Sink::File(f) => {
                let _ = f.write_all(&line);
            }
        }
    }
}

/// The last `lines` process lines of the log at `path`, without their stamps.
pub fn tail_of(path: &Path, lines: usize) -> Vec<String> {
    use std::io::Seek;
    // The end of the file only: a long run's log may be large, and a death should
    // cost the supervisor no more than a restart does.
    const WINDOW: u64 = 64 * 1024;
    let mut text = String::new();
    if let Ok(mut f) = File::open(path) {
        let len = f.metadata().map(|m| m.len()).unwrap_or(0);
        let start = len.saturating_sub(WINDOW);
        if f.seek(io::SeekFrom::Start(start)).is_ok() {
            let mut bytes = Vec::new();
            let _ = f.read_to_end(&mut bytes);
            text = String::from_utf8_lossy(&bytes).into_owned();
            if start > 0 {
                // The first line is cut: drop it.
                text = text
                    .split_once('\n')
                    .map_or(String::new(), |(_, r)| r.to_string());
            }
        }
    }
    let all: Vec<String> = text
        .lines()
        .filter_map(|l| {
            let (_, rest) = l.split_once("] ")?;
            (!rest.starts_with("--- ")).then(|| rest.to_string())
        })
        .collect();
    all[all.len().saturating_sub(lines)..].to_vec()
}

pub use swarm::time::utc_stamp;

/// `06:05:22.123`, for the console.
pub fn clock_stamp(t: SystemTime) -> String {
    utc_stamp(t)[11..23].to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2_log::{Log as _, LogLevel};
    use std::time::Duration;

    #[test]
    fn iceoryx2_messages_are_held_then_go_into_the_supervisor_log_in_order() {
        let dir = std::env::temp_dir().join(format!("swarm-ioxlog-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let log = Iceoryx2Log::new();
        log.log(
            LogLevel::Warn,
            format_args!("Config::global_config()"),
            format_args!("No config file was loaded"),
        );
        let path = log.open_in(&dir).unwrap();
        log.log(
            LogLevel::Warn,
            format_args!("Subscriber"),
            format_args!("Lost chunk"),
        );
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert!(
            lines[0].ends_with("iceoryx2 Warn: Config::global_config(): No config file was loaded")
        );
        assert!(lines[0].contains(" supervisor["), "{text}");
        assert!(
            lines[1].ends_with("iceoryx2 Warn: Subscriber: Lost chunk"),
            "{text}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn stamps_are_utc_with_milliseconds() {
        let t = std::time::UNIX_EPOCH + Duration::from_millis(1_797_138_322_123);
        assert_eq!(utc_stamp(t), "2026-12-13T05:05:22.123Z");
        assert_eq!(clock_stamp(t), "05:05:22.123");
        use swarm::time::civil_from_days;
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
    }

    #[test]
    fn lines_are_stamped_whole_and_the_tail_leaves_out_lifecycle_lines() {
        let dir = std::env::temp_dir().join(format!("swarm-log-{}", std::process::id()));
        let mut log = Log::open(&dir, "agent-3").unwrap();
        log.event("started pid 7");
        log.output(7, b"first li");
        log.output(7, b"ne\nsecond\nthi");
        let (mut r, mut w) = crate::children::pipe().unwrap();
        w.write_all(b"rd").unwrap();
        drop(w);
        assert!(log.drain(7, &mut r));
        log.event("exited 0");
        let text = std::fs::read_to_string(log.path()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5, "{text}");
        assert!(lines[0].ends_with("agent-3[-] --- started pid 7 ---"));
        assert!(lines[1].ends_with("agent-3[7] first line"));
        assert!(lines[3].ends_with("agent-3[7] third"));
        assert_eq!(log.tail(2), vec!["second".to_string(), "third".to_string()]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
