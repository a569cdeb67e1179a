//! Live nodes on loopback, no scouting: each test starts its nodes in this process,
//! each with its own Zenoh session on its own port, and teaches them as a user does, by
//! learning into a node's knowledge base file while the node runs (`cogstereo learn --kb`).
//!
//! - taught on one node, recognised by another without restarting it (images published to it
//!   by a separate Zenoh session, its Detection2DArray read back);
//! - a node that joins late gets the session from whichever node it connects to;
//! - two nodes taught at once: both sessions reach every node;
//! - bad input (malformed CDR, an unknown encoding, a size mismatch) is counted and skipped, and
//!   the node goes on; a busy pipeline drops pairs instead of queueing them;
//! - fleet messages that cannot be merged (not an export, another feature configuration) are
//!   refused, counted and noted, and the node goes on.

use cogstereo::pipeline::Preset;
use cogstereo::synthetic::{generate, ObjectKind, Scene, SceneConfig};
use cogstereo::ColorImage;
use cogstereo_ros::cdr::{self, Seq, Text};
use cogstereo_ros::msg::sensor::Image;
use cogstereo_ros::msg::vision::Detection2DArray;
use cogstereo_ros::msg::{Header, RosMessage, Time};
use cogstereo_ros::node::fleet::sessions_key;
use cogstereo_ros::node::zenoh::{self, Wait};
use cogstereo_ros::node::{NetworkConfig, Node, NodeConfig};
use cogstereo_store::teach::{learn, Lesson, LessonImage};
use cogstereo_store::KnowledgeBase;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// How long a fleet has to spread a session (publication, or the anti-entropy query).
const SPREAD: Duration = Duration::from_secs(30);

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap()
}

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

fn scene() -> Scene {
    generate(&SceneConfig::default()).unwrap()
}

/// A node of `fleet` on `kb`, listening on `port`, connected to `connect`.
fn node(kb: &Path, fleet: &str, port: u16, connect: &[u16], rig: &Scene) -> Node {
    let mut c = NodeConfig::new(kb.to_path_buf());
    c.network = NetworkConfig {
        connect: connect.iter().map(|p| endpoint(*p)).collect(),
        listen: vec![endpoint(port)],
        scouting: false,
    };
    c.fleet = Some(fleet.into());
    c.calibration = Some(rig.rig.clone());
    c.kb_poll = Duration::from_millis(100);
    Node::start(c).unwrap()
}

/// Teaches `kind` of `scene` into the file at `kb` from another connection, as `cogstereo
/// learn` does; the uids of the sessions it made.
fn teach(kb: &Path, label: &str, kind: ObjectKind, scene: &Scene, preset: Preset) -> BTreeSet<String> {
    let mut db = KnowledgeBase::open(kb).unwrap();
    let before = uids(&db);
    let rect = scene.object(kind).unwrap().rect_left;
    let lesson = Lesson {
        label: label.into(),
        preset,
        negative: false,
        images: vec![LessonImage::from_image(
            scene.left.clone(),
            "synthetic left",
            Some(rect),
        )],
    };
    learn(&mut db, &lesson, &mut |_| {}).unwrap();
    uids(&db).difference(&before).cloned().collect()
}

fn uids(db: &KnowledgeBase) -> BTreeSet<String> {
    db.entities()
        .unwrap()
        .into_iter()
        .flat_map(|e| e.sessions.into_iter().map(|s| s.uid))
        .collect()
}

fn uids_of(kb: &Path) -> BTreeSet<String> {
    uids(&KnowledgeBase::open_read_only(kb).unwrap())
}

/// Waits until `f` holds; false after `timeout`.
fn eventually(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    f()
}

fn rgb8(img: &ColorImage, stamp_ns: i64) -> Vec<u8> {
    cdr::encode(&image_message(img, stamp_ns), Image::TYPE_NAME).unwrap()
}

fn image_message(img: &ColorImage, stamp_ns: i64) -> Image {
    let rgb = img.to_rgb8();
    Image {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: Text("left".into()),
        },
        height: rgb.height(),
        width: rgb.width(),
        encoding: Text("rgb8".into()),
        is_bigendian: 0,
        step: rgb.width() * 3,
        data: Seq(rgb.into_raw()),
    }
}

/// Publishes as a camera driver that must not lose a frame: blocking, not dropping, when the
/// link is congested (the node's own slot is what drops).
fn send(p: &zenoh::Session, key: impl Into<String>, payload: impl Into<Vec<u8>>) {
    p.put(key.into(), payload.into())
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .unwrap();
}

/// The key a peer publishes a camera's images on (any hash: the node subscribes to all).
fn image_key(topic: &str) -> String {
    format!("0/{topic}/sensor_msgs::msg::dds_::Image_/RIHS01_test")
}

