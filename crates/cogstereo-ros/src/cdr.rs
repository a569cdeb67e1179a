//! CDR, the payload of ROS 2 messages (the DDS XCDR1 encoding ROS 2 uses): a 4-byte
//! encapsulation header (`00 01 00 00` for little-endian) and the fields in order, each aligned
//! to its own size from the end of the header. Encoded and decoded by the `cdr` crate.
//!
//! That crate allocates a string or a byte buffer of the length a payload claims before reading
//! it, so a corrupt length would ask for gigabytes. Our messages therefore hold their variable
//! parts in [`Seq`] and [`Text`], which read through serde's sequence access: the claimed length
//! is checked against [`MAX_SEQUENCE_LEN`] first, and memory grows only with what the payload
//! really holds.

use crate::error::{Result, RosError};
use serde::de::{DeserializeOwned, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::marker::PhantomData;

/// The most elements a sequence or string may claim (256 Mi: an 8K RGBA image is 133 MB).
pub const MAX_SEQUENCE_LEN: usize = 1 << 28;

/// Elements reserved ahead of reading, whatever a sequence claims.
const RESERVE_AHEAD: usize = 1 << 16;

/// The encapsulation header's length.
pub const ENCAPSULATION_LEN: usize = 4;

/// Encodes `value` as little-endian CDR with its encapsulation header.
pub fn encode<T: Serialize>(value: &T, message: &'static str) -> Result<Vec<u8>> {
    cdr::serialize::<_, _, cdr::CdrLe>(value, cdr::Infinite).map_err(|e| RosError::Cdr {
        message,
        reason: e.to_string(),
    })
}

/// Decodes one message from CDR with its encapsulation header (either byte order). `message`
/// names the type in the error.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], message: &'static str) -> Result<T> {
    if bytes.len() < ENCAPSULATION_LEN {
        return Err(RosError::Cdr {
            message,
            reason: format!("{} bytes, shorter than the encapsulation header", bytes.len()),
        });
    }
    let limit = cdr::Bounded(bytes.len() as u64);
    cdr::deserialize_from::<_, T, _>(bytes, limit).map_err(|e| RosError::Cdr {
        message,
        reason: e.to_string(),
    })
}

/// The start of the serde error a too-long sequence raises.
const TOO_LONG: &str = "sequence too long: ";

/// A CDR `sequence<T>`, its length checked before anything is allocated.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Seq<T>(pub Vec<T>);

impl<T: Serialize> Serialize for Seq<T> {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

/// Reads a sequence element by element after checking the length it claims.
struct BoundedVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for BoundedVisitor<T> {
    type Value = Vec<T>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a sequence of at most {MAX_SEQUENCE_LEN} elements")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Vec<T>, A::Error> {
        let claimed = seq.size_hint().unwrap_or(0);
        if claimed > MAX_SEQUENCE_LEN {
            return Err(serde::de::Error::custom(format!(
                "{TOO_LONG}{claimed} elements, limit {MAX_SEQUENCE_LEN}"
            )));
        }
        let mut out = Vec::with_capacity(claimed.min(RESERVE_AHEAD));
        while let Some(v) = seq.next_element()? {
            out.push(v);
        }
        Ok(out)
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Seq<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_seq(BoundedVisitor(PhantomData)).map(Seq)
    }
}

/// A CDR `string`: on the wire a `sequence<uint8>` of its bytes and a terminating NUL, read as
/// such so that its length is checked like a [`Seq`]'s.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Text(pub String);

impl From<&str> for Text {
    fn from(s: &str) -> Self {
        Self(s.to_string())
    }
}

impl Serialize for Text {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for Text {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let mut bytes = d.deserialize_seq(BoundedVisitor::<u8>(PhantomData))?;
        // The NUL is part of the length; an empty sequence (length 0) is tolerated.
        if bytes.last() == Some(&0) {
            bytes.pop();
        }
        String::from_utf8(bytes)
            .map(Text)
            .map_err(|e| serde::de::Error::custom(format!("a string is not UTF-8: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Sample {
        a: u8,
        s: Text,
        v: Seq<f64>,
    }

    #[test]
    fn strings_and_sequences_round_trip_with_ros_alignment() {
        let m = Sample {
            a: 7,
            s: "ab".into(),
            v: Seq(vec![1.5]),
        };
        let bytes = encode(&m, "Sample").unwrap();
        // header; u8, pad to 4; len 3, "ab\0"; pad to 12, len 1; f64 at 16 (8-aligned from the header's end).
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(&bytes[4..12], &[7, 0, 0, 0, 3, 0, 0, 0]);
        assert_eq!(&bytes[12..15], b"ab\0");
        assert_eq!(bytes.len(), 4 + 24);
        assert_eq!(&bytes[4 + 16..], &1.5f64.to_le_bytes());
        assert_eq!(decode::<Sample>(&bytes, "Sample").unwrap(), m);
    }

    #[test]
    fn an_absurd_length_is_refused_naming_the_limit() {
        // u8, padding, then a string that claims 4 G bytes.
        let mut bytes = vec![0, 1, 0, 0, 7, 0, 0, 0];
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = decode::<Sample>(&bytes, "Sample").unwrap_err();
        assert!(matches!(e, RosError::Cdr { .. }), "{e}");
        assert!(e.to_string().contains("4294967295 elements"), "{e}");
        assert!(e.to_string().contains(&format!("limit {MAX_SEQUENCE_LEN}")), "{e}");
        // Under the limit but past the end: an error, not a panic.
        let mut short = vec![0, 1, 0, 0, 7, 0, 0, 0];
        short.extend_from_slice(&1000u32.to_le_bytes());
        assert!(matches!(decode::<Sample>(&short, "Sample"), Err(RosError::Cdr { .. })));
        assert!(decode::<Sample>(&[0, 1], "Sample").is_err());
    }
}
