//! Stereo video files, decoded by the `ffmpeg` program through a pipe.
//!
//! A source is one file holding both views, side by side or top and bottom ([`Layout`]), or
//! two files, one per camera. `ffprobe -of json` gives the size, the frame rate and the frame
//! count first; `ffmpeg -f rawvideo -pix_fmt rgb24 -` then writes the frames to a pipe and each
//! frame is read as exactly `width * height * 3` bytes. The program, not a linked library,
//! keeps FFmpeg's system libraries out of the build: only running a video needs it installed.
//!
//! A video that ends early (a truncated file) is not an error: the frames the header promised
//! and ffmpeg did not deliver are skipped with the reason, and the ones before are unaffected.
//!
//! Any frame can be asked for, in any order (a player seeks back): a frame before the one the
//! pipe gives next restarts ffmpeg with `select=gte(n,i)`, which decodes the frames before `i`
//! but neither converts nor pipes them; frames ahead are read off the pipe and dropped.

use crate::error::{Result, StreamError};
use crate::source::SkipReason;
use cogstereo::image::{ImageLimits, CHANNELS};
use cogstereo::ColorImage;
use serde::Deserialize;
use std::fmt;
use std::io::{ErrorKind, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::str::FromStr;
use std::thread::JoinHandle;

/// The decoder program.
pub const FFMPEG: &str = "ffmpeg";
/// The probe program, installed with ffmpeg.
pub const FFPROBE: &str = "ffprobe";
/// How to install both, said in the error when one is missing.
pub const INSTALL_HINT: &str = "it comes with FFmpeg: install ffmpeg (Debian/Ubuntu: apt-get install ffmpeg)";
/// The last characters of ffmpeg's error output a skip reason quotes.
const STDERR_TAIL: usize = 300;

/// How one video file holds the two views.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Left view in the left half, right view in the right half.
    SideBySide,
    /// Left view in the top half, right view in the bottom half.
    TopBottom,
    /// One view: a monocular video or camera, whose frames are detected and tracked without 3D.
    Mono,
}

impl Layout {
    pub const ALL: [Layout; 3] = [Layout::SideBySide, Layout::TopBottom, Layout::Mono];
    /// The names [`Layout::from_str`] takes, in the order of [`Layout::ALL`].
    pub const NAMES: [&'static str; 3] = ["side-by-side", "top-bottom", "mono"];

    /// The name a user gives it (`--layout`, Python's `layout=`).
    pub fn name(self) -> &'static str {
        match self {
            Layout::SideBySide => Self::NAMES[0],
            Layout::TopBottom => Self::NAMES[1],
            Layout::Mono => Self::NAMES[2],
        }
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Layout {
    type Err = StreamError;

    /// A layout by its name; an unknown name is an error naming it and the accepted ones.
    fn from_str(name: &str) -> Result<Self> {
        Layout::ALL
            .into_iter()
            .find(|l| l.name() == name)
            .ok_or_else(|| StreamError::UnknownLayout {
                name: name.into(),
                accepted: format!("{}, {} or {}", Self::NAMES[0], Self::NAMES[1], Self::NAMES[2]),
            })
    }
}

/// A stereo video source.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VideoInput {
    /// One file with both views in `layout`.
    Stacked { path: PathBuf, layout: Layout },
    /// One file per camera.
    Pair { left: PathBuf, right: PathBuf },
}

impl VideoInput {
    /// The file that names the source (the left one of a pair).
    pub fn path(&self) -> &Path {
        match self {
            VideoInput::Stacked { path, .. } => path,
            VideoInput::Pair { left, .. } => left,
        }
    }
}

/// What `ffprobe` says of a file's first video stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VideoInfo {
    pub width: usize,
    pub height: usize,
    pub fps: f64,
    /// Frames the file's header (or, without one, its packets) counts.
    pub frames: usize,
}

#[derive(Deserialize)]
struct Probe {
    #[serde(default)]
    streams: Vec<ProbeStream>,
}

