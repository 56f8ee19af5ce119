//! Seed 000's tables: the formation laws' keys of `[algorithm]`, `[sensing]` (the
//! sonar and infrared rings, the turret), `[activation]` (random wake and sleep) and
//! `[random_start]`; and which robots the formation laws make sense on.

use super::units::{Dim, Rule};
use super::{Checker, Span};
use crate::geometry::Region;
use crate::topology::model::*;
use crate::topology::raw::*;

/// At most this many beams in a ring: one a degree.
pub const MAX_BEAMS: i64 = 360;

impl Checker<'_> {
    /// An optional positive `algorithm.KEY`, or `default` where the file has none.
    fn positive_or(
        &mut self,
        v: &Option<S<f64>>,
        key: &str,
        dim: Dim,
        default: f64,
    ) -> Option<f64> {
        self.opt_num(v, &format!("algorithm.{key}"), dim, Rule::Positive)
            .map(|x| x.unwrap_or(default))
    }

    /// `[algorithm]` of a formation law: `step` (`v`) and `cutoff` (`d_o`) are required.
    pub(super) fn formation_algorithm(
        &mut self,
        a: &S<RawAlgorithm>,
        law: Law,
        base: &RobotParams,
    ) -> Option<Algorithm> {
        let r = a.get_ref();
        for (key, v) in [
            ("alpha", r.alpha.as_ref().map(|v| v.span())),
            ("beta", r.beta.as_ref().map(|v| v.span())),
            ("lookahead", r.lookahead.as_ref().map(|v| v.span())),
            ("vision_radius", r.vision_radius.as_ref().map(|v| v.span())),
            ("safe_distance", r.safe_distance.as_ref().map(|v| v.span())),
            (
                "boundary_layer",
                r.boundary_layer.as_ref().map(|v| v.span()),
            ),
            ("zone_offset", r.zone_offset.as_ref().map(|v| v.span())),
        ] {
            if let Some(span) = v {
                self.warn(
                    &span,
                    format!(
                        "algorithm.{key} is a rendezvous law's, not used by the {} law",
                        law.name()
                    ),
                );
            }
        }
        let need = |c: &mut Self, v: &Option<S<f64>>, key: &str, what: &str| match v {
            Some(v) => c.num(v, &format!("algorithm.{key}"), Dim::Length, Rule::Positive),
            None => {
                c.err(
                    &a.span(),
                    format!(
                        "algorithm: missing `{key}`, {what}, required by the {} law",
                        law.name()
                    ),
                );
                None
            }
        };
        let step = need(
            self,
            &r.step,
            "step",
            "v: the largest distance a robot moves in one activation",
        );
        let cutoff = need(self, &r.cutoff, "cutoff", "d_o: the cut-off distance of the repulsion, from a robot's centre to an obstacle's surface");
        let avoid = match &r.avoid {
            Some(v) => self.keyword(v, "avoidance", Avoid::NAMES),
            None => Some(Avoid::PotentialField),
        };
        // Defaults: an inch to reach a goal, two inches of RMS for a line, and still
        // when no robot moved more than that same tolerance in twenty seconds (a
        // robot that shuffles within what its sonars can tell does not change the
        // line). Our choices: the paper judges its lines by eye.
        let inch = 0.0254;
        let tolerance = self.positive_or(&r.goal_tolerance, "goal_tolerance", Dim::Length, inch);
        let formed = self.positive_or(&r.formed_rms, "formed_rms", Dim::Length, 2.0 * inch);
        let still = match formed {
            Some(f) => self.positive_or(&r.still, "still", Dim::Length, f),
            None => None,
        };
        let still_for = self.positive_or(&r.still_for, "still_for", Dim::Time, 20.0);
        let (step, cutoff) = (step?, cutoff?);
        if cutoff <= base.body_radius_m {
            if let Some(v) = &r.cutoff {
                self.err(
                    &v.span(),
                    format!(
                        "algorithm.cutoff (d_o, {}) must be more than the body radius ({}): it is measured from the robot's centre, and a neighbour's surface nearer than the radius is inside the robot",
                        self.show_len(cutoff),
                        self.show_len(base.body_radius_m)
                    ),
                );
                return None;
            }
        }
        let radius = self.circle_radius(a, law, base)?;
        let merge = self.merge_keys(r, law)?;
        Some(Algorithm {
            law,
            alpha_m_s: 0.0,
            beta_per_s: 0.0,
            lookahead_m: base.body_radius_m.max(0.1),
            vision_radius_m: 0.0,
            safe_distance_m: 0.0,
            boundary_layer_m: None,
            zone_offset: ZoneOffset::AsPrinted,
            formation: Some(Formation {
                step_m: step,
                cutoff_m: cutoff,
                avoid: avoid?,
                goal_tolerance_m: tolerance?,
                formed_rms_m: formed?,
                still_m: still?,
                still_s: still_for?,
                radius_m: radius,
                merge,
            }),
        })
    }

    /// `radius` (`r`): required by the circle laws, more than a body's radius; a
    /// warning where the robots' bodies cannot all stand on its circumference.
    /// `Some(None)` for a line law.
    fn circle_radius(
        &mut self,
        a: &S<RawAlgorithm>,
        law: Law,
        base: &RobotParams,
    ) -> Option<Option<f64>> {
        let r = a.get_ref();
        if !law.is_circle() {
            if let Some(v) = &r.radius {
                self.warn(
                    &v.span(),
                    format!(
                        "algorithm.radius is a circle law's, not used by the {} law",
                        law.name()
                    ),
                );
            }
            return Some(None);
        }
        let Some(v) = &r.radius else {
            self.err(
                &a.span(),
                format!(
                    "algorithm: missing `radius`, r: the radius of the circle to form, required by the {} law",
                    law.name()
                ),
            );
            return None;
        };
        let radius = self.num(v, "algorithm.radius", Dim::Length, Rule::Positive)?;
        if radius <= base.body_radius_m {
            self.err(
                &v.span(),
                format!(
                    "algorithm.radius ({}) must be more than the body radius ({}): the robots stand on the circle with their centres",
                    self.show_len(radius),
                    self.show_len(base.body_radius_m)
                ),
            );
            return None;
        }
        Some(Some(radius))
    }

    /// A circle whose circumference is shorter than the robots' bodies side by side
    /// cannot be formed: a warning at `radius`.
    pub(super) fn circle_fits(
        &mut self,
        robots: &[super::robots::Robot],
        a: &Algorithm,
        raw: Option<&S<RawAlgorithm>>,
    ) {
        let (Some(r), Some(span)) = (
            a.formation.and_then(|f| f.radius_m),
            raw.and_then(|a| a.get_ref().radius.as_ref().map(|v| v.span())),
        ) else {
            return;
        };
        let bodies: f64 = robots
            .iter()
            .map(|r| 2.0 * r.spec.params.body_radius_m)
            .sum();
        let circumference = std::f64::consts::TAU * r;
        if bodies > circumference {
            self.warn(
                &span,
                format!(
                    "algorithm.radius ({}): a circle of {} around, shorter than the {} robots' bodies side by side ({}); they cannot all stand on it",
                    self.show_len(r),
                    self.show_len(circumference),
                    robots.len(),
                    self.show_len(bodies)
                ),
            );
        }
    }

    /// Merge-then-circle's keys (`slow_speed`, `slow_iterations`, `merge_sleep`) and
    /// the limited range's (`wall_distance`, `gather_sleep`), warned of elsewhere.
    fn merge_keys(&mut self, r: &RawAlgorithm, law: Law) -> Option<Merge> {
        let d = Merge::defaults();
        let merging = law.merges();
        let limited = law == Law::CircleLimitedRange;
        let (merge, walls) = ("merge-then-circle's", "the circle-limited-range law's");
        for (key, span, used, whose) in [
            (
                "slow_speed",
                r.slow_speed.as_ref().map(|v| v.span()),
                merging,
                merge,
            ),
            (
                "slow_iterations",
                r.slow_iterations.as_ref().map(|v| v.span()),
                merging,
                merge,
            ),
            (
                "merge_sleep",
                r.merge_sleep.as_ref().map(|v| v.span()),
                merging,
                merge,
            ),
            (
                "wall_distance",
                r.wall_distance.as_ref().map(|v| v.span()),
                limited,
                walls,
            ),
            (
                "gather_sleep",
                r.gather_sleep.as_ref().map(|v| v.span()),
                limited,
                walls,
            ),
        ] {
            if let (Some(span), false) = (span, used) {
                self.warn(
                    &span,
                    format!(
                        "algorithm.{key} is {whose}, not used by the {} law",
                        law.name()
                    ),
                );
            }
        }
        let slow = self.positive_or(&r.slow_speed, "slow_speed", Dim::Speed, d.slow_speed_m_s);
        let sleep = self.positive_or(&r.merge_sleep, "merge_sleep", Dim::Time, d.sleep_s);
        let wall = self.positive_or(
            &r.wall_distance,
            "wall_distance",
            Dim::Length,
            d.wall_distance_m,
        );
        let gather = self.positive_or(&r.gather_sleep, "gather_sleep", Dim::Time, d.gather_sleep_s);
        let n = match &r.slow_iterations {
            Some(v) if (1..=1000).contains(v.get_ref()) => Some(*v.get_ref() as u32),
            Some(v) => {
                self.err(
                    &v.span(),
                    format!(
                        "algorithm.slow_iterations (N) is {}: it must be a whole number of activations from 1 to 1000",
                        v.get_ref()
                    ),
                );
                None
            }
            None => Some(d.slow_iterations),
        };
        Some(Merge {
            slow_speed_m_s: slow?,
            slow_iterations: n?,
            sleep_s: sleep?,
            wall_distance_m: wall?,
            gather_sleep_s: gather?,
        })
    }

    /// Formation keys written for a rendezvous law.
    pub(super) fn formation_keys_unused(&mut self, r: &RawAlgorithm, law: Law) {
        for (key, span) in [
            ("step", r.step.as_ref().map(|v| v.span())),
            ("cutoff", r.cutoff.as_ref().map(|v| v.span())),
            ("avoid", r.avoid.as_ref().map(|v| v.span())),
            (
                "goal_tolerance",
                r.goal_tolerance.as_ref().map(|v| v.span()),
            ),
            ("formed_rms", r.formed_rms.as_ref().map(|v| v.span())),
            ("still", r.still.as_ref().map(|v| v.span())),
            ("still_for", r.still_for.as_ref().map(|v| v.span())),
            ("radius", r.radius.as_ref().map(|v| v.span())),
            ("slow_speed", r.slow_speed.as_ref().map(|v| v.span())),
            (
                "slow_iterations",
                r.slow_iterations.as_ref().map(|v| v.span()),
            ),
            ("merge_sleep", r.merge_sleep.as_ref().map(|v| v.span())),
            ("wall_distance", r.wall_distance.as_ref().map(|v| v.span())),
            ("gather_sleep", r.gather_sleep.as_ref().map(|v| v.span())),
        ] {
            if let Some(span) = span {
                self.warn(
                    &span,
                    format!(
                        "algorithm.{key} is a formation law's, not used by the {} law",
                        law.name()
                    ),
                );
            }
        }
    }

    /// `[sensing]` of a formation run (its defaults: the Nomad 200's rings).
    pub(super) fn sensing(
        &mut self,
        raw: Option<&S<RawSensing>>,
        kind: RobotKind,
    ) -> Option<Sensing> {
        let mut s = Sensing::nomad200();
        let Some(raw) = raw else {
            if kind == RobotKind::Ideal {
                // Ideal points have no body for a sonar to see: they sense perfectly.
                s.kind = SensingKind::Perfect;
            }
            return Some(s);
        };
        let r = raw.get_ref();
        let mut ok = true;
        if let Some(k) = &r.kind {
            match self.keyword(k, "sensing", SensingKind::NAMES) {
                Some(k) => s.kind = k,
                None => ok = false,
            }
        } else if kind == RobotKind::Ideal {
            s.kind = SensingKind::Perfect;
        }
        if s.kind == SensingKind::Ring && kind == RobotKind::Ideal {
            let span = r.kind.as_ref().map_or(raw.span(), |k| k.span());
            self.err(&span, "sensing: ideal point robots have no body for a sonar or infrared beam to return from: use kind = \"perfect\", or robots of kind \"nomad200\"");
            ok = false;
        }
        for (ring, raw_ring, name) in [
            (&mut s.sonar, &r.sonar, "sonar"),
            (&mut s.infrared, &r.infrared, "infrared"),
        ] {
            if let Some(rr) = raw_ring {
                ok &= self.ring(ring, rr, name);
            }
        }
        let sweep = self.opt_num(
            &r.sweep_deg,
            "sensing.sweep_deg",
            Dim::Deg,
            Rule::NonNegative,
        );
        let rate = self.opt_num(
            &r.turret_rate_deg_s,
            "sensing.turret_rate_deg_s",
            Dim::Plain("deg/s"),
            Rule::Positive,
        );
        let range = self.opt_num(&r.range, "sensing.range", Dim::Length, Rule::Positive);
        match (sweep, rate, range) {
            (Some(sweep), Some(rate), Some(range)) => {
                if let Some(x) = sweep {
                    s.sweep_rad = x.to_radians();
                }
                if let Some(x) = rate {
                    s.turret_rate_rad_s = x.to_radians();
                }
                match range {
                    Some(x) => s.perfect_range_m = x,
                    None => s.perfect_range_m = s.sonar.max_m,
                }
            }
            _ => ok = false,
        }
        if let (Some(v), SensingKind::Ring) = (&r.range, s.kind) {
            self.warn(
                &v.span(),
                "sensing.range is perfect sensing's; the rings reach as far as their own `max`",
            );
        }
        ok.then_some(s)
    }

    fn ring(&mut self, ring: &mut RingParams, raw: &S<RawRing>, name: &str) -> bool {
        let r = raw.get_ref();
        let mut ok = true;
        if let Some(b) = &r.beams {
            let n = *b.get_ref();
            if (1..=MAX_BEAMS).contains(&n) {
                ring.beams = n as u32;
            } else {
                self.err(
                    &b.span(),
                    format!("sensing.{name}.beams must be 1 to {MAX_BEAMS} (beams evenly spaced around the turret), got {n}"),
                );
                ok = false;
            }
        }
        let key = |k: &str| format!("sensing.{name}.{k}");
        let cone = self.opt_num(&r.cone_deg, &key("cone_deg"), Dim::Deg, Rule::Positive);
        let min = self.opt_num(&r.min, &key("min"), Dim::Length, Rule::NonNegative);
        let max = self.opt_num(&r.max, &key("max"), Dim::Length, Rule::Positive);
        let noise = self.opt_num(&r.noise, &key("noise"), Dim::Plain(""), Rule::Fraction);
        let miss = self.opt_num(&r.miss, &key("miss"), Dim::Plain(""), Rule::Fraction);
        let (Some(cone), Some(min), Some(max), Some(noise), Some(miss)) =
            (cone, min, max, noise, miss)
        else {
            return false;
        };
        if let Some(c) = cone {
            if c > 180.0 {
                let span = r.cone_deg.as_ref().map_or(raw.span(), |v| v.span());
                self.err(&span, format!("sensing.{name}.cone_deg must be at most 180 (the whole cone, not its half), got {}", self.got(&span, "deg")));
                ok = false;
            }
            ring.half_angle_rad = 0.5 * c.to_radians();
        }
        if let Some(x) = min {
            ring.min_m = x;
        }
        if let Some(x) = max {
            ring.max_m = x;
        }
        if ring.max_m <= ring.min_m {
            let span = r
                .max
                .as_ref()
                .or(r.min.as_ref())
                .map_or(raw.span(), |v| v.span());
            self.err(
                &span,
                format!(
                    "sensing.{name}: max ({}) must be more than min ({}): the ring would never echo",
                    self.show_len(ring.max_m),
                    self.show_len(ring.min_m)
                ),
            );
            ok = false;
        }
        if let Some(x) = noise {
            ring.noise = x;
        }
        if let Some(x) = miss {
            if x >= 1.0 {
                let span = r.miss.as_ref().map_or(raw.span(), |v| v.span());
                self.err(&span, format!("sensing.{name}.miss must be less than 1: a ring that misses every echo sees nothing"));
                ok = false;
            }
            ring.miss = x;
        }
        ok
    }

    /// `[activation]`: each interval `[min, max]` with `0 <= min <= max`, awake > 0.
    pub(super) fn activation(&mut self, raw: Option<&S<RawActivation>>) -> Option<Activation> {
        let mut a = Activation::seed000();
        let Some(raw) = raw else {
            return Some(a);
        };
        let r = raw.get_ref();
        let mut ok = true;
        for (v, key, out) in [
            (&r.awake, "awake", &mut a.awake_s),
            (&r.asleep, "asleep", &mut a.asleep_s),
        ] {
            let Some(v) = v else { continue };
            let names = [
                format!("activation.{key} min"),
                format!("activation.{key} max"),
            ];
            let rule = if key == "awake" {
                Rule::Positive
            } else {
                Rule::NonNegative
            };
            let (lo, hi) = self.pair(v.get_ref(), [&names[0], &names[1]], Dim::Time, rule);
            match (lo, hi) {
                (Some(lo), Some(hi)) if hi >= lo => *out = (lo, hi),
                (Some(lo), Some(hi)) => {
                    self.err(
                        &v.get_ref().1.span(),
                        format!(
                            "activation.{key}: max ({hi} s) is below min ({lo} s); write [min, max], each drawn uniformly between them"
                        ),
                    );
                    ok = false;
                }
                _ => ok = false,
            }
        }
        ok.then_some(a)
    }

    /// `[random_start]`: the region `start = "random"` robots are drawn in.
    pub(super) fn random_start(&mut self, raw: &S<RawRandomStart>) -> Option<(Region, f64, Span)> {
        let r = raw.get_ref();
        let region = match &r.region {
            Some(g) => self.region(g, "random_start: "),
            None => {
                self.err(&raw.span(), "random_start: missing `region`, like region = { box = { min = [x, y], max = [x, y] } }");
                None
            }
        };
        let clearance = self
            .opt_num(
                &r.clearance,
                "random_start.clearance",
                Dim::Length,
                Rule::NonNegative,
            )?
            .unwrap_or(0.0);
        Some((region?, clearance, raw.span()))
    }

    /// The formation laws run on Nomad 200s or ideal points, not on Creates (no range
    /// sensors, and a rendezvous robot's camera and radio).
    pub(super) fn formation_kind(&mut self, law: Law, kind: RobotKind, span: &Span) -> bool {
        if kind == RobotKind::Create {
            let kinds = "\"nomad200\" or \"ideal\"";
            self.err(
                span,
                format!(
                    "the {} law is seed 000's, for robots that sense each other with range sensors: use kind = {kinds}; an iRobot Create has no sonar ring",
                    law.name()
                ),
            );
            return false;
        }
        true
    }
}

