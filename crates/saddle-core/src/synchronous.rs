//! Synchronous policy iteration: the online actor-critic of Vamvoudakis & Lewis, "Online
//! actor-critic algorithm to solve the continuous-time infinite horizon optimal control
//! problem", Automatica 46 (2010) 878-888 (Theorem 2), with the disturbance network of
//! Vamvoudakis & Lewis, "Online solution of nonlinear two-player zero-sum games using
//! synchronous policy iteration", Int. J. Robust Nonlinear Control (2012).
//!
//! Unlike the [`learner`](crate::learner) (least-squares or value-iteration critic over a
//! replay stack, greedy actors), this is gradient descent at the current state only, with
//! separate actor weights that follow the critic through their own tuning law. For
//! `x' = f + g u + k d`, critic `V̂ = W1ᵀφ(x)`, actor `u = -½ R⁻¹ gᵀ∇φᵀ W2` and (zero-sum)
//! disturbance `d = (1/2γ²) kᵀ∇φᵀ W3`:
//!
//! ```text
//!   σ   = ∇φ (f + g u + k d),   σ̄ = σ / m_s,   m_s = σᵀσ + 1
//!   e   = σᵀW1 + Q(x) + uᵀRu - γ²|d|²                       (Bellman / HJI residual)
//!   Ẇ1 = -a1 σ̄ / m_s · e                                   (critic, normalised gradient)
//!   Ẇ2 = -a2 { T2 - ¼ D1 W2 (σ̄ᵀ/m_s) W1 }                  (actor, D1 = ∇φ g R⁻¹ gᵀ ∇φᵀ)
//!   Ẇ3 = -a3 { T3 + (1/4γ²) E1 W3 (σ̄ᵀ/m_s) W1 }            (2012, E1 = ∇φ k kᵀ ∇φᵀ)
//! ```
//!
//! integrated together with the plant as one ODE `[x; W1; W2; W3]` (adaptive Dopri5 by
//! default, fixed-step RK4 selectable: [`SyncIntegrator`]), while a probing signal
//! ([`SyncProbeForm`]) is added to the applied input for persistence of excitation and
//! switched off at [`SyncSettings::probe`]`.until`.
//!
//! # Persistence of excitation
//! The critic law is normalised gradient descent on the linear regression `e = σᵀW1 + r`,
//! so near the answer its error decays at a rate set by `a1` times the smallest eigenvalue
//! of `∫ σσᵀ/m_s² dt` over a window ([`SyncLearner::regressor`] gives `σ` and `m_s`). The
//! normalisation makes that level depend on the probe's amplitude, not only on its
//! spectrum: `|σ|²/m_s²` is largest at `|σ| = 1`, so the instants that count move with the
//! amplitude. On the F-16 example (one input entering the actuator state `x3`, `x1, x2`
//! driven only through it) the level is what limits the method; measured over amplitudes
//! 1, 3, 10, 20 and 37 of the [`SyncProbeForm::PowerSines`] probe it is highest at 20
//! (DESIGN.md §16 gives the levels of each probe tried).
//!
//! # What was used, and where it is ours
//! The papers' text was not at hand when this module was written; the laws above are the
//! Theorem's published form as recalled: critic normalised by `(σᵀσ + 1)²`, actor with a
//! robustifying term and the `D1` cross term. The robustifying term `T2` comes in two
//! readings ([`ActorLaw`]):
//! - [`ActorLaw::Printed`], `T2 = F2 W2 - F1 σ̄ᵀW1` with `F1` an `L`-vector (`f1·1`) and
//!   `F2 = f2·I`, as recalled. Nothing in it carries the direction of `W1`: measured with
//!   the defaults otherwise, no seed of either 2010 example converges (0/10 on both: on
//!   the F-16 example `W2` ends about 0, an actor-critic gap of 1; the nonlinear runs
//!   diverge within 8 s);
//! - [`ActorLaw::Tracking`] (the default), `T2 = F2 W2 - F1 W1` with `F1 = f1·I`, the
//!   reading in which the actor can follow the critic (the papers' figures, as recalled,
//!   show actor and critic weights converging together). A public MATLAB re-implementation
//!   of the 2010 examples remarks that the authors' code tunes the actor with
//!   `F2 W2 - F2 W1`, this reading with `f1 = f2`.
//!
//! `T3` is the same with `f3, f4`. The residual uses the actor's own input `u` (without the
//! probe) in `σ` and `r`, so that `W1` is tuned toward the value of the current actor at
//! whatever state the probed trajectory visits: at `W1 = W2 = W*` the critic is at rest
//! exactly. The `D1` term does not vanish there; the tracking gain keeps the actor's offset
//! it causes at `O(1/f2)`. The default gains, probe amplitude and horizon
//! ([`SyncSettings::default`]) are ours, chosen by measurement, and documented there; the
//! probe's waveform ([`SyncProbeForm::PowerSines`]) is the one of the Vamvoudakis-Lewis
//! simulations as recalled.
//!
//! Allocation: [`SyncLearner::new`] sizes every buffer; [`SyncLearner::derivative`] and
//! the integrator steps of [`SyncLearner::run`] never touch the heap.

