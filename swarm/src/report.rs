//! The files a run leaves, and how they are written.
//!
//! The world and the camera each write a final report into the run directory
//! (`world.json`, `camera.json`); the supervisor reads them for the summary. Each is
//! one type here, written and read by both sides, so that what one writes the other
//! can read (a closest approach with a single robot is `null`, not a number).
//!
//! Every file of a run is written by [`write_json`]: to a temporary name beside it,
//! then renamed over the target, so that a reader (or a crash, or a full disk) finds
//! the old file or the new one, never half of one. Every error names the file.

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// `world.json`: the world's final truth. Contacts, missed and bad commands are
/// totals over the whole run, every restart of the world included (each resumed
/// world takes them up from the state it resumes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldReport {
    pub sim_time_s: f64,
    /// The last step published.
    #[serde(default)]
    pub steps: u64,
    pub contacts: u64,
    /// The closest two bodies came, surface to surface; `None` with fewer than two
    /// robots (or before the first substep).
    pub min_separation_m: Option<f64>,
    pub max_overlap_m: f64,
    pub missed_commands: u64,
    pub bad_commands: u64,
    /// The world stopped before the run's end (a termination signal).
    #[serde(default)]
    pub terminated_early: bool,
    /// How many times the world was restarted.
    #[serde(default)]
    pub restarts: u32,
    pub robots: Vec<FinalPose>,
    /// Formation laws: how well the agents made out each other (`robot/{id}/perceived`
    /// against the truth), over the run and per robot; absent without `[sensing]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionReport>,
}

/// The perception figures of `world.json`: the swarm's, then each robot's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PerceptionReport {
    pub overall: PerceptionFigures,
    pub robots: Vec<RobotPerception>,
}

/// One robot's perception figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotPerception {
    pub id: u32,
    #[serde(flatten)]
    pub figures: PerceptionFigures,
}

/// Perception totals ([`crate::msg::PerceptionTotals`]) and what follows from them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PerceptionFigures {
    #[serde(flatten)]
    pub totals: crate::msg::PerceptionTotals,
    /// Mean and root mean square of the matched sightings' errors (none matched: none).
    pub mean_error_m: Option<f64>,
    pub rms_error_m: Option<f64>,
}

impl PerceptionFigures {
    /// The figures of these totals.
    pub fn of(totals: &crate::msg::PerceptionTotals) -> PerceptionFigures {
        let n = totals.matched as f64;
        PerceptionFigures {
            totals: *totals,
            mean_error_m: (totals.matched > 0).then(|| totals.error_sum_m / n),
            rms_error_m: (totals.matched > 0).then(|| (totals.error_sq_sum_m2 / n).sqrt()),
        }
    }
}

impl PerceptionReport {
    /// The report of every robot's totals in a world state's records.
    pub fn of(robots: &[crate::msg::RobotTruth]) -> PerceptionReport {
        let overall = robots
            .iter()
            .fold(crate::msg::PerceptionTotals::default(), |a, r| {
                a.merged(&r.perception)
            });
        PerceptionReport {
            overall: PerceptionFigures::of(&overall),
            robots: robots
                .iter()
                .map(|r| RobotPerception {
                    id: r.id,
                    figures: PerceptionFigures::of(&r.perception),
                })
                .collect(),
        }
    }
}

/// `recording.json`: what the recorder has written so far, segment by segment. Each
/// life of the recorder rewrites it whenever it closes a chunk, so that a killed one
/// leaves the figures of what it flushed; the next life takes the earlier segments up
/// and adds its own.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RecordingReport {
    pub segments: Vec<SegmentReport>,
}

/// One segment of the recording (one life of the recorder).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentReport {
    /// File name in the run directory: `recording.mcap`, `recording.2.mcap`, ...
    pub file: String,
    /// Bytes on disk when this was written.
    pub bytes: u64,
    pub messages: u64,
    /// Messages the recorder knows it did not get: gaps in a publisher's counter
    /// after its first message this segment saw.
    pub lost: u64,
    /// The segment was finished (footer written); false while it is written, and
    /// for ever if the recorder died.
    pub complete: bool,
    /// Per channel: messages and losses.
    pub channels: std::collections::BTreeMap<String, ChannelTally>,
    /// Why the recorder stopped writing, if it did before the run's end (a full disk).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A channel's messages in a segment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ChannelTally {
    pub messages: u64,
    pub lost: u64,
}

/// Name of the recorder's report in a run directory.
pub const RECORDING_FILE: &str = "recording.json";

/// Space the recorder holds in the run directory while it writes: a full disk stops
/// the recording, and the recorder gives this back so that its report saying why,
/// the footer and the supervisor's summary can still be written. Gone once the
/// recorder has ended (the supervisor removes what a killed recorder left).
pub const RESERVE_FILE: &str = "recording.reserve";

/// One robot's final true pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FinalPose {
    pub id: u32,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

impl FinalPose {
    /// The pose in a world state's record.
    pub fn of(r: &crate::msg::RobotTruth) -> FinalPose {
        FinalPose {
            id: r.id,
            x_m: r.x_m,
            y_m: r.y_m,
            heading_rad: r.heading_rad,
        }
    }
}

