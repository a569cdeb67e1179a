//! `vision_msgs` (ROS 2, 4.x) and the `geometry_msgs` they use: what cogstereo publishes.

use super::{dependency, Array, Header, RosMessage};
use crate::cdr::{Seq, Text};
use serde::{Deserialize, Serialize};

/// `geometry_msgs/msg/Point`, also used for `Vector3`'s layout.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    /// The identity, as the message's default (`w = 1`).
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// The entries of a 6x6 covariance matrix.
pub const COVARIANCE_LEN: usize = 36;

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Array<COVARIANCE_LEN>,
}

/// `vision_msgs/msg/ObjectHypothesis`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectHypothesis {
    pub class_id: Text,
    pub score: f64,
}

/// `vision_msgs/msg/ObjectHypothesisWithPose`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ObjectHypothesisWithPose {
    pub hypothesis: ObjectHypothesis,
    pub pose: PoseWithCovariance,
}

/// `vision_msgs/msg/Point2D`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point2D {
    pub x: f64,
    pub y: f64,
}

/// `vision_msgs/msg/Pose2D`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2D {
    pub position: Point2D,
    pub theta: f64,
}

/// `vision_msgs/msg/BoundingBox2D`: centre and size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BoundingBox2D {
    pub center: Pose2D,
    pub size_x: f64,
    pub size_y: f64,
}

/// `vision_msgs/msg/BoundingBox3D`: centre and size in metres (`size` is a `Vector3`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BoundingBox3D {
    pub center: Pose,
    pub size: Point,
}

/// `vision_msgs/msg/Detection2D`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Detection2D {
    pub header: Header,
    pub results: Seq<ObjectHypothesisWithPose>,
    pub bbox: BoundingBox2D,
    pub id: Text,
}

/// `vision_msgs/msg/Detection3D`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Detection3D {
    pub header: Header,
    pub results: Seq<ObjectHypothesisWithPose>,
    pub bbox: BoundingBox3D,
    pub id: Text,
}

/// `vision_msgs/msg/Detection2DArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Detection2DArray {
    pub header: Header,
    pub detections: Seq<Detection2D>,
}

/// `vision_msgs/msg/Detection3DArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Detection3DArray {
    pub header: Header,
    pub detections: Seq<Detection3D>,
}

/// The definitions every detection uses after its own.
macro_rules! hypothesis_definitions {
    () => {
        concat!(
            $crate::msg::dependency!(
                "vision_msgs/ObjectHypothesisWithPose",
                "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n"
            ),
            $crate::msg::dependency!("vision_msgs/ObjectHypothesis", "string class_id\nfloat64 score\n"),
            $crate::msg::dependency!(
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose pose\nfloat64[36] covariance\n"
            ),
            $crate::msg::dependency!(
                "geometry_msgs/Pose",
                "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"
            ),
            $crate::msg::dependency!("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
            $crate::msg::quaternion_definition!()
        )
    };
}

/// A `vision_msgs/DetectionNDArray` definition for `$n` "2" or "3": the array, the detection,
/// its box (`$bbox` fields, `$bbox_deps` the types they use), then the hypotheses and the header.
macro_rules! detection_array_definition {
    ($n:literal, $bbox:literal, $bbox_deps:expr) => {
        concat!(
            "std_msgs/Header header\nvision_msgs/Detection",
            $n,
            "D[] detections\n",
            $crate::msg::dependency!(
                concat!("vision_msgs/Detection", $n, "D"),
                concat!(
                    "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\nvision_msgs/BoundingBox",
                    $n,
                    "D bbox\nstring id\n"
                )
            ),
            $crate::msg::dependency!(concat!("vision_msgs/BoundingBox", $n, "D"), $bbox),
            $bbox_deps,
            hypothesis_definitions!(),
            $crate::msg::header_definitions!()
        )
    };
}

impl RosMessage for Detection2DArray {
    const TYPE_NAME: &'static str = "vision_msgs/msg/Detection2DArray";
    const DEFINITION: &'static str = detection_array_definition!(
        "2",
        "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
        concat!(
            dependency!("vision_msgs/Pose2D", "vision_msgs/Point2D position\nfloat64 theta\n"),
            dependency!("vision_msgs/Point2D", "float64 x\nfloat64 y\n")
        )
    );
}

impl RosMessage for Detection3DArray {
    const TYPE_NAME: &'static str = "vision_msgs/msg/Detection3DArray";
    const DEFINITION: &'static str = detection_array_definition!(
        "3",
        "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n",
        dependency!("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n")
    );
}
