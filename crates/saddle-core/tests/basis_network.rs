//! The quadratic + tanh-network critic basis: analytic derivatives against finite differences
//! and an independent reference implementation, the fast products against the dense
//! Jacobian, the centring at the reference, the quadratic part against `QuadraticBasis`, and
//! construction (seeds, flat parameters, argument checks).
//!
//! Tolerances are bounds, not guesses. Truncation bounds use the derivatives of the network
//! bounded from its weights (`feature_bounds`: Faà di Bruno with `sup|σ^(m)|`); rounding
//! bounds are `(number of operations) · ε · (sum of the magnitudes of the terms)`.

mod common;

use common::generic::Generic;
use proptest::prelude::*;
use saddle_core::basis::{
    Basis, BasisError, NetworkDims, QuadraticBasis, QuadraticNetworkBasis, MAX_WIDTH,
    QUADROTOR_INPUT_SCALES,
};
use saddle_core::math::Real;

const EPS: Real = Real::EPSILON;

/// `sup |σ^(m)|` of `σ = tanh` for `m = 1..4`: `1`, `4/(3√3)`, `2`, and `max 8t(1-t²)(2-3t²)`
/// over `t ∈ [0, 1)` (4.086 at `t ≈ 0.40`), each rounded up.
const TANH_DERIVATIVE_SUP: [Real; 4] = [1.0, 0.7699, 2.0, 4.087];

/// A random basis, a point in (slightly beyond) its input envelope `|x_j| <= 1.2 c_j`, critic
/// weights and a tangent vector.
#[derive(Debug, Clone)]
struct Case {
    b: QuadraticNetworkBasis,
    x: Vec<Real>,
    w: Vec<Real>,
    v: Vec<Real>,
}

fn case() -> impl Strategy<Value = Case> {
    let dims = prop_oneof![
        Just((12, 32, 32)),
        Just((12, 64, 64)),
        Just((3, 5, 7)),
        Just((5, 9, 4)),
        Just((1, 1, 1)),
    ];
    (dims, any::<u64>())
        .prop_flat_map(|((n, h1, h2), seed)| {
            let dims = NetworkDims { n, h1, h2 };
            (
                Just(dims),
                Just(seed),
                proptest::collection::vec(0.5..5.0f64, n),
                proptest::collection::vec(-1.2..1.2f64, n),
                proptest::collection::vec(-2.0..2.0f64, dims.basis_len()),
                proptest::collection::vec(-1.0..1.0f64, n),
            )
        })
        .prop_map(|(dims, seed, sc, u, w, v)| {
            let scales = if dims.n == 12 {
                QUADROTOR_INPUT_SCALES.to_vec()
            } else {
                sc
            };
            let b = QuadraticNetworkBasis::random(dims, &scales, seed).unwrap();
            let x = u.iter().zip(&scales).map(|(u, c)| u * c).collect();
            let v = v.iter().zip(&scales).map(|(v, c)| v * c).collect();
            Case { b, x, w, v }
        })
}

fn q_len(b: &QuadraticNetworkBasis) -> usize {
    b.quadratic().len()
}

/// `A = W1 diag(1/c)`, row-major `H1 x n`: the first layer as seen by the state.
fn first_layer(b: &QuadraticNetworkBasis) -> Vec<Real> {
    let n = b.dims().n;
    b.w1()
        .chunks_exact(n)
        .flat_map(|row| row.iter().zip(b.input_scales()).map(|(w, c)| w / c))
        .collect()
}

/// Reference implementation, written from the formula with plain loops:
/// `h(x) = tanh(W2 tanh(W1 (x ⊘ c) + b1) + b2)` and its activations.
fn naive_h(b: &QuadraticNetworkBasis, x: &[Real]) -> (Vec<Real>, Vec<Real>) {
    let NetworkDims { n, h1, h2 } = b.dims();
    let (w1, b1, w2, b2, c) = (b.w1(), b.b1(), b.w2(), b.b2(), b.input_scales());
    let mut a1 = vec![0.0; h1];
    for i in 0..h1 {
        let mut z = b1[i];
        for j in 0..n {
            z += w1[i * n + j] * (x[j] / c[j]);
        }
        a1[i] = z.tanh();
    }
    let mut h = vec![0.0; h2];
    for k in 0..h2 {
        let mut z = b2[k];
        for i in 0..h1 {
            z += w2[k * h1 + i] * a1[i];
        }
        h[k] = z.tanh();
    }
    (h, a1)
}

/// `∇h(0)`, row-major `H2 x n`, by the chain rule with plain loops.
fn naive_dh0(b: &QuadraticNetworkBasis) -> Vec<Real> {
    let NetworkDims { n, h1, h2 } = b.dims();
    let (h, a1) = naive_h(b, &vec![0.0; n]);
    let a = first_layer(b);
    let w2 = b.w2();
    let mut g = vec![0.0; h2 * n];
    for k in 0..h2 {
        for j in 0..n {
            let mut s = 0.0;
            for i in 0..h1 {
                s += w2[k * h1 + i] * (1.0 - a1[i] * a1[i]) * a[i * n + j];
            }
            g[k * n + j] = (1.0 - h[k] * h[k]) * s;
        }
    }
    g
}

