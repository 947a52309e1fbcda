//! Riccati and H∞ solvers with python-control's signatures and return order.

use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use saddle_lab::riccati;

use crate::convert::{array2, complex1, matrix};
use crate::errors;

/// Adds the solver functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(care, m)?)?;
    Ok(())
}

/// `care(A, B, Q, R) -> (X, L, G)`: the stabilizing solution `X` of
/// `A'X + XA - XBR⁻¹B'X + Q = 0`, the closed-loop eigenvalues `L` of `A - BG`, and the gain
/// `G = R⁻¹B'X` (python-control's `care` order).
#[pyfunction]
#[pyo3(name = "_care")]
fn care<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let (a, b, q, r) = (matrix(&a), matrix(&b), matrix(&q), matrix(&r));
    let sol = py
        .detach(|| riccati::care(&a, &b, &q, &r))
        .map_err(errors::riccati)?;
    let out = (
        array2(py, &sol.p),
        complex1(py, &sol.closed_loop_eigenvalues),
        array2(py, &sol.k),
    );
    Ok(out.into_pyobject(py)?.into_any())
}
