//! Flying a scenario: plant, reference, controller and adversary built from the file, one run
//! of the simulation loop ([`crate::sim`]), its log written and its metrics returned.
//!
//! A scenario whose `controller.after` names another file *continues* it: that file is flown
//! first (without its log), and this one starts with the learned controller as that flight
//! left it (weights, learner state), frozen if `controller.freeze`. The paper's attenuation
//! test (Fig. 14, eq. 62) is such a file: the main mission, then the frozen weights from
//! `e(0) = 0` under a finite-energy signal. [`fly_chain`] flies a whole chain, every log on.

use std::path::{Path, PathBuf};

use saddle_quad::controllers::learned::{
    CriticBasis, LearnedController, LearnedGame, LearnedSettings, Learning, NetworkCritic,
    StackDiagnostics, TiltBarrier, ADVERSARY_SHARE, ERROR_CLIP, SAMPLE_BOX,
};
use saddle_quad::controllers::position_cost::PositionCost;
use saddle_quad::controllers::se3::{Se3Controller, Se3Gains};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams};
use saddle_quad::input_scale::InputScale;
use saddle_quad::reference::FlatReference;

use super::learner::{learner_config, preset_settings};
use super::{ControllerKind, LearnedPreset, NormBound, Scenario, ScenarioError};
use crate::baselines::{self, Baseline, BaselineKind, GainOptions};
use crate::perturb::{AdversaryKind, AdversaryMap};
use crate::quad_game::{GameSettings, HoverGame, WarmStart};
use crate::sim::{CsvWriter, Metrics, Sim, SimResult, SimStatus};
use saddle_quad::reference::AnyReference;

/// Why a scenario could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    /// The file asks for something inconsistent that only building reveals (exit code 2).
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// Building or running failed (exit code 1): a Riccati solve, an infeasible reference, an
    /// unwritable log.
    #[error("{origin}: {what}: {source}")]
    Failed {
        /// The scenario file.
        origin: String,
        /// What was being done.
        what: &'static str,
        /// Why it failed: the typed error of the step (a `PlantError`, `QuadGameError`,
        /// `SimError`, ...), kept as the source so a caller can inspect it.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// The outcome of one flight.
#[derive(Debug)]
pub struct Flight {
    /// The loop's result (status, in-memory log, statistics).
    pub result: SimResult,
    /// Its metrics (window `sim.metrics_window`, the controller's γ).
    pub metrics: Metrics,
    /// The log file written, if any.
    pub log_path: Option<PathBuf>,
    /// Learned controller: relative distance of its critic weights from the hover-GARE
    /// weights, at construction and at the end of this flight.
    pub critic_rel_error: Option<(f64, f64)>,
    /// Learned controller: its history stack and critic-update counts at the end of this
    /// flight (held updates, targets rejected by the value-sign guard).
    pub stack: Option<StackDiagnostics>,
    /// `e(0)ᵀ P e(0)` of the first logged error with the hover-GARE `P`, when the run built
    /// the hover game (learned controller, `worst_case_gare` or an `error_clip` bound).
    pub gare_value_at_start: Option<f64>,
    /// Learned controller: its critic weights at the end of this flight.
    pub critic_weights: Option<Vec<f64>>,
}

/// One metric column of a sweep's results table: its name and how a flight computes it
/// (`NaN` where not defined).
#[derive(Clone, Copy)]
pub struct MetricColumn {
    /// Column name.
    pub name: &'static str,
    /// The flight's value.
    pub value: fn(&Flight) -> f64,
}

/// The metric columns a flight reports in a sweep's results table, in order, each name beside
/// its value. Wall time and the real-time factor are machine-dependent and go to
/// `timings.csv` instead. `rms_after_fault_m` is the RMS position error from the first fault's
/// onset to the end (`NaN` without faults). The last three are the learned controller's skipped least-squares
/// updates (held while its stack could not identify the critic; rejected by the value-sign
/// guard) and whether it learned (1, or 0 for [`Learning::NotLearned`]), `NaN` for other
/// controllers.
pub const METRICS: [MetricColumn; 13] = [
    MetricColumn {
        name: "rms_position_error_m",
        value: |f| f.metrics.rms_position_error_m,
    },
    MetricColumn {
        name: "max_position_error_m",
        value: |f| f.metrics.max_position_error_m,
    },
    MetricColumn {
        name: "max_tilt_deg",
        value: |f| f.metrics.max_tilt_deg,
    },
    MetricColumn {
        name: "cost_integral",
        value: |f| f.metrics.cost_integral,
    },
    MetricColumn {
        name: "ua_energy",
        value: |f| f.metrics.ua_energy,
    },
    MetricColumn {
        name: "attenuation_ratio",
        value: |f| f.metrics.attenuation_ratio.unwrap_or(f64::NAN),
    },
    MetricColumn {
        name: "l2_gain_slack",
        value: |f| f.metrics.l2_gain_slack.unwrap_or(f64::NAN),
    },
    MetricColumn {
        name: "sim_time_s",
        value: |f| f.metrics.sim_time_s,
    },
    MetricColumn {
        name: "diverged_at_s",
        value: |f| match &f.result.status {
            SimStatus::Diverged { t, .. } => *t,
            SimStatus::Completed | SimStatus::Crashed { .. } => f64::NAN,
        },
    },
    MetricColumn {
        name: "rms_after_fault_m",
        value: |f| f.metrics.rms_after_fault_m.unwrap_or(f64::NAN),
    },
    MetricColumn {
        name: "critic_held_updates",
        value: |f| f.stack.map_or(f64::NAN, |s| s.held_updates as f64),
    },
    MetricColumn {
        name: "critic_rejected_targets",
        value: |f| f.stack.map_or(f64::NAN, |s| s.rejected_targets as f64),
    },
    MetricColumn {
        name: "learned",
        value: |f| {
            f.stack.map_or(f64::NAN, |s| {
                f64::from(u8::from(s.learning() == Learning::Learned))
            })
        },
    },
];

/// The names of [`METRICS`], in order.
pub const METRIC_COLUMNS: [&str; METRICS.len()] = {
    let mut names = [""; METRICS.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = METRICS[i].name;
        i += 1;
    }
    names
};

impl Flight {
    /// Values for [`METRIC_COLUMNS`] (`NaN` where not defined).
    pub fn metric_values(&self) -> Vec<f64> {
        METRICS.iter().map(|c| (c.value)(self)).collect()
    }

    /// Empty when completed; else what stopped the run (the divergence check, or the ground
    /// and the contact speed), when, and the state.
    pub fn diagnostic(&self) -> String {
        self.result.status.diagnostic()
    }
}

/// How a flight ended, in [`RunResult::status`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightStatus {
    /// Flew its whole duration.
    Completed,
    /// A divergence check stopped it ([`RunResult::diagnostic`] says which).
    Diverged,
    /// It hit the ground faster than the touchdown speed ([`RunResult::diagnostic`] says
    /// when and how fast).
    Crashed,
}

