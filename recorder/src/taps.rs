//! The recorder's subscribers: one per channel of the run, each taking what is queued
//! into the segment, bincode-encoded under its type's name.
//!
//! A message is tallied, encoded into one reused buffer and written where it lies in
//! shared memory: no allocation, no copy and no string hashed per message (the
//! recording's CPU is what it costs a lockstep swarm, BENCHMARKS.md).

use crate::encode::{encode_into, schema_of_slice, SliceRef};
use crate::segment::{Encoding, Segment};
use crate::tally::Tally;
use crate::views::ViewWriter;
use crate::RecordError;
use serde::Serialize;
use swarm::channel::{Bus, ChannelError, Message, Record, SliceSub, Sub};
use swarm::channels::{Channel, Slice};
use swarm::msg::Header;
use swarm::process::Role;

/// How a channel's messages also make views (estimates).
pub type View<V> = fn(&mut ViewWriter, &mut Segment, u64, &V) -> Result<(), RecordError>;
/// How a slice channel's messages also make views (world states, events).
pub type SliceView<H, T> =
    fn(&mut ViewWriter, &mut Segment, u64, &H, &[T]) -> Result<(), RecordError>;

/// One channel's subscriber.
pub trait Tap {
    fn channel(&self) -> &str;
    /// Takes every queued message on tally lane `lane`; returns the newest
    /// `header.seq` of those not taken before (history handed again is not news).
    /// A write that fails is kept in `into.failed`, and nothing more is written.
    fn take(&self, into: &mut Sink, lane: usize) -> Result<Option<u64>, ChannelError>;
}

/// Where taken messages go: the segment (none once writing failed), its views, and
/// the tally.
pub struct Sink<'a> {
    pub segment: Option<&'a mut Segment>,
    pub views: &'a mut ViewWriter,
    pub tally: &'a mut Tally,
    /// The segment's MCAP channel id per tally lane, once added.
    pub ids: &'a mut Vec<Option<u16>>,
    /// The encoding buffer every message reuses.
    pub buf: &'a mut Vec<u8>,
    /// The wall clock at this round of taking, nanoseconds since 1970: the log time.
    pub now_ns: u64,
    /// The first write that failed this round.
    pub failed: Option<RecordError>,
}

impl Sink<'_> {
    /// Tallies a message and writes it if it is new; whether it is.
    fn put<V: Serialize + ?Sized>(
        &mut self,
        lane: usize,
        channel: &str,
        schema: &str,
        h: &Header,
        value: &V,
    ) -> bool {
        if !self.tally.saw(lane, h.sender, h.count) {
            return false;
        }
        if self.failed.is_none() {
            if let Some(seg) = self.segment.as_deref_mut() {
                let r = write(
                    seg,
                    self.ids,
                    self.buf,
                    self.now_ns,
                    lane,
                    channel,
                    schema,
                    h,
                    value,
                );
                self.fail(r);
            }
        }
        true
    }

    fn fail(&mut self, r: Result<(), RecordError>) {
        if let Err(e) = r {
            self.failed.get_or_insert(e);
        }
    }

    /// Writes the views `f` makes of a new message.
    fn view(
        &mut self,
        f: impl FnOnce(&mut ViewWriter, &mut Segment, u64) -> Result<(), RecordError>,
    ) {
        let now = self.now_ns;
        if self.failed.is_some() {
            return;
        }
        if let Some(seg) = self.segment.as_deref_mut() {
            let r = f(self.views, seg, now);
            self.fail(r);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn write<V: Serialize + ?Sized>(
    seg: &mut Segment,
    ids: &mut Vec<Option<u16>>,
    buf: &mut Vec<u8>,
    now_ns: u64,
    lane: usize,
    channel: &str,
    schema: &str,
    h: &Header,
    value: &V,
) -> Result<(), RecordError> {
    if ids.len() <= lane {
        ids.resize(lane + 1, None);
    }
    let id = match ids[lane] {
        Some(id) => id,
        None => *ids[lane].insert(seg.channel(channel, schema, Encoding::Bincode, &[])?),
    };
    encode_into(value, buf);
    seg.write(id, h.count, now_ns, h.sim_time_ns, buf)
}

/// Keeps the newest step of the messages taken.
fn newer(newest: &mut Option<u64>, seq: u64) {
    *newest = Some(newest.map_or(seq, |n| n.max(seq)));
}

/// A channel of fixed-size messages.
pub struct MsgTap<T: Message> {
    sub: Sub<T>,
    schema: &'static str,
    view: Option<View<T>>,
}

impl<T: Message + Serialize> MsgTap<T> {
    pub fn new(bus: &Bus, c: &Channel<T>) -> Result<MsgTap<T>, ChannelError> {
        Ok(MsgTap {
            sub: bus.subscribe(c, Role::Recorder)?,
            schema: crate::encode::schema_of::<T>(),
            view: None,
        })
    }

    /// With views made of each new message.
    pub fn viewed(mut self, view: View<T>) -> Self {
        self.view = Some(view);
        self
    }

    pub fn open(bus: &Bus, c: &Channel<T>) -> Result<Box<dyn Tap>, ChannelError> {
        Ok(Box::new(Self::new(bus, c)?))
    }
}

impl<T: Message + Serialize> Tap for MsgTap<T> {
    fn channel(&self) -> &str {
        self.sub.channel()
    }

    fn take(&self, into: &mut Sink, lane: usize) -> Result<Option<u64>, ChannelError> {
        let mut newest = None;
        let channel = self.sub.channel();
        self.sub.for_each_ref(|m| {
            let h = m.header();
            if !into.put(lane, channel, self.schema, h, m) {
                return;
            }
            newer(&mut newest, h.seq);
            if let Some(f) = self.view {
                into.view(|v, seg, now| f(v, seg, now, m));
            }
        })?;
        Ok(newest)
    }
}

/// A channel of a header and records.
pub struct SliceTap<T: Record, H: Message> {
    sub: SliceSub<T, H>,
    schema: String,
    view: Option<SliceView<H, T>>,
}

impl<T, H> SliceTap<T, H>
where
    T: Record + Serialize,
    H: Message + Default + Serialize,
{
    pub fn new(bus: &Bus, c: &Channel<Slice<T, H>>) -> Result<SliceTap<T, H>, ChannelError> {
        Ok(SliceTap {
            sub: bus.subscribe_slice(c, Role::Recorder)?,
            schema: schema_of_slice::<T, H>(),
            view: None,
        })
    }

    pub fn open(bus: &Bus, c: &Channel<Slice<T, H>>) -> Result<Box<dyn Tap>, ChannelError> {
        Ok(Box::new(Self::new(bus, c)?))
    }

    /// With views made of each new message.
    pub fn viewed(mut self, view: SliceView<H, T>) -> Self {
        self.view = Some(view);
        self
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

    fn take(&self, into: &mut Sink, lane: usize) -> Result<Option<u64>, ChannelError> {
        let mut newest = None;
        let channel = self.sub.channel();
        self.sub.for_each(|header, records| {
            let h = header.header();
            let m = SliceRef { header, records };
            if !into.put(lane, channel, &self.schema, h, &m) {
                return;
            }
            newer(&mut newest, h.seq);
            if let Some(f) = self.view {
                into.view(|v, seg, now| f(v, seg, now, header, records));
            }
        })?;
        Ok(newest)
    }
}
