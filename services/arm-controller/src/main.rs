//! `arm-controller`: receives grasp poses, reports latency, forwards fresh grasps.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use graspline_arm_controller::{ArmConfig, RunOptions, run};
use graspline_node::{CommonArgs, ConfigFile};
use graspline_transport::Node;

#[derive(Debug, Parser)]
#[command(
    name = "arm-controller",
    version,
    about = "Receives grasp poses, keeps latency histograms, forwards fresh grasps"
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Write every received pose as a JSON line here.
    #[arg(long)]
    poses_out: Option<PathBuf>,
    /// Stop after the pose of this many frames.
    #[arg(long)]
    frames: Option<u64>,
    /// Overrides `[arm] max_pose_age_ms`.
    #[arg(long)]
    max_pose_age_ms: Option<f64>,
    /// Overrides `[arm] min_confidence`.
    #[arg(long)]
    min_confidence: Option<f64>,
    /// Overrides `[arm] report_interval_s`.
    #[arg(long)]
    report_interval_s: Option<f64>,
    /// Overrides `[arm] print_pose_interval_s`.
    #[arg(long)]
    print_pose_interval_s: Option<f64>,
}

fn main_run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let mut cfg: ArmConfig = file.section("arm")?;
    if let Some(v) = args.max_pose_age_ms {
        cfg.max_pose_age_ms = v;
    }
    if let Some(v) = args.report_interval_s {
        cfg.report_interval_s = v;
    }
    if let Some(v) = args.print_pose_interval_s {
        cfg.print_pose_interval_s = v;
    }
    if let Some(v) = args.min_confidence {
        cfg.min_confidence = v;
    }
    // The file and the flags pass the same checks, before anything is created.
    cfg.validate()?;
    if args.common.check_config {
        return Ok(());
    }
    let node = Node::new(&transport, "arm-controller")?;
    let stats = run(
        &node,
        &cfg,
        &RunOptions {
            poses_out: args.poses_out.as_deref(),
            frames: args.frames,
        },
    )?;
    args.common.write_stats(&stats)?;
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