#[derive(Deserialize)]
struct ProbeStream {
    width: Option<u64>,
    height: Option<u64>,
    avg_frame_rate: Option<String>,
    r_frame_rate: Option<String>,
    nb_frames: Option<String>,
    nb_read_packets: Option<String>,
}

/// A rate as ffprobe writes it, `30000/1001` or `25`; `None` for `0/0` and the like.
fn parse_rate(text: &str) -> Option<f64> {
    let (n, d) = text.split_once('/').unwrap_or((text, "1"));
    let rate = n.trim().parse::<f64>().ok()? / d.trim().parse::<f64>().ok()?;
    (rate.is_finite() && rate > 0.0).then_some(rate)
}

/// Starts `program`, saying how to install it when it is not there.
pub(crate) fn spawn(command: &mut Command, program: &'static str, path: &Path) -> Result<Child> {
    command.spawn().map_err(|e| match e.kind() {
        ErrorKind::NotFound => StreamError::MissingProgram {
            program,
            hint: INSTALL_HINT,
        },
        _ => StreamError::Io {
            path: path.into(),
            reason: format!("cannot run {program}: {e}"),
        },
    })
}

/// The size, frame rate and frame count of `path`'s first video stream.
pub fn probe(path: &Path) -> Result<VideoInfo> {
    let not_video = |reason: String| StreamError::NotASource {
        path: path.into(),
        reason,
    };
    if !path.is_file() {
        return Err(not_video("no such file".into()));
    }
    let out = run_probe(
        path,
        &["-count_packets".into()],
        "stream=width,height,avg_frame_rate,r_frame_rate,nb_frames,nb_read_packets",
    )?;
    parse_probe(&out, path, &ImageLimits::current())
}

