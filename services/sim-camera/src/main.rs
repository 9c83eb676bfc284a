//! `sim-camera`: the reference depth-camera driver process (synthetic frames, driver protocol).

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use graspline_node::{CommonArgs, ConfigFile};
use graspline_sim_camera::{Scenario, SimFrames, SimOptions, driver};

#[derive(Debug, Parser)]
#[command(
    name = "sim-camera",
    version,
    about = "Reference camera driver: synthetic RGB-D frames on the driver service"
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Frames per second.
    #[arg(long, env = "GRASPLINE_FPS", default_value_t = 30.0)]
    fps: f64,
    /// Stop after this many frames (default: run until stopped).
    #[arg(long)]
    frames: Option<u64>,
    #[arg(long, value_enum, default_value = "paper")]
    scenario: Scenario,
    /// Distinct frames to render and cycle.
    #[arg(long, default_value_t = 32)]
    sim_frames: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

fn run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let frames = SimFrames::render(&SimOptions {
        scenario: args.scenario,
        frames: args.sim_frames,
        seed: args.seed,
    })
    .context("rendering synthetic frames")?;
    let stats = driver::run(&transport, &frames, args.fps, args.frames)?;
    args.common.write_stats(&stats)?;
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| run(Args::parse()))
}
