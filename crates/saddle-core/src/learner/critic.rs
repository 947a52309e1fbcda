//! Critic pieces: the Bellman regressor and utility at a point (eq. 31), the normalisation
//! of eq. (34), and the recorded-replay stack sums that make law (35) one mat-vec.

use alloc::vec;
use alloc::vec::Vec;

use super::problem::{Layout, PointScratch, Problem};
use crate::math::Real;

/// Evaluates `f, g, k` at `x` into the scratch.
#[inline]
pub(crate) fn eval_point(pb: &Problem<'_>, x: &[Real], sc: &mut PointScratch) {
    pb.system.eval(x, &mut sc.f, &mut sc.g, &mut sc.k);
}

/// With `f, g, k` evaluated at `x` and inputs `u`, `d`: writes `ẋ = f + g u + k d` to
/// `sc.xdot`, `ρ = ∇φ ẋ` to `sc.rho` and returns `r = Q(x) + R_s(u) - γ²|d|²` (eq. 14).
#[inline]
pub(crate) fn bellman_point(
    pb: &Problem<'_>,
    lay: &Layout,
    x: &[Real],
    u: &[Real],
    d: &[Real],
    sc: &mut PointScratch,
) -> Real {
    let (n, m, p) = (lay.n, lay.m, lay.p);
    sc.xdot.copy_from_slice(&sc.f[..n]);
    for a in 0..m {
        let col = &sc.g[a * n..(a + 1) * n];
        for (xd, gi) in sc.xdot.iter_mut().zip(col) {
            *xd += gi * u[a];
        }
    }
    for b in 0..p {
        let col = &sc.k[b * n..(b + 1) * n];
        for (xd, ki) in sc.xdot.iter_mut().zip(col) {
            *xd += ki * d[b];
        }
    }
    pb.basis.jacobian_mul(x, &sc.xdot, &mut sc.rho, &mut sc.jac);
    let d2: Real = d.iter().map(|v| v * v).sum();
    pb.state_cost.q(x) + pb.input_cost.cost(u) - pb.gamma2() * d2
}

/// The normalisation weight `1/(1 + ρᵀρ)²` of eq. (34).
#[inline]
pub(crate) fn weight(rho: &[Real]) -> Real {
    let s = 1.0 + rho.iter().map(|v| v * v).sum::<Real>();
    1.0 / (s * s)
}

/// `Σ w_i ρ_i ρ_iᵀ` and `Σ w_i ρ_i r_i` over recorded stack data: with them the stack part of
/// law (35) is `-α (G W + b)`, one `L x L` mat-vec per update.
#[derive(Clone, Debug)]
pub struct StackSums {
    l: usize,
    /// `G`, row-major `L x L` (symmetric).
    pub gram: Vec<Real>,
    /// `b`.
    pub b: Vec<Real>,
}

impl StackSums {
    /// Zero sums for `L` weights.
    pub fn new(l: usize) -> Self {
        Self {
            l,
            gram: vec![0.0; l * l],
            b: vec![0.0; l],
        }
    }

    /// Recomputes the sums from `(ρ_i, r_i)` pairs.
    pub fn rebuild<'a>(&mut self, data: impl Iterator<Item = (&'a [Real], Real)>) {
        let l = self.l;
        self.gram.iter_mut().for_each(|g| *g = 0.0);
        self.b.iter_mut().for_each(|g| *g = 0.0);
        for (rho, r) in data {
            let w = weight(rho);
            for a in 0..l {
                let wa = w * rho[a];
                self.b[a] += wa * r;
                let row = &mut self.gram[a * l..(a + 1) * l];
                for (g, rb) in row.iter_mut().zip(rho) {
                    *g += wa * rb;
                }
            }
        }
    }

    /// `out = -α (G w + b)`: the stack part of law (35) for recorded replay.
    ///
    /// Written as sums of scaled rows (`G` is symmetric), four rows per pass over `out`, so
    /// the inner loop is a vectorised multiply-add with a quarter of the loads and stores of
    /// `out`; a dot-product form would serialise on the float reduction.
    #[inline]
    pub fn gradient_rate(&self, alpha: Real, w: &[Real], out: &mut [Real]) {
        let l = self.l;
        let out = &mut out[..l];
        let w = &w[..l];
        out.copy_from_slice(&self.b);
        let mut rows = self.gram.chunks_exact(4 * l);
        let mut wq = w.chunks_exact(4);
        for (block, wb) in (&mut rows).zip(&mut wq) {
            let (r0, rest) = block.split_at(l);
            let (r1, rest) = rest.split_at(l);
            let (r2, r3) = rest.split_at(l);
            let (w0, w1, w2, w3) = (wb[0], wb[1], wb[2], wb[3]);
            for ((((o, a0), a1), a2), a3) in out.iter_mut().zip(r0).zip(r1).zip(r2).zip(r3) {
                *o += a0 * w0 + a1 * w1 + a2 * w2 + a3 * w3;
            }
        }
        for (row, wb) in rows.remainder().chunks_exact(l).zip(wq.remainder()) {
            for (o, g) in out.iter_mut().zip(row) {
                *o += g * wb;
            }
        }
        out.iter_mut().for_each(|o| *o *= -alpha);
    }
}
