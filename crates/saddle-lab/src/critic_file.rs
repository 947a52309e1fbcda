//! Pre-trained critic weights as a versioned JSON file: the frozen network `θ` and the
//! output weights `W` of a [`QuadraticNetworkBasis`] (the critic `V̂ = Wᵀφ`, eq. 30), with
//! the game it solves and how it was trained.
//!
//! ```json
//! {
//!   "format": "saddle-critic",          // fixed
//!   "version": 1,                       // this reader reads version 1 only
//!   "basis": "quadratic_network",       // QuadraticNetworkBasis
//!   "dims": { "n": 12, "h1": 32, "h2": 32 },
//!   "input_scales": [ ... n ... ],      // c: the network sees e ⊘ c
//!   "theta": [ ... ],                   // [W1 (h1 x n), b1, W2 (h2 x h1), b2], row-major
//!   "weights": [ ... ],                 // n(n+1)/2 quadratic weights (DESIGN.md §2), then h2,
//!                                       // then one per saturation feature
//!   "saturation": { "gain": [m x n], "bounds": [m] },   // optional: SaturationFeatures
//!   "kinematic_value": {                // optional: KinematicValue, weight 1 after `weights`
//!     "saturation_widths": [12],        // the coordinates it was fitted in (null: unsaturated)
//!     "scales": [k], "radial", "gate", "coefficients": [2 + k + k(k+1)/2],
//!     "fit": { "points", "tail_tolerance", "rows", "diverged", "median_error",
//!              "worst_error" },
//!     "unactuated": { "yaw", "scales": [6], "gate", "length", "coefficients": [34],
//!                     "rows", "median_error", "worst_error" } (optional: UnactuatedValue,
//!                     fitted to the same returns, flown in place of the kinematic term) },
//!   "game": { "vehicle", "yaw", "gamma", "q", "r", "input_bound": [4],
//!             "adversary": "matched", "adversary_bound": [4] (absent: unbounded),
//!             "barrier": { "form", "rho", "limit" },
//!             "position_cost": { "form": "pseudo_huber", "widths": [3] (null: quadratic) }
//!             (absent: the quadratic position cost) },
//!   "training": { "seed", "h1", "h2", "stages", "first_fraction", "samples", "max_outer",
//!                 "max_inner", "network_from", "acceptance_rollouts" (absent: 16),
//!                 "along_trajectories" (absent: the box points),
//!                 "bellman_interval": { "horizon", "step", "weight" (absent: interval
//!                 rows only) } (absent: the differential form),
//!                 "envelope": {...}, "records": [ {fraction, samples, status,
//!                 accepted, outer_iterations, last_change, bellman_rms, hji_median} ],
//!                 "reached_fraction" }
//! }
//! ```
//!
//! Every number is written by `serde_json`'s shortest round-trip formatting; its default
//! parser may return a neighbouring float (one ulp), so reproducibility is checked on the
//! text. Loading checks the format tag, the version, the basis kind, every
//! length and every value's finiteness, and each error names the key (`theta[17]`). Saving
//! writes a temporary file in the target's folder and renames it over the target, so a reader
//! never sees half a file.
//!
//! Two files ship ([`SHIPPED_FILES`], named in a scenario by keyword). The default
//! (`crates/saddle-lab/data/critic_default.json`, [`CriticFile::shipped`], `"shipped"`) is the
//! output of `saddle pretrain` with its default settings, in the paper's quadratic game. The
//! second (`crates/saddle-lab/data/critic_huber.json`, `"shipped-huber"`) is of the game whose
//! position cost saturates (pseudo-Huber widths 0.5, 0.5, 2.5 m), with the unactuated value
//! term fitted to the returns from 2000 points: `saddle pretrain --position-cost 0.5,0.5,2.5
//! --unactuated-value --kinematic-points 2000` ([`HUBER_POSITION_WIDTHS`],
//! [`HUBER_KINEMATIC_POINTS`]).

use std::io::Write;
use std::path::Path;

use saddle_core::basis::{
    BasisError, KinematicValue, NetworkDims, QuadraticNetworkBasis, SaturationFeatures,
};
use saddle_core::check::FieldError;
use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

use crate::policy_iteration::BellmanForm;
use crate::pretrain::{Envelope, PretrainConfig, PretrainGame, PretrainResult, StageRecord};

