//! `saddle paper [--out DIR]`: the paper's experiments end to end.

use crate::Failure;
use anyhow::anyhow;
use saddle_lab::paper::{run_paper, PaperConfig, PaperError, ScenarioBackend, PAPER_ATTACK_BUDGET};
use saddle_lab::sweep::LockError;
use std::path::PathBuf;

/// Arguments of `saddle paper`. Every run is a shipped scenario file (`scenarios/paper/`,
/// embedded); these options override the files' values.
#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    /// Output directory (logs/, figures/, summary.json, report.md).
    #[arg(long, default_value = "out/paper")]
    out: PathBuf,
    /// Mission duration, s (default: the files', 60 s); the metrics window becomes
    /// min(30 s, duration / 2).
    #[arg(long)]
    duration: Option<f64>,
    /// Duration of the attenuation test, s (default: the file's, 30 s).
    #[arg(long)]
    attenuation_duration: Option<f64>,
    /// Threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Seed of every run (default: the files', 2026).
    #[arg(long)]
    seed: Option<u64>,
    /// Flights of the attack study per controller of the comparison (0: no attack study).
    #[arg(long, default_value_t = PAPER_ATTACK_BUDGET)]
    attack_budget: usize,
}

pub fn run(args: &PaperArgs) -> Result<(), Failure> {
    for (name, v) in [
        ("--duration", args.duration),
        ("--attenuation-duration", args.attenuation_duration),
    ] {
        if let Some(v) = v {
            crate::limits::positive(name, v)?;
        }
    }
    let cfg = PaperConfig {
        duration: args.duration,
        attenuation_duration: args.attenuation_duration,
        threads: args.threads,
        seed: args.seed,
        attack_budget: (args.attack_budget > 0).then_some(args.attack_budget),
    };
    // One writer per folder; a folder that cannot be created is run_paper's to report.
    let _lock = match crate::run::claim_out(&args.out) {
        Ok(lock) => Some(lock),
        Err(e @ LockError::Held { .. }) => {
            return Err(Failure::Input(anyhow!(
                "--out {}: {e}; nothing was run: wait for it to end, or give another --out",
                args.out.display()
            )))
        }
        Err(LockError::Io { .. }) => None,
    };
    let outcome = run_paper(&cfg, &ScenarioBackend, &args.out).map_err(|e| match e {
        PaperError::Output { .. } | PaperError::Scenario(_) => Failure::Input(anyhow!(e)),
        other => Failure::Runtime(anyhow!(other)),
    })?;
    let s = &outcome.summary;
    outln!(
        "{:<22} {:<22} {:>9} {:>9} {:>8} {:>10} {:>10}",
        "run",
        "controller",
        "RMS (m)",
        "max (m)",
        "tilt°",
        "att.ratio",
        "status"
    );
    let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.3}"));
    for r in &s.runs {
        let status = if r.error.is_some() {
            "not flown"
        } else if r.diverged {
            "diverged"
        } else if r.crash.is_some() {
            "crashed"
        } else {
            "ok"
        };
        outln!(
            "{:<22} {:<22} {:>9} {:>9} {:>8.1} {:>10} {:>10}",
            r.name,
            r.controller,
            f(r.rms_position_error_m),
            f(r.max_position_error_m),
            r.max_tilt_deg,
            f(r.attenuation_ratio),
            status
        );
    }
    outln!(
        "wrote {} runs, {} figures to {} in {:.1} s on {} threads",
        s.runs.len(),
        outcome.figures.len(),
        outcome.out.display(),
        s.total_wall_time_s,
        s.threads
    );
    Ok(())
}
