//! The history stack of Algorithm 2 (lines 8-11) with Chowdhary-Johnson replacement.
//!
//! Each stored point keeps its state `x_i`, the regressor `ρ_i` and utility `r_i` recorded at
//! admission (used by recorded replay, eq. 35) and a *selection vector* `ψ_i` on which the
//! data-selection rules act (the normalised regressor `ρ_i / (1 + ρ_iᵀρ_i)`, whose Gram
//! `Σ ψψᵀ` is the matrix of Theorem 1 and eq. 56, or `φ(x_i)` for value iteration).
//!
//! - While not full: a point is admitted if it raises the rank of `{ψ_i}` (its component
//!   orthogonal to the stored ones exceeds `rank_tol` times its norm), or, once the rank is
//!   complete, unconditionally (more data averages the approximation error).
//! - When full: the new point replaces the stored point whose removal maximises the smallest
//!   eigenvalue of `Σ ψψᵀ` (i.e. the smallest singular value of the stack matrix), and only if
//!   that raises it; so the smallest singular value never decreases.
//!
//! The exact Chowdhary-Johnson scan costs one `L x L` eigenvalue problem per stored point
//! (`O(k L³)` per offer): fine for small critics, about a second per offer for the
//! quadrotor's `L = 78`, `k = 234`. Above [`EXACT_SCAN_LIMIT`] (`k·L`) the candidate is
//! instead screened by first-order perturbation along the weakest direction `v₁` of the Gram
//! (`λ₁' ≈ λ₁ + (v₁ᵀψ)² - (v₁ᵀψ_j)²`: replace the point contributing least to `v₁`) and the
//! replacement is kept only if an exact eigenvalue check confirms that `λ₁` rises. The
//! invariant (σ_min never decreases) holds in both modes.

use alloc::vec;
use alloc::vec::Vec;

use super::linalg::{symmetric_eigenvalues, symmetric_min_eigenpair};
use crate::math::Real;

/// Above this `capacity · L`, replacement candidates are screened instead of scanned.
pub const EXACT_SCAN_LIMIT: usize = 2000;

/// What happened to an offered point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Admission {
    /// Appended at this slot.
    Added(usize),
    /// Replaced the point at this slot.
    Replaced(usize),
    /// Not stored.
    Rejected,
}

/// Fixed-capacity history stack; all buffers allocated at construction.
#[derive(Clone, Debug)]
pub struct HistoryStack {
    n: usize,
    l: usize,
    cap: usize,
    len: usize,
    rank_tol: Real,
    exact_scan_limit: usize,
    fill: bool,
    replace: bool,
    x: Vec<Real>,
    rho: Vec<Real>,
    r: Vec<Real>,
    psi: Vec<Real>,
    /// Orthonormal basis of span{ψ_i}, `rank` rows of length `l`.
    basis: Vec<Real>,
    rank: usize,
    /// `Σ ψψᵀ` (row-major `l x l`).
    gram: Vec<Real>,
    lambda_min: Real,
    lambda_max: Real,
    work: Vec<Real>,
    work2: Vec<Real>,
    eig: Vec<Real>,
    resid: Vec<Real>,
}

impl HistoryStack {
    /// A stack for `n`-dimensional states and `l`-dimensional regressors.
    pub fn new(n: usize, l: usize, capacity: usize, rank_tol: Real) -> Self {
        Self {
            n,
            l,
            cap: capacity,
            len: 0,
            rank_tol,
            exact_scan_limit: EXACT_SCAN_LIMIT,
            fill: true,
            replace: true,
            x: vec![0.0; capacity * n],
            rho: vec![0.0; capacity * l],
            r: vec![0.0; capacity],
            psi: vec![0.0; capacity * l],
            basis: vec![0.0; l * l],
            rank: 0,
            gram: vec![0.0; l * l],
            lambda_min: 0.0,
            lambda_max: 0.0,
            work: vec![0.0; l * l],
            work2: vec![0.0; l * l],
            eig: vec![0.0; l],
            resid: vec![0.0; l],
        }
    }

    /// Sets the `capacity · L` above which replacement candidates are screened rather than
    /// scanned (default [`EXACT_SCAN_LIMIT`]; 0 always screens, `usize::MAX` always scans).
    pub fn with_exact_scan_limit(mut self, limit: usize) -> Self {
        self.exact_scan_limit = limit;
        self
    }

    /// Switches the admission rules of Algorithm 2 as printed: no filling beyond full rank
    /// (`fill = false`), no replacement (`replace = false`). Both default to `true`.
    pub fn with_rules(mut self, fill: bool, replace: bool) -> Self {
        self.fill = fill;
        self.replace = replace;
        self
    }

