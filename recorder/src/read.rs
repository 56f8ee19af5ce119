//! Reading a run's recording: its segments in order, each to its last whole
//! message. A segment whose recorder was killed has no summary or footer; its
//! messages up to the last closed chunk are read, and the segment is marked
//! `truncated`. A file that is not MCAP at all is an error that names it.

use crate::segment::file_name;
use crate::RecordError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One message as recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    /// The MCAP topic: the swarm channel's name, or a view's.
    pub topic: String,
    /// The schema's name (the payload's versioned type).
    pub schema: String,
    /// `bincode` or `json`.
    pub encoding: String,
    /// The publisher's counter on the channel.
    pub sequence: u32,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: Vec<u8>,
}

/// One segment read.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentRead {
    pub path: PathBuf,
    pub messages: Vec<Recorded>,
    /// It ended before its footer (its recorder died); what is in `messages` is
    /// everything up to its last closed chunk.
    pub truncated: bool,
    /// The attachments (name, bytes): the topology file as it was.
    pub attachments: Vec<(String, Vec<u8>)>,
    /// The metadata records by name (`run`, `summary`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
}

/// The segments of the recording in `run_dir`, in order: `recording.mcap`, then
/// `recording.2.mcap`, ... up to the first number missing.
pub fn segment_paths(run_dir: &Path) -> Vec<PathBuf> {
    (1..)
        .map(|n| run_dir.join(file_name(n)))
        .take_while(|p| p.is_file())
        .collect()
}

/// Every message of the MCAP file at `path`, in file order.
pub fn read_segment(path: &Path) -> Result<SegmentRead, RecordError> {
    let bytes = std::fs::read(path).map_err(|e| RecordError::Io(path.to_path_buf(), e))?;
    read_bytes(path, &bytes)
}

/// As [`read_segment`], for a file's bytes.
pub fn read_bytes(path: &Path, bytes: &[u8]) -> Result<SegmentRead, RecordError> {
    let stream = mcap::MessageStream::new(bytes)
        .map_err(|e| RecordError::NotMcap(path.to_path_buf(), e.to_string()))?;
    let mut messages = Vec::new();
    let mut truncated = false;
    for m in stream {
        match m {
            Ok(m) => messages.push(Recorded {
                topic: m.channel.topic.clone(),
                schema: m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                encoding: m.channel.message_encoding.clone(),
                sequence: m.sequence,
                log_time_ns: m.log_time,
                publish_time_ns: m.publish_time,
                data: m.data.into_owned(),
            }),
            // Only a file that starts as MCAP gets here: what ends it early is a
            // recorder that did not finish (killed, or a full disk).
            Err(_) => {
                truncated = true;
                break;
            }
        }
    }
    if messages.is_empty() && truncated && !starts_as_mcap(bytes) {
        return Err(RecordError::NotMcap(
            path.to_path_buf(),
            "no MCAP header".into(),
        ));
    }
    let (attachments, metadata) = records_outside_chunks(bytes);
    Ok(SegmentRead {
        path: path.to_path_buf(),
        messages,
        truncated,
        attachments,
        metadata,
    })
}

type Attachments = Vec<(String, Vec<u8>)>;
type Metadata = BTreeMap<String, BTreeMap<String, String>>;

/// The attachments and metadata, read record by record from the start (a killed
/// recorder's segment has no summary to find them by), to the first record that
/// does not read.
fn records_outside_chunks(bytes: &[u8]) -> (Attachments, Metadata) {
    let mut attachments = Vec::new();
    let mut metadata = BTreeMap::new();
    let options = mcap::read::Options::IgnoreEndMagic.into();
    let Ok(reader) = mcap::read::LinearReader::new_with_options(bytes, options) else {
        return (attachments, metadata);
    };
    for r in reader {
        match r {
            Ok(mcap::records::Record::Attachment { header, data, .. }) => {
                attachments.push((header.name, data.into_owned()));
            }
            Ok(mcap::records::Record::Metadata(m)) => {
                metadata.insert(m.name, m.metadata);
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    (attachments, metadata)
}

/// The MCAP magic and a header record.
fn starts_as_mcap(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x89MCAP0\r\n")
}

/// Every segment of the recording in `run_dir`, in order; an error when there is
/// none.
pub fn read_run(run_dir: &Path) -> Result<Vec<SegmentRead>, RecordError> {
    let paths = segment_paths(run_dir);
    if paths.is_empty() {
        return Err(RecordError::NoRecording(run_dir.to_path_buf()));
    }
    paths.iter().map(|p| read_segment(p)).collect()
}
