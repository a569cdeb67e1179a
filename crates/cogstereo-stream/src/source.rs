//! Frame sources, recognised from what they hold:
//!
//! | folder holds | source | frames | calibration |
//! |---|---|---|---|
//! | `mav0/` (or is `mav0/`) | EuRoC / ASL | `cam0/data.csv` and `cam1/data.csv`, paired by timestamp | `cam0/sensor.yaml` + `cam1/sensor.yaml` |
//! | `image_02/data/` and `image_03/data/` | KITTI raw drive | paired by file name; `image_02/timestamps.txt` | `calib_cam_to_cam.txt` in the drive folder or its parent (cameras 02-03) |
//! | `image_2/` and `image_3/` (or `image_0/` and `image_1/`) | KITTI odometry sequence | paired by file name; `times.txt` | `calib.txt` (P2/P3, or P0/P1) |
//! | `left/` and `right/` | a plain pair folder | pairs in name order | given by the caller (else none: no 3D) |
//! | images only | one camera's frames (monocular: no 3D) | in name order | none |
//! | a video file, or two ([`crate::video`]) | stereo video | decoded in order; time = index / fps | given by the caller (else none: no 3D) |
//! | a camera ([`crate::camera`]) | live stereo camera | not listed: read as they come; time = seconds since the first | given by the caller (else none: no 3D) |
//!
//! A video or camera of [`Layout::Mono`] and a folder of images are *monocular*
//! ([`Source::monocular`]): each frame is one view, detected and tracked with no 3D.
//!
//! A calibration the caller gives replaces the source's own. Listing a source never reads an
//! image; each frame is read when it is asked for ([`Source::load`]), so a bad frame (a row
//! without its file, a corrupt file, sizes that differ, a timestamp that goes backwards) is
//! skipped with its [`SkipReason`] and the stream goes on.

use crate::camera::{self, CameraInput};
use crate::error::{Result, StreamError};
use crate::video::{self, Layout, VideoInput};
use cogstereo::geometry::{read_euroc_pair, read_kitti, read_kitti_odometry, KittiPair, Rectification, StereoRig};
use cogstereo::image::image_files;
use cogstereo::ColorImage;
use serde::Serialize;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Nanoseconds per second (EuRoC timestamps are in ns).
const NS_PER_S: f64 = 1e9;

/// Why a monocular source's detections have no 3D (a frame line's `no_3d`).
pub const MONOCULAR_NO_3D: &str = "monocular source: no 3D";

/// The right view of a monocular frame: none (an empty image, never processed).
pub(crate) fn no_view() -> ColorImage {
    ColorImage::filled(0, 0, [0.0; 3])
}

/// What kind of source a folder is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SourceKind {
    Euroc,
    KittiRaw,
    KittiOdometry,
    LeftRight,
    Video,
    /// A ROS 2 bag (MCAP), read by `cogstereo-ros`.
    RosBag,
    /// A live camera ([`crate::camera`]).
    Camera,
    /// A folder of one camera's images (a monocular stream, [`crate::monocular`]).
    Images,
}

impl fmt::Display for SourceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SourceKind::Euroc => "EuRoC/ASL",
            SourceKind::KittiRaw => "KITTI raw",
            SourceKind::KittiOdometry => "KITTI odometry",
            SourceKind::LeftRight => "left/right folder",
            SourceKind::Video => "stereo video",
            SourceKind::RosBag => "ROS 2 bag",
            SourceKind::Camera => "stereo camera",
            SourceKind::Images => "image folder",
        })
    }
}

/// Why a frame was skipped.
#[derive(Debug, Clone, PartialEq)]
pub enum SkipReason {
    /// A listed file is not there.
    MissingFile(PathBuf),
    /// The left frame has no right frame (none at its timestamp, or fewer right files).
    NoPartner(String),
    /// A timestamp at or before the previous frame's.
    TimeBackwards { previous_ns: i64, this_ns: i64 },
    /// A row of a frame list that cannot be read.
    BadRow { file: PathBuf, line: usize, reason: String },
    /// An image that cannot be decoded.
    Unreadable(String),
    /// Left and right differ in size, or the frame differs from the stream's size.
    SizeMismatch(String),
    /// A video's decoder delivered no more frames.
    VideoEnded(String),
    /// The pipeline refused the frame.
    Failed(String),
    /// A monocular frame without a pose at its timestamp.
    NoPose(String),
}

