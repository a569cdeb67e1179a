//! cogstereo's detections as ROS 2 messages: `vision_msgs` Detection2DArray (boxes in the left
//! image) and Detection3DArray (points in the left camera's optical frame), and Foxglove's
//! ImageAnnotations (each box as a closed line with its label).

use crate::cdr::{Seq, Text};
use crate::msg::foxglove::{Color, ImageAnnotations, Point2, PointsAnnotation, TextAnnotation, LINE_LOOP};
use crate::msg::vision::{
    BoundingBox2D, BoundingBox3D, Detection2D, Detection2DArray, Detection3D, Detection3DArray, ObjectHypothesis,
    ObjectHypothesisWithPose, Point, Point2D, Pose, Pose2D, PoseWithCovariance,
};
use crate::msg::Header;
use cogstereo_stream::TrackedDetection;

/// The annotations' colours: a green box, white text on black.
const BOX_COLOR: Color = Color {
    r: 0.0,
    g: 1.0,
    b: 0.0,
    a: 1.0,
};
const TEXT_COLOR: Color = Color {
    r: 1.0,
    g: 1.0,
    b: 1.0,
    a: 1.0,
};
const TEXT_BACKGROUND: Color = Color {
    r: 0.0,
    g: 0.0,
    b: 0.0,
    a: 0.6,
};
const BOX_THICKNESS: f64 = 2.0;
const FONT_SIZE: f64 = 14.0;

/// The one hypothesis of a detection: its label and possibility.
fn hypothesis(d: &TrackedDetection, pose: Pose) -> Seq<ObjectHypothesisWithPose> {
    Seq(vec![ObjectHypothesisWithPose {
        hypothesis: ObjectHypothesis {
            class_id: Text(d.label.clone()),
            score: d.possibility.0,
        },
        pose: PoseWithCovariance {
            pose,
            ..PoseWithCovariance::default()
        },
    }])
}

/// The track id, the detection's `id` in both arrays.
fn id(d: &TrackedDetection) -> Text {
    Text(d.track.0.to_string())
}

/// The detections of one frame as a `Detection2DArray` on the left image (`header` is the left
/// image's).
pub fn detections_2d(header: &Header, detections: &[TrackedDetection]) -> Detection2DArray {
    let detections = detections
        .iter()
        .map(|d| {
            let r = d.rect;
            Detection2D {
                header: header.clone(),
                results: hypothesis(d, Pose::default()),
                bbox: BoundingBox2D {
                    center: Pose2D {
                        position: Point2D {
                            x: r.x as f64 + r.w as f64 / 2.0,
                            y: r.y as f64 + r.h as f64 / 2.0,
                        },
                        theta: 0.0,
                    },
                    size_x: r.w as f64,
                    size_y: r.h as f64,
                },
                id: id(d),
            }
        })
        .collect();
    Detection2DArray {
        header: header.clone(),
        detections: Seq(detections),
    }
}

/// The located detections of one frame as a `Detection3DArray`: each box's centre at its point,
/// its size the box's width and height at that depth (`focal_px`, the left camera's fx; depth
/// along Z left 0). Detections without a point are left out.
pub fn detections_3d(header: &Header, detections: &[TrackedDetection], focal_px: Option<f64>) -> Detection3DArray {
    let detections = detections
        .iter()
        .filter_map(|d| {
            let p = d.point?;
            let pose = Pose {
                position: Point { x: p.x, y: p.y, z: p.z },
                ..Pose::default()
            };
            let scale = focal_px.filter(|f| *f > 0.0).map_or(0.0, |f| p.z / f);
            Some(Detection3D {
                header: header.clone(),
                results: hypothesis(d, pose),
                bbox: BoundingBox3D {
                    center: pose,
                    size: Point {
                        x: d.rect.w as f64 * scale,
                        y: d.rect.h as f64 * scale,
                        z: 0.0,
                    },
                },
                id: id(d),
            })
        })
        .collect();
    Detection3DArray {
        header: header.clone(),
        detections: Seq(detections),
    }
}

/// The boxes of one frame as Foxglove annotations: a closed line round each box and its label,
/// track and depth above it.
pub fn annotations(header: &Header, detections: &[TrackedDetection]) -> ImageAnnotations {
    let stamp = header.stamp;
    let points = detections
        .iter()
        .map(|d| {
            let r = d.rect;
            let (x0, y0, x1, y1) = (r.x as f64, r.y as f64, (r.x + r.w) as f64, (r.y + r.h) as f64);
            PointsAnnotation {
                timestamp: stamp,
                kind: LINE_LOOP,
                points: Seq([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
                    .into_iter()
                    .map(|(x, y)| Point2 { x, y })
                    .collect()),
                outline_color: BOX_COLOR,
                outline_colors: Seq(Vec::new()),
                fill_color: Color::default(),
                thickness: BOX_THICKNESS,
            }
        })
        .collect();
    let texts = detections
        .iter()
        .map(|d| {
            let depth = d.point.map(|p| format!(" Z={:.2}", p.z)).unwrap_or_default();
            TextAnnotation {
                timestamp: stamp,
                position: Point2 {
                    x: d.rect.x as f64,
                    y: d.rect.y as f64,
                },
                text: Text(format!("#{} {}{depth}", d.track.0, d.label)),
                font_size: FONT_SIZE,
                text_color: TEXT_COLOR,
                background_color: TEXT_BACKGROUND,
            }
        })
        .collect();
    ImageAnnotations {
        circles: Seq(Vec::new()),
        points: Seq(points),
        texts: Seq(texts),
    }
}
