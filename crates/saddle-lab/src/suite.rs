//! `saddle suite`: every built-in problem with a known answer, every method that applies,
//! the online methods over many seeds, success rate and relative weight error per row.
//!
//! Success of one run = the method reports convergence AND `‖W - W*‖/‖W*‖ <=`
//! [`SuiteOptions::tolerance`] (default 1 %). The suite measures accuracy, so an online
//! run is the fixed-step RK4 run to its full duration unless the problem's `[online]`
//! table says otherwise: `saddle solve` stops at convergence by default, with errors near
//! the criteria's `1e-5` settle tolerance instead of the flow's limit. Seeds run in parallel (rayon); each seed's
//! randomness comes only from its own seeded ChaCha stream, so rows are reproducible
//! whatever the thread count.

use crate::problem::linear::weights_from_p;
use crate::problem::{
    Answer, LinearProblem, OnlineIntegrator, OnlineSettings, OnlineStop, PiSettings, Problem,
    ProblemKind,
};
use crate::solve::{solve, Method, Solution, SolveError, SolveOptions};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use saddle_core::system::LinearSystem;
use serde::Serialize;
use std::time::Instant;

/// The shipped problem files (repository folder `problems/`), embedded at compile time.
pub const BUILTIN: [(&str, &str); 6] = [
    (
        "problems/vl2010_linear.toml",
        include_str!("../../../problems/vl2010_linear.toml"),
    ),
    (
        "problems/vl2012_zero_sum.toml",
        include_str!("../../../problems/vl2012_zero_sum.toml"),
    ),
    (
        "problems/vl2010_nonlinear.toml",
        include_str!("../../../problems/vl2010_nonlinear.toml"),
    ),
    (
        "problems/matlab_care.toml",
        include_str!("../../../problems/matlab_care.toml"),
    ),
    (
        "problems/vl2012_nonlinear_zero_sum.toml",
        include_str!("../../../problems/vl2012_nonlinear_zero_sum.toml"),
    ),
    (
        "problems/converse_hji_oscillator.toml",
        include_str!("../../../problems/converse_hji_oscillator.toml"),
    ),
];

/// Parses the embedded problems.
///
/// # Panics
/// If an embedded file is invalid: a build defect, caught by this crate's tests.
pub fn builtin_problems() -> Vec<Problem> {
    BUILTIN
        .iter()
        .map(|(file, text)| {
            Problem::from_toml(text, file).unwrap_or_else(|e| panic!("embedded problem: {e}"))
        })
        .collect()
}

/// Options of a suite run.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteOptions {
    /// Seeds per online method (default 20); seeds are `0..seeds`.
    pub seeds: u64,
    /// Methods to run (default: all); each still runs only where it applies.
    pub methods: Vec<Method>,
    /// Relative weight error counted as success (default 0.01).
    pub tolerance: f64,
}

impl Default for SuiteOptions {
    fn default() -> Self {
        Self {
            seeds: 20,
            methods: Method::ALL.to_vec(),
            tolerance: 0.01,
        }
    }
}

/// One problem x method row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SuiteRow {
    /// Problem name.
    pub problem: String,
    /// Method.
    pub method: Method,
    /// Runs made (1 for deterministic methods, the seed count for online ones); a run that
    /// ends in an error counts as a failure and its message is in [`SuiteRow::errors`].
    pub seeds: u64,
    /// Successful runs.
    pub successes: u64,
    /// `successes / seeds` (0 when no run was made).
    pub success_rate: f64,
    /// Largest relative weight error over the runs (`null` when no run finished or a run
    /// ended with non-finite weights, see [`SuiteRow::non_finite`]).
    pub max_rel_error: Option<f64>,
    /// Median relative weight error.
    pub median_rel_error: Option<f64>,
    /// Largest relative error of the initial weights (online methods).
    pub max_initial_rel_error: Option<f64>,
    /// Largest [`Solution::hji_residual`].
    pub max_hji_residual: Option<f64>,
    /// Runs that reported convergence.
    pub converged: u64,
    /// Runs whose final weights contain NaN or infinity (their errors count as infinite,
    /// which JSON writes as `null` in the max/median fields).
    pub non_finite: u64,
    /// Wall-clock time of the row (s).
    pub wall_time_s: f64,
    /// Why runs failed to produce a solution (distinct messages).
    pub errors: Vec<String>,
    /// Statuses of up to three unsuccessful runs (`seed N: status`), for diagnosis.
    pub failures: Vec<String>,
}