// Index loops mirror the subscripts of the equations they implement.
#![allow(clippy::needless_range_loop)]

use alloc::vec;
use alloc::vec::Vec;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::basis::Basis;
use crate::check::{self, FieldError};
use crate::integrate::{Dopri5, Dopri5Settings, Dopri5Status, Rk4};
use crate::learner::exploration::Probe;
use crate::learner::{Exploration, StateCost};
use crate::math::{DMatrix, DVector, Real};
use crate::system::DynSystem;

/// Gains, probe, horizon and outcome tests of a synchronous run.
#[derive(Clone, Debug, PartialEq)]
pub struct SyncSettings {
    /// Critic rate `a1`.
    pub a1: Real,
    /// Actor rate `a2`.
    pub a2: Real,
    /// Disturbance rate `a3` (zero-sum problems).
    pub a3: Real,
    /// Actor robustifying gain `F1 = f1·1`.
    pub f1: Real,
    /// Actor robustifying gain `F2 = f2·I`.
    pub f2: Real,
    /// Disturbance robustifying gain `F3 = f3·1`.
    pub f3: Real,
    /// Disturbance robustifying gain `F4 = f4·I`.
    pub f4: Real,
    /// Which robustifying term the actor (and disturbance) laws use.
    pub actor: ActorLaw,
    /// Probing signal added to the applied input, off from `probe.until`: its amplitude and
    /// switch-off time, and (for [`SyncProbeForm::Sines`]) its seeded terms.
    pub probe: Exploration,
    /// The waveform of the probe.
    pub probe_form: SyncProbeForm,
    /// Horizon (s).
    pub duration: Real,
    /// How `[x; W1; W2; W3]` is integrated.
    pub integrator: SyncIntegrator,
    /// RK4 step (s); with [`SyncIntegrator::Dopri5`], the interval at which the run is
    /// checked for divergence (the adaptive steps are not bounded by it).
    pub step: Real,
    /// Initial weights `W1, W2, W3` are drawn from `U[init_low, init_high]`.
    pub init_low: Real,
    /// Upper end of the initial-weight interval.
    pub init_high: Real,
    /// Length of the settle window that ends when the probe stops (or at the horizon).
    pub window: Real,
    /// Converged needs `‖W1(t) - W1(t - window)‖ <= settle_tol ‖W1(t)‖` at that instant.
    pub settle_tol: Real,
    /// ... and the actor within `gap_tol ‖W1‖` of the critic at the horizon.
    pub gap_tol: Real,
    /// Diverged when any state or weight exceeds this magnitude (or is not finite).
    pub divergence_bound: Real,
    /// Seed of the initial weights and of the probe.
    pub seed: u64,
}

