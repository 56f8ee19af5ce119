//! The two iceoryx2 transports, both sides each: the swarm's channel layer
//! (`swarm::channel`, exactly as the processes use it) and bare iceoryx2 ports with
//! the same service settings.
//!
//! 64 B and 1 KiB are fixed-size messages (bare: `[u64; 8]`, `[u64; 128]`; the
//! channel layer: the swarm's 32-byte `Header` and the rest in words, as every
//! message of the swarm); 64 KiB and 1 MiB are slices of `u64` written in place, as
//! the world state and camera frames are (the channel layer's with a `Header` as
//! user header). Busy waiting uses the polled ports (no event service: nobody to notify);
//! blocking uses ports with an event service, a notifier per publisher and a
//! listener per subscriber attached to a WaitSet.

use crate::case::{echo_args, finish_all, message, spawn_ready, word, Case, EchoArgs, Measure};
use crate::case::{Wait, STOP_SEQ};
use crate::env::{bare_node, capacity, Env};
use crate::sys::{say_ready, Interrupted, Patience, WAIT_SLICE};
use anyhow::{anyhow, bail, Result};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::time::Duration;
use swarm::channel::{wait, Bus, Capacity, Ipc, Pub, SlicePub, SliceSub, Sub, Wake};
use swarm::msg::Header;

/// The channel layer's messages start with the swarm's [`Header`] (it stamps and
/// measures every one): 64 B and 1 KiB in all, the sequence number in `header.seq`
/// (word 0, as for the other transports), the rest of the payload after it.
pub trait Framed: swarm::channel::Message {
    /// A message carrying `seq`, every word written.
    fn with_seq(seq: u64) -> Self;
    /// Its sequence number.
    fn seq(&self) -> u64;
}

macro_rules! framed {
    ($name:ident, $words:expr, $type_name:expr) => {
        #[derive(Debug, Clone, Copy, ZeroCopySend)]
        #[type_name($type_name)]
        #[repr(C)]
        pub struct $name {
            header: Header,
            words: [u64; $words],
        }

        impl swarm::msg::Stamped for $name {
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }

        impl Framed for $name {
            #[inline(always)]
            fn with_seq(seq: u64) -> Self {
                $name {
                    header: Header::new(seq, 0, 0),
                    words: message::<$words>(seq),
                }
            }
            fn seq(&self) -> u64 {
                self.header.seq
            }
        }
    };
}

framed!(Framed64, 4, "ipcb::Framed64");
framed!(Framed1K, 124, "ipcb::Framed1K");

fn names(key: &str) -> (String, String) {
    (format!("ipcb/{key}/ping"), format!("ipcb/{key}/pong"))
}

fn e<E: Debug>(what: &str) -> impl FnOnce(E) -> anyhow::Error + '_ {
    move |err| anyhow!("{what}: {err:?}")
}

/// Starts the echoes of `case` for an iceoryx2 transport in `run_dir`.
fn spawn_echoes(
    env: &Env,
    case: &Case,
    key: &str,
    run_dir: &std::path::Path,
) -> Result<Vec<(crate::sys::Kid, String)>> {
    let cpu = env.echo_cpu(case);
    spawn_ready(case.subscribers, |i| {
        let mut a = echo_args(case, key, i, cpu);
        a.push("--run-dir".into());
        a.push(run_dir.display().to_string());
        a
    })
}

// ---------------------------------------------------------------- channel layer