impl fmt::Display for SkipReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SkipReason::MissingFile(p) => write!(f, "missing file {}", p.display()),
            SkipReason::NoPartner(why) => write!(f, "no right frame: {why}"),
            SkipReason::TimeBackwards { previous_ns, this_ns } => write!(
                f,
                "timestamp {this_ns} ns is not after the previous frame's {previous_ns} ns"
            ),
            SkipReason::BadRow { file, line, reason } => write!(f, "{} line {line}: {reason}", file.display()),
            SkipReason::Unreadable(why) => write!(f, "unreadable image: {why}"),
            SkipReason::SizeMismatch(why) => write!(f, "size mismatch: {why}"),
            SkipReason::VideoEnded(why) => write!(f, "video ended early: {why}"),
            SkipReason::Failed(why) => write!(f, "{why}"),
            SkipReason::NoPose(why) => write!(f, "no pose: {why}"),
        }
    }
}

/// One listed frame: its files and time, or why it cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEntry {
    /// Position in the stream, from 0.
    pub index: usize,
    /// Seconds since the stream's first frame, where the source has timestamps.
    pub time: Option<f64>,
    pub left: PathBuf,
    pub right: PathBuf,
    /// Known at listing time: the frame is skipped.
    pub problem: Option<SkipReason>,
}

/// Frames that are not files of their own (a video's decoder, a bag's messages): the source
/// asks for frame `index` of its list, in order.
pub trait FrameReader: Send + fmt::Debug {
    /// Frame `index`'s two views, or why it cannot be used.
    fn frame(&mut self, index: usize) -> std::result::Result<(ColorImage, ColorImage), SkipReason>;
}

/// A source whose frames are not listed up front (a camera): they are read as they come.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Live {
    /// The stream ends after this many frames; `None`: when the device does.
    pub max_frames: Option<usize>,
}

/// A stereo source: its frames, listed, and its calibration.
#[derive(Debug, Clone)]
pub struct Source {
    pub kind: SourceKind,
    pub root: PathBuf,
    /// The frames, listed; empty for a live source.
    pub frames: Vec<FrameEntry>,
    pub rig: Option<StereoRig>,
    /// Set for a live source (a camera), whose frames come as they are read.
    pub live: Option<Live>,
    /// One view per frame (a folder of images, a [`Layout::Mono`] video or camera): detected
    /// and tracked, no 3D; the right view [`Source::load`] gives is empty.
    pub monocular: bool,
    /// A video's decoder or a bag's reader; its frames are read in order, through `&self`.
    reader: Option<Arc<Mutex<dyn FrameReader>>>,
}

impl Source {
    /// Recognises and lists the source at `path`; `calibration`, when given, replaces the
    /// source's own. A source that needs a calibration and has none is an error.
    pub fn open(path: &Path, calibration: Option<StereoRig>) -> Result<Self> {
        let (kind, root) = recognise(path)?;
        let frames = match kind {
            SourceKind::Euroc => euroc_frames(&root)?,
            SourceKind::KittiRaw => {
                let times = kitti_times(&root.join("image_02/timestamps.txt"));
                pair_by_name(
                    &root.join("image_02/data"),
                    &root.join("image_03/data"),
                    times.as_deref(),
                )?
            }
            SourceKind::KittiOdometry => {
                let [l, r] = odometry_folders(&root).0;
                let times = odometry_times(&root.join("times.txt"));
                pair_by_name(&root.join(l), &root.join(r), times.as_deref())?
            }
            SourceKind::LeftRight => pair_in_order(&root.join("left"), &root.join("right"))?,
            SourceKind::Images => image_files(&root)?
                .into_iter()
                .enumerate()
                .map(|(index, p)| FrameEntry {
                    index,
                    time: None,
                    left: p.clone(),
                    right: p,
                    problem: None,
                })
                .collect(),
            // `recognise` finds folders; a video is opened by `open_video`, a bag by its reader,
            // a camera by `open_camera`.
            SourceKind::Video | SourceKind::RosBag | SourceKind::Camera => {
                return Err(StreamError::NotASource {
                    path: root,
                    reason: "a video is opened with its layout (Source::open_video)".into(),
                })
            }
        };
        if frames.is_empty() {
            return Err(StreamError::Empty { path: root });
        }
        let rig = match calibration {
            Some(rig) => Some(rig),
            None => own_calibration(kind, &root)?,
        };
        Ok(Self {
            monocular: kind == SourceKind::Images,
            kind,
            root,
            frames,
            rig,
            live: None,
            reader: None,
        })
    }

