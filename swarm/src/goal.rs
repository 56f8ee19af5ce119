//! The commands on `driver/goal` (`swarm::Goal/2`): how a publisher writes one (the
//! supervisor's hold, run and `supervisor drive`; the driver process's
//! `[[driver]]` schedule), and how an agent keeps them and takes each at its time
//! ([`Book`]).
//!
//! Every message carries its publisher's whole list of commands so far, so that the
//! channel's history (the last message of each publisher) is all a restarted agent
//! needs; an agent takes each (source, command number) once, so that a restarted
//! driver's same schedule, or the same list sent again, changes nothing.
//!
//! When an agent takes a command: at the first step whose simulated time is at or
//! after `at_ns`, or (at once, `at_ns` 0) at the first step it sees it. Due commands
//! are taken in the order of their due time (an "at once" command's is the simulated
//! time its publisher issued it), then source, then number: a lockstep agent that
//! has the schedule before its first step takes the same commands at the same steps
//! every run.

use crate::geometry::Region;
use crate::msg::{Goal, GoalCommand, GoalKind, GoalSource, RegionShape, GOAL_ALL_ROBOTS};
use crate::topology::{Drive, DriverCommand, Law};
use std::collections::HashSet;

/// The most records one publisher's list may hold (commands and their regions).
pub const MAX_GOAL_RECORDS: usize = 256;

/// One command as an agent reads it: the records of one (source, number) together.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    pub source: GoalSource,
    pub number: u32,
    pub kind: GoalKind,
    /// The law named (`None`: the kind's default, see [`Command::law_or`]).
    pub law: Option<Law>,
    /// A circle's radius (`None`: the law's own).
    pub radius_m: Option<f64>,
    pub at_ns: u64,
    pub issued_ns: u64,
    /// Rendezvous: new regions by robot id.
    pub regions: Vec<(u32, Region)>,
}

impl Command {
    /// When it is due (see the module's words).
    pub fn due_ns(&self) -> u64 {
        if self.at_ns == 0 {
            self.issued_ns
        } else {
            self.at_ns
        }
    }

    /// The law a line or circle command runs: the one named, else the topology's
    /// own `law` when it is of the command's shape, else line-modified or
    /// circle-modified. `None` for the other kinds.
    pub fn law_or(&self, own: Law) -> Option<Law> {
        let (fits, default): (fn(Law) -> bool, Law) = match self.kind {
            GoalKind::Line => (Law::is_line, Law::LineModified),
            GoalKind::Circle => (Law::is_circle, Law::CircleModified),
            _ => return None,
        };
        Some(self.law.unwrap_or(if fits(own) { own } else { default }))
    }

    /// The words a log or the summary's timeline uses: `circle (circle-modified, r =
    /// 0.711 m) at 120 s`.
    pub fn describe(&self) -> String {
        let mut s = kind_name(self.kind).to_string();
        let mut inner = Vec::new();
        if let Some(l) = self.law {
            inner.push(l.name().to_string());
        }
        if let Some(r) = self.radius_m {
            inner.push(format!("r = {r:.3} m"));
        }
        if !self.regions.is_empty() {
            let ids: Vec<String> = self.regions.iter().map(|(id, _)| id.to_string()).collect();
            inner.push(format!("new regions for robots {}", ids.join(", ")));
        }
        if !inner.is_empty() {
            s += &format!(" ({})", inner.join(", "));
        }
        if self.at_ns == 0 {
            s += " at once";
        } else {
            s += &format!(" at {} s", self.at_ns as f64 / 1e9);
        }
        s
    }
}

/// The word of a kind, as `[[driver]] formation` and `supervisor drive` write it.
pub fn kind_name(kind: GoalKind) -> &'static str {
    match kind {
        GoalKind::Hold => "hold",
        GoalKind::Run => "run",
        GoalKind::Line => "line",
        GoalKind::Circle => "circle",
        GoalKind::Rendezvous => "rendezvous",
    }
}

