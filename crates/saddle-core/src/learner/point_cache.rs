//! The state-only part of re-evaluated replay, kept per stack slot.
//!
//! Re-evaluated replay recomputes every stored point's Bellman data under the current
//! policies (eq. 31 at `x_i`) at every least-squares update, and at every integrator stage
//! for the value-iteration and gradient laws. Of that work, `f(x_i)`, `g(x_i)`, `k(x_i)`
//! (eq. 13) and `Q(x_i)` (eq. 14) depend on the stored state alone; only the inputs, `ẋ`,
//! `ρ` and `R_s` move with the weights. Those are computed once per stored point and copied
//! afterwards.
//!
//! The features `φ(x_i)` are a function of the stored state too (the basis is fixed), and
//! the least-squares critic's value-sign guard evaluates `V̂ = φᵀW` at every stored point
//! for every target; for a basis that is not a quadratic form (the guard's other test) they
//! are kept per slot as well ([`PointCache::phi`]), which for the network basis spares a
//! forward pass through its tanh units per point and target.
//!
//! A basis may keep its last forward pass in the caller's scratch (the network basis keeps
//! its tanh units' activations there, tagged with the state), so that the regressor at a
//! point reuses what its greedy pair just computed. With one scratch for the whole stack that
//! reuse lasts one point; the cache can instead keep one basis scratch per slot
//! ([`PointCache::swap_scratch`]), so a stored point's activations are computed once per
//! stored state rather than once per target. Each kept scratch is marked as its slot's own
//! ([`Basis::mark_kept`]), so the basis keeps there its linearisation at the stored state
//! as well (the network basis its features' Jacobian): the products at a stored point,
//! two per point and target, then cost `O(L n)`.
//!
//! The maps `f, g, k` are cached only for systems that declare themselves
//! [`autonomous`](crate::system::DynSystem::autonomous), whose `eval` is a function of `x`
//! alone; the quadrotor's tracking error moves with its reference, so its maps are evaluated
//! afresh and only `Q(x_i)` is kept. The state cost
//! [`StateCost::q`](super::problem::StateCost::q) is a function of `x` for every system. So
//! a cached entry is valid exactly while its slot holds the same state; each entry keeps that
//! state and is recomputed when the slot's state differs in any bit.

use alloc::vec;
use alloc::vec::Vec;

use super::critic::eval_point;
use super::problem::{PointScratch, Problem};
use crate::basis::Basis;
use crate::math::{same_bits, Real};

/// Reals the cache may hold (32 MiB): beyond it (a very large state with a large stack)
/// the points are evaluated afresh each time, as without a cache.
pub const MAX_CACHE_REALS: usize = 1 << 22;

/// Per-slot `x_i, f(x_i), g(x_i), k(x_i), Q(x_i)`, or `x_i, Q(x_i)` when the maps are not
/// functions of the state alone.
#[derive(Clone, Debug)]
pub(crate) struct PointCache {
    n: usize,
    m: usize,
    p: usize,
    /// `f, g, k` are kept (an autonomous system).
    maps: bool,
    fgk: usize,
    stride: usize,
    data: Vec<Real>,
    valid: Vec<bool>,
    /// Features per slot (0: not kept), each entry `x_i, φ(x_i)`.
    phi_len: usize,
    phi_data: Vec<Real>,
    phi_valid: Vec<bool>,
    /// The basis's scratch per slot (empty: not kept), swapped in around a slot's
    /// re-evaluation.
    scratch: Vec<Vec<Real>>,
}

impl PointCache {
    /// A cache for `slots` points of the `n`-state system with `m` operator and `p`
    /// adversary inputs, keeping `f, g, k` if `maps` (else `Q` alone), `phi_len` features
    /// per point (0: none) and a basis scratch of `scratch_len` reals per point (0: none);
    /// empty (always recomputing) if that exceeds [`MAX_CACHE_REALS`].
    pub fn new(
        slots: usize,
        n: usize,
        m: usize,
        p: usize,
        maps: bool,
        phi_len: usize,
        scratch_len: usize,
    ) -> Self {
        let fgk = if maps { n * (1 + m + p) } else { 0 };
        let stride = n + fgk + 1;
        let phi_stride = if phi_len > 0 { n + phi_len } else { 0 };
        let per_slot = stride + phi_stride + scratch_len;
        let slots = if slots.saturating_mul(per_slot) <= MAX_CACHE_REALS {
            slots
        } else {
            0
        };
        let phi_slots = if phi_len > 0 { slots } else { 0 };
        let scratch_slots = if scratch_len > 0 { slots } else { 0 };
        Self {
            n,
            m,
            p,
            maps,
            fgk,
            stride,
            data: vec![0.0; slots * stride],
            valid: vec![false; slots],
            phi_len,
            phi_data: vec![0.0; phi_slots * phi_stride],
            phi_valid: vec![false; phi_slots],
            scratch: vec![vec![0.0; scratch_len]; scratch_slots],
        }
    }

    /// Marks every kept basis scratch as its slot's own ([`Basis::mark_kept`]), so that the
    /// basis keeps there, besides its pass, its linearisation at the slot's state. The
    /// scratches must be `basis.kept_scratch_len()` long.
    pub fn mark_scratches(&mut self, basis: &dyn Basis) {
        for kept in &mut self.scratch {
            basis.mark_kept(kept);
        }
    }

