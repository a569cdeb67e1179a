//! Tracking entities from frame to frame: each detection of a stream is given a track
//! id that stays with the entity while it is seen, and the last box and disparity of every live
//! track narrow the next frame's search.
//!
//! **Association.** Per label, every live track and every new detection whose centres lie
//! within [`TrackerConfig::max_shift`] of the track's box size are a candidate pair, costing
//! `(1 - IoU) + shift`, with `shift` the centre's move over the track box's diagonal. The pairs
//! are taken greedily, cheapest first, each track and detection once: two entities of one label
//! keep their ids as long as each stays nearer its own last box than the other's (the greedy
//! choice is the optimal one then). A detection left over starts a new track.
//!
//! **Patience.** A track not seen in a frame is *missed*; after more than
//! [`TrackerConfig::patience`] missed frames in a row it ends. An entity hidden for fewer frames
//! (an occluder passing) comes back to its own track, since the track keeps its last box.

pub mod appearance;

pub use appearance::{Appearance, AppearanceConfig, Followed};

use crate::Rect;
use serde::{Deserialize, Serialize};

/// Frames in a row a track may go unseen before it ends: half a second at 20 Hz. An entity
/// hidden longer (a boat passing in front) comes back as a new track unless `--patience` is
/// raised.
pub const DEFAULT_PATIENCE: usize = 10;
/// A detection is a track's when its centre moved at most this many track-box diagonals.
pub const DEFAULT_MAX_SHIFT: f64 = 1.0;
/// The narrowed search region: the last box grown by this share of its size on every side.
pub const DEFAULT_SEARCH_MARGIN: f64 = 1.0;
/// The narrowed disparity range reaches this many pixels either side of the last disparity,
/// plus [`DEFAULT_DISPARITY_MARGIN_SHARE`] of it. A match outside it, or at its edge, or not
/// accepted, is matched over the full range again: a range that stops short of the true
/// disparity can give a confident wrong match inside it (voting on a texture that repeats), so
/// a narrowed match counts only where it lies in the window around the last one.
pub const DEFAULT_DISPARITY_MARGIN_PX: f64 = 8.0;
/// The share of the last disparity added to the narrowed range (see above).
pub const DEFAULT_DISPARITY_MARGIN_SHARE: f64 = 0.5;

/// The tracker's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackerConfig {
    /// Missed frames in a row after which a track ends.
    pub patience: usize,
    /// Largest move of a box centre between two sightings, in track-box diagonals.
    pub max_shift: f64,
    /// The search region around a track's last box, as a share of its size on each side.
    pub search_margin: f64,
    /// The narrowed disparity range: last disparity plus or minus this many pixels...
    pub disparity_margin_px: f64,
    /// ...plus this share of the last disparity.
    pub disparity_margin_share: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            patience: DEFAULT_PATIENCE,
            max_shift: DEFAULT_MAX_SHIFT,
            search_margin: DEFAULT_SEARCH_MARGIN,
            disparity_margin_px: DEFAULT_DISPARITY_MARGIN_PX,
            disparity_margin_share: DEFAULT_DISPARITY_MARGIN_SHARE,
        }
    }
}

/// A track's id, unique in a stream, counted from 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct TrackId(pub u64);

/// What the tracker is told of one detection of a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub label: String,
    pub rect: Rect,
    /// The matched disparity, when the match was accepted.
    pub disparity: Option<f64>,
}

/// A live track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    pub id: TrackId,
    pub label: String,
    /// The last box seen.
    pub rect: Rect,
    /// The last accepted disparity seen.
    pub disparity: Option<f64>,
    /// Frames it was seen in.
    pub hits: usize,
    /// Frames in a row it was not seen in, up to now.
    pub missed: usize,
}

/// Disparities around a track's last one, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisparityWindow {
    pub min: f64,
    pub max: f64,
}

