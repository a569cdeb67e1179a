//! Bags written here with the `mcap` crate and our CDR encoder, read back as stream sources:
//! the pairing, the calibration from `camera_info`, and the bad input the issue lists.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use cogstereo::geometry::{read_euroc_pair, stereo_rectify, RectifyConfig, StereoRig};
use cogstereo::ColorImage;
use cogstereo_ros::bag::{self, CalibrationOrigin, StereoTopics};
use cogstereo_ros::cdr::{self, Seq, Text};
use cogstereo_ros::msg::sensor::{CameraInfo, Image};
use cogstereo_ros::msg::{Header, RosMessage, Time};
use cogstereo_ros::RosError;
use cogstereo_stream::SkipReason;
use std::collections::BTreeMap;
use std::path::Path;

const LEFT: &str = "/cam0/image_raw";
const RIGHT: &str = "/cam1/image_raw";

fn topics() -> StereoTopics {
    StereoTopics {
        left: LEFT.into(),
        right: RIGHT.into(),
    }
}

fn mono(img: &ColorImage, stamp_ns: i64) -> Image {
    let (w, h) = (img.width(), img.height());
    Image {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: Text("cam".into()),
        },
        width: w as u32,
        height: h as u32,
        encoding: Text("mono8".into()),
        is_bigendian: 0,
        step: w as u32,
        data: Seq(img.plane(0).iter().map(|v| *v as u8).collect()),
    }
}

/// A bag writer: one channel per topic, messages as given.
struct Bag {
    w: mcap::Writer<std::io::BufWriter<std::fs::File>>,
    channels: BTreeMap<String, u16>,
}

impl Bag {
    fn create(path: &Path) -> Self {
        let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        Self {
            w: mcap::Writer::new(f).unwrap(),
            channels: BTreeMap::new(),
        }
    }

    fn put_bytes<M: RosMessage>(&mut self, topic: &str, time: i64, data: &[u8]) {
        let w = &mut self.w;
        let id = *self.channels.entry(topic.into()).or_insert_with(|| {
            let schema = w.add_schema(M::TYPE_NAME, "ros2msg", M::DEFINITION.as_bytes()).unwrap();
            w.add_channel(schema, topic, "cdr", &BTreeMap::new()).unwrap()
        });
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: 0,
            log_time: time as u64,
            publish_time: time as u64,
        };
        self.w.write_to_known_channel(&header, data).unwrap();
    }

    fn put<M: RosMessage>(&mut self, topic: &str, time: i64, m: &M) {
        self.put_bytes::<M>(topic, time, &cdr::encode(m, M::TYPE_NAME).unwrap());
    }

    fn finish(mut self) {
        self.w.finish().unwrap();
    }
}

fn grey(w: usize, h: usize, v: f32) -> ColorImage {
    ColorImage::from_grey(w, h, vec![v; w * h]).unwrap()
}

#[test]
fn frames_pair_by_stamp_and_bad_input_is_skipped_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("b.mcap");
    let mut b = Bag::create(&path);
    const PERIOD: i64 = 50_000_000;
    for i in 0..6i64 {
        let t = 1_000_000_000 + i * PERIOD;
        let mut left = mono(&grey(8, 4, 10.0 * i as f32), t);
        if i == 2 {
            left.encoding = Text("yuv422".into());
        }
        if i == 1 {
            b.put_bytes::<Image>(LEFT, t, &[0, 1, 0, 0, 0xff, 0xff, 0xff, 0x7f]);
        } else {
            b.put(LEFT, t, &left);
        }
        // The right camera lags by a fifth of a period; frame 4's right image is smaller; frame
        // 5 has none near it.
        let right = mono(&grey(if i == 4 { 6 } else { 8 }, 4, 1.0), t + PERIOD / 5);
        if i != 5 {
            b.put(RIGHT, t + PERIOD / 5, &right);
        }
    }
    b.finish();
    let opened = bag::open(&path, &topics(), None).unwrap();
    assert_eq!(opened.calibration, CalibrationOrigin::None);
    let s = &opened.source;
    assert_eq!(s.frames.len(), 6);
    assert_eq!(opened.headers[3].stamp, Time::from_nanos(1_000_000_000 + 3 * PERIOD));
    assert!((s.frames[3].time.unwrap() - 0.15).abs() < 1e-9);
    let results: Vec<_> = s.frames.iter().map(|f| s.load(f)).collect();
    let (l, r) = results[0].as_ref().unwrap();
    assert_eq!((l.width(), r.width(), l.get(0, 0, 0), r.get(0, 0, 0)), (8, 8, 0.0, 1.0));
    assert!(
        matches!(&results[1], Err(SkipReason::Unreadable(w)) if w.contains("malformed CDR")),
        "{:?}",
        results[1]
    );
    assert!(
        matches!(&results[2], Err(SkipReason::Unreadable(w)) if w.contains("yuv422")),
        "{:?}",
        results[2]
    );
    assert!(results[3].is_ok());
    assert!(
        matches!(&results[4], Err(SkipReason::SizeMismatch(_))),
        "{:?}",
        results[4]
    );
    assert!(matches!(&results[5], Err(SkipReason::NoPartner(_))), "{:?}", results[5]);
}

