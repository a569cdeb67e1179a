//! A stereo video runs like the folder of its frames: synthetic frames are encoded at test time
//! by ffmpeg as a side-by-side MJPEG AVI and an H.264 MP4, and the buoy is found and tracked
//! through both as through the folder. A truncated AVI runs to the end of what decodes and
//! lists the lost frames as skipped. Without ffmpeg the test says so and passes, unless
//! `COGSTEREO_REQUIRE_DATA=1` (set by `.ci/run`) makes it a failure. A live camera is fed the
//! same frames as an MJPEG stream.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use cogstereo_stream::{CameraInput, Layout, Source, SourceKind, VideoInput};
use std::path::Path;
use std::process::Command;

const FRAMES: usize = 6;
const FPS: usize = 10;

/// Whether ffmpeg is installed (see [`cogstereo_testdata::program`]).
fn have_ffmpeg() -> bool {
    cogstereo_testdata::program("ffmpeg", "apt-get install ffmpeg")
}

/// Runs `ffmpeg -y -v error ARGS OUT`; it must succeed.
fn ffmpeg(args: &[&str], out: &Path) {
    let status = Command::new("ffmpeg")
        .args(["-y", "-v", "error"])
        .args(args)
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success(), "ffmpeg could not encode {}", out.display());
}

/// `left/%03d.png` and `right/%03d.png` of `dir`, side by side, encoded with `codec`.
fn encode(dir: &Path, codec: &[&str], out: &Path) {
    let rate = FPS.to_string();
    let (left, right) = (dir.join("left/%03d.png"), dir.join("right/%03d.png"));
    let inputs = ["-framerate", &rate, "-i", left.to_str().unwrap()];
    let more = ["-framerate", &rate, "-i", right.to_str().unwrap()];
    ffmpeg(
        &[&inputs[..], &more, &["-filter_complex", "hstack"], codec].concat(),
        out,
    );
}

#[test]
fn a_side_by_side_video_is_tracked_like_the_folder_of_its_frames() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let stream = support::buoy_stream(dir.path(), FRAMES);
    let folder = Source::open(dir.path(), Some(stream.rig.clone())).unwrap();
    let (summary, lines) = stream.run(&folder);
    assert_eq!(summary.processed, FRAMES, "{summary:?}");
    stream.check_tracked("folder", &lines);

    // 4:4:4 keeps the buoy's colour at full resolution (and allows odd frame sizes).
    let avi = dir.path().join("stereo.avi");
    encode(
        dir.path(),
        &["-c:v", "mjpeg", "-q:v", "2", "-pix_fmt", "yuvj444p"],
        &avi,
    );
    let mp4 = dir.path().join("stereo.mp4");
    encode(
        dir.path(),
        &["-c:v", "libx264", "-crf", "18", "-pix_fmt", "yuv444p"],
        &mp4,
    );
    for video in [&avi, &mp4] {
        let input = VideoInput::Stacked {
            path: video.clone(),
            layout: Layout::SideBySide,
        };
        let source = Source::open_video(&input, Some(stream.rig.clone())).unwrap();
        assert_eq!((source.kind, source.frames.len()), (SourceKind::Video, FRAMES));
        assert_eq!(source.frames[2].time, Some(2.0 / FPS as f64));
        let (summary, lines) = stream.run(&source);
        assert_eq!(summary.processed, FRAMES, "{}: {summary:?}", video.display());
        stream.check_tracked(&video.display().to_string(), &lines);
    }

    // An AVI cut short decodes its first frames and lists the rest as skipped, with the reason.
    let bytes = std::fs::read(&avi).unwrap();
    let cut = dir.path().join("cut.avi");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let input = VideoInput::Stacked {
        path: cut.clone(),
        layout: Layout::SideBySide,
    };
    let source = Source::open_video(&input, Some(stream.rig.clone())).unwrap();
    let (summary, lines) = stream.run(&source);
    assert!(summary.processed >= 1 && summary.processed < FRAMES, "{summary:?}");
    assert_eq!(summary.processed + summary.skipped.len(), summary.frames, "{summary:?}");
    let skipped: Vec<usize> = summary.skipped.iter().map(|s| s.frame).collect();
    assert_eq!(
        skipped,
        (summary.processed..summary.frames).collect::<Vec<_>>(),
        "{summary:?}"
    );
    assert!(
        summary
            .skipped
            .iter()
            .all(|s| s.reason.contains("video ended") || s.reason.contains("partial")),
        "{:?}",
        summary.skipped
    );
    eprintln!("cut.avi: {:?}", summary.skipped);
    stream.check_tracked("cut.avi", &lines);
}

