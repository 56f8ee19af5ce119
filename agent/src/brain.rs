//! The agent's state between messages: its estimator, what it last heard of its
//! neighbours and of the robots the camera shows it, and the step from all that to
//! a wheel command. Plain data in, plain messages out; the process loop owns the I/O.

use crate::drive::{unicycle, wheel_speeds};
use crate::estimate::{self, Estimator};
use crate::laws::{control, LawInputs, Peer};
use nalgebra::{Isometry2, Point2, Vector2};
use std::collections::{BTreeMap, VecDeque};
use swarm::geometry::Region;
use swarm::msg::{CmdKind, Detection, Header, Odometry, PoseMsg, WheelCmd};
use swarm::time::ns_to_s;
use swarm::topology::{Algorithm, RobotKind, RobotParams, RobotSpec, Topology};

/// What a neighbour published lately: its newest step, and its last few valid
/// positions by step (lockstep may ask for the one of an earlier step).
#[derive(Debug, Clone, Default)]
struct Heard {
    seq: u64,
    positions: VecDeque<(u64, Point2<f64>)>,
}

/// Valid positions kept per neighbour.
const HEARD_KEPT: usize = 4;

impl Heard {
    /// The newest valid position published at step `limit` or before.
    fn at_or_before(&self, limit: u64) -> Option<Point2<f64>> {
        self.positions
            .iter()
            .rev()
            .find(|(seq, _)| *seq <= limit)
            .map(|(_, p)| *p)
    }
}

/// One robot's mind.
pub struct Brain {
    id: u32,
    params: RobotParams,
    region: Region,
    offset: Vector2<f64>,
    algorithm: Algorithm,
    neighbour_ids: Vec<u32>,
    offsets: BTreeMap<u32, Vector2<f64>>,
    estimator: Estimator,
    neighbours: BTreeMap<u32, Heard>,
    /// Robots that are not in-neighbours, as the camera last showed them.
    seen: BTreeMap<u32, Point2<f64>>,
    clock_ns: u64,
    last_fix_s: Option<f64>,
    exposure_mono_ns: u64,
    /// Inputs the estimator refused (NaN, out of order, too old).
    pub refused: u64,
}

impl Brain {
    /// The brain of robot `me` in `topo`. It knows its own region, offset and model,
    /// its in-neighbours' ids and offsets, and nothing of anyone's pose yet.
    pub fn new(topo: &Topology, me: &RobotSpec) -> Brain {
        Brain {
            id: me.id,
            params: me.params.clone(),
            region: me.region.clone(),
            offset: me.offset,
            algorithm: topo.algorithm.clone(),
            neighbour_ids: topo.graph.in_neighbours(me.id),
            offsets: topo.robots.iter().map(|r| (r.id, r.offset)).collect(),
            estimator: Estimator::new(&me.params, None),
            neighbours: BTreeMap::new(),
            seen: BTreeMap::new(),
            clock_ns: 0,
            last_fix_s: None,
            exposure_mono_ns: 0,
            refused: 0,
        }
    }

    /// Takes a new region (the driver's rendezvous command): the law projects onto
    /// it from the next step.
    pub fn set_region(&mut self, region: Region) {
        self.region = region;
    }

    /// The robot's id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// The newest simulated time heard from the robot's own sensors.
    pub fn clock_ns(&self) -> u64 {
        self.clock_ns
    }

    /// The current pose estimate.
    pub fn pose(&self) -> Option<Isometry2<f64>> {
        self.estimator.pose()
    }

    /// An odometry reading of this robot.
    pub fn on_odometry(&mut self, o: &Odometry) {
        self.clock_ns = self.clock_ns.max(o.header.sim_time_ns);
        let exact = (self.params.kind == RobotKind::Ideal)
            .then(|| Isometry2::new(Vector2::new(o.odom_x_m, o.odom_y_m), o.odom_heading_rad));
        let reading = estimate::OdometryReading {
            t_s: o.header.sim_time_s(),
            left_counts: o.left_counts,
            right_counts: o.right_counts,
            bumper: o.bumper != 0,
            exact_pose: exact,
        };
        if self.estimator.odometry(&reading).is_err() {
            self.refused += 1;
        }
    }