impl FlightStatus {
    /// The status word of the loop's `status`.
    pub fn of(status: &SimStatus) -> Self {
        match status {
            SimStatus::Completed => Self::Completed,
            SimStatus::Diverged { .. } => Self::Diverged,
            SimStatus::Crashed { .. } => Self::Crashed,
        }
    }

    /// The word `saddle run` prints and result.json holds.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Diverged => "diverged",
            Self::Crashed => "crashed",
        }
    }
}

/// The learned controller's critic updates and history stack at the end of a flight.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LearnerSummary {
    /// Least-squares updates held because the stack could not identify the critic.
    pub held_updates: usize,
    /// Least-squares targets rejected by the value-sign guard.
    pub rejected_targets: usize,
    /// `σ_max / σ_min` of the stack matrix.
    pub stack_condition: f64,
    /// Points stored.
    pub stack_len: usize,
    /// Rank of the selection vectors.
    pub stack_rank: usize,
    /// Least-squares targets solved by forming and factoring the Gram.
    pub ls_factorisations: usize,
    /// Least-squares targets solved by conjugate gradients on the last factorisation.
    pub ls_iterative: usize,
    /// Conjugate-gradient steps over those.
    pub ls_cg_steps: usize,
    /// `"learned"`, or `"not_learned"` when the critic did not learn from its data
    /// ([`Learning`]: still held at the end, or more than half of its targets held or
    /// rejected).
    pub learning: LearningStatus,
}

/// [`Learning`] as result.json holds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LearningStatus {
    /// The critic learned from its data.
    Learned,
    /// It did not ([`Learning::NotLearned`]).
    NotLearned,
}

impl From<Learning> for LearningStatus {
    fn from(l: Learning) -> Self {
        match l {
            Learning::Learned => Self::Learned,
            Learning::NotLearned { .. } => Self::NotLearned,
        }
    }
}

/// One flight's result as `saddle run` writes it (`result.json`; keys in alphabetical order).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunResult {
    /// Controller name.
    pub controller: String,
    /// Empty when completed; else which check fired, when, and the state.
    pub diagnostic: String,
    /// The learned controller's summary (`None` for a baseline).
    pub learner: Option<LearnerSummary>,
    /// The log file written, if any.
    pub log: Option<String>,
    /// The flight's metrics.
    pub metrics: Metrics,
    /// Scenario name.
    pub name: String,
    /// The scenario file.
    pub scenario: String,
    /// The scenario's seed.
    pub seed: u64,
    /// How it ended.
    pub status: FlightStatus,
}

impl RunResult {
    /// The result of flying `s` as `flight`.
    pub fn new(s: &Scenario, flight: &Flight) -> Self {
        Self {
            controller: flight.result.controller.clone(),
            diagnostic: flight.diagnostic(),
            learner: flight.stack.map(|st| LearnerSummary {
                held_updates: st.held_updates,
                rejected_targets: st.rejected_targets,
                stack_condition: st.condition,
                stack_len: st.len,
                stack_rank: st.rank,
                ls_factorisations: st.ls.factorisations,
                ls_iterative: st.ls.iterative,
                ls_cg_steps: st.ls.steps,
                learning: st.learning().into(),
            }),
            log: flight.log_path.as_ref().map(|p| p.display().to_string()),
            metrics: flight.metrics.clone(),
            name: s.name.clone(),
            scenario: s.origin.clone(),
            seed: s.seed,
            status: FlightStatus::of(&flight.result.status),
        }
    }

