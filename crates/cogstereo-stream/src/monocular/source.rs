//! The frames of a monocular stream: one camera's images, each with its timestamp on the clock
//! of the poses.
//!
//! | source | frames | timestamps | camera |
//! |---|---|---|---|
//! | EuRoC / ASL folder (`mav0/`, or `mav0/` itself) | `cam0/data.csv` (cam1 is not read) | the csv's, in s | `cam0/sensor.yaml` |
//! | a folder of images | in timestamp order | each file name's stem, in s (TUM RGB-D's `1305031102.175304.png`) | given by the caller |
//!
//! A calibration the caller gives replaces the source's own. A file whose name is not a
//! timestamp is skipped with its reason, as a missing or unreadable file is.

use crate::error::{Result, StreamError};
use crate::source::{parse_data_csv, FrameEntry, SkipReason, SourceKind};
use cogstereo::geometry::{read_camera, CalibrationOptions, CameraCalibration};
use cogstereo::image::image_files;
use cogstereo::ColorImage;
use std::path::{Path, PathBuf};

/// Nanoseconds per second (EuRoC timestamps are in ns).
const NS_PER_S: f64 = 1e9;

/// One camera's frames, listed, and its calibration.
#[derive(Debug, Clone)]
pub struct MonoSource {
    pub kind: SourceKind,
    pub root: PathBuf,
    /// `right` is empty: one view per frame. `time` is seconds since the first timestamp.
    pub frames: Vec<FrameEntry>,
    /// The first timestamp (s): frame i was taken at `origin + frames[i].time`, the time its pose
    /// is looked up at.
    pub origin: f64,
    pub camera: Option<CameraCalibration>,
}

impl MonoSource {
    /// Lists the monocular source at `path` (see the module docs); `camera`, when given, replaces
    /// the source's own calibration.
    pub fn open(path: &Path, camera: Option<CameraCalibration>) -> Result<Self> {
        if !path.is_dir() {
            return Err(StreamError::NotASource {
                path: path.into(),
                reason: "a monocular stream is an EuRoC/ASL folder (its cam0) or a folder of images named by their timestamps".into(),
            });
        }
        let mav0 = [path.join("mav0"), path.to_path_buf()]
            .into_iter()
            .find(|m| m.join("cam0/data.csv").is_file());
        let (kind, root, listed) = match mav0 {
            Some(m) => (SourceKind::Euroc, m.clone(), euroc_cam0(&m)?),
            None => (SourceKind::Images, path.to_path_buf(), image_folder(path)?),
        };
        let Some(origin) = listed.iter().find_map(|(_, t)| *t) else {
            return Err(StreamError::NotASource {
                path: root,
                reason:
                    "no frame has a timestamp (name the images by their time in seconds, e.g. 1305031102.175304.png)"
                        .into(),
            });
        };
        let frames = listed
            .into_iter()
            .enumerate()
            .map(|(index, (mut entry, t))| {
                entry.index = index;
                entry.time = t.map(|t| t - origin);
                entry
            })
            .collect();
        let camera = match (camera, kind) {
            (Some(c), _) => Some(c),
            (None, SourceKind::Euroc) => {
                let yaml = root.join("cam0/sensor.yaml");
                if !yaml.is_file() {
                    return Err(StreamError::NoCalibration {
                        path: root,
                        hint: "cam0/sensor.yaml is missing: give --calib".into(),
                    });
                }
                Some(read_camera(&[yaml], &CalibrationOptions::default())?)
            }
            (None, _) => None,
        };
        Ok(Self {
            kind,
            root,
            frames,
            origin,
            camera,
        })
    }

    /// The absolute timestamp (s) of a frame, the one its pose is looked up at.
    pub fn stamp(&self, entry: &FrameEntry) -> Option<f64> {
        entry.time.map(|t| self.origin + t)
    }

    /// Reads a frame's image; a frame that cannot be used gives its reason.
    pub fn load(&self, entry: &FrameEntry) -> std::result::Result<ColorImage, SkipReason> {
        if let Some(p) = &entry.problem {
            return Err(p.clone());
        }
        ColorImage::open(&entry.left).map_err(|e| SkipReason::Unreadable(e.to_string()))
    }
}

/// A frame's entry (index and time set by the caller) and its absolute timestamp.
type Listed = (FrameEntry, Option<f64>);

fn entry(left: PathBuf, problem: Option<SkipReason>) -> FrameEntry {
    FrameEntry {
        index: 0,
        time: None,
        left,
        right: PathBuf::new(),
        problem,
    }
}

