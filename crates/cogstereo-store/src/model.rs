//! The values the store takes and gives: sessions to learn, and what a knowledge base holds.

use crate::error::StoreError;
use cogstereo::cognition::Node;
use cogstereo::features::{FeatureConfig, FeatureVector};
use cogstereo::Rect;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt;
use std::time::{SystemTime, UNIX_EPOCH};

/// The longest label accepted, in characters: labels are names, not documents.
pub const MAX_LABEL_CHARS: usize = 200;

/// The number of hex digits of a sample's SHA-256 content hash.
pub const CONTENT_HASH_HEX_LEN: usize = 64;

/// The database id of a training session, the handle for `forget --session ID`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SessionId(pub i64);

impl fmt::Display for SessionId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// A moment, in milliseconds since the Unix epoch (UTC). Displayed and serialised as RFC 3339.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Timestamp(pub i64);

impl Timestamp {
    /// The current time; a clock before 1970 reads as the epoch.
    pub fn now() -> Self {
        let ms = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| i64::try_from(d.as_millis()).unwrap_or(i64::MAX))
            .unwrap_or(0);
        Timestamp(ms)
    }

    pub const fn unix_ms(self) -> i64 {
        self.0
    }
}

const MS_PER_DAY: i64 = 86_400_000;

impl fmt::Display for Timestamp {
    /// RFC 3339 in UTC with milliseconds, e.g. `2024-05-01T12:00:00.123Z`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let days = self.0.div_euclid(MS_PER_DAY);
        let ms_of_day = self.0.rem_euclid(MS_PER_DAY);
        let (y, m, d) = civil_from_days(days);
        let secs = ms_of_day / 1000;
        write!(
            f,
            "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z",
            secs / 3600,
            secs / 60 % 60,
            secs % 60,
            ms_of_day % 1000
        )
    }
}

impl Serialize for Timestamp {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Howard Hinnant's `civil_from_days`: the proleptic Gregorian date of a day count from 1970-01-01.
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// Where one sample of a session came from, and its feature vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleProvenance {
    /// The image's path as given when learning (or any description of the source).
    pub source: String,
    /// The sample's rectangle in the image; `None` is the whole image.
    pub crop: Option<Rect>,
    /// SHA-256 of the image file's bytes, lowercase hex (see [`content_hash`]).
    pub content_hash: String,
    /// The sample's feature vector F_j.
    pub features: FeatureVector,
}

/// One training session to learn: the committed node and the samples it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct NewSession {
    pub label: String,
    /// The preset's name, kept as provenance.
    pub preset: String,
    /// How the features were computed; the knowledge base refuses a different one.
    pub features: FeatureConfig,
    pub node: Node,
    /// A counter-example: the samples are "not this label".
    pub negative: bool,
    pub samples: Vec<SampleProvenance>,
}

/// A sample's provenance as stored (its vector is left out of listings).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredSample {
    pub source: String,
    pub crop: Option<Rect>,
    pub content_hash: String,
    pub created: Timestamp,
}

/// One stored session and its node.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionInfo {
    pub id: SessionId,
    /// A stable id that survives export, import and merge, so that a session is never merged twice.
    pub uid: String,
    pub created: Timestamp,
    pub preset: String,
    pub features: FeatureConfig,
    pub negative: bool,
    pub node: Node,
    pub samples: Vec<StoredSample>,
}

/// One entity with its sessions, in the order learnt.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EntityInfo {
    pub label: String,
    pub created: Timestamp,
    pub notes: String,
    pub sessions: Vec<SessionInfo>,
}

impl EntityInfo {
    /// The positive sessions (nodes of the cognizer).
    pub fn positive(&self) -> impl Iterator<Item = &SessionInfo> {
        self.sessions.iter().filter(|s| !s.negative)
    }

    /// The counter-example sessions.
    pub fn negative(&self) -> impl Iterator<Item = &SessionInfo> {
        self.sessions.iter().filter(|s| s.negative)
    }
}

/// Counts and settings of a whole knowledge base.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    pub schema_version: i64,
    pub entities: u64,
    pub sessions: u64,
    pub negative_sessions: u64,
    pub samples: u64,
    /// The feature configuration every node was learnt with; `None` while empty.
    pub features: Option<FeatureConfig>,
    /// The vector length of the nodes; `None` while empty.
    pub dimension: Option<usize>,
    pub presets: Vec<String>,
    /// Bytes of the database file and its write-ahead log.
    pub file_bytes: u64,
    pub first_learnt: Option<Timestamp>,
    pub last_learnt: Option<Timestamp>,
}

