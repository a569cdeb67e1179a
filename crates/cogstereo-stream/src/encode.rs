//! Writing a video (`run --video OUT.mp4`): RGB frames piped into the `ffmpeg` program, as
//! [`crate::video`] reads them, so FFmpeg stays a program to install rather than a library to link.
//! The container follows the file's extension and ffmpeg picks its default encoder for it
//! (H.264 for `.mp4` where ffmpeg has libx264); frames are padded to even sizes for 4:2:0.

use crate::error::{Result, StreamError};
use crate::video::{spawn, FFMPEG};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::thread::JoinHandle;

/// The frame rate of a video written from a source without timestamps.
pub const DEFAULT_FPS: f64 = 10.0;

/// A video being written, one RGB frame at a time.
#[derive(Debug)]
pub struct VideoWriter {
    path: PathBuf,
    width: usize,
    height: usize,
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: Option<JoinHandle<String>>,
    written: usize,
}

impl VideoWriter {
    /// Starts ffmpeg writing `path` from frames of `width` x `height` at `fps`.
    pub fn create(path: &Path, width: usize, height: usize, fps: f64) -> Result<Self> {
        let bad = |reason: String| StreamError::Io {
            path: path.into(),
            reason,
        };
        if width == 0 || height == 0 {
            return Err(bad(format!("cannot write {width}x{height} frames")));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(bad(format!("frame rate {fps} must be positive")));
        }
        let mut command = Command::new(FFMPEG);
        command
            .args(["-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"])
            .args(["-s", &format!("{width}x{height}"), "-r", &format!("{fps}"), "-i", "-"])
            .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = spawn(&mut command, FFMPEG, path)?;
        let stdin = child.stdin.take();
        let stderr = child.stderr.take().map(|mut e| {
            std::thread::spawn(move || {
                let mut text = String::new();
                // Only a hint for the error message.
                let _ = e.read_to_string(&mut text);
                text
            })
        });
        Ok(Self {
            path: path.into(),
            width,
            height,
            child,
            stdin,
            stderr,
            written: 0,
        })
    }

    /// Appends one frame: `rgb` is packed 8-bit RGB of the writer's size.
    pub fn write(&mut self, rgb: &[u8], width: usize, height: usize) -> Result<()> {
        if (width, height) != (self.width, self.height) || rgb.len() != width * height * 3 {
            return Err(StreamError::Io {
                path: self.path.clone(),
                reason: format!(
                    "frame {} is {width}x{height} ({} bytes), but the video is {}x{}",
                    self.written,
                    rgb.len(),
                    self.width,
                    self.height
                ),
            });
        }
        let written = self.stdin.as_mut().map(|s| s.write_all(rgb));
        match written {
            Some(Ok(())) => {
                self.written += 1;
                Ok(())
            }
            _ => Err(self.failed("ffmpeg stopped taking frames")),
        }
    }

    /// Closes the video and waits for ffmpeg; gives the frames written.
    pub fn finish(mut self) -> Result<usize> {
        drop(self.stdin.take());
        match self.child.wait() {
            Ok(status) if status.success() => Ok(self.written),
            Ok(status) => Err(self.failed(&format!("ffmpeg failed ({status})"))),
            Err(e) => Err(self.failed(&e.to_string())),
        }
    }

    fn failed(&mut self, what: &str) -> StreamError {
        drop(self.stdin.take());
        let _ = self.child.wait();
        let said = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        StreamError::Io {
            path: self.path.clone(),
            reason: format!("{what} after {} frames: {}", self.written, said.trim()),
        }
    }
}

impl Drop for VideoWriter {
    fn drop(&mut self) {
        // Closing ffmpeg's input ends the file cleanly even when `finish` was not called.
        drop(self.stdin.take());
        let _ = self.child.wait();
    }
}
