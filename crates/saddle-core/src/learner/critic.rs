//! Critic pieces: the Bellman regressor and utility at a point (eq. 31), the normalisation
//! of eq. (34), and the recorded-replay stack sums that make law (35) one mat-vec.

use alloc::vec;
use alloc::vec::Vec;

use super::problem::{Layout, PointScratch, Problem};
use crate::math::{dot, Real};
use wide::f64x2;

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
    bellman_point_with_q(pb, lay, x, u, d, pb.state_cost.q(x), sc)
}

/// [`bellman_point`] with `Q(x)` already known (a stored point's cached value).
#[inline]
pub(crate) fn bellman_point_with_q(
    pb: &Problem<'_>,
    lay: &Layout,
    x: &[Real],
    u: &[Real],
    d: &[Real],
    q: Real,
    sc: &mut PointScratch,
) -> Real {
    state_rate(lay, u, d, sc);
    pb.basis.jacobian_mul(x, &sc.xdot, &mut sc.rho, &mut sc.jac);
    let d2: Real = d.iter().map(|v| v * v).sum();
    q + pb.input_cost.cost(u) - pb.gamma2() * d2
}

/// With `f, g, k` evaluated at `x` and inputs `u`, `d`: writes the game's state rate
/// `ẋ = f + g u + k d` (eq. 13) to `sc.xdot`. The part of [`bellman_point`] that the
/// least-squares and value-iteration flows need at the current point: their critic rates
/// use stored targets, not the current regressor `ρ` or utility `r`.
#[inline]
pub(crate) fn state_rate(lay: &Layout, u: &[Real], d: &[Real], sc: &mut PointScratch) {
    let (n, m, p) = (lay.n, lay.m, lay.p);
    let xdot = &mut sc.xdot[..n];
    // Each ẋ_i adds its terms to f_i in the order g_i1 u_1, …, g_im u_m, k_i1 d_1, …,
    // k_ip d_p. Four rows at a time are summed in registers over all the columns (contiguous
    // in the column-major g, k): a column-by-column update of `ẋ` in memory would make every
    // addition wait for the store of the one before it.
    let columns = sc.g[..n * m]
        .chunks_exact(n)
        .zip(&u[..m])
        .chain(sc.k[..n * p].chunks_exact(n).zip(&d[..p]));
    let f = &sc.f[..n];
    let mut i0 = 0;
    while i0 + 4 <= n {
        let mut acc = [f[i0], f[i0 + 1], f[i0 + 2], f[i0 + 3]];
        for (col, v) in columns.clone() {
            let c = &col[i0..i0 + 4];
            for t in 0..4 {
                acc[t] += c[t] * v;
            }
        }
        xdot[i0..i0 + 4].copy_from_slice(&acc);
        i0 += 4;
    }
    for i in i0..n {
        let mut acc = f[i];
        for (col, v) in columns.clone() {
            acc += col[i] * v;
        }
        xdot[i] = acc;
    }
}

/// The normalisation weight `1/(1 + ρᵀρ)²` of eq. (34).
#[inline]
pub(crate) fn weight(rho: &[Real]) -> Real {
    let s = 1.0 + dot(rho, rho);
    1.0 / (s * s)
}

