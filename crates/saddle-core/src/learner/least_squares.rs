//! A sequence of slowly drifting least-squares problems `min_w |Φ_t w - y_t|`, solved
//! without refactoring each one: the least-squares critic target of eq. (34) under
//! re-evaluated replay, whose regressors move a little with the weights at every update.
//!
//! Why: forming the Gram `ΦᵀΦ` of the quadrotor's 235 x 78 stack and factoring it costs
//! `k L²/2 + L³/3 ≈ 0.87 Mflop`, while one conjugate-gradient step on the normal equations
//! (`Φ p`, then `Φᵀ q`) costs `2 k L ≈ 37 kflop`. Preconditioned by the Cholesky factor of
//! the last Gram that *was* formed, and started from the last solution, conjugate gradients
//! reach `1e-10` relative in three steps the update after a factorisation: the
//! preconditioned matrix is the identity plus the drift since that factorisation, and CG's
//! error falls by about half the drift per step. The steps grow as the factor ages, so the
//! Gram is formed and factored afresh once a solve costs more than the average of the
//! solves since the last factorisation (that factorisation included), the rule that keeps
//! the average near its minimum when costs only grow; and at once when the steps run out
//! (the first updates, or a jump in the data). So every returned solution is either the
//! direct solve or a CG iterate whose estimated relative error is below [`PCG_REL_TOL`].
//!
//! The error estimate is `z = M⁻¹ r` (`r` the normal-equations residual, `M` the lagged
//! Gram): with `M ≈ ΦᵀΦ` it is the error `w* - w` to within the drift, and it is what
//! preconditioned CG computes anyway.
//!
//! With a Tikhonov weight `λ > 0` ([`SequentialLeastSquares::with_tikhonov`]) every solve is
//! `min |Φ w - y|² + λ |w|²`: the normal matrix is `ΦᵀΦ + λ I` in the factorisation and in
//! each conjugate-gradient step, at `O(L)` per step.

use alloc::vec;
use alloc::vec::Vec;

use super::linalg::{gram_of_rows, FactorInfo, SpdSolver};
use crate::math::{dot, Real};

/// Relative error (estimated, `|M⁻¹ r| / |w|`) at which a conjugate-gradient solution is
/// accepted. The direct solve of an equilibrated Gram with condition `κ` is accurate to
/// about `κ ε`, so with the quadrotor's `κ` of `1e5 .. 1e7` this is no less accurate than
/// the factorisation it replaces.
pub const PCG_REL_TOL: Real = 1e-10;

/// Conjugate-gradient steps tried before the Gram is formed and factored afresh. Eight
/// steps (`16 k L` flops) cost about a third of a refactorisation. The refactorisation rule
/// of [`SequentialLeastSquares::solve`] usually refactors before this is reached: on the
/// quadrotor's main mission 565 of its 601 targets were answered by conjugate gradients,
/// 4.5 steps each, and 36 by a factorisation.
pub const PCG_MAX_STEPS: usize = 8;

/// How the solves of a sequence were answered ([`SequentialLeastSquares::counts`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LsCounts {
    /// Solves that formed and factored the Gram.
    pub factorisations: usize,
    /// Solves answered by conjugate gradients.
    pub iterative: usize,
    /// Conjugate-gradient steps over those solves.
    pub steps: usize,
}

/// How one [`SequentialLeastSquares::solve`] was answered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LsSolve {
    /// Conjugate gradients on the lagged preconditioner, after this many steps.
    Iterative {
        /// Steps taken (0 when the warm start already met the tolerance).
        steps: usize,
    },
    /// The Gram was formed and factored (and is the preconditioner from now on).
    Factored(FactorInfo),
}