/// The initiator of a channel-layer case.
pub fn channel_initiate(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()> {
    match case.payload {
        64 => channel_fixed::<Framed64>(env, case, key, m),
        1024 => channel_fixed::<Framed1K>(env, case, key, m),
        n => channel_slice(env, case, key, m, n / 8),
    }
}

/// Waits for `want` answers with sequence number `seq`; `take(seq)` counts those
/// queued now (draining events first, as `for_each` does).
fn await_answers(
    ws: &WaitSet<Ipc>,
    blocking: bool,
    want: usize,
    mut take: impl FnMut() -> Result<usize>,
) -> Result<()> {
    let mut p = Patience::new();
    let mut got = 0;
    let mut first = true;
    loop {
        got += take()?;
        if got >= want {
            return Ok(());
        }
        if blocking {
            if !first {
                p.check()?;
            }
            first = false;
            if wait(ws, WAIT_SLICE)? == Wake::Terminate {
                bail!(Interrupted);
            }
        } else {
            p.spin()?;
        }
    }
}

fn channel_fixed<M: Framed>(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()> {
    let blocking = case.wait == Wait::Blocking;
    let (ping, pong) = names(key);
    let bus = env.bus_for(case);
    let tx: Pub<M> = bus.publisher_with(&ping, blocking)?;
    let rx: Sub<M> = bus.subscriber_with(&pong, blocking)?;
    let ws = bus.waitset()?;
    let _guard = if blocking {
        Some(rx.attach(&ws)?)
    } else {
        None
    };
    let kids = spawn_echoes(env, case, key, &env.chan_dir)?;
    m.run(|seq| {
        tx.send(M::with_seq(seq))?;
        if blocking {
            await_answers(&ws, true, case.subscribers, || {
                let mut n = 0;
                rx.for_each_ref(|a| n += usize::from(a.seq() == seq))?;
                Ok(n)
            })
        } else {
            await_answers(&ws, false, case.subscribers, || {
                let mut n = 0;
                rx.for_each_ref(|a| n += usize::from(a.seq() == seq))?;
                Ok(n)
            })
        }
    })?;
    tx.send(M::with_seq(STOP_SEQ))?;
    finish_all(kids)
}

fn channel_slice(env: &Env, case: &Case, key: &str, m: &mut Measure, len: usize) -> Result<()> {
    let blocking = case.wait == Wait::Blocking;
    let (ping, pong) = names(key);
    let bus = env.bus_for(case);
    let tx: SlicePub<u64, Header> = bus.slice_publisher_with(&ping, len, blocking)?;
    let rx: SliceSub<u64, Header> = bus.slice_subscriber_with(&pong, blocking)?;
    let ws = bus.waitset()?;
    let _guard = if blocking {
        Some(rx.attach(&ws)?)
    } else {
        None
    };
    let kids = spawn_echoes(env, case, key, &env.chan_dir)?;
    m.run(|seq| {
        tx.send_with(Header::new(seq, 0, 0), len, |i| word(i, seq))?;
        await_answers(&ws, blocking, case.subscribers, || {
            let mut n = 0;
            rx.for_each(|_, a| n += usize::from(a[0] == seq))?;
            Ok(n)
        })
    })?;
    tx.send_with(Header::new(STOP_SEQ, 0, 0), len, |i| word(i, STOP_SEQ))?;
    finish_all(kids)
}

/// The echo of a channel-layer case.
pub fn channel_echo(a: &EchoArgs) -> Result<()> {
    let dir = a
        .run_dir
        .as_ref()
        .ok_or_else(|| anyhow!("--run-dir missing"))?;
    let run = swarm::run::RunSpec::load(dir)?;
    let bus = Bus::open(
        &run,
        &format!("echo-{}-{}", a.key, a.index),
        capacity(a.subscribers),
    )?;
    match a.payload {
        64 => channel_echo_fixed::<Framed64>(&bus, a),
        1024 => channel_echo_fixed::<Framed1K>(&bus, a),
        n => channel_echo_slice(&bus, a, n / 8),
    }
}

/// Waits (forever: the bench kills a stuck echo) until `take` yields a request.
fn next_request(
    ws: &WaitSet<Ipc>,
    blocking: bool,
    mut take: impl FnMut() -> Result<Option<u64>>,
) -> Result<u64> {
    loop {
        if let Some(s) = take()? {
            return Ok(s);
        }
        if blocking {
            if wait(ws, Duration::from_secs(1))? == Wake::Terminate {
                return Ok(STOP_SEQ);
            }
        } else {
            std::hint::spin_loop();
        }
    }
}

fn channel_echo_fixed<M: Framed>(bus: &Bus, a: &EchoArgs) -> Result<()> {
    let blocking = a.blocking();
    let (ping, pong) = names(&a.key);
    let rx: Sub<M> = bus.subscriber_with(&ping, blocking)?;
    let tx: Pub<M> = bus.publisher_with(&pong, blocking)?;
    let ws = bus.waitset()?;
    let _guard = if blocking {
        Some(rx.attach(&ws)?)
    } else {
        None
    };
    say_ready("")?;
    loop {
        let seq = if blocking {
            next_request(&ws, true, || {
                let mut s = None;
                rx.for_each_ref(|m| s = Some(m.seq()))?;
                Ok(s)
            })?
        } else {
            next_request(&ws, false, || {
                let mut s = None;
                rx.for_each_ref(|m| s = Some(m.seq()))?;
                Ok(s)
            })?
        };
        if seq == STOP_SEQ {
            return Ok(());
        }
        tx.send(M::with_seq(seq))?;
    }
}

fn channel_echo_slice(bus: &Bus, a: &EchoArgs, len: usize) -> Result<()> {
    let blocking = a.blocking();
    let (ping, pong) = names(&a.key);
    let rx: SliceSub<u64, Header> = bus.slice_subscriber_with(&ping, blocking)?;
    let tx: SlicePub<u64, Header> = bus.slice_publisher_with(&pong, len, blocking)?;
    let ws = bus.waitset()?;
    let _guard = if blocking {
        Some(rx.attach(&ws)?)
    } else {
        None
    };
    say_ready("")?;
    loop {
        let seq = next_request(&ws, blocking, || {
            let mut s = None;
            rx.for_each(|_, m| s = Some(m[0]))?;
            Ok(s)
        })?;
        if seq == STOP_SEQ {
            return Ok(());
        }
        tx.send_with(Header::new(seq, 0, 0), len, |i| word(i, seq))?;
    }
}

// ---------------------------------------------------------------- bare iceoryx2

type PubSubFactory<P> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, P, ()>;

fn service_name(ch: &str) -> Result<ServiceName> {
    ch.try_into().map_err(e("service name"))
}

/// The pub-sub service with the channel layer's settings (`Bus::sized`).
fn bare_fixed_service<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<Ipc>,
    ch: &str,
    c: Capacity,
) -> Result<PubSubFactory<T>> {
    node.service_builder(&service_name(ch)?)
        .publish_subscribe::<T>()
        .max_publishers(c.ports)
        .max_subscribers(c.ports)
        .max_nodes(c.nodes)
        .subscriber_max_buffer_size(c.buffer)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(e(ch))
}

/// A WaitSet that reports termination signals, as `Bus::waitset`.
fn bare_waitset() -> Result<WaitSet<Ipc>> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .map_err(e("waitset"))
}

