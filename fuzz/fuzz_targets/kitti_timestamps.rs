//! KITTI raw `timestamps.txt`: seconds since the first line, finite, starting at 0, or `None`.
#![no_main]

use cogstereo_fuzz::text;
use cogstereo_stream::source::parse_kitti_times;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let Some(times) = parse_kitti_times(text) else { return };
    assert_eq!(times.len(), text.lines().filter(|l| !l.trim().is_empty()).count());
    assert!(times.iter().all(|t| t.is_finite()), "{times:?}");
    assert_eq!(times.first().copied(), Some(0.0));
});
