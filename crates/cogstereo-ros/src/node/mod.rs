//! The live node: `cogstereo node` on Zenoh, as a ROS 2 node speaking rmw_zenoh.
//!
//! It subscribes to a left and a right image topic (`sensor_msgs/msg/Image` or
//! `CompressedImage`, any type hash), pairs the images by header stamp ([`Pairer`]), and hands
//! each pair through a slot of one ([`Latest`]) to its own processing thread, which runs the
//! stream's [`Runner`] (detection, tracking, matching, 3D) and publishes one
//! `vision_msgs/msg/Detection2DArray` and one `Detection3DArray` per pair, stamped with the left
//! image's header. When the pipeline is behind, a new pair replaces the waiting one and the
//! replaced one is counted as dropped: nothing queues without bound.
//!
//! Bad input (a payload that is not CDR of its type, an encoding the pipeline cannot read, a
//! left and right image of different sizes, a fleet message it cannot merge) is counted in
//! [`NodeStats`], its reason kept in the node's log ([`Node::take_log`]), and skipped.
//!
//! With a fleet name ([`fleet`]) the node shares what it learns with the other nodes of the
//! fleet, and learns what they learnt.

pub mod fleet;
mod wire;

use crate::bag::{rig_from_camera_info, StereoTopics};
use crate::convert::{detections_2d, detections_3d};
use crate::error::{Result, RosError};
use crate::image::{decode_image_message, ImageKind};
use crate::msg::sensor::CameraInfo;
use crate::msg::vision::{Detection2DArray, Detection3DArray};
use crate::msg::{Header, RosMessage};
use crate::queue::{Latest, Pairer, Stamped};
use crate::{cdr, rmw};
use cogstereo::cognition::Cognizer;
use cogstereo::geometry::StereoRig;
use cogstereo::ColorImage;
use cogstereo_stream::{CognizerUpdates, Runner, StreamConfig};
use serde::Serialize;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
pub use wire::{zenoh_config, NetworkConfig, DEFAULT_LISTEN};
use wire::{RosPublisher, Wire};
/// The zenoh crate the node is built on, for callers that open sessions beside it.
pub use zenoh;

/// The topic of the 3D detections.
pub const DETECTIONS_TOPIC: &str = "/cogstereo/detections";
/// The topic of the 2D detections on the left image.
pub const DETECTIONS_2D_TOPIC: &str = "/cogstereo/detections_2d";
/// The node's ROS name.
pub const DEFAULT_NODE_NAME: &str = "cogstereo";
/// The image topics of EuRoC's bags (and of the bags `cogstereo run` reads in the tests).
pub const DEFAULT_LEFT_TOPIC: &str = "/cam0/image_raw";
pub const DEFAULT_RIGHT_TOPIC: &str = "/cam1/image_raw";

/// Left and right stamps that differ by at most this pair (10 ms: cameras of one rig are
/// triggered together; a 20 Hz stream's frames are 50 ms apart).
pub const DEFAULT_PAIR_TOLERANCE_NS: i64 = 10_000_000;

/// How long the processing thread waits for a pair before looking at its stop flag.
const TAKE_TIMEOUT: Duration = Duration::from_millis(100);

/// Problem lines kept for [`Node::take_log`]; older ones are let go (they are still counted).
pub const LOG_KEPT: usize = 64;

/// What a node runs on.
#[derive(Debug, Clone)]
pub struct NodeConfig {
    /// The knowledge base (SQLite file): read at start, watched while the node runs.
    pub kb: PathBuf,
    pub topics: StereoTopics,
    /// The calibration; `None`: from the `camera_info` topics beside the image topics, once
    /// both have arrived (no 3D before).
    pub calibration: Option<StereoRig>,
    pub network: NetworkConfig,
    /// The ROS domain id (the first chunk of every rmw_zenoh key).
    pub domain: u32,
    /// The node's name and namespace, as `ros2 node list` shows them.
    pub name: String,
    pub namespace: String,
    /// Share sessions with the nodes of this fleet ([`fleet`]).
    pub fleet: Option<String>,
    pub stream: StreamConfig,
    pub pair_tolerance_ns: i64,
    /// How often the knowledge base is looked at for sessions taught while the node runs.
    pub kb_poll: Duration,
}

