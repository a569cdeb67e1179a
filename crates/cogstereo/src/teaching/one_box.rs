//! Teaching from one box: the paper's training session has about ten samples (section 8); a user
//! who draws one box on one frame gives one. Under the default preset the session makes the rest
//! from that box, as NeuroMem's knowledge builders do: the box shifted, scaled, brighter and
//! darker, and turned a little. Their spread sets the nodes' fields (the per-sample sigma of
//! [`crate::cognition::NodeMode::PerSample`]), so the entity is recognised under as much change as
//! the made samples show and no more.
//!
//! Counter-examples come from the same image: the scan of [`crate::recognition::scan`] is run on
//! it with the new nodes, and whatever it finds elsewhere than the box is "not this entity"
//! (hard negatives).

use crate::cognition::{CognitionConfig, Cognizer};
use crate::features::{extract, FeatureConfig, FeatureVector};
use crate::image::{ColorImage, QuarterTurn};
use crate::pipeline::PipelineConfig;
use crate::recognition::{containment, scan::detect_scan, Detection, RecognitionConfig};
use crate::sampling::{SamplingConfig, SamplingMode};
use crate::{Rect, Result};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The smallest box side that can be taught, in pixels (a 4 x 4 layout needs 2 px per cell).
pub const MIN_BOX_SIDE: usize = 8;
/// Shifts of the made samples, as a share of the box's side.
pub const SHIFT: f64 = 0.05;
/// Scales of the made samples about the box's centre.
pub const SCALES: [f64; 2] = [0.87, 1.15];
/// Stretches of the made samples: the width times this and the height divided by it, as an
/// entity turned away from the camera foreshortens.
pub const ASPECTS: [f64; 2] = [0.87, 1.15];
/// Exposure gains of the made samples.
pub const GAINS: [f32; 2] = [0.7, 1.4];
/// Tilts of the made samples: the far side of the box shrinks by this share, as when the entity
/// turns about its vertical (first two) or horizontal axis (last two) by some 30 degrees.
pub const TILTS: [[f64; 2]; 4] = [[0.3, 0.0], [-0.3, 0.0], [0.0, 0.3], [0.0, -0.3]];
/// In-plane turns of the made samples, in degrees.
pub const TURNS_DEG: [f64; 4] = [-24.0, -12.0, 12.0, 24.0];
/// A scanned box is a counter-example when it shares less than this share of its own area, or
/// of the taught box's, with the taught box.
pub const ELSEWHERE_OVERLAP: f64 = 0.25;
/// A box found elsewhere as possible as this is another instance of the entity (two buoys in one
/// frame), not a counter-example.
pub const INSTANCE_P: f64 = 0.9;
/// At most this many counter-examples are taken from one image (the most possible first).
pub const MAX_COUNTER_EXAMPLES: usize = 16;

/// How one made sample differs from the taught box.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Variation {
    /// Shift of the box in pixels.
    pub dx: i64,
    pub dy: i64,
    /// Scale of the box about its centre.
    pub scale: f64,
    /// Stretch: the width times this, the height divided by it.
    pub aspect: f64,
    /// Exposure gain.
    pub gain: f32,
    /// In-plane turn, degrees, anticlockwise.
    pub turn_deg: f64,
    /// Out-of-plane tilt about the vertical and the horizontal axis ([`TILTS`]).
    pub tilt: [f64; 2],
}

impl Variation {
    const ORIGINAL: Variation = Variation {
        dx: 0,
        dy: 0,
        scale: 1.0,
        aspect: 1.0,
        gain: 1.0,
        turn_deg: 0.0,
        tilt: [0.0, 0.0],
    };

    pub fn is_original(&self) -> bool {
        *self == Self::ORIGINAL
    }
}

impl fmt::Display for Variation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_original() {
            return f.write_str("as drawn");
        }
        let mut parts = Vec::new();
        if self.dx != 0 || self.dy != 0 {
            parts.push(format!("shifted {:+},{:+}", self.dx, self.dy));
        }
        if self.scale != 1.0 {
            parts.push(format!("scaled {:.2}", self.scale));
        }
        if self.aspect != 1.0 {
            parts.push(format!("stretched {:.2}", self.aspect));
        }
        if self.gain != 1.0 {
            parts.push(format!("gain {:.2}", self.gain));
        }
        if self.turn_deg != 0.0 {
            parts.push(format!("turned {:+.0} deg", self.turn_deg));
        }
        if self.tilt != [0.0, 0.0] {
            parts.push(format!("tilted {:+.2},{:+.2}", self.tilt[0], self.tilt[1]));
        }
        f.write_str(&parts.join(", "))
    }
}

