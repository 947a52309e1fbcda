//! Critic activation functions `φ(x)` with analytic Jacobians (eqs 26-27).
//!
//! The critic is linear in its weights, `V(x) = Wᵀ φ(x)` (eq. 30), so everything the learner
//! needs from a basis is `φ(x)` and its Jacobian `∇φ(x)` (`L x n`), and in the inner loop only
//! two products with it:
//! - the critic gradient `∇V(x) = ∇φ(x)ᵀ W` (length `n`, eq. 27) for the policies (20)-(21);
//! - the regressor `ρ = ∇φ(x) ẋ` (length `L`, eq. 32) for the critic law (35).
//!
//! [`Basis::jacobian_tr_mul`] and [`Basis::jacobian_mul`] compute these. Their default
//! implementations form the Jacobian in a caller-owned scratch buffer of
//! [`Basis::scratch_len`] entries (no allocation); the polynomial bases override them with
//! `O(L)` sparse versions that need no scratch, and the network basis with a forward and a
//! reverse (or tangent) pass that keep the hidden activations in that scratch.
//!
//! Bases: [`QuadraticBasis`] (all `xᵢxⱼ`, `i <= j`, the LQR-exact critic),
//! [`MonomialBasis`] (arbitrary polynomial terms) and [`QuadraticNetworkBasis`] (the
//! quadratic terms plus the centred units of a frozen tanh network, for a critic valid far
//! from the reference). [`SaturationFeatures`] are one feature per saturated input channel,
//! at the scale where the greedy policy meets its bound, to be added to one of these with
//! [`Stacked`]. [`SaturatedCoordinates`] evaluates any of them at `σ(x)`, a smooth
//! saturation of chosen states, for a critic whose gradient stays bounded in them.
//! [`KinematicValue`] is one feature in the kinematic states (position and attitude errors),
//! where the inputs do not enter, so it changes the value far out and not the greedy pair.

mod kinematic_value;
mod monomial;
mod network;
mod quadratic;
mod saturated_coordinates;
mod saturation_features;
mod stacked;

pub use kinematic_value::{kinematic_coefficients, KinematicValue, MAX_KINEMATIC};
pub use monomial::MonomialBasis;
pub use network::{
    NetworkDims, QuadraticNetworkBasis, INIT_BIAS_HALF_WIDTH, MAX_WIDTH, QUADROTOR_INPUT_SCALES,
};
pub use quadratic::QuadraticBasis;
pub use saturated_coordinates::{SaturatedCoordinates, MAX_SATURATED_DIM};
pub use saturation_features::SaturationFeatures;
pub use stacked::Stacked;

use crate::math::Real;

/// Misuse of a basis constructor or of a weight conversion.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BasisError {
    /// A matrix or vector has the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Its size.
        got: usize,
        /// The expected size.
        expected: usize,
    },
    /// The state dimension is zero.
    #[error("state dimension n must be > 0")]
    ZeroDim,
    /// No terms were given.
    #[error("a basis needs at least one term")]
    NoTerms,
    /// Term `term` has an exponent vector of the wrong length.
    #[error("term {term} has {got} exponents, expected n = {expected}")]
    ExponentLength {
        /// Term index.
        term: usize,
        /// Its length.
        got: usize,
        /// The state dimension.
        expected: usize,
    },
    /// Term `term` is the constant `1` (all exponents zero): its gradient is zero, so it
    /// carries no information for the critic law and makes the regressor rank-deficient.
    #[error("term {term} is constant (all exponents zero)")]
    ConstantTerm {
        /// Term index.
        term: usize,
    },
    /// Two terms have the same exponents (a rank-deficient basis).
    #[error("terms {first} and {second} have identical exponents")]
    DuplicateTerm {
        /// First occurrence.
        first: usize,
        /// Duplicate.
        second: usize,
    },
    /// A hidden layer of a network basis is empty or wider than its stack buffers.
    #[error("hidden layer {layer} has width {got}, expected 1..={max}")]
    HiddenWidth {
        /// Layer number (1 or 2).
        layer: usize,
        /// Its width.
        got: usize,
        /// The largest width supported ([`MAX_WIDTH`]).
        max: usize,
    },
    /// Input scale `c[index]` is not a finite, positive normal number (the network divides
    /// by it).
    #[error("input scale c[{index}] must be finite and > 0, and at least 2.2e-308")]
    InputScale {
        /// Index of the state.
        index: usize,
    },
    /// A saturation bound `ū[index]` is not a finite, positive normal number (the features
    /// divide by it).
    #[error("saturation bound ū[{index}] must be finite and > 0, and at least 2.2e-308")]
    SaturationBound {
        /// Index of the input channel.
        index: usize,
    },
    /// A saturated-coordinate width `c[index]` is NaN, not positive, or subnormal (`σ`
    /// divides by it; `INFINITY` leaves the state unsaturated).
    #[error("saturation width c[{index}] must be > 0 (inf: unsaturated), and at least 2.2e-308")]
    SaturationWidth {
        /// Index of the state.
        index: usize,
    },
    /// A parameter of a [`KinematicValue`] is out of range: a scale or the gate radius that
    /// is not finite and `> 0`, or an exponent coefficient that is not finite.
    #[error("kinematic value {what}[{index}] must be finite (scales and gate radius: and > 0)")]
    KinematicParameter {
        /// Which parameter.
        what: &'static str,
        /// Index of the entry within it.
        index: usize,
    },
    /// A network parameter is NaN or infinite.
    #[error("{what}[{index}] is not finite")]
    NonFiniteParameter {
        /// Which argument.
        what: &'static str,
        /// Index of the entry within it.
        index: usize,
    },
}

