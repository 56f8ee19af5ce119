//! What each control verb does and answers. The verbs act on the supervisor
//! through [`Supervised`], a handful of operations on its processes by index, so
//! that their rules (what is refused, and with which words) are tested here against
//! a fake, without processes; `supervise/control.rs` implements it on the real thing.

use super::protocol::{Request, Response, Row};
use super::socket::Server;
use crate::children::signal_name;
use crate::policy::Asked;
use crate::profile::Report;
use std::path::PathBuf;
use std::sync::Arc;

/// What the verbs need of the supervisor. A process is named by its index in
/// [`Supervised::names`].
pub trait Supervised {
    /// Every process's name, in the run's order.
    fn names(&self) -> Vec<&str>;
    /// The live process's pid, if one is up.
    fn live_pid(&self, i: usize) -> Option<u32>;
    /// Sends `signal` to the live process.
    fn signal(&self, i: usize, signal: i32) -> std::io::Result<()>;
    /// The run's last state was published: nothing is (re)started any more.
    fn ending(&self) -> bool;
    /// Forgets the process's automatic restarts: a user's start is never refused.
    fn clear_limits(&mut self, i: usize);
    /// Asks the live process to leave (SIGTERM, SIGKILL after the grace), and what
    /// to do once it has.
    fn ask_to_leave(&mut self, i: usize, asked: Asked);
    /// Starts the process, asked by hand.
    fn start_by_hand(&mut self, i: usize) -> anyhow::Result<()>;
    /// Keeps a process that is down from being started again; returns the state it
    /// was in.
    fn keep_down(&mut self, i: usize) -> String;
    /// Ends the run as Ctrl-C would.
    fn shut_down(&mut self);
    fn run_dir(&self) -> PathBuf;
    fn sim_time_s(&self) -> f64;
    /// Every process's `status` row.
    fn rows(&self) -> Vec<Row>;
    /// The run's latency profile so far.
    fn latency(&mut self, recent: bool) -> anyhow::Result<Report>;
    /// Publishes a driver command; what was sent, or why not.
    fn drive(&mut self, d: Drive) -> Result<String, String>;
}

/// `supervisor drive`'s request, as the verb hands it on.
#[derive(Debug, Clone, PartialEq)]
pub struct Drive {
    pub formation: String,
    pub law: Option<String>,
    pub radius: Option<String>,
    pub at_s: Option<f64>,
}

/// What `supervisor drive` asks, checked against the run: the kind, the law (line
/// and circle: named, else the topology's own when of the shape, else the modified
/// one), the radius (metres) and when (`at_ns`, 0: at once). `now_s`: the newest
/// state's simulated time.
pub fn drive_command(
    d: &Drive,
    topo: &swarm::topology::Topology,
    now_s: f64,
) -> Result<
    (
        swarm::msg::GoalKind,
        Option<swarm::topology::Law>,
        Option<f64>,
        u64,
    ),
    String,
