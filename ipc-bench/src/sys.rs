//! The operating-system side: CPU pinning, the stop flag fed by a signal thread,
//! child processes that die with the bench, futexes, patience while waiting.

use anyhow::{anyhow, bail, Context, Result};
use std::io::Read;
use std::os::fd::AsRawFd;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Set by the signal thread on SIGINT, SIGTERM or SIGHUP.
static STOP: AtomicBool = AtomicBool::new(false);

/// True once the user asked the bench to stop.
pub fn stopping() -> bool {
    STOP.load(Ordering::Relaxed)
}

fn term_signals() -> libc::sigset_t {
    // SAFETY: sigemptyset/sigaddset initialise and fill a set we own.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::sigaddset(&mut set, libc::SIGHUP);
        set
    }
}

/// Blocks the termination signals in every thread (call first in `main`, before any
/// thread or iceoryx2 node exists) and takes them in one thread with `sigwait`, which
/// sets the stop flag: the measuring loops notice it, return an error and every guard
/// (children, shared memory, temp dir) cleans up on the way out. iceoryx2's own
/// handlers never run in this process, since the signals stay blocked.
pub fn take_termination_signals() -> Result<()> {
    let set = term_signals();
    // SAFETY: pthread_sigmask with a valid set, no old set wanted.
    let rc = unsafe { libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) };
    if rc != 0 {
        bail!("pthread_sigmask: {}", std::io::Error::from_raw_os_error(rc));
    }
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || loop {
            let mut sig = 0;
            // SAFETY: sigwait on a valid set with a valid out pointer.
            if unsafe { libc::sigwait(&set, &mut sig) } == 0 {
                STOP.store(true, Ordering::Relaxed);
            }
        })
        .context("spawning the signal thread")?;
    Ok(())
}

/// The CPUs this process may run on.
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: sched_getaffinity fills a cpu_set_t we own.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return vec![0];
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// Pins the calling thread (and what it later forks) to `cpu`.
pub fn pin_to(cpu: usize) -> Result<()> {
    // SAFETY: a zeroed cpu_set_t with one bit set, passed with its size.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc != 0 {
        bail!(
            "sched_setaffinity(cpu {cpu}): {}",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}

/// `CLOCK_MONOTONIC` in nanoseconds.
#[inline]
pub fn now_ns() -> u64 {
    swarm::time::monotonic_ns()
}

/// How long the initiator waits for one answer before it gives up on the case.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(5);
/// The longest a blocking wait sleeps before it looks at the stop flag.
pub const WAIT_SLICE: Duration = Duration::from_millis(100);

/// Gives up a wait that lasts too long or that the user interrupted. The clock is
/// only read after the first thousand spins, so a fast reply costs a counter.
pub struct Patience {
    spins: u32,
    until: Option<Instant>,
    timeout: Duration,
}

impl Patience {
    /// Patience of [`REPLY_TIMEOUT`].
    #[inline]
    pub fn new() -> Self {
        Self::with(REPLY_TIMEOUT)
    }

    /// Patience of `timeout`.
    #[inline]
    pub fn with(timeout: Duration) -> Self {
        Patience {
            spins: 0,
            until: None,
            timeout,
        }
    }

    /// One turn of a busy wait.
    #[inline]
    pub fn spin(&mut self) -> Result<()> {
        std::hint::spin_loop();
        self.spins = self.spins.wrapping_add(1);
        if self.spins & 1023 == 0 {
            self.check()?;
        }
        Ok(())
    }

    /// After a blocking wait came back without the answer.
    pub fn check(&mut self) -> Result<()> {
        if stopping() {
            bail!(Interrupted);
        }
        let now = Instant::now();
        match self.until {
            None => self.until = Some(now + self.timeout),
            Some(u) if now > u => bail!("no answer within {:?}", self.timeout),
            Some(_) => {}
        }
        Ok(())
    }
}

impl Default for Patience {
    fn default() -> Self {
        Self::new()
    }
}

/// The user interrupted the bench.
#[derive(Debug)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted")
    }
}

impl std::error::Error for Interrupted {}

/// A child process that is killed and reaped when dropped, whatever happened.
pub struct Kid {
    child: Child,
}

