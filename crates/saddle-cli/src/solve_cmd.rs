//! `saddle solve FILE --method M [--seed S] [--json]`.

use crate::Failure;
use anyhow::anyhow;
use saddle_lab::problem::Problem;
use saddle_lab::solve::{solve, Method, Solution, SolveOptions};
use std::path::PathBuf;

/// Arguments of `saddle solve`.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Problem file (TOML).
    file: PathBuf,
    /// riccati | pi | online | online-paper | online-sync
    #[arg(long, short, value_parser = parse_method)]
    method: Method,
    /// Seed of the online methods.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    limits: crate::limits::LimitArgs,
}

fn parse_method(s: &str) -> Result<Method, saddle_lab::solve::UnknownMethod> {
    s.parse()
}

pub fn run(args: &SolveArgs) -> Result<(), Failure> {
    let problem = Problem::from_file(&args.file).map_err(|e| Failure::Input(e.into()))?;
    let origin = args.file.display().to_string();
    let estimate = saddle_lab::resources::solve(&problem, args.method)
        .map_err(|e| Failure::Input(anyhow!("{origin}: {e}")))?;
    args.limits.check(&origin, &estimate)?;
    let sol = solve(&problem, args.method, &SolveOptions { seed: args.seed }).map_err(|e| {
        // The method's message names the key or the state; the file says where.
        let named = anyhow!("{}: {e}", args.file.display());
        if e.is_input_error() {
            Failure::Input(named)
        } else {
            Failure::Runtime(named)
        }
    })?;
    if args.json {
        let text = serde_json::to_string_pretty(&sol)
            .map_err(|e| Failure::Runtime(anyhow!("cannot write JSON: {e}")))?;
        outln!("{text}");
    } else {
        out!("{}", summary(&sol));
    }
    Ok(())
}

fn summary(s: &Solution) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{} / {}: {} ({:.3} s)",
        s.problem, s.method, s.status, s.wall_time_s
    );
    if let Some(seed) = s.seed {
        let _ = writeln!(o, "  seed {seed}");
    }
    if let Some(from) = s.initial_policy {
        let _ = writeln!(o, "  initial policy: {from}");
    }
    let _ = writeln!(
        o,
        "  residual {:.3e}, HJI residual {:.3e}",
        s.residual, s.hji_residual
    );
    if let Some(e) = s.rel_error {
        let _ = write!(o, "  relative weight error vs answer {e:.3e}");
        if let Some(e0) = s.initial_rel_error {
            let _ = write!(o, " (initial {e0:.3e})");
        }
        let _ = writeln!(o);
    }
    if let Some(g) = s.gamma_star {
        let _ = writeln!(o, "  gamma* = {g:.6}");
    }
    if !s.diagnostics.is_empty() {
        let d: Vec<String> = s
            .diagnostics
            .iter()
            .map(|(k, v)| format!("{k} {v:.4e}"))
            .collect();
        let _ = writeln!(o, "  diagnostics: {}", d.join(", "));
    }
    let width = s.basis.iter().map(String::len).max().unwrap_or(0);
    let _ = writeln!(o, "  weights:");
    for (name, w) in s.basis.iter().zip(&s.weights) {
        let _ = writeln!(o, "    {name:<width$}  {w:>12.6}");
    }
    o
}
