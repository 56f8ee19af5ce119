//! The robot's own pose estimate (the robot's "Server"): odometry fused with
//! late camera fixes.
//!
//! Two frames are kept apart. The *odometry frame* is where dead reckoning
//! lives: the pose `O(t)` integrated from encoder counts (or, for ideal
//! robots, the exact odometer's pose) since the first reading, never
//! corrected. The *camera frame* is the floor as the camera sees it. The
//! estimator holds one correction `C` (camera from odometry), so that the
//! estimate is `C * O(t)`.
//!
//! The camera's fixes (each a [`Fix`]: the marker's pose in a frame and the
//! frame's exposure time) arrive late: a frame exposed at `t_e` is delivered
//! about 0.1 s after. The estimator keeps a short history of `(t, O(t))`, so a
//! fix is fused against the estimate *at `t_e`*, `C * O(t_e)`; the new
//! correction `C' = F * O(t_e)^-1` (with `F` the fused pose) then carries the
//! odometry motion since `t_e`, `O(t_e)^-1 * O(t_now)`, on top of `F`. That
//! is exactly replaying the odometry since the exposure, so latency costs no
//! lag.
//!
//! Fusion is a scalar Kalman-like blend, one gain for position and one for
//! heading: each has a standard deviation that grows while odometry runs alone
//! (in proportion to the distance the wheels roll, plus a little per second)
//! and shrinks at each fusion; a fix's own deviation is the camera's
//! nominal one divided by its confidence. The first fix replaces the
//! estimate (and any prior) outright: the camera frame is the one the
//! neighbours share. Headings are blended on the circle.
//!
//! Everything is deterministic. Bad input is rejected with an error and leaves
//! the estimate as it was.

use nalgebra::{Isometry2, UnitComplex, Vector2};
use std::collections::VecDeque;
use swarm::topology::RobotParams;

/// How far back (s) odometry is kept for late fixes; many times the
/// camera's latency.
pub const HISTORY_S: f64 = 2.0;

/// At most this many odometry samples are kept, whatever their rate.
pub const HISTORY_MAX_SAMPLES: usize = 8192;

/// Nominal standard deviation of a fix's position at confidence 1 (m).
pub const CAMERA_POSITION_STD_M: f64 = 0.005;

/// Nominal standard deviation of a fix's heading at confidence 1 (rad).
pub const CAMERA_HEADING_STD_RAD: f64 = 0.02;

/// Standard deviation of a prior pose (position m; heading, in rad, is ten times it).
pub const PRIOR_POSITION_STD_M: f64 = 0.1;

/// Smallest growth of dead reckoning's deviation per metre a wheel rolls,
/// whatever the robot's `encoder_noise + wheel_slip` says.
pub const MIN_DRIFT_PER_M: f64 = 0.02;

/// Growth of dead reckoning's position deviation per second (m/s), for
/// everything the encoders do not see (and a floor for exact odometry).
pub const TIME_DRIFT_M_S: f64 = 0.005;

/// Growth of dead reckoning's heading deviation per second (rad/s).
pub const TIME_DRIFT_RAD_S: f64 = 0.01;

/// While the bumper is pressed the wheels may slip against the obstacle: the
/// drift grows this many times faster.
pub const BUMP_DRIFT_FACTOR: f64 = 5.0;

/// One odometry reading of the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryReading {
    /// Simulated time of the reading (s).
    pub t_s: f64,
    /// Left wheel encoder, counting up forward, wrapping at 16 bits.
    pub left_counts: u16,
    /// Right wheel encoder, counting up forward, wrapping at 16 bits.
    pub right_counts: u16,
    /// The bumper is pressed.
    pub bumper: bool,
    /// Ideal robots: the exact odometer pose (any fixed frame); when this and
    /// the previous reading both have one, its change is used instead of the counts.
    pub exact_pose: Option<Isometry2<f64>>,
}

/// One camera fix of this robot's marker: where a frame saw it, and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
    /// Simulated time the frame was exposed (s); earlier than its delivery.
    pub exposure_s: f64,
    /// The detected pose on the floor.
    pub pose: Isometry2<f64>,
    /// The detector's confidence, in (0, 1]; larger values are taken as 1.
    pub confidence: f64,
}

/// What a fix did to the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fusion {
    /// The first fix: the estimate is now the fix.
    Replaced,
    /// Blended in with these gains (0: ignored, 1: replaced).
    Blended {
        /// Weight of the fix's position.
        position_gain: f64,
        /// Weight of the fix's heading.
        heading_gain: f64,
    },
}

