//! Live stereo cameras, read by the `ffmpeg` program through its input devices, as
//! video files are ([`crate::video`]): `ffmpeg -f v4l2 -i /dev/videoN` on Linux. A UVC stereo
//! camera gives both views in one frame, side by side (the usual) or top and bottom.
//!
//! A camera has no length: its frames are not listed up front ([`crate::Source::live`]). The
//! stream reads them as they come, until the device ends, `--max-frames` is reached or the stream
//! is stopped. Each frame's time is the wall-clock seconds since the first frame.
//!
//! Any of ffmpeg's input devices works through [`CameraInput::format`] (`avfoundation` on macOS,
//! `dshow` on Windows); so does any input ffmpeg reads as a live stream (an MJPEG or RTSP stream),
//! which is how the tests feed it without a device.

use crate::error::{Result, StreamError};
use crate::source::SkipReason;
use crate::video::{self, Decoder, Layout, VideoInfo};
use cogstereo::image::ImageLimits;
use cogstereo::ColorImage;
use std::path::PathBuf;

/// ffmpeg's input format of a camera unless told otherwise: Video4Linux2.
pub const DEFAULT_CAMERA_FORMAT: &str = "v4l2";

/// A frame size asked of the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameSize {
    pub width: usize,
    pub height: usize,
}

impl std::str::FromStr for FrameSize {
    type Err = String;

    /// `WIDTHxHEIGHT`, as ffmpeg's `-video_size` takes it.
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("{s:?} is not a frame size: expected WIDTHxHEIGHT, e.g. 1280x480");
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let (width, height) = (
            w.trim().parse().map_err(|_| bad())?,
            h.trim().parse().map_err(|_| bad())?,
        );
        if width == 0 || height == 0 {
            return Err(bad());
        }
        Ok(Self { width, height })
    }
}

/// A live stereo camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraInput {
    /// The device (`/dev/video0`) or what the input format takes as its input.
    pub device: PathBuf,
    /// ffmpeg's input format ([`DEFAULT_CAMERA_FORMAT`]).
    pub format: String,
    /// How the frame holds the two views.
    pub layout: Layout,
    /// The frame size to ask for (both views); the device's own when `None`.
    pub size: Option<FrameSize>,
    /// The frame rate to ask for; the device's own when `None`.
    pub fps: Option<f64>,
}

impl CameraInput {
    /// A V4L2 device whose frames hold the views in `layout`, at its own size and rate.
    pub fn v4l2(device: impl Into<PathBuf>, layout: Layout) -> Self {
        Self {
            device: device.into(),
            format: DEFAULT_CAMERA_FORMAT.into(),
            layout,
            size: None,
            fps: None,
        }
    }

    /// ffmpeg's (and ffprobe's) options for the input.
    fn options(&self) -> Vec<String> {
        let mut o = vec!["-f".to_string(), self.format.clone()];
        if let Some(s) = self.size {
            o.extend(["-video_size".into(), format!("{}x{}", s.width, s.height)]);
        }
        if let Some(f) = self.fps {
            o.extend(["-framerate".into(), f.to_string()]);
        }
        o
    }
}

/// A camera's frames as they come.
#[derive(Debug)]
pub struct CameraFrames {
    decoder: Decoder,
    info: VideoInfo,
    layout: Layout,
}

/// An opened camera: its frame size and rate (both views together), and its frames.
#[derive(Debug)]
pub struct OpenCamera {
    pub info: VideoInfo,
    pub frames: CameraFrames,
}

/// Asks ffprobe for the camera's frame size and rate, then starts ffmpeg on it. A device that
/// cannot be opened, or whose frame does not cut into two equal views, is an error.
pub fn open(input: &CameraInput) -> Result<OpenCamera> {
    if !input.fps.is_none_or(|f| f.is_finite() && f > 0.0) {
        return Err(StreamError::NotASource {
            path: input.device.clone(),
            reason: format!("frame rate {:?} must be above 0", input.fps),
        });
    }
    let options = input.options();
    let json = video::run_probe(
        &input.device,
        &options,
        "stream=width,height,avg_frame_rate,r_frame_rate",
    )?;
    let info = video::parse_live_probe(&json, &input.device, &ImageLimits::current())?;
    video::check_split(&input.device, &info, input.layout)?;
    Ok(OpenCamera {
        info,
        frames: CameraFrames {
            decoder: Decoder::start_with(&input.device, &options, &info, 0)?,
            info,
            layout: input.layout,
        },
    })
}

impl crate::source::FrameReader for CameraFrames {
    /// The camera's next frame, whatever `index` is: a live source is read in order only.
    fn frame(&mut self, _index: usize) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
        video::split(&self.decoder.next()?, &self.info, self.layout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_sizes_parse_as_ffmpeg_writes_them() {
        assert_eq!(
            "1280x480".parse::<FrameSize>(),
            Ok(FrameSize {
                width: 1280,
                height: 480
            })
        );
        for bad in ["1280", "x480", "0x480", "1280x-1", "axb"] {
            let e = bad.parse::<FrameSize>().unwrap_err();
            assert!(e.contains("WIDTHxHEIGHT"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_options_name_the_format_size_and_rate() {
        let mut c = CameraInput::v4l2("/dev/video0", Layout::SideBySide);
        assert_eq!(c.options(), ["-f", "v4l2"]);
        c.size = Some(FrameSize {
            width: 1280,
            height: 480,
        });
        c.fps = Some(30.0);
        assert_eq!(
            c.options(),
            ["-f", "v4l2", "-video_size", "1280x480", "-framerate", "30"]
        );
    }

    #[test]
    fn a_bad_rate_is_refused_before_ffmpeg_starts() {
        let mut c = CameraInput::v4l2("/dev/video0", Layout::SideBySide);
        c.fps = Some(0.0);
        let e = open(&c).unwrap_err().to_string();
        assert!(e.contains("/dev/video0") && e.contains("frame rate"), "{e}");
    }
}
