//! Matrix sign function by the scaled Newton iteration.
//!
//! For `Z` with no eigenvalue on the imaginary axis, `sign(Z)` has the eigenvectors of `Z`
//! with eigenvalues `±1` (the sign of `Re λ`). Newton's iteration for `X² = I`,
//!
//! ```text
//!   Z_{k+1} = ( c_k Z_k + (c_k Z_k)⁻¹ ) / 2,       c_k = |det Z_k|^(-1/N)
//! ```
//!
//! converges globally and quadratically; the determinant scaling `c_k` (Byers 1987) moves
//! the eigenvalues' geometric mean to 1 and cuts the iteration count from ~50 to ~10 on
//! badly scaled problems. Scaling is switched off once the iterates are close to converged,
//! where it would only disturb the quadratic convergence. Only LU factorisations are needed.

use nalgebra::DMatrix;

/// Outcome of [`matrix_sign`].
#[derive(Clone, Debug, PartialEq)]
pub struct SignResult {
    /// The computed `sign(Z)`.
    pub sign: DMatrix<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Last relative change `‖Z_{k+1} - Z_k‖₁ / ‖Z_{k+1}‖₁`.
    pub last_change: f64,
    /// True when `last_change <= tol`, or when the change stagnated at rounding level
    /// (below `1e-8`) on an ill-conditioned problem.
    pub converged: bool,
}

/// Relative change below which determinant scaling is turned off.
const UNSCALED_BELOW: f64 = 1e-2;

/// Changes below this are "rounding level" for stagnation detection: the Newton iterate is
/// then as good as its conditioning allows, and the caller's Newton polishing finishes.
const STAGNATION_LEVEL: f64 = 1e-8;

/// Induced 1-norm (largest absolute column sum).
pub(crate) fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Computes `sign(z)` to relative change `tol` in at most `max_iter` Newton steps.
///
/// Returns `None` when an iterate is singular (an eigenvalue exactly on the imaginary axis
/// or a breakdown).
pub fn matrix_sign(z: &DMatrix<f64>, tol: f64, max_iter: usize) -> Option<SignResult> {
    let n = z.nrows();
    let mut zk = z.clone();
    let mut scaled = true;
    let mut last_change = f64::INFINITY;
    let mut stagnant = 0usize;
    for it in 1..=max_iter {
        let lu = zk.clone().lu();
        let c = if scaled {
            // log|det Z| from the LU diagonal: no overflow for large N.
            let logdet: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
            let c = (-logdet / n as f64).exp();
            if c.is_finite() && c > 0.0 {
                c
            } else {
                1.0
            }
        } else {
            1.0
        };
        let inv = lu.try_inverse()?;
        let next = (&zk * c + inv * (1.0 / c)) * 0.5;
        let change = norm1(&(&next - &zk)) / norm1(&next).max(f64::MIN_POSITIVE);
        if !change.is_finite() {
            return None;
        }
        zk = next;
        if change < UNSCALED_BELOW {
            scaled = false;
        }
        if change <= tol {
            return Some(SignResult {
                sign: zk,
                iterations: it,
                last_change: change,
                converged: true,
            });
        }
        if change < STAGNATION_LEVEL && change >= last_change {
            stagnant += 1;
            if stagnant >= 2 {
                return Some(SignResult {
                    sign: zk,
                    iterations: it,
                    last_change: change,
                    converged: true,
                });
            }
        }
        last_change = change;
    }
    Some(SignResult {
        sign: zk,
        iterations: max_iter,
        last_change,
        converged: false,
    })
}
