//! The rendezvous experiment end to end: the real supervisor starts the real
//! world, camera and agent processes; the assertions are on `summary.json`.

use e2e::{
    assert_no_run_started, assert_nothing_left, number as f, row, run_dir, run_patient,
    run_scenario, shut_down_expecting, start_scenario, status, wait_running, wait_status, LastLife,
    Supervisor, UNENDING,
};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(900);

#[test]
fn ideal_robots_meet_at_the_optimum_in_lockstep() {
    let done = run_patient(
        "ideal",
        "ideal-rendezvous.toml",
        &["--mode", "lockstep"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    assert_eq!(s["mode"], "lockstep");
    assert_eq!(s["missed_commands"], 0, "{s:#}");
    // The README's claim: the team mean within micrometres of the optimum (7.3 um
    // measured). Over the undirected ring the signum terms cancel in the mean, which
    // closes on the optimum with beta alone; each robot strays by the signum's
    // chatter, alpha x period = 0.5 mm a step and neighbour (0.7 to 1.6 mm measured).
    assert!(f(&s, "mean_error_m") <= 10e-6, "{s:#}");
    assert!(f(&s, "max_robot_error_m") <= 5e-3, "{s:#}");
}

#[test]
fn creates_with_avoidance_never_touch_and_meet_near_the_optimum() {
    let done = run_patient(
        "avoid",
        "thesis-avoidance.toml",
        &["--mode", "lockstep"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    assert_eq!(s["contacts"], 0, "{s:#}");
    assert!(f(&s, "min_separation_m") >= 0.34, "{s:#}");
    assert!(f(&s, "mean_error_m") <= 0.05, "{s:#}");
    assert!(
        f(&s, "camera_frames") > 0.0 && f(&s, "detections") > 0.0,
        "{s:#}"
    );
    assert_eq!(s["missed_commands"], 0, "{s:#}");
}

#[test]
fn the_load_case_crossings_never_touch() {
    // README, "When law 3.2 keeps robots apart": load-32's eight crossings of four
    // meet the law's conditions (its earlier layout, 32 converging on the middle,
    // did not: 211 contacts in 30 s). 60 s: every cell's robots have met and stopped.
    let done = run_patient(
        "load-32-apart",
        "load-32.toml",
        &["--mode", "lockstep", "--duration", "60"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    assert_eq!(s["contacts"], 0, "{s:#}");
    assert!(f(&s, "min_separation_m") > 0.34, "{s:#}");
    assert_eq!(s["missed_commands"], 0, "{s:#}");
}

#[test]
fn lockstep_runs_repeat_bit_for_bit() {
    let a = run_patient(
        "repeat-a",
        "thesis-ellipses.toml",
        &["--mode", "lockstep", "--duration", "20"],
        LIMIT,
    );
    let b = run_patient(
        "repeat-b",
        "thesis-ellipses.toml",
        &["--mode", "lockstep", "--duration", "20"],
        LIMIT,
    );
    let (sa, sb) = (a.assert_ended(0, &[]), b.assert_ended(0, &[]));
    // Final poses are printed with shortest round-trip formatting: equal text is equal bits.
    assert_eq!(sa["final_poses"], sb["final_poses"]);
    assert_eq!(e2e::without_wall_clock(sa), e2e::without_wall_clock(sb));
}

#[test]
fn creates_in_realtime_converge_within_the_duration() {
    let done = run_scenario(
        "circles-rt",
        "thesis-circles.toml",
        &["--mode", "realtime", "--rate", "1"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    assert_eq!(s["mode"], "realtime");
    assert!(f(&s, "mean_error_m") <= 0.10, "{s:#}");
}

#[test]
fn a_bad_topology_file_is_refused_with_its_line_and_column() {
    let dir = run_dir("bad-file");
    let file = dir.join("bad.toml");
    std::fs::write(
        &file,
        "name = \"bad\"\nseed = 1\nunits = \"mm\"\n[time]\nmode = \"lockstep\"\nduration = 10\n[field]\nsize = [4000, 4000]\n[robot_model]\nkind = \"create\"\n[algorithm]\nlaw = \"scaled\"\nalpha = 20\nbeta = 0.1\nlookahead = 170\n[[robot]]\nid = 1\nstart = [500, 500]\nregion = { circle = { center = [3000, 3000], radius = -300 } }\n[graph]\nshape = \"ring\"\n",
    )
    .unwrap();
    let done = Supervisor::start(
        &[
            "run",
            file.to_str().unwrap(),
            "--run-dir",
            dir.join("run").to_str().unwrap(),
        ],
        &dir,
    )
    .wait(Duration::from_secs(60));
    assert_eq!(done.status.code(), Some(2), "{}", done.stderr);
    assert!(done.stderr.contains("bad.toml:19:"), "{}", done.stderr);
    assert!(done.stderr.contains("radius"), "{}", done.stderr);
    assert!(!dir.join("run").exists(), "no run starts from a bad file");
    assert_no_run_started(&dir);
}

/// Ctrl-C or SIGTERM (README): the swarm stopped cleanly, exit status 130, the
/// summary written, nothing left.
fn a_signal_stops_the_swarm(test: &str, signal: i32) {
    let sup = start_scenario(test, "thesis-circles.toml", &["--mode", "realtime"]);
    wait_running(&sup);
    let dir = sup.run_dir.clone();
    // Every process in its loop, past its start-up.
    e2e::wait_steady(&dir);
    e2e::kill(u64::from(sup.pid()), signal);
    let done = sup.wait(Duration::from_secs(120));
    assert_nothing_left(&dir);
    assert!(
        done.stderr.contains("interrupted: stopping the swarm"),
        "{}",
        done.stderr
    );
    // Every child got SIGTERM and left by itself.
    let s = done.assert_ended(130, &[]);
    assert!(f(&s, "sim_time_s") > 0.0, "{s:#}");
    assert!(s["restarts"].as_array().unwrap().is_empty(), "{s:#}");
    assert!(dir.join("latency.json").exists());
    assert!(
        done.stdout.contains("all 7 processes exited cleanly"),
        "{}",
        done.stdout
    );
}

#[test]
fn sigint_stops_the_whole_swarm_and_leaves_nothing() {
    a_signal_stops_the_swarm("sigint", libc::SIGINT);
}

#[test]
fn sigterm_stops_the_whole_swarm_and_leaves_nothing() {
    a_signal_stops_the_swarm("sigterm", libc::SIGTERM);
}

#[test]
fn an_agent_killed_for_good_stops_its_robot_and_the_swarm_goes_on() {
    // No restarts: the robot of the dead agent must stop, its neighbours go on. The
    // run lasts until the test ends it, so the kill falls inside it however fast
    // the machine runs the lockstep.
    let dir = run_dir("kill-agent");
    let file = e2e::topology_with(
        &dir,
        "thesis-avoidance.toml",
        "[supervision]\nagents = { restart = \"never\" }",
    );
    let sup = e2e::start_file(&dir, &file, &["--mode", "lockstep", "--duration", UNENDING]);
    wait_running(&sup);
    let s = status(&dir);
    let victim = row(&s, "agent-2")["pid"].as_u64().expect("agent-2 runs");
    e2e::kill(victim, libc::SIGKILL);
    // The world's wait for a silent agent is bounded, and the neighbours stop
    // waiting for it too: simulated time goes on, a minute past the kill.
    let t0 = f(&s, "sim_time_s");
    let s = wait_status(&dir, LIMIT, "agent-2 down and the swarm going on", |s| {
        row(s, "agent-2")["state"] == "exited" && f(s, "sim_time_s") >= t0 + 60.0
    });
    assert!(row(&s, "agent-2")["pid"].is_null(), "{s:#}");
    // The supervisor reports the failure in its exit status, after a complete summary.
    let done = shut_down_expecting(
        sup,
        1,
        &[LastLife {
            process: "agent-2",
            status: "killed by SIGKILL",
            success: false,
        }],
    );
    let s = done.summary();
    assert!(f(&s, "sim_time_s") >= t0 + 60.0, "{s:#}");
    assert!(f(&s, "missed_commands") >= 1.0, "{s:#}");
    // The world stopped robot 2 (its whole output is in its log once it is reaped).
    let world_log = std::fs::read_to_string(dir.join("logs/world.log")).unwrap();
    assert!(
        world_log
            .lines()
            .any(|l| l.contains("robot 2: no command for step")
                && l.contains("robot stopped until its agent answers")),
        "{world_log}"
    );
    for e in s["exits"].as_array().unwrap() {
        if e["process"] == "agent-2" {
            assert_eq!(e["state"], "exited", "{e}");
        }
    }
    assert!(s["restarts"].as_array().unwrap().is_empty(), "{s:#}");
}

#[test]
fn the_zone_offset_scenario_holds_its_formation_in_lockstep() {
    // thesis-zone-offset.toml: each robot steers x_i + h_i, four offsets of 300 mm
    // (+x, +y, -x, -y), so that the Creates end around the meeting point, apart.
    let done = run_patient(
        "zone-offset",
        "thesis-zone-offset.toml",
        &["--mode", "lockstep"],
        LIMIT,
    );
    let s = done.assert_ended(0, &[]);
    assert_eq!(s["mode"], "lockstep");
    assert_eq!(f(&s, "sim_time_s").round(), 60.0, "{s:#}");
    assert_eq!(s["missed_commands"], 0, "{s:#}");
    // Never touching (two Creates touch at 0.34 m), so no contact either.
    assert_eq!(s["contacts"], 0, "{s:#}");
    assert!(f(&s, "min_separation_m") >= 0.34, "{s:#}");
    // The offsets sum to zero: the team mean is at the optimum, up to the camera
    // tilt's bias of a few centimetres (as for the other Create scenarios).
    assert!(f(&s, "mean_error_m") <= 0.05, "{s:#}");
    // Not on top of one another: in a formation, each robot nearer its own place
    // (optimum - h_i) than any other's (measured: 0.14 to 0.21 m from it at 60 s,
    // the places 0.42 m apart).
    let opt = [
        s["optimum"][0].as_f64().unwrap(),
        s["optimum"][1].as_f64().unwrap(),
    ];
    let offsets = [
        (1, [0.3, 0.0]),
        (2, [0.0, 0.3]),
        (3, [-0.3, 0.0]),
        (4, [0.0, -0.3]),
    ];
    let place = |id: u64| {
        let h = offsets.iter().find(|(i, _)| *i == id).unwrap().1;
        [opt[0] - h[0], opt[1] - h[1]]
    };
    let poses = s["final_poses"].as_array().unwrap();
    assert_eq!(poses.len(), 4);
    for p in poses {
        let id = p["id"].as_u64().unwrap();
        let (x, y) = (f(p, "x_m"), f(p, "y_m"));
        let d = |q: [f64; 2]| (x - q[0]).hypot(y - q[1]);
        let own = d(place(id));
        assert!(own <= 0.25, "robot {id} {own} m from its place: {s:#}");
        for (other, _) in offsets.iter().filter(|(i, _)| *i != id) {
            assert!(
                own < d(place(*other)),
                "robot {id} nearer robot {other}'s place: {s:#}"
            );
        }
    }
}

#[test]
fn a_seed_repeats_its_run_bit_for_bit_and_another_seed_does_not() {
    let flags = |seed: &'static str| ["--mode", "lockstep", "--duration", "10", "--seed", seed];
    let run = |test: &str, seed: &'static str| {
        run_patient(test, "thesis-avoidance.toml", &flags(seed), LIMIT).assert_ended(0, &[])
    };
    let a = run("seed-a", "11");
    let b = run("seed-b", "11");
    let c = run("seed-c", "12");
    for s in [&a, &b] {
        assert_eq!(s["seed"], 11, "{s:#}");
    }
    assert_eq!(c["seed"], 12, "{c:#}");
    // Poses are printed with shortest round-trip formatting: equal text is equal bits.
    assert_eq!(a["final_poses"], b["final_poses"]);
    assert_eq!(
        e2e::without_wall_clock(a.clone()),
        e2e::without_wall_clock(b)
    );
    // Another seed draws other noise (camera, encoders, radio): other poses, every one.
    let (pa, pc) = (
        a["final_poses"].as_array().unwrap(),
        c["final_poses"].as_array().unwrap(),
    );
    assert_eq!(pa.len(), pc.len());
    for (p, q) in pa.iter().zip(pc) {
        assert_eq!(p["id"], q["id"]);
        assert_ne!(p, q, "robot {} ends alike under seeds 11 and 12", p["id"]);
    }
}

/// Puts the camera and the agents of the run in `dir` on CPU 0 as soon as they exist
/// (before the swarm starts), the camera at the lowest priority: when both are ready
/// to run, the agents run first.
fn camera_last(dir: &std::path::Path) {
    let mut done = std::collections::BTreeSet::new();
    e2e::wait_until(
        Duration::from_secs(60),
        "the camera and four agents",
        || {
            for (pid, cmd) in e2e::processes_naming(dir.to_str().unwrap()) {
                let camera = cmd.contains("/camera ");
                if !(camera || cmd.contains("/agent ")) || !done.insert(pid) {
                    continue;
                }
                // SAFETY: sched_setaffinity(2) and setpriority(2) on a process of this
                // test's run, with a set made here.
                unsafe {
                    let mut set: libc::cpu_set_t = std::mem::zeroed();
                    libc::CPU_SET(0, &mut set);
                    libc::sched_setaffinity(
                        pid as libc::pid_t,
                        std::mem::size_of::<libc::cpu_set_t>(),
                        &set,
                    );
                    if camera {
                        libc::setpriority(libc::PRIO_PROCESS, pid, 19);
                    }
                }
            }
            done.len() == 5
        },
    );
}

#[test]
fn the_ideal_scenario_repeats_bit_for_bit_however_its_processes_are_scheduled() {
    // README: a lockstep run repeats bit for bit, however the processes are
    // scheduled. The ideal scenario (perfect camera: frames without latency) runs
    // once as it comes, then with the camera scheduled after the agents, patient
    // (no bounded wait expires), 1 s simulated each.
    let flags = ["--mode", "lockstep", "--duration", "1"];
    let frames = |done: &e2e::Finished| {
        // What each agent took of the camera, for the failure message.
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(done.run_dir.join("latency.json")).unwrap(),
        )
        .unwrap();
        let taken: Vec<String> = report["channels"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["channel"] == "camera/frame" || c["channel"] == "e2e/exposure-to-command")
            .flat_map(|c| c["pairs"].as_array().unwrap().clone())
            .filter(|p| p["subscriber"].as_str().unwrap().starts_with("agent-"))
            .map(|p| format!("{} {} {}", p["subscriber"], p["received"], p["publisher"]))
            .collect();
        format!("frames taken, then commands with a fix behind them: {taken:?}")
    };
    let plain = run_patient("ideal-plain", "ideal-rendezvous.toml", &flags, LIMIT);
    let first = plain.assert_ended(0, &[]);
    for n in 0..3 {
        let dir = run_dir(&format!("ideal-camera-last-{n}"));
        let file = e2e::patient_topology(&dir, "ideal-rendezvous.toml", "");
        let sup = e2e::start_file(&dir, &file, &flags);
        camera_last(&dir);
        let done = sup.wait(LIMIT);
        assert_nothing_left(&dir);
        let s = done.assert_ended(0, &[]);
        assert_eq!(
            e2e::without_wall_clock(s),
            e2e::without_wall_clock(first.clone()),
            "camera scheduled last, run {n}: {}\nas it came: {}",
            frames(&done),
            frames(&plain)
        );
    }
}