    /// Number of stored points.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.cap
    }
    /// Numerical rank of the selection vectors.
    pub fn rank(&self) -> usize {
        self.rank
    }
    /// Smallest singular value of the stack matrix `[ψ_1 … ψ_k]`.
    pub fn sigma_min(&self) -> Real {
        libm::sqrt(self.lambda_min.max(0.0))
    }
    /// Largest singular value of the stack matrix.
    pub fn sigma_max(&self) -> Real {
        libm::sqrt(self.lambda_max.max(0.0))
    }
    /// `Σ ψ_i ψ_iᵀ`, row-major `L x L`.
    pub fn gram(&self) -> &[Real] {
        &self.gram
    }
    /// State of point `i`.
    pub fn x(&self, i: usize) -> &[Real] {
        &self.x[i * self.n..(i + 1) * self.n]
    }
    /// Recorded regressor `ρ_i`.
    pub fn rho(&self, i: usize) -> &[Real] {
        &self.rho[i * self.l..(i + 1) * self.l]
    }
    /// Recorded utility `r_i`.
    pub fn r(&self, i: usize) -> Real {
        self.r[i]
    }
    /// Selection vector `ψ_i`.
    pub fn psi(&self, i: usize) -> &[Real] {
        &self.psi[i * self.l..(i + 1) * self.l]
    }

    /// Empties the stack (buffers kept).
    pub fn clear(&mut self) {
        self.len = 0;
        self.rank = 0;
        self.gram.iter_mut().for_each(|g| *g = 0.0);
        self.lambda_min = 0.0;
        self.lambda_max = 0.0;
    }

    /// Offers a point; see the module docs for the rules.
    pub fn offer(&mut self, x: &[Real], rho: &[Real], r: Real, psi: &[Real]) -> Admission {
        let l = self.l;
        let norm2: Real = psi.iter().map(|p| p * p).sum();
        let finite = r.is_finite() && x.iter().chain(rho).all(|v| v.is_finite());
        if !(norm2 > 0.0 && norm2.is_finite() && finite) {
            return Admission::Rejected;
        }
        if self.len < self.cap {
            let raises = self.orthogonal_residual(psi) > self.rank_tol * libm::sqrt(norm2);
            if raises || (self.fill && self.rank == l) {
                let slot = self.len;
                self.store(slot, x, rho, r, psi);
                self.len += 1;
                if raises {
                    self.push_basis();
                }
                self.add_outer(psi, 1.0);
                self.refresh_spectrum();
                return Admission::Added(slot);
            }
            return Admission::Rejected;
        }
        if !self.replace {
            return Admission::Rejected;
        }
        // Full: Chowdhary-Johnson replacement.
        let mut best = self.lambda_min;
        let mut best_slot = None;
        if self.cap * l <= self.exact_scan_limit {
            for j in 0..self.len {
                let lam = self.lambda_min_replacing(j, psi);
                // Strict improvement beyond rounding of the eigenvalue computation.
                if lam > best * (1.0 + 1e-12) + 1e-300 {
                    best = lam;
                    best_slot = Some(j);
                }
            }
        } else {
            self.work.copy_from_slice(&self.gram);
            symmetric_min_eigenpair(&mut self.work, l, &mut self.resid, &mut self.work2);
            let v1 = &self.resid;
            let proj: Real = psi.iter().zip(v1).map(|(a, b)| a * b).sum();
            let gain = proj * proj;
            let (mut j_min, mut c_min) = (0, Real::INFINITY);
            for j in 0..self.len {
                let pj: Real = self.psi[j * l..(j + 1) * l]
                    .iter()
                    .zip(v1)
                    .map(|(a, b)| a * b)
                    .sum();
                let c = pj * pj;
                if c < c_min {
                    (j_min, c_min) = (j, c);
                }
            }
            if gain > c_min {
                let lam = self.lambda_min_replacing(j_min, psi);
                if lam > best * (1.0 + 1e-12) + 1e-300 {
                    best_slot = Some(j_min);
                }
            }
        }
        match best_slot {
            Some(j) => {
                for a in 0..l {
                    let pj = self.psi[j * l + a];
                    for b in 0..l {
                        self.gram[a * l + b] += psi[a] * psi[b] - pj * self.psi[j * l + b];
                    }
                }
                self.store(j, x, rho, r, psi);
                self.rebuild_basis();
                self.refresh_spectrum();
                Admission::Replaced(j)
            }
            None => Admission::Rejected,
        }
    }

    /// Recomputes the Gram matrix and basis from the stored selection vectors, replaced by
    /// `psi_of(i, x_i, out)` (used when selection vectors depend on the current policy).
    pub fn reselect(&mut self, mut psi_of: impl FnMut(usize, &[Real], &mut [Real])) {
        let (n, l) = (self.n, self.l);
        for i in 0..self.len {
            let (xs, ps) = (
                &self.x[i * n..(i + 1) * n],
                &mut self.psi[i * l..(i + 1) * l],
            );
            psi_of(i, xs, ps);
        }
        self.gram.iter_mut().for_each(|g| *g = 0.0);
        for i in 0..self.len {
            for a in 0..l {
                for b in 0..l {
                    self.gram[a * l + b] += self.psi[i * l + a] * self.psi[i * l + b];
                }
            }
        }
        self.rebuild_basis();
        self.refresh_spectrum();
    }

    /// Exact `λ_min(G - ψ_jψ_jᵀ + ψψᵀ)`.
    fn lambda_min_replacing(&mut self, j: usize, psi: &[Real]) -> Real {
        let l = self.l;
        for a in 0..l {
            let pj = self.psi[j * l + a];
            for b in 0..l {
                self.work[a * l + b] =
                    self.gram[a * l + b] - pj * self.psi[j * l + b] + psi[a] * psi[b];
            }
        }
        symmetric_eigenvalues(&mut self.work, l, &mut self.eig);
        self.eig[0]
    }

    fn store(&mut self, slot: usize, x: &[Real], rho: &[Real], r: Real, psi: &[Real]) {
        let (n, l) = (self.n, self.l);
        self.x[slot * n..(slot + 1) * n].copy_from_slice(&x[..n]);
        self.rho[slot * l..(slot + 1) * l].copy_from_slice(&rho[..l]);
        self.psi[slot * l..(slot + 1) * l].copy_from_slice(&psi[..l]);
        self.r[slot] = r;
    }

    fn add_outer(&mut self, psi: &[Real], s: Real) {
        let l = self.l;
        for a in 0..l {
            for b in 0..l {
                self.gram[a * l + b] += s * psi[a] * psi[b];
            }
        }
    }

    /// `‖ψ - Π ψ‖` with `Π` the projector on the stored span (two Gram-Schmidt passes, for
    /// orthogonality to working precision); the residual is left in `self.resid`.
    fn orthogonal_residual(&mut self, psi: &[Real]) -> Real {
        let l = self.l;
        self.resid.copy_from_slice(&psi[..l]);
        for _ in 0..2 {
            for q in 0..self.rank {
                let row = &self.basis[q * l..(q + 1) * l];
                let c: Real = row.iter().zip(&self.resid).map(|(a, b)| a * b).sum();
                for (ri, qi) in self.resid.iter_mut().zip(row) {
                    *ri -= c * qi;
                }
            }
        }
        libm::sqrt(self.resid.iter().map(|v| v * v).sum())
    }

    fn push_basis(&mut self) {
        let l = self.l;
        let nr = libm::sqrt(self.resid.iter().map(|v| v * v).sum());
        if self.rank < l && nr > 0.0 {
            for a in 0..l {
                self.basis[self.rank * l + a] = self.resid[a] / nr;
            }
            self.rank += 1;
        }
    }

    fn rebuild_basis(&mut self) {
        let l = self.l;
        self.rank = 0;
        for i in 0..self.len {
            self.resid.copy_from_slice(&self.psi[i * l..(i + 1) * l]);
            let norm = libm::sqrt(self.resid.iter().map(|v| v * v).sum());
            for _ in 0..2 {
                for q in 0..self.rank {
                    let row = &self.basis[q * l..(q + 1) * l];
                    let c: Real = row.iter().zip(&self.resid).map(|(a, b)| a * b).sum();
                    for (ri, qi) in self.resid.iter_mut().zip(row) {
                        *ri -= c * qi;
                    }
                }
            }
            let res = libm::sqrt(self.resid.iter().map(|v| v * v).sum());
            if res > self.rank_tol * norm {
                self.push_basis();
            }
        }
    }

    fn refresh_spectrum(&mut self) {
        let l = self.l;
        self.work.copy_from_slice(&self.gram);
        symmetric_eigenvalues(&mut self.work, l, &mut self.eig);
        self.lambda_min = self.eig[0];
        self.lambda_max = self.eig[l - 1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn admits_only_while_rank_grows_then_fills() {
        let mut s = HistoryStack::new(1, 2, 4, 1e-6);
        let x = [0.0];
        assert_eq!(
            s.offer(&x, &[1.0, 0.0], 0.0, &[1.0, 0.0]),
            Admission::Added(0)
        );
        // Parallel: does not raise the rank, rank not complete -> rejected.
        assert_eq!(
            s.offer(&x, &[2.0, 0.0], 0.0, &[2.0, 0.0]),
            Admission::Rejected
        );
        assert_eq!(s.rank(), 1);
        assert_eq!(
            s.offer(&x, &[1.0, 1.0], 0.0, &[1.0, 1.0]),
            Admission::Added(1)
        );
        assert_eq!(s.rank(), 2);
        // Complete rank: anything fills the remaining slots.
        assert_eq!(
            s.offer(&x, &[2.0, 0.0], 0.0, &[2.0, 0.0]),
            Admission::Added(2)
        );
        assert_eq!(s.len(), 3);
    }
}
