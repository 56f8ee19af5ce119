//! What a restarted world or camera takes up from the one that died.
//!
//! iceoryx2 keeps a channel's history in its publisher: when the world dies its last
//! `world/state` dies with it for every late subscriber. The supervisor, which reads
//! every state, keeps the newest and hands it to the replacement as a file
//! (`--resume FILE`); the same for the camera's last frame header (its totals).

use crate::msg::{FrameHeader, RobotTruth, WorldStateHeader};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::io;
use std::path::Path;

/// The world's last published state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldResume {
    pub header: WorldStateHeader,
    pub robots: Vec<RobotTruth>,
}

/// The camera's last published frame header (its counters and totals).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraResume {
    pub header: FrameHeader,
    /// How many times the camera was restarted before, this one included.
    pub restarts: u32,
}

/// Writes `value` to `path` as JSON, atomically (a temporary file, then a rename).
pub fn write<T: Serialize>(path: &Path, value: &T) -> io::Result<()> {
    crate::report::write_json(path, value)
}

/// Reads what [`write()`] wrote; errors name the file.
pub fn read<T: DeserializeOwned>(path: &Path) -> io::Result<T> {
    crate::report::read_json(path)
}
