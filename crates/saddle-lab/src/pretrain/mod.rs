//! Offline pre-training of the deep critic over the mission envelope: Algorithm 1 (nested
//! policy iteration, eqs 23-25, [`crate::policy_iteration::nonlinear`]) on the hover
//! tracking-error game with the saturated input cost `R_s` (eq. 16) and the tilt barrier in
//! `Q` ([`TiltBarrierCost`]), solved for the linear output weights of a
//! [`QuadraticNetworkBasis`] with frozen random hidden layers.
//!
//! **Why grow the domain.** Each policy evaluation (23) needs a stabilizing operator, and the
//! hover GARE policy is stabilizing only near hover (saturated linear feedback on a chain of
//! four integrators is not globally stabilizing; from 25 m it flips the vehicle). So the
//! samples start in a small box around `e = 0`, where the GARE policy (the start, with the
//! network weights 0) is stabilizing and nearly optimal, and each later stage enlarges the
//! box geometrically to the full envelope, starting its iteration from the previous stage's
//! weights: their greedy policy has already been improved over most of the new box. A stage
//! whose start is not stabilizing, whose least squares is rank-deficient, whose value
//! turns non-positive on its samples, or whose critic's greedy pair does not bring the loop
//! back from seeded points of its box ([`PretrainConfig::acceptance_rollouts`]) ends the
//! growth; the weights of the last accepted
//! stage are the result and [`PretrainResult::reached_fraction`] says how far it got.
//!
//! **Samples.** Stage `i` draws each sample uniform in the box of a stage `j` drawn uniform
//! in `0..=i`: a uniform 12-dimensional box puts almost all of its mass near its faces, so
//! without the inner boxes the fit near hover (where the learner flies most of the time and
//! where the value's Hessian must stay the GARE's) would be left to extrapolation.
//! By default half of each later stage's samples are then moved along the previous critic's
//! closed loop ([`PretrainConfig::along_trajectories`]), where its policy flies, and each
//! evaluation fits both the differential and the interval Bellman rows
//! ([`PretrainConfig::bellman`]).
//!
//! **Saturation.** The game is the one the learned controller flies by default (DESIGN.md
//! §10): the operator's bounds `ū` of `R_s` are the rotors' authority about hover
//! (`Vehicle::hover_authority`, on the Bebop 2 `[4.905 N, 0.448, 0.448, 0.0785 N m]`), and the
//! adversary acts through the same rotors inside a box of half of it, its greedy policy
//! clamped into the box.
//!
//! Deterministic given [`PretrainConfig::seed`]: the network, the stage samples and the
//! held-out points of [`measure`] all come from ChaCha8 generators seeded from it, and the
//! interval rows, integrated in parallel, are the same arithmetic whatever the thread count.

pub mod kinematic;
pub mod measure;
mod normal_equations;
pub mod unactuated;

use nalgebra::DMatrix;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::{
    Basis, BasisError, NetworkDims, QuadraticBasis, QuadraticNetworkBasis, SaturationFeatures,
    Stacked,
};
use saddle_core::check::FieldError;
use saddle_core::learner::StateCost;
use saddle_core::saturation::{SaturatedCost, Saturation, SaturationError};
use saddle_core::system::DynSystem;
use saddle_quad::controllers::learned::ADVERSARY_SHARE;
use saddle_quad::controllers::position_cost::PositionCost;
use saddle_quad::controllers::tilt_barrier::TiltBarrierCost;
use saddle_quad::dynamics::Plant;
use saddle_quad::error_system::{AdversaryMap, TrackingGame};
use saddle_quad::flatness::{Desired, DEFAULT_MAX_TILT};
use saddle_quad::input_scale::InputScale;

use crate::policy_iteration::nonlinear::adversary_of_gradient;
use crate::policy_iteration::{
    nonlinear_policy_iteration, BellmanForm, HorizonIntegrator, InitialPolicy, NonlinearPiOptions,
    NonlinearPiProblem, PiError, PiStatus, PolicyCheck, Samples, StabilityCheck,
};
use crate::quad_game::{GameSettings, HoverGame, QuadGameError};