impl DisparityWindow {
    /// The window of `margin_px + share * |d|` either side of `d` (not below 0).
    pub fn around(d: f64, margin_px: f64, share: f64) -> Self {
        let half = margin_px + share * d.abs();
        Self {
            min: (d - half).max(0.0),
            max: d + half,
        }
    }

    /// The largest whole disparity to scan.
    pub fn max_px(&self) -> usize {
        self.max.max(0.0).ceil() as usize
    }

    /// Whether `d` lies inside, short of the far end by a pixel or more (a best match at the
    /// end of a range may lie beyond it).
    pub fn holds(&self, d: f64) -> bool {
        d >= self.min && d <= self.max - 1.0
    }
}

/// Where a track says to look in the next frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchRegion {
    pub track: TrackId,
    pub label: String,
    /// The last box grown by the search margin, inside the image.
    pub rect: Rect,
    /// The last box itself.
    pub last: Rect,
    /// The disparities to expect, when the track has an accepted one.
    pub disparity: Option<DisparityWindow>,
}

/// The tracks of one stream.
#[derive(Debug, Clone, Default)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    started: u64,
}

/// A candidate pairing of track `t` with observation `o`.
struct Pair {
    t: usize,
    o: usize,
    cost: f64,
}

impl Tracker {
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            tracks: Vec::new(),
            started: 0,
        }
    }

    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The live tracks.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// How many tracks the stream has started.
    pub fn started(&self) -> u64 {
        self.started
    }

    /// The cost of giving `rect` to `track` (see the module docs), or `None` beyond the gate.
    fn cost(&self, track: &Track, rect: &Rect) -> Option<f64> {
        let ((tx, ty), (ox, oy)) = (track.rect.centre(), rect.centre());
        let diagonal = (track.rect.w as f64).hypot(track.rect.h as f64).max(1.0);
        let shift = (tx - ox).hypot(ty - oy) / diagonal;
        (shift <= self.config.max_shift).then(|| 1.0 - track.rect.iou(rect) + shift)
    }

    /// One frame's detections: the track id of each, in order. Tracks not seen count a miss, and
    /// end past the patience.
    pub fn update(&mut self, observations: &[Observation]) -> Vec<TrackId> {
        let mut pairs: Vec<Pair> = Vec::new();
        for (t, track) in self.tracks.iter().enumerate() {
            for (o, obs) in observations.iter().enumerate() {
                if obs.label == track.label {
                    if let Some(cost) = self.cost(track, &obs.rect) {
                        pairs.push(Pair { t, o, cost });
                    }
                }
            }
        }
        pairs.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        let mut of_obs: Vec<Option<usize>> = vec![None; observations.len()];
        let mut seen = vec![false; self.tracks.len()];
        for p in pairs {
            if !seen[p.t] && of_obs[p.o].is_none() {
                seen[p.t] = true;
                of_obs[p.o] = Some(p.t);
            }
        }
        for (t, track) in self.tracks.iter_mut().enumerate() {
            if !seen[t] {
                track.missed += 1;
            }
        }
        let mut ids = Vec::with_capacity(observations.len());
        for (obs, t) in observations.iter().zip(of_obs) {
            let t = match t {
                Some(t) => t,
                None => {
                    self.started += 1;
                    self.tracks.push(Track {
                        id: TrackId(self.started),
                        label: obs.label.clone(),
                        rect: obs.rect,
                        disparity: None,
                        hits: 0,
                        missed: 0,
                    });
                    self.tracks.len() - 1
                }
            };
            let track = &mut self.tracks[t];
            track.rect = obs.rect;
            track.disparity = obs.disparity.or(track.disparity);
            track.hits += 1;
            track.missed = 0;
            ids.push(track.id);
        }
        let patience = self.config.patience;
        self.tracks.retain(|t| t.missed <= patience);
        ids
    }

    /// Moves track `id`'s last box to `rect`: the same sighting, better placed (see
    /// [`crate::recognition::scan::place`]). An unknown id changes nothing.
    pub fn place(&mut self, id: TrackId, rect: Rect) {
        if let Some(t) = self.tracks.iter_mut().find(|t| t.id == id) {
            t.rect = rect;
        }
    }

    /// Ends the tracks whose label `keep` refuses (a label the knowledge base no longer has); the
    /// others go on, with their ids.
    pub fn retain_labels(&mut self, keep: impl Fn(&str) -> bool) {
        self.tracks.retain(|t| keep(&t.label));
    }

    /// Where to look for each live track in the next `width` x `height` frame.
    pub fn search_regions(&self, width: usize, height: usize) -> Vec<SearchRegion> {
        self.tracks
            .iter()
            .filter_map(|t| {
                Some(SearchRegion {
                    track: t.id,
                    label: t.label.clone(),
                    rect: grown(t.rect, self.config.search_margin, width, height)?,
                    last: t.rect,
                    disparity: t.disparity.map(|d| {
                        DisparityWindow::around(d, self.config.disparity_margin_px, self.config.disparity_margin_share)
                    }),
                })
            })
            .collect()
    }
}