impl Sensing {
    /// The Nomad 200's rings (Nomadic Technologies' figures as seed 000's simulator had
    /// them): 16 sonars about 17 to 255 in, 16 infrared to about 24 in; the turret turns
    /// about 90 deg/s. The cones, the noise and the sweep are our choices.
    pub fn nomad200() -> Sensing {
        let inch = 0.0254;
        Sensing {
            kind: SensingKind::Ring,
            sonar: RingParams {
                beams: 16,
                // A Polaroid transducer's main lobe is about 25 degrees wide.
                half_angle_rad: 12.5f64.to_radians(),
                min_m: 17.0 * inch,
                max_m: 255.0 * inch,
                // Polaroid's ranging accuracy is about 1% of the distance.
                noise: 0.01,
                miss: 0.0,
            },
            infrared: RingParams {
                beams: 16,
                // An assumption: an infrared emitter's cone of about 20 degrees.
                half_angle_rad: 10f64.to_radians(),
                min_m: 0.0,
                max_m: 24.0 * inch,
                // An assumption: infrared ranging depends on the surface; 5%.
                noise: 0.05,
                miss: 0.0,
            },
            // One beam spacing: a sweep fills the gaps between the sonars.
            sweep_rad: 22.5f64.to_radians(),
            turret_rate_rad_s: 90f64.to_radians(),
            perfect_range_m: 255.0 * inch,
        }
    }
}

impl Activation {
    /// Our choice (the paper says only "unpredictable"): awake 3 to 6 s, long enough to
    /// sweep, steer about and move `v`; asleep 1 to 4 s.
    pub fn seed000() -> Activation {
        Activation {
            awake_s: (3.0, 6.0),
            asleep_s: (1.0, 4.0),
        }
    }
}
