//! A CDR `sensor_msgs/msg/Image` payload (a zenoh sample, a bag message): decodes to an image
//! whose size agrees with its message, or to an error; never a panic or a huge allocation.
#![no_main]

use cogstereo_ros::image::{decode_image_message, ImageKind, ImageMessage};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(ImageMessage::Raw(m)) = decode_image_message(data, ImageKind::Raw) else { return };
    // Sequences hold no more elements than the payload has bytes.
    assert!(m.data.0.len() <= data.len());
    if let Ok(img) = cogstereo_ros::image::decode_cdr_image(data) {
        assert_eq!((img.width(), img.height()), (m.width as usize, m.height as usize));
    }
    // The compressed reading of the same bytes must not panic either.
    let _ = decode_image_message(data, ImageKind::Compressed).and_then(|m| m.to_color());
});
