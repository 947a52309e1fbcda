//! The one driver of Algorithm 2: its schedule and its tuning ODE around an
//! [`OnlineLearner`], for every caller.
//!
//! Per period `[t, t + dt)` a caller
//! 1. writes the measured state into [`state_mut`](LearnerDriver::state_mut) (a flight, where
//!    the plant is outside the learner), or leaves the learner's own model to move it (a
//!    stand-alone run on a known system);
//! 2. calls [`schedule`](LearnerDriver::schedule): Algorithm 2 lines 8-11, the history-stack
//!    offer every `stack.period` and the least-squares policy evaluation every critic period,
//!    when they are due;
//! 3. reads the operator and adversary with [`inputs`](LearnerDriver::inputs) (eqs 20-21 /
//!    39, 45, with the probing signal while exploring);
//! 4. calls [`step`](LearnerDriver::step): one RK4 step of the augmented state
//!    `[x; W_c; W_u; W_d]` (eqs 35, 41, 47), the weights' tuning laws; a caller that measures
//!    the state calls [`inputs_and_measured_step`](LearnerDriver::inputs_and_measured_step)
//!    for 3 and 4 together, which predicts the state only where the weights' rates read it.
//!
//! [`advance`](LearnerDriver::advance) is 2 and 4 together. Due times are kept as running
//! sums of the period and caught up when a caller's period is longer than the schedule's
//! (in one jump when they are far behind), so a due event happens at most once per call. [`OnlineRun`](super::OnlineRun) and the
//! quadrotor's learned controller are both written on it, and so can any other loop.
//!
//! # Example: a nonlinear system, period by period
//! Vamvoudakis and Lewis's (Automatica 2010) nonlinear example,
//! `ẋ₁ = -x₁ + x₂`, `ẋ₂ = -x₁/2 - x₂ (1 - (cos 2x₁ + 2)²)/2 + (cos 2x₁ + 2) u`, `Q = |x|²`,
//! `R = 1`, has the value `V = x₁²/2 + x₂²` (weights `[0.5, 0, 1]` on `x₁², x₁x₂, x₂²`) and
//! the policy `u = -(cos 2x₁ + 2) x₂`. A loop learns it:
//! ```
//! use saddle_core::basis::QuadraticBasis;
//! use saddle_core::learner::{LearnerConfig, LearnerDriver, Problem, QuadraticInput};
//! use saddle_core::system::DynSystem;
//!
//! struct Plant;
//! impl DynSystem for Plant {
//!     fn n(&self) -> usize { 2 }
//!     fn m(&self) -> usize { 1 }
//!     fn p(&self) -> usize { 0 }
//!     fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], _k: &mut [f64]) {
//!         let c = (2.0 * x[0]).cos() + 2.0;
//!         f[0] = -x[0] + x[1];
//!         f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
//!         (g[0], g[1]) = (0.0, c);
//!     }
//! }
//! let basis = QuadraticBasis::new(2);
//! let q = |x: &[f64]| x[0] * x[0] + x[1] * x[1];
//! let r = QuadraticInput::scalar(1, 1.0).unwrap();
//! let pb = Problem {
//!     system: &Plant, basis: &basis, state_cost: &q, input_cost: &r, gamma: 1.0, adversary_bound: None,
//! };
//! let mut driver = LearnerDriver::new(pb, LearnerConfig::default(), &[1.0, 1.0]).unwrap();
//! let (dt, mut u) = (0.005, [0.0]);
//! for k in 0..3000 {
//!     let t = k as f64 * dt;
//!     // A flight would write its measured state here: driver.state_mut()[..2] = x.
//!     driver.schedule(t, dt, true);
//!     driver.inputs(t, &mut u, &mut []); // the operator a flight applies (with the probe)
//!     driver.step(t, dt);
//! }
//! let w = driver.critic();
//! let err = ((w[0] - 0.5).powi(2) + w[1].powi(2) + (w[2] - 1.0).powi(2)).sqrt() / 1.25f64.sqrt();
//! assert!(err < 0.01, "critic {w:?}");
//! ```

use alloc::vec::Vec;

