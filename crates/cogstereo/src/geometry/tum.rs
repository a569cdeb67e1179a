//! Camera trajectories in the TUM RGB-D format (the monocular mode): one pose a line,
//! `timestamp tx ty tz qx qy qz qw`, the camera's pose in the world (camera to world:
//! X_world = R(q) X_camera + t), timestamps in seconds; `#` starts a comment line.
//!
//! A frame takes the pose at its timestamp ([`Trajectory::pose_at`]): the pose of that stamp
//! when there is one (within [`SAME_STAMP_S`]), else the pose *interpolated* between the poses
//! just before and just after it (positions linearly, rotations by slerp), when both lie within
//! the tolerance of the frame. Nothing is extrapolated past the ends of the trajectory, nor
//! bridged across a gap wider than twice the tolerance: such a frame has no pose.

use crate::{Error, Point3, Result};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::fmt;
use std::path::{Path, PathBuf};

/// Two stamps this close (s) are the same instant: the frame takes that pose as it is.
pub const SAME_STAMP_S: f64 = 1e-6;

/// How far (s) the poses around a frame may be from it for the frame to take their
/// interpolation. 50 ms: ground truth and SLAM trajectories come at 30 to 200 Hz, so a frame always
/// has poses closer than this, while a gap in the trajectory of more than 0.1 s is not bridged.
pub const DEFAULT_POSE_TOLERANCE_S: f64 = 0.05;

/// A quaternion whose norm is this far from 1 is refused: TUM files print 4 to 9 digits, so a
/// larger error is not rounding but a wrong column.
const QUATERNION_NORM_TOL: f64 = 1e-2;

/// The fields of a TUM line.
const FIELDS: usize = 8;

/// One camera pose: where the camera is at `time` and how it is turned (camera to world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Seconds, on the clock of the frames' timestamps.
    pub time: f64,
    /// The camera centre in the world frame (t).
    pub position: Vector3<f64>,
    /// The camera's orientation: a camera-frame vector v is `rotation * v` in the world.
    pub rotation: UnitQuaternion<f64>,
}

impl CameraPose {
    /// A camera at `position`, turned by `rotation`.
    pub fn new(time: f64, position: Vector3<f64>, rotation: UnitQuaternion<f64>) -> Self {
        Self {
            time,
            position,
            rotation,
        }
    }

    /// A point of this camera's frame in the world frame: R X + t.
    pub fn to_world(&self, p: Point3) -> Point3 {
        let v = self.rotation * Vector3::new(p.x, p.y, p.z) + self.position;
        Point3 { x: v.x, y: v.y, z: v.z }
    }

    /// A world point in this camera's frame: R^T (X - t).
    pub fn to_camera(&self, p: Point3) -> Point3 {
        let v = self.rotation.inverse() * (Vector3::new(p.x, p.y, p.z) - self.position);
        Point3 { x: v.x, y: v.y, z: v.z }
    }

    /// Distance between the two camera centres.
    pub fn baseline_to(&self, other: &CameraPose) -> f64 {
        (self.position - other.position).norm()
    }

    /// This pose as a TUM line (9 significant digits).
    pub fn to_tum_line(&self) -> String {
        let (p, q) = (self.position, self.rotation.quaternion());
        format!(
            "{:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}",
            self.time, p.x, p.y, p.z, q.i, q.j, q.k, q.w
        )
    }
}

/// Why a frame has no pose.
#[derive(Debug, Clone, PartialEq)]
pub enum NoPose {
    /// The frame is before the first or after the last pose, by more than the tolerance allows.
    Outside { time: f64, first: f64, last: f64 },
    /// The poses around the frame are too far from it.
    Gap {
        time: f64,
        before: f64,
        after: f64,
        tolerance: f64,
    },
}

impl fmt::Display for NoPose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoPose::Outside { time, first, last } => write!(
                f,
                "no pose at t = {time:.6} s: the trajectory runs from {first:.6} s to {last:.6} s"
            ),
            NoPose::Gap {
                time,
                before,
                after,
                tolerance,
            } => write!(
                f,
                "no pose at t = {time:.6} s: the nearest poses are at {before:.6} s and {after:.6} s, more than {tolerance} s away"
            ),
        }
    }
}

/// A camera trajectory: poses in increasing time.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The file it was read from (for messages).
    pub path: PathBuf,
    poses: Vec<CameraPose>,
}

