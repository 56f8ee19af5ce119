//! Unix datagram and UDP (127.0.0.1) sockets, both sides. A message larger than one
//! datagram may be is split into datagrams of `chunk` bytes (the receiver gathers
//! them in order: loopback and Unix sockets keep order; a lost datagram ends the case
//! with "no answer"). Busy waiting is a non-blocking `recv` in a loop; blocking is a
//! blocking `recv` (with a timeout, to notice Ctrl-C).

use crate::case::{echo_args, finish_all, spawn_ready, word, Case, EchoArgs, Measure};
use crate::case::{Transport, Wait, STOP_SEQ};
use crate::env::Env;
use crate::sys::{raise_socket_buffers, say_ready, Patience, WAIT_SLICE};
use anyhow::{anyhow, bail, Context, Result};
use std::io::{self, ErrorKind};
use std::net::UdpSocket;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixDatagram;

/// Socket buffer size asked for (SO_SNDBUF, SO_RCVBUF); the kernel doubles it.
pub const SOCK_BUF: usize = 4 << 20;
/// The largest UDP payload over IPv4.
pub const UDP_MAX: usize = 65507;

trait Dgram: AsRawFd {
    fn send_one(&self, b: &[u8]) -> io::Result<usize>;
    fn recv_one(&self, b: &mut [u8]) -> io::Result<usize>;
    fn nonblocking(&self, on: bool) -> io::Result<()>;
    fn read_timeout(&self, d: Option<std::time::Duration>) -> io::Result<()>;
}

/// Both socket types have the same inherent methods; the trait names them once.
macro_rules! dgram {
    ($($t:ty),*) => {$(
        impl Dgram for $t {
            fn send_one(&self, b: &[u8]) -> io::Result<usize> {
                self.send(b)
            }
            fn recv_one(&self, b: &mut [u8]) -> io::Result<usize> {
                self.recv(b)
            }
            fn nonblocking(&self, on: bool) -> io::Result<()> {
                self.set_nonblocking(on)
            }
            fn read_timeout(&self, d: Option<std::time::Duration>) -> io::Result<()> {
                self.set_read_timeout(d)
            }
        }
    )*};
}

dgram!(UnixDatagram, UdpSocket);

fn again(e: &io::Error) -> bool {
    matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut)
}

fn bytes(b: &[u64]) -> &[u8] {
    // SAFETY: u64 has no padding; the byte view covers exactly the same memory.
    unsafe { std::slice::from_raw_parts(b.as_ptr().cast(), std::mem::size_of_val(b)) }
}

fn bytes_mut(b: &mut [u64]) -> &mut [u8] {
    // SAFETY: as in `bytes`; every byte pattern is a valid u64.
    unsafe { std::slice::from_raw_parts_mut(b.as_mut_ptr().cast(), std::mem::size_of_val(b)) }
}

/// Socket state of one side: the socket, its mode and a send and a receive buffer.
struct Side<S: Dgram> {
    sock: S,
    busy: bool,
    chunk: usize,
    tx: Vec<u64>,
    rx: Vec<u64>,
}

impl<S: Dgram> Side<S> {
    fn new(sock: S, wait: Wait, payload: usize, chunk: usize, buf: usize) -> Result<Self> {
        raise_socket_buffers(sock.as_raw_fd(), buf);
        let busy = wait == Wait::Busy;
        sock.nonblocking(busy)?;
        if !busy {
            sock.read_timeout(Some(WAIT_SLICE))?;
        }
        Ok(Side {
            sock,
            busy,
            chunk,
            tx: vec![0; payload / 8],
            rx: vec![0; payload / 8],
        })
    }

    /// Makes message `seq` in the send buffer and sends it (the kernel copies it).
    fn send(&mut self, seq: u64, p: &mut Patience) -> Result<()> {
        for (i, w) in self.tx.iter_mut().enumerate() {
            *w = word(i, seq);
        }
        let b = bytes(&self.tx);
        for part in b.chunks(self.chunk) {
            loop {
                match self.sock.send_one(part) {
                    Ok(n) if n == part.len() => break,
                    Ok(n) => bail!("short datagram: {n} of {} B", part.len()),
                    Err(e) if again(&e) => p.spin()?,
                    Err(e) => return Err(e).context("send"),
                }
            }
        }
        Ok(())
    }

    /// Receives a whole message (the kernel copies it out); returns its sequence
    /// number. `p` gives up (the initiator); without it this waits forever (the echo).
    fn recv(&mut self, mut p: Option<&mut Patience>) -> Result<u64> {
        let chunk = self.chunk;
        let busy = self.busy;
        let b = bytes_mut(&mut self.rx);
        let len = b.len();
        let mut off = 0;
        while off < len {
            let end = (off + chunk).min(len);
            match self.sock.recv_one(&mut b[off..end]) {
                Ok(n) if n == end - off => off = end,
                Ok(n) => bail!("datagram of {n} B, expected {} B", end - off),
                Err(e) if again(&e) => match p.as_deref_mut() {
                    Some(p) if busy => p.spin()?,
                    Some(p) => p.check()?,
                    None if busy => std::hint::spin_loop(),
                    None => {}
                },
                Err(e) => return Err(e).context("recv"),
            }
        }
        Ok(self.rx[0])
    }
}

