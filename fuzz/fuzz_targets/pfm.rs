//! PFM (Middlebury ground truth): a decoded image re-encodes and decodes to the same bits.
#![no_main]

use cogstereo_eval::pfm::{decode_pfm, encode_pfm};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(img) = decode_pfm(data) else { return };
    assert_eq!(img.data.len(), img.width * img.height * img.channels.count());
    // A decoded raster is never bigger than the file that held it.
    assert!(img.data.len() * 4 <= data.len());
    let back = decode_pfm(&encode_pfm(&img)).expect("an encoded PFM decodes");
    assert_eq!(
        (back.width, back.height, back.channels),
        (img.width, img.height, img.channels)
    );
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&back.data), bits(&img.data));
});