/// Per feature `k`, bounds `[F1, F2, F3, F4]` on every `m`-th partial derivative of
/// `tanh(z2_k(x))`, anywhere, in directions along which the first-layer inputs change at
/// most by `rho_i` per unit step (`rho_i = |A_ij|` for coordinate `j`, `max_j |A_ij|` for
/// mixed partials). With `Z_m = sup|σ^(m)| Σ_i |W2_ki| rho_iᵐ` bounding the `m`-th partials of
/// `z2_k`, Faà di Bruno's partitions give `F1 = Z1`, `F2 = T2 Z1² + Z2`,
/// `F3 = T3 Z1³ + 3 T2 Z1 Z2 + Z3`, `F4 = T4 Z1⁴ + 6 T3 Z1² Z2 + T2 (3 Z2² + 4 Z1 Z3) + Z4`.
/// The centring is affine, so `h̃_k` has the same partials of order >= 2.
fn feature_bounds(b: &QuadraticNetworkBasis, rho: &[Real]) -> Vec<[Real; 4]> {
    let NetworkDims { h1, .. } = b.dims();
    let t = TANH_DERIVATIVE_SUP;
    b.w2()
        .chunks_exact(h1)
        .map(|row| {
            let mut z = [0.0; 4];
            for (m, zm) in z.iter_mut().enumerate() {
                *zm = t[m]
                    * row
                        .iter()
                        .zip(rho)
                        .map(|(w, r)| w.abs() * r.powi(m as i32 + 1))
                        .sum::<Real>();
            }
            [
                z[0],
                t[1] * z[0] * z[0] + z[1],
                t[2] * z[0].powi(3) + 3.0 * t[1] * z[0] * z[1] + z[2],
                t[3] * z[0].powi(4)
                    + 6.0 * t[2] * z[0] * z[0] * z[1]
                    + t[1] * (3.0 * z[1] * z[1] + 4.0 * z[0] * z[2])
                    + z[3],
            ]
        })
        .collect()
}

/// `rho_i = max_j |A_ij|`: the uniform rate for mixed partials.
fn rho_uniform(b: &QuadraticNetworkBasis) -> Vec<Real> {
    let n = b.dims().n;
    first_layer(b)
        .chunks_exact(n)
        .map(|r| r.iter().fold(0.0, |m: Real, a| m.max(a.abs())))
        .collect()
}

/// Rounding bound of `eval`'s network feature `k` at `x`: `z1` sums `n + 1` terms, `z2`
/// sums `H1 + 1` (each error carried by `|W2_ki|` through `σ' <= 1`), then `- h(0) - ∇h(0) x`
/// adds `n + 2` more, all relative to the magnitudes of the terms.
fn eval_rounding(b: &QuadraticNetworkBasis, dh0: &[Real], x: &[Real], k: usize) -> Real {
    let NetworkDims { n, h1, .. } = b.dims();
    let a = first_layer(b);
    let row = &b.w2()[k * h1..(k + 1) * h1];
    let z1_mag: Vec<Real> = (0..h1)
        .map(|i| b.b1()[i].abs() + (0..n).map(|j| (a[i * n + j] * x[j]).abs()).sum::<Real>())
        .collect();
    let z2_mag: Real = b.b2()[k].abs()
        + row
            .iter()
            .zip(&z1_mag)
            .map(|(w, m)| w.abs() * (1.0 + m))
            .sum::<Real>();
    let lin: Real = (0..n).map(|j| (dh0[k * n + j] * x[j]).abs()).sum();
    (h1 + n + 8) as Real * EPS * (2.0 + z2_mag + lin)
}

/// `Σ_k |w_k| (Σ_i |W2_ki| |A_ij| + |∇h_k(0)_j|)` per component `j`, plus the quadratic
/// part's `Σ_r |w_r ∂q_r/∂x_j|`: the magnitude of the terms summed in `(∇φᵀw)_j`.
fn gradient_magnitudes(
    b: &QuadraticNetworkBasis,
    dh0: &[Real],
    x: &[Real],
    w: &[Real],
) -> Vec<Real> {
    let NetworkDims { n, h1, h2 } = b.dims();
    let q = q_len(b);
    let a = first_layer(b);
    let mut jq = vec![0.0; q * n];
    b.quadratic().jacobian(x, &mut jq);
    (0..n)
        .map(|j| {
            let quad: Real = (0..q).map(|r| (w[r] * jq[r * n + j]).abs()).sum();
            let net: Real = (0..h2)
                .map(|k| {
                    let s: Real = (0..h1)
                        .map(|i| (b.w2()[k * h1 + i] * a[i * n + j]).abs())
                        .sum();
                    w[q + k].abs() * (s + dh0[k * n + j].abs())
                })
                .sum();
            quad + net
        })
        .collect()
}

/// Gradient `∇φᵀw` at `x` through the fast path.
fn grad(b: &QuadraticNetworkBasis, x: &[Real], w: &[Real]) -> Vec<Real> {
    let mut g = vec![0.0; b.dim()];
    let mut scratch = vec![0.0; b.scratch_len()];
    b.jacobian_tr_mul(x, w, &mut g, &mut scratch);
    g
}

fn hessian(b: &QuadraticNetworkBasis, x: &[Real], w: &[Real]) -> Vec<Real> {
    let n = b.dim();
    let mut h = vec![Real::NAN; n * n];
    let mut scratch = vec![0.0; b.hessian_scratch_len()];
    b.hessian(x, w, &mut h, &mut scratch);
    h
}

