//! The ROS 2 messages cogstereo reads and writes, as serde structs in field order (CDR has no
//! field names: order and types are the format). Each type carries its name and its `.msg`
//! definition with the definitions it uses, in the `ros2msg` layout MCAP schemas and
//! `mcap-ros2-support` use; [`crate::hash`] computes its RIHS01 type hash from that text.

pub mod foxglove;
pub mod sensor;
pub mod vision;

use crate::cdr::Text;
use serde::de::{DeserializeOwned, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// A message type: its ROS name and its definition.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// `pkg/msg/Type`.
    const TYPE_NAME: &'static str;
    /// The `.msg` text, then each type it uses after a `MSG: pkg/Type` line (types named
    /// `pkg/Type`, as `.msg` files and rosbag2 write them).
    const DEFINITION: &'static str;
}

/// The line that separates definitions in a `ros2msg` schema (a macro, so that `concat!` takes it).
macro_rules! separator {
    () => {
        "================================================================================"
    };
}

/// The line that separates definitions in a `ros2msg` schema.
pub const DEFINITION_SEPARATOR: &str = separator!();

/// A type a definition uses, as a `ros2msg` schema lists it after the message's own fields:
/// the separator, `MSG: pkg/Type`, then the type's fields.
macro_rules! dependency {
    ($name:expr, $fields:expr) => {
        concat!($crate::msg::separator!(), "\nMSG: ", $name, "\n", $fields)
    };
}
pub(crate) use {dependency, separator};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

/// Nanoseconds per second.
const NS_PER_S: i64 = 1_000_000_000;

impl Time {
    /// Nanoseconds since the epoch.
    pub fn as_nanos(self) -> i64 {
        i64::from(self.sec) * NS_PER_S + i64::from(self.nanosec)
    }

    /// The time `ns` nanoseconds since the epoch (saturating outside `i32` seconds).
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(NS_PER_S).clamp(i64::from(i32::MIN), i64::from(i32::MAX));
        Self {
            sec: sec as i32,
            nanosec: ns.rem_euclid(NS_PER_S) as u32,
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: Text,
}

/// The definitions of the types every header message uses (a macro, so that `concat!` takes it).
macro_rules! header_definitions {
    () => {
        concat!(
            $crate::msg::dependency!("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
            $crate::msg::time_definition!()
        )
    };
}
pub(crate) use header_definitions;

/// The definition of `builtin_interfaces/Time`, as a dependency.
macro_rules! time_definition {
    () => {
        $crate::msg::dependency!("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n")
    };
}
pub(crate) use time_definition;

/// The definition of `geometry_msgs/Quaternion` (the identity by default), as a dependency.
macro_rules! quaternion_definition {
    () => {
        $crate::msg::dependency!(
            "geometry_msgs/Quaternion",
            "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
        )
    };
}
pub(crate) use quaternion_definition;

/// A fixed-size CDR array of more elements than serde's own arrays take (`float64[36]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Array<const N: usize>(pub [f64; N]);

impl<const N: usize> Default for Array<N> {
    fn default() -> Self {
        Self([0.0; N])
    }
}

impl<const N: usize> Serialize for Array<N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

struct ArrayVisitor<const N: usize>;

impl<'de, const N: usize> Visitor<'de> for ArrayVisitor<N> {
    type Value = Array<N>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{N} float64 values")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Array<N>, A::Error> {
        let mut out = [0.0; N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = seq
                .next_element()?
                .ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
        }
        Ok(Array(out))
    }
}

impl<'de, const N: usize> Deserialize<'de> for Array<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_tuple(N, ArrayVisitor::<N>)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_from_and_to_nanoseconds() {
        let t = Time::from_nanos(1_403_715_273_262_142_976);
        assert_eq!(
            t,
            Time {
                sec: 1_403_715_273,
                nanosec: 262_142_976
            }
        );
        assert_eq!(t.as_nanos(), 1_403_715_273_262_142_976);
        assert_eq!(
            Time::from_nanos(-1),
            Time {
                sec: -1,
                nanosec: 999_999_999
            }
        );
    }

    #[test]
    fn a_long_array_round_trips() {
        let a = Array::<36>(std::array::from_fn(|i| i as f64));
        let bytes = crate::cdr::encode(&a, "array").unwrap();
        assert_eq!(bytes.len(), 4 + 36 * 8);
        assert_eq!(crate::cdr::decode::<Array<36>>(&bytes, "array").unwrap(), a);
    }
}
