//! How a receiver waits for messages: one place for "until one of these ports has
//! data, or a deadline, or a termination signal", for each [`WakeStrategy`] of the
//! topology's `[ipc] wake`.
//!
//! A [`Waker`] holds the strategy and the process's [`Bus`]; [`Waker::wait`] takes
//! the WaitSet the ports' listeners are attached to and a readiness probe, a closure
//! that looks at those ports without taking anything (`Sub::has_samples`). The caller
//! keeps its loop as with a bare WaitSet: look at the ports (draining their listeners
//! before taking samples, as [`Sub::for_each`](crate::channel::Sub::for_each) does),
//! and wait only when what it needs is not there yet. A wait may come back early
//! ([`Wake::Ready`] with nothing new): the caller looks again.
//!
//! - `waitset`: sleeps in the WaitSet until a notification, the deadline or a signal.
//! - `spin`: polls the probe with [`std::hint::spin_loop`] between looks. It never
//!   sleeps, so it comes back at least every [`SLICE`] (as a WaitSet comes back on the
//!   world's stall wake-ups), and looks for a termination signal (a system call) at
//!   most once a [`SLICE`], across calls.
//! - `spin-then-wait`: polls up to its budget, then sleeps in the WaitSet for the rest.
//!
//! No wake-up is lost by spinning: a publisher notifies after it sends, a receiver
//! drains its listener before it takes samples, so a notification that the spin did
//! not need is still pending when the WaitSet is entered (it then returns at once,
//! and the caller finds nothing new, or what came meanwhile).

use crate::channel::{self, Bus, ChannelError, Ipc, Wake};
pub use crate::topology::WakeStrategy;
use std::cell::Cell;
use std::time::{Duration, Instant};

/// The WaitSet of the swarm's ports ([`Bus::waitset`]).
pub type WaitSet = iceoryx2::prelude::WaitSet<Ipc>;

/// A spinning wait comes back to its caller at least this often, and looks for a
/// termination signal at most this often.
pub const SLICE: Duration = Duration::from_millis(1);

/// One process's way of waiting for messages.
pub struct Waker<'b> {
    bus: &'b Bus,
    strategy: WakeStrategy,
    /// When a spinning wait next looks for a termination signal.
    next_signal_check: Cell<Instant>,
}

impl<'b> Waker<'b> {
    /// Waits on `bus`'s ports with `strategy`.
    pub fn new(bus: &'b Bus, strategy: WakeStrategy) -> Waker<'b> {
        Waker {
            bus,
            strategy,
            next_signal_check: Cell::new(Instant::now() + SLICE),
        }
    }

    /// The strategy.
    pub fn strategy(&self) -> WakeStrategy {
        self.strategy
    }

    /// Waits until `ready()` holds, `deadline` passes or a termination signal comes;
    /// `ws` has the listeners of the ports `ready` looks at attached. `ready` must not
    /// take anything from the ports. [`Wake::Ready`] also when the deadline passed or
    /// (spinning) a [`SLICE`] did: the caller looks at its ports and decides.
    pub fn wait(
        &self,
        ws: &WaitSet,
        deadline: Instant,
        mut ready: impl FnMut() -> bool,
    ) -> Result<Wake, ChannelError> {
        match self.strategy {
            WakeStrategy::Waitset => sleep(ws, deadline),
            WakeStrategy::Spin => {
                let until = deadline.min(Instant::now() + SLICE);
                Ok(self.spin(until, &mut ready).unwrap_or(Wake::Ready))
            }
            WakeStrategy::SpinThenWait { budget_s } => {
                let budget = Duration::try_from_secs_f64(budget_s).unwrap_or(SLICE);
                let until = deadline.min(Instant::now() + budget);
                match self.spin(until, &mut ready) {
                    Some(w) => Ok(w),
                    None => sleep(ws, deadline),
                }
            }
        }
    }

    /// Polls `ready` until `until`: `Some` when it held or a termination signal came,
    /// `None` when `until` passed first.
    fn spin(&self, until: Instant, ready: &mut impl FnMut() -> bool) -> Option<Wake> {
        loop {
            if ready() {
                return Some(Wake::Ready);
            }
            let now = Instant::now();
            if now >= self.next_signal_check.get() {
                self.next_signal_check.set(now + SLICE);
                if self.bus.terminating() {
                    return Some(Wake::Terminate);
                }
            }
            if now >= until {
                return None;
            }
            std::hint::spin_loop();
        }
    }
}

/// Sleeps in `ws` until `deadline` (at once when it passed: the WaitSet still
/// reports a pending signal).
fn sleep(ws: &WaitSet, deadline: Instant) -> Result<Wake, ChannelError> {
    channel::wait(ws, deadline.saturating_duration_since(Instant::now()))
}

#[cfg(test)]
mod tests {
    //! Against real iceoryx2 shared memory, two nodes in one process. A deadline far
    //! away (30 s) that a wait comes back before means it came back for the message.

