//! The history stack of Algorithm 2 (lines 8-11) with Chowdhary-Johnson replacement.
//!
//! Each stored point keeps its state `x_i`, the regressor `ρ_i` and utility `r_i` recorded at
//! admission (used by recorded replay, eq. 35) and a *selection vector* `ψ_i` on which the
//! data-selection rules act (the normalised regressor `ρ_i / (1 + ρ_iᵀρ_i)`, whose Gram
//! `G = Σ ψψᵀ` is the matrix of Theorem 1 and eq. 56, or `φ(x_i)` for value iteration).
//!
//! - While not full: a point is admitted if it raises the rank of `{ψ_i}` (its component
//!   orthogonal to the stored ones exceeds `rank_tol` times its norm), or, once the rank is
//!   complete, unconditionally (more data averages the approximation error).
//! - When full: the new point replaces the stored point whose removal maximises the smallest
//!   eigenvalue of `G` (i.e. the smallest singular value of the stack matrix), and only if
//!   that raises it; so the smallest singular value never decreases.
//!
//! # The exact scan in `O(kL)` per offer
//! Every candidate `j` of the `k` stored points is scanned exactly. With the eigen-decomposition
//! `G = V Λ Vᵀ` kept (computed when first needed after a change), a candidate's matrix is
//! `G_j = V (Λ + aaᵀ - b_j b_jᵀ) Vᵀ` with `a = Vᵀψ` and `b_j = Vᵀψ_j` (the stored points'
//! coordinates are kept too): diagonal plus rank two. For a shift `μ` between `λ₁` and `λ₂`,
//! Sylvester's law of inertia, the matrix determinant lemma and Sherman-Morrison make
//! "`λ_min(G_j) > μ`", i.e. `G_j - μI ≻ 0`, a test of two scalars built from the sums
//! `Σ a_i² w_i`, `Σ b_i² w_i` and `Σ a_i b_i w_i` with `w_i = 1/(λ_i - μ)`; the terms of the
//! two eigenvalues nearest `μ` are added separately so that their poles cancel exactly
//! rather than in rounding (`raises_above`). The shared `w_i` make one shift cost `2L`
//! multiply-adds per candidate. The scan tests every candidate at `μ = λ₁ + δ` (most offers
//! end here, rejected), then bisects `μ` over the survivors until one is left or the interval
//! is below `δ`; the survivor is confirmed by decomposing its matrix before it is committed.
//!
//! Why this and not the alternatives: inverse iteration or Lanczos per candidate cost `O(L²)`
//! each, `O(kL²)` per offer; the secular equation of the rank-two update needs a root
//! finder per candidate; the inertia test needs neither and its answer is a yes or no that
//! bisection refines only for the few candidates that can improve.
//!
//! The resolution `δ = max(10⁻¹² λ₁, 64 ε λ_max)` is the accuracy of any backward-stable
//! eigenvalue computation on `G` (absolute, a small multiple of `ε ‖G‖`): a replacement that
//! raises `λ₁` by less cannot be told from rounding. A committed replacement costs one
//! `L x L` eigen-decomposition and the `k x L` coordinates (`O(kL²)`).

use alloc::vec;
use alloc::vec::Vec;
use core::cell::RefCell;

use super::linalg::{cholesky_in_place, symmetric_eigen, symmetric_eigenvalues};
use crate::math::{dot, Real};

/// Multiple of `ε λ_max` below which a rise of `λ_min` is not resolved (module docs).
pub const EIGEN_RESOLUTION: Real = 64.0;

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

/// Eigen-decomposition of the Gram matrix, recomputed when asked for after a change: the
/// eigenvalues alone for the diagnostics, with the vectors for a scan.
#[derive(Clone, Debug)]
struct Spectrum {
    /// `values` belong to the current Gram.
    fresh: bool,
    /// `vectors` too.
    vectors_fresh: bool,
    ok: bool,
    /// Ascending eigenvalues.
    values: Vec<Real>,
    /// Unit eigenvectors, one per row (`l x l`).
    vectors: Vec<Real>,
    offdiag: Vec<Real>,
    /// The condition certificate of [`HistoryStack::condition_at_most`] for the current
    /// Gram: `None` until tried, then the bound `c` it was tried for and whether
    /// `G - θ‖G‖_∞ I` factored. Read only while `fresh` is false (reset with it).
    certificate: Option<(Real, bool)>,
}