/// A plain Zenoh session on loopback, connected to `port`.
fn peer(port: u16) -> zenoh::Session {
    let c = cogstereo_ros::node::zenoh_config(&NetworkConfig {
        connect: vec![endpoint(port)],
        listen: vec![endpoint(free_port())],
        scouting: false,
    })
    .unwrap();
    zenoh::open(c).wait().unwrap()
}

#[test]
fn taught_on_one_node_the_other_recognises_it_without_restarting() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene();
    let (pa, pb) = (free_port(), free_port());
    let (ka, kb) = (dir.path().join("a.db"), dir.path().join("b.db"));
    let a = node(&ka, "teach", pa, &[], &s);
    let b = node(&kb, "teach", pb, &[pa], &s);
    assert!(b.labels().is_empty());

    let taught = teach(&ka, "buoy", ObjectKind::RedBuoy, &s, Preset::Default);
    assert!(
        eventually(SPREAD, || b.labels().contains(&"buoy".to_string())),
        "b never learnt the buoy: {}; log {:?}",
        b.stats().text(),
        b.take_log()
    );
    assert!(uids_of(&kb).is_superset(&taught), "b's file lacks a's sessions");
    // B may have it from A's answer to its query (made from A's file) before A's next look at
    // the file would publish it: what is checked is that each session was merged once.
    assert!(a.stats().fleet.published as usize <= taught.len());
    assert_eq!(b.stats().fleet.merged as usize, taught.len());

    // B, never restarted, finds the buoy in the images a peer publishes to it.
    let p = peer(pb);
    let found: Arc<Mutex<Vec<Detection2DArray>>> = Arc::default();
    let sink = Arc::clone(&found);
    let _sub = p
        .declare_subscriber("0/cogstereo/detections_2d/*/*")
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            if let Ok(m) = cdr::decode::<Detection2DArray>(&bytes, Detection2DArray::TYPE_NAME) {
                sink.lock().unwrap().push(m);
            }
        })
        .wait()
        .unwrap();
    let key = image_key;
    let buoy = s.object(ObjectKind::RedBuoy).unwrap().rect_left;
    let mut stamp = 1_000_000_000i64;
    let seen = eventually(Duration::from_secs(60), || {
        stamp += 50_000_000;
        send(&p, key("cam0/image_raw"), rgb8(&s.left, stamp));
        send(&p, key("cam1/image_raw"), rgb8(&s.right, stamp));
        std::thread::sleep(Duration::from_millis(200));
        found.lock().unwrap().iter().any(|m| {
            m.detections.0.iter().any(|d| {
                let c = &d.bbox.center.position;
                d.results.0[0].hypothesis.class_id.0 == "buoy"
                    && (buoy.x as f64..(buoy.x + buoy.w) as f64).contains(&c.x)
                    && (buoy.y as f64..(buoy.y + buoy.h) as f64).contains(&c.y)
            })
        })
    });
    assert!(
        seen,
        "b did not find the buoy: {}; log {:?}",
        b.stats().text(),
        b.take_log()
    );
    let stats = b.stop();
    assert!(stats.processed > 0 && stats.published > 0, "{}", stats.text());
    drop(a);
}

#[test]
fn a_node_that_joins_late_gets_what_the_fleet_learnt() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene();
    let (pa, pb, pc) = (free_port(), free_port(), free_port());
    let (ka, kb, kc) = (
        dir.path().join("a.db"),
        dir.path().join("b.db"),
        dir.path().join("c.db"),
    );
    let a = node(&ka, "late", pa, &[], &s);
    let b = node(&kb, "late", pb, &[pa], &s);
    let taught = teach(&ka, "buoy", ObjectKind::RedBuoy, &s, Preset::Default);
    assert!(eventually(SPREAD, || uids_of(&kb).is_superset(&taught)));

    // C knows only B, and starts after the session was published.
    let c = node(&kc, "late", pc, &[pb], &s);
    assert!(
        eventually(SPREAD, || c.labels().contains(&"buoy".to_string())),
        "c never got the buoy: {}; log {:?}",
        c.stats().text(),
        c.take_log()
    );
    assert_eq!(uids_of(&kc), uids_of(&ka));
    assert!(b.stats().fleet.answered + a.stats().fleet.answered >= 1);
    // Asked again and again (anti-entropy), nothing is merged twice.
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(c.stats().fleet.merged as usize, taught.len());
}

#[test]
fn two_nodes_taught_at_once_both_sessions_reach_everyone() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene();
    let (pa, pb, pc) = (free_port(), free_port(), free_port());
    let files: Vec<PathBuf> = ["a", "b", "c"]
        .iter()
        .map(|n| dir.path().join(format!("{n}.db")))
        .collect();
    let _a = node(&files[0], "both", pa, &[], &s);
    let _b = node(&files[1], "both", pb, &[pa], &s);
    let _c = node(&files[2], "both", pc, &[pa], &s);
    let (fa, fb) = (files[0].clone(), files[1].clone());
    let (sa, sb) = (s.clone(), s.clone());
    let ta = std::thread::spawn(move || teach(&fa, "buoy", ObjectKind::RedBuoy, &sa, Preset::Default));
    let tb = std::thread::spawn(move || teach(&fb, "dock", ObjectKind::Dock, &sb, Preset::Default));
    let mut all = ta.join().unwrap();
    all.extend(tb.join().unwrap());
    for f in &files {
        assert!(
            eventually(SPREAD, || uids_of(f) == all),
            "{} has {:?}, the fleet taught {all:?}",
            f.display(),
            uids_of(f)
        );
    }
}

