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
    /// Frames per second (camera-ingest passes `[camera] fps` in $GRASPLINE_FPS).
    #[arg(long, env = "GRASPLINE_FPS", default_value_t = 30.0)]
    fps: f64,
    /// Stop after this many frames (default: run until stopped).
    #[arg(long)]
    frames: Option<u64>,
    /// Overrides `[sim_camera] scenario`.
    #[arg(long, value_enum)]
    scenario: Option<Scenario>,
    /// Overrides `[sim_camera] frames`: distinct frames to render and cycle.
    #[arg(long)]
    sim_frames: Option<usize>,
    /// Overrides `[sim_camera] seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Overrides `[sim_camera] width` (e.g. 848 or 1280; at most 1280). `graspline run
    /// --width` reaches it through camera-ingest as $GRASPLINE_SIM_WIDTH.
    #[arg(long, env = "GRASPLINE_SIM_WIDTH")]
    width: Option<u32>,
    /// Overrides `[sim_camera] height` (at most 720; $GRASPLINE_SIM_HEIGHT).
    #[arg(long, env = "GRASPLINE_SIM_HEIGHT")]
    height: Option<u32>,
    /// The clock of `capture_time_ns`: `realtime` plays a driver that breaks the protocol
    /// (tests and `graspline chaos`).
    #[arg(long, value_enum, default_value = "monotonic")]
    capture_clock: driver::CaptureClock,
}

fn run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let mut opts: SimOptions = file.section("sim_camera")?;
    opts.scenario = args.scenario.unwrap_or(opts.scenario);
    opts.frames = args.sim_frames.unwrap_or(opts.frames);
    opts.seed = args.seed.unwrap_or(opts.seed);
    opts.width = args.width.unwrap_or(opts.width);
    opts.height = args.height.unwrap_or(opts.height);
    let (mw, mh) = (
        shared_types::messages::MAX_WIDTH,
        shared_types::messages::MAX_HEIGHT,
    );
    if !((16..=mw).contains(&opts.width) && (16..=mh).contains(&opts.height)) {
        anyhow::bail!(
            "[sim_camera] size {}x{}: 16..={mw} x 16..={mh} (the frame messages' maximum)",
            opts.width,
            opts.height
        );
    }
    if !(1..=10_000).contains(&opts.frames) {
        anyhow::bail!(
            "[sim_camera] frames = {}: 1..=10000 distinct frames",
            opts.frames
        );
    }
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= 1000.0) {
        anyhow::bail!("--fps {}: frames per second in (0, 1000]", args.fps);
    }
    if args.common.check_config {
        return Ok(());
    }
    let frames = SimFrames::render(&opts).context("rendering synthetic frames")?;
    let stats = driver::run(
        &transport,
        &frames,
        args.fps,
        args.frames,
        args.capture_clock,
    )?;
    args.common.write_stats(&stats)?;
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| run(Args::parse()))
}
