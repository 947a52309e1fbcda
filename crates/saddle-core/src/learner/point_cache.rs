//! The state-only part of re-evaluated replay, kept per stack slot.
//!
//! Re-evaluated replay recomputes every stored point's Bellman data under the current
//! policies (eq. 31 at `x_i`) at every least-squares update, and at every integrator stage
//! for the value-iteration and gradient laws. Of that work, `f(x_i)`, `g(x_i)`, `k(x_i)`
//! (eq. 13) and `Q(x_i)` (eq. 14) depend on the stored state alone; only the inputs, `ẋ`,
//! `ρ` and `R_s` move with the weights. Those are computed once per stored point and copied
//! afterwards.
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
use crate::math::Real;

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
}

impl PointCache {
    /// A cache for `slots` points of the `n`-state system with `m` operator and `p`
    /// adversary inputs, keeping `f, g, k` if `maps` (else `Q` alone); empty (always
    /// recomputing) if that exceeds [`MAX_CACHE_REALS`].
    pub fn new(slots: usize, n: usize, m: usize, p: usize, maps: bool) -> Self {
        let fgk = if maps { n * (1 + m + p) } else { 0 };
        let stride = n + fgk + 1;
        let slots = if slots.saturating_mul(stride) <= MAX_CACHE_REALS {
            slots
        } else {
            0
        };
        Self {
            n,
            m,
            p,
            maps,
            fgk,
            stride,
            data: vec![0.0; slots * stride],
            valid: vec![false; slots],
        }
    }

    /// Forgets every entry.
    pub fn clear(&mut self) {
        self.valid.fill(false);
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
        let same = self.valid[slot] && xs.iter().zip(x).all(|(a, b)| a.to_bits() == b.to_bits());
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
