//! Every scratch buffer of the online learner, sized once and lent by `&mut` to the step
//! that needs it.
//!
//! The learner's state (stack, weights' targets, factorisations, counters) and its scratch
//! are kept apart, as faer's `*_scratch()` convention keeps them: the scratch holds no
//! value between two calls, so any step may borrow all of it while it reads the state,
//! and nothing is ever allocated after [`Workspace::new`].

use alloc::vec;
use alloc::vec::Vec;

use super::super::problem::{Layout, PointScratch};
use crate::math::Real;

/// Scratch of one [`OnlineLearner`](super::OnlineLearner): nothing here outlives a call.
pub(crate) struct Workspace {
    /// `f, g, k`, `ẋ`, `ρ` at the current point (under the applied inputs).
    pub sc: PointScratch,
    /// The same at a stored or re-evaluated point (under the policies).
    pub sp: PointScratch,
    /// Applied operator input `u` (policy, probe, robustifying term; eq. 13).
    pub ua: Vec<Real>,
    /// Applied adversary input `d`.
    pub da: Vec<Real>,
    /// Policy operator input at a re-evaluated point; the paper actors' target `u*`.
    pub ui: Vec<Real>,
    /// Policy adversary input at a re-evaluated point; the paper actors' target `d*`.
    pub di: Vec<Real>,
    /// Weighted regressors `√w_i ρ_iᵀ` of the least-squares target, row-major
    /// `(capacity + 1) x L`.
    pub rows: Vec<Real>,
    /// Their right-hand sides `-√w_i r_i`.
    pub rhs: Vec<Real>,
    /// The value-iteration flow's `Σ ψ_i e_i` (eq. 31 over the stack), solved in place.
    pub vi_rhs: Vec<Real>,
    /// `n x n` quadratic form `P` of a least-squares target, for the value-sign guard.
    pub pform: Vec<Real>,
}

impl Workspace {
    /// Buffers for `lay` with a stack of `capacity` points and a basis needing
    /// `basis_scratch` floats of Jacobian scratch.
    pub fn new(lay: &Layout, capacity: usize, basis_scratch: usize) -> Self {
        let (n, m, p, l) = (lay.n, lay.m, lay.p, lay.l);
        Self {
            sc: PointScratch::new(n, m, p, l, basis_scratch),
            sp: PointScratch::new(n, m, p, l, basis_scratch),
            ua: vec![0.0; m],
            da: vec![0.0; p],
            ui: vec![0.0; m],
            di: vec![0.0; p],
            rows: vec![0.0; (capacity + 1) * l],
            rhs: vec![0.0; capacity + 1],
            vi_rhs: vec![0.0; l],
            pform: vec![0.0; n * n],
        }
    }
}