impl NodeConfig {
    /// The defaults for a node on `kb`: EuRoC's topics, domain 0, loopback only, no fleet, the
    /// default preset.
    pub fn new(kb: PathBuf) -> Self {
        Self {
            kb,
            topics: StereoTopics {
                left: DEFAULT_LEFT_TOPIC.into(),
                right: DEFAULT_RIGHT_TOPIC.into(),
            },
            calibration: None,
            network: NetworkConfig::default(),
            domain: 0,
            name: DEFAULT_NODE_NAME.into(),
            namespace: "/".into(),
            fleet: None,
            stream: StreamConfig::default(),
            pair_tolerance_ns: DEFAULT_PAIR_TOLERANCE_NS,
            kb_poll: fleet::DEFAULT_KB_POLL,
        }
    }
}

/// Counters of everything the node saw, shared by its threads.
#[derive(Debug, Default)]
struct Counters {
    left_images: AtomicU64,
    right_images: AtomicU64,
    pairs: AtomicU64,
    processed: AtomicU64,
    published: AtomicU64,
    detections: AtomicU64,
    malformed_cdr: AtomicU64,
    unknown_encoding: AtomicU64,
    bad_image: AtomicU64,
    size_mismatch: AtomicU64,
    failed: AtomicU64,
    bad_camera_info: AtomicU64,
    max_waiting: AtomicU64,
    fleet: fleet::FleetCounters,
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

fn get(c: &AtomicU64) -> u64 {
    c.load(Ordering::Relaxed)
}

/// What the node did, as `cogstereo node` reports it (periodically and at the end).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct NodeStats {
    pub left_images: u64,
    pub right_images: u64,
    /// Left and right images paired by stamp.
    pub pairs: u64,
    /// Pairs the pipeline ran on.
    pub processed: u64,
    /// Pairs replaced in the slot by a newer one before the pipeline took them.
    pub dropped: u64,
    /// Images that found no partner within the tolerance.
    pub unpaired: u64,
    /// Pairs whose two arrays were published.
    pub published: u64,
    pub detections: u64,
    pub malformed_cdr: u64,
    pub unknown_encoding: u64,
    /// Images whose fields disagree (size, step, data) or whose compressed data does not decode.
    pub bad_image: u64,
    pub size_mismatch: u64,
    /// Pairs the pipeline refused (a frame size other than the stream's).
    pub failed: u64,
    pub bad_camera_info: u64,
    /// The most images that ever waited at once: unpaired ones and the slot's pair (two
    /// images). Bounded by construction: twice [`crate::queue::UNPAIRED_KEPT`] plus two.
    pub max_waiting: u64,
    pub fleet: fleet::FleetStats,
}

impl NodeStats {
    /// The summary as one line of text.
    pub fn text(&self) -> String {
        let mut s = format!(
            "{} pair(s): {} processed, {} dropped (pipeline behind), {} published, {} detection(s); {} left and {} right image(s), {} unpaired; bad input: {} malformed CDR, {} unknown encoding, {} bad image, {} size mismatch, {} failed, {} bad camera_info; at most {} image(s) waiting",
            self.pairs,
            self.processed,
            self.dropped,
            self.published,
            self.detections,
            self.left_images,
            self.right_images,
            self.unpaired,
            self.malformed_cdr,
            self.unknown_encoding,
            self.bad_image,
            self.size_mismatch,
            self.failed,
            self.bad_camera_info,
            self.max_waiting
        );
        let f = &self.fleet;
        if f.enabled {
            s.push_str(&format!(
                "; fleet: {} session(s) published, {} merged, {} already known, {} refused, {} query(ies) answered",
                f.published, f.merged, f.known, f.refused, f.answered
            ));
        }
        s
    }
}

