//! A monocular track's own appearance in the runner: following it, placing the box a track
//! adopts on the label's taught samples ([`place`]), and re-anchoring a followed track on a
//! confident detection ([`cogstereo::tracking::appearance`]).

use super::{Found, Runner, TrackedDetection, WindowMatcher, FOLLOWED_OVERLAP};
use crate::learn::{DEFAULT_ASPECT_TOLERANCE, DEFAULT_CONFIDENT};
use cogstereo::matching::rig::RigMatch;
use cogstereo::matching::zncc::GreyIntegral;
use cogstereo::recognition::scan::{place, PlaceConfig, Placed};
use cogstereo::sampling::SamplingMode;
use cogstereo::tracking::{grown, Appearance, Followed, TrackId};
use cogstereo::{ColorImage, Rect, Result};
use rayon::prelude::*;

/// A detection re-anchors a track only where the track's template correlates with its placed
/// box at most this much less than with the template's own best box.
pub const REANCHOR_TOLERANCE: f64 = 0.05;

impl Runner<'_> {
    /// Where each live track's appearance finds it in `frame`, with the track's label and id.
    pub(super) fn follow(&self, frame: &GreyIntegral, size: (usize, usize)) -> Vec<(String, Followed, TrackId)> {
        let Some(config) = self.config.appearance else {
            return Vec::new();
        };
        self.tracker
            .tracks()
            .par_iter()
            .filter_map(|t| {
                let a = self.appearances.get(&t.id)?;
                let region = grown(t.rect, config.margin, size.0, size.1)?;
                a.follow(frame, size, region, t.rect, &config)
                    .map(|f| (t.label.clone(), f, t.id))
            })
            .collect()
    }

    /// The rounds of [`place`] on a box a track adopts; `None` where boxes are not placed: without
    /// appearances, with 0 rounds, or under the paper's top-down samples (the paper reports a
    /// sample's box as its grid has it).
    fn place_rounds(&self) -> Option<usize> {
        let rounds = self.config.appearance.map(|a| a.place_rounds).filter(|&r| r > 0)?;
        (self.config.pipeline.sampling.mode != SamplingMode::TopDown).then_some(rounds)
    }

    /// Where a track's template and a detection of its label found the entity at once (the boxes
    /// overlap by [`FOLLOWED_OVERLAP`]), the most possible such detection, placed on the taught
    /// samples ([`place`]), stands for the entity instead of the template's box (the template
    /// blends it in as it does any detection): a template's box keeps its first size and drifts
    /// with every box it is given, the taught samples do not. Only a placed box that is
    /// recognised confidently ([`DEFAULT_CONFIDENT`]), keeps the track's aspect
    /// ([`DEFAULT_ASPECT_TOLERANCE`]) and that the template sees about as well as its own box
    /// ([`REANCHOR_TOLERANCE`]) does; otherwise the template's box stays.
    pub(super) fn reanchor<M: WindowMatcher>(
        &self,
        left: &ColorImage,
        frame: &GreyIntegral,
        followed: &mut Vec<(String, Followed, TrackId)>,
        found: &mut [Found],
        matches: &mut [Option<RigMatch>],
        matcher: Option<&M>,
    ) -> Result<()> {
        let Some(rounds) = self
            .place_rounds()
            .filter(|_| self.config.appearance.is_some_and(|a| a.reanchor))
        else {
            return Ok(());
        };
        let mut kept = Vec::with_capacity(followed.len());
        let size = (left.width(), left.height());
        for (label, fw, id) in followed.drain(..) {
            let best = found
                .iter_mut()
                .zip(matches.iter_mut())
                .filter(|(f, _)| {
                    !f.anchors && f.detection.label == label && fw.rect.iou(&f.detection.rect) >= FOLLOWED_OVERLAP
                })
                .max_by(|a, b| a.0.detection.possibility.0.total_cmp(&b.0.detection.possibility.0));
            let placed = match &best {
                Some((f, _)) => place(
                    left,
                    f.detection.rect,
                    f.detection.turn,
                    self.own(&label),
                    &self.config.pipeline.recognition,
                    &PlaceConfig { rounds },
                )?,
                None => None,
            };
            // The placed box must keep the track's aspect (an entity's aspect does not change
            // with its distance; a box that lost half the entity has changed it), and the
            // template must see the entity there about as well as in its own box.
            let aspect = |r: Rect| r.w as f64 / r.h.max(1) as f64;
            let agrees = |p: &Placed| {
                let r = aspect(p.rect) / aspect(fw.rect);
                p.possibility.0 >= DEFAULT_CONFIDENT
                    && r.max(1.0 / r) <= DEFAULT_ASPECT_TOLERANCE
                    && self
                        .appearances
                        .get(&id)
                        .and_then(|a| a.score(frame, size, p.rect))
                        .is_some_and(|s| s >= fw.score - REANCHOR_TOLERANCE)
            };
            match (best, placed.filter(agrees)) {
                (Some((f, m)), Some(p)) => {
                    f.detection.rect = p.rect;
                    f.detection.possibility = p.possibility;
                    f.anchors = true;
                    if let Some(matcher) = matcher {
                        *m = Self::locate(matcher, f);
                    }
                }
                _ => kept.push((label, fw, id)),
            }
        }
        *followed = kept;
        Ok(())
    }

    /// Places the box of each detection whose track has no appearance yet where it best matches
    /// its label's taught samples ([`place`]), before the track adopts it as its template: a
    /// detection's box is only as exact as the scan's steps, and a template keeps whatever offset
    /// it starts with. The placed box is matched again.
    pub(super) fn place_new<M: WindowMatcher>(
        &mut self,
        left: &ColorImage,
        found: &mut [Found],
        matches: &mut [Option<RigMatch>],
        ids: &[TrackId],
        matcher: Option<&M>,
    ) -> Result<()> {
        let Some(rounds) = self.place_rounds() else {
            return Ok(());
        };
        for ((f, m), id) in found.iter_mut().zip(matches.iter_mut()).zip(ids) {
            if f.anchors || self.appearances.contains_key(id) {
                continue;
            }
            let d = &f.detection;
            let placed = place(
                left,
                d.rect,
                d.turn,
                self.own(&d.label),
                &self.config.pipeline.recognition,
                &PlaceConfig { rounds },
            )?;
            let Some(p) = placed.filter(|p| p.rect != d.rect) else {
                continue;
            };
            f.detection.rect = p.rect;
            f.detection.possibility = p.possibility;
            self.tracker.place(*id, p.rect);
            if let Some(matcher) = matcher {
                *m = Self::locate(matcher, f);
            }
        }
        Ok(())
    }

    /// Blends each detection's box into its track's appearance (a new track's is made from
    /// it), and forgets the appearances of ended tracks.
    pub(super) fn adapt(&mut self, frame: &GreyIntegral, size: (usize, usize), detections: &[TrackedDetection]) {
        let Some(config) = self.config.appearance else {
            return;
        };
        for d in detections {
            match self.appearances.get_mut(&d.track) {
                Some(a) => a.adapt(frame.grey(), size.0, size.1, d.rect, config.rate),
                None => {
                    if let Ok(a) = Appearance::of_grey(frame.grey(), size.0, size.1, d.rect) {
                        self.appearances.insert(d.track, a);
                    }
                }
            }
        }
        let live: Vec<TrackId> = self.tracker.tracks().iter().map(|t| t.id).collect();
        self.appearances.retain(|id, _| live.contains(id));
    }
}

#[cfg(test)]
mod tests {
    use crate::runner::{Runner, StreamConfig};
    use cogstereo::tracking::AppearanceConfig;

    #[test]
    fn boxes_are_placed_on_a_scan_s_monocular_tracks_only() {
        use cogstereo::pipeline::Preset;
        let rounds = |pipeline, appearance| {
            Runner::owned(
                Vec::new(),
                None,
                StreamConfig {
                    pipeline,
                    appearance,
                    ..StreamConfig::default()
                },
            )
            .place_rounds()
        };
        let follow = Some(AppearanceConfig::default());
        assert_eq!(
            rounds(Preset::Default.config(), follow),
            Some(cogstereo::recognition::scan::DEFAULT_PLACE_ROUNDS)
        );
        // The paper's top-down samples keep their boxes; a stereo stream follows no appearance.
        assert_eq!(rounds(Preset::Paper.config(), follow), None);
        assert_eq!(rounds(Preset::Default.config(), None), None);
        let unplaced = Some(AppearanceConfig {
            place_rounds: 0,
            ..AppearanceConfig::default()
        });
        assert_eq!(rounds(Preset::Default.config(), unplaced), None);
    }
}
