//! A basis evaluated in saturated coordinates: `φ̃(x) = φ(σ(x))` with
//! `σᵢ(xᵢ) = cᵢ tanh(xᵢ / cᵢ)`, for a critic whose gradient stays bounded in the saturated
//! states.
//!
//! The greedy operator (eq. 25) reads the critic only through `gᵀ∇V̂`. With the quadratic
//! critic `∇V̂ = 2Pe` grows linearly in every error, so a tracking controller asks for a
//! tilt proportional to its position error: 10° per metre for the quadrotor's hover GARE
//! (DESIGN.md §13), the tilt limit from 4 m. In saturated coordinates
//!
//! ```text
//!   ∇V̂(x) = diag(σ'(x)) ∇V(σ(x)),   σ'ᵢ = 1 - tanh²(xᵢ/cᵢ),
//! ```
//!
//! and the components of `∇V` that the inputs see are those of the inner critic at `σ(x)`,
//! whose saturated entries lie in `(-cᵢ, cᵢ)`: a position error far beyond `cᵢ` asks for the
//! tilt of one at `cᵢ`. This is the smooth counterpart of clipping the error before the
//! critic (a reference governor), but it is part of the value: the Bellman residual (eq. 31)
//! and the critic law see `φ(σ(x))` and its true Jacobian, so what is learned is the value
//! of the policy actually flown.
//!
//! `σ` is odd with `σ'(0) = 1` and `σ''(0) = 0`, so `φ̃` and `φ` agree to third order at the
//! origin: the Hessian of `V̂` at `x = 0` is the inner critic's (for a quadratic inner basis,
//! `2P`), and the saturated coordinates change nothing about the linearised game, the GARE
//! it converges to near the reference, or the sampled stack in a small box about it (there
//! `σᵢ(xᵢ) = xᵢ (1 - xᵢ²/3cᵢ² + …)`). A width `cᵢ = ∞` leaves state `i` as it is.

use super::{is_kept_part, kept_part, mark_part, Basis, BasisError};
use crate::math::Real;

/// The largest state dimension of [`SaturatedCoordinates`]: its `σ(x)` and `σ'(x)` live in
/// stack arrays of this size, so that evaluations need no caller scratch beyond the inner
/// basis's.
pub const MAX_SATURATED_DIM: usize = 32;

/// `φ(σ(x))` for an inner basis `φ` and per-state widths `c` (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct SaturatedCoordinates<B> {
    inner: B,
    widths: [Real; MAX_SATURATED_DIM],
}

impl<B: Basis> SaturatedCoordinates<B> {
    /// `inner` evaluated at `σ(x)` with the widths `widths` (one per state, each `> 0`,
    /// `INFINITY` for a state left unsaturated). Rejects a width count other than
    /// `inner.dim()`, a state dimension above [`MAX_SATURATED_DIM`], and a width that is NaN,
    /// not positive, or subnormal (`σ` divides by it).
    pub fn new(inner: B, widths: &[Real]) -> Result<Self, BasisError> {
        let n = inner.dim();
        if n > MAX_SATURATED_DIM {
            return Err(BasisError::Dimension {
                what: "the saturated state",
                got: n,
                expected: MAX_SATURATED_DIM,
            });
        }
        if widths.len() != n {
            return Err(BasisError::Dimension {
                what: "the saturation widths",
                got: widths.len(),
                expected: n,
            });
        }
        let mut c = [Real::INFINITY; MAX_SATURATED_DIM];
        for (i, (&w, slot)) in widths.iter().zip(&mut c).enumerate() {
            if w.is_nan() || w < Real::MIN_POSITIVE {
                return Err(BasisError::SaturationWidth { index: i });
            }
            *slot = w;
        }
        Ok(Self { inner, widths: c })
    }

    /// The inner basis `φ`.
    pub fn inner(&self) -> &B {
        &self.inner
    }

    /// The widths `c` (length `n`).
    pub fn widths(&self) -> &[Real] {
        &self.widths[..self.inner.dim()]
    }

    /// `σ(x)` and `σ'(x)` into the first `n` entries of `z` and `dz`.
    fn coordinates(&self, x: &[Real], z: &mut [Real], dz: &mut [Real]) {
        let n = self.inner.dim();
        for i in 0..n {
            let c = self.widths[i];
            if c == Real::INFINITY {
                z[i] = x[i];
                dz[i] = 1.0;
            } else {
                let t = libm::tanh(x[i] / c);
                z[i] = c * t;
                dz[i] = 1.0 - t * t;
            }
        }
    }

    /// `σ(x)` alone.
    pub fn sigma(&self, x: &[Real], z: &mut [Real]) {
        let mut dz = [0.0; MAX_SATURATED_DIM];
        self.coordinates(x, z, &mut dz);
    }

    /// Length of this basis's kept part of a stored point's scratch, after the inner
    /// basis's kept scratch: the mark, whether the rest is current, then `x`, `σ(x)` and
    /// `σ'(x)`.
    fn kept_len(&self) -> usize {
        2 + 3 * self.inner.dim()
    }

