//! The saturation-scale critic features `h_j = ū_j²(ln cosh s_j - s_j²/2)`, `s_j = K_j x/ū_j`:
//! values against the closed form written with `std`'s `cosh` and `ln`, the two branches of
//! the evaluation against each other where they meet, the analytic gradient and Hessian
//! against finite differences, the fast products against the dense Jacobian, the behaviour at
//! the reference and far from it, and the constructor's checks.

use proptest::prelude::*;
use saddle_core::basis::{Basis, BasisError, SaturationFeatures};
use saddle_core::math::Real;

/// A random `m x n` gain, bounds, a state and weights, scaled so that `|s_j|` ranges from
/// about 0 to 10 (both branches of the evaluation, and the saturated tail).
#[derive(Debug, Clone)]
struct Case {
    f: SaturationFeatures,
    x: Vec<Real>,
    w: Vec<Real>,
    v: Vec<Real>,
}

fn case() -> impl Strategy<Value = Case> {
    (1usize..=12, 1usize..=4)
        .prop_flat_map(|(n, m)| {
            (
                Just(n),
                proptest::collection::vec(-3.0..3.0f64, n * m),
                proptest::collection::vec(0.05..5.0f64, m),
                proptest::collection::vec(-1.0..1.0f64, n),
                proptest::collection::vec(-2.0..2.0f64, m),
                proptest::collection::vec(-1.0..1.0f64, n),
            )
        })
        .prop_map(|(n, gain, bounds, x, w, v)| Case {
            f: SaturationFeatures::new(n, &gain, &bounds).unwrap(),
            x,
            w,
            v,
        })
}

fn s_of(f: &SaturationFeatures, j: usize, x: &[Real]) -> Real {
    let n = f.dim();
    let k = &f.gain()[j * n..(j + 1) * n];
    k.iter().zip(x).map(|(a, b)| a * b).sum::<Real>() / f.bounds()[j]
}

fn dense_jacobian(f: &SaturationFeatures, x: &[Real]) -> Vec<Real> {
    let mut jac = vec![0.0; f.len() * f.dim()];
    f.jacobian(x, &mut jac);
    jac
}

/// The gradient of `V = wᵀh` by central differences of `eval`, step `h`.
fn fd_gradient(f: &SaturationFeatures, x: &[Real], w: &[Real], h: Real) -> Vec<Real> {
    let mut phi = vec![0.0; f.len()];
    let mut value = |y: &[Real]| {
        f.eval(y, &mut phi);
        phi.iter().zip(w).map(|(a, b)| a * b).sum::<Real>()
    };
    (0..x.len())
        .map(|i| {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[i] += h;
            xm[i] -= h;
            (value(&xp) - value(&xm)) / (2.0 * h)
        })
        .collect()
}