/// Why a pre-training could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum PretrainError {
    /// A setting is out of range.
    #[error("pretrain {0}")]
    Field(#[from] FieldError),
    /// The network could not be built.
    #[error("pretrain network: {0}")]
    Basis(#[from] BasisError),
    /// The saturation bounds or `R` are unusable.
    #[error("pretrain input cost: {0}")]
    Saturation(#[from] SaturationError),
    /// The hover GARE (the first stage's start) has no stabilizing solution.
    #[error("pretrain hover game: {0}")]
    Game(#[from] QuadGameError),
    /// Too few of the kinematic value fit's rollouts returned with a return above the
    /// critic's value to determine the term.
    #[error(
        "kinematic value fit: {rows} usable returns ({diverged} rollouts did not return), \
         too few for the exponent's coefficients"
    )]
    KinematicFit {
        /// Usable rows.
        rows: usize,
        /// Rollouts that did not return.
        diverged: usize,
    },
}

/// Half-widths of the mission envelope, per group of the 12-state error.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Envelope {
    /// Position error per axis (m).
    pub position: f64,
    /// Yaw error (rad).
    pub yaw: f64,
    /// Roll and pitch error (rad); below the barrier's limit so that `Q` is finite.
    pub tilt: f64,
    /// Velocity error per axis (m/s).
    pub velocity: f64,
    /// Body-rate error per axis (rad/s).
    pub rate: f64,
}

impl Envelope {
    /// The mission envelope: 25 m, `π`, 90 % of the 40° tilt limit (36°, where the barrier
    /// is finite and already 8.5), 5 m/s, 3 rad/s.
    pub fn mission() -> Self {
        Self {
            position: 25.0,
            yaw: core::f64::consts::PI,
            tilt: 0.9 * DEFAULT_MAX_TILT,
            velocity: 5.0,
            rate: 3.0,
        }
    }

    /// The 12 half-widths in the error's order `[x, y, z, ψ, θ, φ, v, Ω]`.
    pub fn half_widths(&self) -> [f64; 12] {
        let (p, v, w) = (self.position, self.velocity, self.rate);
        [p, p, p, self.yaw, self.tilt, self.tilt, v, v, v, w, w, w]
    }

    /// A point uniform in the envelope scaled by `fraction`.
    pub fn sample(&self, fraction: f64, rng: &mut ChaCha8Rng) -> [f64; 12] {
        let hw = self.half_widths();
        core::array::from_fn(|i| fraction * hw[i] * rng.random_range(-1.0..1.0))
    }
}

/// The game pre-trained on: the hover tracking-error game (eq. 13) of a plant with the
/// matched adversary.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PretrainGame {
    /// Desired yaw `ψ_d` of the hover reference (rad); the paper's `π/8`.
    pub yaw: f64,
    /// Attenuation level `γ`.
    pub gamma: f64,
    /// `Q = q eᵀe + B(e)`.
    pub q: f64,
    /// `R = r I₄`.
    pub r: f64,
    /// Operator bounds `ū` of `R_s` (eq. 16).
    pub input_bound: [f64; 4],
    /// The adversary's box `|u_a,i| ≤ d̄_i` (`None`: unbounded); its greedy policy (eq. 24)
    /// is clamped into it, as in the bounded game the learned controller flies.
    pub adversary_bound: Option<[f64; 4]>,
    /// Barrier weight `ρ` ([`TiltBarrierCost`]).
    pub barrier_rho: f64,
    /// Tilt limit of the barrier (rad).
    pub tilt_limit: f64,
    /// Pseudo-Huber widths (m) of the position cost (`saddle_quad::controllers::position_cost`;
    /// `INFINITY`: that axis quadratic); `None`: the paper's quadratic `q e_ξᵀe_ξ`.
    #[serde(default)]
    pub position_cost: Option<[f64; 3]>,
}

impl PretrainGame {
    /// Section VI: `ψ_d = π/8`, `γ = 4`, `q = 1`, `R = I`, the barrier at 40° with
    /// [`TiltBarrierCost::DEFAULT_RHO`], and the bounds the learned controller flies with
    /// by default (module docs): the operator's are the rotors' authority about hover
    /// (`Vehicle::hover_authority`), the adversary's [`ADVERSARY_SHARE`] of them.
    pub fn paper(plant: &Plant) -> Self {
        let b = plant.vehicle().hover_authority();
        Self {
            yaw: core::f64::consts::FRAC_PI_8,
            gamma: 4.0,
            q: 1.0,
            r: 1.0,
            input_bound: b,
            adversary_bound: Some(b.map(|v| ADVERSARY_SHARE * v)),
            barrier_rho: TiltBarrierCost::DEFAULT_RHO,
            tilt_limit: DEFAULT_MAX_TILT,
            position_cost: None,
        }
    }

