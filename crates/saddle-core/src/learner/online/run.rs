//! [`OnlineRun`]: Algorithm 2 run to a horizon on a known system, and its outcome.
//!
//! The run owns the integration (fixed-step RK4, or Dormand-Prince between the schedule's
//! instants) and the stopping tests; the schedule and the tuning ODE are the
//! [`LearnerDriver`]'s, the same as in any other loop. Divergence and non-convergence are
//! statuses ([`RunStatus`]) with diagnostics, never errors.

use alloc::vec::Vec;

use super::super::config::LearnerConfig;
use super::super::driver::LearnerDriver;
use super::super::problem::Problem;
use super::OnlineLearner;
use crate::check::FieldError;
use crate::integrate::Dopri5Settings;
use crate::math::{DVector, Real};

/// Why a run was stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DivergenceReason {
    /// A state or weight became NaN or infinite.
    NonFinite,
    /// A state exceeded `criteria.state_limit`.
    StateRunaway,
    /// A weight exceeded `criteria.weight_limit`.
    WeightRunaway,
}

/// Numerical outcome of a run (a status, never a panic).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunStatus {
    /// Weights settled and the HJI residual is below tolerance.
    Converged,
    /// Stopped at time `t`.
    Diverged {
        /// Time of detection, s.
        t: Real,
        /// What ran away.
        reason: DivergenceReason,
    },
    /// Ran to the end without meeting the convergence criteria.
    NotConverged,
}

/// Diagnostics at the end of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    /// Final time, s.
    pub t_end: Real,
    /// RMS over the stack of the normalised Bellman residual of the greedy pair, the HJI
    /// equation's residual ([`OnlineLearner::hji_residual`]).
    pub hji_residual: Real,
    /// `‖W(T) - W(T - window)‖ / ‖W(T)‖`.
    pub weight_change: Real,
    /// Points in the stack.
    pub stack_len: usize,
    /// Rank of the stack's selection vectors: persistence of excitation (Theorem 1's rank
    /// condition) needs it to be `L`.
    pub stack_rank: usize,
    /// Smallest singular value of the stack matrix (the excitation level).
    pub sigma_min: Real,
    /// Condition number `σ_max / σ_min` of the stack matrix.
    pub condition: Real,
    /// The stack was persistently exciting at the end: rank `L` and condition at most
    /// [`MAX_STACK_CONDITION`](super::MAX_STACK_CONDITION)
    /// ([`OnlineLearner::persistently_exciting`]).
    pub persistently_exciting: bool,
    /// Ridge of the last least-squares / value-iteration factorisation.
    pub ridge: Real,
    /// The critic was held at the end ([`OnlineLearner::critic_held`]).
    pub critic_held: bool,
    /// Updates at which the critic was held ([`OnlineLearner::held_updates`]).
    pub held_updates: usize,
    /// Least-squares targets rejected by the value-sign guard
    /// ([`OnlineLearner::rejected_targets`]).
    pub rejected_targets: usize,
}

/// Result of [`OnlineRun::run`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Outcome.
    pub status: RunStatus,
    /// Initial critic weights (as drawn).
    pub initial_critic: Vec<Real>,
    /// Final critic weights `W_c`.
    pub critic: Vec<Real>,
    /// Final operator actor weights (empty for greedy actors).
    pub operator: Vec<Real>,
    /// Final adversary actor weights (empty for greedy actors or `p = 0`).
    pub adversary: Vec<Real>,
    /// Final state.
    pub state: Vec<Real>,
    /// Diagnostics.
    pub diagnostics: Diagnostics,
}

/// How [`OnlineRun`] integrates the augmented state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integration {
    /// Fixed-step RK4 with step `cfg.run.step`.
    Rk4,
    /// Adaptive Dormand-Prince 5(4) with these settings. Each interval between two of the
    /// schedule's instants (stack offers, least-squares targets, the end of exploration,
    /// the start of the final convergence window) is integrated on its own: the
    /// right-hand side jumps at those instants (a new stack point, a new target, the probe
    /// switched off), and a step across a jump would be rejected until it shrinks onto it.
    Dopri5(Dopri5Settings),
}

impl Integration {
    /// [`Integration::Dopri5`] with `rtol = 1e-6`, `atol = 1e-9` (Hairer's defaults) and
    /// the step carried over between intervals. The tolerances bound the error of the
    /// transient only: the weights' limit is the flow's equilibrium (eq. 31 zero over the
    /// stack in the least-squares sense), which no integration error moves, and the
    /// benchmark answers are reached to the same digits as with RK4 at 5 ms.
    pub fn adaptive() -> Self {
        Self::Dopri5(Dopri5Settings {
            warm_start: true,
            ..Dopri5Settings::with_tolerances(1e-10, 1e-12)
        })
    }
}

