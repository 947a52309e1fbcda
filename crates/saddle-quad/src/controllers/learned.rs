//! The learned zero-sum-game controller: Algorithm 2 (saddle-core's online learner) on the
//! tracking-error game of eq. (13), flying the vehicle while it learns.
//!
//! Each [`Controller::control`] call (one control period `dt`):
//! 1. moves the error system's reference point to the current desired state (eq. 11);
//! 2. forms the error `e = s - s_d` (eq. 12) and the *game state* fed to the learner, the
//!    error clipped per component to [`LearnedSettings::error_clip`] (the tilt-limit
//!    mechanism, below);
//! 3. offers the game state to the history stack every `stack.period` (only while it lies
//!    inside [`LearnedSettings::sample_box`]), recomputes the least-squares target every LS
//!    period (Algorithm 2 lines 8-11): saddle-core's [`LearnerDriver`] schedule, the one
//!    every caller of the learner uses;
//! 4. evaluates the operator `u_o` (eq. 20 / 39, plus the probing signal during the
//!    exploration window) and the adversary model `u_a` (eq. 21 / 45);
//! 5. advances the weights over the period by one RK4 step of the learner's augmented ODE
//!    ([`OnlineLearner::inputs_and_weight_step`]): the error part is measured again next
//!    period, so it is predicted over the step only when the weight rates read it (law (35),
//!    the paper's actors); with the default least-squares critic and greedy actors it is
//!    held and only the weight flow is evaluated at the four stages;
//! 6. returns `u = u_d + u_o` with `u_a` in [`ControlOutput::adversary`] (in the channels of
//!    the game's adversary map; the simulation applies it through `k`) and the value
//!    estimate `V̂ = Wᵀφ(e)` (eq. 30). The learner works in the game's inputs `ũ`
//!    ([`LearnedSettings::input_scale`]); the plant gets `u_o = S ũ_o` and the matched
//!    adversary `S ũ_a`, so one `R` and one γ mean the same on every vehicle
//!    ([`crate::input_scale`]).
//!
//! # Tilt limit
//! The learned policy is (near) linear in the game state, so a large position error (the
//! mission starts 5 m beside and 24 m below the circle) would command a large tilt. The
//! error fed to the policy is therefore clipped per component: the horizontal position
//! error to ±[`LearnedSettings::error_clip`] (default 1 m) and the horizontal velocity error
//! to ±1.5 m/s, which bounds the attitude the policy asks for; the vertical channel does not
//! tilt the vehicle and gets a wide clip (5 m, 3 m/s) so the climb is fast. Angles and rates
//! are not clipped (the inner loop must see them). The clip is a reference governor: inside
//! the box the controller is exactly the learned one. Measured on the paper's mission
//! (`saddle-lab/tests/quad_game_mission.rs`): max `|θ|` 7.5°, max `|φ|` 3.6° (limit 40°);
//! starting 32 m away 9.4°, while without the clip the same controller flips the vehicle.
//!
//! # Default configuration, and why
//! [`LearnedSettings::policy_iteration`]: least-squares critic (Newton/policy iteration on
//! the HJI equation, relaxed at `α`), re-evaluated replay, greedy actors, off-trajectory
//! samples in a small box, from a stabilizing warm start that is *not* the answer (e.g. the
//! CARE solution with `R` ×10). The value-iteration default of the learner needs no
//! stabilizing start, but on this plant it is too stiff for an explicit integrator: the
//! torque-to-rate gain `1/J ≈ 257` puts the Riccati flow's eigenvalues near `α · 2 · 257`,
//! and from `U[0,1]` the quadratic term `P S P` (`S_rr ≈ 257²`) is stiffer still. Policy
//! iteration moves the stiffness into a linear solve. Measured on the 60 s mission: critic
//! relative error against the hover GARE 0.35 at the start, 2.2 % after 1 s, 2.3 % at 60 s
//! (the circle's own game is 1.5 % from hover, and the quadratic fit over the sample box
//! costs another ~1.6 %, `quad_game_learner_hover.rs`). [`LearnedSettings::value_iteration`]
//! (zero start, `α = 1`) also converges (2.7 % at 20 s). [`LearnedSettings::paper`] is the
//! paper-literal configuration; its weights run away in the first period.
//!
//! # Rates
//! Control at 500 Hz (the period is the caller's `dt`; the rate loop's closed-loop pole is
//! near `-257 s⁻¹`, so a held command needs `dt < 2/257`: 100 Hz is unstable), weights
//! advanced by one RK4 step per period, stack offers and LS targets every 0.1 s. Cost per
//! call (release, `benches/learned_step.rs`, 2-core machine at load about 1): 1.5 µs steady
//! (one evaluation of the policies, plant model and probe for the inputs, then four stages
//! of the least-squares weight flow), 0.9 µs frozen, 0.34 ms with an LS update, 0.46 ms with
//! an LS update and an offer into the full stack (the exact Chowdhary-Johnson scan rejects
//! an offer in about 25 µs; one that replaces a point costs 1.4-1.8 ms, for hard real time
//! set `stack.replace_when_full = false`).
//! A steady call with a critic law whose rate reads the state also predicts the error over
//! the step: four more evaluations of the policies and the plant model.
//!
//! # Integral action (optional, [`LearnedSettings::integral`])
//! Against a constant push the learned policy (a state feedback on `e`) keeps a steady
//! position offset. [`IntegralAction`] augments the game state with `ξ = ∫ e_pos dt`
//! (3 states, [`IntegralTrackingError`]: `ξ̇ = e_pos`, no input rows), a full quadratic
//! critic on 15 states (120 weights) and `Q = diag(q I₁₂, q_i I₃)` (`q_i = 0.3`,
//! [`IntegralAction::q_i`]); everything else is the default configuration. Measured on the
//! paper's mission under a 0.3 m/s² push: the steady offset goes from 0.22 m to 1e-4 m. `ξ` is the controller's own state (Euler sum over control
//! periods). Anti-windup by conditional integration plus a clamp: `ξ` integrates only while
//! no component of the error is clipped (outside the clip the reference governor, not the
//! learned game, is flying: the mission's 24 m climb would otherwise wind `ξ` up by tens of
//! m s), and `|ξ_j| <= limit`. With `integral: None` the controller is bit-identical to the
//! 12-state one.
//!
//! The controller borrows a [`LearnedGame`] (the error system, basis and costs) for its whole
//! life because the learner holds references to them; the game's reference point is moved
//! through interior mutability (relaxed atomics, [`crate::error_system`]).

