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