    /// The state cost `Q(e)`; an error names the key of the configuration (`game.q`,
    /// `game.barrier_rho`, `game.tilt_limit`, `game.position_cost[i]`).
    pub fn state_cost(&self) -> Result<TiltBarrierCost, FieldError> {
        let position = match self.position_cost {
            None => PositionCost::QUADRATIC,
            Some(w) => PositionCost::named(w, "game.position_cost")?,
        };
        let cost =
            TiltBarrierCost::new(self.q, self.barrier_rho, self.tilt_limit).map_err(|e| {
                let key = match &*e.field {
                    "q" => "game.q",
                    "rho" => "game.barrier_rho",
                    "limit" => "game.tilt_limit",
                    _ => return e,
                };
                e.renamed(key)
            })?;
        Ok(cost.with_position(position))
    }

    /// [`Self::adversary_bound`] as the slice the policy iteration and the rollouts take.
    pub fn adversary_box(&self) -> Option<&[f64]> {
        self.adversary_bound.as_ref().map(|b| &b[..])
    }

    /// `R_s` with the bounds and `R = r I`.
    pub fn input_cost(&self) -> Result<SaturatedCost, SaturationError> {
        SaturatedCost::diagonal(Saturation::new(&self.input_bound)?, &[self.r; 4])
    }

    /// The hover game's GARE (with `Q = q I`, the barrier being flat to fourth order).
    pub fn hover_game(&self, plant: &Plant) -> Result<HoverGame, QuadGameError> {
        HoverGame::new(
            plant,
            GameSettings {
                yaw: self.yaw,
                adversary: AdversaryMap::Matched,
                gamma: self.gamma,
                q: self.q,
                r: self.r,
                // Pretraining states the game in SI inputs (its bounds and R are in N, N m).
                input_scale: InputScale::SI,
            },
        )
    }

    /// The error system of `plant` about hover at yaw `ψ_d` at the origin, as the learner's
    /// [`DynSystem`] with the matched adversary.
    pub fn system(&self, plant: &Plant) -> TrackingGame {
        let game = TrackingGame::new(*plant, AdversaryMap::Matched);
        let mut x = nalgebra::SVector::<f64, 12>::zeros();
        x[3] = self.yaw;
        let (s, c) = self.yaw.sin_cos();
        game.tracking_error().set_desired(&Desired {
            x,
            xdot: nalgebra::SVector::zeros(),
            u: plant.hover_input(),
            rotation: nalgebra::Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
        });
        game
    }
}

/// Settings of [`pretrain`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PretrainConfig {
    /// Seed of the network and of every sample.
    pub seed: u64,
    /// Width of the first hidden layer.
    pub h1: usize,
    /// Width of the second hidden layer (the number of network features).
    pub h2: usize,
    /// Network input scales `c` (the network sees `e ⊘ c`).
    pub input_scales: [f64; 12],
    /// Number of stages (boxes), at least 1.
    pub stages: usize,
    /// Size of the first box as a fraction of the envelope, in `(0, 1]`; the stages grow
    /// geometrically from it to 1.
    pub first_fraction: f64,
    /// Samples per stage (at least the basis length `78 + h2`).
    pub samples: usize,
    /// Outer (operator) iterations per stage.
    pub max_outer: usize,
    /// Inner (adversary) iterations per outer one.
    pub max_inner: usize,
    /// Stages whose box is smaller than this fraction of the envelope fit the quadratic
    /// terms only (network weights held at 0): there a centred feature is its second-order
    /// Taylor term plus `O(|e ⊘ c|³)`, so it is nearly in the span of the quadratic terms and
    /// the least squares would trade huge cancelling weights between the two.
    pub network_from: f64,
    /// Add one saturation-scale feature per input channel to every stage's basis
    /// ([`SaturationFeatures`] of the hover GARE gain and the game's bounds, DESIGN.md §13):
    /// the critic is `[quadratic; network; saturation]`. Needs finite bounds.
    pub saturation_features: bool,
    /// Rollouts of a stage's greedy pair from this many seeded points of its box
    /// ([`measure::rollout`], 60 s at 4 ms) before the stage is accepted; one that does not
    /// return to the reference rejects it (`greedy_pair_unstable`). The value-sign and rank
    /// tests look only at the samples and cannot see a critic whose own policy is not
    /// stabilizing. 0 skips the check. Default 16.
    pub acceptance_rollouts: usize,
    /// The form of the Bellman equation each policy evaluation fits ([`BellmanForm`]; default
    /// both rows, the interval ones along 5 s at 4 ms and weighted 100: of the measured
    /// forms, the one whose critic is closest to the GARE's near hover, DESIGN.md §13).
    pub bellman: BellmanForm,
    /// Samples along the closed loop (`Some(T)`, seconds): from the second stage on, half of
    /// each stage's samples (a fair coin per sample) are not its box point `e₀` but the state
    /// the previous accepted critic's greedy pair reaches from `e₀` after a time uniform in
    /// `[0, T]` (RK4 at 4 ms; `e₀` itself if the loop leaves). The box is not the set the
    /// closed loop visits: from a box of half-width 0.39° in roll and pitch the hover GARE
    /// pair tilts the vehicle by a median 1.6° within 5 s, so uniform samples leave the
    /// critic extrapolated where its policy flies (DESIGN.md §13). Default `Some(2.0)`;
    /// `None`: the box points.
    pub along_trajectories: Option<f64>,
    /// The envelope.
    pub envelope: Envelope,
    /// The game.
    pub game: PretrainGame,
    /// The kinematic value term's fit, which [`kinematic::fit_kinematic_value`] runs on the
    /// result of [`pretrain`] (`saddle pretrain` does, after the stages): the returns of the
    /// critic's greedy pair in these saturated coordinates. Default `Some` with the study's
    /// coordinates; `None`: no term.
    pub kinematic_value: Option<kinematic::KinematicFitConfig>,
}

