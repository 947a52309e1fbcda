//! The kinematic value term `ψ(x)`: its gradient against central finite differences, the
//! fast products against that gradient, no dependence on the states past the kinematic ones
//! (so `gᵀ∇ψ = 0` for an input map with zero kinematic rows), flatness to third order at the
//! reference, positivity, the regressors that make the exponent linear in the coefficients,
//! and the argument checks.

use proptest::prelude::*;
use saddle_core::basis::{kinematic_coefficients, Basis, BasisError, KinematicValue};
use saddle_core::math::Real;

fn psi(b: &KinematicValue, x: &[Real]) -> Real {
    let mut phi = [0.0];
    b.eval(x, &mut phi);
    phi[0]
}

/// A term on `n = 12` states reading the first `k` with coefficients `raw` (their first
/// `kinematic_coefficients(k)` entries, scaled down so that the exponent stays of order one
/// on the box `|zᵢ| <= 1` the tests draw from).
fn term(k: usize, raw: &[Real], gate: Real) -> KinematicValue {
    let scales: Vec<Real> = (0..k).map(|i| 0.5 + 0.25 * i as Real).collect();
    let c: Vec<Real> = raw[..kinematic_coefficients(k)]
        .iter()
        .map(|v| 0.3 * v)
        .collect();
    KinematicValue::new(12, &scales, k.min(3), gate, &c).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Central differences with `h = 1e-6 (1 + |x_j|)`: truncation `h² |ψ'''|/6` and rounding
    /// `ε |ψ| / h` are both below 1e-9 relative to `1 + |ψ| + |∂ψ|` for exponents of order
    /// one, so 1e-6 is a bound with three orders of margin that still catches a wrong term
    /// of the chain rule (the gate's, the radial logarithm's, a factor of a scale).
    #[test]
    fn gradient_matches_finite_differences(
        k in 1usize..=8,
        raw in proptest::collection::vec(-1.0..1.0f64, 46),
        u in proptest::collection::vec(-1.0..1.0f64, 12),
        w in -3.0..3.0f64,
        v in proptest::collection::vec(-2.0..2.0f64, 12),
        gate in 0.05..1.0f64,
    ) {
        let b = term(k, &raw, gate);
        let x: Vec<Real> = (0..12)
            .map(|i| u[i] * if i < k { b.scales()[i] } else { 5.0 })
            .collect();
        let mut jac = vec![0.0; 12];
        b.jacobian(&x, &mut jac);
        let f0 = psi(&b, &x);
        for j in 0..12 {
            let h = 1e-6 * (1.0 + x[j].abs());
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h;
            xm[j] -= h;
            let fd = (psi(&b, &xp) - psi(&b, &xm)) / (2.0 * h);
            let scale = 1.0 + f0.abs() + jac[j].abs();
            prop_assert!((fd - jac[j]).abs() <= 1e-6 * scale, "dψ/dx_{}: {} vs {}", j, jac[j], fd);
            if j >= k {
                prop_assert_eq!(jac[j], 0.0);
            }
        }
        let mut grad = vec![1.0; 12];
        b.jacobian_tr_mul(&x, &[w], &mut grad, &mut []);
        for j in 0..12 {
            prop_assert_eq!(grad[j], w * jac[j]);
        }
        let mut rho = [0.0];
        b.jacobian_mul(&x, &v, &mut rho, &mut []);
        let dense: Real = jac.iter().zip(&v).map(|(a, b)| a * b).sum();
        let mag: Real = jac.iter().zip(&v).map(|(a, b)| (a * b).abs()).sum();
        prop_assert!((rho[0] - dense).abs() <= 24.0 * Real::EPSILON * (1.0 + mag));
    }

    /// The value does not move with the non-kinematic states at all (bit for bit), and is
    /// positive wherever a kinematic state is non-zero.
    #[test]
    fn reads_only_the_kinematic_states_and_is_positive(
        raw in proptest::collection::vec(-1.0..1.0f64, 46),
        u in proptest::collection::vec(-1.0..1.0f64, 12),
        rest in proptest::collection::vec(-10.0..10.0f64, 6),
    ) {
        let b = term(6, &raw, 0.2);
        let x: Vec<Real> = (0..12).map(|i| u[i] * if i < 6 { b.scales()[i] } else { 3.0 }).collect();
        let mut y = x.clone();
        y[6..].copy_from_slice(&rest);
        prop_assert_eq!(psi(&b, &x), psi(&b, &y));
        if x[..6].iter().any(|v| *v != 0.0) {
            prop_assert!(psi(&b, &x) > 0.0);
        }
    }

    /// `ψ = γ exp(regressorsᵀ coefficients)`, the identity a log-space fit relies on; to a
    /// few roundings of the exponent (relative `1e-13` for exponents of order one).
    #[test]
    fn regressors_give_the_exponent(
        k in 1usize..=8,
        raw in proptest::collection::vec(-1.0..1.0f64, 46),
        u in proptest::collection::vec(-1.0..1.0f64, 12),
    ) {
        let b = term(k, &raw, 0.3);
        let x: Vec<Real> = (0..12).map(|i| u[i] * if i < k { b.scales()[i] } else { 1.0 }).collect();
        let mut r = vec![0.0; kinematic_coefficients(k)];
        let gate = b.regressors(&x, &mut r);
        let q: Real = r.iter().zip(b.coefficients()).map(|(a, c)| a * c).sum();
        let expected = gate * q.exp();
        prop_assert!((psi(&b, &x) - expected).abs() <= 1e-13 * expected.abs().max(Real::MIN_POSITIVE));
    }
}