impl Default for SyncSettings {
    /// Ours, chosen by measurement on the 2010 examples (DESIGN.md §16 lists what was tried
    /// and what each setting reached): the tracking term ([`ActorLaw::Tracking`]) with
    /// `f1 = f2 = f3 = f4 = 10`, `a2 = a3 = 1` (actor slower than critic), `a1 = 1000`;
    /// the Vamvoudakis-Lewis probe form ([`SyncProbeForm::PowerSines`]) at amplitude 20
    /// for 500 s (on the F-16 example it maximised the excitation level over amplitudes
    /// 1-37), a 550 s horizon; Dopri5 at `rtol = 1e-6`, `atol = 1e-9`, checked every
    /// 0.1 s (RK4 at 20 ms needs `a1 h / 4 < 2.78`, i.e. `a1 < 556`, and diverges at
    /// `a1 = 1000`); `U[0,1]` starts (as the authors' code draws them); a 20 s settle
    /// window.
    fn default() -> Self {
        Self {
            a1: 1000.0,
            a2: 1.0,
            a3: 1.0,
            f1: 10.0,
            f2: 10.0,
            f3: 10.0,
            f4: 10.0,
            actor: ActorLaw::Tracking,
            probe: Exploration {
                amplitude: 20.0,
                terms: 8,
                freq_min: 0.1,
                freq_max: 3.0,
                until: 500.0,
            },
            probe_form: SyncProbeForm::PowerSines,
            duration: 550.0,
            integrator: SyncIntegrator::Dopri5 {
                rtol: 1e-6,
                atol: 1e-9,
            },
            step: 0.1,
            init_low: 0.0,
            init_high: 1.0,
            window: 20.0,
            settle_tol: 1e-3,
            gap_tol: 1e-2,
            divergence_bound: 1e6,
            seed: 0,
        }
    }
}

impl SyncSettings {
    /// Checks every field; the error names it (`a1`, `probe.until`, ...).
    pub fn validate(&self) -> Result<(), FieldError> {
        check::positive("a1", self.a1)?;
        check::positive("a2", self.a2)?;
        check::positive("a3", self.a3)?;
        check::non_negative("f1", self.f1)?;
        check::non_negative("f2", self.f2)?;
        check::non_negative("f3", self.f3)?;
        check::non_negative("f4", self.f4)?;
        check::non_negative("probe.amplitude", self.probe.amplitude)?;
        if self.probe.terms == 0 || self.probe.terms > crate::learner::MAX_EXPLORATION_TERMS {
            return Err(FieldError::invalid(
                "probe.terms",
                "must be between 1 and 10000",
            ));
        }
        check::non_negative("probe.freq_min", self.probe.freq_min)?;
        check::finite("probe.freq_max", self.probe.freq_max)?;
        if self.probe.freq_max < self.probe.freq_min {
            return Err(FieldError::invalid(
                "probe.freq_max",
                "must be >= probe.freq_min",
            ));
        }
        check::non_negative("probe.until", self.probe.until)?;
        check::positive("duration", self.duration)?;
        if let SyncIntegrator::Dopri5 { rtol, atol } = self.integrator {
            dopri5_settings(rtol, atol).validate().map_err(|e| {
                let field = alloc::format!("integrator.{}", e.field);
                e.renamed(field)
            })?;
        }
        check::positive("step", self.step)?;
        if self.step > self.duration {
            return Err(FieldError::invalid("step", "must not exceed duration"));
        }
        check::finite("init_low", self.init_low)?;
        check::finite("init_high", self.init_high)?;
        if self.init_high < self.init_low {
            return Err(FieldError::invalid("init_high", "must be >= init_low"));
        }
        check::positive("window", self.window)?;
        check::positive("settle_tol", self.settle_tol)?;
        check::positive("gap_tol", self.gap_tol)?;
        check::positive("divergence_bound", self.divergence_bound)?;
        Ok(())
    }
}

/// The waveform of the probing signal `n(t)` added to the applied input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SyncProbeForm {
    /// `(amplitude/terms) Σ sin(ω_q t + φ_q)` per channel, frequencies and phases drawn from
    /// the seed (the learner's [`Probe`]): zero mean, `|n| <= amplitude`.
    Sines,
    /// `amplitude · s(t)` on every channel, with the sum of powers of sinusoids used in the
    /// Vamvoudakis-Lewis simulations (as recalled):
    ///
    /// ```text
    ///   s(t) = sin²(t)cos(t) + sin²(2t)cos(0.1t) + sin²(-1.2t)cos(0.5t) + sin⁵(t)
    ///        + sin²(1.12t) + cos(2.4t)sin³(2.4t)
    /// ```
    ///
    /// Its products of harmonics put lines from 0.1 to 9.6 rad/s, with a mean of ½ (from
    /// `sin²(1.12t)`) and slow lines at 0.1 and 0.5 rad/s; `|s| <= 6`. Deterministic (no
    /// draw): seeds differ only in the initial weights.
    PowerSines,
}