#[test]
fn fleet_messages_that_cannot_be_merged_are_refused_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene();
    let pa = free_port();
    let ka = dir.path().join("a.db");
    teach(&ka, "buoy", ObjectKind::RedBuoy, &s, Preset::Default);
    let a = node(&ka, "refuse", pa, &[], &s);
    // A knowledge base of the paper's features: another configuration than a's.
    let other = dir.path().join("paper.db");
    teach(&other, "dock", ObjectKind::Dock, &s, Preset::Paper);
    let paper = KnowledgeBase::open_read_only(&other)
        .unwrap()
        .export()
        .unwrap()
        .to_json()
        .unwrap();

    let p = peer(pa);
    let key = sessions_key("refuse");
    // Publications may be lost before the routes are up: sent until counted.
    let refused_both = eventually(SPREAD, || {
        send(&p, key.clone(), "not json");
        send(&p, key.clone(), paper.clone());
        std::thread::sleep(Duration::from_millis(200));
        a.stats().fleet.refused >= 2
    });
    assert!(refused_both, "{}", a.stats().text());
    let log = a.take_log().join("\n");
    assert!(log.contains("not valid JSON"), "{log}");
    assert!(log.contains("learnt with") || log.contains("configuration"), "{log}");
    assert_eq!(a.labels(), vec!["buoy".to_string()]);
    assert_eq!(a.stats().fleet.merged, 0);
}

#[test]
fn bad_input_is_counted_and_skipped_and_a_busy_node_drops_instead_of_queueing() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene();
    let pa = free_port();
    let ka = dir.path().join("a.db");
    teach(&ka, "buoy", ObjectKind::RedBuoy, &s, Preset::Default);
    let a = node(&ka, "bad", pa, &[], &s);
    let p = peer(pa);
    let (left, right) = (image_key("cam0/image_raw"), image_key("cam1/image_raw"));
    // Good pairs until the routes are up and one is published.
    let mut stamp = 1_000_000_000i64;
    assert!(eventually(SPREAD, || {
        stamp += 50_000_000;
        send(&p, left.clone(), rgb8(&s.left, stamp));
        send(&p, right.clone(), rgb8(&s.right, stamp));
        std::thread::sleep(Duration::from_millis(200));
        a.stats().published > 0
    }));
    let before = a.stats();
    // Garbage after a valid encapsulation header; an encoding the pipeline cannot read; a
    // right image narrower than its left.
    let mut garbage = vec![0, 1, 0, 0];
    garbage.extend([0xff; 40]);
    send(&p, left.clone(), garbage);
    let mut yuv = image_message(&s.left, stamp + 1);
    yuv.encoding = Text("yuv422".into());
    send(&p, left.clone(), cdr::encode(&yuv, Image::TYPE_NAME).unwrap());
    let narrow = s
        .right
        .crop(cogstereo::Rect::new(0, 0, s.right.width() - 8, s.right.height()))
        .unwrap();
    send(&p, left.clone(), rgb8(&s.left, stamp + 2));
    send(&p, right.clone(), rgb8(&narrow, stamp + 2));
    // Then a burst far faster than the pipeline: the slot keeps only the newest pair.
    for i in 0..40 {
        let t = stamp + 1_000_000_000 + i * 50_000_000;
        send(&p, left.clone(), rgb8(&s.left, t));
        send(&p, right.clone(), rgb8(&s.right, t));
    }
    // Every pair formed is accounted for once the node is idle again.
    assert!(
        eventually(SPREAD, || {
            let st = a.stats();
            st.pairs >= before.pairs + 41 && st.processed + st.dropped + st.size_mismatch + st.failed == st.pairs
        }),
        "{}",
        a.stats().text()
    );
    let st = a.stop();
    assert_eq!(
        (st.malformed_cdr, st.unknown_encoding, st.size_mismatch),
        (1, 1, 1),
        "{}",
        st.text()
    );
    assert!(
        st.dropped > 0,
        "a burst of 40 pairs faster than the pipeline dropped none: {}",
        st.text()
    );
    assert!(st.processed > before.processed, "{}", st.text());
    // Bounded: the unpaired images kept and the slot's pair, never the burst.
    assert!(
        st.max_waiting <= 2 * cogstereo_ros::queue::UNPAIRED_KEPT as u64 + 2,
        "{}",
        st.text()
    );
}
