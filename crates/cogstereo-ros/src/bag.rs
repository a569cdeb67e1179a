//! A ROS 2 bag in MCAP as a stereo source: the left and right image topics paired by header
//! stamp, nearest within half a frame period, and the calibration from the `camera_info` topics
//! beside them when the bag has them (`/cam0/image_raw` has `/cam0/camera_info`), else the
//! caller's.
//!
//! The bag is read once, when it is opened, record by record from the file (mcap's streaming
//! reader, so a corrupt record length is an error, not an allocation): each image message is
//! decoded from CDR then and turned into pixels when the stream asks for its frame. A message that does not decode keeps
//! its MCAP log time, so its frame is still paired, then skipped with the reason.

use crate::error::{Result, RosError};
use crate::image::{decode_image_message, ImageKind, ImageMessage};
use crate::msg::sensor::CameraInfo;
use crate::msg::{Header, RosMessage, Time};
use crate::{cdr, RosError as E};
use cogstereo::geometry::{stereo_from_ros, CameraInfoFields, RosCamera, StereoRig};
use cogstereo::image::ImageLimits;
use cogstereo::ColorImage;
use cogstereo_stream::{FrameEntry, FrameReader, SkipReason, Source, SourceKind};
use std::collections::BTreeMap;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// Nanoseconds per second.
const NS_PER_S: f64 = 1e9;

/// Bytes per pixel of the widest image encoding a bag may hold (rgba8, bgra8).
const MAX_BYTES_PER_PIXEL: u64 = 4;

/// Room in one record beyond its pixels: the message's header, encoding and frame id.
const RECORD_SLACK_BYTES: u64 = 1 << 20;

/// The longest MCAP record read from a bag (a message, in or out of a chunk): one image at the
/// pipeline's pixel limit ([`ImageLimits::current`], `--max-pixels`), and its header. A record
/// that claims more is an error naming its length before anything is allocated for it.
fn record_length_limit() -> usize {
    let bytes = ImageLimits::current()
        .max_pixels
        .saturating_mul(MAX_BYTES_PER_PIXEL)
        .saturating_add(RECORD_SLACK_BYTES);
    usize::try_from(bytes).unwrap_or(usize::MAX)
}

/// The most bytes asked of the file at once. A record's claimed length is untrusted until its
/// bytes come, so the buffer grows with what is read, never with the claim.
const READ_BYTES: usize = 1 << 20;

/// The messages of an MCAP file, read from `source` one record at a time under
/// [`record_length_limit`], [`READ_BYTES`] at a time (mcap's own `io::MessageReader` asks for a
/// whole claimed record at once and zero-fills a buffer of that size before reading).
struct Messages<R> {
    source: R,
    reader: mcap::sans_io::MessageReader,
    done: bool,
}

fn messages<R: Read>(source: R) -> Messages<R> {
    let options = mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(record_length_limit());
    Messages {
        source,
        reader: mcap::sans_io::MessageReader::new_with_options(options),
        done: false,
    }
}

impl<R: Read> Iterator for Messages<R> {
    /// A message, or why the file cannot be read on.
    type Item = std::result::Result<mcap::Message<'static>, String>;

    fn next(&mut self) -> Option<Self::Item> {
        use mcap::sans_io::MessageReadEvent;
        if self.done {
            return None;
        }
        loop {
            // mcap 0.26 panics on some malformed records (the fuzzer's findings, kept in
            // tests/fuzz_regressions.rs): an attachment shorter than its header slices out of
            // range; a chunk's inner record longer than the chunk overflows a subtraction. The
            // bag is then an error like any other malformed record (docs/security.md).
            let event = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.reader.next_event())) {
                Ok(Some(event)) => event,
                Ok(None) => break,
                Err(_) => {
                    self.done = true;
                    return Some(Err(MALFORMED_RECORD.into()));
                }
            };
            match event {
                Ok(MessageReadEvent::ReadRequest(need)) => {
                    let buffer = self.reader.insert(need.clamp(1, READ_BYTES));
                    let read = loop {
                        match self.source.read(buffer) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => {
                                self.done = true;
                                return Some(Err(e.to_string()));
                            }
                        }
                    };
                    self.reader.notify_read(read);
                }
                Ok(MessageReadEvent::Message(message)) => return Some(Ok(message)),
                Err(e) => {
                    self.done = true;
                    return Some(Err(mcap_reason(e)));
                }
            }
        }
        self.done = true;
        None
    }
}

