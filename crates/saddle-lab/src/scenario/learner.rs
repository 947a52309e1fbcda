//! The learned controller's learner configuration: a preset's, with the file's
//! `[controller.learner]` keys laid over it and checked. Pure configuration (no game, no
//! controller), so the parser checks the keys with it and the builder ([`super::fly`])
//! uses the same function on the run's own warm start.

use saddle_core::learner::{LearnerConfig, LearnerOverrides};
use saddle_quad::controllers::learned::{LearnedSettings, CRITIC_LEN};

use super::error::ScenarioError;
use super::schema::LearnedPreset;

/// The learned controller's settings of a preset before the file's keys are laid over
/// them; `warm` is the policy-iteration preset's warm start (`None`: zeros, for validating
/// keys only).
pub fn preset_settings(preset: LearnedPreset, warm: Option<Vec<f64>>) -> LearnedSettings {
    match preset {
        LearnedPreset::PolicyIteration => {
            LearnedSettings::policy_iteration(warm.unwrap_or_else(|| vec![0.0; CRITIC_LEN]), 0.0)
        }
        LearnedPreset::PaperLiteral => LearnedSettings::paper(),
    }
}

/// Keys of the learner that the learned controller does not use: the simulation sets the
/// step and the duration, and its own runaway check ends a diverging flight (only
/// `criteria.weight_limit` applies, as the controller's runaway threshold).
const UNUSED_BY_CONTROLLER: [&str; 6] = [
    "run.step",
    "run.duration",
    "criteria.window",
    "criteria.settle_tol",
    "criteria.residual_tol",
    "criteria.state_limit",
];

/// `overrides` (the file's `[controller.learner]`) laid over `base` (the preset's), checked:
/// a key the learned controller or the finished configuration ignores is an error that says
/// so, and the result is validated. Every error names the key under `controller.learner`.
pub fn learner_config(
    base: &LearnerConfig,
    overrides: &LearnerOverrides,
    origin: &str,
) -> Result<LearnerConfig, ScenarioError> {
    let under = |e: saddle_core::check::FieldError| {
        let field = format!("controller.learner.{}", e.field);
        ScenarioError::field(origin, e.renamed(field))
    };
    if let Some(key) = overrides
        .keys()
        .into_iter()
        .find(|k| UNUSED_BY_CONTROLLER.contains(&k.as_ref()))
    {
        return Err(ScenarioError::invalid(
            origin,
            format!("controller.learner.{key}"),
            "is not used by the learned controller (the simulation sets its step and \
             duration, and its runaway check ends a diverging flight); remove it",
        ));
    }
    let cfg = overrides.apply(base).map_err(under)?;
    overrides.check_used(&cfg).map_err(under)?;
    cfg.validate().map_err(under)?;
    Ok(cfg)
}
