//! A track's own appearance, adapted from frame to frame: what follows an entity through turns
//! and changes of size where the taught cognizers no longer recognise it.
//!
//! A track keeps a grey template of its entity, [`Appearance::size`] pixels, made from the box
//! it was first seen in, placed first where it best matches the label's taught samples
//! ([`crate::recognition::scan::place`]): a template keeps whatever offset it starts with. In every frame the template is looked for around the track's last box
//! ([`AppearanceConfig::margin`]) at that box's size and at [`AppearanceConfig::scales`] of it (a
//! zero-mean normalised cross-correlation, OpenCV's `TM_CCOEFF_NORMED`, at every pixel); the best
//! window at or above [`AppearanceConfig::accept`] is the track's box in that frame. Where it
//! finds nothing, detection continues the track or, once the track ended, finds the entity again.
//! Where a confident detection ([`AppearanceConfig::reanchor`]) and the template find the entity
//! at once, the detection's box placed on the taught samples stands for it: the template's
//! size follows only what it sees and drifts with every box it is given, the taught samples do
//! not (an approaching entity outgrows its first box). The stream runner does this.
//! Every box the track is given, by detection or by its appearance, is blended into the
//! template at the rate [`AppearanceConfig::rate`] (a running average: the template follows slow
//! changes of view and forgets a passing occluder). The template is kept in memory only; a
//! caller that learns online writes boxes to the knowledge base, where they become cognizers.

use crate::error::{Error, Result};
use crate::matching::zncc::{zncc, GreyIntegral};
use crate::{ColorImage, Rect};
use image::{imageops, ImageBuffer, Luma};

/// The share of a new box blended into the template on each frame.
pub const DEFAULT_RATE: f64 = 0.1;
/// The lowest correlation at which the template's best window continues the track.
pub const DEFAULT_ACCEPT: f64 = 0.5;
/// The sizes, relative to the last box, at which the template is looked for: an entity nearing
/// or receding changes its size by a few percent between frames.
pub const DEFAULT_SCALES: [f64; 3] = [1.0 / SCALE_STEP, 1.0, SCALE_STEP];
/// The step between the sizes searched.
pub const SCALE_STEP: f64 = 1.04;
/// A window at another size than the last box must correlate this much better to be taken: the
/// size changes only where the picture says so.
pub const DEFAULT_SCALE_PENALTY: f64 = 0.01;
/// A track is followed in its last box grown by this share of its size on every side.
pub const DEFAULT_MARGIN: f64 = 0.5;
/// The smallest side of a box the template is looked for at.
pub const MIN_SIDE_PX: usize = 4;

/// How a track's appearance is looked for and adapted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppearanceConfig {
    /// See [`DEFAULT_RATE`]; in (0, 1].
    pub rate: f64,
    /// See [`DEFAULT_ACCEPT`].
    pub accept: f64,
    /// See [`DEFAULT_SCALES`].
    pub scales: [f64; 3],
    /// See [`DEFAULT_SCALE_PENALTY`].
    pub scale_penalty: f64,
    /// See [`DEFAULT_MARGIN`].
    pub margin: f64,
    /// Rounds of [`crate::recognition::scan::place`] on a detection's box before a new track
    /// makes its template from it ([`crate::recognition::scan::DEFAULT_PLACE_ROUNDS`]); 0: the
    /// template is the detection's box as found.
    pub place_rounds: usize,
    /// Where a confident detection and the template find the entity at once, the detection's
    /// placed box stands for it (see the module docs).
    pub reanchor: bool,
}

impl Default for AppearanceConfig {
    fn default() -> Self {
        Self {
            rate: DEFAULT_RATE,
            accept: DEFAULT_ACCEPT,
            scales: DEFAULT_SCALES,
            scale_penalty: DEFAULT_SCALE_PENALTY,
            margin: DEFAULT_MARGIN,
            place_rounds: crate::recognition::scan::DEFAULT_PLACE_ROUNDS,
            reanchor: true,
        }
    }
}

