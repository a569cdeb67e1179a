//! COCO-style average precision of one label, as pycocotools computes it (`COCOeval`): per
//! image, detections in decreasing score greedily take the unmatched truth box of highest IoU
//! above the threshold; precision is made monotone from the right and read at 101 recall points
//! 0, 0.01, ..., 1 (a point past the curve reads 0), AP is their mean.
//!
//! Ignored truth boxes (too small to count: COCO's area range) are neither found nor missed: a
//! detection matched to one counts neither as true nor as false, and so does an unmatched
//! detection that is itself too small. A detection prefers a counted truth box to an ignored one.

use cogstereo::Rect;
use serde::Serialize;

/// The IoU thresholds of COCO's AP: 0.50, 0.55, ..., 0.95.
pub const COCO_IOUS: [f64; 10] = [0.50, 0.55, 0.60, 0.65, 0.70, 0.75, 0.80, 0.85, 0.90, 0.95];
/// Recall points at which precision is read (0, 0.01, ..., 1).
pub const RECALL_POINTS: usize = 101;
/// COCO keeps at most this many detections per image, the most confident.
pub const MAX_DETECTIONS: usize = 100;

/// One truth box of the label in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub rect: Rect,
    /// Neither found nor missed (too small to count).
    pub ignored: bool,
}

/// One detection of the label in one image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scored {
    pub rect: Rect,
    pub score: f64,
    /// Too small to count when it matches nothing.
    pub ignored_if_unmatched: bool,
}

/// One image's truth and detections of the label.
#[derive(Debug, Clone, Default)]
pub struct ImageBoxes {
    pub truths: Vec<Truth>,
    pub detections: Vec<Scored>,
}

/// The detections of all images, each marked true or false at one IoU threshold, in decreasing
/// score; ignored ones left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Matched {
    /// Whether each counted detection found a counted truth box.
    pub hits: Vec<bool>,
    /// Truth boxes that count.
    pub truths: usize,
}

/// Matches one image's detections to its truth boxes at `iou` (pycocotools' `evaluateImg`).
/// Returns (score, hit) for every counted detection.
fn match_image(image: &ImageBoxes, iou: f64) -> Vec<(f64, bool)> {
    let mut dets: Vec<&Scored> = image.detections.iter().collect();
    dets.sort_by(|a, b| b.score.total_cmp(&a.score));
    dets.truncate(MAX_DETECTIONS);
    // Counted truth boxes first, so that a detection stops at an ignored one only once it holds
    // a counted match.
    let mut truths: Vec<&Truth> = image.truths.iter().collect();
    truths.sort_by_key(|t| t.ignored);
    let mut taken = vec![false; truths.len()];
    let mut out = Vec::with_capacity(dets.len());
    for d in dets {
        let mut best = iou.min(1.0 - 1e-10);
        let mut matched: Option<usize> = None;
        for (g, t) in truths.iter().enumerate() {
            if taken[g] {
                continue;
            }
            if matched.is_some_and(|m| !truths[m].ignored) && t.ignored {
                break;
            }
            let o = d.rect.iou(&t.rect);
            if o < best {
                continue;
            }
            best = o;
            matched = Some(g);
        }
        match matched {
            Some(g) => {
                taken[g] = true;
                if !truths[g].ignored {
                    out.push((d.score, true));
                }
            }
            None if d.ignored_if_unmatched => {}
            None => out.push((d.score, false)),
        }
    }
    out
}

/// Every image's detections matched at `iou`, merged in decreasing score.
pub fn match_all(images: &[ImageBoxes], iou: f64) -> Matched {
    let mut all: Vec<(f64, bool)> = images.iter().flat_map(|i| match_image(i, iou)).collect();
    // Stable, as pycocotools' mergesort: ties keep image order.
    all.sort_by(|a, b| b.0.total_cmp(&a.0));
    Matched {
        hits: all.into_iter().map(|(_, h)| h).collect(),
        truths: images.iter().flat_map(|i| &i.truths).filter(|t| !t.ignored).count(),
    }
}

