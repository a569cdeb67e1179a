//! Non-maximum suppression per label (note 8): of overlapping boxes of one label the most
//! possible is kept. One [`Suppression`] serves a scene's detection and a stream's boxes of
//! several searches.

use super::{Detection, RecognitionConfig};
use crate::image::QuarterTurn;
use crate::Rect;

/// Of two detections of one label overlapping by more than this IoU, the weaker is dropped.
pub const DEFAULT_NMS_IOU: f64 = 0.5;

/// Per label, greedy non-maximum suppression by IoU (note 8).
pub fn suppress_overlaps(dets: Vec<Detection>, iou: f64) -> Vec<Detection> {
    suppress(dets, iou, f64::INFINITY)
}

/// Of two boxes this much inside one another (their intersection over the smaller one's area), a
/// scan keeps the more possible: a scan sees parts of an entity, and a repetitive one (a
/// checkerboard) shifted by a period, as the entity again.
pub const DEFAULT_CONTAINMENT: f64 = 0.4;

/// Of two boxes of one label sharing this much of the smaller one's area, a scan reports only the
/// more possible one: entities of one kind seldom overlap that much in an image, and a second box
/// there is a part of the first, or a repetitive pattern shifted by a period. Lower than
/// [`DEFAULT_CONTAINMENT`], which says when a box is a part of another: a board taught from a box
/// drawn by hand was also found as a second, weaker box beside the first, sharing about a third
/// of its area (docs/EVALUATION.md).
pub const DEFAULT_SUPPRESS_CONTAINMENT: f64 = 0.3;

/// The share of the smaller box's area that two boxes share.
pub fn containment(a: &Rect, b: &Rect) -> f64 {
    let (w, h) = (
        a.right().min(b.right()).saturating_sub(a.x.max(b.x)),
        a.bottom().min(b.bottom()).saturating_sub(a.y.max(b.y)),
    );
    (w * h) as f64 / a.area().min(b.area()).max(1) as f64
}

/// Of two overlapping boxes, one turned a quarter wins over an upright one only when it is more
/// possible by this much. An entity is met mostly as it was taught, and a pattern that looks alike
/// turned (a chessboard's orientation histograms) is otherwise found lying on its side, in a box
/// of the wrong aspect. A half turn keeps the box's aspect and is not held back: a board found
/// half turned is at times the better-placed box.
pub const TURN_MARGIN: f64 = 0.05;

/// A detection's possibility as it ranks against overlapping ones: less [`TURN_MARGIN`] when
/// turned a quarter.
pub fn ranking_possibility(possibility: f64, turn: QuarterTurn) -> f64 {
    if turn.transposes() {
        possibility - TURN_MARGIN
    } else {
        possibility
    }
}

/// Per label, greedy non-maximum suppression: a box is dropped when a better one of its label
/// (more possible, [`ranking_possibility`]) overlaps it by more than `iou`, or holds more than
/// `contained` of the smaller's area.
pub fn suppress(mut dets: Vec<Detection>, iou: f64, contained: f64) -> Vec<Detection> {
    dets.sort_by(|a, b| {
        ranking_possibility(b.possibility.0, b.turn)
            .total_cmp(&ranking_possibility(a.possibility.0, a.turn))
            .then(a.sample.map(|s| s.k).cmp(&b.sample.map(|s| s.k)))
    });
    let mut kept: Vec<Detection> = Vec::new();
    for d in dets {
        let overlaps = kept
            .iter()
            .any(|k| k.label == d.label && (k.rect.iou(&d.rect) > iou || containment(&k.rect, &d.rect) > contained));
        if !overlaps {
            kept.push(d);
        }
    }
    kept.sort_by(|a, b| b.possibility.0.total_cmp(&a.possibility.0));
    kept
}

/// How overlapping boxes of one label are suppressed: by IoU, and by the share of the smaller
/// box that the two share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Suppression {
    /// A box overlapping a better one of its label by more than this IoU is dropped.
    pub iou: f64,
    /// A box sharing more than this of the smaller one's area with a better one is dropped.
    pub containment: f64,
}

impl Default for Suppression {
    fn default() -> Self {
        Self {
            iou: DEFAULT_NMS_IOU,
            containment: DEFAULT_SUPPRESS_CONTAINMENT,
        }
    }
}

impl Suppression {
    /// A scan's suppression: `config`'s IoU and [`DEFAULT_SUPPRESS_CONTAINMENT`] (the boxes of
    /// several scans of one frame, as a stream merges them, too).
    pub fn scan(config: &RecognitionConfig) -> Self {
        Self {
            iou: config.nms_iou,
            containment: DEFAULT_SUPPRESS_CONTAINMENT,
        }
    }

