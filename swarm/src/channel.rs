//! Typed channels over iceoryx2 publish-subscribe, each paired with an event
//! service of the same name so that a receiver sleeps in a WaitSet until data comes.
//!
//! A [`Bus`] is one process's node in the run. It opens the ports of a channel
//! declared in [`crate::channels`]: `publish`/`subscribe` for plain fixed-size
//! messages, `publish_slice`/`subscribe_slice` for a fixed user header followed by a
//! slice of records, loaned from shared memory and written in place. (The `_with`
//! forms take a bare name and say whether to wake, for benches and tests.)
//! Every service is sized by [`Capacity`] for the whole swarm plus restarts (dead
//! ports count until they are cleaned up) and has safe overflow on, so that a
//! publisher never blocks on a subscriber that was killed.
//!
//! Sending is "write sample, send, notify"; receiving is "drain the listener, then
//! take samples", in that order, so that no wake-up is lost.

use crate::channels::{Channel, Reading, Slice};
use crate::latency::{Kind, Probe, SendCounter};
use crate::msg::Stamped;
use crate::process::{Process, Role};
use crate::run::RunSpec;
use core::fmt::Debug;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::Builder as PubSubBuilder;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A message of a fixed-size channel (or the user header of a slice channel).
pub trait Message: Debug + ZeroCopySend + Copy + Stamped + 'static {}
impl<T: Debug + ZeroCopySend + Copy + Stamped + 'static> Message for T {}

/// A record of a slice channel's payload.
pub trait Record: Debug + ZeroCopySend + Copy + 'static {}
impl<T: Debug + ZeroCopySend + Copy + 'static> Record for T {}

/// The iceoryx2 service kind of the swarm: inter-process.
pub type Ipc = ipc::Service;

/// Something went wrong creating or using a port; says which channel and what.
#[derive(Debug, thiserror::Error)]
#[error("channel {channel}: {what}")]
pub struct ChannelError {
    /// The channel's name.
    pub channel: String,
    /// What failed.
    pub what: String,
    /// A termination request (SIGTERM, SIGINT) had come when it failed: iceoryx2
    /// gives up a wait for a service being created when a signal interrupts it, and
    /// a process asked to stop while it starts fails so.
    pub stopping: bool,
}

fn err(channel: &str, what: impl Debug) -> ChannelError {
    ChannelError {
        channel: channel.to_string(),
        what: format!("{what:?}"),
        stopping: termination_requested(),
    }
}

/// Samples a recorder's subscriber queues (see [`Capacity::recorder_buffer`]).
pub const RECORDER_BUFFER: usize = 128;

/// How large every service of the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacity {
    /// Publishers, subscribers, notifiers and listeners per service.
    pub ports: usize,
    /// Nodes per service.
    pub nodes: usize,
    /// Samples a subscriber queues before the oldest is overwritten.
    pub buffer: usize,
    /// Samples the recorder's subscribers queue: it looks every few milliseconds,
    /// and in lockstep the world runs up to `channels::RECORDER_WINDOW` steps ahead
    /// of it (a message or so per step and channel).
    pub recorder_buffer: usize,
}

impl Capacity {
    /// Sized for `robots` robots, the world, the camera, the supervisor and a recorder,
    /// with room for as many dead ports again (restarts before cleanup).
    pub fn for_robots(robots: usize) -> Self {
        let live = robots + 8;
        Capacity {
            ports: 2 * live,
            nodes: 2 * live,
            buffer: 16,
            recorder_buffer: RECORDER_BUFFER,
        }
    }
}

/// One process's connection to the run.
pub struct Bus {
    node: Node<Ipc>,
    capacity: Capacity,
    name: String,
    started_mono_ns: u64,
}

/// Messages this process has sent so far, on every channel.
pub fn sent() -> u64 {
    crate::latency::sent_total()
}

/// Outcome of waiting in a WaitSet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// Something arrived (or the timeout passed): look at the ports.
    Ready,
    /// SIGTERM or SIGINT: leave.
    Terminate,
}