impl Kid {
    /// Starts this binary again as `args`, in its own process group (a Ctrl-C in the
    /// terminal reaches only the bench, which then ends its children), with
    /// `PR_SET_PDEATHSIG` SIGKILL (a bench killed outright takes its children along)
    /// and the termination signals unblocked again.
    pub fn spawn(args: &[String]) -> Result<Kid> {
        let parent = std::process::id() as libc::pid_t;
        let mut cmd = Command::new("/proc/self/exe");
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .process_group(0);
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The parent may have died before the prctl: then nobody would kill us.
                if libc::getppid() != parent {
                    return Err(std::io::Error::other("parent gone"));
                }
                let set = term_signals();
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
                Ok(())
            });
        }
        let child = cmd.spawn().context("starting a child of the bench")?;
        Ok(Kid { child })
    }

    /// Waits for the child's one line on stdout (`ready ...`) and returns the rest.
    pub fn ready(&mut self, timeout: Duration) -> Result<String> {
        let out = self
            .child
            .stdout
            .as_mut()
            .ok_or_else(|| anyhow!("child has no stdout"))?;
        let deadline = Instant::now() + timeout;
        let mut line = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                bail!("child not ready within {timeout:?}");
            }
            if stopping() {
                bail!(Interrupted);
            }
            let mut pfd = libc::pollfd {
                fd: out.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            };
            let ms = left.as_millis().min(100) as i32;
            // SAFETY: one valid pollfd.
            let n = unsafe { libc::poll(&mut pfd, 1, ms) };
            if n <= 0 {
                continue;
            }
            let mut b = [0u8; 1];
            match out.read(&mut b)? {
                0 => {
                    let status = self.child.wait()?;
                    bail!("child ended before it was ready ({status})");
                }
                _ if b[0] == b'\n' => break,
                _ => line.push(b[0]),
            }
        }
        let line = String::from_utf8_lossy(&line).into_owned();
        line.strip_prefix("ready")
            .map(|s| s.trim().to_string())
            .ok_or_else(|| anyhow!("child said {line:?}, not ready"))
    }

    /// Waits up to `grace` for the child to end by itself (it was told to stop),
    /// then kills it. Reports a failure exit.
    pub fn finish(mut self, grace: Duration) -> Result<()> {
        let deadline = Instant::now() + grace;
        loop {
            if let Some(status) = self.child.try_wait()? {
                if !status.success() {
                    bail!("child ended with {status}");
                }
                return Ok(());
            }
            if Instant::now() > deadline {
                bail!("child did not stop within {grace:?}; killed");
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

impl Drop for Kid {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// Tells the parent this side is ready, with `info` (e.g. a port number).
pub fn say_ready(info: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready {info}")?;
    out.flush()?;
    Ok(())
}

/// `FUTEX_WAIT` on the low 32 bits of `word` while they equal `val`, at most `timeout`.
/// Shared (not private) futex: the word lives in a mapping of two processes.
pub fn futex_wait(word: &std::sync::atomic::AtomicU64, val: u32, timeout: Duration) {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: the address is a valid, aligned u32 (low half of an aligned u64, little endian).
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr() as *const u32,
            libc::FUTEX_WAIT,
            val,
            &ts as *const libc::timespec,
            std::ptr::null::<u32>(),
            0u32,
        );
    }
}

/// `FUTEX_WAKE` one waiter on `word`.
pub fn futex_wake(word: &std::sync::atomic::AtomicU64) {
    // SAFETY: as in futex_wait.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr() as *const u32,
            libc::FUTEX_WAKE,
            1u32,
            std::ptr::null::<libc::timespec>(),
            std::ptr::null::<u32>(),
            0u32,
        );
    }
}

/// Sets SO_SNDBUF and SO_RCVBUF of `fd` as high as this user may (the `*mem_max`
/// sysctls; with CAP_NET_ADMIN the FORCE variants go beyond). Returns the effective
/// (kernel-doubled) send and receive buffer sizes.
pub fn raise_socket_buffers(fd: i32, want: usize) -> (usize, usize) {
    let set = |opt: i32, force: i32| {
        let v = want as libc::c_int;
        // SAFETY: setsockopt with an int option on a socket we own.
        unsafe {
            let p = &v as *const libc::c_int as *const libc::c_void;
            let len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
            if libc::setsockopt(fd, libc::SOL_SOCKET, force, p, len) != 0 {
                libc::setsockopt(fd, libc::SOL_SOCKET, opt, p, len);
            }
        }
    };
    set(libc::SO_SNDBUF, libc::SO_SNDBUFFORCE);
    set(libc::SO_RCVBUF, libc::SO_RCVBUFFORCE);
    let get = |opt: i32| {
        let mut v: libc::c_int = 0;
        let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
        // SAFETY: getsockopt into an int we own.
        unsafe {
            libc::getsockopt(
                fd,
                libc::SOL_SOCKET,
                opt,
                &mut v as *mut libc::c_int as *mut libc::c_void,
                &mut len,
            );
        }
        v.max(0) as usize
    };
    (get(libc::SO_SNDBUF), get(libc::SO_RCVBUF))
}
