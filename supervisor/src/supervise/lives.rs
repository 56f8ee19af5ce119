//! A process's lives begin here: started as a child (with what a replacement takes
//! up), or adopted when a live process already holds its name.

use super::{Level, Life, Origin, Proc, State, Supervisor};
use crate::children::{spawn, PidFd};
use crate::policy::{self, Resume};
use anyhow::Result;
use std::path::PathBuf;
use std::time::Instant;
use swarm::resume::CameraResume;
use swarm::run::ProcessLock;

impl Supervisor<'_> {
    /// Starts process `i` (or adopts the live process that already holds its name).
    pub(super) fn launch(&mut self, i: usize, origin: Origin) -> Result<()> {
        let name = self.procs[i].name.clone();
        if let Some(pid) = ProcessLock::holder(&self.spec.run_dir, &name) {
            if pid != 0 && PidFd::open(pid).is_ok_and(|fd| !fd.ended()) {
                return self.adopt(i, pid);
            }
        }
        let resume = self.resume_file(i)?;
        let args = self.procs[i]
            .process
            .args(&self.spec.run_dir, resume.as_deref());
        let p = &mut self.procs[i];
        let s = spawn(&name, &p.program, &args)?;
        let pid = s.child.id();
        let again = p.exit.is_some();
        let text = format!(
            "{} pid {pid}{}",
            if again { "restarted as" } else { "started as" },
            match origin {
                Origin::Hand => " (asked by hand)",
                Origin::Supervisor => "",
            }
        );
        self.lifecycle(i, Level::Info, &text);
        let p = &mut self.procs[i];
        p.begin(Life {
            pid,
            child: Some(s.child),
            pidfd: s.pidfd,
            output: Some(s.output),
            started: Instant::now(),
            origin: Origin::Supervisor,
            kill_at: None,
            killed: false,
        });
        if let Some(r) = p.recovering {
            self.records[r].new_pid = Some(pid);
        }
        if again {
            self.say(format!("{name} restarted: pid {pid}"));
        }
        Ok(())
    }

    /// A replacement world or camera takes up where the dead one was.
    fn resume_file(&mut self, i: usize) -> Result<Option<PathBuf>> {
        let p = &self.procs[i];
        let resume = policy::resume(
            p.process,
            p.exit.is_some(),
            self.last_state.is_some(),
            self.last_frame.is_some(),
        );
        let dir = self.spec.run_dir.join("resume");
        let path = match resume {
            None => return Ok(None),
            Some(Resume::World) => {
                let path = dir.join("world.json");
                let state = self.last_state.as_ref().expect("resume asked for it");
                std::fs::create_dir_all(&dir)?;
                swarm::resume::write(&path, state)?;
                path
            }
            Some(Resume::Camera) => {
                let header = self.last_frame.expect("resume asked for it");
                self.camera_restarts += 1;
                let path = dir.join("camera.json");
                std::fs::create_dir_all(&dir)?;
                let restarts = self.camera_restarts;
                swarm::resume::write(&path, &CameraResume { header, restarts })?;
                path
            }
        };
        Ok(Some(path))
    }

    /// Watches a live process that someone else started.
    pub(super) fn adopt(&mut self, i: usize, pid: u32) -> Result<()> {
        let pidfd = PidFd::open(pid)?;
        let text = format!(
            "pid {pid} joined: started outside the supervisor (its output stays in its own terminal)"
        );
        self.lifecycle(i, Level::Info, &text);
        let p = &mut self.procs[i];
        p.begin(Life {
            pid,
            child: None,
            pidfd,
            output: None,
            started: Instant::now(),
            origin: Origin::Hand,
            kill_at: None,
            killed: false,
        });
        if let Some(r) = p.recovering {
            self.records[r].new_pid = Some(pid);
            self.records[r].by = "hand".into();
        }
        let name = p.name.clone();
        self.say(format!(
            "{name}: pid {pid}, started by hand, joined the run; not starting another"
        ));
        Ok(())
    }
}

impl Proc {
    /// A new life: nothing heard from it yet.
    fn begin(&mut self, life: Life) {
        self.life = Some(life);
        self.state = State::Starting;
        self.status = None;
        self.rate_mark = None;
        self.msgs_per_s = None;
        self.heard_at = None;
    }
}
