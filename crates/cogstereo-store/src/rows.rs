//! The one place that maps core values to table rows and back: [`Node`] to the `nodes` columns,
//! feature vectors to blobs, crop rectangles to four nullable columns.
//!
//! `Node` is expected to grow (a `degenerated` flag, an influence field...). Its fields with a
//! column of their own are listed in [`NODE_COLUMN_FIELDS`]; every other field is serialised into
//! the `extra` JSON column and read back from it through serde, so a new `Node` field is stored
//! and loaded without any change here (give it `#[serde(default)]` so that older rows still load).

use cogstereo::cognition::Node;
use cogstereo::features::FeatureVector;
use cogstereo::Rect;
use serde_json::{Map, Value};

/// Bytes of one `f64` in a vector blob (little-endian IEEE 754, so values round-trip exactly).
const F64_BYTES: usize = std::mem::size_of::<f64>();

/// The `Node` fields stored in their own columns; the serde names of the fields of [`NodeRow`].
pub(crate) const NODE_COLUMN_FIELDS: [&str; 4] = ["centre", "sigma", "samples", "cosine_spread"];

/// What `extra` holds when a node has no fields beyond the columns.
pub(crate) const EMPTY_EXTRA: &str = "{}";

/// A node as the `nodes` table holds it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct NodeRow {
    pub dim: i64,
    pub centre: Vec<u8>,
    pub sigma: f64,
    pub sample_count: i64,
    pub cosine_spread: f64,
    /// JSON object of the node's other fields.
    pub extra: String,
}

impl NodeRow {
    pub(crate) fn from_node(node: &Node) -> Result<Self, String> {
        let extra = match serde_json::to_value(node).map_err(|e| e.to_string())? {
            Value::Object(mut map) => {
                for field in NODE_COLUMN_FIELDS {
                    map.remove(field);
                }
                if map.is_empty() {
                    EMPTY_EXTRA.to_string()
                } else {
                    Value::Object(map).to_string()
                }
            }
            other => return Err(format!("a node serialises as {other}, not an object")),
        };
        Ok(Self {
            dim: to_i64(node.centre.len())?,
            centre: vector_to_blob(&node.centre),
            sigma: node.sigma,
            sample_count: to_i64(node.samples)?,
            cosine_spread: node.cosine_spread,
            extra,
        })
    }

    /// Rebuilds the node; the error says what in the row is wrong.
    pub(crate) fn into_node(self) -> Result<Node, String> {
        let centre = blob_to_vector(&self.centre, self.dim)?;
        let mut map = if self.extra == EMPTY_EXTRA {
            Map::new()
        } else {
            match serde_json::from_str(&self.extra) {
                Ok(Value::Object(map)) => map,
                Ok(_) | Err(_) => return Err(format!("its extra field is not a JSON object: {}", self.extra)),
            }
        };
        map.insert("centre".into(), Value::Array(Vec::new()));
        map.insert("sigma".into(), json_f64(self.sigma)?);
        map.insert("samples".into(), Value::from(self.sample_count));
        map.insert("cosine_spread".into(), json_f64(self.cosine_spread)?);
        let mut node: Node = serde_json::from_value(Value::Object(map)).map_err(|e| e.to_string())?;
        node.centre = centre;
        Ok(node)
    }
}

fn json_f64(x: f64) -> Result<Value, String> {
    serde_json::Number::from_f64(x)
        .map(Value::Number)
        .ok_or_else(|| format!("it holds the non-finite value {x}"))
}

fn to_i64(n: usize) -> Result<i64, String> {
    i64::try_from(n).map_err(|_| format!("{n} does not fit a database integer"))
}

/// A feature vector as a blob of little-endian `f64`s.
pub(crate) fn vector_to_blob(v: &FeatureVector) -> Vec<u8> {
    v.0.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The inverse of [`vector_to_blob`], checking the length against `dim` and that every value is
/// finite.
pub(crate) fn blob_to_vector(blob: &[u8], dim: i64) -> Result<FeatureVector, String> {
    if usize::try_from(dim).ok().and_then(|d| d.checked_mul(F64_BYTES)) != Some(blob.len()) {
        return Err(format!("a vector blob has {} bytes, not {dim} values", blob.len()));
    }
    let values = blob
        .chunks_exact(F64_BYTES)
        .map(|c| {
            let mut b = [0u8; F64_BYTES];
            b.copy_from_slice(c);
            f64::from_le_bytes(b)
        })
        .collect();
    FeatureVector::new(values).map_err(|e| e.to_string())
}

/// The crop columns `crop_x, crop_y, crop_w, crop_h`, all NULL for the whole image.
pub(crate) type CropColumns = [Option<i64>; 4];

pub(crate) fn crop_to_columns(crop: Option<Rect>) -> Result<CropColumns, String> {
    match crop {
        None => Ok([None; 4]),
        Some(r) => Ok([
            Some(to_i64(r.x)?),
            Some(to_i64(r.y)?),
            Some(to_i64(r.w)?),
            Some(to_i64(r.h)?),
        ]),
    }
}

pub(crate) fn crop_from_columns(c: CropColumns) -> Result<Option<Rect>, String> {
    match c {
        [None, None, None, None] => Ok(None),
        [Some(x), Some(y), Some(w), Some(h)] => {
            let u = |v: i64| usize::try_from(v).map_err(|_| format!("a crop value {v} is negative"));
            Ok(Some(Rect::new(u(x)?, u(y)?, u(w)?, u(h)?)))
        }
        _ => Err("a crop rectangle is partly NULL".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node() -> Node {
        Node {
            centre: FeatureVector(vec![1.5, -0.0, 1e-300, 123456.789]),
            sigma: 0.25,
            samples: 3,
            cosine_spread: 0.01,
            degenerated: false,
        }
    }

    #[test]
    fn node_round_trips_exactly() {
        let row = NodeRow::from_node(&node()).unwrap();
        assert_eq!(row.extra, EMPTY_EXTRA);
        assert_eq!(row.dim, 4);
        let back = row.into_node().unwrap();
        assert_eq!(back, node());
        assert!(back.centre.0[1].is_sign_negative());
    }

    #[test]
    fn node_fields_unknown_here_travel_in_extra() {
        // A field a newer core adds is kept in `extra` and handed back to serde; an older core
        // ignores it.
        let mut row = NodeRow::from_node(&node()).unwrap();
        row.extra = r#"{"influence": 2.0}"#.into();
        assert_eq!(row.into_node().unwrap(), node());
    }

    #[test]
    fn bad_rows_are_errors_not_panics() {
        let mut row = NodeRow::from_node(&node()).unwrap();
        row.dim = 5;
        assert!(row.clone().into_node().is_err());
        row.dim = -1;
        assert!(row.clone().into_node().is_err());
        let mut row = NodeRow::from_node(&node()).unwrap();
        row.extra = "[1]".into();
        assert!(row.into_node().is_err());
        let nan = vector_to_blob(&FeatureVector(vec![f64::NAN]));
        assert!(blob_to_vector(&nan, 1).is_err());
    }

    #[test]
    fn crops_map_to_columns() {
        let r = Some(Rect::new(1, 2, 3, 4));
        assert_eq!(crop_from_columns(crop_to_columns(r).unwrap()).unwrap(), r);
        assert_eq!(crop_from_columns(crop_to_columns(None).unwrap()).unwrap(), None);
        assert!(crop_from_columns([Some(1), None, None, None]).is_err());
        assert!(crop_from_columns([Some(-1), Some(0), Some(1), Some(1)]).is_err());
    }
}