#[test]
fn a_bag_without_the_topics_is_one_error_naming_those_it_has() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("b.mcap");
    let mut b = Bag::create(&path);
    b.put(LEFT, 1, &mono(&grey(4, 4, 0.0), 1));
    b.put("/imu", 1, &CameraInfo::default());
    b.finish();
    let e = bag::open(&path, &topics(), None).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, RosError::MissingTopic { .. }), "{text}");
    assert!(
        text.contains(RIGHT) && text.contains("/cam0/image_raw (sensor_msgs/msg/Image)") && text.contains("/imu"),
        "{text}"
    );
    let wrong = StereoTopics {
        left: LEFT.into(),
        right: "/imu".into(),
    };
    let e = bag::open(&path, &wrong, None).unwrap_err();
    assert!(matches!(e, RosError::NotAnImageTopic { .. }), "{e}");
    std::fs::write(&path, b"not an mcap").unwrap();
    assert!(matches!(bag::open(&path, &topics(), None), Err(RosError::Mcap { .. })));
}

/// A camera's `CameraInfo` from a rig's rectification, as ROS's `camera_calibration` fills it.
fn camera_info(rig: &StereoRig, left: bool) -> CameraInfo {
    let rect = stereo_rectify(rig, &RectifyConfig::default()).unwrap();
    let (cam, r, p) = if left {
        (&rig.left, rect.r1, rect.p1)
    } else {
        (&rig.right, rect.r2, rect.p2)
    };
    let row_major3 = |m: nalgebra::Matrix3<f64>| std::array::from_fn(|i| m[(i / 3, i % 3)]);
    let d = cam.distortion;
    CameraInfo {
        width: rig.width as u32,
        height: rig.height as u32,
        distortion_model: Text("plumb_bob".into()),
        d: Seq(vec![d.k1, d.k2, d.p1, d.p2, d.k3]),
        k: row_major3(cam.k),
        r: row_major3(r),
        p: std::array::from_fn(|i| p[(i / 4, i % 4)]),
        ..CameraInfo::default()
    }
}

/// EuRoC's rig, sent as the two `camera_info` topics of a bag, comes back the same.
#[test]
#[ignore = "real data: EuRoC (run with --ignored)"]
fn the_calibration_comes_from_camera_info_and_matches_the_rig_it_was_made_from() {
    let Some(euroc) = cogstereo_testdata::dataset("euroc-micro") else {
        return;
    };
    let mav0 = euroc.join("mav0");
    let rig = read_euroc_pair(mav0.join("cam0/sensor.yaml"), mav0.join("cam1/sensor.yaml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("euroc.mcap");
    let mut b = Bag::create(&path);
    b.put("/cam0/camera_info", 0, &camera_info(&rig, true));
    b.put("/cam1/camera_info", 0, &camera_info(&rig, false));
    let csv = std::fs::read_to_string(mav0.join("cam0/data.csv")).unwrap();
    let names: Vec<&str> = csv.lines().filter(|l| !l.starts_with('#')).take(3).collect();
    for row in &names {
        let (t, name) = row.split_once(',').unwrap();
        let t: i64 = t.parse().unwrap();
        for (topic, cam) in [(LEFT, "cam0"), (RIGHT, "cam1")] {
            let img = ColorImage::open(mav0.join(cam).join("data").join(name.trim())).unwrap();
            b.put(topic, t, &mono(&img, t));
        }
    }
    b.finish();
    let opened = bag::open(&path, &topics(), None).unwrap();
    assert_eq!(opened.calibration, CalibrationOrigin::CameraInfo);
    let got = opened.source.rig.clone().unwrap();
    assert!(
        (got.rotation - rig.rotation).abs().max() < 1e-6,
        "{} vs {}",
        got.rotation,
        rig.rotation
    );
    assert!(
        (got.translation - rig.translation).norm() < 1e-6,
        "{} vs {}",
        got.translation,
        rig.translation
    );
    assert_eq!(got.left.k, rig.left.k);
    assert_eq!(opened.source.frames.len(), names.len());
    let (l, _) = opened.source.load(&opened.source.frames[0]).unwrap();
    assert_eq!((l.width(), l.height()), (752, 480));
    // A rig given by the caller replaces the bag's.
    let given = bag::open(&path, &topics(), Some(rig)).unwrap();
    assert_eq!(given.calibration, CalibrationOrigin::Given);
}
