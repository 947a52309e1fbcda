//! A model of the value-iteration flow's stack term that reads no model function.
//!
//! The default learner (value iteration over a re-evaluated stack, greedy actors) spends
//! nearly all its time re-evaluating `f, g, k, ∇φ` and `Q` at every stored state at every
//! RK4 stage. On an autonomous system those depend on the stored state alone, so they are
//! computed once per stack change here, and the flow's right-hand side becomes a few dot
//! products per point (or, for a quadratic input cost, a quadratic form in the weights).

use alloc::vec;
use alloc::vec::Vec;

use super::super::critic::eval_point;
use super::super::problem::{Layout, PointScratch, Problem};
use super::super::stack::HistoryStack;
use crate::math::{dot, same_bits, Real};

/// The weight-free parts of the re-evaluated Bellman residual at every stack point, kept
/// between stack changes so that the value-iteration flow reads no model function at the
/// stack points.
///
/// With greedy actors the residual (eq. 31) at a stored `x_i` under weights `W` is
///
/// ```text
///   e_i(W) = ρ_iᵀW + r_i,  ρ_i = ∇φ(f + g u + k d),  r_i = Q + R_s(u) - γ²|d|²,
///   u = argmin R_s(u) + c_iᵀu,  c_i = (∇φ g)ᵀW,  d = (1/2γ²)(∇φ k)ᵀW        (eqs 20-21)
/// ```
///
/// so `ρ_iᵀW = a_iᵀW + c_iᵀu + c_d,iᵀd` with `a_i = ∇φ f`, and `∇φ g`, `∇φ k` the only
/// other data of `x_i` it reads. They are `L (1 + m + p)` numbers per point, computed once
/// when the point enters the stack; the residual is then `L (1 + m + p)` multiplies and the
/// input cost's own greedy map and cost (any `R_s`, saturated or not), where re-evaluating
/// `f, g, k, ∇φ` and `Q` costs tens of times more on an expression-defined problem.
///
/// With a quadratic input cost ([`InputCost::quadratic_inverse`](crate::learner::InputCost::quadratic_inverse))
/// and an unbounded adversary,
/// `c_iᵀu + R_s(u) = -¼ c_iᵀR⁻¹c_i` and `c_d,iᵀd - γ²|d|² = |c_d,i|²/(4γ²)`, so
/// `e_i(W) = Q_i + a_iᵀW + WᵀM_iW` with `M_i = -¼ (∇φ g) R⁻¹ (∇φ g)ᵀ + (∇φ k)(∇φ k)ᵀ/(4γ²)`,
/// and the flow's right-hand side `Σ ψ_i e_i(W)` is `c + A W + T(W, W)` with
/// `c = Σ ψ_i Q_i`, `A = Σ ψ_i a_iᵀ` and `T_j = Σ ψ_ij M_i`: `L² (L + 3)/2` multiplies per
/// evaluation whatever the stack's size, used when that is less than the per-point sum.
///
/// The algebra is exact: only the rounding differs from [`OnlineLearner::derivative`](super::OnlineLearner::derivative)
/// (the per-point re-evaluation).
pub(crate) struct StackModel {
    /// States the rows were computed at, row-major `capacity x n` (a changed slot is found
    /// by comparing bits).
    x: Vec<Real>,
    /// Per point, `L (1 + m + p)` numbers: `a = ∇φ f`, then `∇φ g` and `∇φ k` column by
    /// column.
    rows: Vec<Real>,
    /// `Q(x_i)`.
    q: Vec<Real>,
    /// Valid points (the stack's length at the last refresh).
    len: usize,
    c: Vec<Real>,
    u: Vec<Real>,
    d: Vec<Real>,
    /// The stack sums of a quadratic input cost, when they are the cheaper evaluation.
    pub(super) quad: Option<QuadraticSums>,
}

