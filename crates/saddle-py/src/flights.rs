//! Flights from Python: `saddle run` (one scenario, its log in memory), `saddle sweep` and
//! `saddle paper`, each calling the saddle-lab function the command line calls.

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use saddle_lab::paper::{run_paper_with, PaperConfig, PaperError, ScenarioBackend};
use saddle_lab::scenario::fly::{fly, RunResult};
use saddle_lab::sim::log::flatten;
use saddle_lab::sweep::command::{self, run_sweep, SweepFailure, SweepRequest};
use saddle_lab::sweep::{Cancel, LockError, ShardRequest, TableFormat};

use crate::problems::serialised;
use crate::{document, errors, limits};

/// Adds the flight functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add(
        "PAPER_ATTACK_BUDGET",
        saddle_lab::paper::PAPER_ATTACK_BUDGET,
    )?;
    m.add_function(wrap_pyfunction!(fly_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(paper, m)?)?;
    Ok(())
}

/// `v` if finite and positive, else a `ValueError` naming the keyword as the command line
/// names its flag.
fn positive(name: &'static str, v: f64) -> PyResult<f64> {
    saddle_core::check::positive(name, v)
        .map_err(|e| PyValueError::new_err(format!("{name} {}", e.problem)))
}

/// `_fly(scenario, duration) -> (columns, data, result)`: the log's column names, its
/// samples (rows × columns, float64, `value` NaN where absent), and `result.json`'s object.
#[pyfunction]
#[pyo3(name = "_fly", signature = (scenario, duration=None, max_memory=None, max_time=None))]
fn fly_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    duration: Option<f64>,
    max_memory: Option<&Bound<'py, PyAny>>,
    max_time: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let limits = limits::limits(max_memory, max_time)?;
    let mut s = document::scenario(scenario)?;
    if let Some(d) = duration {
        positive("duration", d)?;
        s = s
            .with_duration(d)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    }
    let need = saddle_lab::resources::flights(&[&s], 1, "sim.duration");
    limits::check(&s.origin, &need, &limits)?;
    let flight = py.detach(|| fly(&s, None)).map_err(errors::fly)?;
    let result = RunResult::new(&s, &flight);
    let log = &flight.result.log;
    let columns = log.columns();
    let rows: Vec<Vec<f64>> = log
        .rows
        .iter()
        .map(|r| flatten(r, log.with_measured))
        .collect();
    let data = Array2::from_shape_fn((rows.len(), columns.len()), |(i, j)| rows[i][j]);
    let out = (columns, data.into_pyarray(py), serialised(py, &result)?);
    Ok(out.into_pyobject(py)?.into_any())
}

/// `_sweep(file, out, threads, shard, format, resume, force) -> dict`: the sweep's folder,
/// counts, manifest (`sweep.json`) and the line `saddle sweep` prints.
#[pyfunction]
#[pyo3(name = "_sweep", signature = (file, out, threads, shard, format, resume, force, max_memory=None, max_time=None))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    file: &Bound<'py, PyAny>,
    out: Option<PathBuf>,
    threads: usize,
    shard: Option<&str>,
    format: Option<&str>,
    resume: bool,
    force: bool,
    max_memory: Option<&Bound<'py, PyAny>>,
    max_time: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let hooks = limits::Limited(limits::limits(max_memory, max_time)?);
    if resume && force {
        return Err(PyValueError::new_err(
            "resume and force: give one of them (--resume continues the folder's sweep, \
             --force starts it over)",
        ));
    }
    let format = format
        .map(|f| match f {
            "csv" => Ok(TableFormat::Csv),
            "parquet" => Ok(TableFormat::Parquet),
            "both" => Ok(TableFormat::Both),
            other => Err(PyValueError::new_err(format!(
                "format: unknown format `{other}` (expected csv, parquet or both)"
            ))),
        })
        .transpose()?;
    if let Some(f) = format {
        if f.parquet() && !saddle_lab::sweep::PARQUET_SUPPORTED {
            return Err(PyValueError::new_err(format!(
                "--format {}: this binary was built without the `parquet` feature; {}",
                f.as_str(),
                saddle_lab::sweep::PARQUET_BUILD_HINT
            )));
        }
    }
    let shard = shard
        .map(|text| {
            let req: ShardRequest = text
                .parse()
                .map_err(|e| PyValueError::new_err(format!("--shard: {e}")))?;
            req.resolve(|k| std::env::var(k).ok())
                .map(|(s, _)| s)
                .map_err(|e| PyValueError::new_err(format!("--shard: {e}")))
        })
        .transpose()?;
    let name = file.extract::<PathBuf>().map_or_else(
        |_| document::DICT_ORIGIN.to_string(),
        |p| p.display().to_string(),
    );
    let s = document::scenario(file)?;
    let req = SweepRequest {
        file: &name,
        scenario: &s,
        out,
        shard,
        threads,
        format,
        resume,
        force,
    };
    let outcome = interruptible(py, "sweep", |cancel| run_sweep(&req, cancel, &hooks))?
        .map_err(sweep_failure)?;
    if let Some(f) = outcome.failure.clone() {
        return Err(sweep_failure(f));
    }
    let d = PyDict::new(py);
    d.set_item("out", outcome.out.display().to_string())?;
    d.set_item("total", outcome.total)?;
    d.set_item("planned", outcome.planned)?;
    d.set_item("flown", outcome.flown)?;
    d.set_item("from_journal", outcome.from_journal)?;
    d.set_item("summary", outcome.summary())?;
    d.set_item("manifest", serialised(py, &outcome.manifest)?)?;
    Ok(d.into_any())
}