fn finite_max(v: impl Iterator<Item = f64>) -> Option<f64> {
    v.fold(None, |acc: Option<f64>, x| {
        // A NaN error is the worst outcome: report it as infinity (JSON has no NaN).
        let x = if x.is_nan() { f64::INFINITY } else { x };
        Some(acc.map_or(x, |a| a.max(x)))
    })
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// The suite's run of `problem` by an online method: it runs to the horizon with RK4 unless the file
/// says otherwise (module docs).
fn to_horizon(problem: &Problem) -> Problem {
    let mut to_horizon = problem.clone();
    to_horizon.online.stop.get_or_insert(OnlineStop::Horizon);
    if to_horizon.online.learner.run.step.is_none() {
        to_horizon
            .online
            .integrator
            .get_or_insert(OnlineIntegrator::Rk4);
    }
    to_horizon
}

/// Why one run of a row has no solution; a row lists each distinct message once.
#[derive(Debug, thiserror::Error)]
enum RunError {
    /// The solver panicked (a solver bug).
    #[error("seed {seed}: internal error (panic): {message}")]
    Panic {
        /// The run's seed.
        seed: u64,
        /// The panic's message.
        message: String,
    },
    /// The solve refused the input or failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// One solve; a panic (a solver bug) is recorded as that run's error instead of taking the
/// whole suite down: a benchmark harness must report every row.
fn one_run(problem: &Problem, method: Method, seed: u64) -> Result<Solution, RunError> {
    match std::panic::catch_unwind(|| solve(problem, method, &SolveOptions { seed })) {
        Ok(r) => Ok(r?),
        Err(p) => Err(RunError::Panic {
            seed,
            message: p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into()),
        }),
    }
}

/// Runs one problem with one method over the seeds and summarises.
pub fn run_row(problem: &Problem, method: Method, opts: &SuiteOptions) -> SuiteRow {
    let start = Instant::now();
    let seeds = if method.is_seeded() { opts.seeds } else { 1 };
    // The [online] table's integrator and stop are the online learners' (online-sync has
    // its own fixed horizon and refuses [online] keys).
    let problem = &if matches!(method, Method::Online | Method::OnlinePaper) {
        to_horizon(problem)
    } else {
        problem.clone()
    };
    let results: Vec<Result<Solution, RunError>> = (0..seeds)
        .into_par_iter()
        .map(|seed| one_run(problem, method, seed))
        .collect();
    summarize(&problem.name, method, results, start, opts)
}

/// Runs `method` once on each problem of a family (seed = the problem's index), as
/// [`run_row`] runs one seed, and summarises them as one row named `name`.
pub fn run_family_row(
    name: &str,
    problems: &[Problem],
    method: Method,
    opts: &SuiteOptions,
) -> SuiteRow {
    let start = Instant::now();
    let results: Vec<Result<Solution, RunError>> = problems
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            // As in run_row: the horizon keys are the online learners' (online-sync refuses
            // [online] keys).
            if matches!(method, Method::Online | Method::OnlinePaper) {
                one_run(&to_horizon(p), method, i as u64)
            } else {
                one_run(p, method, i as u64)
            }
        })
        .collect();
    summarize(name, method, results, start, opts)
}

fn summarize(
    name: &str,
    method: Method,
    results: Vec<Result<Solution, RunError>>,
    start: Instant,
    opts: &SuiteOptions,
) -> SuiteRow {
    let seeds = results.len() as u64;
    let mut errors: Vec<String> = Vec::new();
    let mut sols = Vec::new();
    for r in results {
        match r {
            Ok(s) => sols.push(s),
            Err(e) => {
                let msg = e.to_string();
                if !errors.contains(&msg) {
                    errors.push(msg);
                }
            }
        }
    }
    let runs = seeds;
    let rel: Vec<f64> = sols.iter().filter_map(|s| s.rel_error).collect();
    let successes = sols
        .iter()
        .filter(|s| s.converged && s.rel_error.is_some_and(|e| e <= opts.tolerance))
        .count() as u64;
    SuiteRow {
        problem: name.to_string(),
        method,
        seeds: runs,
        successes,
        success_rate: if runs > 0 {
            successes as f64 / runs as f64
        } else {
            0.0
        },
        max_rel_error: finite_max(rel.iter().copied()),
        median_rel_error: median(
            rel.iter()
                .map(|e| if e.is_nan() { f64::INFINITY } else { *e })
                .collect(),
        ),
        max_initial_rel_error: finite_max(sols.iter().filter_map(|s| s.initial_rel_error)),
        max_hji_residual: finite_max(sols.iter().map(|s| s.hji_residual)),
        converged: sols.iter().filter(|s| s.converged).count() as u64,
        non_finite: sols
            .iter()
            .filter(|s| s.weights.iter().any(|w| !w.is_finite()))
            .count() as u64,
        wall_time_s: start.elapsed().as_secs_f64(),
        errors,
        failures: sols
            .iter()
            .filter(|s| !(s.converged && s.rel_error.is_some_and(|e| e <= opts.tolerance)))
            .take(3)
            .map(|s| match s.seed {
                Some(seed) => format!("seed {seed}: {}", s.status),
                None => s.status.to_string(),
            })
            .collect(),
    }
}

