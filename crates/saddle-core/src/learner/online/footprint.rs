//! The heap a learner will take, known before any of it is allocated.
//!
//! A problem with a few hundred states and the quadratic basis has `L = n(n+1)/2` weights in
//! the tens of thousands and a default stack of `3L` points: the stack's regressor rows alone
//! are then gigabytes, and the `L x L` Gram matrices and decompositions as many again. Sizing
//! them is what aborts such a run, so a caller that wants to refuse it (with the field at
//! fault and the figure) asks here first.
//!
//! The count follows the buffers [`OnlineLearner::new`](super::OnlineLearner::new) and the
//! driver size, term by term. It is an upper bound: small per-point scratch is counted
//! generously, and the point cache at its largest. A test in `tests/learner_footprint.rs`
//! measures the peak heap of real runs and holds the bound within 1.5x of it.

use super::super::actor::actor_sizes;
use super::super::config::ActorKind;
use super::super::config::{CriticLaw, LearnerConfig, Replay};
use super::super::point_cache::MAX_CACHE_REALS;
use super::super::problem::Problem;

/// Bytes of one real.
const REAL: usize = core::mem::size_of::<crate::math::Real>();

/// Where a learner's heap goes, in bytes: the parts that grow with the stack and with `L²`
/// are the ones a large problem runs out of memory on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Footprint {
    /// History-stack storage that grows with the number of points times `L` (regressors,
    /// their coordinates, the least-squares rows, the stack model's rows).
    pub stack: usize,
    /// Buffers of `L x L` reals (Gram matrices, eigen-decompositions, factorisations).
    pub gram: usize,
    /// The cache of `f, g, k, Q` (autonomous systems) or `Q` alone at the stored states
    /// (at most 32 MiB).
    pub cache: usize,
    /// Everything else: per-point scratch, exploration terms, the integrator's stages.
    pub other: usize,
}

impl Footprint {
    /// Total bytes.
    pub fn total(&self) -> usize {
        self.stack
            .saturating_add(self.gram)
            .saturating_add(self.cache)
            .saturating_add(self.other)
    }
}

/// Stack capacity the learner uses: `stack.capacity`, else `max(60, 3L)`.
pub(crate) fn stack_capacity(cfg: &LearnerConfig, l: usize) -> usize {
    cfg.stack
        .capacity
        .unwrap_or_else(|| l.saturating_mul(3).max(60))
}

/// `a * b` in reals, as bytes, saturating (a footprint beyond `usize` is refused anyway).
fn reals(a: usize, b: usize) -> usize {
    a.saturating_mul(b).saturating_mul(REAL)
}

/// What the footprint of a learner depends on: its problem's sizes and two properties.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sizes {
    /// States `n`.
    pub n: usize,
    /// Operator inputs `m`.
    pub m: usize,
    /// Adversary inputs `p`.
    pub p: usize,
    /// Critic weights `L`.
    pub l: usize,
    /// The basis's Jacobian scratch, as long as a stored point's
    /// ([`Basis::kept_scratch_len`](crate::basis::Basis::kept_scratch_len)).
    pub basis_scratch: usize,
    /// The basis keeps its pass in that scratch
    /// ([`Basis::scratch_keeps_pass`](crate::basis::Basis::scratch_keeps_pass)): the point
    /// cache keeps one scratch per slot.
    pub basis_keeps_pass: bool,
    /// The system is autonomous (the point cache keeps its maps, the stack model applies).
    pub autonomous: bool,
    /// The input cost is quadratic (the stack model's closed-form sums apply).
    pub quadratic_cost: bool,
    /// The basis spans exactly the quadratic forms ([`is_quadratic_form`]): the value-sign
    /// guard tests its targets by Cholesky, so the point cache keeps no features.
    pub quadratic_basis: bool,
}

/// Whether `basis` reports its value as a quadratic form
/// ([`Basis::quadratic_form`](crate::basis::Basis::quadratic_form)) for weights that are
/// all one (every weight nonzero, so a basis with extra features says no).
pub fn is_quadratic_form(basis: &dyn crate::basis::Basis) -> bool {
    let (n, l) = (basis.dim(), basis.len());
    basis.quadratic_form(&alloc::vec![1.0; l], &mut alloc::vec![0.0; n * n])
}

/// Whether a learner with `cfg` keeps `φ(x_i)` per stack slot: the least-squares critic's
/// value-sign guard evaluates the value at every stored point for a basis that is not a
/// quadratic form ([`crate::learner::point_cache`]).
pub(crate) fn caches_features(cfg: &LearnerConfig, quadratic_basis: bool) -> bool {
    matches!(cfg.critic, CriticLaw::LeastSquares { .. })
        && cfg.reject_negative_targets
        && !quadratic_basis
}

