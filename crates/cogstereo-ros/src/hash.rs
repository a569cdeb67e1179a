//! RIHS01 type hashes (REP 2011, "Type Description Distribution"): the SHA-256 of a type's
//! description, as `rosidl_generator_type_description` writes it (the type and every type it
//! uses, sorted by name, each field's type id, capacity, string capacity and nested type name,
//! default values left out) in JSON with `", "` and `": "` separators. rmw_zenoh puts the hash
//! in every key expression, so a publisher with a wrong hash is not matched by ROS 2 nodes.
//!
//! The description is read from the `ros2msg` definition text each [`RosMessage`] carries.

use crate::error::{Result, RosError};
use crate::msg::{RosMessage, DEFINITION_SEPARATOR};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

/// The prefix of a version 1 hash.
pub const RIHS01_PREFIX: &str = "RIHS01_";

/// `type_description_interfaces/msg/FieldType`: the scalar ids, and the offsets of their
/// arrays, bounded and unbounded sequences.
const NESTED_TYPE: u8 = 1;
const FIELD_TYPE_STRING: u8 = 17;
const FIELD_TYPE_WSTRING: u8 = 18;
const FIELD_TYPE_BOUNDED_STRING: u8 = 21;
const FIELD_TYPE_BOUNDED_WSTRING: u8 = 22;
const ARRAY_OFFSET: u8 = 48;
const BOUNDED_SEQUENCE_OFFSET: u8 = 96;
const UNBOUNDED_SEQUENCE_OFFSET: u8 = 144;

/// The id of a primitive `.msg` type (`char` is `uint8` and `byte` is `octet` in rosidl).
fn primitive_id(name: &str) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        _ => return None,
    })
}

/// One field's type, as the description holds it.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FieldType {
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

#[derive(Debug, Clone, PartialEq, Eq)]
struct Field {
    name: String,
    kind: FieldType,
}

fn bad(type_name: &str, reason: String) -> RosError {
    RosError::Cdr {
        message: "type definition",
        reason: format!("{type_name}: {reason}"),
    }
}

/// `pkg/msg/Type` for a type named in package `pkg`'s definition (`Type` alone, `pkg/Type`).
fn qualified(name: &str, package: &str) -> String {
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [t] => format!("{package}/msg/{t}"),
        [p, t] => format!("{p}/msg/{t}"),
        _ => name.to_string(),
    }
}

/// Parses a field's type: `float64[9]`, `uint8[]`, `string<=10`, `pkg/Type[<=3]`.
fn parse_type(text: &str, package: &str, owner: &str) -> Result<FieldType> {
    let (base, array) = match text.split_once('[') {
        Some((b, rest)) => (
            b,
            Some(
                rest.strip_suffix(']')
                    .ok_or_else(|| bad(owner, format!("bad type '{text}'")))?,
            ),
        ),
        None => (text, None),
    };
    let number = |s: &str| {
        s.parse::<u64>()
            .map_err(|_| bad(owner, format!("bad bound in '{text}'")))
    };
    let (mut id, string_capacity, nested) = if let Some(id) = primitive_id(base) {
        (id, 0, String::new())
    } else if let Some(bound) = base.strip_prefix("string<=") {
        (FIELD_TYPE_BOUNDED_STRING, number(bound)?, String::new())
    } else if let Some(bound) = base.strip_prefix("wstring<=") {
        (FIELD_TYPE_BOUNDED_WSTRING, number(bound)?, String::new())
    } else if base == "string" {
        (FIELD_TYPE_STRING, 0, String::new())
    } else if base == "wstring" {
        (FIELD_TYPE_WSTRING, 0, String::new())
    } else {
        (NESTED_TYPE, 0, qualified(base, package))
    };
    let capacity = match array {
        None => 0,
        Some("") => {
            id += UNBOUNDED_SEQUENCE_OFFSET;
            0
        }
        Some(b) => match b.strip_prefix("<=") {
            Some(n) => {
                id += BOUNDED_SEQUENCE_OFFSET;
                number(n)?
            }
            None => {
                id += ARRAY_OFFSET;
                number(b)?
            }
        },
    };
    Ok(FieldType {
        type_id: id,
        capacity,
        string_capacity,
        nested_type_name: nested,
    })
}

/// The fields of one `.msg` text (constants and comments left out).
fn parse_fields(text: &str, type_name: &str) -> Result<Vec<Field>> {
    let package = type_name.split('/').next().unwrap_or_default();
    let mut fields = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or_default().trim();
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            continue;
        };
        // `uint8 NAME=0` and `uint8 NAME = 0` are constants.
        if name.contains('=') || parts.next() == Some("=") {
            continue;
        }
        fields.push(Field {
            name: name.to_string(),
            kind: parse_type(ty, package, type_name)?,
        });
    }
    Ok(fields)
}