impl Bus {
    /// Joins the run as the node `name` (e.g. `agent-3`).
    pub fn open(run: &RunSpec, name: &str, capacity: Capacity) -> Result<Bus, ChannelError> {
        let config = run.iceoryx_config().map_err(|e| err("node", e))?;
        let node_name: NodeName = name.try_into().map_err(|e| err("node", e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Ipc>()
            .map_err(|e| err("node", e))?;
        crate::latency::set_process(name);
        Ok(Bus {
            node,
            capacity,
            name: name.to_string(),
            started_mono_ns: crate::time::monotonic_ns(),
        })
    }

    /// This process's node name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// `CLOCK_MONOTONIC` when this process joined the run.
    pub fn started_mono_ns(&self) -> u64 {
        self.started_mono_ns
    }

    /// Removes what dead processes of the run left in every service (their ports
    /// count against the services' limits until then). Returns (cleaned, failed).
    pub fn cleanup_dead_nodes(&self) -> (u64, u64) {
        let state = self.node.try_cleanup_dead_nodes();
        (state.cleanups, state.failed_cleanups)
    }

    /// The iceoryx2 node.
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }

    /// True once SIGTERM or SIGINT arrived. Does not sleep.
    pub fn terminating(&self) -> bool {
        termination_requested()
    }

    /// Sleeps up to `d`; false when a termination signal came. A sleep cut short by
    /// another signal (a stop and continue, say) sleeps on to its end.
    pub fn sleep(&self, d: Duration) -> bool {
        let until = Instant::now() + d;
        loop {
            if termination_requested() {
                return false;
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return true;
            }
            // The node's wait reads (and clears) iceoryx2's flag itself; any other
            // interruption, the loop looks at the flag and the time again.
            if let Err(iceoryx2::node::NodeWaitFailure::TerminationRequest) = self.node.wait(left) {
                mark_termination();
                return false;
            }
        }
    }

    /// A WaitSet that reports termination signals.
    pub fn waitset(&self) -> Result<WaitSet<Ipc>, ChannelError> {
        WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Ipc>()
            .map_err(|e| err("waitset", e))
    }

    fn service_name(channel: &str) -> Result<ServiceName, ChannelError> {
        channel.try_into().map_err(|e| err(channel, e))
    }

    /// Every pub-sub service of the run has the same size and settings, whoever
    /// opens it first (iceoryx2 refuses an open that asks for more than was created).
    fn sized<P: Debug + IceoryxSend + ?Sized, H: Debug + ZeroCopySend>(
        &self,
        builder: PubSubBuilder<P, H, Ipc>,
    ) -> PubSubBuilder<P, H, Ipc> {
        let c = self.capacity;
        builder
            .max_publishers(c.ports)
            .max_subscribers(c.ports)
            .max_nodes(c.nodes)
            .subscriber_max_buffer_size(c.buffer.max(c.recorder_buffer))
            .history_size(1)
            .enable_safe_overflow(true)
    }

    fn event_service(
        &self,
        channel: &str,
    ) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, ChannelError> {
        let c = self.capacity;
        self.node
            .service_builder(&Self::service_name(channel)?)
            .event()
            // One event id (0): a listener's drain then scans one bit, not 256.
            .event_id_max_value(1)
            .max_notifiers(c.ports)
            .max_listeners(c.ports)
            .max_nodes(c.nodes)
            .open_or_create()
            .map_err(|e| err(channel, e))
    }

    /// The pub-sub service of fixed-size `T` on `channel`, opened or created.
    fn fixed_service<T: Message>(
        &self,
        channel: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>,
        ChannelError,
    > {
        let builder = self.node.service_builder(&Self::service_name(channel)?);
        self.sized(builder.publish_subscribe::<T>())
            .open_or_create()
            .map_err(|e| err(channel, e))
    }

    /// `stats/latency`: every process publishes, only monitors (the supervisor)
    /// subscribe, so it is sized apart. Its memory is allocated once (static): a
    /// subscriber maps a publisher's samples when it connects, so the last snapshot
    /// of a process that has just exited can still be read. (With a growing
    /// segment it is mapped on the first receive, too late for a sample whose
    /// publisher is gone.)
    fn stats_service(
        &self,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<
            Ipc,
            [u8],
            crate::msg::Header,
        >,
        ChannelError,
    > {
        let channel = crate::latency::STATS_CHANNEL;
        let c = self.capacity;
        self.node
            .service_builder(&Self::service_name(channel)?)
            .publish_subscribe::<[u8]>()
            .user_header::<crate::msg::Header>()
            .max_publishers(c.ports)
            .max_subscribers(STATS_SUBSCRIBERS)
            .max_nodes(c.nodes)
            .subscriber_max_buffer_size(STATS_BUFFER)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| err(channel, e))
    }

    /// This process's publisher of latency snapshots (encoded, at most
    /// [`crate::latency::STATS_MAX_BYTES`]).
    pub fn stats_publisher(&self) -> Result<SlicePub<u8, crate::msg::Header>, ChannelError> {
        let channel = crate::latency::STATS_CHANNEL;
        let publisher = self
            .stats_service()?
            .publisher_builder()
            .initial_max_slice_len(crate::latency::STATS_MAX_BYTES)
            .allocation_strategy(AllocationStrategy::Static)
            .create()
            .map_err(|e| err(channel, e))?;
        Ok(SlicePub {
            publisher,
            notifier: None,
            counter: SendCounter::new(channel),
            channel: channel.to_string(),
        })
    }

    /// A monitor's subscriber of every process's latency snapshots (polled).
    pub fn stats_subscriber(&self) -> Result<SliceSub<u8, crate::msg::Header>, ChannelError> {
        let channel = crate::latency::STATS_CHANNEL;
        let subscriber = self
            .stats_service()?
            .subscriber_builder()
            .buffer_size(STATS_BUFFER)
            .create()
            .map_err(|e| err(channel, e))?;
        Ok(SliceSub {
            subscriber,
            listener: None,
            probe: Probe::new(channel, Kind::Polled),
            channel: channel.to_string(),
        })
    }

    /// The pub-sub service of `H` plus a slice of `T` on `channel`, opened or created.
    fn slice_service<T, H>(
        &self,
        channel: &str,
    ) -> Result<
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, [T], H>,
        ChannelError,
    >
    where
        T: Record,
        H: Message + Default,
    {
        let builder = self.node.service_builder(&Self::service_name(channel)?);
        self.sized(builder.publish_subscribe::<[T]>().user_header::<H>())
            .open_or_create()
            .map_err(|e| err(channel, e))
    }

    /// A notifier of `channel`'s event service when `wake`, else none.
    fn notifier_if(
        &self,
        channel: &str,
        wake: bool,
    ) -> Result<Option<Notifier<Ipc>>, ChannelError> {
        wake.then(|| self.notifier(channel)).transpose()
    }

    fn notifier(&self, channel: &str) -> Result<Notifier<Ipc>, ChannelError> {
        self.event_service(channel)?
            .notifier_builder()
            .create()
            .map_err(|e| err(channel, e))
    }

    fn listener(&self, channel: &str) -> Result<Listener<Ipc>, ChannelError> {
        self.event_service(channel)?
            .listener_builder()
            .create()
            .map_err(|e| err(channel, e))
    }

    /// A publisher on the declared channel `c`: it notifies when some reader of `c`
    /// is woken.
    pub fn publish<T: Message>(&self, c: &Channel<T>) -> Result<Pub<T>, ChannelError> {
        self.publisher_with(c.name(), c.wakes())
    }

    /// `role`'s subscriber of the declared channel `c`, read as `c` says.
    pub fn subscribe<T: Message>(
        &self,
        c: &Channel<T>,
        role: Role,
    ) -> Result<Sub<T>, ChannelError> {
        let reading = reading(c, role)?;
        let sub = self.subscriber_sized(c.name(), reading.woken(), self.buffer_of(role))?;
        Ok(if reading.sampled() {
            sub.sampled()
        } else {
            sub
        })
    }

    /// A publisher of up to `max_len` records on the declared channel `c`.
    pub fn publish_slice<T, H>(
        &self,
        c: &Channel<Slice<T, H>>,
        max_len: usize,
    ) -> Result<SlicePub<T, H>, ChannelError>
    where
        T: Record,
        H: Message + Default,
    {
        self.slice_publisher_with(c.name(), max_len, c.wakes())
    }

    /// `role`'s subscriber of the declared channel `c`, read as `c` says.
    pub fn subscribe_slice<T, H>(
        &self,
        c: &Channel<Slice<T, H>>,
        role: Role,
    ) -> Result<SliceSub<T, H>, ChannelError>
    where
        T: Record,
        H: Message + Default,
    {
        let reading = reading(c, role)?;
        let sub = self.slice_subscriber_sized(c.name(), reading.woken(), self.buffer_of(role))?;
        Ok(if reading.sampled() {
            sub.sampled()
        } else {
            sub
        })
    }

    /// A publisher of fixed-size messages `T` on `channel`, notifying its listeners
    /// when `wake`. The swarm's processes open their ports from the declarations
    /// instead ([`Self::publish`]); this is for channels of benches and tests.
    pub fn publisher_with<T: Message>(
        &self,
        channel: &str,
        wake: bool,
    ) -> Result<Pub<T>, ChannelError> {
        let service = self.fixed_service::<T>(channel)?;
        let publisher = service
            .publisher_builder()
            .create()
            .map_err(|e| err(channel, e))?;
        Ok(Pub {
            publisher,
            notifier: self.notifier_if(channel, wake)?,
            counter: SendCounter::new(channel),
            channel: channel.to_string(),
        })
    }

    /// A subscriber of fixed-size messages `T` on `channel`, with a listener to wait
    /// on in a WaitSet when `waitable` (else only polled: publishers send it no
    /// wake-ups). It asks for the channel's history (the last message), so that a
    /// late joiner sees the latest state. See [`Self::subscribe`].
    pub fn subscriber_with<T: Message>(
        &self,
        channel: &str,
        waitable: bool,
    ) -> Result<Sub<T>, ChannelError> {
        self.subscriber_sized(channel, waitable, self.capacity.buffer)
    }

    /// How many samples `role`'s subscribers queue.
    fn buffer_of(&self, role: Role) -> usize {
        match role {
            Role::Recorder => self.capacity.recorder_buffer,
            _ => self.capacity.buffer,
        }
    }

    fn subscriber_sized<T: Message>(
        &self,
        channel: &str,
        waitable: bool,
        buffer: usize,
    ) -> Result<Sub<T>, ChannelError> {
        let service = self.fixed_service::<T>(channel)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer)
            .history_request(1)
            .create()
            .map_err(|e| err(channel, e))?;
        Ok(Sub {
            subscriber,
            listener: waitable.then(|| self.listener(channel)).transpose()?,
            probe: Probe::new(channel, probe_kind(waitable)),
            channel: channel.to_string(),
        })
    }

    /// A publisher of `H` followed by up to `max_len` records `T` on `channel`,
    /// notifying when `wake`. See [`Self::publish_slice`].
    pub fn slice_publisher_with<T, H>(
        &self,
        channel: &str,
        max_len: usize,
        wake: bool,
    ) -> Result<SlicePub<T, H>, ChannelError>
    where
        T: Record,
        H: Message + Default,
    {
        let service = self.slice_service::<T, H>(channel)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(max_len.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| err(channel, e))?;
        Ok(SlicePub {
            publisher,
            notifier: self.notifier_if(channel, wake)?,
            counter: SendCounter::new(channel),
            channel: channel.to_string(),
        })
    }

    /// A subscriber of `H` plus a slice of `T` on `channel`, with a listener when
    /// `waitable`. See [`Self::subscribe_slice`].
    pub fn slice_subscriber_with<T, H>(
        &self,
        channel: &str,
        waitable: bool,
    ) -> Result<SliceSub<T, H>, ChannelError>
    where
        T: Record,
        H: Message + Default,
    {
        self.slice_subscriber_sized(channel, waitable, self.capacity.buffer)
    }

    fn slice_subscriber_sized<T, H>(
        &self,
        channel: &str,
        waitable: bool,
        buffer: usize,
    ) -> Result<SliceSub<T, H>, ChannelError>
    where
        T: Record,
        H: Message + Default,
    {
        let service = self.slice_service::<T, H>(channel)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer)
            .history_request(1)
            .create()
            .map_err(|e| err(channel, e))?;
        Ok(SliceSub {
            subscriber,
            listener: waitable.then(|| self.listener(channel)).transpose()?,
            probe: Probe::new(channel, probe_kind(waitable)),
            channel: channel.to_string(),
        })
    }
}

