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

/// Eigenvalues of the square matrix `a` after balancing it (Parlett and Reinsch, 1969, as
/// LAPACK's `dgebal`): a diagonal similarity `D⁻¹AD` with powers of two, exact in floating
/// point, that makes each row and column of about the same norm. The QR iteration's error
/// is `eps·‖A‖` times the eigenvalue's condition; balancing shrinks `‖A‖` and the condition
/// of a matrix whose rows and columns differ in scale (a closed loop `A − BK` with large
/// gains, rows of a Hamiltonian weighted by `γ⁻²`). `None` when the Schur iteration fails.
pub fn eigenvalues_balanced(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let mut m = a.clone();
    let n = m.nrows();
    if n != m.ncols() || m.iter().any(|x| !x.is_finite()) {
        return eigenvalues(a);
    }
    // Each sweep scales row i by 1/f and column i by f (f a power of two) when that lowers
    // the row and column 1-norms' sum by 5 %; a few sweeps settle it.
    for _ in 0..100 {
        let mut settled = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in (0..n).filter(|&j| j != i) {
                c += m[(j, i)].abs();
                r += m[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let sum = c + r;
            let mut f = 1.0;
            while c < r / 2.0 {
                f *= 2.0;
                c *= 4.0;
            }
            while c >= r * 2.0 {
                f /= 2.0;
                c /= 4.0;
            }
            if (c + r) / f < 0.95 * sum {
                settled = false;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
        if settled {
            break;
        }
    }
    eigenvalues(&m)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `D T D⁻¹` with `T = S U S⁻¹` (`U` upper triangular, `S` unit lower triangular with
    /// an integer inverse: `T` is the integer matrix below, its eigenvalues `U`'s diagonal
    /// −1, −3, −5, −8) and `D` powers of two far apart: built exactly, with rows and
    /// columns of scales from 2⁻²⁰ to 2²⁰ (`‖A‖ ≈ 1e12`).
    fn badly_scaled() -> (DMatrix<f64>, Vec<f64>) {
        let t = DMatrix::from_row_slice(
            4,
            4,
            &[
                -3.0, -3.0, 2.0, 1.0, 5.0, -11.0, 1.0, 3.0, 19.0, -17.0, -6.0, 8.0, 14.0, -14.0,
                -2.0, 3.0,
            ],
        );
        let d = [1.0, 2f64.powi(20), 2f64.powi(-20), 2f64.powi(10)];
        let a = DMatrix::from_fn(4, 4, |i, j| d[i] * t[(i, j)] / d[j]);
        (a, vec![-1.0, -3.0, -5.0, -8.0])
    }

    fn sorted_real(ev: &[Complex<f64>]) -> Vec<f64> {
        let mut v: Vec<f64> = ev.iter().map(|l| l.re).collect();
        v.sort_by(|a, b| b.total_cmp(a));
        v
    }

    #[test]
    fn balancing_recovers_the_eigenvalues_of_a_badly_scaled_matrix() {
        let (a, diag) = badly_scaled();
        let ev = eigenvalues_balanced(&a).unwrap();
        // Balancing undoes D exactly (powers of two): the QR iteration then sees T's scale,
        // and the eigenvalues come back to rounding of |T| (~40). Unbalanced, the same QR
        // iteration is 6e-6 off (measured), its error eps times |A| ~ 1e12.
        for (l, want) in sorted_real(&ev).iter().zip(&diag) {
            assert!((l - want).abs() < 1e-12, "{l} vs {want}");
        }
        assert!(ev.iter().all(|l| l.im.abs() < 1e-12));
    }

    #[test]
    fn balancing_leaves_a_balanced_matrix_alone() {
        // A symmetric matrix is balanced: the same eigenvalues as without balancing, bit
        // for bit.
        let a = DMatrix::from_row_slice(3, 3, &[2.0, -1.0, 0.0, -1.0, 2.0, -1.0, 0.0, -1.0, 2.0]);
        assert_eq!(eigenvalues_balanced(&a), eigenvalues(&a));
    }
}
