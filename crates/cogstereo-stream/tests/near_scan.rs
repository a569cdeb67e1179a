//! A tracked entity's region scanned near its last size ([`StreamConfig::near_scan`], the
//! default) follows the drifting buoy as the scan at every taught size (0.5x-2x) does: the same
//! track, boxes on the truth, the same disparities.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::one_box;
use cogstereo::pipeline::Preset;
use cogstereo::synthetic::sequence::{Sequence, SequenceConfig};
use cogstereo_stream::{FrameReport, Runner, StreamConfig};

/// Frames run: a full scan on the first and the tenth, tracked regions between.
const FRAMES: usize = 14;
/// The near scan's box may overlap the truth this much less than the scan at every size.
const IOU_SLACK: f64 = 0.15;

#[test]
fn the_near_scan_gives_the_track_of_the_scan_at_every_size() {
    let seq = Sequence::new(SequenceConfig {
        supersampling: 1,
        ..SequenceConfig::drifting_buoys()
    })
    .unwrap();
    let frames: Vec<_> = (0..FRAMES).map(|i| seq.frame(i).unwrap()).collect();
    let config = Preset::Default.config();
    let truth = |i: usize| frames[i].truth[0].rect_left.unwrap();
    let taught = one_box::teach(&frames[0].scene.left, truth(0), &frames[0].truth[0].label, &config).unwrap();
    let cognizers = taught.resolved(&config.features, &config.cognition).unwrap();
    let run = |near: bool| -> Vec<FrameReport> {
        let stream = StreamConfig {
            pipeline: config,
            ..StreamConfig::default()
        };
        let stream = StreamConfig {
            near_scan: if near { stream.near_scan } else { None },
            ..stream
        };
        assert_eq!(stream.near_scan.is_some(), near);
        let mut runner = Runner::new(&cognizers, Some(frames[0].scene.rig.clone()), stream);
        frames
            .iter()
            .map(|f| runner.process(&f.scene.left, &f.scene.right).unwrap())
            .collect()
    };
    let (near, every) = (run(true), run(false));
    let mut tracks = Vec::new();
    for (i, (n, e)) in near.iter().zip(&every).enumerate() {
        assert_eq!(n.full_scan, e.full_scan, "frame {i}");
        let on_truth = |r: &FrameReport| {
            r.detections
                .iter()
                .find(|d| d.rect.iou(&truth(i)) >= 0.5)
                .cloned()
                .unwrap_or_else(|| panic!("frame {i}: {:?} vs {}", r.detections, truth(i)))
        };
        let (dn, de) = (on_truth(n), on_truth(e));
        // The buoy is 10-13 px wide: a pixel or two of box is a tenth of its IoU.
        let (iou_n, iou_e) = (dn.rect.iou(&truth(i)), de.rect.iou(&truth(i)));
        assert!(
            iou_n >= iou_e - IOU_SLACK,
            "frame {i}: near {} (IoU {iou_n:.2}), every size {} (IoU {iou_e:.2}), truth {}",
            dn.rect,
            de.rect,
            truth(i)
        );
        let (a, b) = (dn.disparity.unwrap(), de.disparity.unwrap());
        assert!((a - b).abs() <= 0.5, "frame {i}: disparity {a} vs {b}");
        assert!(dn.accepted && de.accepted, "frame {i}");
        let (z, depth) = (dn.point.unwrap().z, frames[i].truth[0].depth);
        assert!((z - depth).abs() < 0.05 * depth, "frame {i}: Z {z} vs {depth}");
        tracks.push((dn.track, de.track));
    }
    assert!(tracks.windows(2).all(|w| w[0] == w[1]), "one track each: {tracks:?}");
}
