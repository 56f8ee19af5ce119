//! What the supervisor does when a process ends: a pure decision from the process's
//! restart policy, its recent restarts, how its life ended and what was asked of it
//! by hand. The loop (`supervise.rs`) gathers the inputs, calls [`decide`] and
//! carries the decision out (logging, launching, ending the run).
//!
//! The order of the rules is the order of `ARCHITECTURE.md`'s "a death is handled":
//! a run that is ending restarts nothing; a stop asked by hand keeps the process
//! down; a restart asked by hand is always honoured; then the policy: the kind of
//! restart, the intensity window (too many restarts within it: given up), and the
//! back-off (reset after a stable life). Around it, the smaller decisions of a
//! death: where the run is ([`RunPhase::of`]), how a process the supervisor did not
//! start ended ([`adopted_exit`]), whether a child gave way to a holder of its name
//! ([`gave_way`]), and what a replacement takes up ([`resume`]).

use std::collections::VecDeque;
use std::time::{Duration, Instant};
use swarm::process::Process;
use swarm::run::EXIT_ALREADY_RUNNING;
use swarm::topology::{GiveUp, Policy, Restart};

/// What `supervisor restart` or `stop` asked of the live process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Asked {
    Nothing,
    Restart,
    Stop,
}

/// Where the run is when a process ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunPhase {
    /// The swarm has not been started yet: a death ends the start.
    Starting,
    /// Running.
    Running,
    /// The world published the run's last state: nothing is restarted any more, and
    /// the world leaving completes the run.
    LastState,
    /// The run is being ended (shutdown, a signal, a process given up).
    Ending,
}

impl RunPhase {
    /// `started`: the swarm was started; `end_asked`: shutdown, a signal or a give-up
    /// that ends the run; `last_state`: the world published the run's last state.
    /// Not started wins over the rest: a death then ends the start, whatever else.
    pub fn of(started: bool, end_asked: bool, last_state: bool) -> RunPhase {
        if !started {
            RunPhase::Starting
        } else if end_asked {
            RunPhase::Ending
        } else if last_state {
            RunPhase::LastState
        } else {
            RunPhase::Running
        }
    }
}

/// How a process the supervisor did not start ended, as far as it can tell: its
/// exit status went to its own parent. `killed`: it had to be SIGKILLed after the
/// `grace`; `left_when_asked`: it was asked to leave (a verb, or the run ending).
/// Returns the reason logged and whether it counts as a success.
pub fn adopted_exit(killed: bool, left_when_asked: bool, grace: Duration) -> (String, bool) {
    if killed {
        let reason = format!(
            "killed by SIGKILL after the grace of {:.0} s (started by hand)",
            grace.as_secs_f64()
        );
        return (reason, false);
    }
    let reason = "ended (started by hand: its exit status went to its own parent)";
    (reason.to_string(), left_when_asked)
}

/// A child the supervisor started (`our_child`) that exited with `code`
/// [`EXIT_ALREADY_RUNNING`] found its name held by a process started by hand: the
/// holder is adopted in its place, and the policy is not asked.
pub fn gave_way(code: Option<i32>, our_child: bool) -> bool {
    our_child && code == Some(i32::from(EXIT_ALREADY_RUNNING))
}

/// What a process takes up when it starts (`--resume FILE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resume {
    /// The last world state the supervisor read.
    World,
    /// The camera's totals from its newest frame.
    Camera,
}

/// Whether `process` resumes: a world that died before takes up the newest state
/// (`have_state`); a camera takes up its totals whenever a frame was seen
/// (`have_frame`); agents start from nothing and localise.
pub fn resume(
    process: Process,
    died_before: bool,
    have_state: bool,
    have_frame: bool,
) -> Option<Resume> {
    match process {
        Process::World if died_before && have_state => Some(Resume::World),
        Process::Camera if have_frame => Some(Resume::Camera),
        _ => None,
    }
}

/// How a life ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Death {
    /// Exit status 0 (a process the supervisor did not start: it left when asked).
    pub success: bool,
    /// How long the life lasted.
    pub uptime: Duration,
    /// What was asked of it by hand.
    pub asked: Asked,
    /// It is the world: without a world there is no run.
    pub world: bool,
    pub run: RunPhase,
}

