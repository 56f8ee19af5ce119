//! Starting, watching and stopping the run's processes.
//!
//! Each child gets its own process group (so that a terminal's Ctrl-C reaches the
//! supervisor alone, which then stops the swarm in order), a parent-death signal set
//! from the thread that spawns it (so that a killed supervisor leaves no orphans),
//! and its stdout and stderr in its own log file in the run directory.

use std::fs::File;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// One process of the run.
pub struct Proc {
    /// `world`, `camera`, `agent-3`.
    pub name: String,
    pub child: Child,
    pub log: PathBuf,
    pub exit: Option<std::process::ExitStatus>,
    pub started: Instant,
}

/// Human text for an exit status.
pub fn describe(status: &std::process::ExitStatus) -> String {
    if let Some(code) = status.code() {
        format!("exited {code}")
    } else if let Some(sig) = status.signal() {
        format!("killed by {}", signal_name(sig))
    } else {
        "ended".to_string()
    }
}

/// `SIGKILL` for 9, and so on.
pub fn signal_name(sig: i32) -> String {
    match sig {
        libc::SIGHUP => "SIGHUP".into(),
        libc::SIGINT => "SIGINT".into(),
        libc::SIGQUIT => "SIGQUIT".into(),
        libc::SIGABRT => "SIGABRT".into(),
        libc::SIGKILL => "SIGKILL".into(),
        libc::SIGSEGV => "SIGSEGV".into(),
        libc::SIGPIPE => "SIGPIPE".into(),
        libc::SIGTERM => "SIGTERM".into(),
        libc::SIGBUS => "SIGBUS".into(),
        other => format!("signal {other}"),
    }
}

/// Starts `program args...` as the process `name`, logging to `<run>/logs/<name>.log`.
pub fn spawn(name: &str, program: &Path, args: &[String], run_dir: &Path) -> std::io::Result<Proc> {
    let logs = run_dir.join("logs");
    std::fs::create_dir_all(&logs)?;
    let log = logs.join(format!("{name}.log"));
    let out = File::options().create(true).append(true).open(&log)?;
    let err = out.try_clone()?;
    let parent = std::process::id() as libc::pid_t;
    let mut cmd = Command::new(program);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(out))
        .stderr(Stdio::from(err))
        .env("SWARM_PROCESS", name);
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if libc::setpgid(0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGTERM as libc::c_ulong,
                0,
                0,
                0,
            ) != 0
            {
                return Err(std::io::Error::last_os_error());
            }
            // The supervisor may have died before the signal was armed.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    let child = cmd.spawn().map_err(|e| {
        std::io::Error::new(e.kind(), format!("starting {}: {e}", program.display()))
    })?;
    Ok(Proc {
        name: name.to_string(),
        child,
        log,
        exit: None,
        started: Instant::now(),
    })
}

impl Proc {
    /// Checks without blocking whether the process ended; returns true the first time it has.
    pub fn reap(&mut self) -> bool {
        if self.exit.is_some() {
            return false;
        }
        match self.child.try_wait() {
            Ok(Some(status)) => {
                self.exit = Some(status);
                true
            }
            _ => false,
        }
    }

    /// Sends `sig` to the process's group (the process and anything it started).
    pub fn signal(&self, sig: i32) {
        if self.exit.is_none() {
            // SAFETY: plain kill(2); the group id is the child's pid (setpgid(0, 0)).
            unsafe {
                libc::kill(-(self.child.id() as libc::pid_t), sig);
            }
        }
    }

    /// The last `lines` lines of the process's log.
    pub fn log_tail(&self, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }
}

/// SIGTERM to every live process, then SIGKILL to the groups still alive after `grace`;
/// reaps all of them, so that no zombie is left.
pub fn stop_all(procs: &mut [Proc], grace: Duration) {
    for p in procs.iter_mut() {
        p.reap();
        p.signal(libc::SIGTERM);
    }
    let deadline = Instant::now() + grace;
    while Instant::now() < deadline {
        procs.iter_mut().for_each(|p| {
            p.reap();
        });
        if procs.iter().all(|p| p.exit.is_some()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    for p in procs.iter_mut() {
        p.signal(libc::SIGKILL);
        if p.exit.is_none() {
            if let Ok(status) = p.child.wait() {
                p.exit = Some(status);
            }
        }
    }
}

/// The run's processes; dropping it (also on a panic) stops and reaps every one.
#[derive(Default)]
pub struct Swarm {
    pub procs: Vec<Proc>,
}

impl Drop for Swarm {
    fn drop(&mut self) {
        stop_all(&mut self.procs, Duration::from_secs(2));
    }
}