/// ffprobe's JSON of `path`'s first video stream's `entries`, with `options` before the input;
/// an input it cannot read is an error with what it said.
pub(crate) fn run_probe(path: &Path, options: &[String], entries: &str) -> Result<Vec<u8>> {
    let not_video = |reason: String| StreamError::NotASource {
        path: path.into(),
        reason,
    };
    let mut command = Command::new(FFPROBE);
    command
        .args(["-v", "error"])
        .args(options)
        .args(["-select_streams", "v:0", "-of", "json", "-show_entries", entries])
        .arg(path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let out = spawn(&mut command, FFPROBE, path)?
        .wait_with_output()
        .map_err(|e| StreamError::Io {
            path: path.into(),
            reason: e.to_string(),
        })?;
    if !out.status.success() {
        // One line: the CLI's error is one line.
        let said = String::from_utf8_lossy(&out.stderr);
        let said: Vec<&str> = said.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
        return Err(not_video(format!("ffprobe cannot read it: {}", said.join("; "))));
    }
    Ok(out.stdout)
}

/// The most frames a video may list: a frame is listed before it is read, so a header claiming
/// billions of frames would otherwise fill memory. 10^6 frames are 9 hours at 30 fps.
pub const MAX_VIDEO_FRAMES: usize = 1_000_000;

/// Reads `ffprobe -of json`'s output for `path`: the first video stream's size, rate and frame
/// count. A frame over `limits` (its raw RGB buffer is allocated per frame) or a count over
/// [`MAX_VIDEO_FRAMES`] is an error naming the limit.
pub fn parse_probe(json: &[u8], path: &Path, limits: &ImageLimits) -> Result<VideoInfo> {
    parse_stream(json, path, limits, true)
}

/// [`parse_probe`] for a live input (a camera), which has no frame count: `frames` is 0.
pub fn parse_live_probe(json: &[u8], path: &Path, limits: &ImageLimits) -> Result<VideoInfo> {
    parse_stream(json, path, limits, false)
}

/// The first video stream of ffprobe's output; its frame count only when `counted`.
fn parse_stream(json: &[u8], path: &Path, limits: &ImageLimits, counted: bool) -> Result<VideoInfo> {
    let not_video = |reason: String| StreamError::NotASource {
        path: path.into(),
        reason,
    };
    let probe: Probe = serde_json::from_slice(json).map_err(|e| not_video(format!("ffprobe's output: {e}")))?;
    let s = probe
        .streams
        .first()
        .ok_or_else(|| not_video("no video stream".into()))?;
    let (width, height) = match (s.width, s.height) {
        (Some(w), Some(h)) if w > 0 && h > 0 => (w, h),
        _ => return Err(not_video("the video stream has no frame size".into())),
    };
    limits.check(path, width, height)?;
    let fps = [&s.avg_frame_rate, &s.r_frame_rate]
        .into_iter()
        .find_map(|r| r.as_deref().and_then(parse_rate))
        .ok_or_else(|| not_video("the video stream has no frame rate".into()))?;
    // The header's count where there is one: a truncated file then lists the frames it lost.
    let count = |n: &Option<String>| n.as_deref().and_then(|n| n.parse::<usize>().ok()).filter(|&n| n > 0);
    let frames = match counted {
        true => count(&s.nb_frames)
            .or_else(|| count(&s.nb_read_packets))
            .ok_or_else(|| not_video("the video stream has no frames".into()))?,
        false => 0,
    };
    if frames > MAX_VIDEO_FRAMES {
        return Err(StreamError::TooManyFrames {
            path: path.into(),
            frames,
            limit: MAX_VIDEO_FRAMES,
        });
    }
    // Both fit usize: the pixel limit (a u64) holds width x height.
    Ok(VideoInfo {
        width: width as usize,
        height: height as usize,
        fps,
        frames,
    })
}

/// One running `ffmpeg` writing raw RGB frames of one file (or one device, see
/// [`crate::camera`]).
#[derive(Debug)]
pub(crate) struct Decoder {
    path: PathBuf,
    /// ffmpeg's options for the input, before `-i` (a camera's `-f v4l2`, its size and rate).
    input_options: Vec<String>,
    width: usize,
    height: usize,
    child: Child,
    stdout: ChildStdout,
    /// ffmpeg's error output, drained on its own thread so that a chatty ffmpeg never blocks.
    stderr: Option<JoinHandle<String>>,
    /// The index of the next frame the pipe gives (frames read so far, with those skipped by
    /// a restart).
    read: usize,
    /// Why the pipe ended, once it has.
    ended: Option<String>,
}

impl Decoder {
    /// Starts ffmpeg on `path`; its first frame out is decoded frame `first` (from 0).
    fn start(path: &Path, info: &VideoInfo, first: usize) -> Result<Self> {
        Self::start_with(path, &[], info, first)
    }

    /// [`Decoder::start`] with ffmpeg's `input_options` for the input.
    pub(crate) fn start_with(path: &Path, input_options: &[String], info: &VideoInfo, first: usize) -> Result<Self> {
        let mut command = Command::new(FFMPEG);
        command
            .args(["-v", "error", "-nostdin"])
            .args(input_options)
            .arg("-i")
            .arg(path)
            // One output frame per decoded frame: no frames dropped or doubled to fit a rate.
            // `-vsync`, not 5.1's `-fps_mode`, so that ffmpeg 4 (Ubuntu 22.04) runs it too.
            .args(["-map", "0:v:0", "-vsync", "passthrough"]);
        if first > 0 {
            // `n` counts decoded frames, as the pipe's frames are counted without the filter;
            // the comma is escaped from the filter graph's syntax.
            command.arg("-vf").arg(format!("select=gte(n\\,{first})"));
        }
        command
            .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = spawn(&mut command, FFMPEG, path)?;
        let broken = || StreamError::Io {
            path: path.into(),
            reason: "ffmpeg's pipes did not open".into(),
        };
        let stdout = child.stdout.take().ok_or_else(broken)?;
        let mut stderr = child.stderr.take().ok_or_else(broken)?;
        let stderr = std::thread::spawn(move || {
            let mut text = String::new();
            // Whatever could be read is kept; the error output is only a hint.
            let _ = stderr.read_to_string(&mut text);
            text
        });
        Ok(Self {
            path: path.into(),
            input_options: input_options.to_vec(),
            width: info.width,
            height: info.height,
            child,
            stdout,
            stderr: Some(stderr),
            read: first,
            ended: None,
        })
    }

    /// Bytes of one frame.
    fn frame_len(&self) -> usize {
        self.width * self.height * CHANNELS
    }

    /// Waits for ffmpeg and says how it ended, with the tail of what it printed.
    fn finish(&mut self) -> String {
        let status = self
            .child
            .wait()
            .map(|s| s.to_string())
            .unwrap_or_else(|e| e.to_string());
        let said = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        let said = said.trim();
        let tail: String = said
            .chars()
            .skip(said.chars().count().saturating_sub(STDERR_TAIL))
            .collect();
        let name = self.path.file_name().unwrap_or_default().to_string_lossy();
        if tail.is_empty() {
            format!("ffmpeg ended {name} after {} frames ({status})", self.read)
        } else {
            format!("ffmpeg ended {name} after {} frames ({status}): {tail}", self.read)
        }
    }

    /// The same file again, from decoded frame `first`.
    fn restart(&mut self, first: usize) -> std::result::Result<(), SkipReason> {
        let info = VideoInfo {
            width: self.width,
            height: self.height,
            fps: 0.0,
            frames: 0,
        };
        // The old decoder is dropped (ffmpeg killed) once the new one runs.
        *self = Decoder::start_with(&self.path, &self.input_options, &info, first)
            .map_err(|e| SkipReason::Failed(e.to_string()))?;
        Ok(())
    }

    /// The next frame's bytes, or why there is none.
    pub(crate) fn next(&mut self) -> std::result::Result<Vec<u8>, SkipReason> {
        if let Some(why) = &self.ended {
            return Err(SkipReason::VideoEnded(why.clone()));
        }
        let mut buf = vec![0u8; self.frame_len()];
        let mut got = 0;
        while got < buf.len() {
            match self.stdout.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => {
                    let why = format!("reading ffmpeg's output: {e}");
                    self.ended = Some(why.clone());
                    return Err(SkipReason::VideoEnded(why));
                }
            }
        }
        if got == buf.len() {
            self.read += 1;
            return Ok(buf);
        }
        let why = self.finish();
        self.ended = Some(why.clone());
        if got == 0 {
            Err(SkipReason::VideoEnded(why))
        } else {
            Err(SkipReason::Unreadable(format!(
                "partial frame: {got} of {} bytes; {why}",
                buf.len()
            )))
        }
    }
}