/// cam0's rows of an EuRoC folder, in file order.
fn euroc_cam0(mav0: &Path) -> Result<Vec<Listed>> {
    let csv = mav0.join("cam0/data.csv");
    let text = std::fs::read_to_string(&csv).map_err(|e| StreamError::Io {
        path: csv.clone(),
        reason: e.to_string(),
    })?;
    let mut previous: Option<i64> = None;
    let mut listed = Vec::new();
    for (line, row) in parse_data_csv(&text) {
        let (t, name) = match row {
            Ok(r) => r,
            Err(reason) => {
                let bad = SkipReason::BadRow {
                    file: csv.clone(),
                    line,
                    reason,
                };
                listed.push((entry(PathBuf::new(), Some(bad)), None));
                continue;
            }
        };
        let left = mav0.join("cam0/data").join(&name);
        let problem = match previous {
            Some(p) if t <= p => Some(SkipReason::TimeBackwards {
                previous_ns: p,
                this_ns: t,
            }),
            _ if !left.is_file() => Some(SkipReason::MissingFile(left.clone())),
            _ => None,
        };
        if !matches!(problem, Some(SkipReason::TimeBackwards { .. })) {
            previous = Some(t);
        }
        listed.push((entry(left, problem), Some(t as f64 / NS_PER_S)));
    }
    if listed.is_empty() {
        return Err(StreamError::Empty { path: csv });
    }
    Ok(listed)
}

/// The images of a folder in timestamp order (the stem of each name, in seconds); those whose
/// name is not a timestamp come last, skipped with their reason.
fn image_folder(dir: &Path) -> Result<Vec<Listed>> {
    let files = image_files(dir)?;
    if files.is_empty() {
        return Err(StreamError::Empty { path: dir.into() });
    }
    let stamp = |p: &Path| {
        p.file_stem()
            .and_then(|s| s.to_str())
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|t| t.is_finite())
    };
    let (mut timed, untimed): (Vec<_>, Vec<_>) = files
        .into_iter()
        .map(|p| (stamp(&p), p))
        .partition(|(t, _)| t.is_some());
    timed.sort_by(|a, b| a.0.unwrap_or(0.0).total_cmp(&b.0.unwrap_or(0.0)));
    let mut listed: Vec<Listed> = timed.into_iter().map(|(t, p)| (entry(p, None), t)).collect();
    listed.extend(untimed.into_iter().map(|(_, p)| {
        let why = SkipReason::NoPose(format!("{}: the file name is not a timestamp in seconds", p.display()));
        (entry(p, Some(why)), None)
    }));
    Ok(listed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::tests::touch;

    #[test]
    fn a_folder_is_listed_in_timestamp_order_and_euroc_by_cam0_alone() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["10.5.png", "2.25.png", "9.png", "notes.png"] {
            touch(&dir.path().join("frames").join(n));
        }
        let s = MonoSource::open(&dir.path().join("frames"), None).unwrap();
        assert_eq!(s.kind, SourceKind::Images);
        let names: Vec<_> = s
            .frames
            .iter()
            .map(|f| f.left.file_name().unwrap().to_owned())
            .collect();
        assert_eq!(names, ["2.25.png", "9.png", "10.5.png", "notes.png"]);
        assert_eq!(s.origin, 2.25);
        assert_eq!(s.stamp(&s.frames[2]), Some(10.5));
        assert!(matches!(s.frames[3].problem, Some(SkipReason::NoPose(_))));
        assert!(s.camera.is_none());
        // EuRoC: cam0 only; a row without its file is skipped.
        let mav0 = dir.path().join("mav0");
        std::fs::create_dir_all(mav0.join("cam0/data")).unwrap();
        std::fs::write(mav0.join("cam0/data.csv"), "#t,f\n1000000000,a.png\n1500000000,b.png\n").unwrap();
        touch(&mav0.join("cam0/data/a.png"));
        let e = MonoSource::open(dir.path(), None).unwrap_err();
        assert!(e.to_string().contains("sensor.yaml"), "{e}");
        let cam = CameraCalibration {
            camera: cogstereo::geometry::Camera::new(400.0, 400.0, 10.0, 10.0),
            width: 0,
            height: 0,
        };
        let s = MonoSource::open(dir.path(), Some(cam)).unwrap();
        assert_eq!((s.kind, s.origin), (SourceKind::Euroc, 1.0));
        assert_eq!(s.frames[1].time, Some(0.5));
        assert!(matches!(s.frames[1].problem, Some(SkipReason::MissingFile(_))));
    }
}