/// A 24-frame test pattern (a frame counter drawn on it), `size`, encoded as MJPEG to `out`.
fn pattern(size: &str, out: &Path) {
    let source = format!("testsrc=size={size}:rate={FPS}");
    ffmpeg(
        &[
            "-f",
            "lavfi",
            "-i",
            &source,
            "-frames:v",
            "24",
            "-c:v",
            "mjpeg",
            "-q:v",
            "2",
        ],
        out,
    );
}

#[test]
fn a_video_frame_can_be_read_again_in_any_order() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let stacked = dir.path().join("stacked.avi");
    pattern("128x48", &stacked);
    let (left, right) = (dir.path().join("l.avi"), dir.path().join("r.avi"));
    pattern("64x48", &left);
    pattern("64x48", &right);
    let inputs = [
        VideoInput::Stacked {
            path: stacked,
            layout: Layout::SideBySide,
        },
        VideoInput::Pair { left, right },
    ];
    for input in &inputs {
        // Every frame in order, from one decoder...
        let once = Source::open_video(input, None).unwrap();
        assert_eq!(once.frames.len(), 24);
        let in_order: Vec<_> = once.frames.iter().map(|f| once.load(f).unwrap()).collect();
        // (the frames differ: a frame counter runs in the pattern)
        assert_ne!(in_order[3].0, in_order[20].0);
        assert_ne!(in_order[0].1, in_order[1].1);
        // ...and the same frames again from another, seeking back past more than 16 frames,
        // forward, back to the start, the same frame twice, and the last frame.
        let again = Source::open_video(input, None).unwrap();
        for i in [20, 3, 23, 0, 17, 17, 2, 22, 1] {
            let (l, r) = again.load(&again.frames[i]).unwrap();
            assert!(l == in_order[i].0 && r == in_order[i].1, "{input:?}: frame {i} differs");
        }
    }
}

/// A live camera is read as it comes, with no length known up front: here ffmpeg's MJPEG
/// stream of the buoy's frames side by side (what a UVC stereo camera sends), through the
/// `mjpeg` input format in place of `v4l2` (this machine has no camera device). The buoy is
/// tracked through it as through the folder; the stream ends with the input, or at
/// `--max-frames`; a device that is not there is one clear error.
#[test]
fn a_live_camera_stream_is_tracked_until_it_ends() {
    if !have_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let stream = support::buoy_stream(dir.path(), FRAMES);
    let live = dir.path().join("camera.mjpeg");
    encode(
        dir.path(),
        &["-c:v", "mjpeg", "-q:v", "2", "-pix_fmt", "yuvj444p", "-f", "mjpeg"],
        &live,
    );
    let input = CameraInput {
        format: "mjpeg".into(),
        ..CameraInput::v4l2(&live, Layout::SideBySide)
    };
    let source = Source::open_camera(&input, Some(stream.rig.clone())).unwrap();
    assert_eq!((source.kind, source.frames.len()), (SourceKind::Camera, 0));
    let (summary, lines) = stream.run(&source);
    assert_eq!((summary.frames, summary.processed), (FRAMES, FRAMES), "{summary:?}");
    assert!(summary.skipped.is_empty() && !summary.stopped, "{summary:?}");
    stream.check_tracked("camera", &lines);
    let times: Vec<f64> = lines.iter().map(|l| l.time.unwrap()).collect();
    assert!(times[0] == 0.0 && times.windows(2).all(|w| w[1] >= w[0]), "{times:?}");

    let mut source = Source::open_camera(&input, Some(stream.rig.clone())).unwrap();
    source.truncate(2);
    let (summary, lines) = stream.run(&source);
    assert_eq!(
        (summary.frames, summary.processed, lines.len()),
        (2, 2, 2),
        "{summary:?}"
    );

    let missing = CameraInput::v4l2(dir.path().join("video99"), Layout::SideBySide);
    let e = Source::open_camera(&missing, None).unwrap_err().to_string();
    assert!(e.contains("video99") && e.contains("not a stereo source"), "{e}");
}
