//! Radio: the Bluetooth link that carries each command to its robot.
//!
//! A command is lost with probability `loss`; otherwise it arrives after
//! `delay_s + |N(0, jitter_s)|`, so `delay_s` is the link's floor latency. The
//! link is a serial stream (RFCOMM): commands never overtake each other, so an
//! arrival is never earlier than the one before it.

use crate::Command;
use std::collections::VecDeque;
use swarm::rng::Stream;
use swarm::topology::RadioParams;

/// One robot's end of the link.
#[derive(Debug, Clone)]
pub(crate) struct Radio {
    delay_s: f64,
    jitter_s: f64,
    loss: f64,
    stream: Stream,
    /// In flight: (arrival time, command), arrivals non-decreasing.
    in_flight: VecDeque<(f64, Command)>,
    last_arrival_s: f64,
}

/// Slack for comparing times that are sums of substeps.
const TIME_EPS_S: f64 = 1e-9;

fn finite_non_negative(x: f64) -> f64 {
    if x.is_finite() {
        x.max(0.0)
    } else {
        0.0
    }
}

impl Radio {
    /// A link with these parameters (NaN, infinite or negative values clamp to 0,
    /// loss to [0, 1]) drawing from `stream`.
    pub(crate) fn new(params: &RadioParams, stream: Stream) -> Radio {
        Radio {
            delay_s: finite_non_negative(params.delay_s),
            jitter_s: finite_non_negative(params.jitter_s),
            loss: if params.loss.is_nan() {
                0.0
            } else {
                params.loss.clamp(0.0, 1.0)
            },
            stream,
            in_flight: VecDeque::with_capacity(8),
            last_arrival_s: f64::NEG_INFINITY,
        }
    }

    /// Sends `cmd` at time `now_s`. Draws: one uniform for the loss (if `loss >
    /// 0`), then one normal for the jitter (if `jitter_s > 0`, and the command
    /// was not lost).
    pub(crate) fn send(&mut self, now_s: f64, cmd: Command) {
        if self.stream.chance(self.loss) {
            return;
        }
        let jitter = self.stream.gaussian(0.0, self.jitter_s).abs();
        let arrival = (now_s + self.delay_s + jitter).max(self.last_arrival_s);
        self.last_arrival_s = arrival;
        self.in_flight.push_back((arrival, cmd));
    }

    /// The newest command that has arrived by `now_s`, if any; it and every
    /// older one leave the link.
    pub(crate) fn take_latest(&mut self, now_s: f64) -> Option<Command> {
        let mut latest = None;
        while let Some(&(arrival, cmd)) = self.in_flight.front() {
            if arrival > now_s + TIME_EPS_S {
                break;
            }
            latest = Some(cmd);
            self.in_flight.pop_front();
        }
        latest
    }

    /// When the oldest command in flight arrives (infinite if none).
    pub(crate) fn next_arrival(&self) -> f64 {
        self.in_flight
            .front()
            .map_or(f64::INFINITY, |&(arrival, _)| arrival)
    }

    /// Forgets everything in flight (the world stopped the robot itself).
    pub(crate) fn clear(&mut self) {
        self.in_flight.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(delay_s: f64, jitter_s: f64, loss: f64) -> Radio {
        Radio::new(
            &RadioParams {
                delay_s,
                jitter_s,
                loss,
            },
            Stream::new(11, "world", "radio/1"),
        )
    }

    fn stop_at(r: &mut Radio, t: f64) -> bool {
        r.take_latest(t).is_some()
    }

    #[test]
    fn delay_holds_a_command_back() {
        let mut r = link(0.05, 0.0, 0.0);
        r.send(1.0, Command::Stop);
        assert!(!stop_at(&mut r, 1.049));
        assert!(stop_at(&mut r, 1.05));
        assert!(!stop_at(&mut r, 2.0), "taken once");
    }

    #[test]
    fn latest_arrived_wins() {
        let mut r = link(0.0, 0.0, 0.0);
        r.send(
            0.0,
            Command::Wheels {
                left_m_s: 0.1,
                right_m_s: 0.1,
            },
        );
        r.send(
            0.0,
            Command::Wheels {
                left_m_s: 0.2,
                right_m_s: 0.2,
            },
        );
        assert_eq!(
            r.take_latest(0.0),
            Some(Command::Wheels {
                left_m_s: 0.2,
                right_m_s: 0.2
            })
        );
    }

    #[test]
    fn jitter_never_reorders_or_arrives_early() {
        let mut r = link(0.02, 0.01, 0.0);
        for k in 0..1000 {
            r.send(k as f64 * 1e-3, Command::Stop);
        }
        let arrivals: Vec<f64> = r.in_flight.iter().map(|a| a.0).collect();
        assert!(arrivals.windows(2).all(|w| w[0] <= w[1]));
        for (k, a) in arrivals.iter().enumerate() {
            assert!(*a >= k as f64 * 1e-3 + 0.02);
        }
        // and the jitter did something: not every delay is the floor
        assert!(arrivals
            .iter()
            .enumerate()
            .any(|(k, a)| *a > k as f64 * 1e-3 + 0.025));
    }

    #[test]
    fn loss_rate_and_determinism() {
        let mut a = link(0.0, 0.0, 0.3);
        let mut b = link(0.0, 0.0, 0.3);
        let n = 10_000;
        let mut kept = 0;
        for k in 0..n {
            a.send(k as f64, Command::Stop);
            b.send(k as f64, Command::Stop);
            let (ga, gb) = (stop_at(&mut a, k as f64), stop_at(&mut b, k as f64));
            assert_eq!(ga, gb, "same stream, same fate");
            kept += usize::from(ga);
        }
        // 7000 expected, binomial sd 46
        assert!((6800..7200).contains(&kept), "kept {kept}");
    }

    #[test]
    fn bad_parameters_clamp() {
        let mut r = link(f64::NAN, -1.0, 7.0);
        r.send(0.0, Command::Stop);
        assert!(!stop_at(&mut r, 10.0), "loss clamps to 1: all lost");
        let mut r = link(-1.0, f64::INFINITY, f64::NAN);
        r.send(0.0, Command::Stop);
        assert!(stop_at(&mut r, 0.0), "no delay, no loss");
    }
}