/// The image topics of the two cameras.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StereoTopics {
    pub left: String,
    pub right: String,
}

/// Where the bag's calibration came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CalibrationOrigin {
    /// The `camera_info` topics of the bag.
    CameraInfo,
    /// The caller's (`--calib`), which replaces the bag's.
    Given,
    /// Neither: no 3D.
    None,
}

/// A bag opened as a stream source.
#[derive(Debug)]
pub struct OpenBag {
    pub source: Source,
    /// Each listed frame's left header (stamp and frame id), for the results written back.
    pub headers: Vec<Header>,
    pub calibration: CalibrationOrigin,
}

/// One image message of a topic: its stamp and the message, or why it does not decode.
#[derive(Debug)]
struct Stamped {
    stamp: i64,
    message: std::result::Result<ImageMessage, String>,
}

/// What the bag holds on the topics that matter.
#[derive(Default)]
struct Contents {
    /// Every topic and its type, for the error that names them.
    topics: BTreeMap<String, String>,
    left: Vec<Stamped>,
    right: Vec<Stamped>,
    info: [Option<CameraInfo>; 2],
}

/// The `camera_info` topic beside an image topic: the same namespace.
pub fn camera_info_topic(image_topic: &str) -> String {
    match image_topic.rsplit_once('/') {
        Some((ns, _)) => format!("{ns}/camera_info"),
        None => "camera_info".into(),
    }
}

/// Why a bag could not be read on after the mcap crate panicked on a record.
const MALFORMED_RECORD: &str = "a malformed record (mcap's reader panicked on it)";

/// An mcap error as the bag's error says it: a record over the length limit names the limit.
fn mcap_reason(e: mcap::McapError) -> String {
    match e {
        mcap::McapError::RecordTooLarge { .. } | mcap::McapError::ChunkTooLarge(_) => format!(
            "{e} bytes; the limit is {} bytes, one image at the pixel limit (--max-pixels)",
            record_length_limit()
        ),
        e => e.to_string(),
    }
}

fn mcap_error(path: &Path, reason: String) -> RosError {
    E::Mcap {
        path: path.into(),
        reason,
    }
}

/// Reads the messages of `topics` (and their `camera_info`) from an MCAP file.
fn read_contents(path: &Path, source: impl Read, topics: &StereoTopics) -> Result<Contents> {
    let info_topics = [camera_info_topic(&topics.left), camera_info_topic(&topics.right)];
    let mut c = Contents::default();
    for message in messages(source) {
        let message = message.map_err(|e| mcap_error(path, e))?;
        let topic = message.channel.topic.as_str();
        let type_name = message.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        c.topics
            .entry(topic.to_string())
            .or_insert_with(|| type_name.to_string());
        let side = if topic == topics.left {
            Some(&mut c.left)
        } else if topic == topics.right {
            Some(&mut c.right)
        } else {
            None
        };
        if let Some(list) = side {
            let kind = ImageKind::of(type_name).ok_or_else(|| E::NotAnImageTopic {
                path: path.into(),
                topic: topic.to_string(),
                type_name: type_name.to_string(),
            })?;
            let decoded = decode_image_message(&message.data, kind).map_err(|e| e.to_string());
            let stamp = match &decoded {
                Ok(m) => m.header().stamp.as_nanos(),
                Err(_) => message.log_time as i64,
            };
            list.push(Stamped {
                stamp,
                message: decoded,
            });
        } else if let Some(i) = info_topics.iter().position(|t| t == topic) {
            if c.info[i].is_none() && type_name.replace("/msg/", "/") == "sensor_msgs/CameraInfo" {
                // A camera_info that does not decode leaves the calibration to the caller.
                c.info[i] = cdr::decode::<CameraInfo>(&message.data, CameraInfo::TYPE_NAME).ok();
            }
        }
    }
    Ok(c)
}