/// One sample made from the taught box.
#[derive(Debug, Clone)]
pub struct MadeSample {
    /// The box it was cut from (after shift and scale).
    pub rect: Rect,
    pub variation: Variation,
    pub features: FeatureVector,
}

/// A counter-example found in the teaching image.
#[derive(Debug, Clone)]
pub struct CounterExample {
    pub rect: Rect,
    pub turn: QuarterTurn,
    pub features: FeatureVector,
}

/// Checks that a taught box lies inside the image and is at least [`MIN_BOX_SIDE`] on each side.
pub fn check_box(img: &ColorImage, rect: Rect) -> Result<()> {
    rect.check_inside(img.width(), img.height())?;
    if rect.w < MIN_BOX_SIDE || rect.h < MIN_BOX_SIDE {
        return Err(crate::Error::InvalidParameter {
            name: "crop",
            reason: format!("{rect} is smaller than {MIN_BOX_SIDE} x {MIN_BOX_SIDE} px"),
        });
    }
    Ok(())
}

/// The box of variation `v` (moved, scaled and stretched about its centre), if it stays inside
/// the image.
fn moved(rect: Rect, v: &Variation, width: usize, height: usize) -> Option<Rect> {
    let (cx, cy) = rect.centre();
    let (dx, dy) = (v.dx, v.dy);
    let (w, h) = (
        (rect.w as f64 * v.scale * v.aspect).round(),
        (rect.h as f64 * v.scale / v.aspect).round(),
    );
    let x = (cx + dx as f64 - w / 2.0).round();
    let y = (cy + dy as f64 - h / 2.0).round();
    if x < 0.0 || y < 0.0 || w < 1.0 || h < 1.0 {
        return None;
    }
    let r = Rect::new(x as usize, y as usize, w as usize, h as usize);
    r.fits(width, height).then_some(r)
}

/// The variations made from one box: the box as drawn first, then shifts, scales, gains, turns.
pub fn variations(rect: Rect) -> Vec<Variation> {
    let (sx, sy) = (
        ((rect.w as f64) * SHIFT).round().max(1.0) as i64,
        ((rect.h as f64) * SHIFT).round().max(1.0) as i64,
    );
    let mut out = vec![Variation::ORIGINAL];
    for (dx, dy) in [(-sx, 0), (sx, 0), (0, -sy), (0, sy)] {
        out.push(Variation {
            dx,
            dy,
            ..Variation::ORIGINAL
        });
    }
    out.extend(SCALES.iter().map(|&scale| Variation {
        scale,
        ..Variation::ORIGINAL
    }));
    out.extend(ASPECTS.iter().map(|&aspect| Variation {
        aspect,
        ..Variation::ORIGINAL
    }));
    out.extend(GAINS.iter().map(|&gain| Variation {
        gain,
        ..Variation::ORIGINAL
    }));
    out.extend(TURNS_DEG.iter().map(|&turn_deg| Variation {
        turn_deg,
        ..Variation::ORIGINAL
    }));
    out.extend(TILTS.iter().map(|&tilt| Variation {
        tilt,
        ..Variation::ORIGINAL
    }));
    out
}

/// The source corners (top-left, top-right, bottom-right, bottom-left) of a box tilted by
/// `tilt`: one side of the sample spreads over more of the source, so the entity looks smaller there.
fn tilted(r: Rect, tilt: [f64; 2]) -> [[f64; 2]; 4] {
    let (x0, y0, x1, y1) = (r.x as f64, r.y as f64, r.right() as f64, r.bottom() as f64);
    let (ty, tx) = (tilt[0] * r.h as f64 / 2.0, tilt[1] * r.w as f64 / 2.0);
    [[x0, y0], [x1, y0 - ty], [x1 + tx, y1 + ty], [x0 - tx, y1]]
}

