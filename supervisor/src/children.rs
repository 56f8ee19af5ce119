//! Starting, watching and signalling the run's processes.
//!
//! Each child gets its own process group (so that a terminal's Ctrl-C reaches the
//! supervisor alone, which then stops the swarm in order), a parent-death signal set
//! from the thread that spawns it (the supervisor's main thread, which lives as long
//! as the supervisor: the signal fires when the *thread* that forked dies) plus a
//! parent check (the supervisor may have died before the signal was armed), and its
//! stdout and stderr on one pipe that the supervisor timestamps into its log.
//!
//! Deaths are seen through pidfds: a pidfd polls readable the moment its process
//! ends, for a child and also for a process someone else started (an agent typed in
//! a terminal), so the supervisor's `poll(2)` wakes at once, whoever killed it.

use std::fs::File;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// A pidfd: readable once its process has ended.
pub struct PidFd(OwnedFd);

impl PidFd {
    /// The pidfd of `pid`, which need not be a child; `None` if it is already gone.
    pub fn open(pid: u32) -> std::io::Result<PidFd> {
        // SAFETY: pidfd_open(2) returns a new descriptor or -1.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: the descriptor is fresh and ours.
        Ok(PidFd(unsafe { OwnedFd::from_raw_fd(fd as RawFd) }))
    }

    /// The descriptor to poll.
    pub fn raw(&self) -> RawFd {
        self.0.as_raw_fd()
    }

    /// Sends `sig` to the process, race-free against pid reuse.
    pub fn signal(&self, sig: i32) -> std::io::Result<()> {
        // SAFETY: pidfd_send_signal(2) on our own pidfd.
        let r = unsafe {
            libc::syscall(
                libc::SYS_pidfd_send_signal,
                self.raw(),
                sig,
                std::ptr::null::<libc::siginfo_t>(),
                0,
            )
        };
        if r < 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(())
    }