use alloc::boxed::Box;
use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

use nalgebra::{Vector4, Vector6};
use saddle_core::basis::{
    Basis, BasisError, KinematicValue, NetworkDims, QuadraticBasis, QuadraticNetworkBasis,
    SaturatedCoordinates, Stacked,
};
use saddle_core::check::{positive, positive_bound, FieldError};
use saddle_core::learner::{
    ActorKind, CriticLaw, Exploration, InitialWeights, LearnerConfig, LearnerDriver, LsCounts,
    OffTrajectory, OnlineLearner, Problem, QuadraticState, Replay, StackConfig, StateCost,
};
use saddle_core::math::{DMatrix, Real};
use saddle_core::saturation::{SaturatedCost, Saturation, SaturationError};
use saddle_core::system::DynSystem;

use super::position_cost::PositionCost;
use super::tilt_barrier::TiltBarrierCost;
use crate::control::{AdversaryInput, ControlInput, ControlOutput, Controller, WorkDone};
use crate::dynamics::Plant;
use crate::error_system::{AdversaryMap, IntegralTrackingError, TrackingError, TrackingGame};
use crate::input_scale::InputScale;
use crate::unactuated_value::UnactuatedValue;

/// Number of critic weights of the full quadratic basis on 12 states.
pub const CRITIC_LEN: usize = 78;

/// Number of critic weights of the full quadratic basis on `n` states, `n (n + 1) / 2`
/// (78 on 12, 120 on 15 with the position integral, 136 on 16 with yaw too).
pub const fn critic_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Integral action for the learned controller: the integral of the position error
/// (optionally also the yaw error) as extra game states (module docs, DESIGN.md §10).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegralAction {
    /// Weight `q_i` of `ξ` in `Q = diag(q I₁₂, q_i I_ni)`. Default 0.3, a trade-off measured
    /// on the paper's mission under a constant push (`saddle-lab/tests/integral_action.rs`,
    /// DESIGN.md §10): a larger `q_i` raises the augmented game's proportional gains (at
    /// `q_i = 1` a 1 m position error asks for 19° of attitude instead of 10°, and the
    /// mission's peak pitch is 31° against 6.9° without the integral), a smaller one leaves
    /// the `ξ` directions too weakly weighted for the learner to identify from the sample box
    /// (`q_i = 0.03`: critic 32 % off, `ξ` at its clamp, 1.3 m offset). At 0.3: peak pitch
    /// 12.7°, critic within 4 % of the augmented hover GARE, slowest closed-loop mode
    /// -0.72 s⁻¹.
    pub q_i: Real,
    /// Also integrate the yaw error (a 16th state, 136 weights). Default `false`: the
    /// mission's yaw is constant and neither the learned adversary at `e = 0` nor the
    /// paper's disturbances push yaw; the offset is in position. Offered for yaw
    /// torque disturbances.
    pub yaw: bool,
    /// Clamp `|ξ_j| <= limit` (m s; rad s for yaw); `INFINITY`: no clamp. Default 2 m s: on
    /// the augmented hover game a steady 1 m/s² horizontal push needs `ξ = 1.06 m s`, so the
    /// clamp cancels pushes up to about 1.9 m/s² (0.19 g, 11° of steady tilt, far inside the
    /// 40° limit) while bounding what a wound-up integral can command.
    pub limit: Real,
    /// Half-width of the off-trajectory sample box and of the trajectory-sample gate for
    /// `ξ` (m s). Default 0.05, the position's (DESIGN.md §4).
    pub sample_box: Real,
}

impl Default for IntegralAction {
    fn default() -> Self {
        Self {
            q_i: 0.3,
            yaw: false,
            limit: 2.0,
            sample_box: 0.05,
        }
    }
}

impl IntegralAction {
    /// Number of integral states (3, or 4 with yaw).
    pub fn states(&self) -> usize {
        if self.yaw {
            IntegralTrackingError::POSITION_YAW
        } else {
            IntegralTrackingError::POSITION
        }
    }

    /// Checks the fields (errors name `integral.<field>`).
    pub fn validate(&self) -> Result<(), LearnedError> {
        positive("integral.q_i", self.q_i)?;
        positive_bound("integral.limit", self.limit)?;
        positive("integral.sample_box", self.sample_box)?;
        Ok(())
    }
}