/// `c`, `A`, `T` of [`StackModel`]'s quadratic form, and `R⁻¹` (symmetrised, row-major).
pub(super) struct QuadraticSums {
    r_inv: Vec<Real>,
    c: Vec<Real>,
    /// Row-major `L x L`.
    a: Vec<Real>,
    /// Row `j`: the upper triangle of `T_j` in pair order `(a, b)`, `a <= b`, off-diagonal
    /// entries doubled (so that `Σ T_j[ab] W_a W_b = WᵀT_jW`).
    t: Vec<Real>,
    /// `W_a W_b` in pair order.
    ww: Vec<Real>,
    /// Scratch `M_i`, row-major `L x L`.
    mi: Vec<Real>,
}

impl StackModel {
    /// Floats per stored point.
    fn stride(lay: &Layout) -> usize {
        lay.l * (1 + lay.m + lay.p)
    }

    /// An empty model for a stack of `cap` points.
    pub(super) fn new(pb: &Problem<'_>, lay: &Layout, cap: usize) -> Self {
        StackModel {
            x: vec![Real::NAN; cap * lay.n],
            rows: vec![0.0; cap * Self::stride(lay)],
            q: vec![0.0; cap],
            len: 0,
            c: vec![0.0; lay.m],
            u: vec![0.0; lay.m],
            d: vec![0.0; lay.p],
            quad: QuadraticSums::new(pb, lay, cap),
        }
    }

    /// Valid points (the stack's length at the last refresh).
    pub(super) fn len(&self) -> usize {
        self.len
    }

    /// Brings the model up to date with `stack`: recomputes the slots whose state changed
    /// (bitwise) since the last refresh, with `sp` as scratch. Allocation-free.
    pub(super) fn refresh(
        &mut self,
        pb: &Problem<'_>,
        lay: &Layout,
        stack: &HistoryStack,
        sp: &mut PointScratch,
    ) {
        let (n, m, p, l) = (lay.n, lay.m, lay.p, lay.l);
        let stride = Self::stride(lay);
        let k = stack.len();
        for i in 0..k {
            let xi = stack.x(i);
            let slot = &mut self.x[i * n..(i + 1) * n];
            if i < self.len && same_bits(slot, xi) {
                continue;
            }
            slot.copy_from_slice(xi);
            eval_point(pb, xi, sp);
            let row = &mut self.rows[i * stride..(i + 1) * stride];
            let (a, rest) = row.split_at_mut(l);
            pb.basis.jacobian_mul(xi, &sp.f, a, &mut sp.jac);
            let columns = sp.g[..n * m]
                .chunks_exact(n)
                .chain(sp.k[..n * p].chunks_exact(n));
            for (out, col) in rest.chunks_exact_mut(l).zip(columns) {
                pb.basis.jacobian_mul(xi, col, out, &mut sp.jac);
            }
            self.q[i] = pb.state_cost.q(xi);
        }
        self.len = k;
        if let Some(qs) = self.quad.as_mut() {
            let kg = pb.adversary_gain();
            qs.c.fill(0.0);
            qs.a.fill(0.0);
            qs.t.fill(0.0);
            for i in 0..k {
                let row = &self.rows[i * stride..(i + 1) * stride];
                let (a, rest) = row.split_at(l);
                let (bg, bk) = rest.split_at(l * m);
                // M_i = -¼ B R⁻¹ Bᵀ + (kg / 2) K Kᵀ, B[a][c] = bg[c l + a].
                for r in 0..l {
                    for s in r..l {
                        let mut v = 0.0;
                        for c in 0..m {
                            for d in 0..m {
                                v += bg[c * l + r] * qs.r_inv[c * m + d] * bg[d * l + s];
                            }
                        }
                        let mut w = 0.0;
                        for e in 0..p {
                            w += bk[e * l + r] * bk[e * l + s];
                        }
                        qs.mi[r * l + s] = -0.25 * v + 0.5 * kg * w;
                    }
                }
                let pairs = l * (l + 1) / 2;
                for (j, &psi) in stack.psi(i).iter().enumerate() {
                    qs.c[j] += psi * self.q[i];
                    for (o, av) in qs.a[j * l..(j + 1) * l].iter_mut().zip(a) {
                        *o += psi * av;
                    }
                    let tj = &mut qs.t[j * pairs..(j + 1) * pairs];
                    let mut idx = 0;
                    for r in 0..l {
                        for s in r..l {
                            let f = if r == s { 1.0 } else { 2.0 };
                            tj[idx] += psi * f * qs.mi[r * l + s];
                            idx += 1;
                        }
                    }
                }
            }
        }
    }