    /// The suppressed boxes, most possible first ([`suppress`]).
    pub fn apply(&self, dets: Vec<Detection>) -> Vec<Detection> {
        suppress(dets, self.iou, self.containment)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recognition::Possibility;
    use crate::sampling::Sample;

    #[test]
    fn overlaps_of_one_label_are_suppressed() {
        use crate::sampling::{Cell, Grid};
        use crate::Rect;
        let mk = |label: &str, p: f64, rect: Rect| Detection {
            label: label.into(),
            possibility: Possibility(p),
            rect,
            sample: Some(Sample {
                k: 1,
                grid: Grid { dv: 1, dh: 1 },
                cell: Cell { row: 0, col: 0 },
                rect,
            }),
            turn: QuarterTurn::None,
        };
        let dets = vec![
            mk("a", 0.7, Rect::new(0, 0, 10, 10)),
            mk("a", 0.9, Rect::new(1, 0, 10, 10)),
            mk("b", 0.6, Rect::new(0, 0, 10, 10)),
            mk("a", 0.8, Rect::new(50, 50, 10, 10)),
        ];
        let kept = suppress_overlaps(dets, 0.5);
        let ps: Vec<f64> = kept.iter().map(|d| d.possibility.0).collect();
        assert_eq!(ps, vec![0.9, 0.8, 0.6]);
    }

    #[test]
    fn a_box_turned_a_quarter_beats_an_upright_one_only_by_the_margin() {
        use crate::Rect;
        let mk = |p: f64, rect: Rect, turn: QuarterTurn| Detection {
            label: "board".into(),
            possibility: Possibility(p),
            rect,
            sample: None,
            turn,
        };
        let upright = mk(0.90, Rect::new(10, 10, 52, 69), QuarterTurn::None);
        let winner = |turned: Detection| suppress(vec![upright.clone(), turned], 0.3, DEFAULT_CONTAINMENT)[0].turn;
        // The same board lying on its side: a 67 x 52 box about the same centre.
        let side = Rect::new(3, 18, 67, 52);
        assert_eq!(winner(mk(0.93, side, QuarterTurn::Clockwise)), QuarterTurn::None);
        assert_eq!(
            winner(mk(0.96, side, QuarterTurn::Anticlockwise)),
            QuarterTurn::Anticlockwise
        );
        // A half turn keeps the aspect, and the more possible box.
        assert_eq!(
            winner(mk(0.91, Rect::new(12, 10, 52, 69), QuarterTurn::Half)),
            QuarterTurn::Half
        );
        // Either way, the kept boxes come most possible first.
        let kept = suppress(
            vec![
                mk(0.93, side, QuarterTurn::Clockwise),
                upright.clone(),
                mk(0.95, Rect::new(200, 0, 67, 52), QuarterTurn::Clockwise),
            ],
            0.3,
            DEFAULT_CONTAINMENT,
        );
        let ps: Vec<f64> = kept.iter().map(|d| d.possibility.0).collect();
        assert_eq!(ps, vec![0.95, 0.90]);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Per label, no two kept boxes overlap beyond the thresholds; every dropped box overlaps
        /// a kept one of its label at least as possible; boxes of other labels never suppress
        /// one another; the kept come most possible first.
        #[test]
        fn suppression_keeps_one_box_per_overlap_and_label(
            boxes in proptest::collection::vec((0usize..2, 0usize..60, 0usize..60, 8usize..40, 8usize..40, 0.5f64..1.0), 0..30),
        ) {
            let dets: Vec<Detection> = boxes
                .iter()
                .map(|&(l, x, y, w, h, p)| Detection {
                    label: format!("l{l}"),
                    possibility: Possibility(p),
                    rect: Rect::new(x, y, w, h),
                    sample: None,
                    turn: QuarterTurn::None,
                })
                .collect();
            let s = Suppression::default();
            let kept = s.apply(dets.clone());
            let clash = |a: &Detection, b: &Detection| {
                a.label == b.label && (a.rect.iou(&b.rect) > s.iou || containment(&a.rect, &b.rect) > s.containment)
            };
            for (i, a) in kept.iter().enumerate() {
                for b in &kept[i + 1..] {
                    proptest::prop_assert!(!clash(a, b), "{a:?} and {b:?} both kept");
                }
            }
            proptest::prop_assert!(kept.windows(2).all(|w| w[0].possibility.0 >= w[1].possibility.0));
            for d in &dets {
                if !kept.contains(d) {
                    proptest::prop_assert!(kept.iter().any(|k| clash(k, d) && k.possibility.0 >= d.possibility.0));
                }
            }
            for label in ["l0", "l1"] {
                let alone: Vec<Detection> = dets.iter().filter(|d| d.label == label).cloned().collect();
                let mine: Vec<Detection> = kept.iter().filter(|d| d.label == label).cloned().collect();
                proptest::prop_assert_eq!(s.apply(alone), mine);
            }
        }
    }
}
