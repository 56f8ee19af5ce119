//! A formation robot's mind (seed 000): asleep and awake at random, and each time it
//! wakes, one iteration of its line law: stand still for a sweep of the turret,
//! make out the robots around from its rings ([`crate::perceive`]), pick a goal
//! ([`crate::line`]), and move at most `v` towards it, kept off the others by the
//! avoidance the topology names, until it gets there, has moved `v`, or falls asleep.
//!
//! Everything is in the robot's odometry frame (its own: the world gives a Nomad its
//! dead-reckoned pose from where it started; an ideal point's is the field's). The
//! wake and sleep times come from the robot's own stream of the run's seed, keyed by
//! simulated time, so lockstep runs repeat bit for bit.

use crate::circle::{self, Space};
use crate::line::{self, Plan, Spacing};
use crate::perceive::{self, RingShape, Sample, Seen};
use crate::walls;
use nalgebra::{Isometry2, Point2, Vector2};
use swarm::msg::{CmdKind, Header, Odometry, Phase, RangeHeader, Sighting, WheelCmd};
use swarm::rng::Stream;
use swarm::time::ns_to_s;
use swarm::topology::{
    Activation, Avoid, Formation as Params, Law, RingParams, RobotKind, RobotParams, RobotSpec,
    Sensing, SensingKind, Topology,
};

/// An ideal point moves at the Nomad's top speed, 20 in/s, so that the two kinds'
/// times compare.
const IDEAL_SPEED_M_S: f64 = 20.0 * 0.0254;

/// The push of an obstacle at contact, against the goal's pull of 1.
const PUSH_AT_CONTACT: f64 = 1.5;

/// How close (rim to surface) a formation robot drives up to what is ahead of it.
const CLEARANCE_M: f64 = 0.0254;

/// Heading error (rad) beyond which a synchronous drive steers before it translates.
const TURN_FIRST_RAD: f64 = 1.0;

/// The limited range: a wall ahead within `wall_distance` and this is reached (our
/// choice: two inches, about the sonar's noise at that distance and a goal's
/// tolerance).
const WALL_TOLERANCE_M: f64 = 2.0 * 0.0254;

/// Where merge-then-circle and the limited range are, over activations (seed 000,
/// 3.3 and 3.4). The plain states above are each activation's; this is the law's.
#[derive(Debug, Clone, PartialEq)]
enum Stage {
    /// 3.4 step 1: straight on along the heading it first woke with.
    ToWall { heading: Option<Vector2<f64>> },
    /// 3.4 step 2: along the walls, the wall on its right, past `corners` corners;
    /// `first` its position at the first.
    OnWall {
        along: Vector2<f64>,
        corners: u8,
        first: Option<Point2<f64>>,
    },
    /// 3.4 steps 3 and 4: to the midpoint of its first and third corners; `slow`
    /// activations in a row slower than the slow speed (blocked by those already
    /// there) count as arrived.
    ToCentre { centre: Point2<f64>, slow: u32 },
    /// 3.4 step 4: asleep at the centre (`gather_sleep`).
    Gathering,
    /// 3.3 step 1: to the midpoint of `R_f` and `R_c`; `slow` activations in a row
    /// slower than the slow speed.
    Merging { slow: u32 },
    /// 3.3 step 2: merged, asleep `T`.
    MergedAsleep,
    /// 3.3 step 3: `first` the space its first look saw (it then sleeps `T` and
    /// looks again); `searching` once it found itself surrounded (the looks are
    /// discarded and it looks each activation until a space appears).
    Seeking {
        first: Option<Space>,
        searching: bool,
    },
    /// 3.3 step 3: moving out into the space (`r`, or `r + d_o + r_o` after a
    /// search); asleep `T` after.
    MovingOut,
    /// 3.3 step 4.
    Balancing,
}

impl Stage {
    fn start(law: Law) -> Option<Stage> {
        match law {
            Law::CircleMerge => Some(Stage::Merging { slow: 0 }),
            Law::CircleLimitedRange => Some(Stage::ToWall { heading: None }),
            _ => None,
        }
    }

    fn phase(&self) -> Phase {
        match self {
            Stage::ToWall { .. } => Phase::ToWall,
            Stage::OnWall { corners: 0, .. } => Phase::WallCorner0,
            Stage::OnWall { corners: 1, .. } => Phase::WallCorner1,
            Stage::OnWall { .. } => Phase::WallCorner2,
            Stage::ToCentre { .. } => Phase::ToCentre,
            Stage::Gathering => Phase::Gathering,
            Stage::Merging { .. } => Phase::Merging,
            Stage::MergedAsleep => Phase::MergedAsleep,
            Stage::Seeking { .. } | Stage::MovingOut => Phase::SeekingSpace,
            Stage::Balancing => Phase::Balancing,
        }
    }
}

/// What the robot is doing.
#[derive(Debug, Clone, PartialEq)]
enum State {
    Asleep {
        until_s: f64,
    },
    Sensing {
        until_s: f64,
        awake_until_s: f64,
    },
    Moving {
        goal: Point2<f64>,
        then: Option<Point2<f64>>,
        travelled_m: f64,
        /// How far it may go: `v`, or merge-then-circle's explicit moves out.
        budget_m: f64,
        awake_until_s: f64,
    },
    AtGoal {
        awake_until_s: f64,
    },
}

/// What the agent publishes of a decision (`robot/{id}/perceived`).
#[derive(Debug, Clone, PartialEq)]
pub struct Perceived {
    /// The header: the odometry pose at the scan, no beams.
    pub header: RangeHeader,
    /// The robots made out, in the body frame.
    pub robots: Vec<Sighting>,
}

