//! Images (PNG, JPEG): within a 1-megapixel limit a decode succeeds or errs, an image over it
//! is refused by name, and a decoded image is 8-bit RGB that survives a PNG round trip exactly.
#![no_main]

use cogstereo::image::ImageLimits;
use cogstereo::{ColorImage, Error};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

/// Large enough for the seeds (640 x 480), small enough that one decode, PNG encode and decode
/// stays well under the 10 s timeout with AddressSanitizer on a loaded machine.
const FUZZ_MAX_PIXELS: u64 = 1 << 20;

fuzz_target!(|data: &[u8]| {
    let limits = ImageLimits {
        max_pixels: FUZZ_MAX_PIXELS,
    };
    let img = match ColorImage::decode_with(data, Path::new("fuzz.img"), &limits) {
        Ok(img) => img,
        Err(Error::ImageTooLarge { width, height, .. }) => {
            assert!(width * height > FUZZ_MAX_PIXELS);
            return;
        }
        Err(_) => return,
    };
    assert!((img.width() * img.height()) as u64 <= FUZZ_MAX_PIXELS);
    for plane in img.planes() {
        assert!(plane.iter().all(|v| (0.0..=255.0).contains(v) && v.fract() == 0.0));
    }
    let mut png = Vec::new();
    img.to_rgb8()
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("a decoded image encodes as PNG");
    let back = ColorImage::decode_with(&png, Path::new("back.png"), &limits).expect("its PNG decodes");
    assert_eq!(back, img);
});