/// Reals of basis scratch the point cache keeps per stack slot: the basis's whole scratch
/// when it keeps its pass there ([`Basis::scratch_keeps_pass`](crate::basis::Basis::scratch_keeps_pass)),
/// none otherwise ([`crate::learner::point_cache`]).
pub(crate) fn kept_basis_scratch(keeps_pass: bool, scratch_len: usize) -> usize {
    if keeps_pass {
        scratch_len
    } else {
        0
    }
}

impl Sizes {
    /// The sizes of `pb`.
    pub fn of(pb: &Problem<'_>) -> Self {
        Self {
            n: pb.system.n(),
            m: pb.system.m(),
            p: pb.system.p(),
            l: pb.basis.len(),
            basis_scratch: pb.basis.kept_scratch_len(),
            basis_keeps_pass: pb.basis.scratch_keeps_pass(),
            autonomous: pb.system.autonomous(),
            quadratic_cost: pb.input_cost.quadratic_inverse().is_some(),
            quadratic_basis: is_quadratic_form(pb.basis),
        }
    }
}

/// Heap bytes a learner of `sizes` with `cfg` allocates, driver and integrator included, as
/// an upper bound (see the module docs). Allocates nothing itself, so a caller can ask it of
/// a problem far too large to build.
pub fn footprint(sizes: Sizes, cfg: &LearnerConfig) -> Footprint {
    let Sizes {
        n,
        m,
        p,
        l,
        basis_scratch,
        basis_keeps_pass,
        autonomous,
        quadratic_cost,
        quadratic_basis,
    } = sizes;
    let cap = stack_capacity(cfg, l);
    let (nu, nd) = actor_sizes(cfg.actor, n, m, p, l);
    let y = n + l + nu + nd;

    // History stack: x, rho, psi, coords and r, candidates; least-squares rows (cap + 1).
    let mut stack = reals(cap, n)
        .saturating_add(reals(cap, 3 * l))
        .saturating_add(reals(cap, 2))
        .saturating_add(reals(cap + 1, l + 1));
    // Stack: basis, gram, two spectra, work. Workspace: the n x n quadratic form.
    let mut gram = reals(l, 5 * l).saturating_add(reals(n, n));
    match cfg.critic {
        CriticLaw::Gradient => {
            // StackSums' packed upper triangle, padded to blocks of four.
            let lp = l.div_ceil(4) * 4;
            gram = gram.saturating_add(reals(lp, lp / 2 + 8));
        }
        CriticLaw::LeastSquares { .. } => {
            // Its Gram and factor, and the target's per-row buffer.
            gram = gram.saturating_add(reals(l, 2 * l));
            stack = stack.saturating_add(reals(cap + 1, 1));
        }
        CriticLaw::ValueIteration => {
            gram = gram.saturating_add(reals(l, l));
            if cfg.replay == Replay::Reevaluated && cfg.actor == ActorKind::Greedy && autonomous {
                stack = stack
                    .saturating_add(reals(cap, n + 1))
                    .saturating_add(reals(cap, l * (1 + m + p)));
                let pairs = l * (l + 1) / 2;
                if quadratic_cost && pairs + l <= cap * (2 + m + p) {
                    gram = gram
                        .saturating_add(reals(l, 2 * l))
                        .saturating_add(reals(l, pairs + 1));
                }
            }
        }
    }
    let cache = if cfg.replay == Replay::Reevaluated {
        // `x, f, g, k, Q` per slot for an autonomous system, `x, Q` otherwise; `x, φ` more
        // when the features are kept, and the basis's scratch when it keeps its pass there.
        let maps = if autonomous { n * (1 + m + p) } else { 0 };
        let features = if caches_features(cfg, quadratic_basis) {
            n + l
        } else {
            0
        };
        let kept = kept_basis_scratch(basis_keeps_pass, basis_scratch);
        let stride = n + maps + 1;
        if cap.saturating_mul(stride + features + kept) <= MAX_CACHE_REALS {
            // A validity flag per slot and table, counted as a real each, and each kept
            // scratch's vector header as three.
            let headers = if kept > 0 { 3 } else { 0 };
            reals(cap, stride + 1 + features + 1 + kept + headers)
        } else {
            0
        }
    } else {
        0
    };
    // Two point scratches (f, g, k, the basis's Jacobian scratch, ρ, φ), the exploration
    // terms, the RK4 or Dopri5 stages and the settle history's checkpoints of the weights,
    // counted at twelve copies of the augmented state, and 64 KiB for the rest.
    let scratch = n * (4 + m + p) + 2 * l + m + p + basis_scratch;
    let checkpoints = 2 + (cfg.criteria.window / cfg.stack.period).min(1e6) as usize;
    let other = reals(2, scratch)
        .saturating_add(reals(2 * m, cfg.exploration.terms))
        .saturating_add(reals(12, y))
        .saturating_add(reals(checkpoints, l + 4))
        .saturating_add(64 << 10);
    Footprint {
        stack,
        gram,
        cache,
        other,
    }
}
