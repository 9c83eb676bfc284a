//! `camera-ingest`: publishes the camera's frames into shared memory.

use std::process::ExitCode;

use clap::Parser;
use graspline_camera_ingest::{CameraConfig, RunOptions, SourceSpec, run};
use graspline_node::{CommonArgs, ConfigFile};

#[derive(Debug, Parser)]
#[command(
    name = "camera-ingest",
    version,
    about = "Writes each camera frame once into shared memory for the pipeline"
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// `sim`, `dir:PATH` or `driver:CMD` (default: `[camera] source`).
    #[arg(long)]
    source: Option<SourceSpec>,
    /// Frames per second (default: `[camera] fps`).
    #[arg(long)]
    fps: Option<f64>,
    /// Stop after this many frames.
    #[arg(long)]
    frames: Option<u64>,
}

fn main_run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let mut camera: CameraConfig = file.section("camera")?;
    if let Some(f) = args.fps {
        camera.fps = f;
    }
    camera.validate().map_err(anyhow::Error::msg)?;
    let source = match args.source {
        Some(s) => s,
        None => camera.source.parse().map_err(anyhow::Error::msg)?,
    };
    if args.common.check_config {
        return Ok(());
    }
    let stats = run(&RunOptions {
        transport,
        camera,
        source,
        max_frames: args.frames,
        config_path: args.common.config.clone(),
    })?;
    args.common.write_stats(&stats)?;
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
