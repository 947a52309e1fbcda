//! The online learner (Algorithm 2) from Python: a user's game, given as a problem file or
//! dict (the Python layer writes matrices as a dict), learned with the problem's `[online]`
//! keys and those given as keyword arguments, its weights, diagnostics and trace read back.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use saddle_lab::solve::{self, Method, SolveOptions};

use crate::problems::{check, method as parse_method, serialised};
use crate::{document, errors};

/// Adds the learner function to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(learn, m)?)?;
    Ok(())
}

/// Rows of equal length as a 2-D array (`rows × width`).
fn rows2<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> Bound<'py, PyArray2<f64>> {
    let width = rows.first().map_or(0, Vec::len);
    Array2::from_shape_fn((rows.len(), width), |(i, j)| rows[i][j]).into_pyarray(py)
}

/// `_learn(problem, online, method, seed) -> (solution, trace)`: the fields of `saddle solve
/// --json` and the run's trace (`t`, `state`, `critic`, `operator`, `adversary` arrays, one
/// row per recorded time).
#[pyfunction]
#[pyo3(name = "_learn", signature = (problem, online, method, seed, max_memory=None, max_time=None))]
fn learn<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    online: Option<&Bound<'py, PyDict>>,
    method: &str,
    seed: u64,
    max_memory: Option<&Bound<'py, PyAny>>,
    max_time: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let limits = crate::limits::limits(max_memory, max_time)?;
    let method = parse_method(method)?;
    if !matches!(method, Method::Online | Method::OnlinePaper) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "method `{method}`: the learner runs `online` or `online-paper` (solve() takes \
             the others)"
        )));
    }
    let problem = document::problem_with_online(problem, online)?;
    check(&problem, method, &limits)?;
    let (sol, trace) = py
        .detach(|| solve::solve_traced(&problem, method, &SolveOptions { seed }))
        .map_err(|e| errors::solve(&problem.file, e))?;
    let t = PyDict::new(py);
    t.set_item("t", trace.t.clone().into_pyarray(py))?;
    t.set_item("state", rows2(py, &trace.state))?;
    t.set_item("critic", rows2(py, &trace.critic))?;
    t.set_item("operator", rows2(py, &trace.operator))?;
    t.set_item("adversary", rows2(py, &trace.adversary))?;
    let out = (serialised(py, &sol)?, t);
    Ok(out.into_pyobject(py)?.into_any())
}