/// Why a fix was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixError {
    /// A NaN or infinite time or pose.
    NotFinite,
    /// Confidence zero, negative or NaN.
    NoConfidence,
    /// Exposed before the oldest odometry kept; with an estimate already
    /// running, a pose that old would only pull it back.
    OlderThanHistory,
    /// Exposed before the last fix fused.
    OutOfOrder,
}

/// Why an odometry reading was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometryError {
    /// A NaN or infinite time or exact pose.
    NotFinite,
    /// Older than the previous reading.
    TimeWentBack,
}

/// Standard deviations of the current estimate, as the estimator models them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// Position (m).
    pub position_m: f64,
    /// Heading (rad).
    pub heading_rad: f64,
}

/// Cumulative growth of the dead-reckoning deviations since the start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Drift {
    position_m: f64,
    heading_rad: f64,
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    t_s: f64,
    odom: Isometry2<f64>,
    drift: Drift,
}

/// The deviation of the last fusion (or the prior) and the drift counter then.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    /// Exposure time of the fix; `None` for a prior.
    exposure_s: Option<f64>,
    std: Uncertainty,
    drift: Drift,
}

#[derive(Debug, Clone, Copy)]
struct Previous {
    t_s: f64,
    left: u16,
    right: u16,
    exact: Option<Isometry2<f64>>,
}

/// The pose estimator of one robot. Feed it every [`OdometryReading`] with
/// [`Estimator::odometry`] and every [`Fix`] of its marker with [`Estimator::fix`];
/// read [`Estimator::pose`].
#[derive(Debug, Clone)]
pub struct Estimator {
    /// `None` when the counts cannot be turned into distance.
    metres_per_count: Option<f64>,
    wheel_base_m: f64,
    drift_per_m: f64,
    previous: Option<Previous>,
    odom: Isometry2<f64>,
    drift: Drift,
    history: VecDeque<Sample>,
    /// Camera frame from odometry frame; `None` until a prior or a fix.
    correction: Option<Isometry2<f64>>,
    anchor: Option<Anchor>,
    bumper: bool,
}

/// Signed change of a 16-bit wrapping encoder: the shorter way round, so a
/// wheel may roll at most 32767 counts between readings.
pub fn count_delta(previous: u16, now: u16) -> i16 {
    now.wrapping_sub(previous) as i16
}

impl Estimator {
    /// An estimator for a robot with these parameters, starting from `prior`
    /// (the topology's start pose, say) or from nothing: then [`Self::pose`] is
    /// `None` until the first fix.
    ///
    /// If `counts_per_rev` or `wheel_diameter_m` is not positive and finite the
    /// counts are ignored (only exact odometer poses move the estimate); a
    /// wheel base that is not positive and finite means the counts give no turn.
    pub fn new(params: &RobotParams, prior: Option<Isometry2<f64>>) -> Self {
        let metres_per_count =
            std::f64::consts::PI * params.wheel_diameter_m / params.counts_per_rev;
        let usable = |x: f64| x.is_finite() && x > 0.0;
        let prior = prior.filter(finite_pose);
        let noise = (params.encoder_noise + params.wheel_slip.abs()).max(MIN_DRIFT_PER_M);
        Estimator {
            metres_per_count: (usable(params.wheel_diameter_m) && usable(params.counts_per_rev))
                .then_some(metres_per_count),
            wheel_base_m: if usable(params.wheel_base_m) {
                params.wheel_base_m
            } else {
                0.0
            },
            drift_per_m: if noise.is_finite() {
                noise
            } else {
                MIN_DRIFT_PER_M
            },
            previous: None,
            odom: Isometry2::identity(),
            drift: Drift::default(),
            history: VecDeque::new(),
            correction: prior,
            anchor: prior.map(|_| Anchor {
                exposure_s: None,
                std: Uncertainty {
                    position_m: PRIOR_POSITION_STD_M,
                    heading_rad: 10.0 * PRIOR_POSITION_STD_M,
                },
                drift: Drift::default(),
            }),
            bumper: false,
        }
    }

    /// The estimate at the latest odometry reading, in the camera's frame.
    pub fn pose(&self) -> Option<Isometry2<f64>> {
        self.correction.map(|c| c * self.odom)
    }

    /// The modelled standard deviations of [`Self::pose`].
    pub fn uncertainty(&self) -> Option<Uncertainty> {
        let a = self.anchor?;
        Some(Uncertainty {
            position_m: a.std.position_m + (self.drift.position_m - a.drift.position_m).max(0.0),
            heading_rad: a.std.heading_rad
                + (self.drift.heading_rad - a.drift.heading_rad).max(0.0),
        })
    }