/// The entry with which [`Basis::mark_kept`] marks a stored point's scratch, and a basis
/// its kept part as current: a quiet NaN with a payload that no arithmetic produces, so that
/// a scratch some other product wrote into is never taken for a marked one.
pub(crate) const KEPT_MARK: Real = Real::from_bits(0x7ffc_5ca1_ab1e_0001);

/// Whether `v` is [`KEPT_MARK`] (bit for bit: the mark is a NaN).
pub(crate) fn is_kept_mark(v: Real) -> bool {
    v.to_bits() == KEPT_MARK.to_bits()
}

/// A basis's kept part of a stored point's scratch is `[mark, current, key…, data…]`: this
/// marks one (`part` at least two entries) as kept and not yet current. With
/// [`is_kept_part`] and [`kept_part`] it is the protocol a basis outside this crate keeps
/// its linearisation at a stored point by ([`Basis::mark_kept`]).
pub fn mark_part(part: &mut [Real]) {
    part[0] = KEPT_MARK;
    part[1] = 0.0;
}

/// Whether `part` holds a kept part of `len` entries ([`mark_part`]).
pub fn is_kept_part(part: &[Real], len: usize) -> bool {
    part.len() >= len && is_kept_mark(part[0])
}

/// The data of a kept part ([`is_kept_part`] of `2 + key.len() + data` entries) after its
/// key, with whether they are already those at `key` (every bit); on a miss `key` is stored
/// and the part taken as current, for the caller to fill the data.
pub fn kept_part<'s>(part: &'s mut [Real], key: &[Real], data: usize) -> (&'s mut [Real], bool) {
    let (flags, rest) = part.split_at_mut(2);
    let (stored, rest) = rest.split_at_mut(key.len());
    let current = is_kept_mark(flags[1]) && crate::math::same_bits(stored, key);
    if !current {
        stored.copy_from_slice(key);
        flags[1] = KEPT_MARK;
    }
    (&mut rest[..data], current)
}

/// A basis of `len()` scalar functions of an `dim()`-dimensional state.
///
/// All slices are caller-owned and no method allocates. Slices shorter than the lengths
/// stated (`n`, `L`, `L * n`, [`scratch_len`](Basis::scratch_len)) are a programming error
/// and panic, like out-of-range indexing; longer ones are fine (only the prefix is used,
/// save that a scratch marked as a stored point's own keeps more: [`Basis::mark_kept`]).
pub trait Basis {
    /// State dimension `n`.
    fn dim(&self) -> usize;
    /// Number of basis functions `L`.
    fn len(&self) -> usize;
    /// True when the basis has no terms.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Writes `φ(x)` (length `L`).
    fn eval(&self, x: &[Real], phi: &mut [Real]);
    /// Writes the Jacobian `∂φ/∂x`, row-major `L x n`: `jac[i * n + j] = ∂φ_i/∂x_j`.
    fn jacobian(&self, x: &[Real], jac: &mut [Real]);
    /// Human-readable name of term `i` (e.g. `"x1*x2"`), written to `out`.
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result;

    /// Scratch length (in `Real`s) that [`jacobian_tr_mul`](Basis::jacobian_tr_mul) and
    /// [`jacobian_mul`](Basis::jacobian_mul) need; `L * n` for the defaults, 0 for the
    /// polynomial bases' overrides.
    fn scratch_len(&self) -> usize {
        self.len() * self.dim()
    }

    /// True when [`jacobian_tr_mul`](Basis::jacobian_tr_mul) and
    /// [`jacobian_mul`](Basis::jacobian_mul) keep their pass at the last `x` in `scratch` and
    /// reuse it for a call at the same `x` (every bit), as the network basis does with its
    /// tanh units. A caller that evaluates the same points again and again (the learner's
    /// stored points, at every target) then gains by keeping one scratch per point. False
    /// (the default) for a basis whose products start afresh.
    fn scratch_keeps_pass(&self) -> bool {
        false
    }

    /// Length of a scratch that belongs to one stored point ([`mark_kept`](Basis::mark_kept)),
    /// at least [`scratch_len`](Basis::scratch_len): the extra entries, after the first
    /// `scratch_len`, hold what the products need at that point that depends on `x` alone
    /// (the network basis: its features' Jacobian), so that each product at a point
    /// evaluated again and again costs `O(L n)` whatever the basis's internal size. The
    /// default is `scratch_len()`: nothing more is kept.
    fn kept_scratch_len(&self) -> usize {
        self.scratch_len()
    }

