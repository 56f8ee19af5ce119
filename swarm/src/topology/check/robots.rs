//! `[[robot]]`: each robot, its region, its start in the field, and the checks between
//! robots (ids used twice, bodies overlapping).

use super::robot_model::EncoderSpans;
use super::supervision::Patch;
use super::units::{show, Dim, Rule};
use super::{Checker, Span, Tree};
use crate::geometry::Region;
use crate::topology::model::*;
use crate::topology::raw::*;
use nalgebra::{Point2, Vector2};
use serde::Deserialize;
use toml::de::{DeValue, ValueDeserializer};

/// At most this many robots: each is an operating-system process of its own.
pub const MAX_ROBOTS: usize = 1024;

/// Robot ids name their fiducial markers, which carry 16-bit numbers.
pub const MAX_ROBOT_ID: i64 = u16::MAX as i64;

/// A robot as read, before the checks that involve other robots.
pub(super) struct Robot {
    pub(super) spec: RobotSpec,
    pub(super) id_span: Span,
    pub(super) start_span: Span,
    pub(super) offset_span: Option<Span>,
    /// Where the robot's own `model` sets what the encoders' range depends on.
    pub(super) encoder_spans: EncoderSpans,
    /// The robot's own `model.command_period`, if written.
    pub(super) command_period: Option<S<f64>>,
    /// The robot's own `supervision` keys, and whether they were all good.
    pub(super) policy: Patch,
    pub(super) policy_ok: bool,
    /// `start = "random"`: drawn once every robot is read.
    pub(super) random_start: bool,
    pub(super) heading_given: bool,
    /// No `region` written (a formation law's robot): its start disc stands in.
    pub(super) stand_in_region: bool,
}

/// What the robots' starts and regions obey: formation laws need no region, and
/// `start = "random"` robots are put in `[random_start]`'s region.
pub(super) struct Starts {
    pub(super) formation: bool,
    pub(super) seed: u64,
    /// The region, the gap kept between bodies, and where the table is.
    pub(super) random: Option<(Region, f64, Span)>,
}

/// Draws before a random start is given up (the region is too crowded).
const START_DRAWS: usize = 100_000;