    /// The value-iteration flow's right-hand side `Σ ψ_i e_i(W)` over the stack at the
    /// critic weights `w`, added into `out` (zeroed by the caller), from the model alone.
    pub(super) fn add_residual_sums(
        &mut self,
        pb: &Problem<'_>,
        lay: &Layout,
        stack: &HistoryStack,
        w: &[Real],
        out: &mut [Real],
    ) {
        let (m, l) = (lay.m, lay.l);
        let stride = Self::stride(lay);
        let (kg, g2) = (pb.adversary_gain(), pb.gamma2());
        if let Some(qs) = self.quad.as_mut() {
            let mut idx = 0;
            for r in 0..l {
                for s in r..l {
                    qs.ww[idx] = w[r] * w[s];
                    idx += 1;
                }
            }
            let pairs = qs.ww.len();
            for (j, v) in out.iter_mut().enumerate() {
                *v = qs.c[j]
                    + dot(&qs.a[j * l..(j + 1) * l], w)
                    + dot(&qs.t[j * pairs..(j + 1) * pairs], &qs.ww);
            }
        } else {
            for i in 0..self.len {
                let row = &self.rows[i * stride..(i + 1) * stride];
                let (a, rest) = row.split_at(l);
                let (bg, bk) = rest.split_at(l * m);
                for (c, col) in self.c.iter_mut().zip(bg.chunks_exact(l)) {
                    *c = dot(col, w);
                }
                pb.input_cost.greedy(&self.c, &mut self.u);
                let mut e = dot(a, w) + self.q[i] + pb.input_cost.cost(&self.u);
                e += dot(&self.c, &self.u);
                for (j, (d, col)) in self.d.iter_mut().zip(bk.chunks_exact(l)).enumerate() {
                    let cd = dot(col, w);
                    *d = kg * cd;
                    if let Some(b) = pb.adversary_bound {
                        let bj = b[j];
                        *d = d.clamp(-bj, bj);
                    }
                    // ρ's adversary part c_dᵀd and r's -γ²|d|².
                    e += cd * *d - g2 * *d * *d;
                }
                for (v, ph) in out.iter_mut().zip(stack.psi(i)) {
                    *v += ph * e;
                }
            }
        }
    }
}

impl QuadraticSums {
    /// The sums for a quadratic input cost when their evaluation,
    /// `L (L (L + 1)/2 + L)` multiplies, is below the per-point sum's `k L (2 + m + p)` at
    /// full capacity `k`.
    fn new(pb: &Problem<'_>, lay: &Layout, cap: usize) -> Option<Self> {
        let (m, l) = (lay.m, lay.l);
        let r_inv = pb.input_cost.quadratic_inverse()?;
        // A bounded adversary's clamp is not a quadratic form in the weights.
        if pb.adversary_bound.is_some() {
            return None;
        }
        let pairs = l * (l + 1) / 2;
        if pairs + l > cap * (2 + m + lay.p) || r_inv.nrows() != m || r_inv.ncols() != m {
            return None;
        }
        let mut sym = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                sym[i * m + j] = 0.5 * (r_inv[(i, j)] + r_inv[(j, i)]);
            }
        }
        Some(QuadraticSums {
            r_inv: sym,
            c: vec![0.0; l],
            a: vec![0.0; l * l],
            t: vec![0.0; l * pairs],
            ww: vec![0.0; pairs],
            mi: vec![0.0; l * l],
        })
    }
}