    /// Pretty JSON with every object's keys in alphabetical order (metrics included), and a
    /// final newline.
    pub fn to_json(&self) -> String {
        serde_json::to_value(self)
            .and_then(|v| serde_json::to_string_pretty(&v))
            .unwrap_or_default()
            + "\n"
    }
}

fn failed(
    origin: &str,
    what: &'static str,
    source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
) -> FlyError {
    FlyError::Failed {
        origin: origin.to_string(),
        what,
        source: source.into(),
    }
}

/// Longest chain of `controller.after` files (a longer one is taken for a cycle).
pub const MAX_CHAIN: usize = 8;

/// Flies `s` once; writes `logs/<name>.csv` under `log_dir` when given and `output.log` is on.
/// If `s` continues another file (`controller.after`), that chain is flown first, without
/// logs (see the module docs).
pub fn fly(s: &Scenario, log_dir: Option<&Path>) -> Result<Flight, FlyError> {
    fly_with(s, log_dir, FlyOptions::default())
}

/// How to fly, beyond what the scenario file says.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FlyOptions {
    /// Time the loop's parts ([`crate::sim::SimResult::timing`]).
    pub timing: bool,
}

/// [`fly`] with options.
pub fn fly_with(
    s: &Scenario,
    log_dir: Option<&Path>,
    opts: FlyOptions,
) -> Result<Flight, FlyError> {
    let chain = chain_of(s)?;
    let mut flights = fly_chain_with(&chain, log_dir, opts)?;
    Ok(flights.pop().expect("a chain holds at least `s`"))
}

/// The files `s` continues (`controller.after`, each relative to the folder of the file that
/// names it), first flown first, their logs off, then `s` itself.
pub fn chain_of(s: &Scenario) -> Result<Vec<Scenario>, FlyError> {
    let mut chain = vec![s.clone()];
    loop {
        let cur = chain.last().expect("non-empty");
        let Some(after) = cur.controller.after.clone() else {
            break;
        };
        if chain.len() > MAX_CHAIN {
            return Err(ScenarioError::invalid(
                &s.origin,
                "controller.after",
                format!("more than {MAX_CHAIN} files continue one another (a cycle?)"),
            )
            .into());
        }
        let dir = Path::new(&cur.origin).parent().unwrap_or(Path::new(""));
        let path = dir.join(&after);
        let mut prev = super::load(&path).map_err(|e| {
            ScenarioError::invalid(
                &cur.origin,
                "controller.after",
                format!("cannot read `{after}` ({}): {e}", path.display()),
            )
        })?;
        prev.output.log = false;
        chain.push(prev);
    }
    chain.reverse();
    Ok(chain)
}

/// Checks that `next` can continue `prev`: it names a file to continue, and the controller
/// (apart from `after` and `freeze`) and the adversary's input map are the same, since the
/// controller object is carried over as it is.
fn check_continues(prev: &Scenario, next: &Scenario) -> Result<(), ScenarioError> {
    let o = next.origin.as_str();
    if next.controller.after.is_none() {
        return Err(ScenarioError::invalid(
            o,
            "controller.after",
            format!(
                "flown after `{}` but does not name a file to continue",
                prev.name
            ),
        ));
    }
    let mut same = prev.controller.clone();
    same.after.clone_from(&next.controller.after);
    same.freeze = next.controller.freeze;
    if same != next.controller || prev.adversary.map != next.adversary.map {
        return Err(ScenarioError::invalid(
            o,
            "controller.after",
            format!(
                "`{}` flies a different controller: [controller] (apart from `after` and \
                 `freeze`) and adversary.map must be the same to carry it over",
                prev.origin
            ),
        ));
    }
    Ok(())
}

/// Everything of one run but the controller object.
struct Built {
    plant: Plant,
    sim: Sim<AnyReference>,
    game: Option<HoverGame>,
    /// The learned controller's own game when it differs from `game` (integral action: the
    /// augmented hover game, for its warm start and the critic comparison).
    integral_game: Option<HoverGame>,
    game_map: AdversaryMap,
    input_scale: InputScale,
    /// The operator's bounds `ū` (N, N m): `controller.input_bound`, else the model
    /// vehicle's authority about hover ([`resolved_bounds`]).
    input_bound: [f64; 4],
    /// The learned adversary's box: `controller.adversary_bound`, else
    /// [`ADVERSARY_SHARE`]` · ū` for the matched map (unbounded otherwise).
    adversary_bound: [f64; 4],
    q: nalgebra::DMatrix<f64>,
    r: nalgebra::DMatrix<f64>,
    yaw: f64,
    log_path: Option<PathBuf>,
}