    use super::*;
    use crate::channel::Capacity;
    use crate::msg::{Header, Tick};
    use crate::run::RunSpec;

    const STRATEGIES: [WakeStrategy; 4] = [
        WakeStrategy::Waitset,
        WakeStrategy::Spin,
        WakeStrategy::SpinThenWait { budget_s: 50e-6 },
        // Longer than the sender's delay below: the message comes while it spins.
        WakeStrategy::SpinThenWait { budget_s: 0.5 },
    ];

    fn tick(seq: u64) -> Tick {
        Tick {
            header: Header::new(seq, 0, 0),
            dt_ns: 1,
            last: 0,
            reserved: 0,
        }
    }

    /// Removes the run's shared memory and directory when the test ends, passed or
    /// failed (declared before the nodes, it is dropped after them).
    struct Cleanup(RunSpec, std::path::PathBuf);

    impl Drop for Cleanup {
        fn drop(&mut self) {
            self.0.remove_shared_memory();
            let _ = std::fs::remove_dir_all(&self.1);
        }
    }

    #[test]
    fn every_strategy_wakes_for_a_message_before_or_during_the_wait() {
        let dir = std::env::temp_dir().join(format!("swarm-wake-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let run = RunSpec::create(&dir, Default::default()).unwrap();
        let cleanup = Cleanup(run.clone(), dir);
        let cap = Capacity::for_robots(1);
        for (n, strategy) in STRATEGIES.into_iter().enumerate() {
            let channel = format!("wake/test/{n}");
            let bus = Bus::open(&run, &format!("rx-{n}"), cap).unwrap();
            let sub = bus.subscriber_with::<Tick>(&channel, true).unwrap();
            let ws = bus.waitset().unwrap();
            let _g = sub.attach(&ws).unwrap();
            let waker = Waker::new(&bus, strategy);
            let tx_bus = Bus::open(&run, &format!("tx-{n}"), cap).unwrap();
            let publisher = tx_bus.publisher_with::<Tick>(&channel, true).unwrap();

            // Sent after the receiver looked, before it waits: not lost.
            assert_eq!(sub.latest().unwrap(), None);
            publisher.send(tick(1)).unwrap();
            let deadline = Instant::now() + Duration::from_secs(30);
            let w = waker.wait(&ws, deadline, || sub.has_samples()).unwrap();
            assert_eq!(w, Wake::Ready, "{strategy:?}");
            assert!(
                Instant::now() < deadline,
                "{strategy:?}: the message was lost"
            );
            assert_eq!(sub.latest().unwrap().map(|t| t.header.seq), Some(1));

            // Nothing comes: back by the deadline, with nothing to take.
            let soon = Instant::now() + Duration::from_millis(5);
            let w = waker.wait(&ws, soon, || sub.has_samples()).unwrap();
            assert_eq!(w, Wake::Ready, "{strategy:?}");
            assert_eq!(sub.latest().unwrap(), None, "{strategy:?}");

            // Sent from another thread (its own node) once the receiver is about to
            // wait (the delay makes it likely, not certain, that the message comes
            // during the wait; before it is the case above); the receiver loops as
            // the processes do, for early returns.
            let (waiting_tx, waiting_rx) = std::sync::mpsc::channel::<()>();
            let (took_tx, took_rx) = std::sync::mpsc::channel::<()>();
            let sender = std::thread::spawn({
                let run = run.clone();
                let channel = channel.clone();
                move || {
                    let bus = Bus::open(&run, &format!("tx2-{n}"), cap).unwrap();
                    let p = bus.publisher_with::<Tick>(&channel, true).unwrap();
                    waiting_rx.recv().unwrap();
                    std::thread::sleep(Duration::from_millis(20));
                    p.send(tick(2)).unwrap();
                    // Kept until the receiver took the message (a publisher's samples
                    // go with it), however long that takes.
                    let _ = took_rx.recv();
                }
            });
            waiting_tx.send(()).unwrap();
            let deadline = Instant::now() + Duration::from_secs(30);
            let got = loop {
                if let Some(t) = sub.latest().unwrap() {
                    break Some(t.header.seq);
                }
                if Instant::now() >= deadline {
                    break None;
                }
                let w = waker.wait(&ws, deadline, || sub.has_samples()).unwrap();
                assert_eq!(w, Wake::Ready, "{strategy:?}");
            };
            drop(took_tx);
            assert_eq!(got, Some(2), "{strategy:?}");
            sender.join().unwrap();
        }
        drop(cleanup);
        assert!(run.shared_memory_files().is_empty());
        assert!(!run.root.exists());
    }
}
