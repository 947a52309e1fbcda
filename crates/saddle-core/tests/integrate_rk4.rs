//! RK4 convergence order on problems with known solutions.

use saddle_core::integrate::Rk4;
use saddle_core::math::{DVector, Real, SVector};

/// Integrates y' = y cos t, y(0) = 1 (solution exp(sin t)) to t = 5 with n RK4 steps.
fn error_exp_sin(n: usize) -> Real {
    let y0 = [1.0];
    let mut rk = Rk4::new(&y0);
    let mut y = y0;
    let h = 5.0 / n as Real;
    for i in 0..n {
        rk.step(
            |t, y: &[Real; 1], dy| dy[0] = y[0] * libm::cos(t),
            i as Real * h,
            &mut y,
            h,
        );
    }
    (y[0] - libm::exp(libm::sin(5.0))).abs()
}

#[test]
fn rk4_is_fourth_order() {
    // Halving h divides the global error by 2⁴ = 16 in the asymptotic range. With
    // h <= 0.1 the next error term (h⁵) shifts the ratio by a few percent, hence [15, 17].
    let errs: Vec<Real> = [50, 100, 200, 400]
        .iter()
        .map(|&n| error_exp_sin(n))
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (15.0..17.0).contains(&ratio),
            "ratio {ratio}, errors {errs:?}"
        );
    }
    // And the error itself is small: not a ratio of two garbage numbers.
    assert!(errs[3] < 1e-8, "{errs:?}");
}

#[test]
fn rk4_harmonic_oscillator_static_and_dynamic_states() {
    // x'' = -ω² x from (1, 0): (cos ωt, -ω sin ωt). The static and run-time sized states
    // must give bit-identical results (same operations in the same order).
    let w = 3.0;
    let n = 1000;
    let h = 2.0 / n as Real;
    let f_s = |_t: Real, y: &SVector<Real, 2>, dy: &mut SVector<Real, 2>| {
        dy[0] = y[1];
        dy[1] = -w * w * y[0];
    };
    let f_d = |_t: Real, y: &DVector<Real>, dy: &mut DVector<Real>| {
        dy[0] = y[1];
        dy[1] = -w * w * y[0];
    };
    let mut ys = SVector::<Real, 2>::new(1.0, 0.0);
    let mut yd = DVector::from_vec(vec![1.0, 0.0]);
    let mut rs = Rk4::new(&ys);
    let mut rd = Rk4::new(&yd);
    for i in 0..n {
        rs.step(f_s, i as Real * h, &mut ys, h);
        rd.step(f_d, i as Real * h, &mut yd, h);
    }
    assert_eq!(ys.as_slice(), yd.as_slice());
    // Global error ≈ T ω⁵ h⁴ / 120 ≈ 2·243·1.6e-11/120 ≈ 6.5e-11 on x; 1e-9 leaves margin.
    assert!((ys[0] - libm::cos(2.0 * w)).abs() < 1e-9);
    assert!((ys[1] + w * libm::sin(2.0 * w)).abs() < 3e-9);
}
