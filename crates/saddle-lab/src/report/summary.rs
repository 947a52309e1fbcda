//! `summary.json`: one object per run with its metrics, and the settings
//! every number depends on (vehicle, bounds, tilt limit, rates).
//!
//! Content is deterministic apart from the wall-clock fields (`wall_time_s`,
//! `real_time_factor`, `total_wall_time_s`): runs keep the order the studies define, floats
//! are printed by serde_json's shortest round-trip form, and absent values are `null`.

use crate::report::dissipation::dissipation;
use crate::report::trace::{max_tilt_deg, position_error_stats, Trace, N_STATE};
use crate::report::ReportError;
use serde::{Deserialize, Serialize};

use super::Study;
use std::path::Path;

/// Version of the `summary.json` layout; bumped when a key changes meaning.
pub const SUMMARY_SCHEMA_VERSION: u32 = 1;

/// The metrics of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSummary {
    /// Run name (also `logs/<name>.csv`).
    pub name: String,
    /// Study the run belongs to.
    pub study: Study,
    /// Controller name (`learned`, `lqr`, `hinf`, `se3`, `pid`, ...).
    pub controller: String,
    /// One line on what distinguishes this run.
    pub description: String,
    /// Whether the run stopped on a divergence check.
    pub diverged: bool,
    /// The divergence diagnostic (time, check, state), if it diverged.
    pub divergence: Option<String>,
    /// The crash (time, contact speed), if the run hit the ground faster than the touchdown
    /// speed; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crash: Option<String>,
    /// Why the run could not be flown at all (set-up failure), if so.
    pub error: Option<String>,
    /// RMS of `|ξ − ξ_d|` over the last `window_s` seconds, m.
    pub rms_position_error_m: Option<f64>,
    /// Maximum of `|ξ − ξ_d|` over the same window, m.
    pub max_position_error_m: Option<f64>,
    /// Largest of |θ|, |φ| over the run, degrees.
    pub max_tilt_deg: f64,
    /// `∫ Q + R_s / ∫ |u_a|²` over the run (eq. 62); meaningful on the attenuation test
    /// (e(0) = 0, frozen weights, finite-energy adversary), reported for every run that had an
    /// adversary so the reader can see why it proves nothing under a large initial error.
    pub attenuation_ratio: Option<f64>,
    /// Attenuation level γ of the game the controller was designed for.
    pub gamma: f64,
    /// Relative distance of the final critic weights from the hover GARE weights (learned runs).
    pub critic_rel_error_vs_gare: Option<f64>,
    /// The same for the initial weights, so the learning shows.
    pub critic_rel_error_vs_gare_initial: Option<f64>,
    /// Least-squares updates at which the critic held its weights because the stack could
    /// not identify it (learned runs; counted from the controller's start).
    pub critic_held_updates: Option<usize>,
    /// Least-squares targets the critic rejected because their value was negative (the
    /// learner's value-sign guard; learned runs, counted from the controller's start).
    pub critic_rejected_targets: Option<usize>,
    /// Whether the critic learned from its data (learned runs): false when its stack never
    /// identified it by the end or more than half of its targets were held or rejected
    /// (`saddle_quad::controllers::learned::Learning`).
    pub critic_learned: Option<bool>,
    /// Runs that fly a pre-trained critic file: `‖∇²V̂(0) − 2P‖_F / ‖2P‖_F` of the end
    /// weights against the hover GARE's `P`, the value's curvature at the reference (the
    /// weight error above compares the quadratic terms only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_hessian_rel_error_vs_gare: Option<f64>,
    /// `γ² ∫|u_a|² + V̂(e(0)) − ∫ Q + R_s` (eq. 62 with its initial-state term), with the
    /// controller's own value estimate `V̂(e(0))` (learned runs).
    pub l2_gain_slack: Option<f64>,
    /// The same with the hover-GARE value `e(0)ᵀ P e(0)` of the true initial error in place
    /// of `V̂(e(0))` (a controller that clips its game state values only the clipped error).
    pub l2_gain_slack_gare_value: Option<f64>,
    /// Entry into the controller's policy region ([`RunFacts::policy_region`]): the first
    /// time after which the error stays inside it, s ([`crate::report::dissipation`]).
    pub policy_region_entry_s: Option<f64>,
    /// `V̂(e(t₀)) + γ² ∫_{t₀}^T |u_a|² − ∫_{t₀}^T Q + R_s` from the entry `t₀`: the L2-gain
    /// inequality where the controller is the saddle-point policy of its `V̂`.
    pub l2_gain_slack_in_region: Option<f64>,
    /// Its running minimum over `[t₀, T]` (the inequality must stay ≥ 0).
    pub l2_gain_slack_in_region_min: Option<f64>,
    /// The worst slack from any start inside the region (the critic's approximation level
    /// when the adversary is the worst case, for which the inequality is an equality).
    pub l2_gain_slack_in_region_worst_start: Option<f64>,
    /// `min_t s(0, t)`: the running minimum over the whole run of the slack from `t = 0`
    /// with `V̂(e(0))` (learned runs that start their own game; [`Self::l2_gain_slack`] is
    /// its final value). The dissipation inequality from the start must stay `≥ 0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l2_gain_slack_from_start_min: Option<f64>,
    /// [`Self::l2_gain_slack_from_start_min`] over `V̂(e(0))` (against the worst-case
    /// adversary, for which the inequality is an equality, a fraction of the storage it
    /// starts with).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l2_gain_slack_from_start_min_relative: Option<f64>,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall-clock time of the run, s (not deterministic).
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s` (not deterministic).
    pub real_time_factor: f64,
}

/// The inputs of a [`RunSummary`] that a [`Trace`] cannot supply.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunFacts {
    /// Study.
    pub study: Study,
    /// Controller name.
    pub controller: String,
    /// One-line description.
    pub description: String,
    /// Divergence diagnostic, `None` if the run completed.
    pub divergence: Option<String>,
    /// Crash diagnostic, `None` unless the run hit the ground.
    pub crash: Option<String>,
    /// Set-up failure, `None` if the run was flown.
    pub error: Option<String>,
    /// γ of the design.
    pub gamma: f64,
    /// Critic error vs the GARE weights at the end (learned runs).
    pub critic_rel_error_vs_gare: Option<f64>,
    /// Critic error vs the GARE weights at the start (learned runs).
    pub critic_rel_error_vs_gare_initial: Option<f64>,
    /// Held least-squares updates (learned runs).
    pub critic_held_updates: Option<usize>,
    /// Rejected least-squares targets (learned runs).
    pub critic_rejected_targets: Option<usize>,
    /// Whether the critic learned (learned runs).
    pub critic_learned: Option<bool>,
    /// See [`RunSummary::critic_hessian_rel_error_vs_gare`].
    pub critic_hessian_rel_error_vs_gare: Option<f64>,
    /// The controller's value estimate `V̂(e(0))`, for the L2-gain slack (main run).
    pub value_at_start: Option<f64>,
    /// The hover-GARE value `e(0)ᵀ P e(0)` of the true initial error.
    pub gare_value_at_start: Option<f64>,
    /// Half-widths of the error box inside which the controller's policy is the saddle-point
    /// policy of its value estimate (the learned controller: its error clip, unbounded
    /// without it); `None` for a
    /// controller without a value. Needs [`Trace::value`].
    pub policy_region: Option<[f64; N_STATE]>,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
}

impl RunSummary {
    /// Computes the metrics of `trace` over a final window of `window_s` seconds.
    pub fn from_trace(trace: &Trace, facts: RunFacts, window_s: f64) -> Self {
        let stats = position_error_stats(trace, window_s);
        let sim_time_s = match (trace.t.first(), trace.t.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let cost = trace.cost.last().copied().unwrap_or(0.0);
        let energy = trace.adversary_energy.last().copied().unwrap_or(0.0);
        let attenuation_ratio = (energy > 0.0)
            .then(|| cost / energy)
            .filter(|r| r.is_finite());
        let l2_gain_slack = facts
            .value_at_start
            .map(|v0| facts.gamma * facts.gamma * energy + v0 - cost)
            .filter(|s| s.is_finite());
        let l2_gain_slack_gare_value = facts
            .gare_value_at_start
            .map(|v0| facts.gamma * facts.gamma * energy + v0 - cost)
            .filter(|s| s.is_finite());
        let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
        let region = facts
            .policy_region
            .and_then(|b| dissipation(trace, facts.gamma, &b));
        // From t = 0 with the run's own V̂(e(0)): only for a run that starts its own game.
        let from_start = facts
            .value_at_start
            .and_then(|_| dissipation(trace, facts.gamma, &[f64::INFINITY; N_STATE]))
            .filter(|d| d.from_s == trace.t[0]);
        Self {
            name: trace.name.clone(),
            study: facts.study,
            controller: facts.controller,
            description: facts.description,
            diverged: facts.divergence.is_some(),
            divergence: facts.divergence,
            crash: facts.crash,
            error: facts.error,
            rms_position_error_m: finite(stats.map(|s| s.rms)),
            max_position_error_m: finite(stats.map(|s| s.max)),
            max_tilt_deg: max_tilt_deg(trace),
            attenuation_ratio,
            gamma: facts.gamma,
            critic_rel_error_vs_gare: finite(facts.critic_rel_error_vs_gare),
            critic_rel_error_vs_gare_initial: finite(facts.critic_rel_error_vs_gare_initial),
            critic_held_updates: facts.critic_held_updates,
            critic_rejected_targets: facts.critic_rejected_targets,
            critic_learned: facts.critic_learned,
            critic_hessian_rel_error_vs_gare: finite(facts.critic_hessian_rel_error_vs_gare),
            l2_gain_slack,
            l2_gain_slack_gare_value,
            policy_region_entry_s: region.map(|d| d.from_s),
            l2_gain_slack_in_region: finite(region.map(|d| d.slack)),
            l2_gain_slack_in_region_min: finite(region.map(|d| d.min_running_slack)),
            l2_gain_slack_in_region_worst_start: finite(region.map(|d| d.worst_start)),
            l2_gain_slack_from_start_min: finite(from_start.map(|d| d.min_running_slack)),
            l2_gain_slack_from_start_min_relative: finite(
                from_start
                    .filter(|d| d.storage_at_entry > 0.0)
                    .map(|d| d.min_running_slack / d.storage_at_entry),
            ),
            sim_time_s,
            wall_time_s: facts.wall_time_s,
            real_time_factor: if facts.wall_time_s > 0.0 {
                sim_time_s / facts.wall_time_s
            } else {
                0.0
            },
        }
    }
}

/// The settings every run shares unless its description says otherwise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Vehicle name (e.g. `bebop2`).
    pub vehicle: String,
    /// Tilt limit on |θ| and |φ|, degrees.
    pub tilt_limit_deg: f64,
    /// The learned controller's operator bounds `ū` per channel `[T (N), τ_φ, τ_θ, τ_ψ (N m)]`
    /// around `u_d` (eq. 16; the vehicle's authority unless the file sets them); `None`: no
    /// main run to read them from.
    pub u_bar: Option<[f64; 4]>,
    /// The game's admissible box for the adversary, same channels (the learned adversary is
    /// clamped into it, and the loop clamps every applied `u_a`).
    pub adversary_bound: Option<[f64; 4]>,
    /// How the tilt limit is enforced.
    pub tilt_mechanism: String,
    /// Attenuation level γ.
    pub gamma: f64,
    /// Critic / actor learning rates `α, α_uo, α_ua`.
    pub learning_rates: [f64; 3],
    /// Exploration period at the start, s.
    pub exploration_s: f64,
    /// Control rate, Hz.
    pub control_rate_hz: f64,
    /// Plant RK4 step, s.
    pub plant_step_s: f64,
    /// Log rate, Hz.
    pub log_rate_hz: f64,
    /// Mission duration, s.
    pub duration_s: f64,
    /// Window of the RMS / max position error, s.
    pub window_s: f64,
    /// Adversary acting on the missions (one line).
    pub adversary: String,
    /// Reference (one line).
    pub reference: String,
}

/// The whole `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// [`SUMMARY_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Shared settings.
    pub settings: Settings,
    /// Wall-clock time of the whole command, s (not deterministic).
    pub total_wall_time_s: f64,
    /// Threads the studies ran on.
    pub threads: usize,
    /// One object per run, in study order.
    pub runs: Vec<RunSummary>,
    /// The attack study (absent when it was not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attack: Option<AttackStudy>,
    /// The same search on each run of the γ study (absent when it was not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma_attack: Option<AttackStudy>,
    /// The global study's value check: the pre-trained critic's `V̂(e₀)` against the
    /// rollout return of its own greedy pair at held-out points, beside the hover GARE
    /// quadratic's (absent when the study was not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_check: Option<Vec<ValueCheckRow>>,
}

