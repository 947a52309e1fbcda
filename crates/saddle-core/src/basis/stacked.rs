//! Two bases side by side: `φ = [φ₁; φ₂]`, for a critic that adds features to another basis
//! (the saturation-scale features to the quadratic or the network basis, the kinematic value
//! term to a critic in saturated coordinates) without a new type per combination.

use super::Basis;
use crate::math::Real;

/// `φ(x) = [φ₁(x); φ₂(x)]` of two bases of the same state; the weights are `[w₁; w₂]`.
/// Either basis may be owned or borrowed (`&B` is a basis too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stacked<A, B> {
    first: A,
    second: B,
}

impl<A: Basis, B: Basis> Stacked<A, B> {
    /// `first` then `second`; `None` when their state dimensions differ.
    pub fn new(first: A, second: B) -> Option<Self> {
        (first.dim() == second.dim()).then_some(Self { first, second })
    }

    /// The first basis.
    pub fn first(&self) -> &A {
        &self.first
    }

    /// The second basis.
    pub fn second(&self) -> &B {
        &self.second
    }
}

impl<A: Basis, B: Basis> Basis for Stacked<A, B> {
    fn dim(&self) -> usize {
        self.first.dim()
    }

    fn len(&self) -> usize {
        self.first.len() + self.second.len()
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let (a, b) = phi[..self.len()].split_at_mut(self.first.len());
        self.first.eval(x, a);
        self.second.eval(x, b);
    }

    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let n = self.dim();
        let (a, b) = jac[..self.len() * n].split_at_mut(self.first.len() * n);
        self.first.jacobian(x, a);
        self.second.jacobian(x, b);
    }

    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        match i.checked_sub(self.first.len()) {
            None => self.first.write_name(i, out),
            Some(j) => self.second.write_name(j, out),
        }
    }

    /// `n` for the second gradient, then each basis's own scratch, so that each finds the
    /// pass it kept in the same place in both products and neither evicts the other's.
    fn scratch_len(&self) -> usize {
        self.dim() + self.first.scratch_len() + self.second.scratch_len()
    }

    /// Either's (each keeps its pass in its own part of the scratch).
    fn scratch_keeps_pass(&self) -> bool {
        self.first.scratch_keeps_pass() || self.second.scratch_keeps_pass()
    }

    /// `n`, then each basis's own kept scratch.
    fn kept_scratch_len(&self) -> usize {
        self.dim() + self.first.kept_scratch_len() + self.second.kept_scratch_len()
    }

    fn eval_reusing(&self, x: &[Real], phi: &mut [Real], scratch: &mut [Real]) {
        let (a, b) = phi[..self.len()].split_at_mut(self.first.len());
        let (_, s1, s2) = self.split(scratch);
        self.first.eval_reusing(x, a, s1);
        self.second.eval_reusing(x, b, s2);
    }

    fn mark_kept(&self, scratch: &mut [Real]) {
        let (_, s1, s2) = self.split_as(scratch, true);
        self.first.mark_kept(s1);
        self.second.mark_kept(s2);
    }

    /// Only when the second basis's weights are all zero: then `P` is the first's.
    fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        let l1 = self.first.len();
        w[l1..self.len()].iter().all(|&v| v == 0.0) && self.first.quadratic_form(&w[..l1], p)
    }

    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let (n, l1) = (self.dim(), self.first.len());
        let (grad2, s1, s2) = self.split(scratch);
        self.first.jacobian_tr_mul(x, &w[..l1], out, s1);
        self.second
            .jacobian_tr_mul(x, &w[l1..self.len()], grad2, s2);
        for (o, g) in out[..n].iter_mut().zip(grad2.iter()) {
            *o += g;
        }
    }

    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let (a, b) = out[..self.len()].split_at_mut(self.first.len());
        let (_, s1, s2) = self.split(scratch);
        self.first.jacobian_mul(x, v, a, s1);
        self.second.jacobian_mul(x, v, b, s2);
    }
}

impl<A: Basis, B: Basis> Stacked<A, B> {
    /// The scratch's three parts: the second gradient, the first basis's scratch, the
    /// second's; each basis's kept scratch when `scratch` is long enough to be a stored
    /// point's ([`Basis::kept_scratch_len`]), else each one's plain scratch.
    fn split<'s>(
        &self,
        scratch: &'s mut [Real],
    ) -> (&'s mut [Real], &'s mut [Real], &'s mut [Real]) {
        let kept = scratch.len() >= self.kept_scratch_len();
        self.split_as(scratch, kept)
    }

    fn split_as<'s>(
        &self,
        scratch: &'s mut [Real],
        kept: bool,
    ) -> (&'s mut [Real], &'s mut [Real], &'s mut [Real]) {
        let (l1, l2) = if kept {
            (
                self.first.kept_scratch_len(),
                self.second.kept_scratch_len(),
            )
        } else {
            (self.first.scratch_len(), self.second.scratch_len())
        };
        let (grad2, rest) = scratch.split_at_mut(self.dim());
        let (s1, rest) = rest.split_at_mut(l1);
        (grad2, s1, &mut rest[..l2])
    }
}
