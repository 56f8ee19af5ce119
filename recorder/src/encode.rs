//! The swarm's messages as a recording holds them: bincode 2 (serde, standard
//! configuration), under a schema named by the payload's versioned type, the one
//! iceoryx2 checks when a port connects (`swarm::PoseMsg/2`): a reader knows what a
//! channel holds, and a message of another version is refused by name.

use crate::read::Recorded;
use crate::RecordError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use swarm::channel::Message;

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// The schema name of `T` (its `#[type_name]`).
pub fn schema_of<T: Message>() -> &'static str {
    // SAFETY: `type_name` only returns the string the derive wrote; it is marked
    // unsafe because iceoryx2 trusts it for the layout check, which is not done here.
    unsafe { <T as iceoryx2::prelude::ZeroCopySend>::type_name() }
}

/// `value` as bincode.
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    // Encoding plain data into a Vec cannot fail: no I/O, no size limit.
    bincode::serde::encode_to_vec(value, config()).unwrap_or_default()
}

/// The message `m` holds, if it is a `T` of this version and decodes whole.
pub fn decode<T: Message + DeserializeOwned>(m: &Recorded) -> Result<T, RecordError> {
    let fail = |why: String| RecordError::Decode {
        topic: m.topic.clone(),
        sequence: m.sequence,
        schema: m.schema.clone(),
        why,
    };
    let want = schema_of::<T>();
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
