//! The run's summary: what the world and the camera reported at the end, against
//! the team optimum, always in metres whatever the topology file's units.

use nalgebra::Point2;
use serde::Serialize;
use swarm::geometry::team_optimum;
pub use swarm::report::{CameraReport, FinalPose, WorldReport};
use swarm::topology::Topology;

/// How one process ended (its last life).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ExitStatus {
    pub process: String,
    /// `exited 0`, `exited 3`, `killed by SIGKILL`, ...
    pub status: String,
    pub success: bool,
    /// How many times it was restarted.
    pub restarts: u32,
    /// `exited`, `stopped` (by hand), `given-up`, ...
    pub state: String,
}

impl ExitStatus {
    /// How `process` ended the run: its last exit (reason, success), or still alive
    /// (`live`: one started by hand, which the supervisor does not kill), or never
    /// started. Only a process that ended well is a success.
    pub fn of(
        process: &str,
        live: bool,
        last_exit: Option<(&str, bool)>,
        restarts: u32,
        state: String,
    ) -> ExitStatus {
        let (status, success) = match (live, last_exit) {
            (true, _) => ("still running (started by hand)".to_string(), false),
            (false, Some((reason, success))) => (reason.to_string(), success),
            (false, None) => ("never started".to_string(), false),
        };
        ExitStatus {
            process: process.to_string(),
            status,
            success,
            restarts,
            state,
        }
    }
}

/// One death that was followed by a restart.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RestartRecord {
    pub process: String,
    /// Wall-clock seconds since the run started.
    pub died_at_s: f64,
    /// The swarm's simulated time then.
    pub sim_time_s: f64,
    /// `killed by SIGKILL`, `exited 101`, ...
    pub reason: String,
    /// `policy` (its restart policy), or `hand` (`supervisor restart`, or a process
    /// started in a terminal that took its place).
    pub by: String,
    pub old_pid: u32,
    pub new_pid: Option<u32>,
    /// The back-off waited before starting the replacement.
    pub delay_s: f64,
    /// From the death to the replacement's first message on its main channel (an
    /// agent's pose, the world's state, the camera's frame); `null` if it never spoke.
    pub death_to_first_message_s: Option<f64>,
    #[serde(skip)]
    pub died_mono_ns: u64,
}

/// One command of the driver's or the supervisor's (`supervisor drive`) in the
/// summary's `timeline`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriverEntry {
    /// `driver` (the `[[driver]]` schedule) or `supervisor` (`supervisor drive`).
    pub source: String,
    /// Its number within its source.
    pub number: u32,
    /// What it asks, in words (`circle (circle-modified, r = 0.711 m) at 120 s`).
    pub command: String,
    /// The simulated time it was given for (`null`: at once).
    pub at_s: Option<f64>,
    /// The simulated time of the newest state when it was issued.
    pub issued_s: f64,
    /// The first state the supervisor read at or after its due time: when it took
    /// effect as far as the supervisor's samples tell (`null`: the run ended first).
    pub took_effect_s: Option<f64>,
    /// The formation law (and circle radius) it asks for, for the figures: `None`
    /// for a hold or a rendezvous.
    #[serde(skip)]
    pub shape: Option<(swarm::topology::Law, Option<f64>)>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub name: String,
    pub mode: swarm::topology::Mode,
    pub seed: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub robots: usize,
    pub optimum: [f64; 2],
    /// Directed unbalanced graphs only: the optimum of the consensus-weighted sum.
    pub weighted_optimum: Option<[f64; 2]>,
    pub final_mean: [f64; 2],
    pub mean_error_m: f64,
    pub max_robot_error_m: f64,
    pub disagreement_m: f64,
    /// `null` with fewer than two robots.
    pub min_separation_m: Option<f64>,
    pub max_overlap_m: f64,
    pub contacts: u64,
    pub missed_commands: u64,
    pub bad_commands: u64,
    pub camera_frames: u64,
    pub detections: u64,
    pub dropouts: u64,
    pub final_poses: Vec<FinalPose>,
    pub exits: Vec<ExitStatus>,
    /// Every death that was followed by a restart, in order.
    pub restarts: Vec<RestartRecord>,
    /// Processes restarted too often, left down.
    pub given_up: Vec<String>,
    /// What the recorder wrote; `null` in a run without one (`--no-record`).
    pub recording: Option<Recording>,
    /// The pictures drawn from the recording at the end (`--no-plot`: none).
    pub pictures: Vec<String>,
    /// The driver's commands and `supervisor drive`'s, in the order they were
    /// issued (the start's hold and run left out).
    pub timeline: Vec<DriverEntry>,
    /// Formation laws only: the line's or the circle's figures of merit
    /// (`crate::formation`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub formation: Option<crate::formation::FormationSummary>,
}

/// The recording of a run, over all its segments.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Recording {
    /// The segments, in order: `recording.mcap`, then one per restart of the recorder.
    pub files: Vec<String>,
    pub bytes: u64,
    pub messages: u64,
    /// Messages known missed: gaps in the publishers' counters.
    pub lost: u64,
    /// Every segment has its footer (none was cut short by a killed recorder).
    pub complete: bool,
    /// Why the recording stopped early, per segment (a full disk), or why there is
    /// none.
    pub errors: Vec<String>,
    pub channels: std::collections::BTreeMap<String, swarm::report::ChannelTally>,
}

impl Recording {
    /// Sums the recorder's report.
    pub fn of(report: &swarm::report::RecordingReport) -> Recording {
        let mut r = Recording {
            complete: !report.segments.is_empty(),
            ..Recording::default()
        };
        for s in &report.segments {
            r.files.push(s.file.clone());
            r.bytes += s.bytes;
            r.messages += s.messages;
            r.lost += s.lost;
            r.complete &= s.complete;
            if let Some(e) = &s.error {
                r.errors.push(format!("{}: {e}", s.file));
            }
            for (c, t) in &s.channels {
                let sum = r.channels.entry(c.clone()).or_default();
                sum.messages += t.messages;
                sum.lost += t.lost;
            }
        }
        r
    }