/// One envelope fraction of the value check (`pretrain::measure::check_file`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValueCheckRow {
    /// Envelope fraction the held-out points are drawn from.
    pub fraction: f64,
    /// Both critics in the saturated coordinates the global study flies the file in
    /// (`controller.critic_saturation`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub saturated: bool,
    /// The pre-trained critic with its kinematic value term (`V̂(σ(e)) + ψ(e)`, the study's
    /// `critic_kinematic_value` runs).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub kinematic_value: bool,
    /// The file's critic with its unactuated value term in place of the kinematic one, in
    /// the coordinates both were fitted in (`V̂(σ(e)) + ψ_act(e)`, the study's
    /// `critic_unactuated_value` runs).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub unactuated_value: bool,
    /// The pseudo-Huber position widths of the checked file's game, m (`null`: that axis
    /// quadratic; absent: the paper's quadratic position cost). The returns are of that game.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_cost: Option<[Option<f64>; 3]>,
    /// Held-out points.
    pub points: usize,
    /// Median `|V̂(e₀) − J| / J` of the pre-trained critic (`None`: infinite, more than
    /// half of its rollouts diverged).
    pub critic_median: Option<f64>,
    /// Its largest (`None`: a rollout diverged).
    pub critic_worst: Option<f64>,
    /// Its rollouts that left the game's domain.
    pub critic_diverged: usize,
    /// The same three for the hover GARE quadratic `eᵀPe`.
    pub gare_median: Option<f64>,
    /// See [`Self::gare_median`].
    pub gare_worst: Option<f64>,
    /// See [`Self::gare_median`].
    pub gare_diverged: usize,
    /// The pre-trained critic's points with `(1 + 5 %) V̂(e₀) < J`
    /// (`pretrain::measure::ValueErrors::under`): from each, the dissipation inequality from
    /// `t = 0` along its own pair, over the whole return, fails the global study's
    /// allowance.
    #[serde(default)]
    pub critic_under: usize,
    /// The 95 % distribution-free interval of the pre-trained critic's median error over
    /// the envelope the points sample (`pretrain::measure::ValueErrors::median_interval`;
    /// `None`: too few points, or that end infinite).
    #[serde(default)]
    pub critic_median_low: Option<f64>,
    /// See [`Self::critic_median_low`].
    #[serde(default)]
    pub critic_median_high: Option<f64>,
}