/// The `format` tag.
pub const FORMAT: &str = "saddle-critic";
/// The version this code writes and reads.
pub const VERSION: u32 = 1;
/// The only `basis` kind of version 1.
pub const BASIS_KIND: &str = "quadratic_network";

/// The shipped default file's text.
pub const SHIPPED: &str = include_str!("../data/critic_default.json");

/// The shipped file of the game with a saturating position cost: its text.
pub const SHIPPED_HUBER: &str = include_str!("../data/critic_huber.json");

/// The pseudo-Huber position widths (m) of [`SHIPPED_HUBER`]'s game: of the two tried with
/// the unactuated value term (DESIGN.md §13; the other 1, 1, 5 m), the one whose value is
/// the closer to the rollout returns.
pub const HUBER_POSITION_WIDTHS: [f64; 3] = [0.5, 0.5, 2.5];

/// The envelope points whose returns [`SHIPPED_HUBER`]'s value terms are fitted to: twice
/// as many gave the same value check (DESIGN.md §13) for half again the training time.
pub const HUBER_KINEMATIC_POINTS: usize = 2000;

/// The shipped files by the keyword a scenario's `controller.critic_file` names them with,
/// and each file's name for messages.
pub const SHIPPED_FILES: [(&str, &str, &str); 2] = [
    ("shipped", "critic_default.json (shipped)", SHIPPED),
    (
        "shipped-huber",
        "critic_huber.json (shipped)",
        SHIPPED_HUBER,
    ),
];

/// The online learner's prior weight on a critic file's weights
/// ([`saddle_core::learner::LearnerConfig::prior_weight`]) when a scenario flies one: the
/// stack lies in a small box about the reference, where the network features are almost
/// quadratic forms and so only weakly excited; without a prior, policy iteration on that
/// stack moves their weights freely, and with them the value far out (DESIGN.md §13).
/// Measured on the shipped file: every value from 1e-5 to 1 flies all 20 envelope starts
/// of `scenarios/paper/global_starts.toml` with the error clip, 0 leaves 15 of them diverging;
/// 1e-3 is the middle of that range, and it flies the main mission without the clip. A scenario sets another with
/// `[controller.learner] prior_weight`.
pub const CRITIC_FILE_PRIOR_WEIGHT: f64 = 1e-3;

/// Why a critic file could not be read, used or written.
#[derive(Debug, thiserror::Error)]
pub enum CriticFileError {
    /// The file could not be read or written.
    #[error("{origin}: {source}")]
    Io {
        /// The file.
        origin: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Not JSON, or a key has the wrong type, is missing or unknown.
    #[error("{origin}: field `{field}`: {message}")]
    Parse {
        /// The file, or `<string>`.
        origin: String,
        /// Dotted path of the key (`.` for the document).
        field: String,
        /// The parser's message.
        message: String,
    },
    /// A key has an unusable value.
    #[error("{origin}: {source}")]
    Invalid {
        /// The file, or `<string>`.
        origin: String,
        /// What is wrong, naming the key.
        #[source]
        source: FieldError,
    },
}

/// The `dims` table.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dims {
    /// State dimension.
    pub n: usize,
    /// First hidden width.
    pub h1: usize,
    /// Second hidden width (network features).
    pub h2: usize,
}

/// The barrier of the game's state cost.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BarrierRecord {
    /// `log_flat4`: `ρ (-ln(1 - a²/k²) - a²/k²)` on roll and pitch
    /// (`saddle_quad::controllers::tilt_barrier`).
    pub form: String,
    /// Weight `ρ`.
    pub rho: f64,
    /// Tilt limit `k` (rad).
    pub limit: f64,
}

/// The `game` table: what the critic is a value of.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GameRecord {
    /// The plant (`bebop2`).
    pub vehicle: String,
    /// Hover yaw `ψ_d` (rad).
    pub yaw: f64,
    /// Attenuation level γ.
    pub gamma: f64,
    /// `Q = q eᵀe + B(e)`.
    pub q: f64,
    /// `R = r I`.
    pub r: f64,
    /// Operator bounds `ū` of `R_s` (eq. 16).
    pub input_bound: [f64; 4],
    /// `matched` (`k = g`).
    pub adversary: String,
    /// The adversary's box (`None`, absent from the file: unbounded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adversary_bound: Option<[f64; 4]>,
    /// The tilt barrier.
    pub barrier: BarrierRecord,
    /// The position cost that saturates (absent from the file: the quadratic `q e_ξᵀe_ξ`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_cost: Option<PositionCostRecord>,
}

