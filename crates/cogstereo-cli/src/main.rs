//! `cogstereo`: object-level stereovision that learns. One subcommand per job; each lives in
//! `commands/<name>.rs`. Errors print as one readable line and exit non-zero.

mod commands;
mod inputs;
mod output;
mod overlay;
mod plot;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cogstereo",
    version,
    about = "Object-level stereovision that learns (Xie, Lai & Fang 2023)"
)]
struct Cli {
    /// Refuse images (and video frames) of more pixels than this, before decoding them.
    #[arg(long, global = true, value_name = "PIXELS", default_value_t = cogstereo::image::DEFAULT_MAX_PIXELS)]
    max_pixels: u64,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the feature vector of each image, one JSON line per image.
    Features(commands::features::Args),
    /// Learn one training session of an entity from sample images.
    Learn(commands::learn::Args),
    /// List the entities of a knowledge base and their nodes.
    Entities(commands::entities::Args),
    /// Recognise learnt entities in images.
    Recognize(commands::recognize::Args),
    /// Match left windows in the right image along the epipolar line.
    Match(commands::matching::Args),
    /// The full pipeline: recognise in the left image, match in the right, locate in 3D.
    Locate(commands::locate::Args),
    /// Learn, recognise, match and locate on a synthetic scene, with no arguments and no data.
    Demo(commands::demo::Args),
    /// Measure matching and recognition on real data against baselines.
    #[command(subcommand)]
    Eval(commands::eval::EvalCommand),
    /// Inspect and edit a knowledge base.
    #[command(subcommand)]
    Kb(commands::kb::KbCommand),
    /// The full pipeline on every frame of a stereo stream, with tracking.
    Run(commands::run::Args),
    /// Undistort and rectify a stereo pair from its calibration.
    Rectify(commands::rectify::Args),
    /// Time each stage of the pipeline on a dataset.
    Bench(commands::bench::Args),
    /// The local web UI: watch a source, teach by drawing a box, see why it decided.
    Serve(commands::serve::Args),
    /// A live ROS 2 node on Zenoh (rmw_zenoh): stereo images in, detections out, knowledge
    /// shared with its fleet.
    #[cfg(feature = "zenoh")]
    Node(commands::node::Args),
    /// A live ROS 2 node on Zenoh: not in this build (the cargo feature `zenoh` was off).
    #[cfg(not(feature = "zenoh"))]
    Node(NodeNotBuilt),
}

/// `cogstereo node` in a build without the `zenoh` feature: whatever it is given, it says how to
/// get the node.
#[cfg(not(feature = "zenoh"))]
#[derive(clap::Args)]
struct NodeNotBuilt {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    _args: Vec<String>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cogstereo::image::ImageLimits::set_current(cogstereo::image::ImageLimits {
        max_pixels: cli.max_pixels,
    });
    let result = match cli.command {
        Command::Features(a) => commands::features::run(a),
        Command::Learn(a) => commands::learn::run(a),
        Command::Entities(a) => commands::entities::run(a),
        Command::Recognize(a) => commands::recognize::run(a),
        Command::Match(a) => commands::matching::run(a),
        Command::Locate(a) => commands::locate::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Eval(a) => commands::eval::run(a),
        Command::Kb(a) => commands::kb::run(a),
        Command::Run(a) => commands::run::run(a),
        Command::Rectify(a) => commands::rectify::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Serve(a) => commands::serve::run(a),
        #[cfg(feature = "zenoh")]
        Command::Node(a) => commands::node::run(a),
        #[cfg(not(feature = "zenoh"))]
        Command::Node(_) => Err(anyhow::anyhow!(
            "this cogstereo was built without the robot node (the cargo feature `zenoh`): \
             install it with `cargo install --path crates/cogstereo-cli --features zenoh`"
        )),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One readable line: the chain of causes joined.
            let msg: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", msg.join(": "));
            ExitCode::FAILURE
        }
    }
}
