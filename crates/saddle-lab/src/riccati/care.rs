//! The continuous algebraic Riccati equation (CARE) of LQR:
//! `A'P + PA - P B R⁻¹ B' P + Q = 0`, the single-player case of eq. (22).

use nalgebra::DMatrix;

use super::gare::{check_game, input_weights, solve_riccati};
use super::{RiccatiError, RiccatiOptions, RiccatiSolution};

/// The CARE's stabilizing solution with default options; see [`care_with`].
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, RiccatiError> {
    care_with(a, b, q, r, &RiccatiOptions::default())
}

/// Solves `A'P + PA - P B R⁻¹ B' P + Q = 0` for the stabilizing `P ⪰ 0`.
///
/// Shapes: `A` `n x n`, `B` `n x m`, `Q` `n x n` symmetric `⪰ 0`, `R` `m x m` symmetric
/// `≻ 0`. The polishing Newton steps are Kleinman's iteration. A non-input error means no
/// stabilizing solution: `(A, B)` not stabilizable or `(Q, A)` with an unobservable mode on
/// the imaginary axis.
pub fn care_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opts: &RiccatiOptions,
) -> Result<RiccatiSolution, RiccatiError> {
    let n = a.nrows();
    let d = DMatrix::zeros(n, 0);
    check_game(a, b, &d, q, r)?;
    let (s, rinv_bt) = input_weights(b, r)?;
    let mut sol = solve_riccati(a, &s, q, opts)?;
    sol.k = &rinv_bt * &sol.p;
    sol.l = DMatrix::zeros(0, n);
    Ok(sol)
}
