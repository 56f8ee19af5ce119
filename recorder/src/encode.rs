//! The swarm's messages as a recording holds them: bincode 2 (serde, standard
//! configuration), under a schema named by the payload's versioned type, the one
//! iceoryx2 checks when a port connects (`swarm::PoseMsg/2`): a reader knows what a
//! channel holds, and a message of another version is refused by name.

use crate::read::Recorded;
use crate::RecordError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use swarm::channel::{Message, Record};

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// The schema name of `T` (its `#[type_name]`).
pub fn schema_of<T: Message>() -> &'static str {
    // SAFETY: `type_name` only returns the string the derive wrote; it is marked
    // unsafe because iceoryx2 trusts it for the layout check, which is not done here.
    unsafe { <T as iceoryx2::prelude::ZeroCopySend>::type_name() }
}

/// The schema name of a slice channel's payload: its header's type, then its
/// records' in brackets (`swarm::WorldStateHeader/3[swarm::RobotTruth/2]`).
pub fn schema_of_slice<T: Record, H: Message>() -> String {
    // SAFETY: as in `schema_of`.
    let records = unsafe { <T as iceoryx2::prelude::ZeroCopySend>::type_name() };
    format!("{}[{records}]", schema_of::<H>())
}

/// A slice message as one value: its header and its records.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SliceMsg<H, T> {
    pub header: H,
    pub records: Vec<T>,
}

/// The slice message `m` holds, if it is of this header and record type and
/// decodes whole.
pub fn decode_slice<T, H>(m: &Recorded) -> Result<SliceMsg<H, T>, RecordError>
where
    T: Record + DeserializeOwned,
    H: Message + DeserializeOwned,
{
    decode_as(m, &schema_of_slice::<T, H>())
}

/// A slice message where it lies (in shared memory): encodes as [`SliceMsg`] does,
/// with nothing copied.
#[derive(Debug, serde::Serialize)]
pub struct SliceRef<'a, H, T> {
    pub header: &'a H,
    pub records: &'a [T],
}

/// `value` as bincode.
pub fn encode<T: Serialize + ?Sized>(value: &T) -> Vec<u8> {
    let mut buf = Vec::new();
    encode_into(value, &mut buf);
    buf
}

/// `value` as bincode in `buf` (cleared first): the recorder reuses one buffer for
/// every message.
pub fn encode_into<T: Serialize + ?Sized>(value: &T, buf: &mut Vec<u8>) {
    buf.clear();
    // Encoding plain data into a Vec cannot fail: no I/O, no size limit.
    let _ = bincode::serde::encode_into_std_write(value, buf, config());
}

/// The message `m` holds, if it is a `T` of this version and decodes whole.
pub fn decode<T: Message + DeserializeOwned>(m: &Recorded) -> Result<T, RecordError> {
    decode_as(m, schema_of::<T>())
}

fn decode_as<T: DeserializeOwned>(m: &Recorded, want: &str) -> Result<T, RecordError> {
    let fail = |why: String| RecordError::Decode {
        topic: m.topic.clone(),
        sequence: m.sequence,
        schema: m.schema.clone(),
        why,
    };
    if m.schema != want {
        return Err(fail(format!("expected {want}")));
    }
    let (value, used) = bincode::serde::decode_from_slice::<T, _>(&m.data, config())
        .map_err(|e| fail(e.to_string()))?;
    if used != m.data.len() {
        return Err(fail(format!("{} bytes left over", m.data.len() - used)));
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarm::msg::{Header, RobotTruth, WorldStateHeader};

    #[test]
    fn a_slice_where_it_lies_encodes_as_its_copy() {
        let header = WorldStateHeader {
            header: Header::new(7, 105_000_000, 0x1_0000),
            ..WorldStateHeader::default()
        };
        let records = [RobotTruth::default(), RobotTruth::default()];
        let copy = SliceMsg {
            header,
            records: records.to_vec(),
        };
        let borrowed = SliceRef {
            header: &header,
            records: &records,
        };
        assert_eq!(encode(&borrowed), encode(&copy));
        let mut buf = vec![1, 2, 3];
        encode_into(&copy, &mut buf);
        assert_eq!(buf, encode(&copy), "the buffer is cleared first");
    }
}