/// Runs every problem that has an answer with every applicable method in `opts.methods`.
pub fn run_suite(problems: &[Problem], opts: &SuiteOptions) -> Vec<SuiteRow> {
    let mut rows = Vec::new();
    for p in problems.iter().filter(|p| p.answer.is_some()) {
        for &m in &opts.methods {
            if m.not_applicable(p).is_none() {
                rows.push(run_row(p, m, opts));
            }
        }
    }
    rows
}

/// Name of the random-games row of the suite.
pub const RANDOM_GAMES: &str = "random-games";

/// `count` seeded random linear zero-sum games that no shipped file describes, each with its
/// GARE solution as the answer: `n` from 2 to 8, `A` with entries in [-1.5, 1.5] shifted by a
/// random multiple of `I` in [-3, 0.5] (so many open loops are unstable), dense `B` and `D`,
/// `Q = MᵀM + 0.1 I`, `R = NᵀN + 0.5 I`, and `γ` drawn in `[1.2 γ*, 3 γ*]`. The answers are
/// the Riccati solver's, so the `riccati` row checks only that it runs; the row exists for
/// policy iteration (which must find its own admissible start) and the online methods.
/// Draws whose γ* or GARE cannot be computed are skipped (none in the first 200).
pub fn random_games(count: usize) -> Vec<Problem> {
    let rm = |rng: &mut ChaCha8Rng, r: usize, c: usize, s: f64| {
        DMatrix::from_fn(r, c, |_, _| s * rng.random_range(-1.0..1.0))
    };
    (0..count as u64)
        .filter_map(|seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            let n = rng.random_range(2..=8usize);
            let m = rng.random_range(1..=n);
            let p = rng.random_range(1..=n);
            let shift = rng.random_range(-3.0..0.5);
            let a = rm(&mut rng, n, n, 1.5) + DMatrix::identity(n, n) * shift;
            let b = rm(&mut rng, n, m, 1.0);
            let d = rm(&mut rng, n, p, 1.0);
            let mq = rm(&mut rng, n, n, 1.0);
            let q = mq.transpose() * &mq + DMatrix::identity(n, n) * 0.1;
            let nr = rm(&mut rng, m, m, 1.0);
            let r = nr.transpose() * &nr + DMatrix::identity(m, m) * 0.5;
            let star = crate::riccati::gamma_star(&a, &b, &d, &q, &r).ok()?.gamma;
            let gamma = star * rng.random_range(1.2..3.0);
            let sol = crate::riccati::gare(&a, &b, &d, &q, &r, gamma).ok()?;
            let x0 = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
            Some(Problem {
                name: format!("{RANDOM_GAMES}-{seed}"),
                file: format!("{RANDOM_GAMES} (seed {seed})"),
                description: None,
                kind: ProblemKind::Linear(LinearProblem {
                    states: (1..=n).map(|i| format!("x{i}")).collect(),
                    system: LinearSystem { a, b, d },
                    q,
                    r,
                    gamma: Some(gamma),
                    x0: Some(x0),
                }),
                online: OnlineSettings::default(),
                pi: PiSettings::default(),
                answer: Some(Answer {
                    weights: weights_from_p(&sol.p),
                    p: Some(sol.p),
                    gamma_star: Some(star),
                    source: Some("GARE (saddle's Riccati solver)".into()),
                }),
            })
        })
        .collect()
}