/// When [`OnlineRun`] ends (before the horizon only on divergence, or on convergence if
/// asked).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Run to `cfg.run.duration`; the convergence criteria are checked at the end.
    Horizon,
    /// Also stop at the first stack period `t` at which the run has converged: `t` is at
    /// least one criteria window in, the critic is not held
    /// ([`OnlineLearner::critic_held`]), `‖W(t) - W(t - window)‖ <= settle_tol ‖W(t)‖`, and
    /// the stack's HJI residual is at most `residual_tol` ([`Criteria`](crate::learner::Criteria)):
    /// the test applied at the horizon, applied every `cfg.stack.period`.
    Converged,
}

/// Integrates the augmented state over `cfg.run.duration` (fixed-step RK4 unless
/// [`with_integration`](Self::with_integration) says otherwise), sampling the stack every
/// `cfg.stack.period` and recomputing LS targets every LS period, on the schedule of the
/// [`LearnerDriver`].
pub struct OnlineRun<'a> {
    pub(super) driver: LearnerDriver<'a>,
    integration: Integration,
    stop: Stop,
}

/// Weights at past checkpoints, for the settle test of [`Stop::Converged`].
struct SettleHistory {
    points: alloc::collections::VecDeque<(Real, Vec<Real>)>,
}

impl SettleHistory {
    /// Records `w` at `t` and returns the oldest recorded weights at least `window`
    /// before `t` (dropping older ones), if any.
    fn push(&mut self, t: Real, w: &[Real], window: Real, eps: Real) -> Option<&[Real]> {
        let mut v = if self.points.len() > 1 && self.points[1].0 <= t - window + eps {
            self.points.pop_front().map(|(_, v)| v).unwrap_or_default()
        } else {
            Vec::new()
        };
        while self.points.len() > 1 && self.points[1].0 <= t - window + eps {
            self.points.pop_front();
        }
        v.clear();
        v.extend_from_slice(w);
        self.points.push_back((t, v));
        match self.points.front() {
            Some((t0, w0)) if *t0 <= t - window + eps => Some(w0),
            _ => None,
        }
    }
}

/// `‖w - w0‖ / ‖w‖`.
pub(super) fn relative_change(w0: &[Real], w: &[Real]) -> Real {
    let d: Real = w0.iter().zip(w).map(|(a, b)| (a - b) * (a - b)).sum();
    let nw: Real = w.iter().map(|v| v * v).sum();
    libm::sqrt(d / nw)
}

impl<'a> OnlineRun<'a> {
    /// Builds the learner, draws the initial weights and fills the off-trajectory stack.
    /// Fixed-step RK4 to the horizon; see [`with_integration`](Self::with_integration) and
    /// [`with_stop`](Self::with_stop).
    pub fn new(pb: Problem<'a>, cfg: LearnerConfig, x0: &[Real]) -> Result<Self, FieldError> {
        Ok(Self {
            driver: LearnerDriver::new(pb, cfg, x0)?,
            integration: Integration::Rk4,
            stop: Stop::Horizon,
        })
    }

    /// Chooses the integrator; an invalid [`Dopri5Settings`] is an error naming its field.
    pub fn with_integration(mut self, integration: Integration) -> Result<Self, FieldError> {
        if let Integration::Dopri5(s) = &integration {
            s.validate()?;
        }
        self.integration = integration;
        Ok(self)
    }

    /// Chooses when the run ends.
    pub fn with_stop(mut self, stop: Stop) -> Self {
        self.stop = stop;
        self
    }

