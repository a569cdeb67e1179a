//! `cogstereo run` through the binary: the JSON lines and the summary, a corrupt
//! frame skipped with its reason, a raw source without calibration and a video without ffmpeg,
//! without its layout or of odd width refused in one line (and a good one's overlays drawn), and
//! Ctrl-C stopping the stream with the summary still printed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use kb_support::{bin, fails, ok};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;

/// A path as an owned string.
fn s(p: &Path) -> String {
    p.to_str().expect("UTF-8 path").to_string()
}

/// A left/right folder of the first `frames` frames of the drifting buoy, its calib.txt, and a knowledge
/// base taught from one box on the first frame.
fn stream(dir: &Path, frames: usize) -> (String, String, String) {
    let rect = kb_support::drifting_buoy(dir, frames)[0].unwrap();
    let kb = s(&dir.join("k.db"));
    let crop = format!("{},{},{},{}", rect.x, rect.y, rect.w, rect.h);
    ok(&[
        "learn",
        "--kb",
        &kb,
        "--label",
        "buoy",
        "--crop",
        &crop,
        &s(&dir.join("stream/left/000.png")),
    ]);
    (kb, s(&dir.join("stream")), s(&dir.join("calib.txt")))
}

#[test]
fn run_prints_a_line_per_frame_and_a_summary_with_the_skipped_frames() {
    let dir = tempfile::tempdir().unwrap();
    let (kb, folder, calib) = stream(dir.path(), 4);
    std::fs::write(dir.path().join("stream/left/002.png"), b"not a png").unwrap();
    let out = ok(&["run", "--kb", &kb, "--calib", &calib, "--json", &folder]);
    let lines: Vec<Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 4, "{out}");
    let frames: Vec<u64> = lines[..3].iter().map(|l| l["frame"].as_u64().unwrap()).collect();
    assert_eq!(frames, [0, 1, 3]);
    for line in &lines[..3] {
        assert!(line["time"].is_null(), "a left/right folder has no timestamps");
        let d = &line["detections"][0];
        let mut keys: Vec<&str> = d.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort();
        assert_eq!(
            keys,
            [
                "accepted",
                "disparity",
                "label",
                "match_possibility",
                "match_rect",
                "point",
                "possibility",
                "rect",
                "track"
            ]
        );
        assert_eq!(d["track"], 1, "{line}");
        assert_eq!(d["label"], "buoy");
        assert_eq!(d["point"].as_array().unwrap().len(), 3);
    }
    let summary = &lines[3]["summary"];
    assert_eq!(
        (summary["frames"].as_u64(), summary["processed"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(summary["skipped"][0]["frame"], 2);
    assert!(
        summary["skipped"][0]["reason"].as_str().unwrap().contains("unreadable"),
        "{summary}"
    );
    assert!(summary["ms_per_frame"]["median"].as_f64().unwrap() > 0.0);
    assert!(summary["ms_per_frame"]["p95"].as_f64().unwrap() >= summary["ms_per_frame"]["median"].as_f64().unwrap());
    assert_eq!(summary["tracks"], 1);
    // The text view: a line per frame and the totals; an overlay per processed frame.
    let overlays = s(&dir.path().join("overlays"));
    let text = ok(&[
        "run",
        "--kb",
        &kb,
        "--calib",
        &calib,
        "--overlay-dir",
        &overlays,
        &folder,
    ]);
    let mut written: Vec<String> = std::fs::read_dir(&overlays)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert_eq!(written, ["000000.png", "000001.png", "000003.png"]);
    assert!(text.contains("frame 2: skipped: unreadable image"), "{text}");
    assert!(
        text.contains("3 of 4 frames processed, 1 skipped, 1 track(s)"),
        "{text}"
    );
}

#[test]
fn a_raw_source_without_calibration_and_a_non_source_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let (kb, _, _) = stream(dir.path(), 1);
    let mav0 = dir.path().join("euroc/mav0");
    for cam in ["cam0", "cam1"] {
        std::fs::create_dir_all(mav0.join(cam).join("data")).unwrap();
        std::fs::write(mav0.join(cam).join("data.csv"), "#timestamp [ns],filename\n1,1.png\n").unwrap();
    }
    let e = fails(&["run", "--kb", &kb, &s(&dir.path().join("euroc"))]);
    assert!(e.contains("no calibration") && e.contains("sensor.yaml"), "{e}");
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = fails(&["run", "--kb", &kb, &s(&empty)]);
    assert!(e.contains("not a stereo source") && e.contains("empty"), "{e}");
    // Every frame unreadable: the summary, then one error line.
    std::fs::write(mav0.join("cam0/data.csv"), "#timestamp [ns],filename\n1,missing.png\n").unwrap();
    let calib = s(&dir.path().join("calib.txt"));
    let out = kb_support::run(&[
        "run",
        "--kb",
        &kb,
        "--calib",
        &calib,
        "--json",
        &s(&dir.path().join("euroc")),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("no frame of") && stderr.contains("missing file"),
        "{stderr}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"summary\""));
}

#[test]
fn ctrl_c_stops_the_stream_and_prints_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let (kb, folder, calib) = stream(dir.path(), 3);
    // Many frames: the same three, again and again.
    for i in 3..200 {
        for side in ["left", "right"] {
            let from = dir.path().join(format!("stream/{side}/{:03}.png", i % 3));
            std::fs::copy(from, dir.path().join(format!("stream/{side}/{i:03}.png"))).unwrap();
        }
    }
    let mut child = bin()
        .args(["run", "--kb", &kb, "--calib", &calib, "--json", &folder])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    assert!(first.contains("\"frame\":0"), "{first}");
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let rest: Vec<String> = lines.map(Result::unwrap).collect();
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let last: Value = serde_json::from_str(rest.last().unwrap()).unwrap();
    let summary = &last["summary"];
    assert_eq!(summary["stopped"], true, "{summary}");
    assert_eq!(summary["frames"], 200);
    assert!(summary["processed"].as_u64().unwrap() < 200, "{summary}");
}

