//! What the fuzz targets share: the checks a parsed calibration must pass.

use cogstereo::geometry::StereoRig;

/// Every number of a parsed rig is finite: both cameras (matrix and distortion), the extrinsics
/// and a stored rectification. A calibration parser must give this or an error.
pub fn assert_finite_rig(rig: &StereoRig) {
    for (side, camera) in [("left", &rig.left), ("right", &rig.right)] {
        assert!(camera.k.iter().all(|v| v.is_finite()), "{side} K not finite: {rig:?}");
        let d = &camera.distortion;
        assert!(
            [d.k1, d.k2, d.p1, d.p2, d.k3].iter().all(|v| v.is_finite()),
            "{side} distortion not finite: {rig:?}"
        );
    }
    assert!(
        rig.rotation.iter().all(|v| v.is_finite()),
        "rotation not finite: {rig:?}"
    );
    assert!(
        rig.translation.iter().all(|v| v.is_finite()),
        "translation not finite: {rig:?}"
    );
    if let Some(s) = &rig.stored_rectification {
        assert!(
            s.r1.iter()
                .chain(s.r2.iter())
                .chain(s.p1.iter())
                .chain(s.p2.iter())
                .all(|v| v.is_finite()),
            "stored rectification not finite: {rig:?}"
        );
    }
    assert!(rig.baseline().is_finite() && rig.baseline() > 0.0, "baseline: {rig:?}");
}

/// The input as text, or `None` when it is not UTF-8 (every text reader reads with
/// `read_to_string`, which refuses such a file before parsing).
pub fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}
