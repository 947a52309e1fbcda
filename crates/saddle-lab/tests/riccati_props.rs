//! Property tests: invariants of the sign function, Lyapunov and Riccati solvers.

use nalgebra::DMatrix;
use proptest::prelude::*;
use saddle_lab::riccati::{
    gare, lyapunov, lyapunov_kronecker, sign::matrix_sign, spectral_abscissa, spectrum::eigenvalues,
};

/// A `n x n` matrix with entries in [-1, 1].
fn square(n: usize) -> impl Strategy<Value = DMatrix<f64>> {
    prop::collection::vec(-1.0..1.0f64, n * n).prop_map(move |v| DMatrix::from_vec(n, n, v))
}

fn sized_square() -> impl Strategy<Value = DMatrix<f64>> {
    (1usize..=6).prop_flat_map(square)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// sign(Z)² = I and sign(Z) commutes with Z, whenever Z's eigenvalues are at least 0.05
    /// from the imaginary axis (closer, sign(Z) is too ill-conditioned for a fixed
    /// tolerance). 1e-9 relative: the error of the computed sign grows like κ(Z)·eps
    /// with κ up to ~1e4 for such entries.
    #[test]
    fn sign_squares_to_identity(z in sized_square()) {
        let ev = eigenvalues(&z).unwrap();
        prop_assume!(ev.iter().all(|l| l.re.abs() > 0.05));
        let s = matrix_sign(&z, 1e-13, 100).unwrap();
        prop_assert!(s.converged);
        let n = z.nrows();
        let sq = &s.sign * &s.sign - DMatrix::<f64>::identity(n, n);
        prop_assert!(sq.amax() < 1e-9, "|S² - I| = {:e}", sq.amax());
        let comm = &s.sign * &z - &z * &s.sign;
        prop_assert!(comm.amax() < 1e-9 * z.amax().max(1.0), "|SZ - ZS| = {:e}", comm.amax());
    }

    /// For Hurwitz A (a random matrix shifted left of the axis) and Q = M'M, the Lyapunov
    /// solution has rounding-level residual and is positive semidefinite.
    #[test]
    fn lyapunov_hurwitz_residual_and_psd(a0 in sized_square(), seed in any::<u64>()) {
        let n = a0.nrows();
        let shift = spectral_abscissa(&a0).unwrap() + 0.2;
        let a = &a0 - DMatrix::<f64>::identity(n, n) * shift;
        let m = DMatrix::from_fn(n, n, |i, j| (((seed >> ((i * n + j) % 60)) & 7) as f64 - 3.5) / 4.0);
        let q = m.transpose() * &m;
        let x = lyapunov(&a, &q).unwrap();
        let r = a.transpose() * &x + &x * &a + &q;
        let scale = 2.0 * (&x * &a).norm() + q.norm() + f64::MIN_POSITIVE;
        // Kronecker LU with one refinement step: backward stable up to growth ~n².
        prop_assert!(r.norm() / scale < 1e-11, "residual {:e}", r.norm() / scale);
        let lmin = x.symmetric_eigenvalues().min();
        prop_assert!(lmin > -1e-10 * x.amax().max(1.0), "λmin(X) = {lmin:e}");
    }

    /// Bartels-Stewart (Schur, 1x1/2x2 blocks) agrees with the Kronecker-form oracle on any
    /// A whose Lyapunov operator is well conditioned (|λi + λj| > 0.05 for all pairs) and any,
    /// even nonsymmetric, Q. 1e-9 relative: both are backward stable, the operator's
    /// condition is at most ~1e2·‖A‖/0.05.
    #[test]
    fn bartels_stewart_matches_kronecker(
        (a, c) in (1usize..=6).prop_flat_map(|n| (square(n), square(n)))
    ) {
        let ev = eigenvalues(&a).unwrap();
        prop_assume!(ev.iter().all(|l| ev.iter().all(|m| (l + m).norm() > 0.05)));
        let x = lyapunov(&a, &c).unwrap();
        let xk = lyapunov_kronecker(&a, &c).unwrap();
        let scale = xk.amax().max(1e-300);
        prop_assert!((&x - &xk).amax() <= 1e-9 * scale, "diff {:e}", (&x - &xk).amax() / scale);
    }

    /// Similarity: for x = T z the game (T⁻¹AT, T⁻¹B, T⁻¹D, T'QT, R) has P_z = T'PT, and the
    /// scaling law P(αQ, αR, γ) = α P(Q, R, γ/√α). γ = 3 γ_bound keeps both problems well
    /// inside the feasible range; with ‖P‖ < 1e3 the conditioning allows 1e-8 relative.
    #[test]
    fn gare_similarity_and_scaling(a in square(3), t0 in square(3), alpha in 0.2..5.0f64) {
        let n = 3;
        let t = &t0 + DMatrix::<f64>::identity(n, n) * 2.0; // diagonally dominant: invertible
        let tinv = t.clone().try_inverse().unwrap();
        let b = DMatrix::from_row_slice(3, 1, &[0.3, -0.5, 1.0]);
        let d = DMatrix::from_row_slice(3, 1, &[1.0, 0.2, 0.0]);
        let q = DMatrix::<f64>::identity(n, n);
        let r = DMatrix::<f64>::identity(1, 1);
        let gamma = 20.0;
        let base = gare(&a, &b, &d, &q, &r, gamma);
        prop_assume!(base.is_ok());
        let base = base.unwrap();
        let scale = base.p.amax();
        // Nearly uncontrollable draws give huge, ill-conditioned P (error ~ κ eps ‖P‖²);
        // the invariants are checked where the problem is well-posed.
        prop_assume!(scale < 1e3);
        let z = gare(&(&tinv * &a * &t), &(&tinv * &b), &(&tinv * &d), &(t.transpose() * &q * &t), &r, gamma).unwrap();
        let pz = t.transpose() * &base.p * &t;
        prop_assert!((&z.p - &pz).amax() < 1e-8 * pz.amax(), "similarity {:e}", (&z.p - &pz).amax() / pz.amax());
        let scaled = gare(&a, &b, &d, &(&q * alpha), &(&r * alpha), gamma * alpha.sqrt()).unwrap();
        let diff = (&scaled.p - &base.p * alpha).amax();
        prop_assert!(diff < 1e-8 * alpha * scale, "scaling {:e}", diff / (alpha * scale));
    }
}