/// `Σ_j |w_j| ū_j² |K_j|²/ū_j² · (1 + |s_j|)`-type scale of the derivatives, used to state
/// the finite-difference tolerances relative to the problem's own size.
fn scale(f: &SaturationFeatures, w: &[Real]) -> Real {
    let n = f.dim();
    (0..f.len())
        .map(|j| {
            let k2: Real = f.gain()[j * n..(j + 1) * n].iter().map(|a| a * a).sum();
            w[j].abs() * (1.0 + k2)
        })
        .sum::<Real>()
        + 1e-300
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// The closed form written with `std`: `ū²(ln(cosh s) - s²/2)` for `0.05 <= |s| <= 20`,
    /// where `cosh` does not overflow; `ln(cosh s)` rounds to an absolute `ε (1 + s)` and the
    /// subtraction of `s²/2` to `ε s²` (asserted at 1e-13 of `ū² (1 + s²)`).
    #[test]
    fn values_match_the_closed_form(c in case()) {
        let mut phi = vec![0.0; c.f.len()];
        c.f.eval(&c.x, &mut phi);
        for (j, &p) in phi.iter().enumerate() {
            let s = s_of(&c.f, j, &c.x);
            let ub = c.f.bounds()[j];
            if (0.05..=20.0).contains(&s.abs()) {
                let want = ub * ub * (s.cosh().ln() - 0.5 * s * s);
                prop_assert!((p - want).abs() <= 1e-13 * ub * ub * (1.0 + s * s),
                    "s = {s}: {p} vs {want}");
            }
            // Deflated: never above 0 (ln cosh s <= s²/2), and at most s²/2 below it.
            prop_assert!(p <= 0.0 && p >= -0.5 * ub * ub * s * s - 1e-300);
        }
    }

    /// Central differences with `h = 1e-6`: truncation `h² sup|V'''|/6` and rounding
    /// `ε |V| / h`, both below 1e-8 of the derivatives' scale for states of size 1 (asserted
    /// at 1e-6 of it, to leave a margin for the largest `|K|`).
    #[test]
    fn gradient_matches_finite_differences(c in case()) {
        let mut grad = vec![0.0; c.f.dim()];
        c.f.jacobian_tr_mul(&c.x, &c.w, &mut grad, &mut []);
        let fd = fd_gradient(&c.f, &c.x, &c.w, 1e-6);
        let tol = 1e-6 * scale(&c.f, &c.w);
        for (a, b) in grad.iter().zip(&fd) {
            prop_assert!((a - b).abs() <= tol, "{a} vs {b} (tol {tol:e})");
        }
    }

    /// The Hessian against central differences of the analytic gradient, `h = 1e-6`
    /// (truncation `h² sup|V''''|/6`, rounding `ε |∇V| / h`; asserted at 1e-6 of the scale),
    /// and exactly symmetric.
    #[test]
    fn hessian_matches_finite_differences(c in case()) {
        let n = c.f.dim();
        let mut hess = vec![0.0; n * n];
        c.f.hessian_add(&c.x, &c.w, &mut hess);
        let h = 1e-6;
        let tol = 1e-6 * scale(&c.f, &c.w);
        for i in 0..n {
            let (mut xp, mut xm) = (c.x.clone(), c.x.clone());
            xp[i] += h;
            xm[i] -= h;
            let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
            c.f.jacobian_tr_mul(&xp, &c.w, &mut gp, &mut []);
            c.f.jacobian_tr_mul(&xm, &c.w, &mut gm, &mut []);
            for l in 0..n {
                let fd = (gp[l] - gm[l]) / (2.0 * h);
                prop_assert!((hess[l * n + i] - fd).abs() <= tol,
                    "H[{l},{i}] = {} vs {fd}", hess[l * n + i]);
                prop_assert_eq!(hess[i * n + l], hess[l * n + i]);
            }
        }
    }

    /// The products against the dense Jacobian, to rounding (`n` terms of size at most
    /// `|J| |w|`: 1e-13 of the scale).
    #[test]
    fn products_match_the_dense_jacobian(c in case()) {
        let (n, m) = (c.f.dim(), c.f.len());
        let jac = dense_jacobian(&c.f, &c.x);
        let mut grad = vec![0.0; n];
        c.f.jacobian_tr_mul(&c.x, &c.w, &mut grad, &mut []);
        let mut rho = vec![0.0; m];
        c.f.jacobian_mul(&c.x, &c.v, &mut rho, &mut []);
        let tol = 1e-13 * scale(&c.f, &c.w).max(1.0);
        for i in 0..n {
            let want: Real = (0..m).map(|j| jac[j * n + i] * c.w[j]).sum();
            prop_assert!((grad[i] - want).abs() <= tol);
        }
        for j in 0..m {
            let want: Real = (0..n).map(|i| jac[j * n + i] * c.v[i]).sum();
            prop_assert!((rho[j] - want).abs() <= tol * (1.0 + c.v.len() as Real));
        }
    }
}

/// `ln cosh s - s²/2` written with `std`, without cancellation in `cosh s - 1`:
/// `ln(1 + 2 sinh²(s/2)) - s²/2` (relative error about `6ε/s²`: 1.3e-11 at `s = 1e-2`).
fn reference(s: Real) -> Real {
    let sh = (0.5 * s).sinh();
    (2.0 * sh * sh).ln_1p() - 0.5 * s * s
}

/// Where the forms meet (`|s| = 1e-2` and `|s| = 1`) each side agrees with the reference to
/// the larger of their errors (1.3e-11 relative; asserted at 1e-10); far below, the series is
/// the value to its truncation (asserted against the series' own next terms, 1e-15).
#[test]
fn branches_agree_where_they_meet() {
    let f = SaturationFeatures::new(1, &[1.0], &[1.0]).unwrap();
    let mut p = [0.0];
    for s in [1e-2, -1e-2, 1.0, -1.0] {
        for x in [s * (1.0 - 1e-12), s * (1.0 + 1e-12)] {
            f.eval(&[x], &mut p);
            let want = reference(x);
            assert!(
                ((p[0] - want) / want).abs() < 1e-10,
                "s = {x}: {} vs {want}",
                p[0]
            );
        }
    }
    let s: Real = 1e-3;
    f.eval(&[s], &mut p);
    let series = -s.powi(4) / 12.0 + s.powi(6) / 45.0 - 17.0 * s.powi(8) / 2520.0;
    assert!(((p[0] - series) / series).abs() < 1e-15);
}

