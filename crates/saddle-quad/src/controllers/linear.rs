//! Saturated linear state feedback `u = u_d + sat(-K e)`: the LQR and H∞ baselines.
//!
//! `K` (4x12) comes from the hover linearization `e' = A e + B u_o` of the tracking-error
//! system (eq. 13 at hover): `K = R⁻¹ Bᵀ P` with `P` the CARE solution (LQR, the single-player
//! case of eq. 22) or the GARE solution at attenuation level `γ` with the actuator-matched
//! adversary `D = B` (H∞, the saddle-point operator of eq. 20 without the tanh). The gains are
//! computed in the lab (`saddle_lab::baselines`, std and dense linear algebra) and handed to
//! this `no_std` controller as a matrix.
//!
//! Per control period: `e = [X - X_d; V - V_d]` (eq. 12, yaw wrapped), shaped by the shared
//! tilt-limit mechanism ([`super::shaping::StateFeedbackShaping`]: bounded horizontal errors,
//! then the target-attitude guard), `u_o = sat(-K e)` per channel around the feed-forward
//! `u_d` (eq. 11), either `ū_i tanh(v_i / ū_i)` (the smooth bound of eq. 20) or a clamp to
//! `[-ū_i, ū_i]`.

use super::shaping::{ErrorBounds, ShapingInfo, StateFeedbackShaping, TiltLimit};
use crate::control::{ControlInput, ControlOutput, Controller};
use crate::vehicle::Vehicle;
use nalgebra::{SMatrix, Vector4};
use saddle_core::check::{self, FieldError};

/// The per-channel bound applied to `-K e`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Saturation {
    /// `ū tanh(v / ū)` (smooth, the form of eq. 20).
    #[default]
    Tanh,
    /// `clamp(v, -ū, ū)`.
    Clamp,
}

impl Saturation {
    /// Applies the bound `ubar > 0` to `v`.
    #[inline]
    pub fn apply(self, v: f64, ubar: f64) -> f64 {
        match self {
            Saturation::Tanh => ubar * libm::tanh(v / ubar),
            Saturation::Clamp => v.clamp(-ubar, ubar),
        }
    }
}

/// Default per-channel bounds `ū` for a vehicle: `[m ḡ, l m ḡ / 2, l m ḡ / 2, C_M m ḡ / 2]`.
///
/// Why: the thrust deviation `±m ḡ` keeps `T ∈ [0, 2 m ḡ]` around hover; a torque of
/// `l m ḡ / 2` (resp. `C_M m ḡ / 2`) moves each rotor by `m ḡ / 8` from its hover share
/// `m ḡ / 4` (eq. 8), so at hover thrust any two torques at their bounds still ask no rotor
/// for a negative thrust; all three at once reach the plant's rotor clamp.
/// Bebop 2: `[4.905, 0.224, 0.224, 0.039]`.
pub fn default_bounds(vehicle: &Vehicle) -> Vector4<f64> {
    let w = vehicle.hover_thrust();
    let l = vehicle.moment_arm();
    Vector4::new(w, 0.5 * l * w, 0.5 * l * w, 0.5 * vehicle.moment_coeff * w)
}

/// Settings of a saturated linear state-feedback controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearConfig {
    /// Per-channel bounds `ū` on `u_o` (all positive).
    pub bounds: Vector4<f64>,
    /// Tanh or clamp.
    pub saturation: Saturation,
    /// Error bounds fed to the feedback (tilt shaping, first stage).
    pub error_bounds: ErrorBounds,
    /// Limit for the target-attitude guard (second stage); `None` turns the guard off.
    pub guard: Option<TiltLimit>,
}

impl LinearConfig {
    /// Defaults for `vehicle`: [`default_bounds`], tanh, horizontal position error bounded
    /// to 2 m and velocity error to 3 m/s (a 25 m step is flown at a few m/s instead of the
    /// ~15 m/s the raw gain would build up), guard at 36° (10 % below the 40° limit: the
    /// attitude loop overshoots its target a little).
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        Self {
            bounds: default_bounds(vehicle),
            saturation: Saturation::Tanh,
            error_bounds: ErrorBounds {
                horizontal_position: Some(2.0),
                horizontal_velocity: Some(3.0),
                vertical_position: None,
                vertical_velocity: None,
            },
            guard: Some(
                TiltLimit::new(0.9 * crate::flatness::DEFAULT_MAX_TILT)
                    .expect("36° is a valid limit"),
            ),
        }
    }
}

