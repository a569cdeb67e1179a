//! The disparity search range, from the geometry: the nearest depth of interest
//! decides how far along the epipolar line a window may have moved, d_max = f B / Z_min - doffs,
//! as far as the image width allows. A range that silently stops short of the truth gives a
//! confident wrong depth, so a best match at the edge of the range is flagged, never accepted.

use super::{MatchConfig, DEFAULT_MAX_DISPARITY};
use crate::geometry::StereoRig;

/// The nearest depth scanned when neither the caller nor the calibration gives a range: a
/// humanoid head looks at a table 0.3-0.5 m away; 0.2 m leaves a margin below that.
pub const DEFAULT_MIN_DEPTH_M: f64 = 0.2;
/// A best disparity within this many pixels of the range's far end (the largest disparity
/// scanned) is at the edge: the true peak may lie beyond it.
pub const RANGE_EDGE_PX: f64 = 1.0;

/// Where the search range came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RangeSource {
    /// `MatchConfig::max_disparity`.
    Caller,
    /// The minimum depth `MatchConfig::min_depth` asked for.
    MinDepth,
    /// The calibration's ndisp.
    Calibration,
    /// [`DEFAULT_MIN_DEPTH_M`] on the rig's geometry.
    DefaultDepth,
    /// No rig: [`DEFAULT_MAX_DISPARITY`].
    Fallback,
}

/// The largest disparity to scan for images `width` pixels wide, and where it came from, in
/// this order: the caller's `max_disparity`; the caller's `min_depth` on the rig; the rig's
/// ndisp; [`DEFAULT_MIN_DEPTH_M`] on the rig; [`DEFAULT_MAX_DISPARITY`]. A range from a depth is
/// capped at `width - 1`: no window can move further.
pub fn max_disparity(config: &MatchConfig, rig: Option<&StereoRig>, width: usize) -> (usize, RangeSource) {
    if let Some(d) = config.max_disparity {
        return (d, RangeSource::Caller);
    }
    let Some(rig) = rig else {
        return (DEFAULT_MAX_DISPARITY, RangeSource::Fallback);
    };
    let from_depth = |z: f64| disparity_at_depth(rig, z).map(|d| d.min(width.saturating_sub(1)));
    if let Some(d) = config.min_depth.and_then(from_depth) {
        return (d, RangeSource::MinDepth);
    }
    if let Some(n) = rig.ndisp {
        return (n, RangeSource::Calibration);
    }
    match from_depth(DEFAULT_MIN_DEPTH_M) {
        Some(d) => (d, RangeSource::DefaultDepth),
        None => (DEFAULT_MAX_DISPARITY, RangeSource::Fallback),
    }
}

/// The rectified disparity of a point `z_m` metres away, rounded up: f B / Z - doffs, with Z
/// in the rig's units ([`StereoRig::units_per_metre`]); `None` for a non-positive depth or a
/// point that would be beyond infinity.
pub fn disparity_at_depth(rig: &StereoRig, z_m: f64) -> Option<usize> {
    if !(z_m.is_finite() && z_m > 0.0) {
        return None;
    }
    let z = z_m * rig.units_per_metre();
    let d = rig.left.fx() * rig.baseline() / z - rig.doffs();
    (d.is_finite() && d >= 0.0).then(|| d.ceil() as usize)
}

/// Whether a best disparity `d` lies at the far edge of a scan that went up to `scanned`
/// (the range, or less where the image border cut it short): the true peak may lie further.
pub fn at_far_edge(d: f64, scanned: usize) -> bool {
    d >= scanned as f64 - RANGE_EDGE_PX
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig(ndisp: Option<usize>) -> StereoRig {
        // f = 500 px, B = 0.1 m: 250 px at 0.2 m, 125 px at 0.4 m.
        StereoRig::rectified(500.0, 320.0, 320.0, 240.0, 0.1, 640, 480, ndisp).unwrap()
    }

    #[test]
    fn the_range_comes_from_the_geometry_unless_the_caller_or_calibration_says() {
        let c = MatchConfig::default();
        assert_eq!(
            max_disparity(&c, Some(&rig(None)), 640),
            (250, RangeSource::DefaultDepth)
        );
        assert_eq!(
            max_disparity(&c, Some(&rig(Some(64))), 640),
            (64, RangeSource::Calibration)
        );
        let near = MatchConfig {
            min_depth: Some(0.4),
            ..c
        };
        assert_eq!(
            max_disparity(&near, Some(&rig(Some(64))), 640),
            (125, RangeSource::MinDepth)
        );
        let fixed = MatchConfig {
            max_disparity: Some(30),
            ..near
        };
        assert_eq!(max_disparity(&fixed, Some(&rig(None)), 640), (30, RangeSource::Caller));
        assert_eq!(
            max_disparity(&c, None, 640),
            (DEFAULT_MAX_DISPARITY, RangeSource::Fallback)
        );
        // What the width allows.
        assert_eq!(
            max_disparity(&c, Some(&rig(None)), 200),
            (199, RangeSource::DefaultDepth)
        );
    }

    #[test]
    fn millimetre_rigs_are_scaled() {
        let mm = StereoRig::rectified(500.0, 320.0, 330.0, 240.0, 100.0, 640, 480, None).unwrap();
        // 500 * 100 / 200 - 10.
        assert_eq!(disparity_at_depth(&mm, 0.2), Some(240));
        assert_eq!(disparity_at_depth(&mm, -1.0), None);
    }
}
