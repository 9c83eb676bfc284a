//! `grasp-estimator`: frames + detections in, grasp poses out.

use std::process::ExitCode;

use clap::Parser;
use graspline_grasp_estimator::{EstimatorStageConfig, RobotConfig, run};
use graspline_node::{CommonArgs, ConfigFile};
use graspline_transport::Node;

#[derive(Debug, Parser)]
#[command(
    name = "grasp-estimator",
    version,
    about = "Joins frames and detections, publishes grasp poses"
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main_run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let cfg: EstimatorStageConfig = file.section("estimator")?;
    let robot: RobotConfig = file.section("robot")?;
    let problems: Vec<String> = [cfg.validate(&transport), robot.validate()]
        .into_iter()
        .filter_map(Result::err)
        .collect();
    if !problems.is_empty() {
        anyhow::bail!("{}", problems.join("; "));
    }
    if args.common.check_config {
        return Ok(());
    }
    let node = Node::new(&transport, "grasp-estimator")?;
    let stats = run(&node, &cfg, &robot)?;
    args.common.write_stats(&stats)?;
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