/// Why a learned controller could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LearnedError {
    /// The learner configuration is unusable (the field is named).
    #[error("learner configuration: {0}")]
    Config(FieldError),
    /// The input saturation / cost is unusable.
    #[error("input cost: {0}")]
    Saturation(#[from] SaturationError),
    /// A controller setting is unusable (its field is named).
    #[error("learned controller {0}")]
    Setting(#[from] FieldError),
    /// The critic basis could not be built (network sizes, parameters, input scales).
    #[error("critic basis: {0}")]
    Basis(#[from] BasisError),
}

/// Settings of the learned controller.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnedSettings {
    /// The online learner's configuration (critic law, replay, actors, gains, exploration,
    /// initial weights, stack, seed). `run` and `criteria.window/settle_tol/residual_tol` are
    /// unused here (the controller is driven by the simulation); `criteria.weight_limit`
    /// is the runaway threshold.
    pub learner: LearnerConfig,
    /// Adversary input map (matched by default).
    pub adversary: AdversaryMap,
    /// Attenuation level `γ` (Section VI: 4).
    pub gamma: Real,
    /// `Q = q I₁₂` (Section VI: 1).
    pub q: Real,
    /// `R = diag(r)` on the game's inputs `ũ_o` (Section VI: I₄).
    pub r: [Real; 4],
    /// The units of the game's inputs, `u = S ũ` for the operator and the matched adversary
    /// ([`InputScale`]); default [`InputScale::SI`], the paper's.
    pub input_scale: InputScale,
    /// Operator bounds `ū` on the physical `u_o` (N, N m; tanh saturation of eq. 16 with
    /// `R_s`, applied to `ũ_o` as `ū / S`); `INFINITY` is unbounded (quadratic `uᵀRu`, the
    /// GARE's cost). Default: all unbounded.
    pub input_bound: [Real; 4],
    /// The adversary's admissible box on the physical `u_a` of the actuator map (N, N m;
    /// [`Problem::adversary_bound`]): its worst case is clamped into `|u_a,j| <= b_j`. An
    /// attack through the rotors cannot exceed their authority, and with the operator
    /// bounded by `ū` an unbounded adversary overpowers it wherever `γ⁻²kᵀ∇V` exceeds `ū`
    /// (near γ* from the first instant), so bounded operators need a bounded adversary.
    /// `INFINITY` is unbounded (the classical game, the GARE's). Default: all unbounded.
    pub adversary_bound: [Real; 4],
    /// Per-component bound of the error fed to the learner (the tilt-limit mechanism, module
    /// docs); `INFINITY` disables a component's clip.
    pub error_clip: [Real; 12],
    /// Trajectory points are offered to the stack only while every `|e_i| <= sample_box[i]`
    /// (where the quadratic critic is an accurate model); `INFINITY` offers everything.
    pub sample_box: [Real; 12],
    /// Integral action (an augmented error state, module docs); `None` (default): the
    /// 12-state game. With it the critic has [`critic_len`]`(12 + ni)` weights (a warm start
    /// must have as many) and a 12-entry off-trajectory half-width is extended with
    /// [`IntegralAction::sample_box`] ([`Self::learner_config`]).
    pub integral: Option<IntegralAction>,
    /// The critic's basis: the quadratic `eᵀPe` (default), or quadratic plus the features of
    /// a frozen tanh network, valid farther from the reference ([`NetworkCritic`]).
    pub critic: CriticBasis,
    /// The critic in saturated coordinates (12-state game only): `V̂(e) = Wᵀφ(σ(e))` with
    /// `σ_i(e_i) = c_i tanh(e_i / c_i)` for these twelve widths `c` (`INFINITY`: state `i`
    /// as it is; [`SaturatedCoordinates`]), so the critic's gradient, and with it the
    /// operator's demand, stays bounded in the saturated errors while the Hessian at the
    /// reference is unchanged. `None` (default): the basis at `e`.
    pub critic_saturation: Option<[Real; 12]>,
    /// A value term in the kinematic states after the critic's features, its weight last in
    /// `W` (12-state game only; [`KinematicValue`]): it reads the position and attitude
    /// errors, where `g` and `k` have no rows, so it changes `V̂` far from the reference and
    /// not the greedy pair. `None` (default): none.
    pub critic_kinematic_value: Option<KinematicValue>,
    /// A value term in the directions the inputs do not reach, after the critic's features
    /// (and after the kinematic term, if both are given), its weight last in `W` (12-state
    /// game only; [`UnactuatedValue`]): it reads the position and attitude errors and the
    /// velocity error across the thrust axis, so in the hover game it changes `V̂` far out
    /// and not the greedy pair. `None` (default): none.
    pub critic_unactuated_value: Option<UnactuatedValue>,
    /// The tilt limit in the game (12-state game only): `Q(e) = q eᵀe + B(e)` with the
    /// barrier of [`TiltBarrierCost`] on the roll and pitch errors, the game a pre-trained
    /// critic solves (DESIGN.md §13). `None` (default): `Q = q I`. The barrier is flat to
    /// fourth order at the reference, so the hover GARE is the same either way.
    pub tilt_barrier: Option<TiltBarrier>,
    /// The position part of the game's `q eᵀe` (12-state game only): the pseudo-Huber cost
    /// of [`PositionCost`], linear in the distance far out and the same to second order at
    /// the reference (so the hover GARE is unchanged), the game a critic pre-trained with
    /// `saddle pretrain --position-cost` solves. [`PositionCost::QUADRATIC`] (default): the
    /// paper's `q e_ξᵀe_ξ`.
    pub position_cost: PositionCost,
}

/// The barrier term of [`LearnedSettings::tilt_barrier`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltBarrier {
    /// Weight `ρ >= 0` ([`TiltBarrierCost::DEFAULT_RHO`] is the pre-training's).
    pub rho: Real,
    /// Tilt limit `k` (rad), in `(0, π/2)`; the cost is infinite at it.
    pub limit: Real,
}

/// Which basis the critic `V̂ = Wᵀφ(e)` (eq. 30) uses.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CriticBasis {
    /// All `e_i e_j`, `i <= j` ([`QuadraticBasis`]): exact for the linearized game, accurate
    /// only near the reference.
    #[default]
    Quadratic,
    /// The quadratic monomials plus the centred units of a frozen network
    /// ([`QuadraticNetworkBasis`]); the weights `W` (78 + `H2`) are still learned linearly,
    /// so the stack, the hold rule and the value-sign guard apply unchanged.
    Network(NetworkCritic),
}

/// A frozen network's shape and parameters, as a weights file stores them
/// ([`QuadraticNetworkBasis::from_params`] gives their layout).
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkCritic {
    /// `n -> H1 -> H2`; `n` must be 12.
    pub dims: NetworkDims,
    /// The input scales `c` (the network sees `e_j / c_j`).
    pub input_scales: Vec<Real>,
    /// The flat parameters `θ = [W1 | b1 | W2 | b2]`.
    pub theta: Vec<Real>,
}

/// The adversary's share of the operator's authority when a game's adversary bound is not
/// given: `ā = ½ ū`. An attack through the rotors cannot exceed their authority; below
/// `ū` the operator can always cancel the strongest admissible attack in its own channel
/// (matched, `k = g`), and at one half it keeps half its authority for tracking while it
/// does. An unbounded operator gets an unbounded adversary (the classical game).
pub const ADVERSARY_SHARE: Real = 0.5;

/// The half-widths of the off-trajectory box (DESIGN.md §4: about
/// `0.05 x [1 m, 0.3 rad, 1 m/s, 1 rad/s]`, small enough that the quadratic basis fits the
/// nonlinear error system and saturation is inactive).
pub const SAMPLE_BOX: [Real; 12] = [
    0.05, 0.05, 0.05, 0.015, 0.015, 0.015, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05,
];

/// Default error clip: horizontal position 1 m, vertical 5 m, horizontal velocity 1.5 m/s,
/// vertical 3 m/s; angles and rates unclipped.
pub const ERROR_CLIP: [Real; 12] = [
    1.0,
    1.0,
    5.0,
    Real::INFINITY,
    Real::INFINITY,
    Real::INFINITY,
    1.5,
    1.5,
    3.0,
    Real::INFINITY,
    Real::INFINITY,
    Real::INFINITY,
];

