//! A recording opened for its users (info, replay, check, plot): a run directory's
//! segments in order, or one segment file; the topology it was made under, from the
//! attachment and the run's overrides; the run's states and estimates for the
//! pictures.

use crate::encode::{decode, decode_slice};
use crate::plot::RunData;
use crate::read::{read_run, read_segment, SegmentRead};
use crate::RecordError;
use std::path::{Path, PathBuf};
use swarm::msg::{PoseMsg, RobotTruth, WorldStateHeader};
use swarm::run::{RunSpec, TOPOLOGY_FILE};
use swarm::topology::Topology;

/// A recording: its segments, in order.
#[derive(Debug, Clone)]
pub struct Recording {
    /// What was opened: a run directory or a segment.
    pub path: PathBuf,
    pub segments: Vec<SegmentRead>,
}

impl Recording {
    /// The run directory's segments, or the one segment `path` names.
    pub fn open(path: &Path) -> Result<Recording, RecordError> {
        let segments = if path.is_dir() {
            read_run(path)?
        } else {
            vec![read_segment(path)?]
        };
        Ok(Recording {
            path: path.to_path_buf(),
            segments,
        })
    }

    /// The run's identity, from the first segment's `run` metadata.
    pub fn spec(&self) -> Option<RunSpec> {
        let json = self.segments.first()?.metadata.get("run")?.get("json")?;
        serde_json::from_str(json).ok()
    }

    /// The topology file as it was, attached to the first segment.
    pub fn topology_text(&self) -> Option<String> {
        let (_, bytes) = self
            .segments
            .first()?
            .attachments
            .iter()
            .find(|(name, _)| name == TOPOLOGY_FILE)?;
        String::from_utf8(bytes.clone()).ok()
    }

    /// The topology the run was made under: the attached file with the command
    /// line's overrides applied.
    pub fn topology(&self) -> Result<Topology, RecordError> {
        let first = self
            .segments
            .first()
            .ok_or_else(|| RecordError::NoRecording(self.path.clone()))?;
        let (_, bytes) = first
            .attachments
            .iter()
            .find(|(name, _)| name == TOPOLOGY_FILE)
            .ok_or_else(|| RecordError::NoTopology(first.path.clone()))?;
        let name = format!("{} ({TOPOLOGY_FILE})", first.path.display());
        let text = std::str::from_utf8(bytes)
            .map_err(|e| RecordError::Topology(name.clone(), e.to_string()))?;
        let mut topo = swarm::topology::load_str(text, &name)
            .map_err(|e| RecordError::Topology(name.clone(), e.to_string()))?;
        if let Some(spec) = self.spec() {
            spec.overrides.apply(&mut topo);
        }
        Ok(topo)
    }

    /// Every message of every segment, in order.
    pub fn messages(&self) -> impl Iterator<Item = &crate::read::Recorded> {
        self.segments.iter().flat_map(|s| s.messages.iter())
    }

    /// The true states and the valid estimates, for the pictures.
    pub fn run_data(&self, topology: Topology) -> Result<RunData, RecordError> {
        let mut truth = Vec::new();
        let mut estimates = std::collections::BTreeMap::new();
        for m in self.messages() {
            if m.topic == swarm::channels::WORLD_STATE.name() {
                let s = decode_slice::<RobotTruth, WorldStateHeader>(m)?;
                truth.push((s.header.header.sim_time_s(), s.records));
            } else if let Some(id) = pose_of(&m.topic) {
                let p = decode::<PoseMsg>(m)?;
                if p.valid == 1 {
                    estimates
                        .entry(id)
                        .or_insert_with(Vec::new)
                        .push((p.header.sim_time_s(), p));
                }
            }
        }
        Ok(RunData {
            topology,
            truth,
            estimates,
        })
    }
}

/// The robot whose estimates `topic` carries (`robot/3/pose`).
fn pose_of(topic: &str) -> Option<u32> {
    topic
        .strip_prefix("robot/")?
        .strip_suffix("/pose")?
        .parse()
        .ok()
}
