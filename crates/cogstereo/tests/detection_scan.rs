//! Detection by scanning on a synthetic sequence with exact truth: a red buoy taught
//! from one box on the first frame is found in later frames while it approaches and doubles in
//! size; nothing is found where there is no buoy, and an image smaller than the taught box gives
//! no detection and no error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::cognition::one_box;
use cogstereo::pipeline::Preset;
use cogstereo::recognition::{detect, detect_within};
use cogstereo::synthetic::{DepthPath, ObjectKind, Sequence, SequenceConfig};
use cogstereo::{ColorImage, Rect};

/// A small, quick sequence: the red buoy approaches from 16 to 8 m, its box doubles.
fn sequence() -> Sequence {
    let mut c = SequenceConfig::drifting_buoys();
    (c.width, c.height, c.supersampling, c.frames) = (480, 360, 1, 41);
    c.cast[0].depth = DepthPath {
        first_m: 16.0,
        last_m: 8.0,
    };
    Sequence::new(c).unwrap()
}

fn buoy_box(seq: &Sequence, i: usize) -> (ColorImage, Rect) {
    let f = seq.frame(i).unwrap();
    let rect = f.rect_of(ObjectKind::RedBuoy).unwrap();
    (f.scene.left, rect)
}

#[test]
fn a_buoy_taught_from_one_box_is_found_as_it_approaches() {
    let config = Preset::Default.config();
    let seq = sequence();
    let (first, rect) = buoy_box(&seq, 0);
    let taught = one_box::teach(&first, rect, "red-buoy", &config).unwrap();
    assert!(taught.made.len() >= 10, "{} samples made", taught.made.len());
    let cognizers = taught.resolved(&config.features, &config.cognition).unwrap();

    let mut found = 0;
    let frames = [10, 20, 30, 40];
    for i in frames {
        let (img, truth) = buoy_box(&seq, i);
        let dets = detect(&img, &cognizers, &config.sampling, &config.recognition).unwrap();
        let best = dets.iter().find(|d| d.label == "red-buoy");
        let iou = best.map_or(0.0, |d| d.rect.iou(&truth));
        eprintln!(
            "frame {i}: truth {truth}, best {:?}, IoU {iou:.2}",
            best.map(|d| d.rect)
        );
        // A scanned box is no top-down sample.
        assert!(best.is_none_or(|d| d.sample.is_none()));
        if iou >= 0.5 {
            found += 1;
        }
        // No second box of the buoy elsewhere.
        assert!(
            dets.iter().filter(|d| d.rect.iou(&truth) < 0.5).count() <= 1,
            "frame {i}: {dets:?}"
        );
    }
    assert!(found >= 3, "found in {found} of {} frames", frames.len());
    // The last frame's box is about twice the taught one.
    let (_, last) = buoy_box(&seq, 40);
    assert!(last.area() as f64 >= 2.5 * rect.area() as f64, "{rect} -> {last}");

    // Where there is no buoy there is no detection: the sky and the water above the horizon.
    let (img, _) = buoy_box(&seq, 20);
    let sky = img.crop(Rect::new(0, 0, img.width(), img.height() / 3)).unwrap();
    assert!(detect(&sky, &cognizers, &config.sampling, &config.recognition)
        .unwrap()
        .is_empty());
    // An image smaller than half the taught box: nothing to scan, no error.
    let tiny = img.crop(Rect::new(0, 0, rect.w / 2 - 1, rect.h / 2 - 1)).unwrap();
    assert!(detect(&tiny, &cognizers, &config.sampling, &config.recognition)
        .unwrap()
        .is_empty());
}

/// A track's narrowed search scores the track's last box as a window of its own: with a cheap
/// stage that hands the full descriptor no window at all, only that box can find the buoy, and
/// it does (refined onto the buoy from a box a few pixels off).
#[test]
fn the_last_box_is_scored_where_the_grid_gives_no_window() {
    let mut config = Preset::Default.config();
    let seq = sequence();
    let (first, rect) = buoy_box(&seq, 0);
    let cognizers = one_box::teach(&first, rect, "red-buoy", &config)
        .unwrap()
        .resolved(&config.features, &config.cognition)
        .unwrap();
    config.sampling.scan.candidates = 0;
    let (img, truth) = buoy_box(&seq, 4);
    let (x0, y0) = (truth.x.saturating_sub(truth.w), truth.y.saturating_sub(truth.h));
    let region = Rect::new(
        x0,
        y0,
        (truth.right() + truth.w).min(img.width()) - x0,
        (truth.bottom() + truth.h).min(img.height()) - y0,
    );
    let within = |expected| {
        detect_within(
            &img,
            region,
            expected,
            &cognizers,
            &config.sampling,
            &config.recognition,
        )
        .unwrap()
    };
    assert!(within(None).is_empty(), "without windows nothing is scored");
    let last = Rect::new(truth.x + 2, truth.y.saturating_sub(2), truth.w, truth.h);
    let found = within(Some(last));
    let best = found.first().expect("the last box finds the buoy");
    eprintln!(
        "truth {truth}, last {last}, found {} (IoU {:.2})",
        best.rect,
        best.rect.iou(&truth)
    );
    assert_eq!(best.label, "red-buoy");
    // Measured: from IoU 0.73 to 0.86 (the box moved onto the buoy's rows).
    assert!(best.rect.iou(&truth) >= 0.8, "{} vs {truth}", best.rect);
    assert!(best.rect.iou(&truth) > last.iou(&truth), "the refinement moved it off");
    // A last box that leaves the region is not scored: the search stays inside it.
    let across = Rect::new(region.right() - truth.w / 2, truth.y, truth.w, truth.h);
    assert!(within(Some(across)).is_empty());
}
