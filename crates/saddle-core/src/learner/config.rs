//! Learner configuration: every part of Algorithm 2 is selectable, with documented defaults
//! and one validation pass that names the offending field.

use alloc::vec::Vec;

use crate::check::{count, finite_all, non_negative, positive, FieldError, Problem};
use crate::math::Real;

/// Largest history stack (capacity or off-trajectory count) a configuration may ask for.
/// The stack stores `L` reals per point and its replacement scan keeps an `L x L`
/// decomposition, so 100 000 points is already gigabytes for a basis of a few hundred terms;
/// a larger count is a typo, not a design.
pub const MAX_STACK_POINTS: usize = 100_000;

/// Largest number of probing sinusoids per channel (each is evaluated every step).
pub const MAX_EXPLORATION_TERMS: usize = 10_000;

/// How the critic weights `W_c` are tuned.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
pub enum CriticLaw {
    /// The paper's normalised gradient law (35) over the current point and the stack:
    /// `Ẇ = -α Σ ρ_i (ρ_iᵀW + r_i) / (1 + ρ_iᵀρ_i)²`.
    Gradient,
    /// Least squares on the same weighted Bellman residuals,
    /// `W_ls = argmin Σ (ρ_iᵀW + r_i)² / (1 + ρ_iᵀρ_i)²`, applied as the relaxation flow
    /// `Ẇ = α (W_ls - W)`; `W_ls` is recomputed every `period` seconds. With re-evaluated
    /// replay and greedy actors this is a damped continuous policy iteration (Algorithm 1 with
    /// simultaneous operator/adversary updates, i.e. Newton's method on the HJI equation).
    LeastSquares {
        /// Seconds between two recomputations of `W_ls` (> 0).
        period: Real,
    },
    /// Value-iteration flow: `Ẇ = α argmin_δ Σ (φ(x_i)ᵀδ - e_H,i(W))²` with `e_H,i` the
    /// Hamiltonian (eq. 31) at the stack points under the current policies, i.e. the
    /// Galerkin projection of the forward Riccati/HJI equation `V̇ = H(x, ∇V)`. From any
    /// positive semi-definite start it needs no stabilising initial policy (unlike
    /// policy iteration), at the price of a slower, linear rate.
    ValueIteration,
}

/// Which data the stack replays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
pub enum Replay {
    /// Eq. (35) literally: `ρ_i` and `r_i` stored when admitted, under the policy then in
    /// force. The stack sums `Σ w ρρᵀ`, `Σ w ρ r` are precomputed when the stack changes.
    Recorded,
    /// Store `x_i`; recompute `ρ_i`, `r_i` with the current policies at every update
    /// (model-based Bellman-error extrapolation).
    Reevaluated,
}

/// Operator and adversary approximators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
pub enum ActorKind {
    /// Eqs (39)/(45) tuned by (41)/(47): linear in the features `Φ_u(x) = x`, the distinct
    /// entries of a quadratic critic's Jacobian, so `W_uo` is `n x m` and `W_ua` is `n x p`.
    Paper,
    /// `u = -sat(½ R⁻¹ gᵀ ∇φᵀ W_u)`, `d = (1/2γ²) kᵀ ∇φᵀ W_d` with the actors' own
    /// `L`-vectors, tuned toward the critic: `Ẇ_u = -α_uo (W_u - W_c)`, `Ẇ_d = -α_ua (W_d - W_c)`.
    GradientStructured,
    /// Eqs (20)-(21) evaluated on the critic weights directly (no actor state).
    Greedy,
}

/// The robustifying terms (51)-(52): `u_o -= eᵀe/(A + eᵀe) B 1_m`, `u_a -= eᵀe/(A + eᵀe) D 1_p`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Robustify {
    /// `A > 0`.
    pub a: Real,
    /// `B >= 0` (operator bias gain).
    pub b: Real,
    /// `D >= 0` (adversary bias gain).
    pub d: Real,
}

/// Probing signal: a sum of seeded sinusoids added to the operator on `[0, until)`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Exploration {
    /// Peak amplitude per operator channel (the sum of `terms` sinusoids is scaled so that
    /// its magnitude never exceeds it). Zero disables exploration.
    pub amplitude: Real,
    /// Number of sinusoids per channel (>= 1).
    pub terms: usize,
    /// Frequencies are drawn uniformly in `[freq_min, freq_max]` rad/s.
    pub freq_min: Real,
    /// Upper frequency bound, rad/s.
    pub freq_max: Real,
    /// End of the exploration window, s.
    pub until: Real,
}

