//! One matcher for raw and rectified pairs. A raw pair is rectified first, with the
//! rig's Bouguet rectification ([`stereo_rectify`], the one `cogstereo rectify` computes) and
//! remap tables built once per rig ([`Rectifier`]); each raw window is then matched exactly as
//! a rectified one, on the rectified images, and its 3D point is turned back into the raw left
//! camera's frame. Matching `rectify`'s output and matching the raw pair thus give the same point,
//! up to the rounding of the rectified images to 8 bits and of the window to whole pixels.

use super::{Match, MatchConfig, StereoMatcher};
use crate::geometry::{
    stereo_rectify, Point2, Rectification, RectifyConfig, RemapPlan, Side, StereoRig, TriangulationConfig,
    UndistortConfig,
};
use crate::{ColorImage, Error, Point3, Rect, Result};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A raw rig's rectification and its two remap plans (the tables resolved for the raw size, see
/// [`RemapPlan`]), for images of one size: built once, shared by every pair of the rig (an
/// `Arc` across threads and frames).
#[derive(Debug, Clone)]
pub struct Rectifier {
    rectification: Rectification,
    left_map: RemapPlan,
    right_map: RemapPlan,
    /// (P2[:, :3] R2)^-1: a rectified right pixel back to the right camera's ray.
    right_unproject: Matrix3<f64>,
}

impl Rectifier {
    /// Bouguet's rectification of `rig` for `width` x `height` images (`config` as `cogstereo
    /// rectify` takes it: alpha 0 by default, so only pixels seen in both images remain).
    pub fn new(rig: &StereoRig, width: usize, height: usize, config: &RectifyConfig) -> Result<Self> {
        let rig = rig.clone().with_image_size(width, height)?;
        Self::from_rectification(stereo_rectify(&rig, config)?)
    }

    /// The tables of a given rectification.
    pub fn from_rectification(rectification: Rectification) -> Result<Self> {
        let right_unproject = (rectification.p2.fixed_view::<3, 3>(0, 0) * rectification.r2)
            .try_inverse()
            .ok_or_else(|| Error::Degenerate("the right rectifying projection is singular".into()))?;
        let (w, h) = (rectification.rig.width, rectification.rig.height);
        Ok(Self {
            left_map: RemapPlan::new(&rectification.map(Side::Left)?, w, h)?,
            right_map: RemapPlan::new(&rectification.map(Side::Right)?, w, h)?,
            rectification,
            right_unproject,
        })
    }

    pub fn rectification(&self) -> &Rectification {
        &self.rectification
    }

    /// Both raw images undistorted and rectified with the cached tables.
    pub fn rectify_pair(&self, left: &ColorImage, right: &ColorImage) -> Result<(ColorImage, ColorImage)> {
        self.rectify_pair_reusing(left, right, None)
    }

    /// [`Rectifier::rectify_pair`] written into `spare`, an earlier pair's rectified images
    /// ([`RigMatcher::into_images`]), where they have the size: the same values, no fresh memory.
    pub fn rectify_pair_reusing(
        &self,
        left: &ColorImage,
        right: &ColorImage,
        spare: Option<(ColorImage, ColorImage)>,
    ) -> Result<(ColorImage, ColorImage)> {
        left.check_same_size(right)?;
        let raw = &self.rectification.rig;
        if (left.width(), left.height()) != (raw.width, raw.height) {
            return Err(Error::InvalidParameter {
                name: "image size",
                reason: format!(
                    "the rectification is for {}x{} images but these are {}x{}",
                    raw.width,
                    raw.height,
                    left.width(),
                    left.height()
                ),
            });
        }
        let (spare_left, spare_right) = spare.map_or((None, None), |(l, r)| (Some(l), Some(r)));
        Ok((
            self.left_map.remap_reusing(left, spare_left)?,
            self.right_map.remap_reusing(right, spare_right)?,
        ))
    }