fn round_trips<S: Dgram>(side: &mut Side<S>, m: &mut Measure) -> Result<()> {
    m.run(|seq| {
        let mut p = Patience::new();
        side.send(seq, &mut p)?;
        loop {
            if side.recv(Some(&mut p))? == seq {
                return Ok(());
            }
        }
    })?;
    side.send(STOP_SEQ, &mut Patience::new())
}

fn echo_loop<S: Dgram>(side: &mut Side<S>) -> Result<()> {
    let mut p = Patience::with(std::time::Duration::from_secs(86_400));
    loop {
        let seq = side.recv(None)?;
        if seq == STOP_SEQ {
            return Ok(());
        }
        side.send(seq, &mut p)?;
    }
}

/// Datagram size for `transport`.
fn chunk_of(env: &Env, t: Transport) -> usize {
    match t {
        Transport::Udp => UDP_MAX,
        _ => env.unix_chunk,
    }
}

fn sock_args(env: &Env, case: &Case, key: &str, chunk: usize) -> Vec<String> {
    let mut a = echo_args(case, key, 0, env.echo_cpu(case));
    a.extend([
        "--chunk".into(),
        chunk.to_string(),
        "--sock-buf".into(),
        env.sock_buf.to_string(),
    ]);
    a
}

/// The initiator of a Unix datagram case.
pub fn unix_initiate(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()> {
    let mine = env.tmp.join(format!("{key}-a.sock"));
    let theirs = env.tmp.join(format!("{key}-b.sock"));
    let sock = UnixDatagram::bind(&mine).with_context(|| format!("{}", mine.display()))?;
    let chunk = chunk_of(env, Transport::Unix);
    let mut a = sock_args(env, case, key, chunk);
    a.extend([
        "--bind".into(),
        theirs.display().to_string(),
        "--peer".into(),
        mine.display().to_string(),
    ]);
    let kids = spawn_ready(1, |_| a.clone())?;
    sock.connect(&theirs)?;
    let mut side = Side::new(sock, case.wait, case.payload, chunk, env.sock_buf)?;
    round_trips(&mut side, m)?;
    let r = finish_all(kids);
    let _ = std::fs::remove_file(&mine);
    let _ = std::fs::remove_file(&theirs);
    r
}

/// The initiator of a UDP case.
pub fn udp_initiate(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()> {
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    let port = sock.local_addr()?.port();
    let chunk = chunk_of(env, Transport::Udp);
    let mut a = sock_args(env, case, key, chunk);
    a.extend(["--peer".into(), port.to_string()]);
    let kids = spawn_ready(1, |_| a.clone())?;
    let theirs: u16 = kids[0].1.trim().parse().context("echo's port")?;
    sock.connect(("127.0.0.1", theirs))?;
    let mut side = Side::new(sock, case.wait, case.payload, chunk, env.sock_buf)?;
    round_trips(&mut side, m)?;
    finish_all(kids)
}

/// The echo of a Unix datagram case.
pub fn unix_echo(a: &EchoArgs) -> Result<()> {
    let bind = a.bind.as_ref().ok_or_else(|| anyhow!("--bind missing"))?;
    let peer = a.peer.as_ref().ok_or_else(|| anyhow!("--peer missing"))?;
    let sock = UnixDatagram::bind(bind).with_context(|| bind.clone())?;
    sock.connect(peer).with_context(|| peer.clone())?;
    let mut side = Side::new(sock, a.wait, a.payload, a.chunk, a.sock_buf)?;
    say_ready("")?;
    echo_loop(&mut side)
}

/// The echo of a UDP case.
pub fn udp_echo(a: &EchoArgs) -> Result<()> {
    let peer: u16 = a
        .peer
        .as_ref()
        .ok_or_else(|| anyhow!("--peer missing"))?
        .parse()?;
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    sock.connect(("127.0.0.1", peer))?;
    let port = sock.local_addr()?.port();
    let mut side = Side::new(sock, a.wait, a.payload, a.chunk, a.sock_buf)?;
    say_ready(&port.to_string())?;
    echo_loop(&mut side)
}

/// What the socket buffers became and the largest Unix datagram that passes (tried
/// from 1 MiB down by halves): (send buffer, receive buffer, datagram bytes).
pub fn probe_unix() -> Result<(usize, usize, usize)> {
    let (a, b) = UnixDatagram::pair()?;
    let (snd, _) = raise_socket_buffers(a.as_raw_fd(), SOCK_BUF);
    let (_, rcv) = raise_socket_buffers(b.as_raw_fd(), SOCK_BUF);
    a.set_nonblocking(true)?;
    let mut size = 1 << 20;
    let buf = vec![0u8; size];
    let mut back = vec![0u8; size];
    while size >= 4096 {
        match a.send(&buf[..size]) {
            Ok(_) => {
                b.recv(&mut back)?;
                return Ok((snd, rcv, size));
            }
            Err(_) => size /= 2,
        }
    }
    bail!("no Unix datagram of 4 KiB passes")
}

/// The effective UDP buffers after raising them.
pub fn probe_udp() -> Result<(usize, usize)> {
    let s = UdpSocket::bind("127.0.0.1:0")?;
    Ok(raise_socket_buffers(s.as_raw_fd(), SOCK_BUF))
}
