//! From the file's text to the checked SI [`Topology`]: parse, read each table, check
//! every value, convert to SI, and collect every problem found with its position.
//!
//! Each top-level table and each `[[robot]]` is read by serde on its own, so that a
//! problem in one does not hide problems in the others; a table that cannot be read is
//! left out of the checks that need it, so that one mistake is reported once.
//!
//! One `Checker` collects the diagnostics; its methods are spread over one file per
//! table of the file: `time`, `field`, `robot_model` (the team's model, each robot's
//! overrides, the encoders), `camera`, `algorithm`, `robots` (each `[[robot]]`, its
//! region, the checks between robots), `graph`, `supervision` (the policy tables and
//! how they are laid over each other) and `ipc`. Here are the document, its top-level
//! scalars and the order of the checks (`build`); `units` reads numbers (their unit,
//! SI scale and range) and `messages` words the complaints.

mod algorithm;
mod camera;
mod driver;
mod field;
mod formation;
mod graph;
mod ipc;
mod messages;
mod record;
mod robot_model;
mod robots;
mod supervision;
mod time;
mod units;

pub use ipc::MAX_SPIN_BUDGET_S;
pub use robots::{MAX_ROBOTS, MAX_ROBOT_ID};

use super::defaults::IDEAL_CONTROL_PERIOD_S;
use super::error::{Diagnostic, SourceMap, TopologyError};
use super::model::*;
use super::raw::*;
use messages::{
    find_path, humanise, join_path, kind_of, one_line, or_list, settings, suggest,
    unknown_key_message,
};
use nalgebra::Point2;
use robot_model::EncoderSpans;
use serde::Deserialize;
use std::ops::Range;
use toml::de::{DeTable, DeValue, ValueDeserializer};

/// At most this many errors (and as many warnings) are kept; the rest are counted.
pub const MAX_DIAGNOSTICS: usize = 100;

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
    "record",
    "sensing",
    "activation",
    "random_start",
    "driver",
];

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

