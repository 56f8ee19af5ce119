//! Camera frames held until the agent's clock reaches their delivery time.
//!
//! The camera publishes a frame as soon as it is exposed, stamped with the
//! simulated time it is to be delivered (exposure plus the camera's latency); an
//! agent must not see it earlier than a real robot would get it over the lab's
//! network. Frames are handed on in the order they came.

use std::collections::VecDeque;
use swarm::msg::{Detection, FrameHeader};

/// A frame received and not yet delivered.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldFrame {
    /// Simulated time it is delivered.
    pub delivery_ns: u64,
    /// Simulated time of its exposure.
    pub exposure_ns: u64,
    /// Monotonic clock at its exposure (for the exposure-to-command latency).
    pub exposure_mono_ns: u64,
    /// What the camera saw.
    pub detections: Vec<Detection>,
}

/// Frames received, oldest first.
#[derive(Debug, Default)]
pub struct FrameQueue {
    queue: VecDeque<HeldFrame>,
}

impl FrameQueue {
    /// An empty queue.
    pub fn new() -> FrameQueue {
        FrameQueue::default()
    }

    /// Holds a frame that came on `camera/frame`.
    pub fn push(&mut self, header: &FrameHeader, detections: &[Detection]) {
        self.queue.push_back(HeldFrame {
            delivery_ns: header.header.sim_time_ns,
            exposure_ns: header.exposure_sim_ns,
            exposure_mono_ns: header.exposure_mono_ns,
            detections: detections.to_vec(),
        });
    }

    /// The oldest frame if it is delivered by `now_ns`. A frame not yet due holds
    /// back those that came after it.
    pub fn pop_due(&mut self, now_ns: u64) -> Option<HeldFrame> {
        if self.queue.front()?.delivery_ns <= now_ns {
            self.queue.pop_front()
        } else {
            None
        }
    }

    /// Frames held.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// Whether no frame is held.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm::msg::Header;

    fn frame(seq: u64, exposure_ns: u64, delivery_ns: u64) -> (FrameHeader, Vec<Detection>) {
        let header = FrameHeader {
            header: Header::new(seq, delivery_ns, swarm::msg::SENDER_CAMERA),
            exposure_sim_ns: exposure_ns,
            exposure_mono_ns: 1_000 + seq,
            ..Default::default()
        };
        let d = Detection {
            id: seq as u32,
            ..Default::default()
        };
        (header, vec![d])
    }

    #[test]
    fn a_frame_is_handed_on_at_its_delivery_time_not_before() {
        let mut q = FrameQueue::new();
        let (h, d) = frame(1, 100, 250);
        q.push(&h, &d);
        assert_eq!(q.pop_due(249), None);
        assert_eq!(q.len(), 1);
        let f = q.pop_due(250).expect("due at its delivery time");
        assert_eq!((f.exposure_ns, f.exposure_mono_ns), (100, 1_001));
        assert_eq!(f.detections, d);
        assert!(q.is_empty());
    }

    #[test]
    fn frames_come_out_in_the_order_they_came_each_once() {
        let mut q = FrameQueue::new();
        for seq in 1..=3 {
            let (h, d) = frame(seq, seq * 100, seq * 100 + 150);
            q.push(&h, &d);
        }
        // Due at 250, 350 and 450: at 400, the first two.
        let mut out = Vec::new();
        while let Some(f) = q.pop_due(400) {
            out.push(f.detections[0].id);
        }
        assert_eq!(out, [1, 2]);
        assert_eq!(q.pop_due(400), None);
        assert_eq!(q.pop_due(u64::MAX).map(|f| f.detections[0].id), Some(3));
        assert_eq!(q.pop_due(u64::MAX), None);
    }
}