/// The bound `adversary.max_norm = "error_clip"` stands for: the norm of the hover-GARE worst
/// case `γ⁻² kᵀ P e` at the corner of the learned controller's error clip (angles and rates
/// 0). Unbounded, `γ⁻² kᵀ P e` on the mission's 24 m initial error asks for several times the
/// hover thrust and no state feedback survives it; the learned adversary never exceeds what
/// it computes from the clipped error, so this bound gives every controller the adversary
/// the learned one meets (DESIGN.md §12).
pub fn error_clip_bound(game: &HoverGame) -> f64 {
    let e = nalgebra::DVector::from_iterator(
        12,
        ERROR_CLIP
            .iter()
            .map(|c| if c.is_finite() { *c } else { 0.0 }),
    );
    let g = game.settings.gamma;
    let mut ua = game.d.transpose() * game.p() * e / (g * g);
    if game.settings.adversary == AdversaryMap::Matched {
        // The game's ũ_a to the wrench S ũ_a that the loop bounds (exact in SI units).
        for (j, s) in game.settings.input_scale.0.iter().enumerate() {
            ua[j] *= s;
        }
    }
    ua.norm()
}

fn build(s: &Scenario, log_dir: Option<&Path>) -> Result<Built, FlyError> {
    let o = s.origin.as_str();
    // The model every controller and the feed-forward are built on; the simulation flies
    // the truth when the file gives one.
    let plant = Plant::new(s.vehicle, s.plant).map_err(|e| failed(o, "plant", e))?;
    let true_plant = match &s.truth {
        Some(t) => Plant::new(t.vehicle, t.plant).map_err(|e| failed(o, "true plant", e))?,
        None => plant,
    };
    let reference = s.reference.build(o)?;
    // The hover linearization is taken at the reference's heading at t = 0.
    let yaw = reference.flat(0.0).yaw;
    let tilt = s.controller.tilt_limit_deg.to_radians();
    let mut params =
        FlatnessParams::from_vehicle(&s.vehicle, tilt).map_err(|e| failed(o, "feed-forward", e))?;
    if s.plant.linear_drag || s.plant.quadratic_drag {
        let mut drag = s.vehicle.drag;
        if !s.plant.linear_drag {
            drag.linear = [0.0; 3];
            drag.angular_linear = [0.0; 3];
        }
        if !s.plant.quadratic_drag {
            drag.quadratic = [0.0; 3];
            drag.angular_quadratic = [0.0; 3];
        }
        params = params
            .with_drag(&drag)
            .map_err(|e| failed(o, "feed-forward", e))?;
    }
    let ff = FeedForward::new(reference, params);
    let c = &s.controller;
    let q = c.q.matrix(12, o, "controller.q")?;
    let r = c.r.matrix(4, o, "controller.r")?;
    let game_map = s.adversary.map;
    let input_scale = c.input_scale.scale(&s.vehicle);
    let needs_game = c.kind == ControllerKind::Learned
        || s.adversary.kind == super::AdversaryChoice::WorstCaseGare
        || s.adversary.max_norm == Some(NormBound::ErrorClip);
    let game = if needs_game {
        let settings = GameSettings {
            yaw,
            adversary: game_map,
            gamma: c.gamma,
            q: scalar(&q, o, "controller.q")?,
            r: scalar(&r, o, "controller.r")?,
            input_scale,
        };
        Some(settings)
    } else {
        None
    };
    let integral_game = match (&game, &c.integral) {
        (Some(settings), Some(i)) if c.kind == ControllerKind::Learned => Some(
            HoverGame::with_integral(&plant, *settings, &i.action())
                .map_err(|e| failed(o, "hover game with integral action", e))?,
        ),
        _ => None,
    };
    let game = game
        .map(|settings| HoverGame::new(&plant, settings))
        .transpose()
        .map_err(|e| failed(o, "hover game", e))?;
    let (input_bound, adversary_bound) = resolved_bounds(s);
    let mut config = s.sim.clone();
    config.cost.input_scale = input_scale.0;
    if adversary_bound.iter().any(|b| b.is_finite()) {
        config.perturb.channel_bound = Some(adversary_bound);
    }
    if let Some(g) = &game {
        if s.adversary.kind == super::AdversaryChoice::WorstCaseGare {
            let p = g.p();
            config.perturb.adversary = AdversaryKind::WorstCaseGare {
                p: (0..12)
                    .map(|i| (0..12).map(|j| p[(i, j)]).collect())
                    .collect(),
                gamma: c.gamma,
            };
        }
        if s.adversary.max_norm == Some(NormBound::ErrorClip) {
            config.perturb.max_norm = Some(error_clip_bound(g));
        }
    }
    let sim = Sim::new(true_plant, ff, config).map_err(|e| match e {
        crate::sim::SimError::Config { .. } => FlyError::Input(super::sim_error(e, o)),
        other => failed(o, "simulation", other),
    })?;
    let log_path = match (log_dir, s.output.log) {
        (Some(d), true) => Some(d.join(format!("{}.csv", s.name))),
        _ => None,
    };
    Ok(Built {
        plant,
        sim,
        game,
        integral_game,
        game_map,
        input_scale,
        input_bound,
        adversary_bound,
        q,
        r,
        yaw,
        log_path,
    })
}

