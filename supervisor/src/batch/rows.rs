//! One row per run of a batch: what its `summary.json` says, how its `supervisor run`
//! ended, and the batch's totals over the rows; as CSV, JSON and the printed table.
//! Pure: the runner (`super`) hands in what it saw.

use crate::formation::FormationSummary;
use serde::{Deserialize, Serialize};

/// What a batch's runs are judged by: its law's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The thesis's laws: the team against its optimum.
    Rendezvous,
    /// Seed 000's line laws: straightness, spacing.
    Line,
    /// Seed 000's circle laws: the fitted circle, its radius, roundness, spread.
    Circle,
}

impl Kind {
    pub fn of(law: swarm::topology::Law) -> Kind {
        if law.is_circle() {
            Kind::Circle
        } else if law.is_formation() {
            Kind::Line
        } else {
            Kind::Rendezvous
        }
    }

    pub fn is_formation(self) -> bool {
        self != Kind::Rendezvous
    }
}

/// Where a run of the batch is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Not started yet.
    Pending,
    Running,
    /// Exited 0 with a summary.
    Ok,
    /// Exited otherwise, or left no summary that could be read.
    Failed,
    /// Stopped by the batch's interruption, or never started because of it.
    Interrupted,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Ok => "ok",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// A rendezvous run's main figures, as `summary.json` names them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Rendezvous {
    pub mean_error_m: Option<f64>,
    pub max_robot_error_m: Option<f64>,
    pub disagreement_m: Option<f64>,
    pub min_separation_m: Option<f64>,
}

/// What the batch reads of a run's `summary.json` (`crate::summary::Summary`).
#[derive(Debug, Clone, Deserialize)]
pub struct SummaryView {
    pub sim_time_s: f64,
    pub contacts: u64,
    #[serde(flatten)]
    pub rendezvous: Rendezvous,
    pub formation: Option<FormationSummary>,
    pub exits: Vec<ExitView>,
}

/// How one process of a run ended, as the summary says it.
#[derive(Debug, Clone, Deserialize)]
pub struct ExitView {
    pub process: String,
    pub status: String,
    pub success: bool,
}

/// How a run's `supervisor run` process ended.
#[derive(Debug, Clone)]
pub struct Ended {
    /// `exited 0`, `killed by SIGKILL`, or why it could not be started.
    pub exit: String,
    pub success: bool,
    /// The batch had asked it to stop (it was interrupted).
    pub stopped: bool,
    pub wall_time_s: f64,
}

/// One run of the batch.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub seed: u64,
    pub status: Status,
    /// How its `supervisor run` ended (`exited 0`, ...); `null` if it never ran.
    pub exit: Option<String>,
    /// Why it failed: the supervisor's error, the processes that failed, a summary that
    /// is missing.
    pub error: Option<String>,
    pub wall_time_s: Option<f64>,
    pub sim_time_s: Option<f64>,
    pub contacts: Option<u64>,
    /// Formation laws: the run's `formation` figures.
    pub formation: Option<FormationSummary>,
    /// Rendezvous laws: the run's main figures.
    pub rendezvous: Option<Rendezvous>,
    pub run_dir: String,
    /// The topology file it ran (the batch's changes and its seed written in).
    pub topology: String,
}

impl Row {
    /// A run not started yet.
    pub fn pending(seed: u64, run_dir: String, topology: String) -> Row {
        Row {
            seed,
            status: Status::Pending,
            exit: None,
            error: None,
            wall_time_s: None,
            sim_time_s: None,
            contacts: None,
            formation: None,
            rendezvous: None,
            run_dir,
            topology,
        }
    }

