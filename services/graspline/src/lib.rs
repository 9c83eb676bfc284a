//! The `graspline` command: one binary, one subcommand per job.
//!
//! `main` parses the flags and calls [`run`]; each subcommand lives in its own module under
//! `cmd/` and turns validated options into library calls.

mod cmd;

use clap::{Parser, Subcommand};

pub use cmd::bench::BenchArgs;
pub use cmd::eval::EvalArgs;
pub use cmd::run::RunArgs;
pub use cmd::sim::SimArgs;

#[derive(Debug, Parser)]
#[command(
    name = "graspline",
    version,
    about = "Depth camera to drill grasp poses, in real time"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render synthetic RGB-D frames with ground truth into a frame directory, or a preview sheet.
    Sim(SimArgs),
    /// Grasp accuracy by the paper's equations, beside the paper's Tables 3-6.
    Eval(EvalArgs),
    /// Drill detector recall, IoU and false positives against ground-truth boxes.
    DetectEval(cmd::detect_eval::DetectEvalArgs),
    /// Per frame of a frame directory: an overlay PNG (detector boxes, truth, grasp, outcome),
    /// the box's points as a PLY coloured by the estimator's roles, and a summary.json.
    Inspect(cmd::inspect::InspectArgs),
    /// A recording (`graspline run --record`) to a frame directory, or a frame directory to
    /// a recording.
    Convert(cmd::convert::ConvertArgs),
    /// Plots (SVG): per-stage latency CDFs and latency over time from a recording,
    /// per-stage percentiles from a `bench --json` report, error distributions and the
    /// confidence reliability curve from an `eval --json` report.
    Plot(cmd::plot::PlotArgs),
    /// The streaming pipeline: camera-ingest, detector, grasp-estimator and arm-controller
    /// as supervised processes over iceoryx2 shared memory. No arguments: the demo.
    Run(RunArgs),
    /// The pipeline on pre-rendered synthetic frames, with latency percentiles, CPU and
    /// memory per process, and a Unix-socket baseline, written as JSON.
    Bench(BenchArgs),
    /// Runs the pipeline and injects faults (kill -9 of each stage and of the supervisor,
    /// SIGSTOP/SIGCONT, a second publisher, a driver on another clock, a 10x burst,
    /// a frame-size change); reports per fault what reached the arm.
    Chaos(cmd::chaos::ChaosArgs),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Sim(args) => cmd::sim::run(&args),
        Command::Eval(args) => cmd::eval::run(&args),
        Command::Run(args) => cmd::run::run(&args),
        Command::Bench(args) => cmd::bench::run(&args),
        Command::DetectEval(args) => cmd::detect_eval::run(&args),
        Command::Inspect(args) => cmd::inspect::run(&args),
        Command::Convert(args) => cmd::convert::run(&args),
        Command::Plot(args) => cmd::plot::run(&args),
        Command::Chaos(args) => cmd::chaos::run(&args),
    }
}

/// Logs go to stderr; `RUST_LOG` sets the level (default: warnings only).
pub fn init_tracing() {
    graspline_node::init_tracing_with_default("warn");
}