/// How `role` reads `c`: an error when it is not one of its readers (a process
/// opening a channel its declaration does not give it).
fn reading<M: ?Sized>(c: &Channel<M>, role: Role) -> Result<Reading, ChannelError> {
    c.reading(role).ok_or_else(|| {
        err(
            c.name(),
            format_args!("{role} is not a reader of this channel"),
        )
    })
}

/// What a subscriber's delays mean: a woken one measures the hop, a polled one the
/// age of what it reads.
fn probe_kind(waitable: bool) -> Kind {
    if waitable {
        Kind::Woken
    } else {
        Kind::Polled
    }
}

/// The publisher's stamp on a message about to be sent: its counter on the channel and
/// the time, as late as possible (the receiver's delay is measured from it).
fn stamp(header: &mut crate::msg::Header, counter: &SendCounter) {
    header.count = counter.next();
    header.publish_mono_ns = crate::time::monotonic_ns();
}

fn attach<'w, 'a>(
    ws: &'w WaitSet<Ipc>,
    listener: Option<&'a Listener<Ipc>>,
    channel: &str,
) -> Result<WaitSetGuard<'w, 'a, Ipc>, ChannelError> {
    let l = listener.ok_or_else(|| err(channel, "a polled subscriber cannot be waited on"))?;
    ws.attach_notification(l).map_err(|e| err(channel, e))
}

