//! `ffprobe -of json`'s output (what a video source reads before its frames): a size within the
//! pixel limit, a finite positive rate and a frame count within `MAX_VIDEO_FRAMES`, or an error.
#![no_main]

use cogstereo::image::ImageLimits;
use cogstereo_stream::video::{parse_probe, MAX_VIDEO_FRAMES};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let limits = ImageLimits::default();
    let Ok(info) = parse_probe(data, Path::new("fuzz.mp4"), &limits) else {
        return;
    };
    assert!(info.width > 0 && info.height > 0);
    assert!((info.width as u64) * (info.height as u64) <= limits.max_pixels);
    assert!(info.fps.is_finite() && info.fps > 0.0, "{info:?}");
    assert!((1..=MAX_VIDEO_FRAMES).contains(&info.frames), "{info:?}");
});