impl Matched {
    /// (recall, precision) after each detection.
    fn curve(&self) -> Vec<(f64, f64)> {
        let (mut tp, mut fp) = (0usize, 0usize);
        self.hits
            .iter()
            .map(|&h| {
                if h {
                    tp += 1;
                } else {
                    fp += 1;
                }
                (tp as f64 / self.truths as f64, tp as f64 / (tp + fp) as f64)
            })
            .collect()
    }

    /// AP with 101-point interpolation; `None` without a counted truth box (undefined, as COCO's -1).
    pub fn average_precision(&self) -> Option<f64> {
        if self.truths == 0 {
            return None;
        }
        let curve = self.curve();
        let recall: Vec<f64> = curve.iter().map(|c| c.0).collect();
        let mut precision: Vec<f64> = curve.iter().map(|c| c.1).collect();
        for i in (1..precision.len()).rev() {
            precision[i - 1] = precision[i - 1].max(precision[i]);
        }
        let sum: f64 = (0..RECALL_POINTS)
            .map(|k| {
                let r = k as f64 / (RECALL_POINTS - 1) as f64;
                // numpy's searchsorted(side='left'): the first index with recall >= r.
                let i = recall.partition_point(|&x| x < r);
                precision.get(i).copied().unwrap_or(0.0)
            })
            .sum();
        Some(sum / RECALL_POINTS as f64)
    }

    /// The highest recall reached while the false detections number at most `false_boxes`; `None`
    /// without a counted truth box.
    pub fn recall_at_false(&self, false_boxes: usize) -> Option<f64> {
        if self.truths == 0 {
            return None;
        }
        let (mut tp, mut fp, mut best) = (0usize, 0usize, 0usize);
        for &h in &self.hits {
            if h {
                tp += 1;
            } else {
                fp += 1;
            }
            if fp <= false_boxes {
                best = tp;
            }
        }
        Some(best as f64 / self.truths as f64)
    }
}

/// AP at IoU 0.5 and the mean AP over [`COCO_IOUS`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LabelAp {
    pub ap50: Option<f64>,
    pub ap50_95: Option<f64>,
}