impl SyncProbeForm {
    /// `s(t)` of [`SyncProbeForm::PowerSines`].
    pub fn power_sines(t: Real) -> Real {
        let (s1, s2, s12, s24) = (
            libm::sin(t),
            libm::sin(2.0 * t),
            libm::sin(-1.2 * t),
            libm::sin(2.4 * t),
        );
        let s112 = libm::sin(1.12 * t);
        s1 * s1 * libm::cos(t)
            + s2 * s2 * libm::cos(0.1 * t)
            + s12 * s12 * libm::cos(0.5 * t)
            + s1 * s1 * s1 * s1 * s1
            + s112 * s112
            + libm::cos(2.4 * t) * s24 * s24 * s24
    }
}

/// The integrator of the augmented ODE `[x; W1; W2; W3]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SyncIntegrator {
    /// Fixed-step RK4 at [`SyncSettings::step`]: stable for the critic's fastest rate
    /// `a1 max(σᵀσ/m_s²) = a1/4` only while `a1 h / 4 < 2.78`.
    Rk4,
    /// Adaptive Dormand-Prince 5(4) ([`Dopri5`]) with these tolerances, the kind of solver
    /// (`ode45`) the authors' code integrates with; it takes any `a1` at the cost of steps,
    /// at most [`DOPRI5_MAX_STEPS`] per check interval [`SyncSettings::step`].
    Dopri5 {
        /// Relative tolerance.
        rtol: Real,
        /// Absolute tolerance.
        atol: Real,
    },
}

/// Attempted Dopri5 steps allowed per check interval ([`SyncSettings::step`]) before the
/// run ends as [`SyncDivergence::Stalled`]: the critic's stiffness `a1/4` asks for steps of
/// about `2.8 / (a1/4)`, ten per 0.1 s at the default `a1`; ten thousand per interval is a
/// flow blowing up or too stiff to resolve in reasonable time.
pub const DOPRI5_MAX_STEPS: usize = 10_000;

/// The Dopri5 settings of a run: the tolerances, [`DOPRI5_MAX_STEPS`], and each check
/// interval starting from the step the previous one proposed.
fn dopri5_settings(rtol: Real, atol: Real) -> Dopri5Settings {
    Dopri5Settings {
        warm_start: true,
        max_steps: DOPRI5_MAX_STEPS,
        ..Dopri5Settings::with_tolerances(rtol, atol)
    }
}

/// The robustifying term of the actor law.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActorLaw {
    /// `F2 W2 - F1 σ̄ᵀW1` with `F1 = f1·1`: Theorem 2 as recalled (module docs).
    Printed,
    /// `F2 W2 - F1 W1` with `F1 = f1·I`, `F2 = f2·I`: the actor follows the critic.
    Tracking,
}

/// The optimal-control problem (2010) or zero-sum game (2012) the method solves.
#[derive(Clone, Copy)]
pub struct SyncProblem<'a> {
    /// `x' = f + g u + k d`; `p = 0` for the 2010 single-player problem.
    pub system: &'a (dyn DynSystem + Sync),
    /// Critic (and actor) activations `φ`.
    pub basis: &'a (dyn Basis + Sync),
    /// `Q(x)`.
    pub state_cost: &'a (dyn StateCost + Sync),
    /// `R` of `uᵀRu` (`m x m`, symmetric positive definite).
    pub r: &'a DMatrix<Real>,
    /// `γ` (used when `p > 0`).
    pub gamma: Real,
}

/// Misuse: a setting or a dimension that does not fit.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SyncError {
    /// A setting is out of range.
    #[error(transparent)]
    Field(#[from] FieldError),
    /// Dimensions disagree.
    #[error("{what} has size {got}, expected {expected}")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// Its size.
        got: usize,
        /// The expected size.
        expected: usize,
    },
    /// `R` is not symmetric positive definite.
    #[error("R must be symmetric positive definite")]
    RNotPositiveDefinite,
}

/// Why a run counts as diverged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SyncDivergence {
    /// A state or weight became NaN or infinite.
    NonFinite,
    /// A state or weight exceeded [`SyncSettings::divergence_bound`].
    Bound,
    /// The adaptive integrator could not advance (its step collapsed or its step budget
    /// ran out): the flow is too stiff for the tolerances.
    Stalled,
}

/// The outcome of a run: a value, not an error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SyncStatus {
    /// The critic settled while excited and the actor agrees with it.
    Converged,
    /// Finite, but the settle or the agreement test failed.
    NotConverged,
    /// Blew up at time `t`.
    Diverged {
        /// Time (s).
        t: Real,
        /// Why.
        reason: SyncDivergence,
    },
}

