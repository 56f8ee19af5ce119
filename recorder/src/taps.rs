//! The recorder's subscribers: one per channel of the run, each taking what is queued
//! into the segment, bincode-encoded under its type's name.

use crate::encode::{encode, schema_of_slice, SliceMsg};
use crate::segment::{Encoding, Segment};
use crate::tally::Tally;
use crate::RecordError;
use serde::Serialize;
use swarm::channel::{Bus, ChannelError, Message, Record, SliceSub, Sub};
use swarm::channels::{Channel, Slice};
use swarm::process::Role;

/// A message taken off a channel, before it is written.
struct Taken {
    sender: u32,
    count: u32,
    seq: u64,
    sim_time_ns: u64,
    data: Vec<u8>,
}

/// One channel's subscriber.
pub trait Tap {
    fn channel(&self) -> &str;
    /// Takes every queued message; returns the newest `header.seq` of those not
    /// taken before (history handed again is not news).
    fn take(&self, into: &mut Sink) -> Result<Option<u64>, TapError>;
}

/// Where taken messages go: the segment (none once writing failed) and the tally.
pub struct Sink<'a> {
    pub segment: Option<&'a mut Segment>,
    pub tally: &'a mut Tally,
    /// The wall clock at this round of taking, nanoseconds since 1970: the log time.
    pub now_ns: u64,
}

/// A tap failed: the channel (the process must stop) or the file (recording stops).
#[derive(Debug, thiserror::Error)]
pub enum TapError {
    #[error(transparent)]
    Channel(#[from] ChannelError),
    #[error(transparent)]
    Write(#[from] RecordError),
}

impl Sink<'_> {
    fn put(
        &mut self,
        channel: &str,
        schema: &str,
        taken: Vec<Taken>,
    ) -> Result<Option<u64>, TapError> {
        let mut newest = None;
        for t in taken {
            if !self.tally.saw(channel, t.sender, t.count) {
                continue;
            }
            newest = Some(newest.map_or(t.seq, |n: u64| n.max(t.seq)));
            if let Some(seg) = self.segment.as_deref_mut() {
                let id = seg.channel(channel, schema, Encoding::Bincode, &[])?;
                seg.write(id, t.count, self.now_ns, t.sim_time_ns, &t.data)?;
            }
        }
        Ok(newest)
    }
}

fn taken<M: Serialize>(h: &swarm::msg::Header, value: &M) -> Taken {
    Taken {
        sender: h.sender,
        count: h.count,
        seq: h.seq,
        sim_time_ns: h.sim_time_ns,
        data: encode(value),
    }
}

/// A channel of fixed-size messages.
pub struct MsgTap<T: Message> {
    sub: Sub<T>,
    schema: &'static str,
}

impl<T: Message + Serialize> MsgTap<T> {
    pub fn new(bus: &Bus, c: &Channel<T>) -> Result<MsgTap<T>, ChannelError> {
        Ok(MsgTap {
            sub: bus.subscribe(c, Role::Recorder)?,
            schema: crate::encode::schema_of::<T>(),
        })
    }

    pub fn open(bus: &Bus, c: &Channel<T>) -> Result<Box<dyn Tap>, ChannelError> {
        Ok(Box::new(Self::new(bus, c)?))
    }

    /// The subscriber, to attach to a WaitSet.
    pub fn subscriber(&self) -> &Sub<T> {
        &self.sub
    }
}

impl<T: Message + Serialize> Tap for MsgTap<T> {
    fn channel(&self) -> &str {
        self.sub.channel()
    }

    fn take(&self, into: &mut Sink) -> Result<Option<u64>, TapError> {
        let mut all = Vec::new();
        self.sub.for_each_ref(|m| all.push(taken(m.header(), m)))?;
        into.put(self.sub.channel(), self.schema, all)
    }
}

/// A channel of a header and records.
pub struct SliceTap<T: Record, H: Message> {
    sub: SliceSub<T, H>,
    schema: String,
}

impl<T, H> SliceTap<T, H>
where
    T: Record + Serialize,
    H: Message + Default + Serialize,
{
    pub fn open(bus: &Bus, c: &Channel<Slice<T, H>>) -> Result<Box<dyn Tap>, ChannelError> {
        Ok(Box::new(SliceTap {
            sub: bus.subscribe_slice(c, Role::Recorder)?,
            schema: schema_of_slice::<T, H>(),
        }))
    }
}

impl<T, H> Tap for SliceTap<T, H>
where
    T: Record + Serialize,
    H: Message + Default + Serialize,
{
    fn channel(&self) -> &str {
        self.sub.channel()
    }

    fn take(&self, into: &mut Sink) -> Result<Option<u64>, TapError> {
        let mut all = Vec::new();
        self.sub.for_each(|h, records| {
            let m = SliceMsg {
                header: *h,
                records: records.to_vec(),
            };
            all.push(taken(h.header(), &m));
        })?;
        into.put(self.sub.channel(), &self.schema, all)
    }
}
