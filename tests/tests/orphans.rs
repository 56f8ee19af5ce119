//! A supervisor killed outright (SIGKILL: no handler, no clean-up of its own): its
//! children's parent-death signal stops them, and the next run clears the shared
//! memory it left.
//!
//! This test executable makes itself a child subreaper, so that the supervisor's
//! children, orphaned, become its own: it reaps them and reads how each ended. It
//! holds this one test alone, the subreaper being the whole process's.

use e2e::{
    alive, assert_nothing_left, processes_naming, run_dir, start_file, wait_running, wait_steady,
    workspace,
};
use serde_json::Value;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(900);

/// How process `pid`, now a child of this one, ended: waits at most `limit`.
fn reap(pid: u32, limit: Duration) -> Result<i32, String> {
    let deadline = Instant::now() + limit;
    loop {
        let mut status = 0;
        // SAFETY: waitpid(2) on one pid, not blocking.
        let r = unsafe { libc::waitpid(pid as libc::pid_t, &mut status, libc::WNOHANG) };
        if r == pid as libc::pid_t {
            return Ok(status);
        }
        if r < 0 {
            return Err(format!(
                "waitpid({pid}): {}",
                std::io::Error::last_os_error()
            ));
        }
        if Instant::now() > deadline {
            return Err(format!("pid {pid} still running after {limit:?}"));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_killed_supervisor_leaves_no_child_and_the_next_run_clears_its_memory() {
    // SAFETY: prctl(2) on this process.
    let r = unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) };
    assert_eq!(
        r,
        0,
        "PR_SET_CHILD_SUBREAPER: {}",
        std::io::Error::last_os_error()
    );
    let dir = run_dir("sup-kill");
    let file = workspace().join("topologies/thesis-circles.toml");
    let sup = start_file(&dir, &file, &["--duration", "3600"]);
    wait_running(&sup);
    // Every child past its start-up, in its loop (see wait_steady).
    wait_steady(&dir);
    let children: Vec<(u32, String)> = processes_naming(dir.to_str().unwrap())
        .into_iter()
        .filter(|(_, c)| !c.contains("supervisor"))
        .collect();
    assert_eq!(
        children.len(),
        7,
        "world, camera, four agents, the recorder: {children:?}"
    );
    let run: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    let prefix = run["prefix"].as_str().unwrap().to_string();
    e2e::kill(u64::from(sup.pid()), libc::SIGKILL);
    let done = sup.wait(Duration::from_secs(30));
    assert_eq!(done.status.signal(), Some(libc::SIGKILL));
    // The parent-death signal is SIGTERM: each child leaves as on a shutdown, by
    // itself and with status 0 (killed by the signal, or by anything else, it would
    // say so). The guarantee is the signal, not a speed: a generous bound.
    for (pid, cmd) in &children {
        let status = reap(*pid, Duration::from_secs(120)).unwrap_or_else(|e| panic!("{cmd}: {e}"));
        assert!(
            libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
            "{cmd} (pid {pid}) ended with wait status {status:#x} (signal {})",
            libc::WTERMSIG(status)
        );
        assert!(!alive(*pid));
    }
    // The world and the camera wrote their final reports, as on any stop.
    let world: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("world.json")).unwrap()).unwrap();
    assert_eq!(world["terminated_early"], true, "{world:#}");
    assert!(dir.join("camera.json").exists());
    // The next run clears what the dead one left in shared memory.
    let next = e2e::run_scenario(
        "sup-kill-next",
        "ideal-rendezvous.toml",
        &["--duration", "1"],
        LIMIT,
    );
    next.assert_ended(0, &[]);
    // (Whichever run cleared it: another run on this machine may have been first.)
    let stale: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    assert!(stale.is_empty(), "left by the killed run: {stale:?}");
    assert!(!Path::new(run["root"].as_str().unwrap()).exists());
    assert_nothing_left(&dir);
}
