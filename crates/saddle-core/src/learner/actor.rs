//! Operator and adversary: the greedy pair (20)-(21) of a weight vector, the paper's
//! linear-in-features actors (39)/(45) with tuning laws (41)/(47), and the
//! gradient-structured actors that reuse the critic's Jacobian with their own weights.

use super::config::ActorKind;
use super::online::{AugmentedState, AugmentedStateMut};
use super::problem::{Layout, PointScratch, Problem};
use crate::math::Real;

/// `out = Mᵀ v` for a column-major `n x cols` matrix `M` (the `gᵀ∇V`, `kᵀ∇V` of (20)-(21)).
///
/// Each output is a serial chain of `n` additions in row order (as `Iterator::sum`, from
/// `-0.0`); four columns' chains are advanced together so that they overlap instead of each
/// waiting for its own additions. The same additions in the same order: bit-identical to
/// one column at a time.
#[inline]
pub(crate) fn tr_mul(mat: &[Real], n: usize, cols: usize, v: &[Real], out: &mut [Real]) {
    let v = &v[..n];
    let mut a = 0;
    while a + 4 <= cols {
        let c: [&[Real]; 4] = core::array::from_fn(|j| &mat[(a + j) * n..(a + j + 1) * n]);
        let mut s = [-0.0; 4];
        for (i, vi) in v.iter().enumerate() {
            for (sj, cj) in s.iter_mut().zip(&c) {
                *sj += cj[i] * vi;
            }
        }
        out[a..a + 4].copy_from_slice(&s);
        a += 4;
    }
    for (b, o) in out[a..cols].iter_mut().enumerate() {
        let col = a + b;
        *o = mat[col * n..(col + 1) * n]
            .iter()
            .zip(v)
            .map(|(m, x)| m * x)
            .sum();
    }
}

/// The greedy pair (20)-(21) of critic-like weights: `u = -sat(½R⁻¹gᵀ∇φᵀw_u)`,
/// `d = (1/2γ²) kᵀ∇φᵀw_d`, clamped into the adversary's box if the game has one. Needs
/// `sc.g`, `sc.k` evaluated at `x`. With one weight vector and a matched adversary
/// ([`DynSystem::adversary_matched`](crate::system::DynSystem), `k = g`) `kᵀ∇V` is `gᵀ∇V`,
/// already formed for `u`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn greedy(
    pb: &Problem<'_>,
    lay: &Layout,
    x: &[Real],
    sc: &mut PointScratch,
    w_u: &[Real],
    w_d: &[Real],
    u: &mut [Real],
    d: &mut [Real],
) {
    let (n, m, p) = (lay.n, lay.m, lay.p);
    pb.basis.jacobian_tr_mul(x, w_u, &mut sc.grad, &mut sc.jac);
    tr_mul(&sc.g, n, m, &sc.grad, &mut sc.c);
    pb.input_cost.greedy(&sc.c[..m], u);
    if p > 0 {
        let same_weights = core::ptr::eq(w_u, w_d);
        if !same_weights {
            pb.basis.jacobian_tr_mul(x, w_d, &mut sc.grad, &mut sc.jac);
        }
        if !(same_weights && p == m && pb.system.adversary_matched()) {
            tr_mul(&sc.k, n, p, &sc.grad, &mut sc.c);
        }
        let kg = pb.adversary_gain();
        for (di, ci) in d.iter_mut().zip(&sc.c[..p]) {
            *di = kg * ci;
        }
        pb.clamp_adversary(d);
    }
}

/// The paper's actors (39)/(45): `u_a = Σ_i W[i, a] x_i` with `W` column-major `n x m`.
#[inline]
pub(crate) fn linear(w: &[Real], x: &[Real], out: &mut [Real]) {
    let n = x.len();
    for (a, o) in out.iter_mut().enumerate() {
        *o = w[a * n..(a + 1) * n]
            .iter()
            .zip(x)
            .map(|(wi, xi)| wi * xi)
            .sum();
    }
}

