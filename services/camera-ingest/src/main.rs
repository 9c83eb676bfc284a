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
    if let Some(s) = &args.source {
        // The source in effect is what gets checked.
        camera.source = s.to_string();
    }
    camera.validate().map_err(anyhow::Error::msg)?;
    let source: SourceSpec = camera.source.parse().map_err(anyhow::Error::msg)?;
    if args.common.check_config {
        check_source(&source, &args.common)?;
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

/// What `--check-config` can know of the source without starting it: a frame directory opens,
/// and the synthetic camera accepts its `[sim_camera]` section.
fn check_source(source: &SourceSpec, common: &CommonArgs) -> anyhow::Result<()> {
    match source {
        SourceSpec::Dir(p) => {
            graspline_framedir::FrameDir::open(p)
                .map_err(|e| anyhow::anyhow!("[camera] source dir:{}: {e}", p.display()))?;
        }
        SourceSpec::Sim => {
            let exe = graspline_assets::sibling_binary("sim-camera")?;
            let mut c = std::process::Command::new(exe);
            c.arg("--check-config").env("NO_COLOR", "1");
            if let Some(cfg) = &common.config {
                c.arg("--config").arg(cfg);
            }
            let out = c.output()?;
            if !out.status.success() {
                let err = String::from_utf8_lossy(&out.stderr);
                let msg = graspline_node::log_message(err.lines().last().unwrap_or(""));
                anyhow::bail!("sim-camera: {msg}");
            }
        }
        SourceSpec::Driver(_) => {}
    }
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