impl PretrainConfig {
    /// The defaults of `saddle pretrain` for `plant` (the shipped file's settings).
    pub fn default_for(plant: &Plant) -> Self {
        Self {
            seed: 1,
            h1: 32,
            h2: 32,
            input_scales: saddle_core::basis::QUADROTOR_INPUT_SCALES,
            stages: 12,
            first_fraction: 0.002,
            samples: 400,
            max_outer: 5,
            max_inner: 3,
            network_from: 0.005,
            saturation_features: false,
            acceptance_rollouts: crate::critic_file::DEFAULT_ACCEPTANCE_ROLLOUTS,
            bellman: BellmanForm::Joint {
                horizon: 5.0,
                step: 0.004,
                weight: 100.0,
            },
            along_trajectories: Some(2.0),
            envelope: Envelope::mission(),
            game: PretrainGame::paper(plant),
            kinematic_value: Some(kinematic::KinematicFitConfig::default()),
        }
    }

    /// The settings of the shipped file of the game with a saturating position cost
    /// ([`crate::critic_file::SHIPPED_HUBER`]): the defaults, with the pseudo-Huber position
    /// cost of [`crate::critic_file::HUBER_POSITION_WIDTHS`] in the game, and the kinematic
    /// and unactuated value terms fitted to the returns from
    /// [`crate::critic_file::HUBER_KINEMATIC_POINTS`] points (the unactuated term's cubic
    /// terms at the envelope's position half-width).
    pub fn huber_for(plant: &Plant) -> Self {
        let mut cfg = Self::default_for(plant);
        cfg.game.position_cost = Some(crate::critic_file::HUBER_POSITION_WIDTHS);
        let length = cfg.envelope.half_widths()[0];
        cfg.kinematic_value = cfg.kinematic_value.map(|k| kinematic::KinematicFitConfig {
            points: crate::critic_file::HUBER_KINEMATIC_POINTS,
            unactuated_length: Some(length),
            ..k
        });
        cfg
    }

    /// Fraction of the envelope of stage `i` (geometric from `first_fraction` to 1).
    pub fn fraction(&self, i: usize) -> f64 {
        if self.stages <= 1 {
            return 1.0;
        }
        let t = i as f64 / (self.stages - 1) as f64;
        self.first_fraction.powf(1.0 - t)
    }