/// The samples of a session made from one box (see the module documentation). Variations whose
/// box would leave the image are left out; the box as drawn is always the first.
pub fn samples_from_box(img: &ColorImage, rect: Rect, features: &FeatureConfig) -> Result<Vec<MadeSample>> {
    check_box(img, rect)?;
    let mut out = Vec::new();
    for v in variations(rect) {
        let Some(r) = moved(rect, &v, img.width(), img.height()) else {
            continue;
        };
        let crop = if v.turn_deg != 0.0 {
            img.rotated_crop(r, v.turn_deg.to_radians())?
        } else if v.tilt != [0.0, 0.0] {
            img.quad_crop(tilted(r, v.tilt), r.w, r.h)?
        } else {
            img.crop(r)?
        };
        let crop = if v.gain != 1.0 { crop.with_gain(v.gain) } else { crop };
        out.push(MadeSample {
            rect: r,
            variation: v,
            features: extract(&crop, features)?,
        });
    }
    Ok(out)
}

/// Whether `found` lies elsewhere than `taught`: they share less than [`ELSEWHERE_OVERLAP`] of
/// either's area.
pub fn elsewhere(found: Rect, taught: Rect) -> bool {
    containment(&found, &taught) < ELSEWHERE_OVERLAP
}

/// What one taught box gives: the made samples (one session) and the counter-examples found
/// elsewhere in its image (a counter-example session, when there are any).
#[derive(Debug, Clone)]
pub struct TaughtBox {
    pub label: String,
    pub rect: Rect,
    pub made: Vec<MadeSample>,
    pub counter: Vec<CounterExample>,
}

impl TaughtBox {
    /// The session's vectors.
    pub fn vectors(&self) -> Vec<FeatureVector> {
        self.made.iter().map(|m| m.features.clone()).collect()
    }

    /// The counter-examples' vectors.
    pub fn counter_vectors(&self) -> Vec<FeatureVector> {
        self.counter.iter().map(|c| c.features.clone()).collect()
    }

    /// The entity's cognizer (with the taught size) and, when there are counter-examples, the
    /// cognizer of its counter-examples, as a knowledge base holding these two sessions gives them.
    pub fn cognizers(
        &self,
        features: &FeatureConfig,
        cognition: &CognitionConfig,
    ) -> Result<(Cognizer, Option<Cognizer>)> {
        let mut positive = Cognizer::new(&self.label, *features);
        positive.learn_session(&self.vectors(), cognition)?;
        for m in &self.made {
            positive.add_extent(m.rect.extent());
        }
        let negative = if self.counter.is_empty() {
            None
        } else {
            let mut n = Cognizer::new(&self.label, *features);
            n.learn_session(&self.counter_vectors(), cognition)?;
            Some(n)
        };
        Ok((positive, negative))
    }

    /// The entity's cognizer, its fields shrunk against the counter-examples
    /// ([`resolve_conflicts`](crate::cognition::resolve_conflicts)): ready to recognise, as a knowledge base
    /// holding these two sessions gives it.
    pub fn resolved(&self, features: &FeatureConfig, cognition: &CognitionConfig) -> Result<Vec<Cognizer>> {
        let (positive, negative) = self.cognizers(features, cognition)?;
        let mut cognizers = vec![positive];
        crate::cognition::resolve_conflicts(&mut cognizers, &negative.into_iter().collect::<Vec<_>>(), cognition);
        Ok(cognizers)
    }
}

/// Teaches `label` from one box of one image under the pipeline configuration `config`: the
/// samples made from the box, then the counter-examples a scan with them finds elsewhere.
pub fn teach(img: &ColorImage, rect: Rect, label: &str, config: &PipelineConfig) -> Result<TaughtBox> {
    let made = samples_from_box(img, rect, &config.features)?;
    let mut taught = TaughtBox {
        label: label.to_string(),
        rect,
        made,
        counter: Vec::new(),
    };
    taught.counter = counter_examples(
        img,
        &taught,
        &config.features,
        &config.cognition,
        &config.sampling,
        &config.recognition,
    )?;
    Ok(taught)
}

/// Counter-examples from the teaching image: what a scan with the new session's nodes finds
/// elsewhere than the taught box, less possible than [`INSTANCE_P`] (the most possible first, at
/// most [`MAX_COUNTER_EXAMPLES`]).
fn counter_examples(
    img: &ColorImage,
    taught: &TaughtBox,
    features: &FeatureConfig,
    cognition: &CognitionConfig,
    sampling: &SamplingConfig,
    recognition: &RecognitionConfig,
) -> Result<Vec<CounterExample>> {
    let rect = taught.rect;
    let (cognizer, _) = taught.cognizers(features, cognition)?;
    // A scan as configured; the top-down samples (the paper's) scan the windows.
    let mode = match sampling.mode {
        SamplingMode::TopDown => SamplingMode::Scan,
        m => m,
    };
    let sampling = SamplingConfig { mode, ..*sampling };
    let found = detect_scan(img, std::slice::from_ref(&cognizer), &sampling, recognition, &[], None)?;
    found
        .into_iter()
        .filter(|d| elsewhere(d.rect, rect) && d.possibility.0 < INSTANCE_P)
        .take(MAX_COUNTER_EXAMPLES)
        .map(|d| counter_example(img, &d, features))
        .collect()
}