> {
    use swarm::msg::GoalKind;
    use swarm::topology::{Drive as D, Law};
    let names: Vec<&str> = D::NAMES.iter().map(|(n, _)| *n).collect();
    let Some(f) = D::NAMES
        .iter()
        .find(|(n, _)| *n == d.formation)
        .map(|(_, f)| *f)
    else {
        return Err(format!(
            "unknown formation {:?}: one of {}",
            d.formation,
            names.join(", ")
        ));
    };
    let own = topo.algorithm.law;
    match f {
        D::Line | D::Circle if !own.is_formation() => {
            return Err(format!("a {} needs seed 000's formation agents; this run's robots run the {} rendezvous law", f.name(), own.name()))
        }
        D::Rendezvous if own.is_formation() => {
            return Err(format!("rendezvous needs the thesis's agents (camera, graph, regions); this run's robots run the {} formation law", own.name()))
        }
        _ => {}
    }
    let law = match &d.law {
        None => None,
        Some(w) => Some(
            Law::NAMES
                .iter()
                .find(|(n, _)| n == w)
                .map(|(_, l)| *l)
                .ok_or_else(|| format!("unknown law {w:?}"))?,
        ),
    };
    let resolved = match (f, law) {
        (D::Line, Some(l)) if l.is_line() => Some(l),
        (D::Circle, Some(l)) if l.is_circle() => Some(l),
        (_, Some(l)) => {
            return Err(format!(
                "law {} does not fit formation {}: lines take a line law, circles a circle law, the others none",
                l.name(),
                f.name()
            ))
        }
        (D::Line, None) => Some(if own.is_line() { own } else { Law::LineModified }),
        (D::Circle, None) => Some(if own.is_circle() { own } else { Law::CircleModified }),
        (_, None) => None,
    };
    let radius = match &d.radius {
        None => None,
        Some(_) if f != D::Circle => {
            return Err(format!("--radius is for a circle, not {}", f.name()))
        }
        Some(text) => Some(parse_length(text, topo.units)?),
    };
    let body = topo
        .robots
        .iter()
        .map(|r| r.params.body_radius_m)
        .fold(0.0, f64::max);
    if f == D::Circle {
        match radius {
            Some(r) if r <= body => {
                return Err(format!(
                    "radius {r} m must be more than the robots' body radius ({body} m)"
                ))
            }
            Some(_) => {}
            None if resolved == Some(own)
                && topo.algorithm.formation.and_then(|x| x.radius_m).is_some() => {}
            None => {
                return Err(
                    "a circle needs --radius (this run's own law is not that circle law)".into(),
                )
            }
        }
    }
    let at_ns = match d.at_s {
        None => 0,
        Some(at) if !(at.is_finite() && at >= now_s) => {
            return Err(format!(
                "--at {at} s is before the swarm's time now ({now_s:.3} s)"
            ))
        }
        Some(at) if at >= topo.timing.duration_s => {
            return Err(format!(
                "--at {at} s is not within the run's duration of {} s",
                topo.timing.duration_s
            ))
        }
        Some(at) => swarm::time::s_to_ns(at).max(1),
    };
    let kind: GoalKind = swarm::goal::kind_of(f);
    Ok((kind, law, radius, at_ns))
}

/// A length as `drive --radius` takes it: `28in`, `0.7m`, `700mm`, or `28` in the
/// run's file units; in metres.
pub fn parse_length(text: &str, units: swarm::topology::Unit) -> Result<f64, String> {
    use swarm::topology::Unit;
    let t = text.trim();
    let mut by: Vec<(&str, Unit)> = Unit::NAMES.to_vec();
    // "mm" before "m".
    by.sort_by_key(|(n, _)| std::cmp::Reverse(n.len()));
    let (number, unit) = by
        .iter()
        .find_map(|(n, u)| t.strip_suffix(n).map(|x| (x.trim(), *u)))
        .unwrap_or((t, units));
    match number.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x * unit.metres()),
        _ => Err(format!(
            "radius {text:?}: a positive number, with m, mm or in (without: the run's {})",
            units.name()
        )),
    }
}

/// The process called `name`, or the refusal that lists the run's processes.
pub fn find(s: &impl Supervised, name: &str) -> Result<usize, Response> {
    let names = s.names();
    names.iter().position(|n| *n == name).ok_or_else(|| {
        Response::refuse(format!(
            "no process {name:?} in this run (processes: {})",
            names.join(", ")
        ))
    })
}