/// Solver state for a sequence of weighted least-squares problems with `L` unknowns and at
/// most `capacity` rows. Allocates once in [`SequentialLeastSquares::new`]; `solve` never
/// allocates.
#[derive(Clone, Debug)]
pub struct SequentialLeastSquares {
    l: usize,
    gram: Vec<Real>,
    solver: SpdSolver,
    /// The factorisation in `solver` is usable as a preconditioner: it exists, needed no
    /// ridge and had no null columns (a regularised solve is a different problem, so those
    /// cases are always answered directly).
    preconditioner: bool,
    /// The last solution: the conjugate-gradient start.
    last: Vec<Real>,
    r: Vec<Real>,
    z: Vec<Real>,
    p: Vec<Real>,
    q: Vec<Real>,
    info: FactorInfo,
    /// Cost of the solves since the last factorisation, that factorisation included, in
    /// conjugate-gradient steps (`2 k L` flops each).
    cycle_cost: Real,
    /// Solves since the last factorisation, that one included.
    cycle_solves: usize,
    counts: LsCounts,
    /// Tikhonov weight `λ >= 0` added to the normal matrix.
    tikhonov: Real,
}

impl SequentialLeastSquares {
    /// Buffers for `l` unknowns and up to `capacity` rows; `ridge_rel` is the direct solver's
    /// relative ridge ([`SpdSolver::new`]).
    pub fn new(l: usize, capacity: usize, ridge_rel: Real) -> Self {
        Self {
            l,
            gram: vec![0.0; l * l],
            solver: SpdSolver::new(l, ridge_rel),
            preconditioner: false,
            last: vec![0.0; l],
            r: vec![0.0; l],
            z: vec![0.0; l],
            p: vec![0.0; l],
            q: vec![0.0; capacity],
            info: FactorInfo {
                ridge: 0.0,
                null_columns: 0,
            },
            cycle_cost: 0.0,
            cycle_solves: 0,
            counts: LsCounts::default(),
            tikhonov: 0.0,
        }
    }

    /// The same solver for `min |Φ w - y|² + λ |w|²` (`λ >= 0`, finite; 0 is plain least
    /// squares): a fit whose poorly excited directions stay near zero.
    pub fn with_tikhonov(mut self, lambda: Real) -> Self {
        self.tikhonov = lambda;
        self
    }

    /// Forgets the preconditioner and the warm start: the next solve is direct, as for a
    /// new sequence.
    pub fn reset(&mut self) {
        self.preconditioner = false;
        self.last.fill(0.0);
        self.cycle_cost = 0.0;
        self.cycle_solves = 0;
        self.counts = LsCounts::default();
    }

    /// Solves `min |Φ w - y|` (plus `λ |w|²` with a Tikhonov weight) for the `k` rows of
    /// the row-major `k x L` matrix `rows` and `y = rhs[..k]` into `w` (length `L`). Panics
    /// if `k` exceeds the capacity.
    pub fn solve(&mut self, rows: &[Real], k: usize, rhs: &[Real], w: &mut [Real]) -> LsSolve {
        let l = self.l;
        let (rows, rhs, w) = (&rows[..k * l], &rhs[..k], &mut w[..l]);
        // A factorisation in units of conjugate-gradient steps: `k L²/2` (Gram) `+ L³/3`
        // (Cholesky) `+ k L` (right-hand side) over `2 k L`.
        let kf = k.max(1) as Real;
        let lf = l as Real;
        let factor_cost = lf / 4.0 + lf * lf / (6.0 * kf) + 0.5;
        if self.preconditioner {
            if let Some(steps) = self.conjugate_gradients(rows, rhs) {
                w.copy_from_slice(&self.last);
                self.counts.iterative += 1;
                self.counts.steps += steps;
                // Refactor once a solve costs more than the cycle's average so far (its
                // factorisation included): CG's cost only grows as the preconditioner ages,
                // so this keeps the average cost per solve near its minimum.
                let cost = (steps + 1) as Real;
                self.cycle_cost += cost;
                self.cycle_solves += 1;
                if cost * self.cycle_solves as Real > self.cycle_cost {
                    self.preconditioner = false;
                }
                return LsSolve::Iterative { steps };
            }
        }
        gram_of_rows(rows, k, l, &mut self.gram);
        for i in 0..l {
            self.gram[i * l + i] += self.tikhonov;
        }
        w.fill(0.0);
        for (row, c) in rows.chunks_exact(l).zip(rhs) {
            for (b, v) in w.iter_mut().zip(row) {
                *b += c * v;
            }
        }
        self.info = self.solver.factor(&self.gram);
        self.solver.solve(w);
        self.preconditioner = self.info.ridge == 0.0 && self.info.null_columns == 0;
        self.last.copy_from_slice(w);
        self.counts.factorisations += 1;
        self.cycle_cost = factor_cost;
        self.cycle_solves = 1;
        LsSolve::Factored(self.info)
    }