fn name(b: &dyn Basis, i: usize) -> String {
    let mut s = String::new();
    b.write_name(i, &mut s).unwrap();
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Jacobian == central differences of `eval` with `h = 1e-4`, per entry, over the
    /// envelope. The step taken is `x₊ - x₋` as represented. Quadratic rows: no truncation
    /// (φ is quadratic), rounding `4 ε max|φ(x±)| / h`. Network rows: truncation
    /// `(h²/6) F3` along coordinate `j`, plus twice `eval`'s rounding over `h`, plus the
    /// analytic row's own rounding.
    #[test]
    fn jacobian_matches_central_differences(c in case()) {
        let (b, x) = (&c.b, &c.x);
        let NetworkDims { n, .. } = b.dims();
        let (l, q) = (b.len(), q_len(b));
        let dh0 = naive_dh0(b);
        let a = first_layer(b);
        let mut jac = vec![0.0; l * n];
        b.jacobian(x, &mut jac);
        let (mut up, mut dn) = (vec![0.0; l], vec![0.0; l]);
        for j in 0..n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += 1e-4;
            xm[j] -= 1e-4;
            let h = 0.5 * (xp[j] - xm[j]);
            b.eval(&xp, &mut up);
            b.eval(&xm, &mut dn);
            let rho: Vec<Real> = (0..b.dims().h1).map(|i| a[i * n + j].abs()).collect();
            let bounds = feature_bounds(b, &rho);
            for r in 0..l {
                let fd = (up[r] - dn[r]) / (2.0 * h);
                let tol = if r < q {
                    4.0 * EPS * up[r].abs().max(dn[r].abs()) / h
                } else {
                    let k = r - q;
                    let round = eval_rounding(b, &dh0, &xp, k).max(eval_rounding(b, &dh0, &xm, k));
                    h * h / 6.0 * bounds[k][2] + 2.0 * round / (2.0 * h) + 1e-14 * (1.0 + bounds[k][0])
                };
                let got = jac[r * n + j];
                prop_assert!((got - fd).abs() <= tol, "row {r} col {j}: {got} vs {fd} (tol {tol:e})");
            }
        }
    }

    /// The network features equal the formula `h(x) - h(0) - ∇h(0) x`, evaluated by an
    /// independent plain-loop implementation, to the rounding of the two evaluations.
    #[test]
    fn features_match_reference_implementation(c in case()) {
        let (b, x) = (&c.b, &c.x);
        let n = b.dims().n;
        let q = q_len(b);
        let (h, _) = naive_h(b, x);
        let (h0, _) = naive_h(b, &vec![0.0; n]);
        let dh0 = naive_dh0(b);
        let mut phi = vec![0.0; b.len()];
        b.eval(x, &mut phi);
        for k in 0..b.dims().h2 {
            let lin: Real = (0..n).map(|j| dh0[k * n + j] * x[j]).sum();
            let want = h[k] - h0[k] - lin;
            let tol = 2.0 * eval_rounding(b, &dh0, x, k);
            prop_assert!((phi[q + k] - want).abs() <= tol, "h{k}: {} vs {want}", phi[q + k]);
        }
    }

    /// `∇φᵀw` and `∇φ v` equal the products with the dense Jacobian (the trait's defaults).
    /// Both sides add the same terms in different orders, so they differ by at most
    /// `(operations on both paths) · ε · (sum of the terms' magnitudes)`: for `∇φᵀw`
    /// `2 H1 + H2 + L + n + 8` operations (`gradient_magnitudes`), for `∇φ v`
    /// `2 (H1 + 2n + 8)` on a network entry and `n + 4` on a quadratic one.
    #[test]
    fn fast_products_match_dense_jacobian(c in case()) {
        let (b, x, w, v) = (&c.b, &c.x, &c.w, &c.v);
        let NetworkDims { n, h1, h2 } = b.dims();
        let (l, q) = (b.len(), q_len(b));
        let dh0 = naive_dh0(b);
        let a = first_layer(b);
        let mut scratch = vec![0.0; b.scratch_len()];
        let mut dense_scratch = vec![0.0; l * n];
        let (mut g1, mut g2) = (vec![0.0; n], vec![0.0; n]);
        b.jacobian_tr_mul(x, w, &mut g1, &mut scratch);
        Generic(b).jacobian_tr_mul(x, w, &mut g2, &mut dense_scratch);
        let mag = gradient_magnitudes(b, &dh0, x, w);
        for j in 0..n {
            let tol = (2 * h1 + h2 + l + n + 8) as Real * EPS * mag[j];
            prop_assert!((g1[j] - g2[j]).abs() <= tol, "grad {j}: {} vs {} (tol {tol:e})", g1[j], g2[j]);
        }
        let (mut r1, mut r2) = (vec![0.0; l], vec![0.0; l]);
        b.jacobian_mul(x, v, &mut r1, &mut scratch);
        Generic(b).jacobian_mul(x, v, &mut r2, &mut dense_scratch);
        let mut jac = vec![0.0; l * n];
        b.jacobian(x, &mut jac);
        for r in 0..l {
            let tol = if r < q {
                let m: Real = (0..n).map(|j| (jac[r * n + j] * v[j]).abs()).sum();
                (n + 4) as Real * EPS * m
            } else {
                let k = r - q;
                let m: Real = (0..n)
                    .map(|j| {
                        let s: Real = (0..h1).map(|i| (b.w2()[k * h1 + i] * a[i * n + j]).abs()).sum();
                        v[j].abs() * (s + dh0[k * n + j].abs())
                    })
                    .sum();
                2.0 * (h1 + 2 * n + 8) as Real * EPS * m
            };
            prop_assert!((r1[r] - r2[r]).abs() <= tol, "rho {r}: {} vs {} (tol {tol:e})", r1[r], r2[r]);
        }
    }

    /// The forward pass kept in the scratch changes no result, bit for bit: `∇φ v` right
    /// after `∇φᵀw` at the same `x` (a cache hit), after a call at another point, and after
    /// the same call of another network with the same shape at the same `x`, all equal the
    /// products computed with a fresh scratch; so does `∇φᵀw` after `∇φ v` and after the
    /// Hessian wrote over the same buffer.
    #[test]
    fn the_forward_pass_kept_in_the_scratch_changes_nothing(c in case(), seed in any::<u64>()) {
        let (b, x, w, v) = (&c.b, &c.x, &c.w, &c.v);
        let NetworkDims { n, .. } = b.dims();
        let l = b.len();
        let fresh_mul = |basis: &QuadraticNetworkBasis| {
            let mut r = vec![0.0; l];
            basis.jacobian_mul(x, v, &mut r, &mut vec![0.0; basis.scratch_len()]);
            r
        };
        let fresh_tr = |basis: &QuadraticNetworkBasis| {
            let mut g = vec![0.0; n];
            basis.jacobian_tr_mul(x, w, &mut g, &mut vec![0.0; basis.scratch_len()]);
            g
        };
        let bits = |a: &[Real]| a.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut scratch = vec![0.0; b.scratch_len().max(b.hessian_scratch_len())];
        let (mut g, mut r) = (vec![0.0; n], vec![0.0; l]);
        b.jacobian_tr_mul(x, w, &mut g, &mut scratch);
        prop_assert_eq!(bits(&g), bits(&fresh_tr(b)));
        b.jacobian_mul(x, v, &mut r, &mut scratch);
        prop_assert_eq!(bits(&r), bits(&fresh_mul(b)));
        // Another point, then back.
        let y: Vec<Real> = x.iter().map(|v| 0.5 * v + 0.01).collect();
        b.jacobian_tr_mul(&y, w, &mut g, &mut scratch);
        b.jacobian_mul(x, v, &mut r, &mut scratch);
        prop_assert_eq!(bits(&r), bits(&fresh_mul(b)));
        // Another network of the same shape at the same x.
        let other = QuadraticNetworkBasis::random(b.dims(), b.input_scales(), seed ^ 0x5eed).unwrap();
        other.jacobian_tr_mul(x, w, &mut g, &mut scratch);
        b.jacobian_mul(x, v, &mut r, &mut scratch);
        prop_assert_eq!(bits(&r), bits(&fresh_mul(b)));
        // The Hessian over the same buffer.
        let mut h = vec![0.0; n * n];
        b.jacobian_mul(x, v, &mut r, &mut scratch);
        b.hessian(&y, w, &mut h, &mut scratch);
        b.jacobian_tr_mul(x, w, &mut g, &mut scratch);
        prop_assert_eq!(bits(&g), bits(&fresh_tr(b)));
    }

    /// Hessian == central differences of the gradient `∇φᵀw` with `h = 2e-5`. Truncation:
    /// `(h²/6) sup|∂³∇V̂|`, the quadratic part contributing nothing and each feature at most
    /// `|w_k| F4` (uniform rate); rounding: twice the gradient's rounding over `2h`.
    #[test]
    fn hessian_matches_differences_of_the_gradient(c in case()) {
        let (b, x, w) = (&c.b, &c.x, &c.w);
        let NetworkDims { n, h1, h2 } = b.dims();
        let (l, q) = (b.len(), q_len(b));
        let dh0 = naive_dh0(b);
        let bounds = feature_bounds(b, &rho_uniform(b));
        let f4: Real = (0..h2).map(|k| w[q + k].abs() * bounds[k][3]).sum();
        let f2: Real = (0..h2).map(|k| w[q + k].abs() * bounds[k][1]).sum();
        let hess = hessian(b, x, w);
        for j in 0..n {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += 2e-5;
            xm[j] -= 2e-5;
            let h = 0.5 * (xp[j] - xm[j]);
            let (gp, gm) = (grad(b, &xp, w), grad(b, &xm, w));
            let (mp, mm) = (gradient_magnitudes(b, &dh0, &xp, w), gradient_magnitudes(b, &dh0, &xm, w));
            for i in 0..n {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                let round = (2 * h1 + h2 + l + n + 8) as Real * EPS * mp[i].max(mm[i]);
                let tol = h * h / 6.0 * f4 + 2.0 * round / (2.0 * h)
                    + (h1 + h2 + n + 8) as Real * EPS * (f2 + 2.0 * w[..q].iter().fold(0.0, |m: Real, v| m.max(v.abs())));
                let got = hess[i * n + j];
                prop_assert!((got - fd).abs() <= tol, "H[{i},{j}] {got} vs {fd} (tol {tol:e})");
            }
        }
    }

    /// The Hessian is exactly symmetric and linear in `w` (to the rounding of `2 H1 + H2 + n`
    /// operations on terms of magnitude `|w_k| F2`, `2|w_q|`); the gradient is linear in `w`
    /// to its rounding.
    #[test]
    fn hessian_symmetric_and_products_linear_in_w(
        c in case(),
        w2 in proptest::collection::vec(-2.0..2.0f64, 142),
        (s, t) in (-3.0..3.0f64, -3.0..3.0f64),
    ) {
        let (b, x, w1) = (&c.b, &c.x, &c.w);
        let NetworkDims { n, h1, h2 } = b.dims();
        let (l, q) = (b.len(), q_len(b));
        let w2 = &w2[..l];
        let wc: Vec<Real> = w1.iter().zip(w2).map(|(a, b)| s * a + t * b).collect();
        let (ha, hb, hc) = (hessian(b, x, w1), hessian(b, x, w2), hessian(b, x, &wc));
        for i in 0..n {
            for j in 0..n {
                prop_assert_eq!(hc[i * n + j].to_bits(), hc[j * n + i].to_bits());
            }
        }
        let bounds = feature_bounds(b, &rho_uniform(b));
        let mag = |w: &[Real]| -> Real {
            (0..h2).map(|k| w[q + k].abs() * bounds[k][1]).sum::<Real>()
                + 2.0 * w[..q].iter().map(|v| v.abs()).sum::<Real>()
        };
        let tol = 4.0 * (2 * h1 + h2 + n + 8) as Real * EPS * (s.abs() * mag(w1) + t.abs() * mag(w2) + mag(&wc));
        for k in 0..n * n {
            let lin = s * ha[k] + t * hb[k];
            prop_assert!((hc[k] - lin).abs() <= tol, "H entry {k}: {} vs {lin} (tol {tol:e})", hc[k]);
        }
        let dh0 = naive_dh0(b);
        let (ga, gb, gc) = (grad(b, x, w1), grad(b, x, w2), grad(b, x, &wc));
        let (ma, mb, mc) = (
            gradient_magnitudes(b, &dh0, x, w1),
            gradient_magnitudes(b, &dh0, x, w2),
            gradient_magnitudes(b, &dh0, x, &wc),
        );
        for j in 0..n {
            let tol = 2.0 * (2 * h1 + h2 + l + n + 8) as Real * EPS * (s.abs() * ma[j] + t.abs() * mb[j] + mc[j]);
            let lin = s * ga[j] + t * gb[j];
            prop_assert!((gc[j] - lin).abs() <= tol, "grad {j}: {} vs {lin}", gc[j]);
        }
    }

    /// Finite output for finite input of any magnitude: `|x_j|` from 1e-300 to 1e150 (the
    /// quadratic monomials stay below the largest float), and the network rows of the
    /// Jacobian stay within `2 F1` everywhere: tanh saturates, so each feature grows at most
    /// linearly (through its centring term).
    #[test]
    fn finite_and_bounded_far_from_the_reference(
        c in case(),
        exps in proptest::collection::vec((-300i32..150, any::<bool>()), 12),
    ) {
        let b = &c.b;
        let NetworkDims { n, .. } = b.dims();
        let (l, q) = (b.len(), q_len(b));
        let x: Vec<Real> = exps[..n]
            .iter()
            .map(|&(e, neg)| if neg { -(10.0f64).powi(e) } else { (10.0f64).powi(e) })
            .collect();
        let mut phi = vec![0.0; l];
        b.eval(&x, &mut phi);
        let mut jac = vec![0.0; l * n];
        b.jacobian(&x, &mut jac);
        let mut rho = vec![0.0; l];
        let mut scratch = vec![0.0; b.scratch_len()];
        b.jacobian_mul(&x, &c.v, &mut rho, &mut scratch);
        let g = grad(b, &x, &c.w);
        let h = hessian(b, &x, &c.w);
        for v in phi.iter().chain(&jac).chain(&rho).chain(&g).chain(&h) {
            prop_assert!(v.is_finite(), "non-finite output at {:?}", x);
        }
        let a = first_layer(b);
        for j in 0..n {
            let rho_j: Vec<Real> = (0..b.dims().h1).map(|i| a[i * n + j].abs()).collect();
            let bounds = feature_bounds(b, &rho_j);
            for k in 0..b.dims().h2 {
                let d = jac[(q + k) * n + j].abs();
                prop_assert!(d <= 2.0 * bounds[k][0] * (1.0 + 1e-12), "row h{k} col {j}: {d}");
            }
        }
    }

    /// Centring: at `x = 0` `eval` and `jacobian` return exactly zero for the network part
    /// (they subtract `h(0)`, `∇h(0)` computed by the same arithmetic), the gradient and the
    /// regressor to rounding. Near 0 each feature is second order: `h̃_k(t d) / t²` equals
    /// `½ dᵀ ∇²h_k(0) d` (from `hessian` with a unit feature weight) to within the Taylor
    /// remainder `(t/6) F3(d)` and the rounding of `eval` over `t²`.
    #[test]
    fn features_vanish_to_second_order_at_the_reference(c in case()) {
        let (b, w, v) = (&c.b, &c.w, &c.v);
        let NetworkDims { n, h1, h2 } = b.dims();
        let (l, q) = (b.len(), q_len(b));
        let zero = vec![0.0; n];
        let mut phi = vec![1.0; l];
        b.eval(&zero, &mut phi);
        prop_assert!(phi.iter().all(|&p| p == 0.0), "{:?}", phi);
        let mut jac = vec![1.0; l * n];
        b.jacobian(&zero, &mut jac);
        prop_assert!(jac.iter().all(|&p| p == 0.0));
        let dh0 = naive_dh0(b);
        let g = grad(b, &zero, w);
        let mag = gradient_magnitudes(b, &dh0, &zero, w);
        for j in 0..n {
            prop_assert!(g[j].abs() <= (h1 + h2 + n + 8) as Real * EPS * mag[j], "grad {j}: {}", g[j]);
        }
        let mut rho = vec![1.0; l];
        let mut scratch = vec![0.0; b.scratch_len()];
        b.jacobian_mul(&zero, v, &mut rho, &mut scratch);
        let a = first_layer(b);
        for k in 0..h2 {
            let m: Real = (0..n)
                .map(|j| {
                    let s: Real = (0..h1).map(|i| (b.w2()[k * h1 + i] * a[i * n + j]).abs()).sum();
                    v[j].abs() * (s + dh0[k * n + j].abs())
                })
                .sum();
            prop_assert!(rho[q + k].abs() <= (h1 + 2 * n + 8) as Real * EPS * m, "rho h{k}: {}", rho[q + k]);
        }
        // Second order: direction d = v, step t.
        let t = 1e-4;
        let xt: Vec<Real> = v.iter().map(|d| t * d).collect();
        b.eval(&xt, &mut phi);
        let rho_d: Vec<Real> = (0..h1)
            .map(|i| (0..n).map(|j| a[i * n + j] * v[j]).sum::<Real>().abs())
            .collect();
        let bounds = feature_bounds(b, &rho_d);
        for k in 0..h2 {
            let mut wk = vec![0.0; l];
            wk[q + k] = 1.0;
            let hk = hessian(b, &zero, &wk);
            let quad: Real = 0.5 * (0..n).map(|i| (0..n).map(|j| v[i] * hk[i * n + j] * v[j]).sum::<Real>()).sum::<Real>();
            let tol = t / 6.0 * bounds[k][2] + eval_rounding(b, &dh0, &xt, k) / (t * t) + 1e-12 * (1.0 + quad.abs());
            let got = phi[q + k] / (t * t);
            prop_assert!((got - quad).abs() <= tol, "h{k}(t d)/t² = {got} vs {quad} (tol {tol:e})");
        }
    }

    /// The first `n(n+1)/2` terms are `QuadraticBasis::new(n)`'s, bit for bit and in its
    /// order; with zero feature weights the gradient and the quadratic form are its too, and
    /// any nonzero feature weight makes the form non-quadratic (`p` untouched).
    #[test]
    fn quadratic_part_is_the_quadratic_basis(c in case(), k in 0usize..64) {
        let (b, x, v) = (&c.b, &c.x, &c.v);
        let n = b.dims().n;
        let (l, q) = (b.len(), q_len(b));
        let quad = QuadraticBasis::new(n);
        prop_assert_eq!(q, quad.len());
        let (mut p1, mut p2) = (vec![0.0; l], vec![0.0; q]);
        b.eval(x, &mut p1);
        quad.eval(x, &mut p2);
        prop_assert_eq!(&p1[..q], &p2[..]);
        let (mut j1, mut j2) = (vec![0.0; l * n], vec![0.0; q * n]);
        b.jacobian(x, &mut j1);
        quad.jacobian(x, &mut j2);
        prop_assert_eq!(&j1[..q * n], &j2[..]);
        let mut r1 = vec![0.0; l];
        let mut r2 = vec![0.0; q];
        let mut scratch = vec![0.0; b.scratch_len()];
        b.jacobian_mul(x, v, &mut r1, &mut scratch);
        quad.jacobian_mul(x, v, &mut r2, &mut []);
        prop_assert_eq!(&r1[..q], &r2[..]);
        for i in 0..q {
            prop_assert_eq!(name(b, i), name(&quad, i));
        }

        let mut w = c.w.clone();
        w[q..].fill(0.0);
        let mut gq = vec![0.0; n];
        quad.jacobian_tr_mul(x, &w[..q], &mut gq, &mut []);
        prop_assert_eq!(grad(b, x, &w), gq);
        let (mut pa, mut pb) = (vec![0.0; n * n], vec![0.0; n * n]);
        prop_assert!(b.quadratic_form(&w, &mut pa));
        prop_assert!(quad.quadratic_form(&w[..q], &mut pb));
        prop_assert_eq!(&pa, &pb);

        let k = k % b.dims().h2;
        w[q + k] = c.w[q + k].abs() + 1e-300;
        let mut untouched = vec![7.0; n * n];
        prop_assert!(!b.quadratic_form(&w, &mut untouched));
        prop_assert!(untouched.iter().all(|&p| p == 7.0));
    }

    /// The flat parameters round-trip: `from_params(dims, c, params())` and
    /// `from_layers(W1, b1, W2, b2, c)` rebuild the same basis (derived data included).
    #[test]
    fn params_round_trip(c in case()) {
        let b = &c.b;
        let again = QuadraticNetworkBasis::from_params(b.dims(), b.input_scales(), b.params()).unwrap();
        prop_assert_eq!(&again, b);
        let layers = QuadraticNetworkBasis::from_layers(b.w1(), b.b1(), b.w2(), b.b2(), b.input_scales()).unwrap();
        prop_assert_eq!(&layers, b);
        prop_assert_eq!(b.params().len(), b.dims().param_len());
    }
}

