//! PFM on hostile input (fuzz target `pfm`): a header whose size overflows is an
//! error, and a decoded image is never bigger than its file. Runs without ../shared.

use cogstereo_eval::pfm::{decode_pfm, encode_pfm, PfmImage};

#[test]
fn a_header_whose_byte_count_overflows_is_an_error() {
    // width x height x 4 bytes overflowed usize: a panic with overflow checks, a wrapped (small)
    // size without them.
    for header in [
        &b"Pf\n4611686018427387904 4\n-1.0\n\0\0\0\0"[..],
        b"PF\n6148914691236517206 1\n-1.0\n\0\0\0\0",
        b"Pf\n4294967296 4294967296\n-1.0\n\0\0\0\0",
    ] {
        let e = decode_pfm(header).unwrap_err();
        assert!(e.contains("overflow"), "{e}");
    }
    // A big but representable size is only truncated.
    let e = decode_pfm(b"Pf\n100000 100000\n-1.0\n\0\0\0\0").unwrap_err();
    assert!(e.contains("truncated"), "{e}");
}

#[test]
fn the_crash_inputs_the_fuzzer_found_are_errors() {
    // the 7 `fuzz/artifacts/pfm/crash-*` of the first 10-minute run: each panicked with "attempt to
    // multiply with overflow" at the raster size (pfm.rs, `row_len * height * SAMPLE_BYTES`).
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz-pfm");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let e = decode_pfm(&std::fs::read(&path).unwrap()).unwrap_err();
        assert!(e.contains("overflow"), "{}: {e}", path.display());
        n += 1;
    }
    assert_eq!(n, 7);
}

#[test]
fn a_decoded_image_round_trips() {
    let img = PfmImage::grey(2, 2, vec![1.0, f32::INFINITY, -0.5, 7.25]).unwrap();
    assert_eq!(decode_pfm(&encode_pfm(&img)).unwrap(), img);
}