/// Saturated state feedback `u = u_d + sat(-K ẽ)`, `ẽ` the shaped error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearFeedback {
    name: &'static str,
    k: SMatrix<f64, 4, 12>,
    bounds: Vector4<f64>,
    saturation: Saturation,
    shaping: StateFeedbackShaping,
    last_shaping: ShapingInfo,
}

impl LinearFeedback {
    /// A controller named `name` with gain `k` (`u_o = -K e`) and `config`. Errors: a
    /// non-finite gain, a non-positive bound, or a gain whose torque-by-angle block is
    /// singular while the guard is on.
    pub fn new(
        name: &'static str,
        k: SMatrix<f64, 4, 12>,
        config: &LinearConfig,
    ) -> Result<Self, FieldError> {
        check::finite_matrix("gain", 4, k.as_slice())?;
        for (i, b) in config.bounds.iter().enumerate() {
            // The path is built only when the bound fails.
            check::positive("", *b).map_err(|e| e.renamed(alloc::format!("bounds[{i}]")))?;
        }
        config.error_bounds.validate()?;
        let shaping = match config.guard {
            Some(limit) => StateFeedbackShaping::new(&k, config.error_bounds, limit)?,
            None => StateFeedbackShaping {
                bounds: config.error_bounds,
                guard: None,
            },
        };
        Ok(Self {
            name,
            k,
            bounds: config.bounds,
            saturation: config.saturation,
            shaping,
            last_shaping: ShapingInfo {
                guard_scale: 1.0,
                ..ShapingInfo::default()
            },
        })
    }

    /// The gain `K`.
    pub fn gain(&self) -> &SMatrix<f64, 4, 12> {
        &self.k
    }

    /// What the shaping did in the last call.
    pub fn last_shaping(&self) -> &ShapingInfo {
        &self.last_shaping
    }
}

impl Controller for LinearFeedback {
    fn name(&self) -> &str {
        self.name
    }

    fn reset(&mut self) {
        self.last_shaping = ShapingInfo {
            guard_scale: 1.0,
            ..ShapingInfo::default()
        };
    }

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let mut e = input.error();
        self.last_shaping = self.shaping.shape(&mut e, &input.desired.x);
        let v = -(self.k * e);
        let u_o = Vector4::from_fn(|i, _| self.saturation.apply(v[i], self.bounds[i]));
        ControlOutput {
            u: input.desired.u + u_o,
            u_o,
            adversary: None,
            value: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Bebop 2 numbers quoted in [`default_bounds`]' docs (to their 3-4 digits).
    #[test]
    fn default_bounds_of_the_bebop() {
        let b = default_bounds(&Vehicle::bebop2());
        let quoted = [4.905, 0.224, 0.224, 0.039];
        for i in 0..4 {
            assert!((b[i] - quoted[i]).abs() < 5e-4, "{b}");
        }
    }

    #[test]
    fn saturations_are_odd_bounded_and_near_identity_at_zero() {
        for sat in [Saturation::Tanh, Saturation::Clamp] {
            for v in [-10.0, -0.3, 0.0, 1e-3, 0.3, 10.0] {
                let y = sat.apply(v, 0.5);
                assert!(y.abs() <= 0.5);
                assert_eq!(sat.apply(-v, 0.5), -y);
            }
            // Slope 1 at the origin: ū tanh(v/ū) = v - v³/(3ū²) + …, so v = 1e-3 with ū = 0.5
            // deviates by 1.33e-9; a slope other than 1 would deviate by ~1e-3.
            assert!((sat.apply(1e-3, 0.5) - 1e-3).abs() < 2e-9);
        }
    }

    #[test]
    fn bad_gain_or_bounds_are_typed_errors() {
        let v = Vehicle::bebop2();
        let mut k = SMatrix::<f64, 4, 12>::zeros();
        // Singular torque-by-angle block with the guard on.
        assert!(LinearFeedback::new("x", k, &LinearConfig::for_vehicle(&v)).is_err());
        k[(1, 5)] = 1.0;
        k[(2, 4)] = 1.0;
        k[(3, 3)] = 1.0;
        assert!(LinearFeedback::new("x", k, &LinearConfig::for_vehicle(&v)).is_ok());
        let mut cfg = LinearConfig::for_vehicle(&v);
        cfg.bounds[2] = 0.0;
        assert_eq!(
            LinearFeedback::new("x", k, &cfg).unwrap_err().field,
            "bounds[2]"
        );
        k[(0, 0)] = f64::NAN;
        assert!(LinearFeedback::new("x", k, &LinearConfig::for_vehicle(&v)).is_err());
    }
}