/// A found box as a counter-example: its pixels turned upright as the detection says, and their
/// features.
pub fn counter_example(img: &ColorImage, found: &Detection, features: &FeatureConfig) -> Result<CounterExample> {
    let upright = img.crop(found.rect)?.turned(found.turn);
    Ok(CounterExample {
        rect: found.rect,
        turn: found.turn,
        features: extract(&upright, features)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variations_start_with_the_box_and_stay_inside() {
        let img = ColorImage::from_grey(64, 48, (0..64 * 48).map(|i| (i % 251) as f32).collect()).unwrap();
        let rect = Rect::new(1, 1, 30, 20);
        let made = samples_from_box(&img, rect, &crate::pipeline::Preset::Default.features()).unwrap();
        assert_eq!(made[0].rect, rect);
        assert!(made[0].variation.is_original());
        // The shift to the left and the 1.1 scale leave the image at x = 1; the others stay.
        assert!(made.len() >= 8 && made.len() < variations(rect).len(), "{}", made.len());
        assert!(made.iter().all(|m| m.rect.fits(64, 48)));
        assert_eq!(made[1].variation.to_string(), "shifted +2,+0");
    }

    #[test]
    fn boxes_outside_or_too_small_are_refused_by_name() {
        let img = ColorImage::filled(40, 30, [9.0; 3]);
        let err = check_box(&img, Rect::new(35, 0, 10, 10)).unwrap_err().to_string();
        assert!(err.contains("35"), "{err}");
        let err = check_box(&img, Rect::new(0, 0, 7, 20)).unwrap_err().to_string();
        assert!(err.contains("smaller than 8"), "{err}");
    }

    /// A textured patch: hash noise, so that it repeats nowhere else by chance.
    fn patch(img: &mut ColorImage, x0: usize, y0: usize, w: usize, h: usize, seed: u32) {
        for c in 0..3 {
            for y in y0..y0 + h {
                for x in x0..x0 + w {
                    let v = ((x - x0) as u32 * 7 + (y - y0) as u32 * 13 + seed).wrapping_mul(2654435761) >> 24;
                    let width = img.width();
                    img.plane_mut(c)[y * width + x] = if v > 127 { 230.0 } else { 20.0 };
                }
            }
        }
    }

    #[test]
    fn a_second_instance_is_no_counter_example() {
        let mut img = ColorImage::filled(160, 80, [120.0; 3]);
        patch(&mut img, 10, 20, 32, 32, 1);
        patch(&mut img, 100, 30, 32, 32, 1);
        let config = crate::pipeline::Preset::Default.config();
        let taught = teach(&img, Rect::new(10, 20, 32, 32), "patch", &config).unwrap();
        assert!(taught.made.len() >= 10);
        assert!(
            taught
                .counter
                .iter()
                .all(|c| c.rect.iou(&Rect::new(100, 30, 32, 32)) < 0.3),
            "{:?}",
            taught.counter.iter().map(|c| c.rect).collect::<Vec<_>>()
        );
        // And it is found there.
        let (positive, _) = taught.cognizers(&config.features, &config.cognition).unwrap();
        let found = detect_scan(&img, &[positive], &config.sampling, &config.recognition, &[], None).unwrap();
        assert!(
            found.iter().any(|d| d.rect.iou(&Rect::new(100, 30, 32, 32)) >= 0.5),
            "{found:?}"
        );
    }

    #[test]
    fn elsewhere_means_little_shared_area() {
        let taught = Rect::new(10, 10, 20, 20);
        assert!(!elsewhere(Rect::new(12, 12, 20, 20), taught));
        assert!(elsewhere(Rect::new(40, 10, 20, 20), taught));
        // A big box holding the taught one shares all of the taught box's area.
        assert!(!elsewhere(Rect::new(0, 0, 60, 60), taught));
    }
}
