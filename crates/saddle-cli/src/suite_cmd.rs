//! `saddle suite [--json] [--seeds N] [--method M]...`.

use crate::Failure;
use anyhow::anyhow;
use saddle_lab::solve::Method;
use saddle_lab::suite::{
    builtin_problems, random_games, run_family_row, run_suite, SuiteOptions, SuiteRow, RANDOM_GAMES,
};

/// Arguments of `saddle suite`.
#[derive(Debug, clap::Args)]
pub struct SuiteArgs {
    /// Seeds per online method.
    #[arg(long, default_value_t = 20)]
    seeds: u64,
    /// Restrict to these methods (repeatable); default all.
    #[arg(long = "method", value_parser = |s: &str| s.parse::<Method>())]
    methods: Vec<Method>,
    /// Restrict to problems whose name contains this text (repeatable).
    #[arg(long = "problem")]
    problems: Vec<String>,
    /// Success threshold on the relative weight error.
    #[arg(long, default_value_t = 0.01)]
    tolerance: f64,
    /// Print a JSON list of rows instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &SuiteArgs) -> Result<(), Failure> {
    if args.seeds == 0 {
        return Err(Failure::Input(anyhow!("--seeds must be at least 1")));
    }
    crate::limits::positive("--tolerance", args.tolerance)?;
    let mut problems = builtin_problems();
    let selected = |name: &str| {
        args.problems.is_empty() || args.problems.iter().any(|s| name.contains(s.as_str()))
    };
    let with_random = selected(RANDOM_GAMES);
    if !args.problems.is_empty() {
        problems.retain(|p| selected(&p.name));
        if problems.is_empty() && !with_random {
            return Err(Failure::Input(anyhow!(
                "no built-in problem matches {:?}",
                args.problems
            )));
        }
    }
    let opts = SuiteOptions {
        seeds: args.seeds,
        methods: if args.methods.is_empty() {
            Method::ALL.to_vec()
        } else {
            args.methods.clone()
        },
        tolerance: args.tolerance,
    };
    let mut rows = run_suite(&problems, &opts);
    if with_random {
        // Games no shipped file describes (saddle_lab::suite::random_games), one run each:
        // the deterministic methods always, the online ones (2.6 s for 50 games) when the
        // row is asked for by name.
        let games = random_games(RANDOM_GAMES_COUNT);
        let name = format!("{RANDOM_GAMES} ({})", games.len());
        let by_name = args
            .problems
            .iter()
            .any(|s| RANDOM_GAMES.contains(s.as_str()));
        for &m in &opts.methods {
            if (by_name || !m.is_seeded()) && games.iter().all(|g| m.not_applicable(g).is_none()) {
                rows.push(run_family_row(&name, &games, m, &opts));
            }
        }
    }
    if args.json {
        let text = serde_json::to_string_pretty(&rows)
            .map_err(|e| Failure::Runtime(anyhow!("cannot write JSON: {e}")))?;
        outln!("{text}");
    } else {
        out!("{}", table(&rows, args.tolerance));
    }
    Ok(())
}

/// Random games in the suite's random-games row.
const RANDOM_GAMES_COUNT: usize = 50;

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.2e}"))
}

fn table(rows: &[SuiteRow], tol: f64) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{:<28} {:<13} {:>5} {:>8} {:>10} {:>10} {:>10} {:>9}",
        "problem", "method", "runs", "success", "max err", "median", "max init", "time s"
    );
    for r in rows {
        let _ = writeln!(
            o,
            "{:<28} {:<13} {:>5} {:>7.0}% {:>10} {:>10} {:>10} {:>9.3}",
            r.problem,
            r.method.name(),
            r.seeds,
            100.0 * r.success_rate,
            fmt_opt(r.max_rel_error),
            fmt_opt(r.median_rel_error),
            fmt_opt(r.max_initial_rel_error),
            r.wall_time_s
        );
        for e in r.errors.iter().chain(&r.failures) {
            let _ = writeln!(o, "    {e}");
        }
    }
    let _ = writeln!(o, "success = converged and relative weight error <= {tol}");
    o
}