    /// Swaps `scratch` with the basis scratch kept for slot `slot` (of the same length), or
    /// does nothing when none is kept for it; a second call with the same arguments swaps
    /// back. Around a stored point's re-evaluation, it gives the basis that slot's own
    /// scratch, where its last pass at the slot's state may still be. Moves two pointers;
    /// allocates nothing.
    pub fn swap_scratch(&mut self, slot: usize, scratch: &mut Vec<Real>) {
        if let Some(kept) = self.scratch.get_mut(slot) {
            debug_assert_eq!(kept.len(), scratch.len());
            core::mem::swap(kept, scratch);
        }
    }

    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.valid.fill(false);
        self.phi_valid.fill(false);
    }

    /// Writes `φ(x)` (the state of slot `slot`) into `out`, from the cache when the slot's
    /// entry was made at the same state (every bit), else evaluated by `basis` and kept.
    /// Without kept features it is `basis.eval`.
    pub fn phi(&mut self, basis: &dyn Basis, slot: usize, x: &[Real], out: &mut [Real]) {
        let (n, l) = (self.n, self.phi_len);
        let x = &x[..n];
        if slot >= self.phi_valid.len() {
            basis.eval(x, out);
            return;
        }
        let entry = &mut self.phi_data[slot * (n + l)..(slot + 1) * (n + l)];
        let (xs, phi) = entry.split_at_mut(n);
        let same = self.phi_valid[slot] && same_bits(xs, x);
        if !same {
            basis.eval(x, phi);
            xs.copy_from_slice(x);
            self.phi_valid[slot] = true;
        }
        out[..l].copy_from_slice(phi);
    }

    /// Writes `f, g, k` at `x` (the state of slot `slot`) into `sc` and returns `Q(x)`,
    /// from the cache when the slot's entry was made at the same state.
    pub fn eval(
        &mut self,
        pb: &Problem<'_>,
        slot: usize,
        x: &[Real],
        sc: &mut PointScratch,
    ) -> Real {
        let (n, m, p) = (self.n, self.m, self.p);
        let x = &x[..n];
        if slot >= self.valid.len() {
            eval_point(pb, x, sc);
            return pb.state_cost.q(x);
        }
        let entry = &mut self.data[slot * self.stride..(slot + 1) * self.stride];
        let (xs, rest) = entry.split_at_mut(n);
        let (fgk, q) = rest.split_at_mut(self.fgk);
        let same = self.valid[slot] && same_bits(xs, x);
        if !self.maps {
            eval_point(pb, x, sc);
            if !same {
                xs.copy_from_slice(x);
                q[0] = pb.state_cost.q(x);
                self.valid[slot] = true;
            }
            return q[0];
        }
        let (f, gk) = fgk.split_at_mut(n);
        let (g, k) = gk.split_at_mut(n * m);
        if !same {
            eval_point(pb, x, sc);
            xs.copy_from_slice(x);
            f.copy_from_slice(&sc.f[..n]);
            g.copy_from_slice(&sc.g[..n * m]);
            k.copy_from_slice(&sc.k[..n * p]);
            q[0] = pb.state_cost.q(x);
            self.valid[slot] = true;
        } else {
            sc.f[..n].copy_from_slice(f);
            sc.g[..n * m].copy_from_slice(g);
            sc.k[..n * p].copy_from_slice(k);
        }
        q[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::{NetworkDims, QuadraticNetworkBasis};
    use core::cell::Cell;

    /// A basis that counts its evaluations.
    struct Counting<'a>(&'a QuadraticNetworkBasis, Cell<usize>);

    impl Basis for Counting<'_> {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn len(&self) -> usize {
            self.0.len()
        }
        fn eval(&self, x: &[Real], phi: &mut [Real]) {
            self.1.set(self.1.get() + 1);
            self.0.eval(x, phi)
        }
        fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
            self.0.jacobian(x, jac)
        }
        fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
            self.0.write_name(i, out)
        }
    }

    /// The kept features are the basis's, bit for bit; a slot is evaluated once per state,
    /// again when its state changes in any bit, and again after `clear`; a slot beyond the
    /// cache, or a cache that keeps no features, evaluates every time.
    #[test]
    fn kept_features_are_the_basis_features_once_per_state() {
        let dims = NetworkDims { n: 3, h1: 6, h2: 4 };
        let net = QuadraticNetworkBasis::random(dims, &[1.0, 2.0, 0.5], 3).unwrap();
        let b = Counting(&net, Cell::new(0));
        let l = b.len();
        let mut cache = PointCache::new(2, 3, 1, 1, false, l, 0);
        let (x1, mut x2): ([Real; 3], [Real; 3]) = ([0.3, -0.2, 0.7], [0.3, -0.2, 0.7]);
        x2[2] = f64::from_bits(x2[2].to_bits() + 1);
        let mut want = vec![0.0; l];
        let mut got = vec![0.0; l];
        let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (x, evals) in [(x1, 1), (x1, 1), (x2, 2), (x2, 2)] {
            cache.phi(&b, 0, &x, &mut got);
            net.eval(&x, &mut want);
            assert_eq!(bits(&got), bits(&want));
            assert_eq!(b.1.get(), evals, "evaluations after {x:?}");
        }
        cache.clear();
        cache.phi(&b, 0, &x2, &mut got);
        assert_eq!(b.1.get(), 3, "cleared");
        cache.phi(&b, 5, &x2, &mut got);
        cache.phi(&b, 5, &x2, &mut got);
        assert_eq!(b.1.get(), 5, "beyond the slots");
        let mut none = PointCache::new(2, 3, 1, 1, false, 0, 0);
        none.phi(&b, 0, &x1, &mut got);
        none.phi(&b, 0, &x1, &mut got);
        assert_eq!(b.1.get(), 7, "no kept features");
    }
}