impl Trajectory {
    /// A trajectory of `poses`, which must be in strictly increasing time.
    pub fn new(path: impl Into<PathBuf>, poses: Vec<CameraPose>) -> Result<Self> {
        let path = path.into();
        if poses.is_empty() {
            return Err(poses_error(&path, 0, "no poses".into()));
        }
        if let Some(i) = poses.windows(2).position(|w| w[1].time <= w[0].time) {
            return Err(poses_error(
                &path,
                0,
                format!(
                    "pose {} at {} s is not after pose {} at {} s",
                    i + 1,
                    poses[i + 1].time,
                    i,
                    poses[i].time
                ),
            ));
        }
        Ok(Self { path, poses })
    }

    pub fn poses(&self) -> &[CameraPose] {
        &self.poses
    }

    /// The pose at `time` (see the module docs): the pose of that stamp, else the interpolation
    /// of the poses around it when both are within `tolerance` seconds.
    pub fn pose_at(&self, time: f64, tolerance: f64) -> std::result::Result<CameraPose, NoPose> {
        let (first, last) = (self.poses[0].time, self.poses[self.poses.len() - 1].time);
        // The first pose after `time` (or at it).
        let after = self.poses.partition_point(|p| p.time < time);
        let near = |i: usize| self.poses.get(i).filter(|p| (p.time - time).abs() <= SAME_STAMP_S);
        if let Some(p) = near(after).or_else(|| after.checked_sub(1).and_then(near)) {
            return Ok(CameraPose { time, ..*p });
        }
        if after == 0 || after == self.poses.len() {
            return Err(NoPose::Outside { time, first, last });
        }
        let (a, b) = (&self.poses[after - 1], &self.poses[after]);
        if time - a.time > tolerance || b.time - time > tolerance {
            return Err(NoPose::Gap {
                time,
                before: a.time,
                after: b.time,
                tolerance,
            });
        }
        let s = (time - a.time) / (b.time - a.time);
        // Opposite rotations have no one shortest path: take the nearer pose's.
        const SLERP_EPS: f64 = 1e-9;
        let rotation =
            a.rotation
                .try_slerp(&b.rotation, s, SLERP_EPS)
                .unwrap_or(if s < 0.5 { a.rotation } else { b.rotation });
        Ok(CameraPose {
            time,
            position: a.position.lerp(&b.position, s),
            rotation,
        })
    }

    /// The trajectory as the text of a TUM file, with a header comment.
    pub fn to_tum(&self) -> String {
        format_tum(&self.poses)
    }
}

/// `poses` as the text of a TUM file, with a header comment.
pub fn format_tum(poses: &[CameraPose]) -> String {
    let mut out = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for p in poses {
        out.push_str(&p.to_tum_line());
        out.push('\n');
    }
    out
}

fn poses_error(path: &Path, line: usize, reason: String) -> Error {
    Error::Poses {
        path: path.to_path_buf(),
        line,
        reason,
    }
}

