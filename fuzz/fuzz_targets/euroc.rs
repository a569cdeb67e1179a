//! EuRoC: the input cut at NUL bytes is cam0's `sensor.yaml`, cam1's `sensor.yaml`, cam0's
//! `data.csv` and cam1's `data.csv` (a missing piece repeats the one before it). The rig has
//! finite numbers or is an error; every data.csv row becomes one frame, with a finite time
//! where its timestamp parses and a reason where it does not.
#![no_main]

use cogstereo::geometry::euroc::{euroc_rig, parse_euroc_camera};
use cogstereo::geometry::yaml;
use cogstereo_fuzz::{assert_finite_rig, text};
use cogstereo_stream::source::{pair_euroc, parse_data_csv};
use cogstereo_stream::SkipReason;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Some(text) = text(data) else { return };
    let mut pieces = text.splitn(4, '\0');
    let sensor0 = pieces.next().unwrap_or_default();
    let sensor1 = pieces.next().unwrap_or(sensor0);
    let csv0 = pieces.next().unwrap_or(sensor1);
    let csv1 = pieces.next().unwrap_or(csv0);

    let camera = |t: &str| yaml::parse(t).ok().and_then(|d| parse_euroc_camera(&d).ok());
    if let (Some(l), Some(r)) = (camera(sensor0), camera(sensor1)) {
        if let Ok(rig) = euroc_rig(&l, &r) {
            assert_finite_rig(&rig);
        }
    }

    let rows = parse_data_csv(csv0);
    for every_file_exists in [true, false] {
        let frames = pair_euroc(Path::new("mav0"), csv0, csv1, &|_| every_file_exists);
        assert_eq!(frames.len(), rows.len());
        for (frame, (_, row)) in frames.iter().zip(&rows) {
            match row {
                Ok(_) => assert!(frame.time.is_some_and(f64::is_finite), "{frame:?}"),
                Err(_) => assert!(matches!(frame.problem, Some(SkipReason::BadRow { .. })), "{frame:?}"),
            }
            if !every_file_exists && row.is_ok() {
                assert!(frame.problem.is_some(), "no image exists, yet {frame:?} is usable");
            }
        }
    }
});
