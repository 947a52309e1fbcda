//! `saddle._saddle`, the extension module under the Python package `saddle`
//! (`python/saddle`). It wraps `saddle-lab` and reimplements nothing: every function converts
//! its arguments, releases the GIL while Rust runs, and converts the result back.
//!
//! Errors cross the boundary by kind: bad input (the message names the field, as on the
//! command line) is `ValueError`; a problem without a solution (no stabilizing Riccati
//! solution, γ below γ*) is `saddle.NoSolution`, an `ArithmeticError`; a run
//! that did not converge or that diverged is a result, never an exception.

mod convert;
mod critics;
mod document;
mod env;
mod errors;
mod flights;
mod learner;
mod limits;
mod problems;
mod solvers;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _saddle(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    solvers::register(m)?;
    problems::register(m)?;
    flights::register(m)?;
    learner::register(m)?;
    env::register(m)?;
    critics::register(m)?;
    Ok(())
}