use super::online::{runaway, DivergenceReason, OnlineLearner};
use super::problem::Problem;
use super::stack::Admission;
use super::LearnerConfig;
use crate::check::FieldError;
use crate::integrate::{Dopri5, Dopri5Report, Rk4};
use crate::math::{DVector, Real};

/// What [`LearnerDriver::schedule`] did at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Scheduled {
    /// The stack offer made, if one was due and allowed.
    pub offered: Option<Admission>,
    /// Whether the least-squares target was recomputed.
    pub target_updated: bool,
}

/// Cumulative counts of the schedule's events.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScheduleCounts {
    /// Points offered to the stack.
    pub offered: usize,
    /// Of those, admitted (added or replacing).
    pub admitted: usize,
    /// Least-squares targets recomputed.
    pub target_updates: usize,
}

/// Algorithm 2's schedule and tuning ODE around an [`OnlineLearner`] (module docs).
/// Allocates in [`new`](Self::new) and [`restart`](Self::restart) only.
pub struct LearnerDriver<'a> {
    learner: OnlineLearner<'a>,
    y: DVector<Real>,
    y_prev: DVector<Real>,
    rk4: Rk4<DVector<Real>>,
    /// The critic law keeps a model of the stack's weight-free Bellman data, and the
    /// augmented ODE's right-hand side reads it
    /// ([`OnlineLearner::derivative_with_model`]).
    modelled: bool,
    initial_critic: Vec<Real>,
    sample_period: Real,
    target_period: Option<Real>,
    next_sample: Real,
    next_target: Real,
    counts: ScheduleCounts,
}

/// Moves `next` along its grid of `period` to the first grid time after `t`.
///
/// A schedule called every control period is one or two periods behind, and the sum is
/// taken period by period, as the schedule has always been computed. A period much shorter
/// than the calls (`stack.period = 1e-6` under a 2 ms control period) would take millions of
/// additions per call, and one below the resolution of `t` would never get past it: then
/// the grid is jumped over in one step, and at worst `next` is the float just above `t`.
fn advance_past(next: &mut Real, period: Real, t: Real) {
    for _ in 0..4 {
        if *next > t {
            return;
        }
        *next += period;
    }
    if *next > t {
        return;
    }
    let jumped = *next + (libm::floor((t - *next) / period) + 1.0) * period;
    // Else the next float above t (t is finite: the schedule's clock).
    *next = if jumped > t {
        jumped
    } else if t == 0.0 {
        Real::from_bits(1)
    } else if t > 0.0 {
        Real::from_bits(t.to_bits() + 1)
    } else {
        Real::from_bits(t.to_bits() - 1)
    };
}

impl<'a> LearnerDriver<'a> {
    /// Builds the learner, draws the initial weights (seeded) and fills the off-trajectory
    /// stack around `x0`.
    pub fn new(pb: Problem<'a>, cfg: LearnerConfig, x0: &[Real]) -> Result<Self, FieldError> {
        let sample_period = cfg.stack.period;
        let mut learner = OnlineLearner::new(pb, cfg)?;
        let target_period = learner.target_period();
        let y = learner.initial_state(x0)?;
        let lay = learner.layout();
        Ok(Self {
            modelled: learner.has_stack_model(),
            initial_critic: lay.split(y.as_slice()).wc.to_vec(),
            rk4: Rk4::new(&y),
            y_prev: y.clone(),
            y,
            learner,
            sample_period,
            target_period,
            next_sample: 0.0,
            next_target: 0.0,
            counts: ScheduleCounts::default(),
        })
    }

    /// Rebuilds the learner with the same problem, configuration and seed (the same initial
    /// weights and off-trajectory stack) and restarts the schedule at `t = 0`.
    pub fn restart(&mut self, x0: &[Real]) -> Result<(), FieldError> {
        let mut learner =
            OnlineLearner::new(*self.learner.problem(), self.learner.config().clone())?;
        let y = learner.initial_state(x0)?;
        self.learner = learner;
        self.y.copy_from(&y);
        self.y_prev.copy_from(&y);
        self.next_sample = 0.0;
        self.next_target = 0.0;
        self.counts = ScheduleCounts::default();
        Ok(())
    }