/// The position part of the game's state cost
/// (`saddle_quad::controllers::position_cost`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionCostRecord {
    /// `pseudo_huber`: `q 2c² (√(1 + (e/c)²) - 1)` per axis.
    pub form: String,
    /// The widths `c` (m) of `x, y, z` (`null`: that axis quadratic).
    pub widths: [Option<f64>; 3],
}

impl PositionCostRecord {
    /// The record of `widths` (`INFINITY` is `null`), `None` when every axis is quadratic.
    pub fn of(widths: [f64; 3]) -> Option<Self> {
        widths.iter().any(|w| w.is_finite()).then(|| Self {
            form: "pseudo_huber".into(),
            widths: widths.map(|w| w.is_finite().then_some(w)),
        })
    }

    /// The widths as the cost takes them (`INFINITY` for `null`).
    pub fn widths(&self) -> [f64; 3] {
        self.widths.map(|w| w.unwrap_or(f64::INFINITY))
    }
}

/// The `training` table: how to reproduce the file and what each stage did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingRecord {
    /// Seed.
    pub seed: u64,
    /// Number of stages asked for.
    pub stages: usize,
    /// First box as a fraction of the envelope.
    pub first_fraction: f64,
    /// Samples per stage.
    pub samples: usize,
    /// Outer iterations per stage.
    pub max_outer: usize,
    /// Inner iterations per outer one.
    pub max_inner: usize,
    /// Envelope fraction from which stages fit the network weights too.
    pub network_from: f64,
    /// Rollouts of each stage's greedy pair before it was accepted; absent: the default, 16.
    #[serde(
        default = "default_acceptance_rollouts",
        skip_serializing_if = "is_default_acceptance_rollouts"
    )]
    pub acceptance_rollouts: usize,
    /// [`PretrainConfig::along_trajectories`] (absent: the box points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub along_trajectories: Option<f64>,
    /// The interval Bellman rows the evaluations fitted
    /// ([`BellmanForm`]); absent: the differential
    /// form at the samples alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bellman_interval: Option<IntervalRecord>,
    /// The envelope's half-widths.
    pub envelope: Envelope,
    /// One record per stage run.
    pub records: Vec<StageRecord>,
    /// Envelope fraction of the last accepted stage.
    pub reached_fraction: f64,
}

/// `training.bellman_interval`: the interval rows of [`BellmanForm::Interval`] (no `weight`)
/// or [`BellmanForm::Joint`] (with the differential rows, their weight).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntervalRecord {
    /// `T` (s).
    pub horizon: f64,
    /// RK4 step (s).
    pub step: f64,
    /// Weight of the interval rows beside the differential ones; absent: interval rows only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
}

/// [`PretrainConfig::acceptance_rollouts`]'s default, assumed when a file does not say.
pub const DEFAULT_ACCEPTANCE_ROLLOUTS: usize = 16;

fn default_acceptance_rollouts() -> usize {
    DEFAULT_ACCEPTANCE_ROLLOUTS
}

fn is_default_acceptance_rollouts(n: &usize) -> bool {
    *n == DEFAULT_ACCEPTANCE_ROLLOUTS
}

/// The saturation-scale features of a critic (`saddle_core::basis::SaturationFeatures`):
/// the gain `K` (row-major `m x n`) and the bounds `ū` their arguments `K_j e/ū_j` use.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaturationRecord {
    /// `K`, row-major `m x n`.
    pub gain: Vec<f64>,
    /// `ū` (length `m`).
    pub bounds: Vec<f64>,
}

/// The kinematic value term of a critic ([`saddle_core::basis::KinematicValue`]) and the fit
/// that gave it ([`crate::pretrain::kinematic`]). It is the value correction of the critic in
/// the saturated coordinates it was fitted in; its weight is 1, after [`CriticFile::weights`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicValueRecord {
    /// The saturated coordinates' widths (`null`: the state unsaturated).
    pub saturation_widths: Vec<Option<f64>>,
    /// Scales `ℓ` of the kinematic states it reads.
    pub scales: Vec<f64>,
    /// Number of radial (position) states.
    pub radial: usize,
    /// Gate radius `δ` (scaled units).
    pub gate: f64,
    /// Exponent coefficients `[c, b, A (upper, by rows), a]`.
    pub coefficients: Vec<f64>,
    /// How it was fitted.
    pub fit: KinematicFitRecord,
    /// The unactuated value term fitted to the same returns in the same coordinates, flown in
    /// place of this one (its weight 1 after [`CriticFile::weights`]); absent: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unactuated: Option<UnactuatedValueRecord>,
}

