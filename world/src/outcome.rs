//! The run's totals as the world process keeps them across its restarts: where its
//! loop starts (step 0, or a dead world's last state), the commands it missed or
//! refused, and what it publishes and reports from them. A replacement world takes
//! the totals up from the state header the dead one last published; the final
//! report (`world.json`) is built from them and the world.

use crate::World;
use swarm::msg::{Header, WorldStateHeader, SENDER_WORLD};
use swarm::report::{FinalPose, PerceptionReport, WorldReport};
use swarm::resume::WorldResume;
use swarm::time::{ns_to_s, s_to_ns};

/// Where the loop starts: step 0, or the step of a resumed state and the run's
/// totals so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Start {
    /// The first step the loop publishes.
    pub step: u64,
    /// Totals of the worlds before this one.
    pub missed_commands: u64,
    /// Totals of the worlds before this one.
    pub bad_commands: u64,
}

impl Start {
    /// Where a replacement takes up the state `from` (its step and totals).
    pub fn resuming(from: &WorldResume) -> Start {
        Start {
            step: from.header.header.seq,
            missed_commands: from.header.missed_commands,
            bad_commands: from.header.bad_commands,
        }
    }
}

/// How often the world logs a malformed command: the first ones say what is wrong;
/// after these, a flood of them would drown the log.
pub const BAD_COMMANDS_LOGGED: u64 = 10;

/// The run's totals (over every restart of the world).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outcome {
    /// The last step published.
    pub steps: u64,
    /// Lockstep: commands that did not come within the bounded wait.
    pub missed_commands: u64,
    /// Commands rejected as malformed (NaN, unknown kind).
    pub bad_commands: u64,
    /// The loop was ended by a termination signal before the run's end.
    pub terminated_early: bool,
}

impl Outcome {
    /// The totals at `start`.
    pub fn from(start: Start) -> Outcome {
        Outcome {
            steps: start.step,
            missed_commands: start.missed_commands,
            bad_commands: start.bad_commands,
            terminated_early: false,
        }
    }

    /// Counts a malformed command; true when it is one of the first that are logged.
    pub fn bad_command(&mut self) -> bool {
        self.bad_commands += 1;
        self.bad_commands <= BAD_COMMANDS_LOGGED
    }

    /// The header of `world`'s state at `step` (`last`: the run's last), carrying the
    /// totals for a replacement world and the supervisor's `status`.
    pub fn state_header(&self, world: &World, step: u64, last: bool) -> WorldStateHeader {
        WorldStateHeader {
            header: Header::new(step, s_to_ns(world.time_s()), SENDER_WORLD),
            contacts: world.contacts(),
            min_separation_m: world.min_separation_m(),
            max_overlap_m: world.max_overlap_m(),
            missed_commands: self.missed_commands,
            bad_commands: self.bad_commands,
            last: u32::from(last),
            restarts: world.restarts(),
        }
    }

    /// `world.json`: the final truth and totals, for the supervisor's summary.
    pub fn report(&self, world: &World) -> WorldReport {
        let truth: Vec<_> = (0..world.len()).filter_map(|i| world.truth(i)).collect();
        WorldReport {
            sim_time_s: ns_to_s(s_to_ns(world.time_s())),
            steps: self.steps,
            contacts: world.contacts(),
            min_separation_m: swarm::report::separation(world.min_separation_m()),
            max_overlap_m: world.max_overlap_m(),
            missed_commands: self.missed_commands,
            bad_commands: self.bad_commands,
            terminated_early: self.terminated_early,
            restarts: world.restarts(),
            robots: truth.iter().map(FinalPose::of).collect(),
            perception: world
                .sensing()
                .is_some()
                .then(|| PerceptionReport::of(&truth)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::{create, field, spec};

    fn world() -> World {
        let robots = [
            spec(1, 1.0, 1.0, 0.0, create()),
            spec(2, 2.0, 1.0, 0.0, create()),
        ];
        World::new(7, &field(4.0, 3.0), &robots, 500.0)
    }

    #[test]
    fn a_replacement_takes_the_totals_up_from_the_last_state_published() {
        let w = world();
        let mut before = Outcome::from(Start::default());
        before.missed_commands = 4;
        for _ in 0..3 {
            before.bad_command();
        }
        let last = WorldResume {
            header: before.state_header(&w, 120, false),
            robots: (0..w.len()).filter_map(|i| w.truth(i)).collect(),
        };
        let start = Start::resuming(&last);
        assert_eq!(
            start,
            Start {
                step: 120,
                missed_commands: 4,
                bad_commands: 3
            }
        );
        let after = Outcome::from(start);
        assert_eq!(
            (after.steps, after.missed_commands, after.bad_commands),
            (120, 4, 3)
        );
        assert!(!after.terminated_early);
    }

    #[test]
    fn only_the_first_malformed_commands_are_logged_every_one_counted() {
        let mut o = Outcome::default();
        let logged = (0..25).filter(|_| o.bad_command()).count() as u64;
        assert_eq!((logged, o.bad_commands), (BAD_COMMANDS_LOGGED, 25));
    }

    #[test]
    fn the_report_has_every_robot_and_the_totals() {
        let w = world();
        let o = Outcome {
            steps: 9,
            missed_commands: 1,
            bad_commands: 2,
            terminated_early: true,
        };
        let r = o.report(&w);
        assert_eq!((r.steps, r.missed_commands, r.bad_commands), (9, 1, 2));
        assert!(r.terminated_early);
        let ids: Vec<u32> = r.robots.iter().map(|p| p.id).collect();
        assert_eq!(ids, [1, 2]);
        let h = o.state_header(&w, 9, true);
        assert_eq!((h.header.seq, h.last, h.bad_commands), (9, 1, 2));
        assert_eq!(h.header.sender, SENDER_WORLD);
    }
}
