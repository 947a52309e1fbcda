//! Fault injection: a rotor losing part of its thrust, a stuck rotor, a
//! sensor dropout window.
//!
//! Rotor faults act on the thrusts after the inverse mixer and the rotor limits of the plant
//! (eq. 8): the faulted thrusts are mixed back into a wrench command, which the plant's
//! inverse mixer maps to exactly those thrusts again (the mixer is square and invertible, and
//! the faulted thrusts are inside `[0, T_max]`, so the limits do not bind a second time). No
//! change to `saddle_quad::dynamics` is needed. With the motor lag on, the fault acts on the
//! set point, so the rotor reaches its faulted thrust after the lag.

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use saddle_quad::dynamics::Plant;

use super::Window;
use saddle_core::check::{non_negative, FieldError};

/// One fault. Rotors are numbered 1 to 4 as in eq. (8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fault {
    /// From `time` on, rotor `rotor` produces `(1 - fraction)` of the thrust asked of it.
    RotorLoss {
        /// Rotor 1..=4.
        rotor: usize,
        /// Lost fraction in `[0, 1]` (1 = rotor off).
        fraction: f64,
        /// Onset (s).
        time: f64,
    },
    /// From `time` on, rotor `rotor` keeps the thrust it was asked for at `time`.
    StuckRotor {
        /// Rotor 1..=4.
        rotor: usize,
        /// Onset (s).
        time: f64,
    },
    /// The controller's measurements are held at their last value during `[start, end)`.
    SensorDropout {
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
    },
}

impl Fault {
    /// When the fault strikes (s): a rotor fault's `time`, a dropout's `start`.
    pub fn onset(&self) -> f64 {
        match *self {
            Fault::RotorLoss { time, .. } | Fault::StuckRotor { time, .. } => time,
            Fault::SensorDropout { start, .. } => start,
        }
    }

    /// Checks rotor numbers, fractions and times (`time <= duration`).
    pub fn validate(&self, field: &str, duration: f64) -> Result<(), FieldError> {
        let rotor_ok = |r: usize| {
            if (1..=4).contains(&r) {
                Ok(())
            } else {
                Err(FieldError::invalid(
                    format!("{field}.rotor"),
                    format!("must be 1, 2, 3 or 4 (eq. 8 numbering), got {r}"),
                ))
            }
        };
        let time_ok = |t: f64| {
            non_negative(&format!("{field}.time"), t)?;
            if t > duration {
                Err(FieldError::invalid(
                    format!("{field}.time"),
                    format!("{t} s is after the end of the run ({duration} s)"),
                ))
            } else {
                Ok(())
            }
        };
        match *self {
            Fault::RotorLoss {
                rotor,
                fraction,
                time,
            } => {
                rotor_ok(rotor)?;
                if !(0.0..=1.0).contains(&fraction) {
                    return Err(FieldError::invalid(
                        format!("{field}.fraction"),
                        format!("must lie in [0, 1] (got {fraction})"),
                    ));
                }
                time_ok(time)
            }
            Fault::StuckRotor { rotor, time } => {
                rotor_ok(rotor)?;
                time_ok(time)
            }
            Fault::SensorDropout { start, end } => Window { start, end }.validate(field),
        }
    }
}

/// Run-time rotor faults.
#[derive(Clone, Debug)]
pub struct RotorFaults {
    losses: Vec<(usize, f64, f64)>,
    stuck_at: Vec<(usize, f64)>,
    frozen: [Option<f64>; 4],
}

impl RotorFaults {
    /// The rotor faults of `faults` (sensor dropouts are handled by the measurement path).
    pub fn new(faults: &[Fault]) -> Self {
        let mut losses = Vec::new();
        let mut stuck_at = Vec::new();
        for f in faults {
            match *f {
                Fault::RotorLoss {
                    rotor,
                    fraction,
                    time,
                } => losses.push((rotor - 1, fraction, time)),
                Fault::StuckRotor { rotor, time } => stuck_at.push((rotor - 1, time)),
                Fault::SensorDropout { .. } => {}
            }
        }
        Self {
            losses,
            stuck_at,
            frozen: [None; 4],
        }
    }

    /// True when there is no rotor fault at all.
    pub fn is_empty(&self) -> bool {
        self.losses.is_empty() && self.stuck_at.is_empty()
    }

    /// The wrench command that makes `plant` produce the faulted thrusts for command `u` at
    /// `t`; `u` itself when no fault is active.
    #[inline]
    pub fn apply(&mut self, plant: &Plant, t: f64, u: &Vector4<f64>) -> Vector4<f64> {
        if !self.losses.iter().any(|&(_, _, t0)| t >= t0)
            && !self.stuck_at.iter().any(|&(_, t0)| t >= t0)
        {
            return *u;
        }
        let mut thrusts = plant.actuation(u).thrust_cmd;
        for &(r, t0) in &self.stuck_at {
            if t >= t0 {
                let f = *self.frozen[r].get_or_insert(thrusts[r]);
                thrusts[r] = f;
            }
        }
        for &(r, fraction, t0) in &self.losses {
            if t >= t0 && self.frozen[r].is_none() {
                thrusts[r] *= 1.0 - fraction;
            }
        }
        plant.mixer().wrench(&thrusts)
    }
}
