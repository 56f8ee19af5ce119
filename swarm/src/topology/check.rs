//! From the file's text to the checked SI [`Topology`]: parse, read each table, check
//! every value, convert to SI, and collect every problem found with its position.
//!
//! Each top-level table and each `[[robot]]` is read by serde on its own, so that a
//! problem in one does not hide problems in the others; a table that cannot be read is
//! left out of the checks that need it, so that one mistake is reported once.

use super::defaults::{DEFAULT_POLICY, DEFAULT_WORLD_POLICY, IDEAL_CONTROL_PERIOD_S};
use super::error::{Diagnostic, SourceMap, TopologyError};
use super::graph::Shape;
use super::limits::*;
use super::model::*;
use super::raw::*;
use crate::geometry::Region;
use nalgebra::{Point2, Vector2};
use serde::Deserialize;
use std::ops::Range;
use toml::de::{DeTable, DeValue, ValueDeserializer};

/// At most this many robots: each is an operating-system process of its own.
pub const MAX_ROBOTS: usize = 1024;

/// Robot ids name their fiducial markers, which carry 16-bit numbers.
pub const MAX_ROBOT_ID: i64 = u16::MAX as i64;

/// At most this many errors (and as many warnings) are kept; the rest are counted.
pub const MAX_DIAGNOSTICS: usize = 100;

/// Above this many robots the consensus weights of an unbalanced graph are not computed
/// (an SVD of the n x n Laplacian).
const MAX_ROBOTS_FOR_WEIGHTS: usize = 256;

const TOP_KEYS: &[&str] = &[
    "name",
    "seed",
    "units",
    "time",
    "field",
    "robot_model",
    "camera",
    "algorithm",
    "robot",
    "graph",
    "supervision",
    "ipc",
];

/// The longest spin budget of `spin-then-wait`: a longer one is a `spin`.
pub const MAX_SPIN_BUDGET_S: f64 = 1.0;

/// `[ipc] wake` as written, before its budget is attached.
#[derive(Clone, Copy, PartialEq)]
enum WakeKind {
    Waitset,
    Spin,
    SpinThenWait,
}

type Span = Range<usize>;
type Tree<'i> = toml::Spanned<DeValue<'i>>;

/// Parses and checks the text of a topology file named `file`.
pub(crate) fn parse(text: &str, file: &str) -> Result<Topology, TopologyError> {
    let src = SourceMap::new(file, text);
    let mut c = Checker {
        src: &src,
        errors: Vec::new(),
        suppressed: 0,
        warnings: Vec::new(),
        unit: Unit::M,
    };
    let topology = c.document();
    c.finish(topology)
}

struct Checker<'a> {
    src: &'a SourceMap<'a>,
    errors: Vec<Diagnostic>,
    /// Errors beyond `MAX_DIAGNOSTICS`, counted but not kept.
    suppressed: usize,
    warnings: Vec<Diagnostic>,
    /// The file's unit of length (metres until `units` is read).
    unit: Unit,
}

#[derive(Clone, Copy, PartialEq)]
enum Rule {
    Finite,
    Positive,
    NonNegative,
    /// In [0, 1].
    Fraction,
}

/// What kind of quantity a number is, for its unit in messages, its scale to SI and its
/// range (`limits`).
#[derive(Clone, Copy, PartialEq)]
enum Dim {
    /// Counts, fractions, factors, coefficients, 1/s: no conversion, and no range but
    /// the rule's (and the caller's).
    Plain(&'static str),
    /// In the file's unit: at most `MAX_LENGTH_M`, and if not 0, at least `MIN_LENGTH_M`
    /// (unless a coordinate, which may be anything in range).
    Length,
    /// At most `MAX_SPEED_M_S`, at least `MIN_LENGTH_M` per second.
    Speed,
    /// At most `MAX_ACCEL_M_S2`, at least `MIN_LENGTH_M` per second squared.
    Accel,
    /// Seconds: at most `MAX_DURATION_S`.
    Time,
    /// Hertz: a period from a microsecond (`MAX_PHYSICS_HZ`) to `MAX_DURATION_S`.
    Hz,
    /// Pixels: at most `MAX_PIXELS`.
    Px,
    /// Degrees: one turn either way at most.
    Deg,
}

impl Dim {
    /// The largest magnitude of this dimension in SI, and why, for messages.
    fn max(self) -> Option<(f64, &'static str)> {
        match self {
            Dim::Plain(_) => None,
            Dim::Length => Some((
                MAX_LENGTH_M,
                "1000 km: the world's double-precision metres resolve a nanometre up to there",
            )),
            Dim::Speed => Some((
                MAX_SPEED_M_S,
                "360 km/h: faster bodies pass through each other between physics substeps",
            )),
            Dim::Accel => Some((MAX_ACCEL_M_S2, "about a thousand g")),
            Dim::Time => Some((
                MAX_DURATION_S,
                "about 31.7 years: simulated time counts whole nanoseconds in 64 bits",
            )),
            Dim::Hz => Some((MAX_PHYSICS_HZ, "a period of a microsecond")),
            Dim::Px => Some((MAX_PIXELS, "a hundred times the largest image")),
            Dim::Deg => Some((MAX_ANGLE_DEG, "one turn")),
        }
    }

    /// The smallest non-zero magnitude of this dimension in SI (for values that are not
    /// coordinates), and what it is, for messages.
    fn min(self) -> Option<(f64, &'static str)> {
        match self {
            Dim::Length => Some((MIN_LENGTH_M, "a micrometre")),
            // As lengths: a micrometre a second (squared). Also what keeps a tiny value
            // in mm or inches from being 0 in metres, which the world reads as no wheel
            // speed, or no acceleration limit at all.
            Dim::Speed => Some((MIN_LENGTH_M, "a micrometre a second")),
            Dim::Accel => Some((MIN_LENGTH_M, "a micrometre a second squared")),
            Dim::Hz => Some((1.0 / MAX_DURATION_S, "a period of at most 1e9 s")),
            _ => None,
        }
    }
}

/// The top-level tables, as found.
#[derive(Default)]
struct Sections<'i> {
    name: Option<Tree<'i>>,
    seed: Option<Tree<'i>>,
    units: Option<Tree<'i>>,
    time: Option<Tree<'i>>,
    field: Option<Tree<'i>>,
    robot_model: Option<Tree<'i>>,
    camera: Option<Tree<'i>>,
    algorithm: Option<Tree<'i>>,
    robot: Option<Tree<'i>>,
    graph: Option<Tree<'i>>,
    supervision: Option<Tree<'i>>,
    ipc: Option<Tree<'i>>,
}

/// A robot as read, before the checks that involve other robots.
struct Robot {
    spec: RobotSpec,
    id_span: Span,
    start_span: Span,
    offset_span: Option<Span>,
    /// Where the robot's own `model` sets what the encoders' range depends on.
    encoder_spans: EncoderSpans,
    /// The robot's own `model.command_period`, if written.
    command_period: Option<S<f64>>,
    /// The robot's own `supervision` keys, and whether they were all good.
    policy: Patch,
    policy_ok: bool,
}

/// Where a model table sets the keys that decide how many encoder counts a wheel turns
/// in a control period.
#[derive(Clone, Default)]
struct EncoderSpans {
    max_wheel_speed: Option<Span>,
    counts_per_rev: Option<Span>,
    wheel_diameter: Option<Span>,
}

impl EncoderSpans {
    fn of(m: &RawModel) -> EncoderSpans {
        EncoderSpans {
            max_wheel_speed: m.max_wheel_speed.as_ref().map(|v| v.span()),
            counts_per_rev: m.counts_per_rev.as_ref().map(|v| v.span()),
            wheel_diameter: m.wheel_diameter.as_ref().map(|v| v.span()),
        }
    }

    /// The first key written, in that order.
    fn first(&self) -> Option<Span> {
        self.max_wheel_speed
            .clone()
            .or_else(|| self.counts_per_rev.clone())
            .or_else(|| self.wheel_diameter.clone())
    }
}

/// A value of a restart policy as written: where it is, and its key path for messages.
#[derive(Clone)]
struct At<T> {
    value: T,
    span: Span,
    path: String,
}

/// A restart-policy key of one table: not written (None), written but bad (`Some(None)`,
/// reported: the checks that need it are skipped), or written and good.
type Key<T> = Option<Option<At<T>>>;

/// The good value of a key, if it was written and good.
fn good<T>(k: &Key<T>) -> Option<&At<T>> {
    k.as_ref().and_then(Option::as_ref)
}

fn is_bad<T>(k: &Key<T>) -> bool {
    matches!(k, Some(None))
}

/// One table's restart-policy keys, each checked on its own: every key written
/// overrides the level below it (backoff's and intensity's keys one by one).
#[derive(Clone, Default)]
struct Patch {
    restart: Key<Restart>,
    first: Key<f64>,
    next: Key<f64>,
    factor: Key<f64>,
    max: Key<f64>,
    reset_after: Key<f64>,
    restarts: Key<u32>,
    within: Key<f64>,
    on_give_up: Key<GiveUp>,
}

impl Patch {
    /// A table that could not be read: every key is unknown.
    fn unreadable() -> Patch {
        Patch {
            restart: Some(None),
            first: Some(None),
            next: Some(None),
            factor: Some(None),
            max: Some(None),
            reset_after: Some(None),
            restarts: Some(None),
            within: Some(None),
            on_give_up: Some(None),
        }
    }

    /// These keys written over `lower`'s.
    fn over(&self, lower: &Patch) -> Patch {
        fn pick<T: Clone>(hi: &Key<T>, lo: &Key<T>) -> Key<T> {
            hi.as_ref().or(lo.as_ref()).cloned()
        }
        Patch {
            restart: pick(&self.restart, &lower.restart),
            first: pick(&self.first, &lower.first),
            next: pick(&self.next, &lower.next),
            factor: pick(&self.factor, &lower.factor),
            max: pick(&self.max, &lower.max),
            reset_after: pick(&self.reset_after, &lower.reset_after),
            restarts: pick(&self.restarts, &lower.restarts),
            within: pick(&self.within, &lower.within),
            on_give_up: pick(&self.on_give_up, &lower.on_give_up),
        }
    }

    /// `base` with these keys written over it (a bad key leaves the value below it).
    fn apply(&self, base: &Policy) -> Policy {
        fn or<T: Copy>(k: &Key<T>, default: T) -> T {
            good(k).map_or(default, |a| a.value)
        }
        let b = &base.backoff;
        Policy {
            restart: or(&self.restart, base.restart),
            backoff: Backoff {
                first_s: or(&self.first, b.first_s),
                next_s: or(&self.next, b.next_s),
                factor: or(&self.factor, b.factor),
                max_s: or(&self.max, b.max_s),
                reset_after_s: or(&self.reset_after, b.reset_after_s),
            },
            intensity: Intensity {
                max_restarts: or(&self.restarts, base.intensity.max_restarts),
                window_s: or(&self.within, base.intensity.window_s),
            },
            on_give_up: or(&self.on_give_up, base.on_give_up),
        }
    }
}

/// The tables of `[supervision]`, checked, before they are laid over each other.
struct Layers {
    /// The keys of `[supervision]` itself.
    top: Patch,
    world: Patch,
    camera: Patch,
    agents: Patch,
    /// Nothing in them was wrong.
    ok: bool,
}

/// A process, for messages about the policies it ends up with.
#[derive(Clone, Copy, PartialEq)]
enum Proc {
    World,
    Camera,
    /// Every agent, when the robots could not all be read.
    Agents,
    Agent(u32),
}

impl<'a> Checker<'a> {
    // ---------- reporting ----------

    fn err(&mut self, span: &Span, message: impl Into<String>) {
        if self.errors.len() >= MAX_DIAGNOSTICS {
            self.suppressed += 1;
            return;
        }
        let d = self.src.diagnostic(span, one_line(message.into()));
        self.errors.push(d);
    }

    fn warn(&mut self, span: &Span, message: impl Into<String>) {
        if self.warnings.len() < MAX_DIAGNOSTICS {
            let d = self.src.diagnostic(span, one_line(message.into()));
            self.warnings.push(d);
        }
    }