    /// The learner (stack, layout, targets, diagnostics).
    pub fn learner(&self) -> &OnlineLearner<'a> {
        &self.learner
    }

    /// The learner with the augmented state, for its `&mut self` queries
    /// ([`OnlineLearner::hji_residual`]).
    pub fn learner_and_state(&mut self) -> (&mut OnlineLearner<'a>, &[Real]) {
        (&mut self.learner, self.y.as_slice())
    }

    /// The augmented state `[x; W_c; W_u; W_d]` ([`OnlineLearner::layout`]).
    pub fn state(&self) -> &[Real] {
        self.y.as_slice()
    }

    /// The augmented state, to write a measured `x` into before [`schedule`](Self::schedule).
    pub fn state_mut(&mut self) -> &mut [Real] {
        self.y.as_mut_slice()
    }

    /// The critic weights `W_c` now.
    pub fn critic(&self) -> &[Real] {
        self.learner.layout().split(self.y.as_slice()).wc
    }

    /// The critic weights as drawn at construction.
    pub fn initial_critic(&self) -> &[Real] {
        &self.initial_critic
    }

    /// Counts of the schedule's events so far.
    pub fn counts(&self) -> ScheduleCounts {
        self.counts
    }

    /// Algorithm 2 lines 8-11 at `t` for a period `dt`: offers the current point to the
    /// history stack if a stack period is due and `offer` allows it (a caller may gate the
    /// samples, e.g. to a region where the critic's basis is accurate), and recomputes the
    /// least-squares target if its period is due, with the current point among its rows
    /// under the same gate ([`OnlineLearner::update_targets_gated`]). A due time within
    /// `10⁻⁹ dt` of `t` is due.
    pub fn schedule(&mut self, t: Real, dt: Real, offer: bool) -> Scheduled {
        let eps = 1e-9 * dt.max(1e-12);
        let mut done = Scheduled::default();
        if t >= self.next_sample - eps {
            if offer {
                let adm = self.learner.sample(t, self.y.as_slice());
                self.counts.offered += 1;
                if adm != Admission::Rejected {
                    self.counts.admitted += 1;
                }
                done.offered = Some(adm);
            }
            advance_past(&mut self.next_sample, self.sample_period, t + eps);
        }
        if let Some(p) = self.target_period {
            if t >= self.next_target - eps {
                self.learner
                    .update_targets_gated(t, self.y.as_slice(), offer);
                self.counts.target_updates += 1;
                done.target_updated = true;
                advance_past(&mut self.next_target, p, t + eps);
            }
        }
        done
    }

    /// The operator `u` and the adversary `d` at `t` (`t = ∞` switches the probe off).
    pub fn inputs(&mut self, t: Real, u: &mut [Real], d: &mut [Real]) {
        self.learner.inputs(t, self.y.as_slice(), u, d);
    }

    /// The earliest time at which [`schedule`](Self::schedule) has an event due (a stack
    /// offer or a least-squares target): the right-hand side of the augmented ODE may
    /// change there, so an adaptive integration ends its interval at it.
    pub fn next_due(&self) -> Real {
        match self.target_period {
            Some(_) => self.next_sample.min(self.next_target),
            None => self.next_sample,
        }
    }

    /// One RK4 step of the augmented ODE over `[t, t + dt]`; [`undo_step`](Self::undo_step)
    /// returns to the state before it.
    pub fn step(&mut self, t: Real, dt: Real) {
        self.y_prev.copy_from(&self.y);
        let (learner, modelled) = (&mut self.learner, self.modelled);
        self.rk4.step(
            |tt, yy: &DVector<Real>, dy: &mut DVector<Real>| {
                derivative(learner, modelled, tt, yy.as_slice(), dy.as_mut_slice())
            },
            t,
            &mut self.y,
            dt,
        );
    }

    /// Integrates the augmented ODE from `t` to `t1` with the adaptive Dormand-Prince 5(4)
    /// pair `dp` (its settings choose the tolerances; with `warm_start` the step carries
    /// over from the previous interval). The schedule's events are instants where the
    /// right-hand side jumps, so `t1` should not pass [`next_due`](Self::next_due).
    /// [`undo_step`](Self::undo_step) returns to the state at `t`.
    pub fn integrate(&mut self, dp: &mut Dopri5<DVector<Real>>, t: Real, t1: Real) -> Dopri5Report {
        self.y_prev.copy_from(&self.y);
        let (learner, modelled) = (&mut self.learner, self.modelled);
        dp.integrate(
            |tt, yy: &DVector<Real>, dy: &mut DVector<Real>| {
                derivative(learner, modelled, tt, yy.as_slice(), dy.as_mut_slice())
            },
            t,
            &mut self.y,
            t1,
        )
    }

    /// The inputs at `t` into `u`, `d` and one RK4 step of the weights over `[t, t + dt]`,
    /// for a caller that measures the state and writes it into
    /// [`state_mut`](Self::state_mut) every period: the state part is predicted over the step
    /// only when the weight rates read it ([`OnlineLearner::inputs_and_weight_step`]).
    /// [`undo_step`](Self::undo_step) returns to the state before it.
    pub fn inputs_and_measured_step(&mut self, t: Real, dt: Real, u: &mut [Real], d: &mut [Real]) {
        self.y_prev.copy_from(&self.y);
        self.learner
            .inputs_and_weight_step(&mut self.rk4, t, &mut self.y, dt, u, d);
    }

    /// [`schedule`](Self::schedule) with every due offer made, then [`step`](Self::step).
    pub fn advance(&mut self, t: Real, dt: Real) -> Scheduled {
        let done = self.schedule(t, dt, true);
        self.step(t, dt);
        done
    }

    /// Restores the state from before the last [`step`](Self::step).
    pub fn undo_step(&mut self) {
        self.y.copy_from(&self.y_prev);
    }

    /// A non-finite value, or a state or weight beyond the configured limits
    /// ([`Criteria`](super::Criteria)), in the augmented state.
    pub fn runaway(&self) -> Option<DivergenceReason> {
        runaway(
            self.y.as_slice(),
            self.learner.layout().n,
            self.learner.config(),
        )
    }
}

