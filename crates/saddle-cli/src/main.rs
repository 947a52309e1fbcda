//! `saddle`: the command line, a thin layer over `saddle-lab`.
//!
//! Exit codes: 0 success (including a run that finished without converging or that
//! diverged: that is a result, reported in the output), 1 run-time failure (a solver error,
//! a run that could not be built or flown, an output that failed while being written), 2
//! usage or input error (bad arguments, an invalid problem or scenario file, a method that
//! does not apply, an `--out` folder that cannot be written or that holds other outputs,
//! found before anything flies, an `--out` folder that another `saddle` is writing into, or
//! a request whose estimated memory or time is above `--max-memory` or `--max-time`),
//! 130 a sweep stopped by SIGINT (Ctrl-C) and 143 one stopped by SIGTERM (`scancel`, a
//! Kubernetes eviction, `kill`): its finished runs are kept and `--resume` flies the rest.

#![deny(missing_docs)]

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
mod value_check;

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
    #[command(long_about = pretrain::LONG_ABOUT)]
    Pretrain(pretrain::PretrainArgs),
    /// Compare a critic file's value with the rollout return of its own greedy pair at
    /// held-out envelope points (median with its interval over the envelope, worst, the
    /// points under the return).
    ValueCheck(value_check::ValueCheckArgs),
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
    /// Exit code 128 + the signal that stopped the sweep (130 for SIGINT, 143 for SIGTERM):
    /// the message says what was kept and how to go on.
    Interrupted(anyhow::Error),
}

/// The signal that stopped a sweep (0: none yet), for its exit code 128 + signal.
static STOP_SIGNAL: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

/// SIGINT's number (2 on every unix and in Windows' C runtime), the signal of a Ctrl-C.
const SIGINT: i32 = 2;

/// SIGTERM's number (15 on every unix and in Windows' C runtime).
const SIGTERM: i32 = 15;

/// The exit code of a sweep stopped by signal `sig`: 128 + its number, the shell's code for
/// a command ended by it (130 for SIGINT, 143 for SIGTERM), so a scheduler's accounting tells
/// a stopped task from a failed one.
fn stop_code(sig: i32) -> u8 {
    u8::try_from(128 + sig).unwrap_or(u8::MAX)
}

/// The signal's name for messages.
fn signal_name(sig: i32) -> &'static str {
    match sig {
        SIGINT => "SIGINT (Ctrl-C)",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Stops the sweep behind `cancel` on the first signal `sig` (no run starts, the runs in
/// flight finish, the tables are written) and the process at once on the second: the
/// journal already holds every finished run, so nothing is lost but the runs in flight.
fn on_stop_signal(cancel: &saddle_lab::sweep::Cancel, sig: i32) {
    use std::sync::atomic::Ordering;
    if cancel.is_cancelled() {
        eprintln!(
            "\n{} again: stopping now; the journal keeps every finished run",
            signal_name(sig)
        );
        std::process::exit(i32::from(stop_code(sig)));
    }
    STOP_SIGNAL.store(sig, Ordering::SeqCst);
    cancel.cancel();
    eprintln!(
        "\n{}: no new run starts; the runs in flight finish, then the tables are written (a \
         second signal stops at once)",
        signal_name(sig)
    );
}

/// Makes SIGINT (Ctrl-C) and SIGTERM (what `scancel`, Kubernetes and `kill` send before
/// SIGKILL) stop a sweep cleanly, each with its own exit code. A thread reads the signals,
/// so the handler itself only records them.
#[cfg(unix)]
fn cancel_on_signals() -> saddle_lab::sweep::Cancel {
    let cancel = saddle_lab::sweep::Cancel::new();
    let flag = cancel.clone();
    let spawned = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]).and_then(|mut signals| {
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                for sig in signals.forever() {
                    on_stop_signal(&flag, sig);
                }
            })
    });
    if let Err(e) = spawned {
        eprintln!("warning: SIGINT and SIGTERM will stop the sweep at once (no handler: {e})");
    }
    cancel
}

/// Ctrl-C only, where there are no unix signals.
#[cfg(not(unix))]
fn cancel_on_signals() -> saddle_lab::sweep::Cancel {
    let cancel = saddle_lab::sweep::Cancel::new();
    let flag = cancel.clone();
    if let Err(e) = ctrlc::set_handler(move || on_stop_signal(&flag, SIGINT)) {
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
        Command::Sweep(args) => sweep::sweep(&args, &cancel_on_signals()),
        Command::Merge(args) => sweep::merge(&args),
        Command::Scenarios(args) => run::scenarios(&args),
        Command::Pretrain(args) => pretrain::run(&args),
        Command::ValueCheck(args) => value_check::run(&args),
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
            let sig = STOP_SIGNAL.load(std::sync::atomic::Ordering::SeqCst);
            ExitCode::from(stop_code(if sig == 0 { SIGINT } else { sig }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{abbreviated, stop_code, MAX_MESSAGE_LINE, SIGINT, SIGTERM};

    #[test]
    fn signal_numbers_and_exit_codes_are_the_platforms() {
        #[cfg(unix)]
        assert_eq!(
            (SIGINT, SIGTERM),
            (signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM)
        );
        assert_eq!((stop_code(SIGINT), stop_code(SIGTERM)), (130, 143));
    }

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
