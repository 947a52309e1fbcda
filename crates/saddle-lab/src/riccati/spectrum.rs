//! Eigenvalues of real matrices and the Hurwitz test.
//!
//! nalgebra's real Schur form is unordered, which is all an eigenvalue list needs. The Schur
//! iteration can in principle fail to converge; these helpers return `None` then instead of
//! panicking.

use nalgebra::{Complex, DMatrix, DVector, Schur};

/// Iteration cap for the Schur QR sweeps (nalgebra's own default is unbounded, `0`).
const SCHUR_MAX_ITER: usize = 10_000;

/// Eigenvalues of the square matrix `a`, or `None` when the Schur iteration fails.
///
/// nalgebra's double-shift QR has no exceptional shifts and can cycle forever on some
/// matrices (seen on a 6x6 Hamiltonian, for every tolerance and iteration cap). On failure
/// the computation is retried on `U'AU + σI` with a fixed Householder reflector `U` and a
/// shift `σ` of a few percent of `‖A‖`, which changes the QR trajectory but not the
/// spectrum (up to `-σ`); the error stays at `eps·(‖A‖ + σ)`, i.e. rounding level.
pub fn eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = a.nrows();
    if a.is_empty() {
        return Some(Vec::new());
    }
    if let Some(schur) = Schur::try_new(a.clone(), f64::EPSILON, SCHUR_MAX_ITER) {
        return Some(schur.complex_eigenvalues().iter().copied().collect());
    }
    let scale = a.norm().max(f64::MIN_POSITIVE);
    for attempt in 1..=RETRIES {
        let k = attempt as f64;
        // Deterministic, generic reflector direction and shift (irrational multiples).
        let v = DVector::from_fn(n, |i, _| (1.0 + i as f64 * 0.754_877_666 * k).cos() + 0.5);
        let vv = v.dot(&v);
        let u = DMatrix::<f64>::identity(n, n) - &v * v.transpose() * (2.0 / vv);
        let sigma = 0.031_415_926 * k * scale;
        let m = u.transpose() * a * &u + DMatrix::<f64>::identity(n, n) * sigma;
        if let Some(schur) = Schur::try_new(m, f64::EPSILON, SCHUR_MAX_ITER) {
            return Some(
                schur
                    .complex_eigenvalues()
                    .iter()
                    .map(|l| Complex::new(l.re - sigma, l.im))
                    .collect(),
            );
        }
    }
    None
}

/// Retries of [`eigenvalues`] with a perturbed QR trajectory.
const RETRIES: usize = 4;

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
