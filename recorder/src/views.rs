//! The Foxglove views the recorder writes beside the raw channels, so that a person
//! opening the recording in Foxglove sees the robots move: the fixed scene (field,
//! regions, optimum, the camera's view) once per segment, then per world state the
//! robots, their true poses and the run's figures, and each valid estimate.
//!
//! A lockstep run can publish thousands of states per simulated second: the views
//! of a state are written at most [`VIEWS_PER_SIM_S`] times per simulated second
//! (and for the last state), and each robot's estimate as often: that is what a
//! person can see; the raw channels keep every message. Views are stamped with simulated time; their log time is the
//! recorder's, as the raw messages'.

use crate::foxglove::{self, Schema, Views};
use crate::segment::Segment;
use crate::RecordError;
use serde::Serialize;
use std::collections::HashMap;
use swarm::msg::{EventHeader, PoseMsg, RobotTruth, WorldStateHeader};
use swarm::topology::Topology;

/// How many states per simulated second get their views written.
pub const VIEWS_PER_SIM_S: f64 = 10.0;

/// What the views of a segment need to remember.
pub struct ViewWriter {
    views: Views,
    robots: Vec<u32>,
    fixed_written: bool,
    /// Simulated time of the last state whose views were written.
    last_state_ns: Option<u64>,
    /// Simulated time of each robot's last estimate written.
    last_pose_ns: HashMap<u32, u64>,
    /// Each view topic's own counter (the MCAP sequence).
    counts: HashMap<String, u32>,
}

/// Whether a view at `t` is due after one at `last`: a view period later, or back in
/// time (a restarted process announces an earlier step).
fn due(last: Option<u64>, t: u64) -> bool {
    let gap_ns = (1e9 / VIEWS_PER_SIM_S) as u64;
    last.is_none_or(|last| t < last || t - last >= gap_ns)
}

impl ViewWriter {
    pub fn new(topology: &Topology) -> ViewWriter {
        ViewWriter {
            views: Views::new(topology),
            robots: topology.robots.iter().map(|r| r.id).collect(),
            fixed_written: false,
            last_state_ns: None,
            last_pose_ns: HashMap::new(),
            counts: HashMap::new(),
        }
    }

    fn put<M: Serialize>(
        &mut self,
        seg: &mut Segment,
        schema: &Schema,
        topic: &str,
        now_ns: u64,
        sim_ns: u64,
        msg: &M,
    ) -> Result<(), RecordError> {
        let id = schema.channel(seg, topic)?;
        let count = self.counts.entry(topic.to_string()).or_insert(0);
        *count += 1;
        // Plain data into a Vec: nothing to fail but a non-finite number, which
        // the views leave out before they get here.
        let data = serde_json::to_vec(msg).unwrap_or_default();
        seg.write(id, *count, now_ns, sim_ns, &data)
    }

    /// The views of a world state, if one is due.
    pub fn state(
        &mut self,
        seg: &mut Segment,
        now_ns: u64,
        h: &WorldStateHeader,
        robots: &[RobotTruth],
    ) -> Result<(), RecordError> {
        let t = h.header.sim_time_ns;
        if !self.fixed_written {
            let fixed = self.views.fixed_scene(t);
            self.put(
                seg,
                &foxglove::SCENE_UPDATE,
                foxglove::TOPIC_SCENE_FIXED,
                now_ns,
                t,
                &fixed,
            )?;
            self.fixed_written = true;
        }
        if h.last == 0 && !due(self.last_state_ns, t) {
            return Ok(());
        }
        self.last_state_ns = Some(t);
        let scene = self.views.robots_scene(h, robots);
        self.put(
            seg,
            &foxglove::SCENE_UPDATE,
            foxglove::TOPIC_SCENE_ROBOTS,
            now_ns,
            t,
            &scene,
        )?;
        let figures = self.views.figures(h, robots);
        self.put(
            seg,
            &foxglove::FIGURES,
            foxglove::TOPIC_FIGURES,
            now_ns,
            t,
            &figures,
        )?;
        for r in robots {
            if !self.robots.contains(&r.id) {
                continue;
            }
            if let Some(p) = foxglove::truth(t, r) {
                let topic = foxglove::truth_topic(r.id);
                self.put(seg, &foxglove::POSES_IN_FRAME, &topic, now_ns, t, &p)?;
            }
        }
        Ok(())
    }

    /// A lifecycle event of a process, as `foxglove.Log`.
    pub fn event(
        &mut self,
        seg: &mut Segment,
        now_ns: u64,
        h: &EventHeader,
        text: &[u8],
    ) -> Result<(), RecordError> {
        let level = match h.level {
            3 => foxglove::Level::Warning,
            4 => foxglove::Level::Error,
            _ => foxglove::Level::Info,
        };
        let name = swarm::process::Process::from_wire(h.process_kind, h.process_id)
            .map_or_else(|| "supervisor".to_string(), |p| p.to_string());
        let t = h.header.sim_time_ns;
        let log = foxglove::log(t, level, &name, &String::from_utf8_lossy(text));
        self.put(seg, &foxglove::LOG, foxglove::TOPIC_LOG, now_ns, t, &log)
    }

    /// The view of an agent's estimate (none before its first fix).
    pub fn pose(&mut self, seg: &mut Segment, now_ns: u64, p: &PoseMsg) -> Result<(), RecordError> {
        let (id, t) = (p.header.sender, p.header.sim_time_ns);
        if !self.robots.contains(&id) || !due(self.last_pose_ns.get(&id).copied(), t) {
            return Ok(());
        }
        match foxglove::estimate(p) {
            Some(v) => {
                self.last_pose_ns.insert(id, t);
                let topic = foxglove::estimate_topic(id);
                self.put(seg, &foxglove::POSES_IN_FRAME, &topic, now_ns, t, &v)
            }
            None => Ok(()),
        }
    }
}