impl LearnedSettings {
    /// The measured-convergent configuration (module docs) from critic weights `w0` (78;
    /// e.g. the CARE solution with `R` ×10 from `saddle-lab::quad_game`), perturbed by
    /// `perturbation · U[-1, 1]` relative:
    /// - `LeastSquares { period: 0.1 s }`, `α = 10` (the paper's critic gain): each LS target
    ///   is a Newton step on the HJI equation; relaxing at `α = 10` over 0.1 s moves 63 % of
    ///   the way, a damped Newton iteration that converges in a few seconds;
    /// - re-evaluated replay, greedy actors (the learner's measured default choices);
    /// - stack capacity 234 (3L) sampled every 0.1 s, 156 off-trajectory samples (2L) in
    ///   [`SAMPLE_BOX`], trajectory points offered only inside that box;
    /// - exploration: amplitude 0.02 (N, N m) per channel for the first 10 s (Section VI),
    ///   4 sinusoids in 0.5-10 rad/s: about a degree of attitude excitation;
    /// - `γ = 4`, `Q = I₁₂`, `R = I₄`, unbounded operator and adversary (a scenario sets
    ///   the vehicle's bounds, `saddle-lab`'s `scenario::fly`), [`ERROR_CLIP`].
    pub fn policy_iteration(w0: Vec<Real>, perturbation: Real) -> Self {
        let learner = LearnerConfig {
            critic: CriticLaw::LeastSquares { period: 0.1 },
            replay: Replay::Reevaluated,
            actor: ActorKind::Greedy,
            alpha: 10.0,
            alpha_uo: 2.0,
            alpha_ua: 2.0,
            robustify: None,
            exploration: Exploration {
                amplitude: 0.02,
                terms: 4,
                freq_min: 0.5,
                freq_max: 10.0,
                until: 10.0,
            },
            init: InitialWeights::WarmStart { w0, perturbation },
            stack: StackConfig {
                capacity: None,
                period: 0.1,
                rank_tol: 1e-6,
                off_trajectory: Some(OffTrajectory {
                    count: None,
                    half_width: SAMPLE_BOX.to_vec(),
                }),
                fill_after_full_rank: true,
                replace_when_full: true,
            },
            seed: 0,
            ..LearnerConfig::default()
        };
        Self {
            learner,
            adversary: AdversaryMap::Matched,
            gamma: 4.0,
            q: 1.0,
            r: [1.0; 4],
            input_scale: InputScale::SI,
            input_bound: [Real::INFINITY; 4],
            adversary_bound: [Real::INFINITY; 4],
            error_clip: ERROR_CLIP,
            sample_box: SAMPLE_BOX,
            integral: None,
            critic: CriticBasis::Quadratic,
            critic_saturation: None,
            critic_kinematic_value: None,
            critic_unactuated_value: None,
            tilt_barrier: None,
            position_cost: PositionCost::QUADRATIC,
        }
    }

    /// These settings with integral action `ia` (the critic warm start `w0` must then have
    /// [`critic_len`]`(12 + ia.states())` weights, e.g. from `saddle-lab`'s
    /// `HoverGame::with_integral`).
    pub fn with_integral(mut self, ia: IntegralAction) -> Self {
        self.integral = Some(ia);
        self
    }

    /// Number of game states: 12, plus the integral states.
    pub fn game_states(&self) -> usize {
        12 + self.integral.map_or(0, |ia| ia.states())
    }

    /// The learner configuration actually used: [`Self::learner`], with a 12-entry
    /// off-trajectory half-width extended by the integral's [`IntegralAction::sample_box`]
    /// when integral action is on (any other length is passed through, and the learner
    /// checks it against the state dimension), and the value-sign guard's far-field test
    /// ([`LearnerConfig::value_sign_far_field`]) off while the error clip is on (any
    /// component finite).
    pub fn learner_config(&self) -> LearnerConfig {
        let mut cfg = self.learner.clone();
        // With the error clip on, the policy evaluates the critic only at clipped errors,
        // where the position and velocity errors, whose quadratic terms dominate far out,
        // are bounded: the value-sign guard's far-field test would reject targets for
        // errors the policy never acts on.
        if self.error_clip.iter().any(|c| c.is_finite()) {
            cfg.value_sign_far_field = false;
        }
        if let (Some(ia), Some(o)) = (self.integral, cfg.stack.off_trajectory.as_mut()) {
            if o.half_width.len() == 12 {
                o.half_width
                    .extend(core::iter::repeat_n(ia.sample_box, ia.states()));
            }
        }
        cfg
    }

    /// Value iteration from a zero critic (the classical start; no stabilizing policy
    /// needed): [`Self::policy_iteration`] with `CriticLaw::ValueIteration`, `α = 1`, `W0 = 0`.
    /// `α = 1` keeps the RK4 step of the weights (one control period, 2 ms) stable: the
    /// Riccati flow's fastest eigenvalue is `2α|λ_fast(A_cl)| ≈ 2 · 257` s⁻¹, and
    /// `2 ms · 514 ≈ 1.0 < 2.78`. Slower (a linear rate) and costlier per period than
    /// policy iteration (every stack point is re-evaluated at every RK4 stage).
    pub fn value_iteration() -> Self {
        let mut s = Self::policy_iteration(vec![0.0; CRITIC_LEN], 0.0);
        s.learner.critic = CriticLaw::ValueIteration;
        s.learner.alpha = 1.0;
        s
    }

    /// The paper-literal configuration (Section VI): laws (35)/(41)/(47) as printed
    /// ([`LearnerConfig::paper`]: gradient critic, recorded replay, linear actors, `U[0,1]`
    /// weights, `α = 10`, `α_uo = α_ua = 2`, a stack of the first `L` rank-raising trajectory
    /// points, exploration for 10 s), `γ = 4`, `Q = I`, `R = I`. The error clip is kept (it
    /// is a property of the mission, not of the learning law); trajectory points are offered
    /// wherever they are (the paper has no sample box). Exploration amplitude as in
    /// [`Self::policy_iteration`].
    pub fn paper() -> Self {
        let mut learner = LearnerConfig::paper();
        learner.exploration.amplitude = 0.02;
        Self {
            learner,
            adversary: AdversaryMap::Matched,
            gamma: 4.0,
            q: 1.0,
            r: [1.0; 4],
            input_scale: InputScale::SI,
            input_bound: [Real::INFINITY; 4],
            adversary_bound: [Real::INFINITY; 4],
            error_clip: ERROR_CLIP,
            sample_box: [Real::INFINITY; 12],
            integral: None,
            critic: CriticBasis::Quadratic,
            critic_saturation: None,
            critic_kinematic_value: None,
            critic_unactuated_value: None,
            tilt_barrier: None,
            position_cost: PositionCost::QUADRATIC,
        }
    }