    /// A camera frame exposed at `exposure_s`, now delivered.
    pub fn on_frame(&mut self, exposure_s: f64, exposure_mono_ns: u64, detections: &[Detection]) {
        for d in detections {
            let pose = Isometry2::new(Vector2::new(d.x_m, d.y_m), d.heading_rad);
            if d.id == self.id {
                let fix = estimate::Fix {
                    exposure_s,
                    pose,
                    confidence: f64::from(d.confidence),
                };
                match self.estimator.fix(&fix) {
                    Ok(_) => {
                        self.last_fix_s = Some(exposure_s);
                        self.exposure_mono_ns = exposure_mono_ns;
                    }
                    Err(_) => self.refused += 1,
                }
            } else if !self.neighbour_ids.contains(&d.id) && d.x_m.is_finite() && d.y_m.is_finite()
            {
                self.seen.insert(d.id, Point2::new(d.x_m, d.y_m));
            }
        }
    }

    /// A pose published by in-neighbour `j`.
    pub fn on_neighbour(&mut self, j: u32, p: &PoseMsg) {
        if !self.neighbour_ids.contains(&j) {
            return;
        }
        let heard = self.neighbours.entry(j).or_default();
        if p.header.seq >= heard.seq {
            heard.seq = p.header.seq;
            if p.valid != 0 && p.x_m.is_finite() && p.y_m.is_finite() {
                if heard.positions.len() == HEARD_KEPT {
                    heard.positions.pop_front();
                }
                heard
                    .positions
                    .push_back((p.header.seq, Point2::new(p.x_m, p.y_m)));
            }
        }
    }

    /// The in-neighbours that have not answered step `k` (or a later one) yet.
    pub fn missing_at(&self, k: u64) -> Vec<u32> {
        self.neighbour_ids
            .iter()
            .copied()
            .filter(|j| self.neighbours.get(j).is_none_or(|h| h.seq < k))
            .collect()
    }

    /// The pose message of step/cycle `seq` (marked invalid while there is no estimate).
    pub fn pose_msg(&self, seq: u64, now_ns: u64) -> PoseMsg {
        let now = ns_to_s(now_ns);
        let mut msg = PoseMsg {
            header: Header::new(seq, now_ns, self.id),
            since_fix_s: self
                .last_fix_s
                .map_or(f64::INFINITY, |t| (now - t).max(0.0)),
            ..Default::default()
        };
        if let Some(pose) = self.estimator.pose() {
            msg.x_m = pose.translation.vector.x;
            msg.y_m = pose.translation.vector.y;
            msg.heading_rad = pose.rotation.angle();
            msg.valid = 1;
        }
        msg
    }

    /// The law's velocity command now, or `None` without a pose estimate. The
    /// neighbours' positions are their newest published at step `limit` or before
    /// (`u64::MAX`: their newest).
    pub fn law(&self, limit: u64) -> Option<Vector2<f64>> {
        let pose = self.estimator.pose()?;
        let offset_of = |id: u32| {
            self.offsets
                .get(&id)
                .copied()
                .unwrap_or_else(Vector2::zeros)
        };
        let neighbours: Vec<Peer> = self
            .neighbours
            .iter()
            .filter_map(|(&id, h)| {
                h.at_or_before(limit).map(|position| Peer {
                    id,
                    position,
                    offset: offset_of(id),
                })
            })
            .collect();
        let others: Vec<Peer> = self
            .seen
            .iter()
            .map(|(&id, &position)| Peer {
                id,
                position,
                offset: offset_of(id),
            })
            .collect();
        let inputs = LawInputs {
            id: self.id,
            position: Point2::from(pose.translation.vector),
            offset: self.offset,
            region: &self.region,
            neighbours: &neighbours,
            others: &others,
            algorithm: &self.algorithm,
        };
        Some(control(&inputs))
    }