/// One formation robot's mind.
pub struct FormationBrain {
    id: u32,
    law: Law,
    params: Params,
    sensing: Sensing,
    activation: Activation,
    robot: RobotParams,
    period_s: f64,
    rng: Stream,
    state: State,
    pose: Option<Isometry2<f64>>,
    /// The last odometry position, for the distance travelled.
    last_position: Option<Point2<f64>>,
    /// This activation's sweep.
    sonar: Vec<Sample>,
    infrared: Vec<Sample>,
    sighted: Vec<Point2<f64>>,
    /// The newest cast, for avoidance while moving: obstacle points and their
    /// distance from the centre.
    obstacles: Vec<(Point2<f64>, f64)>,
    avoiding: bool,
    /// Merge-then-circle's and the limited range's stage (`None` for the others).
    stage: Option<Stage>,
    /// Its position where it merged (or gathered): the centre of its circle's move.
    merged_at: Option<Point2<f64>>,
    /// Where and when this activation began, for its speed.
    woke: Option<(Point2<f64>, f64)>,
    /// The next sleep's length when the stage asks for a long one (`T`).
    long_sleep: Option<f64>,
    /// Asleep for a stage's long sleep (its phase is the stage's).
    long_asleep: bool,
    /// Times it woke.
    pub activations: u64,
    /// Clusters its scans did not take for robots.
    pub rejected: u64,
}

impl FormationBrain {
    /// The mind of robot `me` under `topo` (a formation law's: `None` otherwise).
    pub fn new(topo: &Topology, me: &RobotSpec) -> Option<FormationBrain> {
        let params = topo.algorithm.formation?;
        let first_sleep = {
            let mut rng = Stream::new(topo.seed, "agent", &format!("activation/{}", me.id));
            let (lo, hi) = topo.activation?.asleep_s;
            let s = lo + (hi - lo) * rng.uniform();
            (rng, s)
        };
        Some(FormationBrain {
            id: me.id,
            law: topo.algorithm.law,
            params,
            sensing: topo.sensing?,
            activation: topo.activation?,
            robot: me.params.clone(),
            period_s: topo.timing.control_period_s,
            rng: first_sleep.0,
            state: State::Asleep {
                until_s: first_sleep.1,
            },
            pose: None,
            last_position: None,
            sonar: Vec::new(),
            infrared: Vec::new(),
            sighted: Vec::new(),
            obstacles: Vec::new(),
            avoiding: false,
            stage: Stage::start(topo.algorithm.law),
            merged_at: None,
            woke: None,
            long_sleep: None,
            long_asleep: false,
            activations: 0,
            rejected: 0,
        })
    }

    /// The driver's command: from now on, `law` (a formation law; the circle laws
    /// with `radius_m`, or the radius it had), from wherever the robot is. A move
    /// under the old law ends where it is; the robot's wake and sleep go on.
    pub fn take(&mut self, law: Law, radius_m: Option<f64>) {
        if !law.is_formation() {
            return;
        }
        self.law = law;
        if radius_m.is_some() {
            self.params.radius_m = radius_m;
        }
        if let State::Moving { awake_until_s, .. } = self.state {
            self.state = State::AtGoal { awake_until_s };
        }
        self.avoiding = false;
        // Merge-then-circle and the limited range start over.
        self.stage = Stage::start(law);
        self.merged_at = None;
        self.long_sleep = None;
    }

    /// The law it runs now.
    pub fn law(&self) -> Law {
        self.law
    }

    /// The robot's id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// The phase the robot is in.
    /// Merge-then-circle and the limited range show their stage while moving or at
    /// their goal and through the stage's long sleeps; every activation still shows
    /// `Sensing` (the supervisor counts activations by it).
    pub fn phase(&self) -> Phase {
        match (&self.state, &self.stage) {
            (State::Sensing { .. }, _) => return Phase::Sensing,
            (State::Asleep { .. }, Some(stage)) if self.long_asleep => return stage.phase(),
            (State::Asleep { .. }, _) => return Phase::Asleep,
            (_, Some(stage)) => return stage.phase(),
            _ => {}
        }
        match &self.state {
            State::Asleep { .. } => Phase::Asleep,
            State::Sensing { .. } => Phase::Sensing,
            State::Moving { .. } if self.avoiding => Phase::Avoiding,
            State::Moving { .. } => Phase::Moving,
            State::AtGoal { .. } => Phase::AtGoal,
        }
    }

    /// The newest odometry pose (its own frame).
    pub fn on_odometry(&mut self, o: &Odometry) {
        let (x, y, h) = (o.odom_x_m, o.odom_y_m, o.odom_heading_rad);
        if !(x.is_finite() && y.is_finite() && h.is_finite()) {
            return;
        }
        let pose = Isometry2::new(Vector2::new(x, y), h);
        if let (State::Moving { travelled_m, .. }, Some(last)) =
            (&mut self.state, self.last_position)
        {
            *travelled_m += (Point2::from(pose.translation.vector) - last).norm();
        }
        self.last_position = Some(Point2::from(pose.translation.vector));
        self.pose = Some(pose);
    }

    fn radius(&self) -> f64 {
        self.robot.body_radius_m
    }

    /// One cast of the rings.
    pub fn on_range(&mut self, h: &RangeHeader, readings: &[f32]) {
        let (x, y, th) = (h.odom_x_m, h.odom_y_m, h.odom_heading_rad);
        if !(x.is_finite() && y.is_finite() && th.is_finite() && h.turret_rad.is_finite()) {
            return;
        }
        let pose = Isometry2::new(Vector2::new(x, y), th);
        let ns = (h.sonar as usize).min(readings.len());
        let ni = (h.infrared as usize).min(readings.len() - ns);
        let (sonar, infrared) = (&readings[..ns], &readings[ns..ns + ni]);
        let mut cast = Vec::new();
        perceive::samples_of(&pose, h.turret_rad, sonar, &mut cast);
        let sonar_cast = cast.len();
        perceive::samples_of(&pose, h.turret_rad, infrared, &mut cast);
        if matches!(self.state, State::Sensing { .. }) {
            self.sonar.extend_from_slice(&cast[..sonar_cast]);
            self.infrared.extend_from_slice(&cast[sonar_cast..]);
        }
        let centre = Point2::from(pose.translation.vector);
        let r = self.radius();
        self.obstacles.clear();
        for s in cast.iter().filter(|s| s.range.is_finite()) {
            let u = Vector2::new(s.bearing.cos(), s.bearing.sin());
            self.obstacles
                .push((centre + u * (r + s.range), r + s.range));
        }
    }