/// One control request.
pub fn handle(s: &mut impl Supervised, r: Request) -> Response {
    match r {
        Request::Status => {
            let mut r = Response::done("");
            r.run_dir = s.run_dir();
            r.sim_time_s = s.sim_time_s();
            r.processes = s.rows();
            r
        }
        Request::Latency { pairs, recent } => match s.latency(recent) {
            Ok(report) => {
                let mut r = Response::done("");
                r.run_dir = s.run_dir();
                r.sim_time_s = s.sim_time_s();
                r.latency = Some(Box::new(if pairs {
                    report
                } else {
                    report.without_pairs()
                }));
                r
            }
            Err(e) => Response::refuse(format!("reading the statistics: {e:#}")),
        },
        Request::Drive {
            formation,
            law,
            radius,
            at_s,
        } => {
            if s.ending() {
                return Response::refuse("the run is ending");
            }
            match s.drive(Drive {
                formation,
                law,
                radius,
                at_s,
            }) {
                Ok(m) => Response::done(m),
                Err(e) => Response::refuse(e),
            }
        }
        Request::Shutdown => {
            s.shut_down();
            Response::done("shutting the swarm down")
        }
        Request::Kill { name, signal } => {
            let i = match find(s, &name) {
                Ok(i) => i,
                Err(e) => return e,
            };
            let Some(pid) = s.live_pid(i) else {
                return Response::refuse(format!("{name} is not running"));
            };
            match s.signal(i, signal) {
                Ok(()) => Response::done(format!(
                    "sent {} to {name} (pid {pid})",
                    signal_name(signal)
                )),
                Err(e) => Response::refuse(format!("signalling {name}: {e}")),
            }
        }
        Request::Restart { name } => {
            let i = match find(s, &name) {
                Ok(i) => i,
                Err(e) => return e,
            };
            if s.ending() {
                return Response::refuse("the run is ending");
            }
            // A restart by hand is never refused: it clears the limits too.
            s.clear_limits(i);
            if s.live_pid(i).is_some() {
                s.ask_to_leave(i, Asked::Restart);
                Response::done(format!("restarting {name}"))
            } else {
                start(s, i, &name)
            }
        }
        Request::Stop { name } => {
            let i = match find(s, &name) {
                Ok(i) => i,
                Err(e) => return e,
            };
            if s.live_pid(i).is_some() {
                s.ask_to_leave(i, Asked::Stop);
                Response::done(format!("stopping {name}"))
            } else {
                let was = s.keep_down(i);
                Response::done(format!("{name} was {was}; it stays down"))
            }
        }
        Request::Start { name } => {
            let i = match find(s, &name) {
                Ok(i) => i,
                Err(e) => return e,
            };
            if s.ending() {
                return Response::refuse("the run is ending");
            }
            if let Some(pid) = s.live_pid(i) {
                return Response::refuse(format!("{name} is already running (pid {pid})"));
            }
            s.clear_limits(i);
            start(s, i, &name)
        }
    }
}

fn start(s: &mut impl Supervised, i: usize, name: &str) -> Response {
    match s.start_by_hand(i) {
        Ok(()) => Response::done(format!("started {name}")),
        Err(e) => Response::refuse(format!("starting {name}: {e:#}")),
    }
}