    /// The wheel command of step/cycle `seq`, from neighbours' poses of step `limit`
    /// or before: stop while not `running` or not localised.
    pub fn command(&self, seq: u64, limit: u64, now_ns: u64, running: bool) -> WheelCmd {
        let mut cmd = WheelCmd {
            exposure_mono_ns: self.exposure_mono_ns,
            ..WheelCmd::new(Header::new(seq, now_ns, self.id), CmdKind::Stop)
        };
        let (Some(u), Some(pose), true) = (self.law(limit), self.estimator.pose(), running) else {
            return cmd;
        };
        if !(u.x.is_finite() && u.y.is_finite()) {
            return cmd;
        }
        match self.params.kind {
            RobotKind::Ideal => {
                cmd.set_kind(CmdKind::Velocity);
                cmd.vx_m_s = u.x;
                cmd.vy_m_s = u.y;
            }
            // A Nomad runs the formation laws (`formation`), never this brain.
            RobotKind::Nomad200 => {}
            RobotKind::Create => {
                let uni = unicycle(&u, pose.rotation.angle(), self.algorithm.lookahead_m);
                let w = wheel_speeds(
                    &uni,
                    self.params.wheel_base_m,
                    self.params.max_wheel_speed_m_s,
                );
                cmd.set_kind(CmdKind::Wheels);
                cmd.left_m_s = w.left_m_s;
                cmd.right_m_s = w.right_m_s;
            }
        }
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::lookahead_point;

    /// The law sees the robot's centre (where the camera's marker is), not the point
    /// `L` ahead that the unicycle conversion moves exactly. The thesis feeds (2.1)
    /// "the position vector of a robot", and its regions and its criterion (the
    /// distance to the team optimum) are about where the robots are: fed the
    /// look-ahead point, the law would bring that point to the optimum and leave each
    /// robot up to `L` from it, in a direction set by its last heading. The centre
    /// follows the command only through the conversion's forward part (`v`), and
    /// turns to it: it settles on the optimum, the point `L` ahead of it wherever the
    /// robot last faced.
    #[test]
    fn the_law_sees_the_robots_centre_not_its_look_ahead_point() {
        let text = include_str!("../../topologies/thesis-circles.toml");
        let topo = swarm::topology::parse(text, "thesis-circles.toml").expect("a topology");
        let me = topo.robots[0].clone();
        let l = topo.algorithm.lookahead_m;
        assert!(l > 0.1, "a look-ahead that tells the points apart: {l}");
        let mut brain = Brain::new(&topo, &me);
        // Outside its region, facing +y, across the direction to the region: the
        // two points have different projections, so different commands.
        let centre = me.region.centroid() + Vector2::new(1.0, 0.3);
        let heading = std::f64::consts::FRAC_PI_2;
        let fix = Detection {
            id: me.id,
            confidence: 1.0,
            x_m: centre.x,
            y_m: centre.y,
            heading_rad: heading,
        };
        brain.on_frame(0.0, 1, &[fix]);
        let pose = brain.pose().expect("localised by the first fix");
        assert!((pose.translation.vector - centre.coords).norm() < 1e-12);
        // No neighbour heard yet: only the pull towards the region, beta (P(x) - x).
        let u = brain.law(u64::MAX).expect("a command");
        let beta = topo.algorithm.beta_per_s;
        let at = |x: Point2<f64>| (me.region.project(&x) - x) * beta;
        let ahead = lookahead_point(&pose, l);
        assert!((u - at(centre)).norm() < 1e-12, "{u} vs {}", at(centre));
        assert!((u - at(ahead)).norm() > 1e-3, "the points must differ here");
    }
}
