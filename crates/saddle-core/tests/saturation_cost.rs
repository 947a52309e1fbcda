//! Saturation and the saturated input cost `R_s` of eq. (16): closed form against quadrature,
//! its analytic properties, the gradient, and the greedy policy (20).

use proptest::prelude::*;
use saddle_core::math::{DMatrix, Real};
use saddle_core::saturation::{SaturatedCost, Saturation, SaturationError};

/// Adaptive Simpson quadrature (written here, independent of the closed form).
fn simpson<F: Fn(Real) -> Real + Copy>(f: F, a: Real, b: Real, tol: Real) -> Real {
    /// One panel: end points with their values, and the panel's Simpson estimate.
    fn rec<F: Fn(Real) -> Real + Copy>(
        f: F,
        (a, fa): (Real, Real),
        (b, fb): (Real, Real),
        fm: Real,
        whole: Real,
        tol: Real,
        depth: u32,
    ) -> Real {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let delta = left + right - whole;
        if depth == 0 || delta.abs() <= 15.0 * tol {
            left + right + delta / 15.0
        } else {
            rec(f, (a, fa), (m, fm), flm, left, 0.5 * tol, depth - 1)
                + rec(f, (m, fm), (b, fb), frm, right, 0.5 * tol, depth - 1)
        }
    }
    let (fa, fb, fm) = (f(a), f(b), f(0.5 * (a + b)));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    rec(f, (a, fa), (b, fb), fm, whole, tol, 60)
}

fn one_channel(ubar: Real, r: Real) -> SaturatedCost {
    SaturatedCost::diagonal(Saturation::new(&[ubar]).unwrap(), &[r]).unwrap()
}

/// Channel parameters: bound in [0.1, 10], weight in [0.1, 10], position z = u/ū.
fn params() -> impl Strategy<Value = (Real, Real)> {
    (0.1..10.0f64, 0.1..10.0f64)
}