impl Checker<'_> {
    pub(super) fn robots(
        &mut self,
        t: Option<&Tree<'_>>,
        base: Option<&RobotParams>,
        starts: &Starts,
    ) -> Option<Vec<Robot>> {
        let Some(t) = t else {
            self.err(&(0..0), "no robots: add a [[robot]] table for each robot");
            return None;
        };
        let items = match t.get_ref() {
            DeValue::Array(a) => a,
            DeValue::Table(_) => {
                self.err(&t.span(), "`robot` must be an array of tables: write [[robot]] (double brackets) before each robot");
                return None;
            }
            other => {
                self.err(
                    &t.span(),
                    format!(
                        "`robot` must be an array of tables ([[robot]]), got {}",
                        other.type_str()
                    ),
                );
                return None;
            }
        };
        if items.is_empty() {
            self.err(&t.span(), "no robots: the robot list is empty");
            return None;
        }
        if items.len() > MAX_ROBOTS {
            self.err(
                &items[MAX_ROBOTS].span(),
                format!("too many robots: at most {MAX_ROBOTS}, as each is its own process"),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = base.is_some();
        for (i, item) in items.iter().enumerate() {
            let ctx = robot_ctx(item, i);
            let raw: Option<S<RawRobot>> = self.de(item, &ctx, "");
            // Read from the tree, so that its problems are reported even when the rest
            // of the robot cannot be read.
            let policy = match item.get_ref() {
                DeValue::Table(t) => match t.get("supervision") {
                    Some(v) => {
                        let (p, ok, _) = self.policy_table(v, &ctx, "supervision", &[]);
                        (p, ok)
                    }
                    None => (Patch::default(), true),
                },
                _ => (Patch::default(), true),
            };
            match (raw, base) {
                (Some(raw), Some(base)) => match self.robot(&raw, &ctx, base, policy, starts) {
                    Some(r) => out.push(r),
                    None => ok = false,
                },
                (Some(raw), None) => {
                    // Still check what can be checked without the model.
                    let _ = self.robot(&raw, &ctx, &RobotParams::ideal(1.0), policy, starts);
                }
                _ => ok = false,
            }
        }
        // Duplicates, among those read.
        for (j, b) in out.iter().enumerate() {
            if let Some(a) = out[..j].iter().find(|a| a.spec.id == b.spec.id) {
                let (line, _) = self.src.position(a.id_span.start);
                self.err(
                    &b.id_span,
                    format!(
                        "robot id {} is used twice (first on line {line})",
                        b.spec.id
                    ),
                );
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        if out.iter().any(|r| r.random_start) {
            self.random_starts(&mut out, starts)?;
        }
        // Bodies overlapping at the start.
        let mut overlap = false;
        for (j, b) in out.iter().enumerate() {
            for a in &out[..j] {
                let d = (a.spec.start - b.spec.start).norm();
                let need = a.spec.params.body_radius_m + b.spec.params.body_radius_m;
                if d < need {
                    self.err(
                        &b.start_span,
                        format!(
                            "robot {}: starts overlapping robot {} (centres {} apart, bodies need {})",
                            b.spec.id,
                            a.spec.id,
                            self.show_len(d),
                            self.show_len(need)
                        ),
                    );
                    overlap = true;
                }
            }
        }
        (!overlap).then_some(out)
    }

    pub(super) fn robot(
        &mut self,
        raw: &S<RawRobot>,
        ctx: &str,
        base: &RobotParams,
        policy: (Patch, bool),
        starts: &Starts,
    ) -> Option<Robot> {
        let r = raw.get_ref();
        let id = match &r.id {
            Some(v) => {
                let id = *v.get_ref();
                if (0..=MAX_ROBOT_ID).contains(&id) {
                    Some(id as u32)
                } else {
                    self.err(&v.span(), format!("{ctx}id must be 0 to {MAX_ROBOT_ID} (it names the robot's marker), got {id}"));
                    None
                }
            }
            None => {
                self.err(&raw.span(), format!("{ctx}missing `id`"));
                None
            }
        };
        let mut random_start = false;
        let start = match &r.start {
            Some(p) => match p.get_ref() {
                RawStart::At(pair) => {
                    self.point(&S::new(p.span(), pair.clone()), &format!("{ctx}start"))
                }
                RawStart::Word(w) if w == "random" => {
                    random_start = true;
                    if starts.random.is_none() {
                        self.err(&p.span(), format!("{ctx}start = \"random\" needs a [random_start] table with the region to draw it in, like region = {{ box = {{ min = [x, y], max = [x, y] }} }}"));
                        None
                    } else {
                        // Drawn once every robot is read.
                        Some(Point2::origin())
                    }
                }
                RawStart::Word(w) => {
                    self.err(
                        &p.span(),
                        format!("{ctx}start must be [x, y] or \"random\", got \"{w}\""),
                    );
                    None
                }
            },
            None => {
                self.err(&raw.span(), format!("{ctx}missing `start = [x, y]`"));
                None
            }
        };
        let heading = match &r.heading_deg {
            Some(h) => self
                .num(h, &format!("{ctx}heading_deg"), Dim::Deg, Rule::Finite)
                .map(f64::to_radians),
            None => Some(0.0),
        };
        let region = match &r.region {
            Some(g) => {
                if starts.formation {
                    self.warn(&g.span(), format!("{ctx}region is used only by the rendezvous laws, not by the formation laws"));
                }
                self.region(g, ctx)
            }
            // A formation robot has no region: the disc it starts on stands in (a
            // valid region, which nothing of a formation run reads).
            None if starts.formation => Some(Region::Circle {
                center: start.unwrap_or_else(Point2::origin),
                radius: base
                    .body_radius_m
                    .max(crate::topology::limits::MIN_LENGTH_M),
            }),
            None => {
                self.err(&raw.span(), format!("{ctx}missing `region`, like region = {{ circle = {{ center = [x, y], radius = r }} }}"));
                None
            }
        };
        let offset = match &r.offset {
            Some(p) => self.point(p, &format!("{ctx}offset")).map(|p| p.coords),
            None => Some(Vector2::zeros()),
        };
        let mut params = base.clone();
        let params_ok = match &r.model {
            Some(m) => {
                if let Some(k) = &m.get_ref().kind {
                    self.err(&k.span(), format!("{ctx}model.kind cannot be set per robot: the kind is the team's, in [robot_model]"));
                    false
                } else {
                    self.overrides(&mut params, m.get_ref(), "model.", ctx)
                }
            }
            None => true,
        };
        if !params_ok {
            return None;
        }
        Some(Robot {
            spec: RobotSpec {
                id: id?,
                start: start?,
                start_heading_rad: heading?,
                region: region?,
                offset: offset?,
                params,
            },
            id_span: r.id.as_ref()?.span(),
            start_span: r.start.as_ref()?.span(),
            offset_span: r.offset.as_ref().map(|o| o.span()),
            encoder_spans: r
                .model
                .as_ref()
                .map_or_else(EncoderSpans::default, |m| EncoderSpans::of(m.get_ref())),
            command_period: r
                .model
                .as_ref()
                .and_then(|m| m.get_ref().command_period.clone()),
            policy: policy.0,
            policy_ok: policy.1,
            random_start,
            heading_given: r.heading_deg.is_some(),
            stand_in_region: r.region.is_none(),
        })
    }

    /// Puts every `start = "random"` robot in the `[random_start]` region, drawn from
    /// the run's seed (the same starts on every process of the run and in every run of
    /// that seed), each body `clearance` clear of every other and inside the region;
    /// a heading not written is drawn too.
    fn random_starts(&mut self, robots: &mut [Robot], starts: &Starts) -> Option<()> {
        let (region, clearance, span) = starts.random.as_ref()?;
        let mut rng = crate::rng::Stream::new(starts.seed, "topology", "random-start");
        let (lo, hi) = region.bounding_box();
        let total = robots.len();
        let mut placed: Vec<(Point2<f64>, f64)> = robots
            .iter()
            .filter(|r| !r.random_start)
            .map(|r| (r.spec.start, r.spec.params.body_radius_m))
            .collect();
        for r in robots.iter_mut().filter(|r| r.random_start) {
            let radius = r.spec.params.body_radius_m;
            let free = |p: &Point2<f64>, placed: &[(Point2<f64>, f64)]| {
                placed
                    .iter()
                    .all(|(q, rq)| (p - q).norm() >= radius + rq + clearance)
            };
            let found = (0..START_DRAWS).find_map(|_| {
                let p = Point2::new(
                    lo.x + (hi.x - lo.x) * rng.uniform(),
                    lo.y + (hi.y - lo.y) * rng.uniform(),
                );
                // The whole body in the region: its centre and eight points of its rim
                // (the regions are convex).
                let inside = (0..=8).all(|k| {
                    let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
                    let rim = if k == 8 { 0.0 } else { radius };
                    region.contains(&(p + Vector2::new(a.cos(), a.sin()) * rim), 0.0)
                });
                (inside && free(&p, &placed)).then_some(p)
            });
            let Some(p) = found else {
                self.err(
                    span,
                    format!(
                        "robot {}: no room for a random start in [random_start]'s region after {START_DRAWS} draws: {} robots of radius {} with clearance {} do not fit; widen the region or lower the clearance",
                        r.spec.id,
                        total,
                        self.show_len(radius),
                        self.show_len(*clearance)
                    ),
                );
                return None;
            };
            placed.push((p, radius));
            r.spec.start = p;
            if !r.heading_given {
                r.spec.start_heading_rad = (2.0 * rng.uniform() - 1.0) * std::f64::consts::PI;
            }
        }
        for r in robots
            .iter_mut()
            .filter(|r| r.random_start && r.stand_in_region)
        {
            if let Region::Circle { center, .. } = &mut r.spec.region {
                *center = r.spec.start;
            }
        }
        Some(())
    }

    /// The region, its numbers checked here and its shape by `Region::validate` (a box's
    /// problem is shown at its `max`, a polygon's at its vertices).
    pub(super) fn region(&mut self, g: &S<RawRegion>, ctx: &str) -> Option<Region> {
        let (region, span) = match g.get_ref() {
            RawRegion::Circle { center, radius } => {
                let c = self.point(center, &format!("{ctx}circle center"));
                let r = self.num(radius, &format!("{ctx}radius"), Dim::Length, Rule::Positive);
                let circle = Region::Circle {
                    center: c?,
                    radius: r?,
                };
                (circle, g.span())
            }
            RawRegion::Ellipse {
                center,
                a,
                b,
                orientation_deg,
            } => {
                let c = self.point(center, &format!("{ctx}ellipse center"));
                let a = self.num(a, &format!("{ctx}semi-axis a"), Dim::Length, Rule::Positive);
                let b = self.num(b, &format!("{ctx}semi-axis b"), Dim::Length, Rule::Positive);
                let o = match orientation_deg {
                    Some(o) => self
                        .num(o, &format!("{ctx}orientation_deg"), Dim::Deg, Rule::Finite)
                        .map(f64::to_radians),
                    None => Some(0.0),
                };
                let ellipse = Region::Ellipse {
                    center: c?,
                    a: a?,
                    b: b?,
                    orientation_rad: o?,
                };
                (ellipse, g.span())
            }
            RawRegion::Box { min, max } => {
                let lo = self.point(min, &format!("{ctx}box min"))?;
                let hi = self.point(max, &format!("{ctx}box max"))?;
                (Region::Box { min: lo, max: hi }, max.span())
            }
            RawRegion::Polygon { vertices } => {
                let mut vs = Vec::new();
                for (i, v) in vertices.get_ref().iter().enumerate() {
                    vs.push(self.point(v, &format!("{ctx}polygon vertex {}", i + 1)));
                }
                let vs: Vec<Point2<f64>> = vs.into_iter().collect::<Option<_>>()?;
                (Region::Polygon { vertices: vs }, vertices.span())
            }
        };
        if let Err(problem) = region.validate() {
            self.err(&span, format!("{ctx}{problem}"));
            return None;
        }
        Some(region)
    }

    /// Starts inside the field (the whole body), and regions that touch it.
    pub(super) fn robots_in_field(&mut self, robots: &[Robot], f: &Field) {
        for r in robots {
            let p = r.spec.start;
            let rad = r.spec.params.body_radius_m;
            let inside = p.x - rad >= f.min.x
                && p.x + rad <= f.max.x
                && p.y - rad >= f.min.y
                && p.y + rad <= f.max.y;
            if !inside {
                let s = 1.0 / self.unit.metres();
                let body = if rad > 0.0 {
                    format!(" with its body (radius {})", self.show_len(rad))
                } else {
                    String::new()
                };
                self.err(
                    &r.start_span,
                    format!(
                        "robot {}: start [{}, {}] {} is not inside the field{body}: [{}, {}] x [{}, {}] {}",
                        r.spec.id,
                        show(p.x * s),
                        show(p.y * s),
                        self.unit_name(Dim::Length),
                        show(f.min.x * s),
                        show(f.max.x * s),
                        show(f.min.y * s),
                        show(f.max.y * s),
                        self.unit_name(Dim::Length)
                    ),
                );
            }
            let (lo, hi) = r.spec.region.bounding_box();
            if hi.x < f.min.x || lo.x > f.max.x || hi.y < f.min.y || lo.y > f.max.y {
                self.warn(&r.start_span, format!("robot {}: its region lies entirely outside the field, where the robot cannot go", r.spec.id));
            }
        }
    }
}

/// "robot 3: " when the table's id can be read, else "[[robot]] #2: ".
fn robot_ctx(item: &Tree<'_>, index: usize) -> String {
    let id = match item.get_ref() {
        DeValue::Table(t) => t
            .get("id")
            .and_then(|v| i64::deserialize(ValueDeserializer::from(v.clone())).ok()),
        _ => None,
    };
    match id {
        Some(id) => format!("robot {id}: "),
        None => format!("[[robot]] #{}: ", index + 1),
    }
}