/// COCO's AP50 and AP50:95 of one label over `images`.
pub fn label_ap(images: &[ImageBoxes]) -> LabelAp {
    let aps: Vec<Option<f64>> = COCO_IOUS
        .iter()
        .map(|&t| match_all(images, t).average_precision())
        .collect();
    let ap50_95 = aps
        .iter()
        .copied()
        .collect::<Option<Vec<f64>>>()
        .map(|v| v.iter().sum::<f64>() / v.len() as f64);
    LabelAp { ap50: aps[0], ap50_95 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(x: usize, y: usize) -> Truth {
        Truth {
            rect: Rect::new(x, y, 20, 20),
            ignored: false,
        }
    }

    fn det(x: usize, y: usize, score: f64) -> Scored {
        Scored {
            rect: Rect::new(x, y, 20, 20),
            score,
            ignored_if_unmatched: false,
        }
    }

    #[test]
    fn a_perfect_detector_has_ap_one() {
        let images = vec![
            ImageBoxes {
                truths: vec![truth(0, 0), truth(50, 50)],
                detections: vec![det(0, 0, 0.9), det(50, 50, 0.8)],
            },
            ImageBoxes {
                truths: vec![truth(10, 10)],
                detections: vec![det(10, 10, 0.7)],
            },
        ];
        let ap = label_ap(&images);
        assert_eq!(ap.ap50, Some(1.0));
        assert_eq!(ap.ap50_95, Some(1.0));
        assert_eq!(match_all(&images, 0.5).recall_at_false(0), Some(1.0));
    }

    #[test]
    fn a_false_box_between_two_hits_gives_the_hand_computed_ap() {
        // Hit, false, hit: recall 0.5, 0.5, 1; precision 1, 1/2, 2/3, made monotone 1, 2/3, 2/3.
        // Recall points 0..=0.50 (51) read 1, the 50 above read 2/3.
        let images = vec![ImageBoxes {
            truths: vec![truth(0, 0), truth(50, 50)],
            detections: vec![det(0, 0, 0.9), det(100, 0, 0.8), det(50, 50, 0.7)],
        }];
        let m = match_all(&images, 0.5);
        assert_eq!(m.hits, [true, false, true]);
        let expected = (51.0 + 50.0 * 2.0 / 3.0) / 101.0;
        assert!((m.average_precision().unwrap() - expected).abs() < 1e-12);
        assert_eq!(m.recall_at_false(0), Some(0.5));
        assert_eq!(m.recall_at_false(1), Some(1.0));
    }

    #[test]
    fn half_the_truth_found_first_reads_one_to_recall_half() {
        // One of two found, no false box: 51 of 101 points read 1, the rest 0.
        let images = vec![ImageBoxes {
            truths: vec![truth(0, 0), truth(50, 50)],
            detections: vec![det(0, 0, 0.9)],
        }];
        assert!((match_all(&images, 0.5).average_precision().unwrap() - 51.0 / 101.0).abs() < 1e-12);
        // Nothing found, and nothing to find.
        let none = vec![ImageBoxes {
            truths: vec![truth(0, 0)],
            detections: vec![],
        }];
        assert_eq!(match_all(&none, 0.5).average_precision(), Some(0.0));
        assert_eq!(label_ap(&[ImageBoxes::default()]).ap50, None);
    }

    #[test]
    fn a_shifted_box_counts_at_low_iou_only() {
        // Shifted by 4 px of 20: IoU 16*20 / (2*400 - 320) = 2/3.
        let images = vec![ImageBoxes {
            truths: vec![truth(0, 0)],
            detections: vec![det(4, 0, 0.9)],
        }];
        let ap = label_ap(&images);
        assert_eq!(ap.ap50, Some(1.0));
        // Counted at 0.50, 0.55, 0.60, 0.65 (4 of 10 thresholds).
        assert!((ap.ap50_95.unwrap() - 0.4).abs() < 1e-12, "{ap:?}");
    }

    #[test]
    fn ignored_truth_is_neither_found_nor_missed() {
        let small = Truth {
            rect: Rect::new(200, 200, 10, 10),
            ignored: true,
        };
        let on_small = Scored {
            rect: Rect::new(200, 200, 10, 10),
            score: 0.95,
            ignored_if_unmatched: true,
        };
        let tiny_false = Scored {
            rect: Rect::new(300, 300, 9, 9),
            score: 0.99,
            ignored_if_unmatched: true,
        };
        let images = vec![ImageBoxes {
            truths: vec![truth(0, 0), small],
            detections: vec![on_small, tiny_false, det(0, 0, 0.5)],
        }];
        let m = match_all(&images, 0.5);
        assert_eq!(m.truths, 1);
        assert_eq!(m.hits, [true]);
        assert_eq!(m.average_precision(), Some(1.0));
        // A counted truth box is preferred to an ignored one it overlaps as much.
        let both = vec![ImageBoxes {
            truths: vec![
                Truth {
                    rect: Rect::new(0, 0, 20, 20),
                    ignored: true,
                },
                truth(0, 0),
            ],
            detections: vec![det(0, 0, 0.9)],
        }];
        assert_eq!(match_all(&both, 0.5).hits, [true]);
    }

    #[test]
    fn one_detection_takes_one_truth_box() {
        // Two detections on one truth box: the second is false.
        let images = vec![ImageBoxes {
            truths: vec![truth(0, 0)],
            detections: vec![det(0, 0, 0.9), det(1, 0, 0.8)],
        }];
        assert_eq!(match_all(&images, 0.5).hits, [true, false]);
        assert_eq!(match_all(&images, 0.5).average_precision(), Some(1.0));
    }
}
