//! `[[driver]]`: the driver process's schedule (the thesis's Driver, the commander
//! of the formation): at each `at` (simulated seconds), the formation to take.
//! Checked against the run: times in increasing order within the duration, a
//! formation the topology's robots can run, a circle's radius beyond a body, the
//! robots a rendezvous command gives new regions.

use super::units::{Dim, Rule};
use super::{Checker, Span, Tree};
use crate::goal::region_to_wire;
use crate::topology::model::*;
use crate::topology::raw::*;
use toml::de::DeValue;

/// At most this many `[[driver]]` commands (each message carries them all).
pub const MAX_DRIVER_COMMANDS: usize = 64;

/// What the driver's commands are checked against.
pub(super) struct Run<'r> {
    pub law: Law,
    pub own_radius_m: Option<f64>,
    pub body_radius_m: f64,
    pub duration_s: f64,
    pub robot_ids: &'r [u32],
}

impl Checker<'_> {
    /// The `[[driver]]` array; `None` when one of its commands is wrong.
    pub(super) fn driver(&mut self, t: &Tree<'_>, run: &Run<'_>) -> Option<Vec<DriverCommand>> {
        let DeValue::Array(items) = t.get_ref() else {
            self.err(
                &t.span(),
                "`driver` must be an array of tables: write [[driver]] (double brackets) before each command",
            );
            return None;
        };
        if items.len() > MAX_DRIVER_COMMANDS {
            self.err(
                &items[MAX_DRIVER_COMMANDS].span(),
                format!("too many driver commands: at most {MAX_DRIVER_COMMANDS}"),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        let mut last: Option<(f64, Span)> = None;
        for (i, item) in items.iter().enumerate() {
            let ctx = format!("driver command {}: ", i + 1);
            let Some(raw) = self.de::<RawDriver>(item, &ctx, "driver") else {
                ok = false;
                continue;
            };
            match self.driver_command(&raw, &ctx, run, &mut last) {
                Some(c) => out.push(c),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn driver_command(
        &mut self,
        raw: &S<RawDriver>,
        ctx: &str,
        run: &Run<'_>,
        last: &mut Option<(f64, Span)>,
    ) -> Option<DriverCommand> {
        let r = raw.get_ref();
        let at = match &r.at {
            Some(v) => self.num(v, &format!("{ctx}at"), Dim::Time, Rule::Positive),
            None => {
                self.err(
                    &raw.span(),
                    format!("{ctx}missing `at`, the simulated time (seconds) it takes effect"),
                );
                None
            }
        };
        if let (Some(at), Some(v)) = (at, &r.at) {
            if at >= run.duration_s {
                self.err(
                    &v.span(),
                    format!(
                        "{ctx}at = {} s is not within the run's duration of {} s",
                        at, run.duration_s
                    ),
                );
            }
            if let Some((before, _)) = last {
                if at <= *before {
                    self.err(
                        &v.span(),
                        format!("{ctx}at = {at} s is not after the command before it (at = {before} s): the schedule must be in increasing time"),
                    );
                }
            }
            *last = Some((at, v.span()));
        }
        let formation = match &r.formation {
            Some(v) => self.keyword(v, "driver formation", Drive::NAMES),
            None => {
                let names: Vec<&str> = Drive::NAMES.iter().map(|(n, _)| *n).collect();
                self.err(
                    &raw.span(),
                    format!("{ctx}missing `formation`: one of {}", names.join(", ")),
                );
                None
            }
        };
        let law = match &r.law {
            Some(v) => self.keyword(v, "law", Law::NAMES).map(Some),
            None => Some(None),
        };
        let (formation, law) = (formation?, law);
        let span = r.formation.as_ref().map(|f| f.span()).unwrap_or(raw.span());
        let mut fine = true;
        match formation {
            Drive::Line | Drive::Circle if !run.law.is_formation() => {
                self.err(
                    &span,
                    format!(
                        "{ctx}a {} formation needs seed 000's formation agents (sonar rings, random activation); this topology runs the {} rendezvous law, whose robots steer by the camera and their neighbours' poses",
                        formation.name(),
                        run.law.name()
                    ),
                );
                fine = false;
            }
            Drive::Rendezvous if run.law.is_formation() => {
                self.err(
                    &span,
                    format!(
                        "{ctx}rendezvous needs the thesis's agents (the camera, the graph, regions); this topology runs the {} formation law, whose robots have neither",
                        run.law.name()
                    ),
                );
                fine = false;
            }
            _ => {}
        }
        // The law: named (of the formation's shape), else the topology's own when it is
        // of that shape, else the modified one.
        let law = match (formation, law) {
            (_, None) => None,
            (Drive::Line | Drive::Circle, Some(None)) => Some(if formation == Drive::Line {
                if run.law.is_line() {
                    run.law
                } else {
                    Law::LineModified
                }
            } else if run.law.is_circle() {
                run.law
            } else {
                Law::CircleModified
            }),
            (Drive::Line, Some(Some(l))) if l.is_line() => Some(l),
            (Drive::Circle, Some(Some(l))) if l.is_circle() => Some(l),
            (_, Some(None)) => None,
            (f, Some(Some(l))) => {
                let lv = r.law.as_ref().expect("a law was read");
                let what = match f {
                    Drive::Line => "a line law (line-existing, line-modified, line-least-squares)".to_string(),
                    Drive::Circle => "a circle law (circle-existing, circle-modified, circle-merge, circle-limited-range)".to_string(),
                    other => format!("no law: `law` is for the line and circle formations, not {}", other.name()),
                };
                self.err(
                    &lv.span(),
                    format!(
                        "{ctx}law \"{}\" does not fit formation \"{}\": it takes {what}",
                        l.name(),
                        f.name()
                    ),
                );
                fine = false;
                None
            }
        };
        let radius = match &r.radius {
            Some(v) => self
                .num(v, &format!("{ctx}radius"), Dim::Length, Rule::Positive)
                .map(Some),
            None => Some(None),
        };
        let radius = match (formation, radius) {
            (_, None) => {
                fine = false;
                None
            }
            (Drive::Circle, Some(given)) => {
                let own = law.filter(|l| *l == run.law).and(run.own_radius_m);
                match (given, own) {
                    (Some(x), _) => {
                        if x <= run.body_radius_m {
                            let v = r.radius.as_ref().expect("read");
                            self.err(
                                &v.span(),
                                format!(
                                    "{ctx}radius {} must be more than the robots' body radius ({})",
                                    self.got(&v.span(), self.unit_name(Dim::Length)),
                                    self.show_len(run.body_radius_m)
                                ),
                            );
                            fine = false;
                        }
                        Some(x)
                    }
                    (None, Some(_)) => None,
                    (None, None) => {
                        self.err(
                            &span,
                            format!("{ctx}a circle needs `radius` (the topology's own law is not this circle law, so there is no radius to take)"),
                        );
                        fine = false;
                        None
                    }
                }
            }
            (f, Some(Some(_))) => {
                let v = r.radius.as_ref().expect("read");
                self.err(
                    &v.span(),
                    format!(
                        "{ctx}`radius` is for the circle formation, not {}",
                        f.name()
                    ),
                );
                fine = false;
                None
            }
            (_, Some(None)) => None,
        };
        let mut regions = Vec::new();
        if let Some(list) = &r.regions {
            if formation != Drive::Rendezvous {
                self.err(
                    &list.span(),
                    format!(
                        "{ctx}`regions` are for the rendezvous formation, not {}",
                        formation.name()
                    ),
                );
                fine = false;
            }
            for (j, g) in list.get_ref().iter().enumerate() {
                let g = g.get_ref();
                let id = *g.robot.get_ref();
                let rctx = format!("{ctx}region {}: ", j + 1);
                let known = u32::try_from(id)
                    .ok()
                    .filter(|id| run.robot_ids.contains(id));
                let Some(id) = known else {
                    self.err(
                        &g.robot.span(),
                        format!("{rctx}no robot {id} in the topology"),
                    );
                    fine = false;
                    continue;
                };
                if regions.iter().any(|(r, _)| *r == id) {
                    self.err(
                        &g.robot.span(),
                        format!("{rctx}robot {id} is given two regions in one command"),
                    );
                    fine = false;
                    continue;
                }
                match self.region(&g.region, &rctx) {
                    Some(region) => match region_to_wire(&region) {
                        Ok(_) => regions.push((id, region)),
                        Err(why) => {
                            self.err(&g.region.span(), format!("{rctx}{why}"));
                            fine = false;
                        }
                    },
                    None => fine = false,
                }
            }
        }
        let at = at?;
        fine.then_some(DriverCommand {
            at_s: at,
            formation,
            law,
            radius_m: radius,
            regions,
        })
    }
}