    /// `σ(x)` and `σ'(x)` into `z`, `dz`, and the inner basis's part of `scratch`: from
    /// the kept part when `scratch` is a marked stored point's and holds this `x` (every
    /// bit), else computed (and kept, for a marked scratch).
    fn coordinates_kept<'s>(
        &self,
        x: &[Real],
        z: &mut [Real],
        dz: &mut [Real],
        scratch: &'s mut [Real],
    ) -> &'s mut [Real] {
        let n = self.inner.dim();
        let inner_len = self.inner.kept_scratch_len();
        let marked = scratch
            .get(inner_len..)
            .is_some_and(|part| is_kept_part(part, self.kept_len()));
        if !marked {
            self.coordinates(x, z, dz);
            return scratch;
        }
        let (inner, part) = scratch.split_at_mut(inner_len);
        let (data, current) = kept_part(part, &x[..n], 2 * n);
        let (zs, dzs) = data.split_at_mut(n);
        if !current {
            self.coordinates(x, zs, dzs);
        }
        z[..n].copy_from_slice(zs);
        dz[..n].copy_from_slice(dzs);
        inner
    }
}

impl<B: Basis> Basis for SaturatedCoordinates<B> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn len(&self) -> usize {
        self.inner.len()
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let mut z = [0.0; MAX_SATURATED_DIM];
        self.sigma(x, &mut z);
        self.inner.eval(&z, phi);
    }

    /// The inner basis's at `σ(x)`, through its own scratch.
    fn eval_reusing(&self, x: &[Real], phi: &mut [Real], scratch: &mut [Real]) {
        let (mut z, mut dz) = ([0.0; MAX_SATURATED_DIM], [0.0; MAX_SATURATED_DIM]);
        let scratch = self.coordinates_kept(x, &mut z, &mut dz, scratch);
        self.inner.eval_reusing(&z, phi, scratch);
    }

    /// `∇φ(σ(x)) diag(σ'(x))`: the inner Jacobian with column `j` scaled by `σ'_j`.
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let n = self.dim();
        let (mut z, mut dz) = ([0.0; MAX_SATURATED_DIM], [0.0; MAX_SATURATED_DIM]);
        self.coordinates(x, &mut z, &mut dz);
        self.inner.jacobian(&z, jac);
        for row in jac[..self.len() * n].chunks_exact_mut(n) {
            for (d, s) in row.iter_mut().zip(&dz[..n]) {
                *d *= s;
            }
        }
    }

    /// The inner basis's name of term `i`, as a function of `σ(x)`.
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        self.inner.write_name(i, out)?;
        out.write_str(" at σ(x)")
    }

    /// The inner basis's: `σ` and `σ'` are on the stack.
    fn scratch_len(&self) -> usize {
        self.inner.scratch_len()
    }

    /// The inner basis's, which sees `σ(x)`, the same bits at the same `x`.
    fn scratch_keeps_pass(&self) -> bool {
        self.inner.scratch_keeps_pass()
    }

    /// The inner basis's kept scratch, then `σ(x)` and `σ'(x)` at the stored point, so that
    /// its products there need no `tanh`.
    fn kept_scratch_len(&self) -> usize {
        self.inner.kept_scratch_len() + self.kept_len()
    }

    fn mark_kept(&self, scratch: &mut [Real]) {
        let inner_len = self.inner.kept_scratch_len();
        self.inner.mark_kept(&mut scratch[..inner_len]);
        mark_part(&mut scratch[inner_len..]);
    }

    /// `diag(σ'(x)) ∇φ(σ(x))ᵀ w`, through the inner basis's own product.
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let n = self.dim();
        let (mut z, mut dz) = ([0.0; MAX_SATURATED_DIM], [0.0; MAX_SATURATED_DIM]);
        let scratch = self.coordinates_kept(x, &mut z, &mut dz, scratch);
        self.inner.jacobian_tr_mul(&z, w, out, scratch);
        for (o, s) in out[..n].iter_mut().zip(&dz[..n]) {
            *o *= s;
        }
    }

    /// `∇φ(σ(x)) (σ'(x) ⊙ v)`, through the inner basis's own product.
    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let n = self.dim();
        let (mut z, mut dz) = ([0.0; MAX_SATURATED_DIM], [0.0; MAX_SATURATED_DIM]);
        let scratch = self.coordinates_kept(x, &mut z, &mut dz, scratch);
        for (d, vi) in dz[..n].iter_mut().zip(&v[..n]) {
            *d *= vi;
        }
        self.inner.jacobian_mul(&z, &dz, out, scratch)
    }

    /// `φ(σ(x))ᵀw` is not a quadratic form in `x` (unless every width is infinite, which the
    /// inner basis then says).
    fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.widths().iter().all(|&c| c == Real::INFINITY) && self.inner.quadratic_form(w, p)
    }

    /// For an inner quadratic form `zᵀPz`: that `P`. `V̂(x) = σ(x)ᵀPσ(x)` is nonnegative for
    /// every `x` exactly when `P ⪰ 0` (`σ` maps onto a box about the origin, and a quadratic
    /// form that is nonnegative on a neighbourhood of 0 is nonnegative everywhere), which is
    /// what the value-sign guard tests of the returned form. For other inner bases: the
    /// inner basis's leading form when no state is saturated, else its exact form when it
    /// has one (a network basis with zero feature weights), else none.
    fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        if self.widths().iter().all(|&c| c == Real::INFINITY) {
            return self.inner.leading_quadratic_form(w, p);
        }
        self.inner.quadratic_form(w, p)
    }
}