/// The kind of a `[[driver]]` formation.
pub fn kind_of(d: Drive) -> GoalKind {
    match d {
        Drive::Hold => GoalKind::Hold,
        Drive::Run => GoalKind::Run,
        Drive::Line => GoalKind::Line,
        Drive::Circle => GoalKind::Circle,
        Drive::Rendezvous => GoalKind::Rendezvous,
    }
}

/// A region on the wire; `Err` names what the wire cannot carry.
pub fn region_to_wire(r: &Region) -> Result<(RegionShape, [f64; 5]), String> {
    Ok(match r {
        Region::Circle { center, radius } => {
            (RegionShape::Circle, [center.x, center.y, *radius, 0.0, 0.0])
        }
        Region::Ellipse {
            center,
            a,
            b,
            orientation_rad,
        } => (
            RegionShape::Ellipse,
            [center.x, center.y, *a, *b, *orientation_rad],
        ),
        Region::Box { min, max } => (RegionShape::Box, [min.x, min.y, max.x, max.y, 0.0]),
        Region::Polygon { .. } => {
            return Err(
                "a polygon region cannot be sent on driver/goal: use a circle, an ellipse or a box"
                    .into(),
            )
        }
    })
}

/// The region a record carries; `None` for none or an unknown shape.
pub fn region_from_wire(c: &GoalCommand) -> Option<Region> {
    use nalgebra::Point2;
    let p = c.p;
    Some(match c.region_shape().ok()? {
        RegionShape::Absent => return None,
        RegionShape::Circle => Region::Circle {
            center: Point2::new(p[0], p[1]),
            radius: p[2],
        },
        RegionShape::Ellipse => Region::Ellipse {
            center: Point2::new(p[0], p[1]),
            a: p[2],
            b: p[3],
            orientation_rad: p[4],
        },
        RegionShape::Box => Region::Box {
            min: Point2::new(p[0], p[1]),
            max: Point2::new(p[2], p[3]),
        },
    })
}

/// The records of one command: one, or one per new region.
pub fn records(c: &Command) -> Result<Vec<GoalCommand>, String> {
    let base = GoalCommand {
        number: c.number,
        kind: c.kind.into(),
        law: c.law.map_or(0, Law::wire),
        robot: GOAL_ALL_ROBOTS,
        at_ns: c.at_ns,
        issued_ns: c.issued_ns,
        radius_m: c.radius_m.unwrap_or(0.0),
        ..Default::default()
    };
    if c.regions.is_empty() {
        return Ok(vec![base]);
    }
    c.regions
        .iter()
        .map(|(id, r)| {
            let (shape, p) = region_to_wire(r)?;
            Ok(GoalCommand {
                robot: *id,
                region: shape.into(),
                p,
                ..base
            })
        })
        .collect()
}

/// The driver's schedule as commands numbered from 1 (its source is the driver).
pub fn schedule(driver: &[DriverCommand]) -> Vec<Command> {
    driver
        .iter()
        .enumerate()
        .map(|(i, d)| Command {
            source: GoalSource::Driver,
            number: i as u32 + 1,
            kind: kind_of(d.formation),
            law: d.law,
            radius_m: d.radius_m,
            // The checker keeps `at` after the start, so never "at once".
            at_ns: crate::time::s_to_ns(d.at_s).max(1),
            issued_ns: 0,
            regions: d.regions.clone(),
        })
        .collect()
}

/// The records of a whole list, in order.
pub fn list_records(list: &[Command]) -> Result<Vec<GoalCommand>, String> {
    let mut out = Vec::new();
    for c in list {
        out.extend(records(c)?);
    }
    if out.len() > MAX_GOAL_RECORDS {
        return Err(format!(
            "{} records on driver/goal: at most {MAX_GOAL_RECORDS} (commands and their regions)",
            out.len()
        ));
    }
    Ok(out)
}