#[test]
fn a_bad_video_is_one_clear_error_and_a_good_one_draws_its_overlays() {
    let dir = tempfile::tempdir().unwrap();
    let (kb, _, _) = stream(dir.path(), 1);
    let video = dir.path().join("stereo.avi");
    std::fs::write(&video, b"not decoded").unwrap();
    let args = ["run", "--kb", &kb, "--layout", "side-by-side", &s(&video)];
    // No ffmpeg on the PATH: the error names the program and how to install it.
    let empty = tempfile::tempdir().unwrap();
    let out = bin().env("PATH", empty.path()).args(args).output().unwrap();
    let e = kb_support::assert_clean_failure(&out, "run without ffmpeg");
    assert!(e.contains("ffprobe") && e.contains("apt-get install ffmpeg"), "{e}");
    if !cogstereo_testdata::program("ffmpeg", "apt-get install ffmpeg") {
        return;
    }
    // Without --layout a video is one camera's; one that does not decode is one error naming it.
    let e = fails(&["run", "--kb", &kb, &s(&video)]);
    assert!(e.contains("stereo.avi"), "{e}");
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-v", "error", "-f", "lavfi", "-i", "testsrc=size=321x100:rate=5"])
        .args(["-frames:v", "3", "-c:v", "mjpeg", "-pix_fmt", "yuvj444p"])
        .arg(&video)
        .status()
        .unwrap();
    assert!(status.success());
    let e = fails(&args);
    assert!(e.contains("width 321 is odd"), "{e}");
    // A good side-by-side video: --overlay-dir draws on the decoded left view.
    let stream = dir.path().join("stream");
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-v", "error", "-i"])
        .arg(stream.join("left/000.png"))
        .arg("-i")
        .arg(stream.join("right/000.png"))
        .args(["-filter_complex", "hstack", "-c:v", "mjpeg", "-pix_fmt", "yuvj444p"])
        .arg(&video)
        .status()
        .unwrap();
    assert!(status.success());
    let overlays = dir.path().join("overlays");
    ok(&[&args[..], &["--overlay-dir", &s(&overlays)]].concat());
    let drawn = cogstereo::ColorImage::open(overlays.join("000000.png")).unwrap();
    let left = cogstereo::ColorImage::open(stream.join("left/000.png")).unwrap();
    assert_eq!((drawn.width(), drawn.height()), (left.width(), left.height()));
}

