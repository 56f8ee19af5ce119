//! One MCAP segment of a run's recording: `recording.mcap`, and after each restart
//! of the recorder `recording.2.mcap`, `recording.3.mcap`, ...
//!
//! A segment closes its chunk at least every [`Segment::flush_every`] of wall
//! clock, so that a recorder killed mid-run loses at most that much: what was
//! flushed is a valid MCAP data section that readers open ([`crate::read`]).
//!
//! Chunks are closed here, never by the `mcap` writer on its own (its chunk size
//! is unbounded): every write to the file is a [`Segment::flush`], so the recorder
//! knows exactly what a failed write (a full disk) left readable.

use crate::RecordError;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The file name of segment `n` (1: the first).
pub fn file_name(n: u32) -> String {
    if n <= 1 {
        "recording.mcap".to_string()
    } else {
        format!("recording.{n}.mcap")
    }
}

/// How a channel's messages are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// The swarm's messages: bincode 2 (serde, standard configuration); the schema
    /// names the payload's versioned type (`swarm::PoseMsg/2`), without a body.
    Bincode,
    /// JSON, with a JSON Schema (the Foxglove views).
    Json,
}

impl Encoding {
    /// MCAP's `message_encoding`.
    pub fn message_encoding(self) -> &'static str {
        match self {
            Encoding::Bincode => "bincode",
            Encoding::Json => "json",
        }
    }
}

/// A segment being written.
pub struct Segment {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    channels: HashMap<String, u16>,
    flushed: Instant,
    flush_every: Duration,
    messages: u64,
    /// The chunk is closed once it holds about this much.
    chunk_bytes: u64,
    /// Bytes written into the open chunk.
    pending: u64,
}

impl Segment {
    /// Creates `path` (it must not exist: a segment never overwrites another).
    /// Chunks hold at most `chunk_bytes`, and close at least every `flush_every`.
    pub fn create(
        path: &Path,
        chunk_bytes: u64,
        flush_every: Duration,
    ) -> Result<Segment, RecordError> {
        let io = |e: std::io::Error| RecordError::Io(path.to_path_buf(), e);
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(path)
            .map_err(io)?;
        let options = mcap::WriteOptions::new()
            .profile("swarm")
            .library(concat!("swarm-recorder/", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .chunk_size(None);
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|e| RecordError::Mcap(path.to_path_buf(), e))?;
        Ok(Segment {
            writer,
            path: path.to_path_buf(),
            channels: HashMap::new(),
            flushed: Instant::now(),
            flush_every,
            messages: 0,
            chunk_bytes: chunk_bytes.max(1),
            pending: 0,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn mcap<T>(&self, r: mcap::McapResult<T>) -> Result<T, RecordError> {
        r.map_err(|e| RecordError::Mcap(self.path.clone(), e))
    }

    /// The id of channel `topic`, added on first use with its schema: `schema` names
    /// the payload's type; `schema_body` is its JSON Schema for [`Encoding::Json`]
    /// (empty for bincode, whose type the name alone says).
    pub fn channel(
        &mut self,
        topic: &str,
        schema: &str,
        encoding: Encoding,
        schema_body: &[u8],
    ) -> Result<u16, RecordError> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let (schema_encoding, body) = match encoding {
            Encoding::Bincode => ("", &[][..]),
            Encoding::Json => ("jsonschema", schema_body),
        };
        let schema_id = self.writer.add_schema(schema, schema_encoding, body);
        let schema_id = self.mcap(schema_id)?;
        let id = self.writer.add_channel(
            schema_id,
            topic,
            encoding.message_encoding(),
            &BTreeMap::new(),
        );
        let id = self.mcap(id)?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    /// The id of channel `topic` carrying the swarm's message `T` as bincode, under
    /// `T`'s versioned type name.
    pub fn channel_of<T: swarm::channel::Message>(
        &mut self,
        topic: &str,
    ) -> Result<u16, RecordError> {
        self.channel(
            topic,
            crate::encode::schema_of::<T>(),
            Encoding::Bincode,
            &[],
        )
    }

    /// Writes one message on channel `id` (the chunk is closed by
    /// [`Self::flush_if_due`], once a round: not a clock read per message).
    pub fn write(
        &mut self,
        id: u16,
        sequence: u32,
        log_time_ns: u64,
        publish_time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let r = self.writer.write_to_known_channel(&header, data);
        self.mcap(r)?;
        self.messages += 1;
        // The message record: opcode, length, channel, sequence and two times.
        self.pending += data.len() as u64 + 31;
        Ok(())
    }

    /// Whether the open chunk holds its size or more.
    pub fn chunk_full(&self) -> bool {
        self.pending >= self.chunk_bytes
    }

    /// Closes the chunk if it is full or [`Self::flush_every`] has passed since the
    /// last one (call it also when nothing comes, so that a quiet second is on disk
    /// too); whether it did.
    pub fn flush_if_due(&mut self) -> Result<bool, RecordError> {
        if self.chunk_full() || self.flushed.elapsed() >= self.flush_every {
            self.flush()?;
            return Ok(true);
        }
        Ok(false)
    }

    /// Closes the chunk and flushes the file: everything written so far is readable.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let r = self.writer.flush();
        self.mcap(r)?;
        self.flushed = Instant::now();
        self.pending = 0;
        Ok(())
    }

    /// How often a chunk is closed at least.
    pub fn flush_every(&self) -> Duration {
        self.flush_every
    }

    /// Attaches a file (the topology as it was).
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), RecordError> {
        let a = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        };
        let r = self.writer.attach(&a);
        self.mcap(r)
    }

    /// Writes a metadata record.
    pub fn metadata(
        &mut self,
        name: &str,
        entries: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        let m = mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries,
        };
        let r = self.writer.write_metadata(&m);
        self.mcap(r)
    }

    /// Writes the summary and the footer; the bytes of the file.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        let r = self.writer.finish();
        self.mcap(r)?;
        let len = std::fs::metadata(&self.path)
            .map_err(|e| RecordError::Io(self.path.clone(), e))?
            .len();
        Ok(len)
    }
}