impl Spectrum {
    fn new(l: usize) -> Self {
        Self {
            fresh: false,
            vectors_fresh: false,
            ok: false,
            values: vec![0.0; l],
            vectors: vec![0.0; l * l],
            offdiag: vec![0.0; l],
            certificate: None,
        }
    }

    /// Decomposes `m` (row-major symmetric `l x l`).
    fn decompose(&mut self, m: &[Real], l: usize) {
        self.vectors.copy_from_slice(&m[..l * l]);
        self.ok =
            symmetric_eigen(&mut self.vectors, l, &mut self.values, &mut self.offdiag).is_ok();
        self.fresh = true;
        self.vectors_fresh = true;
    }

    /// The eigenvalues of `gram` (the vectors buffer is used as scratch).
    fn refresh_values(&mut self, gram: &[Real], l: usize) {
        if !self.fresh {
            self.vectors.copy_from_slice(&gram[..l * l]);
            self.ok =
                symmetric_eigenvalues(&mut self.vectors, l, &mut self.values, &mut self.offdiag)
                    .is_ok();
            self.fresh = true;
            self.vectors_fresh = false;
        }
    }

    /// Values and vectors of `gram`.
    fn refresh(&mut self, gram: &[Real], l: usize) {
        if !(self.fresh && self.vectors_fresh) {
            self.decompose(gram, l);
        }
    }

    /// `(λ_min, λ_max)`; zero when the decomposition failed (non-finite Gram).
    fn extremes(&self) -> (Real, Real) {
        match (self.ok, self.values.first(), self.values.last()) {
            (true, Some(lo), Some(hi)) => (*lo, *hi),
            _ => (0.0, 0.0),
        }
    }
}

/// Multiple of `L² ε` in the shift of [`HistoryStack::condition_at_most`]'s certificate: a
/// factor 2 over the rounding of the factorisation and of the eigenvalues it stands in for
/// (`L² ε` each), and 2 more for the square roots and the product of the comparison.
pub const CERTIFICATE_ROUNDING: Real = 8.0;

/// True when a Cholesky factorisation (in `scratch`, `l x l`) shows `σ_max <= c σ_min` for
/// the Gram `gram` ([`HistoryStack::condition_at_most`]); false when it cannot tell.
fn certify_condition(gram: &[Real], l: usize, c: Real, scratch: &mut [Real]) -> bool {
    let gram = &gram[..l * l];
    let b = gram
        .chunks_exact(l)
        .map(|row| row.iter().map(|v| v.abs()).sum::<Real>())
        .fold(0.0, Real::max);
    let lf = l as Real;
    let theta = 2.0 / (c * c) + CERTIFICATE_ROUNDING * lf * lf * Real::EPSILON;
    let shift = theta * b;
    if !(b > 0.0 && b.is_finite() && shift.is_finite() && theta < 1.0) {
        return false;
    }
    let a = &mut scratch[..l * l];
    a.copy_from_slice(gram);
    for i in 0..l {
        a[i * l + i] -= shift;
    }
    cholesky_in_place(a, l)
}