proptest! {
    /// Closed form == 2 ∫₀ᵘ r ū artanh(v/ū) dv by quadrature. Simpson runs at absolute
    /// tolerance 1e-14·rū² (the cost's scale); the log singularity of the integrand at v = ū
    /// is integrable and the adaptive bisection resolves it for |z| <= 0.999. The 1e-10
    /// relative bound leaves margin for the quadrature's error estimate (not a guarantee).
    #[test]
    fn closed_form_matches_quadrature((ubar, r) in params(), z in -0.999..0.999f64) {
        let c = one_channel(ubar, r);
        let u = z * ubar;
        let integrand = |v: Real| 2.0 * r * ubar * libm::atanh(v / ubar);
        let scale = r * ubar * ubar;
        let q = simpson(integrand, 0.0, u, 1e-14 * scale);
        let cf = c.cost(&[u]);
        prop_assert!((cf - q).abs() <= 1e-10 * cf.abs().max(scale * 1e-3),
            "closed {cf} quad {q} at z = {z}");
    }

    /// R_s >= 0 and even (exactly: the implementation only sees |u|).
    #[test]
    fn nonnegative_and_even((ubar, r) in params(), z in -1.0..1.0f64) {
        let c = one_channel(ubar, r);
        let u = z * ubar;
        let v = c.cost(&[u]);
        prop_assert!(v >= 0.0);
        prop_assert_eq!(v, c.cost(&[-u]));
    }

    /// Convex: the second difference matches d²R_s/du² = 2r/(1-z²) > 0. With step
    /// h = 1e-4 ū the truncation error is (h²/12) R_s'''' / R_s'' = O(h²/(ū²(1-|z|)²))
    /// <= 1e-6 for |z| <= 0.9, and rounding adds eps·R_s/h² ~ 1e-8 relative.
    #[test]
    fn convex((ubar, r) in params(), z in -0.9..0.9f64) {
        let c = one_channel(ubar, r);
        let (u, h) = (z * ubar, 1e-4 * ubar);
        let d2 = (c.cost(&[u + h]) - 2.0 * c.cost(&[u]) + c.cost(&[u - h])) / (h * h);
        let exact = 2.0 * r / (1.0 - z * z);
        prop_assert!(d2 > 0.0);
        prop_assert!((d2 - exact).abs() <= 1e-5 * exact, "d2 {d2} exact {exact}");
    }

    /// Small inputs: R_s = r u² + r u⁴/(6ū²) + O(u⁶/ū⁴), i.e. R_s - uᵀRu = O(u⁴/ū²).
    /// The series of the closed form, r ū² Σ z^{2k}/(k(2k-1)), bounds the remainder after the
    /// u⁴ term by r ū² z⁶/(15(1-z²)); rounding of R_s adds a few eps·R_s.
    #[test]
    fn quadratic_for_small_inputs((ubar, r) in params(), z in -0.1..0.1f64) {
        let c = one_channel(ubar, r);
        let u = z * ubar;
        let v = c.cost(&[u]);
        let quartic = r * u.powi(4) / (6.0 * ubar * ubar);
        let bound = r * ubar * ubar * z.powi(6) / (15.0 * (1.0 - z * z)) + 4.0 * f64::EPSILON * v;
        prop_assert!((v - r * u * u - quartic).abs() <= bound);
    }

    /// sat ∘ sat⁻¹ = id on (-ū, ū): the composition's forward error is about eps·|z|·ū
    /// (tanh's slope 1-z² cancels artanh's condition 1/(1-z²)), so 4 eps ū.
    /// sat⁻¹ ∘ sat = id for |v| <= 3ū: there artanh amplifies tanh's rounding by
    /// 1/(1-tanh²(3)) < 102, so 1e-12 relative.
    #[test]
    fn sat_inverse_roundtrip(ubar in 0.1..10.0f64, z in -0.999999..0.999999f64, w in -3.0..3.0f64) {
        let s = Saturation::new(&[ubar]).unwrap();
        let mut v = [0.0];
        s.inverse(&[z * ubar], &mut v).unwrap();
        let mut back = [0.0];
        s.apply(&v, &mut back);
        prop_assert!((back[0] - z * ubar).abs() <= 4.0 * f64::EPSILON * ubar);

        let mut sv = [0.0];
        s.apply(&[w * ubar], &mut sv);
        prop_assert!(sv[0].abs() < ubar);
        s.inverse(&sv, &mut v).unwrap();
        prop_assert!((v[0] - w * ubar).abs() <= 1e-12 * ubar.max((w * ubar).abs()));
    }

    /// d sat/dv = 1 - tanh²(v/ū) against central differences. With h = 1e-6 ū the
    /// truncation (h²/6)|sat'''| <= (h²/6)·2/ū² ~ 3e-13 and the rounding eps·ū/h ~ 2e-10,
    /// so 1e-8 absolute.
    #[test]
    fn sat_slope_matches_finite_differences(ubar in 0.1..10.0f64, z in -5.0..5.0f64) {
        let s = Saturation::new(&[ubar]).unwrap();
        let (v, h) = (z * ubar, 1e-6 * ubar);
        let fd = (s.sat_channel(0, v + h) - s.sat_channel(0, v - h)) / (2.0 * h);
        prop_assert!((fd - s.sat_derivative_channel(0, v)).abs() <= 1e-8);
    }

    /// ∂R_s/∂u = 2 R sat⁻¹(u) against central differences on a mixed problem: two bounded
    /// channels and two unbounded channels coupled through R. Step h = 1e-6 (bounds >= 0.5):
    /// truncation (h²/6) R_s''' <= 1e-12·r/(ū(1-|z|)³) and rounding eps·R_s/h ~ 1e-9, so
    /// 1e-7 absolute on gradients of order r·ū·artanh(0.9) ~ 10.
    #[test]
    fn gradient_matches_finite_differences(
        b0 in 0.5..5.0f64, b1 in 0.5..5.0f64,
        z0 in -0.9..0.9f64, z1 in -0.9..0.9f64,
        u2 in -3.0..3.0f64, u3 in -3.0..3.0f64,
        r0 in 0.2..5.0f64, r1 in 0.2..5.0f64, c23 in -0.5..0.5f64,
    ) {
        let cost = mixed_cost(b0, b1, r0, r1, c23);
        let u = [z0 * b0, z1 * b1, u2, u3];
        let mut g = [0.0; 4];
        cost.gradient(&u, &mut g);
        let h = 1e-6;
        for i in 0..4 {
            let (mut up, mut dn) = (u, u);
            up[i] += h;
            dn[i] -= h;
            let fd = (cost.cost(&up) - cost.cost(&dn)) / (2.0 * h);
            prop_assert!((fd - g[i]).abs() <= 1e-7 * (1.0 + g[i].abs()), "i {i} fd {fd} g {}", g[i]);
        }
    }

    /// The greedy policy (20) minimises H_u(u) = pᵀu + R_s(u): it lies strictly inside the
    /// box, the stationarity residual p + ∂R_s/∂u(u*) vanishes (relative 1e-9: sat⁻¹ at
    /// |z| <= tanh(5) amplifies rounding by at most 1/(1-tanh²5) ~ 5.5e3), and random feasible
    /// perturbations never decrease H_u (convexity; allowance 1e-12 relative for rounding).
    #[test]
    fn greedy_minimises_hamiltonian(
        b0 in 0.5..5.0f64, b1 in 0.5..5.0f64,
        s0 in -5.0..5.0f64, s1 in -5.0..5.0f64,
        p2 in -3.0..3.0f64, p3 in -3.0..3.0f64,
        r0 in 0.2..5.0f64, r1 in 0.2..5.0f64, c23 in -0.5..0.5f64,
        d in proptest::array::uniform4(-1.0..1.0f64),
    ) {
        let cost = mixed_cost(b0, b1, r0, r1, c23);
        // p chosen so that |½ R⁻¹ p| / ū = |s| on the bounded channels.
        let p = [2.0 * r0 * b0 * s0, 2.0 * r1 * b1 * s1, p2, p3];
        let mut u = [0.0; 4];
        cost.greedy(&p, &mut u);
        prop_assert!(u[0].abs() < b0 && u[1].abs() < b1);
        let mut g = [0.0; 4];
        cost.gradient(&u, &mut g);
        for i in 0..4 {
            prop_assert!((p[i] + g[i]).abs() <= 1e-9 * (1.0 + p[i].abs()), "i {i}: {} vs {}", p[i], g[i]);
        }
        let h = |u: &[Real; 4]| p.iter().zip(u).map(|(a, b)| a * b).sum::<Real>() + cost.cost(u);
        let h0 = h(&u);
        for t in [1e-3, 1e-2, 1e-1] {
            let mut v = u;
            for i in 0..4 {
                v[i] += t * d[i];
            }
            v[0] = v[0].clamp(-0.999 * b0, 0.999 * b0);
            v[1] = v[1].clamp(-0.999 * b1, 0.999 * b1);
            prop_assert!(h(&v) >= h0 - 1e-12 * (1.0 + h0.abs()));
        }
    }
}