    fn validate(&self) -> Result<(), FieldError> {
        use saddle_core::check::positive;
        if self.stages == 0 {
            return Err(FieldError::invalid("stages", "must be at least 1"));
        }
        positive("first_fraction", self.first_fraction)?;
        if self.first_fraction > 1.0 {
            return Err(FieldError::invalid("first_fraction", "must be at most 1"));
        }
        let len = 78 + self.h2 + if self.saturation_features { 4 } else { 0 };
        if self.samples < len {
            return Err(FieldError::invalid(
                "samples",
                format!(
                    "must be at least the basis length {len} (78 + h2, + 4 saturation features)"
                ),
            ));
        }
        if self.max_outer == 0 || self.max_inner == 0 {
            return Err(FieldError::invalid(
                "max_outer/max_inner",
                "must be at least 1",
            ));
        }
        let e = &self.envelope;
        for (name, v) in [
            ("envelope.position", e.position),
            ("envelope.yaw", e.yaw),
            ("envelope.tilt", e.tilt),
            ("envelope.velocity", e.velocity),
            ("envelope.rate", e.rate),
        ] {
            positive(name, v)?;
        }
        if let Some(t) = self.along_trajectories {
            positive("along_trajectories", t)?;
            if !t.is_finite() {
                return Err(FieldError::invalid("along_trajectories", "must be finite"));
            }
        }
        if let Some(b) = &self.game.adversary_bound {
            for (i, v) in b.iter().enumerate() {
                if !(v.is_finite() && *v > 0.0) {
                    return Err(FieldError::invalid(
                        format!("game.adversary_bound[{i}]"),
                        format!("must be finite and positive (got {v}; None: unbounded)"),
                    ));
                }
            }
        }
        if let Some(k) = &self.kinematic_value {
            k.validate()?;
        }
        if e.tilt >= self.game.tilt_limit {
            return Err(FieldError::invalid(
                "envelope.tilt",
                "must be below the barrier's tilt limit (Q is infinite there)",
            ));
        }
        Ok(())
    }
}

/// How one stage's policy iteration ended; written as its snake-case name (`converged`,
/// `max_iterations`, `lost_stability`, `not_stabilizing`, `rank_deficient`, `error`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageStatus {
    /// The outer iteration converged.
    Converged,
    /// It reached its iteration limit.
    MaxIterations,
    /// A policy lost closed-loop stability on the samples.
    LostStability,
    /// The stage's initial policy was not stabilizing.
    NotStabilizing,
    /// The samples do not determine the weights.
    RankDeficient,
    /// The iteration ended, but the greedy pair (eqs 24-25) of its critic did not bring the
    /// loop back from one of the stage's acceptance points
    /// ([`PretrainConfig::acceptance_rollouts`]).
    GreedyPairUnstable,
    /// Another failure of policy iteration (its settings), or the stage did not run.
    #[default]
    Error,
}

impl std::fmt::Display for StageStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Converged => "converged",
            Self::MaxIterations => "max_iterations",
            Self::LostStability => "lost_stability",
            Self::NotStabilizing => "not_stabilizing",
            Self::RankDeficient => "rank_deficient",
            Self::GreedyPairUnstable => "greedy_pair_unstable",
            Self::Error => "error",
        })
    }
}

/// What one stage did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageRecord {
    /// Box size as a fraction of the envelope.
    pub fraction: f64,
    /// Samples used.
    pub samples: usize,
    /// How the stage's policy iteration ended.
    pub status: StageStatus,
    /// Whether its weights were kept (the growth stops at the first stage that is not).
    pub accepted: bool,
    /// Outer iterations run.
    pub outer_iterations: usize,
    /// Last outer change `max |W_{j+1} - W_j|` (`None` if the stage did not iterate).
    pub last_change: Option<f64>,
    /// RMS residual of the last policy evaluation (23) over the samples.
    pub bellman_rms: Option<f64>,
    /// Median over the samples of the HJI residual (eq. 22) of the result at its own greedy
    /// pair, relative to `Q + R_s + γ²|u_a|²` (`None` when not accepted).
    pub hji_median: Option<f64>,
}

/// The result of [`pretrain`].
#[derive(Clone, Debug)]
pub struct PretrainResult {
    /// The basis (frozen network).
    pub basis: QuadraticNetworkBasis,
    /// The saturation-scale features after it, with
    /// [`PretrainConfig::saturation_features`].
    pub saturation: Option<SaturationFeatures>,
    /// Critic weights `W` of the last accepted stage: `78 + H2` for [`Self::basis`], then
    /// one per saturation feature.
    pub weights: Vec<f64>,
    /// One record per stage run (stages after the first rejected one are not run).
    pub stages: Vec<StageRecord>,
    /// Envelope fraction of the last accepted stage (0 if none was accepted).
    pub reached_fraction: f64,
    /// The hover GARE `P` (the start, and the Hessian target `∇²V(0) = 2P`).
    pub gare_p: DMatrix<f64>,
}

/// The first ChaCha8 draw of each stream is derived from the seed and a stream tag, so the
/// network, each stage's samples and the held-out points are independent streams.
pub(crate) fn stream_seed(seed: u64, tag: u64) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(tag);
    rng.next_u64()
}

