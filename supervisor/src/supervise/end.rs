//! The end of a run: every process asked to leave, the stragglers killed and reaped,
//! and what the run leaves for its summary.

use super::{state_name, Outcome, State, Supervisor, GRACE, TICK};
use crate::children::signal_group;
use crate::formation::{Activations, Tracker};
use crate::profile::Report;
use crate::summary::{CameraReport, ExitStatus, FinalPose};
use anyhow::Result;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use swarm::process::Process;
use swarm::resume::WorldResume;

impl Supervisor<'_> {
    /// The run's latency profile so far (after `stop_recorder`: the whole run's, every
    /// process's last word included).
    pub fn latency_report(&mut self, recent: bool) -> Result<Report> {
        self.read_stats()?;
        Ok(self.book.report(swarm::latency::snapshot(), recent))
    }

    /// The newest world state read: what the summary falls back on when the world
    /// could not write its own report (it was given up, say).
    pub fn last_world_state(&self) -> Option<&WorldResume> {
        self.last_state.as_ref()
    }

    /// The camera's totals as its newest frame said them: what the summary falls back
    /// on when the camera could not write its own report.
    pub fn last_camera_report(&self) -> Option<CameraReport> {
        self.last_frame.as_ref().map(CameraReport::from_frame)
    }

    /// The newest world state read, as poses.
    pub fn final_poses(&self) -> Option<(f64, Vec<FinalPose>)> {
        let s = self.last_state.as_ref()?;
        Some((
            s.header.header.sim_time_s(),
            s.robots.iter().map(FinalPose::of).collect(),
        ))
    }

    /// Formation laws: the true positions sampled so far, and each robot's
    /// activations as its status showed them.
    pub fn formation(&self) -> Option<(Tracker, Vec<Activations>)> {
        let tracker = self.formation.clone()?;
        let activations = self
            .procs
            .iter()
            .filter_map(|p| match p.process {
                // The agents' own counts, each life's newest, summed over its lives;
                // else the entries into `sensing` seen (a lower bound).
                Process::Agent(id) => {
                    let counted: u64 = p.progress.values().sum();
                    Some(if counted > 0 {
                        Activations {
                            id,
                            count: counted,
                            source: "agent".into(),
                        }
                    } else {
                        Activations {
                            id,
                            count: p.sensings,
                            source: "status".into(),
                        }
                    })
                }
                _ => None,
            })
            .collect();
        Some((tracker, activations))
    }

    /// Ends every process but the recorder: SIGTERM to each (a child's whole group),
    /// a grace period while their output is still logged, SIGKILL to what is left,
    /// every child reaped. The recorder meanwhile takes in what the others say last
    /// (their final statuses, the last commands); [`Self::stop_recorder`] ends it.
    pub fn stop_swarm(&mut self) -> Result<()> {
        self.ending = true;
        self.stop_wave(|p| p != Process::Recorder)
    }

    /// Whether a recorder is still running (it closes the recording when stopped).
    pub fn recording(&self) -> bool {
        self.procs
            .iter()
            .any(|p| p.process == Process::Recorder && p.life.is_some())
    }

    /// How each process ended so far (the recorder is running until
    /// [`Self::stop_recorder`]).
    pub fn outcome(&self) -> Outcome {
        Outcome {
            exits: self
                .procs
                .iter()
                .map(|p| {
                    ExitStatus::of(
                        &p.name,
                        p.life.is_some(),
                        p.exit.as_ref().map(|e| (e.reason.as_str(), e.success)),
                        p.restarts,
                        state_name(p),
                    )
                })
                .collect(),
            restarts: self.records.clone(),
            timeline: self.timeline.clone(),
            given_up: self
                .procs
                .iter()
                .filter(|p| p.state == State::GivenUp)
                .map(|p| p.name.clone())
                .collect(),
        }
    }

    /// Ends the recorder after [`Self::stop_swarm`]; how each process ended.
    pub fn stop_recorder(&mut self) -> Result<Outcome> {
        self.ending = true;
        self.stop_wave(|_| true)?;
        Ok(self.outcome())
    }

    /// SIGTERM to the live processes `which` picks, the grace, SIGKILL, reaped.
    fn stop_wave(&mut self, which: impl Fn(Process) -> bool) -> Result<()> {
        for p in &mut self.procs {
            if let Some(l) = p.life.as_mut().filter(|_| which(p.process)) {
                l.ask_to_leave();
            }
        }
        let alive = |s: &Self| s.procs.iter().any(|p| which(p.process) && p.life.is_some());
        let deadline = Instant::now() + GRACE + Duration::from_secs(1);
        while alive(self) && Instant::now() < deadline {
            self.step(TICK)?;
        }
        for p in &mut self.procs {
            if let Some(l) = p.life.as_mut().filter(|_| which(p.process)) {
                if l.child.is_some() {
                    signal_group(l.pid, libc::SIGKILL);
                }
            }
        }
        for i in 0..self.procs.len() {
            let straggler = which(self.procs[i].process)
                && self.procs[i]
                    .life
                    .as_ref()
                    .is_some_and(|l| l.child.is_some());
            if straggler {
                self.died(i)?;
            }
        }
        Ok(())
    }

    /// The log tail of every process whose last life failed, for the console.
    pub fn failure_tails(&self) -> Vec<(String, String, Vec<String>, PathBuf)> {
        self.procs
            .iter()
            .filter_map(|p| {
                let e = p.exit.as_ref()?;
                (!e.success && !e.log.is_empty()).then(|| {
                    (
                        p.name.clone(),
                        e.reason.clone(),
                        e.log.clone(),
                        p.log.path().to_path_buf(),
                    )
                })
            })
            .collect()
    }
}

impl Drop for Supervisor<'_> {
    /// A supervisor that fails (or panics) leaves no process behind.
    fn drop(&mut self) {
        for p in &mut self.procs {
            if let Some(l) = &mut p.life {
                if let Some(c) = &mut l.child {
                    signal_group(l.pid, libc::SIGKILL);
                    let _ = c.wait();
                }
            }
        }
    }
}