/// Whether SIGTERM or SIGINT came to this process.
///
/// The process's own flag, set by the handler of [`handle_termination_signals`]; and
/// iceoryx2's, for a process without it. iceoryx2 keeps the last signal in one flag
/// that whoever reads it first clears (a WaitSet on entry, a node's wait): every
/// reader here goes through this function, which remembers it for the process.
pub fn termination_requested() -> bool {
    if TERMINATION.load(Ordering::Relaxed) {
        return true;
    }
    if iceoryx2_bb_posix::signal::SignalHandler::termination_requested() {
        mark_termination();
        return true;
    }
    false
}

/// Installs the handler of SIGTERM and SIGINT and lets both signals in. Every
/// process calls it first thing in `main`, before any thread starts: the supervisor
/// starts its children with both blocked, so that a stop asked while one starts
/// waits, pending, until here, and the process then leaves as asked instead of dying
/// of the signal. A process started by hand has them unblocked already; it only
/// gains the handler.
///
/// The handler sets this process's own flag, then calls iceoryx2's (so that its
/// WaitSets still see the request). iceoryx2's flag alone loses a termination: it
/// holds the *last* signal caught, and the supervisor follows its SIGTERM with a
/// SIGCONT (so that a paused process can leave), which iceoryx2 catches too and which
/// overwrites it; creating shared memory also clears it.
pub fn handle_termination_signals() {
    // iceoryx2 installs its handlers the first time it is asked; ours goes over them.
    let _ = termination_requested();
    for (signal, previous) in [
        (libc::SIGTERM, &PREVIOUS_SIGTERM),
        (libc::SIGINT, &PREVIOUS_SIGINT),
    ] {
        // SAFETY: sigaction with a zeroed, then filled, action; the handler only
        // stores to atomics and calls iceoryx2's handler, both async-signal-safe.
        unsafe {
            let mut old: libc::sigaction = std::mem::zeroed();
            libc::sigaction(signal, std::ptr::null(), &mut old);
            if old.sa_flags & libc::SA_SIGINFO == 0
                && old.sa_sigaction != on_termination as *const () as libc::sighandler_t
            {
                previous.store(old.sa_sigaction, Ordering::Relaxed);
            }
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_termination as *const () as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, std::ptr::null_mut());
        }
    }
    // SAFETY: sigset manipulation on a local set; pthread_sigmask on this thread.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
    }
}

