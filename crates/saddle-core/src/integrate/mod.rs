//! ODE integrators, generic over the state and allocation-free in the step.
//!
//! A state type implements [`OdeState`] (static nalgebra vectors, fixed arrays, or run-time
//! sized `DVector`s). An integrator owns its stage buffers, cloned once from a template state
//! at construction, so a step never allocates even for run-time sized states.
//!
//! The right-hand side is a closure `f(t, y, dy)` writing `dy = y'(t)`.

mod rk4;

pub use rk4::Rk4;

use crate::math::{DVector, Real, SVector};

/// What an integrator needs of a state: in-place linear combinations and an error norm.
pub trait OdeState: Clone {
    /// `self <- other`.
    fn assign(&mut self, other: &Self);
    /// `self <- self + a * x`.
    fn axpy(&mut self, a: Real, x: &Self);
    /// Number of scalar components.
    fn len(&self) -> usize;
    /// True for a zero-length state.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Component `i`.
    fn get(&self, i: usize) -> Real;
}

impl<const N: usize> OdeState for SVector<Real, N> {
    #[inline]
    fn assign(&mut self, other: &Self) {
        *self = *other;
    }
    #[inline]
    fn axpy(&mut self, a: Real, x: &Self) {
        for (s, xi) in self.iter_mut().zip(x.iter()) {
            *s += a * xi;
        }
    }
    #[inline]
    fn len(&self) -> usize {
        N
    }
    #[inline]
    fn get(&self, i: usize) -> Real {
        self[i]
    }
}

impl<const N: usize> OdeState for [Real; N] {
    #[inline]
    fn assign(&mut self, other: &Self) {
        *self = *other;
    }
    #[inline]
    fn axpy(&mut self, a: Real, x: &Self) {
        for (s, xi) in self.iter_mut().zip(x.iter()) {
            *s += a * xi;
        }
    }
    #[inline]
    fn len(&self) -> usize {
        N
    }
    #[inline]
    fn get(&self, i: usize) -> Real {
        self[i]
    }
}

impl OdeState for DVector<Real> {
    #[inline]
    fn assign(&mut self, other: &Self) {
        self.copy_from(other);
    }
    #[inline]
    fn axpy(&mut self, a: Real, x: &Self) {
        for (s, xi) in self.iter_mut().zip(x.iter()) {
            *s += a * xi;
        }
    }
    #[inline]
    fn len(&self) -> usize {
        self.nrows()
    }
    #[inline]
    fn get(&self, i: usize) -> Real {
        self[i]
    }
}