/// One process's automatic restarts: what the back-off and the intensity window
/// count.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Restarts {
    /// Automatic restarts since the last stable life (the back-off's exponent).
    pub consecutive: u32,
    /// When the automatic restarts within the intensity window happened.
    pub recent: VecDeque<Instant>,
}

impl Restarts {
    /// A restart by hand clears the limits: the user knows best.
    pub fn clear(&mut self) {
        self.consecutive = 0;
        self.recent.clear();
    }
}

/// What to do with a process that ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Decision {
    /// The run is over or ending: it stays down. `completes_run`: the world left after
    /// the run's last state, so the run is complete.
    Ends { completes_run: bool },
    /// Stopped by hand: it stays down until started.
    Stopped,
    /// A restart asked by hand: at once, whatever the limits.
    RestartAsked,
    /// Its policy does not restart this exit. `ends_run`: it is the world.
    StaysDown { ends_run: bool },
    /// Restarted `restarts` times within the window already: given up.
    GivenUp { restarts: usize, ends_run: bool },
    /// Restart after `delay` (zero: at once).
    Restart { delay: Duration },
}

/// The decision on a death at `now`; `restarts` is updated for an automatic restart.
pub fn decide(policy: &Policy, restarts: &mut Restarts, death: &Death, now: Instant) -> Decision {
    match death.run {
        RunPhase::Starting | RunPhase::Ending => {
            return Decision::Ends {
                completes_run: false,
            }
        }
        RunPhase::LastState => {
            return Decision::Ends {
                completes_run: death.world,
            }
        }
        RunPhase::Running => {}
    }
    match death.asked {
        Asked::Stop => return Decision::Stopped,
        Asked::Restart => return Decision::RestartAsked,
        Asked::Nothing => {}
    }
    let restart = match policy.restart {
        Restart::Always => true,
        Restart::OnFailure => !death.success,
        Restart::Never => false,
    };
    if !restart {
        // `supervisor stop world` pauses the run instead (asked, above).
        return Decision::StaysDown {
            ends_run: death.world,
        };
    }
    let window = Duration::from_secs_f64(policy.intensity.window_s);
    while restarts
        .recent
        .front()
        .is_some_and(|t| now.duration_since(*t) > window)
    {
        restarts.recent.pop_front();
    }
    if restarts.recent.len() >= policy.intensity.max_restarts as usize {
        return Decision::GivenUp {
            restarts: restarts.recent.len(),
            ends_run: policy.on_give_up == GiveUp::EndRun,
        };
    }
    if death.uptime.as_secs_f64() >= policy.backoff.reset_after_s {
        restarts.consecutive = 0;
    }
    let delay = policy.backoff.delay_s(restarts.consecutive).max(0.0);
    restarts.consecutive += 1;
    restarts.recent.push_back(now);
    Decision::Restart {
        delay: Duration::from_secs_f64(delay),
    }
}

/// One test per case of `ARCHITECTURE.md`'s "a death is handled" and the README's
/// supervision section.
#[cfg(test)]
mod tests {
    use super::*;
    use swarm::topology::{Backoff, Intensity, DEFAULT_POLICY, DEFAULT_WORLD_POLICY};

    fn death(success: bool, uptime_s: f64) -> Death {
        Death {
            success,
            uptime: Duration::from_secs_f64(uptime_s),
            asked: Asked::Nothing,
            world: false,
            run: RunPhase::Running,
        }
    }

    fn killed() -> Death {
        death(false, 1.0)
    }

    fn policy(restart: Restart) -> Policy {
        Policy {
            restart,
            ..DEFAULT_POLICY
        }
    }

    /// A policy whose every restart is used up within its window.
    fn used_up(r: &mut Restarts, now: Instant) -> Policy {
        let p = Policy {
            intensity: Intensity {
                max_restarts: 2,
                window_s: 60.0,
            },
            ..policy(Restart::Always)
        };
        r.recent.extend([now, now]);
        p
    }

    fn delay_s(d: Decision) -> f64 {
        match d {
            Decision::Restart { delay } => delay.as_secs_f64(),
            other => panic!("expected a restart, got {other:?}"),
        }
    }