/// The handlers that were there before [`on_termination`] (iceoryx2's), called after
/// it; 0 (SIG_DFL) or 1 (SIG_IGN): none.
static PREVIOUS_SIGTERM: AtomicUsize = AtomicUsize::new(libc::SIG_DFL);
static PREVIOUS_SIGINT: AtomicUsize = AtomicUsize::new(libc::SIG_DFL);

extern "C" fn on_termination(signal: libc::c_int) {
    mark_termination();
    let previous = if signal == libc::SIGTERM {
        &PREVIOUS_SIGTERM
    } else {
        &PREVIOUS_SIGINT
    };
    let handler = previous.load(Ordering::Relaxed);
    if handler != libc::SIG_DFL && handler != libc::SIG_IGN {
        // SAFETY: a plain (not SA_SIGINFO) handler that sigaction returned.
        let handler: extern "C" fn(libc::c_int) = unsafe { std::mem::transmute(handler) };
        handler(signal);
    }
}

/// SIGTERM or SIGINT came: set by [`on_termination`], or by a reader of iceoryx2's
/// flag (see [`termination_requested`]).
static TERMINATION: AtomicBool = AtomicBool::new(false);

fn mark_termination() {
    TERMINATION.store(true, Ordering::Relaxed);
}

/// Waits in `ws` up to `timeout` (`Duration::MAX`: forever).
///
/// A wait interrupted by a signal other than SIGTERM or SIGINT comes back
/// [`Wake::Ready`], early: iceoryx2 reports any interrupted wait (EINTR) as
/// `Interrupt`, and Linux interrupts `epoll_wait` when a stopped process is continued
/// (SIGSTOP, Ctrl-Z, a debugger), with no handler installed. Being paused is no
/// reason to leave; the caller looks at its ports and waits again.
pub fn wait(ws: &WaitSet<Ipc>, timeout: Duration) -> Result<Wake, ChannelError> {
    use iceoryx2::waitset::WaitSetRunResult;
    if termination_requested() {
        return Ok(Wake::Terminate);
    }
    match ws.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout) {
        Ok(WaitSetRunResult::TerminationRequest) => {
            // The WaitSet read (and cleared) the flag: keep it for the others.
            mark_termination();
            Ok(Wake::Terminate)
        }
        Ok(WaitSetRunResult::Interrupt) if termination_requested() => Ok(Wake::Terminate),
        Ok(_) => Ok(Wake::Ready),
        Err(e) => Err(err("waitset", e)),
    }
}

