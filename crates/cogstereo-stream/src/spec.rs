//! The source a user names, before anything is read, and the one place that opens it: a folder
//! (recognised as [`crate::source`] lists), a video file with its [`Layout`] (a file without one
//! holds one view), two video files (one per camera), or a live camera. The CLI, the Python
//! bindings and through the CLI the web UI name their sources this way.

use crate::camera::CameraInput;
use crate::error::{Result, StreamError};
use crate::source::Source;
use crate::video::{Layout, VideoInput};
use cogstereo::geometry::StereoRig;
use std::path::PathBuf;

/// What the user names as a stream's source.
#[derive(Debug, Clone, Default)]
pub struct SourceSpec {
    /// A folder, a video file, or the left camera's video (with `right_video`).
    pub path: Option<PathBuf>,
    /// The right camera's video file: `path` is then the left one's.
    pub right_video: Option<PathBuf>,
    /// A live camera instead of `path`, with its own layout.
    pub camera: Option<CameraInput>,
    /// How a video file holds the views; a file without one holds one view.
    pub layout: Option<Layout>,
    /// Replaces the source's own calibration (none: the source's, else no 3D).
    pub calibration: Option<StereoRig>,
    /// Only the first this many frames.
    pub max_frames: Option<usize>,
}

/// What a [`SourceSpec`] names, resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum SourceInput {
    /// A folder: EuRoC/ASL, KITTI, left/right, or one camera's images.
    Folder(PathBuf),
    Video(VideoInput),
    Camera(CameraInput),
}

impl SourceSpec {
    /// A folder or a file at `path`, with the source's own calibration.
    pub fn at(path: impl Into<PathBuf>) -> Self {
        Self {
            path: Some(path.into()),
            ..Self::default()
        }
    }

    /// What the spec names: a camera first, then two video files, a file with its layout (one
    /// view without one), else a folder.
    pub fn input(&self) -> Result<SourceInput> {
        if let Some(camera) = &self.camera {
            return Ok(SourceInput::Camera(camera.clone()));
        }
        let Some(path) = &self.path else {
            return Err(StreamError::NoSource {
                hint: "give a folder, a video file, two video files (left and right) or a camera",
            });
        };
        let video = |layout| {
            SourceInput::Video(VideoInput::Stacked {
                path: path.clone(),
                layout,
            })
        };
        Ok(match (&self.right_video, self.layout) {
            (Some(right), _) => SourceInput::Video(VideoInput::Pair {
                left: path.clone(),
                right: right.clone(),
            }),
            (None, Some(layout)) => video(layout),
            (None, None) if path.is_file() => video(Layout::Mono),
            (None, None) => SourceInput::Folder(path.clone()),
        })
    }

    /// Opens the source the spec names, cut to its `max_frames`. What cannot be a source is
    /// one error naming it.
    pub fn open(&self) -> Result<Source> {
        let calibration = self.calibration.clone();
        let mut source = match self.input()? {
            SourceInput::Folder(path) => Source::open(&path, calibration)?,
            SourceInput::Video(input) => Source::open_video(&input, calibration)?,
            SourceInput::Camera(input) => Source::open_camera(&input, calibration)?,
        };
        if let Some(n) = self.max_frames {
            source.truncate(n);
        }
        Ok(source)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::tests::touch;

    #[test]
    fn a_spec_names_a_camera_two_videos_a_laid_out_file_a_lone_file_or_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("clip.mp4");
        touch(&file);
        let camera = CameraInput::v4l2("/dev/video0", Layout::Mono);
        let spec = SourceSpec {
            camera: Some(camera.clone()),
            ..SourceSpec::at(&file)
        };
        assert_eq!(spec.input().unwrap(), SourceInput::Camera(camera));
        let pair = SourceSpec {
            right_video: Some("r.avi".into()),
            ..SourceSpec::at("l.avi")
        };
        assert!(matches!(
            pair.input().unwrap(),
            SourceInput::Video(VideoInput::Pair { .. })
        ));
        let stacked = SourceSpec {
            layout: Some(Layout::TopBottom),
            ..SourceSpec::at(&file)
        };
        let laid_out = |layout| {
            SourceInput::Video(VideoInput::Stacked {
                path: file.clone(),
                layout,
            })
        };
        assert_eq!(stacked.input().unwrap(), laid_out(Layout::TopBottom));
        assert_eq!(SourceSpec::at(&file).input().unwrap(), laid_out(Layout::Mono));
        assert_eq!(
            SourceSpec::at(dir.path()).input().unwrap(),
            SourceInput::Folder(dir.path().into())
        );
        let e = SourceSpec::default().open().unwrap_err();
        assert!(matches!(e, StreamError::NoSource { .. }), "{e}");
    }

    #[test]
    fn opening_cuts_to_max_frames_and_a_folder_of_nothing_is_one_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["a.png", "b.png", "c.png"] {
            touch(&dir.path().join(n));
        }
        let spec = SourceSpec {
            max_frames: Some(2),
            ..SourceSpec::at(dir.path())
        };
        assert_eq!(spec.open().unwrap().frames.len(), 2);
        let empty = tempfile::tempdir().unwrap();
        let e = SourceSpec::at(empty.path()).open().unwrap_err().to_string();
        assert!(
            e.contains(&empty.path().display().to_string()) && e.contains("not a stereo source"),
            "{e}"
        );
    }
}
