//! Runaway detection: which check stopped a run.

use serde::{Deserialize, Serialize};

use saddle_quad::dynamics::{state, PlantError, RigidState};

use super::config::DivergenceBounds;

/// The check that stopped a run, with the offending value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "check", rename_all = "snake_case")]
pub enum DivergenceCheck {
    /// A state entry is NaN or infinite (or the plant produced one).
    NonFiniteState,
    /// The controller returned a NaN or infinite command.
    NonFiniteCommand,
    /// `‖ξ - ξ_d‖` above [`DivergenceBounds::position_error`].
    PositionError {
        /// The error (m).
        value: f64,
        /// The bound (m).
        bound: f64,
    },
    /// `‖v‖` above [`DivergenceBounds::speed`].
    Speed {
        /// The speed (m/s).
        value: f64,
        /// The bound (m/s).
        bound: f64,
    },
    /// `‖Ω‖∞` above [`DivergenceBounds::body_rate`].
    BodyRate {
        /// The rate (rad/s).
        value: f64,
        /// The bound (rad/s).
        bound: f64,
    },
    /// Tilt above [`DivergenceBounds::tilt`].
    Tilt {
        /// The tilt (rad).
        value: f64,
        /// The bound (rad).
        bound: f64,
    },
    /// The plant refused a step near the Euler singularity `|θ| -> 90°`.
    PitchSingularity {
        /// The pitch (rad).
        theta: f64,
        /// The plant's limit (rad).
        limit: f64,
    },
    /// The reference could not be evaluated (it was checked feasible at set-up, so this only
    /// happens off the control grid; kept for completeness).
    Reference {
        /// The flatness error.
        message: String,
    },
}

impl DivergenceCheck {
    /// Short name (`"position_error"`, ...), for tables.
    pub fn name(&self) -> &'static str {
        match self {
            DivergenceCheck::NonFiniteState => "non_finite_state",
            DivergenceCheck::NonFiniteCommand => "non_finite_command",
            DivergenceCheck::PositionError { .. } => "position_error",
            DivergenceCheck::Speed { .. } => "speed",
            DivergenceCheck::BodyRate { .. } => "body_rate",
            DivergenceCheck::Tilt { .. } => "tilt",
            DivergenceCheck::PitchSingularity { .. } => "pitch_singularity",
            DivergenceCheck::Reference { .. } => "reference",
        }
    }

    /// The check for a refused plant step.
    pub fn from_plant(e: &PlantError) -> Self {
        match *e {
            PlantError::NearSingularity { theta, limit } => {
                DivergenceCheck::PitchSingularity { theta, limit }
            }
            PlantError::NonFinite { what: "command" } => DivergenceCheck::NonFiniteCommand,
            // A non-finite state, disturbance or result; the loop validates the step size,
            // the vehicle and the configuration before it steps, so the others do not arise
            // there.
            PlantError::NonFinite { .. }
            | PlantError::InvalidStep { .. }
            | PlantError::Vehicle(_)
            | PlantError::Config(_) => DivergenceCheck::NonFiniteState,
        }
    }
}

/// Tilt `acos(cos θ cos φ)`: the angle between body and inertial z axes (rad).
#[inline]
pub fn tilt(s: &RigidState) -> f64 {
    let c = libm::cos(s[state::THETA]) * libm::cos(s[state::PHI]);
    libm::acos(c.clamp(-1.0, 1.0))
}

/// The first bound the true state `s` (with error `e`) crosses, checked in the order
/// non-finite, position error, speed, body rate, tilt.
#[inline]
pub fn check(bounds: &DivergenceBounds, s: &RigidState, e: &RigidState) -> Option<DivergenceCheck> {
    if !s.iter().all(|x| x.is_finite()) {
        return Some(DivergenceCheck::NonFiniteState);
    }
    let pe = e.fixed_rows::<3>(state::POS).norm();
    if pe > bounds.position_error {
        return Some(DivergenceCheck::PositionError {
            value: pe,
            bound: bounds.position_error,
        });
    }
    let sp = s.fixed_rows::<3>(state::VEL).norm();
    if sp > bounds.speed {
        return Some(DivergenceCheck::Speed {
            value: sp,
            bound: bounds.speed,
        });
    }
    let w = s.fixed_rows::<3>(state::OMEGA).amax();
    if w > bounds.body_rate {
        return Some(DivergenceCheck::BodyRate {
            value: w,
            bound: bounds.body_rate,
        });
    }
    let ti = tilt(s);
    if ti > bounds.tilt {
        return Some(DivergenceCheck::Tilt {
            value: ti,
            bound: bounds.tilt,
        });
    }
    None
}