fn bare_slice_service(node: &Node<Ipc>, ch: &str, c: Capacity) -> Result<PubSubFactory<[u64]>> {
    node.service_builder(&service_name(ch)?)
        .publish_subscribe::<[u64]>()
        .max_publishers(c.ports)
        .max_subscribers(c.ports)
        .max_nodes(c.nodes)
        .subscriber_max_buffer_size(c.buffer)
        .history_size(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(e(ch))
}

/// The event service with the channel layer's settings (`Bus::event_service`).
fn bare_event(
    node: &Node<Ipc>,
    ch: &str,
    c: Capacity,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>> {
    node.service_builder(&service_name(ch)?)
        .event()
        .event_id_max_value(1)
        .max_notifiers(c.ports)
        .max_listeners(c.ports)
        .max_nodes(c.nodes)
        .open_or_create()
        .map_err(e(ch))
}

fn bare_notifier(
    node: &Node<Ipc>,
    ch: &str,
    c: Capacity,
    on: bool,
) -> Result<Option<Notifier<Ipc>>> {
    if !on {
        return Ok(None);
    }
    Ok(Some(
        bare_event(node, ch, c)?
            .notifier_builder()
            .create()
            .map_err(e(ch))?,
    ))
}

fn bare_listener(
    node: &Node<Ipc>,
    ch: &str,
    c: Capacity,
    on: bool,
) -> Result<Option<Listener<Ipc>>> {
    if !on {
        return Ok(None);
    }
    Ok(Some(
        bare_event(node, ch, c)?
            .listener_builder()
            .create()
            .map_err(e(ch))?,
    ))
}

fn notify(n: &Option<Notifier<Ipc>>) -> Result<()> {
    if let Some(n) = n {
        n.notify().map_err(e("notify"))?;
    }
    Ok(())
}

fn drain(l: &Option<Listener<Ipc>>) {
    if let Some(l) = l {
        let _ = l.try_wait(|_| {});
    }
}

/// The initiator of a bare iceoryx2 case.
pub fn bare_initiate(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()> {
    match case.payload {
        64 => bare_fixed::<8>(env, case, key, m),
        1024 => bare_fixed::<128>(env, case, key, m),
        n => bare_slice(env, case, key, m, n / 8),
    }
}

fn bare_fixed<const N: usize>(env: &Env, case: &Case, key: &str, m: &mut Measure) -> Result<()>
where
    [u64; N]: Debug + ZeroCopySend + Copy,
{
    let blocking = case.wait == Wait::Blocking;
    let c = capacity(case.subscribers);
    let (ping, pong) = names(key);
    let node = &env.node;
    let tx = bare_fixed_service::<[u64; N]>(node, &ping, c)?
        .publisher_builder()
        .create()
        .map_err(e(&ping))?;
    let notifier = bare_notifier(node, &ping, c, blocking)?;
    let rx = bare_fixed_service::<[u64; N]>(node, &pong, c)?
        .subscriber_builder()
        .buffer_size(c.buffer)
        .history_request(1)
        .create()
        .map_err(e(&pong))?;
    let listener = bare_listener(node, &pong, c, blocking)?;
    let ws = bare_waitset()?;
    let _guard = match &listener {
        Some(l) => Some(ws.attach_notification(l).map_err(e("attach"))?),
        None => None,
    };
    let kids = spawn_echoes(env, case, key, &env.bare_dir)?;
    let send = |seq: u64| -> Result<()> {
        let s = tx.loan_uninit().map_err(e("loan"))?;
        s.write_payload(message::<N>(seq))
            .send()
            .map_err(e("send"))?;
        notify(&notifier)
    };
    m.run(|seq| {
        send(seq)?;
        await_answers(&ws, blocking, case.subscribers, || {
            drain(&listener);
            let mut n = 0;
            while let Some(s) = rx.receive().map_err(e("receive"))? {
                n += usize::from(s.payload()[0] == seq);
            }
            Ok(n)
        })
    })?;
    send(STOP_SEQ)?;
    finish_all(kids)
}

fn bare_slice(env: &Env, case: &Case, key: &str, m: &mut Measure, len: usize) -> Result<()> {
    let blocking = case.wait == Wait::Blocking;
    let c = capacity(case.subscribers);
    let (ping, pong) = names(key);
    let node = &env.node;
    let tx = bare_slice_service(node, &ping, c)?
        .publisher_builder()
        .initial_max_slice_len(len)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(e(&ping))?;
    let notifier = bare_notifier(node, &ping, c, blocking)?;
    let rx = bare_slice_service(node, &pong, c)?
        .subscriber_builder()
        .buffer_size(c.buffer)
        .history_request(1)
        .create()
        .map_err(e(&pong))?;
    let listener = bare_listener(node, &pong, c, blocking)?;
    let ws = bare_waitset()?;
    let _guard = match &listener {
        Some(l) => Some(ws.attach_notification(l).map_err(e("attach"))?),
        None => None,
    };
    let kids = spawn_echoes(env, case, key, &env.bare_dir)?;
    let send = |seq: u64| -> Result<()> {
        let s = tx.loan_slice_uninit(len).map_err(e("loan"))?;
        s.write_from_fn(|i| word(i, seq))
            .send()
            .map_err(e("send"))?;
        notify(&notifier)
    };
    m.run(|seq| {
        send(seq)?;
        await_answers(&ws, blocking, case.subscribers, || {
            drain(&listener);
            let mut n = 0;
            while let Some(s) = rx.receive().map_err(e("receive"))? {
                n += usize::from(s.payload()[0] == seq);
            }
            Ok(n)
        })
    })?;
    send(STOP_SEQ)?;
    finish_all(kids)
}

/// The echo of a bare iceoryx2 case.
pub fn bare_echo(a: &EchoArgs) -> Result<()> {
    let dir = a
        .run_dir
        .as_ref()
        .ok_or_else(|| anyhow!("--run-dir missing"))?;
    let run = swarm::run::RunSpec::load(dir)?;
    let node = bare_node(&run, &format!("echo-{}-{}", a.key, a.index))?;
    match a.payload {
        64 => bare_echo_fixed::<8>(&node, a),
        1024 => bare_echo_fixed::<128>(&node, a),
        n => bare_echo_slice(&node, a, n / 8),
    }
}

fn bare_echo_fixed<const N: usize>(node: &Node<Ipc>, a: &EchoArgs) -> Result<()>
where
    [u64; N]: Debug + ZeroCopySend + Copy,
{
    let blocking = a.blocking();
    let c = capacity(a.subscribers);
    let (ping, pong) = names(&a.key);
    let rx = bare_fixed_service::<[u64; N]>(node, &ping, c)?
        .subscriber_builder()
        .buffer_size(c.buffer)
        .history_request(1)
        .create()
        .map_err(e(&ping))?;
    let listener = bare_listener(node, &ping, c, blocking)?;
    let tx = bare_fixed_service::<[u64; N]>(node, &pong, c)?
        .publisher_builder()
        .create()
        .map_err(e(&pong))?;
    let notifier = bare_notifier(node, &pong, c, blocking)?;
    let ws = bare_waitset()?;
    let _guard = match &listener {
        Some(l) => Some(ws.attach_notification(l).map_err(e("attach"))?),
        None => None,
    };
    say_ready("")?;
    loop {
        let seq = next_request(&ws, blocking, || {
            drain(&listener);
            let mut s = None;
            while let Some(m) = rx.receive().map_err(e("receive"))? {
                s = Some(m.payload()[0]);
            }
            Ok(s)
        })?;
        if seq == STOP_SEQ {
            return Ok(());
        }
        let s = tx.loan_uninit().map_err(e("loan"))?;
        s.write_payload(message::<N>(seq))
            .send()
            .map_err(e("send"))?;
        notify(&notifier)?;
    }
}

fn bare_echo_slice(node: &Node<Ipc>, a: &EchoArgs, len: usize) -> Result<()> {
    let blocking = a.blocking();
    let c = capacity(a.subscribers);
    let (ping, pong) = names(&a.key);
    let rx = bare_slice_service(node, &ping, c)?
        .subscriber_builder()
        .buffer_size(c.buffer)
        .history_request(1)
        .create()
        .map_err(e(&ping))?;
    let listener = bare_listener(node, &ping, c, blocking)?;
    let tx = bare_slice_service(node, &pong, c)?
        .publisher_builder()
        .initial_max_slice_len(len)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(e(&pong))?;
    let notifier = bare_notifier(node, &pong, c, blocking)?;
    let ws = bare_waitset()?;
    let _guard = match &listener {
        Some(l) => Some(ws.attach_notification(l).map_err(e("attach"))?),
        None => None,
    };
    say_ready("")?;
    loop {
        let seq = next_request(&ws, blocking, || {
            drain(&listener);
            let mut s = None;
            while let Some(m) = rx.receive().map_err(e("receive"))? {
                s = Some(m.payload()[0]);
            }
            Ok(s)
        })?;
        if seq == STOP_SEQ {
            return Ok(());
        }
        let s = tx.loan_slice_uninit(len).map_err(e("loan"))?;
        s.write_from_fn(|i| word(i, seq))
            .send()
            .map_err(e("send"))?;
        notify(&notifier)?;
    }
}