/// Every type a `ros2msg` schema defines, by its qualified name; the first is `type_name`.
fn parse_definitions(type_name: &str, definition: &str) -> Result<BTreeMap<String, Vec<Field>>> {
    let mut types = BTreeMap::new();
    for (i, block) in definition.split(DEFINITION_SEPARATOR).enumerate() {
        let block = block.trim_start_matches('\n');
        let (name, body) = if i == 0 {
            (type_name.to_string(), block)
        } else {
            let (first, body) = block.split_once('\n').unwrap_or((block, ""));
            let name = first
                .strip_prefix("MSG: ")
                .ok_or_else(|| bad(type_name, format!("a definition starts with '{first}', not 'MSG: '")))?;
            let package = name.split('/').next().unwrap_or_default();
            (qualified(name.trim(), package), body)
        };
        let fields = parse_fields(body, &name)?;
        types.insert(name, fields);
    }
    Ok(types)
}

/// JSON of a string, as Python's `json.dumps` with `ensure_ascii` writes it.
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    out.push_str(&format!("\\u{u:04x}"));
                }
            }
        }
    }
    out.push('"');
    out
}

fn individual_json(name: &str, fields: &[Field]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_string(&f.name),
                f.kind.type_id,
                f.kind.capacity,
                f.kind.string_capacity,
                json_string(&f.kind.nested_type_name)
            )
        })
        .collect();
    format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_string(name),
        fields.join(", ")
    )
}

/// The hashed representation of `type_name`'s description: the type, then the types it uses
/// (directly or not), sorted by name.
fn hashable_json(type_name: &str, definition: &str) -> Result<String> {
    let types = parse_definitions(type_name, definition)?;
    let main = types
        .get(type_name)
        .ok_or_else(|| bad(type_name, "no definition".into()))?;
    let mut used = std::collections::BTreeSet::new();
    let mut todo: Vec<&str> = vec![type_name];
    while let Some(t) = todo.pop() {
        let fields = types
            .get(t)
            .ok_or_else(|| bad(type_name, format!("uses {t}, which the definition lacks")))?;
        for f in fields {
            let n = f.kind.nested_type_name.as_str();
            if !n.is_empty() && used.insert(n.to_string()) {
                todo.push(n);
            }
        }
    }
    let referenced: Vec<String> = used.iter().map(|n| individual_json(n, &types[n])).collect();
    Ok(format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        individual_json(type_name, main),
        referenced.join(", ")
    ))
}

/// The RIHS01 hash of the type `type_name` defined by `definition` (a `ros2msg` schema).
pub fn rihs01(type_name: &str, definition: &str) -> Result<String> {
    let json = hashable_json(type_name, definition)?;
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("{RIHS01_PREFIX}{hex}"))
}

/// The RIHS01 hash of a message type.
pub fn type_hash<M: RosMessage>() -> Result<String> {
    rihs01(M::TYPE_NAME, M::DEFINITION)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{dependency, foxglove, header_definitions, quaternion_definition, sensor, vision};

    /// rmw_zenoh's design document gives this hash for `std_msgs/msg/String`.
    #[test]
    fn the_test_vector_of_rmw_zenoh() {
        assert_eq!(
            rihs01("std_msgs/msg/String", "string data\n").unwrap(),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
    }

    /// A published hash with nested types and fixed arrays: `sensor_msgs/msg/Imu` as rmw_zenoh
    /// keys carry it (Jazzy).
    #[test]
    fn the_hash_of_sensor_msgs_imu() {
        let imu = concat!(
            "std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
",
            header_definitions!(),
            quaternion_definition!(),
            dependency!("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n")
        );
        assert_eq!(
            rihs01("sensor_msgs/msg/Imu", imu).unwrap(),
            "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"
        );
    }

    #[test]
    fn types_parse_to_their_ids() {
        let f = |t| parse_type(t, "p", "p/msg/T").unwrap();
        assert_eq!((f("float64[9]").type_id, f("float64[9]").capacity), (11 + 48, 9));
        assert_eq!(f("uint8[]").type_id, 3 + 144);
        assert_eq!((f("string<=5").type_id, f("string<=5").string_capacity), (21, 5));
        assert_eq!(
            (f("Point[<=3]").type_id, f("Point[<=3]").nested_type_name.as_str()),
            (1 + 96, "p/msg/Point")
        );
        assert!(parse_type("float64[x]", "p", "p/msg/T").is_err());
    }

    #[test]
    fn every_type_we_send_or_read_has_a_hash_and_its_dependencies() {
        for (name, hash) in [
            ("Image", type_hash::<sensor::Image>()),
            ("CompressedImage", type_hash::<sensor::CompressedImage>()),
            ("CameraInfo", type_hash::<sensor::CameraInfo>()),
            ("Detection2DArray", type_hash::<vision::Detection2DArray>()),
            ("Detection3DArray", type_hash::<vision::Detection3DArray>()),
            ("ImageAnnotations", type_hash::<foxglove::ImageAnnotations>()),
        ] {
            let hash = hash.unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(hash.len(), RIHS01_PREFIX.len() + 64, "{name}");
        }
        // A definition missing a type it uses is an error, not a wrong hash.
        assert!(rihs01("a/msg/A", "a/B b\n").is_err());
    }
}