/// The commands of one message; records of an unknown kind or source are left out
/// (counted in the second value).
pub fn decode(goal: &Goal, recs: &[GoalCommand]) -> (Vec<Command>, usize) {
    let Ok(source) = goal.source() else {
        return (Vec::new(), recs.len());
    };
    let mut out: Vec<Command> = Vec::new();
    let mut unknown = 0;
    for r in recs {
        let Ok(kind) = r.kind() else {
            unknown += 1;
            continue;
        };
        let region = (r.robot != GOAL_ALL_ROBOTS)
            .then(|| region_from_wire(r).map(|g| (r.robot, g)))
            .flatten();
        if let Some(c) = out.iter_mut().find(|c| c.number == r.number) {
            c.regions.extend(region);
            continue;
        }
        out.push(Command {
            source,
            number: r.number,
            kind,
            law: Law::from_wire(r.law),
            radius_m: (r.radius_m > 0.0 && r.radius_m.is_finite()).then_some(r.radius_m),
            at_ns: r.at_ns,
            issued_ns: r.issued_ns,
            regions: region.into_iter().collect(),
        });
    }
    (out, unknown)
}

/// Whether a message is the supervisor's start: its list holds a run at once (the
/// world waits for it; a `[[driver]]` run at some time is not the start).
pub fn is_start(goal: &Goal, recs: &[GoalCommand]) -> bool {
    goal.source() == Ok(GoalSource::Supervisor)
        && recs
            .iter()
            .any(|r| r.kind() == Ok(GoalKind::Run) && r.at_ns == 0)
}

/// What an agent knows of the commands: those waiting for their time, and those taken.
#[derive(Debug, Default)]
pub struct Book {
    taken: HashSet<(u32, u32)>,
    pending: Vec<Command>,
    /// Whether a list from the driver process came (a `[[driver]]` agent waits for it
    /// before its first step, so that it takes the schedule at the same steps every
    /// run).
    pub heard_driver: bool,
    /// Records left out as unknown, so far.
    pub unknown: usize,
}

impl Book {
    /// Takes in one message: its commands not taken nor pending yet.
    pub fn learn(&mut self, goal: &Goal, recs: &[GoalCommand]) {
        let (cmds, unknown) = decode(goal, recs);
        self.unknown += unknown;
        if goal.source() == Ok(GoalSource::Driver) {
            self.heard_driver = true;
        }
        for c in cmds {
            let key = (c.source as u32, c.number);
            if !self.taken.contains(&key)
                && !self
                    .pending
                    .iter()
                    .any(|p| (p.source as u32, p.number) == key)
            {
                self.pending.push(c);
            }
        }
    }

    /// The commands to take at a step at `now_ns`, in order; they count as taken.
    pub fn due(&mut self, now_ns: u64) -> Vec<Command> {
        let (mut due, rest): (Vec<Command>, Vec<Command>) = std::mem::take(&mut self.pending)
            .into_iter()
            .partition(|c| c.at_ns <= now_ns);
        self.pending = rest;
        due.sort_by_key(|c| (c.due_ns(), c.source as u32, c.number));
        for c in &due {
            self.taken.insert((c.source as u32, c.number));
        }
        due
    }

    /// How many commands wait for their time.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Header;
    use nalgebra::Point2;

    fn cmd(source: GoalSource, number: u32, kind: GoalKind, at_ns: u64, issued_ns: u64) -> Command {
        Command {
            source,
            number,
            kind,
            law: None,
            radius_m: None,
            at_ns,
            issued_ns,
            regions: Vec::new(),
        }
    }

    fn message(source: GoalSource, list: &[Command]) -> (Goal, Vec<GoalCommand>) {
        (
            Goal::new(Header::new(0, 0, 0), source),
            list_records(list).unwrap(),
        )
    }