    fn finish(mut self, topology: Option<Topology>) -> Result<Topology, TopologyError> {
        self.errors.sort_by_key(|d| (d.line, d.column));
        self.warnings.sort_by_key(|d| (d.line, d.column));
        match topology {
            Some(mut t) if self.errors.is_empty() => {
                t.warnings = self
                    .warnings
                    .iter()
                    .map(|d| format!("{}:{}:{}: warning: {}", d.file, d.line, d.column, d.message))
                    .collect();
                Ok(t)
            }
            _ => {
                if self.errors.is_empty() {
                    // Every piece that fails to build reports why; this is a safety net.
                    self.err(&(0..0), "internal error: the topology is incomplete");
                }
                Err(TopologyError {
                    diagnostics: self.errors,
                    suppressed: self.suppressed,
                })
            }
        }
    }

    /// The value's text as written, with its unit: "-200 mm".
    fn got(&self, span: &Span, unit: &str) -> String {
        let text = self.src.slice(span).trim();
        if unit.is_empty() {
            text.to_string()
        } else {
            format!("{text} {unit}")
        }
    }

    fn unit_name(&self, dim: Dim) -> &'static str {
        let u = match self.unit {
            Unit::M => 0,
            Unit::Mm => 1,
            Unit::In => 2,
        };
        match dim {
            Dim::Plain(s) => s,
            Dim::Length => ["m", "mm", "in"][u],
            Dim::Speed => ["m/s", "mm/s", "in/s"][u],
            Dim::Accel => ["m/s^2", "mm/s^2", "in/s^2"][u],
            Dim::Time => "s",
            Dim::Hz => "Hz",
            Dim::Px => "px",
            Dim::Deg => "deg",
        }
    }

    fn scale(&self, dim: Dim) -> f64 {
        match dim {
            Dim::Length | Dim::Speed | Dim::Accel => self.unit.metres(),
            _ => 1.0,
        }
    }

    /// A length in SI shown in the file's unit, for messages.
    fn show_len(&self, metres: f64) -> String {
        format!(
            "{} {}",
            show(metres / self.unit.metres()),
            self.unit_name(Dim::Length)
        )
    }

    // ---------- reading values ----------

    /// Checks a number against `rule` and its dimension's range, and converts it to SI.
    /// `what` names it in messages.
    fn num(&mut self, v: &S<f64>, what: &str, dim: Dim, rule: Rule) -> Option<f64> {
        let x = *v.get_ref();
        let problem = if !x.is_finite() {
            Some("must be a finite number".to_string())
        } else {
            match rule {
                Rule::Positive if x <= 0.0 => Some("must be positive".to_string()),
                Rule::NonNegative if x < 0.0 => Some("must not be negative".to_string()),
                Rule::Fraction if !(0.0..=1.0).contains(&x) => {
                    Some("must be between 0 and 1".to_string())
                }
                _ => self.out_of_range(x, dim, rule),
            }
        };
        match problem {
            Some(p) => {
                let got = self.got(&v.span(), self.unit_name(dim));
                self.err(&v.span(), format!("{what} {p}, got {got}"));
                None
            }
            None => Some(x * self.scale(dim)),
        }
    }

    /// What is wrong with `x`, a finite value as written that obeys `rule`, for its
    /// dimension's range (`limits`, in SI), in words: the bound is shown in the file's
    /// unit. The range is checked in SI, where a value that is not 0 as written may
    /// have underflowed to 0 (5e-324 mm is 0 m).
    fn out_of_range(&self, x: f64, dim: Dim, rule: Rule) -> Option<String> {
        let si = x * self.scale(dim);
        let unit = self.unit_name(dim);
        let in_file = |x: f64| {
            let shown = show_number(x / self.scale(dim));
            if unit.is_empty() {
                shown
            } else {
                format!("{shown} {unit}")
            }
        };
        if let Some((max, why)) = dim.max() {
            if si.abs() > max {
                return Some(if rule == Rule::Finite && si < 0.0 {
                    format!("must be at least {} ({why})", in_file(-max))
                } else {
                    format!("must be at most {} ({why})", in_file(max))
                });
            }
        }
        if let Some((min, what)) = dim.min() {
            let magnitude = rule != Rule::Finite; // a coordinate may be near 0
            if magnitude && x != 0.0 && si.abs() < min {
                let zero = if rule == Rule::Positive { "" } else { "0 or " };
                return Some(format!("must be {zero}at least {} ({what})", in_file(min)));
            }
        }
        None
    }

    fn opt_num(
        &mut self,
        v: &Option<S<f64>>,
        what: &str,
        dim: Dim,
        rule: Rule,
    ) -> Option<Option<f64>> {
        match v {
            None => Some(None),
            Some(v) => self.num(v, what, dim, rule).map(Some),
        }
    }

    /// A finite `[x, y]` in the file's length unit, in metres.
    fn point(&mut self, v: &S<Pair<f64>>, what: &str) -> Option<Point2<f64>> {
        let x = self.num(
            &v.get_ref().0,
            &format!("{what} x"),
            Dim::Length,
            Rule::Finite,
        );
        let y = self.num(
            &v.get_ref().1,
            &format!("{what} y"),
            Dim::Length,
            Rule::Finite,
        );
        Some(Point2::new(x?, y?))
    }

    /// Reads `tree` as `T` with serde. On failure, reports serde's complaint in words,
    /// naming the key by its path (`prefix` then the keys inside `tree`).
    fn de<'i, T: Deserialize<'i>>(
        &mut self,
        tree: &Tree<'i>,
        ctx: &str,
        prefix: &str,
    ) -> Option<S<T>> {
        match S::<T>::deserialize(ValueDeserializer::from(tree.clone())) {
            Ok(x) => Some(x),
            Err(e) => {
                let span = e.span().unwrap_or_else(|| tree.span());
                let (path, is_key, found) = match find_path(tree, &span) {
                    Some((path, is_key, v)) => (path, is_key, Some(kind_of(v))),
                    None => (Vec::new(), false, None),
                };
                // A key names the value under it (a table made by a dotted key or a
                // header, say), and for an unknown key, the table it is in.
                let key = if is_key { path.last().cloned() } else { None };
                let table = join_path(prefix, &path[..path.len() - usize::from(is_key)]);
                let what = join_path(prefix, &path);
                let written = self.src.slice(&span).trim();
                let message = humanise(e.message(), &table, &what, key.as_deref(), found, written);
                self.err(&span, format!("{ctx}{message}"));
                None
            }
        }
    }

    /// A keyword value (`units = "mm"`), one of `choices`.
    fn keyword<T: Copy>(&mut self, v: &S<String>, what: &str, choices: &[(&str, T)]) -> Option<T> {
        let word = v.get_ref().as_str();
        if let Some((_, t)) = choices.iter().find(|(name, _)| *name == word) {
            return Some(*t);
        }
        let names: Vec<&str> = choices.iter().map(|(n, _)| *n).collect();
        let hint = match suggest(word, &names) {
            Some(s) => format!(" (did you mean \"{s}\"?)"),
            None => String::new(),
        };
        self.err(
            &v.span(),
            format!(
                "unknown {what} \"{word}\"{hint}; expected {}",
                or_list(&names, "\"")
            ),
        );
        None
    }

    // ---------- the document ----------

    fn document(&mut self) -> Option<Topology> {
        let text = self.src.text;
        let (root, syntax) = DeTable::parse_recoverable(text);
        if !syntax.is_empty() {
            // What follows a syntax error is guesswork: report the syntax alone.
            for e in &syntax {
                let span = e.span().unwrap_or(0..0);
                self.err(&span, format!("TOML syntax: {}", e.message()));
            }
            return None;
        }
        let mut s = Sections::default();
        for (k, v) in root.into_inner() {
            let slot = match k.get_ref().as_ref() {
                "name" => &mut s.name,
                "seed" => &mut s.seed,
                "units" => &mut s.units,
                "time" => &mut s.time,
                "field" => &mut s.field,
                "robot_model" => &mut s.robot_model,
                "camera" => &mut s.camera,
                "algorithm" => &mut s.algorithm,
                "robot" => &mut s.robot,
                "graph" => &mut s.graph,
                "supervision" => &mut s.supervision,
                "ipc" => &mut s.ipc,
                other => {
                    let msg = unknown_key_message(other, "at the top level", TOP_KEYS);
                    self.err(&k.span(), msg);
                    continue;
                }
            };
            *slot = Some(v);
        }
        self.build(s)
    }

    fn require<'t, 'i>(&mut self, v: &'t Option<Tree<'i>>, what: &str) -> Option<&'t Tree<'i>> {
        if v.is_none() {
            self.err(&(0..0), format!("missing {what}"));
        }
        v.as_ref()
    }

    fn build(&mut self, s: Sections<'_>) -> Option<Topology> {
        let name = self
            .require(
                &s.name,
                "`name = \"...\"`: the run's name, which names its directory",
            )
            .and_then(|t| self.name(t));
        let seed = match &s.seed {
            None => Some(0),
            Some(t) => self.seed(t),
        };
        let units = self
            .require(
                &s.units,
                "`units = \"m\"` (or \"mm\", \"in\"): the unit of every length in the file",
            )
            .and_then(|t| self.units(t));
        if let Some(u) = units {
            self.unit = u;
        }
        // A bad unit is reported; the rest is still checked, as if in metres.

        let time: Option<S<RawTime>> = self
            .require(
                &s.time,
                "[time] table: it needs at least `mode` and `duration`",
            )
            .and_then(|t| self.de(t, "", "time"));
        let field = self
            .require(&s.field, "[field] table: `size = [width, height]`")
            .and_then(|t| self.de::<RawField>(t, "", "field"))
            .and_then(|f| self.field(&f));
        let model: Option<S<RawModel>> = self
            .require(
                &s.robot_model,
                "[robot_model] table: `kind = \"create\"` or `kind = \"ideal\"`",
            )
            .and_then(|t| self.de(t, "", "robot_model"));
        let kind = model.as_ref().and_then(|m| self.kind(m));

        // The ideal robots' command period is the control period, which defaults to the
        // robot model's command period: read the given control period first.
        // The ideal robots' command period is the control period, which defaults to the
        // robot model's command period: take the given control period first (its
        // range is checked with the rest of the timing, below).
        let given_period = time
            .as_ref()
            .and_then(|t| t.get_ref().control_period.as_ref())
            .map(|p| *p.get_ref())
            .filter(|p| p.is_finite() && *p > 0.0);
        let base = match (&model, kind) {
            (Some(m), Some(kind)) => {
                let mut p =
                    RobotParams::defaults(kind, given_period.unwrap_or(IDEAL_CONTROL_PERIOD_S));
                self.overrides(&mut p, m.get_ref(), "robot_model.", "")
                    .then_some(p)
            }
            _ => None,
        };
        let timing = time.as_ref().and_then(|t| {
            // Where the default control period comes from: the model's command period,
            // written in [robot_model] or not.
            let default_period = base.as_ref().map(|b| {
                let span = model
                    .as_ref()
                    .and_then(|m| m.get_ref().command_period.as_ref())
                    .map(|c| c.span());
                (b.command_period_s, span)
            });
            // Ideal robots are the mathematics: the synchronous discrete-time law, as
            // in the thesis's MATLAB runs. Creates are the lab: a neighbour's pose is
            // a command period old when it is used, as over the lab's radio link.
            let default_lag = match kind {
                Some(RobotKind::Create) => 1,
                _ => 0,
            };
            self.timing(t, default_period, default_lag)
        });
        // A command period written in [robot_model] is the control period unless the
        // file gives one: then it is checked with the timing; else here.
        if let (Some(t), Some(m), true) = (&timing, &model, given_period.is_some()) {
            if let Some(c) = &m.get_ref().command_period {
                self.command_period_fits(c, "robot_model.command_period", "", t);
            }
        }

        // The camera and the algorithm are checked even when what they depend on is
        // broken (with stand-ins), so that their own errors are reported too; the
        // topology is then not built, so the stand-ins never leave this function.
        let stand_in_field = Field {
            min: Point2::origin(),
            max: Point2::new(1.0, 1.0),
        };
        let stand_in_timing = Timing {
            mode: Mode::Lockstep,
            duration_s: 1.0,
            rate: 1.0,
            control_period_s: IDEAL_CONTROL_PERIOD_S,
            physics_hz: 1000.0,
            lockstep_timeout_s: 2.0,
            neighbour_lag_steps: 0,
        };
        let camera = match &s.camera {
            Some(t) => self.de::<RawCamera>(t, "", "camera").map(Some),
            None => Some(None),
        }
        .and_then(|raw| {
            self.camera(
                raw.as_ref(),
                kind.unwrap_or(RobotKind::Create),
                field.as_ref().unwrap_or(&stand_in_field),
                timing.as_ref().unwrap_or(&stand_in_timing),
                timing.as_ref().map(|t| t.physics_hz),
                field.as_ref().and(s.field.as_ref()).map(|f| f.span()),
            )
        });

        let algorithm_raw: Option<S<RawAlgorithm>> = self
            .require(
                &s.algorithm,
                "[algorithm] table: it needs at least `law` and `alpha`",
            )
            .and_then(|t| self.de(t, "", "algorithm"));
        let algorithm = algorithm_raw.as_ref().and_then(|a| {
            let stand_in = RobotParams::create();
            self.algorithm(a, base.as_ref().unwrap_or(&stand_in))
        });

        let robots = self.robots(s.robot.as_ref(), base.as_ref());
        if let (Some(robots), Some(f)) = (&robots, &field) {
            self.robots_in_field(robots, f);
        }
        if let (Some(robots), Some(t)) = (&robots, &timing) {
            for r in robots {
                if let Some(c) = &r.command_period {
                    let ctx = format!("robot {}: ", r.spec.id);
                    self.command_period_fits(c, "model.command_period", &ctx, t);
                }
            }
            let team = model
                .as_ref()
                .map_or_else(EncoderSpans::default, |m| EncoderSpans::of(m.get_ref()));
            let period_span = time
                .as_ref()
                .and_then(|t| t.get_ref().control_period.as_ref().map(|p| p.span()));
            self.encoders_fit(robots, t, &team, period_span);
        }
        if let (Some(robots), Some(a)) = (&robots, &algorithm) {
            self.unused_per_robot(robots, a);
        }

        // Without every robot read, the graph is still checked, but not its robot ids
        // (which would only repeat the robots' errors).
        let graph = self
            .require(
                &s.graph,
                "[graph] table: `shape = \"...\"` or `edges = [[from, to], ...]`",
            )
            .and_then(|t| self.de::<RawGraph>(t, "", "graph"))
            .and_then(|g| self.graph(&g, robots.as_deref()));

        // Checked even without every robot read, for the errors of its own tables.
        let layers = self.supervision_tables(s.supervision.as_ref());
        let supervision = self.supervision(&layers, robots.as_deref());

        let ipc = match &s.ipc {
            Some(t) => self.de::<RawIpc>(t, "", "ipc").and_then(|i| self.ipc(&i)),
            None => Some(Ipc::default()),
        };

        Some(Topology {
            name: name?,
            seed: seed?,
            units: units?,
            timing: timing?,
            field: field?,
            camera: camera?,
            algorithm: algorithm?,
            supervision: supervision?,
            ipc: ipc?,
            robots: {
                let mut r: Vec<RobotSpec> = robots?.into_iter().map(|r| r.spec).collect();
                r.sort_by_key(|r| r.id);
                r
            },
            graph: graph?,
            warnings: Vec::new(),
        })
    }

    // ---------- top-level scalars ----------

    fn name(&mut self, t: &Tree<'_>) -> Option<String> {
        let v: S<String> = self.de(t, "", "name")?;
        let n = v.get_ref();
        let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
        if n.is_empty() || n.len() > 100 || !n.chars().all(ok_char) || n.starts_with('.') {
            self.err(
                &v.span(),
                format!(
                    "name must be 1 to 100 letters, digits, '-', '_' or '.' (not first), as it names the run's directory; got {}",
                    self.got(&v.span(), "")
                ),
            );
            return None;
        }
        Some(n.clone())
    }

    fn seed(&mut self, t: &Tree<'_>) -> Option<u64> {
        let v: S<i64> = self.de(t, "", "seed")?;
        match u64::try_from(*v.get_ref()) {
            Ok(s) => Some(s),
            Err(_) => {
                self.err(
                    &v.span(),
                    format!("seed must not be negative, got {}", v.get_ref()),
                );
                None
            }
        }
    }

    fn units(&mut self, t: &Tree<'_>) -> Option<Unit> {
        let v: S<String> = self.de(t, "", "units")?;
        self.keyword(
            &v,
            "unit",
            &[("m", Unit::M), ("mm", Unit::Mm), ("in", Unit::In)],
        )
    }

    // ---------- [time] ----------

    fn timing(
        &mut self,
        t: &S<RawTime>,
        default_period: Option<(f64, Option<Span>)>,
        default_lag: u64,
    ) -> Option<Timing> {
        let r = t.get_ref();
        let mode = match &r.mode {
            Some(m) => self.keyword(
                m,
                "time mode",
                &[("lockstep", Mode::Lockstep), ("realtime", Mode::Realtime)],
            ),
            None => {
                self.err(
                    &t.span(),
                    "time: missing `mode = \"lockstep\"` or `mode = \"realtime\"`",
                );
                None
            }
        };
        if r.duration.is_none() {
            self.err(
                &t.span(),
                "time: missing `duration`, the simulated seconds to run",
            );
        }
        let neighbour_lag = match &r.neighbour_poses {
            Some(v) => self.keyword(
                v,
                "neighbour pose timing",
                &[("same-step", 0u64), ("previous-step", 1u64)],
            ),
            None => Some(default_lag),
        };
        // The numbers go through `check_timing` as written, the rule the supervisor's
        // command-line overrides obey too. What is missing (reported) or defaulted gets
        // a stand-in that raises no problem of its own.
        let raw = |v: &Option<S<f64>>| v.as_ref().map(|v| *v.get_ref());
        let duration = raw(&r.duration);
        let (period, period_span) = match (&r.control_period, &default_period) {
            (Some(p), _) => (Some(*p.get_ref()), Some(p.span())),
            (None, Some((p, span))) => (Some(*p), span.clone()),
            (None, None) => (None, None), // the robot model is broken: reported
        };
        let stand_in_period = match duration {
            Some(d) if d.is_finite() && d > 0.0 => d.min(MAX_CONTROL_PERIOD_S),
            _ => IDEAL_CONTROL_PERIOD_S,
        };
        let timing = Timing {
            mode: mode.unwrap_or(Mode::Lockstep),
            duration_s: duration.unwrap_or(MAX_DURATION_S),
            rate: raw(&r.rate).unwrap_or(1.0),
            control_period_s: period.unwrap_or(stand_in_period),
            physics_hz: raw(&r.physics_hz).unwrap_or(1000.0),
            lockstep_timeout_s: raw(&r.lockstep_timeout).unwrap_or(2.0),
            neighbour_lag_steps: neighbour_lag.unwrap_or(0),
        };
        let problems = check_timing(&timing);
        for p in &problems {
            let written = match p.key {
                TimingKey::Duration => &r.duration,
                TimingKey::Rate => &r.rate,
                TimingKey::ControlPeriod => &r.control_period,
                TimingKey::PhysicsHz => &r.physics_hz,
                TimingKey::LockstepTimeout => &r.lockstep_timeout,
            };
            let name = p.key.name();
            match (written, p.key) {
                (Some(v), _) => {
                    let got = self.got(&v.span(), p.key.unit());
                    self.err(&v.span(), format!("time.{name} {}, got {got}", p.rule));
                }
                (None, TimingKey::ControlPeriod) if period.is_some() => {
                    // The robot model's command period, where it is written if it is.
                    let (span, got) = match &period_span {
                        Some(s) => (s.clone(), self.got(s, "s")),
                        None => (t.span(), format!("{} s", show_number(p.value))),
                    };
                    self.err(
                        &span,
                        format!(
                            "time.control_period (by default the robot model's command_period) {}, got {got}",
                            p.rule
                        ),
                    );
                }
                // A stand-in for what is missing or broken, reported already.
                (None, _) => {}
            }
        }
        if !problems.is_empty() {
            return None;
        }
        let span = r.control_period.as_ref().map_or(t.span(), |p| p.span());
        let steps = timing.control_period_s * timing.physics_hz;
        if (steps - steps.round()).abs() > 1e-6 * steps {
            self.warn(
                &span,
                format!(
                    "time.control_period {} s is not a whole number of physics steps (1/{} s)",
                    show(timing.control_period_s),
                    show(timing.physics_hz)
                ),
            );
        }
        let mode = mode?;
        if let (Mode::Lockstep, Some(v)) = (mode, &r.rate) {
            self.warn(
                &v.span(),
                "time.rate applies only to realtime mode; a lockstep run goes as fast as it can",
            );
        }
        if let (Mode::Realtime, Some(v)) = (mode, &r.lockstep_timeout) {
            self.warn(
                &v.span(),
                "time.lockstep_timeout applies only to lockstep mode",
            );
        }
        // Every value was written and good, or defaulted.
        duration?;
        period?;
        Some(Timing {
            mode,
            neighbour_lag_steps: neighbour_lag?,
            ..timing
        })
    }

    /// A robot command period (written at `v`, named `what` in messages, `ctx` the robot)
    /// against the timing: the world takes commands at its substeps, so a shorter period
    /// is no period at all.
    fn command_period_fits(&mut self, v: &S<f64>, what: &str, ctx: &str, t: &Timing) -> bool {
        let period = *v.get_ref();
        if period * t.physics_hz < 1.0 - 1e-9 {
            let got = self.got(&v.span(), "s");
            self.err(
                &v.span(),
                format!(
                    "{ctx}{what} must not be shorter than one physics step (1/{} s), got {got}",
                    show_number(t.physics_hz)
                ),
            );
            return false;
        }
        true
    }

    // ---------- [ipc] ----------

    fn ipc(&mut self, t: &S<RawIpc>) -> Option<Ipc> {
        let r = t.get_ref();
        let kind = match &r.wake {
            None => Some(WakeKind::Waitset),
            Some(w) => self.keyword(
                w,
                "wake strategy",
                &[
                    ("waitset", WakeKind::Waitset),
                    ("spin", WakeKind::Spin),
                    ("spin-then-wait", WakeKind::SpinThenWait),
                ],
            ),
        };
        let measure = r.measure.as_ref().is_none_or(|m| *m.get_ref());
        let wake = match (kind?, &r.spin_budget_us) {
            (WakeKind::SpinThenWait, None) => WakeStrategy::SpinThenWait {
                budget_s: DEFAULT_SPIN_BUDGET_S,
            },
            (WakeKind::SpinThenWait, Some(b)) => {
                let us = *b.get_ref();
                let max_us = MAX_SPIN_BUDGET_S * 1e6;
                if !(us.is_finite() && us > 0.0 && us <= max_us) {
                    let got = self.got(&b.span(), "us");
                    self.err(
                        &b.span(),
                        format!(
                            "ipc.spin_budget_us must be above 0 and at most {} us (1 s), got {got}",
                            show(max_us)
                        ),
                    );
                    return None;
                }
                WakeStrategy::SpinThenWait { budget_s: us / 1e6 }
            }
            (kind, Some(b)) => {
                // Said once: whatever the budget's value, it has no strategy to go with.
                let what = if kind == WakeKind::Spin {
                    "wake = \"spin\" polls until a message comes"
                } else {
                    "wake = \"waitset\" (the default) never spins"
                };
                self.err(
                    &b.span(),
                    format!("ipc.spin_budget_us applies only to wake = \"spin-then-wait\"; {what}"),
                );
                return None;
            }
            (WakeKind::Spin, None) => WakeStrategy::Spin,
            (WakeKind::Waitset, None) => WakeStrategy::Waitset,
        };
        Some(Ipc { wake, measure })
    }

    // ---------- [field] ----------

    fn field(&mut self, f: &S<RawField>) -> Option<Field> {
        let r = f.get_ref();
        let size = match &r.size {
            Some(s) => {
                let w = self.num(&s.get_ref().0, "field width", Dim::Length, Rule::Positive);
                let h = self.num(&s.get_ref().1, "field height", Dim::Length, Rule::Positive);
                Some(Vector2::new(w?, h?))
            }
            None => None,
        };
        let min = match &r.min {
            Some(p) => Some(self.point(p, "field.min")?),
            None => None,
        };
        let max = match &r.max {
            Some(p) => Some(self.point(p, "field.max")?),
            None => None,
        };
        let (min, max) = match (min, max, size) {
            (None, None, Some(s)) => (Point2::origin(), Point2::origin() + s),
            (Some(lo), None, Some(s)) => (lo, lo + s),
            (Some(lo), Some(hi), None) => (lo, hi),
            _ => {
                self.err(
                    &f.span(),
                    "field: give `size = [width, height]` (from the origin), `min` and `size`, or `min` and `max`",
                );
                return None;
            }
        };
        if !(max.x > min.x && max.y > min.y) {
            let span = r.max.as_ref().map_or(f.span(), |m| m.span());
            self.err(
                &span,
                "field.max must be greater than field.min in both x and y",
            );
            return None;
        }
        Some(Field { min, max })
    }

    // ---------- [robot_model] and per-robot overrides ----------

    fn kind(&mut self, m: &S<RawModel>) -> Option<RobotKind> {
        match &m.get_ref().kind {
            Some(k) => self.keyword(
                k,
                "robot kind",
                &[("create", RobotKind::Create), ("ideal", RobotKind::Ideal)],
            ),
            None => {
                self.err(
                    &m.span(),
                    "robot_model: missing `kind = \"create\"` or `kind = \"ideal\"`",
                );
                None
            }
        }
    }

    /// Applies the overrides of `r` to `p`; false if any was bad. `prefix` names the table
    /// in messages, `ctx` the robot.
    fn overrides(&mut self, p: &mut RobotParams, r: &RawModel, prefix: &str, ctx: &str) -> bool {
        let mut ok = true;
        let mut set = |c: &mut Self,
                       v: &Option<S<f64>>,
                       key: &str,
                       dim: Dim,
                       rule: Rule,
                       out: &mut f64| {
            if let Some(v) = v {
                let what = format!("{ctx}{prefix}{key}");
                let x = c.num(v, &what, dim, rule).and_then(|x| {
                        // Two keys have a range narrower than their dimension's.
                        let (max, why) = match key {
                            "command_period" => (
                                MAX_CONTROL_PERIOD_S,
                                "the robot takes a command this often; the world integrates a period in one go",
                            ),
                            "counts_per_rev" => (MAX_COUNTS_PER_REV, "beyond any wheel encoder"),
                            _ => return Some(x),
                        };
                        if x <= max {
                            return Some(x);
                        }
                        let got = c.got(&v.span(), c.unit_name(dim));
                        let unit = match c.unit_name(dim) {
                            "" => String::new(),
                            u => format!(" {u}"),
                        };
                        c.err(
                            &v.span(),
                            format!("{what} must be at most {}{unit} ({why}), got {got}", show_number(max)),
                        );
                        None
                    });
                match x {
                    Some(x) => *out = x,
                    None => ok = false,
                }
            }
        };
        set(
            self,
            &r.body_radius,
            "body_radius",
            Dim::Length,
            Rule::NonNegative,
            &mut p.body_radius_m,
        );
        set(
            self,
            &r.wheel_base,
            "wheel_base",
            Dim::Length,
            Rule::Positive,
            &mut p.wheel_base_m,
        );
        set(
            self,
            &r.max_wheel_speed,
            "max_wheel_speed",
            Dim::Speed,
            Rule::Positive,
            &mut p.max_wheel_speed_m_s,
        );
        set(
            self,
            &r.max_wheel_accel,
            "max_wheel_accel",
            Dim::Accel,
            Rule::Positive,
            &mut p.max_wheel_accel_m_s2,
        );
        set(
            self,
            &r.command_period,
            "command_period",
            Dim::Time,
            Rule::Positive,
            &mut p.command_period_s,
        );
        set(
            self,
            &r.counts_per_rev,
            "counts_per_rev",
            Dim::Plain(""),
            Rule::Positive,
            &mut p.counts_per_rev,
        );
        set(
            self,
            &r.wheel_diameter,
            "wheel_diameter",
            Dim::Length,
            Rule::Positive,
            &mut p.wheel_diameter_m,
        );
        set(
            self,
            &r.encoder_noise,
            "encoder_noise",
            Dim::Plain(""),
            Rule::Fraction,
            &mut p.encoder_noise,
        );
        set(
            self,
            &r.wheel_slip,
            "wheel_slip",
            Dim::Plain(""),
            Rule::Fraction,
            &mut p.wheel_slip,
        );
        set(
            self,
            &r.bump_ignore,
            "bump_ignore",
            Dim::Time,
            Rule::NonNegative,
            &mut p.bump_ignore_s,
        );
        if let Some(radio) = &r.radio {
            let rr = radio.get_ref();
            set(
                self,
                &rr.delay,
                "radio.delay",
                Dim::Time,
                Rule::NonNegative,
                &mut p.radio.delay_s,
            );
            set(
                self,
                &rr.jitter,
                "radio.jitter",
                Dim::Time,
                Rule::NonNegative,
                &mut p.radio.jitter_s,
            );
            set(
                self,
                &rr.loss,
                "radio.loss",
                Dim::Plain(""),
                Rule::Fraction,
                &mut p.radio.loss,
            );
        }
        ok
    }

    // ---------- [camera] ----------

    /// The camera, with its default height in range. `field_span` is the `[field]` table,
    /// when `field` is the file's (not a stand-in).
    fn camera(
        &mut self,
        raw: Option<&S<RawCamera>>,
        kind: RobotKind,
        field: &Field,
        timing: &Timing,
        physics_hz: Option<f64>,
        field_span: Option<Span>,
    ) -> Option<CameraParams> {
        let mut c = self.camera_params(raw, kind, field, timing, physics_hz)?;
        let written = raw.is_some_and(|r| r.get_ref().height.is_some());
        let h = c.height_m;
        if written || (h.is_finite() && (MIN_LENGTH_M..=MAX_LENGTH_M).contains(&h)) {
            return Some(c);
        }
        if !c.enabled {
            // A disabled camera images nothing: its height only has to be a number.
            c.height_m = MAX_LENGTH_M;
            return Some(c);
        }
        // The height that sees the whole field is out of range: a principal point at the
        // image's very edge, or a field too big for the lens.
        let r = raw.map(|r| r.get_ref());
        let principal = r.and_then(|r| r.principal_px.as_ref()).map(|p| p.span());
        let span = principal
            .clone()
            .or_else(|| r.and_then(|r| r.focal_px.as_ref()).map(|f| f.span()))
            .or_else(|| r.and_then(|r| r.resolution.as_ref()).map(|f| f.span()))
            .or_else(|| raw.map(|r| r.span()))
            .or(field_span)?;
        let hint = if principal.is_some() {
            ", or move principal_px away from the image's edge"
        } else {
            ""
        };
        let bound = if h < MIN_LENGTH_M {
            format!(
                "less than the {} a length must be",
                self.show_len(MIN_LENGTH_M)
            )
        } else {
            format!(
                "more than the {} a length may be",
                self.show_len(MAX_LENGTH_M)
            )
        };
        self.err(
            &span,
            format!(
                "camera: the default height, which sees the whole field, would be {}, {bound}; give camera.height (a lower camera sees part of the field){hint}",
                self.show_len(h)
            ),
        );
        None
    }

    fn camera_params(
        &mut self,
        raw: Option<&S<RawCamera>>,
        kind: RobotKind,
        field: &Field,
        timing: &Timing,
        physics_hz: Option<f64>,
    ) -> Option<CameraParams> {
        let Some(raw) = raw else {
            return Some(match kind {
                RobotKind::Ideal => CameraParams::perfect(field, timing.control_period_s),
                RobotKind::Create => CameraParams::logitech_c600(field),
            });
        };
        let r = raw.get_ref();
        // An empty [camera] is the same as none: ideal robots get a perfect camera.
        let perfect = r
            .perfect
            .as_ref()
            .map_or(kind == RobotKind::Ideal, |p| *p.get_ref());
        let mut c = if perfect {
            CameraParams::perfect(field, timing.control_period_s)
        } else {
            CameraParams::logitech_c600(field)
        };
        c.enabled = r.enabled.as_ref().is_none_or(|e| *e.get_ref());
        let mut ok = true;
        let mut set =
            |me: &mut Self, v: &Option<S<f64>>, key: &str, dim: Dim, rule: Rule, out: &mut f64| {
                if let Some(v) = v {
                    match me.num(v, &format!("camera.{key}"), dim, rule) {
                        Some(x) => *out = x,
                        None => ok = false,
                    }
                }
            };
        set(
            self,
            &r.height,
            "height",
            Dim::Length,
            Rule::Positive,
            &mut c.height_m,
        );
        set(
            self,
            &r.pixel_noise_px,
            "pixel_noise_px",
            Dim::Px,
            Rule::NonNegative,
            &mut c.pixel_noise_px,
        );
        set(
            self,
            &r.marker_size,
            "marker_size",
            Dim::Length,
            Rule::Positive,
            &mut c.marker_size_m,
        );
        set(
            self,
            &r.frame_rate_hz,
            "frame_rate_hz",
            Dim::Hz,
            Rule::Positive,
            &mut c.frame_rate_hz,
        );
        set(
            self,
            &r.latency,
            "latency",
            Dim::Time,
            Rule::NonNegative,
            &mut c.latency_s,
        );
        set(
            self,
            &r.exposure,
            "exposure",
            Dim::Time,
            Rule::NonNegative,
            &mut c.exposure_s,
        );
        set(
            self,
            &r.dropout_base,
            "dropout_base",
            Dim::Plain(""),
            Rule::Fraction,
            &mut c.dropout_base,
        );
        set(
            self,
            &r.blur_limit_px,
            "blur_limit_px",
            Dim::Px,
            Rule::Positive,
            &mut c.blur_limit_px,
        );
        if let Some(p) = &r.position {
            match self.point(p, "camera.position") {
                Some(p) => c.position = p,
                None => ok = false,
            }
        }
        if let Some(res) = &r.resolution {
            let px = |me: &mut Self, v: &S<i64>, what: &str| -> Option<u32> {
                match u32::try_from(*v.get_ref()) {
                    Ok(n) if (1..=100_000).contains(&n) => Some(n),
                    _ => {
                        me.err(
                            &v.span(),
                            format!(
                                "camera.resolution {what} must be 1 to 100000 pixels, got {}",
                                v.get_ref()
                            ),
                        );
                        None
                    }
                }
            };
            let w = px(self, &res.get_ref().0, "width");
            let h = px(self, &res.get_ref().1, "height");
            match (w, h) {
                (Some(w), Some(h)) => {
                    c.width_px = w;
                    c.height_px = h;
                    // The principal point follows the image's centre unless given.
                    c.cx_px = f64::from(w) / 2.0;
                    c.cy_px = f64::from(h) / 2.0;
                }
                _ => ok = false,
            }
        }
        if let Some(f) = &r.focal_px {
            let (fx, fy) = match f.get_ref() {
                Focal::Both(x) => {
                    let s = S::new(f.span(), *x);
                    let v = self.num(&s, "camera.focal_px", Dim::Px, Rule::Positive);
                    (v, v)
                }
                Focal::Each(x, y) => (
                    self.num(x, "camera.focal_px fx", Dim::Px, Rule::Positive),
                    self.num(y, "camera.focal_px fy", Dim::Px, Rule::Positive),
                ),
            };
            // At least a pixel: a pinhole with a shorter focal length sees nearly 180
            // degrees even through a one-pixel image.
            let at_least_a_pixel = |me: &mut Self, f: Option<f64>, v: &S<f64>, what: &str| {
                let f = f?;
                if f >= 1.0 {
                    return Some(f);
                }
                let got = me.got(&v.span(), "px");
                me.err(
                    &v.span(),
                    format!("{what} must be at least 1 px (a shorter focal length sees nearly 180 degrees), got {got}"),
                );
                None
            };
            let (fx, fy) = match f.get_ref() {
                Focal::Both(x) => {
                    let s = S::new(f.span(), *x);
                    let v = at_least_a_pixel(self, fx, &s, "camera.focal_px");
                    (v, v)
                }
                Focal::Each(x, y) => (
                    at_least_a_pixel(self, fx, x, "camera.focal_px fx"),
                    at_least_a_pixel(self, fy, y, "camera.focal_px fy"),
                ),
            };
            match (fx, fy) {
                (Some(fx), Some(fy)) => {
                    c.fx_px = fx;
                    c.fy_px = fy;
                }
                _ => ok = false,
            }
        }
        if let Some(p) = &r.principal_px {
            let cx = self.num(
                &p.get_ref().0,
                "camera.principal_px cx",
                Dim::Px,
                Rule::Finite,
            );
            let cy = self.num(
                &p.get_ref().1,
                "camera.principal_px cy",
                Dim::Px,
                Rule::Finite,
            );
            match (cx, cy) {
                (Some(cx), Some(cy))
                    if cx > 0.0
                        && cx < f64::from(c.width_px)
                        && cy > 0.0
                        && cy < f64::from(c.height_px) =>
                {
                    c.cx_px = cx;
                    c.cy_px = cy;
                }
                (Some(_), Some(_)) => {
                    self.err(
                        &p.span(),
                        format!(
                            "camera.principal_px must lie inside the {}x{} image",
                            c.width_px, c.height_px
                        ),
                    );
                    ok = false;
                }
                _ => ok = false,
            }
        }
        if let Some(d) = &r.distortion {
            let ks = d.get_ref();
            if ks.len() != 5 {
                self.err(
                    &d.span(),
                    format!(
                        "camera.distortion must be [k1, k2, p1, p2, k3], got {} values",
                        ks.len()
                    ),
                );
                ok = false;
            } else {
                let v: Vec<Option<f64>> = ks
                    .iter()
                    .map(|k| {
                        let x = self.num(
                            k,
                            "camera.distortion coefficient",
                            Dim::Plain(""),
                            Rule::Finite,
                        )?;
                        if x.abs() > MAX_DISTORTION {
                            self.err(
                                &k.span(),
                                format!(
                                    "camera.distortion coefficient must be between -{0} and {0} (a real lens's are well under 1), got {1}",
                                    show_number(MAX_DISTORTION),
                                    self.got(&k.span(), "")
                                ),
                            );
                            return None;
                        }
                        Some(x)
                    })
                    .collect();
                if let [Some(k1), Some(k2), Some(p1), Some(p2), Some(k3)] = v[..] {
                    (c.k1, c.k2, c.p1, c.p2, c.k3) = (k1, k2, p1, p2, k3);
                } else {
                    ok = false;
                }
            }
        }
        if let Some(t) = &r.tilt_deg {
            let angle = |me: &mut Self, v: &S<f64>, what: &str| -> Option<f64> {
                let x = me.num(
                    v,
                    &format!("camera.tilt_deg {what}"),
                    Dim::Deg,
                    Rule::Finite,
                )?;
                if x.abs() >= 45.0 {
                    me.err(&v.span(), format!("camera.tilt_deg {what} must be less than 45 degrees either way, got {}", me.got(&v.span(), "deg")));
                    return None;
                }
                Some(x.to_radians())
            };
            let roll = angle(self, &t.get_ref().0, "roll");
            let pitch = angle(self, &t.get_ref().1, "pitch");
            match (roll, pitch) {
                (Some(a), Some(b)) => (c.tilt_roll_rad, c.tilt_pitch_rad) = (a, b),
                _ => ok = false,
            }
        }
        if let Some(l) = &r.lights_off {
            c.lights_off.clear();
            for iv in l.get_ref() {
                let t0 = self.num(
                    &iv.get_ref().0,
                    "camera.lights_off start",
                    Dim::Time,
                    Rule::NonNegative,
                );
                let t1 = self.num(
                    &iv.get_ref().1,
                    "camera.lights_off end",
                    Dim::Time,
                    Rule::NonNegative,
                );
                match (t0, t1) {
                    (Some(a), Some(b)) if b > a => c.lights_off.push((a, b)),
                    (Some(_), Some(_)) => {
                        self.err(&iv.span(), "camera.lights_off interval must end after it starts: [t0, t1] with t1 > t0");
                        ok = false;
                    }
                    _ => ok = false,
                }
            }
        }
        if let (Some(v), Some(hz)) = (&r.frame_rate_hz, physics_hz) {
            if c.frame_rate_hz > hz {
                self.err(
                    &v.span(),
                    format!(
                        "camera.frame_rate_hz must be at most time.physics_hz ({} Hz): a frame period shorter than a physics step sees nothing new, got {}",
                        show_number(hz),
                        self.got(&v.span(), "Hz")
                    ),
                );
                ok = false;
            }
        }
        if !ok {
            return None;
        }
        if c.exposure_s > 0.0 && c.exposure_s >= 1.0 / c.frame_rate_hz {
            let span = r
                .exposure
                .as_ref()
                .or(r.frame_rate_hz.as_ref())
                .map_or(raw.span(), |v| v.span());
            self.err(
                &span,
                format!(
                    "camera.exposure ({} s) must be shorter than a frame (1/frame_rate_hz = {} s)",
                    show(c.exposure_s),
                    show(1.0 / c.frame_rate_hz)
                ),
            );
            return None;
        }
        if r.height.is_none() {
            c.height_m = c.height_to_see(field);
        }
        Some(c)
    }

    // ---------- [algorithm] ----------

    fn algorithm(&mut self, a: &S<RawAlgorithm>, base: &RobotParams) -> Option<Algorithm> {
        let r = a.get_ref();
        let law = match &r.law {
            Some(l) => self.keyword(
                l,
                "law",
                &[
                    ("principal", Law::Principal),
                    ("scaled", Law::Scaled),
                    ("zone-offset", Law::ZoneOffset),
                    ("avoidance", Law::Avoidance),
                ],
            ),
            None => {
                self.err(&a.span(), "algorithm: missing `law` (\"principal\", \"scaled\", \"zone-offset\" or \"avoidance\")");
                None
            }
        };
        let alpha = match &r.alpha {
            Some(v) => self.num(v, "algorithm.alpha", Dim::Speed, Rule::Positive),
            None => {
                self.err(
                    &a.span(),
                    "algorithm: missing `alpha`, the weight of the signum term (a speed)",
                );
                None
            }
        };
        let lookahead = self.opt_num(
            &r.lookahead,
            "algorithm.lookahead",
            Dim::Length,
            Rule::Positive,
        );
        let boundary = self.opt_num(
            &r.boundary_layer,
            "algorithm.boundary_layer",
            Dim::Length,
            Rule::Positive,
        );
        let vision = self.opt_num(
            &r.vision_radius,
            "algorithm.vision_radius",
            Dim::Length,
            Rule::Positive,
        );
        let safe = self.opt_num(
            &r.safe_distance,
            "algorithm.safe_distance",
            Dim::Length,
            Rule::Positive,
        );
        let zone_offset = match &r.zone_offset {
            Some(z) => self.keyword(
                z,
                "zone offset reading",
                &[
                    ("as-printed", ZoneOffset::AsPrinted),
                    ("offset-points", ZoneOffset::OffsetPoints),
                ],
            ),
            None => Some(ZoneOffset::AsPrinted),
        };
        let law = law?;
        if let (Some(z), false) = (&r.zone_offset, law == Law::ZoneOffset) {
            self.warn(
                &z.span(),
                format!(
                    "algorithm.zone_offset is used only by the zone-offset law, not the {} law",
                    law_name(law)
                ),
            );
        }
        let beta = match (law, &r.beta) {
            (Law::Principal, None) => Some(1.0),
            (Law::Principal, Some(b)) => {
                if *b.get_ref() == 1.0 {
                    Some(1.0)
                } else {
                    self.err(
                        &b.span(),
                        format!(
                            "algorithm.beta must be 1 for the principal law (2.1), got {}; use law = \"scaled\" (2.11) for another beta",
                            self.got(&b.span(), "1/s")
                        ),
                    );
                    None
                }
            }
            (_, None) => {
                self.err(&a.span(), format!("algorithm: missing `beta`, the weight of the projection term (1/s), 0 < beta <= 1, required by the {} law", law_name(law)));
                None
            }
            (_, Some(b)) => {
                let x = self.num(b, "algorithm.beta", Dim::Plain("1/s"), Rule::Positive)?;
                if x > 1.0 {
                    self.err(
                        &b.span(),
                        format!(
                            "algorithm.beta must be in (0, 1] (thesis 2.11), got {}",
                            self.got(&b.span(), "1/s")
                        ),
                    );
                    None
                } else {
                    Some(x)
                }
            }
        };
        let (vision, safe) = (vision?, safe?);
        let (vision_radius_m, safe_distance_m) = if law == Law::Avoidance {
            match (vision, safe) {
                (Some(v), Some(s)) if s < v => (v, s),
                (Some(_), Some(_)) => {
                    let span = r.safe_distance.as_ref().map_or(a.span(), |v| v.span());
                    self.err(&span, "algorithm.safe_distance (d_ij) must be less than vision_radius (R): the potential acts in the band between them");
                    return None;
                }
                _ => {
                    self.err(&a.span(), "algorithm: the avoidance law (3.2) needs `vision_radius` (R) and `safe_distance` (d_ij)");
                    return None;
                }
            }
        } else {
            for (key, v) in [
                ("vision_radius", &r.vision_radius),
                ("safe_distance", &r.safe_distance),
            ] {
                if let Some(v) = v {
                    self.warn(
                        &v.span(),
                        format!(
                            "algorithm.{key} is used only by the avoidance law, not the {} law",
                            law_name(law)
                        ),
                    );
                }
            }
            (vision.unwrap_or(0.0), safe.unwrap_or(0.0))
        };
        if law == Law::Avoidance && safe_distance_m < 2.0 * base.body_radius_m {
            if let Some(v) = &r.safe_distance {
                self.warn(
                    &v.span(),
                    format!(
                        "algorithm.safe_distance {} is less than two body radii ({}): robots touch before the potential keeps them apart",
                        self.show_len(safe_distance_m),
                        self.show_len(2.0 * base.body_radius_m)
                    ),
                );
            }
        }
        // The look-ahead defaults to the body radius ("L is the radius of the robot",
        // thesis 2.2); a point robot needs no
        // unicycle conversion, so any positive value serves.
        let default_lookahead = if base.body_radius_m > 0.0 {
            base.body_radius_m
        } else {
            0.1
        };
        Some(Algorithm {
            law,
            alpha_m_s: alpha?,
            beta_per_s: beta?,
            lookahead_m: lookahead?.unwrap_or(default_lookahead),
            vision_radius_m,
            safe_distance_m,
            boundary_layer_m: boundary?,
            zone_offset: zone_offset?,
        })
    }

    // ---------- [[robot]] ----------

    fn robots(&mut self, t: Option<&Tree<'_>>, base: Option<&RobotParams>) -> Option<Vec<Robot>> {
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
                (Some(raw), Some(base)) => match self.robot(&raw, &ctx, base, policy) {
                    Some(r) => out.push(r),
                    None => ok = false,
                },
                (Some(raw), None) => {
                    // Still check what can be checked without the model.
                    let _ = self.robot(&raw, &ctx, &RobotParams::ideal(1.0), policy);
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

    fn robot(
        &mut self,
        raw: &S<RawRobot>,
        ctx: &str,
        base: &RobotParams,
        policy: (Patch, bool),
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
        let start = match &r.start {
            Some(p) => self.point(p, &format!("{ctx}start")),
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
            Some(g) => self.region(g, ctx),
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
        })
    }

    fn region(&mut self, g: &S<RawRegion>, ctx: &str) -> Option<Region> {
        match g.get_ref() {
            RawRegion::Circle { center, radius } => {
                let c = self.point(center, &format!("{ctx}circle center"));
                let r = self.num(radius, &format!("{ctx}radius"), Dim::Length, Rule::Positive);
                Some(Region::Circle {
                    center: c?,
                    radius: r?,
                })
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
                Some(Region::Ellipse {
                    center: c?,
                    a: a?,
                    b: b?,
                    orientation_rad: o?,
                })
            }
            RawRegion::Box { min, max } => {
                let lo = self.point(min, &format!("{ctx}box min"))?;
                let hi = self.point(max, &format!("{ctx}box max"))?;
                if !(hi.x > lo.x && hi.y > lo.y) {
                    self.err(
                        &max.span(),
                        format!("{ctx}box max must be greater than min in both x and y"),
                    );
                    return None;
                }
                Some(Region::Box { min: lo, max: hi })
            }
            RawRegion::Polygon { vertices } => {
                let mut vs = Vec::new();
                for (i, v) in vertices.get_ref().iter().enumerate() {
                    vs.push(self.point(v, &format!("{ctx}polygon vertex {}", i + 1)));
                }
                let vs: Vec<Point2<f64>> = vs.into_iter().collect::<Option<_>>()?;
                if let Some(problem) = polygon_problem(&vs) {
                    self.err(&vertices.span(), format!("{ctx}{problem}"));
                    return None;
                }
                Some(Region::Polygon { vertices: vs })
            }
        }
    }

    /// Starts inside the field (the whole body), and regions that touch it.
    fn robots_in_field(&mut self, robots: &[Robot], f: &Field) {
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
            let (lo, hi) = bounding_box(&r.spec.region);
            if hi.x < f.min.x || lo.x > f.max.x || hi.y < f.min.y || lo.y > f.max.y {
                self.warn(&r.start_span, format!("robot {}: its region lies entirely outside the field, where the robot cannot go", r.spec.id));
            }
        }
    }

    /// Each Create's wheels turn fewer encoder counts in a control period than the 16-bit
    /// odometry can unwrap. Reported once where the cause is written: the robot's own
    /// model, else `[robot_model]`, else the control period.
    fn encoders_fit(
        &mut self,
        robots: &[Robot],
        t: &Timing,
        team: &EncoderSpans,
        period_span: Option<Span>,
    ) {
        let mut said: Vec<Span> = Vec::new();
        for r in robots {
            let p = &r.spec.params;
            if p.kind != RobotKind::Create {
                continue;
            }
            let counts_per_m = p.counts_per_rev / (std::f64::consts::PI * p.wheel_diameter_m);
            let counts = counts_per_m * p.max_wheel_speed_m_s * t.control_period_s;
            if counts.is_nan() || counts <= MAX_COUNTS_PER_PERIOD {
                continue;
            }
            let (span, ctx) = match (r.encoder_spans.first(), team.first(), period_span.clone()) {
                (Some(s), _, _) => (s, format!("robot {}: ", r.spec.id)),
                (None, Some(s), _) | (None, None, Some(s)) => (s, String::new()),
                (None, None, None) => (r.id_span.clone(), format!("robot {}: ", r.spec.id)),
            };
            if said.contains(&span) {
                continue;
            }
            said.push(span.clone());
            let speed = p.max_wheel_speed_m_s / self.unit.metres();
            self.err(
                &span,
                format!(
                    "{ctx}the wheel encoders would wrap: at max_wheel_speed {} {} a wheel turns {} counts in a control period ({} s), more than the {} that the 16-bit odometry can unwrap; lower max_wheel_speed, counts_per_rev or the control period, or widen the wheel",
                    show(speed),
                    self.unit_name(Dim::Speed),
                    show_number(counts.round()),
                    show(t.control_period_s),
                    MAX_COUNTS_PER_PERIOD
                ),
            );
        }
    }

    fn unused_per_robot(&mut self, robots: &[Robot], a: &Algorithm) {
        if a.law == Law::ZoneOffset {
            return;
        }
        for r in robots {
            if let Some(span) = &r.offset_span {
                if r.spec.offset != Vector2::zeros() {
                    self.warn(
                        span,
                        format!(
                            "robot {}: offset is used only by the zone-offset law, not the {} law",
                            r.spec.id,
                            law_name(a.law)
                        ),
                    );
                }
            }
        }
    }

    // ---------- [supervision] and each robot's `supervision` ----------

    /// The tables of `[supervision]` (none: every key at its built-in default).
    fn supervision_tables(&mut self, t: Option<&Tree<'_>>) -> Layers {
        let mut layers = Layers {
            top: Patch::default(),
            world: Patch::default(),
            camera: Patch::default(),
            agents: Patch::default(),
            ok: true,
        };
        let Some(t) = t else {
            return layers;
        };
        let (top, ok, rest) =
            self.policy_table(t, "", "supervision", &["world", "camera", "agents"]);
        layers.top = top;
        layers.ok = ok;
        for (key, v) in rest {
            let (p, ok, _) = self.policy_table(v, "", &format!("supervision.{key}"), &[]);
            layers.ok &= ok;
            match key {
                "world" => layers.world = p,
                "camera" => layers.camera = p,
                _ => layers.agents = p,
            }
        }
        layers
    }

    /// Reads a table of restart-policy keys, each value on its own so that every problem
    /// is reported. `path` names the table in messages ("supervision.world"), `ctx` the
    /// robot. Keys in `extra` are handed back unread. Returns the keys, whether all was
    /// well, and the `extra` keys found.
    fn policy_table<'t, 'i>(
        &mut self,
        t: &'t Tree<'i>,
        ctx: &str,
        path: &str,
        extra: &[&'static str],
    ) -> (Patch, bool, Vec<(&'static str, &'t Tree<'i>)>) {
        let DeValue::Table(table) = t.get_ref() else {
            self.err(
                &t.span(),
                format!(
                    "{ctx}{path} must be a table of restart-policy keys, like {{ restart = \"never\" }}, got {}",
                    t.get_ref().type_str()
                ),
            );
            return (Patch::unreadable(), false, Vec::new());
        };
        let mut p = Patch::default();
        let mut ok = true;
        let mut rest = Vec::new();
        for (k, v) in table.iter() {
            let key: &str = k.get_ref().as_ref();
            let key_path = format!("{path}.{key}");
            match key {
                "restart" => {
                    let word = self.de::<String>(v, ctx, &key_path);
                    p.restart = Some(word.and_then(|w| {
                        let r = self.keyword(&w, "restart policy", RESTARTS)?;
                        Some(at(r, &w, &key_path))
                    }));
                    ok &= good(&p.restart).is_some();
                }
                "on_give_up" => {
                    let word = self.de::<String>(v, ctx, &key_path);
                    p.on_give_up = Some(word.and_then(|w| {
                        let g = self.keyword(&w, "give-up action", GIVE_UPS)?;
                        Some(at(g, &w, &key_path))
                    }));
                    ok &= good(&p.on_give_up).is_some();
                }
                "backoff" => match self.de::<RawBackoff>(v, ctx, &key_path) {
                    Some(b) => ok &= self.backoff(b.get_ref(), ctx, &key_path, &mut p),
                    None => {
                        let u = Patch::unreadable();
                        (p.first, p.next, p.factor, p.max, p.reset_after) =
                            (u.first, u.next, u.factor, u.max, u.reset_after);
                        ok = false;
                    }
                },
                "intensity" => match self.de::<RawIntensity>(v, ctx, &key_path) {
                    Some(i) => ok &= self.intensity(i.get_ref(), ctx, &key_path, &mut p),
                    None => {
                        (p.restarts, p.within) = (Some(None), Some(None));
                        ok = false;
                    }
                },
                _ => match extra.iter().find(|e| **e == key) {
                    Some(e) => rest.push((*e, v)),
                    None => {
                        let mut expected = POLICY_KEYS.to_vec();
                        expected.extend_from_slice(extra);
                        let m = unknown_key_message(key, &format!("in [{path}]"), &expected);
                        self.err(&k.span(), format!("{ctx}{m}"));
                        ok = false;
                    }
                },
            }
        }
        (p, ok, rest)
    }

    /// `backoff = { ... }` at `path`, into `p`; false if any value was bad.
    fn backoff(&mut self, b: &RawBackoff, ctx: &str, path: &str, p: &mut Patch) -> bool {
        let mut ok = true;
        let mut read = |me: &mut Self, v: &Option<S<f64>>, key: &str, out: &mut Key<f64>| {
            let Some(v) = v else { return };
            let key_path = format!("{path}.{key}");
            let (dim, rule) = if key == "factor" {
                (Dim::Plain(""), Rule::Finite)
            } else {
                (Dim::Time, Rule::NonNegative)
            };
            let x = me.num(v, &format!("{ctx}{key_path}"), dim, rule);
            *out = Some(match x {
                Some(x) if key == "factor" && x < 1.0 => {
                    me.err(
                        &v.span(),
                        format!(
                            "{ctx}{key_path} must be at least 1 (the delays must not shrink), got {}",
                            me.got(&v.span(), "")
                        ),
                    );
                    None
                }
                x => x.map(|x| at(x, v, &key_path)),
            });
            ok &= good(out).is_some();
        };
        read(self, &b.first, "first", &mut p.first);
        read(self, &b.next, "next", &mut p.next);
        read(self, &b.factor, "factor", &mut p.factor);
        read(self, &b.max, "max", &mut p.max);
        read(self, &b.reset_after, "reset_after", &mut p.reset_after);
        ok
    }

    /// `intensity = { restarts, within }` at `path`, into `p`; false if any value was bad.
    fn intensity(&mut self, i: &RawIntensity, ctx: &str, path: &str, p: &mut Patch) -> bool {
        if let Some(n) = &i.restarts {
            let key_path = format!("{path}.restarts");
            p.restarts = Some(match u32::try_from(*n.get_ref()) {
                Ok(m) if i64::from(m) <= MAX_RESTARTS => Some(at(m, n, &key_path)),
                _ => {
                    self.err(
                        &n.span(),
                        format!(
                            "{ctx}{key_path} must be 0 to {MAX_RESTARTS} automatic restarts (0: give up at the first), got {}",
                            n.get_ref()
                        ),
                    );
                    None
                }
            });
        }
        if let Some(w) = &i.within {
            let key_path = format!("{path}.within");
            let x = self.num(w, &format!("{ctx}{key_path}"), Dim::Time, Rule::Positive);
            p.within = Some(x.map(|x| at(x, w, &key_path)));
        }
        !is_bad(&p.restarts) && !is_bad(&p.within)
    }

    /// Lays the tables over the built-in defaults for every process and checks what each
    /// process ends up with (skipping the checks a bad key would make up). Without every
    /// robot read, the agents' table stands for every agent; nothing is built then.
    fn supervision(&mut self, layers: &Layers, robots: Option<&[Robot]>) -> Option<Supervision> {
        let world = layers.world.over(&layers.top);
        let agents = layers.agents.over(&layers.top);
        let mut ok = layers.ok;
        let mut procs = vec![
            (Proc::World, world.clone(), DEFAULT_WORLD_POLICY),
            (
                Proc::Camera,
                layers.camera.over(&layers.top),
                DEFAULT_POLICY,
            ),
        ];
        match robots {
            Some(rs) => {
                for r in rs {
                    let own = r.policy.over(&agents);
                    procs.push((Proc::Agent(r.spec.id), own, DEFAULT_POLICY));
                    ok &= r.policy_ok;
                }
            }
            None => {
                procs.push((Proc::Agents, agents, DEFAULT_POLICY));
                ok = false;
            }
        }
        let n_agents = robots.map_or(0, <[Robot]>::len);

        // A first delay above the cap, reported once per pair of keys that make it.
        // (the first delay, where the cap is written if it is, the cap, who has them)
        type Capped = (At<f64>, Option<Span>, f64, Vec<Proc>);
        let mut capped: Vec<Capped> = Vec::new();
        for (who, patch, base) in &procs {
            let b = patch.apply(base).backoff;
            if b.first_s <= b.max_s || is_bad(&patch.max) {
                continue;
            }
            // The built-in first delay (0) is never above a cap, which is >= 0.
            let Some(first) = good(&patch.first) else {
                continue;
            };
            let max_span = good(&patch.max).map(|m| m.span.clone());
            match capped
                .iter_mut()
                .find(|c| c.0.span == first.span && c.1 == max_span && c.2 == b.max_s)
            {
                Some(c) => c.3.push(*who),
                None => capped.push((first.clone(), max_span, b.max_s, vec![*who])),
            }
        }
        for (first, _, max_s, who) in &capped {
            let origin = procs
                .iter()
                .find(|p| p.0 == who[0])
                .and_then(|p| good(&p.1.max))
                .map_or("the built-in default".to_string(), |m| {
                    format!("{}, line {}", m.path, self.src.position(m.span.start).0)
                });
            self.err(
                &first.span,
                format!(
                    "first delay above the cap for {}: {} = {} s, but the backoff's max is {} s ({origin})",
                    who_list(who, n_agents),
                    first.path,
                    show(first.value),
                    show(*max_s)
                ),
            );
            ok = false;
        }

        let world_policy = world.apply(&DEFAULT_WORLD_POLICY);
        let contradiction = world_policy.restart == Restart::Never
            && world_policy.on_give_up == GiveUp::Continue
            && !is_bad(&world.restart)
            && !is_bad(&world.on_give_up);
        if contradiction {
            // Both were written (the world's built-in policy restarts it and ends the run).
            let said = |path: Option<&String>, value: &str| {
                path.map_or(format!("the built-in {value}"), |p| {
                    format!("{p} = \"{value}\"")
                })
            };
            let restart = said(good(&world.restart).map(|a| &a.path), "never");
            let give_up = said(good(&world.on_give_up).map(|a| &a.path), "continue");
            let span = good(&world.on_give_up)
                .map(|a| a.span.clone())
                .or(good(&world.restart).map(|a| a.span.clone()))
                .unwrap_or(0..0);
            self.err(
                &span,
                format!(
                    "the run cannot continue without its world: the world has {restart} and {give_up}; give it on_give_up = \"end-run\" in [supervision.world]"
                ),
            );
            ok = false;
        }

        if !ok {
            return None;
        }
        let mut out = Supervision {
            world: world_policy,
            camera: DEFAULT_POLICY,
            agents: std::collections::BTreeMap::new(),
        };
        for (who, patch, base) in &procs {
            let policy = patch.apply(base);
            match who {
                Proc::Camera => out.camera = policy,
                Proc::Agent(id) => {
                    out.agents.insert(*id, policy);
                }
                Proc::World | Proc::Agents => {}
            }
        }
        Some(out)
    }

    // ---------- [graph] ----------

    fn graph(&mut self, g: &S<RawGraph>, robots: Option<&[Robot]>) -> Option<Graph> {
        let r = g.get_ref();
        let ids: Option<Vec<u32>> = robots.map(|rs| rs.iter().map(|r| r.spec.id).collect());
        // Unknown robots are reported only when all robots were read.
        let known = |id: i64| -> Option<Option<u32>> {
            let ids = ids.as_ref()?;
            Some(u32::try_from(id).ok().filter(|i| ids.contains(i)))
        };
        let directed = r.directed.as_ref().map(|d| *d.get_ref());
        let graph = match (&r.shape, &r.edges) {
            (Some(_), Some(e)) => {
                self.err(&e.span(), "graph: give either `shape` or `edges`, not both");
                return None;
            }
            (None, None) => {
                self.err(&g.span(), "graph: missing `shape` (\"chain\", \"ring\", \"star\", \"complete\", \"disk\") or `edges = [[from, to], ...]`");
                return None;
            }
            (None, Some(e)) => {
                if let Some(c) = &r.center {
                    self.err(&c.span(), "graph.center applies only to shape = \"star\"");
                }
                if let Some(c) = &r.radius {
                    self.err(&c.span(), "graph.radius applies only to shape = \"disk\"");
                }
                let mut edges = Vec::new();
                let mut listed = std::collections::HashSet::new();
                let mut ok = true;
                for pair in e.get_ref() {
                    let (a, b) = (&pair.get_ref().0, &pair.get_ref().1);
                    if a.get_ref() == b.get_ref() {
                        self.err(
                            &pair.span(),
                            format!(
                                "graph edge [{0}, {0}] is a self-loop: a robot always knows its own pose",
                                a.get_ref()
                            ),
                        );
                        ok = false;
                        continue;
                    }
                    let end = |me: &mut Self, v: &S<i64>| -> Option<u32> {
                        let id = known(*v.get_ref())?;
                        if id.is_none() {
                            me.err(
                                &v.span(),
                                format!(
                                    "graph edge names robot {}, which is not in the file",
                                    v.get_ref()
                                ),
                            );
                        }
                        id
                    };
                    let from = end(self, a);
                    let to = end(self, b);
                    let (Some(from), Some(to)) = (from, to) else {
                        ok = false;
                        continue;
                    };
                    if !listed.insert((from, to)) {
                        self.warn(
                            &pair.span(),
                            format!("graph edge [{from}, {to}] is listed twice"),
                        );
                    }
                    edges.push((from, to));
                    if directed == Some(false) {
                        edges.push((to, from));
                    }
                }
                if !ok {
                    return None;
                }
                edges.sort_unstable();
                edges.dedup();
                Graph { edges }
            }
            (Some(shape), None) => {
                let kind = self.keyword(
                    shape,
                    "graph shape",
                    &[
                        ("chain", 0),
                        ("ring", 1),
                        ("star", 2),
                        ("complete", 3),
                        ("disk", 4),
                    ],
                )?;
                if kind != 2 {
                    if let Some(c) = &r.center {
                        self.err(&c.span(), "graph.center applies only to shape = \"star\"");
                        return None;
                    }
                }
                if kind != 4 {
                    if let Some(c) = &r.radius {
                        self.err(&c.span(), "graph.radius applies only to shape = \"disk\"");
                        return None;
                    }
                }
                if kind >= 3 && directed == Some(true) {
                    let span = r.directed.as_ref().map_or(g.span(), |d| d.span());
                    self.err(
                        &span,
                        format!(
                            "a {} graph has no direction: remove `directed`",
                            self.src.slice(&shape.span()).trim_matches('"')
                        ),
                    );
                    return None;
                }
                let shape = match kind {
                    0 => Shape::Chain,
                    1 => Shape::Ring,
                    2 => {
                        let Some(c) = &r.center else {
                            self.err(&g.span(), "graph: a star needs `center = <robot id>`");
                            return None;
                        };
                        let Some(center) = known(*c.get_ref())? else {
                            self.err(
                                &c.span(),
                                format!(
                                    "graph.center names robot {}, which is not in the file",
                                    c.get_ref()
                                ),
                            );
                            return None;
                        };
                        Shape::Star { center }
                    }
                    3 => Shape::Complete,
                    _ => {
                        let Some(rad) = &r.radius else {
                            self.err(
                                &g.span(),
                                "graph: a disk graph needs `radius`, the link distance",
                            );
                            return None;
                        };
                        Shape::Disk {
                            radius_m: self.num(rad, "graph.radius", Dim::Length, Rule::Positive)?,
                        }
                    }
                };
                let specs: Vec<RobotSpec> = robots?.iter().map(|r| r.spec.clone()).collect();
                Graph::from_shape(shape, &specs, directed.unwrap_or(false))
            }
        };
        self.graph_warnings(&graph, ids.as_deref()?, &g.span());
        Some(graph)
    }

    fn graph_warnings(&mut self, graph: &Graph, ids: &[u32], span: &Span) {
        if !graph.has_spanning_tree(ids) {
            let groups: Vec<String> = graph
                .isolated_groups(ids)
                .iter()
                .map(|g| {
                    format!(
                        "{{{}}}",
                        g.iter().map(u32::to_string).collect::<Vec<_>>().join(", ")
                    )
                })
                .collect();
            self.warn(
                span,
                format!(
                    "the graph has no spanning tree: no robot's pose reaches all the others (following edges from -> to), so the team need not meet at one point; these groups hear no one outside themselves: {}",
                    groups.join(", ")
                ),
            );
        }
        let unbalanced = graph.unbalanced(ids);
        if !unbalanced.is_empty() {
            let mut who: Vec<String> = unbalanced
                .iter()
                .take(6)
                .map(|(id, hears, heard)| {
                    format!("robot {id} hears {hears} but is heard by {heard}")
                })
                .collect();
            if unbalanced.len() > 6 {
                who.push(format!("and {} more", unbalanced.len() - 6));
            }
            let weights = if ids.len() > MAX_ROBOTS_FOR_WEIGHTS {
                format!(
                    "the weights are not computed for more than {MAX_ROBOTS_FOR_WEIGHTS} robots"
                )
            } else {
                match graph.consensus_weights(ids) {
                    Some(w) => {
                        let mut sorted = ids.to_vec();
                        sorted.sort_unstable();
                        let list: Vec<String> = sorted
                            .iter()
                            .zip(&w)
                            .map(|(id, w)| format!("{id}: {}", show3(*w)))
                            .collect();
                        format!(
                            "weights (the left Perron eigenvector of the Laplacian) {}",
                            list.join(", ")
                        )
                    }
                    None => {
                        "the weights are not defined, as the graph has no spanning tree".to_string()
                    }
                }
            };
            self.warn(
                span,
                format!(
                    "the graph is directed and unbalanced ({}): the team minimises a weighted sum of squared distances to the regions, not the plain sum; {weights}",
                    who.join("; ")
                ),
            );
        }
    }
}

// ---------- helpers ----------

const RESTARTS: &[(&str, Restart)] = &[
    ("always", Restart::Always),
    ("on-failure", Restart::OnFailure),
    ("never", Restart::Never),
];

const GIVE_UPS: &[(&str, GiveUp)] = &[("continue", GiveUp::Continue), ("end-run", GiveUp::EndRun)];

/// The keys of a restart policy, in `[supervision]`, its tables and a robot's `supervision`.
const POLICY_KEYS: &[&str] = &["restart", "backoff", "intensity", "on_give_up"];

/// Most automatic restarts `intensity.restarts` may allow in its window: more is no
/// limit at all, and a typo more likely than a plan.
const MAX_RESTARTS: i64 = 1_000_000;

fn at<T, U>(value: T, written: &S<U>, path: &str) -> At<T> {
    At {
        value,
        span: written.span(),
        path: path.to_string(),
    }
}

/// "the world, the camera and agents 1, 2 and 3" (every agent: "every agent").
fn who_list(who: &[Proc], n_agents: usize) -> String {
    let mut parts: Vec<String> = Vec::new();
    if who.contains(&Proc::World) {
        parts.push("the world".into());
    }
    if who.contains(&Proc::Camera) {
        parts.push("the camera".into());
    }
    let ids: Vec<u32> = who
        .iter()
        .filter_map(|p| match p {
            Proc::Agent(id) => Some(*id),
            _ => None,
        })
        .collect();
    if who.contains(&Proc::Agents) || (ids.len() == n_agents && n_agents > 1) {
        parts.push("every agent".into());
    } else if let [id] = ids[..] {
        parts.push(format!("agent {id}"));
    } else if !ids.is_empty() {
        let mut shown: Vec<String> = ids.iter().take(6).map(u32::to_string).collect();
        if ids.len() > 6 {
            shown.push(format!("{} more", ids.len() - 6));
        }
        parts.push(format!("agents {}", and_list(&shown)));
    }
    and_list(&parts)
}

/// "a, b and c"
fn and_list(words: &[String]) -> String {
    match words {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

fn law_name(law: Law) -> &'static str {
    match law {
        Law::Principal => "principal",
        Law::Scaled => "scaled",
        Law::ZoneOffset => "zone-offset",
        Law::Avoidance => "avoidance",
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

/// The path of keys (and `[i]` indices) from `tree` to the value or key spanning `span`,
/// whether it is a key, and the value there (a key's value, for a key). The path of
/// `tree` itself is empty.
fn find_path<'t, 'i>(
    tree: &'t Tree<'i>,
    span: &Span,
) -> Option<(Vec<String>, bool, &'t DeValue<'i>)> {
    fn walk<'t, 'i>(
        v: &'t Tree<'i>,
        span: &Span,
        path: &mut Vec<String>,
    ) -> Option<(bool, &'t DeValue<'i>)> {
        match v.get_ref() {
            DeValue::Table(t) => {
                for (k, val) in t.iter() {
                    path.push(k.get_ref().to_string());
                    if k.span() == *span {
                        return Some((true, val.get_ref()));
                    }
                    if val.span() == *span {
                        return Some((false, val.get_ref()));
                    }
                    if let Some(found) = walk(val, span, path) {
                        return Some(found);
                    }
                    path.pop();
                }
            }
            DeValue::Array(a) => {
                for (i, val) in a.iter().enumerate() {
                    path.push(format!("[{i}]"));
                    if val.span() == *span {
                        return Some((false, val.get_ref()));
                    }
                    if let Some(found) = walk(val, span, path) {
                        return Some(found);
                    }
                    path.pop();
                }
            }
            _ => {}
        }
        None
    }
    if tree.span() == *span {
        return Some((Vec::new(), false, tree.get_ref()));
    }
    let mut path = Vec::new();
    walk(tree, span, &mut path).map(|(k, v)| (path, k, v))
}

/// What a value is, in the file's words: "a table", "a date-time".
fn kind_of(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a number",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

fn join_path(prefix: &str, path: &[String]) -> String {
    let mut s = prefix.to_string();
    for p in path {
        if !p.starts_with('[') && !s.is_empty() {
            s.push('.');
        }
        s.push_str(p);
    }
    s
}

/// The words between backticks in a message.
fn backticked(m: &str) -> Vec<&str> {
    m.split('`').skip(1).step_by(2).collect()
}

fn unknown_key_message(key: &str, place: &str, expected: &[&str]) -> String {
    match suggest(key, expected) {
        Some(s) => format!("unknown key `{key}` {place} (did you mean `{s}`?)"),
        None => format!(
            "unknown key `{key}` {place}; expected {}",
            or_list(expected, "`")
        ),
    }
}

/// serde's and toml's complaints, in the file's words.
///
/// `table` is the path of the table holding `key` (when the complaint is about a key),
/// `path` the path of the value complained about, `found` what that value is, `written`
/// its text in the file.
fn humanise(
    m: &str,
    table: &str,
    path: &str,
    key: Option<&str>,
    found: Option<&'static str>,
    written: &str,
) -> String {
    let place = if table.is_empty() {
        "this table".to_string()
    } else {
        format!("[{table}]")
    };
    if let Some(key) = key {
        if m.starts_with("unknown field") {
            let words = backticked(m);
            return unknown_key_message(key, &format!("in {place}"), words.get(1..).unwrap_or(&[]));
        }
        if let Some(rest) = m.strip_prefix("unexpected keys in table: ") {
            let available: Vec<&str> = rest
                .split_once("available keys: ")
                .map(|(_, a)| a.split(", ").collect())
                .unwrap_or_default();
            return unknown_key_message(key, &format!("in {place}"), &available);
        }
    }
    let what = if path.is_empty() {
        "value".to_string()
    } else {
        path.to_string()
    };
    if let Some(field) = m.strip_prefix("missing field `") {
        let field = field.trim_end_matches('`');
        let place = if path.is_empty() {
            "this table".to_string()
        } else {
            format!("[{path}]")
        };
        return format!("{place}: missing key `{field}`");
    }
    // toml hands a date-time to serde as a table with one private key.
    if m.contains("$__toml_private_datetime") {
        return format!("{what} must be a table, got a date-time");
    }
    // Literals that toml's lexer takes and its number parser does not.
    if m.contains("floating-point number overflowed") {
        return format!(
            "{what} must be a finite number, got {written}, beyond the largest a float holds (about 1.8e308)"
        );
    }
    if m.contains("integer number overflowed") {
        return format!("{what} must be a number, got {written}, which is no 64-bit integer");
    }
    let one_shape = || {
        format!(
            "{what} must hold exactly one shape: {{ circle = {{ center, radius }} }}, {{ ellipse = {{ center, a, b, orientation_deg }} }}, {{ box = {{ min, max }} }} or {{ polygon = {{ vertices }} }}"
        )
    };
    if let Some(rest) = m.strip_prefix("invalid type: ") {
        if let Some((got, exp)) = rest.rsplit_once(", expected ") {
            // A region written as a bare word (`region = "circle"`) reads as an enum variant.
            if got.contains("variant") {
                return one_shape();
            }
            // serde's words for tables (and date-times) and arrays.
            let got = match got {
                "map" => found.unwrap_or("a table"),
                "sequence" => "an array",
                other => other,
            };
            return format!("{what} must be {}, got {got}", expected_words(exp));
        }
    }
    if let Some(rest) = m.strip_prefix("invalid value: ") {
        if let Some((got, exp)) = rest.rsplit_once(", expected ") {
            // An integer beyond 64 bits, where an integer is expected.
            if exp == "i64" && got.starts_with("integer") {
                let n = backticked(got).first().copied().unwrap_or(got);
                return format!(
                    "{what} must be an integer of 64 bits at most (-9223372036854775808 to 9223372036854775807), got {n}"
                );
            }
            return format!("{what} must be {}, got {got}", expected_words(exp));
        }
    }
    if let Some(rest) = m.strip_prefix("invalid length ") {
        if let Some((n, exp)) = rest.split_once(", expected ") {
            let values = if n == "1" { "value" } else { "values" };
            return format!("{what} must be {}, got {n} {values}", expected_words(exp));
        }
    }
    if m.starts_with("unknown variant") {
        let words = backticked(m);
        let shapes = ["circle", "ellipse", "box", "polygon"];
        let word = words.first().copied().unwrap_or("");
        let hint =
            suggest(word, &shapes).map_or(String::new(), |s| format!(" (did you mean `{s}`?)"));
        return format!(
            "{what}: unknown region shape `{word}`{hint}; expected {}",
            or_list(&shapes, "`")
        );
    }
    if m.contains("exactly 1 e") || m.contains("wanted string or table") {
        return one_shape();
    }
    format!("{what}: {m}")
}

fn expected_words(exp: &str) -> String {
    match exp {
        "f64" => "a number".into(),
        "i64" => "an integer".into(),
        "a sequence" => "an array".into(),
        e if e.starts_with("struct ") => "a table".into(),
        e if e.starts_with("enum ") => {
            "a table like { circle = { center = [x, y], radius = r } }".into()
        }
        e => e.into(),
    }
}

/// "`a`, `b` or `c`"
fn or_list(words: &[&str], quote: &str) -> String {
    let q: Vec<String> = words.iter().map(|w| format!("{quote}{w}{quote}")).collect();
    match q.len() {
        0 => "nothing here".into(),
        1 => q[0].clone(),
        n => format!("{} or {}", q[..n - 1].join(", "), q[n - 1]),
    }
}

/// The candidate nearest to `word`, if it is near enough to be a slip of the keyboard
/// (or differs only in case and `-`/`_`).
fn suggest<'c>(word: &str, candidates: &[&'c str]) -> Option<&'c str> {
    let norm = |s: &str| s.to_ascii_lowercase().replace('-', "_");
    let w = norm(word);
    let limit = if w.chars().count() < 4 { 1 } else { 2 };
    candidates
        .iter()
        .map(|c| (edit_distance(&w, &norm(c)), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// A message on one line: the text it quotes from the file (a multi-line string, a key
/// with an escaped newline) may hold line breaks and other control characters, which
/// are shown escaped (`\n`), as a headline is one line.
fn one_line(message: String) -> String {
    if !message.chars().any(char::is_control) {
        return message;
    }
    let mut out = String::with_capacity(message.len() + 8);
    for c in message.chars() {
        if c.is_control() && c != '\t' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// A number for messages: up to 6 decimals, trailing zeros dropped; in exponent form
/// if that would hide it or take more than ten digits.
fn show(x: f64) -> String {
    if !x.is_finite() || x.abs() >= 1e9 || (x != 0.0 && x.abs() < 1e-6) {
        return show_number(x);
    }
    plain_number(x)
}

fn show3(x: f64) -> String {
    let s = format!("{x:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// What is wrong with a polygon region, if anything: it must have three or more distinct
/// vertices, enclose an area, be convex and go counter-clockwise (as `Region` requires).
fn polygon_problem(v: &[Point2<f64>]) -> Option<String> {
    let n = v.len();
    if n < 3 {
        return Some(format!("a polygon needs at least 3 vertices, got {n}"));
    }
    for i in 0..n {
        if v[i] == v[(i + 1) % n] {
            return Some(format!(
                "polygon vertices {} and {} are the same point",
                i + 1,
                (i + 1) % n + 1
            ));
        }
    }
    let area2: f64 = (0..n)
        .map(|i| v[i].coords.perp(&v[(i + 1) % n].coords))
        .sum();
    let scale: f64 = v
        .iter()
        .map(|p| p.coords.norm_squared())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    if area2.abs() <= 1e-12 * scale {
        return Some("the polygon encloses no area (its vertices are on one line)".into());
    }
    // Each vertex's turn; a convex polygon turns one way only, once around in total.
    let turns: Vec<f64> = (0..n)
        .map(|i| {
            let e1 = v[i] - v[(i + n - 1) % n];
            let e2 = v[(i + 1) % n] - v[i];
            e1.perp(&e2).atan2(e1.dot(&e2))
        })
        .collect();
    let total: f64 = turns.iter().sum();
    let tau = std::f64::consts::TAU;
    let eps = 1e-9;
    if turns.iter().all(|&t| t >= -eps) && (total - tau).abs() < 1e-6 {
        return None;
    }
    if turns.iter().all(|&t| t <= eps) && (total + tau).abs() < 1e-6 {
        return Some("the polygon's vertices go clockwise: list them counter-clockwise (reverse their order)".into());
    }
    let ccw = area2 > 0.0;
    match turns
        .iter()
        .position(|&t| if ccw { t < -eps } else { t > eps })
    {
        Some(i) => Some(format!("the polygon is not convex (at vertex {})", i + 1)),
        None => Some("the polygon is not convex (it winds around more than once)".into()),
    }
}

/// The axis-aligned box around a region.
fn bounding_box(r: &Region) -> (Point2<f64>, Point2<f64>) {
    match r {
        Region::Circle { center, radius } => {
            let d = Vector2::new(*radius, *radius);
            (center - d, center + d)
        }
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => {
            let (s, c) = orientation_rad.sin_cos();
            let d = Vector2::new((a * c).hypot(b * s), (a * s).hypot(b * c));
            (center - d, center + d)
        }
        Region::Box { min, max } => (*min, *max),
        Region::Polygon { vertices } => {
            let mut lo = vertices.first().copied().unwrap_or_else(Point2::origin);
            let mut hi = lo;
            for p in vertices {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
            (lo, hi)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygons() {
        let p = |v: &[(f64, f64)]| {
            polygon_problem(
                &v.iter()
                    .map(|&(x, y)| Point2::new(x, y))
                    .collect::<Vec<_>>(),
            )
        };
        assert_eq!(p(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]), None);
        // A collinear extra vertex is still convex.
        assert_eq!(
            p(&[(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]),
            None
        );
        assert!(p(&[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)])
            .unwrap()
            .contains("clockwise"));
        assert!(
            p(&[(0.0, 0.0), (2.0, 0.0), (1.0, 0.5), (2.0, 2.0), (0.0, 2.0)])
                .unwrap()
                .contains("not convex (at vertex 3)")
        );
        assert!(p(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)])
            .unwrap()
            .contains("no area"));
        // A pentagram turns left at every vertex but winds twice.
        let star: Vec<(f64, f64)> = (0..5)
            .map(|k| {
                let a = (k as f64) * 4.0 * std::f64::consts::PI / 5.0;
                (a.cos(), a.sin())
            })
            .collect();
        assert!(p(&star).unwrap().contains("more than once"));
    }

    #[test]
    fn suggestions() {
        assert_eq!(suggest("heigth", &["height", "position"]), Some("height"));
        assert_eq!(
            suggest("zone_offset", &["zone-offset", "scaled"]),
            Some("zone-offset")
        );
        assert_eq!(suggest("banana", &["height", "position"]), None);
    }
}