    /// Opens a stereo video (see [`crate::video`]); frame `i` is at `i / fps` seconds.
    /// `calibration` is the rig of the views (none: no 3D).
    pub fn open_video(input: &VideoInput, calibration: Option<StereoRig>) -> Result<Self> {
        let opened = video::open(input)?;
        let root = input.path().to_path_buf();
        let frames = (0..opened.frames)
            .map(|index| FrameEntry {
                index,
                time: Some(index as f64 / opened.fps),
                left: root.clone(),
                right: root.clone(),
                problem: None,
            })
            .collect();
        Ok(Self {
            kind: SourceKind::Video,
            root,
            frames,
            rig: calibration,
            live: None,
            monocular: matches!(
                input,
                VideoInput::Stacked {
                    layout: Layout::Mono,
                    ..
                }
            ),
            reader: Some(Arc::new(Mutex::new(opened.decoder))),
        })
    }

    /// Opens a live stereo camera (see [`crate::camera`]): nothing is listed, the frames come as
    /// the stream reads them. `calibration` is the rig of the views (none: no 3D).
    pub fn open_camera(input: &CameraInput, calibration: Option<StereoRig>) -> Result<Self> {
        let opened = camera::open(input)?;
        Ok(Self {
            kind: SourceKind::Camera,
            root: input.device.clone(),
            frames: Vec::new(),
            rig: calibration,
            live: Some(Live::default()),
            monocular: input.layout == Layout::Mono,
            reader: Some(Arc::new(Mutex::new(opened.frames))),
        })
    }

    /// Only the first `n` frames: the listed ones cut, a live source ended after `n`.
    pub fn truncate(&mut self, n: usize) {
        self.frames.truncate(n);
        if let Some(live) = &mut self.live {
            live.max_frames = Some(n);
        }
    }

    /// Frames per second: the video's, else from the median interval of the timestamps; `None`
    /// without timestamps.
    pub fn frame_rate(&self) -> Option<f64> {
        frame_rate(&self.frames)
    }

    /// A source whose frames `reader` delivers (a ROS 2 bag): `frames` lists them, `rig` is the
    /// calibration (none: no 3D).
    pub fn from_reader(
        kind: SourceKind,
        root: PathBuf,
        frames: Vec<FrameEntry>,
        rig: Option<StereoRig>,
        reader: impl FrameReader + 'static,
    ) -> Self {
        Self {
            kind,
            root,
            frames,
            rig,
            live: None,
            monocular: false,
            reader: Some(Arc::new(Mutex::new(reader))),
        }
    }

    /// Reads both images of a frame; a frame that cannot be used gives its reason.
    pub fn load(&self, entry: &FrameEntry) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
        if let Some(p) = &entry.problem {
            return Err(p.clone());
        }
        if let Some(reader) = &self.reader {
            let mut frames = reader
                .lock()
                .map_err(|_| SkipReason::Failed("the frame reader failed on an earlier frame".into()))?;
            return frames.frame(entry.index);
        }
        let read = |p: &Path| ColorImage::open(p).map_err(|e| SkipReason::Unreadable(e.to_string()));
        if self.monocular {
            return Ok((read(&entry.left)?, no_view()));
        }
        let (left, right) = (read(&entry.left)?, read(&entry.right)?);
        left.check_same_size(&right)
            .map_err(|e| SkipReason::SizeMismatch(e.to_string()))?;
        Ok((left, right))
    }
}