    const ENDS: Decision = Decision::Ends {
        completes_run: false,
    };

    #[test]
    fn the_run_phase_puts_a_start_first_then_an_end_asked_then_the_last_state() {
        assert_eq!(RunPhase::of(false, true, true), RunPhase::Starting);
        assert_eq!(RunPhase::of(true, true, true), RunPhase::Ending);
        assert_eq!(RunPhase::of(true, false, true), RunPhase::LastState);
        assert_eq!(RunPhase::of(true, false, false), RunPhase::Running);
    }

    #[test]
    fn a_death_before_the_swarm_started_ends_the_start() {
        let mut r = Restarts::default();
        let d = Death {
            run: RunPhase::Starting,
            ..killed()
        };
        let p = policy(Restart::Always);
        assert_eq!(decide(&p, &mut r, &d, Instant::now()), ENDS);
        assert_eq!(r, Restarts::default(), "nothing counted");
    }

    #[test]
    fn a_death_during_shutdown_restarts_nothing_not_even_a_restart_asked() {
        let mut r = Restarts::default();
        let p = policy(Restart::Always);
        for asked in [Asked::Nothing, Asked::Restart, Asked::Stop] {
            for world in [false, true] {
                let d = Death {
                    run: RunPhase::Ending,
                    asked,
                    world,
                    ..killed()
                };
                assert_eq!(decide(&p, &mut r, &d, Instant::now()), ENDS);
            }
        }
        assert_eq!(r, Restarts::default(), "nothing counted");
    }

    #[test]
    fn after_the_last_state_nothing_restarts_and_the_world_leaving_completes_the_run() {
        let mut r = Restarts::default();
        let now = Instant::now();
        let agent = Death {
            run: RunPhase::LastState,
            ..killed()
        };
        let world = Death {
            world: true,
            ..agent
        };
        let p = policy(Restart::Always);
        assert_eq!(decide(&p, &mut r, &agent, now), ENDS);
        assert_eq!(
            decide(&p, &mut r, &world, now),
            Decision::Ends {
                completes_run: true
            }
        );
        assert_eq!(r, Restarts::default(), "nothing counted");
    }

    #[test]
    fn a_stop_by_hand_keeps_it_down_whatever_its_policy() {
        let mut r = Restarts::default();
        let stop = Death {
            asked: Asked::Stop,
            ..killed()
        };
        for kind in [Restart::Always, Restart::OnFailure, Restart::Never] {
            let got = decide(&policy(kind), &mut r, &stop, Instant::now());
            assert_eq!(got, Decision::Stopped, "{kind:?}");
        }
        assert_eq!(r, Restarts::default(), "a stop is not counted");
    }

    #[test]
    fn a_restart_by_hand_is_honoured_past_the_limits_and_not_counted() {
        let now = Instant::now();
        let mut r = Restarts::default();
        let full = used_up(&mut r, now);
        let before = r.clone();
        let restart = Death {
            asked: Asked::Restart,
            ..killed()
        };
        for p in [full, policy(Restart::Never)] {
            assert_eq!(decide(&p, &mut r, &restart, now), Decision::RestartAsked);
        }
        assert_eq!(r, before, "a restart by hand is not counted");
    }

    #[test]
    fn a_restart_by_hand_clears_the_count() {
        let mut r = Restarts::default();
        let t0 = Instant::now();
        for _ in 0..3 {
            decide(&DEFAULT_POLICY, &mut r, &killed(), t0);
        }
        r.clear();
        assert_eq!(r, Restarts::default());
        assert_eq!(delay_s(decide(&DEFAULT_POLICY, &mut r, &killed(), t0)), 0.0);
    }

    #[test]
    fn restart_always_brings_a_clean_exit_back_too() {
        let mut r = Restarts::default();
        let p = policy(Restart::Always);
        for d in [death(true, 1.0), death(false, 1.0)] {
            let got = decide(&p, &mut r, &d, Instant::now());
            assert!(matches!(got, Decision::Restart { .. }), "{d:?}: {got:?}");
        }
        assert_eq!(r.recent.len(), 2, "both counted");
    }

