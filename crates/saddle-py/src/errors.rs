//! The exception types of the package and the mapping of saddle-lab's errors onto them.

use pyo3::create_exception;
use pyo3::exceptions::{PyArithmeticError, PyValueError};
use pyo3::prelude::*;

use saddle_lab::riccati::RiccatiError;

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