/// Initial weights.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(rename_all = "snake_case", deny_unknown_fields)
)]
pub enum InitialWeights {
    /// The paper: every weight (critic and actors) drawn from `U[0, 1]`, seeded.
    Uniform01,
    /// Caller-provided critic weights `W0` (e.g. from a Riccati solution with a tenfold `R`,
    /// or without the adversary), each multiplied by `1 + perturbation * U[-1, 1]`.
    /// Actors start from the policies that `W0` implies.
    WarmStart {
        /// Critic weights (length `L`).
        w0: Vec<Real>,
        /// Relative perturbation magnitude (>= 0).
        perturbation: Real,
    },
}

/// Off-trajectory samples: seeded states uniform in a box around the origin, offered to the
/// stack at start (model-based; they make the stack full rank without persistent excitation).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct OffTrajectory {
    /// Number of states drawn; `None`: `max(40, 2L)` (the value-iteration Gram needs at
    /// least `L` independent points).
    pub count: Option<usize>,
    /// Box half-widths: one value for every state, or one per state.
    pub half_width: Vec<Real>,
}

/// The history stack (Algorithm 2 lines 8-11, Chowdhary-Johnson replacement).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct StackConfig {
    /// Maximum number of stored points (>= 1); `None`: `max(60, 3L)`.
    pub capacity: Option<usize>,
    /// Seconds between two offers of the current point to the stack (> 0).
    pub period: Real,
    /// A point raises the rank when the part of its regressor orthogonal to the stored ones
    /// exceeds `rank_tol` times its norm (in `(0, 1)`).
    pub rank_tol: Real,
    /// Optional off-trajectory samples.
    pub off_trajectory: Option<OffTrajectory>,
    /// Once the rank is complete, keep admitting points until the stack is full (more data
    /// averages the approximation error). Algorithm 2 as printed stops at full rank: `false`.
    pub fill_after_full_rank: bool,
    /// When full, replace points to raise the smallest singular value (Chowdhary-Johnson).
    /// Algorithm 2 as printed never replaces: `false`.
    pub replace_when_full: bool,
}

/// When a finished run counts as converged, and when a running one has diverged.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Criteria {
    /// Length of the final window over which the weights must have settled, s.
    pub window: Real,
    /// Converged needs `‖W(T) - W(T - window)‖ <= settle_tol ‖W(T)‖`.
    pub settle_tol: Real,
    /// Converged needs the RMS normalised HJI residual over the stack <= `residual_tol`.
    pub residual_tol: Real,
    /// Diverged when any state exceeds this magnitude.
    pub state_limit: Real,
    /// Diverged when any weight exceeds this magnitude.
    pub weight_limit: Real,
}

/// Fixed-step integration of the augmented state `[x; W_c; W_u; W_d]`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct RunConfig {
    /// RK4 step, s (> 0).
    pub step: Real,
    /// Simulated duration, s (> 0).
    pub duration: Real,
}

/// Everything the learner needs besides the problem itself.
///
/// The default (see [`LearnerConfig::default`]) is value-iteration critic flow over a
/// re-evaluated stack filled with off-trajectory samples and greedy actors: the combination
/// measured to converge on every benchmark problem from `U[0,1]` starts (module docs).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct LearnerConfig {
    /// Critic tuning law.
    pub critic: CriticLaw,
    /// Replay mode of the stack.
    pub replay: Replay,
    /// Operator and adversary approximators.
    pub actor: ActorKind,
    /// Critic gain `α` (> 0). For value iteration, RK4 stability needs
    /// `2 α h |λ_fast(A_cl)| < 2.78` (module docs, "Stiff plants").
    pub alpha: Real,
    /// Operator actor gain `α_uo` (> 0).
    pub alpha_uo: Real,
    /// Adversary actor gain `α_ua` (> 0).
    pub alpha_ua: Real,
    /// Robustifying terms (51)-(52), off when `None`.
    pub robustify: Option<Robustify>,
    /// Probing signal.
    pub exploration: Exploration,
    /// Initial weights.
    pub init: InitialWeights,
    /// History stack.
    pub stack: StackConfig,
    /// Convergence and divergence criteria.
    pub criteria: Criteria,
    /// Integration step and duration.
    pub run: RunConfig,
    /// Seed of every random draw (initial weights, exploration, off-trajectory samples).
    pub seed: u64,
    /// Value-sign guard of the least-squares critic: a target whose value `φ(x)ᵀW` is
    /// negative at a stack point or at the current state is rejected and the critic keeps
    /// its weights (`OnlineLearner::rejected_targets` counts them). The game's value is
    /// nonnegative for `Q, R >= 0`, so such a fit is no value function (DESIGN.md §4).
    /// Default `true`; other critic laws ignore it.
    pub reject_negative_targets: bool,
    /// Whether the value-sign guard also tests the value far out, where the basis knows
    /// the quadratic form that dominates there
    /// ([`Basis::leading_quadratic_form`](crate::basis::Basis::leading_quadratic_form)): that
    /// form must be positive semi-definite. Default `true`. A caller whose policy only ever
    /// evaluates the critic inside a bounded region of the state (the quadrotor's learned
    /// controller with its error clip) sets it false: a target that is negative only beyond
    /// that region is never acted on, and the stack points' test covers the region.
    pub value_sign_far_field: bool,
    /// Tikhonov weight `λ >= 0` of the least-squares critic towards the warm start's
    /// weights `w0` (a prior): each target minimises `Σ w (ρᵀW + r)² + λ |W − w0|²`, so the
    /// directions the stack excites weakly (Gram eigenvalues well below `λ`) stay at `w0`
    /// while the well-excited ones follow the data. It is for a pre-trained critic, whose
    /// weights hold where the stack has no samples; the rows are normalised (each
    /// `|√w ρ| <= 1/2`), so `λ` compares with the eigenvalues of the stack's Gram.
    /// Default 0 (plain least squares); `> 0` needs `critic = least_squares` and
    /// `init = warm_start`.
    pub prior_weight: Real,
}

