//! Flying a scenario: plant, reference, controller and adversary built from the file, one run
//! of the simulation loop ([`crate::sim`]), its log written and its metrics returned.

use std::path::{Path, PathBuf};

use saddle_core::learner::LearnerConfig;
use saddle_quad::controllers::learned::{LearnedController, LearnedGame, LearnedSettings};
use saddle_quad::dynamics::Plant;
use saddle_quad::error_system::AdversaryMap as GameMap;
use saddle_quad::flatness::{FeedForward, FlatnessParams};
use saddle_quad::reference::FlatReference;

use super::{de, ControllerKind, Scenario, ScenarioError};
use crate::baselines::{self, BaselineKind, GainOptions};
use crate::perturb::{AdversaryKind, AdversaryMap};
use crate::quad_game::{GameSettings, HoverGame, WarmStart};
use crate::sim::{CsvWriter, Metrics, Sim, SimResult, SimStatus};

/// Why a scenario could not be flown.
#[derive(Debug, thiserror::Error)]
pub enum FlyError {
    /// The file asks for something inconsistent that only building reveals (exit code 2).
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// Building or running failed (exit code 1): a Riccati solve, an infeasible reference, an
    /// unwritable log.
    #[error("{origin}: {what}: {reason}")]
    Failed {
        /// The scenario file.
        origin: String,
        /// What was being done.
        what: &'static str,
        /// Why it failed.
        reason: String,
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
}

/// The metric columns a flight reports in a sweep's results table, in order. Wall time and
/// the real-time factor are machine-dependent and go to `timings.csv` instead.
pub const METRIC_COLUMNS: [&str; 9] = [
    "rms_position_error_m",
    "max_position_error_m",
    "max_tilt_deg",
    "cost_integral",
    "ua_energy",
    "attenuation_ratio",
    "l2_gain_slack",
    "sim_time_s",
    "diverged_at_s",
];

impl Flight {
    /// Values for [`METRIC_COLUMNS`] (`NaN` where not defined).
    pub fn metric_values(&self) -> Vec<f64> {
        let m = &self.metrics;
        let t_div = match &self.result.status {
            SimStatus::Diverged { t, .. } => *t,
            SimStatus::Completed => f64::NAN,
        };
        vec![
            m.rms_position_error_m,
            m.max_position_error_m,
            m.max_tilt_deg,
            m.cost_integral,
            m.ua_energy,
            m.attenuation_ratio.unwrap_or(f64::NAN),
            m.l2_gain_slack.unwrap_or(f64::NAN),
            m.sim_time_s,
            t_div,
        ]
    }

