//! A stereo video runs like the folder of its frames: synthetic frames are encoded at test time
//! by ffmpeg as a side-by-side MJPEG AVI and an H.264 MP4, and the buoy is found and tracked
//! through both as through the folder. A truncated AVI runs to the end of what decodes and
//! lists the lost frames as skipped. Without ffmpeg the test says so and passes, unless
//! `COGSTEREO_REQUIRE_DATA=1` (set by `.ci/run`) makes it a failure.

use cogstereo::cognition::{one_box, Cognizer};
use cogstereo::geometry::StereoRig;
use cogstereo::pipeline::{PipelineConfig, Preset};
use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo::Rect;
use cogstereo_stream::{run, Event, FrameLine, Layout, Runner, Source, SourceKind, StreamConfig, Summary, VideoInput};
use std::path::Path;
use std::process::Command;
use std::sync::atomic::AtomicBool;

const FRAMES: usize = 6;
const FPS: usize = 10;

/// Whether ffmpeg is installed (see [`cogstereo_testdata::program`]).
fn have_ffmpeg() -> bool {
    cogstereo_testdata::program("ffmpeg", "apt-get install ffmpeg")
}

/// `left/%03d.png` and `right/%03d.png` of `dir`, side by side, encoded with `codec`.
fn encode(dir: &Path, codec: &[&str], out: &Path) {
    let rate = FPS.to_string();
    let status = Command::new("ffmpeg")
        .args(["-y", "-v", "error", "-framerate", &rate, "-i"])
        .arg(dir.join("left/%03d.png"))
        .args(["-framerate", &rate, "-i"])
        .arg(dir.join("right/%03d.png"))
        .args(["-filter_complex", "hstack"])
        .args(codec)
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success(), "ffmpeg could not encode {}", out.display());
}

fn run_all(source: &Source, cognizers: &[Cognizer], config: PipelineConfig) -> (Summary, Vec<FrameLine>) {
    let mut runner = Runner::new(
        cognizers,
        source.rig.clone(),
        StreamConfig {
            pipeline: config,
            ..StreamConfig::default()
        },
    );
    let mut lines = Vec::new();
    let summary = run(source, &mut runner, &AtomicBool::new(false), |e| {
        if let Event::Frame(line) = e {
            lines.push(line.clone());
        }
    });
    (summary, lines)
}

/// Each processed frame finds the buoy where the truth has it, under one track id, with a depth
/// within 10%.
fn check_tracked(what: &str, lines: &[FrameLine], truths: &[Rect], depths: &[f64]) {
    let mut ids = Vec::new();
    for line in lines {
        let truth = truths[line.frame];
        let hit = line.detections.iter().find(|d| d.rect.iou(&truth) >= 0.5);
        let hit = hit.unwrap_or_else(|| panic!("{what} frame {}: {:?} vs {truth}", line.frame, line.detections));
        ids.push(hit.track);
        let (z, depth) = (hit.point.map(|p| p.z), depths[line.frame]);
        assert!(
            z.is_some_and(|z| (z - depth).abs() < 0.1 * depth),
            "{what} frame {}: Z {z:?} vs {depth}",
            line.frame
        );
    }
    assert!(ids.windows(2).all(|w| w[0] == w[1]), "{what}: {ids:?}");
}

#[test]
fn a_side_by_side_video_is_tracked_like_the_folder_of_its_frames() {
    if !have_ffmpeg() {
        return;
    }
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    for side in ["left", "right"] {
        std::fs::create_dir(dir.path().join(side)).unwrap();
    }
    let (mut truths, mut depths) = (Vec::new(), Vec::new());
    let first = seq.frame(0).unwrap();
    for i in 0..FRAMES {
        let f = seq.frame(i).unwrap();
        let name = format!("{i:03}.png");
        f.scene.left.save(dir.path().join("left").join(&name)).unwrap();
        f.scene.right.save(dir.path().join("right").join(&name)).unwrap();
        truths.push(f.truth[0].rect_left.unwrap());
        depths.push(f.truth[0].depth);
    }
    let config = Preset::Default.config();
    let taught = one_box::teach(&first.scene.left, truths[0], &first.truth[0].label, &config).unwrap();
    let cognizers = taught.resolved(&config.features, &config.cognition).unwrap();
    let rig: StereoRig = first.scene.rig.clone();

    let folder = Source::open(dir.path(), Some(rig.clone())).unwrap();
    let (summary, lines) = run_all(&folder, &cognizers, config);
    assert_eq!(summary.processed, FRAMES, "{summary:?}");
    check_tracked("folder", &lines, &truths, &depths);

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
        let source = Source::open_video(&input, Some(rig.clone())).unwrap();
        assert_eq!((source.kind, source.frames.len()), (SourceKind::Video, FRAMES));
        assert_eq!(source.frames[2].time, Some(2.0 / FPS as f64));
        let (summary, lines) = run_all(&source, &cognizers, config);
        assert_eq!(summary.processed, FRAMES, "{}: {summary:?}", video.display());
        check_tracked(&video.display().to_string(), &lines, &truths, &depths);
    }

    // An AVI cut short decodes its first frames and lists the rest as skipped, with the reason.
    let bytes = std::fs::read(&avi).unwrap();
    let cut = dir.path().join("cut.avi");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let input = VideoInput::Stacked {
        path: cut.clone(),
        layout: Layout::SideBySide,
    };
    let source = Source::open_video(&input, Some(rig)).unwrap();
    let (summary, lines) = run_all(&source, &cognizers, config);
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
    check_tracked("cut.avi", &lines, &truths, &depths);
}
