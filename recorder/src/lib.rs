//! The recording of a run: the recorder process (`main.rs`) writes every channel
//! into MCAP segments; this library holds the writing and the reading that info,
//! replay, check and plot share.
//!
//! - [`segment`]: one segment being written, its chunks closed at least once a
//!   period of wall clock, so that a recorder killed mid-run loses at most that.
//! - [`taps`]: the recorder's subscriber of each channel; [`tally`]: what it got and
//!   what it knows it missed.
//! - [`read`]: the segments of a run in order, each to its last whole message.
//! - [`encode`]: the swarm's messages as bincode 2 (serde), and back.
//! - [`foxglove`]: the views under Foxglove's schemas; [`views`]: which of them the
//!   recorder writes, and when.
//! - [`plot`]: a run's pictures as PNG.

pub mod check;
pub mod encode;
pub mod foxglove;
pub mod load;
pub mod plot;
pub mod read;
pub mod segment;
pub mod tally;
pub mod taps;
pub mod views;

use std::path::PathBuf;

/// What went wrong, and with which file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    #[error("{}: {}", .0.display(), with_cause(.1))]
    Mcap(PathBuf, mcap::McapError),
    #[error("{0} is not an MCAP file ({1})")]
    NotMcap(PathBuf, String),
    #[error("{0} has no recording (no recording.mcap in it)")]
    NoRecording(PathBuf),
    #[error("{0} has no topology attached (is it a recording of a swarm run?)")]
    NoTopology(PathBuf),
    #[error("the topology of {0} does not load: {1}")]
    Topology(String, String),
    #[error("{topic}: message {sequence} does not decode as {schema}: {why}")]
    Decode {
        topic: String,
        sequence: u32,
        schema: String,
        why: String,
    },
}

/// An MCAP error with what caused it: "I/O error from writing" alone does not say
/// that the disk is full.
fn with_cause(e: &mcap::McapError) -> String {
    match std::error::Error::source(e) {
        Some(cause) => format!("{e} ({cause})"),
        None => e.to_string(),
    }
}