    /// Where a raw left pixel lies in the rectified left image.
    pub fn rectified_left(&self, raw: Point2) -> Option<Point2> {
        self.rectification
            .rectify_point(Side::Left, raw, &UndistortConfig::default())
    }

    /// The raw right pixel of a rectified right pixel (one entry of the right remap table).
    pub fn raw_right(&self, rectified: Point2) -> Option<Point2> {
        let n = Point2::from_homogeneous(&(self.right_unproject * rectified.homogeneous()))?;
        Some(self.rectification.rig.right.distort_normalised(n))
    }

    /// A point of the rectified left camera's frame in the raw left camera's frame: R1^T X.
    pub fn to_raw_frame(&self, p: Point3) -> Point3 {
        let v = self.rectification.r1.transpose() * Vector3::new(p.x, p.y, p.z);
        Point3 { x: v.x, y: v.y, z: v.z }
    }
}

/// One window matched on a calibrated (or uncalibrated) pair: the same shape for raw and
/// rectified input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigMatch {
    /// `rect` is the window as given; on a raw pair `match_rect` is the right window in the raw
    /// right image, centred on the raw pixel of the rectified match, and `disparity` the
    /// rectified disparity.
    #[serde(flatten)]
    pub matched: Match,
    /// The window actually matched in the rectified left image (raw input only).
    pub rectified_rect: Option<Rect>,
    /// The window centre in 3D, in the (raw) left camera's frame and the calibration's units;
    /// `None` without a calibration or without a finite depth.
    pub point: Option<Point3>,
    /// The depth uncertainty for half a pixel of disparity: Z^2 / (f B) * 0.5.
    pub depth_sigma: Option<f64>,
}

/// The rectified side of a [`RigMatcher`]: the matcher, its rectified rig, and for a raw pair the
/// rectifier that produced its images.
pub struct RigMatcher<'a> {
    matcher: StereoMatcher<'a>,
    rig: Option<StereoRig>,
    rectifier: Option<Arc<Rectifier>>,
}

impl<'a> RigMatcher<'a> {
    /// Prepares a pair: a raw rig's pair is rectified first (a fresh [`Rectifier`] with the
    /// default [`RectifyConfig`]); a rectified rig's, or an uncalibrated pair, is used as it is.
    pub fn new(
        left: &'a ColorImage,
        right: &'a ColorImage,
        rig: Option<&StereoRig>,
        config: MatchConfig,
    ) -> Result<Self> {
        match rig.filter(|r| !r.is_rectified()) {
            Some(raw) => {
                let rectifier = Rectifier::new(raw, left.width(), left.height(), &RectifyConfig::default())?;
                RigMatcher::raw(left, right, Arc::new(rectifier), config)
            }
            None => Ok(Self {
                matcher: StereoMatcher::new(left, right, rig, config)?,
                rig: rig.cloned(),
                rectifier: None,
            }),
        }
    }

