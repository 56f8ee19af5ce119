//! What the loop reads between deaths: the newest world state and camera frame (a
//! replacement takes them up), every process's heartbeat, the latency snapshots and
//! the children's output.

use super::{State, Supervisor};
use crate::children::PidFd;
use crate::watch::{self, Heard};
use anyhow::Result;
use std::time::{Duration, Instant};
use swarm::msg::{Phase, Status};
use swarm::resume::WorldResume;

impl Supervisor<'_> {
    /// Takes the latency snapshots that came, and every period one of its own (so
    /// that its pairs have a last period too).
    pub(super) fn read_stats(&mut self) -> Result<()> {
        let book = &mut self.book;
        self.stats_sub
            .for_each(|_, bytes| book.add_encoded(bytes))?;
        if self.own_stats_at.elapsed() >= swarm::latency::STATS_PERIOD {
            self.own_stats_at = Instant::now();
            self.book.add(swarm::latency::snapshot());
        }
        Ok(())
    }

    pub(super) fn drain_output(&mut self, i: usize) {
        let p = &mut self.procs[i];
        if let Some(l) = &mut p.life {
            if let Some(out) = &mut l.output {
                if p.log.drain(l.pid, out) {
                    l.output = None;
                }
            }
        }
    }

    /// The channels: the newest world state and camera frame (kept for a
    /// replacement), each process's status (who is alive, how busy, when a
    /// replacement first spoke); the goal handed to processes that joined.
    pub(super) fn look(&mut self) -> Result<()> {
        self.look_at_outputs()?;
        self.read_stats()?;
        self.goal.update_connections()?;
        let now = Instant::now();
        for i in 0..self.procs.len() {
            let mut heard = None;
            let p = &mut self.procs[i];
            let (dead, phase, sensings) = (&p.dead_pids, &mut p.phase, &mut p.sensings);
            let progress = &mut p.progress;
            p.status_sub.for_each(|s| {
                // A life's count only grows: its newest is the most it did (a dead
                // life's last word is kept too).
                if s.progress > 0 {
                    let c = progress.entry(s.pid).or_insert(0);
                    *c = (*c).max(s.progress);
                }
                if !dead.contains(&s.pid) {
                    heard = Some(s);
                    // Every status in the queue, not only the newest: each entry into
                    // sensing is an activation.
                    let now = s.phase().ok();
                    if now == Some(Phase::Sensing) && *phase != now {
                        *sensings += 1;
                    }
                    if now.is_some() {
                        *phase = now;
                    }
                }
            })?;
            let Some(s) = heard else { continue };
            match watch::heartbeat(p.life.as_ref().map(|l| l.pid), s.pid, s.phase()) {
                Heard::Ours => self.heard(i, s, now),
                Heard::Stranger => {
                    if PidFd::open(s.pid).is_ok_and(|fd| !fd.ended()) {
                        self.adopt(i, s.pid)?;
                        self.heard(i, s, now);
                    }
                }
                Heard::Nobody => {}
            }
        }
        Ok(())
    }

    fn heard(&mut self, i: usize, s: Status, now: Instant) {
        let p = &mut self.procs[i];
        if p.state == State::Starting {
            p.state = State::Running;
        }
        p.heard_at = Some(now);
        match p.rate_mark {
            Some((t, n)) if now.duration_since(t) >= Duration::from_secs(1) => {
                p.msgs_per_s = Some(s.sent.saturating_sub(n) as f64 / (now - t).as_secs_f64());
                p.rate_mark = Some((now, s.sent));
            }
            None => p.rate_mark = Some((now, s.sent)),
            _ => {}
        }
        p.status = Some(s);
        if s.first_publish_mono_ns != 0 {
            if let Some(r) = p.recovering.take() {
                let rec = &mut self.records[r];
                rec.death_to_first_message_s =
                    Some(s.first_publish_mono_ns.saturating_sub(rec.died_mono_ns) as f64 * 1e-9);
                let text = format!(
                    "{} (pid {}) is back: first message {:.1} ms after the death",
                    rec.process,
                    s.pid,
                    rec.death_to_first_message_s.unwrap_or(0.0) * 1e3
                );
                self.say(text);
            }
        }
    }

    pub(super) fn look_at_outputs(&mut self) -> Result<()> {
        let mut newest = None;
        self.state_sub.for_each(|h, robots| {
            newest = Some(WorldResume {
                header: *h,
                robots: robots.to_vec(),
            });
        })?;
        if let Some(s) = newest {
            if s.header.last != 0 {
                self.ending = true;
            }
            if let Some(f) = &mut self.formation {
                let t = s.header.header.sim_time_s();
                if f.wants(t) {
                    f.add(t, positions(&s));
                }
            }
            self.last_state = Some(s);
        }
        let mut frame = None;
        self.frame_sub.for_each(|h, _| frame = Some(*h))?;
        if frame.is_some() {
            self.last_frame = frame;
        }
        Ok(())
    }
}

/// The robots' true positions in a world state.
pub(super) fn positions(s: &WorldResume) -> Vec<crate::formation::Position> {
    s.robots
        .iter()
        .map(|r| (r.id, nalgebra::Point2::new(r.x_m, r.y_m)))
        .collect()
}