/// Fixed-capacity history stack; all buffers allocated at construction.
#[derive(Clone, Debug)]
pub struct HistoryStack {
    n: usize,
    l: usize,
    cap: usize,
    len: usize,
    rank_tol: Real,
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
    /// The decomposition of `gram`; behind a cell so that `&self` queries can compute it.
    spectrum: RefCell<Spectrum>,
    /// A replacement's decomposition, checked before it is committed.
    trial: Spectrum,
    /// `b_j = Vᵀψ_j` of every stored point (row `j`), valid while `coords_fresh`.
    coords: Vec<Real>,
    coords_fresh: bool,
    /// The offered point's `a = Vᵀψ`, the shift weights `w_i` and `a_i w_i`.
    a: Vec<Real>,
    w: Vec<Real>,
    aw: Vec<Real>,
    /// Candidate slots of a scan.
    candidates: Vec<usize>,
    work: Vec<Real>,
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
            fill: true,
            replace: true,
            x: vec![0.0; capacity * n],
            rho: vec![0.0; capacity * l],
            r: vec![0.0; capacity],
            psi: vec![0.0; capacity * l],
            basis: vec![0.0; l * l],
            rank: 0,
            gram: vec![0.0; l * l],
            spectrum: RefCell::new(Spectrum::new(l)),
            trial: Spectrum::new(l),
            coords: vec![0.0; capacity * l],
            coords_fresh: false,
            a: vec![0.0; l],
            w: vec![0.0; l],
            aw: vec![0.0; l],
            candidates: vec![0; capacity],
            work: vec![0.0; l * l],
            resid: vec![0.0; l],
        }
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
    /// Smallest singular value of the stack matrix `[ψ_1 … ψ_k]` (decomposes the Gram if it
    /// changed since the last query; `O(L³)` then, a read otherwise).
    pub fn sigma_min(&self) -> Real {
        libm::sqrt(self.eigen_extremes().0.max(0.0))
    }
    /// Largest singular value of the stack matrix (as [`sigma_min`](Self::sigma_min)).
    pub fn sigma_max(&self) -> Real {
        libm::sqrt(self.eigen_extremes().1.max(0.0))
    }
    /// `σ_max <= c σ_min` for the stack matrix, i.e. the comparison
    /// `sigma_max() <= c * sigma_min()`, answered without the eigenvalues when a Cholesky
    /// factorisation proves it (`O(L³/3)` instead of the `O(4L³/3)` tridiagonal reduction
    /// and its QL iterations).
    ///
    /// The certificate: with `b = ‖G‖_∞ >= λ_max` and `θ = 2/c² + 8 L² ε`
    /// ([`CERTIFICATE_ROUNDING`] is the 8), a Cholesky factorisation of `G - θ b I` that
    /// succeeds shows `λ_min(G) >= θ b - L² ε b` (the factorisation's backward error is at
    /// most about `L² ε ‖G‖`). The eigenvalues the comparison would otherwise read are exact
    /// for a matrix within `L² ε ‖G‖` of `G` (a bound well above that of the Householder
    /// tridiagonalisation and QL), so they would satisfy
    /// `λ̂_max <= b (1 + L² ε) <= c² (θ b - 2 L² ε b) <= c² λ̂_min`: the comparison is true
    /// and the certificate returns the answer it would give. When the factorisation fails
    /// (the condition is within `θ`'s margin of `c`, or above it) the eigenvalues decide.
    /// The certificate is kept until the Gram changes.
    pub fn condition_at_most(&self, c: Real) -> bool {
        let l = self.l;
        let mut sp = self.spectrum.borrow_mut();
        if !sp.fresh && l > 0 {
            let certified = match sp.certificate {
                Some((tried, ok)) if tried.to_bits() == c.to_bits() => ok,
                _ => {
                    let ok = certify_condition(&self.gram, l, c, &mut sp.vectors);
                    sp.certificate = Some((c, ok));
                    ok
                }
            };
            if certified {
                return true;
            }
        }
        sp.refresh_values(&self.gram, l);
        let (lo, hi) = sp.extremes();
        libm::sqrt(hi.max(0.0)) <= c * libm::sqrt(lo.max(0.0))
    }
    /// Smallest and largest eigenvalue of `Σ ψψᵀ`.
    pub fn eigen_extremes(&self) -> (Real, Real) {
        let mut sp = self.spectrum.borrow_mut();
        sp.refresh_values(&self.gram, self.l);
        sp.extremes()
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
        self.gram_changed();
    }

    /// Marks the decomposition and the coordinates as stale.
    fn gram_changed(&mut self) {
        let sp = self.spectrum.get_mut();
        sp.fresh = false;
        sp.certificate = None;
        self.coords_fresh = false;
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
                self.gram_changed();
                return Admission::Added(slot);
            }
            return Admission::Rejected;
        }
        if !self.replace {
            return Admission::Rejected;
        }
        match self.best_replacement(psi) {
            Some(j) => {
                self.commit_replacement(j, x, rho, r, psi);
                Admission::Replaced(j)
            }
            None => Admission::Rejected,
        }
    }

    /// The Chowdhary-Johnson scan (module docs): the slot whose replacement by `psi` raises
    /// `λ_min(G)` the most, by more than the resolution, confirmed by a decomposition of the
    /// replaced Gram (left in `self.trial` and `self.work`).
    fn best_replacement(&mut self, psi: &[Real]) -> Option<usize> {
        let l = self.l;
        if l == 0 || self.len == 0 {
            return None;
        }
        self.spectrum.get_mut().refresh(&self.gram, l);
        self.refresh_coords();
        let sp = self.spectrum.get_mut();
        if !sp.ok {
            return None;
        }
        let lam = &sp.values;
        for (ai, v) in self.a.iter_mut().zip(sp.vectors.chunks_exact(l)) {
            *ai = dot(v, psi);
        }
        let (lo, hi_all) = (lam[0], lam[l - 1]);
        let delta = (1e-12 * lo.abs()).max(EIGEN_RESOLUTION * Real::EPSILON * hi_all);
        // No candidate's λ_min exceeds λ₂ (interlacing) nor the Rayleigh quotient
        // v₁ᵀG_jv₁ ≤ λ₁ + a₁².
        let mut hi = lo + self.a[0] * self.a[0];
        if l >= 2 {
            hi = hi.min(lam[1]);
        }
        let mut mu = lo + delta;
        if mu >= hi || mu.is_nan() {
            return None;
        }
        let mut count = 0;
        for j in 0..self.len {
            self.candidates[count] = j;
            count += 1;
        }
        count = self.survivors(mu, count);
        if count == 0 {
            return None;
        }
        let mut low = mu;
        while count > 1 && hi - low > delta {
            mu = 0.5 * (low + hi);
            let kept = self.survivors(mu, count);
            if kept > 0 {
                count = kept;
                low = mu;
            } else {
                hi = mu;
            }
        }
        let j = self.candidates[0];
        // Confirm on the replaced Gram itself.
        let pj = &self.psi[j * l..(j + 1) * l];
        for a in 0..l {
            for b in 0..l {
                self.work[a * l + b] = self.gram[a * l + b] - pj[a] * pj[b] + psi[a] * psi[b];
            }
        }
        self.trial.decompose(&self.work, l);
        (self.trial.ok && self.trial.extremes().0 > lo).then_some(j)
    }

    /// Keeps, in order, the first `count` candidates `j` with `λ_min(G_j) > mu`
    /// (`λ₁ < mu < λ₂`); returns how many.
    fn survivors(&mut self, mu: Real, count: usize) -> usize {
        let l = self.l;
        let lam = &self.spectrum.get_mut().values;
        let mut alpha_rest = 0.0;
        for i in 2..l {
            let w = 1.0 / (lam[i] - mu);
            self.w[i] = w;
            self.aw[i] = self.a[i] * w;
            alpha_rest += self.a[i] * self.aw[i];
        }
        let poles = NearestPoles {
            tau: mu - lam[0],
            w1: if l >= 2 { 1.0 / (lam[1] - mu) } else { 0.0 },
            a0: self.a[0],
            a1: if l >= 2 { self.a[1] } else { 0.0 },
            alpha_rest,
        };
        let mut kept = 0;
        for c in 0..count {
            let j = self.candidates[c];
            let b = &self.coords[j * l..(j + 1) * l];
            let (beta_rest, gamma_rest) = if l > 2 {
                weighted_sums(&b[2..], &self.w[2..l], &self.aw[2..l])
            } else {
                (0.0, 0.0)
            };
            let b1 = if l >= 2 { b[1] } else { 0.0 };
            if raises_above(&poles, b[0], b1, beta_rest, gamma_rest) {
                self.candidates[kept] = j;
                kept += 1;
            }
        }
        kept
    }

    /// `b_j = Vᵀψ_j` for every stored point, if the decomposition changed.
    fn refresh_coords(&mut self) {
        if self.coords_fresh {
            return;
        }
        let l = self.l;
        let vectors = &self.spectrum.get_mut().vectors;
        for (b, p) in self
            .coords
            .chunks_exact_mut(l)
            .zip(self.psi.chunks_exact(l))
            .take(self.len)
        {
            for (bi, v) in b.iter_mut().zip(vectors.chunks_exact(l)) {
                *bi = dot(v, p);
            }
        }
        self.coords_fresh = true;
    }

    /// Stores the point in slot `j`; the replaced Gram and its decomposition are in
    /// `self.work` and `self.trial` ([`best_replacement`](Self::best_replacement)).
    fn commit_replacement(&mut self, j: usize, x: &[Real], rho: &[Real], r: Real, psi: &[Real]) {
        core::mem::swap(&mut self.gram, &mut self.work);
        core::mem::swap(self.spectrum.get_mut(), &mut self.trial);
        // The trial's decomposition is fresh; a certificate it carries belongs to an older Gram.
        self.spectrum.get_mut().certificate = None;
        self.coords_fresh = false;
        self.store(j, x, rho, r, psi);
        self.refresh_coords();
        // A complete rank stays complete (λ_min rose); any orthonormal basis then spans
        // everything, so only an incomplete one is rebuilt.
        if self.rank < self.l {
            self.rebuild_basis();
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
        self.gram_changed();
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
}

/// The two eigenvalues of `G` nearest a shift `μ` (`λ₁ < μ < λ₂`) and the offered point's
/// sums over the others, for [`raises_above`].
struct NearestPoles {
    /// `μ - λ₁ > 0`.
    tau: Real,
    /// `1 / (λ₂ - μ) > 0` (0 when `L = 1`).
    w1: Real,
    /// `a₁`, `a₂` of `a = Vᵀψ`.
    a0: Real,
    a1: Real,
    /// `Σ_{i>2} a_i² w_i`.
    alpha_rest: Real,
}

/// `(Σ b_i² w_i, Σ b_i a_i w_i)`.
fn weighted_sums(b: &[Real], w: &[Real], aw: &[Real]) -> (Real, Real) {
    let (mut beta, mut gamma) = (0.0, 0.0);
    for ((bi, wi), awi) in b.iter().zip(w).zip(aw) {
        beta += bi * bi * wi;
        gamma += bi * awi;
    }
    (beta, gamma)
}

/// Whether `Λ + aaᵀ - bbᵀ - μI` is positive definite, for `λ₁ < μ < λ₂`.
///
/// With `D = Λ - μI` (one negative entry, `d₁ = -τ`), `C = D + aaᵀ` is positive definite iff
/// `1 + aᵀD⁻¹a < 0` (it has at most one negative eigenvalue and `det C = det D (1 + aᵀD⁻¹a)`),
/// and then `C - bbᵀ` is iff `bᵀC⁻¹b < 1`, which by Sherman-Morrison is
/// `f = (1 + α)(1 - β) + γ² < 0` with `α, β, γ = aᵀD⁻¹a, bᵀD⁻¹b, aᵀD⁻¹b`. Written as
/// `f = 1 + α - β - (αβ - γ²)`, each pole's `1/d_i²` terms of `αβ - γ²` cancel exactly when
/// its terms are added last; this is done for `λ₂`, then for `λ₁`, whose condition is then
/// multiplied by `d₁ < 0`.
fn raises_above(p: &NearestPoles, b0: Real, b1: Real, beta_rest: Real, gamma_rest: Real) -> bool {
    let (mut al, mut be, mut ga) = (p.alpha_rest, beta_rest, gamma_rest);
    let mut de = al * be - ga * ga;
    let (a1, w1) = (p.a1, p.w1);
    de += w1 * (a1 * a1 * be + b1 * b1 * al - 2.0 * a1 * b1 * ga);
    al += a1 * a1 * w1;
    be += b1 * b1 * w1;
    ga += a1 * b1 * w1;
    let (a0, tau) = (p.a0, p.tau);
    let positive_c = a0 * a0 > tau * (1.0 + al);
    let cross = a0 * a0 * be + b0 * b0 * al - 2.0 * a0 * b0 * ga;
    positive_c && a0 * a0 - b0 * b0 - cross - tau * (1.0 + al - be - de) > 0.0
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

    /// A stack of the scaled unit vectors `s_i e_i`: its Gram is `diag(s_i²)`, so
    /// `σ_max / σ_min = max s / min s` exactly.
    fn diagonal_stack(scales: &[Real]) -> HistoryStack {
        let l = scales.len();
        let mut st = HistoryStack::new(1, l, l, 1e-9);
        for (i, si) in scales.iter().enumerate() {
            let mut psi = vec![0.0; l];
            psi[i] = *si;
            assert_eq!(st.offer(&[0.0], &psi, 0.0, &psi), Admission::Added(i));
        }
        st
    }

    /// The certificate against the known condition of diagonal Grams (78 terms, the
    /// quadrotor's critic): it answers alone far inside the bound, defers to the eigenvalues
    /// within its margin (`θ ≈ 1.1e-11` of `‖G‖` against `λ_min / λ_max = 1e-14` here), and
    /// every answer is the comparison of the exact singular values.
    #[test]
    fn condition_certificate_agrees_with_the_known_condition() {
        let c = 6.7e7;
        for (ratio, certified, within) in [
            (1.0, true, true),
            (1e4, true, true),
            (1e5, true, true),
            (1e7, false, true),
            (1e8, false, false),
        ] {
            let scales: Vec<Real> = (0..78)
                .map(|i| libm::pow(ratio, i as Real / 77.0) * 0.01)
                .collect();
            let st = diagonal_stack(&scales);
            let mut scratch = vec![0.0; 78 * 78];
            assert_eq!(
                certify_condition(st.gram(), 78, c, &mut scratch),
                certified,
                "certificate at condition {ratio:e}"
            );
            assert_eq!(st.condition_at_most(c), within, "condition {ratio:e}");
            // The answer is kept until the Gram changes (for the same bound only), and the
            // eigenvalues asked for afterwards are those of the Gram.
            assert_eq!(st.condition_at_most(c), within);
            assert!(
                !st.condition_at_most(0.5 * ratio),
                "condition {ratio:e} against half"
            );
            assert_eq!(st.condition_at_most(c), within);
            let (lo, hi) = st.eigen_extremes();
            assert!((lo - scales[0] * scales[0]).abs() <= 1e-12 * hi);
        }
    }

    proptest::proptest! {
        /// Whenever the certificate answers, the eigenvalue comparison gives the same answer,
        /// on random Grams whose condition spans the certificate's margin (regressors of
        /// random directions with magnitudes over up to 12 decades).
        #[test]
        fn certified_conditions_are_confirmed_by_the_eigenvalues(
            l in 2usize..12,
            decades in 0.0f64..12.0,
            dirs in proptest::collection::vec(-1.0f64..1.0, 40 * 12),
            c in proptest::prop_oneof![proptest::strategy::Just(6.7e7), 1.0f64..1e6],
        ) {
            let mut st = HistoryStack::new(1, l, 40, 1e-12);
            for (j, d) in dirs.chunks_exact(12).enumerate() {
                let scale = libm::pow(10.0, -decades * (j % l) as Real / l as Real);
                let psi: Vec<Real> = d[..l].iter().map(|v| v * scale).collect();
                st.offer(&[0.0], &psi, 0.0, &psi);
            }
            let mut scratch = vec![0.0; l * l];
            if certify_condition(st.gram(), l, c, &mut scratch) {
                proptest::prop_assert!(st.sigma_max() <= c * st.sigma_min());
            }
        }
    }
}
