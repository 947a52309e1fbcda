//! Rotor speed and thrust: `T_i = k_f ω_i²` and the optional first-order motor lag
//! `ω_i' = (ω_i,cmd - ω_i) / τ_m` with `ω_i ∈ [0, ω_max]`.
//!
//! The paper's eq. (8) takes rotor thrusts as inputs; real motors reach a commanded speed with
//! a time constant of 5-70 ms (`DESIGN.md` section 6), which the plant can switch on.

use saddle_core::math::Vector4;

use crate::vehicle::Vehicle;

/// Thrust and speed model of the four identical motors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motors {
    /// Thrust coefficient `k_f` (N/(rad/s)²).
    pub thrust_coeff: f64,
    /// Time constant `τ_m` (s).
    pub time_constant: f64,
    /// Maximum rotor speed `ω_max` (rad/s).
    pub max_speed: f64,
}

impl Motors {
    /// The motors of `vehicle`.
    pub fn new(vehicle: &Vehicle) -> Self {
        Self {
            thrust_coeff: vehicle.thrust_coeff,
            time_constant: vehicle.motor_time_constant,
            max_speed: vehicle.max_rotor_speed,
        }
    }

    /// Rotor speed producing `thrust`: `sqrt(T / k_f)`, clamped to `[0, ω_max]` (a negative
    /// thrust maps to 0).
    #[inline]
    pub fn speed_for_thrust(&self, thrust: f64) -> f64 {
        if thrust <= 0.0 {
            0.0
        } else {
            libm::sqrt(thrust / self.thrust_coeff).min(self.max_speed)
        }
    }

    /// Rotor speeds for four thrusts.
    #[inline]
    pub fn speeds_for_thrusts(&self, thrusts: &Vector4<f64>) -> Vector4<f64> {
        thrusts.map(|t| self.speed_for_thrust(t))
    }

    /// Thrust `k_f ω²` of a rotor at speed `omega`, the speed first clamped to `[0, ω_max]`.
    #[inline]
    pub fn thrust(&self, omega: f64) -> f64 {
        let w = omega.clamp(0.0, self.max_speed);
        self.thrust_coeff * w * w
    }

    /// Thrusts of four rotors.
    #[inline]
    pub fn thrusts(&self, omegas: &Vector4<f64>) -> Vector4<f64> {
        omegas.map(|w| self.thrust(w))
    }

    /// Lag dynamics `ω' = (ω_cmd - ω) / τ_m`; the commanded speed is already in `[0, ω_max]`,
    /// so the exact solution stays in range.
    #[inline]
    pub fn speed_rates(&self, omegas: &Vector4<f64>, commanded: &Vector4<f64>) -> Vector4<f64> {
        let inv_tau = 1.0 / self.time_constant;
        (commanded - omegas) * inv_tau
    }
}