/// The share of each player's bound that the hover saddle point may ask for at the corners
/// of the learner's sample box ([`HoverGame::unsaturated_scale`]). Below one, because the
/// policies the learner evaluates on its way are not the answer: the warm start (the CARE
/// with `R` ×10) asks for 2.0-2.7 times the torque bounds at the full box's corners, the
/// GARE at γ = 4 for 0.65-0.86 of them. Measured on the main mission with the vehicle's
/// bounds: at one, 601 and 599 of 601 targets were rejected at γ = 1.5 and 1.05 (the fits of
/// saturated samples are indefinite quadratics); at one half, all five γ of the γ study learn.
const SAMPLE_BOUND_FRACTION: f64 = 0.5;

/// The operator's bounds `ū` and the learned adversary's box of scenario `s`, in physical
/// units (N, N m).
///
/// `ū` is `controller.input_bound`, else the model vehicle's symmetric authority about hover
/// ([`saddle_quad::vehicle::Vehicle::hover_authority`]: the rotor limits through the
/// mixer), so the saturation of eq. (16) is the vehicle's own. The adversary's box is
/// `controller.adversary_bound`, else [`ADVERSARY_SHARE`]` · ū` on the matched map (an
/// attack through the same rotors), and unbounded on the force/torque map, which acts
/// beside the rotors. `input_bound = [inf, inf, inf, inf]` gives the classical unbounded
/// game of the GARE.
pub(crate) fn resolved_bounds(s: &Scenario) -> ([f64; 4], [f64; 4]) {
    let c = &s.controller;
    let input_bound = c.input_bound.unwrap_or_else(|| s.vehicle.hover_authority());
    let adversary_bound = c.adversary_bound.unwrap_or_else(|| match s.adversary.map {
        AdversaryMap::Matched => input_bound.map(|b| ADVERSARY_SHARE * b),
        AdversaryMap::ForceTorque => [f64::INFINITY; 4],
    });
    (input_bound, adversary_bound)
}

impl Built {
    /// The game the learned controller's critic is compared with (and warm-started from).
    fn learned_game(&self) -> &HoverGame {
        self.integral_game
            .as_ref()
            .or(self.game.as_ref())
            .expect("built for the learned controller")
    }
}

/// The scalar `s` of a weight `s I` (the learned controller and the hover game take those).
fn scalar(m: &nalgebra::DMatrix<f64>, o: &str, field: &str) -> Result<f64, ScenarioError> {
    let d = m[(0, 0)];
    if *m == nalgebra::DMatrix::identity(m.nrows(), m.ncols()) * d {
        Ok(d)
    } else {
        Err(ScenarioError::invalid(
            o,
            field,
            "the learned controller and the GARE adversary take a scalar weight (s I)",
        ))
    }
}

/// The learned controller's settings for `s` (preset, the file's learner keys, γ, Q, R, ū).
fn learned_settings(s: &Scenario, b: &Built) -> Result<LearnedSettings, FlyError> {
    let o = s.origin.as_str();
    let c = &s.controller;
    let game = b.learned_game();
    let warm = match (c.preset, &s.critic) {
        // A pre-trained critic starts from its own weights (checked against this game when
        // the scenario was read).
        (_, Some(file)) => Some(
            file.weights()
                .iter()
                .copied()
                .chain(c.critic_kinematic_value.then_some(1.0))
                .chain(c.critic_unactuated_value.then_some(1.0))
                .collect(),
        ),
        (LearnedPreset::PolicyIteration, None) => Some(
            game.warm_start(WarmStart::CareScaledR(10.0))
                .map_err(|e| failed(o, "warm start", e))?
                .as_slice()
                .to_vec(),
        ),
        (LearnedPreset::PaperLiteral, None) => None,
    };
    let mut settings = preset_settings(c.preset, warm);
    if let Some(file) = &s.critic {
        settings.critic = CriticBasis::Network(NetworkCritic {
            dims: file
                .basis()
                .map_err(|e| failed(o, "critic file", e))?
                .dims(),
            input_scales: file.input_scales.clone(),
            theta: file.theta.clone(),
        });
        settings.tilt_barrier = Some(TiltBarrier {
            rho: file.game.barrier.rho,
            limit: file.game.barrier.limit,
        });
        settings.learner.prior_weight = crate::critic_file::CRITIC_FILE_PRIOR_WEIGHT;
        if c.critic_kinematic_value {
            // Checked present when the scenario was read.
            let k = file.kinematic_value.as_ref().map(|k| k.term());
            settings.critic_kinematic_value = k
                .transpose()
                .map_err(|e| failed(o, "critic file's kinematic value term", e))?;
        }
        if c.critic_unactuated_value {
            // Checked present when the scenario was read.
            let u = file
                .kinematic_value
                .as_ref()
                .and_then(|k| k.unactuated.as_ref())
                .map(|u| u.term());
            settings.critic_unactuated_value = u
                .transpose()
                .map_err(|e| failed(o, "critic file's unactuated value term", e))?;
        }
    }
    settings.learner.seed = s.seed;
    // The stack's samples where the saddle point is unsaturated (`unsaturated_scale`): the
    // trajectory box, and the off-trajectory box unless the file gives its own.
    let hover = b.game.as_ref().unwrap_or(game);
    let box_scale = hover.unsaturated_scale(
        &SAMPLE_BOX,
        &b.input_bound.map(|u| SAMPLE_BOUND_FRACTION * u),
        &b.adversary_bound.map(|a| SAMPLE_BOUND_FRACTION * a),
    );
    for h in settings.sample_box.iter_mut() {
        *h *= box_scale;
    }
    if let Some(off) = settings.learner.stack.off_trajectory.as_mut() {
        for h in off.half_width.iter_mut() {
            *h *= box_scale;
        }
    }
    if let Some(t) = &c.learner {
        settings.learner = learner_config(&settings.learner, t, o)?;
    }
    settings.adversary = b.game_map;
    settings.gamma = c.gamma;
    settings.q = scalar(&b.q, o, "controller.q")?;
    let rd = b.r.diagonal();
    settings.r = [rd[0], rd[1], rd[2], rd[3]];
    settings.input_scale = b.input_scale;
    settings.input_bound = b.input_bound;
    settings.adversary_bound = b.adversary_bound;
    settings.error_clip = c.error_clip.widths();
    settings.critic_saturation = c.critic_saturation;
    if let Some(w) = c.position_cost {
        settings.position_cost = PositionCost { widths: w };
    }
    if let Some(i) = &c.integral {
        settings = settings.with_integral(i.action());
    }
    Ok(settings)
}