/// A pair ready for the pipeline, with the left image's header (the arrays carry it).
struct StereoFrame {
    header: Header,
    left: ColorImage,
    right: ColorImage,
}

/// What the threads share.
pub(crate) struct Shared {
    counters: Counters,
    stop: AtomicBool,
    /// Whether the rig is known (given, or made from `camera_info`): later `camera_info` is
    /// not read.
    rig_set: AtomicBool,
    log: Mutex<VecDeque<String>>,
    /// The cognizers to switch to (the knowledge base changed), taken by the runner before its
    /// next pair: the tracks go on.
    cognizers: CognizerUpdates,
    /// The labels the pipeline recognises now.
    labels: Mutex<Vec<String>>,
    /// The rig from `camera_info`, once both arrived (taken by the processing thread).
    rig: Mutex<Option<StereoRig>>,
    camera_info: Mutex<[Option<CameraInfo>; 2]>,
    slot: Latest<StereoFrame>,
    pairer: Mutex<Pairer<(Header, ColorImage)>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    fn note(&self, line: String) {
        let mut log = lock(&self.log);
        if log.len() == LOG_KEPT {
            log.pop_front();
        }
        log.push_back(line);
    }

    fn stats(&self) -> NodeStats {
        let c = &self.counters;
        let unpaired = lock(&self.pairer).unpaired;
        NodeStats {
            left_images: get(&c.left_images),
            right_images: get(&c.right_images),
            pairs: get(&c.pairs),
            processed: get(&c.processed),
            dropped: self.slot.dropped(),
            unpaired,
            published: get(&c.published),
            detections: get(&c.detections),
            malformed_cdr: get(&c.malformed_cdr),
            unknown_encoding: get(&c.unknown_encoding),
            bad_image: get(&c.bad_image),
            size_mismatch: get(&c.size_mismatch),
            failed: get(&c.failed),
            bad_camera_info: get(&c.bad_camera_info),
            max_waiting: get(&c.max_waiting),
            fleet: c.fleet.stats(),
        }
    }

    /// Counts a bad image by the kind of its problem and notes why.
    fn bad_input(&self, side: &str, e: &RosError) {
        let c = &self.counters;
        bump(match e {
            RosError::Cdr { .. } => &c.malformed_cdr,
            RosError::UnknownEncoding { .. } => &c.unknown_encoding,
            _ => &c.bad_image,
        });
        self.note(format!("{side} image skipped: {e}"));
    }

    /// One image sample: decoded, paired, the pair put in the slot.
    fn on_image(&self, is_left: bool, key: &str, payload: &[u8]) {
        let side = if is_left { "left" } else { "right" };
        bump(if is_left {
            &self.counters.left_images
        } else {
            &self.counters.right_images
        });
        let type_name = rmw::type_name_in_key(key).unwrap_or_default();
        let Some(kind) = ImageKind::of(&type_name) else {
            bump(&self.counters.unknown_encoding);
            self.note(format!(
                "{side} image skipped: {key} is not sensor_msgs/msg/Image or CompressedImage"
            ));
            return;
        };
        let decoded = decode_image_message(payload, kind).and_then(|m| Ok((m.header().clone(), m.to_color()?)));
        let (header, image) = match decoded {
            Ok(v) => v,
            Err(e) => return self.bad_input(side, &e),
        };
        let stamp_ns = header.stamp.as_nanos();
        let paired = {
            let mut pairer = lock(&self.pairer);
            let pair = pairer.push(
                is_left,
                Stamped {
                    stamp_ns,
                    value: (header, image),
                },
            );
            // The slot's pair counts as two images waiting.
            let waiting = pairer.waiting() as u64 + 2;
            self.counters.max_waiting.fetch_max(waiting, Ordering::Relaxed);
            pair
        };
        let Some(pair) = paired else { return };
        bump(&self.counters.pairs);
        let (left, right) = (pair.left, pair.right);
        if let Err(e) = left.value.1.check_same_size(&right.value.1) {
            bump(&self.counters.size_mismatch);
            self.note(format!("pair at {} ns skipped: {e}", left.stamp_ns));
            return;
        }
        self.slot.put(StereoFrame {
            header: left.value.0,
            left: left.value.1,
            right: right.value.1,
        });
    }
}

