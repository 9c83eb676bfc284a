//! `detector`: the pipeline's detection process (see the library).

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use graspline_detection::DetectorConfig;
use graspline_detector::{BoxMode, DetectorNode, NodeConfig};
use graspline_node::{CommonArgs, ConfigFile};
use graspline_transport::Node;

#[derive(Debug, Parser)]
#[command(
    name = "detector",
    version,
    about = "Finds drills in each frame and publishes their boxes"
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Overrides `[detector_node] boxes`: `model` (default) or `oracle` (synthetic camera only).
    #[arg(long, value_enum)]
    boxes: Option<BoxMode>,
    /// Overrides `[detector] model_path`.
    #[arg(long)]
    model: Option<std::path::PathBuf>,
}

fn main_run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let mut node_cfg: NodeConfig = file.section("detector_node")?;
    if let Some(b) = args.boxes {
        node_cfg.boxes = b;
    }
    let mut det_cfg: DetectorConfig = file.section("detector")?;
    if let Some(m) = args.model {
        det_cfg.model_path = m;
    }
    det_cfg.validate().map_err(anyhow::Error::msg)?;
    if args.common.check_config {
        if node_cfg.boxes == BoxMode::Model {
            if !det_cfg.model_path.is_file() {
                anyhow::bail!(
                    "[detector] model_path {}: no such file",
                    det_cfg.model_path.display()
                );
            }
            graspline_detection::runtime::locate(det_cfg.runtime_library.as_deref())?;
        }
        return Ok(());
    }
    let mut stage = DetectorNode::new(&node_cfg, &det_cfg).context("loading the detector")?;
    let node = Node::new(&transport, "detector")?;
    graspline_detector::run(&node, &mut stage)?;
    args.common.write_stats(&stage.stats)?;
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
