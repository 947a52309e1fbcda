//! Control-affine zero-sum game systems, paper eq. (13):
//! `x' = f(x) + g(x) u + k(x) d`.
//!
//! Two views of the same thing:
//! - [`ControlAffine`] has compile-time dimensions (`N` states, `M` operator inputs, `P`
//!   adversary inputs) and returns nalgebra static types: what a vehicle model implements;
//! - [`DynSystem`] has run-time dimensions and writes into caller-owned column-major slices:
//!   what the learner and the offline solvers consume, so that systems read from problem files
//!   at run time work too. [`AsDyn`] adapts the first to the second at no cost.

use crate::math::{Real, SMatrix, SVector};

/// A control-affine game system with compile-time dimensions (eq. 13).
pub trait ControlAffine<const N: usize, const M: usize, const P: usize> {
    /// Drift `f(x)`.
    fn f(&self, x: &SVector<Real, N>) -> SVector<Real, N>;
    /// Operator input map `g(x)` (`N x M`).
    fn g(&self, x: &SVector<Real, N>) -> SMatrix<Real, N, M>;
    /// Adversary input map `k(x)` (`N x P`; `P = 0` for a single-player problem).
    fn k(&self, x: &SVector<Real, N>) -> SMatrix<Real, N, P>;
}

/// A control-affine game system with run-time dimensions (eq. 13).
///
/// Matrices are written column-major (nalgebra's layout): `g[i + n * j] = g_ij`.
pub trait DynSystem {
    /// Number of states `n`.
    fn n(&self) -> usize;
    /// Number of operator inputs `m`.
    fn m(&self) -> usize;
    /// Number of adversary inputs `p` (0 for a single-player problem).
    fn p(&self) -> usize;
    /// Writes `f(x)` (length `n`), `g(x)` (`n x m`) and `k(x)` (`n x p`), column-major.
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]);
    /// True when the adversary is matched to the operator, `k(x) = g(x)` entry for entry at
    /// every `x` (so `p = m`): the greedy pair (20)-(21) of one weight vector then shares
    /// `gᵀ∇V = kᵀ∇V`. The default, false, is always correct.
    fn adversary_matched(&self) -> bool {
        false
    }
    /// True when [`DynSystem::eval`] depends on `x` alone, so its values at a state may be
    /// reused: re-evaluated replay then computes `f, g, k` once per stored point instead of
    /// at every update. False (the default, always correct) for systems that carry a moving
    /// operating point, such as a tracking error about a reference that advances with time.
    fn autonomous(&self) -> bool {
        false
    }
}

/// Adapts a [`ControlAffine`] system to the run-time [`DynSystem`] view.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AsDyn<T, const N: usize, const M: usize, const P: usize>(pub T);

impl<T, const N: usize, const M: usize, const P: usize> DynSystem for AsDyn<T, N, M, P>
where
    T: ControlAffine<N, M, P>,
{
    fn n(&self) -> usize {
        N
    }
    fn m(&self) -> usize {
        M
    }
    fn p(&self) -> usize {
        P
    }
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
        let xs = SVector::<Real, N>::from_column_slice(&x[..N]);
        f[..N].copy_from_slice(self.0.f(&xs).as_slice());
        g[..N * M].copy_from_slice(self.0.g(&xs).as_slice());
        k[..N * P].copy_from_slice(self.0.k(&xs).as_slice());
    }
    /// A [`ControlAffine`] system's maps are functions of the state.
    fn autonomous(&self) -> bool {
        true
    }
}

/// A linear game system `x' = A x + B u + D d` with run-time dimensions.
///
/// `D` has zero columns for a single-player problem.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearSystem {
    /// State matrix `A` (`n x n`).
    pub a: crate::math::DMatrix<Real>,
    /// Operator input matrix `B` (`n x m`).
    pub b: crate::math::DMatrix<Real>,
    /// Adversary input matrix `D` (`n x p`).
    pub d: crate::math::DMatrix<Real>,
}

impl DynSystem for LinearSystem {
    fn n(&self) -> usize {
        self.a.nrows()
    }
    fn m(&self) -> usize {
        self.b.ncols()
    }
    fn p(&self) -> usize {
        self.d.ncols()
    }
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
        let n = self.n();
        // f = A x as column axpys over the column-major storage (contiguous, no index
        // checks); each f_i sums over j in order, as a row-wise dot product would.
        let f = &mut f[..n];
        f.fill(0.0);
        for (col, xj) in self.a.as_slice().chunks_exact(n).zip(&x[..n]) {
            for (fi, a) in f.iter_mut().zip(col) {
                *fi += a * xj;
            }
        }
        g[..self.b.len()].copy_from_slice(self.b.as_slice());
        k[..self.d.len()].copy_from_slice(self.d.as_slice());
    }
    fn autonomous(&self) -> bool {
        true
    }
}