impl Drop for Decoder {
    fn drop(&mut self) {
        // A stream stopped early leaves ffmpeg writing into a pipe nobody reads.
        if self.ended.is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// The rows `rows` and columns `cols` of a packed RGB frame `width` pixels wide, as an image.
fn region(
    rgb: &[u8],
    width: usize,
    cols: std::ops::Range<usize>,
    rows: std::ops::Range<usize>,
) -> cogstereo::Result<ColorImage> {
    let (w, h) = (cols.len(), rows.len());
    let mut planes: [Vec<f32>; CHANNELS] = std::array::from_fn(|_| Vec::with_capacity(w * h));
    for y in rows {
        let line = &rgb[(y * width + cols.start) * CHANNELS..(y * width + cols.end) * CHANNELS];
        for px in line.chunks_exact(CHANNELS) {
            for (plane, &v) in planes.iter_mut().zip(px) {
                plane.push(f32::from(v));
            }
        }
    }
    ColorImage::from_planes(w, h, planes)
}

/// The left and right views of one stacked frame.
pub(crate) fn split(
    rgb: &[u8],
    info: &VideoInfo,
    layout: Layout,
) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
    let (w, h) = (info.width, info.height);
    let (left, right) = match layout {
        Layout::Mono => return Ok((whole(rgb, info)?, crate::source::no_view())),
        Layout::SideBySide => (region(rgb, w, 0..w / 2, 0..h), region(rgb, w, w / 2..w, 0..h)),
        Layout::TopBottom => (region(rgb, w, 0..w, 0..h / 2), region(rgb, w, 0..w, h / 2..h)),
    };
    let bad = |e: cogstereo::Error| SkipReason::Unreadable(e.to_string());
    Ok((left.map_err(bad)?, right.map_err(bad)?))
}

/// One whole frame as an image.
fn whole(rgb: &[u8], info: &VideoInfo) -> std::result::Result<ColorImage, SkipReason> {
    region(rgb, info.width, 0..info.width, 0..info.height).map_err(|e| SkipReason::Unreadable(e.to_string()))
}

/// The decoders of a video source, read frame after frame.
#[derive(Debug)]
enum Decoders {
    Stacked {
        decoder: Decoder,
        info: VideoInfo,
        layout: Layout,
    },
    Pair {
        left: (Decoder, VideoInfo),
        right: (Decoder, VideoInfo),
    },
}

/// A video source's frames, decoded in order.
#[derive(Debug)]
pub struct VideoFrames {
    decoders: Decoders,
    /// The index of the frame the next read gives.
    next: usize,
}

/// A video source, opened: its frame count and rate, and the frames.
#[derive(Debug)]
pub struct OpenVideo {
    /// Frames the source lists (for a pair, the shorter file's).
    pub frames: usize,
    pub fps: f64,
    pub decoder: VideoFrames,
}

/// Probes the files of `input` and starts decoding. A stacked frame that cannot be cut into two
/// views of one size (a side-by-side frame of odd width) is an error.
pub fn open(input: &VideoInput) -> Result<OpenVideo> {
    match input {
        VideoInput::Stacked { path, layout } => {
            let info = probe(path)?;
            check_split(path, &info, *layout)?;
            Ok(OpenVideo {
                frames: info.frames,
                fps: info.fps,
                decoder: VideoFrames {
                    decoders: Decoders::Stacked {
                        decoder: Decoder::start(path, &info, 0)?,
                        info,
                        layout: *layout,
                    },
                    next: 0,
                },
            })
        }
        VideoInput::Pair { left, right } => {
            let (li, ri) = (probe(left)?, probe(right)?);
            Ok(OpenVideo {
                frames: li.frames.min(ri.frames),
                fps: li.fps,
                decoder: VideoFrames {
                    decoders: Decoders::Pair {
                        left: (Decoder::start(left, &li, 0)?, li),
                        right: (Decoder::start(right, &ri, 0)?, ri),
                    },
                    next: 0,
                },
            })
        }
    }
}

/// A stacked frame must cut into two views of one size: an odd side cannot.
pub(crate) fn check_split(path: &Path, info: &VideoInfo, layout: Layout) -> Result<()> {
    let odd = match layout {
        Layout::SideBySide => (info.width % 2 == 1).then(|| format!("width {}", info.width)),
        Layout::TopBottom => (info.height % 2 == 1).then(|| format!("height {}", info.height)),
        Layout::Mono => None,
    };
    match odd {
        Some(what) => Err(StreamError::NotASource {
            path: path.into(),
            reason: format!(
                "a {layout} frame must split into two equal views, but its {what} is odd ({}x{})",
                info.width, info.height
            ),
        }),
        None => Ok(()),
    }
}

impl VideoFrames {
    /// The next frame's two views.
    fn read_next(&mut self) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
        self.next += 1;
        match &mut self.decoders {
            Decoders::Stacked { decoder, info, layout } => split(&decoder.next()?, info, *layout),
            Decoders::Pair { left, right } => {
                // Both read before either fails, so that the two files stay in step.
                let (l, r) = (left.0.next(), right.0.next());
                Ok((whole(&l?, &left.1)?, whole(&r?, &right.1)?))
            }
        }
    }