    /// `q eᵀe` (its position part through [`Self::position_cost`]) plus the barrier `b`; an
    /// error names `tilt_barrier.rho`, `tilt_barrier.limit` or `position_cost.widths[i]`.
    fn barrier_cost(&self, b: &TiltBarrier) -> Result<TiltBarrierCost, FieldError> {
        let position = PositionCost::named(self.position_cost.widths, "position_cost.widths")?;
        let cost = TiltBarrierCost::new(self.q, b.rho, b.limit).map_err(|e| {
            let key = match &*e.field {
                "rho" => "tilt_barrier.rho",
                "limit" => "tilt_barrier.limit",
                _ => return e,
            };
            e.renamed(key)
        })?;
        Ok(cost.with_position(position))
    }

    /// The barrier the state cost is built with: the settings' own, or none (`ρ = 0`) when
    /// only the position cost departs from `q eᵀe`.
    fn barrier(&self) -> Option<TiltBarrier> {
        self.tilt_barrier.or_else(|| {
            (!self.position_cost.is_quadratic()).then_some(TiltBarrier {
                rho: 0.0,
                limit: crate::flatness::DEFAULT_MAX_TILT,
            })
        })
    }

    /// Checks the controller's own fields (the learner checks its configuration).
    pub fn validate(&self) -> Result<(), LearnedError> {
        positive("gamma", self.gamma)?;
        positive("q", self.q)?;
        for (i, r) in self.r.iter().enumerate() {
            positive(&format!("r[{i}]"), *r)?;
        }
        self.input_scale.validate("input_scale")?;
        for (i, b) in self.adversary_bound.iter().enumerate() {
            positive_bound(&format!("adversary_bound[{i}]"), *b)?;
        }
        if self.adversary != AdversaryMap::Matched
            && self.adversary_bound.iter().any(|b| b.is_finite())
        {
            return Err(FieldError::invalid(
                "adversary_bound",
                "bounds the actuator (matched) adversary's wrench; the force/torque map has no rotor authority to bound it by",
            )
            .into());
        }
        for (i, c) in self.error_clip.iter().enumerate() {
            positive_bound(&format!("error_clip[{i}]"), *c)?;
        }
        for (i, c) in self.sample_box.iter().enumerate() {
            positive_bound(&format!("sample_box[{i}]"), *c)?;
        }
        if let Some(ia) = &self.integral {
            ia.validate()?;
        }
        if self.integral.is_some() && !self.position_cost.is_quadratic() {
            return Err(FieldError::invalid(
                "position_cost",
                "the saturating position cost is defined on the 12-state game; integral action needs Q = q I",
            )
            .into());
        }
        if self.tilt_barrier.is_some() && self.integral.is_some() {
            return Err(FieldError::invalid(
                "tilt_barrier",
                "the barrier is defined on the 12-state game; integral action needs Q = q I",
            )
            .into());
        }
        if let Some(b) = self.barrier() {
            self.barrier_cost(&b)?;
        }
        if let Some(c) = &self.critic_saturation {
            if self.integral.is_some() {
                return Err(FieldError::invalid(
                    "critic_saturation",
                    "saturated coordinates are defined on the 12-state game; integral action needs the plain critic",
                )
                .into());
            }
            for (i, w) in c.iter().enumerate() {
                positive_bound(&format!("critic_saturation[{i}]"), *w)?;
            }
        }
        if let Some(k) = &self.critic_kinematic_value {
            if self.integral.is_some() || k.dim() != 12 {
                return Err(FieldError::invalid(
                    "critic_kinematic_value",
                    "the kinematic value term is defined on the 12-state game",
                )
                .into());
            }
        }
        if self.critic_unactuated_value.is_some() && self.integral.is_some() {
            return Err(FieldError::invalid(
                "critic_unactuated_value",
                "the unactuated value term is defined on the 12-state game",
            )
            .into());
        }
        if let CriticBasis::Network(net) = &self.critic {
            if self.integral.is_some() {
                return Err(FieldError::invalid(
                    "critic",
                    "the network critic is defined on the 12-state game; integral action needs the quadratic critic",
                )
                .into());
            }
            if net.dims.n != 12 {
                return Err(FieldError::invalid(
                    "critic.dims.n",
                    format!(
                        "must be 12 (the tracking error's states), got {}",
                        net.dims.n
                    ),
                )
                .into());
            }
        }
        Ok(())
    }
}

/// The error system with its adversary map, as the learner's `DynSystem`.
#[derive(Clone, Debug)]
enum GameSystem {
    /// The 12-state game (either map).
    Plain(TrackingGame),
    /// With integral action (either map).
    Integral(IntegralTrackingError),
}

/// The critic basis of a game, built from [`CriticBasis`].
#[derive(Clone, Debug)]
pub enum GameBasis {
    /// [`CriticBasis::Quadratic`].
    Quadratic(QuadraticBasis),
    /// [`CriticBasis::Network`].
    Network(QuadraticNetworkBasis),
    /// [`CriticBasis::Quadratic`] with [`LearnedSettings::critic_saturation`].
    SaturatedQuadratic(SaturatedCoordinates<QuadraticBasis>),
    /// [`CriticBasis::Network`] with [`LearnedSettings::critic_saturation`].
    SaturatedNetwork(SaturatedCoordinates<QuadraticNetworkBasis>),
    /// Any of the above with [`LearnedSettings::critic_kinematic_value`] after its features.
    WithKinematicValue(Box<Stacked<GameBasis, KinematicValue>>),
    /// Any of the above with [`LearnedSettings::critic_unactuated_value`] after its features.
    WithUnactuatedValue(Box<Stacked<GameBasis, UnactuatedValue>>),
}

