//! The bytes a message has on the wire: RustDDS's CDR serializer (the one ros2-client's
//! publishers use), little endian, behind the 4-byte encapsulation header `00 01 00 00`
//! that RustDDS puts in front of every sample (its `SerializedPayload`).

use rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
use rustdds::{CDRDeserializerAdapter, CDRSerializerAdapter, SerializedPayload};
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::RecordError;

/// `value` as a ROS 2 publisher sends it.
pub fn to_cdr<T: Serialize>(value: &T) -> Result<Vec<u8>, RecordError> {
    let body = CDRSerializerAdapter::<T>::to_bytes(value)
        .map_err(|e| RecordError::Serialize(e.to_string()))?;
    let payload =
        SerializedPayload::new_from_bytes(CDRSerializerAdapter::<T>::output_encoding(), body);
    Ok(rustdds::bytes::Bytes::from(payload).to_vec())
}

/// A message from its wire bytes (any encapsulation RustDDS reads: CDR LE or BE).
pub fn from_cdr<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    let payload = SerializedPayload::from_bytes(&rustdds::bytes::Bytes::copy_from_slice(bytes))
        .map_err(|e| format!("not a serialized payload: {e}"))?;
    CDRDeserializerAdapter::<T>::from_bytes(&payload.value, payload.representation_identifier)
        .map_err(|e| format!("cannot deserialize: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interfaces::messages::{Header, Pressures};
    use ros2_client::builtin_interfaces::Time;

    #[test]
    fn header_and_round_trip() {
        let p = Pressures {
            header: Header {
                stamp: Time::from_nanos(1_500_000_000),
                frame_id: "ab".into(),
            },
            jump_id: 5,
            time: 1.0,
            supply: 210e5,
            ..Default::default()
        };
        let bytes = to_cdr(&p).unwrap();
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        // Body alignment counts from after the header: sec, nanosec, "ab\0", pad, jump_id, pad, 6 x f64.
        assert_eq!(bytes.len(), 4 + 24 + 6 * 8);
        assert_eq!(&bytes[4..8], &1i32.to_le_bytes());
        assert_eq!(&bytes[20..24], &5u32.to_le_bytes());
        let back: Pressures = from_cdr(&bytes).unwrap();
        assert_eq!(back, p);
        assert!(from_cdr::<Pressures>(&bytes[..3]).is_err());
    }
}
