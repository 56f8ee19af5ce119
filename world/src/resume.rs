//! Resuming: a world that takes up where a dead one stopped, from the last
//! `world/state` it published ([`WorldResume`], which the supervisor keeps).
//!
//! [`World::resume`] builds the world of the topology, then sets from the
//! state:
//!
//! * **time**: the substep count of `header.sim_time_ns` (rounded to a whole
//!   substep), and from it each model's next command-period boundary, exactly
//!   as the dead world had it;
//! * **poses** exactly, and **speeds**: a Create's wheels are set to roll
//!   `v -+ omega * wheel_base / 2` over the ground, under the mean slip of its
//!   model until its next boundary draws a fresh one, and their targets to the
//!   same speeds, so that the robot drives on as it was until a command comes
//!   (saturated to the speed limit: `v` is the body's speed, pushes in a
//!   contact included, not the wheels'). An ideal robot holds the wheel
//!   command with that `v` and `omega`;
//! * **encoders**: each count continues from the raw 16-bit reading, in the
//!   middle of that count (the fraction was not published: at most half a
//!   count off, unbiased), so the readings are exactly those published and
//!   an agent dead-reckoning from count deltas sees no jump;
//! * **a Nomad's odometry**: its odometry pose as published (its dead
//!   reckoning goes on from there, in the same frame), its translation speed
//!   and steering rate (as `v` and `omega`);
//! * **perception figures**: each robot's totals;
//! * **counters**: contacts so far, the closest approach and the largest
//!   overlap (a negative or non-finite closest approach as none yet, a
//!   negative or non-finite overlap as 0);
//! * **touches**: re-derived from the poses (see `Touches::resume`), with
//!   the published bumpers settling a gap in the hysteresis band, so that a
//!   touch in progress is not counted again;
//! * **randomness**: the streams of restart `header.restarts + 1`
//!   (`"encoder/3/restart-1"`, ...): the noise is fresh, not a replay of the
//!   run's start, and the same for every run with as many restarts.
//!
//! Lost, because the state does not carry it: commands in flight on a radio
//! link (a Create keeps its wheels until the next command arrives, a radio
//! delay later), the slip drawn for the current command period (the mean
//! instead) and the travel rolled in it (its encoder noise is not drawn), a
//! bump-ignore window in progress, the solver's warm start (its first solves
//! take a few more passes), an ideal robot's sideways velocity under a
//! velocity command (only the component along its heading is published), and
//! the fraction of a substep a realtime caller had owed.

use crate::broad_phase::Grid;
use crate::narrow_phase::SKIN_M;
use crate::{drive, events, grid_extent, Command, World, TIME_EPS_S};
use std::collections::HashMap;
use std::fmt;
use swarm::msg::{Header, RobotTruth, WorldStateHeader, SENDER_WORLD};
use swarm::resume::WorldResume;
use swarm::topology::{Field, RobotSpec};

/// Why a state cannot be resumed (a resume file is input: it may have been
/// edited by hand, or belong to another topology).
#[derive(Debug, Clone, PartialEq)]
pub enum ResumeError {
    /// The state has a robot the topology does not.
    UnknownRobot {
        /// Its id.
        id: u32,
    },
    /// The topology has a robot the state does not.
    MissingRobot {
        /// Its id.
        id: u32,
    },
    /// The state has the same robot twice.
    DuplicateRobot {
        /// Its id.
        id: u32,
    },
    /// A position, heading or speed is NaN or infinite.
    NotFinite {
        /// The robot's id.
        id: u32,
        /// Which field.
        field: &'static str,
    },
    /// An encoder count does not fit the encoder's 16 bits.
    CountOutOfRange {
        /// The robot's id.
        id: u32,
        /// The count.
        count: u32,
    },
}

impl fmt::Display for ResumeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ResumeError::UnknownRobot { id } => {
                write!(
                    f,
                    "robot {id} is in the resumed state but not in the topology"
                )
            }
            ResumeError::MissingRobot { id } => {
                write!(
                    f,
                    "robot {id} of the topology is missing from the resumed state"
                )
            }
            ResumeError::DuplicateRobot { id } => {
                write!(f, "robot {id} is in the resumed state twice")
            }
            ResumeError::NotFinite { id, field } => {
                write!(f, "robot {id}: {field} is not a finite number")
            }
            ResumeError::CountOutOfRange { id, count } => {
                write!(f, "robot {id}: encoder count {count} does not fit 16 bits")
            }
        }
    }
}

impl std::error::Error for ResumeError {}