/// The diagnostics of one file as they are found, and its unit of length.
struct Checker<'a> {
    src: &'a SourceMap<'a>,
    errors: Vec<Diagnostic>,
    /// Errors beyond `MAX_DIAGNOSTICS`, counted but not kept.
    suppressed: usize,
    warnings: Vec<Diagnostic>,
    /// The file's unit of length (metres until `units` is read).
    unit: Unit,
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
    record: Option<Tree<'i>>,
    sensing: Option<Tree<'i>>,
    activation: Option<Tree<'i>>,
    random_start: Option<Tree<'i>>,
    driver: Option<Tree<'i>>,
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
                "record" => &mut s.record,
                "sensing" => &mut s.sensing,
                "activation" => &mut s.activation,
                "random_start" => &mut s.random_start,
                "driver" => &mut s.driver,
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
        let others: Vec<String> = Unit::NAMES[1..]
            .iter()
            .map(|(n, _)| format!("\"{n}\""))
            .collect();
        let what = format!(
            "`units = \"{}\"` (or {}): the unit of every length in the file",
            Unit::NAMES[0].0,
            others.join(", ")
        );
        let units = self.require(&s.units, &what).and_then(|t| self.units(t));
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
                &format!(
                    "[robot_model] table: {}",
                    settings("kind", RobotKind::NAMES)
                ),
            )
            .and_then(|t| self.de(t, "", "robot_model"));
        let kind = model.as_ref().and_then(|m| self.kind(m));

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

        // Seed 000's tables, for its formation laws.
        let law = algorithm.as_ref().map(|a| a.law).or_else(|| {
            let l = algorithm_raw.as_ref()?.get_ref().law.as_ref()?;
            Law::NAMES
                .iter()
                .find(|(n, _)| *n == l.get_ref())
                .map(|(_, l)| *l)
        });
        let formation = law.is_some_and(Law::is_formation);
        let random = match &s.random_start {
            Some(t) => self
                .de::<RawRandomStart>(t, "", "random_start")
                .and_then(|r| self.random_start(&r)),
            None => None,
        };
        let (sensing, activation) = if formation {
            let kind_span = model
                .as_ref()
                .and_then(|m| m.get_ref().kind.as_ref().map(|k| k.span()));
            let kind_ok = match (kind, law) {
                (Some(k), Some(l)) => {
                    let span = kind_span.clone().unwrap_or(0..0);
                    self.formation_kind(l, k, &span)
                }
                _ => true,
            };
            let sensing = match &s.sensing {
                Some(t) => self.de::<RawSensing>(t, "", "sensing").map(Some),
                None => Some(None),
            }
            .and_then(|raw| self.sensing(raw.as_ref(), kind.unwrap_or(RobotKind::Nomad200)));
            let activation = match &s.activation {
                Some(t) => self.de::<RawActivation>(t, "", "activation").map(Some),
                None => Some(None),
            }
            .and_then(|raw| self.activation(raw.as_ref()));
            (sensing.filter(|_| kind_ok).map(Some), activation.map(Some))
        } else {
            for (t, key) in [(&s.sensing, "[sensing]"), (&s.activation, "[activation]")] {
                if let (Some(t), Some(l)) = (t, law) {
                    self.warn(&t.span(), format!("{key} is used only by the formation laws (line-...), not by the {} law", l.name()));
                }
            }
            (Some(None), Some(None))
        };
        let starts = robots::Starts {
            formation,
            seed: seed.unwrap_or(0),
            random: random.clone(),
        };
        let robots = self.robots(s.robot.as_ref(), base.as_ref(), &starts);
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
            self.circle_fits(robots, a, algorithm_raw.as_ref());
        }

        // Without every robot read, the graph is still checked, but not its robot ids
        // (which would only repeat the robots' errors).
        // Robots of a formation law do not communicate: no graph.
        let graph = if formation {
            if let Some(t) = &s.graph {
                self.warn(&t.span(), "[graph] is used only by the rendezvous laws: robots of a formation law do not communicate");
            }
            Some(Graph { edges: Vec::new() })
        } else {
            self.require(
                &s.graph,
                "[graph] table: `shape = \"...\"` or `edges = [[from, to], ...]`",
            )
            .and_then(|t| self.de::<RawGraph>(t, "", "graph"))
            .and_then(|g| self.graph(&g, robots.as_deref()))
        };
        // Seed 000's robots have no overhead camera: none unless the file asks.
        let camera = camera.map(|mut c| {
            if formation && s.camera.is_none() {
                c.enabled = false;
            }
            c
        });

        // Checked even without every robot read, for the errors of its own tables.
        let layers = self.supervision_tables(s.supervision.as_ref());
        let supervision = self.supervision(&layers, robots.as_deref());

        let ipc = match &s.ipc {
            Some(t) => self.de::<RawIpc>(t, "", "ipc").and_then(|i| self.ipc(&i)),
            None => Some(Ipc::default()),
        };
        let record = match &s.record {
            Some(t) => self
                .de::<RawRecord>(t, "", "record")
                .and_then(|r| self.record(&r)),
            None => Some(Record::default()),
        };

        // The driver's schedule, against the run it commands.
        let driver = match (&s.driver, &algorithm, &timing, &robots) {
            (None, ..) => Some(Vec::new()),
            (Some(t), Some(a), Some(timing), Some(robots)) => {
                let ids: Vec<u32> = robots.iter().map(|r| r.spec.id).collect();
                let body = base.as_ref().map_or(0.0, |b| b.body_radius_m);
                let body = robots
                    .iter()
                    .map(|r| r.spec.params.body_radius_m)
                    .fold(body, f64::max);
                let run = driver::Run {
                    law: a.law,
                    own_radius_m: a.formation.and_then(|f| f.radius_m),
                    body_radius_m: body,
                    duration_s: timing.duration_s,
                    robot_ids: &ids,
                };
                self.driver(t, &run)
            }
            // What it is checked against is broken: its errors come first.
            (Some(_), ..) => None,
        };

        Some(Topology {
            driver: driver?,
            name: name?,
            seed: seed?,
            units: units?,
            timing: timing?,
            field: field?,
            camera: camera?,
            algorithm: algorithm?,
            supervision: supervision?,
            ipc: ipc?,
            record: record?,
            sensing: sensing?,
            activation: activation?,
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
        self.keyword(&v, "unit", Unit::NAMES)
    }
}