    /// Perfect sensing's sightings.
    pub fn on_sighted(&mut self, h: &RangeHeader, robots: &[Sighting]) {
        let pose = Isometry2::new(Vector2::new(h.odom_x_m, h.odom_y_m), h.odom_heading_rad);
        if !pose.translation.vector.iter().all(|v| v.is_finite()) {
            return;
        }
        let centre = Point2::from(pose.translation.vector);
        let points: Vec<Point2<f64>> = robots
            .iter()
            .filter(|s| s.x_m.is_finite() && s.y_m.is_finite())
            .map(|s| pose * Point2::new(s.x_m, s.y_m))
            .collect();
        let r = self.radius();
        self.obstacles.clear();
        for p in &points {
            let d = (p - centre).norm();
            if d > 0.0 {
                let surface = (d - r).max(0.0);
                self.obstacles
                    .push((centre + (p - centre) * (surface / d), surface));
            }
        }
        if matches!(self.state, State::Sensing { .. }) {
            self.sighted = points;
        }
    }

    fn draw(&mut self, (lo, hi): (f64, f64)) -> f64 {
        lo + (hi - lo) * self.rng.uniform()
    }

    /// The command of the step at `now_ns`, and what it perceived if it decided a goal
    /// in this step. A robot not `running` (held by the driver) stands and sleeps.
    pub fn step(&mut self, seq: u64, now_ns: u64, running: bool) -> (WheelCmd, Option<Perceived>) {
        let now = ns_to_s(now_ns);
        let stop = WheelCmd::new(Header::new(seq, now_ns, self.id), CmdKind::Stop);
        let (Some(pose), true) = (self.pose, running) else {
            return (stop, None);
        };
        let me = Point2::from(pose.translation.vector);
        let mut perceived = None;
        // A state may end and the next begin within one step.
        for _ in 0..3 {
            match self.state.clone() {
                State::Asleep { until_s } if now >= until_s => {
                    self.activations += 1;
                    let awake = self.draw(self.activation.awake_s);
                    // The turret goes over its sweep and back: a window of a whole
                    // period fills every gap between beams wherever it starts. At
                    // least a step of readings, however short the sweep.
                    let sweep = (2.0 * self.sensing.sweep_s()).max(self.period_s);
                    self.sonar.clear();
                    self.infrared.clear();
                    self.sighted.clear();
                    self.woke = Some((me, now));
                    self.long_asleep = false;
                    self.state = State::Sensing {
                        until_s: now + sweep,
                        awake_until_s: now + awake,
                    };
                    return (stop, None);
                }
                State::Sensing {
                    until_s,
                    awake_until_s,
                } if now >= until_s => {
                    let seen = self.made_out(me);
                    perceived = Some(self.perceived(seq, now_ns, &pose, &seen));
                    let (plan, far) = match self.stage {
                        Some(_) => self.stage_decide(me, pose.rotation.angle(), &seen),
                        None => (self.decide(me, &seen), false),
                    };
                    self.state = match plan {
                        Plan::Stay => State::AtGoal { awake_until_s },
                        Plan::Go(g) if far => self.moving_out(me, g, now, awake_until_s),
                        Plan::Go(g) => self.moving(me, g, None, awake_until_s),
                        Plan::Via { first, then } => {
                            self.moving(me, first, Some(then), awake_until_s)
                        }
                    };
                }
                State::Moving { awake_until_s, .. } | State::AtGoal { awake_until_s }
                    if now >= awake_until_s =>
                {
                    self.sleep(me, now);
                }
                State::Moving {
                    goal,
                    then,
                    travelled_m,
                    budget_m,
                    awake_until_s,
                } => {
                    let close = (goal - me).norm();
                    let reached = close <= self.params.goal_tolerance_m
                        || (then.is_some() && close <= 0.25 * self.params.cutoff_m);
                    if reached {
                        self.state = match then {
                            // At the intermediate point: on to p_d, within the same v.
                            Some(p_d) => State::Moving {
                                goal: p_d,
                                then: None,
                                travelled_m,
                                budget_m,
                                awake_until_s,
                            },
                            None => State::AtGoal { awake_until_s },
                        };
                        continue;
                    }
                    if travelled_m >= budget_m {
                        self.state = State::AtGoal { awake_until_s };
                        continue;
                    }
                    let budget = budget_m - travelled_m;
                    return (
                        self.drive(seq, now_ns, &pose, goal, close.min(budget)),
                        perceived,
                    );
                }
                _ => break,
            }
        }
        (stop, perceived)
    }

    fn sleep(&mut self, me: Point2<f64>, now: f64) {
        // Drawn whatever the sleep, so that the stream's use does not depend on it.
        let asleep = self.draw(self.activation.asleep_s);
        self.stage_at_sleep(me, now);
        self.avoiding = false;
        let long = self.long_sleep.take();
        self.long_asleep = long.is_some();
        self.state = State::Asleep {
            until_s: now + long.unwrap_or(asleep),
        };
    }

    /// Whether this activation was slow: the distance it moved over its time awake
    /// below merge-then-circle's slow speed.
    fn was_slow(&self, me: Point2<f64>, now: f64) -> bool {
        match self.woke {
            Some((at, t)) if now > t => {
                (me - at).norm() / (now - t) < self.params.merge.slow_speed_m_s
            }
            _ => false,
        }
    }

