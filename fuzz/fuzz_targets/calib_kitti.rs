//! KITTI `calib_cam_to_cam.txt`: for either camera pair, a rig with finite numbers or an error.
#![no_main]

use cogstereo::geometry::{parse_kitti, KittiPair};
use cogstereo_fuzz::{assert_finite_rig, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    for pair in [KittiPair::Grey, KittiPair::Colour] {
        if let Ok(rig) = parse_kitti(text, pair) {
            assert_finite_rig(&rig);
        }
    }
});