    /// Passes over the next frame without making images of it; only the end of the video
    /// matters.
    fn skip_next(&mut self) -> std::result::Result<(), SkipReason> {
        self.next += 1;
        let ended = |r: std::result::Result<Vec<u8>, SkipReason>| match r {
            Err(e @ SkipReason::VideoEnded(_)) => Err(e),
            _ => Ok(()),
        };
        match &mut self.decoders {
            Decoders::Stacked { decoder, .. } => ended(decoder.next()),
            Decoders::Pair { left, right } => {
                let (l, r) = (left.0.next(), right.0.next());
                ended(l).and(ended(r))
            }
        }
    }

    /// Restarts the decoders so that the next frame read is frame `index`.
    fn restart(&mut self, index: usize) -> std::result::Result<(), SkipReason> {
        match &mut self.decoders {
            Decoders::Stacked { decoder, .. } => decoder.restart(index)?,
            Decoders::Pair { left, right } => {
                left.0.restart(index)?;
                right.0.restart(index)?;
            }
        }
        self.next = index;
        Ok(())
    }

    /// Frame `index`'s two views, in any order: an earlier index restarts the decoders at it,
    /// a later one reads past the frames between.
    pub fn frame(&mut self, index: usize) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
        if index < self.next {
            self.restart(index)?;
        }
        while self.next < index {
            self.skip_next()?;
        }
        self.read_next()
    }
}