/// The documented flat layout `[W1, b1, W2, b2]`, row-major, pinned on a hand-built network;
/// and `from_layers` reads `W1` row-major (`(W1)_ij` multiplies `x_j / c_j` into unit `i`).
#[test]
fn flat_layout_is_pinned() {
    let w1 = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // H1 = 3, n = 2
    let b1 = [0.1, 0.2, 0.3];
    let w2 = [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]; // H2 = 2
    let b2 = [0.5, -0.5];
    let scales = [2.0, 4.0];
    let b = QuadraticNetworkBasis::from_layers(&w1, &b1, &w2, &b2, &scales).unwrap();
    assert_eq!(b.dims(), NetworkDims { n: 2, h1: 3, h2: 2 });
    let flat: Vec<Real> = [&w1[..], &b1, &w2, &b2].concat();
    assert_eq!(b.params(), &flat[..]);
    assert_eq!(b.dims().param_len(), 6 + 3 + 6 + 2);
    assert_eq!(
        (b.w1(), b.b1(), b.w2(), b.b2()),
        (&w1[..], &b1[..], &w2[..], &b2[..])
    );
    assert_eq!(b.len(), 3 + 2);
    // Work H1 + H2, then the forward-pass cache: the tag, x, both layers.
    assert_eq!(b.scratch_len(), (3 + 2) + (1 + 2 + 3 + 2));
    assert_eq!(b.hessian_scratch_len(), 2 * 3 + 2 + 2 * 2);
    // Unit 1 of layer 1 sees 3 x1/2 + 4 x2/4 + 0.2; feature 2 is tanh(-4 a1 - 5 a2 - 6 a3 - 0.5).
    let x = [0.6, -0.8];
    let a: Vec<Real> = (0..3)
        .map(|i| (w1[2 * i] * x[0] / 2.0 + w1[2 * i + 1] * x[1] / 4.0 + b1[i]).tanh())
        .collect();
    let a0: Vec<Real> = b1.iter().map(|b| b.tanh()).collect();
    let h = |a: &[Real]| (-4.0 * a[0] - 5.0 * a[1] - 6.0 * a[2] - 0.5).tanh();
    let dh0: Real = {
        let s2 = 1.0 - h(&a0).powi(2);
        let d = |j: usize| -> Real {
            (0..3)
                .map(|i| w2[3 + i] * (1.0 - a0[i] * a0[i]) * w1[2 * i + j] / scales[j])
                .sum()
        };
        s2 * (d(0) * x[0] + d(1) * x[1])
    };
    let mut phi = [0.0; 5];
    b.eval(&x, &mut phi);
    let want = h(&a) - h(&a0) - dh0;
    assert!((phi[4] - want).abs() <= 1e-14, "{} vs {want}", phi[4]);
    assert_eq!(name(&b, 3), "h1");
    assert_eq!(name(&b, 4), "h2");
    assert_eq!(name(&b, 2), "x2^2");
    assert!(b.write_name(5, &mut String::new()).is_err());
}

