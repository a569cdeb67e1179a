//! An MCAP file's image messages (a ROS 2 bag): each decodes to an image or an error; a file
//! that does not parse is an error; never a panic or a huge allocation.
//!
//! The mcap crate (0.26) panics on some malformed records (docs/security.md, "mcap"); the bag
//! reader catches those and makes them the bag's error, which is what this target checks. So a
//! panic raised inside the mcap crate's own source is let through to that catch; any other
//! panic still aborts, as libFuzzer's hook makes every panic do.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::Once;

/// Where the mcap crate's sources sit in a panic's location (`.../mcap-0.26.0/src/...`).
const MCAP_SOURCE: &str = "/mcap-";

static HOOK: Once = Once::new();

fn let_mcap_panics_unwind() {
    HOOK.call_once(|| {
        let fuzzer_hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !info.location().is_some_and(|l| l.file().contains(MCAP_SOURCE)) {
                fuzzer_hook(info);
            }
        }));
    });
}

fuzz_target!(|data: &[u8]| {
    let_mcap_panics_unwind();
    if let Ok(images) = cogstereo_ros::bag::decode_mcap_images(data) {
        for img in images.into_iter().flatten() {
            assert!(img.width() > 0 && img.height() > 0);
        }
    }
});
