//! `[supervision]`, its tables and each robot's `supervision`: every table's keys read
//! on their own (`Patch`), laid over each other and the built-in defaults per process.

use super::messages::{and_list, unknown_key_message};
use super::robots::Robot;
use super::units::{show, Dim, Rule};
use super::{Checker, Span, Tree};
use crate::topology::defaults::{DEFAULT_POLICY, DEFAULT_WORLD_POLICY};
use crate::topology::model::*;
use crate::topology::raw::*;
use toml::de::DeValue;

/// A value of a restart policy as written: where it is, and its key path for messages.
#[derive(Clone)]
pub(super) struct At<T> {
    value: T,
    span: Span,
    path: String,
}

/// A restart-policy key of one table: not written (None), written but bad (`Some(None)`,
/// reported: the checks that need it are skipped), or written and good.
type Key<T> = Option<Option<At<T>>>;

/// The good value of a key, if it was written and good.
pub(super) fn good<T>(k: &Key<T>) -> Option<&At<T>> {
    k.as_ref().and_then(Option::as_ref)
}

fn is_bad<T>(k: &Key<T>) -> bool {
    matches!(k, Some(None))
}

/// One table's restart-policy keys, each checked on its own: every key written
/// overrides the level below it (backoff's and intensity's keys one by one).
#[derive(Clone, Default)]
pub(super) struct Patch {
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
pub(super) struct Layers {
    /// The keys of `[supervision]` itself.
    top: Patch,
    world: Patch,
    camera: Patch,
    recorder: Patch,
    agents: Patch,
    /// Nothing in them was wrong.
    ok: bool,
}

/// A process, for messages about the policies it ends up with.
#[derive(Clone, Copy, PartialEq)]
enum Proc {
    World,
    Camera,
    Recorder,
    /// Every agent, when the robots could not all be read.
    Agents,
    Agent(u32),
}

impl Checker<'_> {
    /// The tables of `[supervision]` (none: every key at its built-in default).
    pub(super) fn supervision_tables(&mut self, t: Option<&Tree<'_>>) -> Layers {
        let mut layers = Layers {
            top: Patch::default(),
            world: Patch::default(),
            camera: Patch::default(),
            recorder: Patch::default(),
            agents: Patch::default(),
            ok: true,
        };
        let Some(t) = t else {
            return layers;
        };
        let (top, ok, rest) = self.policy_table(
            t,
            "",
            "supervision",
            &["world", "camera", "recorder", "agents"],
        );
        layers.top = top;
        layers.ok = ok;
        for (key, v) in rest {
            let (p, ok, _) = self.policy_table(v, "", &format!("supervision.{key}"), &[]);
            layers.ok &= ok;
            match key {
                "world" => layers.world = p,
                "camera" => layers.camera = p,
                "recorder" => layers.recorder = p,
                _ => layers.agents = p,
            }
        }
        layers
    }

    /// Reads a table of restart-policy keys, each value on its own so that every problem
    /// is reported. `path` names the table in messages ("supervision.world"), `ctx` the
    /// robot. Keys in `extra` are handed back unread. Returns the keys, whether all was
    /// well, and the `extra` keys found.
    pub(super) fn policy_table<'t, 'i>(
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
                        let r = self.keyword(&w, "restart policy", Restart::NAMES)?;
                        Some(at(r, &w, &key_path))
                    }));
                    ok &= good(&p.restart).is_some();
                }
                "on_give_up" => {
                    let word = self.de::<String>(v, ctx, &key_path);
                    p.on_give_up = Some(word.and_then(|w| {
                        let g = self.keyword(&w, "give-up action", GiveUp::NAMES)?;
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
    pub(super) fn supervision(
        &mut self,
        layers: &Layers,
        robots: Option<&[Robot]>,
    ) -> Option<Supervision> {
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
            (
                Proc::Recorder,
                layers.recorder.over(&layers.top),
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
            let restart = said(good(&world.restart).map(|a| &a.path), Restart::Never.name());
            let give_up = said(
                good(&world.on_give_up).map(|a| &a.path),
                GiveUp::Continue.name(),
            );
            let span = good(&world.on_give_up)
                .map(|a| a.span.clone())
                .or(good(&world.restart).map(|a| a.span.clone()))
                .unwrap_or(0..0);
            self.err(
                &span,
                format!(
                    "the run cannot continue without its world: the world has {restart} and {give_up}; give it on_give_up = \"{}\" in [supervision.world]",
                    GiveUp::EndRun.name()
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
            recorder: DEFAULT_POLICY,
            agents: std::collections::BTreeMap::new(),
        };
        for (who, patch, base) in &procs {
            let policy = patch.apply(base);
            match who {
                Proc::Camera => out.camera = policy,
                Proc::Recorder => out.recorder = policy,
                Proc::Agent(id) => {
                    out.agents.insert(*id, policy);
                }
                Proc::World | Proc::Agents => {}
            }
        }
        Some(out)
    }
}

/// The keys of a restart policy, in `[supervision]`, its tables and a robot's `supervision`.
const POLICY_KEYS: &[&str] = &["restart", "backoff", "intensity", "on_give_up"];

/// Most automatic restarts `intensity.restarts` may allow in its window: more is no
/// limit at all, and a typo more likely than a plan.
const MAX_RESTARTS: i64 = 1_000_000;

pub(super) fn at<T, U>(value: T, written: &S<U>, path: &str) -> At<T> {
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
    if who.contains(&Proc::Recorder) {
        parts.push("the recorder".into());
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
