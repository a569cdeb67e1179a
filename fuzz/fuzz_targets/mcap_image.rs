//! An MCAP file's image messages (a ROS 2 bag): each decodes to an image or an error; a file
//! that does not parse is an error; never a panic or a huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(images) = cogstereo_ros::bag::decode_mcap_images(data) {
        for img in images.into_iter().flatten() {
            assert!(img.width() > 0 && img.height() > 0);
        }
    }
});
