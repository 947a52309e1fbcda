//! `saddle solve` from Python: a problem (path or dict) solved by one method, its result the
//! object `saddle solve --json` prints (`saddle_lab::solve::Solution`'s serialisation, the
//! one definition both share).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use saddle_lab::problem::Problem;
use saddle_lab::resources::Limits;
use saddle_lab::solve::{self, Method, SolveOptions};

use crate::{document, errors};

/// Adds the solve function to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_problem, m)?)?;
    Ok(())
}

/// A JSON value as plain Python objects (dict, list, str, float, int, bool, None). Numbers
/// keep their bits: serde_json holds the `f64` itself, not its text.
pub fn json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_u64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| json(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// A serialisable value as plain Python objects, through [`json`].
pub fn serialised<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v)
        .map_err(|e| PyValueError::new_err(format!("cannot serialise the result: {e}")))?;
    json(py, &value)
}

/// The method named `name`, or a `ValueError` with the command line's message.
pub fn method(name: &str) -> PyResult<Method> {
    name.parse::<Method>()
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Checks `problem` and `method` as `saddle solve` does before solving: the method applies,
/// its keys are the problem's, and the estimated memory and time are within `limits`.
pub fn check(problem: &Problem, method: Method, limits: &Limits) -> PyResult<()> {
    let need = saddle_lab::resources::solve(problem, method)
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", problem.file)))?;
    crate::limits::check(&problem.file, &need, limits)
}

/// `_solve(problem, method, seed) -> dict`: the fields of `saddle solve --json`.
#[pyfunction]
#[pyo3(name = "_solve", signature = (problem, method, seed, max_memory=None, max_time=None))]
fn solve_problem<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    method: &str,
    seed: u64,
    max_memory: Option<&Bound<'py, PyAny>>,
    max_time: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let limits = crate::limits::limits(max_memory, max_time)?;
    let problem = document::problem(problem)?;
    let method = self::method(method)?;
    check(&problem, method, &limits)?;
    let sol = py
        .detach(|| solve::solve(&problem, method, &SolveOptions { seed }))
        .map_err(|e| errors::solve(&problem.file, e))?;
    serialised(py, &sol)
}
