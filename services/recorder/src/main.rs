//! `recorder`: writes the pipeline's frames, detections and poses to an MCAP file.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use graspline_grasp_estimator::RobotConfig;
use graspline_node::{CommonArgs, ConfigFile};
use graspline_recorder::{RecorderConfig, run};
use graspline_transport::Node;
use shared_types::messages::Pose3;

#[derive(Debug, Parser)]
#[command(
    name = "recorder",
    version,
    about = "Records frames, detections and poses to an MCAP file (Foxglove schemas)"
)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// The MCAP file to write (replaced if it exists).
    #[arg(long, required_unless_present = "view")]
    out: Option<PathBuf>,
    /// Serve the same channels live over the Foxglove WebSocket protocol on this loopback
    /// address (e.g. 127.0.0.1:8765), with or without --out.
    #[arg(long, value_name = "ADDR")]
    view: Option<std::net::SocketAddr>,
    /// Overrides `[recorder] every`.
    #[arg(long)]
    every: Option<u64>,
    /// Overrides `[recorder] compression`: zstd, zstd:LEVEL, lz4 or none.
    #[arg(long)]
    compression: Option<String>,
    /// Overrides `[recorder] ring_s`: keep only the last S seconds, written on SIGUSR1 (or a
    /// refused pose with --record-on-refusal).
    #[arg(long, value_name = "S")]
    ring_s: Option<f64>,
    /// Sets `[recorder] record_on_refusal`.
    #[arg(long)]
    record_on_refusal: bool,
}

fn main_run(args: Args) -> anyhow::Result<()> {
    let file = ConfigFile::load(args.common.config.as_deref())?;
    let transport = file.transport(&args.common)?;
    let mut cfg: RecorderConfig = file.section("recorder")?;
    let robot: RobotConfig = file.section("robot")?;
    if let Some(v) = args.every {
        cfg.every = v;
    }
    if let Some(v) = args.compression {
        cfg.compression = v;
    }
    if let Some(v) = args.ring_s {
        cfg.ring_s = v;
    }
    cfg.record_on_refusal |= args.record_on_refusal;
    cfg.validate().map_err(anyhow::Error::msg)?;
    robot.validate().map_err(anyhow::Error::msg)?;
    // A recording that cannot be created is refused before anything starts, not found
    // when the recorder's restarts run out.
    if let Some(out) = &args.out {
        let dir = match out.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            anyhow::bail!(
                "--out {}: the directory {} does not exist",
                out.display(),
                dir.display()
            );
        }
    }
    if let Some(a) = args.view
        && !a.ip().is_loopback()
    {
        anyhow::bail!(
            "--view {a}: the live view serves on a loopback address only (127.0.0.1:PORT); reach it from elsewhere through an SSH tunnel"
        );
    }
    if args.common.check_config {
        return Ok(());
    }
    let t = robot.base_from_camera;
    let mount = Pose3 {
        translation_m: t.translation_m.map(|v| v as f32),
        rotation_xyzw: t.rotation_xyzw.map(|v| v as f32),
    };
    let node = Node::new(&transport, "recorder")?;
    let out = graspline_recorder::Outputs {
        file: args.out.as_deref(),
        view: args.view,
    };
    let stats = run(&node, &cfg, out, mount)?;
    args.common.write_stats(&stats)?;
    if let Some(e) = &stats.write_error {
        let f = args.out.as_deref().unwrap_or(std::path::Path::new("-"));
        anyhow::bail!("recording {} failed: {e}", f.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    graspline_node::run_main(|| main_run(Args::parse()))
}