    /// Preconditioned conjugate gradients on `ΦᵀΦ w = Φᵀ y` from `self.last`, in place;
    /// `Some(steps)` once the estimated relative error is below [`PCG_REL_TOL`], `None` if
    /// [`PCG_MAX_STEPS`] did not reach it (or the data are not finite).
    fn conjugate_gradients(&mut self, rows: &[Real], rhs: &[Real]) -> Option<usize> {
        let l = self.l;
        let k = rhs.len();
        let q = &mut self.q[..k];
        let lambda = self.tikhonov;
        // r = Φᵀ (y - Φ w) - λ w
        normal_pass(rows, l, &self.last, Some(rhs), q, &mut self.r);
        if lambda > 0.0 {
            for (ri, wi) in self.r.iter_mut().zip(&self.last) {
                *ri -= lambda * wi;
            }
        }
        self.z.copy_from_slice(&self.r);
        self.solver.solve(&mut self.z);
        let mut rz = dot(&self.r, &self.z);
        let converged = |z: &[Real], w: &[Real]| dot(z, z) <= PCG_REL_TOL * PCG_REL_TOL * dot(w, w);
        if converged(&self.z, &self.last) {
            return Some(0);
        }
        self.p.copy_from_slice(&self.z);
        for step in 1..=PCG_MAX_STEPS {
            // q = Φ p and, in the same pass, (ΦᵀΦ + λ I) p into z (scratch until r is
            // updated); qq = pᵀ(ΦᵀΦ + λ I)p.
            normal_pass(rows, l, &self.p, None, q, &mut self.z);
            let mut qq = dot(q, q);
            if lambda > 0.0 {
                for (zi, pi) in self.z.iter_mut().zip(&self.p) {
                    *zi += lambda * pi;
                }
                qq += lambda * dot(&self.p, &self.p);
            }
            if !(qq > 0.0 && qq.is_finite() && rz.is_finite()) {
                return None;
            }
            let alpha = rz / qq;
            for (wi, pi) in self.last.iter_mut().zip(&self.p) {
                *wi += alpha * pi;
            }
            // r -= α (ΦᵀΦ + λ I) p.
            for (ri, si) in self.r.iter_mut().zip(&self.z) {
                *ri -= alpha * si;
            }
            self.z.copy_from_slice(&self.r);
            self.solver.solve(&mut self.z);
            if converged(&self.z, &self.last) {
                return Some(step);
            }
            let rz_next = dot(&self.r, &self.z);
            let beta = rz_next / rz;
            rz = rz_next;
            for (pi, zi) in self.p.iter_mut().zip(&self.z) {
                *pi = zi + beta * *pi;
            }
        }
        None
    }

    /// The last factorisation's ridge and null columns.
    pub fn factor_info(&self) -> FactorInfo {
        self.info
    }

    /// How the solves since construction or [`Self::reset`] were answered.
    pub fn counts(&self) -> LsCounts {
        self.counts
    }
}

/// Rows of `Φ` per block of [`normal_pass`].
const ROW_BLOCK: usize = 4;

