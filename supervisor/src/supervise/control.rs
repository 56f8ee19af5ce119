//! The supervisor's side of the control verbs (`control::verbs`): the few operations
//! they carry out on its processes.

use super::{shown_state, state_name, Ended, Origin, State, Supervisor};
use crate::control::verbs::Supervised;
use crate::control::Row;
use crate::policy::Asked;
use crate::profile::Report;
use anyhow::Result;
use std::path::PathBuf;
use std::time::Instant;

/// The control verbs act through this.
impl Supervised for Supervisor<'_> {
    fn names(&self) -> Vec<&str> {
        self.procs.iter().map(|p| p.name.as_str()).collect()
    }

    fn live_pid(&self, i: usize) -> Option<u32> {
        self.procs[i].life.as_ref().map(|l| l.pid)
    }

    fn signal(&self, i: usize, signal: i32) -> std::io::Result<()> {
        match &self.procs[i].life {
            Some(l) => l.pidfd.signal(signal),
            None => Err(std::io::Error::from_raw_os_error(libc::ESRCH)),
        }
    }

    fn ending(&self) -> bool {
        self.ending
    }

    fn clear_limits(&mut self, i: usize) {
        self.procs[i].history.clear();
    }

    fn ask_to_leave(&mut self, i: usize, asked: Asked) {
        let p = &mut self.procs[i];
        if let Some(l) = &mut p.life {
            p.asked = asked;
            l.ask_to_leave();
        }
    }

    fn start_by_hand(&mut self, i: usize) -> Result<()> {
        self.launch(i, Origin::Hand)
    }

    fn keep_down(&mut self, i: usize) -> String {
        let p = &mut self.procs[i];
        let was = state_name(p);
        p.state = State::Stopped;
        was
    }

    fn shut_down(&mut self) {
        self.end = Some(Ended::Shutdown);
        self.say("shutdown asked over the control socket".into());
    }

    fn run_dir(&self) -> PathBuf {
        self.spec.run_dir.clone()
    }

    /// The newest simulated time the world published.
    fn sim_time_s(&self) -> f64 {
        self.last_state
            .as_ref()
            .map_or(0.0, |s| s.header.header.sim_time_s())
    }

    fn rows(&self) -> Vec<Row> {
        let now = Instant::now();
        self.procs
            .iter()
            .map(|p| {
                let (state, silent_s) = shown_state(p, now);
                Row {
                    name: p.name.clone(),
                    pid: p.life.as_ref().map(|l| l.pid),
                    state,
                    silent_s,
                    started_by: p.life.as_ref().map(|l| match l.origin {
                        Origin::Hand => "hand".to_string(),
                        Origin::Supervisor => "supervisor".to_string(),
                    }),
                    uptime_s: p.life.as_ref().map(|l| (now - l.started).as_secs_f64()),
                    restarts: p.restarts,
                    last_exit: p.exit.as_ref().map(|e| e.reason.clone()),
                    last_exit_ago_s: p.exit.as_ref().map(|e| (now - e.at).as_secs_f64()),
                    last_exit_log: p.exit.as_ref().map(|e| e.log.clone()).unwrap_or_default(),
                    // A rate last measured before a silence is not the rate now.
                    msgs_per_s: p.msgs_per_s.filter(|_| silent_s.is_none()),
                    first_publish_mono_ns: p
                        .status
                        .map(|s| s.first_publish_mono_ns)
                        .filter(|t| *t != 0),
                }
            })
            .collect()
    }

    fn latency(&mut self, recent: bool) -> Result<Report> {
        self.latency_report(recent)
    }

    fn drive(&mut self, d: crate::control::verbs::Drive) -> Result<String, String> {
        let (kind, law, radius, at_ns) =
            crate::control::verbs::drive_command(&d, self.topo, self.sim_time_s())?;
        self.command(kind, law, radius, at_ns)
            .map_err(|e| format!("publishing the command: {e:#}"))
    }
}