/// The attack study: the worst finite-energy attack found on each controller of the
/// comparison, all at one energy, in the same channels (DESIGN.md §14).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttackStudy {
    /// Energy `∫|u_a|² dt` of every attack (counted at the command, before the rotor clamp).
    pub energy: f64,
    /// Flights per controller (pulse scan, start and CMA-ES).
    pub budget: usize,
    /// Seed of the CMA-ES sampling.
    pub seed: u64,
    /// Attack window and tail, s.
    pub window_s: f64,
    /// Tail after the window, s.
    pub tail_s: f64,
    /// One row per controller, in the comparison's order.
    pub rows: Vec<AttackRow>,
}

/// The attack search's result on one controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttackRow {
    /// The comparison run attacked (e.g. `cmp_learned`).
    pub run: String,
    /// Controller name.
    pub controller: String,
    /// Its attenuation level γ.
    pub gamma: f64,
    /// H∞ norm of the hover-linearised loop (`None`: none could be found).
    pub linear_bound: Option<f64>,
    /// Its peak frequency, rad/s.
    pub linear_peak_rad_s: Option<f64>,
    /// How the bound was found (absent with no bound).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linear_bound_source: Option<crate::attack::BoundSource>,
    /// Empirical gain of the starting sinusoid.
    pub sinusoid_start_gain: f64,
    /// Best empirical gain of CMA-ES over the sinusoids.
    pub sinusoid_best_gain: f64,
    /// Best pulse of the scan: `[channel (1-based), amplitude, duration s]`.
    pub pulse: Option<[f64; 3]>,
    /// The best pulse's empirical gain.
    pub pulse_gain: Option<f64>,
    /// `sqrt(∫(Q + R_s) / ∫|u_a|²)` of the best attack (up to a divergence if it diverged).
    pub gain: f64,
    /// Time the best attack's flight diverged, s (the gain is then unbounded).
    pub diverged_at_s: Option<f64>,
    /// Largest tilt of the best attack's flight, degrees.
    pub max_tilt_deg: f64,
    /// Flights flown.
    pub flights: usize,
    /// Wall time of the search, s (not deterministic).
    pub wall_time_s: f64,
}

impl Summary {
    /// Pretty JSON text.
    pub fn to_json(&self) -> Result<String, ReportError> {
        serde_json::to_string_pretty(self).map_err(ReportError::Json)
    }

    /// Writes `path` (pretty JSON, trailing newline), atomically.
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        let mut text = self.to_json()?;
        text.push('\n');
        crate::output::write_atomic(path, text.as_bytes()).map_err(|e| ReportError::Io {
            path: path.to_owned(),
            source: e,
        })
    }
}