    /// A run whose recorder left no report.
    pub fn missing(why: String) -> Recording {
        Recording {
            errors: vec![why],
            ..Recording::default()
        }
    }
}

/// The optimum of the team: `argmin_x sum_i dist(x, X_i)^2`.
pub fn optimum(topo: &Topology) -> Point2<f64> {
    let regions: Vec<_> = topo.robots.iter().map(|r| r.region.clone()).collect();
    team_optimum(&regions, None)
}

/// For a directed, unbalanced graph: the optimum of the sum weighted by the left
/// Perron eigenvector of the graph's Laplacian, which linear consensus would reach.
/// `None` when the graph is balanced (the weights are then equal) or has no spanning tree.
pub fn weighted_optimum(topo: &Topology) -> Option<Point2<f64>> {
    let ids: Vec<u32> = topo.robots.iter().map(|r| r.id).collect();
    if topo.graph.unbalanced(&ids).is_empty() {
        return None;
    }
    let weights = topo.graph.consensus_weights(&ids)?;
    let regions: Vec<_> = topo.robots.iter().map(|r| r.region.clone()).collect();
    Some(team_optimum(&regions, Some(&weights)))
}

/// The figures of merit of a set of final positions against `optimum`:
/// (mean, mean error, largest robot error, largest pairwise distance).
pub fn merit(optimum: Point2<f64>, poses: &[FinalPose]) -> (Point2<f64>, f64, f64, f64) {
    if poses.is_empty() {
        return (optimum, f64::NAN, f64::NAN, 0.0);
    }
    let pts: Vec<Point2<f64>> = poses.iter().map(|p| Point2::new(p.x_m, p.y_m)).collect();
    let n = pts.len() as f64;
    let mean = Point2::from(pts.iter().map(|p| p.coords).sum::<nalgebra::Vector2<f64>>() / n);
    let mean_error = (mean - optimum).norm();
    let max_error = pts.iter().map(|p| (p - optimum).norm()).fold(0.0, f64::max);
    let mut disagreement: f64 = 0.0;
    for (i, a) in pts.iter().enumerate() {
        for b in &pts[i + 1..] {
            disagreement = disagreement.max((a - b).norm());
        }
    }
    (mean, mean_error, max_error, disagreement)
}

/// Assembles the summary.
pub fn build(
    topo: &Topology,
    world: &WorldReport,
    camera: &CameraReport,
    wall_time_s: f64,
    exits: Vec<ExitStatus>,
    restarts: Vec<RestartRecord>,
    given_up: Vec<String>,
) -> Summary {
    let opt = optimum(topo);
    let (mean, mean_error, max_error, disagreement) = merit(opt, &world.robots);
    Summary {
        name: topo.name.clone(),
        mode: topo.timing.mode,
        seed: topo.seed,
        sim_time_s: world.sim_time_s,
        wall_time_s,
        robots: topo.robots.len(),
        optimum: [opt.x, opt.y],
        weighted_optimum: weighted_optimum(topo).map(|p| [p.x, p.y]),
        final_mean: [mean.x, mean.y],
        mean_error_m: mean_error,
        max_robot_error_m: max_error,
        disagreement_m: disagreement,
        min_separation_m: world.min_separation_m,
        max_overlap_m: world.max_overlap_m,
        contacts: world.contacts,
        missed_commands: world.missed_commands,
        bad_commands: world.bad_commands,
        camera_frames: camera.frames,
        detections: camera.detections,
        dropouts: camera.dropouts,
        final_poses: world.robots.clone(),
        exits,
        restarts,
        given_up,
        recording: None,
        pictures: Vec::new(),
        timeline: Vec::new(),
        formation: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_process_ends_the_run_with_its_last_exit_and_one_left_alive_or_never_started_failed() {
        let of = |live, exit| ExitStatus::of("agent-1", live, exit, 2, "exited".into());
        let e = of(false, Some(("exited 0", true)));
        assert_eq!(
            (e.status.as_str(), e.success, e.restarts),
            ("exited 0", true, 2)
        );
        let e = of(true, Some(("exited 0", true)));
        assert_eq!(
            (e.status.as_str(), e.success),
            ("still running (started by hand)", false)
        );
        let e = of(false, None);
        assert_eq!((e.status.as_str(), e.success), ("never started", false));
    }

    fn pose(id: u32, x: f64, y: f64) -> FinalPose {
        FinalPose {
            id,
            x_m: x,
            y_m: y,
            heading_rad: 0.0,
        }
    }

    #[test]
    fn merit_of_a_square_around_the_optimum() {
        let poses = [
            pose(1, 1.0, 1.0),
            pose(2, -1.0, 1.0),
            pose(3, -1.0, -1.0),
            pose(4, 1.0, -1.0),
        ];
        let (mean, mean_err, max_err, dis) = merit(Point2::new(0.0, 0.0), &poses);
        assert!(mean.coords.norm() < 1e-15);
        assert!(mean_err < 1e-15);
        assert!((max_err - 2f64.sqrt()).abs() < 1e-15);
        assert!((dis - 8f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn merit_of_an_offset_team() {
        let poses = [pose(1, 3.0, 4.0), pose(2, 3.0, 4.0)];
        let (_, mean_err, max_err, dis) = merit(Point2::new(0.0, 0.0), &poses);
        assert_eq!((mean_err, max_err, dis), (5.0, 5.0, 0.0));
    }
}
