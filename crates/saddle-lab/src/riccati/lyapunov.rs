//! Continuous Lyapunov equation `A'X + XA + Q = 0`.
//!
//! Primary route: **Bartels-Stewart**. With the real Schur form `A = U T U'` (`T` upper
//! quasi-triangular, 1x1 and 2x2 diagonal blocks) the equation becomes `T'Y + YT + U'QU = 0`,
//! `X = U Y U'`, solved block by block in `O(n³)`: for diagonal blocks `I`, `J`,
//!
//! ```text
//!   T_II' Y_IJ + Y_IJ T_JJ = -C_IJ - Σ_{K<I} T_KI' Y_KJ - Σ_{K<J} Y_IK T_KJ
//! ```
//!
//! a Sylvester equation of size at most 2x2 (a 4x4 linear solve). nalgebra's Schur form is
//! unordered, which Bartels-Stewart does not need. One step of iterative refinement follows.
//!
//! Fallback: the **Kronecker form** `(I ⊗ A' + A' ⊗ I) vec X = -vec Q` by LU with partial
//! pivoting plus one refinement step, `O(n⁶)` (a 256 x 256 LU at `n = 16`, a few ms). It is
//! used when the Schur iteration fails or the Bartels-Stewart result misses its residual
//! check, and is public as [`lyapunov_kronecker`] (the independent oracle of the tests).
//!
//! The equation has a unique solution iff `λ_i + λ_j ≠ 0` for all eigenvalue pairs of `A`;
//! for Hurwitz `A` and `Q ⪰ 0` it is `X = ∫ e^{A't} Q e^{At} dt ⪰ 0` (policy evaluation of a
//! linear feedback, eq. 23 for linear systems).

use nalgebra::{DMatrix, DVector, Schur};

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
/// Bartels-Stewart first, the Kronecker form as fallback (see the module docs).
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LyapunovError> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    check_shape("Q", q, n, n)?;
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    match bartels_stewart(a, q) {
        Some(result) => result,
        None => lyapunov_kronecker(a, q),
    }
}

/// The Bartels-Stewart solve with one refinement step; `None` when the Kronecker fallback
/// must be used (Schur failure, malformed block structure, residual check missed).
fn bartels_stewart(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Option<Result<DMatrix<f64>, LyapunovError>> {
    let schur = Schur::try_new(a.clone(), f64::EPSILON, SCHUR_MAX_ITER)?;
    let (u, t) = schur.unpack();
    let blocks = diagonal_blocks(&t)?;
    let scale_t = t.amax().max(f64::MIN_POSITIVE);
    let solve = |rhs: &DMatrix<f64>| -> Result<DMatrix<f64>, LyapunovError> {
        let c = u.transpose() * rhs * &u;
        let y = schur_lyapunov(&t, &blocks, &c, scale_t)?;
        Ok(&u * y * u.transpose())
    };
    let mut x = match solve(q) {
        Ok(x) => x,
        Err(e) => return Some(Err(e)),
    };
    // One step of iterative refinement: A'E + EA + R = 0 with R the residual of X.
    let r = a.transpose() * &x + &x * a + q;
    match solve(&r) {
        Ok(e) => x += e,
        Err(e) => return Some(Err(e)),
    }
    let r = a.transpose() * &x + &x * a + q;
    let scale = 2.0 * (&x * a).norm() + q.norm();
    let rel = r.norm() / scale.max(f64::MIN_POSITIVE);
    if rel.is_nan() || rel > RESIDUAL_CHECK {
        return None;
    }
    if *q == q.transpose() {
        Some(Ok((&x + x.transpose()) * 0.5))
    } else {
        Some(Ok(x))
    }
}

/// Schur iteration cap (see `spectrum`).
const SCHUR_MAX_ITER: usize = 10_000;

/// Relative residual above which the Bartels-Stewart result is distrusted and the Kronecker
/// form is used instead: far above the ~1e-15 a successful solve reaches, far below what a
/// broken block structure would give.
const RESIDUAL_CHECK: f64 = 1e-10;

/// Start and size of the diagonal blocks of the quasi-triangular `t`, or `None` if two
/// consecutive subdiagonal entries are nonzero (not a real Schur form).
fn diagonal_blocks(t: &DMatrix<f64>) -> Option<Vec<(usize, usize)>> {
    let n = t.nrows();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        if i + 1 < n && t[(i + 1, i)] != 0.0 {
            if i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
                return None;
            }
            blocks.push((i, 2));
            i += 2;
        } else {
            blocks.push((i, 1));
            i += 1;
        }
    }
    Some(blocks)
}