/// `kinematic_value.unactuated`: the term of `saddle_quad::unactuated_value`, and its fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnactuatedValueRecord {
    /// The reference yaw `ψ_ref` (rad) whose thrust axis it reads across.
    pub yaw: f64,
    /// The gate's scales `ℓ` of the position and attitude errors.
    pub scales: [f64; 6],
    /// Gate radius `δ` (scaled units).
    pub gate: f64,
    /// Length `L` (m) of the cubic terms.
    pub length: f64,
    /// The coefficients of its features.
    pub coefficients: Vec<f64>,
    /// Returns the fit used.
    pub rows: usize,
    /// Median relative error of the critic plus this term against the returns.
    pub median_error: f64,
    /// The largest.
    pub worst_error: f64,
}

impl UnactuatedValueRecord {
    fn of(fit: &crate::pretrain::kinematic::UnactuatedFit) -> Self {
        let t = &fit.term;
        Self {
            yaw: t.yaw(),
            scales: *t.scales(),
            gate: t.gate(),
            length: t.length(),
            coefficients: t.coefficients().to_vec(),
            rows: fit.stats.rows,
            median_error: fit.stats.median_error,
            worst_error: fit.stats.worst_error,
        }
    }

    /// The term on the 12-state error.
    pub fn term(&self) -> Result<UnactuatedValue, BasisError> {
        UnactuatedValue::new(
            self.yaw,
            &self.scales,
            self.gate,
            self.length,
            &self.coefficients,
        )
    }

    fn validate(&self) -> Result<(), FieldError> {
        check_len(
            "kinematic_value.unactuated.coefficients",
            self.coefficients.len(),
            UNACTUATED_FEATURES,
        )?;
        match self.term() {
            Ok(_) => Ok(()),
            Err(BasisError::KinematicParameter { what, index }) => Err(FieldError::invalid(
                match what {
                    "scale" => format!("kinematic_value.unactuated.scales[{index}]"),
                    "gate radius" => "kinematic_value.unactuated.gate".into(),
                    "length" => "kinematic_value.unactuated.length".into(),
                    "reference yaw" => "kinematic_value.unactuated.yaw".into(),
                    _ => format!("kinematic_value.unactuated.coefficients[{index}]"),
                },
                "must be finite (scales, gate and length: and > 0)",
            )),
            Err(e) => Err(FieldError::invalid(
                "kinematic_value.unactuated",
                e.to_string(),
            )),
        }
    }
}

/// `kinematic_value.fit`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicFitRecord {
    /// Rollouts (points uniform in the envelope, from the training seed's own stream).
    pub points: usize,
    /// The rollouts' tail tolerance.
    pub tail_tolerance: f64,
    /// Returns the fit used.
    pub rows: usize,
    /// Rollouts that did not return.
    pub diverged: usize,
    /// Median relative error of the critic plus the term against the returns.
    pub median_error: f64,
    /// The largest.
    pub worst_error: f64,
}

impl KinematicValueRecord {
    fn of(fit: &crate::pretrain::kinematic::KinematicFit) -> Self {
        let t = &fit.term;
        Self {
            saturation_widths: fit
                .config
                .widths
                .iter()
                .map(|w| w.is_finite().then_some(*w))
                .collect(),
            scales: t.scales().to_vec(),
            radial: t.radial(),
            gate: t.gate(),
            coefficients: t.coefficients().to_vec(),
            fit: KinematicFitRecord {
                points: fit.config.points,
                tail_tolerance: fit.config.tail_tolerance,
                rows: fit.stats.rows,
                diverged: fit.stats.diverged,
                median_error: fit.stats.median_error,
                worst_error: fit.stats.worst_error,
            },
            unactuated: fit.unactuated.as_ref().map(UnactuatedValueRecord::of),
        }
    }

    /// The widths as the coordinates take them (`INFINITY` for `null`).
    pub fn widths(&self) -> [f64; 12] {
        core::array::from_fn(|i| {
            self.saturation_widths
                .get(i)
                .copied()
                .flatten()
                .unwrap_or(f64::INFINITY)
        })
    }