/// SHA-256 of `bytes` as lowercase hex: the content hash of a sample's image file.
pub fn content_hash(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    use fmt::Write;
    bytes.iter().fold(String::with_capacity(2 * bytes.len()), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// Checks a label: non-empty, printable, no surrounding white space, at most [`MAX_LABEL_CHARS`],
/// not [`cogstereo::cognition::BACKGROUND_LABEL`].
pub fn validate_label(label: &str) -> Result<(), StoreError> {
    let reason = if label.is_empty() {
        Some("it is empty")
    } else if label.trim() != label {
        Some("it starts or ends with white space")
    } else if label.chars().any(char::is_control) {
        Some("it contains control characters")
    } else if label.chars().count() > MAX_LABEL_CHARS {
        Some("it is longer than 200 characters")
    } else if label == cogstereo::cognition::BACKGROUND_LABEL {
        Some("it is reserved for what no taught label is (its detections are never reported)")
    } else {
        None
    };
    match reason {
        Some(reason) => Err(StoreError::InvalidLabel {
            label: label.to_string(),
            reason,
        }),
        None => Ok(()),
    }
}

/// Checks that a session is whole and consistent before anything is written: the node's vector
/// has the configuration's length and finite values, sigma is positive, the sample count matches
/// and every sample's vector is finite and of the same length. Learn and import both use it, so a
/// knowledge base only ever holds sessions that recognition can use.
pub(crate) fn validate_session<'a>(
    label: &str,
    features: &FeatureConfig,
    node: &Node,
    samples: impl ExactSizeIterator<Item = (&'a FeatureVector, &'a str)>,
) -> Result<(), StoreError> {
    validate_label(label)?;
    let bad = |reason: String| StoreError::InvalidSession {
        label: label.to_string(),
        reason,
    };
    let dim = features.len();
    if node.centre.len() != dim {
        return Err(bad(format!(
            "the node's centre has {} values, but {} gives {dim}",
            node.centre.len(),
            features
        )));
    }
    check_finite(&node.centre)
        .map_err(|i| bad(format!("the node's centre has a NaN or infinite value at index {i}")))?;
    if !(node.sigma.is_finite() && node.sigma > 0.0) {
        return Err(bad(format!("sigma is {}, not a positive finite number", node.sigma)));
    }
    if !(node.cosine_spread.is_finite() && node.cosine_spread >= 0.0) {
        return Err(bad(format!(
            "cosine_spread is {}, not a finite number >= 0",
            node.cosine_spread
        )));
    }
    if samples.len() == 0 {
        return Err(bad("it has no samples".into()));
    }
    if node.samples != samples.len() {
        return Err(bad(format!(
            "the node counts {} samples, but {} are given",
            node.samples,
            samples.len()
        )));
    }
    for (j, (v, hash)) in samples.enumerate() {
        if v.len() != dim {
            return Err(bad(format!(
                "sample {j} has {} feature values, expected {dim}",
                v.len()
            )));
        }
        check_finite(v).map_err(|i| bad(format!("sample {j} has a NaN or infinite value at index {i}")))?;
        if hash.len() != CONTENT_HASH_HEX_LEN || !hash.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
        {
            return Err(bad(format!(
                "sample {j}'s content hash '{hash}' is not 64 lowercase hex digits"
            )));
        }
    }
    Ok(())
}

/// The index of the first non-finite value, if any.
fn check_finite(v: &FeatureVector) -> Result<(), usize> {
    match v.0.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(i),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_format_as_rfc3339() {
        assert_eq!(Timestamp(0).to_string(), "1970-01-01T00:00:00.000Z");
        assert_eq!(Timestamp(951_782_400_123).to_string(), "2000-02-29T00:00:00.123Z");
        assert_eq!(Timestamp(1_714_565_045_007).to_string(), "2024-05-01T12:04:05.007Z");
        assert_eq!(Timestamp(-1).to_string(), "1969-12-31T23:59:59.999Z");
    }

    #[test]
    fn content_hash_is_sha256_hex() {
        assert_eq!(
            content_hash(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn labels_are_checked() {
        assert!(validate_label("red buoy").is_ok());
        let reserved = validate_label("background").unwrap_err().to_string();
        assert!(
            reserved.contains("'background'") && reserved.contains("reserved"),
            "{reserved}"
        );
        for bad in ["", " x", "x ", "a\nb", &"x".repeat(MAX_LABEL_CHARS + 1)] {
            assert!(validate_label(bad).is_err(), "{bad:?}");
        }
    }
}
