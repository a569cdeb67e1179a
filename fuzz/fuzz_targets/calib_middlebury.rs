//! Middlebury `calib.txt`: a rig with finite numbers or an error; a rig that can be written
//! (`format_middlebury`) reads back as the same rig.
#![no_main]

use cogstereo::geometry::{format_middlebury, parse_middlebury};
use cogstereo_fuzz::{assert_finite_rig, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let Ok(rig) = parse_middlebury(text) else { return };
    assert_finite_rig(&rig);
    if let Ok(written) = format_middlebury(&rig) {
        let back = parse_middlebury(&written).unwrap_or_else(|e| panic!("{written:?} does not read back: {e}"));
        assert_eq!(back, rig, "{written:?}");
    }
});