/// Sends fixed-size messages and wakes the channel's listeners.
pub struct Pub<T: Message> {
    publisher: Publisher<Ipc, T, ()>,
    /// `None` for a polled channel.
    notifier: Option<Notifier<Ipc>>,
    counter: SendCounter,
    channel: String,
}

impl<T: Message> Pub<T> {
    /// Writes `value` into a loaned sample, stamps it, sends it and notifies.
    pub fn send(&self, value: T) -> Result<(), ChannelError> {
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(&self.channel, e))?;
        // Written as it is, then stamped where it lies: the value can be built in
        // the loaned sample itself, not copied there.
        let mut sample = sample.write_payload(value);
        stamp(sample.payload_mut().header_mut(), &self.counter);
        sample.send().map_err(|e| err(&self.channel, e))?;
        self.notify()
    }

    /// Wakes the channel's listeners without sending (after [`Self::update_connections`]
    /// handed history to a late subscriber that sleeps on it).
    pub fn notify(&self) -> Result<(), ChannelError> {
        match &self.notifier {
            Some(n) => n.notify().map(|_| ()).map_err(|e| err(&self.channel, e)),
            None => Ok(()),
        }
    }

    /// Hands the newest sample (history) to subscribers that joined since the last
    /// send. iceoryx2 delivers history only from the publisher's side: a publisher
    /// that waits instead of sending calls this now and then, so that a process
    /// restarted meanwhile is not left waiting for the next send.
    pub fn update_connections(&self) -> Result<(), ChannelError> {
        self.publisher
            .update_connections()
            .map_err(|e| err(&self.channel, e))
    }

    /// The channel's name.
    pub fn channel(&self) -> &str {
        &self.channel
    }
}

/// Receives fixed-size messages.
pub struct Sub<T: Message> {
    subscriber: Subscriber<Ipc, T, ()>,
    listener: Option<Listener<Ipc>>,
    probe: Probe,
    channel: String,
}

impl<T: Message> Sub<T> {
    /// The listener to attach to a WaitSet (`None` for a polled subscriber).
    pub fn listener(&self) -> Option<&Listener<Ipc>> {
        self.listener.as_ref()
    }

    /// Attaches this subscriber's listener to `ws`, to be woken by new messages.
    pub fn attach<'w, 'a>(
        &'a self,
        ws: &'w WaitSet<Ipc>,
    ) -> Result<WaitSetGuard<'w, 'a, Ipc>, ChannelError> {
        attach(ws, self.listener.as_ref(), &self.channel)
    }

    /// Consumes pending wake-ups (call before `receive`).
    pub fn drain_events(&self) {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
    }

    /// The next queued message, copied out of shared memory; its delay is recorded.
    pub fn receive(&self) -> Result<Option<T>, ChannelError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => {
                let m = *sample.payload();
                self.probe.received(m.header());
                Ok(Some(m))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(err(&self.channel, e)),
        }
    }

    /// True when a message is queued (without taking it or draining events).
    pub fn has_samples(&self) -> bool {
        self.subscriber.has_samples().unwrap_or(false)
    }

    /// Drains events and calls `f` on every queued message, oldest first.
    pub fn for_each(&self, mut f: impl FnMut(T)) -> Result<usize, ChannelError> {
        self.drain_events();
        let mut n = 0;
        while let Some(m) = self.receive()? {
            f(m);
            n += 1;
        }
        Ok(n)
    }

    /// Drains events and calls `f` on every queued message where it lies in shared
    /// memory, oldest first: nothing is copied that `f` does not read.
    pub fn for_each_ref(&self, mut f: impl FnMut(&T)) -> Result<usize, ChannelError> {
        self.drain_events();
        let mut n = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    let m = sample.payload();
                    self.probe.received(m.header());
                    f(m);
                    n += 1;
                }
                Ok(None) => return Ok(n),
                Err(e) => return Err(err(&self.channel, e)),
            }
        }
    }

    /// Drains events and returns the newest queued message, if any.
    pub fn latest(&self) -> Result<Option<T>, ChannelError> {
        let mut last = None;
        self.for_each(|m| last = Some(m))?;
        Ok(last)
    }

    /// The channel's name.
    pub fn channel(&self) -> &str {
        &self.channel
    }

    /// This subscriber, measured as a monitor that keeps only the newest message
    /// (its overwritten samples are skipped, not lost).
    pub fn sampled(self) -> Self {
        Sub {
            probe: Probe::new(&self.channel, Kind::Sampled),
            ..self
        }
    }
}

/// Sends a user header and a slice of records, written in place in shared memory.
pub struct SlicePub<T: Record, H: Message> {
    publisher: Publisher<Ipc, [T], H>,
    /// `None` for a polled channel.
    notifier: Option<Notifier<Ipc>>,
    counter: SendCounter,
    channel: String,
}