impl WorldReport {
    /// The report a published world state amounts to (what the supervisor falls back
    /// on when the world could not write its own).
    pub fn from_state(s: &crate::resume::WorldResume) -> WorldReport {
        WorldReport {
            sim_time_s: s.header.header.sim_time_s(),
            steps: s.header.header.seq,
            contacts: s.header.contacts,
            min_separation_m: separation(s.header.min_separation_m),
            max_overlap_m: s.header.max_overlap_m,
            missed_commands: s.header.missed_commands,
            bad_commands: s.header.bad_commands,
            terminated_early: false,
            restarts: s.header.restarts,
            robots: s.robots.iter().map(FinalPose::of).collect(),
            // The state does not say whether the run senses: figures once any scan came.
            perception: s
                .robots
                .iter()
                .any(|r| r.perception.scans > 0)
                .then(|| PerceptionReport::of(&s.robots)),
        }
    }
}

/// A closest approach as reported: none while it is not finite (no pair of robots).
pub fn separation(m: f64) -> Option<f64> {
    m.is_finite().then_some(m)
}

/// `camera.json`: the camera's totals over the run (frames, detections and
/// dropouts over every restart; out-of-view and lights-off counts since this camera
/// started, which the frame header does not carry).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraReport {
    pub frames: u64,
    pub detections: u64,
    pub dropouts: u64,
    #[serde(default)]
    pub out_of_view: u64,
    #[serde(default)]
    pub lights_off_frames: u64,
    #[serde(default)]
    pub restarts: u32,
}

impl CameraReport {
    /// The totals a published frame header carries (what the supervisor falls back
    /// on when the camera could not write its own report).
    pub fn from_frame(h: &crate::msg::FrameHeader) -> CameraReport {
        CameraReport {
            frames: h.total_frames,
            detections: h.total_detections,
            dropouts: h.total_dropouts,
            ..CameraReport::default()
        }
    }
}

/// The name of the world's report in a run directory.
pub const WORLD_FILE: &str = "world.json";
/// The name of the camera's report in a run directory.
pub const CAMERA_FILE: &str = "camera.json";

/// Writes `value` to `path` as pretty JSON (with a final newline), atomically.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> io::Result<()> {
    let mut text = serde_json::to_vec_pretty(value)
        .map_err(|e| io::Error::other(format!("{}: {e}", path.display())))?;
    text.push(b'\n');
    write_atomic(path, &text)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory,
/// then a rename over `path`. On failure the temporary file is removed (a full disk
/// gets its space back) and `path` is as it was. The error names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temporary(path);
    let named = |e: io::Error| io::Error::new(e.kind(), format!("writing {}: {e}", path.display()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        // Written and closed before the rename: a short write surfaces here.
        f.flush()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(named)
}

/// `.name.tmp-PID` beside `path`: hidden, and one per writer.
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Reads a JSON file written by [`write_json`]; errors name the file.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> io::Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| io::Error::new(e.kind(), format!("reading {}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("parsing {}: {e}", path.display()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perception_figures_sum_the_robots_and_read_back() {
        use crate::msg::{PerceptionTotals, RobotTruth};
        let t = |id, matched, sum, sq, max| RobotTruth {
            id,
            perception: PerceptionTotals {
                scans: 2,
                sightings: matched + 1,
                matched,
                missed: 1,
                ghosts: 1,
                error_sum_m: sum,
                error_sq_sum_m2: sq,
                error_max_m: max,
            },
            ..Default::default()
        };
        let p = PerceptionReport::of(&[t(1, 2, 0.2, 0.02, 0.1), t(2, 0, 0.0, 0.0, 0.0)]);
        let o = p.overall;
        assert_eq!(
            (o.totals.scans, o.totals.matched, o.totals.ghosts),
            (4, 2, 2)
        );
        assert_eq!(o.mean_error_m, Some(0.1));
        assert!((o.rms_error_m.unwrap() - 0.1).abs() < 1e-15);
        assert_eq!(p.robots[1].figures.mean_error_m, None);
        let text = serde_json::to_string(&p).unwrap();
        assert!(text.contains("\"ghosts\":1"), "{text}");
        assert_eq!(serde_json::from_str::<PerceptionReport>(&text).unwrap(), p);
    }

    fn dir(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("swarm-report-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_world_report_with_one_robot_reads_back_as_written() {
        let d = dir("one");
        let r = WorldReport {
            sim_time_s: 1.5,
            steps: 100,
            contacts: 0,
            min_separation_m: separation(f64::INFINITY),
            max_overlap_m: 0.0,
            missed_commands: 0,
            bad_commands: 0,
            terminated_early: false,
            restarts: 0,
            robots: vec![FinalPose {
                id: 1,
                x_m: 1.0,
                y_m: 2.0,
                heading_rad: 0.5,
            }],
            perception: None,
        };
        let path = d.join(WORLD_FILE);
        write_json(&path, &r).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"min_separation_m\": null"), "{text}");
        assert_eq!(read_json::<WorldReport>(&path).unwrap(), r);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary_and_names_the_file() {
        let d = dir("fail");
        let path = d.join("summary.json");
        write_json(&path, &[1, 2, 3]).unwrap();
        // A directory where the temporary file would go: creating it fails.
        std::fs::create_dir(temporary(&path)).unwrap();
        let e = write_json(&path, &[4]).unwrap_err();
        assert!(e.to_string().contains(&path.display().to_string()), "{e}");
        assert_eq!(read_json::<Vec<i32>>(&path).unwrap(), [1, 2, 3]);
        std::fs::remove_dir(temporary(&path)).unwrap();
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(left.len(), 1, "only the file itself: {left:?}");
        let e = read_json::<Vec<i32>>(&d.join("absent.json")).unwrap_err();
        assert!(e.to_string().contains("absent.json"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