/// Flies `b` with `ctl`, writing its log if asked; an unwritable log is a failure.
fn run_one(
    s: &Scenario,
    b: &Built,
    ctl: &mut dyn saddle_quad::control::Controller,
) -> Result<SimResult, FlyError> {
    let o = s.origin.as_str();
    Ok(match &b.log_path {
        Some(p) => {
            let log = |e| failed(o, "log", format!("{}: {e}", p.display()));
            let mut w = CsvWriter::create(p).map_err(log)?;
            let result = b.sim.run_observed(ctl, &mut w);
            w.flush().map_err(log)?;
            if let Some(e) = &result.observer_error {
                return Err(failed(o, "log", format!("{}: {e}", p.display())));
            }
            result
        }
        None => b.sim.run(ctl),
    })
}

fn flight(
    s: &Scenario,
    b: &Built,
    result: SimResult,
    critic: Option<(f64, f64)>,
    stack: Option<StackDiagnostics>,
    critic_weights: Option<Vec<f64>>,
) -> Flight {
    let gare_value_at_start = b.game.as_ref().and_then(|g| {
        let e = nalgebra::DVector::from_row_slice(&result.log.rows.first()?.error);
        Some(e.dot(&(g.p() * &e)))
    });
    let metrics = result.metrics(s.sim.metrics_window, s.controller.gamma);
    let metrics = match s.sim.perturb.first_fault() {
        Some(onset) => metrics.after_fault(&result.log, onset),
        None => metrics,
    };
    Flight {
        result,
        metrics,
        log_path: b.log_path.clone(),
        critic_rel_error: critic,
        stack,
        gare_value_at_start,
        critic_weights,
    }
}

/// The baseline a controller kind names; `None` for the learned controller.
/// The baseline controller `s` names, with its gains designed on the built model.
fn baseline(s: &Scenario, b: &Built, kind: BaselineKind) -> Result<Baseline, FlyError> {
    let o = s.origin.as_str();
    let c = &s.controller;
    let opts = GainOptions {
        q: b.q.clone(),
        r: b.r.clone(),
        gamma: c.gamma,
        yaw: b.yaw,
        input_scale: b.input_scale,
    };
    let mut ctl = baselines::build(kind, &b.plant, &opts).map_err(|e| failed(o, "baseline", e))?;
    if let (Some(on), Baseline::Se3(se3)) = (c.attitude_priority, &mut ctl) {
        let v = b.plant.vehicle();
        let gains = Se3Gains {
            attitude_priority: on,
            ..*se3.gains()
        };
        *se3 = Se3Controller::new(v, gains).map_err(|e| failed(o, "baseline", e))?;
    }
    Ok(ctl)
}

/// A scenario built for a caller that drives the loop itself, a period at a time
/// ([`crate::sim::Stepper`]): the simulation and a fresh controller, as [`fly`] builds
/// them.
pub struct Stepping {
    /// The simulation (the true plant, the reference, the file's settings).
    pub sim: Sim<AnyReference>,
    /// The file's controller, fresh (a learned one learns as the file says, frozen with
    /// `controller.freeze`).
    pub controller: Box<dyn saddle_quad::control::Controller + Send>,
    /// The model the controllers are designed on (the vehicle before `[truth]`).
    pub model: Plant,
}

