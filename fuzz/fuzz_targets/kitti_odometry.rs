//! KITTI odometry `calib.txt` (P0-P3): for either camera pair, a rig with finite numbers and a
//! positive baseline, or an error.
#![no_main]

use cogstereo::geometry::{parse_kitti_odometry, KittiPair};
use cogstereo_fuzz::{assert_finite_rig, text};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    for pair in [KittiPair::Grey, KittiPair::Colour] {
        if let Ok(rig) = parse_kitti_odometry(text, pair) {
            assert_finite_rig(&rig);
        }
    }
});