/// The augmented ODE's right-hand side: through the critic law's stack model when it keeps
/// one (the same rates up to rounding), else [`OnlineLearner::derivative`].
fn derivative(
    learner: &mut OnlineLearner<'_>,
    modelled: bool,
    t: Real,
    y: &[Real],
    dy: &mut [Real],
) {
    if modelled {
        learner.derivative_with_model(t, y, dy);
    } else {
        learner.derivative(t, y, dy);
    }
}

#[cfg(test)]
mod tests {
    use super::advance_past;

    /// The period-by-period sum of the schedule, for comparison.
    fn by_sum(mut next: f64, period: f64, t: f64) -> f64 {
        while next <= t {
            next += period;
        }
        next
    }

    #[test]
    fn a_schedule_a_few_periods_behind_advances_as_the_sum_does() {
        for (next, period, t) in [
            (0.0, 0.1, 0.0),
            (0.1, 0.1, 0.1),
            (0.2, 0.1, 0.45),
            (0.0, 0.002, 0.0069),
        ] {
            let mut n = next;
            advance_past(&mut n, period, t);
            assert_eq!(
                n.to_bits(),
                by_sum(next, period, t).to_bits(),
                "{next} {period} {t}"
            );
        }
    }

    #[test]
    fn a_schedule_far_behind_jumps_to_the_grid_after_t() {
        // 1e6 periods behind: the first grid time after t, to rounding of the product.
        let mut n = 0.0;
        advance_past(&mut n, 1e-6, 1.0);
        assert!(n > 1.0 && n <= 1.0 + 1e-6 + 1e-15, "{n}");
        // A period below the resolution of t (0.4 + 1e-300 == 0.4) still gets past it.
        for t in [0.4, 0.0, -0.25, 1e300] {
            let mut n = t - 1.0e-3;
            advance_past(&mut n, 1e-300, t);
            assert!(n > t, "{t}: {n}");
        }
    }
}