    /// True once the process has ended (does not block).
    pub fn ended(&self) -> bool {
        let mut p = libc::pollfd {
            fd: self.raw(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: poll(2) on one valid descriptor with no timeout.
        unsafe { libc::poll(&mut p, 1, 0) > 0 }
    }
}

/// Human text for an exit status: `exited 0`, `killed by SIGKILL`.
pub fn describe(status: &std::process::ExitStatus) -> String {
    if let Some(code) = status.code() {
        format!("exited {code}")
    } else if let Some(sig) = status.signal() {
        format!("killed by {}", signal_name(sig))
    } else {
        "ended".to_string()
    }
}

const SIGNALS: &[(i32, &str)] = &[
    (libc::SIGHUP, "SIGHUP"),
    (libc::SIGINT, "SIGINT"),
    (libc::SIGQUIT, "SIGQUIT"),
    (libc::SIGILL, "SIGILL"),
    (libc::SIGABRT, "SIGABRT"),
    (libc::SIGBUS, "SIGBUS"),
    (libc::SIGFPE, "SIGFPE"),
    (libc::SIGKILL, "SIGKILL"),
    (libc::SIGUSR1, "SIGUSR1"),
    (libc::SIGSEGV, "SIGSEGV"),
    (libc::SIGUSR2, "SIGUSR2"),
    (libc::SIGPIPE, "SIGPIPE"),
    (libc::SIGALRM, "SIGALRM"),
    (libc::SIGTERM, "SIGTERM"),
    (libc::SIGCONT, "SIGCONT"),
    (libc::SIGSTOP, "SIGSTOP"),
];

/// `SIGKILL` for 9, and so on.
pub fn signal_name(sig: i32) -> String {
    SIGNALS
        .iter()
        .find(|(n, _)| *n == sig)
        .map(|(_, s)| s.to_string())
        .unwrap_or_else(|| format!("signal {sig}"))
}

/// `KILL`, `SIGKILL`, `kill` or `9`: the signal's number.
pub fn parse_signal(text: &str) -> Result<i32, String> {
    if let Ok(n) = text.parse::<i32>() {
        if (1..=64).contains(&n) {
            return Ok(n);
        }
        return Err(format!("signal number {n} is out of range 1..=64"));
    }
    let upper = text.to_ascii_uppercase();
    let name = if upper.starts_with("SIG") {
        upper
    } else {
        format!("SIG{upper}")
    };
    SIGNALS
        .iter()
        .find(|(_, s)| *s == name)
        .map(|(n, _)| *n)
        .ok_or_else(|| {
            let known: Vec<&str> = SIGNALS.iter().map(|(_, s)| &s[3..]).collect();
            format!("unknown signal {text:?} (known: {})", known.join(", "))
        })
}

/// A started child: the process, its pidfd and the read end of its output pipe.
pub struct Spawned {
    pub child: Child,
    pub pidfd: PidFd,
    pub output: File,
}

/// Starts `program args...` as the process `name`; its stdout and stderr share one
/// non-blocking pipe whose read end is returned.
pub fn spawn(name: &str, program: &Path, args: &[std::ffi::OsString]) -> std::io::Result<Spawned> {
    let (read, write) = pipe()?;
    let write_err = write.try_clone()?;
    let mut cmd = Command::new(program);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(write))
        .stderr(Stdio::from(write_err))
        .env("SWARM_PROCESS", name);
    own_group_and_parent(&mut cmd);
    let child = cmd.spawn().map_err(|e| {
        std::io::Error::new(e.kind(), format!("starting {}: {e}", program.display()))
    })?;
    // `cmd` still holds the pipe's write ends: drop them, or the read end never sees EOF.
    drop(cmd);
    let pidfd = PidFd::open(child.id())?;
    Ok(Spawned {
        child,
        pidfd,
        output: read,
    })
}

/// What every child of a supervisor (a swarm's process, a batch's run) is started
/// with: its own process group, so that a terminal's Ctrl-C reaches the parent alone,
/// which then stops its children in order; SIGTERM and SIGINT blocked until the
/// child installs its handler (`swarm::channel::handle_termination_signals`), so that
/// one asked to stop while it starts leaves cleanly instead of dying of the default
/// action (the mask survives exec); and SIGTERM when the parent dies.
pub fn own_group_and_parent(cmd: &mut Command) {
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if libc::setpgid(0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let mut set: libc::sigset_t = std::mem::zeroed();
            libc::sigemptyset(&mut set);
            libc::sigaddset(&mut set, libc::SIGTERM);
            libc::sigaddset(&mut set, libc::SIGINT);
            if libc::sigprocmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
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
            // The parent may have died before the signal was armed.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// A pipe whose read end is non-blocking and neither end leaks into other children.
pub(crate) fn pipe() -> std::io::Result<(File, File)> {
    let mut fds = [0 as RawFd; 2];
    // SAFETY: pipe2(2) fills two fresh descriptors.
    if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: both descriptors are fresh and ours.
    let (r, w) = unsafe { (File::from_raw_fd(fds[0]), File::from_raw_fd(fds[1])) };
    // SAFETY: fcntl(2) on a descriptor we own.
    unsafe {
        let flags = libc::fcntl(r.as_raw_fd(), libc::F_GETFL);
        libc::fcntl(r.as_raw_fd(), libc::F_SETFL, flags | libc::O_NONBLOCK);
    }
    Ok((r, w))
}

/// Whether `pid` is stopped (SIGSTOP, Ctrl-Z's SIGTSTP, a debugger's stop): `T` or
/// `t` in `/proc/PID/stat`.
pub fn is_paused(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            // The command name may hold spaces and parentheses: the state follows the last ')'.
            let rest = &s[s.rfind(')')? + 1..];
            rest.split_whitespace()
                .next()
                .map(|st| st == "T" || st == "t")
        })
        .unwrap_or(false)
}

/// Sends `sig` to the process group `pgid` (a child and whatever it started).
pub fn signal_group(pgid: u32, sig: i32) {
    // SAFETY: plain kill(2) on a process group.
    unsafe {
        libc::kill(-(pgid as libc::pid_t), sig);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_read_by_name_or_number() {
        assert_eq!(parse_signal("KILL"), Ok(libc::SIGKILL));
        assert_eq!(parse_signal("sigterm"), Ok(libc::SIGTERM));
        assert_eq!(parse_signal("9"), Ok(9));
        assert!(parse_signal("0").is_err());
        assert!(parse_signal("KIL").unwrap_err().contains("known: HUP"));
        assert_eq!(signal_name(libc::SIGSEGV), "SIGSEGV");
    }

    #[test]
    fn a_pidfd_turns_readable_when_its_process_ends() {
        let mut s = spawn("t", Path::new("/bin/sh"), &["-c".into(), "exit 3".into()]).unwrap();
        let status = s.child.wait().unwrap();
        assert_eq!(status.code(), Some(3));
        assert!(s.pidfd.ended());
        let mut live = spawn("t", Path::new("/bin/sleep"), &["5".into()]).unwrap();
        assert!(!live.pidfd.ended());
        live.pidfd.signal(libc::SIGKILL).unwrap();
        let status = live.child.wait().unwrap();
        assert_eq!(describe(&status), "killed by SIGKILL");
        assert!(live.pidfd.ended());
    }

    #[test]
    fn a_stopped_process_is_seen_paused_until_it_is_continued() {
        let mut s = spawn("t", Path::new("/bin/sleep"), &["30".into()]).unwrap();
        let pid = s.child.id();
        assert!(!is_paused(pid));
        s.pidfd.signal(libc::SIGSTOP).unwrap();
        // The stop takes effect when the kernel next schedules the process: bounded wait.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        while !is_paused(pid) {
            assert!(std::time::Instant::now() < deadline, "never seen stopped");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        s.pidfd.signal(libc::SIGCONT).unwrap();
        while is_paused(pid) {
            assert!(std::time::Instant::now() < deadline, "never seen continued");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        s.pidfd.signal(libc::SIGKILL).unwrap();
        s.child.wait().unwrap();
        assert!(!is_paused(pid), "a reaped process is not paused");
    }
}