/// The topics as a list for an error: `name (type)`.
fn list_topics(topics: &BTreeMap<String, String>) -> String {
    if topics.is_empty() {
        return "none (the bag has no messages)".into();
    }
    topics
        .iter()
        .map(|(t, ty)| format!("{t} ({ty})"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The fields of a `CameraInfo` message for the calibration readers.
pub fn camera_info_fields(m: &CameraInfo) -> CameraInfoFields<'_> {
    CameraInfoFields {
        width: m.width as usize,
        height: m.height as usize,
        distortion_model: &m.distortion_model.0,
        d: &m.d.0,
        k: &m.k,
        r: &m.r,
        p: &m.p,
    }
}

/// The rig of a left and a right `CameraInfo`.
pub fn rig_from_camera_info(left: &CameraInfo, right: &CameraInfo) -> std::result::Result<StereoRig, String> {
    let l = RosCamera::from_fields(&camera_info_fields(left)).map_err(|e| format!("left: {e}"))?;
    let r = RosCamera::from_fields(&camera_info_fields(right)).map_err(|e| format!("right: {e}"))?;
    stereo_from_ros(l, r)
}

/// The median gap between consecutive stamps; `None` with fewer than two.
fn frame_period(stamps: &[i64]) -> Option<i64> {
    let mut gaps: Vec<i64> = stamps.windows(2).map(|w| w[1] - w[0]).filter(|g| *g > 0).collect();
    gaps.sort_unstable();
    gaps.get(gaps.len() / 2).copied()
}

/// For each left stamp, the index of the right stamp nearest to it within half a period
/// (`period` none: only an equal stamp pairs).
fn pair_by_stamp(left: &[i64], right: &[i64], period: Option<i64>) -> Vec<Option<usize>> {
    let mut order: Vec<usize> = (0..right.len()).collect();
    order.sort_by_key(|&i| right[i]);
    let tolerance = period.map_or(0, |p| p / 2);
    left.iter()
        .map(|&t| {
            let at = order.partition_point(|&i| right[i] < t);
            [at.checked_sub(1), Some(at)]
                .into_iter()
                .flatten()
                .filter_map(|k| order.get(k).copied())
                .min_by_key(|&i| (right[i] - t).abs())
                .filter(|&i| (right[i] - t).abs() <= tolerance)
        })
        .collect()
}

/// The frames of a bag, read on demand by the stream.
#[derive(Debug)]
struct BagFrames {
    left: Vec<Stamped>,
    right: Vec<Stamped>,
    /// Per listed frame, its left and right message.
    pairs: Vec<(usize, usize)>,
}

impl FrameReader for BagFrames {
    fn frame(&mut self, index: usize) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
        let &(l, r) = self
            .pairs
            .get(index)
            .ok_or_else(|| SkipReason::Failed(format!("the bag has no frame {index}")))?;
        let image = |s: &Stamped, side: &str| {
            let m = s
                .message
                .as_ref()
                .map_err(|e| SkipReason::Unreadable(format!("{side} image: {e}")))?;
            m.to_color()
                .map_err(|e| SkipReason::Unreadable(format!("{side} image: {e}")))
        };
        let (left, right) = (image(&self.left[l], "left")?, image(&self.right[r], "right")?);
        left.check_same_size(&right)
            .map_err(|e| SkipReason::SizeMismatch(e.to_string()))?;
        Ok((left, right))
    }
}

/// Opens the bag at `path` as a stereo source of `topics`. `calibration`, when given, replaces
/// the bag's `camera_info`. A bag without either topic is one error naming the topics it has.
pub fn open(path: &Path, topics: &StereoTopics, calibration: Option<StereoRig>) -> Result<OpenBag> {
    let file = std::fs::File::open(path).map_err(|e| E::Io {
        path: path.into(),
        reason: e.to_string(),
    })?;
    let c = read_contents(path, BufReader::new(file), topics)?;
    for (topic, list) in [(&topics.left, &c.left), (&topics.right, &c.right)] {
        if list.is_empty() {
            return Err(E::MissingTopic {
                path: path.into(),
                missing: topic.clone(),
                present: list_topics(&c.topics),
            });
        }
    }
    let (rig, origin) = match (calibration, &c.info) {
        (Some(rig), _) => (Some(rig), CalibrationOrigin::Given),
        (None, [Some(l), Some(r)]) => {
            let rig = rig_from_camera_info(l, r).map_err(|reason| E::CameraInfo {
                path: path.into(),
                topic: camera_info_topic(&topics.left),
                reason,
            })?;
            (Some(rig), CalibrationOrigin::CameraInfo)
        }
        (None, _) => (None, CalibrationOrigin::None),
    };
    Ok(assemble(path, c, rig, origin))
}

/// The stream's frames from the two topics' messages.
fn assemble(path: &Path, c: Contents, rig: Option<StereoRig>, origin: CalibrationOrigin) -> OpenBag {
    let lstamps: Vec<i64> = c.left.iter().map(|s| s.stamp).collect();
    let rstamps: Vec<i64> = c.right.iter().map(|s| s.stamp).collect();
    let partners = pair_by_stamp(&lstamps, &rstamps, frame_period(&lstamps));
    let first = lstamps.first().copied().unwrap_or(0);
    let (mut frames, mut pairs, mut headers) = (Vec::new(), Vec::new(), Vec::new());
    let mut previous: Option<i64> = None;
    for (li, (stamp, partner)) in lstamps.iter().zip(&partners).enumerate() {
        let problem = match (previous, partner) {
            (Some(p), _) if *stamp <= p => Some(SkipReason::TimeBackwards {
                previous_ns: p,
                this_ns: *stamp,
            }),
            (_, None) => Some(SkipReason::NoPartner(format!(
                "no right image within half a frame period of {stamp} ns"
            ))),
            _ => None,
        };
        if !matches!(problem, Some(SkipReason::TimeBackwards { .. })) {
            previous = Some(*stamp);
        }
        let header = match &c.left[li].message {
            Ok(m) => m.header().clone(),
            Err(_) => Header {
                stamp: Time::from_nanos(*stamp),
                ..Header::default()
            },
        };
        frames.push(FrameEntry {
            index: frames.len(),
            time: Some((stamp - first) as f64 / NS_PER_S),
            left: path.to_path_buf(),
            right: path.to_path_buf(),
            problem,
        });
        pairs.push((li, partner.unwrap_or(0)));
        headers.push(header);
    }
    let reader = BagFrames {
        left: c.left,
        right: c.right,
        pairs,
    };
    OpenBag {
        source: Source::from_reader(SourceKind::RosBag, PathBuf::from(path), frames, rig, reader),
        headers,
        calibration: origin,
    }
}

/// Whether `path` names an MCAP file (by its extension).
pub fn is_mcap(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// The most image messages [`decode_mcap_images`] decodes.
const MAX_FUZZ_IMAGES: usize = 16;

/// Decodes the image messages of an MCAP file held in memory, each to the pipeline's image:
/// the entry point of the `mcap_image` fuzzer. The file must parse; each image gives its own
/// result.
pub fn decode_mcap_images(bytes: &[u8]) -> Result<Vec<Result<ColorImage>>> {
    let path = Path::new("<memory>");
    let mut out = Vec::new();
    for message in messages(bytes).take(MAX_FUZZ_IMAGES) {
        let message = message.map_err(|e| mcap_error(path, e))?;
        let type_name = message.channel.schema.as_ref().map_or("", |s| s.name.as_str());
        if let Some(kind) = ImageKind::of(type_name) {
            out.push(decode_image_message(&message.data, kind).and_then(|m| m.to_color()));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_pair_nearest_within_half_a_period() {
        let left = [0, 100, 200, 300];
        // 100 has a partner 40 away, 200 none nearer than 60, 300 an exact one.
        let right = [2, 140, 260, 300];
        let p = pair_by_stamp(&left, &right, frame_period(&left));
        assert_eq!(p, vec![Some(0), Some(1), None, Some(3)]);
        assert_eq!(frame_period(&[5]), None);
        assert_eq!(pair_by_stamp(&[5], &[5], None), vec![Some(0)]);
    }

    #[test]
    fn the_camera_info_topic_sits_beside_the_image_topic() {
        assert_eq!(camera_info_topic("/cam0/image_raw"), "/cam0/camera_info");
        assert_eq!(camera_info_topic("image"), "camera_info");
    }
}