impl GameBasis {
    fn get(&self) -> &dyn Basis {
        match self {
            GameBasis::Quadratic(b) => b,
            GameBasis::Network(b) => b,
            GameBasis::SaturatedQuadratic(b) => b,
            GameBasis::SaturatedNetwork(b) => b,
            GameBasis::WithKinematicValue(b) => &**b,
            GameBasis::WithUnactuatedValue(b) => &**b,
        }
    }
}

/// Forwards every method, the overridden products included, so each basis keeps its fast
/// paths.
impl Basis for GameBasis {
    fn dim(&self) -> usize {
        self.get().dim()
    }
    fn len(&self) -> usize {
        self.get().len()
    }
    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        self.get().eval(x, phi)
    }
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        self.get().jacobian(x, jac)
    }
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        self.get().write_name(i, out)
    }
    fn scratch_len(&self) -> usize {
        self.get().scratch_len()
    }
    fn scratch_keeps_pass(&self) -> bool {
        self.get().scratch_keeps_pass()
    }
    fn kept_scratch_len(&self) -> usize {
        self.get().kept_scratch_len()
    }
    fn mark_kept(&self, scratch: &mut [Real]) {
        self.get().mark_kept(scratch)
    }
    fn eval_reusing(&self, x: &[Real], phi: &mut [Real], scratch: &mut [Real]) {
        self.get().eval_reusing(x, phi, scratch)
    }
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        self.get().jacobian_tr_mul(x, w, out, scratch)
    }
    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        self.get().jacobian_mul(x, v, out, scratch)
    }
    fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.get().quadratic_form(w, p)
    }
    fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.get().leading_quadratic_form(w, p)
    }
}

/// The game's state cost: `Q(e) = eᵀQe`, or `q eᵀe` plus the tilt barrier
/// ([`LearnedSettings::tilt_barrier`]).
#[derive(Clone, Debug)]
enum GameStateCost {
    Quadratic(QuadraticState),
    Barrier(TiltBarrierCost),
}

impl StateCost for GameStateCost {
    fn q(&self, x: &[Real]) -> Real {
        match self {
            Self::Quadratic(c) => c.q(x),
            Self::Barrier(c) => c.q(x),
        }
    }
}

/// What the learner borrows: the error system, the critic basis (the 78-term quadratic one
/// by default), `Q(e) = q eᵀe` and `R_s` (eq. 16); with integral action the 15-state
/// augmented system, the 120-term basis and `Q = diag(q I₁₂, q_i I₃)`. Build it once, then
/// [`LearnedController::new`] on a reference to it.
#[derive(Clone, Debug)]
pub struct LearnedGame {
    system: GameSystem,
    basis: GameBasis,
    q: GameStateCost,
    cost: SaturatedCost,
    gamma: Real,
    scale: InputScale,
    /// The adversary's box in game units (`S⁻¹` of the physical bound), if any entry is
    /// finite.
    adversary_box: Option<[Real; 4]>,
}

impl LearnedGame {
    /// The game of `plant` with the settings' adversary map, `γ`, `Q`, `R` and bounds.
    pub fn new(plant: Plant, settings: &LearnedSettings) -> Result<Self, LearnedError> {
        settings.validate()?;
        let system = match (settings.integral, settings.adversary) {
            (None, map) => GameSystem::Plain(
                TrackingGame::new(plant, map).with_input_scale(settings.input_scale),
            ),
            (Some(ia), map) => GameSystem::Integral(
                IntegralTrackingError::new(plant, map, ia.yaw)
                    .with_input_scale(settings.input_scale),
            ),
        };
        let n = settings.game_states();
        let mut q = DMatrix::identity(n, n) * settings.q;
        if let Some(ia) = settings.integral {
            for i in 12..n {
                q[(i, i)] = ia.q_i;
            }
        }
        let sat = Saturation::new(&settings.input_scale.from_wrench(&settings.input_bound))?;
        let cost = SaturatedCost::diagonal(sat, &settings.r)?;
        let basis = match (&settings.critic, &settings.critic_saturation) {
            (CriticBasis::Quadratic, None) => GameBasis::Quadratic(QuadraticBasis::new(n)),
            (CriticBasis::Quadratic, Some(c)) => {
                GameBasis::SaturatedQuadratic(SaturatedCoordinates::new(QuadraticBasis::new(n), c)?)
            }
            (CriticBasis::Network(net), c) => {
                let b =
                    QuadraticNetworkBasis::from_params(net.dims, &net.input_scales, &net.theta)?;
                match c {
                    None => GameBasis::Network(b),
                    Some(c) => GameBasis::SaturatedNetwork(SaturatedCoordinates::new(b, c)?),
                }
            }
        };
        let basis = match &settings.critic_kinematic_value {
            None => basis,
            Some(k) => GameBasis::WithKinematicValue(Box::new(
                Stacked::new(basis, k.clone()).ok_or(BasisError::Dimension {
                    what: "the kinematic value term's state",
                    got: k.dim(),
                    expected: n,
                })?,
            )),
        };
        let basis = match &settings.critic_unactuated_value {
            None => basis,
            Some(u) => GameBasis::WithUnactuatedValue(Box::new(
                Stacked::new(basis, u.clone()).ok_or(BasisError::Dimension {
                    what: "the unactuated value term's state",
                    got: u.dim(),
                    expected: n,
                })?,
            )),
        };
        let q = match &settings.barrier() {
            None => GameStateCost::Quadratic(QuadraticState(q)),
            Some(b) => GameStateCost::Barrier(settings.barrier_cost(b)?),
        };
        Ok(Self {
            system,
            basis,
            q,
            cost,
            gamma: settings.gamma,
            scale: settings.input_scale,
            adversary_box: settings
                .adversary_bound
                .iter()
                .any(|b| b.is_finite())
                .then(|| settings.input_scale.from_wrench(&settings.adversary_bound)),
        })
    }

    /// The units of the game's inputs ([`LearnedSettings::input_scale`]).
    pub fn input_scale(&self) -> &InputScale {
        &self.scale
    }

    /// The tracking-error system.
    pub fn error_system(&self) -> &TrackingError {
        match &self.system {
            GameSystem::Plain(s) => s.tracking_error(),
            GameSystem::Integral(s) => s.tracking_error(),
        }
    }

    /// The critic basis.
    pub fn basis(&self) -> &GameBasis {
        &self.basis
    }

    /// Number of game states (12, or 12 + the integral states).
    pub fn states(&self) -> usize {
        self.dyn_system().n()
    }

