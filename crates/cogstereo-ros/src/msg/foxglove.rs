//! `foxglove_msgs/msg/ImageAnnotations`: boxes and labels Foxglove draws over an image.

use super::{dependency, time_definition, RosMessage, Time};
use crate::cdr::{Seq, Text};
use serde::{Deserialize, Serialize};

/// `foxglove_msgs/msg/Point2`, in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point2 {
    pub x: f64,
    pub y: f64,
}

/// `foxglove_msgs/msg/Color`, each channel 0..1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

/// `foxglove_msgs/msg/CircleAnnotation`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CircleAnnotation {
    pub timestamp: Time,
    pub position: Point2,
    pub diameter: f64,
    pub thickness: f64,
    pub fill_color: Color,
    pub outline_color: Color,
}

/// `PointsAnnotation.type`: a closed polygon.
pub const LINE_LOOP: u8 = 2;

/// `foxglove_msgs/msg/PointsAnnotation`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PointsAnnotation {
    pub timestamp: Time,
    /// One of the message's constants ([`LINE_LOOP`] for a box).
    #[serde(rename = "type")]
    pub kind: u8,
    pub points: Seq<Point2>,
    pub outline_color: Color,
    pub outline_colors: Seq<Color>,
    pub fill_color: Color,
    pub thickness: f64,
}

/// `foxglove_msgs/msg/TextAnnotation`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TextAnnotation {
    pub timestamp: Time,
    pub position: Point2,
    pub text: Text,
    pub font_size: f64,
    pub text_color: Color,
    pub background_color: Color,
}

/// `foxglove_msgs/msg/ImageAnnotations`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ImageAnnotations {
    pub circles: Seq<CircleAnnotation>,
    pub points: Seq<PointsAnnotation>,
    pub texts: Seq<TextAnnotation>,
}

impl RosMessage for ImageAnnotations {
    const TYPE_NAME: &'static str = "foxglove_msgs/msg/ImageAnnotations";
    const DEFINITION: &'static str = concat!(
        "foxglove_msgs/CircleAnnotation[] circles
foxglove_msgs/PointsAnnotation[] points
foxglove_msgs/TextAnnotation[] texts
================================================================================
MSG: foxglove_msgs/CircleAnnotation
builtin_interfaces/Time timestamp
foxglove_msgs/Point2 position
float64 diameter
float64 thickness
foxglove_msgs/Color fill_color
foxglove_msgs/Color outline_color
================================================================================
MSG: foxglove_msgs/PointsAnnotation
builtin_interfaces/Time timestamp
uint8 UNKNOWN=0
uint8 POINTS=1
uint8 LINE_LOOP=2
uint8 LINE_STRIP=3
uint8 LINE_LIST=4
uint8 type
foxglove_msgs/Point2[] points
foxglove_msgs/Color outline_color
foxglove_msgs/Color[] outline_colors
foxglove_msgs/Color fill_color
float64 thickness
================================================================================
MSG: foxglove_msgs/TextAnnotation
builtin_interfaces/Time timestamp
foxglove_msgs/Point2 position
string text
float64 font_size
foxglove_msgs/Color text_color
foxglove_msgs/Color background_color
",
        dependency!("foxglove_msgs/Point2", "float64 x\nfloat64 y\n"),
        dependency!("foxglove_msgs/Color", "float64 r\nfloat64 g\nfloat64 b\nfloat64 a\n"),
        time_definition!()
    );
}
