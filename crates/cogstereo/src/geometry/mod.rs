//! Geometry: the calibrated stereo rig, disparity, depth and 3D position (paper section 2,
//! question 4; note 9), for rectified and unrectified rigs.
//!
//! [`StereoRig`] is the one place that knows how a disparity becomes a point. Calibration readers
//! live in sub-modules, one per file format, and all produce a [`StereoRig`]; [`read_calibration`]
//! picks the reader. For raw (unrectified) pairs: [`epipolar`] gives the line l' = F x and the
//! points to scan, [`warp`] samples windows and remaps images, [`rectify`] computes Bouguet's
//! rectification like OpenCV's `stereoRectify`, and [`triangulate`] locates matched pixels.

pub mod calibration;
pub mod distortion;
pub mod epipolar;
pub mod euroc;
pub mod kitti;
pub mod middlebury;
pub mod motion;
pub mod opencv;
mod point;
pub mod rectify;
mod rig;
pub mod ros;
pub mod triangulate;
pub mod tum;
pub mod warp;
pub mod yaml;

pub use calibration::{read_calibration, read_calibration_with, read_camera, CalibrationOptions, CameraCalibration};
pub use distortion::{Distortion, UndistortConfig};
pub use epipolar::{epipolar_scan, EpipolarLine, EpipolarScan, EpipolarScanConfig, ScanPoint, ScanRange};
pub use euroc::{format_euroc_camera, read_euroc_pair};
pub use kitti::{parse_kitti, parse_kitti_odometry, read_kitti, read_kitti_odometry, KittiPair};
pub use middlebury::{format_middlebury, parse_middlebury, read_middlebury, write_middlebury};
pub use motion::{motion_rig, MotionRig};
pub use opencv::{parse_opencv, read_opencv};
pub use point::Point2;
pub use rectify::{
    init_undistort_rectify_map, stereo_rectify, undistort_rectify_point, Rectification, RectifiedPair, RectifyConfig,
    Side,
};
pub use rig::{Camera, StereoRig, StoredRectification};
pub use ros::{parse_ros_camera, read_ros_pair, stereo_from_ros, CameraInfoFields, RosCamera};
pub use triangulate::{triangulate, TriangulatedPoint, TriangulationConfig, TriangulationMethod};
pub use tum::{format_tum, parse_tum, read_tum, CameraPose, NoPose, Trajectory, DEFAULT_POSE_TOLERANCE_S};
pub use warp::{remap, sample_point, sample_window, window_fits, RemapPlan, RemapTable};