    /// Whether the latest odometry reading had the bumper pressed.
    pub fn bumper(&self) -> bool {
        self.bumper
    }

    /// Time of the latest odometry reading used.
    pub fn time_s(&self) -> Option<f64> {
        self.previous.map(|p| p.t_s)
    }

    /// Dead reckoning: move the estimate by the wheels' travel since the
    /// previous reading (the first reading only sets the baseline).
    pub fn odometry(&mut self, reading: &OdometryReading) -> Result<(), OdometryError> {
        if !reading.t_s.is_finite() || reading.exact_pose.is_some_and(|p| !finite_pose(&p)) {
            return Err(OdometryError::NotFinite);
        }
        let Some(previous) = self.previous else {
            self.record(reading);
            return Ok(());
        };
        if reading.t_s < previous.t_s {
            return Err(OdometryError::TimeWentBack);
        }
        let dt = reading.t_s - previous.t_s;
        let (step, rolled_m, turned_rad) = match (previous.exact, reading.exact_pose) {
            (Some(before), Some(now)) => (before.inverse() * now, 0.0, 0.0),
            _ => self.wheel_step(&previous, reading),
        };
        // A press at either end of the step: the slip happened somewhere in it.
        let bump = if reading.bumper || self.bumper {
            BUMP_DRIFT_FACTOR
        } else {
            1.0
        };
        self.odom *= step;
        self.drift.position_m += bump * (self.drift_per_m * rolled_m + TIME_DRIFT_M_S * dt);
        self.drift.heading_rad += bump * (self.drift_per_m * turned_rad + TIME_DRIFT_RAD_S * dt);
        self.record(reading);
        Ok(())
    }

    /// Fuse a (late) camera fix of this robot's marker; see the module doc.
    ///
    /// A fix exposed after the latest odometry reading is taken as
    /// exposed at it. The first fix ever may be older than the history
    /// (the agent started late): it is then taken as exposed at the oldest
    /// reading kept, losing only the motion in between.
    pub fn fix(&mut self, fix: &Fix) -> Result<Fusion, FixError> {
        if !(fix.exposure_s.is_finite() && finite_pose(&fix.pose)) {
            return Err(FixError::NotFinite);
        }
        if fix.confidence.is_nan() || fix.confidence <= 0.0 {
            return Err(FixError::NoConfidence);
        }
        let confidence = fix.confidence.min(1.0);
        let last_fused = self.anchor.and_then(|a| a.exposure_s);
        if last_fused.is_some_and(|t| fix.exposure_s < t) {
            return Err(FixError::OutOfOrder);
        }
        let then = match self.odometry_at(fix.exposure_s) {
            Some(s) => s,
            None if last_fused.is_none() => self.history[0],
            None => return Err(FixError::OlderThanHistory),
        };
        let camera = Uncertainty {
            position_m: CAMERA_POSITION_STD_M / confidence,
            heading_rad: CAMERA_HEADING_STD_RAD / confidence,
        };
        let (fused, std, outcome) = match (self.correction, self.anchor, last_fused) {
            (Some(c), Some(anchor), Some(_)) => {
                let predicted = c * then.odom;
                let std_then = Uncertainty {
                    position_m: anchor.std.position_m
                        + (then.drift.position_m - anchor.drift.position_m).max(0.0),
                    heading_rad: anchor.std.heading_rad
                        + (then.drift.heading_rad - anchor.drift.heading_rad).max(0.0),
                };
                let kp = gain(std_then.position_m, camera.position_m);
                let kh = gain(std_then.heading_rad, camera.heading_rad);
                let p = predicted.translation.vector;
                let position = p + kp * (fix.pose.translation.vector - p);
                let turn = (predicted.rotation.inverse() * fix.pose.rotation).angle();
                let heading = predicted.rotation * UnitComplex::new(kh * turn);
                let fused = Isometry2::from_parts(position.into(), heading);
                let std = Uncertainty {
                    position_m: std_then.position_m * (1.0 - kp).sqrt(),
                    heading_rad: std_then.heading_rad * (1.0 - kh).sqrt(),
                };
                let outcome = Fusion::Blended {
                    position_gain: kp,
                    heading_gain: kh,
                };
                (fused, std, outcome)
            }
            _ => (fix.pose, camera, Fusion::Replaced),
        };
        self.correction = Some(fused * then.odom.inverse());
        self.anchor = Some(Anchor {
            exposure_s: Some(fix.exposure_s),
            std,
            drift: then.drift,
        });
        Ok(outcome)
    }

