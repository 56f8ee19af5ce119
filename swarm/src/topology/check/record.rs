//! `[record]`: whether the run is recorded, what is left out, the chunk size.

use super::Checker;
use crate::topology::model::*;
use crate::topology::raw::*;

/// The channels a run has, as patterns an `exclude` entry must match one of.
pub const CHANNEL_PATTERNS: &[&str] = &[
    "world/state",
    "world/status",
    "camera/frame",
    "camera/status",
    "driver/goal",
    "clock/tick",
    "clock/ack",
    "recorder/status",
    "supervisor/event",
    "robot/*/odometry",
    "robot/*/cmd",
    "robot/*/pose",
    "robot/*/status",
];

/// Chunks from 1 KiB to 64 MiB: smaller is all index, larger is a second's loss
/// held in memory for nothing.
const CHUNK_KIB: std::ops::RangeInclusive<i64> = 1..=64 * 1024;

impl Checker<'_> {
    pub(super) fn record(&mut self, t: &S<RawRecord>) -> Option<Record> {
        let r = t.get_ref();
        let mut out = Record::default();
        let mut ok = true;
        if let Some(e) = &r.enabled {
            out.enabled = *e.get_ref();
        }
        if let Some(list) = &r.exclude {
            for p in list.get_ref() {
                let pattern = p.get_ref();
                let known = CHANNEL_PATTERNS.iter().any(|c| {
                    // A pattern names some channel when it matches one of the patterns
                    // read as channels (`robot/3/pose` and `robot/*/pose` both do).
                    channel_matches(pattern, c) || channel_matches(c, pattern)
                });
                if known {
                    out.exclude.push(pattern.clone());
                } else {
                    self.err(
                        &p.span(),
                        format!(
                            "record.exclude: {pattern:?} names no channel of a run; the channels are {}",
                            CHANNEL_PATTERNS.join(", ")
                        ),
                    );
                    ok = false;
                }
            }
        }
        if let Some(c) = &r.chunk_kib {
            let kib = *c.get_ref();
            if CHUNK_KIB.contains(&kib) {
                out.chunk_bytes = kib as u64 * 1024;
            } else {
                self.err(
                    &c.span(),
                    format!(
                        "record.chunk_kib must be {} to {} KiB, got {kib}",
                        CHUNK_KIB.start(),
                        CHUNK_KIB.end()
                    ),
                );
                ok = false;
            }
        }
        ok.then_some(out)
    }
}