/// What a run hands back.
#[derive(Clone, Debug, PartialEq)]
pub struct SyncReport {
    /// Outcome.
    pub status: SyncStatus,
    /// Final critic weights `W1`.
    pub critic: Vec<Real>,
    /// Final actor weights `W2`.
    pub actor: Vec<Real>,
    /// Final disturbance weights `W3` (empty for `p = 0`).
    pub disturbance: Vec<Real>,
    /// Initial `W1`.
    pub initial_critic: Vec<Real>,
    /// Initial `W2`.
    pub initial_actor: Vec<Real>,
    /// Final state.
    pub state: Vec<Real>,
    /// Time the run ended (the horizon, or the divergence).
    pub t_end: Real,
    /// `‖W1(t) - W1(t - window)‖ / ‖W1(t)‖` at the end of the settle window.
    pub weight_change: Real,
    /// `‖W2 - W1‖ / ‖W1‖` at the end.
    pub actor_gap: Real,
}

/// The synchronous learner: problem, settings, `R⁻¹`, the probe and every buffer.
pub struct SyncLearner<'a> {
    problem: SyncProblem<'a>,
    settings: SyncSettings,
    rinv: DMatrix<Real>,
    probe: Probe,
    n: usize,
    m: usize,
    p: usize,
    l: usize,
    f: Vec<Real>,
    g: Vec<Real>,
    k: Vec<Real>,
    jac: Vec<Real>,
    grad: Vec<Real>,
    gtv: Vec<Real>,
    u: Vec<Real>,
    d: Vec<Real>,
    applied: Vec<Real>,
    xdot: Vec<Real>,
    sigma: Vec<Real>,
    /// `∇φ g` (`L x m`, row-major) and `∇φ k` (`L x p`).
    jg: Vec<Real>,
    jk: Vec<Real>,
    initial: DVector<Real>,
    /// The adaptive integrator's buffers, sized here ([`SyncIntegrator::Dopri5`]).
    dopri: Option<Dopri5<DVector<Real>>>,
}

