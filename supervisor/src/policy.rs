//! What the supervisor does when a process ends: a pure decision from the process's
//! restart policy, its recent restarts, how its life ended and what was asked of it
//! by hand. The loop (`supervise.rs`) gathers the inputs, calls [`decide`] and
//! carries the decision out (logging, launching, ending the run).
//!
//! The order of the rules is the order of `ARCHITECTURE.md`'s "a death is handled":
//! a run that is ending restarts nothing; a stop asked by hand keeps the process
//! down; a restart asked by hand is always honoured; then the policy: the kind of
//! restart, the intensity window (too many restarts within it: given up), and the
//! back-off (reset after a stable life).

use std::collections::VecDeque;
use std::time::{Duration, Instant};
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

    fn delay_s(d: Decision) -> f64 {
        match d {
            Decision::Restart { delay } => delay.as_secs_f64(),
            other => panic!("expected a restart, got {other:?}"),
        }
    }

    #[test]
    fn a_run_that_is_ending_restarts_nothing_and_the_world_leaving_last_completes_it() {
        let mut r = Restarts::default();
        let now = Instant::now();
        for run in [RunPhase::Starting, RunPhase::Ending] {
            let d = Death { run, ..killed() };
            assert_eq!(
                decide(&DEFAULT_POLICY, &mut r, &d, now),
                Decision::Ends {
                    completes_run: false
                }
            );
        }
        let agent = Death {
            run: RunPhase::LastState,
            ..killed()
        };
        let world = Death {
            world: true,
            ..agent
        };
        let p = policy(Restart::Always);
        assert_eq!(
            decide(&p, &mut r, &agent, now),
            Decision::Ends {
                completes_run: false
            }
        );
        assert_eq!(
            decide(&p, &mut r, &world, now),
            Decision::Ends {
                completes_run: true
            }
        );
        assert_eq!(r, Restarts::default(), "nothing counted");
    }

    #[test]
    fn what_was_asked_by_hand_wins_over_the_policy_and_its_limits() {
        let now = Instant::now();
        let never = Policy {
            restart: Restart::Never,
            intensity: Intensity {
                max_restarts: 0,
                window_s: 60.0,
            },
            ..DEFAULT_POLICY
        };
        let mut r = Restarts::default();
        let stop = Death {
            asked: Asked::Stop,
            ..killed()
        };
        assert_eq!(decide(&never, &mut r, &stop, now), Decision::Stopped);
        let restart = Death {
            asked: Asked::Restart,
            ..killed()
        };
        assert_eq!(
            decide(&never, &mut r, &restart, now),
            Decision::RestartAsked
        );
        assert_eq!(r, Restarts::default(), "a restart by hand is not counted");
    }

    #[test]
    fn the_kind_of_restart_decides_which_exits_come_back() {
        let now = Instant::now();
        let mut r = Restarts::default();
        let clean = death(true, 1.0);
        let failed = death(false, 1.0);
        let cases = [
            (Restart::Always, clean, true),
            (Restart::Always, failed, true),
            (Restart::OnFailure, clean, false),
            (Restart::OnFailure, failed, true),
            (Restart::Never, clean, false),
            (Restart::Never, failed, false),
        ];
        for (kind, d, back) in cases {
            let got = decide(&policy(kind), &mut r, &d, now);
            assert_eq!(
                matches!(got, Decision::Restart { .. }),
                back,
                "{kind:?} {d:?}: {got:?}"
            );
            if !back {
                assert_eq!(got, Decision::StaysDown { ends_run: false });
            }
        }
        // A world that stays down ends the run, whatever its give-up setting.
        let world = Death {
            world: true,
            ..clean
        };
        assert_eq!(
            decide(&DEFAULT_WORLD_POLICY, &mut r, &world, now),
            Decision::StaysDown { ends_run: true }
        );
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
    fn no_restart_allowed_gives_up_the_first_death_and_the_run_goes_on() {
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
    fn a_restart_by_hand_clears_the_count() {
        let mut r = Restarts::default();
        let t0 = Instant::now();
        for _ in 0..3 {
            decide(&DEFAULT_POLICY, &mut r, &killed(), t0);
        }
        r.clear();
        assert_eq!(delay_s(decide(&DEFAULT_POLICY, &mut r, &killed(), t0)), 0.0);
    }
}