/// Builds `s` for stepping. A file that continues another (`controller.after`) is refused:
/// its controller is the product of a flight, not of the file.
///
/// A learned controller borrows its game (`LearnedGame`, the hover linearisation and the
/// critic basis); for a controller that can be kept and moved, each call keeps one game
/// alive until the process ends. Build once and [`reset`](saddle_quad::control::Controller::reset)
/// the controller between flights, as [`crate::environment`] does.
pub fn stepping(s: &Scenario) -> Result<Stepping, FlyError> {
    let o = s.origin.as_str();
    let c = &s.controller;
    if c.after.is_some() {
        return Err(ScenarioError::invalid(
            o,
            "controller.after",
            "a stepped flight starts from the file's own controller; fly the file it continues \
             with `fly` instead",
        )
        .into());
    }
    let b = build(s, None)?;
    let controller: Box<dyn saddle_quad::control::Controller + Send> = if let Some(ol) =
        &c.open_loop
    {
        Box::new(ol.build(b.plant.vehicle(), o)?)
    } else if let Some(bk) = baseline_kind(c.kind) {
        Box::new(baseline(s, &b, bk)?)
    } else {
        let settings = learned_settings(s, &b)?;
        let lg = LearnedGame::new(b.plant, &settings).map_err(|e| failed(o, "learned game", e))?;
        // The controller borrows its game; a boxed controller that outlives this call
        // needs a game that lives as long as the process (one per call, a few kB).
        let lg: &'static LearnedGame = Box::leak(Box::new(lg));
        let mut ctl =
            LearnedController::new(lg, settings).map_err(|e| failed(o, "learned controller", e))?;
        if c.freeze {
            ctl.freeze();
        }
        Box::new(ctl)
    };
    Ok(Stepping {
        sim: b.sim,
        controller,
        model: b.plant,
    })
}

fn baseline_kind(kind: ControllerKind) -> Option<BaselineKind> {
    match kind {
        ControllerKind::Learned => None,
        ControllerKind::Lqr => Some(BaselineKind::Lqr),
        ControllerKind::Hinf => Some(BaselineKind::Hinf),
        ControllerKind::Se3 => Some(BaselineKind::Se3),
        ControllerKind::Pid => Some(BaselineKind::Pid),
        ControllerKind::OpenLoop => None,
    }
}

/// Flies a chain of scenarios in order, each with its own log (as its `output.log` says);
/// every scenario after the first continues the one before it (`controller.after`) with the
/// same learned controller object. The files are not read: `chain` is what is flown (the
/// paper passes its embedded files; [`fly`] reads a file's chain with [`chain_of`]).
pub fn fly_chain(chain: &[Scenario], log_dir: Option<&Path>) -> Result<Vec<Flight>, FlyError> {
    fly_chain_with(chain, log_dir, FlyOptions::default())
}

/// [`fly_chain`] with options.
pub fn fly_chain_with(
    chain: &[Scenario],
    log_dir: Option<&Path>,
    opts: FlyOptions,
) -> Result<Vec<Flight>, FlyError> {
    let Some(first) = chain.first() else {
        return Ok(Vec::new());
    };
    if first.controller.after.is_some() {
        return Err(ScenarioError::invalid(
            &first.origin,
            "controller.after",
            "names a file to continue, but is flown first (read its chain with `chain_of`)",
        )
        .into());
    }
    for w in chain.windows(2) {
        check_continues(&w[0], &w[1])?;
    }
    let mut built = chain
        .iter()
        .map(|s| build(s, log_dir))
        .collect::<Result<Vec<_>, _>>()?;
    for b in &mut built {
        b.sim.set_timing(opts.timing);
    }
    let o = first.origin.as_str();
    let c = &first.controller;
    if let Some(ol) = &c.open_loop {
        // `kind = "open_loop"` (a chain of more than one is learned throughout).
        let b = &built[0];
        let mut ctl = ol.build(b.plant.vehicle(), o)?;
        let result = run_one(first, b, &mut ctl)?;
        return Ok(vec![flight(first, b, result, None, None, None)]);
    }
    if let Some(bk) = baseline_kind(c.kind) {
        // A chain of more than one is learned throughout (`check_continues`).
        let b = &built[0];
        let mut ctl = baseline(first, b, bk)?;
        let result = run_one(first, b, &mut ctl)?;
        return Ok(vec![flight(first, b, result, None, None, None)]);
    }
    let settings = learned_settings(first, &built[0])?;
    let lg =
        LearnedGame::new(built[0].plant, &settings).map_err(|e| failed(o, "learned game", e))?;
    let mut ctl =
        LearnedController::new(&lg, settings).map_err(|e| failed(o, "learned controller", e))?;
    let mut flights = Vec::with_capacity(chain.len());
    for (s, b) in chain.iter().zip(&built) {
        if s.controller.freeze {
            ctl.freeze();
        }
        let game = b.learned_game();
        let initial = game.critic_rel_error(ctl.initial_weights());
        let result = run_one(s, b, &mut ctl)?;
        let end = game.critic_rel_error(ctl.weights());
        let stack = ctl.stack_diagnostics();
        let w = ctl.weights().to_vec();
        flights.push(flight(
            s,
            b,
            result,
            Some((initial, end)),
            Some(stack),
            Some(w),
        ));
    }
    Ok(flights)
}

/// The controller of a [`Prepared`] run, as it starts every flight.
enum PreparedController {
    /// A baseline, cloned fresh for each flight.
    Baseline(Box<Baseline>),
    /// An open-loop table, the same for each flight.
    OpenLoop(Box<saddle_quad::controllers::open_loop::OpenLoop>),
    /// The learned controller's settings with the critic weights it starts from; each flight
    /// builds its game and controller anew and freezes it. Not one shared game: the
    /// controller moves its game's reference point (`set_desired`, atomics), so flights in
    /// parallel would read each other's reference.
    Learned { settings: Box<LearnedSettings> },
}

