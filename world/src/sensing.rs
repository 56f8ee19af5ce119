//! Sensing (seed 000's formation laws): what each robot's rings, or its perfect
//! sensor, report of the others and of the walls, cast by the world with each
//! odometry reading.
//!
//! **Rings** (`sensing = "ring"`): the sonar ring's beams, then the infrared's;
//! ring beam `k` at `turret + 2 pi k / beams` from the robot's heading, from its
//! rim. A beam returns the distance from the rim to the nearest body or wall
//! inside its cone ([`crate::range`]), or no echo (`f32::INFINITY`) when that is
//! beyond `max_m` or nearer than `min_m` (the blind zone: a sonar still ringing
//! hears nothing). An echo is lost with probability `miss` (a specular reflection
//! sent it away), else scaled by `1 + noise * N(0, 1)` (at least 0). The draws
//! come from the robot's own stream (`"range/<id>"`, restart-keyed), only where a
//! beam has an echo, a miss before the noise, each only when its parameter is
//! not 0: a run repeats bit for bit, and switching one off does not shift the
//! others.
//!
//! **The turret** sweeps back and forth over `[0, sweep_rad]` at
//! `turret_rate_rad_s`, a triangle wave of simulated time (0 at time 0): a robot
//! standing still for `sweep_s` has had its beams over the gaps between them. A
//! function of time alone, so a restarted world carries it on.
//!
//! **Perfect** (`sensing = "perfect"`): every other robot whose centre is within
//! `perfect_range_m`, exactly, in the robot's body frame (x along its heading),
//! in the order of the topology.
//!
//! The bodies a robot may sense come from a broad-phase query
//! ([`Grid::for_each_within`] over [`Ring::reach`]), never all pairs, on a grid
//! built afresh at the cast's positions (once per state, for every robot): the
//! contact grid is a Verlet list whose positions lag by up to its drift margin,
//! and its build costs a small part of one ring's casts (BENCHMARKS.md, "Seed
//! 000's rings").

use crate::broad_phase::Grid;
use crate::range::{CastScratch, Ring};
use crate::{encoder, grid_extent, stream_name, World};
use nalgebra::{Isometry2, Point2};
use swarm::msg::{Header, RangeHeader, Sighting};
use swarm::rng::Stream;
use swarm::topology::{RingParams, Sensing, SensingKind};

/// One cast's context, as `robot/{id}/range` or `.../sighted` carry it in the
/// [`RangeHeader`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scan {
    /// The turret's angle from the heading.
    pub turret_rad: f64,
    /// The robot's odometry pose at the cast ([`crate::SensorReading::odom`]).
    pub odom: Isometry2<f64>,
    /// Readings of each ring (0 under perfect sensing).
    pub sonar: u32,
    /// Readings of each ring (0 under perfect sensing).
    pub infrared: u32,
}

impl Scan {
    /// As the wire carries it, under `header`.
    pub fn to_wire(&self, header: Header) -> RangeHeader {
        RangeHeader {
            header,
            turret_rad: self.turret_rad,
            odom_x_m: self.odom.translation.vector.x,
            odom_y_m: self.odom.translation.vector.y,
            odom_heading_rad: self.odom.rotation.angle(),
            sonar: self.sonar,
            infrared: self.infrared,
        }
    }
}

/// The sensors' parameters, streams and scratch buffers.
#[derive(Debug, Clone)]
pub(crate) struct Sensors {
    sensing: Sensing,
    rng: Vec<Stream>,
    grid: Grid,
    /// The substep count the grid was built at.
    grid_at: Option<u64>,
    /// The largest body radius, and how far from a robot's centre a body may
    /// answer one of its rings (the widest rim, the longer ring, that body).
    max_body_m: f64,
    ring_reach_m: f64,
    /// The bodies near the robot cast for, those near enough for the infrared,
    /// and which robots they are.
    near: Vec<(Point2<f64>, f64)>,
    near_ir: Vec<(Point2<f64>, f64)>,
    near_index: Vec<u32>,
    scratch: CastScratch,
    raw: Vec<Option<f64>>,
}