    /// Number of adversary channels.
    pub fn adversary_channels(&self) -> usize {
        self.dyn_system().p()
    }

    fn dyn_system(&self) -> &(dyn DynSystem + Sync) {
        match &self.system {
            GameSystem::Plain(s) => s,
            GameSystem::Integral(s) => s,
        }
    }

    /// The learner's problem view.
    pub fn problem(&self) -> Problem<'_> {
        Problem {
            system: self.dyn_system(),
            basis: &self.basis,
            state_cost: &self.q,
            input_cost: &self.cost,
            gamma: self.gamma,
            adversary_bound: self.adversary_box.as_ref().map(|b| &b[..]),
        }
    }
}

/// Where the learning is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LearningStatus {
    /// Weights adapt every period.
    Learning,
    /// [`LearnedController::freeze`] was called: the policy uses fixed weights.
    Frozen,
    /// A weight became non-finite or exceeded `criteria.weight_limit` at time `t`; the
    /// weights were restored to their last finite values and frozen.
    Diverged {
        /// Time of detection, s.
        t: Real,
    },
}

/// Fraction of a flight's least-squares targets that may be held or rejected before the
/// flight counts as [`Learning::NotLearned`]: more than half means the critic followed its
/// data for less than half the flight, so the weights flown are mostly the initial ones.
pub const NOT_LEARNED_FRACTION: Real = 0.5;

/// Whether the critic learned from its data during a flight (see
/// [`StackDiagnostics::learning`]). A flight can complete without learning: the initial
/// (warm-start) policy may fly the mission on its own, so completion says nothing of the
/// learner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Learning {
    /// The critic followed its least-squares targets (or its value-iteration / gradient
    /// flow) for most of the flight.
    Learned,
    /// The critic did not learn: its stack never identified it by the end, or more than
    /// [`NOT_LEARNED_FRACTION`] of its least-squares targets were held (stack could not
    /// identify the critic) or rejected (value-sign guard).
    NotLearned {
        /// Targets held.
        held: usize,
        /// Targets rejected.
        rejected: usize,
        /// Targets computed in all (0 for laws without targets).
        targets: usize,
        /// The critic was still held at the end of the flight.
        held_at_end: bool,
    },
}

impl Learning {
    /// `"learned"` or `"not learned"`, as the reports print it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Learned => "learned",
            Self::NotLearned { .. } => "not learned",
        }
    }
}

/// History-stack diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StackDiagnostics {
    /// Stored points.
    pub len: usize,
    /// Capacity.
    pub capacity: usize,
    /// Rank of the selection vectors.
    pub rank: usize,
    /// Smallest singular value of the stack matrix.
    pub sigma_min: Real,
    /// `σ_max / σ_min`.
    pub condition: Real,
    /// Trajectory points admitted (added or replacing) so far.
    pub trajectory_admitted: usize,
    /// Trajectory points offered so far.
    pub trajectory_offered: usize,
    /// Least-squares updates at which the critic was held because the stack could not
    /// identify it ([`OnlineLearner::held_updates`]).
    pub held_updates: usize,
    /// Least-squares targets rejected by the value-sign guard
    /// ([`OnlineLearner::rejected_targets`]).
    pub rejected_targets: usize,
    /// How the least-squares targets were solved ([`OnlineLearner::ls_counts`]).
    pub ls: LsCounts,
    /// Least-squares targets computed, the one at construction and the held and rejected
    /// ones included ([`OnlineLearner::targets`]; 0 for the other critic laws).
    pub target_updates: usize,
    /// The critic is held at the end: its stack cannot identify it
    /// ([`OnlineLearner::critic_held`]).
    pub critic_held: bool,
}

impl StackDiagnostics {
    /// Whether the critic learned ([`Learning`]).
    pub fn learning(&self) -> Learning {
        let skipped = self.held_updates + self.rejected_targets;
        let mostly_skipped = self.target_updates > 0
            && skipped as Real > NOT_LEARNED_FRACTION * self.target_updates as Real;
        if mostly_skipped || self.critic_held {
            Learning::NotLearned {
                held: self.held_updates,
                rejected: self.rejected_targets,
                targets: self.target_updates,
                held_at_end: self.critic_held,
            }
        } else {
            Learning::Learned
        }
    }
}

/// The learned zero-sum-game controller (module docs).
pub struct LearnedController<'a> {
    game: &'a LearnedGame,
    settings: LearnedSettings,
    /// Algorithm 2's schedule and weight flow around the learner.
    driver: LearnerDriver<'a>,
    ua: Vec<Real>,
    uo: [Real; 4],
    /// `ξ`, the integral states (zero-length without integral action).
    xi: [Real; 4],
    status: LearningStatus,
}