    fn record(&mut self, reading: &OdometryReading) {
        self.previous = Some(Previous {
            t_s: reading.t_s,
            left: reading.left_counts,
            right: reading.right_counts,
            exact: reading.exact_pose,
        });
        self.bumper = reading.bumper;
        self.history.push_back(Sample {
            t_s: reading.t_s,
            odom: self.odom,
            drift: self.drift,
        });
        // Keep one sample at or before the horizon, so that all of the last
        // HISTORY_S can be interpolated.
        let horizon = reading.t_s - HISTORY_S;
        while self.history.len() > HISTORY_MAX_SAMPLES
            || (self.history.len() > 1 && self.history[1].t_s <= horizon)
        {
            self.history.pop_front();
        }
    }

    /// The body-frame motion from the wheel counts, and how far the wheels
    /// rolled and turned the robot (for the drift).
    fn wheel_step(
        &self,
        previous: &Previous,
        reading: &OdometryReading,
    ) -> (Isometry2<f64>, f64, f64) {
        let Some(per_count) = self.metres_per_count else {
            return (Isometry2::identity(), 0.0, 0.0);
        };
        let left = f64::from(count_delta(previous.left, reading.left_counts)) * per_count;
        let right = f64::from(count_delta(previous.right, reading.right_counts)) * per_count;
        let rolled = 0.5 * (left.abs() + right.abs());
        let turned = if self.wheel_base_m > 0.0 {
            (left.abs() + right.abs()) / self.wheel_base_m
        } else {
            0.0
        };
        (arc(left, right, self.wheel_base_m), rolled, turned)
    }

    /// The odometry sample at `t`, interpolated between the two around it;
    /// `None` if `t` is before the history. An empty history (no odometry
    /// yet) answers the current odometry pose.
    fn odometry_at(&self, t: f64) -> Option<Sample> {
        let (Some(first), Some(last)) = (self.history.front(), self.history.back()) else {
            return Some(Sample {
                t_s: t,
                odom: self.odom,
                drift: self.drift,
            });
        };
        if t >= last.t_s {
            return Some(*last);
        }
        if t < first.t_s {
            return None;
        }
        // The first sample later than t; 1 <= after < len.
        let after = self.history.partition_point(|s| s.t_s <= t);
        let (a, b) = (self.history[after - 1], self.history[after]);
        let span = b.t_s - a.t_s;
        let f = if span > 0.0 { (t - a.t_s) / span } else { 0.0 };
        let step = a.odom.inverse() * b.odom;
        Some(Sample {
            t_s: t,
            odom: a.odom * Isometry2::new(f * step.translation.vector, f * step.rotation.angle()),
            drift: Drift {
                position_m: a.drift.position_m + f * (b.drift.position_m - a.drift.position_m),
                heading_rad: a.drift.heading_rad + f * (b.drift.heading_rad - a.drift.heading_rad),
            },
        })
    }
}

/// `P / (P + R)` from standard deviations.
fn gain(prediction_std: f64, measurement_std: f64) -> f64 {
    let p = prediction_std * prediction_std;
    let r = measurement_std * measurement_std;
    if p + r > 0.0 {
        p / (p + r)
    } else {
        0.0
    }
}

/// The body-frame motion of a differential drive whose left and right wheels
/// roll `left` and `right` metres at a constant ratio: an arc of length
/// `(left + right)/2` turning `(right - left)/b`. Exact for constant wheel
/// speeds over the step.
pub fn arc(left_m: f64, right_m: f64, wheel_base_m: f64) -> Isometry2<f64> {
    let ds = 0.5 * (left_m + right_m);
    let turn = if wheel_base_m > 0.0 {
        (right_m - left_m) / wheel_base_m
    } else {
        0.0
    };
    // sin(x)/x and (1 - cos x)/x, by series near 0 where they lose precision.
    let (along, across) = if turn.abs() < 1e-4 {
        let t2 = turn * turn;
        (1.0 - t2 / 6.0, turn / 2.0 - turn * t2 / 24.0)
    } else {
        (turn.sin() / turn, (1.0 - turn.cos()) / turn)
    };
    Isometry2::new(Vector2::new(ds * along, ds * across), turn)
}

fn finite_pose(p: &Isometry2<f64>) -> bool {
    let v = p.translation.vector;
    let r = p.rotation;
    v.x.is_finite() && v.y.is_finite() && r.re.is_finite() && r.im.is_finite()
}

#[cfg(test)]
mod tests;
