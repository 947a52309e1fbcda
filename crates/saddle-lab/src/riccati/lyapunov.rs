//! Continuous Lyapunov equation `A'X + XA + Q = 0`.
//!
//! Solved in Kronecker form, `(I ⊗ A' + A' ⊗ I) vec X = -vec Q`, by an LU factorisation with
//! partial pivoting plus one step of iterative refinement. The cost is `O(n⁶)`, which is
//! deliberate: saddle's problems have `n <= 16` (a 256 x 256 LU, well under a millisecond to a
//! few milliseconds), and the Kronecker form needs no ordered Schur form (nalgebra's is
//! unordered) and no quasi-triangular 2x2-block back substitution. For `n` much beyond 30 a
//! Bartels-Stewart solver would be the right tool.
//!
//! The equation has a unique solution iff `λ_i + λ_j ≠ 0` for all eigenvalue pairs of `A`;
//! for Hurwitz `A` and `Q ⪰ 0` it is `X = ∫ e^{A't} Q e^{At} dt ⪰ 0` (policy evaluation of a
//! linear feedback, eq. 23 for linear systems).

use nalgebra::{DMatrix, DVector};

use super::validate::{check_finite, check_shape, InputError};

/// Why a Lyapunov solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LyapunovError {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// `λ_i(A) + λ_j(A) = 0` for some pair (numerically): no unique solution.
    #[error("Lyapunov operator is singular: A has eigenvalues λi + λj = 0 (LU pivot ratio {pivot_ratio:e})")]
    Singular {
        /// Smallest over largest absolute LU pivot of the Kronecker matrix.
        pivot_ratio: f64,
    },
}

/// Relative pivot below which the Kronecker operator counts as singular: with partial
/// pivoting a pivot of `eps * max pivot` carries no significant digits.
const SINGULAR_PIVOT_RATIO: f64 = 64.0 * f64::EPSILON;

/// Solves `A'X + XA + Q = 0` for `X` (symmetrised when `Q` is symmetric).
///
/// `A` and `Q` must be square of the same size and finite. No stability of `A` is required,
/// only that the operator is nonsingular; callers that need `X ⪰ 0` check `A` Hurwitz.
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LyapunovError> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    check_shape("Q", q, n, n)?;
    check_finite("Q", q)?;
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let nn = n * n;
    // M[(i + n j), (k + n l)] = δ_jl A_ki + δ_ik A_lj   (column-major vec).
    let mut m = DMatrix::<f64>::zeros(nn, nn);
    for j in 0..n {
        for i in 0..n {
            let row = i + n * j;
            for k in 0..n {
                m[(row, k + n * j)] += a[(k, i)];
            }
            for l in 0..n {
                m[(row, i + n * l)] += a[(l, j)];
            }
        }
    }
    let lu = m.clone().lu();
    let u = lu.u();
    let diag = u.diagonal().abs();
    let (pmax, pmin) = (diag.max(), diag.min());
    if pmin.is_nan() || pmin <= SINGULAR_PIVOT_RATIO * pmax {
        return Err(LyapunovError::Singular {
            pivot_ratio: if pmax > 0.0 { pmin / pmax } else { 0.0 },
        });
    }
    let rhs = DVector::from_iterator(nn, q.iter().map(|v| -v));
    let singular = || LyapunovError::Singular {
        pivot_ratio: pmin / pmax,
    };
    let mut x = lu.solve(&rhs).ok_or_else(singular)?;
    // One step of iterative refinement: recovers the digits lost to growth in the LU.
    let r = &rhs - &m * &x;
    if let Some(dx) = lu.solve(&r) {
        x += dx;
    }
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    if q == &q.transpose() {
        Ok((&x + x.transpose()) * 0.5)
    } else {
        Ok(x)
    }
}
