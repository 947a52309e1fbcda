//! `saddle`: the command line, a thin layer over `saddle-lab`.
//!
//! Exit codes: 0 success (including a run that finished without converging: that is a
//! result, reported in the output), 1 run-time failure (a solver error), 2 usage or input
//! error (bad arguments, invalid problem file, method not applicable or not available).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod paper;
mod solve_cmd;
mod suite_cmd;

/// Online zero-sum-game (H-infinity) learning control with saturated actuators.
#[derive(Debug, Parser)]
#[command(name = "saddle", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one problem file with one method.
    Solve(solve_cmd::SolveArgs),
    /// Run the benchmark suite of built-in problems with known answers.
    Suite(suite_cmd::SuiteArgs),
    /// Run the paper's experiments (Section VI): figures, logs, summary.json, report.md.
    Paper(paper::PaperArgs),
}

/// A failure with its exit code.
pub(crate) enum Failure {
    /// Exit code 2.
    Input(anyhow::Error),
    /// Exit code 1.
    Runtime(anyhow::Error),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(args) => solve_cmd::run(&args),
        Command::Suite(args) => suite_cmd::run(&args),
        Command::Paper(args) => paper::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Runtime(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