    /// The row of a run that ended as `ended`, with its summary (or why there is none)
    /// and the tail of its supervisor's stderr.
    pub fn finish(
        &mut self,
        ended: &Ended,
        summary: Result<SummaryView, String>,
        stderr: &str,
        formation: bool,
    ) {
        self.exit = Some(ended.exit.clone());
        self.wall_time_s = Some(ended.wall_time_s);
        let mut why = Vec::new();
        if ended.stopped && !ended.success {
            why.push(format!(
                "stopped by the batch's interruption ({})",
                ended.exit
            ));
        }
        if !ended.success {
            // A run stopped by the batch says so on its last line: not an error.
            if let Some(e) = supervisor_error(stderr, !ended.stopped) {
                why.push(e);
            }
        }
        match summary {
            Ok(s) => {
                self.sim_time_s = Some(s.sim_time_s);
                self.contacts = Some(s.contacts);
                let failed: Vec<String> = s
                    .exits
                    .iter()
                    .filter(|e| !e.success)
                    .map(|e| format!("{} {}", e.process, e.status))
                    .collect();
                if !ended.success && !failed.is_empty() {
                    why.push(format!("processes that failed: {}", failed.join(", ")));
                }
                if formation {
                    if s.formation.is_none() {
                        why.push("the summary has no formation figures".into());
                    }
                    self.formation = s.formation;
                } else {
                    self.rendezvous = Some(s.rendezvous);
                }
            }
            Err(e) => why.push(e),
        }
        let complete = self.sim_time_s.is_some() && (!formation || self.formation.is_some());
        self.status = if ended.stopped && !ended.success {
            Status::Interrupted
        } else if ended.success && complete {
            Status::Ok
        } else {
            Status::Failed
        };
        if self.status != Status::Ok && why.is_empty() {
            why.push(ended.exit.clone());
        }
        self.error = (!why.is_empty()).then(|| why.join("; "));
    }
}

/// The supervisor's own error (`supervisor: error: ...` and the few lines after it,
/// such as a dead process's last words), else its last line if `last_line`; on one
/// line.
fn supervisor_error(stderr: &str, last_line: bool) -> Option<String> {
    const MOST: usize = 400;
    let lines: Vec<&str> = stderr
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let from = lines
        .iter()
        .rposition(|l| l.starts_with("supervisor: error: "))
        .or_else(|| lines.len().checked_sub(1).filter(|_| last_line))?;
    let mut text = lines[from..(from + 5).min(lines.len())]
        .join(" / ")
        .trim_start_matches("supervisor: error: ")
        .to_string();
    if text.chars().count() > MOST {
        text = text.chars().take(MOST).collect::<String>() + "...";
    }
    Some(text)
}

/// The batch's figures over its runs that ended well.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Totals {
    pub runs: usize,
    pub ok: usize,
    pub failed: usize,
    pub interrupted: usize,
    /// Formation laws: runs formed at the end, deadlocked, and the median time to form
    /// of those formed.
    pub formed: Option<usize>,
    pub deadlocks: Option<usize>,
    pub median_time_to_form_s: Option<f64>,
    pub median_contacts: Option<f64>,
    /// Rendezvous laws: the median team error.
    pub median_mean_error_m: Option<f64>,
    /// Circle laws: the median fitted radius and radius ratio, and how many runs
    /// ended in one group.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub median_circle_radius_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub median_radius_ratio: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub one_group: Option<usize>,
}

/// The median; the mean of the middle two of an even count; `None` for none.
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// Totals over `rows`; the figures come from the runs that are `ok` alone (a failed
/// or interrupted run's figures are those of a run cut short).
pub fn totals(rows: &[Row], kind: Kind) -> Totals {
    let formation = kind.is_formation();
    let count = |s: Status| rows.iter().filter(|r| r.status == s).count();
    let ok: Vec<&Row> = rows.iter().filter(|r| r.status == Status::Ok).collect();
    let figures: Vec<&FormationSummary> = ok.iter().filter_map(|r| r.formation.as_ref()).collect();
    let circle = kind == Kind::Circle;
    let circles: Vec<&crate::formation::CircleSummary> = figures
        .iter()
        .filter(|_| circle)
        .filter_map(|f| f.circle.as_ref())
        .collect();
    Totals {
        runs: rows.len(),
        ok: ok.len(),
        failed: count(Status::Failed),
        interrupted: count(Status::Interrupted),
        formed: formation.then(|| figures.iter().filter(|f| f.formed).count()),
        deadlocks: formation.then(|| figures.iter().filter(|f| f.deadlock).count()),
        median_time_to_form_s: median(figures.iter().filter_map(|f| f.time_to_form_s).collect()),
        median_contacts: median(
            ok.iter()
                .filter_map(|r| r.contacts)
                .map(|c| c as f64)
                .collect(),
        ),
        median_mean_error_m: median(
            ok.iter()
                .filter_map(|r| r.rendezvous.as_ref()?.mean_error_m)
                .collect(),
        ),
        median_circle_radius_m: median(circles.iter().filter_map(|c| c.circle_radius_m).collect()),
        median_radius_ratio: median(circles.iter().filter_map(|c| c.radius_ratio).collect()),
        one_group: circle.then(|| circles.iter().filter(|c| c.groups == Some(1)).count()),
    }
}