/// Same seed, bit-identical parameters; another seed, different ones. Glorot scale: every
/// weight of layer `l` lies in `(-a_l, a_l)`, `a_l = sqrt(6 / (fan_in + fan_out))`, and the
/// largest reaches past `0.9 a_l` (of 768 and 4096 uniform draws, all below `0.9 a_l` has
/// probability `0.9^768 ≈ 1e-35`); biases lie in `[-1, 1)`.
#[test]
fn seeded_initialisation_is_reproducible_and_glorot_scaled() {
    let dims = NetworkDims {
        n: 12,
        h1: 64,
        h2: 64,
    };
    let s = &QUADROTOR_INPUT_SCALES;
    let a = QuadraticNetworkBasis::random(dims, s, 42).unwrap();
    let b = QuadraticNetworkBasis::random(dims, s, 42).unwrap();
    let c = QuadraticNetworkBasis::random(dims, s, 43).unwrap();
    let bits =
        |x: &QuadraticNetworkBasis| x.params().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
    assert_eq!(a.params().len(), dims.param_len());
    for (layer, (w, fan_in, fan_out)) in
        [(a.w1(), 12, 64), (a.w2(), 64, 64)].into_iter().enumerate()
    {
        let lim = (6.0 / (fan_in + fan_out) as Real).sqrt();
        let max = w.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
        assert!(
            max < lim && max > 0.9 * lim,
            "layer {}: max |w| {max}, limit {lim}",
            layer + 1
        );
    }
    for v in a.b1().iter().chain(a.b2()) {
        assert!((-1.0..1.0).contains(v));
    }
}