fn mixed_cost(b0: Real, b1: Real, r0: Real, r1: Real, c23: Real) -> SaturatedCost {
    let sat = Saturation::new(&[b0, b1, Real::INFINITY, Real::INFINITY]).unwrap();
    let mut r = DMatrix::<Real>::zeros(4, 4);
    r[(0, 0)] = r0;
    r[(1, 1)] = r1;
    r[(2, 2)] = 1.0;
    r[(3, 3)] = 1.5;
    r[(2, 3)] = c23;
    r[(3, 2)] = c23;
    SaturatedCost::new(sat, r).unwrap()
}

#[test]
fn unbounded_channels_are_quadratic() {
    // R_s(u) = uᵀRu exactly when no channel is bounded (eq. 16 with sat = id).
    let r = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
    let c = SaturatedCost::new(Saturation::unbounded(2), r).unwrap();
    let u = [0.3, -1.7];
    let q = 2.0 * 0.09 + 2.0 * 0.5 * 0.3 * -1.7 + 1.0 * 1.7 * 1.7;
    assert!((c.cost(&u) - q).abs() <= 1e-15 * q);
    let mut out = [0.0; 2];
    // Unconstrained greedy: u* = -½ R⁻¹ p.
    c.greedy(&[1.0, 2.0], &mut out);
    let det = 2.0 - 0.25;
    let expect = [
        -0.5 * (1.0 * 1.0 - 0.5 * 2.0) / det,
        -0.5 * (2.0 * 2.0 - 0.5 * 1.0) / det,
    ];
    assert!((out[0] - expect[0]).abs() < 1e-15 && (out[1] - expect[1]).abs() < 1e-15);
}