/// Frames per second of `frames`, from the median interval of their timestamps; `None` without
/// timestamps.
pub fn frame_rate(frames: &[FrameEntry]) -> Option<f64> {
    let times: Vec<f64> = frames.iter().filter_map(|f| f.time).collect();
    let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    steps.sort_by(f64::total_cmp);
    steps.get(steps.len() / 2).map(|d| 1.0 / d).filter(|r| r.is_finite())
}

/// The kind of source `path` is, and the folder its layout starts from.
fn recognise(path: &Path) -> Result<(SourceKind, PathBuf)> {
    if path.is_file() {
        return Err(StreamError::NotASource {
            path: path.into(),
            reason: "a file: for a stereo video give its layout (--layout side-by-side|top-bottom), or --left-video and --right-video".into(),
        });
    }
    if !path.is_dir() {
        return Err(StreamError::NotASource {
            path: path.into(),
            reason: "not a folder (give an EuRoC/ASL folder, a KITTI drive, or a folder with left/ and right/)".into(),
        });
    }
    if path.join("mav0").is_dir() {
        return Ok((SourceKind::Euroc, path.join("mav0")));
    }
    if path.join("cam0/data.csv").is_file() {
        return Ok((SourceKind::Euroc, path.into()));
    }
    if path.join("image_02/data").is_dir() {
        return Ok((SourceKind::KittiRaw, path.into()));
    }
    if ODOMETRY_FOLDERS
        .iter()
        .any(|(dirs, _)| dirs.iter().all(|d| path.join(d).is_dir()))
    {
        return Ok((SourceKind::KittiOdometry, path.into()));
    }
    if path.join("left").is_dir() && path.join("right").is_dir() {
        return Ok((SourceKind::LeftRight, path.into()));
    }
    if image_files(path).is_ok_and(|f| !f.is_empty()) {
        return Ok((SourceKind::Images, path.into()));
    }
    Err(StreamError::NotASource {
        path: path.into(),
        reason: "expected mav0/ (EuRoC/ASL), image_02/data and image_03/data (KITTI raw), image_2/ and image_3/ (KITTI odometry), left/ and right/, or images (one camera's frames)".into(),
    })
}

/// The calibration a source ships: EuRoC's two `sensor.yaml`, KITTI's `calib_cam_to_cam.txt`.
fn own_calibration(kind: SourceKind, root: &Path) -> Result<Option<StereoRig>> {
    match kind {
        SourceKind::Euroc => {
            let (l, r) = (root.join("cam0/sensor.yaml"), root.join("cam1/sensor.yaml"));
            if !l.is_file() || !r.is_file() {
                return Err(StreamError::NoCalibration {
                    path: root.into(),
                    hint: "cam0/sensor.yaml and cam1/sensor.yaml are missing: give --calib".into(),
                });
            }
            Ok(Some(read_euroc_pair(l, r)?))
        }
        SourceKind::KittiRaw => {
            const NAME: &str = "calib_cam_to_cam.txt";
            let found = [root.join(NAME), root.join("..").join(NAME)]
                .into_iter()
                .find(|p| p.is_file());
            match found {
                Some(p) => kitti_rig(root, &p).map(Some),
                None => Err(StreamError::NoCalibration {
                    path: root.into(),
                    hint: format!("no {NAME} in the drive folder or its parent: give --calib"),
                }),
            }
        }
        SourceKind::KittiOdometry => {
            let calib = root.join("calib.txt");
            if !calib.is_file() {
                return Err(StreamError::NoCalibration {
                    path: root.into(),
                    hint: "no calib.txt in the sequence folder: give --calib".into(),
                });
            }
            Ok(Some(read_kitti_odometry(calib, odometry_folders(root).1)?))
        }
        SourceKind::LeftRight | SourceKind::Video | SourceKind::RosBag | SourceKind::Images | SourceKind::Camera => {
            Ok(None)
        }
    }
}

