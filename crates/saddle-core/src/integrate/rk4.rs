//! Classical fourth-order Runge-Kutta with a fixed step.

use super::OdeState;
use crate::math::Real;

/// Fixed-step RK4 integrator with stage buffers owned once.
#[derive(Clone, Debug)]
pub struct Rk4<S> {
    k1: S,
    k2: S,
    k3: S,
    k4: S,
    tmp: S,
}

impl<S: OdeState> Rk4<S> {
    /// Sizes the stage buffers from `template` (its values are irrelevant).
    pub fn new(template: &S) -> Self {
        Self {
            k1: template.clone(),
            k2: template.clone(),
            k3: template.clone(),
            k4: template.clone(),
            tmp: template.clone(),
        }
    }

    /// Advances `y` from `t` to `t + h` in place.
    pub fn step<F>(&mut self, mut f: F, t: Real, y: &mut S, h: Real)
    where
        F: FnMut(Real, &S, &mut S),
    {
        let half = 0.5 * h;
        f(t, y, &mut self.k1);
        self.tmp.assign_axpy(y, half, &self.k1);
        f(t + half, &self.tmp, &mut self.k2);
        self.tmp.assign_axpy(y, half, &self.k2);
        f(t + half, &self.tmp, &mut self.k3);
        self.tmp.assign_axpy(y, h, &self.k3);
        f(t + h, &self.tmp, &mut self.k4);
        let sixth = h / 6.0;
        y.axpy(sixth, &self.k1);
        y.axpy(2.0 * sixth, &self.k2);
        y.axpy(2.0 * sixth, &self.k3);
        y.axpy(sixth, &self.k4);
    }

    /// Advances `y` from `t0` to `t1` in `steps` equal steps (`steps = 0` leaves `y`
    /// unchanged): the zero-order-hold plant step of a fixed-rate control loop.
    pub fn integrate<F>(&mut self, mut f: F, t0: Real, y: &mut S, t1: Real, steps: usize)
    where
        F: FnMut(Real, &S, &mut S),
    {
        if steps == 0 {
            return;
        }
        let h = (t1 - t0) / steps as Real;
        for i in 0..steps {
            // t from the index, not by accumulation, so rounding does not drift.
            self.step(&mut f, t0 + i as Real * h, y, h);
        }
    }
}