#[test]
fn boundary_and_outside_of_domain() {
    // At |u| = ū the integral is finite: r ū² · 2 ln 2. Beyond, +inf.
    let c = one_channel(2.0, 3.0);
    let edge = 3.0 * 4.0 * 2.0 * core::f64::consts::LN_2;
    assert!((c.cost(&[2.0]) - edge).abs() <= 1e-15 * edge);
    assert!((c.cost(&[-2.0]) - edge).abs() <= 1e-15 * edge);
    // Continuity into the boundary: R_s(ū(1-δ)) - R_s(ū) = O(δ ln δ).
    let near = c.cost(&[2.0 * (1.0 - 1e-12)]);
    assert!(near < edge && edge - near < 1e-9);
    assert_eq!(c.cost(&[2.0 + 1e-12]), Real::INFINITY);
    assert!(c.cost(&[Real::NAN]).is_nan());
    let mut g = [0.0];
    c.gradient(&[2.0], &mut g);
    assert_eq!(g[0], Real::INFINITY);
    let s = c.saturation();
    assert_eq!(
        s.inverse(&[2.0], &mut g),
        Err(SaturationError::OutOfRange {
            channel: 0,
            value: 2.0,
            bound: 2.0
        })
    );
    assert!(s.inverse(&[Real::NAN], &mut g).is_err());
    // A hard-saturated greedy input rounds onto the bound; its cost stays finite.
    let mut u = [0.0];
    c.greedy(&[1e9], &mut u);
    assert_eq!(u[0], -2.0);
    assert!((c.cost(&u) - edge).abs() <= 1e-15 * edge);
    // The series/closed-form switch at |z| = 1/4 is seamless (both are accurate there).
    let lo = c.cost(&[0.5 * (1.0 - 1e-15)]);
    let hi = c.cost(&[0.5]);
    assert!((hi - lo).abs() <= 1e-14 * hi);
}

#[test]
fn tiny_inputs_keep_relative_accuracy() {
    // The direct log form would lose all digits here (cancellation); the series keeps them.
    let c = one_channel(1.0, 1.0);
    for u in [1e-3, 1e-8, 1e-150] {
        let v = c.cost(&[u]);
        // Series through z⁶; the next term z⁸/28 is below 1e-19 relative for u <= 1e-3.
        let expect = u * u + u.powi(4) / 6.0 + u.powi(6) / 15.0;
        assert!(
            (v - expect).abs() <= 2.0 * f64::EPSILON * expect,
            "u {u}: {v} vs {expect}"
        );
    }
    assert_eq!(c.cost(&[0.0]), 0.0);
}

#[test]
fn saturation_values_and_slope() {
    let s = Saturation::new(&[2.0, Real::INFINITY]).unwrap();
    let mut out = [0.0; 2];
    s.apply(&[1.0, 7.0], &mut out);
    assert!((out[0] - 2.0 * libm::tanh(0.5)).abs() < 1e-15);
    assert_eq!(out[1], 7.0);
    assert!((s.sat_derivative_channel(0, 1.0) - (1.0 - libm::tanh(0.5).powi(2))).abs() < 1e-15);
    assert_eq!(s.sat_derivative_channel(1, 3.0), 1.0);
    let mut v = [1.0, 7.0];
    s.apply_in_place(&mut v);
    assert_eq!(v, out);
    assert!(s.is_bounded(0) && !s.is_bounded(1));
}

#[test]
fn constructor_validation() {
    assert_eq!(
        Saturation::new(&[1.0, 0.0]),
        Err(SaturationError::BadBound {
            channel: 1,
            value: 0.0
        })
    );
    assert!(matches!(
        Saturation::new(&[-1.0]),
        Err(SaturationError::BadBound { channel: 0, .. })
    ));
    assert!(matches!(
        Saturation::new(&[Real::NAN]),
        Err(SaturationError::BadBound { channel: 0, .. })
    ));
    let sat = Saturation::new(&[1.0, Real::INFINITY]).unwrap();
    let err = |r: DMatrix<Real>| SaturatedCost::new(sat.clone(), r).unwrap_err();
    assert_eq!(
        err(DMatrix::identity(3, 3)),
        SaturationError::Shape {
            rows: 3,
            cols: 3,
            m: 2
        }
    );
    assert_eq!(
        err(DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.2, 1.0])),
        SaturationError::NotSymmetric { row: 1, col: 0 }
    );
    assert_eq!(
        err(DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.1, 1.0])),
        SaturationError::CouplesBoundedChannel {
            row: 1,
            col: 0,
            value: 0.1
        }
    );
    assert_eq!(
        err(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0])),
        SaturationError::NotPositiveDefinite
    );
    assert!(matches!(
        err(DMatrix::from_row_slice(
            2,
            2,
            &[1.0, 0.0, 0.0, Real::INFINITY]
        )),
        SaturationError::NonFinite { row: 1, col: 1, .. }
    ));
    // Messages name the field.
    let msg = format!(
        "{}",
        SaturationError::BadBound {
            channel: 3,
            value: -1.0
        }
    );
    assert!(msg.contains("ubar[3]"), "{msg}");
}