    #[test]
    fn commands_go_to_the_wire_and_back_with_their_regions() {
        let mut c = cmd(GoalSource::Driver, 3, GoalKind::Rendezvous, 7, 0);
        c.regions = vec![
            (
                2,
                Region::Circle {
                    center: Point2::new(1.0, 2.0),
                    radius: 0.5,
                },
            ),
            (
                5,
                Region::Box {
                    min: Point2::new(0.0, 0.0),
                    max: Point2::new(1.0, 1.0),
                },
            ),
        ];
        let mut circle = cmd(GoalSource::Driver, 4, GoalKind::Circle, 9, 0);
        circle.law = Some(Law::CircleExisting);
        circle.radius_m = Some(0.7);
        let (g, recs) = message(GoalSource::Driver, &[c.clone(), circle.clone()]);
        assert_eq!(recs.len(), 3);
        assert_eq!(decode(&g, &recs), (vec![c, circle], 0));
        let poly = Region::Polygon {
            vertices: vec![Point2::origin(); 3],
        };
        assert!(region_to_wire(&poly).unwrap_err().contains("polygon"));
    }

    #[test]
    fn each_command_is_taken_once_at_its_time_in_order() {
        let mut b = Book::default();
        let start = [
            cmd(GoalSource::Supervisor, 1, GoalKind::Hold, 0, 0),
            cmd(GoalSource::Supervisor, 2, GoalKind::Run, 0, 0),
        ];
        let (g, r) = message(GoalSource::Supervisor, &start);
        b.learn(&g, &r);
        let sched = [
            cmd(GoalSource::Driver, 1, GoalKind::Circle, 100, 0),
            cmd(GoalSource::Driver, 2, GoalKind::Line, 200, 0),
        ];
        let (d, dr) = message(GoalSource::Driver, &sched);
        b.learn(&d, &dr);
        assert!(b.heard_driver);
        let kinds = |v: Vec<Command>| v.iter().map(|c| c.kind).collect::<Vec<_>>();
        assert_eq!(kinds(b.due(0)), [GoalKind::Hold, GoalKind::Run]);
        assert_eq!(kinds(b.due(99)), []);
        // The same lists again (a restarted driver, history handed again): nothing new.
        b.learn(&g, &r);
        b.learn(&d, &dr);
        assert_eq!(kinds(b.due(150)), [GoalKind::Circle]);
        // A live hold issued at 160 before the line at 200; an agent that learns
        // everything late (a restart) takes them all in their order.
        let live = [
            start[0].clone(),
            start[1].clone(),
            cmd(GoalSource::Supervisor, 3, GoalKind::Hold, 0, 160),
        ];
        let (g2, r2) = message(GoalSource::Supervisor, &live);
        b.learn(&g2, &r2);
        assert_eq!(kinds(b.due(170)), [GoalKind::Hold]);
        assert_eq!(kinds(b.due(250)), [GoalKind::Line]);
        assert_eq!(b.pending(), 0);

        let mut late = Book::default();
        late.learn(&d, &dr);
        late.learn(&g2, &r2);
        assert_eq!(
            kinds(late.due(300)),
            [
                GoalKind::Hold,
                GoalKind::Run,
                GoalKind::Circle,
                GoalKind::Hold,
                GoalKind::Line
            ]
        );
    }

    #[test]
    fn a_line_or_circle_runs_the_named_law_the_own_one_or_the_modified_one() {
        let mut c = cmd(GoalSource::Driver, 1, GoalKind::Circle, 1, 0);
        assert_eq!(c.law_or(Law::LineModified), Some(Law::CircleModified));
        assert_eq!(c.law_or(Law::CircleMerge), Some(Law::CircleMerge));
        c.law = Some(Law::CircleExisting);
        assert_eq!(c.law_or(Law::CircleMerge), Some(Law::CircleExisting));
        c.kind = GoalKind::Line;
        c.law = None;
        assert_eq!(c.law_or(Law::LineLeastSquares), Some(Law::LineLeastSquares));
        c.kind = GoalKind::Hold;
        assert_eq!(c.law_or(Law::LineLeastSquares), None);
        for (_, l) in Law::NAMES {
            assert_eq!(Law::from_wire(l.wire()), Some(*l));
        }
        assert_eq!(Law::from_wire(0), None);
    }
}
