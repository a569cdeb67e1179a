//! Local refinement of a box: position, size and aspect climb on a score of the window, in steps
//! that halve when nothing improves, down to under half a pixel.
//!
//! Two scores climb this way. A scan's stage 4 ([`refine`]) climbs on Eq. 18's exponent of the
//! cognizer that recognised the window: the decision's own possibility. [`place`] climbs on how
//! well the window matches *every* taught sample of its label
//! ([`Recognizer::log_mean_possibility`]): a box that is about to become a track's appearance must
//! sit where the entity is, and the nearest-node possibility cannot say where that is once the
//! taught samples include shifted and scaled copies (a window shifted onto a made copy matches it
//! as well as the drawn box matches itself, so a scan's box may lie anywhere on that plateau).

use super::{score, window_features, Scored, Window, MIN_WINDOW};
use crate::cognition::Cognizer;
use crate::features::FeatureConfig;
use crate::image::{ColorImage, QuarterTurn};
use crate::recognition::{Possibility, RecognitionConfig, Recognizer};
use crate::{Rect, Result};
use std::collections::HashMap;

/// The first step, as a share of the window's side; it halves when nothing improves.
pub const REFINE_STEP: f64 = 1.0 / 12.0;
/// Rounds of [`place`]: enough for the first step to halve down to a pixel and to walk a few
/// steps at each.
pub const DEFAULT_PLACE_ROUNDS: usize = 16;

/// How [`place`] climbs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlaceConfig {
    /// Rounds of the climb (each tries every move once).
    pub rounds: usize,
}

impl Default for PlaceConfig {
    fn default() -> Self {
        Self {
            rounds: DEFAULT_PLACE_ROUNDS,
        }
    }
}

/// A box placed on its label's taught samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    pub rect: Rect,
    /// Eq. 19's possibility of the label at the placed box.
    pub possibility: Possibility,
    /// [`Recognizer::log_mean_possibility`] there: what the climb maximised.
    pub log_mean: f64,
}

/// Hill-climbing from `start` (`value` its score) within a `width` x `height` image: each round
/// tries the ten moves (shift left, right, up, down; grow, shrink; widen, narrow; heighten,
/// flatten) by the current step around the round's box, keeping any that `eval` scores higher
/// than the best so far; a round without a gain halves the step, and the climb ends after
/// `rounds` rounds or once the step is under half a pixel on both sides. `eval` gives `None` for
/// a window that is not a candidate.
///
/// `eval` is a function of the window: each window is scored once and its score remembered. A
/// step under a pixel still moves by one, so the last rounds of a climb that no longer gains
/// try the same windows again, and a move back to an earlier box asks for it again.
fn climb<T: Clone>(
    (width, height): (usize, usize),
    start: (Rect, T, f64),
    rounds: usize,
    mut eval: impl FnMut(Rect) -> Result<Option<(T, f64)>>,
) -> Result<(Rect, T, f64)> {
    let mut scored: HashMap<Rect, Option<(T, f64)>> = HashMap::new();
    let mut eval = |rect: Rect| -> Result<Option<(T, f64)>> {
        if let Some(known) = scored.get(&rect) {
            return Ok(known.clone());
        }
        let value = eval(rect)?;
        scored.insert(rect, value.clone());
        Ok(value)
    };
    let mut best = start;
    let mut step = REFINE_STEP;
    for _ in 0..rounds {
        let r = best.0;
        let (dx, dy) = (
            ((r.w as f64 * step).round() as isize).max(1),
            ((r.h as f64 * step).round() as isize).max(1),
        );
        let moves: [(isize, isize, isize, isize); 10] = [
            (-dx, 0, 0, 0),
            (dx, 0, 0, 0),
            (0, -dy, 0, 0),
            (0, dy, 0, 0),
            (-dx, -dy, 2 * dx, 2 * dy),
            (dx, dy, -2 * dx, -2 * dy),
            (-dx, 0, 2 * dx, 0),
            (dx, 0, -2 * dx, 0),
            (0, -dy, 0, 2 * dy),
            (0, dy, 0, -2 * dy),
        ];
        let mut improved = false;
        for (mx, my, mw, mh) in moves {
            let (x, y) = (r.x as isize + mx, r.y as isize + my);
            let (nw, nh) = (r.w as isize + mw, r.h as isize + mh);
            if x < 0 || y < 0 || nw < MIN_WINDOW as isize || nh < MIN_WINDOW as isize {
                continue;
            }
            let rect = Rect::new(x as usize, y as usize, nw as usize, nh as usize);
            if !rect.fits(width, height) {
                continue;
            }
            if let Some((t, v)) = eval(rect)? {
                if v > best.2 {
                    best = (rect, t, v);
                    improved = true;
                }
            }
        }
        if !improved {
            step /= 2.0;
            if (r.w as f64 * step) < 0.5 && (r.h as f64 * step) < 0.5 {
                break;
            }
        }
    }
    Ok(best)
}