/// One pass over the row-major `k x l` matrix `rows` (`k = q.len()`) for both products of a
/// conjugate-gradient step on the normal equations: `q_i = ρ_iᵀ v` (or `y_i - ρ_iᵀ v` when
/// `y` is given) and `out = Φᵀ q`.
///
/// Each `ρ_iᵀ v` is a serial chain of additions ([`dot`]'s four partial sums), and one chain
/// at a time leaves the adders idle most of the time; so the rows are taken in blocks of
/// [`ROW_BLOCK`], whose chains are independent and advance together, and the block's rows
/// are added into `out` while they are in the L1 cache. Every `q_i` is summed exactly as
/// [`dot`] sums it and every `out_j` adds its terms `q_i ρ_ij` in ascending row order, so
/// the results are bit-identical to the `k` dot products followed by the `k` row updates.
fn normal_pass(
    rows: &[Real],
    l: usize,
    v: &[Real],
    y: Option<&[Real]>,
    q: &mut [Real],
    out: &mut [Real],
) {
    let k = q.len();
    let (rows, v, out) = (&rows[..k * l], &v[..l], &mut out[..l]);
    out.fill(0.0);
    let q_of = |i: usize, d: Real| match y {
        Some(y) => y[i] - d,
        None => d,
    };
    let blocks = k / ROW_BLOCK;
    for b in 0..blocks {
        let i0 = b * ROW_BLOCK;
        let block = &rows[i0 * l..(i0 + ROW_BLOCK) * l];
        let r: [&[Real]; ROW_BLOCK] = core::array::from_fn(|j| &block[j * l..(j + 1) * l]);
        let d = dot_rows(r, v);
        let c: [Real; ROW_BLOCK] = core::array::from_fn(|j| q_of(i0 + j, d[j]));
        q[i0..i0 + ROW_BLOCK].copy_from_slice(&c);
        for (j, o) in out.iter_mut().enumerate() {
            let mut s = *o;
            s += c[0] * r[0][j];
            s += c[1] * r[1][j];
            s += c[2] * r[2][j];
            s += c[3] * r[3][j];
            *o = s;
        }
    }
    for i in blocks * ROW_BLOCK..k {
        let row = &rows[i * l..(i + 1) * l];
        let c = q_of(i, dot(row, v));
        q[i] = c;
        for (o, r) in out.iter_mut().zip(row) {
            *o += c * r;
        }
    }
}

/// `[dot(r_0, v), …, dot(r_{R-1}, v)]`, each summed exactly as [`dot`] sums it (four partial
/// sums over blocks of four, `(s0 + s1) + (s2 + s3)`, then the tail in order), the `R`
/// chains interleaved.
#[inline(always)]
fn dot_rows<const R: usize>(r: [&[Real]; R], v: &[Real]) -> [Real; R] {
    let n = v.len();
    let full = n - n % 4;
    let mut s = [[0.0; 4]; R];
    let mut c = 0;
    while c < full {
        let vc = &v[c..c + 4];
        for (sj, rj) in s.iter_mut().zip(&r) {
            let rc = &rj[c..c + 4];
            for t in 0..4 {
                sj[t] += rc[t] * vc[t];
            }
        }
        c += 4;
    }
    core::array::from_fn(|j| {
        let sj = &s[j];
        let mut total = (sj[0] + sj[1]) + (sj[2] + sj[3]);
        for (a, b) in r[j][full..n].iter().zip(&v[full..n]) {
            total += a * b;
        }
        total
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The blocked pass is bit-identical to `k` dot products then `k` row updates (the
        /// unblocked order), for every number of rows (full blocks and a partial one) and
        /// every row length (a multiple of four or with a tail).
        #[test]
        fn normal_pass_is_bit_identical_to_the_row_by_row_products(
            k in 0usize..11,
            l in 1usize..14,
            data in proptest::collection::vec(-3.0f64..3.0, 11 * 14),
            v in proptest::collection::vec(-2.0f64..2.0, 14),
            y in proptest::collection::vec(-2.0f64..2.0, 11),
            with_rhs in any::<bool>(),
        ) {
            let rows = &data[..k * l];
            let (v, y) = (&v[..l], &y[..k]);
            let mut want_q = vec![0.0; k];
            let mut want = vec![0.0; l];
            for (i, row) in rows.chunks_exact(l).enumerate() {
                let d = dot(row, v);
                want_q[i] = if with_rhs { y[i] - d } else { d };
            }
            for (row, c) in rows.chunks_exact(l).zip(&want_q) {
                for (o, r) in want.iter_mut().zip(row) {
                    *o += c * r;
                }
            }
            let (mut q, mut out) = (vec![f64::NAN; k], vec![f64::NAN; l]);
            normal_pass(rows, l, v, with_rhs.then_some(y), &mut q, &mut out);
            for i in 0..k {
                prop_assert_eq!(q[i].to_bits(), want_q[i].to_bits(), "q[{}]", i);
            }
            for j in 0..l {
                prop_assert_eq!(out[j].to_bits(), want[j].to_bits(), "out[{}]", j);
            }
        }
    }
}