impl Sensors {
    /// Robots were put elsewhere without time passing: the grid is stale.
    pub(crate) fn moved(&mut self) {
        self.grid_at = None;
    }
}

/// A ring as [`crate::range`] casts it, its beam 0 at `turret_rad`.
fn ring(p: &RingParams, turret_rad: f64) -> Ring {
    Ring {
        beams: p.beams as usize,
        first_rad: turret_rad,
        half_angle_rad: p.half_angle_rad,
        max_m: if p.max_m.is_finite() {
            p.max_m.max(0.0)
        } else {
            0.0
        },
    }
}

/// The turret's angle at `t_s`: a triangle wave over `[0, sweep_rad]`, rising
/// at `rate_rad_s` from 0 at time 0 (0 when it does not sweep).
pub fn turret_rad(sweep_rad: f64, rate_rad_s: f64, t_s: f64) -> f64 {
    if !(sweep_rad > 0.0 && rate_rad_s > 0.0 && t_s.is_finite() && sweep_rad.is_finite()) {
        return 0.0;
    }
    let phase = (t_s * rate_rad_s).rem_euclid(2.0 * sweep_rad);
    if phase <= sweep_rad {
        phase
    } else {
        2.0 * sweep_rad - phase
    }
}

impl World {
    /// Turns the rings or the perfect sensor on (formation laws: the topology's
    /// `sensing`), or off with `None`. The streams are this world's restart's.
    pub fn set_sensing(&mut self, sensing: Option<Sensing>) {
        self.sensors = sensing.map(|sensing| {
            let n = self.len();
            let max_radius = self.radius.iter().copied().fold(0.0, f64::max);
            let (lo, hi) = grid_extent(&self.walls, &self.x, &self.y);
            let longest = ring(&sensing.sonar, 0.0)
                .max_m
                .max(ring(&sensing.infrared, 0.0).max_m);
            Box::new(Sensors {
                max_body_m: max_radius,
                ring_reach_m: 2.0 * max_radius + longest,
                sensing,
                rng: self
                    .ids
                    .iter()
                    .map(|&id| {
                        Stream::new(self.seed, "world", &stream_name("range", id, self.restarts))
                    })
                    .collect(),
                grid: Grid::new(lo, hi, 2.0 * max_radius + crate::SKIN_M, n),
                grid_at: None,
                near: Vec::new(),
                near_ir: Vec::new(),
                near_index: Vec::new(),
                scratch: CastScratch::default(),
                raw: Vec::new(),
            })
        });
    }

    /// The sensing set by [`Self::set_sensing`].
    pub fn sensing(&self) -> Option<&Sensing> {
        self.sensors.as_deref().map(|s| &s.sensing)
    }

    /// The turret's angle from the heading now (every robot's: they start together).
    pub fn turret_rad(&self) -> f64 {
        self.sensing().map_or(0.0, |s| {
            turret_rad(s.sweep_rad, s.turret_rate_rad_s, self.time_s())
        })
    }

    /// Robot `index`'s rings now, into `out` (cleared first: the sonar readings,
    /// then the infrared): `None` past the end or unless the rings are on.
    pub fn range(&mut self, index: usize, out: &mut Vec<f32>) -> Option<Scan> {
        out.clear();
        if index >= self.len() || self.sensing()?.kind != SensingKind::Ring {
            return None;
        }
        let turret = self.turret_rad();
        let odom = self.odometry(index)?.odom;
        let reach = self.sensors.as_deref()?.ring_reach_m;
        self.gather(index, reach);
        let walls = self.walls.bounds();
        let (centre, heading, rim) = (
            Point2::new(self.x[index], self.y[index]),
            self.s[index].atan2(self.c[index]),
            self.radius[index],
        );
        let s = self.sensors.as_deref_mut()?;
        let (sonar, infrared) = (s.sensing.sonar, s.sensing.infrared);
        for p in [sonar, infrared] {
            let ring = ring(&p, turret);
            // Only the bodies within the infrared's shorter reach: most of the
            // sonar's are too far for it.
            let bodies = if p.max_m < sonar.max_m {
                let reach2 = ring.reach(rim, s.max_body_m).powi(2);
                s.near_ir.clear();
                s.near_ir.extend(
                    s.near
                        .iter()
                        .filter(|(c, _)| (c - centre).norm_squared() <= reach2),
                );
                &s.near_ir
            } else {
                &s.near
            };
            ring.cast_pruned(
                centre,
                heading,
                rim,
                bodies,
                walls,
                &mut s.scratch,
                &mut s.raw,
            );
            let rng = &mut s.rng[index];
            out.extend(s.raw.iter().map(|d| reading(*d, &p, rng)));
        }
        Some(Scan {
            turret_rad: turret,
            odom,
            sonar: sonar.beams,
            infrared: infrared.beams,
        })
    }