    /// A raw pair, rectified with a rectifier built before (for many pairs of one rig).
    pub fn raw(
        left: &ColorImage,
        right: &ColorImage,
        rectifier: Arc<Rectifier>,
        config: MatchConfig,
    ) -> Result<RigMatcher<'static>> {
        let (l, r) = rectifier.rectify_pair(left, right)?;
        RigMatcher::rectified(l, r, rectifier, config)
    }

    /// A raw pair that `rectifier` has already rectified ([`Rectifier::rectify_pair`]): a stream
    /// times the rectification apart from the matcher's tables.
    pub fn rectified(
        left: ColorImage,
        right: ColorImage,
        rectifier: Arc<Rectifier>,
        config: MatchConfig,
    ) -> Result<RigMatcher<'static>> {
        let rig = rectifier.rectification.rectified_rig.clone();
        Ok(RigMatcher {
            matcher: StereoMatcher::owned(left, right, Some(&rig), config)?,
            rig: Some(rig),
            rectifier: Some(rectifier),
        })
    }

    /// The matcher on the (rectified) images.
    pub fn matcher(&self) -> &StereoMatcher<'a> {
        &self.matcher
    }

    /// The rectified images of a raw pair, for the next pair of a stream to be written into
    /// ([`Rectifier::rectify_pair_reusing`]); `None` for a pair matched as given.
    pub fn into_images(self) -> Option<(ColorImage, ColorImage)> {
        self.rectifier.as_ref()?;
        Some(self.matcher.into_images())
    }

    /// The rectifier of a raw pair.
    pub fn rectifier(&self) -> Option<&Rectifier> {
        self.rectifier.as_deref()
    }

    /// Matches one left window (raw image coordinates for a raw pair) with the configured method.
    pub fn match_window(&self, rect: Rect, session_sigma0: Option<f64>) -> Result<RigMatch> {
        self.match_in(rect, session_sigma0, None)
    }

    /// [`RigMatcher::match_window`] over rectified disparities `0..=max_d` only
    /// ([`StereoMatcher::match_window_up_to`]): a tracked entity's narrowed search.
    pub fn match_window_up_to(&self, rect: Rect, session_sigma0: Option<f64>, max_d: usize) -> Result<RigMatch> {
        self.match_in(rect, session_sigma0, Some(max_d))
    }

    fn match_in(&self, rect: Rect, session_sigma0: Option<f64>, max_d: Option<usize>) -> Result<RigMatch> {
        let matcher = |r: Rect| match max_d {
            Some(d) => self.matcher.match_window_up_to(r, session_sigma0, d),
            None => self.matcher.match_window(r, session_sigma0),
        };
        let Some(rectifier) = self.rectifier.as_deref() else {
            let matched = matcher(rect)?;
            let (point, depth_sigma) = self.point(Point2::centre_of(rect), matched.disparity);
            return Ok(RigMatch {
                matched,
                rectified_rect: None,
                point,
                depth_sigma,
            });
        };
        let centre = rectifier
            .rectified_left(Point2::centre_of(rect))
            .ok_or_else(|| outside(rect))?;
        let inner = self.rectified_window(rect, centre)?;
        let mut matched = matcher(inner)?;
        let (point, depth_sigma) = self.point(centre, matched.disparity);
        let right = rectifier
            .raw_right(Point2::new(centre.x - matched.disparity, centre.y))
            .ok_or_else(|| outside(rect))?;
        matched.rect = rect;
        matched.match_rect = Rect {
            x: (right.x - (rect.w as f64 - 1.0) / 2.0).round().max(0.0) as usize,
            y: (right.y - (rect.h as f64 - 1.0) / 2.0).round().max(0.0) as usize,
            ..rect
        };
        Ok(RigMatch {
            matched,
            rectified_rect: Some(inner),
            point: point.map(|p| rectifier.to_raw_frame(p)),
            depth_sigma,
        })
    }

    /// Announces the (raw, for a raw pair) windows that will be matched, so that their summed-area
    /// tables are built once and shared ([`StereoMatcher::prepare_windows`]). Windows outside the
    /// rectified view are left to `match_window` to refuse.
    pub fn prepare_windows(&self, rects: &[Rect]) -> Result<()> {
        let Some(rectifier) = self.rectifier.as_deref() else {
            return self.matcher.prepare_windows(rects);
        };
        let inner: Vec<Rect> = rects
            .iter()
            .filter_map(|&r| {
                let centre = rectifier.rectified_left(Point2::centre_of(r))?;
                self.rectified_window(r, centre).ok()
            })
            .collect();
        self.matcher.prepare_windows(&inner)
    }

    /// The window of `rect`'s size centred (to the pixel) on `centre` in the rectified left
    /// image, moved inside it where it overhangs; an error when its centre is outside.
    fn rectified_window(&self, rect: Rect, centre: Point2) -> Result<Rect> {
        let img = self.matcher.left();
        let (w, h) = (img.width(), img.height());
        let inside = (0.0..w as f64).contains(&centre.x) && (0.0..h as f64).contains(&centre.y);
        if !inside || rect.w > w || rect.h > h {
            return Err(outside(rect));
        }
        let corner = |c: f64, size: usize, limit: usize| {
            ((c - (size as f64 - 1.0) / 2.0).round().max(0.0) as usize).min(limit - size)
        };
        Ok(Rect {
            x: corner(centre.x, rect.w, w),
            y: corner(centre.y, rect.h, h),
            ..rect
        })
    }

    /// The point at rectified left pixel `at` with disparity `d`, and its depth uncertainty.
    fn point(&self, at: Point2, d: f64) -> (Option<Point3>, Option<f64>) {
        let Some(rig) = self.rig.as_ref() else {
            return (None, None);
        };
        let sigma = TriangulationConfig::default().disparity_sigma;
        (rig.point(at.x, at.y, d).ok(), rig.depth_uncertainty(d, sigma).ok())
    }
}

