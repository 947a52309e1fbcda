//! Riccati and H∞ solvers with python-control's signatures and return order.

use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use nalgebra::Complex;
use saddle_lab::attack::hinf_norm_precise;
use saddle_lab::riccati::{self, RiccatiError, RiccatiSolution};

use crate::convert::{array2, complex1, matrix};
use crate::errors;

/// A solution with the eigenvalues of its closed loop, of the balanced matrix
/// (`riccati::eigenvalues_balanced`, as LAPACK's `dgeev` balances): a loop whose rows and
/// columns differ in scale keeps the digits the solver's own (unbalanced) check loses.
fn with_eigenvalues(
    sol: Result<RiccatiSolution, RiccatiError>,
) -> Result<(RiccatiSolution, Vec<Complex<f64>>), RiccatiError> {
    let sol = sol?;
    let ev =
        riccati::eigenvalues_balanced(&sol.closed_loop).ok_or(RiccatiError::EigenvalueFailure)?;
    Ok((sol, ev))
}

/// Adds the solver functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(care, m)?)?;
    m.add_function(wrap_pyfunction!(gare, m)?)?;
    m.add_function(wrap_pyfunction!(gamma_star, m)?)?;
    m.add_function(wrap_pyfunction!(hinf_norm, m)?)?;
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
    let (sol, ev) = py
        .detach(|| with_eigenvalues(riccati::care(&a, &b, &q, &r)))
        .map_err(errors::riccati)?;
    let out = (array2(py, &sol.p), complex1(py, &ev), array2(py, &sol.k));
    Ok(out.into_pyobject(py)?.into_any())
}

/// `gare(A, B, D, Q, R, gamma) -> (X, L, G, F)`: the stabilizing solution `X ⪰ 0` of the
/// game Riccati equation `A'X + XA + Q - X(BR⁻¹B' - γ⁻²DD')X = 0` (eq. 22, linear case),
/// the eigenvalues `L` of the closed loop `A - BG + DF`, the operator gain `G = R⁻¹B'X`
/// (`u = -Gx`, eq. 20) and the adversary gain `F = γ⁻²D'X` (`d = Fx`, eq. 21). The first
/// three are `care`'s, in its order.
#[pyfunction]
#[pyo3(name = "_gare")]
#[allow(clippy::too_many_arguments)]
fn gare<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    d: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    gamma: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let (a, b, d, q, r) = (matrix(&a), matrix(&b), matrix(&d), matrix(&q), matrix(&r));
    let (sol, ev) = py
        .detach(|| with_eigenvalues(riccati::gare(&a, &b, &d, &q, &r, gamma)))
        .map_err(errors::riccati)?;
    let out = (
        array2(py, &sol.p),
        complex1(py, &ev),
        array2(py, &sol.k),
        array2(py, &sol.l),
    );
    Ok(out.into_pyobject(py)?.into_any())
}

/// `gamma_star(A, B, D, Q, R, rtol) -> (gamma, lower, X)`: the smallest attenuation level
/// γ* for which the GARE has a stabilizing `X ⪰ 0` (the feasible end of a bisection bracket
/// of relative width `rtol`), the bracket's infeasible end, and the GARE solution at γ*.
#[pyfunction]
#[pyo3(name = "_gamma_star")]
fn gamma_star<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    d: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    rtol: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let (a, b, d, q, r) = (matrix(&a), matrix(&b), matrix(&d), matrix(&q), matrix(&r));
    let opts = riccati::GammaOptions {
        relative_tolerance: rtol,
        ..riccati::GammaOptions::default()
    };
    let gs = py
        .detach(|| riccati::gamma_star_with(&a, &b, &d, &q, &r, &opts))
        .map_err(errors::riccati)?;
    let out = (gs.gamma, gs.lower, array2(py, &gs.solution.p));
    Ok(out.into_pyobject(py)?.into_any())
}

/// `hinf_norm(A, B, C, rtol) -> (gain, frequency)`: `‖C(sI - A)⁻¹B‖∞` of a stable system
/// to relative accuracy `rtol` (Bruinsma-Steinbuch's iteration on the imaginary-axis
/// eigenvalues of the Hamiltonian; the upper end of the final bracket), and the peak
/// frequency (rad/s).
#[pyfunction]
#[pyo3(name = "_hinf_norm")]
fn hinf_norm<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    c: PyReadonlyArray2<'py, f64>,
    rtol: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let (a, b, c) = (matrix(&a), matrix(&b), matrix(&c));
    let h = py
        .detach(|| hinf_norm_precise(&a, &b, &c, rtol))
        .map_err(errors::norm)?;
    Ok((h.gain, h.frequency).into_pyobject(py)?.into_any())
}