impl<'a> SyncLearner<'a> {
    /// Checks and sizes everything, draws `W1, W2, W3` from `U[init_low, init_high]` (in
    /// that order) and then the probe, from `settings.seed`.
    pub fn new(
        problem: SyncProblem<'a>,
        settings: SyncSettings,
        x0: &[Real],
    ) -> Result<Self, SyncError> {
        settings.validate()?;
        let sys = problem.system;
        let (n, m, p) = (sys.n(), sys.m(), sys.p());
        let l = problem.basis.len();
        let dim = |what, got, expected| {
            if got == expected {
                Ok(())
            } else {
                Err(SyncError::Dimension {
                    what,
                    got,
                    expected,
                })
            }
        };
        dim("basis.dim", problem.basis.dim(), n)?;
        dim("x0", x0.len(), n)?;
        dim("R rows", problem.r.nrows(), m)?;
        dim("R columns", problem.r.ncols(), m)?;
        if l == 0 {
            return Err(SyncError::Dimension {
                what: "basis.len",
                got: 0,
                expected: 1,
            });
        }
        check::finite_all("x0", x0)?;
        if p > 0 {
            check::positive("gamma", problem.gamma)?;
        }
        let r = problem.r;
        if (r - r.transpose()).amax() > 1e-12 * r.amax().max(1.0) {
            return Err(SyncError::RNotPositiveDefinite);
        }
        let rinv = r
            .clone()
            .cholesky()
            .ok_or(SyncError::RNotPositiveDefinite)?
            .inverse();
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        let (lo, hi) = (settings.init_low, settings.init_high);
        let draw = |rng: &mut ChaCha8Rng| {
            if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            }
        };
        let len = n + l * if p > 0 { 3 } else { 2 };
        let mut initial = DVector::zeros(len);
        initial.as_mut_slice()[..n].copy_from_slice(x0);
        for v in initial.as_mut_slice()[n..].iter_mut() {
            *v = draw(&mut rng);
        }
        let probe = Probe::new(&settings.probe, m, &mut rng);
        let dopri = match settings.integrator {
            SyncIntegrator::Rk4 => None,
            // The settings were validated with the rest (validate, above).
            SyncIntegrator::Dopri5 { rtol, atol } => {
                Some(Dopri5::new(&initial, dopri5_settings(rtol, atol))?)
            }
        };
        Ok(Self {
            problem,
            settings,
            rinv,
            probe,
            n,
            m,
            p,
            l,
            f: vec![0.0; n],
            g: vec![0.0; n * m],
            k: vec![0.0; n * p],
            jac: vec![0.0; l * n],
            grad: vec![0.0; n],
            gtv: vec![0.0; m.max(p)],
            u: vec![0.0; m],
            d: vec![0.0; p],
            applied: vec![0.0; m],
            xdot: vec![0.0; n],
            sigma: vec![0.0; l],
            jg: vec![0.0; l * m],
            jk: vec![0.0; l * p],
            initial,
            dopri,
        })
    }

    /// The initial augmented state `[x0; W1; W2; W3]`.
    pub fn initial_state(&self) -> &DVector<Real> {
        &self.initial
    }

    /// The actor's input `u = -½ R⁻¹ gᵀ∇φᵀ W2` at `x` (no probe).
    pub fn actor_input(&mut self, x: &[Real], w2: &[Real], u: &mut [Real]) {
        self.problem
            .system
            .eval(x, &mut self.f, &mut self.g, &mut self.k);
        self.problem.basis.jacobian(x, &mut self.jac);
        self.policies(w2, &[]);
        u[..self.m].copy_from_slice(&self.u);
    }

    /// `∇V = ∇φᵀ w` into `grad`, then `u` from `W2` and (when `w3` is given) `d` from it.
    fn policies(&mut self, w2: &[Real], w3: &[Real]) {
        let (n, m, p, l) = (self.n, self.m, self.p, self.l);
        gradient(&self.jac, w2, n, l, &mut self.grad);
        for c in 0..m {
            self.gtv[c] = (0..n).map(|i| self.g[i + n * c] * self.grad[i]).sum();
        }
        for i in 0..m {
            self.u[i] = -0.5
                * (0..m)
                    .map(|j| self.rinv[(i, j)] * self.gtv[j])
                    .sum::<Real>();
        }
        if p > 0 && !w3.is_empty() {
            gradient(&self.jac, w3, n, l, &mut self.grad);
            let gain = 0.5 / (self.problem.gamma * self.problem.gamma);
            for c in 0..p {
                self.d[c] = gain
                    * (0..n)
                        .map(|i| self.k[i + n * c] * self.grad[i])
                        .sum::<Real>();
            }
        }
    }

    /// The critic's regressor `σ = ∇φ (f + g u + k d)` at time `t` and augmented state `y`,
    /// written to `sigma` (length `L`), with the right-hand side to `dy`; returns
    /// `m_s = σᵀσ + 1`. The critic law's persistence of excitation over a window is the
    /// smallest eigenvalue of `∫ σσᵀ/m_s² dt` over it. Allocation-free.
    pub fn regressor(&mut self, t: Real, y: &[Real], dy: &mut [Real], sigma: &mut [Real]) -> Real {
        self.derivative(t, y, dy);
        sigma[..self.l].copy_from_slice(&self.sigma);
        1.0 + self.sigma.iter().map(|v| v * v).sum::<Real>()
    }

    /// The right-hand side of `[x; W1; W2; W3]` at time `t` (module docs); allocation-free.
    pub fn derivative(&mut self, t: Real, y: &[Real], dy: &mut [Real]) {
        let (n, m, p, l) = (self.n, self.m, self.p, self.l);
        let x = &y[..n];
        let w1 = &y[n..n + l];
        let w2 = &y[n + l..n + 2 * l];
        let w3 = if p > 0 {
            &y[n + 2 * l..n + 3 * l]
        } else {
            &[][..]
        };
        self.problem
            .system
            .eval(x, &mut self.f, &mut self.g, &mut self.k);
        self.problem.basis.jacobian(x, &mut self.jac);
        self.policies(w2, w3);
        // ∇φ g and ∇φ k: the actor's D1 = (∇φ g) R⁻¹ (∇φ g)ᵀ and E1 = (∇φ k)(∇φ k)ᵀ.
        for i in 0..l {
            let row = &self.jac[i * n..(i + 1) * n];
            for c in 0..m {
                self.jg[i * m + c] = (0..n).map(|j| row[j] * self.g[j + n * c]).sum();
            }
            for c in 0..p {
                self.jk[i * p + c] = (0..n).map(|j| row[j] * self.k[j + n * c]).sum();
            }
        }
        // The policy's own flow f + g u + k d, for σ and the residual.
        for i in 0..n {
            let mut v = self.f[i];
            for c in 0..m {
                v += self.g[i + n * c] * self.u[c];
            }
            for c in 0..p {
                v += self.k[i + n * c] * self.d[c];
            }
            self.xdot[i] = v;
        }
        for i in 0..l {
            self.sigma[i] = (0..n).map(|j| self.jac[i * n + j] * self.xdot[j]).sum();
        }
        let ms = 1.0 + self.sigma.iter().map(|s| s * s).sum::<Real>();
        let sw1: Real = self.sigma.iter().zip(w1).map(|(s, w)| s * w).sum();
        let ur: Real = (0..m)
            .map(|i| {
                self.u[i]
                    * (0..m)
                        .map(|j| self.problem.r[(i, j)] * self.u[j])
                        .sum::<Real>()
            })
            .sum();
        let mut r = self.problem.state_cost.q(x) + ur;
        if p > 0 {
            r -= self.problem.gamma
                * self.problem.gamma
                * self.d.iter().map(|v| v * v).sum::<Real>();
        }
        let e = sw1 + r;
        let s = &self.settings;
        // Plant, driven by the probed input u + n(t).
        self.applied.copy_from_slice(&self.u);
        match s.probe_form {
            SyncProbeForm::Sines => self.probe.add(t, &mut self.applied),
            SyncProbeForm::PowerSines => {
                if s.probe.amplitude > 0.0 && t < s.probe.until {
                    let v = s.probe.amplitude * SyncProbeForm::power_sines(t);
                    self.applied.iter_mut().for_each(|a| *a += v);
                }
            }
        }
        for i in 0..n {
            let mut v = self.f[i];
            for c in 0..m {
                v += self.g[i + n * c] * self.applied[c];
            }
            for c in 0..p {
                v += self.k[i + n * c] * self.d[c];
            }
            dy[i] = v;
        }
        // Critic: Ẇ1 = -a1 σ/m_s² e.
        let crit = -s.a1 * e / (ms * ms);
        for i in 0..l {
            dy[n + i] = crit * self.sigma[i];
        }
        // σ̄ᵀW1 and (σ̄ᵀ/m_s) W1 = σᵀW1 / m_s².
        let sbar_w1 = sw1 / ms;
        let mbar_w1 = sw1 / (ms * ms);
        // Actor: Ẇ2 = -a2 {(F2 W2 - F1 σ̄ᵀW1) - ¼ D1 W2 (σ̄ᵀ/m_s) W1}, with
        // D1 W2 = (∇φ g) R⁻¹ (∇φ g)ᵀ W2 = (∇φ g) R⁻¹ gᵀ∇V2 = -2 (∇φ g) u.
        for i in 0..l {
            let d1w2: Real = -2.0 * (0..m).map(|c| self.jg[i * m + c] * self.u[c]).sum::<Real>();
            let robust = match s.actor {
                ActorLaw::Printed => s.f2 * w2[i] - s.f1 * sbar_w1,
                ActorLaw::Tracking => s.f2 * w2[i] - s.f1 * w1[i],
            };
            dy[n + l + i] = -s.a2 * (robust - 0.25 * d1w2 * mbar_w1);
        }
        // Disturbance (2012): Ẇ3 = -a3 {(F4 W3 - F3 σ̄ᵀW1) + (1/4γ²) E1 W3 (σ̄ᵀ/m_s) W1},
        // with E1 W3 = (∇φ k)(∇φ k)ᵀ W3 = (∇φ k) kᵀ∇V3 = 2γ² (∇φ k) d.
        if p > 0 {
            let g2 = self.problem.gamma * self.problem.gamma;
            for i in 0..l {
                let e1w3: Real =
                    2.0 * g2 * (0..p).map(|c| self.jk[i * p + c] * self.d[c]).sum::<Real>();
                let robust = match s.actor {
                    ActorLaw::Printed => s.f4 * w3[i] - s.f3 * sbar_w1,
                    ActorLaw::Tracking => s.f4 * w3[i] - s.f3 * w1[i],
                };
                dy[n + 2 * l + i] = -s.a3 * (robust + 0.25 / g2 * e1w3 * mbar_w1);
            }
        }
    }

    /// Integrates to the horizon ([`SyncSettings::integrator`]) and classifies the outcome
    /// ([`SyncStatus`]).
    pub fn run(mut self) -> SyncReport {
        let (n, l, p) = (self.n, self.l, self.p);
        let s = self.settings.clone();
        let mut y = self.initial.clone();
        let mut rk4 = Rk4::new(&y);
        let mut dopri = self.dopri.take();
        let steps = libm::ceil(s.duration / s.step) as usize;
        let h = s.duration / steps as Real;
        // The settle window ends when the probe stops (nothing is excited afterwards), or
        // at the horizon.
        let settle_end = s.probe.until.min(s.duration);
        let settle_start = (settle_end - s.window).max(0.0);
        let step_of = |t: Real| libm::round(t / h) as usize;
        let (i_start, i_end) = (step_of(settle_start), step_of(settle_end));
        let mut w_start = y.as_slice()[n..n + l].to_vec();
        let mut w_end = w_start.clone();
        let mut status = None;
        let mut t_end = s.duration;
        for i in 0..steps {
            if i == i_start {
                w_start.copy_from_slice(&y.as_slice()[n..n + l]);
            }
            if i == i_end {
                w_end.copy_from_slice(&y.as_slice()[n..n + l]);
            }
            let t = i as Real * h;
            let rhs = |t, y: &DVector<Real>, dy: &mut DVector<Real>| {
                self.derivative(t, y.as_slice(), dy.as_mut_slice())
            };
            let failed = match dopri.as_mut() {
                None => {
                    rk4.step(rhs, t, &mut y, h);
                    None
                }
                Some(dp) => match dp.integrate(rhs, t, &mut y, t + h).status {
                    Dopri5Status::Success => None,
                    Dopri5Status::NonFinite => Some(SyncDivergence::NonFinite),
                    Dopri5Status::MaxSteps | Dopri5Status::StepTooSmall => {
                        Some(SyncDivergence::Stalled)
                    }
                },
            };
            if let Some(reason) = failed.or_else(|| blown(y.as_slice(), s.divergence_bound)) {
                t_end = t + h;
                status = Some(SyncStatus::Diverged { t: t_end, reason });
                break;
            }
        }
        if i_end >= steps && status.is_none() {
            w_end.copy_from_slice(&y.as_slice()[n..n + l]);
        }
        let ys = y.as_slice();
        let critic = ys[n..n + l].to_vec();
        let actor = ys[n + l..n + 2 * l].to_vec();
        let disturbance = if p > 0 {
            ys[n + 2 * l..n + 3 * l].to_vec()
        } else {
            Vec::new()
        };
        let weight_change = norm_diff(&w_end, &w_start) / norm(&w_end);
        let actor_gap = norm_diff(&actor, &critic) / norm(&critic);
        let status = status.unwrap_or(if weight_change <= s.settle_tol && actor_gap <= s.gap_tol {
            SyncStatus::Converged
        } else {
            SyncStatus::NotConverged
        });
        let init = self.initial.as_slice();
        SyncReport {
            status,
            critic,
            actor,
            disturbance,
            initial_critic: init[n..n + l].to_vec(),
            initial_actor: init[n + l..n + 2 * l].to_vec(),
            state: ys[..n].to_vec(),
            t_end,
            weight_change,
            actor_gap,
        }
    }
}

/// `out = ∇φᵀ w` from the row-major Jacobian (`L x n`).
fn gradient(jac: &[Real], w: &[Real], n: usize, l: usize, out: &mut [Real]) {
    out[..n].fill(0.0);
    for i in 0..l {
        for j in 0..n {
            out[j] += w[i] * jac[i * n + j];
        }
    }
}

fn blown(y: &[Real], bound: Real) -> Option<SyncDivergence> {
    if y.iter().any(|v| !v.is_finite()) {
        Some(SyncDivergence::NonFinite)
    } else if y.iter().any(|v| v.abs() > bound) {
        Some(SyncDivergence::Bound)
    } else {
        None
    }
}

fn norm(a: &[Real]) -> Real {
    libm::sqrt(a.iter().map(|v| v * v).sum())
}

fn norm_diff(a: &[Real], b: &[Real]) -> Real {
    libm::sqrt(a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum())
}