/// Solves `T'Y + YT + C = 0` for quasi-upper-triangular `T` by block forward substitution.
fn schur_lyapunov(
    t: &DMatrix<f64>,
    blocks: &[(usize, usize)],
    c: &DMatrix<f64>,
    scale_t: f64,
) -> Result<DMatrix<f64>, LyapunovError> {
    let n = t.nrows();
    let mut y = DMatrix::<f64>::zeros(n, n);
    for &(i0, p) in blocks {
        for &(j0, q) in blocks {
            // R = -C_IJ - Σ_{K<I} T_KI' Y_KJ - Σ_{K<J} Y_IK T_KJ  (K over scalar indices).
            let mut r = -c.view((i0, j0), (p, q)).into_owned();
            if i0 > 0 {
                r -= t.view((0, i0), (i0, p)).transpose() * y.view((0, j0), (i0, q));
            }
            if j0 > 0 {
                r -= y.view((i0, 0), (p, j0)) * t.view((0, j0), (j0, q));
            }
            // T_II' Z + Z T_JJ = R  <=>  (I_q ⊗ T_II' + T_JJ' ⊗ I_p) vec Z = vec R.
            let tii = t.view((i0, i0), (p, p));
            let tjj = t.view((j0, j0), (q, q));
            let mut k = DMatrix::<f64>::zeros(p * q, p * q);
            for jc in 0..q {
                for ic in 0..p {
                    let row = ic + p * jc;
                    for kk in 0..p {
                        k[(row, kk + p * jc)] += tii[(kk, ic)];
                    }
                    for l in 0..q {
                        k[(row, ic + p * l)] += tjj[(l, jc)];
                    }
                }
            }
            let lu = k.lu();
            let pivot = lu.u().diagonal().abs().min();
            if pivot.is_nan() || pivot <= SINGULAR_PIVOT_RATIO * scale_t {
                return Err(LyapunovError::Singular {
                    pivot_ratio: pivot / scale_t,
                });
            }
            let rhs = DVector::from_column_slice(r.as_slice());
            let z = lu.solve(&rhs).ok_or(LyapunovError::Singular {
                pivot_ratio: pivot / scale_t,
            })?;
            y.view_mut((i0, j0), (p, q)).copy_from_slice(z.as_slice());
        }
    }
    Ok(y)
}

/// [`lyapunov`] by the Kronecker form only: `O(n⁶)`, no Schur form; the fallback and the
/// independent reference of the tests.
pub fn lyapunov_kronecker(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LyapunovError> {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The Bartels-Stewart path itself (not the fallback) solves matrices with complex
    /// eigenvalue pairs (2x2 Schur blocks) and agrees with the Kronecker form to 1e-12
    /// relative (both backward stable; these operators have condition ~10).
    #[test]
    fn bartels_stewart_path_with_complex_blocks() {
        // Rotation-like blocks give complex pairs; the coupling makes T non-diagonal.
        let a = DMatrix::from_row_slice(
            5,
            5,
            &[
                -0.5, 2.0, 0.3, 0.0, 1.0, //
                -2.0, -0.5, 0.0, 0.4, 0.0, //
                0.0, 0.0, -1.0, 3.0, 0.2, //
                0.1, 0.0, -3.0, -1.0, 0.0, //
                0.0, 0.5, 0.0, 0.0, -2.0,
            ],
        );
        let q = DMatrix::from_fn(5, 5, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        let (_, t) = Schur::try_new(a.clone(), f64::EPSILON, SCHUR_MAX_ITER)
            .unwrap()
            .unpack();
        let blocks = diagonal_blocks(&t).unwrap();
        assert!(blocks.iter().any(|&(_, s)| s == 2), "expected a 2x2 block");
        let x = bartels_stewart(&a, &q).expect("no fallback").unwrap();
        let xk = lyapunov_kronecker(&a, &q).unwrap();
        assert!(
            (&x - &xk).amax() <= 1e-12 * xk.amax(),
            "{}",
            (&x - &xk).amax()
        );
    }
}