impl Default for Exploration {
    /// Amplitude 0.1 for 5 s, 4 sinusoids per channel in 0.5-10 rad/s.
    fn default() -> Self {
        Self {
            amplitude: 0.1,
            terms: 4,
            freq_min: 0.5,
            freq_max: 10.0,
            until: 5.0,
        }
    }
}

impl Default for StackConfig {
    /// Capacity `max(60, 3L)`, sampled every 0.1 s, rank tolerance 1e-6, `max(40, 2L)`
    /// off-trajectory samples in the box `|x_i| <= 1`.
    fn default() -> Self {
        Self {
            capacity: None,
            period: 0.1,
            rank_tol: 1e-6,
            off_trajectory: Some(OffTrajectory {
                count: None,
                half_width: alloc::vec![1.0],
            }),
            fill_after_full_rank: true,
            replace_when_full: true,
        }
    }
}

impl Default for Criteria {
    /// Settled to 1e-5 over the last second, HJI residual 1e-5; runaway at 1e6 (states) and
    /// 1e8 (weights).
    fn default() -> Self {
        Self {
            window: 1.0,
            settle_tol: 1e-5,
            residual_tol: 1e-5,
            state_limit: 1e6,
            weight_limit: 1e8,
        }
    }
}

impl Default for RunConfig {
    /// `h = 5 ms` (RK4), 15 s.
    fn default() -> Self {
        Self {
            step: 5e-3,
            duration: 15.0,
        }
    }
}

impl Default for LearnerConfig {
    /// The measured-convergent default:
    /// - `ValueIteration` critic, `α = 5`: needs no stabilising initial policy, so `U[0,1]`
    ///   starts work even on open-loop unstable plants (problem 4), where policy iteration
    ///   from a non-stabilising start follows a non-stabilising Riccati root (with the
    ///   value-sign guard it holds its start instead);
    /// - `Reevaluated` replay: recorded data converges to the value of the recording policy,
    ///   not to the saddle point (DESIGN.md §4);
    /// - `Greedy` actors: the policies are exactly (20)-(21) of the current critic;
    /// - `max(40, 2L)` off-trajectory samples in the box `|x_i| <= 1`: full rank without
    ///   excitation;
    /// - exploration amplitude 0.1 for 5 s, stack capacity `max(60, 3L)` sampled every 0.1 s.
    fn default() -> Self {
        Self {
            critic: CriticLaw::ValueIteration,
            replay: Replay::Reevaluated,
            actor: ActorKind::Greedy,
            alpha: 5.0,
            alpha_uo: 2.0,
            alpha_ua: 2.0,
            robustify: None,
            exploration: Exploration::default(),
            init: InitialWeights::Uniform01,
            stack: StackConfig::default(),
            criteria: Criteria::default(),
            run: RunConfig::default(),
            seed: 0,
            reject_negative_targets: true,
            value_sign_far_field: true,
            prior_weight: 0.0,
        }
    }
}