/// One TUM line's pose, or why it is not one.
fn parse_line(line: &str) -> std::result::Result<CameraPose, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != FIELDS {
        return Err(format!(
            "expected {FIELDS} numbers (timestamp tx ty tz qx qy qz qw), got {}",
            fields.len()
        ));
    }
    let mut v = [0.0; FIELDS];
    for (slot, (field, name)) in
        v.iter_mut().zip(
            fields
                .iter()
                .zip(["timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"]),
        )
    {
        *slot = field
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{name} '{field}' is not a finite number"))?;
    }
    let [time, tx, ty, tz, qx, qy, qz, qw] = v;
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOL {
        return Err(format!(
            "the quaternion (qx qy qz qw) = ({qx} {qy} {qz} {qw}) has norm {norm:.4}, not 1"
        ));
    }
    Ok(CameraPose::new(
        time,
        Vector3::new(tx, ty, tz),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// Parses the text of a TUM trajectory file; `path` names it in errors, which give the line and
/// the problem (a wrong number of fields, a field that is not a number, a quaternion that is
/// not a rotation, a timestamp not after the previous one, no pose at all).
pub fn parse_tum(text: &str, path: &Path) -> Result<Trajectory> {
    let mut poses: Vec<CameraPose> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let pose = parse_line(t).map_err(|reason| poses_error(path, n + 1, reason))?;
        if let Some(prev) = poses.last() {
            if pose.time <= prev.time {
                return Err(poses_error(
                    path,
                    n + 1,
                    format!("timestamp {} is not after the previous pose's {}", pose.time, prev.time),
                ));
            }
        }
        poses.push(pose);
    }
    if poses.is_empty() {
        return Err(poses_error(path, 0, "no poses (only comments or blank lines)".into()));
    }
    Trajectory::new(path, poses)
}

/// The largest poses file read: it is read whole. A TUM line is about 80 bytes, so this holds
/// some 3 million poses (four hours at 200 Hz).
pub const MAX_POSES_BYTES: u64 = 256 << 20;

/// Reads a TUM trajectory file ([`parse_tum`]); a file over [`MAX_POSES_BYTES`] is refused. The
/// read stops one byte past the limit, so a device or a growing file is refused too.
pub fn read_tum(path: impl AsRef<Path>) -> Result<Trajectory> {
    use std::io::Read;
    let path = path.as_ref();
    let io = |e: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let mut text = String::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_POSES_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > MAX_POSES_BYTES {
        return Err(poses_error(
            path,
            0,
            format!("over the limit of {MAX_POSES_BYTES} bytes (MAX_POSES_BYTES)"),
        ));
    }
    parse_tum(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "poses.txt";

    #[test]
    fn a_poses_file_over_the_limit_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.txt");
        // Sparse: no disk is used. Its zeros are valid UTF-8, so only the limit refuses it.
        std::fs::File::create(&path)
            .unwrap()
            .set_len(MAX_POSES_BYTES + 1)
            .unwrap();
        let e = read_tum(&path).unwrap_err().to_string();
        assert!(e.contains("huge.txt") && e.contains("MAX_POSES_BYTES"), "{e}");
    }

    #[test]
    fn a_tum_file_round_trips_and_frames_take_the_interpolated_pose() {
        let turn = UnitQuaternion::from_euler_angles(0.0, 0.4, 0.0);
        let poses = vec![
            CameraPose::new(10.0, Vector3::new(0.0, 0.0, 0.0), UnitQuaternion::identity()),
            CameraPose::new(10.02, Vector3::new(0.2, 0.0, -0.1), turn),
            CameraPose::new(10.5, Vector3::new(1.0, 0.0, 0.0), turn),
        ];
        let text = format!("# a comment\n\n{}", format_tum(&poses));
        let t = parse_tum(&text, Path::new(FILE)).unwrap();
        assert_eq!(t.poses().len(), 3);
        for (a, b) in t.poses().iter().zip(&poses) {
            assert!((a.position - b.position).norm() < 1e-9 && a.rotation.angle_to(&b.rotation) < 1e-8);
        }
        // At a stamp: that pose. Halfway: the mean position and half the turn.
        let at = t.pose_at(10.02, DEFAULT_POSE_TOLERANCE_S).unwrap();
        assert!((at.position - poses[1].position).norm() < 1e-9);
        let mid = t.pose_at(10.01, DEFAULT_POSE_TOLERANCE_S).unwrap();
        assert!((mid.position - Vector3::new(0.1, 0.0, -0.05)).norm() < 1e-9, "{mid:?}");
        assert!((mid.rotation.angle() - 0.2).abs() < 1e-9);
        assert_eq!(mid.time, 10.01);
        // A gap of 0.48 s is not bridged, nor is the time before the first pose.
        assert!(matches!(
            t.pose_at(10.3, DEFAULT_POSE_TOLERANCE_S),
            Err(NoPose::Gap { .. })
        ));
        let e = t.pose_at(9.0, DEFAULT_POSE_TOLERANCE_S).unwrap_err();
        assert!(matches!(e, NoPose::Outside { .. }));
        assert!(e.to_string().contains("9.000000"), "{e}");
        // Camera to world and back.
        let p = Point3 { x: 1.0, y: 2.0, z: 3.0 };
        let back = at.to_camera(at.to_world(p));
        assert!((back.x - 1.0).abs() < 1e-12 && (back.z - 3.0).abs() < 1e-12);
    }

    #[test]
    fn a_bad_line_is_one_error_naming_the_file_and_the_line() {
        let good = "0.0 0 0 0 0 0 0 1\n";
        for (bad, says) in [
            ("0.1 0 0 0 0 0 1\n", "expected 8 numbers"),
            ("0.1 0 x 0 0 0 0 1\n", "ty 'x'"),
            ("0.1 0 0 0 0 0 0 2\n", "norm 2"),
            ("0.0 1 0 0 0 0 0 1\n", "not after"),
            ("0.1 0 0 inf 0 0 0 1\n", "tz 'inf'"),
        ] {
            let text = format!("# header\n{good}{bad}");
            let e = parse_tum(&text, Path::new(FILE)).unwrap_err();
            let msg = e.to_string();
            assert!(matches!(e, Error::Poses { line: 3, .. }), "{msg}");
            assert!(msg.contains("poses.txt line 3") && msg.contains(says), "{msg}");
        }
        let e = parse_tum("# nothing\n", Path::new(FILE)).unwrap_err();
        assert!(e.to_string().contains("no poses"), "{e}");
        let e = read_tum("/nonexistent/poses.txt").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/poses.txt"), "{e}");
    }
}