/// Where a track's appearance found its entity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Followed {
    pub rect: Rect,
    /// The correlation of the window with the template, in [-1, 1].
    pub score: f64,
}

/// A track's template (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Appearance {
    width: usize,
    height: usize,
    grey: Vec<f32>,
}

/// The largest grey level of an 8-bit image.
const GREY_MAX: f32 = 255.0;

/// `grey` (`width` x `height`, levels 0..=255) resized to `w` x `h`, bilinear. The `image` crate
/// clamps a float image to 0..=1: the levels are brought there and back.
fn resized(grey: &[f32], width: usize, height: usize, w: usize, h: usize) -> Option<Vec<f32>> {
    if (w, h) == (width, height) {
        return Some(grey.to_vec());
    }
    let unit: Vec<f32> = grey.iter().map(|g| g / GREY_MAX).collect();
    let buf: ImageBuffer<Luma<f32>, Vec<f32>> = ImageBuffer::from_raw(width as u32, height as u32, unit)?;
    let out = imageops::resize(&buf, w as u32, h as u32, imageops::FilterType::Triangle);
    Some(out.into_raw().into_iter().map(|g| g * GREY_MAX).collect())
}

/// The grey levels of `rect` in `frame` (a frame's [`ColorImage::grey`], `width` wide).
fn window(frame: &[f32], width: usize, rect: Rect) -> Vec<f32> {
    (rect.y..rect.bottom())
        .flat_map(|y| frame[y * width + rect.x..y * width + rect.right()].iter().copied())
        .collect()
}

impl Appearance {
    /// The template of `rect` in `image`; an error for a box outside the image or too small.
    pub fn new(image: &ColorImage, rect: Rect) -> Result<Self> {
        Self::of_grey(&image.grey(), image.width(), image.height(), rect)
    }

    /// [`Appearance::new`] from the frame's grey levels.
    pub fn of_grey(grey: &[f32], width: usize, height: usize, rect: Rect) -> Result<Self> {
        rect.check_inside(width, height)?;
        if rect.w < MIN_SIDE_PX || rect.h < MIN_SIDE_PX {
            return Err(Error::InvalidParameter {
                name: "appearance box",
                reason: format!("{rect} is under {MIN_SIDE_PX} px on a side"),
            });
        }
        Ok(Self {
            width: rect.w,
            height: rect.h,
            grey: window(grey, width, rect),
        })
    }

    /// The template's size in pixels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The best window of the template in `region` of the frame, at `last`'s size times each of
    /// the configured scales; `None` below [`AppearanceConfig::accept`] or when no window fits.
    pub fn follow(
        &self,
        frame: &GreyIntegral,
        size: (usize, usize),
        region: Rect,
        last: Rect,
        config: &AppearanceConfig,
    ) -> Option<Followed> {
        let mut best: Option<Followed> = None;
        for &s in &config.scales {
            let (w, h) = (
                (last.w as f64 * s).round() as usize,
                (last.h as f64 * s).round() as usize,
            );
            if w < MIN_SIDE_PX || h < MIN_SIDE_PX || w > region.w || h > region.h {
                continue;
            }
            let Some(tpl) = resized(&self.grey, self.width, self.height, w, h) else {
                continue;
            };
            let tpl = GreyIntegral::new(tpl, w, h);
            let at = Rect::new(0, 0, w, h);
            let penalty = if (s - 1.0).abs() > f64::EPSILON {
                config.scale_penalty
            } else {
                0.0
            };
            for y in region.y..=region.bottom() - h {
                for x in region.x..=region.right() - w {
                    let cand = Rect::new(x, y, w, h);
                    if !cand.fits(size.0, size.1) {
                        continue;
                    }
                    let score = zncc(&tpl, at, frame, cand) - penalty;
                    if best.is_none_or(|b| score > b.score) {
                        best = Some(Followed { rect: cand, score });
                    }
                }
            }
        }
        best.filter(|b| b.score >= config.accept)
    }

