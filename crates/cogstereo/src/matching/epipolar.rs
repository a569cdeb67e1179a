//! Matching on an unrectified (raw) pair along the epipolar line, the paper's section 10 steps 1-2
//! for a general calibrated rig: the line l' = F x of the left window's centre, the right pixels
//! along it over the valid depth range ([`epipolar_scan`]), a bilinear window centred on each
//! ([`sample_window`]), the forward process's cosine distance (Eq. 20) and possibility (Eq. 21),
//! and the 3D point of the best candidate by triangulation ([`triangulate`]).
//!
//! Windows are taken from the raw images, so the scan follows the lens's curved epipolar line;
//! the features of left and right windows are both computed on the windows themselves
//! ([`extract_native`]). For a rectified rig use [`StereoMatcher`](super::StereoMatcher), which
//! is faster (summed-area tables, integer disparities).

use super::{argmin, match_possibility, resolve_sigma0, MatchConfig, DEFAULT_MAX_DISPARITY};
use crate::features::extract_native;
use crate::geometry::{
    epipolar_scan, sample_window, triangulate, window_fits, EpipolarLine, EpipolarScanConfig, Point2, ScanPoint,
    ScanRange, StereoRig, TriangulatedPoint, TriangulationConfig,
};
use crate::recognition::Possibility;
use crate::{ColorImage, Error, Rect, Result};
use serde::{Deserialize, Serialize};

/// Parameters of [`EpipolarMatcher`] beyond [`MatchConfig`]'s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EpipolarMatchConfig {
    /// Depths or disparities scanned; `None`: disparities 0 to [`MatchConfig::max_disparity`]
    /// (else the rig's ndisp, else [`DEFAULT_MAX_DISPARITY`]).
    pub range: Option<ScanRange>,
    pub scan: EpipolarScanConfig,
    pub triangulation: TriangulationConfig,
    /// Keep every scanned point in [`EpipolarMatch::scanned`] (for JSON output).
    pub keep_scan: bool,
}

/// The result of matching one left window along its epipolar line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpipolarMatch {
    /// The left window.
    pub rect: Rect,
    /// Its centre, in OpenCV's pixel-centre convention ([`Point2::centre_of`]).
    pub centre: Point2,
    /// The epipolar line in the right image (ideal pixels): a x + b y + c = 0.
    pub line: EpipolarLine,
    /// The best candidate: the raw right pixel at the window's centre.
    pub best: ScanPoint,
    pub possibility: Possibility,
    pub accepted: bool,
    /// The triangulated point and its depth uncertainty; `None` when the rays do not meet in
    /// front of both cameras.
    pub point: Option<TriangulatedPoint>,
    /// The candidates scanned (right pixels), when [`EpipolarMatchConfig::keep_scan`] is set.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub scanned: Vec<ScanPoint>,
}

impl EpipolarMatch {
    /// The result in the form of a rectified match: the right window centred on the best raw
    /// pixel, and the disparity as the horizontal offset of the two centres.
    pub fn into_match(self) -> super::Match {
        let (w, h) = (self.rect.w as f64, self.rect.h as f64);
        let x = (self.best.right.x + 0.5 - w / 2.0).round().max(0.0) as usize;
        let y = (self.best.right.y + 0.5 - h / 2.0).round().max(0.0) as usize;
        super::Match {
            rect: self.rect,
            match_rect: Rect { x, y, ..self.rect },
            disparity: self.centre.x - self.best.right.x,
            possibility: self.possibility,
            accepted: self.accepted,
            method: super::MatchMethod::Forward,
            winner: None,
            agree: None,
            at_range_edge: false,
            margin: None,
            contrast: None,
        }
    }
}

/// A matcher for one raw stereo pair and its calibration.
pub struct EpipolarMatcher<'a> {
    left: &'a ColorImage,
    right: &'a ColorImage,
    rig: StereoRig,
    config: MatchConfig,
    epipolar: EpipolarMatchConfig,
}

impl<'a> EpipolarMatcher<'a> {
    /// Prepares a pair; the rig takes the images' size.
    pub fn new(
        left: &'a ColorImage,
        right: &'a ColorImage,
        rig: &StereoRig,
        config: MatchConfig,
        epipolar: EpipolarMatchConfig,
    ) -> Result<Self> {
        left.check_same_size(right)?;
        let rig = rig.clone().with_image_size(left.width(), left.height())?;
        Ok(Self {
            left,
            right,
            rig,
            config,
            epipolar,
        })
    }

    fn range(&self) -> ScanRange {
        self.epipolar.range.unwrap_or_else(|| {
            let max = self
                .config
                .max_disparity
                .or(self.rig.ndisp)
                .unwrap_or(DEFAULT_MAX_DISPARITY);
            ScanRange::Disparity {
                min: 0.0,
                max: max as f64,
            }
        })
    }

