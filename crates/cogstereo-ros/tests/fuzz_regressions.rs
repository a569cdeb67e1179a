//! Inputs the fuzzers found (fuzz/, docs/security.md), kept as regressions.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

fn input(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz").join(name)).unwrap()
}

/// The kept input `name`, read as a bag in memory, is an error naming the bag and saying each
/// of `says`.
fn is_an_error(name: &str, says: &[&str]) {
    let e = cogstereo_ros::bag::decode_mcap_images(&input(name))
        .unwrap_err()
        .to_string();
    for s in ["<memory>"].iter().chain(says) {
        assert!(e.contains(s), "{name}: {e}");
    }
}

/// `mcap_image`, 600 s run: a record's string claims 4 076 863 492 bytes inside a record
/// of a few hundred. The mcap crate (0.26, through binrw) reserves the claimed length before it
/// reads, so this one allocation is about 4 GiB of address space (untouched, freed at once);
/// then the read fails, and the bag must be an error, not a panic.
#[test]
fn an_mcap_string_longer_than_its_record_is_an_error() {
    is_an_error("mcap_image-oom-eadecfba", &[]);
}

/// `mcap_image`, 600 s run: a chunk's inner record claims 2.5e17 bytes. mcap's in-memory
/// `MessageStream` reads chunks without a record length limit and the process aborted
/// allocating it; bags are now read with mcap's streaming reader under a record length limit,
/// so the length is refused before anything is allocated.
#[test]
fn an_mcap_record_longer_than_the_limit_is_an_error() {
    is_an_error(
        "mcap_image-crash-inner-record-length-a41da30f",
        &["exceeds limit", "--max-pixels"],
    );
}

/// `mcap_image`, 600 s run after the streaming reader came in: an uncompressed chunk's inner
/// record claims more bytes than the chunk has left. mcap 0.26's reader subtracts unchecked, a
/// panic where overflow is checked (this test's debug build, the fuzz build); the bag must be
/// an error instead.
#[test]
fn an_mcap_record_past_its_chunk_is_an_error() {
    is_an_error(
        "mcap_image-crash-chunk-record-overflow-a923531d",
        &["a malformed record"],
    );
}

/// `mcap_image`, the same run: an attachment record shorter than its header. mcap 0.26 slices
/// its body out of range, a panic in every build; the bag must be an error instead.
#[test]
fn an_mcap_attachment_shorter_than_its_header_is_an_error() {
    is_an_error("mcap_image-crash-attachment-slice-9d2d6dd7", &["a malformed record"]);
}