impl Shared {
    /// One `camera_info` sample: once both cameras' have come, the rig they make.
    fn on_camera_info(&self, index: usize, payload: &[u8]) {
        if self.rig_set.load(Ordering::Relaxed) {
            return;
        }
        let info = match cdr::decode::<CameraInfo>(payload, CameraInfo::TYPE_NAME) {
            Ok(m) => m,
            Err(e) => {
                bump(&self.counters.bad_camera_info);
                return self.note(format!("camera_info skipped: {e}"));
            }
        };
        let mut infos = lock(&self.camera_info);
        infos[index] = Some(info);
        if let [Some(l), Some(r)] = &*infos {
            match rig_from_camera_info(l, r) {
                Ok(rig) => {
                    *lock(&self.rig) = Some(rig);
                    self.rig_set.store(true, Ordering::Relaxed);
                    self.note("calibration from camera_info: 3D from now on".into());
                }
                Err(e) => {
                    bump(&self.counters.bad_camera_info);
                    self.note(format!("camera_info does not make a stereo rig: {e}"));
                    *infos = [None, None];
                }
            }
        }
    }
}

/// A running node. Dropping it stops it too; [`Node::stop`] also returns what it did.
pub struct Node {
    shared: Arc<Shared>,
    wire: Option<Wire>,
    threads: Vec<JoinHandle<()>>,
    zid: String,
}

impl Node {
    /// Opens the knowledge base and the Zenoh session, declares the subscriptions, the
    /// publishers and their liveliness tokens, and starts the processing thread (and with a
    /// fleet, the fleet's thread).
    pub fn start(config: NodeConfig) -> Result<Node> {
        let kb = fleet::KbWatch::open(&config.kb)?;
        let cognizers = kb.cognizers()?;
        let shared = Arc::new(Shared {
            counters: Counters::default(),
            stop: AtomicBool::new(false),
            rig_set: AtomicBool::new(config.calibration.is_some()),
            log: Mutex::new(VecDeque::new()),
            cognizers: CognizerUpdates::default(),
            labels: Mutex::new(cognizers.iter().map(|c| c.label.clone()).collect()),
            rig: Mutex::new(None),
            camera_info: Mutex::new([None, None]),
            slot: Latest::new(),
            pairer: Mutex::new(Pairer::new(config.pair_tolerance_ns)),
        });
        let mut wire = Wire::open(&config)?;
        let zid = wire.zid.clone();
        for (is_left, topic) in [(true, &config.topics.left), (false, &config.topics.right)] {
            let s = Arc::clone(&shared);
            wire.subscribe_images(topic, move |key, payload| s.on_image(is_left, key, payload))?;
        }
        if config.calibration.is_none() {
            for (i, topic) in [&config.topics.left, &config.topics.right].into_iter().enumerate() {
                let s = Arc::clone(&shared);
                let info_topic = crate::bag::camera_info_topic(topic);
                wire.subscribe::<CameraInfo>(&info_topic, move |_, payload| s.on_camera_info(i, payload))?;
            }
        }
        let publishers = Publishers {
            d3: wire.publisher::<Detection3DArray>(DETECTIONS_TOPIC)?,
            d2: wire.publisher::<Detection2DArray>(DETECTIONS_2D_TOPIC)?,
        };
        let sharing = fleet::Fleet::declare(&wire, config.fleet.as_deref(), &shared)?;
        // From here an error drops the node, which stops the threads started.
        let mut node = Node {
            shared,
            wire: Some(wire),
            threads: Vec::new(),
            zid,
        };
        let (rig, stream, poll) = (config.calibration.clone(), config.stream, config.kb_poll);
        let s = Arc::clone(&node.shared);
        node.spawn("cogstereo-node", move || {
            process(&s, cognizers, rig, stream, publishers)
        })?;
        let s = Arc::clone(&node.shared);
        node.spawn("cogstereo-kb", move || fleet::watch(&s, kb, sharing, poll))?;
        Ok(node)
    }

