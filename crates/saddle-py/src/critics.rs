//! Critic files from Python: the value check of `saddle value-check`, every rollout returned
//! as arrays, calling the saddle-lab function the command line calls.

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::measure::{check_critics, CheckedCritic, RolloutSettings, ValueErrors};
use saddle_lab::report::markdown::GLOBAL_DISSIPATION_TOLERANCE;

/// Adds the critic-file functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(value_check, m)?)?;
    Ok(())
}

/// `_value_check(critic_file, points, fraction, critics, level, tail_tolerance, max_memory,
/// max_time) -> dict`: for each critic
/// (`plain`, `kinematic`, `unactuated`; `None`: every one the file holds) a dict of the held-out
/// points, the file's critic's and the GARE quadratic's rollouts and summaries.
#[pyfunction]
#[pyo3(name = "_value_check", signature = (critic_file, points, fraction, critics, level, tail_tolerance, max_memory=None, max_time=None))]
#[allow(clippy::too_many_arguments)]
fn value_check<'py>(
    py: Python<'py>,
    critic_file: &str,
    points: usize,
    fraction: f64,
    critics: Option<Vec<String>>,
    level: f64,
    tail_tolerance: f64,
    max_memory: Option<&Bound<'py, PyAny>>,
    max_time: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let limits = crate::limits::limits(max_memory, max_time)?;
    let value = |m: String| PyValueError::new_err(m);
    if points == 0 {
        return Err(value("points must be at least 1".into()));
    }
    if !(fraction > 0.0 && fraction <= 1.0) {
        return Err(value(format!("fraction must be in (0, 1], got {fraction}")));
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(value(format!("level must be in (0, 1), got {level}")));
    }
    if !(tail_tolerance > 0.0 && tail_tolerance < 1.0) {
        return Err(value(format!(
            "tail_tolerance must be in (0, 1), got {tail_tolerance}"
        )));
    }
    let settings = RolloutSettings {
        tail_tolerance,
        ..RolloutSettings::default()
    };
    let file = py
        .detach(|| CriticFile::named(critic_file))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let asked = critics
        .unwrap_or_default()
        .iter()
        .map(|n| {
            CheckedCritic::from_name(n).ok_or_else(|| {
                value(format!(
                    "critic: unknown critic `{n}` (expected plain, kinematic or unactuated)"
                ))
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let critics = CheckedCritic::select(&file, &asked)
        .map_err(|e| value(format!("critic: {critic_file} {e}")))?;
    let need = saddle_lab::resources::value_check(
        points,
        critics.len(),
        rayon::current_num_threads(),
        "points",
    );
    crate::limits::check(critic_file, &need, &limits)?;
    let checks = py
        .detach(|| check_critics(&file, &critics, fraction, points, &settings, &|| {}))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = PyDict::new(py);
    for (critic, check) in checks {
        let d = PyDict::new(py);
        let n = check.points.len();
        let e0 = Array2::from_shape_fn((n, 12), |(i, j)| check.points[i][j]);
        d.set_item("points", e0.into_pyarray(py))?;
        for (prefix, errors) in [("", &check.critic), ("gare_", &check.gare)] {
            summary(py, &d, prefix, errors, level)?;
        }
        out.set_item(critic.name(), d)?;
    }
    Ok(out)
}

/// `predicted`, `returned` (`inf` where the rollout left the game's domain), `median`,
/// `interval` (`None` with too few points), `worst`, `diverged` and `under`, each key after
/// `prefix`.
fn summary<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    prefix: &str,
    e: &ValueErrors,
    level: f64,
) -> PyResult<()> {
    let column = |f: fn(&saddle_lab::pretrain::measure::Rollout) -> f64| {
        e.rollouts
            .iter()
            .map(f)
            .collect::<Vec<f64>>()
            .into_pyarray(py)
    };
    d.set_item(format!("{prefix}predicted"), column(|r| r.predicted))?;
    d.set_item(format!("{prefix}returned"), column(|r| r.actual))?;
    d.set_item(format!("{prefix}median"), e.median)?;
    d.set_item(
        format!("{prefix}interval"),
        e.median_interval(level).map(|[lo, hi]| (lo, hi)),
    )?;
    d.set_item(format!("{prefix}worst"), e.worst)?;
    d.set_item(format!("{prefix}diverged"), e.diverged)?;
    d.set_item(
        format!("{prefix}under"),
        e.under(GLOBAL_DISSIPATION_TOLERANCE),
    )?;
    Ok(())
}