/// Stream tag of the network's parameters.
const NETWORK_STREAM: u64 = 1;
/// Stream tag of stage `i`'s samples is `STAGE_STREAM + i`.
const STAGE_STREAM: u64 = 100;
/// Stream tag of stage `i`'s acceptance points is `ACCEPTANCE_STREAM + i`.
const ACCEPTANCE_STREAM: u64 = 20_000;

/// Whether the greedy pair of `V̂ = wᵀφ` returns to the reference from each of
/// [`PretrainConfig::acceptance_rollouts`] seeded points of stage `stage`'s box.
fn greedy_pair_returns(
    game: &measure::RolloutGame<'_>,
    basis: &dyn Basis,
    w: &[f64],
    cfg: &PretrainConfig,
    stage: usize,
    fraction: f64,
) -> bool {
    let mut rng =
        ChaCha8Rng::seed_from_u64(stream_seed(cfg.seed, ACCEPTANCE_STREAM + stage as u64));
    let settings = measure::RolloutSettings::default();
    (0..cfg.acceptance_rollouts).all(|_| {
        let e0 = cfg.envelope.sample(fraction, &mut rng);
        measure::rollout(game, basis, w, &e0, &settings)
            .actual
            .is_finite()
    })
}

/// Greedy operator (eq. 25) of `w` at `x` (with `g` column-major), written into `u`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn greedy_operator(
    basis: &dyn Basis,
    cost: &SaturatedCost,
    w: &[f64],
    x: &[f64],
    g: &[f64],
    grad: &mut [f64],
    scratch: &mut [f64],
    u: &mut [f64],
) {
    let n = x.len();
    basis.jacobian_tr_mul(x, w, grad, scratch);
    let mut gtv = [0.0; 4];
    for (c, o) in gtv.iter_mut().enumerate().take(u.len()) {
        *o = g[c * n..(c + 1) * n]
            .iter()
            .zip(&*grad)
            .map(|(a, b)| a * b)
            .sum();
    }
    cost.greedy(&gtv[..u.len()], u);
}

/// The HJI residual (eq. 22) of `V̂ = wᵀφ` at `x` with its greedy pair (eqs 24-25, the
/// adversary clamped into `adversary_bound`), and the scale `Q + R_s + γ²|u_a|²` it is
/// compared with.
#[allow(clippy::too_many_arguments)]
pub(crate) fn hji_residual(
    sys: &dyn DynSystem,
    basis: &dyn Basis,
    q: &dyn StateCost,
    cost: &SaturatedCost,
    gamma: f64,
    adversary_bound: Option<&[f64]>,
    w: &[f64],
    x: &[f64],
) -> (f64, f64) {
    let (n, m, p) = (sys.n(), sys.m(), sys.p());
    let mut f = vec![0.0; n];
    let mut g = vec![0.0; n * m];
    let mut k = vec![0.0; n * p];
    sys.eval(x, &mut f, &mut g, &mut k);
    let mut grad = vec![0.0; n];
    let mut scratch = vec![0.0; basis.scratch_len()];
    let mut u = vec![0.0; m];
    greedy_operator(basis, cost, w, x, &g, &mut grad, &mut scratch, &mut u);
    let g2 = gamma * gamma;
    let mut ua = vec![0.0; p];
    adversary_of_gradient(&k, &grad, g2, adversary_bound, &mut ua);
    let mut xdot = f.clone();
    for (c, uc) in u.iter().enumerate() {
        for (o, a) in xdot.iter_mut().zip(&g[c * n..(c + 1) * n]) {
            *o += a * uc;
        }
    }
    for (c, uc) in ua.iter().enumerate() {
        for (o, a) in xdot.iter_mut().zip(&k[c * n..(c + 1) * n]) {
            *o += a * uc;
        }
    }
    let ua2: f64 = ua.iter().map(|v| v * v).sum();
    let vdot: f64 = grad.iter().zip(&xdot).map(|(a, b)| a * b).sum();
    let (qx, rs) = (q.q(x), cost.cost(&u));
    (qx + vdot + rs - g2 * ua2, qx + rs + g2 * ua2)
}

pub(crate) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = v.len() / 2;
    if v.len() % 2 == 1 {
        v[k]
    } else {
        0.5 * (v[k - 1] + v[k])
    }
}

