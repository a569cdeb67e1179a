//! OpenCV FileStorage YAML (`stereo_calib`'s intrinsics.yml + extrinsics.yml, here one
//! document holding both, or the input cut at a NUL byte into the two files): the YAML subset
//! parses or errs, and the rig has finite numbers or is an error.
#![no_main]

use cogstereo::geometry::{parse_opencv, yaml};
use cogstereo_fuzz::{assert_finite_rig, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let (intrinsics, extrinsics) = text.split_once('\0').unwrap_or((text, text));
    let _ = yaml::looks_like_yaml(intrinsics);
    let (Ok(i), Ok(e)) = (yaml::parse(intrinsics), yaml::parse(extrinsics)) else {
        return;
    };
    for key in i.keys() {
        // Every accessor on every key: errors, never panics.
        let _ = (
            i.text(key),
            i.number(key),
            i.count(key),
            i.numbers(key),
            i.matrix(key, None),
        );
    }
    if let Ok(rig) = parse_opencv(&i, &e) {
        assert_finite_rig(&rig);
    }
});
