//! The stream crate's parsers of outside input on hostile input: what the fuzz
//! targets `euroc`, `ffprobe` and `kitti_timestamps` found, kept as regressions, and the limits
//! on what a video's description may cost.

use cogstereo::image::ImageLimits;
use cogstereo::Error as CoreError;
use cogstereo_stream::source::{pair_euroc, parse_data_csv, parse_kitti_times};
use cogstereo_stream::video::{parse_probe, MAX_VIDEO_FRAMES};
use cogstereo_stream::{SkipReason, StreamError};
use std::path::Path;

fn probe_json(width: u64, height: u64, frames: &str) -> String {
    format!(
        r#"{{"programs":[],"streams":[{{"width":{width},"height":{height},"r_frame_rate":"20/1","avg_frame_rate":"20/1","nb_frames":"{frames}"}}]}}"#
    )
}

#[test]
fn timestamps_at_the_ends_of_i64_give_finite_times() {
    // Found by reading (the fuzz target `euroc` asserts it): t - t0 overflowed an i64.
    let csv = "#timestamp [ns],filename\n9223372036854775807,a.png\n-9223372036854775808,b.png\n";
    let frames = pair_euroc(Path::new("mav0"), csv, csv, &|_| true);
    assert_eq!(frames.len(), 2);
    assert!(frames.iter().all(|f| f.time.is_some_and(f64::is_finite)), "{frames:?}");
    assert!(frames[0].problem.is_none(), "{:?}", frames[0]);
    assert!(matches!(frames[1].problem, Some(SkipReason::TimeBackwards { .. })));
    assert_eq!(parse_data_csv(csv).len(), 2);
}

#[test]
fn a_video_frame_over_the_pixel_limit_is_refused_before_any_buffer() {
    let limits = ImageLimits { max_pixels: 1 << 20 };
    let path = Path::new("huge.mp4");
    let err = parse_probe(probe_json(1 << 40, 1 << 40, "10").as_bytes(), path, &limits).unwrap_err();
    assert!(
        matches!(err, StreamError::Core(CoreError::ImageTooLarge { width, .. }) if width == 1 << 40),
        "{err}"
    );
    assert!(
        err.to_string().contains("huge.mp4") && err.to_string().contains("--max-pixels"),
        "{err}"
    );
    let ok = parse_probe(probe_json(1024, 1024, "10").as_bytes(), path, &limits).unwrap();
    assert_eq!((ok.width, ok.height, ok.frames), (1024, 1024, 10));
}

#[test]
fn a_video_listing_too_many_frames_is_refused_by_name() {
    let limits = ImageLimits::default();
    let path = Path::new("long.mp4");
    let many = (MAX_VIDEO_FRAMES + 1).to_string();
    let err = parse_probe(probe_json(640, 480, &many).as_bytes(), path, &limits).unwrap_err();
    assert!(matches!(err, StreamError::TooManyFrames { .. }), "{err}");
    assert!(err.to_string().contains("MAX_VIDEO_FRAMES"), "{err}");
    let max = MAX_VIDEO_FRAMES.to_string();
    assert_eq!(
        parse_probe(probe_json(640, 480, &max).as_bytes(), path, &limits)
            .unwrap()
            .frames,
        MAX_VIDEO_FRAMES
    );
}

#[test]
fn kitti_timestamps_parse_as_seconds_since_the_first() {
    let text = "2011-09-26 13:02:25.5\n2011-09-26 13:02:26.0\n";
    assert_eq!(parse_kitti_times(text), Some(vec![0.0, 0.5]));
    assert_eq!(parse_kitti_times("2011-09-26 13:02\n"), None);
    // Found by the fuzz target in the smoke run: an overflowing exponent gave inf and NaN times.
    assert_eq!(
        parse_kitti_times("2011-09-26 13:02:25.e64389545\n2011-09-26 13:02:26.0\n"),
        None
    );
}