    /// The term on the 12-state error.
    pub fn term(&self) -> Result<KinematicValue, BasisError> {
        KinematicValue::new(12, &self.scales, self.radial, self.gate, &self.coefficients)
    }

    fn validate(&self) -> Result<(), FieldError> {
        check_len(
            "kinematic_value.saturation_widths",
            self.saturation_widths.len(),
            12,
        )?;
        for (i, w) in self.saturation_widths.iter().enumerate() {
            if let Some(w) = w {
                saddle_core::check::positive(
                    &format!("kinematic_value.saturation_widths[{i}]"),
                    *w,
                )?;
            }
        }
        let k = self.scales.len();
        if k == 0 || k > saddle_core::basis::MAX_KINEMATIC {
            return Err(FieldError::invalid(
                "kinematic_value.scales",
                format!(
                    "has {k} entries, expected 1..={}",
                    saddle_core::basis::MAX_KINEMATIC
                ),
            ));
        }
        check_len(
            "kinematic_value.coefficients",
            self.coefficients.len(),
            saddle_core::basis::kinematic_coefficients(k),
        )?;
        if self.radial == 0 || self.radial > k {
            return Err(FieldError::invalid(
                "kinematic_value.radial",
                format!("must be in 1..={k}, got {}", self.radial),
            ));
        }
        if let Some(u) = &self.unactuated {
            u.validate()?;
        }
        match self.term() {
            Ok(_) => Ok(()),
            Err(BasisError::KinematicParameter { what, index }) => Err(FieldError::invalid(
                match what {
                    "scale" => format!("kinematic_value.scales[{index}]"),
                    "gate radius" => "kinematic_value.gate".into(),
                    _ => format!("kinematic_value.coefficients[{index}]"),
                },
                "must be finite (scales and gate: and > 0)",
            )),
            Err(e) => Err(FieldError::invalid("kinematic_value", e.to_string())),
        }
    }
}

/// A critic file (module docs).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CriticFile {
    /// [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// [`BASIS_KIND`].
    pub basis: String,
    /// Network shape.
    pub dims: Dims,
    /// Input scales `c`.
    pub input_scales: Vec<f64>,
    /// Flat network parameters `θ`.
    pub theta: Vec<f64>,
    /// Critic weights `W`.
    pub weights: Vec<f64>,
    /// The saturation-scale features after the network's, if the critic has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation: Option<SaturationRecord>,
    /// The kinematic value term, if the file has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kinematic_value: Option<KinematicValueRecord>,
    /// The game.
    pub game: GameRecord,
    /// The training.
    pub training: TrainingRecord,
}

fn check_len(key: &'static str, got: usize, expected: usize) -> Result<(), FieldError> {
    if got == expected {
        Ok(())
    } else {
        Err(FieldError::invalid(
            key,
            format!("has {got} entries, expected {expected}"),
        ))
    }
}

impl CriticFile {
    /// The file of a pre-training run with configuration `cfg`, and the kinematic value
    /// term fitted after it, if any ([`crate::pretrain::kinematic::fit_kinematic_value`]).
    pub fn from_pretrain(
        cfg: &PretrainConfig,
        res: &PretrainResult,
        kinematic: Option<&crate::pretrain::kinematic::KinematicFit>,
    ) -> Self {
        let d = res.basis.dims();
        let g: &PretrainGame = &cfg.game;
        Self {
            format: FORMAT.into(),
            version: VERSION,
            basis: BASIS_KIND.into(),
            dims: Dims {
                n: d.n,
                h1: d.h1,
                h2: d.h2,
            },
            input_scales: res.basis.input_scales().to_vec(),
            theta: res.basis.params().to_vec(),
            weights: res.weights.clone(),
            saturation: res.saturation.as_ref().map(|f| SaturationRecord {
                gain: f.gain().to_vec(),
                bounds: f.bounds().to_vec(),
            }),
            kinematic_value: kinematic.map(KinematicValueRecord::of),
            game: GameRecord {
                vehicle: "bebop2".into(),
                yaw: g.yaw,
                gamma: g.gamma,
                q: g.q,
                r: g.r,
                input_bound: g.input_bound,
                adversary: "matched".into(),
                adversary_bound: g.adversary_bound,
                barrier: BarrierRecord {
                    form: "log_flat4".into(),
                    rho: g.barrier_rho,
                    limit: g.tilt_limit,
                },
                position_cost: g.position_cost.and_then(PositionCostRecord::of),
            },
            training: TrainingRecord {
                seed: cfg.seed,
                stages: cfg.stages,
                first_fraction: cfg.first_fraction,
                samples: cfg.samples,
                max_outer: cfg.max_outer,
                max_inner: cfg.max_inner,
                network_from: cfg.network_from,
                acceptance_rollouts: cfg.acceptance_rollouts,
                along_trajectories: cfg.along_trajectories,
                bellman_interval: match cfg.bellman {
                    BellmanForm::Pointwise => None,
                    BellmanForm::Interval { horizon, step } => Some(IntervalRecord {
                        horizon,
                        step,
                        weight: None,
                    }),
                    BellmanForm::Joint {
                        horizon,
                        step,
                        weight,
                    } => Some(IntervalRecord {
                        horizon,
                        step,
                        weight: Some(weight),
                    }),
                },
                envelope: cfg.envelope,
                records: res.stages.clone(),
                reached_fraction: res.reached_fraction,
            },
        }
    }