/// `Σ w_i ρ_i ρ_iᵀ` and `Σ w_i ρ_i r_i` over recorded stack data: with them the stack part of
/// law (35) is `-α (G W + b)`, one `L x L` mat-vec per update.
///
/// `G` is symmetric, so only its upper triangle is kept, in panels of [`BLOCK`] rows: each
/// stored entry `G[a, c]` (`c` right of `a`'s diagonal block) serves both the row-`a` dot
/// product and the column-`c` update, half the loads of a full mat-vec, and the 78-term
/// panels (27 KB) stay in a 32 KB L1 cache where the full matrix (49 KB) does not. Columns
/// are paired in [`f64x2`] lanes (SSE2 on x86-64, plain `[f64; 2]` elsewhere): every lane is
/// the same IEEE multiply and add in the same order on every target, so results are
/// bit-identical across platforms.
///
/// Panel of block `k` (rows `r0 = 4k .. r0 + 4`, indices padded to `lp`, a multiple of 4,
/// with zeros): the 4 x 4 diagonal block as 4 columns of 2 row pairs, then for every column
/// pair `(c, c + 1)` right of the block the 4 rows' pairs `[G[r0+j, c], G[r0+j, c+1]]`.
#[derive(Clone, Debug)]
pub struct StackSums {
    l: usize,
    /// `l` rounded up to a multiple of [`BLOCK`].
    lp: usize,
    panels: Vec<f64x2>,
    /// `b`, padded to `lp`.
    b: Vec<Real>,
    /// Scratch for `gradient_rate`: the weights and the output in column pairs.
    w2: Vec<f64x2>,
    o2: Vec<f64x2>,
    /// Scratch for `rebuild`: one regressor padded to `lp`.
    rp: Vec<Real>,
}

/// Rows per panel of [`StackSums`].
pub const BLOCK: usize = 4;

/// Offset of block `k`'s panel in [`StackSums::panels`] (in `f64x2` units): the diagonal
/// block is 8 vectors, each later column pair 4.
fn panel_offset(lp: usize, k: usize) -> usize {
    // Σ_{k' < k} (8 + 2 (lp - 4k' - 4)) = k (8 + 2 lp - 8) - 4 k (k - 1)
    k * 2 * lp - 4 * k * (k.saturating_sub(1))
}

impl StackSums {
    /// Zero sums for `L` weights.
    pub fn new(l: usize) -> Self {
        let lp = l.div_ceil(BLOCK) * BLOCK;
        Self {
            l,
            lp,
            panels: vec![f64x2::ZERO; panel_offset(lp, lp / BLOCK)],
            b: vec![0.0; lp],
            w2: vec![f64x2::ZERO; lp / 2],
            o2: vec![f64x2::ZERO; lp / 2],
            rp: vec![0.0; lp],
        }
    }

    /// `G[a, c]` (either triangle); for tests and diagnostics, not the hot path.
    pub fn gram(&self, a: usize, c: usize) -> Real {
        assert!(a < self.l && c < self.l, "index out of range");
        let (a, c) = if a <= c { (a, c) } else { (c, a) };
        let (k, j) = (a / BLOCK, a % BLOCK);
        let r0 = k * BLOCK;
        let off = panel_offset(self.lp, k);
        if c < r0 + BLOCK {
            self.panels[off + 2 * (c - r0) + j / 2].to_array()[j % 2]
        } else {
            let q = (c - r0 - BLOCK) / 2;
            self.panels[off + 8 + 4 * q + j].to_array()[(c - r0) % 2]
        }
    }

    /// `b[a]`.
    pub fn b(&self, a: usize) -> Real {
        self.b[a]
    }