/// The encoded answers to one turn's requests. Clients that asked the same
/// question at once share one answer (a burst of `latency --pairs` costs one
/// report, not one each); a request that could not be read is refused.
pub fn answer_all(
    s: &mut impl Supervised,
    requests: Vec<(usize, Result<Request, String>)>,
) -> Vec<(usize, Arc<[u8]>)> {
    let mut asked: Vec<(Request, Arc<[u8]>)> = Vec::new();
    let mut answers = Vec::with_capacity(requests.len());
    for (c, r) in requests {
        let text = match r {
            Ok(r) if r.is_query() => match asked.iter().find(|(q, _)| *q == r) {
                Some((_, text)) => text.clone(),
                None => {
                    let text = Server::encode(&handle(s, r.clone()));
                    asked.push((r, text.clone()));
                    text
                }
            },
            Ok(r) => Server::encode(&handle(s, r)),
            Err(e) => Server::encode(&Response::refuse(e)),
        };
        answers.push((c, text));
    }
    answers
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run of processes that only records what was done to it.
    #[derive(Default)]
    struct Fake {
        names: Vec<&'static str>,
        live: Vec<Option<u32>>,
        ending: bool,
        signalled: std::cell::RefCell<Vec<(usize, i32)>>,
        cleared: Vec<usize>,
        asked: Vec<(usize, Asked)>,
        started: Vec<usize>,
        kept_down: Vec<usize>,
        shut_down: bool,
        fail_start: bool,
        reports: usize,
    }

    fn run() -> Fake {
        Fake {
            names: vec!["world", "camera", "agent-1"],
            live: vec![Some(100), None, Some(102)],
            ..Fake::default()
        }
    }

    impl Supervised for Fake {
        fn names(&self) -> Vec<&str> {
            self.names.clone()
        }
        fn live_pid(&self, i: usize) -> Option<u32> {
            self.live[i]
        }
        fn signal(&self, i: usize, signal: i32) -> std::io::Result<()> {
            // Signal 0 stands for one the kernel refuses.
            if signal == 0 {
                return Err(std::io::Error::from_raw_os_error(libc::EPERM));
            }
            self.signalled.borrow_mut().push((i, signal));
            Ok(())
        }
        fn ending(&self) -> bool {
            self.ending
        }
        fn clear_limits(&mut self, i: usize) {
            self.cleared.push(i);
        }
        fn ask_to_leave(&mut self, i: usize, asked: Asked) {
            self.asked.push((i, asked));
        }
        fn start_by_hand(&mut self, i: usize) -> anyhow::Result<()> {
            if self.fail_start {
                anyhow::bail!("no such file");
            }
            self.started.push(i);
            Ok(())
        }
        fn keep_down(&mut self, i: usize) -> String {
            self.kept_down.push(i);
            "exited".into()
        }
        fn shut_down(&mut self) {
            self.shut_down = true;
        }
        fn drive(&mut self, d: Drive) -> Result<String, String> {
            Err(format!("no driver here ({})", d.formation))
        }
        fn run_dir(&self) -> PathBuf {
            "/tmp/run".into()
        }
        fn sim_time_s(&self) -> f64 {
            12.5
        }
        fn rows(&self) -> Vec<Row> {
            Vec::new()
        }
        fn latency(&mut self, _: bool) -> anyhow::Result<Report> {
            self.reports += 1;
            anyhow::bail!("gone")
        }
    }

    fn answer(s: &mut Fake, r: Request) -> (bool, String) {
        let r = handle(s, r);
        (r.ok, r.message)
    }

    fn name(n: &str) -> String {
        n.to_string()
    }

    #[test]
    fn drive_lengths_take_their_unit_or_the_runs() {
        use swarm::topology::Unit;
        assert!((parse_length("28in", Unit::M).unwrap() - 0.7112).abs() < 1e-12);
        assert!((parse_length("0.7m", Unit::In).unwrap() - 0.7).abs() < 1e-12);
        assert!((parse_length("700mm", Unit::In).unwrap() - 0.7).abs() < 1e-12);
        assert!((parse_length("28", Unit::In).unwrap() - 0.7112).abs() < 1e-12);
        for bad in ["", "-1in", "x", "1ft", "0"] {
            assert!(parse_length(bad, Unit::M).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn an_unknown_name_is_refused_with_the_run_s_processes() {
        let mut s = run();
        let want = (
            false,
            r#"no process "agent-9" in this run (processes: world, camera, agent-1)"#.into(),
        );
        for r in [
            Request::Kill {
                name: name("agent-9"),
                signal: 9,
            },
            Request::Restart {
                name: name("agent-9"),
            },
            Request::Stop {
                name: name("agent-9"),
            },
            Request::Start {
                name: name("agent-9"),
            },
        ] {
            assert_eq!(answer(&mut s, r), want);
        }
        assert!(s.asked.is_empty() && s.started.is_empty() && s.cleared.is_empty());
    }

    #[test]
    fn kill_sends_the_signal_and_asks_nothing_so_the_policy_applies() {
        let mut s = run();
        let kill = |n: &str, signal| Request::Kill {
            name: name(n),
            signal,
        };
        assert_eq!(
            answer(&mut s, kill("agent-1", libc::SIGKILL)),
            (true, "sent SIGKILL to agent-1 (pid 102)".into())
        );
        assert_eq!(
            answer(&mut s, kill("camera", libc::SIGKILL)),
            (false, "camera is not running".into())
        );
        assert_eq!(
            answer(&mut s, kill("world", 0)),
            (
                false,
                "signalling world: Operation not permitted (os error 1)".into()
            )
        );
        assert_eq!(*s.signalled.borrow(), [(2, libc::SIGKILL)]);
        // A kill is a death like a crash: not asked, so counted by the policy.
        assert!(s.asked.is_empty() && s.cleared.is_empty());
    }

    #[test]
    fn restart_asks_a_live_process_to_leave_and_starts_a_dead_one_clearing_the_limits() {
        let mut s = run();
        assert_eq!(
            answer(
                &mut s,
                Request::Restart {
                    name: name("agent-1")
                }
            ),
            (true, "restarting agent-1".into())
        );
        assert_eq!(s.asked, [(2, Asked::Restart)]);
        assert_eq!(
            answer(
                &mut s,
                Request::Restart {
                    name: name("camera")
                }
            ),
            (true, "started camera".into())
        );
        assert_eq!(s.started, [1]);
        assert_eq!(s.cleared, [2, 1]);
        s.fail_start = true;
        assert_eq!(
            answer(
                &mut s,
                Request::Restart {
                    name: name("camera")
                }
            ),
            (false, "starting camera: no such file".into())
        );
    }

    #[test]
    fn stop_asks_a_live_process_to_leave_and_keeps_a_dead_one_down() {
        let mut s = run();
        assert_eq!(
            answer(
                &mut s,
                Request::Stop {
                    name: name("world")
                }
            ),
            (true, "stopping world".into())
        );
        assert_eq!(s.asked, [(0, Asked::Stop)]);
        assert_eq!(
            answer(
                &mut s,
                Request::Stop {
                    name: name("camera")
                }
            ),
            (true, "camera was exited; it stays down".into())
        );
        assert_eq!(s.kept_down, [1]);
        assert!(s.cleared.is_empty(), "a stop keeps the limits");
    }

    #[test]
    fn start_of_a_running_process_is_refused_and_of_a_dead_one_clears_the_limits() {
        let mut s = run();
        assert_eq!(
            answer(
                &mut s,
                Request::Start {
                    name: name("agent-1")
                }
            ),
            (false, "agent-1 is already running (pid 102)".into())
        );
        assert!(s.started.is_empty() && s.cleared.is_empty());
        assert_eq!(
            answer(
                &mut s,
                Request::Start {
                    name: name("camera")
                }
            ),
            (true, "started camera".into())
        );
        assert_eq!(
            (s.cleared.as_slice(), s.started.as_slice()),
            (&[1][..], &[1][..])
        );
    }

    #[test]
    fn nothing_is_started_once_the_run_is_ending_but_it_can_still_be_stopped() {
        let mut s = Fake {
            ending: true,
            ..run()
        };
        for r in [
            Request::Start {
                name: name("camera"),
            },
            Request::Restart {
                name: name("agent-1"),
            },
        ] {
            assert_eq!(answer(&mut s, r), (false, "the run is ending".into()));
        }
        assert!(s.started.is_empty() && s.asked.is_empty() && s.cleared.is_empty());
        assert_eq!(
            answer(
                &mut s,
                Request::Stop {
                    name: name("agent-1")
                }
            ),
            (true, "stopping agent-1".into())
        );
    }

    #[test]
    fn shutdown_ends_the_run_and_status_and_latency_answer_with_the_run() {
        let mut s = run();
        assert_eq!(
            answer(&mut s, Request::Shutdown),
            (true, "shutting the swarm down".into())
        );
        assert!(s.shut_down);
        let r = handle(&mut s, Request::Status);
        assert!(r.ok && r.message.is_empty());
        assert_eq!((r.run_dir, r.sim_time_s), (PathBuf::from("/tmp/run"), 12.5));
        let latency = Request::Latency {
            pairs: false,
            recent: false,
        };
        assert_eq!(
            answer(&mut s, latency),
            (false, "reading the statistics: gone".into())
        );
    }

    #[test]
    fn clients_asking_the_same_query_in_one_turn_share_one_answer() {
        let mut s = run();
        let latency = |pairs| {
            Ok(Request::Latency {
                pairs,
                recent: false,
            })
        };
        let answers = answer_all(
            &mut s,
            vec![
                (0, latency(true)),
                (1, latency(true)),
                (2, latency(false)),
                (3, Err("bad request \"x\"".into())),
            ],
        );
        assert_eq!(s.reports, 2, "one report per distinct question");
        assert_eq!(answers.len(), 4);
        assert!(Arc::ptr_eq(&answers[0].1, &answers[1].1));
        let last: Response = serde_json::from_slice(&answers[3].1).unwrap();
        assert_eq!(
            (last.ok, last.message.as_str()),
            (false, "bad request \"x\"")
        );
        // Verbs that change something are each carried out.
        let stops = (0..2)
            .map(|c| {
                (
                    c,
                    Ok(Request::Stop {
                        name: name("world"),
                    }),
                )
            })
            .collect();
        answer_all(&mut s, stops);
        assert_eq!(s.asked.len(), 2);
    }
}