    #[test]
    fn restart_on_failure_brings_back_a_failure_and_leaves_a_clean_exit_down() {
        let mut r = Restarts::default();
        let p = policy(Restart::OnFailure);
        let now = Instant::now();
        assert_eq!(
            decide(&p, &mut r, &death(true, 1.0), now),
            Decision::StaysDown { ends_run: false }
        );
        assert_eq!(r, Restarts::default(), "a clean exit is not counted");
        assert!(matches!(
            decide(&p, &mut r, &death(false, 1.0), now),
            Decision::Restart { .. }
        ));
    }

    #[test]
    fn restart_never_leaves_every_exit_down() {
        let mut r = Restarts::default();
        let p = policy(Restart::Never);
        for d in [death(true, 1.0), death(false, 1.0)] {
            assert_eq!(
                decide(&p, &mut r, &d, Instant::now()),
                Decision::StaysDown { ends_run: false },
                "{d:?}"
            );
        }
        assert_eq!(r, Restarts::default());
    }

    #[test]
    fn a_world_that_stays_down_ends_the_run_whatever_its_give_up_setting() {
        let mut r = Restarts::default();
        let world = Death {
            world: true,
            ..death(true, 1.0)
        };
        for on_give_up in [GiveUp::Continue, GiveUp::EndRun] {
            let p = Policy {
                on_give_up,
                ..DEFAULT_WORLD_POLICY
            };
            assert_eq!(
                decide(&p, &mut r, &world, Instant::now()),
                Decision::StaysDown { ends_run: true }
            );
        }
    }

    #[test]
    fn the_first_restart_is_at_once_and_counted() {
        let mut r = Restarts::default();
        let now = Instant::now();
        assert_eq!(
            decide(&DEFAULT_POLICY, &mut r, &killed(), now),
            Decision::Restart {
                delay: Duration::ZERO
            }
        );
        assert_eq!((r.consecutive, r.recent.len()), (1, 1));
    }

    #[test]
    fn back_off_grows_by_its_factor_up_to_its_maximum() {
        // The defaults: 0, then 0.1, 0.2, 0.4 ... 5 s.
        let mut r = Restarts::default();
        let p = Policy {
            intensity: Intensity {
                max_restarts: 100,
                window_s: 60.0,
            },
            ..DEFAULT_POLICY
        };
        let t0 = Instant::now();
        let delays: Vec<f64> = (0..9)
            .map(|i| delay_s(decide(&p, &mut r, &killed(), t0 + Duration::from_secs(i))))
            .collect();
        let want = [0.0, 0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 5.0, 5.0];
        for (got, want) in delays.iter().zip(want) {
            assert!((got - want).abs() < 1e-9, "{delays:?}");
        }
        assert_eq!(r.consecutive, 9);
    }

    #[test]
    fn a_life_of_reset_after_starts_the_back_off_over() {
        let p = Policy {
            backoff: Backoff {
                first_s: 0.5,
                next_s: 1.0,
                factor: 2.0,
                max_s: 30.0,
                reset_after_s: 10.0,
            },
            ..DEFAULT_POLICY
        };
        let mut r = Restarts::default();
        let t0 = Instant::now();
        assert_eq!(delay_s(decide(&p, &mut r, &death(false, 1.0), t0)), 0.5);
        assert_eq!(delay_s(decide(&p, &mut r, &death(false, 9.9), t0)), 1.0);
        assert_eq!(delay_s(decide(&p, &mut r, &death(false, 9.9), t0)), 2.0);
        // Up exactly reset_after: a stable life, the count starts over.
        assert_eq!(delay_s(decide(&p, &mut r, &death(false, 10.0), t0)), 0.5);
        assert_eq!(delay_s(decide(&p, &mut r, &death(false, 0.1), t0)), 1.0);
    }

