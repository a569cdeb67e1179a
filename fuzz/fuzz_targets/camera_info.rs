//! ROS `camera_info` YAML: each camera parses with finite matrices or errs; the input cut at a
//! NUL byte is the left and the right file, whose rig has finite numbers or is an error.
#![no_main]

use cogstereo::geometry::{parse_ros_camera, stereo_from_ros, yaml, RosCamera};
use cogstereo_fuzz::{assert_finite_rig, text};
use libfuzzer_sys::fuzz_target;

fn camera(text: &str) -> Option<RosCamera> {
    let cam = parse_ros_camera(&yaml::parse(text).ok()?).ok()?;
    assert!(cam.camera.k.iter().all(|v| v.is_finite()), "{cam:?}");
    assert!(
        cam.rectification
            .iter()
            .chain(cam.projection.iter())
            .all(|v| v.is_finite()),
        "{cam:?}"
    );
    Some(cam)
}

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let (left, right) = text.split_once('\0').unwrap_or((text, text));
    let (Some(l), Some(r)) = (camera(left), camera(right)) else {
        return;
    };
    if let Ok(rig) = stereo_from_ros(l, r) {
        assert_finite_rig(&rig);
    }
});