    /// Checks tag, version, kind, lengths and finiteness (module docs); errors name the key.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.format != FORMAT {
            return Err(FieldError::invalid(
                "format",
                format!("must be \"{FORMAT}\", got \"{}\"", self.format),
            ));
        }
        if self.version != VERSION {
            return Err(FieldError::invalid(
                "version",
                format!("this build reads version {VERSION}, got {}", self.version),
            ));
        }
        if self.basis != BASIS_KIND {
            return Err(FieldError::invalid(
                "basis",
                format!("must be \"{BASIS_KIND}\", got \"{}\"", self.basis),
            ));
        }
        let dims = self.network_dims();
        for (key, v) in [
            ("dims.n", dims.n),
            ("dims.h1", dims.h1),
            ("dims.h2", dims.h2),
        ] {
            if v == 0 || v > saddle_core::basis::MAX_WIDTH {
                return Err(FieldError::invalid(
                    key,
                    format!("must be in 1..={}, got {v}", saddle_core::basis::MAX_WIDTH),
                ));
            }
        }
        check_len("input_scales", self.input_scales.len(), dims.n)?;
        check_len("theta", self.theta.len(), dims.param_len())?;
        let n_sat = match &self.saturation {
            Some(sat) => {
                let m = sat.bounds.len();
                if m == 0 {
                    return Err(FieldError::invalid("saturation.bounds", "is empty"));
                }
                check_len("saturation.gain", sat.gain.len(), m * dims.n)?;
                saddle_core::check::finite_all("saturation.gain", &sat.gain)?;
                for (i, &b) in sat.bounds.iter().enumerate() {
                    saddle_core::check::positive(&format!("saturation.bounds[{i}]"), b)?;
                }
                m
            }
            None => 0,
        };
        check_len("weights", self.weights.len(), dims.basis_len() + n_sat)?;
        saddle_core::check::finite_all("input_scales", &self.input_scales)?;
        if let Some(i) = self.input_scales.iter().position(|c| *c <= 0.0) {
            return Err(FieldError::new(
                format!("input_scales[{i}]"),
                saddle_core::check::Problem::NotPositive(self.input_scales[i]),
            ));
        }
        saddle_core::check::finite_all("theta", &self.theta)?;
        saddle_core::check::finite_all("weights", &self.weights)?;
        if let Some(k) = &self.kinematic_value {
            k.validate()?;
        }
        let g = &self.game;
        for (key, v) in [
            ("game.yaw", g.yaw),
            ("game.gamma", g.gamma),
            ("game.q", g.q),
            ("game.r", g.r),
            ("game.barrier.rho", g.barrier.rho),
            ("game.barrier.limit", g.barrier.limit),
        ] {
            saddle_core::check::finite(key, v)?;
        }
        saddle_core::check::finite_all("game.input_bound", &g.input_bound)?;
        if g.barrier.form != "log_flat4" {
            return Err(FieldError::invalid(
                "game.barrier.form",
                format!(
                    "unknown barrier `{}` (this reader knows log_flat4)",
                    g.barrier.form
                ),
            ));
        }
        if let Some(p) = &g.position_cost {
            if p.form != "pseudo_huber" {
                return Err(FieldError::invalid(
                    "game.position_cost.form",
                    format!(
                        "unknown position cost `{}` (this reader knows pseudo_huber)",
                        p.form
                    ),
                ));
            }
            saddle_quad::controllers::position_cost::PositionCost::named(
                p.widths(),
                "game.position_cost.widths",
            )?;
        }
        if g.adversary != "matched" {
            return Err(FieldError::invalid(
                "game.adversary",
                format!(
                    "unknown adversary map `{}` (this reader knows matched)",
                    g.adversary
                ),
            ));
        }
        if let Some(b) = &g.adversary_bound {
            for (i, &v) in b.iter().enumerate() {
                saddle_core::check::positive(&format!("game.adversary_bound[{i}]"), v)?;
            }
        }
        Ok(())
    }

    fn network_dims(&self) -> NetworkDims {
        NetworkDims {
            n: self.dims.n,
            h1: self.dims.h1,
            h2: self.dims.h2,
        }
    }

    /// Parses and validates a file's text; `origin` names it in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Self, CriticFileError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            CriticFileError::Parse {
                origin: origin.into(),
                field,
                message: e.into_inner().to_string(),
            }
        })?;
        file.validate().map_err(|source| CriticFileError::Invalid {
            origin: origin.into(),
            source,
        })?;
        Ok(file)
    }

    /// Reads and validates the file at `path`.
    pub fn load(path: &Path) -> Result<Self, CriticFileError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| CriticFileError::Io {
            origin: origin.clone(),
            source,
        })?;
        Self::from_json(&text, &origin)
    }

    /// The shipped default ([`SHIPPED`]).
    pub fn shipped() -> Result<Self, CriticFileError> {
        Self::from_json(SHIPPED, SHIPPED_FILES[0].1)
    }

    /// The shipped file a keyword of [`SHIPPED_FILES`] names, `None` for another name.
    pub fn shipped_named(keyword: &str) -> Option<Result<Self, CriticFileError>> {
        SHIPPED_FILES
            .iter()
            .find(|f| f.0 == keyword)
            .map(|(_, origin, text)| Self::from_json(text, origin))
    }

    /// The shipped file `name` names as a keyword of [`SHIPPED_FILES`], else the file at the
    /// path `name` (relative to the working folder).
    pub fn named(name: &str) -> Result<Self, CriticFileError> {
        Self::shipped_named(name).unwrap_or_else(|| Self::load(Path::new(name)))
    }

    /// The file as pretty JSON text (with a final newline).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("plain data serializes");
        s.push('\n');
        s
    }

    /// Writes the file atomically: a temporary file in the same folder, then a rename.
    pub fn save(&self, path: &Path) -> Result<(), CriticFileError> {
        let origin = path.display().to_string();
        let io = |source| CriticFileError::Io {
            origin: origin.clone(),
            source,
        };
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => std::path::PathBuf::from("."),
        };
        let name = path
            .file_name()
            .ok_or_else(|| io(std::io::Error::other("the path names no file")))?;
        let tmp = dir.join(format!(
            ".{}.tmp-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        let result = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(self.to_json().as_bytes())?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result.map_err(io)
    }

    /// The critic basis: the frozen network of `theta` with `input_scales`.
    pub fn basis(&self) -> Result<QuadraticNetworkBasis, BasisError> {
        QuadraticNetworkBasis::from_params(self.network_dims(), &self.input_scales, &self.theta)
    }

    /// The saturation-scale features that follow the network basis, if any; the critic is
    /// then `saddle_core::basis::Stacked` of [`Self::basis`] and these.
    pub fn saturation_features(&self) -> Result<Option<SaturationFeatures>, BasisError> {
        self.saturation
            .as_ref()
            .map(|s| SaturationFeatures::new(self.dims.n, &s.gain, &s.bounds))
            .transpose()
    }

    /// The critic weights `W`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The game the file's critic is a value of, as the pre-training states it (its
    /// `game` table).
    pub fn pretrain_game(&self) -> PretrainGame {
        let g = &self.game;
        PretrainGame {
            yaw: g.yaw,
            gamma: g.gamma,
            q: g.q,
            r: g.r,
            input_bound: g.input_bound,
            adversary_bound: g.adversary_bound,
            barrier_rho: g.barrier.rho,
            tilt_limit: g.barrier.limit,
            position_cost: g.position_cost.as_ref().map(PositionCostRecord::widths),
        }
    }
}