/// The rig of a KITTI raw drive's images. A `_sync` drive (the usual download) holds images
/// rectified with `P_rect_02`/`P_rect_03`, so its rig is that rectified one; an `_extract` drive
/// (or a file without `P_rect`) holds raw images, and its rig is the raw one.
fn kitti_rig(root: &Path, calib: &Path) -> Result<StereoRig> {
    const RAW_SUFFIX: &str = "_extract";
    let raw = read_kitti(calib, KittiPair::Colour)?;
    let extract = root
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().ends_with(RAW_SUFFIX)))
        .unwrap_or(false);
    if extract || raw.stored_rectification.is_none() {
        return Ok(raw);
    }
    Ok(Rectification::from_stored(&raw)?.rectified_rig)
}

/// A KITTI odometry sequence's image folders, colour first, and the cameras they are.
const ODOMETRY_FOLDERS: [([&str; 2], KittiPair); 2] = [
    (["image_2", "image_3"], KittiPair::Colour),
    (["image_0", "image_1"], KittiPair::Grey),
];

/// The image folders of the odometry sequence at `root` and their cameras: the colour pair when
/// it is there, else the grey one.
fn odometry_folders(root: &Path) -> ([&'static str; 2], KittiPair) {
    ODOMETRY_FOLDERS
        .into_iter()
        .find(|(dirs, _)| dirs.iter().all(|d| root.join(d).is_dir()))
        .unwrap_or(ODOMETRY_FOLDERS[0])
}

/// KITTI odometry `times.txt` (seconds, one a line); `None` when missing or a line does not parse.
fn odometry_times(path: &Path) -> Option<Vec<f64>> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.trim().parse::<f64>().ok().filter(|t| t.is_finite()))
        .collect()
}

/// Left and right files paired in name order; the longer side's extra files have no partner.
fn pair_in_order(left: &Path, right: &Path) -> Result<Vec<FrameEntry>> {
    let (l, r) = (image_files(left)?, image_files(right)?);
    Ok(l.iter()
        .enumerate()
        .map(|(index, lp)| FrameEntry {
            index,
            time: None,
            left: lp.clone(),
            right: r.get(index).cloned().unwrap_or_default(),
            problem: (index >= r.len())
                .then(|| SkipReason::NoPartner(format!("{} has only {} images", right.display(), r.len()))),
        })
        .collect())
}

/// Left and right files paired by file name (KITTI's `0000000000.png`).
fn pair_by_name(left: &Path, right: &Path, times: Option<&[f64]>) -> Result<Vec<FrameEntry>> {
    let l = image_files(left)?;
    Ok(l.iter()
        .enumerate()
        .map(|(index, lp)| {
            let rp = right.join(lp.file_name().unwrap_or_default());
            FrameEntry {
                index,
                time: times.and_then(|t| t.get(index).copied()),
                left: lp.clone(),
                problem: (!rp.is_file()).then(|| SkipReason::MissingFile(rp.clone())),
                right: rp,
            }
        })
        .collect())
}

/// KITTI raw `timestamps.txt` (`YYYY-MM-DD HH:MM:SS.fffffffff` a line) as seconds since the
/// first line; `None` when it is missing or a line does not parse.
fn kitti_times(path: &Path) -> Option<Vec<f64>> {
    parse_kitti_times(&std::fs::read_to_string(path).ok()?)
}