/// A scenario built once and flown many times with other exogenous signals (the attack
/// search): plant, reference, configuration and controller as [`fly`] builds them.
///
/// A learned controller flies frozen. When the scenario continues another file
/// (`controller.after`) that chain is flown first and the controller starts from the critic
/// weights it ends with; otherwise from its initial ones. The frozen controller is rebuilt for
/// every flight from those weights: with greedy actors (the only kind accepted here) its
/// policy is a function of the critic weights alone, so this flies what continuing the
/// chain's controller object would (tested against [`fly`] on the paper's attenuation file).
pub struct Prepared {
    built: Built,
    controller: PreparedController,
}

impl Prepared {
    /// Builds `s` (flying its chain first for a learned controller that continues one,
    /// read from disk by [`chain_of`]).
    pub fn new(s: &Scenario) -> Result<Self, FlyError> {
        if s.controller.kind == ControllerKind::Learned && s.controller.after.is_some() {
            let chain = chain_of(s)?;
            return Self::with_chain(s, &chain[..chain.len() - 1]);
        }
        Self::with_chain(s, &[])
    }

    /// Builds `s` as the continuation of `before` (flown first, in order; empty: a fresh
    /// controller), for chains whose files are not on disk (the paper's embedded ones).
    pub fn with_chain(s: &Scenario, before: &[Scenario]) -> Result<Self, FlyError> {
        let o = s.origin.as_str();
        let built = build(s, None)?;
        let c = &s.controller;
        let controller = if let Some(ol) = &c.open_loop {
            PreparedController::OpenLoop(Box::new(ol.build(built.plant.vehicle(), o)?))
        } else if let Some(bk) = baseline_kind(c.kind) {
            PreparedController::Baseline(Box::new(baseline(s, &built, bk)?))
        } else {
            let mut settings = learned_settings(s, &built)?;
            if settings.learner.actor != saddle_core::learner::ActorKind::Greedy {
                return Err(ScenarioError::invalid(
                    o,
                    "controller.learner.actor",
                    "a prepared (frozen, rebuilt) learned controller needs greedy actors: other \
                     actors carry weights of their own",
                )
                .into());
            }
            let lg = LearnedGame::new(built.plant, &settings)
                .map_err(|e| failed(o, "learned game", e))?;
            let w = if let Some(last) = before.last() {
                check_continues(last, s)?;
                let flights = fly_chain(before, None)?;
                flights
                    .last()
                    .and_then(|f| f.critic_weights.clone())
                    .expect("a learned chain reports its weights")
            } else {
                LearnedController::new(&lg, settings.clone())
                    .map_err(|e| failed(o, "learned controller", e))?
                    .initial_weights()
                    .to_vec()
            };
            settings.learner.init = saddle_core::learner::InitialWeights::WarmStart {
                w0: w,
                perturbation: 0.0,
            };
            PreparedController::Learned {
                settings: Box::new(settings),
            }
        };
        Ok(Self { built, controller })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.built.plant
    }

    /// Heading of the hover linearisation (the reference's at `t = 0`).
    pub fn yaw(&self) -> f64 {
        self.built.yaw
    }

    /// The learned controller's critic weights every flight starts from (`None` for a
    /// baseline).
    pub fn critic_weights(&self) -> Option<&[f64]> {
        match &self.controller {
            PreparedController::Learned { settings, .. } => match &settings.learner.init {
                saddle_core::learner::InitialWeights::WarmStart { w0, .. } => Some(w0),
                _ => None,
            },
            PreparedController::Baseline(_) | PreparedController::OpenLoop(_) => None,
        }
    }

    /// The simulation as the scenario configures it.
    pub fn sim(&self) -> &Sim<AnyReference> {
        &self.built.sim
    }

    /// The game's admissible box for the adversary on the actuator channels `[T, τ]`
    /// (N, N m; `controller.adversary_bound`, else half of `ū`), the same for every
    /// controller of a scenario: what an attack through the rotors can apply, and where the
    /// game's attenuation claim holds. Unbounded (`INFINITY`) on the force/torque map or
    /// when `ū` is.
    pub fn adversary_bound(&self) -> [f64; 4] {
        self.built.adversary_bound
    }

    /// Flies the run once with `signals` in place of the scenario's exogenous signals.
    pub fn fly(&self, signals: Vec<crate::perturb::Signal>) -> Result<SimResult, FlyError> {
        let sim = self
            .built
            .sim
            .with_signals(signals)
            .map_err(|e| failed("attack", "signals", e))?;
        Ok(match &self.controller {
            PreparedController::Baseline(b) => {
                let mut ctl = (**b).clone();
                sim.run(&mut ctl)
            }
            PreparedController::OpenLoop(c) => {
                let mut ctl = (**c).clone();
                sim.run(&mut ctl)
            }
            PreparedController::Learned { settings } => {
                let game = LearnedGame::new(self.built.plant, settings)
                    .map_err(|e| failed("attack", "learned game", e))?;
                let mut ctl = LearnedController::new(&game, (**settings).clone())
                    .map_err(|e| failed("attack", "learned controller", e))?;
                ctl.freeze();
                sim.run(&mut ctl)
            }
        })
    }
}