    /// At the end of an activation: merged (or arrived at the centre) after `N` slow
    /// activations in a row, out in the space: the stage's next, and its long sleep.
    fn stage_at_sleep(&mut self, me: Point2<f64>, now: f64) {
        let m = self.params.merge;
        let slow = self.was_slow(me, now);
        let count = |n: u32| if slow { n + 1 } else { 0 };
        match self.stage.clone() {
            Some(Stage::Merging { slow: n }) => {
                let n = count(n);
                self.stage = Some(if n >= m.slow_iterations {
                    self.merged_at = Some(me);
                    self.long_sleep = Some(m.sleep_s);
                    Stage::MergedAsleep
                } else {
                    Stage::Merging { slow: n }
                });
            }
            Some(Stage::ToCentre { centre, slow: n }) => {
                let n = count(n);
                let there = (me - centre).norm() <= self.params.goal_tolerance_m;
                self.stage = Some(if there || n >= m.slow_iterations {
                    self.merged_at = Some(me);
                    self.long_sleep = Some(m.gather_sleep_s);
                    Stage::Gathering
                } else {
                    Stage::ToCentre { centre, slow: n }
                });
            }
            Some(Stage::MovingOut) => {
                self.long_sleep = Some(m.sleep_s);
                self.stage = Some(Stage::Balancing);
            }
            _ => {}
        }
    }

    /// One activation of merge-then-circle or the limited range: the plan, and
    /// whether it is one of the paper's explicit moves out (not limited to `v`).
    fn stage_decide(&mut self, me: Point2<f64>, heading: f64, seen: &Seen) -> (Plan, bool) {
        let Some(stage) = self.stage.clone() else {
            return (Plan::Stay, false);
        };
        let m = self.params.merge;
        let (v, r_o) = (self.params.step_m, self.radius());
        let walls = || {
            let (sonar, infrared) = (&self.sensing.sonar, &self.sensing.infrared);
            let mut w =
                walls::wall_readings(&self.sonar, me, r_o, sonar.half_angle_rad, &seen.robots);
            w.extend(walls::wall_readings(
                &self.infrared,
                me,
                r_o,
                infrared.half_angle_rad,
                &seen.robots,
            ));
            w
        };
        let (next, plan, far) = match stage {
            Stage::ToWall { heading: h } => {
                let h = h.unwrap_or_else(|| Vector2::new(heading.cos(), heading.sin()));
                let s = walls::to_wall(me, h, &walls(), m.wall_distance_m, v, WALL_TOLERANCE_M);
                if s.corner {
                    let next = Stage::OnWall {
                        along: s.along,
                        corners: 0,
                        first: None,
                    };
                    (next, Plan::Stay, false)
                } else {
                    (Stage::ToWall { heading: Some(h) }, Plan::Go(s.goal), false)
                }
            }
            Stage::OnWall {
                along,
                corners,
                first,
            } => {
                let s = walls::follow(me, along, &walls(), m.wall_distance_m, v, WALL_TOLERANCE_M);
                let corners = corners + u8::from(s.corner);
                let first = if corners == 1 && first.is_none() {
                    Some(me)
                } else {
                    first
                };
                match first {
                    // The third corner: the centre is the midpoint of it and the first.
                    Some(f) if corners >= 3 => {
                        let centre = nalgebra::center(&f, &me);
                        (Stage::ToCentre { centre, slow: 0 }, Plan::Go(centre), false)
                    }
                    _ => {
                        let next = Stage::OnWall {
                            along: s.along,
                            corners,
                            first,
                        };
                        let plan = if s.corner {
                            Plan::Stay
                        } else {
                            Plan::Go(s.goal)
                        };
                        (next, plan, false)
                    }
                }
            }
            Stage::ToCentre { centre, slow } => {
                (Stage::ToCentre { centre, slow }, Plan::Go(centre), false)
            }
            Stage::Merging { slow } => (
                Stage::Merging { slow },
                circle::merge_goal(me, &seen.robots),
                false,
            ),
            Stage::MergedAsleep | Stage::Gathering => self.seek(me, seen, None, false),
            Stage::Seeking { first, searching } => self.seek(me, seen, first, searching),
            // It woke before it got out: on with the balancing.
            Stage::MovingOut | Stage::Balancing => {
                let merged = self.merged_at.unwrap_or(me);
                let plan =
                    circle::balance(me, merged, &seen.robots, v, self.params.goal_tolerance_m);
                (Stage::Balancing, plan, false)
            }
        };
        self.stage = Some(next);
        (plan, far)
    }

    /// 3.3 step 3, one look: the first (then asleep `T`), the second (the same space:
    /// out `r` into it), or a search's (out `r + d_o + r_o`). Two looks that saw
    /// different spaces: the second is taken for a first (the scan does not say).
    fn seek(
        &mut self,
        me: Point2<f64>,
        seen: &Seen,
        first: Option<Space>,
        searching: bool,
    ) -> (Stage, Plan, bool) {
        let m = self.params.merge;
        let (r_o, d_o) = (self.radius(), self.params.cutoff_m);
        let r = self.params.radius_m.unwrap_or(0.0);
        let reach = r + d_o + r_o;
        let space = circle::empty_space(me, &seen.robots, reach, r_o);
        match (space, first, searching) {
            (Space::Surrounded, _, _) => (
                Stage::Seeking {
                    first: None,
                    searching: true,
                },
                Plan::Stay,
                false,
            ),
            (Space::Empty { bearing, .. }, _, true) => (
                Stage::MovingOut,
                Plan::Go(circle::toward(me, bearing, reach)),
                true,
            ),
            (Space::Empty { bearing, .. }, Some(a), false) if circle::same_space(a, space) => (
                Stage::MovingOut,
                Plan::Go(circle::toward(me, bearing, r)),
                true,
            ),
            (Space::Empty { .. }, _, false) => {
                self.long_sleep = Some(m.sleep_s);
                (
                    Stage::Seeking {
                        first: Some(space),
                        searching: false,
                    },
                    Plan::Stay,
                    false,
                )
            }
        }
    }