/// The CSV's header.
pub fn csv_header(kind: Kind) -> Vec<&'static str> {
    let mut h = vec!["seed", "status", "exit", "wall_time_s", "sim_time_s"];
    if kind == Kind::Circle {
        h.extend([
            "formed",
            "time_to_form_s",
            "circle_radius_m",
            "radius_ratio",
            "radial_rms_ratio",
            "angular_cv",
            "groups",
            "width_ratio",
            "regular_width_ratio",
            "deadlock",
            "contacts",
            "activations",
        ]);
    } else if kind == Kind::Line {
        h.extend([
            "formed",
            "time_to_form_s",
            "straightness_m",
            "spacing_cv",
            "deadlock",
            "line_angle_deg",
            "contacts",
            "activations",
        ]);
    } else {
        h.extend([
            "mean_error_m",
            "max_robot_error_m",
            "disagreement_m",
            "min_separation_m",
            "contacts",
        ]);
    }
    h.extend(["run_dir", "error"]);
    h
}

/// `batch.csv`: a header, then one line per row; empty cells for what a run has not.
pub fn csv(rows: &[Row], kind: Kind) -> String {
    let mut out = csv_header(kind).join(",");
    out.push('\n');
    let num = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let int = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
    let flag = |v: Option<bool>| v.map_or(String::new(), |v| v.to_string());
    for r in rows {
        let mut cells = vec![
            r.seed.to_string(),
            r.status.name().to_string(),
            r.exit.clone().unwrap_or_default(),
            num(r.wall_time_s),
            num(r.sim_time_s),
        ];
        let f = r.formation.as_ref();
        let activations = int(f.map(|f| f.activations.iter().map(|a| a.count).sum()));
        if kind == Kind::Circle {
            let c = f.and_then(|f| f.circle.as_ref());
            cells.extend([
                flag(f.map(|f| f.formed)),
                num(f.and_then(|f| f.time_to_form_s)),
                num(c.and_then(|c| c.circle_radius_m)),
                num(c.and_then(|c| c.radius_ratio)),
                num(c.and_then(|c| c.radial_rms_ratio)),
                num(c.and_then(|c| c.angular_cv)),
                int(c.and_then(|c| c.groups).map(|g| g as u64)),
                num(c.and_then(|c| c.width_ratio)),
                num(c.and_then(|c| c.regular_width_ratio)),
                flag(f.map(|f| f.deadlock)),
                int(r.contacts),
                activations,
            ]);
        } else if kind == Kind::Line {
            let l = f.and_then(|f| f.line.as_ref());
            cells.extend([
                flag(f.map(|f| f.formed)),
                num(f.and_then(|f| f.time_to_form_s)),
                num(l.and_then(|l| l.straightness_m)),
                num(l.and_then(|l| l.spacing_cv)),
                flag(f.map(|f| f.deadlock)),
                num(l.and_then(|l| l.line_angle_deg)),
                int(r.contacts),
                activations,
            ]);
        } else {
            let z = r.rendezvous.as_ref();
            cells.extend([
                num(z.and_then(|z| z.mean_error_m)),
                num(z.and_then(|z| z.max_robot_error_m)),
                num(z.and_then(|z| z.disagreement_m)),
                num(z.and_then(|z| z.min_separation_m)),
                int(r.contacts),
            ]);
        }
        cells.extend([r.run_dir.clone(), r.error.clone().unwrap_or_default()]);
        let quoted: Vec<String> = cells.iter().map(|c| csv_cell(c)).collect();
        out.push_str(&quoted.join(","));
        out.push('\n');
    }
    out
}

/// A CSV cell (RFC 4180): quoted when it holds a comma, a quote or a line break.
fn csv_cell(c: &str) -> String {
    if c.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", c.replace('"', "\"\""))
    } else {
        c.to_string()
    }
}

fn or_dash(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}{unit}"))
}