/// At the reference every feature, its gradient and its Hessian vanish (the quadratic part
/// is taken out: the critic's Hessian at `0` stays its quadratic terms'); far out the
/// feature grows as `ū²(|s| - ln 2 - s²/2)` (exact to `ū² e^{-2|s|}`, below 1e-17 at
/// `|s| = 20`).
#[test]
fn vanishes_to_fourth_order_at_zero_and_is_linear_far_out() {
    let gain = [0.3, -1.2, 2.0, 0.5, 0.0, -0.7];
    let f = SaturationFeatures::new(3, &gain, &[0.25, 4.0]).unwrap();
    let zero = [0.0; 3];
    let mut phi = [1.0; 2];
    f.eval(&zero, &mut phi);
    assert_eq!(phi, [0.0, 0.0]);
    let mut grad = [1.0; 3];
    f.jacobian_tr_mul(&zero, &[1.0, -2.0], &mut grad, &mut []);
    assert_eq!(grad, [0.0; 3]);
    let mut hess = [0.0; 9];
    f.hessian_add(&zero, &[1.0, -2.0], &mut hess);
    assert_eq!(hess, [0.0; 9]);

    let g = SaturationFeatures::new(1, &[1.0], &[0.5]).unwrap();
    for s in [-20.0, 20.0] {
        let mut p = [0.0];
        g.eval(&[0.5 * s], &mut p);
        let want = 0.25 * (Real::abs(s) - core::f64::consts::LN_2 - 0.5 * s * s);
        assert!(
            (p[0] - want).abs() <= 1e-14 * want.abs(),
            "{} vs {want}",
            p[0]
        );
    }
}

#[test]
fn constructor_checks_its_arguments() {
    assert_eq!(
        SaturationFeatures::new(0, &[], &[1.0]),
        Err(BasisError::ZeroDim)
    );
    assert_eq!(
        SaturationFeatures::new(2, &[], &[]),
        Err(BasisError::NoTerms)
    );
    assert!(matches!(
        SaturationFeatures::new(2, &[1.0], &[1.0]),
        Err(BasisError::Dimension {
            got: 1,
            expected: 2,
            ..
        })
    ));
    assert!(matches!(
        SaturationFeatures::new(1, &[Real::NAN], &[1.0]),
        Err(BasisError::NonFiniteParameter { index: 0, .. })
    ));
    for bad in [0.0, -1.0, 1e-320, Real::INFINITY, Real::NAN] {
        assert_eq!(
            SaturationFeatures::new(1, &[1.0, 1.0], &[1.0, bad]),
            Err(BasisError::SaturationBound { index: 1 }),
            "{bad}"
        );
    }
}

/// `Stacked` is the concatenation: its values, Jacobian and products are the two bases'
/// (exactly: the same operations in the same order, plus one addition per gradient entry,
/// asserted at 1e-15 of the gradient's size), its names continue across the seam, and its
/// quadratic form is the first basis's only while the second's weights are zero.
#[test]
fn stacked_is_the_concatenation() {
    use saddle_core::basis::{QuadraticBasis, Stacked};
    let quad = QuadraticBasis::new(3);
    let sat = SaturationFeatures::new(3, &[0.3, -1.2, 2.0, 0.5, 0.0, -0.7], &[0.25, 4.0]).unwrap();
    let st = Stacked::new(&quad, &sat).unwrap();
    assert_eq!(st.len(), 8);
    let x = [0.4, -0.9, 0.3];
    let w = [1.0, 0.2, -0.3, 2.0, 0.1, 0.5, 3.0, -1.5];
    let (mut phi, mut p1, mut p2) = (vec![0.0; 8], vec![0.0; 6], vec![0.0; 2]);
    st.eval(&x, &mut phi);
    quad.eval(&x, &mut p1);
    sat.eval(&x, &mut p2);
    assert_eq!(phi, [p1, p2].concat());
    let mut jac = vec![0.0; 24];
    st.jacobian(&x, &mut jac);
    let mut scratch = vec![0.0; st.scratch_len()];
    let mut grad = vec![0.0; 3];
    st.jacobian_tr_mul(&x, &w, &mut grad, &mut scratch);
    for i in 0..3 {
        let want: Real = (0..8).map(|j| jac[j * 3 + i] * w[j]).sum();
        assert!((grad[i] - want).abs() <= 1e-15 * (1.0 + want.abs()) * 8.0);
    }
    let v = [0.1, 0.2, -0.4];
    let mut rho = vec![0.0; 8];
    st.jacobian_mul(&x, &v, &mut rho, &mut scratch);
    for (j, r) in rho.iter().enumerate() {
        let want: Real = (0..3).map(|i| jac[j * 3 + i] * v[i]).sum();
        assert!((r - want).abs() <= 1e-15 * (1.0 + want.abs()) * 3.0);
    }
    let mut name = String::new();
    st.write_name(6, &mut name).unwrap();
    assert_eq!(name, "sat1");
    let mut p = vec![0.0; 9];
    assert!(!st.quadratic_form(&w, &mut p));
    let mut wq = w;
    wq[6] = 0.0;
    wq[7] = 0.0;
    assert!(st.quadratic_form(&wq, &mut p));
    let quad4 = QuadraticBasis::new(4);
    assert!(Stacked::new(&quad4, &sat).is_none());
}