impl crate::source::FrameReader for VideoFrames {
    fn frame(&mut self, index: usize) -> std::result::Result<(ColorImage, ColorImage), SkipReason> {
        VideoFrames::frame(self, index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_layout_is_read_by_its_name_and_an_unknown_one_is_named_with_the_accepted_ones() {
        for l in Layout::ALL {
            assert_eq!(l.name().parse::<Layout>().unwrap(), l);
            assert_eq!(l.to_string(), l.name());
        }
        let e = "diagonal".parse::<Layout>().unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown layout 'diagonal': expected side-by-side, top-bottom or mono"
        );
    }

    #[test]
    fn rates_parse_as_ffprobe_writes_them() {
        assert_eq!(parse_rate("25/1"), Some(25.0));
        assert_eq!(parse_rate("20"), Some(20.0));
        assert!((parse_rate("30000/1001").unwrap() - 29.97).abs() < 0.01);
        assert_eq!(parse_rate("0/0"), None);
        assert_eq!(parse_rate("x"), None);
    }

    #[test]
    fn a_stacked_frame_splits_into_its_two_views() {
        // 4x2 RGB: the left half red 10, the right half red 20; the top row green 1, bottom 2.
        let info = VideoInfo {
            width: 4,
            height: 2,
            fps: 1.0,
            frames: 1,
        };
        let rgb: Vec<u8> = (0..2)
            .flat_map(|y| (0..4).flat_map(move |x| [if x < 2 { 10 } else { 20 }, y + 1, 0]))
            .collect();
        let (l, r) = split(&rgb, &info, Layout::SideBySide).unwrap();
        assert_eq!((l.width(), l.height()), (2, 2));
        assert_eq!((l.get(0, 1, 1), r.get(0, 0, 0), r.get(1, 1, 1)), (10.0, 20.0, 2.0));
        let (t, b) = split(&rgb, &info, Layout::TopBottom).unwrap();
        assert_eq!((t.width(), t.height()), (4, 1));
        assert_eq!((t.get(1, 3, 0), b.get(1, 0, 0), b.get(0, 3, 0)), (1.0, 2.0, 20.0));
    }

    #[test]
    fn a_missing_file_is_not_a_source() {
        let e = probe(Path::new("/nonexistent/video.mp4")).unwrap_err();
        assert!(matches!(e, StreamError::NotASource { .. }), "{e}");
    }
}
