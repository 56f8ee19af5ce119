//! Supervision end to end: processes killed (by the supervisor's verbs, by `kill -9`
//! from outside, the supervisor itself), restarted, stopped, started and started by
//! hand, against real running swarms. Assertions are on what the supervisor
//! guarantees (who runs, what `summary.json` records, bounded waits), never on how
//! fast a loaded machine happens to be.

use e2e::{
    alive, assert_nothing_left, bin_dir, ctl, is_back, kill, number as f, pid_of, processes_naming,
    row, run_dir, shut_down, start_file, status, topology_with, wait_running, wait_status,
    wait_steady, wait_until, workspace, Supervisor, UNENDING,
};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(900);
/// Bound on a restart seen from the test (the supervisor's own is milliseconds).
const BACK: Duration = Duration::from_secs(60);

fn ok(out: &std::process::Output) -> String {
    assert!(
        out.status.success(),
        "command failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A realtime swarm of four Creates that runs until the test ends it, every process
/// steady.
fn long_swarm(test: &str, extra_toml: &str) -> Supervisor {
    let dir = run_dir(test);
    let file = topology_with(&dir, "thesis-circles.toml", extra_toml);
    let sup = start_file(&dir, &file, &["--duration", "3600"]);
    wait_running(&sup);
    // Past their start-up: a SIGTERM (stop, restart) now is answered by a clean exit.
    wait_steady(&sup.run_dir);
    sup
}

#[test]
fn status_shows_every_process_with_its_pid_and_state() {
    let sup = long_swarm("status", "");
    let dir = sup.run_dir.clone();
    let s = wait_status(&dir, BACK, "every process running", |s| {
        [
            "world", "camera", "agent-1", "agent-2", "agent-3", "agent-4",
        ]
        .iter()
        .all(|n| row(s, n)["state"] == "running" && row(s, n)["msgs_per_s"].is_number())
    });
    for name in ["world", "camera", "agent-1", "agent-4"] {
        let pid = pid_of(&s, name) as u32;
        assert!(alive(pid), "{name} pid {pid} is not alive");
        assert_eq!(row(&s, name)["restarts"], 0);
        assert!(f(row(&s, name), "msgs_per_s") > 0.0, "{s:#}");
    }
    let table = ok(&ctl(&dir, &["status"]));
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[1].starts_with("PROCESS"), "{table}");
    assert!(lines[1].contains("RESTARTS") && lines[1].contains("LAST EXIT"));
    assert_eq!(lines.len(), 2 + 7, "{table}");
    assert!(lines.iter().any(|l| l.starts_with("agent-3 ")), "{table}");
    let summary = shut_down(sup).summary();
    assert!(summary["restarts"].as_array().unwrap().is_empty());
}

#[test]
fn kill_through_the_supervisor_is_followed_by_a_restart() {
    let sup = long_swarm("kill-verb", "");
    let dir = sup.run_dir.clone();
    let before = pid_of(&status(&dir), "agent-2");
    let said = ok(&ctl(&dir, &["kill", "agent-2", "--signal", "KILL"]));
    assert!(
        said.contains(&format!("sent SIGKILL to agent-2 (pid {before})")),
        "{said}"
    );
    let s = wait_status(&dir, BACK, "agent-2 back", |s| {
        is_back(s, "agent-2", Some(before))
    });
    assert_eq!(row(&s, "agent-2")["restarts"], 1);
    assert_eq!(row(&s, "agent-2")["last_exit"], "killed by SIGKILL");
    assert!(!alive(before as u32));
    // An unknown name is refused with the names there are.
    let out = ctl(&dir, &["kill", "agent-9"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no process \"agent-9\"") && err.contains("agent-4"),
        "{err}"
    );
    let summary = shut_down(sup).summary();
    let r = &summary["restarts"][0];
    assert_eq!(r["process"], "agent-2");
    assert_eq!(r["reason"], "killed by SIGKILL");
    assert_eq!(r["old_pid"], before);
    assert!(f(r, "death_to_first_message_s") > 0.0, "{r:#}");
}

#[test]
fn kill_minus_9_from_outside_is_noticed_and_the_agent_restarted() {
    let sup = long_swarm("kill-9", "");
    let dir = sup.run_dir.clone();
    for round in 1..=3u64 {
        let before = pid_of(&status(&dir), "agent-3");
        kill(before, libc::SIGKILL);
        let s = wait_status(&dir, BACK, "agent-3 back", |s| {
            is_back(s, "agent-3", Some(before))
        });
        assert_eq!(row(&s, "agent-3")["restarts"], round);
    }
    // Every process's last life ended cleanly at the shutdown (checked by shut_down).
    let summary = shut_down(sup).summary();
    assert_eq!(summary["restarts"].as_array().unwrap().len(), 3);
}

#[test]
fn restart_by_hand_is_honoured_even_for_a_process_given_up() {
    // No automatic restart allowed at all: the first death gives the agent up.
    let sup = long_swarm(
        "restart-verb",
        "[supervision]\nagents = { intensity = { restarts = 0, within = 600 } }",
    );
    let dir = sup.run_dir.clone();
    let first = pid_of(&status(&dir), "agent-1");
    kill(first, libc::SIGKILL);
    let s = wait_status(&dir, BACK, "agent-1 given up", |s| {
        row(s, "agent-1")["state"] == "given-up"
    });
    assert!(row(&s, "agent-1")["pid"].is_null());
    ok(&ctl(&dir, &["restart", "agent-1"]));
    let s = wait_status(&dir, BACK, "agent-1 back", |s| {
        is_back(s, "agent-1", Some(first))
    });
    let second = pid_of(&s, "agent-1");
    // A live process is stopped and replaced: SIGTERM, so its exit is clean (once
    // it is past its start-up).
    wait_steady(&dir);
    ok(&ctl(&dir, &["restart", "agent-1"]));
    let s = wait_status(&dir, BACK, "agent-1 replaced", |s| {
        is_back(s, "agent-1", Some(second))
    });
    assert_eq!(row(&s, "agent-1")["last_exit"], "exited 0");
    // The world too: replaced from its last state, and the run goes on.
    let world = pid_of(&s, "world");
    let t0 = f(&s, "sim_time_s");
    ok(&ctl(&dir, &["restart", "world"]));
    wait_status(&dir, BACK, "a new world, and time moving on", |s| {
        is_back(s, "world", Some(world)) && f(s, "sim_time_s") > t0 + 1.0
    });
    let summary = shut_down(sup).summary();
    assert_eq!(summary["given_up"].as_array().unwrap().len(), 0);
    let by: Vec<&str> = summary["restarts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["by"].as_str().unwrap())
        .collect();
    assert_eq!(by, ["hand", "hand"], "{summary:#}");
}

#[test]
fn stop_keeps_a_process_down_until_start() {
    let sup = long_swarm("stop-start", "");
    let dir = sup.run_dir.clone();
    let before = pid_of(&status(&dir), "agent-4");
    assert!(ok(&ctl(&dir, &["stop", "agent-4"])).contains("stopping agent-4"));
    let s = wait_status(&dir, BACK, "agent-4 stopped", |s| {
        row(s, "agent-4")["state"] == "stopped"
    });
    assert_eq!(row(&s, "agent-4")["last_exit"], "exited 0");
    assert!(!alive(before as u32));
    // It stays down: the swarm goes on (simulated time moves) without it.
    let t0 = f(&s, "sim_time_s");
    let s = wait_status(&dir, BACK, "time moving on", |s| {
        f(s, "sim_time_s") > t0 + 1.0
    });
    assert_eq!(row(&s, "agent-4")["state"], "stopped");
    assert!(row(&s, "agent-4")["pid"].is_null());
    let out = ctl(&dir, &["start", "agent-3"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "a running process is not started twice"
    );
    ok(&ctl(&dir, &["start", "agent-4"]));
    wait_status(&dir, BACK, "agent-4 running again", |s| {
        is_back(s, "agent-4", Some(before))
    });
    shut_down(sup);
}

#[test]
fn logs_are_timestamped_kept_across_restarts_and_followed() {
    let sup = long_swarm("logs", "");
    let dir = sup.run_dir.clone();
    let first = pid_of(&status(&dir), "agent-2");
    let mut follower = Command::new(bin_dir().join("supervisor"))
        .args(["logs", "agent-2", "--follow", "--run"])
        .arg(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("supervisor logs --follow");
    kill(first, libc::SIGKILL);
    let s = wait_status(&dir, BACK, "agent-2 back", |s| {
        is_back(s, "agent-2", Some(first))
    });
    let second = pid_of(&s, "agent-2");
    let text = ok(&ctl(&dir, &["logs", "agent-2"]));
    let started = format!("agent-2[-] --- started as pid {first} ---");
    let killed = "agent-2[-] --- killed by SIGKILL after";
    let restarted = format!("agent-2[-] --- restarted as pid {second} ---");
    for want in [started.as_str(), killed, restarted.as_str()] {
        assert!(text.contains(want), "{want:?} not in:\n{text}");
    }
    for line in text.lines() {
        // 2026-12-13T06:05:22.123Z agent-2[...]
        let (stamp, rest) = line.split_once(' ').expect("a stamp");
        assert_eq!(stamp.len(), 24, "{line}");
        assert!(
            stamp.ends_with('Z') && stamp.as_bytes()[10] == b'T',
            "{line}"
        );
        assert!(rest.starts_with("agent-2["), "{line}");
    }
    let tail = ok(&ctl(&dir, &["logs", "agent-2", "-n", "1"]));
    assert_eq!(tail.lines().count(), 1, "{tail}");
    let out = ctl(&dir, &["logs", "agent-7"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("agent-1"));
    // The follower saw the restart as it happened, and ends with the run.
    shut_down(sup);
    let out = follower.wait_with_output_bounded();
    assert!(out.contains(&restarted), "follower printed:\n{out}");
}

trait Bounded {
    fn wait_with_output_bounded(&mut self) -> String;
}

impl Bounded for std::process::Child {
    /// The child's stdout once it ends by itself, at most a minute.
    fn wait_with_output_bounded(&mut self) -> String {
        use std::io::Read;
        wait_until(Duration::from_secs(60), "the follower ends", || {
            self.try_wait().ok().flatten().is_some()
        });
        let mut out = String::new();
        if let Some(mut o) = self.stdout.take() {
            let _ = o.read_to_string(&mut out);
        }
        out
    }
}

#[test]
fn an_agent_started_by_hand_joins_and_a_second_one_is_refused() {
    let sup = long_swarm("by-hand", "");
    let dir = sup.run_dir.clone();
    let agent = bin_dir().join("agent");
    // While the supervisor's agent-3 runs, a second one leaves at once.
    let out = Command::new(&agent)
        .args(["--id", "3", "--run"])
        .arg(&dir)
        .output()
        .expect("running an agent by hand");
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already running"));
    // Down, then typed in a terminal: the supervisor adopts it, starts none.
    ok(&ctl(&dir, &["stop", "agent-3"]));
    wait_status(&dir, BACK, "agent-3 stopped", |s| {
        row(s, "agent-3")["state"] == "stopped"
    });
    let mut by_hand = Command::new(&agent)
        .args(["--id", "3", "--run"])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting an agent by hand");
    let hand = u64::from(by_hand.id());
    let s = wait_status(&dir, BACK, "the hand-started agent joins", |s| {
        row(s, "agent-3")["pid"].as_u64() == Some(hand)
    });
    assert_eq!(row(&s, "agent-3")["started_by"], "hand");
    let agents = processes_naming(dir.to_str().unwrap())
        .into_iter()
        .filter(|(_, c)| c.contains("--id 3"))
        .count();
    assert_eq!(agents, 1, "exactly one agent-3");
    // Killed, it is replaced by the supervisor's own.
    kill(hand, libc::SIGKILL);
    let _ = by_hand.wait();
    let s = wait_status(&dir, BACK, "agent-3 back from the supervisor", |s| {
        is_back(s, "agent-3", Some(hand))
    });
    assert_eq!(row(&s, "agent-3")["started_by"], "supervisor");
    let summary = shut_down(sup).summary();
    let r = summary["restarts"].as_array().unwrap();
    assert_eq!(r.len(), 1, "{summary:#}");
    assert_eq!(r[0]["old_pid"], hand);
}

#[test]
fn control_commands_find_the_running_swarm_without_a_run_directory() {
    let sup = long_swarm("find-run", "");
    let dir = sup.run_dir.clone();
    let out = Command::new(bin_dir().join("supervisor"))
        .arg("status")
        .output()
        .expect("supervisor status");
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    // Alone, it is found; beside other tests' swarms, it is listed among them.
    let canonical = dir.canonicalize().unwrap();
    assert!(text.contains(canonical.to_str().unwrap()), "{text}");
    if !out.status.success() {
        assert!(text.contains("say which with --run DIR"), "{text}");
    }
    shut_down(sup);
}

/// Done-means 1: a lockstep rendezvous with agents killed every few hundred steps,
/// the camera and the world once each, still meets its scenario's criteria after a
/// calm as long as the scenario itself.
#[test]
fn chaos_kills_leave_the_rendezvous_intact_and_on_record() {
    let dir = run_dir("chaos");
    let file = workspace().join("topologies/thesis-avoidance.toml");
    // The run lasts until the test ends it: however slowly this machine restarts a
    // process (simulated time goes on meanwhile, the world not waiting for a dead
    // agent), every kill and the calm after them fall inside it.
    let sup = start_file(&dir, &file, &["--mode", "lockstep", "--duration", UNENDING]);
    wait_running(&sup);
    let step_s = 0.015;
    let agents = ["agent-1", "agent-2", "agent-3", "agent-4"];
    let mut kills: Vec<(String, u64)> = Vec::new();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut s = status(&dir);
    for n in 0..24 {
        let victim = match n {
            8 => "world".to_string(),
            16 => "camera".to_string(),
            _ => {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                agents[(rng % 4) as usize].to_string()
            }
        };
        // Every few hundred steps: wait until the swarm has gone 300 steps on.
        let t0 = f(&s, "sim_time_s");
        s = wait_status(&dir, BACK, "300 steps more", |s| {
            f(s, "sim_time_s") >= t0 + 300.0 * step_s
        });
        let pid = pid_of(&s, &victim);
        kill(pid, libc::SIGKILL);
        kills.push((victim.clone(), pid));
        s = wait_status(&dir, BACK, "the victim back", |s| {
            is_back(s, &victim, Some(pid))
        });
    }
    // The calm end: the scenario's own duration (180 s) and a little more, simulated.
    let calm_from = f(&s, "sim_time_s");
    let scenario = swarm::topology::load(&file).unwrap().timing.duration_s;
    wait_status(&dir, LIMIT, "a calm end", |s| {
        f(s, "sim_time_s") >= calm_from + scenario + 20.0
    });
    // Every process's last life (the replacements') ends cleanly at the shutdown.
    let summary = shut_down(sup).summary();
    assert!(
        f(&summary, "sim_time_s") >= calm_from + scenario + 20.0,
        "{summary:#}"
    );
    // The scenario's criteria (as without kills).
    assert_eq!(summary["contacts"], 0, "{summary:#}");
    assert!(f(&summary, "min_separation_m") >= 0.34, "{summary:#}");
    assert!(f(&summary, "mean_error_m") <= 0.05, "{summary:#}");
    // Every kill on record, in order, with its replacement.
    let restarts = summary["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), kills.len(), "{summary:#}");
    for (r, (victim, pid)) in restarts.iter().zip(&kills) {
        assert_eq!(r["process"], victim.as_str(), "{r:#}");
        assert_eq!(r["old_pid"], *pid, "{r:#}");
        assert_eq!(r["reason"], "killed by SIGKILL", "{r:#}");
        assert_eq!(r["by"], "policy", "{r:#}");
        assert!(r["new_pid"].is_u64(), "{r:#}");
        assert!(f(r, "death_to_first_message_s") > 0.0, "{r:#}");
        assert!(f(r, "sim_time_s") < calm_from + 1e-9, "{r:#}");
    }
    let agent_kills = kills
        .iter()
        .filter(|(v, _)| v.starts_with("agent-"))
        .count();
    assert!(agent_kills >= 20, "{agent_kills} agent kills");
}

#[test]
fn in_realtime_the_robot_of_a_dead_agent_stops_until_one_drives_it_again() {
    let sup = long_swarm(
        "realtime-silent",
        "[supervision]\nagents = { restart = \"never\" }",
    );
    let dir = sup.run_dir.clone();
    let log = dir.join("logs/world.log");
    let before = pid_of(&status(&dir), "agent-2");
    kill(before, libc::SIGKILL);
    let stopped = "robot 2: no command for 10 periods: robot stopped";
    wait_until(BACK, "the world stops robot 2", || {
        std::fs::read_to_string(&log)
            .unwrap_or_default()
            .contains(stopped)
    });
    let s = status(&dir);
    assert_eq!(row(&s, "agent-2")["state"], "exited", "{s:#}");
    ok(&ctl(&dir, &["start", "agent-2"]));
    wait_until(BACK, "robot 2 driven again", || {
        std::fs::read_to_string(&log)
            .unwrap_or_default()
            .contains("robot 2: agent answers again")
    });
    shut_down(sup);
}

#[test]
fn policies_decide_what_comes_back_and_a_given_up_process_can_end_the_run() {
    // agent-1: on-failure (the default); agent-2: always; agent-3: at most two
    // restarts, then the run ends. No back-off, so that nothing waits on the clock.
    let dir = run_dir("policies");
    let text = std::fs::read_to_string(workspace().join("topologies/thesis-circles.toml"))
        .unwrap()
        .replace("id = 2\n", "id = 2\nsupervision = { restart = \"always\" }\n")
        .replace(
            "id = 3\n",
            "id = 3\nsupervision = { intensity = { restarts = 2, within = 3600 }, on_give_up = \"end-run\" }\n",
        );
    let file = dir.join("policies.toml");
    std::fs::write(
        &file,
        text + "\n[supervision]\nagents = { backoff = { first = 0, next = 0 } }\n",
    )
    .unwrap();
    let sup = start_file(&dir, &file, &["--duration", "3600"]);
    wait_running(&sup);
    wait_steady(&dir);
    // A clean exit (SIGTERM handled): on-failure leaves it down, always restarts it.
    let one = pid_of(&status(&dir), "agent-1");
    let two = pid_of(&status(&dir), "agent-2");
    ok(&ctl(&dir, &["kill", "agent-1", "--signal", "TERM"]));
    ok(&ctl(&dir, &["kill", "agent-2", "--signal", "TERM"]));
    let s = wait_status(&dir, BACK, "agent-1 down and agent-2 back", |s| {
        row(s, "agent-1")["state"] == "exited" && is_back(s, "agent-2", Some(two))
    });
    assert_eq!(row(&s, "agent-1")["last_exit"], "exited 0");
    assert!(!alive(one as u32));
    // agent-3: two automatic restarts, then given up, and the run ends with status 1.
    for _ in 0..2 {
        let three = pid_of(&status(&dir), "agent-3");
        kill(three, libc::SIGKILL);
        wait_status(&dir, BACK, "agent-3 back", |s| {
            is_back(s, "agent-3", Some(three))
        });
    }
    kill(pid_of(&status(&dir), "agent-3"), libc::SIGKILL);
    let done = sup.wait(Duration::from_secs(120));
    assert_nothing_left(&dir);
    assert_eq!(done.status.code(), Some(1), "{}", done.stderr);
    assert!(done.stderr.contains("agent-3"), "{}", done.stderr);
    assert!(
        done.stderr.contains("given up after 2 restarts"),
        "{}",
        done.stderr
    );
    let summary = done.summary();
    assert_eq!(
        summary["given_up"],
        serde_json::json!(["agent-3"]),
        "{summary:#}"
    );
    let who: Vec<&str> = summary["restarts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["process"].as_str().unwrap())
        .collect();
    assert_eq!(who, ["agent-2", "agent-3", "agent-3"], "{summary:#}");
}

#[test]
fn a_world_given_up_ends_the_run_with_a_summary_from_its_last_state() {
    // Two ways of not restarting the world: its policy says never, or its intensity
    // allows no restart at all. Either way no world means no run.
    let cases = [
        (
            "world-never",
            "[supervision]\nworld = { restart = \"never\" }",
            "stays down (restart = never)",
            "exited",
        ),
        (
            "world-intensity-0",
            "[supervision]\nworld = { intensity = { restarts = 0, within = 600 } }",
            "given up after 0 restarts within 600 s; the run ends",
            "given-up",
        ),
    ];
    for (test, toml, why, state) in cases {
        let sup = long_swarm(test, toml);
        let dir = sup.run_dir.clone();
        let s = wait_status(&dir, BACK, "time moving", |s| f(s, "sim_time_s") > 1.0);
        let world = pid_of(&s, "world");
        let before = f(&s, "sim_time_s");
        kill(world, libc::SIGKILL);
        let done = sup.wait(Duration::from_secs(120));
        assert_nothing_left(&dir);
        // The console says why.
        let killed = format!("world (pid {world}) killed by SIGKILL");
        for said in [
            killed.as_str(),
            why,
            "the run ended because world is down for good",
            "the world wrote no final report",
            "using the last state it published",
        ] {
            assert!(
                done.stderr.contains(said),
                "{test}: {said:?} not in:\n{}",
                done.stderr
            );
        }
        assert!(
            !dir.join("world.json").exists(),
            "{test}: a killed world wrote its report"
        );
        // Exit 1, and the summary from the last state the supervisor read.
        let summary = done.assert_ended(
            1,
            &[e2e::LastLife {
                process: "world",
                status: "killed by SIGKILL",
                success: false,
            }],
        );
        let world_exit = &summary["exits"][0];
        assert_eq!(world_exit["state"], state, "{test}: {world_exit}");
        assert_eq!(world_exit["restarts"], 0, "{test}: {world_exit}");
        assert!(f(&summary, "sim_time_s") >= before, "{test}: {summary:#}");
        assert_eq!(
            summary["final_poses"].as_array().unwrap().len(),
            4,
            "{summary:#}"
        );
        assert!(f(&summary, "mean_error_m").is_finite(), "{summary:#}");
        assert!(
            summary["restarts"].as_array().unwrap().is_empty(),
            "{summary:#}"
        );
        let given_up = if state == "given-up" {
            serde_json::json!(["world"])
        } else {
            serde_json::json!([])
        };
        assert_eq!(summary["given_up"], given_up, "{test}: {summary:#}");
        assert!(dir.join("latency.json").exists(), "{test}");
    }
}

/// When process `pid` started, in seconds of `CLOCK_BOOTTIME` (to a clock tick).
fn start_time_s(pid: u64) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("a live process");
    let rest = &stat[stat.rfind(')').expect("(comm)") + 2..];
    let ticks: f64 = rest.split_whitespace().nth(19).unwrap().parse().unwrap();
    // SAFETY: sysconf(3) has no preconditions.
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

/// `CLOCK_BOOTTIME` now, in seconds.
fn boot_time_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime(2) fills `t`.
    unsafe { libc::clock_gettime(libc::CLOCK_BOOTTIME, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// The time of day of a log line's stamp (`2026-12-13T07:00:32.219Z ...`), in seconds.
fn stamp_s(line: &str) -> f64 {
    let t = &line[11..23];
    let h: f64 = t[0..2].parse().unwrap();
    let m: f64 = t[3..5].parse().unwrap();
    let s: f64 = t[6..].parse().unwrap();
    h * 3600.0 + m * 60.0 + s
}

#[test]
fn a_configured_back_off_delays_the_replacement_and_a_long_life_resets_it() {
    // first = 1 s, next = 2 s; a life of 20 s starts the count over. Kill 1 comes
    // after a stable period (first), kill 2 as soon as the replacement is back
    // (next), kill 3 after a life of reset_after (first again).
    const RESET_S: f64 = 20.0;
    let sup = long_swarm(
        "backoff",
        &format!(
            "[supervision]\nagents = {{ backoff = {{ first = 1, next = 2, factor = 2, max = 5, reset_after = {RESET_S} }} }}"
        ),
    );
    let dir = sup.run_dir.clone();
    let expected = [1.0, 2.0, 1.0];
    // (old pid, boot time just before the kill, new pid, its start in boot time)
    let mut lives = Vec::new();
    for (round, delay) in expected.iter().enumerate() {
        let s = if round == 2 {
            wait_status(
                &dir,
                Duration::from_secs_f64(RESET_S) + BACK,
                "a life of reset_after",
                |s| row(s, "agent-1")["uptime_s"].as_f64().unwrap_or(0.0) >= RESET_S,
            )
        } else {
            status(&dir)
        };
        let old = pid_of(&s, "agent-1");
        let before = boot_time_s();
        kill(old, libc::SIGKILL);
        let s = wait_status(&dir, BACK, "agent-1 back", |s| {
            is_back(s, "agent-1", Some(old))
        });
        let new = pid_of(&s, "agent-1");
        let started = start_time_s(new);
        // The OS's own record: the replacement was not started before the delay
        // (its start time is truncated to a clock tick, 10 ms).
        assert!(
            started + 0.011 >= before + delay,
            "round {round}: pid {new} started {:.3} s after the kill, before the {delay} s back-off",
            started - before
        );
        lives.push((old, new));
    }
    let done = shut_down(sup);
    let summary = done.summary();
    // The supervisor's record: each delay as configured, and the replacement's first
    // message after it.
    let restarts = summary["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 3, "{summary:#}");
    for ((r, delay), (old, new)) in restarts.iter().zip(expected).zip(&lives) {
        assert_eq!(r["process"], "agent-1", "{r:#}");
        assert_eq!(r["by"], "policy", "{r:#}");
        assert_eq!(r["old_pid"], *old, "{r:#}");
        assert_eq!(r["new_pid"], *new, "{r:#}");
        assert_eq!(f(r, "delay_s"), delay, "{r:#}");
        assert!(f(r, "death_to_first_message_s") >= delay, "{r:#}");
    }
    // The console, in order: the death with the life it ended and the delay, then
    // the replacement.
    let lines: Vec<&str> = done.stderr.lines().collect();
    for (round, ((old, new), delay)) in lives.iter().zip(expected).enumerate() {
        let died = format!("agent-1 (pid {old}) killed by SIGKILL after ");
        let d = lines
            .iter()
            .position(|l| l.contains(&died))
            .unwrap_or_else(|| panic!("{died:?} not in:\n{}", done.stderr));
        let restarting = format!("; restarting in {delay:.2} s");
        assert!(lines[d].ends_with(&restarting), "{}", lines[d]);
        let life: f64 = lines[d][lines[d].find(&died).unwrap() + died.len()..]
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        match round {
            1 => assert!(
                life < RESET_S,
                "the second life lasted {life} s: not shorter than reset_after, the test cannot tell next from first"
            ),
            2 => assert!(life >= RESET_S, "{}", lines[d]),
            _ => {}
        }
        let back = format!("agent-1 restarted: pid {new}");
        let b = lines
            .iter()
            .position(|l| l.contains(&back))
            .unwrap_or_else(|| panic!("{back:?} not in:\n{}", done.stderr));
        assert!(d < b, "{}", done.stderr);
    }
    // The log, stamped: each replacement started at least the delay after the death.
    let log = std::fs::read_to_string(dir.join("logs/agent-1.log")).unwrap();
    let log: Vec<&str> = log.lines().collect();
    for ((_, new), delay) in lives.iter().zip(expected) {
        let restarted = format!("--- restarted as pid {new} ---");
        let r = log
            .iter()
            .position(|l| l.contains(&restarted))
            .unwrap_or_else(|| panic!("{restarted:?} not in the log"));
        let d = log[..r]
            .iter()
            .rposition(|l| l.contains("--- killed by SIGKILL after"))
            .expect("the death before");
        let gap = stamp_s(log[r]) - stamp_s(log[d]);
        assert!(gap + 0.001 >= delay, "{gap} s:\n{}\n{}", log[d], log[r]);
    }
}

/// A process that holds the name `name` in the run of `dir` (its lock, with its pid,
/// as a process of the run does) and ignores SIGTERM: `sleep`, started with the lock
/// taken and SIGTERM ignored, both of which exec keeps. Such a process hangs as far
/// as the supervisor can tell (it never speaks either); the supervisor adopts it
/// when asked to start `name`. (An agent itself cannot be made deaf from outside: it
/// installs its handler and lets SIGTERM in first thing.)
fn deaf_holder(dir: &Path, name: &str) -> std::process::Child {
    use std::os::unix::process::CommandExt;
    let lock = std::ffi::CString::new(
        dir.join("locks")
            .join(format!("{name}.lock"))
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let mut cmd = Command::new("sleep");
    cmd.arg("3600").stdout(Stdio::null()).stderr(Stdio::null());
    // SAFETY: only async-signal-safe calls between fork and exec (open, flock,
    // getpid, write, signal); the path was made before the fork.
    unsafe {
        cmd.pre_exec(move || {
            let fd = libc::open(
                lock.as_ptr(),
                libc::O_RDWR | libc::O_CREAT | libc::O_TRUNC,
                0o600,
            );
            if fd < 0 || libc::flock(fd, libc::LOCK_EX | libc::LOCK_NB) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            let mut digits = [0u8; 12];
            let mut n = libc::getpid() as u32;
            let mut at = digits.len();
            loop {
                at -= 1;
                digits[at] = b'0' + (n % 10) as u8;
                n /= 10;
                if n == 0 {
                    break;
                }
            }
            libc::write(fd, digits[at..].as_ptr().cast(), digits.len() - at);
            libc::signal(libc::SIGTERM, libc::SIG_IGN);
            Ok(())
        });
    }
    cmd.spawn().expect("starting a deaf holder of the name")
}

/// Whether process `pid` ignores SIGTERM (`SigIgn` in its status).
fn ignores_sigterm(pid: u32) -> bool {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let bit = 1u64 << (libc::SIGTERM - 1);
    text.lines()
        .find_map(|l| l.strip_prefix("SigIgn:"))
        .is_some_and(|m| u64::from_str_radix(m.trim(), 16).unwrap_or(0) & bit != 0)
}

/// Adopts a [`deaf_holder`] of `agent-3` in place of the stopped agent-3.
fn adopt_deaf_agent_3(dir: &Path) -> std::process::Child {
    ok(&ctl(dir, &["stop", "agent-3"]));
    wait_status(dir, BACK, "agent-3 stopped", |s| {
        row(s, "agent-3")["state"] == "stopped"
    });
    let deaf = deaf_holder(dir, "agent-3");
    let pid = deaf.id();
    wait_until(BACK, "the holder ignores SIGTERM", || ignores_sigterm(pid));
    let said = ok(&ctl(dir, &["start", "agent-3"]));
    assert!(said.contains("started agent-3"), "{said}");
    let s = wait_status(dir, BACK, "the holder adopted", |s| {
        row(s, "agent-3")["pid"].as_u64() == Some(u64::from(pid))
    });
    assert_eq!(row(&s, "agent-3")["started_by"], "hand", "{s:#}");
    deaf
}

/// Waits for `child` on a thread of its own: its exit status, and when it was seen.
fn reaper(
    mut child: std::process::Child,
) -> std::sync::mpsc::Receiver<(std::process::ExitStatus, std::time::Instant)> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let status = child.wait().expect("waiting for the agent");
        let _ = tx.send((status, std::time::Instant::now()));
    });
    rx
}

#[test]
fn a_process_that_ignores_sigterm_is_killed_after_the_grace() {
    let sup = long_swarm("grace", "");
    let dir = sup.run_dir.clone();
    let deaf = adopt_deaf_agent_3(&dir);
    let pid = deaf.id();
    let died = reaper(deaf);
    let asked = std::time::Instant::now();
    assert!(ok(&ctl(&dir, &["stop", "agent-3"])).contains("stopping agent-3"));
    // SIGTERM changes nothing; SIGKILL comes once the grace (2 s) is over. The test,
    // its parent, sees how it ended. (A bounded wait, generous: no back-off is
    // involved, a stopped process stays down.)
    let (status, seen) = died
        .recv_timeout(Duration::from_secs(2) + BACK)
        .expect("the deaf holder gone after the grace");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(libc::SIGKILL), "{status}");
    assert!(
        seen.duration_since(asked) >= Duration::from_secs(2),
        "killed {:?} after the stop, within the grace",
        seen.duration_since(asked)
    );
    let s = wait_status(&dir, BACK, "agent-3 stopped", |s| {
        row(s, "agent-3")["state"] == "stopped"
    });
    assert!(row(&s, "agent-3")["pid"].is_null(), "{s:#}");
    assert!(
        row(&s, "agent-3")["last_exit"]
            .as_str()
            .unwrap()
            .contains("started by hand"),
        "{s:#}"
    );
    // The supervisor's own agent-3 again: the run ends cleanly.
    ok(&ctl(&dir, &["start", "agent-3"]));
    wait_status(&dir, BACK, "agent-3 back", |s| {
        is_back(s, "agent-3", Some(u64::from(pid)))
            && row(s, "agent-3")["started_by"] == "supervisor"
    });
    let summary = shut_down(sup).summary();
    assert!(
        summary["restarts"].as_array().unwrap().is_empty(),
        "{summary:#}"
    );
}

/// Whether process `pid` has a handler for SIGTERM (`SigCgt` in its status).
fn catches_sigterm(pid: u32) -> Option<bool> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let mask = text.lines().find_map(|l| l.strip_prefix("SigCgt:"))?;
    let bit = 1u64 << (libc::SIGTERM - 1);
    Some(u64::from_str_radix(mask.trim(), 16).ok()? & bit != 0)
}

#[test]
fn a_process_told_to_stop_while_it_starts_exits_cleanly() {
    // README: SIGTERM stops a process cleanly. An agent that has taken its lock (it
    // runs its own code: its pid is in locks/agent-3.lock) and is told to stop,
    // before it entered its loop, must leave as it does later: exit 0.
    let sup = long_swarm("stop-starting", "");
    let dir = sup.run_dir.clone();
    ok(&ctl(&dir, &["stop", "agent-3"]));
    wait_status(&dir, BACK, "agent-3 stopped", |s| {
        row(s, "agent-3")["state"] == "stopped"
    });
    let lock = dir.join("locks/agent-3.lock");
    let mut agent = Command::new(bin_dir().join("agent"))
        .args(["--id", "3", "--run"])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting an agent by hand");
    let pid = agent.id();
    wait_until(BACK, "the agent takes its lock", || {
        std::fs::read_to_string(&lock).is_ok_and(|t| t.trim() == pid.to_string())
    });
    let caught = catches_sigterm(pid);
    kill(u64::from(pid), libc::SIGTERM);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(agent.wait().expect("waiting for the agent"));
    });
    let ended = rx.recv_timeout(BACK).expect("the agent ends");
    assert_eq!(
        ended.code(),
        Some(0),
        "the agent, told to stop once it held its lock (SIGTERM handled then: {caught:?}), ended {ended}"
    );
    // The supervisor's own agent-3 again (started now, or by its policy if it had
    // adopted the hand-started one), and a clean end.
    if status(&dir)["processes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p["name"] == "agent-3" && p["state"] == "stopped")
    {
        ok(&ctl(&dir, &["start", "agent-3"]));
    }
    wait_status(&dir, BACK, "agent-3 back", |s| {
        is_back(s, "agent-3", Some(u64::from(pid)))
            && row(s, "agent-3")["started_by"] == "supervisor"
    });
    shut_down(sup);
}

#[test]
fn a_process_killed_after_the_grace_at_shutdown_is_not_a_clean_exit() {
    // README: the supervisor exits 0 if every process exited cleanly, 1 otherwise.
    // An adopted holder of agent-3 deaf to SIGTERM is killed by SIGKILL after the grace: it did
    // not exit cleanly, and the supervisor, which sent the SIGKILL, knows it.
    let sup = long_swarm("grace-shutdown", "");
    let dir = sup.run_dir.clone();
    let died = reaper(adopt_deaf_agent_3(&dir));
    let asked = std::time::Instant::now();
    ok(&ctl(&dir, &["shutdown"]));
    let done = sup.wait(Duration::from_secs(120));
    let (status, seen) = died.recv_timeout(BACK).expect("the deaf holder gone");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(libc::SIGKILL), "{status}");
    assert!(seen.duration_since(asked) >= Duration::from_secs(2));
    assert_nothing_left(&dir);
    let summary = done.summary();
    let three = summary["exits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["process"] == "agent-3")
        .expect("agent-3 in exits")
        .clone();
    assert_eq!(
        three["success"], false,
        "SIGKILLed at the shutdown: {three}"
    );
    assert_eq!(done.status.code(), Some(1), "{}\n{summary:#}", done.stderr);
}
