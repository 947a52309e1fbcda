//! The parallel runner: any "run one scenario → one result row" function over many runs.
//!
//! Runs are independent and seeded by their own scenario, so running them on a rayon pool of
//! any size gives the same rows in the same order (results are collected by index). A run
//! that panics becomes a `failed` row with the panic message; a diverging run is a
//! `diverged` row and one into the ground a `crashed` row. Either way the sweep carries on. A [`Cancel`] flag stops it between runs:
//! no run starts once it is set, and the runs in flight finish.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use super::PlannedRun;
use crate::sim::SimStatus;

/// How a run ended; serialized (in the journal) as [`RunStatus::as_str`] spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// It ran to its end time.
    Completed,
    /// A divergence check fired (the diagnostic says which, when and where).
    Diverged,
    /// The vehicle hit the ground faster than the touchdown speed (the diagnostic says when
    /// and how fast).
    Crashed,
    /// It could not run (a build error at run time, or a panic).
    Failed,
}

impl RunStatus {
    /// `completed`, `diverged`, `crashed` or `failed`, as in the results table.
    pub fn as_str(&self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::Diverged => "diverged",
            RunStatus::Crashed => "crashed",
            RunStatus::Failed => "failed",
        }
    }

    /// The inverse of [`RunStatus::as_str`].
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "completed" => Some(RunStatus::Completed),
            "diverged" => Some(RunStatus::Diverged),
            "crashed" => Some(RunStatus::Crashed),
            "failed" => Some(RunStatus::Failed),
            _ => None,
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The result of one run: its status, a diagnostic, and one value per metric column
/// (`NaN` where a metric is not available, e.g. after divergence).
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// How it ended.
    pub status: RunStatus,
    /// Empty when completed; otherwise what happened (check, time, state).
    pub diagnostic: String,
    /// Values in the order of [`RunOne::metric_names`].
    pub metrics: Vec<f64>,
}

/// Where a run may write its files.
#[derive(Clone, Debug)]
pub struct RunContext {
    /// Folder for this run's log (`<out>/logs`), or `None` to write nothing.
    pub log_dir: Option<PathBuf>,
}

/// One result row: the run's identity and parameters, its outcome, and its wall time (kept
/// out of the results table so that table is byte-identical between machines).
#[derive(Clone, Debug, PartialEq)]
pub struct RunRecord {
    /// Index in the full sweep.
    pub index: usize,
    /// Run identifier.
    pub id: String,
    /// Seed.
    pub seed: u64,
    /// Parameters (path, value).
    pub params: Vec<(String, toml::Value)>,
    /// The outcome.
    pub outcome: RunOutcome,
    /// Wall-clock time of the run (s).
    pub wall_time_s: f64,
}

/// Runs one scenario. Implementations must be deterministic in the run's scenario (its seed
/// included) and must not panic on any validated scenario (a panic is still caught).
pub trait RunOne: Sync {
    /// Names of the metric columns, in order.
    fn metric_names(&self) -> Vec<String>;
    /// Runs `run`, writing its log under `ctx.log_dir` if given.
    fn run(&self, run: &PlannedRun, ctx: &RunContext) -> RunOutcome;
}

/// A flag that stops a sweep between runs (set from a signal handler, or when the journal
/// of finished runs cannot be written). Clones share the flag.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A flag not set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the flag: no run starts after this; runs in flight finish.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether [`Cancel::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// Runs every run on a pool of `threads` threads (0: rayon's default, one per core), calling
/// `on_done` after each (from the worker thread, in completion order), and returns the
/// records in index order.
pub fn run_all<R: RunOne + ?Sized>(
    runs: &[PlannedRun],
    runner: &R,
    ctx: &RunContext,
    threads: usize,
    on_done: &(dyn Fn(&RunRecord) + Sync),
) -> Result<Vec<RunRecord>, rayon::ThreadPoolBuildError> {
    run_until(runs, runner, ctx, threads, &Cancel::new(), on_done)
}

/// [`run_all`], stopping when `cancel` is set: a run checks the flag before it starts and is
/// skipped if it is set, so the records returned (in index order) are the runs that were
/// flown, every one to its end.
pub fn run_until<R: RunOne + ?Sized>(
    runs: &[PlannedRun],
    runner: &R,
    ctx: &RunContext,
    threads: usize,
    cancel: &Cancel,
    on_done: &(dyn Fn(&RunRecord) + Sync),
) -> Result<Vec<RunRecord>, rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let n_metrics = runner.metric_names().len();
    let records: Vec<Option<RunRecord>> = pool.install(|| {
        runs.par_iter()
            .with_max_len(1)
            .map(|run| {
                if cancel.is_cancelled() {
                    return None;
                }
                let start = Instant::now();
                let outcome = catch_unwind(AssertUnwindSafe(|| runner.run(run, ctx)))
                    .unwrap_or_else(|panic| {
                        let msg = panic
                            .downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| panic.downcast_ref::<String>().cloned())
                            .unwrap_or_else(|| "unknown panic".into());
                        RunOutcome {
                            status: RunStatus::Failed,
                            diagnostic: format!("panic: {msg}"),
                            metrics: vec![f64::NAN; n_metrics],
                        }
                    });
                let mut outcome = outcome;
                outcome.metrics.resize(n_metrics, f64::NAN);
                let record = RunRecord {
                    index: run.index,
                    id: run.id.clone(),
                    seed: run.seed,
                    params: run.params.clone(),
                    outcome,
                    wall_time_s: start.elapsed().as_secs_f64(),
                };
                on_done(&record);
                Some(record)
            })
            .collect()
    });
    Ok(records.into_iter().flatten().collect())
}

/// The runner of real scenarios: flies each run with [`crate::scenario::fly::fly`], writing
/// its log under the context's log folder. Build failures become `failed` rows.
#[derive(Clone, Copy, Debug, Default)]
pub struct FlightRunner;

impl RunOne for FlightRunner {
    fn metric_names(&self) -> Vec<String> {
        crate::scenario::fly::METRIC_COLUMNS
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn run(&self, run: &PlannedRun, ctx: &RunContext) -> RunOutcome {
        let n = crate::scenario::fly::METRIC_COLUMNS.len();
        match crate::scenario::fly::fly(&run.scenario, ctx.log_dir.as_deref()) {
            Ok(f) => RunOutcome {
                status: match f.result.status {
                    SimStatus::Completed => RunStatus::Completed,
                    SimStatus::Diverged { .. } => RunStatus::Diverged,
                    SimStatus::Crashed { .. } => RunStatus::Crashed,
                },
                diagnostic: f.diagnostic(),
                metrics: f.metric_values(),
            },
            Err(e) => RunOutcome {
                status: RunStatus::Failed,
                diagnostic: e.to_string(),
                metrics: vec![f64::NAN; n],
            },
        }
    }
}
