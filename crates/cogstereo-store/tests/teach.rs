//! Teaching through the library, as every front end does: a lesson learnt, then recognised.

mod common;

use cogstereo::pipeline::Preset;
use cogstereo::recognition::detect;
use cogstereo::synthetic::{generate, ObjectKind, SceneConfig};
use cogstereo::Rect;
use cogstereo_store::teach::{learn, Lesson, LessonImage};
use cogstereo_store::{KnowledgeBase, StoreError};
use common::temp_kb;

#[test]
fn one_box_is_learnt_and_found_again_and_an_empty_kb_says_so() {
    let (_dir, path) = temp_kb();
    let mut kb = KnowledgeBase::open(&path).unwrap();
    assert!(matches!(kb.cognizers(), Err(StoreError::NoEntities { .. })));

    let scene = generate(&SceneConfig::default()).unwrap();
    let buoy = scene.object(ObjectKind::RedBuoy).unwrap().rect_left;
    let image = LessonImage::from_image(scene.left.clone(), "synthetic left", Some(buoy));
    let lesson = Lesson {
        label: "buoy".into(),
        preset: Preset::Default,
        negative: false,
        images: vec![image],
    };
    let mut written = 0;
    let learnt = learn(&mut kb, &lesson, &mut |_| written += 1).unwrap();
    // One box makes a session of several samples, all written in the transaction.
    assert!(learnt.samples > 1, "{learnt:?}");
    assert_eq!(written, learnt.samples);
    assert_eq!(
        kb.entity("buoy").unwrap().sessions.len(),
        1 + learnt.counter_examples.map_or(0, |_| 1)
    );

    let cognizers = kb.cognizers().unwrap();
    let config = Preset::Default.config();
    let found = detect(&scene.left, &cognizers, &config.sampling, &config.recognition).unwrap();
    let best = found.first().expect("the taught buoy is found");
    assert_eq!(best.label, "buoy");
    assert!(best.rect.iou(&buoy) > 0.5, "{} against {buoy}", best.rect);
}

#[test]
fn a_box_outside_the_image_is_an_error_naming_the_image_and_nothing_is_stored() {
    let (_dir, path) = temp_kb();
    let mut kb = KnowledgeBase::open(&path).unwrap();
    let scene = generate(&SceneConfig::default()).unwrap();
    let outside = Rect::new(scene.left.width() - 4, 0, 16, 16);
    let lesson = Lesson {
        label: "buoy".into(),
        preset: Preset::Paper,
        negative: false,
        images: vec![LessonImage::from_image(scene.left, "frame 7", Some(outside))],
    };
    let e = learn(&mut kb, &lesson, &mut |_| {}).unwrap_err().to_string();
    assert!(e.starts_with("frame 7: "), "{e}");
    assert!(kb.entities().unwrap().is_empty());
}
