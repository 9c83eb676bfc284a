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
    /// `sim`, `dir:PATH`, `mcap:FILE` or `driver:CMD` (default: `[camera] source`).
    #[arg(long)]
    source: Option<SourceSpec>,
    /// Overrides `[camera] expect_subscribers` (3 with a recorder).
    #[arg(long)]
    expect_subscribers: Option<usize>,
    /// Overrides `[camera] replay_speed` (an `mcap:` source).
    #[arg(long)]
    replay_speed: Option<f64>,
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
    if let Some(n) = args.expect_subscribers {
        camera.expect_subscribers = n;
    }
    if let Some(r) = args.replay_speed {
        camera.replay_speed = r;
    }
    camera.validate().map_err(anyhow::Error::msg)?;
    if camera.expect_subscribers > transport.frame_subscribers {
        anyhow::bail!(
            "[camera] expect_subscribers = {} but [transport] frame_subscribers = {}",
            camera.expect_subscribers,
            transport.frame_subscribers
        );
    }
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
        SourceSpec::Mcap(p) => {
            let channels = graspline_recording::Recording::open(p)
                .and_then(|r| r.channels())
                .map_err(|e| anyhow::anyhow!("[camera] source mcap:{}: {e}", p.display()))?;
            if !channels.contains_key(graspline_recording::topic::FRAME) {
                anyhow::bail!("[camera] source mcap:{}: no frames recorded", p.display());
            }
        }
        SourceSpec::Driver(_) => {}
    }
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