/// The policies in force at `x` (before exploration and robustifying terms), read from the
/// augmented state `y`. Needs `sc.g`, `sc.k` at `x`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn policy(
    kind: ActorKind,
    pb: &Problem<'_>,
    lay: &Layout,
    y: AugmentedState<'_>,
    x: &[Real],
    sc: &mut PointScratch,
    u: &mut [Real],
    d: &mut [Real],
) {
    match kind {
        ActorKind::Greedy => greedy(pb, lay, x, sc, y.wc, y.wc, u, d),
        ActorKind::GradientStructured => greedy(pb, lay, x, sc, y.wu, y.wd, u, d),
        ActorKind::Paper => {
            linear(y.wu, x, u);
            pb.input_cost.make_admissible(u);
            linear(y.wd, x, d);
            pb.clamp_adversary(d);
        }
    }
}

/// Number of operator and adversary actor weights for a kind.
pub(crate) fn actor_sizes(
    kind: ActorKind,
    n: usize,
    m: usize,
    p: usize,
    l: usize,
) -> (usize, usize) {
    match kind {
        ActorKind::Greedy => (0, 0),
        ActorKind::GradientStructured => (l, if p > 0 { l } else { 0 }),
        ActorKind::Paper => (n * m, n * p),
    }
}

/// Actor weight rates at `x` with the current critic `W_c`, written into `dy.wu`, `dy.wd`;
/// `u_t`, `d_t` (`m`, `p` long) are scratch for the paper's actors' targets.
///
/// - Paper (41): `Ẇ_uo = -α_uo Φ (Ŵ_uoᵀΦ + sat(½R⁻¹gᵀ∇φᵀW_c))ᵀ`, `Φ = x`;
///   (47): `Ẇ_ua = -α_ua Φ (Ŵ_uaᵀΦ - (1/2γ²)kᵀ∇φᵀW_c)ᵀ` (the printed `W̃_c` read as `Ŵ_c`).
/// - Gradient-structured: `Ẇ_u = -α_uo (W_u - W_c)`, `Ẇ_d = -α_ua (W_d - W_c)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn actor_rates(
    kind: ActorKind,
    alpha_uo: Real,
    alpha_ua: Real,
    pb: &Problem<'_>,
    lay: &Layout,
    y: AugmentedState<'_>,
    sc: &mut PointScratch,
    (u_t, d_t): (&mut [Real], &mut [Real]),
    dy: AugmentedStateMut<'_>,
) {
    let n = lay.n;
    let (wc, x) = (y.wc, y.x);
    match kind {
        ActorKind::Greedy => {}
        ActorKind::GradientStructured => {
            for i in 0..lay.nu {
                dy.wu[i] = -alpha_uo * (y.wu[i] - wc[i]);
            }
            for i in 0..lay.nd {
                dy.wd[i] = -alpha_ua * (y.wd[i] - wc[i]);
            }
        }
        ActorKind::Paper => {
            // Targets u* and d* of the current critic.
            greedy(pb, lay, x, sc, wc, wc, u_t, d_t);
            for a in 0..lay.m {
                let wa = &y.wu[a * n..(a + 1) * n];
                let e = wa.iter().zip(x).map(|(w, xi)| w * xi).sum::<Real>() - u_t[a];
                for i in 0..n {
                    dy.wu[a * n + i] = -alpha_uo * x[i] * e;
                }
            }
            for b in 0..lay.p {
                let wb = &y.wd[b * n..(b + 1) * n];
                let e = wb.iter().zip(x).map(|(w, xi)| w * xi).sum::<Real>() - d_t[b];
                for i in 0..n {
                    dy.wd[b * n + i] = -alpha_ua * x[i] * e;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;
    use proptest::prelude::*;

    proptest! {
        /// Four columns at a time are bit-identical to one `Iterator::sum` per column, for
        /// column counts with and without a partial block, zero entries (signed zeros) included.
        #[test]
        fn blocked_transpose_product_is_bit_identical_to_column_sums(
            n in 1usize..14,
            cols in 0usize..10,
            data in proptest::collection::vec(
                prop_oneof![Just(0.0f64), Just(-0.0f64), -3.0f64..3.0], 14 * 10),
            v in proptest::collection::vec(prop_oneof![Just(0.0f64), -2.0f64..2.0], 14),
        ) {
            let mat = &data[..n * cols];
            let mut out = vec![f64::NAN; cols];
            tr_mul(mat, n, cols, &v[..n], &mut out);
            for a in 0..cols {
                let want: Real = mat[a * n..(a + 1) * n].iter().zip(&v[..n]).map(|(m, x)| m * x).sum();
                prop_assert_eq!(out[a].to_bits(), want.to_bits(), "column {}", a);
            }
        }
    }
}