impl LearnerConfig {
    /// The paper-literal configuration of Section VI: gradient law (35), recorded replay,
    /// paper actors (41)/(47), `U[0,1]` weights, `α = 10`, `α_uo = α_ua = 2`, a stack of the
    /// first `L` rank-raising trajectory points (Algorithm 2 lines 8-11: no filling beyond
    /// full rank, no replacement), exploration for the first 10 s.
    pub fn paper() -> Self {
        let mut c = Self {
            critic: CriticLaw::Gradient,
            replay: Replay::Recorded,
            actor: ActorKind::Paper,
            alpha: 10.0,
            alpha_uo: 2.0,
            alpha_ua: 2.0,
            init: InitialWeights::Uniform01,
            ..Self::default()
        };
        c.stack.off_trajectory = None;
        c.stack.fill_after_full_rank = false;
        c.stack.replace_when_full = false;
        c.exploration.until = 10.0;
        c
    }

    /// Checks every field; the error names the field by its dotted path and the problem.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let CriticLaw::LeastSquares { period } = self.critic {
            positive("critic.least_squares.period", period)?;
        }
        positive("alpha", self.alpha)?;
        positive("alpha_uo", self.alpha_uo)?;
        positive("alpha_ua", self.alpha_ua)?;
        if let Some(r) = &self.robustify {
            positive("robustify.a", r.a)?;
            non_negative("robustify.b", r.b)?;
            non_negative("robustify.d", r.d)?;
        }
        let e = &self.exploration;
        non_negative("exploration.amplitude", e.amplitude)?;
        count("exploration.terms", e.terms, MAX_EXPLORATION_TERMS)?;
        non_negative("exploration.freq_min", e.freq_min)?;
        non_negative("exploration.freq_max", e.freq_max)?;
        if e.freq_max < e.freq_min {
            return Err(FieldError::new(
                "exploration.freq_max",
                Problem::BelowLower {
                    lower: e.freq_min,
                    value: e.freq_max,
                },
            ));
        }
        non_negative("exploration.until", e.until)?;
        if let InitialWeights::WarmStart { w0, perturbation } = &self.init {
            non_negative("init.warm_start.perturbation", *perturbation)?;
            finite_all("init.warm_start.w0", w0)?;
        }
        let s = &self.stack;
        if let Some(c) = s.capacity {
            count("stack.capacity", c, MAX_STACK_POINTS)?;
        }
        positive("stack.period", s.period)?;
        if !(s.rank_tol > 0.0 && s.rank_tol < 1.0) {
            return Err(FieldError::new(
                "stack.rank_tol",
                Problem::OutOfRange {
                    lower: 0.0,
                    upper: 1.0,
                    value: s.rank_tol,
                },
            ));
        }
        if let Some(o) = &s.off_trajectory {
            // Zero is allowed: a stack of trajectory points only.
            if let Some(c) = o.count.filter(|&c| c > MAX_STACK_POINTS) {
                return Err(FieldError::new(
                    "stack.off_trajectory.count",
                    Problem::TooLarge {
                        value: c,
                        limit: MAX_STACK_POINTS,
                    },
                ));
            }
            if o.half_width.is_empty() {
                return Err(FieldError::new(
                    "stack.off_trajectory.half_width",
                    Problem::Zero,
                ));
            }
            if let Some(i) = o
                .half_width
                .iter()
                .position(|w| !(w.is_finite() && *w >= 0.0))
            {
                return Err(FieldError::new(
                    alloc::format!("stack.off_trajectory.half_width[{i}]"),
                    Problem::Negative(o.half_width[i]),
                ));
            }
        }
        let c = &self.criteria;
        positive("criteria.window", c.window)?;
        positive("criteria.settle_tol", c.settle_tol)?;
        positive("criteria.residual_tol", c.residual_tol)?;
        positive("criteria.state_limit", c.state_limit)?;
        positive("criteria.weight_limit", c.weight_limit)?;
        positive("run.step", self.run.step)?;
        positive("run.duration", self.run.duration)?;
        non_negative("prior_weight", self.prior_weight)?;
        if self.prior_weight > 0.0 {
            if !matches!(self.critic, CriticLaw::LeastSquares { .. }) {
                return Err(FieldError::invalid(
                    "prior_weight",
                    "is only used by the least-squares critic (critic = { least_squares = \
                     { ... } }); set it to 0 or choose that critic",
                ));
            }
            if !matches!(self.init, InitialWeights::WarmStart { .. }) {
                return Err(FieldError::invalid(
                    "prior_weight",
                    "needs a warm start (init = { warm_start = { w0 = [...] } }): its w0 is \
                     the prior the fit is drawn towards",
                ));
            }
        }
        Ok(())
    }
}