/// Flat to third order at the reference: along any ray `ψ(t d) / t⁴` tends to a finite
/// limit (the gate is `s²` to leading order), so `ψ` adds nothing to the Hessian at 0. The
/// ratio at `t` and `t/2` agrees to 1e-3 once `s = t²|d|²/δ² <= 1e-4`, where the gate's next
/// term (`-s⁴`) and the exponent's linear term (`bᵀz = O(t)`) move it by less than that.
#[test]
fn flat_to_third_order_at_the_reference() {
    let raw: Vec<Real> = (0..46)
        .map(|i| ((i * 37 % 11) as Real - 5.0) / 7.0)
        .collect();
    let b = term(6, &raw, 0.5);
    let d = [0.3, -0.2, 0.1, 0.4, -0.1, 0.2, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0];
    let at = |t: Real| psi(&b, &d.map(|v| v * t)) / t.powi(4);
    let (r1, r2) = (at(1e-3), at(5e-4));
    assert!(r1 > 0.0 && ((r1 - r2) / r1).abs() < 1e-3, "{r1} {r2}");
    assert_eq!(psi(&b, &[0.0; 12]), 0.0);
    let mut jac = [1.0; 12];
    b.jacobian(&[0.0; 12], &mut jac);
    assert!(jac.iter().all(|v| *v == 0.0));
}

#[test]
fn rejects_bad_arguments() {
    let c = vec![0.0; kinematic_coefficients(6)];
    let s = [1.0; 6];
    assert!(KinematicValue::new(12, &s, 3, 0.1, &c).is_ok());
    assert_eq!(
        KinematicValue::new(0, &s, 3, 0.1, &c),
        Err(BasisError::ZeroDim)
    );
    assert!(matches!(
        KinematicValue::new(5, &s, 3, 0.1, &c),
        Err(BasisError::Dimension {
            what: "the kinematic coordinates",
            ..
        })
    ));
    assert!(matches!(
        KinematicValue::new(12, &s, 7, 0.1, &c),
        Err(BasisError::Dimension {
            what: "the radial coordinates",
            ..
        })
    ));
    assert!(matches!(
        KinematicValue::new(12, &s, 3, 0.1, &c[1..]),
        Err(BasisError::Dimension {
            what: "the exponent coefficients",
            ..
        })
    ));
    let mut bad = s;
    bad[4] = 0.0;
    assert_eq!(
        KinematicValue::new(12, &bad, 3, 0.1, &c),
        Err(BasisError::KinematicParameter {
            what: "scale",
            index: 4
        })
    );
    assert_eq!(
        KinematicValue::new(12, &s, 3, Real::NAN, &c),
        Err(BasisError::KinematicParameter {
            what: "gate radius",
            index: 0
        })
    );
    let mut cn = c.clone();
    cn[9] = Real::INFINITY;
    assert_eq!(
        KinematicValue::new(12, &s, 3, 0.1, &cn),
        Err(BasisError::KinematicParameter {
            what: "exponent coefficient",
            index: 9
        })
    );
}