impl World {
    /// The world of `robots` (as [`World::new`] builds it) continued from
    /// `from`, the last state a world of the same topology published; see
    /// the [module documentation](self) for what is carried and what is lost.
    /// Every robot of `robots` must be in `from` once, and no other.
    pub fn resume(
        seed: u64,
        field: &Field,
        robots: &[RobotSpec],
        physics_hz: f64,
        from: &WorldResume,
    ) -> Result<World, ResumeError> {
        let restart = from.header.restarts.saturating_add(1);
        let mut w = World::keyed(seed, field, robots, physics_hz, restart);
        let n = w.len();
        let index: HashMap<u32, usize> = w.ids.iter().enumerate().map(|(i, &id)| (id, i)).collect();
        let mut truth: Vec<Option<RobotTruth>> = vec![None; n];
        for t in &from.robots {
            let i = *index
                .get(&t.id)
                .ok_or(ResumeError::UnknownRobot { id: t.id })?;
            if truth[i].is_some() {
                return Err(ResumeError::DuplicateRobot { id: t.id });
            }
            check(t)?;
            truth[i] = Some(*t);
        }
        let truth: Vec<RobotTruth> = truth
            .into_iter()
            .enumerate()
            .map(|(i, t)| t.ok_or(ResumeError::MissingRobot { id: w.ids[i] }))
            .collect::<Result<_, _>>()?;

        // Clamped far from overflow: a time past any run counts on, it does not panic.
        let steps = (from.header.header.sim_time_ns as f64 * 1e-9 * w.hz).round();
        w.steps = steps.min((u64::MAX / 4) as f64) as u64;
        w.owed_steps = 0.0;
        for (k, m) in w.models.iter().enumerate() {
            w.next_boundary[k] = if m.ideal || w.steps == 0 || m.command_period_s <= 0.0 {
                0
            } else {
                // The boundary after the last substep's, as `intake` left it.
                let last = (w.steps - 1) as f64 / w.hz;
                ((last + TIME_EPS_S) / m.command_period_s).floor() as u64 + 1
            };
        }
        let pressed: Vec<bool> = truth.iter().map(|t| t.bumper != 0).collect();
        for (i, t) in truth.iter().enumerate() {
            w.set_truth(i, t);
        }
        w.contacts = from.header.contacts;
        let closest = from.header.min_separation_m;
        w.min_separation2 = if closest.is_finite() && closest >= 0.0 {
            closest * closest
        } else {
            f64::INFINITY
        };
        let overlap = from.header.max_overlap_m;
        w.max_overlap_m = if overlap.is_finite() && overlap > 0.0 {
            overlap
        } else {
            0.0
        };
        w.settle_contacts(&pressed);
        Ok(w)
    }

    /// How many times the world was restarted before this one (0 for a
    /// world made by [`World::new`]); its random streams are this restart's.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// Robot `index`'s truth as `world/state` carries it, or `None` past the end.
    pub fn truth(&self, index: usize) -> Option<RobotTruth> {
        let r = self.state(index)?;
        let o = self.odometry(index)?;
        Some(RobotTruth {
            id: r.id,
            bumper: u32::from(o.bumper),
            x_m: r.pose.translation.vector.x,
            y_m: r.pose.translation.vector.y,
            heading_rad: r.pose.rotation.angle(),
            v_m_s: r.v_m_s,
            omega_rad_s: r.omega_rad_s,
            left_counts: u32::from(o.left_counts),
            right_counts: u32::from(o.right_counts),
            odom_x_m: o.odom.translation.vector.x,
            odom_y_m: o.odom.translation.vector.y,
            odom_heading_rad: o.odom.rotation.angle(),
            perception: self.perception.totals[index],
        })
    }

    /// What [`World::resume`] would take up from this world as step `seq`:
    /// its time, counters and every robot's truth. The header's publish
    /// stamp, missed and bad commands and `last` are 0 (the caller's to fill).
    pub fn snapshot(&self, seq: u64) -> WorldResume {
        WorldResume {
            header: WorldStateHeader {
                header: Header {
                    seq,
                    sim_time_ns: swarm::time::s_to_ns(self.time_s()),
                    publish_mono_ns: 0,
                    sender: SENDER_WORLD,
                    count: 0,
                },
                contacts: self.contacts(),
                min_separation_m: self.min_separation_m(),
                max_overlap_m: self.max_overlap_m(),
                missed_commands: 0,
                bad_commands: 0,
                last: 0,
                restarts: self.restarts,
            },
            robots: (0..self.len()).filter_map(|i| self.truth(i)).collect(),
        }
    }

