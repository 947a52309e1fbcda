//! Eigenvalues of real matrices and the Hurwitz test.
//!
//! nalgebra's real Schur form is unordered, which is all an eigenvalue list needs. The Schur
//! iteration can in principle fail to converge; these helpers return `None` then instead of
//! panicking.

use nalgebra::{Complex, DMatrix, Schur};

/// Iteration cap for the Schur QR sweeps (nalgebra's own default is unbounded, `0`).
const SCHUR_MAX_ITER: usize = 10_000;

/// Eigenvalues of the square matrix `a`, or `None` when the Schur iteration fails.
pub fn eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if a.is_empty() {
        return Some(Vec::new());
    }
    let schur = Schur::try_new(a.clone(), f64::EPSILON, SCHUR_MAX_ITER)?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// Largest real part of the eigenvalues of `a` (`-∞` for an empty matrix), or `None` when the
/// Schur iteration fails.
pub fn spectral_abscissa(a: &DMatrix<f64>) -> Option<f64> {
    let ev = eigenvalues(a)?;
    Some(ev.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max))
}

/// True when every eigenvalue of `a` has a strictly negative real part.
///
/// A failed eigenvalue computation counts as "not Hurwitz": callers use this as a safety
/// gate, so an unknown answer must not pass.
pub fn is_hurwitz(a: &DMatrix<f64>) -> bool {
    matches!(spectral_abscissa(a), Some(s) if s < 0.0)
}

/// Smallest `|Re λ|` over the eigenvalues of `a`, or `None` when the Schur iteration fails.
pub(crate) fn min_abs_real_part(a: &DMatrix<f64>) -> Option<f64> {
    let ev = eigenvalues(a)?;
    Some(ev.iter().map(|l| l.re.abs()).fold(f64::INFINITY, f64::min))
}
