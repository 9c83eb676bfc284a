use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    graspline::init_tracing();
    match graspline::run(graspline::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