/// Runs `work` on a worker thread while this one, the GIL released between looks, watches
/// for Ctrl-C: a `KeyboardInterrupt` sets the cancellation `work` is given (it stops between
/// runs, as SIGINT stops the command) and is raised once `work` has returned.
fn interruptible<T: Send>(
    py: Python<'_>,
    what: &str,
    work: impl FnOnce(&Cancel) -> T + Send,
) -> PyResult<T> {
    let cancel = Cancel::new();
    let mut interrupt: Option<PyErr> = None;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| work(&cancel));
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(20)));
            if let Err(e) = py.check_signals() {
                cancel.cancel();
                interrupt.get_or_insert(e);
            }
        }
        worker.join()
    });
    let result =
        result.map_err(|_| PyRuntimeError::new_err(format!("the {what}'s thread panicked")))?;
    match interrupt {
        Some(e) => Err(e),
        None => Ok(result),
    }
}

/// A sweep's refusal as a `ValueError`, its failure as a `RuntimeError`.
fn sweep_failure(f: SweepFailure) -> PyErr {
    match f {
        SweepFailure::Input(m) => PyValueError::new_err(m),
        SweepFailure::Runtime(m) | SweepFailure::Interrupted(m) => PyRuntimeError::new_err(m),
    }
}

/// `_paper(out, duration, attenuation_duration, threads, seed, attack_budget) -> dict`:
/// `summary.json`'s object, with the figures written under `figures`.
#[pyfunction]
#[pyo3(name = "_paper")]
fn paper<'py>(
    py: Python<'py>,
    out: PathBuf,
    duration: Option<f64>,
    attenuation_duration: Option<f64>,
    threads: usize,
    seed: Option<u64>,
    attack_budget: usize,
) -> PyResult<Bound<'py, PyAny>> {
    for (name, v) in [
        ("duration", duration),
        ("attenuation_duration", attenuation_duration),
    ] {
        if let Some(v) = v {
            positive(name, v)?;
        }
    }
    let cfg = PaperConfig {
        duration,
        attenuation_duration,
        threads,
        seed,
        attack_budget: (attack_budget > 0).then_some(attack_budget),
    };
    // One writer per folder; a folder that cannot be created is run_paper's to report.
    let _lock = match command::claim(&out) {
        Ok(lock) => Some(lock),
        Err(e @ LockError::Held { .. }) => {
            return Err(PyValueError::new_err(format!(
                "--out {}: {e}; nothing was run: wait for it to end, or give another --out",
                out.display()
            )))
        }
        Err(LockError::Io { .. }) => None,
    };
    let result = interruptible(py, "paper", |cancel| {
        run_paper_with(&cfg, &ScenarioBackend, &out, cancel)
    })?;
    let outcome = result.map_err(|e| match e {
        PaperError::Output { .. } | PaperError::Scenario(_) => PyValueError::new_err(e.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    })?;
    let summary = serialised(py, &outcome.summary)?;
    let figures: Vec<String> = outcome
        .figures
        .iter()
        .flat_map(|w| w.files.iter().map(|p| p.display().to_string()))
        .collect();
    summary.set_item("figures", figures)?;
    Ok(summary)
}
