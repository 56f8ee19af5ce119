//! The floor: one 64-byte line in a shared mapping (a memfd inherited by the echo).
//!
//! Word 0 of the line is the turn: `2*seq` is request `seq`, `2*seq + 1` its answer,
//! 0 is "stop", 1 the initial "nothing asked yet". Words 1..8 are the rest of a 64 B
//! message, so a 64 B round trip moves one line back and forth and nothing else. A
//! larger payload's remaining bytes lie in a region per direction, written in place
//! by the sender before it hands over the turn (what a zero-copy producer must do
//! anyway); the receiver reads the turn only, as every receiver reads at least the
//! sequence number. Busy: spin on the turn. Blocking: futex wait and wake on it.

use crate::case::{echo_args, finish_all, spawn_ready, word, Case, EchoArgs, Measure, Wait};
use crate::env::Env;
use crate::sys::{futex_wait, futex_wake, say_ready, Patience, WAIT_SLICE};
use anyhow::{anyhow, bail, Result};
use std::sync::atomic::{AtomicU64, Ordering};

const PAGE: usize = 4096;
const LINE_WORDS: usize = 8;

/// The shared mapping: line at 0, request region at one page, answer region after it.
struct Shared {
    base: *mut u8,
    len: usize,
    /// Bytes of the payload beyond the line.
    rest: usize,
}

fn rest_len(payload: usize) -> usize {
    payload.saturating_sub(LINE_WORDS * 8)
}

fn region_len(payload: usize) -> usize {
    rest_len(payload).div_ceil(PAGE) * PAGE
}

fn map_len(payload: usize) -> usize {
    PAGE + 2 * region_len(payload)
}

impl Shared {
    fn map(fd: i32, payload: usize) -> Result<Shared> {
        let len = map_len(payload);
        // SAFETY: mapping a memfd of at least `len` bytes, shared, read-write.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                fd,
                0,
            )
        };
        if base == libc::MAP_FAILED {
            bail!("mmap: {}", std::io::Error::last_os_error());
        }
        Ok(Shared {
            base: base.cast(),
            len,
            rest: rest_len(payload),
        })
    }

    fn line(&self) -> &[AtomicU64; LINE_WORDS] {
        // SAFETY: the mapping is page-aligned, at least one page, and only ever
        // accessed atomically through this view.
        unsafe { &*(self.base as *const [AtomicU64; LINE_WORDS]) }
    }

    /// Writes message `seq` for direction `dir` (0 request, 1 answer) and hands over
    /// the turn `turn`.
    #[inline]
    fn put(&self, dir: usize, seq: u64, turn: u64) {
        let line = self.line();
        for (i, w) in line.iter().enumerate().skip(1) {
            w.store(word(i, seq), Ordering::Relaxed);
        }
        if self.rest > 0 {
            let words = self.rest / 8;
            // SAFETY: the region of `dir` lies within the mapping; the peer does not
            // touch it until it sees the turn (release below, acquire there).
            let region = unsafe {
                std::slice::from_raw_parts_mut(
                    self.base.add(PAGE + dir * region_len(self.rest + 64)) as *mut u64,
                    words,
                )
            };
            for (i, w) in region.iter_mut().enumerate() {
                *w = word(i + LINE_WORDS, seq);
            }
        }
        line[0].store(turn, Ordering::Release);
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        // SAFETY: unmapping what `map` mapped.
        unsafe { libc::munmap(self.base.cast(), self.len) };
    }
}

/// Waits until the turn satisfies `done`; `p` gives up (initiator), else forever.
#[inline]
fn await_turn(
    turn: &AtomicU64,
    blocking: bool,
    mut p: Option<&mut Patience>,
    done: impl Fn(u64) -> bool,
) -> Result<u64> {
    let mut first = true;
    loop {
        let v = turn.load(Ordering::Acquire);
        if done(v) {
            return Ok(v);
        }
        if blocking {
            if let (false, Some(p)) = (first, p.as_deref_mut()) {
                p.check()?;
            }
            first = false;
            futex_wait(turn, v as u32, WAIT_SLICE);
        } else if let Some(p) = p.as_deref_mut() {
            p.spin()?;
        } else {
            std::hint::spin_loop();
        }
    }
}

/// The initiator of a cache-line case.
pub fn line_initiate(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()> {
    // Not close-on-exec: the echo inherits it under the same number.
    // SAFETY: memfd_create with a valid name and no flags.
    let fd = unsafe { libc::memfd_create(c"ipc-bench-line".as_ptr(), 0) };
    if fd < 0 {
        bail!("memfd_create: {}", std::io::Error::last_os_error());
    }
    let fd = FdGuard(fd);
    // SAFETY: ftruncate on the memfd we own.
    if unsafe { libc::ftruncate(fd.0, map_len(case.payload) as libc::off_t) } != 0 {
        bail!("ftruncate: {}", std::io::Error::last_os_error());
    }
    let sh = Shared::map(fd.0, case.payload)?;
    sh.line()[0].store(1, Ordering::Release);
    let mut a = echo_args(case, key, 0, env.echo_cpu(case));
    a.extend(["--fd".into(), fd.0.to_string()]);
    let kids = spawn_ready(1, |_| a.clone())?;
    drop(fd);
    let blocking = case.wait == Wait::Blocking;
    let turn = &sh.line()[0];
    m.run(|seq| {
        sh.put(0, seq, 2 * seq);
        if blocking {
            futex_wake(turn);
        }
        let mut p = Patience::new();
        await_turn(turn, blocking, Some(&mut p), |v| v == 2 * seq + 1)?;
        Ok(())
    })?;
    sh.put(0, 0, 0);
    futex_wake(turn);
    finish_all(kids)
}

struct FdGuard(i32);

impl Drop for FdGuard {
    fn drop(&mut self) {
        // SAFETY: closing a descriptor we own, once.
        unsafe { libc::close(self.0) };
    }
}

/// The echo of a cache-line case.
pub fn line_echo(a: &EchoArgs) -> Result<()> {
    let fd = a.fd.ok_or_else(|| anyhow!("--fd missing"))?;
    let sh = Shared::map(fd, a.payload)?;
    let blocking = a.blocking();
    let turn = &sh.line()[0];
    say_ready("")?;
    loop {
        // A request is even; 1 (initial) and odd answers are ours to wait on.
        let v = await_turn(turn, blocking, None, |v| v & 1 == 0)?;
        if v == 0 {
            return Ok(());
        }
        let seq = v / 2;
        sh.put(1, seq, 2 * seq + 1);
        if blocking {
            futex_wake(turn);
        }
    }
}