/// The basis of a configuration: `QuadraticNetworkBasis::random` on the seed's network
/// stream.
pub fn network_of(cfg: &PretrainConfig) -> Result<QuadraticNetworkBasis, BasisError> {
    QuadraticNetworkBasis::random(
        NetworkDims {
            n: 12,
            h1: cfg.h1,
            h2: cfg.h2,
        },
        &cfg.input_scales,
        stream_seed(cfg.seed, NETWORK_STREAM),
    )
}

/// `first` followed by the saturation features, if any.
fn stacked<'a>(
    first: &'a (dyn Basis + Sync),
    saturation: Option<&'a SaturationFeatures>,
) -> Result<Option<Stacked<&'a (dyn Basis + Sync), &'a SaturationFeatures>>, BasisError> {
    saturation
        .map(|f| {
            Stacked::new(first, f).ok_or(BasisError::Dimension {
                what: "saturation features",
                got: f.dim(),
                expected: first.dim(),
            })
        })
        .transpose()
}

/// Runs the staged policy iteration (module docs). `progress` is called after each stage.
pub fn pretrain(
    plant: &Plant,
    cfg: &PretrainConfig,
    progress: &mut dyn FnMut(usize, &StageRecord),
) -> Result<PretrainResult, PretrainError> {
    cfg.validate()?;
    let basis = network_of(cfg)?;
    let qcost = cfg.game.state_cost()?;
    let rcost = cfg.game.input_cost()?;
    let hover = cfg.game.hover_game(plant)?;
    let sys = cfg.game.system(plant);
    let q_fn = |x: &[f64]| qcost.q(x);
    let quad = QuadraticBasis::new(12);
    let saturation = if cfg.saturation_features {
        // K row-major 4 x 12, in the game's (SI) inputs like the bounds.
        let k = &hover.solution.k;
        let gain: Vec<f64> = (0..k.nrows())
            .flat_map(|r| (0..k.ncols()).map(move |c| k[(r, c)]))
            .collect();
        Some(SaturationFeatures::new(12, &gain, &cfg.game.input_bound)?)
    } else {
        None
    };
    // The critic of each kind of stage, and where its weights sit in the full vector
    // `[quadratic; network; saturation]`.
    let sat = saturation.as_ref();
    let (full_stack, quad_stack) = (stacked(&basis, sat)?, stacked(&quad, sat)?);
    let (full_basis, quad_basis): (&(dyn Basis + Sync), &(dyn Basis + Sync)) =
        match (&full_stack, &quad_stack) {
            (Some(full), Some(q)) => (full, q),
            _ => (&basis, &quad),
        };
    let n_sat = saturation.as_ref().map_or(0, |f| f.len());
    let slots = |network: bool| -> Vec<usize> {
        let first = if network { basis.len() } else { 78 };
        (0..first).chain(basis.len()..basis.len() + n_sat).collect()
    };
    let mut weights = vec![0.0; basis.len() + n_sat];
    weights[..78].copy_from_slice(hover.critic.as_slice());
    let opts = NonlinearPiOptions {
        tolerance: 1e-9,
        inner_tolerance: 1e-10,
        max_outer: cfg.max_outer,
        max_inner: cfg.max_inner,
        // The rate loop's pole near -257 s⁻¹ (DESIGN.md §10) needs an RK4 step well below
        // 2.8/257 s; 16 trajectories keep the check to a few percent of a stage.
        stability_check: Some(StabilityCheck {
            horizon: 15.0,
            integrator: HorizonIntegrator::Rk4 { step: 0.004 },
            max_ratio: 0.5,
            max_trajectories: 16,
        }),
        // The value-sign test: a 12-state horizon simulation per inner iteration would
        // dominate a stage (PolicyCheck).
        policy_check: PolicyCheck::PositiveValue,
        min_rcond: 1e-13,
        bellman: cfg.bellman,
    };
    let adversary_bound = cfg.game.adversary_box();
    let fractions: Vec<f64> = (0..cfg.stages).map(|i| cfg.fraction(i)).collect();
    let mut stages = Vec::new();
    let mut reached = 0.0;
    let bounds = rcost.saturation().bounds().to_vec();
    let game = measure::RolloutGame {
        system: &sys,
        q: &qcost,
        cost: &rcost,
        gamma: cfg.game.gamma,
        adversary_bound,
        gare_p: hover.p().as_slice(),
    };
    for (i, &fraction) in fractions.iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(cfg.seed, STAGE_STREAM + i as u64));
        let along = cfg.along_trajectories.filter(|_| reached > 0.0);
        let points: Vec<Vec<f64>> = (0..cfg.samples)
            .map(|_| {
                let j = rng.random_range(0..=i);
                let e0 = cfg.envelope.sample(fractions[j], &mut rng);
                let Some(horizon) = along else {
                    return e0.to_vec();
                };
                if !rng.random_bool(0.5) {
                    return e0.to_vec();
                }
                let t = horizon * rng.random_range(0.0..1.0);
                measure::flow(&game, full_basis, &weights, &e0, t, 0.004)
                    .map_or(e0, |(x, _)| x)
                    .to_vec()
            })
            .collect();
        let network = fraction >= cfg.network_from;
        let stage_basis = if network { full_basis } else { quad_basis };
        let stage_slots = slots(network);
        let prob = NonlinearPiProblem {
            system: &sys,
            basis: stage_basis,
            q: &q_fn,
            cost: &rcost,
            gamma: cfg.game.gamma,
            adversary_bound,
        };
        // The previous greedy policy, kept strictly inside the bounds: ū tanh(v/ū) rounds to
        // ±ū far out, which the PI's start check rejects (R_s's gradient is infinite there).
        let w_start: Vec<f64> = stage_slots.iter().map(|&k| weights[k]).collect();
        let start = |x: &[f64], u: &mut [f64]| {
            let mut f = [0.0; 12];
            let mut g = [0.0; 48];
            let mut k = [0.0; 48];
            sys.eval(x, &mut f, &mut g, &mut k);
            let mut grad = [0.0; 12];
            let mut scratch = vec![0.0; stage_basis.scratch_len()];
            greedy_operator(
                stage_basis,
                &rcost,
                &w_start,
                x,
                &g,
                &mut grad,
                &mut scratch,
                u,
            );
            for (v, b) in u.iter_mut().zip(&bounds) {
                *v = v.clamp(-b * (1.0 - 1e-12), b * (1.0 - 1e-12));
            }
        };
        let res = nonlinear_policy_iteration(
            &prob,
            InitialPolicy::Feedback(&start),
            &Samples::Points(points.clone()),
            &opts,
        );
        let mut record = StageRecord {
            fraction,
            samples: cfg.samples,
            status: StageStatus::Error,
            accepted: false,
            outer_iterations: 0,
            last_change: None,
            bellman_rms: None,
            hji_median: None,
        };
        match res {
            Ok(r) => {
                record.outer_iterations = r.outer_iterations;
                record.last_change = r.changes.last().copied().filter(|v| v.is_finite());
                record.bellman_rms = Some(r.bellman_rms).filter(|v| v.is_finite());
                record.status = match r.status {
                    PiStatus::Converged => StageStatus::Converged,
                    PiStatus::MaxIterations { .. } => StageStatus::MaxIterations,
                    PiStatus::LostStability { .. } => StageStatus::LostStability,
                };
                let mut ok = !matches!(r.status, PiStatus::LostStability { .. })
                    && r.weights.iter().all(|v| v.is_finite());
                if ok && !greedy_pair_returns(&game, stage_basis, &r.weights, cfg, i, fraction) {
                    record.status = StageStatus::GreedyPairUnstable;
                    ok = false;
                }
                if ok {
                    let mut rel: Vec<f64> = points
                        .iter()
                        .map(|x| {
                            let (res, scale) = hji_residual(
                                &sys,
                                stage_basis,
                                &qcost,
                                &rcost,
                                cfg.game.gamma,
                                adversary_bound,
                                &r.weights,
                                x,
                            );
                            (res / scale).abs()
                        })
                        .collect();
                    record.hji_median = Some(median(&mut rel)).filter(|v| v.is_finite());
                    record.accepted = true;
                    for (&k, &v) in stage_slots.iter().zip(&r.weights) {
                        weights[k] = v;
                    }
                    reached = fraction;
                }
            }
            Err(e) => {
                record.status = match e {
                    PiError::InitialPolicyNotStabilizing { .. } => StageStatus::NotStabilizing,
                    PiError::RankDeficient { .. } => StageStatus::RankDeficient,
                    _ => StageStatus::Error,
                };
            }
        }
        let accepted = record.accepted;
        progress(i, &record);
        stages.push(record);
        if !accepted {
            break;
        }
    }
    Ok(PretrainResult {
        basis,
        saturation,
        weights,
        stages,
        reached_fraction: reached,
        gare_p: hover.p().clone(),
    })
}