/// The text of a KITTI raw `timestamps.txt` as seconds since the first line; `None` when a line
/// does not parse.
pub fn parse_kitti_times(text: &str) -> Option<Vec<f64>> {
    let secs: Vec<f64> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let clock = l.trim().split(' ').nth(1)?;
            let mut parts = clock.split(':');
            let (h, m, s) = (parts.next()?, parts.next()?, parts.next()?);
            Some(h.parse::<f64>().ok()? * 3600.0 + m.parse::<f64>().ok()? * 60.0 + s.parse::<f64>().ok()?)
        })
        .collect::<Option<_>>()?;
    // A field like `25.e643` parses as infinity (fuzz: kitti_timestamps): no usable time.
    if secs.iter().any(|s| !s.is_finite()) {
        return None;
    }
    let first = *secs.first()?;
    Some(secs.iter().map(|s| s - first).collect())
}

/// One row of an EuRoC `data.csv`, `timestamp_ns,filename`, or why it cannot be read.
pub type CsvRow = std::result::Result<(i64, String), String>;

/// Parses one row of an EuRoC `data.csv`.
fn euroc_row(line: &str) -> CsvRow {
    let (t, name) = line
        .split_once(',')
        .ok_or_else(|| format!("expected 'timestamp,filename', got '{line}'"))?;
    let t = t
        .trim()
        .parse::<i64>()
        .map_err(|_| format!("'{}' is not a timestamp in ns", t.trim()))?;
    Ok((t, name.trim().to_string()))
}

/// The text of one camera's `data.csv`.
fn read_csv(csv: &Path) -> Result<String> {
    std::fs::read_to_string(csv).map_err(|e| StreamError::Io {
        path: csv.into(),
        reason: e.to_string(),
    })
}

/// The rows of one camera's `data.csv` text, comments and blank lines left out: per row its line
/// number and the row or why it cannot be read.
pub fn parse_data_csv(text: &str) -> Vec<(usize, CsvRow)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .map(|(n, l)| (n + 1, euroc_row(l)))
        .collect()
}

/// EuRoC frames: cam0's rows in file order, each paired with cam1's row of the same timestamp.
fn euroc_frames(mav0: &Path) -> Result<Vec<FrameEntry>> {
    let (lcsv, rcsv) = (mav0.join("cam0/data.csv"), mav0.join("cam1/data.csv"));
    Ok(pair_euroc(mav0, &read_csv(&lcsv)?, &read_csv(&rcsv)?, &|p| p.is_file()))
}

