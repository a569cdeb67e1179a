//! Inputs the fuzzers found (fuzz/, docs/security.md), kept as regressions.

use std::path::Path;

fn input(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz").join(name)).unwrap()
}

/// `mcap_image`, 600 s run: a record's string claims 4 076 863 492 bytes inside a record
/// of a few hundred. The mcap crate (0.26, through binrw) reserves the claimed length before it
/// reads, so this one allocation is about 4 GiB of address space (untouched, freed at once);
/// then the read fails, and the bag must be an error, not a panic.
#[test]
fn an_mcap_string_longer_than_its_record_is_an_error() {
    let bytes = input("mcap_image-oom-eadecfba");
    let e = cogstereo_ros::bag::decode_mcap_images(&bytes).unwrap_err();
    assert!(e.to_string().contains("<memory>"), "{e}");
}
