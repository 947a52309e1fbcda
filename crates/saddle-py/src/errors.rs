//! The exception types of the package and the mapping of saddle-lab's errors onto them.

use pyo3::create_exception;
use pyo3::exceptions::{PyArithmeticError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use saddle_lab::attack::NormError;
use saddle_lab::riccati::RiccatiError;
use saddle_lab::scenario::fly::FlyError;
use saddle_lab::solve::SolveError;

create_exception!(
    saddle,
    NoSolution,
    PyArithmeticError,
    "The problem has no solution of the kind asked for: no stabilizing Riccati solution, or \
     gamma below gamma*. Bad input is a ValueError instead."
);

/// Adds the exception types to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("NoSolution", m.py().get_type::<NoSolution>())?;
    Ok(())
}

/// A Riccati solver's error: bad input is a `ValueError`, the rest [`NoSolution`].
pub fn riccati(e: RiccatiError) -> PyErr {
    if e.is_no_solution() {
        NoSolution::new_err(e.to_string())
    } else {
        PyValueError::new_err(e.to_string())
    }
}

/// An H∞-norm error: bad input is a `ValueError`; an unstable system (unbounded gain) or no
/// finite upper bound found is [`NoSolution`].
pub fn norm(e: NormError) -> PyErr {
    match e {
        NormError::Shape(_) | NormError::Tolerance { .. } => PyValueError::new_err(e.to_string()),
        NormError::Unstable { .. } | NormError::NoUpperBound { .. } => {
            NoSolution::new_err(e.to_string())
        }
    }
}

/// A solve's error, prefixed with where the problem came from as on the command line: bad
/// input (the file's fields, the method's settings, a method that does not apply) is a
/// `ValueError`; a solver that found no solution (no stabilizing Riccati solution) is
/// [`NoSolution`]; another run-time failure (policy iteration's samples rank-deficient, no
/// admissible initial gain) a `RuntimeError`.
pub fn solve(origin: &str, e: SolveError) -> PyErr {
    let message = format!("{origin}: {e}");
    if e.is_input_error() {
        PyValueError::new_err(message)
    } else if matches!(e, SolveError::Failed { .. }) {
        NoSolution::new_err(message)
    } else {
        PyRuntimeError::new_err(message)
    }
}

/// A flight's error: a scenario that only building shows inconsistent is a `ValueError`
/// (exit code 2 on the command line); a flight that could not be built or flown (a Riccati
/// solve, an infeasible reference) is a `RuntimeError` (exit code 1). A diverged flight is a
/// status, never an error.
pub fn fly(e: FlyError) -> PyErr {
    match e {
        FlyError::Input(e) => PyValueError::new_err(e.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}
