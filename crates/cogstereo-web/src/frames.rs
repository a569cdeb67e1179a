//! What the server shows: the frames of a stream (any source `cogstereo run` takes) or one
//! stereo pair, fixed when the server starts. No request names a file: frames are asked for by
//! their index.

use crate::error::WebError;
use cogstereo::geometry::StereoRig;
use cogstereo::ColorImage;
use cogstereo_stream::Source;
use std::path::PathBuf;

/// The frames the server plays.
pub enum Frames {
    /// A stream: EuRoC/ASL, KITTI raw, a left/right folder, a stereo video.
    Stream(Source),
    /// One stereo pair (a Middlebury folder, or `--left`/`--right`), read once.
    Pair(Pair),
}

/// One stereo pair and where it came from.
pub struct Pair {
    pub left_path: PathBuf,
    pub right_path: PathBuf,
    pub left: ColorImage,
    pub right: ColorImage,
    pub rig: Option<StereoRig>,
}

impl Pair {
    /// Reads both images; they must have one size.
    pub fn open(left: PathBuf, right: PathBuf, rig: Option<StereoRig>) -> Result<Self, WebError> {
        let read = |p: &PathBuf| ColorImage::open(p).map_err(|e| WebError::Start(e.to_string()));
        let (l, r) = (read(&left)?, read(&right)?);
        l.check_same_size(&r)
            .map_err(|e| WebError::Start(format!("stereo pair {} / {}: {e}", left.display(), right.display())))?;
        Ok(Self {
            left_path: left,
            right_path: right,
            left: l,
            right: r,
            rig,
        })
    }
}

/// What the page says about the source.
#[derive(Debug, Clone, serde::Serialize, utoipa::ToSchema)]
pub struct SourceInfo {
    /// "stereo pair", "EuRoC/ASL", "KITTI raw", "left/right folder" or "stereo video".
    pub kind: String,
    /// The folder or files, as given when the server started.
    pub name: String,
    pub frames: usize,
    /// Whether a calibration is known (else no 3D points).
    pub calibrated: bool,
    /// The unit of the 3D points and of Z: the calibration's, "mm" (Middlebury's calib.txt) or
    /// "m" (the other formats); `null` without a calibration.
    pub unit: Option<String>,
}

/// The name of the unit of a rig's 3D points, from [`StereoRig::units_per_metre`].
pub fn unit_name(rig: &StereoRig) -> &'static str {
    /// Units per metre of a calibration in millimetres.
    const MM_PER_M: f64 = 1000.0;
    if rig.units_per_metre() == MM_PER_M {
        "mm"
    } else {
        "m"
    }
}

impl Frames {
    pub fn len(&self) -> usize {
        match self {
            Frames::Stream(s) => s.frames.len(),
            Frames::Pair(_) => 1,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn rig(&self) -> Option<&StereoRig> {
        match self {
            Frames::Stream(s) => s.rig.as_ref(),
            Frames::Pair(p) => p.rig.as_ref(),
        }
    }

    pub fn info(&self) -> SourceInfo {
        let (kind, name) = match self {
            Frames::Stream(s) => (s.kind.to_string(), s.root.display().to_string()),
            Frames::Pair(p) => (
                "stereo pair".to_string(),
                format!("{} + {}", p.left_path.display(), p.right_path.display()),
            ),
        };
        SourceInfo {
            kind,
            name,
            frames: self.len(),
            calibrated: self.rig().is_some(),
            unit: self.rig().map(|r| unit_name(r).to_string()),
        }
    }

    /// Frame `i`'s left and right images; a frame past the end is not found, a frame that cannot
    /// be read says why.
    pub fn load(&self, i: usize) -> Result<(ColorImage, ColorImage), WebError> {
        if i >= self.len() {
            return Err(WebError::NotFound(format!(
                "frame {i}: the source has {} frame(s)",
                self.len()
            )));
        }
        match self {
            Frames::Pair(p) => Ok((p.left.clone(), p.right.clone())),
            Frames::Stream(s) => s
                .load(&s.frames[i])
                .map_err(|reason| WebError::Unprocessable(format!("frame {i} cannot be read: {reason}"))),
        }
    }

    /// Where frame `i`'s left image lives on disk, when it is a file (not a video frame): a
    /// lesson's provenance.
    pub fn left_file(&self, i: usize) -> Option<PathBuf> {
        match self {
            Frames::Pair(p) => Some(p.left_path.clone()).filter(|_| i == 0),
            Frames::Stream(s) if s.kind != cogstereo_stream::SourceKind::Video => {
                s.frames.get(i).map(|f| f.left.clone())
            }
            Frames::Stream(_) => None,
        }
    }

    /// Every left file the source lists: the only files a sample thumbnail may be read from.
    pub fn left_files(&self) -> Vec<PathBuf> {
        (0..self.len()).filter_map(|i| self.left_file(i)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig(baseline: f64) -> StereoRig {
        StereoRig::rectified(1000.0, 320.0, 320.0, 240.0, baseline, 640, 480, None).unwrap()
    }

    #[test]
    fn the_unit_is_the_calibrations() {
        // Middlebury's motorcycle: 193.001 mm; EuRoC: 0.110 m; KITTI: 0.54 m.
        assert_eq!(unit_name(&rig(193.001)), "mm");
        assert_eq!(unit_name(&rig(0.110)), "m");
        assert_eq!(unit_name(&rig(0.54)), "m");
    }
}