impl<T, H> SlicePub<T, H>
where
    T: Record,
    H: Message + Default,
{
    /// As [`Pub::update_connections`].
    pub fn update_connections(&self) -> Result<(), ChannelError> {
        self.publisher
            .update_connections()
            .map_err(|e| err(&self.channel, e))
    }

    /// Loans `len` records, fills record i with `fill(i)` in place, sets the header,
    /// sends and notifies.
    pub fn send_with(
        &self,
        header: H,
        len: usize,
        fill: impl FnMut(usize) -> T,
    ) -> Result<(), ChannelError> {
        self.send_maybe_waking(header, len, fill, true)
    }

    /// As [`Self::send_with`]; with `wake` false the sample is sent (subscribers
    /// that look will find it) but no listener is woken.
    pub fn send_maybe_waking(
        &self,
        header: H,
        len: usize,
        fill: impl FnMut(usize) -> T,
        wake: bool,
    ) -> Result<(), ChannelError> {
        let sample = self
            .publisher
            .loan_slice_uninit(len)
            .map_err(|e| err(&self.channel, e))?;
        let sample = sample.write_from_fn(fill);
        self.send_loaned(sample, header, wake)
    }

    fn send_loaned(
        &self,
        mut sample: iceoryx2::sample_mut::SampleMut<Ipc, [T], H>,
        mut header: H,
        wake: bool,
    ) -> Result<(), ChannelError> {
        stamp(header.header_mut(), &self.counter);
        *sample.user_header_mut() = header;
        sample.send().map_err(|e| err(&self.channel, e))?;
        if let (true, Some(n)) = (wake, &self.notifier) {
            n.notify().map_err(|e| err(&self.channel, e))?;
        }
        Ok(())
    }

    /// Sends `header` and a copy of `records` (one `memcpy`), waking nobody.
    pub fn send_copy(&self, header: H, records: &[T]) -> Result<(), ChannelError> {
        self.send_copy_maybe_waking(header, records, false)
    }

    /// As [`Self::send_copy`], and wakes the listeners of a channel read woken (the
    /// world sleeps on `driver/goal` until the start: unwoken, it would see the start
    /// only at its next timeout).
    pub fn send_copy_waking(&self, header: H, records: &[T]) -> Result<(), ChannelError> {
        self.send_copy_maybe_waking(header, records, true)
    }

    fn send_copy_maybe_waking(
        &self,
        header: H,
        records: &[T],
        wake: bool,
    ) -> Result<(), ChannelError> {
        let sample = self
            .publisher
            .loan_slice_uninit(records.len())
            .map_err(|e| err(&self.channel, e))?;
        let sample = sample.write_from_slice(records);
        self.send_loaned(sample, header, wake)
    }
}

/// Receives a user header and a slice of records, read in place.
pub struct SliceSub<T: Record, H: Message> {
    subscriber: Subscriber<Ipc, [T], H>,
    listener: Option<Listener<Ipc>>,
    probe: Probe,
    channel: String,
}

impl<T, H> SliceSub<T, H>
where
    T: Record,
    H: Message + Default,
{
    /// The listener to attach to a WaitSet (`None` for a polled subscriber).
    pub fn listener(&self) -> Option<&Listener<Ipc>> {
        self.listener.as_ref()
    }

    /// Attaches this subscriber's listener to `ws`, to be woken by new messages.
    pub fn attach<'w, 'a>(
        &'a self,
        ws: &'w WaitSet<Ipc>,
    ) -> Result<WaitSetGuard<'w, 'a, Ipc>, ChannelError> {
        attach(ws, self.listener.as_ref(), &self.channel)
    }

    /// Drains events and calls `f(header, records)` on every queued sample, oldest
    /// first, reading the records where they lie in shared memory.
    pub fn for_each(&self, mut f: impl FnMut(&H, &[T])) -> Result<usize, ChannelError> {
        if let Some(l) = &self.listener {
            let _ = l.try_wait(|_| {});
        }
        let mut n = 0;
        loop {
            match self.subscriber.receive() {
                Ok(Some(sample)) => {
                    self.probe.received(sample.user_header().header());
                    f(sample.user_header(), sample.payload());
                    n += 1;
                }
                Ok(None) => return Ok(n),
                Err(e) => return Err(err(&self.channel, e)),
            }
        }
    }

    /// The channel's name.
    pub fn channel(&self) -> &str {
        &self.channel
    }

    /// As [`Sub::sampled`].
    pub fn sampled(self) -> Self {
        SliceSub {
            probe: Probe::new(&self.channel, Kind::Sampled),
            ..self
        }
    }

    /// True when a sample is queued (without taking it or draining events).
    pub fn has_samples(&self) -> bool {
        self.subscriber.has_samples().unwrap_or(false)
    }
}

