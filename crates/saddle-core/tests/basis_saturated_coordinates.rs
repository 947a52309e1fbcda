//! The saturated-coordinate basis `φ(σ(x))`: its Jacobian against central finite
//! differences, the fast products against that Jacobian, agreement with the inner basis to
//! third order at the origin (the Hessian is kept), the bounded gradient far out, the
//! identity for infinite widths, the value-sign form, and the argument checks.

use proptest::prelude::*;
use saddle_core::basis::{
    Basis, BasisError, NetworkDims, QuadraticBasis, QuadraticNetworkBasis, SaturatedCoordinates,
    MAX_SATURATED_DIM,
};
use saddle_core::math::Real;

fn widths(n: usize, raw: &[Real]) -> Vec<Real> {
    // Every third state unsaturated, the others at the drawn width.
    (0..n)
        .map(|i| if i % 3 == 2 { Real::INFINITY } else { raw[i] })
        .collect()
}

fn value(b: &dyn Basis, x: &[Real], w: &[Real]) -> Real {
    let mut phi = vec![0.0; b.len()];
    b.eval(x, &mut phi);
    phi.iter().zip(w).map(|(p, w)| p * w).sum()
}

/// Checks the dense Jacobian against central differences of `eval`, and both products
/// against the dense Jacobian. The step is `h = 1e-5 (1 + |x_j|)`; the truncation error of
/// a central difference is `h² |φ'''|/6` and its rounding about `ε |φ| / h`. With the
/// features and their third derivatives of order one at these points (the widths are at
/// least 0.5 and the inputs within a few widths), both are below 1e-8 relative to the
/// row's scale, so 1e-6 is a bound with two orders of margin that still catches any wrong
/// factor of `σ'`.
fn check_derivatives(b: &dyn Basis, x: &[Real], w: &[Real], v: &[Real]) {
    let (l, n) = (b.len(), b.dim());
    let mut jac = vec![0.0; l * n];
    b.jacobian(x, &mut jac);
    let (mut fp, mut fm) = (vec![0.0; l], vec![0.0; l]);
    for j in 0..n {
        let h = 1e-5 * (1.0 + x[j].abs());
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += h;
        xm[j] -= h;
        b.eval(&xp, &mut fp);
        b.eval(&xm, &mut fm);
        for i in 0..l {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let scale = 1.0 + fp[i].abs().max(jac[i * n + j].abs());
            assert!(
                (fd - jac[i * n + j]).abs() <= 1e-6 * scale,
                "dφ_{i}/dx_{j}: analytic {} finite difference {fd}",
                jac[i * n + j]
            );
        }
    }
    let mut scratch = vec![0.0; b.scratch_len()];
    let mut grad = vec![0.0; n];
    b.jacobian_tr_mul(x, w, &mut grad, &mut scratch);
    for j in 0..n {
        let dense: Real = (0..l).map(|i| jac[i * n + j] * w[i]).sum();
        let mag: Real = (0..l).map(|i| (jac[i * n + j] * w[i]).abs()).sum();
        // Rounding of two sums of `l` terms in different orders.
        assert!((grad[j] - dense).abs() <= 4.0 * l as Real * Real::EPSILON * (1.0 + mag));
    }
    let mut rho = vec![0.0; l];
    b.jacobian_mul(x, v, &mut rho, &mut scratch);
    for i in 0..l {
        let dense: Real = (0..n).map(|j| jac[i * n + j] * v[j]).sum();
        let mag: Real = (0..n).map(|j| (jac[i * n + j] * v[j]).abs()).sum();
        assert!((rho[i] - dense).abs() <= 4.0 * n as Real * Real::EPSILON * (1.0 + mag));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn derivatives_of_the_saturated_quadratic_match_finite_differences(
        n in 1usize..8,
        raw in proptest::collection::vec(0.5..4.0f64, 8),
        u in proptest::collection::vec(-3.0..3.0f64, 8),
        w in proptest::collection::vec(-2.0..2.0f64, 36),
        v in proptest::collection::vec(-1.0..1.0f64, 8),
    ) {
        let c = widths(n, &raw);
        let b = SaturatedCoordinates::new(QuadraticBasis::new(n), &c).unwrap();
        let x: Vec<Real> = (0..n).map(|i| u[i] * c[i].min(2.0)).collect();
        check_derivatives(&b, &x, &w[..b.len()], &v[..n]);
    }

    #[test]
    fn derivatives_of_the_saturated_network_match_finite_differences(
        seed in any::<u64>(),
        raw in proptest::collection::vec(0.5..4.0f64, 5),
        u in proptest::collection::vec(-3.0..3.0f64, 5),
        v in proptest::collection::vec(-1.0..1.0f64, 5),
    ) {
        let dims = NetworkDims { n: 5, h1: 9, h2: 4 };
        let net = QuadraticNetworkBasis::random(dims, &[1.0; 5], seed).unwrap();
        let c = widths(5, &raw);
        let b = SaturatedCoordinates::new(net, &c).unwrap();
        let w: Vec<Real> = (0..b.len()).map(|i| ((i * 7 % 11) as Real - 5.0) / 5.0).collect();
        let x: Vec<Real> = (0..5).map(|i| u[i] * c[i].min(2.0)).collect();
        check_derivatives(&b, &x, &w, &v);
    }

    /// `σ(x) = x - x³/(3c²) + O(x⁵)`, so `φ(σ(tx)) - φ(tx) = O(t⁴)` for a quadratic `φ`: the
    /// value, its gradient and its Hessian at the origin are the inner critic's. Halving `t`
    /// divides the difference by 16 (to within the `O(t⁶)` term: between 14 and 18 at these
    /// sizes, `t|x|/c <= 3e-2`).
    #[test]
    fn near_the_origin_the_value_is_the_inner_one_to_third_order(
        raw in proptest::collection::vec(0.5..4.0f64, 6),
        u in proptest::collection::vec(-1.0..1.0f64, 6),
        w in proptest::collection::vec(0.1..2.0f64, 21),
    ) {
        prop_assume!(u.iter().map(|a| a * a).sum::<Real>() > 0.1);
        let c = widths(6, &raw);
        let inner = QuadraticBasis::new(6);
        let b = SaturatedCoordinates::new(inner, &c).unwrap();
        let diff = |t: Real| {
            let x: Vec<Real> = u.iter().map(|a| a * t).collect();
            value(&b, &x, &w) - value(&inner, &x, &w)
        };
        let (d1, d2) = (diff(1.5e-2), diff(0.75e-2));
        prop_assume!(d1.abs() > 1e-12);
        let ratio = d1 / d2;
        prop_assert!((14.0..18.0).contains(&ratio), "ratio {ratio}, {d1} {d2}");
    }
}

/// Far out in a saturated state the gradient in the other states is the inner critic's at
/// `σ(x)`, which tends to its value at `x_j = ±c_j`: bounded, where the quadratic's grows
/// without limit. Checked against the quadratic's gradient at the clipped point, to 1e-12
/// (`tanh(1e3)` is 1 to the last bit).
#[test]
fn far_out_the_gradient_is_that_at_the_saturation_width() {
    let n = 4;
    let c = [1.0, Real::INFINITY, 2.0, Real::INFINITY];
    let inner = QuadraticBasis::new(n);
    let b = SaturatedCoordinates::new(inner, &c).unwrap();
    let w: Vec<Real> = (0..b.len()).map(|i| 0.3 + 0.1 * i as Real).collect();
    let far = [1e3, 0.4, -5e3, -0.7];
    let clipped = [1.0, 0.4, -2.0, -0.7];
    let (mut g, mut gc) = (vec![0.0; n], vec![0.0; n]);
    b.jacobian_tr_mul(&far, &w, &mut g, &mut []);
    inner.jacobian_tr_mul(&clipped, &w, &mut gc, &mut []);
    for j in [1, 3] {
        assert!(
            (g[j] - gc[j]).abs() <= 1e-12 * (1.0 + gc[j].abs()),
            "{g:?} {gc:?}"
        );
    }
    // The saturated states' own components vanish (σ' = 0 there).
    assert!(g[0].abs() < 1e-12 && g[2].abs() < 1e-12, "{g:?}");
    // And a hundred times farther changes nothing.
    let mut g100 = vec![0.0; n];
    b.jacobian_tr_mul(&[1e5, 0.4, -5e5, -0.7], &w, &mut g100, &mut []);
    assert_eq!(g, g100);
}

/// With every width infinite the basis is its inner one, bit for bit, and a quadratic form.
#[test]
fn infinite_widths_leave_the_inner_basis() {
    let n = 5;
    let inner = QuadraticBasis::new(n);
    let b = SaturatedCoordinates::new(inner, &[Real::INFINITY; 5]).unwrap();
    let x = [0.3, -1.2, 2.5, 0.0, -0.4];
    let w: Vec<Real> = (0..b.len()).map(|i| 1.0 / (1.0 + i as Real)).collect();
    let (mut a, mut e) = (vec![0.0; b.len()], vec![0.0; b.len()]);
    b.eval(&x, &mut a);
    inner.eval(&x, &mut e);
    assert_eq!(a, e);
    let (mut p, mut q) = (vec![0.0; n * n], vec![0.0; n * n]);
    assert!(b.quadratic_form(&w, &mut p));
    assert!(inner.quadratic_form(&w, &mut q));
    assert_eq!(p, q);
}

/// A saturated quadratic is not a quadratic form in `x`, but the value-sign guard's form is
/// its `P`: `σᵀPσ >= 0` for all `x` exactly when `P ⪰ 0`. An indefinite `P` is negative
/// somewhere near the origin, where `σ(x) ≈ x`.
#[test]
fn the_guard_form_is_the_inner_p() {
    let n = 3;
    let inner = QuadraticBasis::new(n);
    let b = SaturatedCoordinates::new(inner, &[1.0, 1.0, Real::INFINITY]).unwrap();
    // x1² - x2² + x3² (terms x1², x1x2, x1x3, x2², x2x3, x3²): indefinite.
    let w = [1.0, 0.0, 0.0, -1.0, 0.0, 1.0];
    let (mut p, mut q) = (vec![0.0; 9], vec![0.0; 9]);
    assert!(!b.quadratic_form(&w, &mut p));
    assert!(b.leading_quadratic_form(&w, &mut p));
    inner.quadratic_form(&w, &mut q);
    assert_eq!(p, q);
    assert!(value(&b, &[0.0, 1e-3, 0.0], &w) < 0.0);
}

#[test]
fn bad_widths_are_named() {
    let q = || QuadraticBasis::new(3);
    assert_eq!(
        SaturatedCoordinates::new(q(), &[1.0, 1.0]).unwrap_err(),
        BasisError::Dimension {
            what: "the saturation widths",
            got: 2,
            expected: 3
        }
    );
    for (bad, index) in [
        ([1.0, 0.0, 1.0], 1),
        ([Real::NAN, 1.0, 1.0], 0),
        ([1.0, 1.0, -2.0], 2),
        ([1.0, 1.0, 1e-310], 2),
    ] {
        assert_eq!(
            SaturatedCoordinates::new(q(), &bad).unwrap_err(),
            BasisError::SaturationWidth { index }
        );
    }
    let big = MAX_SATURATED_DIM + 1;
    assert!(matches!(
        SaturatedCoordinates::new(QuadraticBasis::new(big), &vec![1.0; big]),
        Err(BasisError::Dimension { got, .. }) if got == big
    ));
}