    /// A move out of `dist` (not `v`): awake long enough to make it at a quarter of
    /// its top speed.
    fn moving_out(
        &mut self,
        me: Point2<f64>,
        goal: Point2<f64>,
        now: f64,
        awake_until_s: f64,
    ) -> State {
        let dist = (goal - me).norm();
        let top = match self.robot.kind {
            RobotKind::Ideal => IDEAL_SPEED_M_S,
            _ => self.robot.max_wheel_speed_m_s,
        };
        let awake_until_s = awake_until_s.max(now + 4.0 * dist / top.max(1e-3) + 5.0);
        if dist <= self.params.goal_tolerance_m {
            return State::AtGoal { awake_until_s };
        }
        State::Moving {
            goal,
            then: None,
            travelled_m: 0.0,
            budget_m: dist,
            awake_until_s,
        }
    }

    fn moving(
        &mut self,
        me: Point2<f64>,
        goal: Point2<f64>,
        then: Option<Point2<f64>>,
        awake_until_s: f64,
    ) -> State {
        let goal = if then.is_some() {
            goal
        } else {
            line::clip(me, goal, self.params.step_m)
        };
        if then.is_none() && (goal - me).norm() <= self.params.goal_tolerance_m {
            return State::AtGoal { awake_until_s };
        }
        State::Moving {
            goal,
            then,
            travelled_m: 0.0,
            budget_m: self.params.step_m,
            awake_until_s,
        }
    }

    /// The robots this activation's sweep made out.
    fn made_out(&mut self, me: Point2<f64>) -> Seen {
        if self.sensing.kind == SensingKind::Perfect {
            return Seen {
                robots: self.sighted.clone(),
                rejected: 0,
            };
        }
        let r = self.radius();
        let shape = |p: &RingParams| RingShape {
            beams: p.beams,
            half_angle_rad: p.half_angle_rad,
            noise: p.noise,
        };
        let sonar = perceive::robots(&self.sonar, shape(&self.sensing.sonar), me, r);
        let infrared = perceive::robots(&self.infrared, shape(&self.sensing.infrared), me, r);
        let seen = perceive::merge(sonar, infrared, r);
        self.rejected += seen.rejected as u64;
        seen
    }

    fn decide(&self, me: Point2<f64>, seen: &Seen) -> Plan {
        let spacing = Spacing {
            cutoff_m: self.params.cutoff_m,
            radius_m: self.radius(),
        };
        match self.law {
            Law::LineExisting => line::existing(me, &seen.robots),
            Law::LineModified => line::modified(me, &seen.robots, spacing),
            Law::LineLeastSquares => line::least_squares(me, &seen.robots),
            Law::CircleExisting | Law::CircleModified => match self.params.radius_m {
                Some(r) if self.law == Law::CircleExisting => circle::existing(me, &seen.robots, r),
                Some(r) => circle::modified(me, &seen.robots, r),
                // The topology check requires the radius of a circle law.
                None => Plan::Stay,
            },
            // Not a formation law: the topology check keeps it from here.
            _ => Plan::Stay,
        }
    }

    fn perceived(&self, seq: u64, now_ns: u64, pose: &Isometry2<f64>, seen: &Seen) -> Perceived {
        let inv = pose.inverse();
        Perceived {
            header: RangeHeader {
                header: Header::new(seq, now_ns, self.id),
                turret_rad: 0.0,
                odom_x_m: pose.translation.vector.x,
                odom_y_m: pose.translation.vector.y,
                odom_heading_rad: pose.rotation.angle(),
                sonar: 0,
                infrared: 0,
            },
            robots: seen
                .robots
                .iter()
                .map(|p| {
                    let b = inv * p;
                    Sighting {
                        id: 0,
                        reserved: 0,
                        x_m: b.x,
                        y_m: b.y,
                    }
                })
                .collect(),
        }
    }

    /// The direction to go in: the goal's pull and the obstacles' push.
    fn heading_to(&mut self, me: Point2<f64>, goal: Point2<f64>) -> Vector2<f64> {
        let to_goal = goal - me;
        let pull = if to_goal.norm() > 0.0 {
            to_goal.normalize()
        } else {
            Vector2::zeros()
        };
        let r = self.radius();
        let d_o = self.params.cutoff_m;
        let near = self.obstacles.iter().filter(|(_, rho)| *rho < d_o);
        match self.params.avoid {
            Avoid::None => {
                self.avoiding = false;
                pull
            }
            Avoid::PotentialField => {
                // The push's direction from every near reading, weighted by how near;
                // its size from the nearest, so that many beams on one robot do not
                // push harder than one.
                let (mut dir, mut strongest) = (Vector2::zeros(), 0.0f64);
                for (p, rho) in near {
                    let closeness = ((d_o - rho) / (d_o - r).max(1e-9)).clamp(0.0, 1.0);
                    let away = me - p;
                    if away.norm() > 0.0 {
                        dir += away.normalize() * closeness;
                    }
                    strongest = strongest.max(closeness);
                }
                self.avoiding = strongest > 0.0;
                let push = if dir.norm() > 0.0 {
                    dir.normalize() * (PUSH_AT_CONTACT * strongest * strongest)
                } else {
                    Vector2::zeros()
                };
                pull + push
            }
            Avoid::LeftSwerve => {
                // An obstacle within d_o ahead (within 45 degrees of the way to the
                // goal): swerve to its left.
                let ahead = near.into_iter().any(|(p, _)| {
                    let d = p - me;
                    d.norm() > 0.0 && d.normalize().dot(&pull) > std::f64::consts::FRAC_1_SQRT_2
                });
                self.avoiding = ahead;
                if ahead {
                    Vector2::new(-pull.y, pull.x)
                } else {
                    pull
                }
            }
        }
    }

