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
        }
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

    /// Solves `min |Φ w - y|` for the `k` rows of the row-major `k x L` matrix `rows` and
    /// `y = rhs[..k]` into `w` (length `L`). Panics if `k` exceeds the capacity.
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
        // r = Φᵀ (y - Φ w)
        for ((qi, row), yi) in q.iter_mut().zip(rows.chunks_exact(l)).zip(rhs) {
            *qi = yi - dot(row, &self.last);
        }
        transpose_mul(rows, l, q, &mut self.r);
        self.z.copy_from_slice(&self.r);
        self.solver.solve(&mut self.z);
        let mut rz = dot(&self.r, &self.z);
        let converged = |z: &[Real], w: &[Real]| dot(z, z) <= PCG_REL_TOL * PCG_REL_TOL * dot(w, w);
        if converged(&self.z, &self.last) {
            return Some(0);
        }
        self.p.copy_from_slice(&self.z);
        for step in 1..=PCG_MAX_STEPS {
            for (qi, row) in q.iter_mut().zip(rows.chunks_exact(l)) {
                *qi = dot(row, &self.p);
            }
            let qq = dot(q, q);
            if !(qq > 0.0 && qq.is_finite() && rz.is_finite()) {
                return None;
            }
            let alpha = rz / qq;
            for (wi, pi) in self.last.iter_mut().zip(&self.p) {
                *wi += alpha * pi;
            }
            // r -= α Φᵀ q, accumulated into z as scratch first.
            transpose_mul(rows, l, q, &mut self.z);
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

/// `out = Φᵀ q` for the row-major `k x l` matrix `rows` (`k = q.len()`).
fn transpose_mul(rows: &[Real], l: usize, q: &[Real], out: &mut [Real]) {
    out.fill(0.0);
    for (row, c) in rows.chunks_exact(l).zip(q) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += c * v;
        }
    }
}