#[test]
fn constructors_reject_bad_arguments() {
    let d = |n, h1, h2| NetworkDims { n, h1, h2 };
    let ones = [1.0; 3];
    assert_eq!(
        QuadraticNetworkBasis::random(d(0, 4, 4), &[], 0),
        Err(BasisError::ZeroDim)
    );
    assert_eq!(
        QuadraticNetworkBasis::random(d(3, 0, 4), &ones, 0),
        Err(BasisError::HiddenWidth {
            layer: 1,
            got: 0,
            max: MAX_WIDTH
        })
    );
    assert_eq!(
        QuadraticNetworkBasis::random(d(3, 4, MAX_WIDTH + 1), &ones, 0),
        Err(BasisError::HiddenWidth {
            layer: 2,
            got: MAX_WIDTH + 1,
            max: MAX_WIDTH
        })
    );
    assert!(QuadraticNetworkBasis::random(d(3, MAX_WIDTH, 1), &ones, 0).is_ok());
    assert_eq!(
        QuadraticNetworkBasis::random(d(3, 4, 4), &[1.0; 2], 0),
        Err(BasisError::Dimension {
            what: "input scales c",
            got: 2,
            expected: 3
        })
    );
    for bad in [0.0, -1.0, Real::NAN, Real::INFINITY, 1e-320] {
        assert_eq!(
            QuadraticNetworkBasis::random(d(3, 4, 4), &[1.0, bad, 1.0], 0),
            Err(BasisError::InputScale { index: 1 })
        );
    }
    let dims = d(3, 4, 2);
    let theta = vec![0.1; dims.param_len()];
    assert_eq!(
        QuadraticNetworkBasis::from_params(dims, &ones, &theta[1..]),
        Err(BasisError::Dimension {
            what: "network parameters θ",
            got: dims.param_len() - 1,
            expected: dims.param_len()
        })
    );
    let mut nan = theta.clone();
    nan[13] = Real::NAN;
    assert_eq!(
        QuadraticNetworkBasis::from_params(dims, &ones, &nan),
        Err(BasisError::NonFiniteParameter {
            what: "network parameters θ",
            index: 13
        })
    );
    let (w1, b1, w2, b2) = ([0.1; 12], [0.0; 4], [0.1; 8], [0.0; 2]);
    assert!(QuadraticNetworkBasis::from_layers(&w1, &b1, &w2, &b2, &ones).is_ok());
    assert_eq!(
        QuadraticNetworkBasis::from_layers(&w1[..11], &b1, &w2, &b2, &ones),
        Err(BasisError::Dimension {
            what: "W1 (H1 x n, row-major)",
            got: 11,
            expected: 12
        })
    );
    assert_eq!(
        QuadraticNetworkBasis::from_layers(&w1, &b1, &w2[..7], &b2, &ones),
        Err(BasisError::Dimension {
            what: "W2 (H2 x H1, row-major)",
            got: 7,
            expected: 8
        })
    );
    let mut inf = w2;
    inf[5] = Real::NEG_INFINITY;
    assert_eq!(
        QuadraticNetworkBasis::from_layers(&w1, &b1, &inf, &b2, &ones),
        Err(BasisError::NonFiniteParameter {
            what: "W2",
            index: 5
        })
    );
    let msg = BasisError::HiddenWidth {
        layer: 2,
        got: 0,
        max: MAX_WIDTH,
    }
    .to_string();
    assert_eq!(
        msg,
        format!("hidden layer 2 has width 0, expected 1..={MAX_WIDTH}")
    );
    assert_eq!(
        BasisError::NonFiniteParameter {
            what: "b1",
            index: 3
        }
        .to_string(),
        "b1[3] is not finite"
    );
}

