//! Attacks on a closed loop: how large can `∫(Q + R_s) dt / ∫|u_a|² dt` be made?
//!
//! The paper's claim (eq. 62) is that the learned controller attenuates every finite-energy
//! adversary input to `γ`. Two numbers test it per controller:
//! - the **linear bound** ([`linear`]): the H∞ norm from `u_a` to `z = [Q^{1/2} e; R^{1/2} u_o]`
//!   of the closed loop linearised at hover, with the peak frequency and input direction;
//!   it assumes the hover linearisation (no saturation, no tilt limit);
//! - the **empirical gain**: `sqrt` of the largest ratio a finite search finds on the full
//!   nonlinear loop, a lower bound on the true gain.

pub mod cmaes;
pub mod identified;
pub mod linear;
pub mod param;
pub mod search;

pub use identified::{identified_bound, IdentifyConfig, IdentifyError};
pub use linear::{hinf_norm, hinf_norm_precise, state_feedback_loop, HinfNorm, NormError};

use nalgebra::DMatrix;

use crate::baselines::{hinf_solution, hover_ab, lqr_solution, GainOptions};
use crate::scenario::fly::Prepared;
use crate::scenario::{ControllerKind, Scenario};

pub use search::{
    attacked_scenario, evaluate, pulses, search, AttackConfig, AttackError, AttackOutcome,
    Evaluation, LinearBound, Pulse, PULSE_DURATIONS,
};

/// The linear bound of `s`'s controller as `prepared` flies it: the hover linearisation
/// `(A, B)` at the reference's heading, `u_o = −K e` with `K` the LQR or H∞ gain, or for the
/// learned controller `K = R⁻¹ Bᵀ P̂` of its critic `e'P̂e` (the greedy actor of eq. 20 at the
/// saturation's unit slope), the adversary entering through `B` (actuator-matched) and
/// `z = [Q^{1/2} e; R^{1/2} u_o]`. `None` for SE(3) and PID (no linear model here), for the
/// force/torque map, for a non-quadratic critic, and when the plant flown has the motor lag:
/// the rigid model has no rotor states, and the lag raises the loop's gain well above this
/// model's (the Bebop 2's LQR loop, 12.5 ms lag:
/// identified 3.87 against 1.50 without it, `tests/attack_identified.rs`), so the loop is
/// identified instead ([`hover_bound`]).
pub fn linear_bound(s: &Scenario, prepared: &Prepared) -> Option<Result<HinfNorm, NormError>> {
    if s.adversary.map != crate::perturb::AdversaryMap::Matched {
        return None;
    }
    let flown = s.truth.as_ref().map_or(&s.plant, |t| &t.plant);
    if flown.motor_lag {
        return None;
    }
    let o = s.origin.as_str();
    let q = s.controller.q.matrix(12, o, "controller.q").ok()?;
    let r = s.controller.r.matrix(4, o, "controller.r").ok()?;
    let opts = GainOptions {
        q: q.clone(),
        r: r.clone(),
        gamma: s.controller.gamma,
        yaw: prepared.yaw(),
        input_scale: s.controller.input_scale.scale(&s.vehicle),
    };
    let plant = prepared.plant();
    // The loop in the game's inputs ũ = S⁻¹ u (B S; the gains below act on ũ), so the norm
    // is the one γ bounds.
    let (a, mut b) = hover_ab(plant, opts.yaw);
    opts.input_scale.scale_columns(&mut b);
    let k = match s.controller.kind {
        ControllerKind::Lqr => lqr_solution(plant, &opts).ok()?.k,
        ControllerKind::Hinf => hinf_solution(plant, &opts).ok()?.k,
        ControllerKind::Learned => {
            let w = prepared.critic_weights()?;
            if w.len() != 78 {
                return None;
            }
            let p = quadratic_form(w);
            r.clone().try_inverse()? * b.transpose() * p
        }
        ControllerKind::Se3 | ControllerKind::Pid | ControllerKind::OpenLoop => return None,
    };
    let qd: Vec<f64> = q.diagonal().iter().copied().collect();
    let rd: Vec<f64> = r.diagonal().iter().copied().collect();
    let (acl, d, c) = state_feedback_loop(&a, &b, &b, &k, &qd, &rd);
    Some(hinf_norm(&acl, &d, &c))
}

/// How a hover bound was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundSource {
    /// From the controller's linear model ([`linear_bound`]).
    Analytic,
    /// From the loop's impulse responses ([`identified_bound`]).
    Identified,
}

impl BoundSource {
    /// How the reports name it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Analytic => "hover linearisation",
            Self::Identified => "identified from impulse responses at hover",
        }
    }
}

/// `attack.json` of `saddle attack`: what the search found, with what it ran on.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AttackRecord<'a> {
    /// The scenario file.
    pub scenario: &'a str,
    /// The controller's report name ([`crate::paper::controller_name`]).
    pub controller: String,
    /// The controller's attenuation level `γ`.
    pub gamma: f64,
    /// How the hover bound was found; `None` when the loop has none.
    pub linear_bound_source: Option<BoundSource>,
    /// What the search found.
    pub outcome: &'a AttackOutcome,
}

impl AttackRecord<'_> {
    /// Pretty JSON with every object's keys in alphabetical order.
    pub fn to_json(&self) -> serde_json::Result<String> {
        serde_json::to_value(self).and_then(|v| serde_json::to_string_pretty(&v))
    }
}

/// Why a loop has no hover bound.
#[derive(Debug, thiserror::Error)]
pub enum BoundError {
    /// The controller's linear model has no finite H∞ norm (an unstable hover loop, ...).
    #[error(transparent)]
    Linear(#[from] NormError),
    /// Without a linear model only the actuator-matched adversary is identified.
    #[error("the adversary map is not the actuator-matched one")]
    AdversaryMap,
    /// The impulse responses give no bound (a response that does not decay, ...).
    #[error(transparent)]
    Identified(#[from] IdentifyError),
}

/// The hover bound of the loop `prepared` flies (the attacked flight `attacked` of `s`, read
/// from `source`): analytic where the controller has a linear model here and the plant no
/// motor lag, identified from impulse responses otherwise (SE(3), PID, a non-quadratic
/// critic, a lagged plant). The error says why there is none.
pub fn hover_bound(
    s: &Scenario,
    attacked: &Scenario,
    prepared: &Prepared,
    source: &str,
) -> Result<(HinfNorm, BoundSource), BoundError> {
    match linear_bound(attacked, prepared) {
        Some(Ok(h)) => Ok((h, BoundSource::Analytic)),
        Some(Err(e)) => Err(e.into()),
        None if attacked.adversary.map != crate::perturb::AdversaryMap::Matched => {
            Err(BoundError::AdversaryMap)
        }
        None => Ok((
            identified_bound(s, prepared.yaw(), source, &IdentifyConfig::default())?,
            BoundSource::Identified,
        )),
    }
}

/// `P` of 78 quadratic critic weights (DESIGN.md §2: `P_ii = w`, `P_ij = P_ji = w/2`).
pub fn quadratic_form(w: &[f64]) -> DMatrix<f64> {
    crate::problem::linear::p_from_weights(12, &nalgebra::DVector::from_column_slice(w))
}