    fn spawn(&mut self, name: &str, f: impl FnOnce() + Send + 'static) -> Result<()> {
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(f)
            .map_err(|e| RosError::Zenoh {
                what: format!("start the thread {name}"),
                reason: e.to_string(),
            })?;
        self.threads.push(thread);
        Ok(())
    }

    /// The Zenoh id of the node's session (hex), as its liveliness tokens carry it.
    pub fn zid(&self) -> &str {
        &self.zid
    }

    /// The endpoints the node's session listens on, with the ports the system chose.
    pub fn locators(&self) -> Vec<String> {
        self.wire.as_ref().map(Wire::locators).unwrap_or_default()
    }

    pub fn stats(&self) -> NodeStats {
        self.shared.stats()
    }

    /// The labels the pipeline recognises now (it follows the knowledge base).
    pub fn labels(&self) -> Vec<String> {
        lock(&self.shared.labels).clone()
    }

    /// The problems noted since the last call (at most [`LOG_KEPT`]), oldest first.
    pub fn take_log(&self) -> Vec<String> {
        lock(&self.shared.log).drain(..).collect()
    }

    /// Stops the threads, undeclares everything and closes the session; what the node did.
    pub fn stop(mut self) -> NodeStats {
        self.halt();
        self.shared.stats()
    }

    fn halt(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.shared.slot.close();
        for t in self.threads.drain(..) {
            // A thread that panicked has nothing left to stop.
            let _ = t.join();
        }
        if let Some(wire) = self.wire.take() {
            wire.close();
        }
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        self.halt();
    }
}

/// The two publishers of the processing thread.
struct Publishers {
    d3: RosPublisher,
    d2: RosPublisher,
}

/// The processing thread: the newest pair, the pipeline, the two arrays. The runner takes the
/// knowledge base's new cognizers itself, keeping its tracks; a new rig (from `camera_info`)
/// makes a new runner.
fn process(
    shared: &Shared,
    cognizers: Vec<Cognizer>,
    mut rig: Option<StereoRig>,
    stream: StreamConfig,
    mut publishers: Publishers,
) {
    let updates = &shared.cognizers;
    let mut runner = Runner::owned(cognizers, rig.clone(), stream).taking_updates(updates.clone());
    while !shared.stop.load(Ordering::Relaxed) {
        let Some(frame) = shared.slot.take(TAKE_TIMEOUT) else {
            continue;
        };
        if let Some(new_rig) = lock(&shared.rig).take() {
            // The tracks start again: their boxes and disparities were of the old calibration.
            rig = Some(new_rig);
            runner = Runner::owned(runner.cognizers().to_vec(), rig.clone(), stream).taking_updates(updates.clone());
        }
        let report = match runner.process(&frame.left, &frame.right) {
            Ok(r) => r,
            Err(e) => {
                bump(&shared.counters.failed);
                shared.note(format!("pair at {} ns failed: {e}", frame.header.stamp.as_nanos()));
                continue;
            }
        };
        bump(&shared.counters.processed);
        let focal = rig.as_ref().map(|r| r.left.k[(0, 0)]);
        let d3 = detections_3d(&frame.header, &report.detections, focal);
        let d2 = detections_2d(&frame.header, &report.detections);
        let sent = publishers.d3.publish(&d3).and_then(|()| publishers.d2.publish(&d2));
        match sent {
            Ok(()) => {
                bump(&shared.counters.published);
                shared
                    .counters
                    .detections
                    .fetch_add(report.detections.len() as u64, Ordering::Relaxed);
            }
            Err(e) => shared.note(format!("cannot publish: {e}")),
        }
    }
}
