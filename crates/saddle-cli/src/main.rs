//! `saddle`: the command line, a thin layer over `saddle-lab`.
//!
//! Exit codes: 0 success (including a run that finished without converging or that
//! diverged: that is a result, reported in the output), 1 run-time failure (a solver error,
//! a run that could not be built or flown, an output that failed while being written), 2
//! usage or input error (bad arguments, an invalid problem or scenario file, a method that
//! does not apply, an `--out` folder that cannot be written or that holds other outputs,
//! found before anything flies), 130 a sweep stopped by Ctrl-C (its finished runs are kept
//! and `--resume` flies the rest).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Writes a report to standard output; a reader that has gone away (`saddle … | head`) is not
/// an error and the command carries on to finish its files. `println!` would panic there.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::report_line(format_args!($($arg)*), false)
    };
}

/// [`out!`] with a newline.
macro_rules! outln {
    () => {
        $crate::report_line(format_args!(""), true)
    };
    ($($arg:tt)*) => {
        $crate::report_line(format_args!($($arg)*), true)
    };
}

/// The body of [`out!`] and [`outln!`]: other write errors go to standard error.
pub(crate) fn report_line(args: std::fmt::Arguments<'_>, newline: bool) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    let r = o
        .write_fmt(args)
        .and_then(|_| if newline { o.write_all(b"\n") } else { Ok(()) });
    if let Err(e) = r {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("warning: standard output: {e}");
        }
    }
}

mod attack;
mod limits;
mod paper;
mod pretrain;
mod run;
mod solve_cmd;
mod suite_cmd;
mod sweep;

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
    /// Fly one scenario file.
    Run(run::RunArgs),
    /// Fly every run of a scenario file's `[sweep]` (or one shard of it) in parallel.
    Sweep(sweep::SweepArgs),
    /// Join the results folders of a sharded sweep.
    Merge(sweep::MergeArgs),
    /// List the shipped scenario files (or print every key with its default).
    Scenarios(run::ScenariosArgs),
    /// Pre-train the deep critic over the mission envelope and write a critic file.
    Pretrain(pretrain::PretrainArgs),
    /// Search the worst finite-energy attack on one scenario's closed loop, beside its
    /// linear (hover) H-infinity bound; writes the attack as a replayable scenario.
    Attack(attack::AttackArgs),
}

/// A failure with its exit code.
pub(crate) enum Failure {
    /// Exit code 2.
    Input(anyhow::Error),
    /// Exit code 1.
    Runtime(anyhow::Error),
    /// Exit code 130 (128 + SIGINT, the shell's code for a command stopped by Ctrl-C): the
    /// message says what was kept and how to go on.
    Interrupted(anyhow::Error),
}

/// Makes the first Ctrl-C stop a sweep cleanly (no run starts, the runs in flight finish, the
/// tables are written) and a second one stop the process at once: the journal already holds
/// every finished run, so nothing is lost but the runs in flight.
fn cancel_on_ctrl_c() -> saddle_lab::sweep::Cancel {
    let cancel = saddle_lab::sweep::Cancel::new();
    let flag = cancel.clone();
    let installed = ctrlc::set_handler(move || {
        if flag.is_cancelled() {
            eprintln!("\ninterrupted again: stopping now; the journal keeps every finished run");
            std::process::exit(130);
        }
        flag.cancel();
        eprintln!(
            "\ninterrupt: no new run starts; the runs in flight finish, then the tables are \
             written (Ctrl-C again stops at once)"
        );
    });
    if let Err(e) = installed {
        eprintln!("warning: Ctrl-C will stop the sweep at once (no handler: {e})");
    }
    cancel
}

/// Longest line of an error message that is printed whole; a longer line (an input echoed
/// back: a megabyte-long name, value or expression) keeps its head, which names the file and
/// the field, and says how much was cut.
const MAX_MESSAGE_LINE: usize = 500;

/// `message` with every line longer than [`MAX_MESSAGE_LINE`] characters cut to that length.
fn abbreviated(message: &str) -> String {
    message
        .lines()
        .map(|line| {
            let n = line.chars().count();
            if n <= MAX_MESSAGE_LINE {
                line.to_string()
            } else {
                let head: String = line.chars().take(MAX_MESSAGE_LINE).collect();
                format!("{head} … ({} more characters)", n - MAX_MESSAGE_LINE)
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(args) => solve_cmd::run(&args),
        Command::Suite(args) => suite_cmd::run(&args),
        Command::Paper(args) => paper::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Sweep(args) => sweep::sweep(&args, &cancel_on_ctrl_c()),
        Command::Merge(args) => sweep::merge(&args),
        Command::Scenarios(args) => run::scenarios(&args),
        Command::Pretrain(args) => pretrain::run(&args),
        Command::Attack(args) => attack::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(e)) => {
            eprintln!("error: {}", abbreviated(&e.to_string()));
            ExitCode::from(2)
        }
        Err(Failure::Runtime(e)) => {
            eprintln!("error: {}", abbreviated(&e.to_string()));
            ExitCode::from(1)
        }
        Err(Failure::Interrupted(e)) => {
            eprintln!("{e}");
            ExitCode::from(130)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{abbreviated, MAX_MESSAGE_LINE};

    #[test]
    fn long_lines_keep_their_head_and_say_what_was_cut() {
        let long = format!("bad.toml: field `name`: {}", "x".repeat(5_000_000));
        let short = "second line stays";
        let out = abbreviated(&format!("{long}\n{short}"));
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(lines[0].starts_with("bad.toml: field `name`: xxx"));
        let cut = long.chars().count() - MAX_MESSAGE_LINE;
        assert!(lines[0].ends_with(&format!("… ({cut} more characters)")));
        assert!(lines[0].chars().count() < MAX_MESSAGE_LINE + 40);
        assert_eq!(lines[1], short);
        assert_eq!(abbreviated("fits"), "fits");
    }
}