/// How often a running process repeats its [`Status`](crate::msg::Status).
pub const HEARTBEAT: Duration = Duration::from_millis(250);

/// A process's `…/status` publisher: phase changes at once, the first message on
/// its main channel at once, and otherwise a beat every [`HEARTBEAT`].
///
/// It also publishes the process's latency [`Snapshot`](crate::latency::Snapshot)s on
/// [`STATS_CHANNEL`](crate::latency::STATS_CHANNEL): the statistics thread encodes
/// them, a beat copies the newest out as it is, and dropping the heartbeat (the
/// process leaving) sends a last one.
pub struct Heartbeat {
    status: Pub<crate::msg::Status>,
    stats: Option<SlicePub<u8, crate::msg::Header>>,
    sender: u32,
    started_mono_ns: u64,
    first_publish_mono_ns: u64,
    /// `None` until the first phase is announced (0 on the wire).
    phase: Option<crate::msg::Phase>,
    progress: u64,
    seq: u64,
    next: Instant,
}

impl Heartbeat {
    /// The heartbeat of `bus`'s process `of` on its status channel; sends nothing yet.
    pub fn new(bus: &Bus, of: Process) -> Result<Heartbeat, ChannelError> {
        let stats = if crate::latency::enabled() {
            crate::latency::start();
            Some(bus.stats_publisher()?)
        } else {
            None
        };
        Ok(Heartbeat {
            status: bus.publish(&crate::channels::status(of))?,
            stats,
            sender: of.sender(),
            started_mono_ns: bus.started_mono_ns(),
            first_publish_mono_ns: 0,
            phase: None,
            progress: 0,
            seq: 0,
            next: Instant::now(),
        })
    }

    /// The count of the process's own work its next statuses carry
    /// ([`crate::msg::Status::progress`]).
    pub fn set_progress(&mut self, progress: u64) {
        self.progress = progress;
    }

    /// The phase last announced.
    pub fn current(&self) -> Option<crate::msg::Phase> {
        self.phase
    }

    /// Announces `phase` now.
    pub fn phase(&mut self, phase: crate::msg::Phase) -> Result<(), ChannelError> {
        self.phase = Some(phase);
        self.send()
    }

    /// Call after each message on the main channel: the first is announced at once.
    pub fn published(&mut self) -> Result<(), ChannelError> {
        if self.first_publish_mono_ns == 0 {
            self.first_publish_mono_ns = crate::time::monotonic_ns();
            return self.send();
        }
        self.beat()
    }

    /// Sends a beat if one is due, and the newest latency snapshot if one is
    /// waiting; cheap to call every cycle.
    pub fn beat(&mut self) -> Result<(), ChannelError> {
        if let (Some(stats), Some(bytes)) = (&self.stats, crate::latency::take_encoded()) {
            self.publish_stats(stats, &bytes)?;
        }
        if Instant::now() >= self.next {
            self.send()?;
        }
        Ok(())
    }

    fn publish_stats(
        &self,
        stats: &SlicePub<u8, crate::msg::Header>,
        bytes: &[u8],
    ) -> Result<(), ChannelError> {
        let header = crate::msg::Header::new(self.seq, 0, self.sender);
        stats.send_copy(header, bytes)
    }

    fn send(&mut self) -> Result<(), ChannelError> {
        self.seq += 1;
        self.next = Instant::now() + HEARTBEAT;
        self.status.send(crate::msg::Status {
            header: crate::msg::Header::new(self.seq, 0, self.sender),
            phase: self.phase.map_or(0, u32::from),
            pid: std::process::id(),
            started_mono_ns: self.started_mono_ns,
            first_publish_mono_ns: self.first_publish_mono_ns,
            sent: sent(),
            progress: self.progress,
        })
    }
}

/// Monitors that may subscribe to `stats/latency` at once (the supervisor, a recorder).
const STATS_SUBSCRIBERS: usize = 4;
/// Snapshots a monitor queues per process: it reads them every 10 ms, they come
/// every second.
const STATS_BUFFER: usize = 4;

impl Drop for Heartbeat {
    /// The process is leaving: its last latency snapshot, so that the run's record
    /// holds everything it measured (a killed process loses its last period).
    fn drop(&mut self) {
        if let (Some(stats), Some(bytes)) = (&self.stats, crate::latency::encode_now()) {
            let _ = self.publish_stats(stats, &bytes);
        }
    }
}