    /// The forward process along the epipolar line of `rect`'s centre: every scanned right
    /// window whose samples lie inside the right image is a candidate; the best minimises the
    /// cosine distance (note 1).
    pub fn match_window(&self, rect: Rect, session_sigma0: Option<f64>) -> Result<EpipolarMatch> {
        let domain = self.config.domain;
        let template = extract_native(&self.left.crop(rect)?, domain)?;
        let centre = Point2::centre_of(rect);
        let scan = epipolar_scan(&self.rig, centre, self.range(), &self.epipolar.scan)?;
        let (w, h) = (self.right.width(), self.right.height());
        let candidates: Vec<ScanPoint> = scan
            .points
            .iter()
            .filter(|s| window_fits(w, h, s.right, rect.w, rect.h))
            .copied()
            .collect();
        let dists = candidates
            .iter()
            .map(|s| {
                let window = sample_window(self.right, s.right, rect.w, rect.h)?;
                Ok(1.0 - template.cosine(&extract_native(&window, domain)?))
            })
            .collect::<Result<Vec<f64>>>()?;
        let (i, best_distance) = argmin(&dists);
        let best = *candidates.get(i).ok_or_else(|| Error::InvalidParameter {
            name: "window",
            reason: format!("no window of {rect} along its epipolar line fits in the right image"),
        })?;
        let possibility = match_possibility(
            best_distance,
            resolve_sigma0(self.config.sigma0, session_sigma0, &dists),
        );
        Ok(EpipolarMatch {
            rect,
            centre,
            line: scan.line,
            best,
            possibility,
            accepted: possibility.0 >= self.config.accept,
            point: triangulate(&self.rig, centre, best.right, &self.epipolar.triangulation).ok(),
            scanned: if self.epipolar.keep_scan {
                candidates
            } else {
                Vec::new()
            },
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::{Camera, Distortion, UndistortConfig};
    use nalgebra::{Rotation3, Vector3};

    /// A turned rig with lens distortion, looking at a textured plane Z = 2 (metres).
    pub(crate) fn scene() -> (StereoRig, ColorImage, ColorImage) {
        const W: usize = 160;
        const H: usize = 120;
        const Z: f64 = 2.0;
        let mut rig = StereoRig::rectified(200.0, 80.0, 80.0, 60.0, 0.1, W, H, None).unwrap();
        rig.rotation = *Rotation3::from_euler_angles(0.01, -0.02, 0.015).matrix();
        rig.translation = Vector3::new(-0.1, 0.003, 0.002);
        rig.right = Camera {
            distortion: Distortion {
                k1: -0.1,
                ..Default::default()
            },
            ..rig.right
        };
        let tex = |x: f64, y: f64| {
            (128.0 + 50.0 * (x * 40.0).sin() * (y * 33.0).cos() + 30.0 * (x * 17.0 + y * 23.0).sin()) as f32
        };
        let render = |camera: &Camera, r: &nalgebra::Matrix3<f64>, t: &Vector3<f64>| {
            let (rt, c) = (r.transpose(), -(r.transpose() * t));
            let grey = (0..W * H)
                .map(|i| {
                    let px = Point2::new((i % W) as f64, (i / W) as f64);
                    let d = rt * camera.undistort_pixel(px, &UndistortConfig::default()).homogeneous();
                    let s = (Z - c.z) / d.z;
                    tex(c.x + s * d.x, c.y + s * d.y)
                })
                .collect();
            ColorImage::from_grey(W, H, grey).unwrap()
        };
        let left = render(&rig.left, &nalgebra::Matrix3::identity(), &Vector3::zeros());
        let right = render(&rig.right, &rig.rotation, &rig.translation);
        (rig, left, right)
    }

    #[test]
    fn finds_the_plane_along_the_curved_epipolar_line() {
        let (rig, left, right) = scene();
        let epipolar = EpipolarMatchConfig {
            range: Some(ScanRange::Depth { min: 0.5, max: 20.0 }),
            keep_scan: true,
            ..Default::default()
        };
        let m = EpipolarMatcher::new(&left, &right, &rig, MatchConfig::default(), epipolar).unwrap();
        let found = m.match_window(Rect::new(60, 45, 25, 25), None).unwrap();
        // The true match: the centre's ray meets the plane Z = 2.
        let ray = rig.left.undistort_pixel(found.centre, &UndistortConfig::default());
        let x = ray.homogeneous() * 2.0;
        let truth = rig.right.project(&(rig.rotation * x + rig.translation)).unwrap();
        // The paper's features are coarse statistics: within about one scan step (1 px).
        const TOL_PX: f64 = 1.5;
        assert!(
            found.best.right.distance(truth) < TOL_PX,
            "{:?} vs {truth:?}",
            found.best
        );
        let p = found.point.unwrap();
        let per_px = p.depth_sigma / TriangulationConfig::default().disparity_sigma;
        assert!((p.point.z - 2.0).abs() < 2.0 * per_px * TOL_PX, "{p:?}");
        assert!(p.depth_sigma > 0.0 && !found.scanned.is_empty());
        let json = serde_json::to_string(&found).unwrap();
        assert!(json.contains("\"line\"") && json.contains("\"scanned\""));
    }
}