/// A scan's stage 4: hill-climbing on the exponent of the cognizer that recognised the window.
pub(super) fn refine(
    img: &ColorImage,
    start: Scored,
    fc: &FeatureConfig,
    recognizer: &Recognizer,
    rounds: usize,
) -> Result<Scored> {
    let size = (img.width(), img.height());
    let (_, best, _) = climb(size, (start.window.rect, start, start.exponent), rounds, |rect| {
        let window = Window { rect, ..start.window };
        Ok(score(img, window, fc, recognizer)?
            .filter(|s| s.cognizer == start.cognizer)
            .map(|s| (s, s.exponent)))
    })?;
    Ok(best)
}

/// The score of `window` for [`place`]: the best [`Recognizer::log_mean_possibility`] of any
/// cognizer of `cognizers` (one feature configuration per group), and Eq. 19's possibility of the
/// label there; `None` where no cognizer recognises the window above p_min.
fn place_score(
    img: &ColorImage,
    window: Window,
    groups: &[(FeatureConfig, Recognizer<'_>)],
) -> Result<Option<(Possibility, f64)>> {
    let mut best: Option<(Possibility, f64)> = None;
    for (fc, recognizer) in groups {
        let f = window_features(img, window, fc)?;
        let Some((_, p)) = recognizer.best(&f)? else {
            continue;
        };
        for i in 0..recognizer.cognizers().len() {
            if let Some(v) = recognizer.log_mean_possibility(i, &f)? {
                if best.is_none_or(|(_, b)| v > b) {
                    best = Some((p, v));
                }
            }
        }
    }
    Ok(best)
}

/// Places `rect`, a box where `cognizers` (one label's) found their entity turned by `turn`,
/// where its window best matches every taught sample of the label
/// ([`Recognizer::log_mean_possibility`], climbed as a scan refines: position, size and aspect,
/// down to sub-pixel steps of the side), among the windows the label still recognises above
/// p_min. A detection's box is only as exact as the scan's grid and the plateau of its nearest
/// sample; a box that becomes a track's appearance should start where the entity is. `None`
/// when the label does not recognise `rect` itself or it is not a window of the image.
pub fn place(
    img: &ColorImage,
    rect: Rect,
    turn: QuarterTurn,
    cognizers: &[Cognizer],
    recognition: &RecognitionConfig,
    config: &PlaceConfig,
) -> Result<Option<Placed>> {
    let size = (img.width(), img.height());
    if !rect.fits(size.0, size.1) || rect.w.min(rect.h) < MIN_WINDOW {
        return Ok(None);
    }
    let mut configs: Vec<FeatureConfig> = Vec::new();
    for c in cognizers.iter().filter(|c| !c.nodes.is_empty()) {
        if !configs.contains(&c.features) {
            configs.push(c.features);
        }
    }
    let owned: Vec<Vec<Cognizer>> = configs
        .iter()
        .map(|fc| cognizers.iter().filter(|c| c.features == *fc).cloned().collect())
        .collect();
    let groups: Vec<(FeatureConfig, Recognizer<'_>)> = configs
        .iter()
        .zip(&owned)
        .map(|(fc, group)| Ok((*fc, Recognizer::new(group, recognition)?)))
        .collect::<Result<_>>()?;
    let Some((p, v)) = place_score(img, Window { rect, turn }, &groups)? else {
        return Ok(None);
    };
    let (rect, possibility, log_mean) = climb(size, (rect, p, v), config.rounds, |rect| {
        place_score(img, Window { rect, turn }, &groups)
    })?;
    Ok(Some(Placed {
        rect,
        possibility,
        log_mean,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::Preset;
    use crate::teaching::one_box::teach;

    #[test]
    fn a_climb_scores_each_window_once_and_reaches_the_peak() {
        let target = Rect::new(40, 30, 52, 69);
        let value = |r: Rect| {
            let d = |a: usize, b: usize| (a as f64 - b as f64).powi(2);
            -(d(r.x, target.x) + d(r.y, target.y) + d(r.w, target.w) + d(r.h, target.h))
        };
        let mut seen = std::collections::HashSet::new();
        let mut twice = 0;
        // Sizes move by two: the start has the peak's parities.
        let start = Rect::new(44, 25, 50, 75);
        let (rect, (), v) = climb((200, 150), (start, (), value(start)), 16, |r| {
            if !seen.insert(r) {
                twice += 1;
            }
            Ok(Some(((), value(r))))
        })
        .unwrap();
        assert_eq!((rect, v), (target, 0.0));
        assert_eq!(twice, 0, "a window scored twice");
    }

    /// A grey image with a tall textured patch (hash noise, repeating nowhere else) at `at`.
    fn scene(at: Rect) -> ColorImage {
        let mut img = ColorImage::filled(160, 110, [120.0; 3]);
        let width = img.width();
        for c in 0..3 {
            for y in at.y..at.bottom() {
                for x in at.x..at.right() {
                    let v = ((x - at.x) as u32 * 7 + (y - at.y) as u32 * 13 + c as u32).wrapping_mul(2654435761) >> 24;
                    img.plane_mut(c)[y * width + x] = if v > 127 { 230.0 } else { 20.0 };
                }
            }
        }
        img
    }

    /// The label's cognizers, taught from `rect` of `img` as `learn --crop` does (the box, its
    /// made copies shifted, scaled and turned, and the counter-examples of the image).
    fn taught(img: &ColorImage, rect: Rect) -> Vec<Cognizer> {
        let config = Preset::Default.config();
        teach(img, rect, "patch", &config)
            .unwrap()
            .resolved(&config.features, &config.cognition)
            .unwrap()
    }

    #[test]
    fn a_box_off_by_a_few_pixels_or_a_size_is_placed_on_the_taught_one() {
        let truth = Rect::new(60, 30, 20, 48);
        let img = scene(truth);
        let cognizers = taught(&img, truth);
        let recognition = RecognitionConfig::default();
        let placed = |start: Rect| {
            place(
                &img,
                start,
                QuarterTurn::None,
                &cognizers,
                &recognition,
                &PlaceConfig::default(),
            )
            .unwrap()
            .unwrap()
        };
        for start in [
            Rect::new(60, 33, 20, 48),
            Rect::new(58, 29, 20, 48),
            Rect::new(59, 28, 22, 52),
            Rect::new(61, 32, 18, 44),
        ] {
            let p = placed(start);
            assert!(p.rect.iou(&truth) > start.iou(&truth), "from {start}: {p:?}");
            assert!(p.rect.iou(&truth) >= 0.9, "from {start}: {p:?}");
            assert!(p.possibility.0 > recognition.p_min, "{p:?}");
        }
        // From the taught box itself it stays.
        let p = placed(truth);
        assert_eq!(p.rect, truth);
    }

    #[test]
    fn the_nearest_sample_cannot_tell_a_shifted_box_the_samples_can() {
        // Under the made copies a box three pixels low matches its nearest copy about as well as
        // the drawn box matches itself; the mean over every sample prefers the drawn box.
        let truth = Rect::new(60, 30, 20, 48);
        let img = scene(truth);
        let cognizers = taught(&img, truth);
        let config = Preset::Default.config();
        let recognizer = Recognizer::new(&cognizers, &config.recognition).unwrap();
        let at = |rect: Rect| {
            window_features(
                &img,
                Window {
                    rect,
                    turn: QuarterTurn::None,
                },
                &config.features,
            )
            .unwrap()
        };
        let (low, f_truth) = (at(Rect::new(60, 33, 20, 48)), at(truth));
        let nearest = |f: &crate::features::FeatureVector| recognizer.best_exponent(f).unwrap().unwrap().1.exp();
        let mean = |f: &crate::features::FeatureVector| recognizer.log_mean_possibility(0, f).unwrap().unwrap();
        assert!(nearest(&low) > 0.9, "{}", nearest(&low));
        assert!(mean(&f_truth) > mean(&low), "{} {}", mean(&f_truth), mean(&low));
    }

    #[test]
    fn a_box_the_label_does_not_recognise_or_outside_the_image_is_not_placed() {
        let truth = Rect::new(60, 30, 20, 48);
        let img = scene(truth);
        let cognizers = taught(&img, truth);
        let (recognition, config) = (RecognitionConfig::default(), PlaceConfig::default());
        let flat = Rect::new(100, 40, 20, 48);
        assert_eq!(
            place(&img, flat, QuarterTurn::None, &cognizers, &recognition, &config).unwrap(),
            None
        );
        let outside = Rect::new(150, 30, 20, 48);
        assert_eq!(
            place(&img, outside, QuarterTurn::None, &cognizers, &recognition, &config).unwrap(),
            None
        );
        assert_eq!(
            place(&img, truth, QuarterTurn::None, &[], &recognition, &config).unwrap(),
            None
        );
    }
}
