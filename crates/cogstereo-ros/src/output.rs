//! `--mcap-out`: the detections of every frame written to an MCAP file that Foxglove and rerun
//! open, in `ros2msg` schemas with CDR messages (as `ros2 bag record` writes them).

use crate::cdr;
use crate::convert::{annotations, detections_2d, detections_3d};
use crate::error::{Result, RosError};
use crate::msg::foxglove::ImageAnnotations;
use crate::msg::vision::{Detection2DArray, Detection3DArray};
use crate::msg::{Header, RosMessage};
use cogstereo_stream::TrackedDetection;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The topics cogstereo publishes on (the node) and writes (`--mcap-out`).
pub const DETECTIONS_3D_TOPIC: &str = "/cogstereo/detections";
pub const DETECTIONS_2D_TOPIC: &str = "/cogstereo/detections_2d";
pub const ANNOTATIONS_TOPIC: &str = "/cogstereo/annotations";

/// The schema encoding of ROS 2 message definitions, and the message encoding of CDR.
const SCHEMA_ENCODING: &str = "ros2msg";
const MESSAGE_ENCODING: &str = "cdr";
/// The profile of a ROS 2 MCAP file.
const PROFILE: &str = "ros2";

/// An MCAP file of detections being written.
pub struct McapOut {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    /// Channel ids of the 2D, 3D and annotation topics.
    channels: [u16; 3],
    sequence: u32,
}

impl McapOut {
    /// Creates `path` with its three channels.
    pub fn create(path: &Path) -> Result<Self> {
        let err = |e: &dyn std::fmt::Display| RosError::Write {
            path: path.into(),
            reason: e.to_string(),
        };
        let file = File::create(path).map_err(|e| err(&e))?;
        let mut writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .create(BufWriter::new(file))
            .map_err(|e| err(&e))?;
        let mut channel = |type_name: &str, definition: &str, topic: &str| -> Result<u16> {
            let schema = writer
                .add_schema(type_name, SCHEMA_ENCODING, definition.as_bytes())
                .map_err(|e| err(&e))?;
            writer
                .add_channel(schema, topic, MESSAGE_ENCODING, &BTreeMap::new())
                .map_err(|e| err(&e))
        };
        let channels = [
            channel(
                Detection2DArray::TYPE_NAME,
                Detection2DArray::DEFINITION,
                DETECTIONS_2D_TOPIC,
            )?,
            channel(
                Detection3DArray::TYPE_NAME,
                Detection3DArray::DEFINITION,
                DETECTIONS_3D_TOPIC,
            )?,
            channel(
                ImageAnnotations::TYPE_NAME,
                ImageAnnotations::DEFINITION,
                ANNOTATIONS_TOPIC,
            )?,
        ];
        Ok(Self {
            path: path.into(),
            writer,
            channels,
            sequence: 0,
        })
    }

    fn error(&self, e: impl std::fmt::Display) -> RosError {
        RosError::Write {
            path: self.path.clone(),
            reason: e.to_string(),
        }
    }

    /// Writes one frame's detections, stamped with its left image's header.
    pub fn write(&mut self, header: &Header, detections: &[TrackedDetection], focal_px: Option<f64>) -> Result<()> {
        let payloads = [
            cdr::encode(&detections_2d(header, detections), Detection2DArray::TYPE_NAME)?,
            cdr::encode(
                &detections_3d(header, detections, focal_px),
                Detection3DArray::TYPE_NAME,
            )?,
            cdr::encode(&annotations(header, detections), ImageAnnotations::TYPE_NAME)?,
        ];
        // Log time is the image's stamp, so the results line up with the bag they came from.
        let time = u64::try_from(header.stamp.as_nanos()).unwrap_or(0);
        for (channel_id, data) in self.channels.into_iter().zip(payloads) {
            let h = mcap::records::MessageHeader {
                channel_id,
                sequence: self.sequence,
                log_time: time,
                publish_time: time,
            };
            self.writer
                .write_to_known_channel(&h, &data)
                .map_err(|e| self.error(e))?;
        }
        self.sequence += 1;
        Ok(())
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<()> {
        self.writer.finish().map_err(|e| self.error(e))?;
        Ok(())
    }
}
