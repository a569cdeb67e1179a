//! A TUM trajectory (`run --monocular --poses`): a trajectory of finite poses in strictly
//! increasing time, with unit rotations, or an error; every pose asked for is finite or a
//! reason.
#![no_main]

use cogstereo::geometry::parse_tum;
use cogstereo_fuzz::text;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let Ok(t) = parse_tum(text, Path::new("poses.txt")) else { return };
    let poses = t.poses();
    assert!(!poses.is_empty());
    assert!(poses.windows(2).all(|w| w[1].time > w[0].time));
    for p in poses {
        assert!(p.time.is_finite() && p.position.iter().all(|v| v.is_finite()), "{p:?}");
        assert!((p.rotation.norm() - 1.0).abs() < 1e-9, "{p:?}");
    }
    let (first, last) = (poses[0].time, poses[poses.len() - 1].time);
    for time in [first, (first + last) / 2.0, last, last + 1.0] {
        if let Ok(p) = t.pose_at(time, 0.05) {
            assert!(p.position.iter().all(|v| v.is_finite()), "{p:?}");
        }
    }
});