    /// Marks `scratch` (at least [`kept_scratch_len`](Basis::kept_scratch_len) entries, all
    /// zero or marked by this basis before) as one stored point's own. The products then keep
    /// in it their linearisation at the last `x` and answer from it while `x` stays the same
    /// (every bit); they agree with the products of an unmarked scratch to rounding, not bit
    /// for bit, since the sums are taken in another order. An unmarked scratch (a fresh zero
    /// buffer of any length) keeps nothing beyond the pass. The default marks nothing.
    fn mark_kept(&self, scratch: &mut [Real]) {
        let _ = scratch;
    }

    /// Writes `φ(x)` as [`eval`](Basis::eval) does, bit for bit, with the products' scratch
    /// (at least [`scratch_len`](Basis::scratch_len) entries): a basis that keeps its pass
    /// there ([`scratch_keeps_pass`](Basis::scratch_keeps_pass)) computes it into the scratch
    /// or finds it there, so that a product at the same `x` next (the greedy pair at the
    /// state whose value a controller just logged) does not compute it again. The default is
    /// `eval`.
    fn eval_reusing(&self, x: &[Real], phi: &mut [Real], scratch: &mut [Real]) {
        let _ = scratch;
        self.eval(x, phi)
    }

    /// Writes `out = ∇φ(x)ᵀ w` (length `n`): the critic gradient `∇V` for weights `w` (eq. 27).
    ///
    /// `scratch` must hold at least [`scratch_len`](Basis::scratch_len) entries.
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let (l, n) = (self.len(), self.dim());
        let jac = &mut scratch[..l * n];
        self.jacobian(x, jac);
        out[..n].fill(0.0);
        for (row, &wi) in jac.chunks_exact(n).zip(&w[..l]) {
            for (o, &d) in out.iter_mut().zip(row) {
                *o += wi * d;
            }
        }
    }

    /// When `φ(x)ᵀ w = xᵀ P x` for every `x` (the basis spans exactly the quadratic forms),
    /// writes the symmetric `P` row-major `n x n` into `p` and returns true; otherwise
    /// returns false (the default) and leaves `p` alone. The learner uses it to test a
    /// critic's sign everywhere, not only at sampled points.
    fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        let _ = (w, p);
        false
    }

    /// When `φ(x)ᵀ w = xᵀ P x + o(|x|²)` as `|x| → ∞` (a quadratic part dominates far out),
    /// writes that `P` as [`quadratic_form`](Basis::quadratic_form) does and returns true;
    /// otherwise returns false and leaves `p` alone. The default is the exact form. A
    /// nonnegative `V̂` needs `P ⪰ 0` (along `t v` with `vᵀPv < 0` it tends to `-∞`), so the
    /// learner's value-sign guard tests it for bases that are not quadratic.
    fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.quadratic_form(w, p)
    }

    /// Writes `out = ∇φ(x) v` (length `L`): with `v = ẋ` this is the regressor `ρ` (eq. 32).
    ///
    /// `scratch` must hold at least [`scratch_len`](Basis::scratch_len) entries.
    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let (l, n) = (self.len(), self.dim());
        let jac = &mut scratch[..l * n];
        self.jacobian(x, jac);
        for (o, row) in out[..l].iter_mut().zip(jac.chunks_exact(n)) {
            *o = row.iter().zip(&v[..n]).map(|(d, vi)| d * vi).sum();
        }
    }
}

/// Forwards every method, including the overridable products, so that a fast basis behind a
/// reference keeps its `O(L)` paths.
macro_rules! forward_basis {
    ($($ty:ty),*) => {$(
        impl<B: Basis + ?Sized> Basis for $ty {
            fn dim(&self) -> usize {
                (**self).dim()
            }
            fn len(&self) -> usize {
                (**self).len()
            }
            fn eval(&self, x: &[Real], phi: &mut [Real]) {
                (**self).eval(x, phi)
            }
            fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
                (**self).jacobian(x, jac)
            }
            fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
                (**self).write_name(i, out)
            }
            fn scratch_len(&self) -> usize {
                (**self).scratch_len()
            }
            fn scratch_keeps_pass(&self) -> bool {
                (**self).scratch_keeps_pass()
            }
            fn kept_scratch_len(&self) -> usize {
                (**self).kept_scratch_len()
            }
            fn mark_kept(&self, scratch: &mut [Real]) {
                (**self).mark_kept(scratch)
            }
            fn eval_reusing(&self, x: &[Real], phi: &mut [Real], scratch: &mut [Real]) {
                (**self).eval_reusing(x, phi, scratch)
            }
            fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
                (**self).jacobian_tr_mul(x, w, out, scratch)
            }
            fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
                (**self).jacobian_mul(x, v, out, scratch)
            }
            fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
                (**self).quadratic_form(w, p)
            }
            fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
                (**self).leading_quadratic_form(w, p)
            }
        }
    )*};
}

forward_basis!(&B, alloc::boxed::Box<B>);