    /// The learner (e.g. to inspect the stack).
    pub fn learner(&self) -> &OnlineLearner<'a> {
        self.driver.learner()
    }

    /// Runs to the end (or to divergence, or to convergence with [`Stop::Converged`]) and
    /// reports.
    pub fn run(self) -> RunReport {
        self.run_observed(|_, _| {})
    }

    /// The [`Stop::Converged`] test at a checkpoint `t`: `Some((weight change, HJI
    /// residual))` when it passes.
    fn converged_at(
        &mut self,
        history: &mut SettleHistory,
        t: Real,
        eps: Real,
    ) -> Option<(Real, Real)> {
        let crit = self.driver.learner().config().criteria;
        let w0 = history.push(t, self.driver.critic(), crit.window, eps)?;
        if self.driver.learner().critic_held() {
            return None;
        }
        let change = relative_change(w0, self.driver.critic());
        // A NaN change (non-finite weights) fails the test too.
        if change.is_nan() || change > crit.settle_tol {
            return None;
        }
        let hji = {
            let (learner, y) = self.driver.learner_and_state();
            learner.hji_residual(y)
        };
        (hji <= crit.residual_tol).then_some((change, hji))
    }

    /// As [`OnlineRun::run`], calling `observe(t, y)` with the augmented state after every
    /// step (RK4) or interval (Dopri5), and once at `t = 0`: the hook for logs and metrics.
    pub fn run_observed(mut self, mut observe: impl FnMut(Real, &[Real])) -> RunReport {
        let cfg = self.driver.learner().config().clone();
        let lay = self.driver.learner().layout();
        let duration = cfg.run.duration;
        let period = cfg.stack.period;
        let window_start = duration - cfg.criteria.window;
        let mut w_window: Option<Vec<Real>> = None;
        let mut history = SettleHistory {
            points: alloc::collections::VecDeque::new(),
        };
        let mut early: Option<(Real, Real)> = None;
        let mut status = RunStatus::NotConverged;
        let mut t = 0.0;
        observe(0.0, self.driver.state());
        match self.integration {
            Integration::Rk4 => {
                let h = cfg.run.step;
                let steps = libm::ceil(duration / h - 1e-9) as usize;
                let eps = 1e-9 * h;
                let mut next_check = 0.0;
                for k in 0..steps {
                    t = k as Real * h;
                    if w_window.is_none() && t >= window_start - eps {
                        w_window = Some(self.driver.critic().to_vec());
                    }
                    if self.stop == Stop::Converged && t >= next_check - eps {
                        while next_check <= t + eps {
                            next_check += period;
                        }
                        early = self.converged_at(&mut history, t, eps);
                        if early.is_some() {
                            break;
                        }
                    }
                    self.driver.advance(t, h);
                    t = (k + 1) as Real * h;
                    observe(t, self.driver.state());
                    if let Some(reason) = self.driver.runaway() {
                        status = RunStatus::Diverged { t, reason };
                        break;
                    }
                }
            }
            Integration::Dopri5(settings) => {
                let mut dp = crate::integrate::Dopri5::new(
                    &DVector::from_column_slice(self.driver.state()),
                    settings,
                )
                .expect("settings validated by with_integration");
                let eps = 1e-9 * period;
                let explore_end = cfg.exploration.until;
                let mut next_check = 0.0;
                while t < duration - eps {
                    if w_window.is_none() && t >= window_start - eps {
                        w_window = Some(self.driver.critic().to_vec());
                    }
                    self.driver.schedule(t, period, true);
                    if self.stop == Stop::Converged && t >= next_check - eps {
                        while next_check <= t + eps {
                            next_check += period;
                        }
                        early = self.converged_at(&mut history, t, eps);
                        if early.is_some() {
                            break;
                        }
                    }
                    let mut t1 = self.driver.next_due().min(duration);
                    for edge in [explore_end, window_start] {
                        if edge > t + eps && edge < t1 {
                            t1 = edge;
                        }
                    }
                    let rep = self.driver.integrate(&mut dp, t, t1);
                    if !rep.is_success() {
                        // The step size collapsed or the solution overflowed: the run
                        // blew up inside the interval.
                        t = rep.t;
                        let reason = self.driver.runaway().unwrap_or(DivergenceReason::NonFinite);
                        status = RunStatus::Diverged { t, reason };
                        break;
                    }
                    t = t1;
                    observe(t, self.driver.state());
                    if let Some(reason) = self.driver.runaway() {
                        status = RunStatus::Diverged { t, reason };
                        break;
                    }
                }
            }
        }
        let critic = self.driver.critic().to_vec();
        let (hji, weight_change) = match early {
            Some((change, hji)) => {
                status = RunStatus::Converged;
                (hji, change)
            }
            None => {
                let hji = {
                    let (learner, y) = self.driver.learner_and_state();
                    learner.hji_residual(y)
                };
                let change = match &w_window {
                    Some(w0) => relative_change(w0, &critic),
                    None => Real::INFINITY,
                };
                (hji, change)
            }
        };
        if status == RunStatus::NotConverged
            && weight_change <= cfg.criteria.settle_tol
            && hji <= cfg.criteria.residual_tol
        {
            status = RunStatus::Converged;
        }
        let learner = self.driver.learner();
        let st = learner.stack();
        let y = lay.split(self.driver.state());
        let diagnostics = Diagnostics {
            t_end: t,
            hji_residual: hji,
            weight_change,
            stack_len: st.len(),
            stack_rank: st.rank(),
            sigma_min: st.sigma_min(),
            condition: st.sigma_max() / st.sigma_min(),
            persistently_exciting: learner.persistently_exciting(),
            ridge: learner.factor_info().ridge,
            critic_held: learner.critic_held(),
            held_updates: learner.held_updates(),
            rejected_targets: learner.rejected_targets(),
        };
        RunReport {
            status,
            initial_critic: self.driver.initial_critic().to_vec(),
            critic,
            operator: y.wu.to_vec(),
            adversary: y.wd.to_vec(),
            state: y.x.to_vec(),
            diagnostics,
        }
    }
}

/// A non-finite value, a state beyond `criteria.state_limit` or a weight beyond
/// `criteria.weight_limit` in the augmented state `y` (its first `n` entries the state).
pub(crate) fn runaway(y: &[Real], n: usize, cfg: &LearnerConfig) -> Option<DivergenceReason> {
    if y.iter().any(|v| !v.is_finite()) {
        return Some(DivergenceReason::NonFinite);
    }
    if y[..n].iter().any(|v| v.abs() > cfg.criteria.state_limit) {
        return Some(DivergenceReason::StateRunaway);
    }
    if y[n..].iter().any(|v| v.abs() > cfg.criteria.weight_limit) {
        return Some(DivergenceReason::WeightRunaway);
    }
    None
}