    /// Recomputes the sums from `(ρ_i, r_i)` pairs.
    pub fn rebuild<'a>(&mut self, data: impl Iterator<Item = (&'a [Real], Real)>) {
        let (l, lp) = (self.l, self.lp);
        self.panels.fill(f64x2::ZERO);
        self.b.fill(0.0);
        let rp = &mut self.rp;
        for (rho, r) in data {
            let w = weight(rho);
            rp[..l].copy_from_slice(&rho[..l]);
            for (bb, ra) in self.b.iter_mut().zip(rp.iter()) {
                *bb += w * ra * r;
            }
            for k in 0..lp / BLOCK {
                let r0 = k * BLOCK;
                let wa: [Real; BLOCK] = core::array::from_fn(|j| w * rp[r0 + j]);
                let wa01 = f64x2::from_array([wa[0], wa[1]]);
                let wa23 = f64x2::from_array([wa[2], wa[3]]);
                let off = panel_offset(lp, k);
                let (diag, rest) = self.panels[off..panel_offset(lp, k + 1)].split_at_mut(8);
                for (c, col) in diag.chunks_exact_mut(2).enumerate() {
                    let rc = f64x2::splat(rp[r0 + c]);
                    col[0] += wa01 * rc;
                    col[1] += wa23 * rc;
                }
                for (pair, rc) in rest
                    .chunks_exact_mut(BLOCK)
                    .zip(rp[r0 + BLOCK..].chunks_exact(2))
                {
                    let rc = f64x2::from_array([rc[0], rc[1]]);
                    for (g, waj) in pair.iter_mut().zip(wa) {
                        *g += f64x2::splat(waj) * rc;
                    }
                }
            }
        }
    }

    /// `out = -α (G w + b)`: the stack part of law (35) for recorded replay.
    ///
    /// One pass over the panels: for each stored pair `g_j = G[r0+j, c..c+2]` the row sums
    /// gain `g_j w[c..c+2]` (two lanes, added at the end of the panel) and the column pair
    /// gains `g_j w[r0+j]`.
    #[inline]
    pub fn gradient_rate(&mut self, alpha: Real, w: &[Real], out: &mut [Real]) {
        let (l, lp) = (self.l, self.lp);
        // The padding lanes of `w2` are zero from construction and never written.
        bytemuck::cast_slice_mut::<f64x2, Real>(&mut self.w2)[..l].copy_from_slice(&w[..l]);
        bytemuck::cast_slice_mut::<f64x2, Real>(&mut self.o2).copy_from_slice(&self.b);
        for k in 0..lp / BLOCK {
            let r0 = k * BLOCK;
            let wb = &bytemuck::cast_slice::<f64x2, Real>(&self.w2)[r0..r0 + BLOCK];
            let b: [f64x2; BLOCK] = core::array::from_fn(|j| f64x2::splat(wb[j]));
            let off = panel_offset(lp, k);
            let (diag, rest) = self.panels[off..panel_offset(lp, k + 1)].split_at(8);
            let mut acc = [f64x2::ZERO; BLOCK];
            let (head, tail) = self.o2.split_at_mut(r0 / 2 + 2);
            for ((g, wc), o) in rest
                .chunks_exact(BLOCK)
                .zip(&self.w2[r0 / 2 + 2..])
                .zip(tail.iter_mut())
            {
                acc[0] += g[0] * *wc;
                acc[1] += g[1] * *wc;
                acc[2] += g[2] * *wc;
                acc[3] += g[3] * *wc;
                *o += (g[0] * b[0] + g[1] * b[1]) + (g[2] * b[2] + g[3] * b[3]);
            }
            // Diagonal block: direct contributions only (both triangles are stored).
            let (mut d01, mut d23) = (f64x2::ZERO, f64x2::ZERO);
            for (col, bc) in diag.chunks_exact(2).zip(b) {
                d01 += col[0] * bc;
                d23 += col[1] * bc;
            }
            let (d01, d23) = (d01.to_array(), d23.to_array());
            let row = |j: usize, d: Real| {
                let a = acc[j].to_array();
                (a[0] + a[1]) + d
            };
            head[r0 / 2] += f64x2::from_array([row(0, d01[0]), row(1, d01[1])]);
            head[r0 / 2 + 1] += f64x2::from_array([row(2, d23[0]), row(3, d23[1])]);
        }
        for (o, v) in out[..l]
            .iter_mut()
            .zip(bytemuck::cast_slice::<f64x2, Real>(&self.o2))
        {
            *o = -alpha * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Dense `Σ w ρρᵀ`, `Σ w ρ r` and `-α (G x + b)`, summed in the obvious order.
    fn dense(
        data: &[(Vec<Real>, Real)],
        l: usize,
        alpha: Real,
        x: &[Real],
    ) -> (Vec<Real>, Vec<Real>) {
        let mut g = vec![0.0; l * l];
        let mut b = vec![0.0; l];
        for (rho, r) in data {
            let w = weight(rho);
            for a in 0..l {
                b[a] += w * rho[a] * r;
                for c in 0..l {
                    g[a * l + c] += w * rho[a] * rho[c];
                }
            }
        }
        let out = (0..l)
            .map(|a| -alpha * ((0..l).map(|c| g[a * l + c] * x[c]).sum::<Real>() + b[a]))
            .collect();
        (g, out)
    }

    proptest! {
        /// The packed panels hold exactly the Gram matrix, and the mat-vec matches the dense
        /// one to 1e-13 of the sum of magnitudes: both are O(L) sums of products of O(1)
        /// numbers, so their rounding differs by a few ulps of that scale.
        #[test]
        fn packed_sums_match_the_dense_mat_vec(
            l in 1usize..23,
            pts in proptest::collection::vec(
                (proptest::collection::vec(-2.0f64..2.0, 23), -3.0f64..3.0), 0..12),
            x in proptest::collection::vec(-2.0f64..2.0, 23),
            alpha in 0.1f64..20.0,
        ) {
            let data: Vec<(Vec<Real>, Real)> =
                pts.into_iter().map(|(rho, r)| (rho[..l].to_vec(), r)).collect();
            let mut sums = StackSums::new(l);
            sums.rebuild(data.iter().map(|(rho, r)| (rho.as_slice(), *r)));
            let (g, want) = dense(&data, l, alpha, &x[..l]);
            for a in 0..l {
                for c in 0..l {
                    let tol = 1e-13 * (1.0 + g[a * l + c].abs());
                    prop_assert!((sums.gram(a, c) - g[a * l + c]).abs() <= tol, "G[{a},{c}]");
                }
            }
            let mut out = vec![0.0; l];
            sums.gradient_rate(alpha, &x[..l], &mut out);
            let scale: Real = (0..l)
                .map(|a| (0..l).map(|c| (g[a * l + c] * x[c]).abs()).sum::<Real>() + sums.b(a).abs())
                .fold(1.0, Real::max);
            for a in 0..l {
                prop_assert!((out[a] - want[a]).abs() <= 1e-13 * alpha * scale, "row {a}");
            }
        }
    }

    proptest! {
        /// The register-blocked state rate is bit-identical to summing each `ẋ_i` in the
        /// order `f_i + g_i1 u_1 + … + k_ip d_p`, for state sizes with and without a partial
        /// block of four and for systems with no adversary.
        #[test]
        fn state_rate_is_bit_identical_to_the_ordered_sum(
            n in 1usize..15,
            m in 1usize..5,
            p in 0usize..5,
            data in proptest::collection::vec(-3.0f64..3.0, 15 * 9),
            inputs in proptest::collection::vec(-2.0f64..2.0, 8),
        ) {
            let lay = Layout { n, m, p, l: 1, nu: 0, nd: 0 };
            let mut sc = PointScratch::new(n, m, p, 1, 0);
            sc.f.copy_from_slice(&data[..n]);
            sc.g.copy_from_slice(&data[n..n + n * m]);
            sc.k.copy_from_slice(&data[n + n * m..n + n * (m + p)]);
            let (u, d) = (&inputs[..m], &inputs[4..4 + p]);
            state_rate(&lay, u, d, &mut sc);
            for i in 0..n {
                let mut want = sc.f[i];
                for a in 0..m {
                    want += sc.g[a * n + i] * u[a];
                }
                for b in 0..p {
                    want += sc.k[b * n + i] * d[b];
                }
                prop_assert_eq!(sc.xdot[i].to_bits(), want.to_bits(), "xdot[{}]", i);
            }
        }
    }

    #[test]
    fn empty_stack_gives_zero_rate() {
        let mut sums = StackSums::new(78);
        sums.rebuild(core::iter::empty());
        let mut out = vec![1.0; 78];
        sums.gradient_rate(10.0, &[0.3; 78], &mut out);
        assert!(out.iter().all(|v| *v == 0.0));
    }
}
