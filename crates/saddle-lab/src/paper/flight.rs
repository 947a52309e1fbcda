//! The [`Backend`] that flies the studies: each run's scenario file through
//! [`crate::scenario::fly::fly_chain`], the path `saddle run` takes, so a paper run and
//! `saddle run scenarios/paper/<run>.toml` give the same log bytes.

use super::{Backend, Flown, RunSpec};
use crate::report::{Settings, Study, Trace};
use crate::scenario::fly::{self, FlyError};
use crate::scenario::learner::preset_settings;
use crate::scenario::{ControllerKind, LearnedPreset, Scenario};
use crate::sim::{Log, SimStatus};
use saddle_quad::controllers::learned::{Learning, ERROR_CLIP};
use std::path::Path;

/// Flies every run as its scenario file says (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct ScenarioBackend;

/// The sim's log as a report trace (the first four adversary channels: the matched map).
pub fn trace_of(log: &Log, name: &str, label: &str) -> Trace {
    let mut tr = Trace::new(name, label);
    for r in &log.rows {
        let ua = [r.u_a[0], r.u_a[1], r.u_a[2], r.u_a[3]];
        tr.push(
            r.t,
            r.state,
            r.desired,
            r.u_o,
            ua,
            r.cost_integral,
            r.ua_energy,
        );
    }
    if log.rows.iter().any(|r| r.value.is_some()) {
        tr.value = log
            .rows
            .iter()
            .map(|r| r.value.unwrap_or(f64::NAN))
            .collect();
    }
    tr
}

fn divergence(status: &SimStatus) -> Option<String> {
    match status {
        SimStatus::Diverged { t, check, .. } => Some(format!("t = {t:.2} s: {check:?}")),
        SimStatus::Completed | SimStatus::Crashed { .. } => None,
    }
}

fn crash(status: &SimStatus) -> Option<String> {
    match status {
        SimStatus::Crashed {
            t, contact_speed, ..
        } => Some(format!("t = {t:.2} s at {contact_speed:.2} m/s")),
        SimStatus::Completed | SimStatus::Diverged { .. } => None,
    }
}

impl Backend for ScenarioBackend {
    /// The report's settings table, from the main run's file (the first run if there is no
    /// `main`).
    fn settings(&self, runs: &[RunSpec]) -> Settings {
        let main = runs
            .iter()
            .find(|r| r.study == Study::Main)
            .or(runs.first());
        let (c, sim, output) = match main {
            Some(r) => (
                r.scenario.controller.clone(),
                r.scenario.sim.clone(),
                r.scenario.output.clone(),
            ),
            None => Default::default(),
        };
        let learner = preset_settings(LearnedPreset::PolicyIteration, None).learner;
        let bounds = main.map(|r| crate::scenario::fly::resolved_bounds(&r.scenario));
        Settings {
            vehicle: "Parrot Bebop 2 (BebopS parameters), drag and motor lag on".into(),
            tilt_limit_deg: c.tilt_limit_deg,
            u_bar: bounds.map(|b| b.0),
            adversary_bound: bounds.map(|b| b.1),
            tilt_mechanism: format!(
                "learned: error fed to the policy clipped to {:?} (horizontal position, vertical, \
                 horizontal velocity, vertical velocity); baselines: thrust-vector cap at the tilt limit",
                [ERROR_CLIP[0], ERROR_CLIP[2], ERROR_CLIP[6], ERROR_CLIP[8]]
            ),
            gamma: c.gamma,
            learning_rates: [learner.alpha, learner.alpha_uo, learner.alpha_ua],
            exploration_s: learner.exploration.until,
            control_rate_hz: 1.0 / sim.control_period,
            plant_step_s: sim.plant_step,
            log_rate_hz: output.rate_hz,
            duration_s: sim.duration,
            window_s: sim.metrics_window,
            adversary: "learned worst case (eqs 45, 52), actuator-matched k = g, acting throughout; \
                 baselines study: the hover-GARE worst case γ⁻² kᵀPe for every controller"
                .into(),
            reference: "circle r = 5 m at 24 m (z_d = −24, NED), x_d = 5 cos(t/10), y_d = 5 sin(t/10), \
                 ψ_d = π/8; start at the origin at rest"
                .into(),
        }
    }

    fn fly(&self, spec: &RunSpec, log_dir: &Path) -> Result<Vec<Flown>, FlyError> {
        let runs = spec.chain();
        let chain: Vec<Scenario> = runs.iter().map(|r| r.scenario.clone()).collect();
        let flights = fly::fly_chain(&chain, Some(log_dir))?;
        Ok(runs
            .iter()
            .zip(flights)
            .map(|(run, f)| Flown {
                trace: trace_of(&f.result.log, &run.name, &run.label),
                divergence: divergence(&f.result.status),
                crash: crash(&f.result.status),
                critic_rel_error: f.critic_rel_error,
                critic_updates_skipped: f.stack.map(|s| (s.held_updates, s.rejected_targets)),
                critic_learned: f.stack.map(|s| s.learning() == Learning::Learned),
                value_at_start: f.result.stats.initial_value,
                gare_value_at_start: f.gare_value_at_start,
                max_tilt_deg: Some(f.result.stats.max_tilt.to_degrees()),
                // The learned controller is the game's policy inside its error clip.
                policy_region: (run.scenario.controller.kind == ControllerKind::Learned)
                    .then_some(ERROR_CLIP),
            })
            .collect())
    }
}