impl<'a> LearnedController<'a> {
    /// Builds the learner on `game`, draws the initial weights (seeded) and fills the
    /// off-trajectory stack. Allocates; [`Controller::control`] does not.
    pub fn new(game: &'a LearnedGame, settings: LearnedSettings) -> Result<Self, LearnedError> {
        settings.validate()?;
        let n = game.states();
        if n != settings.game_states() {
            return Err(FieldError::invalid(
                "integral",
                "differs from the game's (build the LearnedGame from the same settings)",
            )
            .into());
        }
        let driver = LearnerDriver::new(game.problem(), settings.learner_config(), &vec![0.0; n])
            .map_err(LearnedError::Config)?;
        let p = game.adversary_channels();
        Ok(Self {
            game,
            driver,
            ua: vec![0.0; p],
            uo: [0.0; 4],
            xi: [0.0; 4],
            status: LearningStatus::Learning,
            settings,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &LearnedSettings {
        &self.settings
    }

    /// Current critic weights `W_c` (78, or 120 with integral action; quadratic basis,
    /// DESIGN.md §2).
    pub fn weights(&self) -> &[Real] {
        self.driver.critic()
    }

    /// Critic weights as drawn at construction.
    pub fn initial_weights(&self) -> &[Real] {
        self.driver.initial_critic()
    }

    /// Operator and adversary actor weights (empty for greedy actors).
    pub fn actor_weights(&self) -> (&[Real], &[Real]) {
        let y = self.driver.learner().layout().split(self.driver.state());
        (y.wu, y.wd)
    }

    /// The integral states `ξ` (m s; empty without integral action): what the next period
    /// feeds the policy.
    pub fn integral_state(&self) -> &[Real] {
        &self.xi[..self.settings.integral.map_or(0, |ia| ia.states())]
    }

    /// Stops learning: weights, stack and targets stay as they are, exploration stops.
    pub fn freeze(&mut self) {
        if self.status == LearningStatus::Learning {
            self.status = LearningStatus::Frozen;
        }
    }

    /// Learning status.
    pub fn status(&self) -> LearningStatus {
        self.status
    }

    /// The underlying learner (stack, layout, LS target, factor diagnostics).
    pub fn learner(&self) -> &OnlineLearner<'a> {
        self.driver.learner()
    }

    /// History-stack diagnostics.
    pub fn stack_diagnostics(&self) -> StackDiagnostics {
        let learner = self.driver.learner();
        let st = learner.stack();
        let counts = self.driver.counts();
        StackDiagnostics {
            len: st.len(),
            capacity: st.capacity(),
            rank: st.rank(),
            sigma_min: st.sigma_min(),
            condition: st.sigma_max() / st.sigma_min(),
            trajectory_admitted: counts.admitted,
            trajectory_offered: counts.offered,
            held_updates: learner.held_updates(),
            rejected_targets: learner.rejected_targets(),
            ls: learner.ls_counts(),
            target_updates: learner.targets(),
            critic_held: learner.critic_held(),
        }
    }

    /// RMS normalised HJI residual of the current critic over the stack (allocation-free).
    pub fn hji_residual(&mut self) -> Real {
        let (learner, y) = self.driver.learner_and_state();
        learner.hji_residual(y)
    }

    /// `V̂(e) = Wᵀφ(e)` of the current critic at game state `e` (the clipped error), through
    /// the learner's scratch so that the inputs at `e` next reuse the critic's pass.
    fn value(&mut self) -> Real {
        let (learner, y) = self.driver.learner_and_state();
        learner.critic_value(y)
    }

    fn inside_sample_box(&self) -> bool {
        let y = self.driver.state();
        let e_in = y[..12]
            .iter()
            .zip(&self.settings.sample_box)
            .all(|(e, b)| e.abs() <= *b);
        let xi_in = match self.settings.integral {
            Some(ia) => y[12..12 + ia.states()]
                .iter()
                .all(|x| x.abs() <= ia.sample_box),
            None => true,
        };
        e_in && xi_in
    }

    fn weights_ok(&self) -> bool {
        let lim = self.settings.learner.criteria.weight_limit;
        let n = self.driver.learner().layout().n;
        // A full pass without early exit (branch-free, vectorisable): this runs every period
        // and the weights are nearly always fine.
        self.driver.state()[n..]
            .iter()
            .fold(true, |ok, w| ok & (w.is_finite() & (w.abs() <= lim)))
    }
}

impl Controller for LearnedController<'_> {
    fn name(&self) -> &str {
        "learned"
    }

    /// Rebuilds the learner with the same configuration and seed: the same initial weights
    /// and off-trajectory stack as at construction (allocates; not a hot path).
    fn reset(&mut self) {
        let n = self.driver.learner().layout().n;
        // The configuration was validated at construction; rebuilding cannot fail on it.
        let _ = self.driver.restart(&vec![0.0; n]);
        self.status = LearningStatus::Learning;
        self.ua.iter_mut().for_each(|v| *v = 0.0);
        self.xi = [0.0; 4];
    }

    fn work_done(&self) -> WorkDone {
        let counts = self.driver.counts();
        WorkDone {
            stack_offers: counts.offered,
            target_updates: counts.target_updates,
        }
    }

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let (t, dt) = (input.t, input.dt);
        self.game.error_system().set_desired(input.desired);
        let e = input.error();
        let mut clipped = false;
        let y = self.driver.state_mut();
        for i in 0..12 {
            let c = self.settings.error_clip[i];
            let v = if e[i].is_finite() { e[i] } else { 0.0 };
            y[i] = v.clamp(-c, c);
            clipped |= v.abs() > c;
        }
        if let Some(ia) = self.settings.integral {
            // ξ(t) = Σ e_pos dt over the past periods (used now, then advanced), integrated
            // only while the reference governor is inactive (no component clipped) and
            // clamped: anti-windup (module docs).
            let ni = ia.states();
            y[12..12 + ni].copy_from_slice(&self.xi[..ni]);
            if !clipped && dt > 0.0 && dt.is_finite() {
                for (xi, e) in self.xi[..ni].iter_mut().zip(&y[..ni]) {
                    *xi = (*xi + dt * e).clamp(-ia.limit, ia.limit);
                }
            }
        }
        let learning = self.status == LearningStatus::Learning;
        if learning {
            let offer = self.inside_sample_box();
            self.driver.schedule(t, dt, offer);
        }
        let value = self.value();
        if learning && dt > 0.0 && dt.is_finite() {
            // The inputs at (t, y) and the weights' RK4 step over the period. The error
            // part of y is replaced by the measurement next period, so it is only
            // predicted over the step when the weight rates read it.
            self.driver
                .inputs_and_measured_step(t, dt, &mut self.uo, &mut self.ua);
            if !self.weights_ok() {
                self.driver.undo_step();
                self.status = LearningStatus::Diverged { t };
            }
        } else {
            // Probe only while learning (t = ∞ switches it off).
            let t_probe = if learning { t } else { Real::INFINITY };
            self.driver.inputs(t_probe, &mut self.uo, &mut self.ua);
        }
        // The learner's inputs are the game's, `ũ`; the plant takes `S ũ` (a product by
        // exactly 1 on every channel in SI units).
        let scale = self.game.input_scale();
        let mut u_o = Vector4::from(scale.to_wrench(&self.uo));
        if !u_o.iter().all(|v| v.is_finite()) {
            u_o = Vector4::zeros();
        }
        let adversary = if !self.ua.iter().all(|v| v.is_finite()) {
            None
        } else if self.ua.len() == 6 {
            Some(AdversaryInput::ForceTorque(Vector6::from_column_slice(
                &self.ua,
            )))
        } else {
            let ua = [self.ua[0], self.ua[1], self.ua[2], self.ua[3]];
            Some(AdversaryInput::Wrench(Vector4::from(scale.to_wrench(&ua))))
        };
        ControlOutput {
            u: input.desired.u + u_o,
            u_o,
            adversary,
            value: value.is_finite().then_some(value),
        }
    }
}
