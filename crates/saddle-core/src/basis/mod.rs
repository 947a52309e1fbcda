//! Critic activation functions `φ(x)` with analytic Jacobians (eqs 26-27).
//!
//! The critic is linear in its weights, `V(x) = Wᵀ φ(x)` (eq. 30), so everything the learner
//! needs from a basis is `φ(x)` and its Jacobian `∇φ(x)` (`L x n`).

use crate::math::Real;

/// A basis of `len()` scalar functions of an `dim()`-dimensional state.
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
}