#[test]
fn video_writes_the_overlays_as_an_mp4_that_decodes_to_them() {
    if !cogstereo_testdata::program("ffmpeg", "apt-get install ffmpeg") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (kb, folder, calib) = stream(dir.path(), 3);
    let (overlays, mp4) = (dir.path().join("overlays"), dir.path().join("out.mp4"));
    let base = ["run", "--kb", &kb, "--calib", &calib];
    let (overlay_arg, video_arg) = (s(&overlays), s(&mp4));
    ok(&[
        &base[..],
        &["--overlay-dir", &overlay_arg, "--video", &video_arg, &folder],
    ]
    .concat());
    let drawn = cogstereo::ColorImage::open(overlays.join("000000.png")).unwrap();
    let info = cogstereo_stream::video::probe(&mp4).unwrap();
    assert_eq!(info.frames, 3, "{info:?}");
    // Padded to even sizes for 4:2:0; a left/right folder has no timestamps: 10 fps.
    assert_eq!(
        (info.width, info.height),
        (drawn.width().next_multiple_of(2), drawn.height().next_multiple_of(2))
    );
    assert!((info.fps - 10.0).abs() < 1e-6, "{info:?}");
    // The first decoded frame is the first overlay, up to the codec's loss.
    let first = dir.path().join("first.png");
    let status = std::process::Command::new("ffmpeg")
        .args(["-y", "-v", "error", "-i"])
        .arg(&mp4)
        .args(["-frames:v", "1"])
        .arg(&first)
        .status()
        .unwrap();
    assert!(status.success());
    let decoded = cogstereo::ColorImage::open(&first).unwrap();
    let (a, b) = (drawn.grey(), decoded.crop(drawn.rect()).unwrap().grey());
    let mean_error = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32;
    assert!(mean_error < 4.0, "mean grey error {mean_error}");
    // A video that cannot be written is one clear error naming it.
    let e = fails(&[
        "run",
        "--kb",
        &kb,
        "--calib",
        &calib,
        "--video",
        "/nonexistent/dir/out.mp4",
        &folder,
    ]);
    assert!(e.contains("/nonexistent/dir/out.mp4"), "{e}");
}

#[test]
fn bench_stream_profiles_the_stages_of_a_small_stream() {
    let dir = tempfile::tempdir().unwrap();
    let (kb, folder, calib) = stream(dir.path(), 3);
    let args = ["bench", "--stream", &folder, "--kb", &kb, "--calib", &calib];
    let out = ok(&[&args[..], &["--runs", "2", "--json"]].concat());
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(
        (v["frames"].as_u64(), v["processed"].as_u64()),
        (Some(3), Some(3)),
        "{v}"
    );
    assert_eq!((v["runs"].as_u64(), v["threads"].as_u64()), (Some(2), Some(1)));
    let stage = |name: &str, key: &str| v["stages"][name][key].as_f64().unwrap();
    for name in [
        "decode",
        "rectify",
        "detect",
        "match",
        "match_tables",
        "track",
        "output",
        "total",
    ] {
        let (min, median, max) = (stage(name, "min_ms"), stage(name, "median_ms"), stage(name, "max_ms"));
        assert!(0.0 <= min && min <= median && median <= max, "{name}: {v}");
    }
    // A rectified rig: nothing to rectify. With one thread the stages run one after the other.
    assert_eq!(stage("rectify", "max_ms"), 0.0);
    assert!(stage("detect", "median_ms") > 0.0 && stage("match", "median_ms") > 0.0);
    assert!(stage("total", "min_ms") >= stage("detect", "min_ms") + stage("match", "min_ms"));
    assert!(v["wall_per_frame"]["median_ms"].as_f64().unwrap() > 0.0);
    // The table names every stage; without --kb, one line.
    let table = ok(&args);
    for name in [
        "| decode |",
        "| rectify |",
        "| match |",
        "| total |",
        "| wall per frame (per run) |",
    ] {
        assert!(table.contains(name), "{table}");
    }
    let e = fails(&["bench", "--stream", &folder]);
    assert!(e.contains("--kb"), "{e}");
}

/// A camera that is not there is one clear error naming it (through ffprobe, which the video
/// tests need too); `serve` refuses a camera, which it could neither pause nor seek.
#[test]
fn a_missing_camera_is_one_clear_error() {
    if !cogstereo_testdata::program("ffprobe", "apt-get install ffmpeg") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (kb, _, calib) = stream(dir.path(), 1);
    let device = s(&dir.path().join("video9"));
    let e = fails(&["run", "--kb", &kb, "--calib", &calib, "--camera", &device]);
    assert!(e.contains("video9") && e.contains("not a stereo source"), "{e}");
    let e = fails(&["serve", "--kb", &kb, "--camera", &device]);
    assert!(e.contains("video9") && e.contains("cogstereo run"), "{e}");
}
