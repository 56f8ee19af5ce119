//! The recorder's subscribers: one per channel of the run, each taking what is queued
//! into the segment, bincode-encoded under its type's name.

use crate::encode::{encode, schema_of_slice, SliceMsg};
use crate::segment::{Encoding, Segment};
use crate::tally::Tally;
use crate::views::ViewWriter;
use crate::RecordError;
use serde::Serialize;
use swarm::channel::{Bus, ChannelError, Message, Record, SliceSub, Sub};
use swarm::channels::{Channel, Slice};
use swarm::msg::Header;
use swarm::process::Role;

/// How a channel's messages also make views (world states, estimates).
pub type View<V> = fn(&mut ViewWriter, &mut Segment, u64, &V) -> Result<(), RecordError>;

/// One channel's subscriber.
pub trait Tap {
    fn channel(&self) -> &str;
    /// Takes every queued message; returns the newest `header.seq` of those not
    /// taken before (history handed again is not news).
    fn take(&self, into: &mut Sink) -> Result<Option<u64>, TapError>;
}

/// Where taken messages go: the segment (none once writing failed), its views, and
/// the tally.
pub struct Sink<'a> {
    pub segment: Option<&'a mut Segment>,
    pub views: Option<&'a mut ViewWriter>,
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
    /// Writes the messages not taken before, and their views; the newest step.
    fn put<V: Serialize>(
        &mut self,
        channel: &str,
        schema: &str,
        taken: Vec<(Header, V)>,
        view: Option<View<V>>,
    ) -> Result<Option<u64>, TapError> {
        let mut newest = None;
        for (h, value) in taken {
            if !self.tally.saw(channel, h.sender, h.count) {
                continue;
            }
            newest = Some(newest.map_or(h.seq, |n: u64| n.max(h.seq)));
            if let Some(seg) = self.segment.as_deref_mut() {
                let id = seg.channel(channel, schema, Encoding::Bincode, &[])?;
                seg.write(id, h.count, self.now_ns, h.sim_time_ns, &encode(&value))?;
                if let (Some(f), Some(views)) = (view, self.views.as_deref_mut()) {
                    f(views, seg, self.now_ns, &value)?;
                }
            }
        }
        Ok(newest)
    }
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
        self.sub.for_each_ref(|m| all.push((*m.header(), *m)))?;
        into.put(self.sub.channel(), self.schema, all, self.view)
    }
}

/// A channel of a header and records.
pub struct SliceTap<T: Record, H: Message> {
    sub: SliceSub<T, H>,
    schema: String,
    view: Option<View<SliceMsg<H, T>>>,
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
    pub fn viewed(mut self, view: View<SliceMsg<H, T>>) -> Self {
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

    fn take(&self, into: &mut Sink) -> Result<Option<u64>, TapError> {
        let mut all = Vec::new();
        self.sub.for_each(|h, records| {
            let m = SliceMsg {
                header: *h,
                records: records.to_vec(),
            };
            all.push((*h.header(), m));
        })?;
        into.put(self.sub.channel(), &self.schema, all, self.view)
    }
}
