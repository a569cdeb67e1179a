//! `cogstereo node`: the live ROS 2 node on Zenoh (rmw_zenoh's keys), with its fleet
//! (docs/robots.md).

use crate::commands::run::TrackingArgs;
use crate::{inputs, output};
use anyhow::Context;
use cogstereo_ros::bag::StereoTopics;
use cogstereo_ros::node::{
    NetworkConfig, Node, NodeConfig, NodeStats, DEFAULT_LEFT_TOPIC, DEFAULT_NODE_NAME, DEFAULT_RIGHT_TOPIC,
};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often the node looks at its stop flag and prints what its threads noted.
const TICK: Duration = Duration::from_millis(100);

#[derive(clap::Args)]
pub struct Args {
    /// The knowledge base (SQLite file; created if missing). Sessions taught into it while the
    /// node runs (`cogstereo learn --kb FILE`) are recognised from then on, and shared with the
    /// fleet.
    #[arg(long)]
    kb: PathBuf,
    /// The left image topic (sensor_msgs/msg/Image or CompressedImage).
    #[arg(long, default_value = DEFAULT_LEFT_TOPIC)]
    left_topic: String,
    /// The right image topic.
    #[arg(long, default_value = DEFAULT_RIGHT_TOPIC)]
    right_topic: String,
    /// Without --calib: the calibration comes from the camera_info topics beside the image
    /// topics (/cam0/camera_info for /cam0/image_raw), once both have arrived.
    #[command(flatten)]
    calib: inputs::CalibArgs,
    /// Connect to this Zenoh endpoint (another node, or a zenohd router), e.g.
    /// tcp/192.168.1.5:7447. Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// Listen on this endpoint instead of tcp/127.0.0.1:0 (loopback, any free port).
    /// Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// The ROS domain id (ROS_DOMAIN_ID): the first chunk of every key.
    #[arg(long, default_value_t = 0)]
    domain: u32,
    /// Find peers on the local network by multicast scouting (off unless given).
    #[arg(long)]
    scouting: bool,
    /// Share taught sessions with every node started with the same fleet name.
    #[arg(long, value_name = "NAME")]
    fleet: Option<String>,
    /// The node's ROS name.
    #[arg(long, default_value = DEFAULT_NODE_NAME)]
    name: String,
    /// The node's ROS namespace.
    #[arg(long, default_value = "/")]
    namespace: String,
    #[command(flatten)]
    pipeline: inputs::PipelineArgs,
    #[command(flatten)]
    tracking: TrackingArgs,
    /// Print the counts every N seconds on stderr (0: only at the end).
    #[arg(long, default_value_t = 10.0, value_name = "SECONDS")]
    report_every: f64,
    /// Stop after N seconds (else at Ctrl-C).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// JSON on stdout: a `ready` line once the node runs (its id and endpoints), a `stats` line
    /// every --report-every, and the `summary` at the end.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Ready<'a> {
    zid: &'a str,
    locators: Vec<String>,
    labels: Vec<String>,
    left_topic: &'a str,
    right_topic: &'a str,
    domain: u32,
    fleet: Option<&'a str>,
}

#[derive(Serialize)]
enum Line<'a> {
    #[serde(rename = "ready")]
    Ready(Ready<'a>),
    #[serde(rename = "stats")]
    Stats(&'a NodeStats),
    #[serde(rename = "summary")]
    Summary(&'a NodeStats),
}

fn seconds(name: &str, s: f64) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(s).map_err(|_| anyhow::anyhow!("--{name} {s}: must be a number of seconds, 0 or more"))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let report_every = seconds("report-every", args.report_every)?;
    let duration = args.duration.map(|d| seconds("duration", d)).transpose()?;
    let mut config = NodeConfig::new(args.kb.clone());
    config.topics = StereoTopics {
        left: args.left_topic.clone(),
        right: args.right_topic.clone(),
    };
    config.calibration = inputs::calibration(&args.calib)?;
    config.network = NetworkConfig {
        connect: args.connect.clone(),
        listen: if args.listen.is_empty() {
            NetworkConfig::default().listen
        } else {
            args.listen.clone()
        },
        scouting: args.scouting,
    };
    config.domain = args.domain;
    config.name = args.name.clone();
    config.namespace = args.namespace.clone();
    config.fleet = args.fleet.clone();
    config.stream = args.tracking.config(args.pipeline.config()?);

    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)).context("cannot catch Ctrl-C")?;
    let node = Node::start(config).with_context(|| format!("cannot start the node on {}", args.kb.display()))?;
    let ready = Ready {
        zid: node.zid(),
        locators: node.locators(),
        labels: node.labels(),
        left_topic: &args.left_topic,
        right_topic: &args.right_topic,
        domain: args.domain,
        fleet: args.fleet.as_deref(),
    };
    eprintln!(
        "node {} (zid {}) on {}: {} + {} -> /cogstereo/detections, /cogstereo/detections_2d (domain {}){}; {} entit(ies): {}",
        args.name,
        ready.zid,
        ready.locators.join(", "),
        args.left_topic,
        args.right_topic,
        args.domain,
        args.fleet.as_deref().map(|f| format!(", fleet {f}")).unwrap_or_default(),
        ready.labels.len(),
        ready.labels.join(", ")
    );
    let mut out = std::io::stdout().lock();
    if args.json {
        output::json_line_to(&mut out, &Line::Ready(ready))?;
    }
    let started = Instant::now();
    let mut reported = Instant::now();
    while !stop.load(Ordering::Relaxed) && !matches!(duration, Some(d) if started.elapsed() >= d) {
        std::thread::sleep(TICK);
        for line in node.take_log() {
            eprintln!("node: {line}");
        }
        if !report_every.is_zero() && reported.elapsed() >= report_every {
            let stats = node.stats();
            eprintln!("node: {}", stats.text());
            if args.json {
                output::json_line_to(&mut out, &Line::Stats(&stats))?;
            }
            reported = Instant::now();
        }
    }
    let stats = node.stop();
    if args.json {
        output::json_line_to(&mut out, &Line::Summary(&stats))?;
    } else {
        use std::io::Write;
        writeln!(out, "{}", stats.text())?;
    }
    Ok(())
}