    #[test]
    fn one_restart_more_than_the_intensity_within_its_window_gives_up() {
        let p = Policy {
            intensity: Intensity {
                max_restarts: 3,
                window_s: 60.0,
            },
            on_give_up: GiveUp::EndRun,
            ..DEFAULT_POLICY
        };
        let mut r = Restarts::default();
        let t0 = Instant::now();
        let at = |s: u64| t0 + Duration::from_secs(s);
        for s in [0, 10, 20] {
            assert!(matches!(
                decide(&p, &mut r, &killed(), at(s)),
                Decision::Restart { .. }
            ));
        }
        assert_eq!(
            decide(&p, &mut r, &killed(), at(30)),
            Decision::GivenUp {
                restarts: 3,
                ends_run: true
            }
        );
        // Sixty seconds after the first (not more): it still counts.
        assert!(matches!(
            decide(&p, &mut r, &killed(), at(60)),
            Decision::GivenUp { restarts: 3, .. }
        ));
        // Past the window, the first falls out of it: one restart allowed again.
        assert!(matches!(
            decide(&p, &mut r, &killed(), at(61)),
            Decision::Restart { .. }
        ));
        assert_eq!(r.recent.len(), 3);
        assert!(matches!(
            decide(&p, &mut r, &killed(), at(62)),
            Decision::GivenUp { ends_run: true, .. }
        ));
    }

    #[test]
    fn a_process_given_up_under_continue_leaves_the_run_going() {
        let p = Policy {
            intensity: Intensity {
                max_restarts: 0,
                window_s: 600.0,
            },
            ..DEFAULT_POLICY
        };
        let mut r = Restarts::default();
        assert_eq!(
            decide(&p, &mut r, &killed(), Instant::now()),
            Decision::GivenUp {
                restarts: 0,
                ends_run: false
            }
        );
    }

    #[test]
    fn a_world_given_up_ends_the_run_by_default() {
        let now = Instant::now();
        let mut r = Restarts::default();
        r.recent.extend(std::iter::repeat_n(
            now,
            DEFAULT_WORLD_POLICY.intensity.max_restarts as usize,
        ));
        let world = Death {
            world: true,
            ..killed()
        };
        assert_eq!(
            decide(&DEFAULT_WORLD_POLICY, &mut r, &world, now),
            Decision::GivenUp {
                restarts: 10,
                ends_run: true
            }
        );
    }

    #[test]
    fn an_adopted_process_that_left_when_asked_ended_well_and_one_that_ended_unasked_failed() {
        let grace = Duration::from_secs(2);
        let (reason, success) = adopted_exit(false, true, grace);
        assert_eq!(
            reason,
            "ended (started by hand: its exit status went to its own parent)"
        );
        assert!(success);
        // Unasked, its end is a failure: an on-failure policy brings it back.
        let (_, success) = adopted_exit(false, false, grace);
        assert!(!success);
        let d = death(success, 1.0);
        let got = decide(
            &DEFAULT_POLICY,
            &mut Restarts::default(),
            &d,
            Instant::now(),
        );
        assert!(matches!(got, Decision::Restart { .. }), "{got:?}");
    }

    #[test]
    fn an_adopted_process_killed_after_the_grace_failed_even_when_asked() {
        assert_eq!(
            adopted_exit(true, true, Duration::from_secs(2)),
            (
                "killed by SIGKILL after the grace of 2 s (started by hand)".to_string(),
                false
            )
        );
    }

    #[test]
    fn a_child_that_found_its_name_held_gives_way_to_the_holder() {
        let held = Some(i32::from(EXIT_ALREADY_RUNNING));
        assert!(gave_way(held, true));
        assert!(!gave_way(held, false), "an adopted process has no status");
        assert!(!gave_way(Some(1), true));
        assert!(!gave_way(None, true));
    }

    #[test]
    fn a_world_that_died_resumes_its_last_state_and_a_camera_its_totals() {
        assert_eq!(
            resume(Process::World, true, true, true),
            Some(Resume::World)
        );
        assert_eq!(
            resume(Process::World, false, true, true),
            None,
            "a first start"
        );
        assert_eq!(
            resume(Process::World, true, false, true),
            None,
            "no state read"
        );
        assert_eq!(
            resume(Process::Camera, false, false, true),
            Some(Resume::Camera)
        );
        assert_eq!(resume(Process::Camera, true, true, false), None);
        assert_eq!(resume(Process::Agent(1), true, true, true), None);
    }
}