/// The value-sign guard's far-field form: with nonzero feature weights the network basis is
/// not a quadratic form, but `eᵀPe` with the quadratic part's `P` dominates far out, as
/// `Basis::leading_quadratic_form` claims. Along a ray `t v` the features grow at most
/// linearly (`|h̃_k(tv)| ≤ 2 + t |∇h_k(0) v|`), so `V̂(tv)/t² − vᵀPv = O(1/t)`: at `t = 10⁴`
/// within `10⁻³` of `vᵀPv` for these unit-scale weights (measured about 10⁻⁴), and ten
/// times closer at `t = 10⁵`.
#[test]
fn the_leading_quadratic_form_dominates_far_out() {
    let dims = NetworkDims { n: 3, h1: 8, h2: 5 };
    let b = QuadraticNetworkBasis::random(dims, &[1.0, 2.0, 0.5], 11).unwrap();
    let q = q_len(&b);
    let w: Vec<Real> = (0..b.len())
        .map(|i| 0.3 + 0.1 * (i as Real).sin())
        .collect();
    assert!(!b.quadratic_form(&w, &mut [0.0; 9]), "not a quadratic form");
    let mut p = [0.0; 9];
    assert!(b.leading_quadratic_form(&w, &mut p));
    let mut pq = [0.0; 9];
    assert!(QuadraticBasis::new(3).quadratic_form(&w[..q], &mut pq));
    assert_eq!(p, pq, "the quadratic part's P");
    let v = [0.6, -0.48, 0.64];
    let vpv: Real = (0..3)
        .map(|i| (0..3).map(|j| v[i] * p[i * 3 + j] * v[j]).sum::<Real>())
        .sum();
    let gap = |t: Real| {
        let x: Vec<Real> = v.iter().map(|vi| t * vi).collect();
        let mut phi = vec![0.0; b.len()];
        b.eval(&x, &mut phi);
        let value: Real = phi.iter().zip(&w).map(|(f, wi)| f * wi).sum();
        (value / (t * t) - vpv).abs()
    };
    let (g4, g5) = (gap(1e4), gap(1e5));
    assert!(g4 < 1e-3, "{g4}");
    assert!(g5 < 0.2 * g4, "O(1/t): {g4} then {g5}");
}
