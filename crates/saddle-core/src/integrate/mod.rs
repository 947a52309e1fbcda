//! ODE integrators, generic over the state and allocation-free in the step.
//!
//! A state type implements [`OdeState`] (static nalgebra vectors, fixed arrays, or run-time
//! sized `DVector`s). An integrator owns its stage buffers, cloned once from a template state
//! at construction, so a step never allocates even for run-time sized states.
//!
//! The right-hand side is a closure `f(t, y, dy)` writing `dy = y'(t)`.

mod dopri5;
mod rk4;

pub use dopri5::{Dopri5, Dopri5Report, Dopri5Settings, Dopri5Stats, Dopri5Status};
pub use rk4::Rk4;

use crate::math::{DVector, Real, SVector};

/// What an integrator needs of a state: in-place linear combinations and an error norm.
pub trait OdeState: Clone {
    /// `self <- other`.
    fn assign(&mut self, other: &Self);
    /// `self <- self + a * x`.
    fn axpy(&mut self, a: Real, x: &Self);
    /// `self <- y + a * x`: [`assign`](OdeState::assign) then [`axpy`](OdeState::axpy)
    /// (the same operations), which a contiguous state does in one pass (an RK4 stage
    /// point).
    #[inline]
    fn assign_axpy(&mut self, y: &Self, a: Real, x: &Self) {
        self.assign(y);
        self.axpy(a, x);
    }
    /// Number of scalar components.
    fn len(&self) -> usize;
    /// True for a zero-length state.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Component `i`.
    fn get(&self, i: usize) -> Real;

    /// Weighted RMS norm of `self` (an error estimate) with per-component scale
    /// `atol + rtol · max(|aᵢ|, |bᵢ|)`: `sqrt(1/n Σ (selfᵢ / scaleᵢ)²)`
    /// (Hairer, Nørsett & Wanner, *Solving ODEs I*, eq. II.4.11). 0 for an empty state.
    ///
    /// The provided implementation reads components through [`get`](OdeState::get);
    /// override it for speed if `get` is not cheap.
    fn scaled_rms_norm(&self, a: &Self, b: &Self, atol: Real, rtol: Real) -> Real {
        let n = self.len();
        if n == 0 {
            return 0.0;
        }
        let mut sum = 0.0;
        for i in 0..n {
            let scale = atol + rtol * a.get(i).abs().max(b.get(i).abs());
            let e = self.get(i) / scale;
            sum += e * e;
        }
        libm::sqrt(sum / n as Real)
    }

    /// True when every component is finite (no NaN or infinity).
    fn all_finite(&self) -> bool {
        (0..self.len()).all(|i| self.get(i).is_finite())
    }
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

/// Through the contiguous storage: nalgebra's element iterators handle general strides and
/// do not vectorise (on the learner's 90-entry augmented state, stage combinations through
/// them cost about as much as a right-hand side).
impl OdeState for DVector<Real> {
    #[inline]
    fn assign(&mut self, other: &Self) {
        self.as_mut_slice().copy_from_slice(other.as_slice());
    }
    #[inline]
    fn axpy(&mut self, a: Real, x: &Self) {
        for (s, xi) in self.as_mut_slice().iter_mut().zip(x.as_slice()) {
            *s += a * xi;
        }
    }
    #[inline]
    fn assign_axpy(&mut self, y: &Self, a: Real, x: &Self) {
        let (s, y, x) = (self.as_mut_slice(), y.as_slice(), x.as_slice());
        assert!(
            y.len() == s.len() && x.len() == s.len(),
            "state lengths differ"
        );
        for ((si, yi), xi) in s.iter_mut().zip(y).zip(x) {
            *si = yi + a * xi;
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