    /// The command that takes the robot towards `goal`, at most `left` more.
    fn drive(
        &mut self,
        seq: u64,
        now_ns: u64,
        pose: &Isometry2<f64>,
        goal: Point2<f64>,
        left: f64,
    ) -> WheelCmd {
        let me = Point2::from(pose.translation.vector);
        let want = self.heading_to(me, goal);
        let strength = want.norm().min(1.0);
        let mut cmd = WheelCmd::new(Header::new(seq, now_ns, self.id), CmdKind::Stop);
        if strength <= 1e-9 {
            return cmd;
        }
        let dir = want / want.norm();
        match self.robot.kind {
            RobotKind::Ideal => {
                // Never past what is left this period.
                let speed = (IDEAL_SPEED_M_S * strength).min(left / self.period_s);
                cmd.set_kind(CmdKind::Velocity);
                cmd.vx_m_s = dir.x * speed;
                cmd.vy_m_s = dir.y * speed;
            }
            _ => {
                let heading = pose.rotation.angle();
                let err = (dir.y.atan2(dir.x) - heading + std::f64::consts::PI)
                    .rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                let max_steer = self.robot.steer.max_rate_rad_s;
                // Steer to cancel the error in a few periods.
                let steer = (err / (3.0 * self.period_s)).clamp(-max_steer, max_steer);
                let vmax = self.robot.max_wheel_speed_m_s;
                let accel = self.robot.max_wheel_accel_m_s2;
                // Slow enough to stop within what is left, and short of the nearest
                // body or wall ahead (within 60 degrees of the heading), a command
                // period's travel and an inch of margin before it: the push alone
                // lets a robot at full speed reach another.
                let ahead = Vector2::new(heading.cos(), heading.sin());
                let gap = self
                    .obstacles
                    .iter()
                    .filter(|(p, _)| {
                        let d = p - me;
                        d.norm() > 0.0 && d.normalize().dot(&ahead) > 0.5
                    })
                    .map(|(_, rho)| rho - self.radius())
                    .fold(f64::INFINITY, f64::min);
                let room = (gap - CLEARANCE_M).max(0.0).min(left);
                let stoppable = if accel.is_finite() && accel > 0.0 {
                    let v = (2.0 * accel * room).sqrt();
                    // The command holds a period before the next: cover at most the
                    // room in it.
                    v.min(room / self.period_s)
                } else {
                    room / self.period_s
                };
                let speed = if err.abs() > TURN_FIRST_RAD {
                    0.0
                } else {
                    (vmax * strength * err.cos())
                        .min(stoppable)
                        .min(left / self.period_s)
                        .max(0.0)
                };
                cmd.set_kind(CmdKind::Synchro);
                cmd.speed_m_s = speed;
                cmd.steer_rad_s = steer;
            }
        }
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn topo(law: &str, kind: &str) -> Topology {
        let sensing = if kind == "ideal" {
            "\n[sensing]\nkind = \"perfect\"\n"
        } else {
            ""
        };
        let text = format!(
            r#"
name = "t"
seed = 3
units = "in"
[time]
mode = "lockstep"
duration = 60
control_period = 0.05
[field]
size = [240, 240]
[robot_model]
kind = "{kind}"
[algorithm]
law = "{law}"
step = 12
cutoff = 18
{sensing}
[[robot]]
id = 1
start = [100, 100]
[[robot]]
id = 2
start = [150, 100]
"#
        );
        swarm::topology::parse(&text, "t.toml").expect("a topology")
    }

    fn odometry(x: f64, y: f64, h: f64) -> Odometry {
        Odometry {
            odom_x_m: x,
            odom_y_m: y,
            odom_heading_rad: h,
            ..Default::default()
        }
    }

    #[test]
    fn it_sleeps_then_senses_still_then_moves_and_counts_its_activations() {
        let t = topo("line-modified", "ideal");
        let mut b = FormationBrain::new(&t, &t.robots[0]).expect("a formation law");
        b.on_odometry(&odometry(0.0, 0.0, 0.0));
        assert_eq!(b.phase(), Phase::Asleep);
        let mut phases = Vec::new();
        let mut perceived = 0;
        for k in 0..400u64 {
            let now = k * 50_000_000;
            // Perfect sensing: the other robot 1 m ahead, in the body frame.
            let h = RangeHeader::default();
            b.on_sighted(
                &h,
                &[Sighting {
                    id: 2,
                    reserved: 0,
                    x_m: 1.0,
                    y_m: 0.0,
                }],
            );
            let (cmd, p) = b.step(k, now, true);
            perceived += usize::from(p.is_some());
            if b.phase() == Phase::Sensing {
                assert_eq!(cmd.kind(), Ok(CmdKind::Stop), "still while it senses");
            }
            if phases.last() != Some(&b.phase()) {
                phases.push(b.phase());
            }
        }
        assert!(b.activations >= 2, "{phases:?}");
        assert_eq!(perceived as u64, b.activations);
        assert!(phases.contains(&Phase::Moving), "{phases:?}");
        // Held by the driver: a stop, whatever the state.
        let (cmd, _) = b.step(401, 401 * 50_000_000, false);
        assert_eq!(cmd.kind(), Ok(CmdKind::Stop));
    }

    #[test]
    fn the_same_seed_wakes_at_the_same_instants_and_another_seed_does_not() {
        let t = topo("line-existing", "nomad200");
        let run = |t: &Topology| {
            let mut b = FormationBrain::new(t, &t.robots[0]).unwrap();
            b.on_odometry(&odometry(0.0, 0.0, 0.0));
            (0..600u64)
                .map(|k| {
                    b.step(k, k * 50_000_000, true);
                    b.phase()
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(&t), run(&t));
        let mut other = t.clone();
        other.seed = 4;
        assert_ne!(run(&t), run(&other));
    }

    /// Section 3.4's first steps on one Nomad in a 200 by 160 in field its frame sees
    /// turned, its rings read exactly (a 90-beam ring, every step): straight to a
    /// wall, along the walls past three corners, to the midpoint of the first and
    /// third, and asleep there; the phases in that order.
    #[test]
    fn a_limited_range_robot_finds_the_field_centre_along_the_walls() {
        use crate::walls::tests::{reading, rect};
        let inch = 0.0254;
        let text = r#"
name = "t"
seed = 2
units = "in"
[time]
mode = "lockstep"
duration = 1200
control_period = 0.05
[field]
size = [200, 160]
[robot_model]
kind = "nomad200"
[algorithm]
law = "circle-limited-range"
radius = 28
step = 12
cutoff = 18
gather_sleep = 100
[[robot]]
id = 1
start = [60, 50]
"#;
        let t = swarm::topology::parse(text, "t.toml").expect("a topology");
        let mut b = FormationBrain::new(&t, &t.robots[0]).unwrap();
        // The odometry frame: the field turned by 20 degrees about its corner, the
        // robot at its start heading 200 degrees in it (towards the left wall).
        let frame = Isometry2::new(Vector2::new(0.5, -0.3), 20f64.to_radians());
        let walls = rect(200.0 * inch, 160.0 * inch, &frame);
        let mut at = frame * Point2::new(60.0 * inch, 50.0 * inch);
        let mut heading = 200f64.to_radians();
        let dt = t.timing.control_period_s;
        let mut phases = Vec::new();
        for k in 0..40_000u64 {
            b.on_odometry(&odometry(at.x, at.y, heading));
            let ring: Vec<f32> = (0..90)
                .map(|i| {
                    let bearing = heading + (4.0 * i as f64).to_radians();
                    reading(at, bearing, 12.5f64.to_radians(), &walls) as f32
                })
                .collect();
            let h = RangeHeader {
                odom_x_m: at.x,
                odom_y_m: at.y,
                odom_heading_rad: heading,
                sonar: 90,
                ..Default::default()
            };
            b.on_range(&h, &ring);
            let (cmd, _) = b.step(k, (k as f64 * dt * 1e9) as u64, true);
            if cmd.kind() == Ok(CmdKind::Synchro) {
                heading += cmd.steer_rad_s * dt;
                at += Vector2::new(heading.cos(), heading.sin()) * cmd.speed_m_s * dt;
            }
            let p = b.phase();
            if ![Phase::Asleep, Phase::Sensing].contains(&p) && phases.last() != Some(&p) {
                phases.push(p);
            }
            if p == Phase::Gathering {
                break;
            }
        }
        assert_eq!(
            phases,
            [
                Phase::ToWall,
                Phase::WallCorner0,
                Phase::WallCorner1,
                Phase::WallCorner2,
                Phase::ToCentre,
                Phase::Gathering
            ]
        );
        let centre = frame * Point2::new(100.0 * inch, 80.0 * inch);
        assert!(
            (at - centre).norm() < 2.0 * inch,
            "{} in from the centre",
            (at - centre).norm() / inch
        );
        assert_eq!(b.merged_at, Some(at));
        // Its frame: what it worked out is in it, not the field's.
        let Some(Stage::Gathering) = b.stage else {
            panic!("{:?}", b.stage)
        };
    }

    #[test]
    fn a_nomad_steers_before_it_translates_and_never_exceeds_its_limits() {
        let t = topo("line-existing", "nomad200");
        let mut b = FormationBrain::new(&t, &t.robots[0]).unwrap();
        let pose = Isometry2::new(Vector2::new(0.0, 0.0), 0.0);
        b.pose = Some(pose);
        // A goal straight behind: turn in place first.
        let cmd = b.drive(0, 0, &pose, Point2::new(-0.3, 0.0), 0.3);
        assert_eq!(cmd.kind(), Ok(CmdKind::Synchro));
        assert_eq!(cmd.speed_m_s, 0.0);
        assert!(cmd.steer_rad_s.abs() <= t.robots[0].params.steer.max_rate_rad_s + 1e-12);
        // Ahead: translate, at most its top speed.
        let cmd = b.drive(0, 0, &pose, Point2::new(3.0, 0.0), 0.3);
        assert!(cmd.speed_m_s > 0.0 && cmd.speed_m_s <= t.robots[0].params.max_wheel_speed_m_s);
    }

    #[test]
    fn the_potential_field_pushes_off_a_near_obstacle_and_the_swerve_goes_left() {
        let t = topo("line-existing", "nomad200");
        let mut b = FormationBrain::new(&t, &t.robots[0]).unwrap();
        let me = Point2::new(0.0, 0.0);
        // An obstacle surface 0.3 m ahead (inside d_o = 18 in), the goal beyond it.
        b.obstacles = vec![(Point2::new(0.3, 0.0), 0.3)];
        let goal = Point2::new(2.0, 0.0);
        let f = b.heading_to(me, goal);
        assert!(b.avoiding && f.x < 1.0, "{f}");
        b.params.avoid = Avoid::LeftSwerve;
        let f = b.heading_to(me, goal);
        assert!(f.y > 0.9 && f.x.abs() < 1e-9, "{f}");
        b.params.avoid = Avoid::None;
        assert_eq!(b.heading_to(me, goal), Vector2::new(1.0, 0.0));
    }
}

/// The brains of a whole team on ideal points moved exactly as commanded, each fed
/// perfect sensing: the laws' behaviour without the world's physics.
#[cfg(test)]
mod team {
    use super::*;

    fn run(law: &str, steps: u64) -> Vec<Point2<f64>> {
        run_with(law, "", "", 6, steps, 5)
    }

    /// `extra` more `[algorithm]` keys, `sensing` more `[sensing]` keys, `n` robots.
    fn run_with(
        law: &str,
        extra: &str,
        sensing: &str,
        n: u32,
        steps: u64,
        seed: u64,
    ) -> Vec<Point2<f64>> {
        let text = format!(
            r#"
name = "t"
seed = {seed}
units = "in"
[time]
mode = "lockstep"
duration = 600
control_period = 0.05
[field]
size = [240, 240]
[robot_model]
kind = "ideal"
[algorithm]
law = "{law}"
step = 12
cutoff = 18
avoid = "none"
{extra}
[sensing]
kind = "perfect"
{sensing}
[random_start]
region = {{ box = {{ min = [60, 60], max = [180, 180] }} }}
clearance = 6
{}
"#,
            (1..=n)
                .map(|i| format!("[[robot]]\nid = {i}\nstart = \"random\"\n"))
                .collect::<String>()
        );
        let topo = swarm::topology::parse(&text, "t.toml").expect("a topology");
        let mut brains: Vec<FormationBrain> = topo
            .robots
            .iter()
            .map(|r| FormationBrain::new(&topo, r).unwrap())
            .collect();
        let mut at: Vec<Point2<f64>> = topo.robots.iter().map(|r| r.start).collect();
        let dt = topo.timing.control_period_s;
        for k in 0..steps {
            let now = (k as f64 * dt * 1e9) as u64;
            let mut moves = Vec::new();
            for (i, b) in brains.iter_mut().enumerate() {
                b.on_odometry(&Odometry {
                    odom_x_m: at[i].x,
                    odom_y_m: at[i].y,
                    ..Default::default()
                });
                let h = RangeHeader {
                    odom_x_m: at[i].x,
                    odom_y_m: at[i].y,
                    ..Default::default()
                };
                let seen: Vec<Sighting> = (0..at.len())
                    .filter(|&j| j != i)
                    .map(|j| Sighting {
                        id: j as u32,
                        reserved: 0,
                        x_m: at[j].x - at[i].x,
                        y_m: at[j].y - at[i].y,
                    })
                    .collect();
                b.on_sighted(&h, &seen);
                let (cmd, _) = b.step(k, now, true);
                moves.push(Vector2::new(cmd.vx_m_s, cmd.vy_m_s) * dt);
            }
            for (p, m) in at.iter_mut().zip(moves) {
                *p += m;
            }
        }
        at
    }

    fn rms_to_fit(points: &[Point2<f64>]) -> f64 {
        swarm::lines::line_figures(points).unwrap().straightness_m
    }

    #[test]
    fn ideal_points_form_a_line_under_each_law() {
        for law in ["line-existing", "line-modified", "line-least-squares"] {
            let end = run(law, 12_000);
            let rms = rms_to_fit(&end);
            assert!(rms < 0.0254, "{law}: {rms} m from a line: {end:?}");
        }
    }

    /// The least-squares circle through `points` (Kasa's algebraic fit): centre,
    /// radius and the RMS of the points' distances from it.
    fn circle_fit(points: &[Point2<f64>]) -> (Point2<f64>, f64, f64) {
        // x^2 + y^2 = 2 a x + 2 b y + c, in least squares.
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut rhs = nalgebra::Vector3::<f64>::zeros();
        for p in points {
            let row = nalgebra::Vector3::new(2.0 * p.x, 2.0 * p.y, 1.0);
            m += row * row.transpose();
            rhs += row * (p.x * p.x + p.y * p.y);
        }
        let sol = m.lu().solve(&rhs).expect("points not on one line");
        let c = Point2::new(sol.x, sol.y);
        let radius = (sol.z + c.coords.norm_squared()).sqrt();
        let rms = (points
            .iter()
            .map(|p| ((p - c).norm() - radius).powi(2))
            .sum::<f64>()
            / points.len() as f64)
            .sqrt();
        (c, radius, rms)
    }

    const IN: f64 = 0.0254;

    /// Sections 3.1 and 3.2 on six ideal points, r = 28 in, from four random starts:
    /// both form a circle near r. (The paper reports, for its physical robots, radii
    /// short of r, 20 in and 21 in, and a better circle for the modified law; ideal
    /// points moved exactly do neither: over seeds 1 to 10 the existing law's radius
    /// is 24.6 to 27.7 in, radial RMS 0.3 to 3.2 in, the modified law's 26.1 to 32.7
    /// in, RMS 0.9 to 3.4 in: the fixed points are rough circles, not exact ones.)
    #[test]
    fn ideal_points_form_a_circle_under_the_existing_and_modified_laws() {
        let r = 28.0 * IN;
        for law in ["circle-existing", "circle-modified"] {
            for seed in 1..=4 {
                let start = run_with(law, "radius = 28", "", 6, 0, seed);
                let end = run_with(law, "radius = 28", "", 6, 3000, seed);
                let (_, r0, rms0) = circle_fit(&start);
                let (c, radius, rms) = circle_fit(&end);
                let d: Vec<f64> = end.iter().map(|p| (p - c).norm() / IN).collect();
                let what = format!(
                    "{law}, seed {seed}: radius {:.2} in, radial RMS {:.2} in (start: {:.1}, {:.1}), distances {d:.1?}",
                    radius / IN,
                    rms / IN,
                    r0 / IN,
                    rms0 / IN
                );
                eprintln!("{what}");
                assert!(rms < 0.15 * r, "{what}");
                assert!(radius > 0.85 * r && radius < 1.2 * r, "{what}");
            }
        }
    }

    /// Section 3.3 on six ideal points for a circle of 120 in, wider than what they
    /// see (perfect sensing to 100 in): they merge, move out into the empty space and
    /// even out their neighbours, and end on a circle about where they merged.
    #[test]
    fn ideal_points_merge_then_form_a_circle_wider_than_their_range() {
        let r = 120.0 * IN;
        let keys = "radius = 120\nmerge_sleep = 30";
        let end = run_with("circle-merge", keys, "range = 100", 6, 24_000, 5);
        let (c, radius, rms) = circle_fit(&end);
        let d: Vec<f64> = end.iter().map(|p| (p - c).norm() / IN).collect();
        let what = format!(
            "radius {:.2} in, radial RMS {:.2} in, distances {d:.1?}",
            radius / IN,
            rms / IN
        );
        eprintln!("{what}");
        assert!(rms < 0.15 * r, "{what}");
        assert!(radius > 0.8 * r && radius < 1.2 * r, "{what}");
    }
}