    /// Robot `i` as `t` says (already checked finite and in range).
    fn set_truth(&mut self, i: usize, t: &RobotTruth) {
        let m = *self.model(i);
        let (s, c) = t.heading_rad.sin_cos();
        (self.x[i], self.y[i], self.c[i], self.s[i]) = (t.x_m, t.y_m, c, s);
        // Ground speeds of the wheels that give v and omega (no wheel base:
        // no turn).
        let half = if m.inv_wheel_base_per_m > 0.0 {
            0.5 * t.omega_rad_s / m.inv_wheel_base_per_m
        } else {
            0.0
        };
        let (ground_l, ground_r) = (t.v_m_s - half, t.v_m_s + half);
        self.perception.totals[i] = t.perception;
        if m.synchro {
            let slip = m.wheel_slip;
            let v = if slip < 1.0 {
                t.v_m_s / (1.0 - slip)
            } else {
                t.v_m_s
            };
            let v = drive::saturate(v, m.max_wheel_speed_m_s);
            let w = drive::saturate(t.omega_rad_s, m.max_steer_rate_rad_s);
            (self.wheel_l[i], self.wheel_r[i]) = (v, w);
            (self.target_l[i], self.target_r[i]) = (v, w);
            (self.slip_l[i], self.slip_r[i]) = (slip, slip);
            let back = t.v_m_s * self.h;
            (self.px[i], self.py[i]) = (t.x_m - back * c, t.y_m - back * s);
            // The odometry frame placed so that the dead reckoning, started at
            // the true position, reads the published odometry pose.
            let odom = nalgebra::Isometry2::new(
                nalgebra::Vector2::new(t.odom_x_m, t.odom_y_m),
                t.odom_heading_rad,
            );
            let dead =
                nalgebra::Isometry2::new(nalgebra::Vector2::new(t.x_m, t.y_m), t.heading_rad);
            self.odom_origin[i] = dead * odom.inverse();
            (self.dead_x[i], self.dead_y[i]) = (t.x_m, t.y_m);
            (self.counts_l[i], self.counts_r[i]) = (0.0, 0.0);
            return;
        }
        if m.ideal {
            self.ideal_cmd[i] = Command::Wheels {
                left_m_s: ground_l,
                right_m_s: ground_r,
            };
            (self.wheel_l[i], self.wheel_r[i]) = (ground_l, ground_r);
            (self.px[i], self.py[i]) = (t.x_m, t.y_m);
        } else {
            // Under the mean slip the wheels turn faster than the body rolls
            // (all slip: the body does not roll, whatever the wheels do).
            let slip = m.wheel_slip;
            let turned = |g: f64| if slip < 1.0 { g / (1.0 - slip) } else { g };
            let l = drive::saturate(turned(ground_l), m.max_wheel_speed_m_s);
            let r = drive::saturate(turned(ground_r), m.max_wheel_speed_m_s);
            (self.wheel_l[i], self.wheel_r[i]) = (l, r);
            (self.target_l[i], self.target_r[i]) = (l, r);
            (self.slip_l[i], self.slip_r[i]) = (slip, slip);
            // The previous position one substep back along the heading, so
            // that the velocity read from the displacement is `v`.
            let back = t.v_m_s * self.h;
            (self.px[i], self.py[i]) = (t.x_m - back * c, t.y_m - back * s);
        }
        // The middle of the published count.
        self.counts_l[i] = f64::from(t.left_counts) + 0.5;
        self.counts_r[i] = f64::from(t.right_counts) + 0.5;
    }

    /// Builds the broad phase and the contact list on the resumed poses and
    /// re-derives which pairs and walls touch, counting no new touch.
    fn settle_contacts(&mut self, pressed: &[bool]) {
        let max_radius = self.radius.iter().copied().fold(0.0, f64::max);
        let (lo, hi) = grid_extent(&self.walls, &self.x, &self.y);
        self.grid = Grid::new(lo, hi, 2.0 * max_radius + SKIN_M, self.len());
        self.grid.build(&self.x, &self.y, &self.radius, &self.body);
        self.list.rebuild(&self.grid, &self.walls, &self.radius);
        self.anchor_x.copy_from_slice(&self.x);
        self.anchor_y.copy_from_slice(&self.y);
        self.rebuild = false;
        self.drift2 = 0.0;
        let scene = events::Scene {
            pairs: &self.list.pairs,
            reach: &self.list.reach,
            x: &self.x,
            y: &self.y,
            radius: &self.radius,
            walled_list: &self.list.walled_list,
            walled: &self.list.walled,
            rebuilt: true,
            walls: &self.walls,
        };
        self.touches
            .resume(&scene, pressed, &mut self.list.touching, &mut self.bumper);
    }
}

/// Checks one robot's truth: finite numbers, 16-bit counts.
fn check(t: &RobotTruth) -> Result<(), ResumeError> {
    let fields = [
        ("x_m", t.x_m),
        ("y_m", t.y_m),
        ("heading_rad", t.heading_rad),
        ("v_m_s", t.v_m_s),
        ("omega_rad_s", t.omega_rad_s),
        ("odom_x_m", t.odom_x_m),
        ("odom_y_m", t.odom_y_m),
        ("odom_heading_rad", t.odom_heading_rad),
        ("perception.error_sum_m", t.perception.error_sum_m),
        ("perception.error_sq_sum_m2", t.perception.error_sq_sum_m2),
        ("perception.error_max_m", t.perception.error_max_m),
    ];
    if let Some((field, _)) = fields.iter().find(|(_, v)| !v.is_finite()) {
        return Err(ResumeError::NotFinite { id: t.id, field });
    }
    for count in [t.left_counts, t.right_counts] {
        if count > u32::from(u16::MAX) {
            return Err(ResumeError::CountOutOfRange { id: t.id, count });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