    /// Robot `index`'s perfect sensor now, into `out` (cleared first): `None`
    /// past the end or unless perfect sensing is on.
    pub fn sighted(&mut self, index: usize, out: &mut Vec<Sighting>) -> Option<Scan> {
        out.clear();
        let range = self.sensing()?.perfect_range_m;
        if index >= self.len() || self.sensing()?.kind != SensingKind::Perfect {
            return None;
        }
        let odom = self.odometry(index)?.odom;
        let reach = if range.is_finite() {
            range.max(0.0)
        } else {
            0.0
        };
        self.gather(index, reach);
        let (x, y, c, s) = (self.x[index], self.y[index], self.c[index], self.s[index]);
        let sensors = self.sensors.as_deref_mut()?;
        // The grid's order is its cells': the topology's order is the same
        // whatever the grid.
        sensors.near_index.sort_unstable();
        out.extend(sensors.near_index.iter().map(|&j| {
            let j = j as usize;
            let (dx, dy) = (self.x[j] - x, self.y[j] - y);
            Sighting {
                id: self.ids[j],
                reserved: 0,
                x_m: c * dx + s * dy,
                y_m: -s * dx + c * dy,
            }
        }));
        Some(Scan {
            turret_rad: self.turret_rad(),
            odom,
            sonar: 0,
            infrared: 0,
        })
    }

    /// The other robots whose centres are within `reach` of robot `index`'s,
    /// into the sensors' `near` (with their radii) and `near_index`, from the
    /// broad phase of the present positions.
    fn gather(&mut self, index: usize, reach: f64) {
        let Some(s) = self.sensors.as_deref_mut() else {
            return;
        };
        if s.grid_at != Some(self.steps) {
            s.grid.build(&self.x, &self.y, &self.radius, &self.body);
            s.grid_at = Some(self.steps);
        }
        let (x, y) = (self.x[index], self.y[index]);
        let reach2 = reach * reach;
        s.near.clear();
        s.near_index.clear();
        let grid = &s.grid;
        grid.for_each_within(x, y, reach, |slot| {
            let j = grid.order[slot];
            if j as usize == index {
                return;
            }
            let (bx, by) = (grid.x[slot], grid.y[slot]);
            let (dx, dy) = (bx - x, by - y);
            if dx * dx + dy * dy <= reach2 {
                s.near.push((Point2::new(bx, by), grid.radius[slot]));
                s.near_index.push(j);
            }
        });
    }
}

/// One beam's reading from its exact nearest surface `d`, under ring `p`'s blind
/// zone, misses and noise.
fn reading(d: Option<f64>, p: &RingParams, rng: &mut Stream) -> f32 {
    let Some(d) = d else {
        return f32::INFINITY;
    };
    if d < p.min_m {
        return f32::INFINITY;
    }
    if p.miss > 0.0 && rng.uniform() < p.miss {
        return f32::INFINITY;
    }
    let d = if p.noise > 0.0 {
        (d * (1.0 + p.noise * encoder::standard_normal(rng))).max(0.0)
    } else {
        d
    };
    d as f32
}

#[cfg(test)]
mod tests;