/// The table printed at the end: a line per run, then the totals.
pub fn table(rows: &[Row], t: &Totals, kind: Kind) -> String {
    let header: Vec<&str> = if kind == Kind::Circle {
        vec![
            "SEED",
            "STATUS",
            "FORMED",
            "TIME TO FORM",
            "RADIUS",
            "RATIO",
            "RMS/R",
            "ANGLE CV",
            "GROUPS",
            "WIDTH RATIO",
            "DEADLOCK",
            "CONTACTS",
            "WALL",
        ]
    } else if kind == Kind::Line {
        vec![
            "SEED",
            "STATUS",
            "FORMED",
            "TIME TO FORM",
            "STRAIGHTNESS",
            "SPACING CV",
            "DEADLOCK",
            "CONTACTS",
            "WALL",
        ]
    } else {
        vec![
            "SEED", "STATUS", "ERROR", "WORST", "SPREAD", "CONTACTS", "WALL",
        ]
    };
    let yes_no = |v: Option<bool>| match v {
        Some(true) => "yes".to_string(),
        Some(false) => "no".to_string(),
        None => "-".to_string(),
    };
    let mut lines: Vec<Vec<String>> = vec![header.iter().map(|h| h.to_string()).collect()];
    for r in rows {
        let mut cells = vec![r.seed.to_string(), r.status.name().to_string()];
        let f = r.formation.as_ref();
        if kind == Kind::Circle {
            let c = f.and_then(|f| f.circle.as_ref());
            cells.extend([
                yes_no(f.map(|f| f.formed)),
                or_dash(f.and_then(|f| f.time_to_form_s), 1, " s"),
                or_dash(c.and_then(|c| c.circle_radius_m), 3, " m"),
                or_dash(c.and_then(|c| c.radius_ratio), 2, ""),
                or_dash(c.and_then(|c| c.radial_rms_ratio), 3, ""),
                or_dash(c.and_then(|c| c.angular_cv), 3, ""),
                c.and_then(|c| c.groups)
                    .map_or("-".into(), |g| g.to_string()),
                or_dash(c.and_then(|c| c.width_ratio), 3, ""),
                yes_no(f.map(|f| f.deadlock)),
            ]);
        } else if kind == Kind::Line {
            let l = f.and_then(|f| f.line.as_ref());
            cells.extend([
                yes_no(f.map(|f| f.formed)),
                or_dash(f.and_then(|f| f.time_to_form_s), 1, " s"),
                or_dash(l.and_then(|l| l.straightness_m), 4, " m"),
                or_dash(l.and_then(|l| l.spacing_cv), 3, ""),
                yes_no(f.map(|f| f.deadlock)),
            ]);
        } else {
            let z = r.rendezvous.as_ref();
            cells.extend([
                or_dash(z.and_then(|z| z.mean_error_m), 4, " m"),
                or_dash(z.and_then(|z| z.max_robot_error_m), 4, " m"),
                or_dash(z.and_then(|z| z.disagreement_m), 4, " m"),
            ]);
        }
        cells.push(r.contacts.map_or("-".into(), |c| c.to_string()));
        cells.push(or_dash(r.wall_time_s, 1, " s"));
        lines.push(cells);
    }
    let mut widths = vec![0; header.len()];
    for l in &lines {
        for (w, c) in widths.iter_mut().zip(l) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut out = String::new();
    for l in &lines {
        let cells: Vec<String> = l
            .iter()
            .zip(&widths)
            .map(|(c, &w)| format!("{c:<w$}"))
            .collect();
        out.push_str("  ");
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    for r in rows.iter().filter(|r| r.status == Status::Failed) {
        out.push_str(&format!(
            "  seed {} failed: {}\n",
            r.seed,
            r.error.as_deref().unwrap_or("-")
        ));
    }
    // Contacts are whole: a median is a half at most.
    let contacts = match t.median_contacts {
        Some(c) if c.fract() == 0.0 => format!("{c:.0}"),
        c => or_dash(c, 1, ""),
    };
    let mut last = if kind == Kind::Circle {
        format!(
            "  formed {}/{}, median time to form {}, median radius {} (ratio {}), one group {}/{}, deadlocks {}, median contacts {contacts}, failures {}",
            t.formed.unwrap_or(0),
            t.runs,
            or_dash(t.median_time_to_form_s, 1, " s"),
            or_dash(t.median_circle_radius_m, 3, " m"),
            or_dash(t.median_radius_ratio, 2, ""),
            t.one_group.unwrap_or(0),
            t.runs,
            t.deadlocks.unwrap_or(0),
            t.failed
        )
    } else if kind == Kind::Line {
        format!(
            "  formed {}/{}, median time to form {}, deadlocks {}, median contacts {contacts}, failures {}",
            t.formed.unwrap_or(0),
            t.runs,
            or_dash(t.median_time_to_form_s, 1, " s"),
            t.deadlocks.unwrap_or(0),
            t.failed
        )
    } else {
        format!(
            "  ok {}/{}, median team error {}, median contacts {contacts}, failures {}",
            t.ok,
            t.runs,
            or_dash(t.median_mean_error_m, 4, " m"),
            t.failed
        )
    };
    if t.interrupted > 0 {
        last.push_str(&format!(", interrupted {}", t.interrupted));
    }
    out.push_str(&last);
    out.push('\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formation::{Activations, CircleSummary, LineSummary};

    fn ended(exit: &str, success: bool, stopped: bool) -> Ended {
        Ended {
            exit: exit.into(),
            success,
            stopped,
            wall_time_s: 2.5,
        }
    }

    fn figures(formed: bool, time: Option<f64>, deadlock: bool) -> FormationSummary {
        FormationSummary {
            line: Some(LineSummary {
                straightness_m: Some(0.01),
                spacing_cv: Some(0.1),
                line_angle_deg: Some(30.0),
                straight_share: Some(0.9),
            }),
            circle: None,
            formed,
            time_to_form_s: time,
            deadlock,
            contacts: 2,
            activations: vec![
                Activations {
                    id: 1,
                    count: 4,
                    source: "status".into(),
                },
                Activations {
                    id: 2,
                    count: 5,
                    source: "status".into(),
                },
            ],
            sampled_to_s: Some(60.0),
            samples: 100,
            largest_sample_gap_s: 0.5,
            perception: None,
            shape_since_s: None,
        }
    }

    /// A circle run's figures: radius `r` of 0.7 asked, in `groups` groups.
    fn round(formed: bool, time: Option<f64>, r: f64, groups: usize) -> FormationSummary {
        let mut f = figures(formed, time, false);
        let points: Vec<nalgebra::Point2<f64>> = (0..6)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 6.0;
                nalgebra::Point2::new(r * a.cos(), r * a.sin())
            })
            .collect();
        let mut c = CircleSummary::of(&points, Some(0.7), Some(10.0));
        c.groups = Some(groups);
        f.line = None;
        f.circle = Some(c);
        f
    }

    fn view(formation: Option<FormationSummary>, contacts: u64) -> SummaryView {
        SummaryView {
            sim_time_s: 60.0,
            contacts,
            rendezvous: Rendezvous {
                mean_error_m: Some(0.02),
                ..Rendezvous::default()
            },
            formation,
            exits: vec![ExitView {
                process: "agent-2".into(),
                status: "exited 3".into(),
                success: false,
            }],
        }
    }

    fn row(seed: u64) -> Row {
        Row::pending(
            seed,
            format!("b/seed-{seed}"),
            format!("b/seed-{seed}.toml"),
        )
    }

    #[test]
    fn the_summary_a_run_writes_is_what_the_batch_reads() {
        let topo = swarm::topology::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../topologies/ideal-rendezvous.toml"),
        )
        .expect("the shipped topology loads");
        let world = crate::summary::WorldReport {
            sim_time_s: 3.0,
            steps: 6,
            contacts: 7,
            min_separation_m: Some(0.5),
            max_overlap_m: 0.0,
            missed_commands: 0,
            bad_commands: 0,
            terminated_early: false,
            restarts: 0,
            robots: Vec::new(),
            perception: None,
        };
        let mut s = crate::summary::build(
            &topo,
            &world,
            &Default::default(),
            1.0,
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        let json = serde_json::to_string(&s).unwrap();
        let v: SummaryView = serde_json::from_str(&json).expect("the batch reads a summary");
        assert_eq!((v.sim_time_s, v.contacts), (3.0, 7));
        assert_eq!(v.rendezvous.min_separation_m, Some(0.5));
        assert!(v.formation.is_none());
        s.formation = Some(figures(true, Some(3.0), false));
        let json = serde_json::to_string(&s).unwrap();
        let v: SummaryView = serde_json::from_str(&json).unwrap();
        assert_eq!(v.formation, s.formation);
    }

    #[test]
    fn a_run_is_ok_failed_or_interrupted_as_it_ended() {
        let mut r = row(1);
        r.finish(
            &ended("exited 0", true, false),
            Ok(view(None, 0)),
            "",
            false,
        );
        assert_eq!((r.status, r.error.as_deref()), (Status::Ok, None));
        assert_eq!(r.rendezvous.as_ref().unwrap().mean_error_m, Some(0.02));

        // Exit 1 with a summary: failed, saying which processes failed.
        let mut r = row(2);
        r.finish(
            &ended("exited 1", false, false),
            Ok(view(None, 0)),
            "",
            false,
        );
        assert_eq!(r.status, Status::Failed);
        assert_eq!(
            r.error.as_deref(),
            Some("processes that failed: agent-2 exited 3")
        );

        // No summary: the supervisor's own error line.
        let mut r = row(3);
        let stderr = "started 7 processes\nsupervisor: error: world exited 1 before the swarm started:\n  | boom\n";
        r.finish(
            &ended("exited 2", false, false),
            Err("no summary.json: No such file".into()),
            stderr,
            false,
        );
        assert_eq!(r.status, Status::Failed);
        assert_eq!(
            r.error.as_deref(),
            Some(
                "world exited 1 before the swarm started: / | boom; no summary.json: No such file"
            )
        );
        assert_eq!(r.sim_time_s, None);

        // Stopped by the batch: interrupted, its partial figures kept.
        let mut r = row(4);
        r.finish(
            &ended("exited 130", false, true),
            Ok(view(None, 1)),
            "interrupted: stopping the swarm\n",
            false,
        );
        assert_eq!((r.status, r.contacts), (Status::Interrupted, Some(1)));
        assert_eq!(
            r.error.as_deref(),
            Some("stopped by the batch's interruption (exited 130); processes that failed: agent-2 exited 3")
        );
        // Stopped as it started: the supervisor's error is told too.
        let mut r = row(7);
        r.finish(
            &ended("exited 2", false, true),
            Err("no summary".into()),
            "interrupted: stopping the swarm\nsupervisor: error: the world wrote no final report\n",
            false,
        );
        assert_eq!(
            r.error.as_deref(),
            Some("stopped by the batch's interruption (exited 2); the world wrote no final report; no summary")
        );
        // One that completed as the stop came is ok.
        let mut r = row(5);
        r.finish(&ended("exited 0", true, true), Ok(view(None, 1)), "", false);
        assert_eq!(r.status, Status::Ok);

        // A formation batch whose run wrote no formation figures failed.
        let mut r = row(6);
        r.finish(&ended("exited 0", true, false), Ok(view(None, 0)), "", true);
        assert_eq!(r.status, Status::Failed);
        assert_eq!(
            r.error.as_deref(),
            Some("the summary has no formation figures")
        );
    }

    #[test]
    fn totals_count_formed_runs_and_take_medians_over_the_ok_ones() {
        let done = |seed, f: FormationSummary, contacts| {
            let mut r = row(seed);
            r.finish(
                &ended("exited 0", true, false),
                Ok(view(Some(f), contacts)),
                "",
                true,
            );
            r
        };
        let mut failed = row(5);
        failed.finish(
            &ended("killed by SIGKILL", false, false),
            Err("no summary".into()),
            "",
            true,
        );
        let rows = vec![
            done(1, figures(true, Some(10.0), false), 1),
            done(2, figures(true, Some(30.0), false), 4),
            done(3, figures(false, None, true), 2),
            done(4, figures(true, Some(20.0), false), 9),
            failed,
            row(6),
        ];
        let t = totals(&rows, Kind::Line);
        assert_eq!(
            (t.runs, t.ok, t.failed, t.formed, t.deadlocks),
            (6, 4, 1, Some(3), Some(1))
        );
        assert_eq!(t.median_time_to_form_s, Some(20.0));
        assert_eq!(t.median_contacts, Some(3.0));
        let text = table(&rows, &t, Kind::Line);
        assert!(
            text.contains("formed 3/6, median time to form 20.0 s, deadlocks 1, median contacts 3, failures 1"),
            "{text}"
        );
        assert!(text.contains("seed 5 failed: no summary"), "{text}");
    }

    #[test]
    fn medians_of_odd_even_and_no_values() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![f64::NAN, 1.0]), Some(1.0));
    }

    #[test]
    fn csv_has_a_column_per_figure_and_quotes_what_needs_it() {
        let mut ok = row(1);
        ok.finish(
            &ended("exited 0", true, false),
            Ok(view(Some(figures(true, Some(12.5), false)), 2)),
            "",
            true,
        );
        let mut bad = row(2);
        bad.finish(
            &ended("exited 2", false, false),
            Err("reading \"summary.json\", twice\nand more".into()),
            "",
            true,
        );
        let text = csv(&[ok, bad, row(3)], Kind::Line);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "seed,status,exit,wall_time_s,sim_time_s,formed,time_to_form_s,straightness_m,spacing_cv,deadlock,line_angle_deg,contacts,activations,run_dir,error"
        );
        assert_eq!(
            lines[1],
            "1,ok,exited 0,2.5,60,true,12.5,0.01,0.1,false,30,2,9,b/seed-1,"
        );
        assert_eq!(
            lines[2],
            "2,failed,exited 2,2.5,,,,,,,,,,b/seed-2,\"reading \"\"summary.json\"\", twice"
        );
        assert_eq!(lines[3], "and more\"");
        assert_eq!(lines[4], "3,pending,,,,,,,,,,,,b/seed-3,");
        let header = csv_header(Kind::Rendezvous);
        assert!(header.contains(&"mean_error_m") && !header.contains(&"formed"));
    }

    #[test]
    fn a_circle_batch_has_the_circles_columns_and_totals() {
        let done = |seed, f: FormationSummary| {
            let mut r = row(seed);
            r.finish(
                &ended("exited 0", true, false),
                Ok(view(Some(f), 0)),
                "",
                true,
            );
            r
        };
        let rows = vec![
            done(1, round(true, Some(40.0), 0.56, 1)),
            done(2, round(false, None, 0.63, 2)),
            done(3, round(true, Some(60.0), 0.49, 1)),
        ];
        let t = totals(&rows, Kind::Circle);
        assert_eq!((t.formed, t.one_group), (Some(2), Some(2)));
        assert!((t.median_circle_radius_m.unwrap() - 0.56).abs() < 1e-12);
        assert!((t.median_radius_ratio.unwrap() - 0.8).abs() < 1e-12);
        let text = table(&rows, &t, Kind::Circle);
        assert!(
            text.contains("RADIUS") && !text.contains("STRAIGHTNESS"),
            "{text}"
        );
        assert!(
            text.contains("formed 2/3, median time to form 50.0 s, median radius 0.560 m (ratio 0.80), one group 2/3, deadlocks 0"),
            "{text}"
        );
        let csv = csv(&rows, Kind::Circle);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "seed,status,exit,wall_time_s,sim_time_s,formed,time_to_form_s,circle_radius_m,radius_ratio,radial_rms_ratio,angular_cv,groups,width_ratio,regular_width_ratio,deadlock,contacts,activations,run_dir,error"
        );
        let cells: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(cells[5..7], ["false", ""]);
        assert!(
            (cells[7].parse::<f64>().unwrap() - 0.63).abs() < 1e-12,
            "{}",
            lines[2]
        );
        assert!(
            (cells[8].parse::<f64>().unwrap() - 0.9).abs() < 1e-12,
            "{}",
            lines[2]
        );
        assert_eq!(cells[11], "2");
        // A line batch's totals carry no circle figures.
        let json = serde_json::to_value(totals(&rows, Kind::Line)).unwrap();
        assert!(json.get("one_group").is_none() && json.get("median_circle_radius_m").is_none());
        assert_eq!(Kind::of(swarm::topology::Law::CircleMerge), Kind::Circle);
        assert_eq!(Kind::of(swarm::topology::Law::LineModified), Kind::Line);
        assert!(!Kind::of(swarm::topology::Law::Principal).is_formation());
    }
}