/// `rect` grown by `margin` of its size on every side and cut to the image; `None` when nothing
/// of it is inside.
pub fn grown(rect: Rect, margin: f64, width: usize, height: usize) -> Option<Rect> {
    let (dx, dy) = (
        (rect.w as f64 * margin).round() as usize,
        (rect.h as f64 * margin).round() as usize,
    );
    let (x0, y0) = (rect.x.saturating_sub(dx), rect.y.saturating_sub(dy));
    let (x1, y1) = ((rect.right() + dx).min(width), (rect.bottom() + dy).min(height));
    (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::sequence::{Sequence, SequenceConfig, TrackId as TruthId, Visibility};
    use std::collections::HashMap;

    fn obs(label: &str, rect: Rect) -> Observation {
        Observation {
            label: label.into(),
            rect,
            disparity: None,
        }
    }

    #[test]
    fn a_track_keeps_its_id_and_ends_after_its_patience() {
        let mut t = Tracker::new(TrackerConfig {
            patience: 2,
            ..TrackerConfig::default()
        });
        let a = t.update(&[obs("buoy", Rect::new(10, 10, 20, 20))])[0];
        assert_eq!(t.update(&[obs("buoy", Rect::new(14, 11, 20, 20))]), vec![a]);
        // Unseen twice: still live; a third time: ended, and a new sighting is a new track.
        t.update(&[]);
        t.update(&[]);
        assert_eq!(t.tracks().len(), 1);
        assert_eq!(t.update(&[obs("buoy", Rect::new(15, 11, 20, 20))]), vec![a]);
        for _ in 0..3 {
            t.update(&[]);
        }
        assert!(t.tracks().is_empty());
        assert_ne!(t.update(&[obs("buoy", Rect::new(15, 11, 20, 20))])[0], a);
        assert_eq!(t.started(), 2);
    }

    #[test]
    fn labels_and_far_boxes_start_their_own_tracks() {
        let mut t = Tracker::default();
        let first = t.update(&[obs("a", Rect::new(0, 0, 10, 10))]);
        let next = t.update(&[obs("b", Rect::new(0, 0, 10, 10)), obs("a", Rect::new(200, 0, 10, 10))]);
        assert!(!next.contains(&first[0]), "{first:?} {next:?}");
    }

    #[test]
    fn the_search_region_and_range_follow_the_last_sighting() {
        let mut t = Tracker::default();
        t.update(&[Observation {
            disparity: Some(20.0),
            ..obs("a", Rect::new(5, 50, 20, 10))
        }]);
        let r = &t.search_regions(100, 100)[0];
        assert_eq!(r.rect, Rect::new(0, 40, 45, 30));
        let w = r.disparity.unwrap();
        assert_eq!((w.min, w.max, w.max_px()), (2.0, 38.0, 38));
        assert!(w.holds(20.0) && w.holds(2.0) && !w.holds(1.0) && !w.holds(37.5));
        // A sighting without an accepted match keeps the last disparity.
        t.update(&[obs("a", Rect::new(6, 50, 20, 10))]);
        assert_eq!(t.search_regions(100, 100)[0].disparity, Some(w));
    }

    /// The truth boxes of a synthetic sequence as detections, hidden ones left out, in a
    /// shuffled order per frame: track id of each truth id per frame.
    fn track_truth(config: SequenceConfig, tracker: TrackerConfig) -> (Sequence, Vec<HashMap<TruthId, TrackId>>) {
        let seq = Sequence::new(config).unwrap();
        let mut t = Tracker::new(tracker);
        let mut out = Vec::new();
        for i in 0..seq.len() {
            let mut seen: Vec<(TruthId, Observation)> = seq
                .truth(i)
                .unwrap()
                .into_iter()
                .filter(|x| x.visible >= 0.5 && x.visibility != Visibility::Hidden)
                .filter_map(|x| Some((x.id, obs(&x.label, x.rect_left?))))
                .collect();
            if i % 2 == 1 {
                seen.reverse();
            }
            let observations: Vec<Observation> = seen.iter().map(|(_, o)| o.clone()).collect();
            let ids = t.update(&observations);
            out.push(seen.iter().map(|(id, _)| *id).zip(ids).collect());
        }
        (seq, out)
    }

    #[test]
    fn two_entities_of_one_label_never_swap_ids() {
        let (seq, frames) = track_truth(SequenceConfig::harbour(), TrackerConfig::default());
        let truth = seq.truth(0).unwrap();
        let reds: Vec<TruthId> = truth
            .iter()
            .filter(|x| truth.iter().filter(|y| y.label == x.label).count() >= 2)
            .map(|x| x.id)
            .collect();
        assert!(reds.len() >= 2, "the harbour has two entities of one label: {reds:?}");
        // Each truth id is always given one track id, and no two truth ids share one.
        let mut owner: HashMap<TrackId, TruthId> = HashMap::new();
        let mut of: HashMap<TruthId, TrackId> = HashMap::new();
        for (i, f) in frames.iter().enumerate() {
            for (truth_id, track) in f {
                assert_eq!(
                    *owner.entry(*track).or_insert(*truth_id),
                    *truth_id,
                    "frame {i}: a swap"
                );
                if reds.contains(truth_id) {
                    assert_eq!(
                        *of.entry(*truth_id).or_insert(*track),
                        *track,
                        "frame {i}: {truth_id:?} changed track"
                    );
                }
            }
        }
    }

    #[test]
    fn an_entity_hidden_for_less_than_the_patience_keeps_its_id() {
        let config = SequenceConfig::harbour();
        let kind = config.cast[config.occluder.unwrap().target].kind;
        let (seq, frames) = track_truth(config.clone(), TrackerConfig::default());
        let target = seq.truth(0).unwrap().into_iter().find(|x| x.kind == kind).unwrap().id;
        let hidden = frames.iter().filter(|f| !f.contains_key(&target)).count();
        assert!(hidden > 0, "the occluder hides its target");
        let patience = hidden + 2;
        let (_, frames) = track_truth(
            config,
            TrackerConfig {
                patience,
                ..TrackerConfig::default()
            },
        );
        let ids: Vec<TrackId> = frames.iter().filter_map(|f| f.get(&target).copied()).collect();
        assert!(ids.windows(2).all(|w| w[0] == w[1]), "{ids:?}");
        // With less patience than the occlusion it comes back as a new track.
        let (_, frames) = track_truth(
            SequenceConfig::harbour(),
            TrackerConfig {
                patience: 1,
                ..TrackerConfig::default()
            },
        );
        let ids: Vec<TrackId> = frames.iter().filter_map(|f| f.get(&target).copied()).collect();
        assert!(ids.windows(2).any(|w| w[0] != w[1]), "{ids:?}");
    }
}