/// The error of a raw window that the rectified view does not show.
fn outside(rect: Rect) -> Error {
    Error::InvalidParameter {
        name: "window",
        reason: format!(
            "{rect} lies outside the rectified view of the pair (the rectification keeps only pixels both cameras see)"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matching::epipolar::tests::scene;

    #[test]
    fn a_raw_pair_is_matched_on_its_rectified_form_and_located_in_the_raw_frame() {
        // A turned, distorted rig looking at the plane Z = 2.
        let (rig, left, right) = scene();
        let m = RigMatcher::new(&left, &right, Some(&rig), MatchConfig::default()).unwrap();
        assert!(m.rectifier().is_some());
        let found = m.match_window(Rect::new(60, 45, 25, 25), None).unwrap();
        let p = found.point.unwrap();
        let sigma = found.depth_sigma.unwrap();
        assert!((p.z - 2.0).abs() < 3.0 * sigma, "{found:?}");
        // The point lies on the ray of the raw window's centre.
        let ray = rig
            .left
            .undistort_pixel(Point2::centre_of(found.matched.rect), &UndistortConfig::default());
        assert!(
            (p.x / p.z - ray.x).abs() < 1e-3 && (p.y / p.z - ray.y).abs() < 1e-3,
            "{p:?} vs {ray:?}"
        );
        assert!(found.rectified_rect.is_some());
        // The right window is in raw right coordinates: the plane's point projects inside it.
        let truth = rig
            .right
            .project(&(rig.rotation * (ray.homogeneous() * 2.0) + rig.translation))
            .unwrap();
        let c = Point2::centre_of(found.matched.match_rect);
        assert!(c.distance(truth) < 1.5, "{c:?} vs {truth:?}");
    }

    #[test]
    fn announced_raw_windows_share_their_tables_and_match_the_same() {
        let (rig, left, right) = scene();
        let config = MatchConfig {
            method: crate::matching::MatchMethod::Combined,
            ..MatchConfig::default()
        };
        let windows: Vec<Rect> = (0..6).map(|i| Rect::new(40 + 12 * i, 20 + 9 * i, 21, 17)).collect();
        let (alone, prepared) = (
            RigMatcher::new(&left, &right, Some(&rig), config).unwrap(),
            RigMatcher::new(&left, &right, Some(&rig), config).unwrap(),
        );
        prepared.prepare_windows(&windows).unwrap();
        assert!(prepared.matcher().shared_table_bytes() > 0);
        for w in windows {
            assert_eq!(
                prepared.match_window(w, None).unwrap(),
                alone.match_window(w, None).unwrap(),
                "{w}"
            );
        }
    }

    #[test]
    fn a_rectified_or_uncalibrated_pair_is_matched_as_it_is() {
        let (_, left, right) = scene();
        let m = RigMatcher::new(&left, &right, None, MatchConfig::default()).unwrap();
        assert!(m.rectifier().is_none());
        let found = m.match_window(Rect::new(60, 45, 25, 25), None).unwrap();
        assert_eq!(
            (found.point, found.depth_sigma, found.rectified_rect),
            (None, None, None)
        );
    }
}