    /// Empty when completed; else which check fired, when, and the state.
    pub fn diagnostic(&self) -> String {
        match &self.result.status {
            SimStatus::Completed => String::new(),
            SimStatus::Diverged { t, check, state } => {
                let state: Vec<String> = state.iter().map(|x| format!("{x}")).collect();
                format!("{check:?} at t = {t} s; state [{}]", state.join(" "))
            }
        }
    }
}

fn failed(origin: &str, what: &'static str, reason: impl ToString) -> FlyError {
    FlyError::Failed {
        origin: origin.to_string(),
        what,
        reason: reason.to_string(),
    }
}

/// Flies `s` once; writes `logs/<name>.csv` under `log_dir` when given and `output.log` is on.
pub fn fly(s: &Scenario, log_dir: Option<&Path>) -> Result<Flight, FlyError> {
    let o = s.origin.as_str();
    let plant = Plant::new(s.vehicle, s.plant).map_err(|e| failed(o, "plant", e))?;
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
    let scalar = |m: &nalgebra::DMatrix<f64>, field: &str| -> Result<f64, ScenarioError> {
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
    };
    let game_map = match s.adversary.map {
        AdversaryMap::Actuator => GameMap::Matched,
        AdversaryMap::ForceTorque => GameMap::ForceTorque,
    };
    let needs_game = c.kind == ControllerKind::Learned
        || s.adversary.kind == super::AdversaryChoice::WorstCaseGare;
    let game = if needs_game {
        let settings = GameSettings {
            yaw,
            adversary: game_map,
            gamma: c.gamma,
            q: scalar(&q, "controller.q")?,
            r: scalar(&r, "controller.r")?,
        };
        Some(HoverGame::new(&plant, settings).map_err(|e| failed(o, "hover game", e))?)
    } else {
        None
    };
    let mut config = s.sim.clone();
    if s.adversary.kind == super::AdversaryChoice::WorstCaseGare {
        let p = game.as_ref().map(|g| g.p().clone()).unwrap_or_default();
        config.perturb.adversary = AdversaryKind::WorstCaseGare {
            p: (0..12)
                .map(|i| (0..12).map(|j| p[(i, j)]).collect())
                .collect(),
            gamma: c.gamma,
        };
    }
    let sim = Sim::new(plant, ff, config).map_err(|e| match e {
        crate::sim::SimError::Config { .. } => FlyError::Input(super::sim_error(e, o)),
        other => failed(o, "simulation", other),
    })?;
    let log_path = match (log_dir, s.output.log) {
        (Some(d), true) => Some(d.join(format!("{}.csv", s.name))),
        _ => None,
    };
    let run = |ctl: &mut dyn saddle_quad::control::Controller| -> Result<SimResult, FlyError> {
        Ok(match &log_path {
            Some(p) => {
                let mut w = CsvWriter::create(p).map_err(|e| failed(o, "log", e))?;
                sim.run_observed(ctl, &mut w)
            }
            None => sim.run(ctl),
        })
    };
    let result = match c.kind {
        ControllerKind::Learned => {
            let game = game
                .as_ref()
                .expect("built above for the learned controller");
            let warm = game
                .warm_start(WarmStart::CareScaledR(10.0))
                .map_err(|e| failed(o, "warm start", e))?;
            let mut settings = LearnedSettings::policy_iteration(warm.as_slice().to_vec(), 0.0);
            settings.learner.seed = s.seed;
            if let Some(t) = &c.learner {
                settings.learner = learner_config(&settings.learner, t, o)?;
            }
            settings.adversary = game_map;
            settings.gamma = c.gamma;
            settings.q = scalar(&q, "controller.q")?;
            let rd = r.diagonal();
            settings.r = [rd[0], rd[1], rd[2], rd[3]];
            if let Some(b) = c.input_bound {
                settings.input_bound = b;
            }
            let lg =
                LearnedGame::new(plant, &settings).map_err(|e| failed(o, "learned game", e))?;
            let mut ctl = LearnedController::new(&lg, settings)
                .map_err(|e| failed(o, "learned controller", e))?;
            run(&mut ctl)?
        }
        kind => {
            let bk = match kind {
                ControllerKind::Lqr => BaselineKind::Lqr,
                ControllerKind::Hinf => BaselineKind::Hinf,
                ControllerKind::Se3 => BaselineKind::Se3,
                _ => BaselineKind::Pid,
            };
            let opts = GainOptions {
                q,
                r,
                gamma: c.gamma,
                yaw,
            };
            let mut ctl =
                baselines::build(bk, &plant, &opts).map_err(|e| failed(o, "baseline", e))?;
            run(&mut ctl)?
        }
    };
    let metrics = result.metrics(s.sim.metrics_window, c.gamma);
    Ok(Flight {
        result,
        metrics,
        log_path,
    })
}

/// The learner configuration `base` with the keys of a `[controller.learner]` table laid
/// over it (tables merge key by key), read strictly: unknown keys are errors naming
/// `controller.learner.<key>`.
pub fn learner_config(
    base: &LearnerConfig,
    overrides: &toml::Table,
    origin: &str,
) -> Result<LearnerConfig, ScenarioError> {
    let mut value = serde_json::to_value(base).map_err(|e| {
        ScenarioError::invalid(
            origin,
            "controller.learner",
            format!("cannot represent: {e}"),
        )
    })?;
    let over = serde_json::to_value(overrides).map_err(|e| {
        ScenarioError::invalid(
            origin,
            "controller.learner",
            format!("cannot represent: {e}"),
        )
    })?;
    fn lay(dst: &mut serde_json::Value, src: &serde_json::Value) {
        match (dst, src) {
            (serde_json::Value::Object(d), serde_json::Value::Object(s)) => {
                for (k, v) in s {
                    match d.get_mut(k) {
                        Some(dv) if dv.is_object() && v.is_object() => lay(dv, v),
                        _ => {
                            d.insert(k.clone(), v.clone());
                        }
                    }
                }
            }
            (d, s) => *d = s.clone(),
        }
    }
    lay(&mut value, &over);
    de::read_json(&value, "controller.learner", origin)
}
