//! What the supervisor makes of what it sees of live processes, as pure decisions:
//! whose heartbeat a status is ([`heartbeat`]), whether a live process is shown
//! `paused` or `silent` ([`quiet`]), and whether the swarm is stuck ([`Stall`]). The
//! loop (`supervise.rs`) reads the channels and `/proc`, and acts.

use std::time::{Duration, Instant};
use swarm::msg::Phase;

/// A running process not heard from this long is shown `silent`: each beats every
/// 250 ms, and at least every second while it waits on a stalled swarm.
pub const SILENT: Duration = Duration::from_secs(2);
/// Simulated time standing still this long, with the world up, is a stuck swarm.
pub const STALL: Duration = Duration::from_secs(60);

/// Whose a status message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heard {
    /// The live process's own.
    Ours,
    /// A process nobody started while this one was down: someone typed it in a
    /// terminal. Adopted if it is alive.
    Stranger,
    /// Neither: a stranger beside the live one (its lock keeps it from running), or
    /// one already leaving.
    Nobody,
}

/// Whose the status of `pid` in `phase` (as read from the wire) is, `live_pid`
/// being the live process's. (Statuses of pids seen dead are dropped before.)
pub fn heartbeat(live_pid: Option<u32>, pid: u32, phase: Result<Phase, u32>) -> Heard {
    match live_pid {
        Some(live) if live == pid => Heard::Ours,
        None if phase != Ok(Phase::Stopping) => Heard::Stranger,
        _ => Heard::Nobody,
    }
}

/// What `status` shows instead of the state of a live process that has not been
/// heard from for `quiet`: `paused` if the kernel has it stopped (SIGSTOP, Ctrl-Z,
/// a debugger), `silent` if it is `running` but has not beaten for [`SILENT`].
pub fn quiet(paused: bool, running: bool, quiet: Duration) -> Option<&'static str> {
    if paused {
        Some("paused")
    } else if running && quiet >= SILENT {
        Some("silent")
    } else {
        None
    }
}

/// The stuck-swarm check: simulated time that has not moved for [`STALL`] while
/// every process was up and running, and none paused.
#[derive(Debug, Clone)]
pub struct Stall {
    last_sim_ns: Option<u64>,
    last_move: Instant,
}

impl Stall {
    pub fn new(now: Instant) -> Stall {
        Stall {
            last_sim_ns: None,
            last_move: now,
        }
    }

    /// The newest simulated time read; true when it moved (poses worth showing).
    pub fn sim_time(&mut self, sim_ns: Option<u64>, now: Instant) -> bool {
        match sim_ns {
            Some(ns) if self.last_sim_ns != Some(ns) => {
                self.last_sim_ns = Some(ns);
                self.last_move = now;
                true
            }
            _ => false,
        }
    }

    /// Whether the swarm is stuck. `all_running`: the world is up and every process
    /// running (a restart or a process down explains a still clock); `paused` is
    /// asked only past [`STALL`]: a paused process holds the swarm up on purpose,
    /// and the wait starts over.
    pub fn stuck(
        &mut self,
        all_running: bool,
        now: Instant,
        paused: impl FnOnce() -> bool,
    ) -> bool {
        if !all_running {
            self.last_move = now;
        }
        if now.duration_since(self.last_move) <= STALL {
            return false;
        }
        if paused() {
            self.last_move = now;
            return false;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_is_the_live_process_s_or_a_stranger_s_while_it_is_down() {
        let running = Ok(Phase::Running);
        assert_eq!(heartbeat(Some(7), 7, running), Heard::Ours);
        assert_eq!(heartbeat(Some(7), 7, Ok(Phase::Stopping)), Heard::Ours);
        assert_eq!(heartbeat(None, 8, running), Heard::Stranger);
        assert_eq!(heartbeat(Some(7), 8, running), Heard::Nobody);
        // One leaving is not taken in, only to be seen dying.
        assert_eq!(heartbeat(None, 8, Ok(Phase::Stopping)), Heard::Nobody);
        // A phase this supervisor does not know is not one of leaving.
        assert_eq!(heartbeat(None, 8, Err(99)), Heard::Stranger);
    }

    #[test]
    fn a_paused_process_shows_paused_and_a_running_one_silent_after_two_seconds() {
        let s = |x: f64| Duration::from_secs_f64(x);
        assert_eq!(quiet(true, true, s(0.0)), Some("paused"));
        assert_eq!(quiet(true, false, s(0.0)), Some("paused"));
        assert_eq!(quiet(false, true, s(1.9)), None);
        assert_eq!(quiet(false, true, s(2.0)), Some("silent"));
        // Starting (not heard yet): a slow start is not a silence.
        assert_eq!(quiet(false, false, s(30.0)), None);
    }

    #[test]
    fn simulated_time_still_for_the_stall_with_everyone_running_is_a_stuck_swarm() {
        let t0 = Instant::now();
        let mut w = Stall::new(t0);
        assert!(w.sim_time(Some(5), t0));
        assert!(!w.sim_time(Some(5), t0 + STALL), "it did not move");
        let never = || panic!("paused asked before the stall");
        assert!(!w.stuck(true, t0 + STALL, never));
        let late = t0 + STALL + Duration::from_millis(1);
        assert!(w.stuck(true, late, || false));
    }

    #[test]
    fn moving_time_a_process_not_running_or_a_paused_one_starts_the_wait_over() {
        let t0 = Instant::now();
        let past = |k: u32| t0 + (STALL + Duration::from_secs(1)) * k;
        let mut w = Stall::new(t0);
        assert!(w.sim_time(Some(1), past(1)));
        assert!(!w.stuck(true, past(1), || false));
        // A restart (someone not running) explains a still clock.
        assert!(!w.stuck(false, past(2), || false));
        assert!(!w.stuck(true, past(2), || false));
        // A paused process holds the swarm up on purpose: asked, and the wait restarts.
        assert!(!w.stuck(true, past(3), || true));
        assert!(!w.stuck(true, past(3), || false));
        assert!(w.stuck(true, past(4), || false));
    }
}