/// The frames of an EuRoC `mav0` folder from the text of cam0's and cam1's `data.csv`: cam0's
/// rows in file order, each paired with cam1's row of the same timestamp; `is_file` says
/// whether an image exists (a missing one is a skipped frame).
pub fn pair_euroc(mav0: &Path, left_csv: &str, right_csv: &str, is_file: &dyn Fn(&Path) -> bool) -> Vec<FrameEntry> {
    let (lcsv, rcsv) = (mav0.join("cam0/data.csv"), mav0.join("cam1/data.csv"));
    let right: std::collections::HashMap<i64, String> = parse_data_csv(right_csv)
        .into_iter()
        .filter_map(|(_, r)| r.ok())
        .collect();
    let mut frames = Vec::new();
    let (mut first, mut previous): (Option<i64>, Option<i64>) = (None, None);
    for (index, (line, row)) in parse_data_csv(left_csv).into_iter().enumerate() {
        let (t, name) = match row {
            Ok(r) => r,
            Err(reason) => {
                frames.push(FrameEntry {
                    index,
                    time: None,
                    left: PathBuf::new(),
                    right: PathBuf::new(),
                    problem: Some(SkipReason::BadRow {
                        file: lcsv.clone(),
                        line,
                        reason,
                    }),
                });
                continue;
            }
        };
        let t0 = *first.get_or_insert(t);
        let left = mav0.join("cam0/data").join(&name);
        let right_name = right.get(&t);
        let right_path = right_name.map(|n| mav0.join("cam1/data").join(n)).unwrap_or_default();
        let problem = match previous {
            Some(p) if t <= p => Some(SkipReason::TimeBackwards {
                previous_ns: p,
                this_ns: t,
            }),
            _ if !is_file(&left) => Some(SkipReason::MissingFile(left.clone())),
            _ if right_name.is_none() => Some(SkipReason::NoPartner(format!(
                "{} has no row at {t} ns",
                rcsv.display()
            ))),
            _ if !is_file(&right_path) => Some(SkipReason::MissingFile(right_path.clone())),
            _ => None,
        };
        if !matches!(problem, Some(SkipReason::TimeBackwards { .. })) {
            previous = Some(t);
        }
        // In i128: two i64 timestamps may differ by more than an i64 holds.
        let since_first = i128::from(t) - i128::from(t0);
        frames.push(FrameEntry {
            index,
            time: Some(since_first as f64 / NS_PER_S),
            left,
            right: right_path,
            problem,
        });
    }
    frames
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A file at `p` (its folders made) holding one byte: listed, but not an image.
    pub(crate) fn touch(p: &Path) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"x").unwrap();
    }

    #[test]
    fn euroc_rows_are_paired_by_timestamp_and_bad_rows_are_kept_with_their_reason() {
        let dir = tempfile::tempdir().unwrap();
        let mav0 = dir.path().join("mav0");
        for (cam, rows) in [
            ("cam0", "#timestamp [ns],filename\n100,100.png\n150,150.png\n120,120.png\nabc,x.png\n200,200.png\n250,250.png\n"),
            ("cam1", "#timestamp [ns],filename\n100,100.png\n150,150.png\n120,120.png\n200,200.png\n"),
        ] {
            std::fs::create_dir_all(mav0.join(cam).join("data")).unwrap();
            std::fs::write(mav0.join(cam).join("data.csv"), rows).unwrap();
        }
        for t in [100, 150, 120, 250] {
            touch(&mav0.join(format!("cam0/data/{t}.png")));
            touch(&mav0.join(format!("cam1/data/{t}.png")));
        }
        touch(&mav0.join("cam0/data/200.png"));
        let (kind, root) = recognise(dir.path()).unwrap();
        assert_eq!((kind, root.clone()), (SourceKind::Euroc, mav0.clone()));
        assert_eq!(recognise(&mav0).unwrap().0, SourceKind::Euroc);
        let frames = euroc_frames(&root).unwrap();
        assert_eq!(frames.len(), 6);
        assert_eq!(frames[0].problem, None);
        assert_eq!(frames[1].time, Some(50.0 / NS_PER_S));
        assert!(matches!(
            frames[2].problem,
            Some(SkipReason::TimeBackwards {
                previous_ns: 150,
                this_ns: 120
            })
        ));
        assert!(matches!(frames[3].problem, Some(SkipReason::BadRow { line: 5, .. })));
        // cam1 has the row but not the file; 250 has the file but no row.
        assert!(matches!(&frames[4].problem, Some(SkipReason::MissingFile(p)) if p.ends_with("cam1/data/200.png")));
        assert!(matches!(frames[5].problem, Some(SkipReason::NoPartner(_))));
        // Without the sensor.yaml files the raw source is one clear error.
        let e = Source::open(dir.path(), None).unwrap_err();
        assert!(matches!(e, StreamError::NoCalibration { .. }), "{e}");
        assert!(e.to_string().contains("sensor.yaml"), "{e}");
    }

    #[test]
    fn a_left_right_folder_pairs_in_name_order() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["b.png", "a.png", "c.jpg", "notes.txt"] {
            touch(&dir.path().join("left").join(n));
        }
        for n in ["1.png", "2.png"] {
            touch(&dir.path().join("right").join(n));
        }
        let s = Source::open(dir.path(), None).unwrap();
        assert_eq!(s.kind, SourceKind::LeftRight);
        let names: Vec<_> = s
            .frames
            .iter()
            .map(|f| f.left.file_name().unwrap().to_owned())
            .collect();
        assert_eq!(names, ["a.png", "b.png", "c.jpg"]);
        assert!(s.frames[1].right.ends_with("2.png"));
        assert!(matches!(s.frames[2].problem, Some(SkipReason::NoPartner(_))));
        assert!(s.rig.is_none());
        // The files are not images: loading says so, it does not panic.
        assert!(matches!(s.load(&s.frames[0]), Err(SkipReason::Unreadable(_))));
        // One side's folder alone is one camera's frames: a monocular source.
        let one = Source::open(&dir.path().join("left"), None).unwrap();
        assert!(one.monocular && one.kind == SourceKind::Images && one.rig.is_none());
        // A folder of neither kind is one error naming it.
        let nothing = tempfile::tempdir().unwrap();
        let e = Source::open(nothing.path(), None).unwrap_err().to_string();
        assert!(
            e.contains("not a stereo source") && e.contains("one camera's frames"),
            "{e}"
        );
    }

    #[test]
    fn a_kitti_sync_drive_has_the_rectified_rig_and_an_extract_drive_the_raw_one() {
        let fixture =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../cogstereo/tests/data/calib/kitti-calib_cam_to_cam.txt");
        let dir = tempfile::tempdir().unwrap();
        for (drive, rectified) in [
            ("2011_09_26_drive_0001_sync", true),
            ("2011_09_26_drive_0001_extract", false),
        ] {
            let root = dir.path().join(drive);
            touch(&root.join("image_02/data/0000000000.png"));
            touch(&root.join("image_03/data/0000000000.png"));
            std::fs::copy(&fixture, dir.path().join("calib_cam_to_cam.txt")).unwrap();
            let s = Source::open(&root, None).unwrap();
            assert_eq!(s.kind, SourceKind::KittiRaw);
            let rig = s.rig.unwrap();
            assert_eq!(rig.is_rectified(), rectified, "{drive}");
            // Cameras 02-03: about 0.54 m apart.
            assert!((rig.baseline() - 0.54).abs() < 0.01, "{drive}: {}", rig.baseline());
        }
        // No calibration in the drive folder or its parent: one clear error.
        std::fs::remove_file(dir.path().join("calib_cam_to_cam.txt")).unwrap();
        let e = Source::open(&dir.path().join("2011_09_26_drive_0001_sync"), None).unwrap_err();
        assert!(matches!(e, StreamError::NoCalibration { .. }), "{e}");
    }

    #[test]
    fn a_kitti_odometry_sequence_is_paired_by_name_with_its_rectified_rig() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("00");
        for n in ["000000.png", "000001.png"] {
            touch(&root.join("image_2").join(n));
        }
        touch(&root.join("image_3/000000.png"));
        std::fs::write(root.join("times.txt"), "0.000000e+00\n1.036602e-01\n").unwrap();
        // Without calib.txt: one clear error.
        let e = Source::open(&root, None).unwrap_err();
        assert!(e.to_string().contains("calib.txt"), "{e}");
        let p = |x: f64| format!("7.188560e+02 0 6.071928e+02 {x} 0 7.188560e+02 1.852157e+02 0 0 0 1 0");
        let calib = format!(
            "P0: {}\nP1: {}\nP2: {}\nP3: {}\n",
            p(0.0),
            p(-386.1448),
            p(45.38225),
            p(-337.2877)
        );
        std::fs::write(root.join("calib.txt"), calib).unwrap();
        let s = Source::open(&root, None).unwrap();
        assert_eq!(s.kind, SourceKind::KittiOdometry);
        let rig = s.rig.unwrap();
        assert!(rig.is_rectified());
        assert!((rig.baseline() - 0.5323).abs() < 1e-3, "{}", rig.baseline());
        assert_eq!(s.frames.len(), 2);
        assert_eq!(s.frames[1].time, Some(1.036602e-01));
        assert!(matches!(&s.frames[1].problem, Some(SkipReason::MissingFile(p)) if p.ends_with("image_3/000001.png")));
    }

    #[test]
    fn kitti_timestamps_are_seconds_since_the_first() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("timestamps.txt");
        std::fs::write(&p, "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.067700456\n").unwrap();
        let t = kitti_times(&p).unwrap();
        assert!((t[1] - 0.103311011).abs() < 1e-6, "{t:?}");
        std::fs::write(&p, "garbage\n").unwrap();
        assert_eq!(kitti_times(&p), None);
    }
}