    /// The correlation of the template with `rect` of the frame (resized to it); `None` when
    /// `rect` is not inside the frame.
    pub fn score(&self, frame: &GreyIntegral, size: (usize, usize), rect: Rect) -> Option<f64> {
        if !rect.fits(size.0, size.1) || rect.w < MIN_SIDE_PX || rect.h < MIN_SIDE_PX {
            return None;
        }
        let tpl = GreyIntegral::new(
            resized(&self.grey, self.width, self.height, rect.w, rect.h)?,
            rect.w,
            rect.h,
        );
        Some(zncc(&tpl, Rect::new(0, 0, rect.w, rect.h), frame, rect))
    }

    /// Blends `rect` of the frame (`grey`, `width` x `height`) into the template at `rate`; a box
    /// outside the frame or too small changes nothing.
    pub fn adapt(&mut self, grey: &[f32], width: usize, height: usize, rect: Rect, rate: f64) {
        if !rect.fits(width, height) || rect.w < MIN_SIDE_PX || rect.h < MIN_SIDE_PX {
            return;
        }
        let Some(new) = resized(&window(grey, width, rect), rect.w, rect.h, self.width, self.height) else {
            return;
        };
        let (keep, take) = ((1.0 - rate) as f32, rate as f32);
        for (t, n) in self.grey.iter_mut().zip(new) {
            *t = keep * *t + take * n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w` x `h` frame of noise-like texture with a brighter textured blob at `at`.
    fn frame(w: usize, h: usize, at: Rect) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let inside = x >= at.x && x < at.right() && y >= at.y && y < at.bottom();
                let base = ((x * 7 + y * 13) % 17) as f32 * 3.0;
                if inside {
                    base + 100.0 + (((x - at.x) * 5 + (y - at.y) * 3) % 11) as f32 * 10.0
                } else {
                    base
                }
            })
            .collect()
    }

    #[test]
    fn the_template_follows_a_moved_box_and_refuses_a_flat_frame() {
        let (w, h) = (80, 60);
        let first = Rect::new(20, 20, 12, 16);
        let a = Appearance::of_grey(&frame(w, h, first), w, h, first).unwrap();
        let moved = Rect::new(26, 23, 12, 16);
        let g = GreyIntegral::new(frame(w, h, moved), w, h);
        let region = crate::tracking::grown(first, 1.0, w, h).unwrap();
        let f = a
            .follow(&g, (w, h), region, first, &AppearanceConfig::default())
            .unwrap();
        assert_eq!(f.rect, moved);
        // The background's texture under the blob changes with its place: well above acceptance,
        // not 1.
        assert!(f.score > DEFAULT_ACCEPT + 0.25, "{f:?}");
        let flat = GreyIntegral::new(vec![5.0; w * h], w, h);
        assert_eq!(
            a.follow(&flat, (w, h), region, first, &AppearanceConfig::default()),
            None
        );
    }

    #[test]
    fn a_resized_template_keeps_its_grey_levels() {
        let grey: Vec<f32> = (0..20 * 10).map(|i| (i % 200) as f32 + 30.0).collect();
        let r = resized(&grey, 20, 10, 21, 11).unwrap();
        assert!(r.iter().cloned().fold(0.0, f32::max) > 100.0, "{r:?}");
    }

    #[test]
    fn adapting_blends_the_new_view_in_and_a_bad_box_is_refused() {
        let (w, h) = (40, 40);
        let r = Rect::new(5, 5, 10, 10);
        let g = frame(w, h, r);
        let mut a = Appearance::of_grey(&g, w, h, r).unwrap();
        let before = a.clone();
        a.adapt(&g, w, h, Rect::new(35, 35, 10, 10), 0.5);
        assert_eq!(a, before);
        a.adapt(&vec![0.0; w * h], w, h, r, 0.5);
        assert!(a.grey.iter().zip(&before.grey).all(|(n, o)| (n - o * 0.5).abs() < 1e-4));
        assert!(Appearance::of_grey(&g, w, h, Rect::new(0, 0, 3, 10)).is_err());
        assert!(Appearance::of_grey(&g, w, h, Rect::new(35, 0, 10, 10)).is_err());
    }
}
