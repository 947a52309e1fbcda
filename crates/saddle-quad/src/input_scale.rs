//! The units of the game's inputs: per-channel scales `S` with `u = S ũ` for the operator's
//! deviation `u_o` and the actuator-matched adversary `u_a` (eq. 13).
//!
//! The paper's weights (`Q = I₁₂`, `R = I₄`, `γ = 4`, Section VI) are in SI units on the
//! Bebop 2, whose rotors give 15 times its weight. On a 30 g Crazyflie the same `R = I₄`
//! asks for thrusts of tens of newtons against a 0.29 N weight, and a larger `R` cannot be
//! used with the matched adversary: its GARE needs `R < γ² I` (the adversary's penalty is
//! `γ² |u_a|²` on the same channels). Stating the game in scaled inputs `ũ = S⁻¹ u`, for
//! the operator and the adversary alike, keeps the game well posed on every vehicle:
//!
//! ```text
//!   ė = f(e) + (g S) ũ_o + (g S) ũ_a,    cost  Q(e) + ũ_oᵀ R ũ_o − γ² |ũ_a|²
//! ```
//!
//! which is the physical game with `R_SI = S⁻¹ R S⁻¹` and the adversary penalised by
//! `γ² |S⁻¹ u_a|²`: Bryson's rule (each input measured against its largest value) for both
//! players.
//!
//! `Q` needs no such scale: the error states are positions, angles and their rates, in
//! units that mean the same on every vehicle (a metre of tracking error is a metre on a
//! 30 g and a 1.5 kg vehicle), so `Q` states one tracking specification for all. Bryson's
//! rule for `Q` (each state against its largest acceptable error) is that specification's
//! choice, not the vehicle's; only the inputs' magnitudes scale with the vehicle.
//!
//! [`InputScale::of_vehicle`] measures each channel against a reference magnitude of the
//! vehicle's own ([`InputScale::reference_wrench`]), relative to the Bebop 2's:
//! `S_j = ū_j(vehicle) / ū_j(Bebop 2)`. It is exactly 1 on the Bebop 2, so the paper's
//! weights keep their SI meaning there, and on any other vehicle `R = I₄` costs the same
//! fraction of its authority as on the paper's. [`InputScale::SI`] (all ones) is the
//! physical game on every vehicle.
//!
//! The reference magnitudes: the torques against their full range through the mixer
//! (eq. 8, [`Vehicle::wrench_limits`]); the thrust against the hover thrust `m ḡ`, not its
//! maximum. The thrust deviation `u_o,T` is bounded below by `−m ḡ` on every vehicle (the
//! rotors cannot pull), while the maximum thrust is a poor scale: the Bebop 2 set gives 15
//! times the weight, a Crazyflie 2. Measured on the paper's mission with motor lag (seeds 0,
//! 1, 2, 2026; `tests/learned_every_vehicle.rs`): with the thrust against its maximum the
//! Crazyflie's altitude loop is 8 times slower than the Bebop's and the value-sign guard
//! rejects most least-squares targets for three of the four seeds (two without motor lag);
//! against the hover thrust all four learn. Measuring every channel against the authority
//! left at hover (the smaller of `T_h` and `T_max − T_h` per rotor) instead makes the
//! torques 7 times cheaper on the Crazyflie, and the faster attitude loop diverges against
//! its 72 ms motor lag at 8.6 s for all four seeds.

use nalgebra::{Dim, Matrix, StorageMut};
use saddle_core::check::{positive, FieldError};

use crate::vehicle::Vehicle;

/// Per-channel input scales `S = diag(s)` of `[T, τ_φ, τ_θ, τ_ψ]` (module docs): the game
/// input `ũ_j` stands for the wrench `s_j ũ_j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputScale(pub [f64; 4]);

impl Default for InputScale {
    /// [`InputScale::SI`].
    fn default() -> Self {
        Self::SI
    }
}

impl InputScale {
    /// No scaling: the game's inputs are the wrench in N and N m.
    pub const SI: Self = Self([1.0; 4]);

    /// `S_j = ū_j(vehicle) / ū_j(Bebop 2)` from [`InputScale::reference_wrench`]: exactly
    /// [`InputScale::SI`] on the Bebop 2 (a ratio of equal numbers is exactly 1).
    pub fn of_vehicle(vehicle: &Vehicle) -> Self {
        let own = Self::reference_wrench(vehicle);
        let paper = Self::reference_wrench(&Vehicle::bebop2());
        Self(core::array::from_fn(|j| own[j] / paper[j]))
    }

    /// The magnitudes `ū` each channel is measured against (module docs): the hover thrust
    /// `m ḡ` and the torque limits of [`Vehicle::wrench_limits`] (N, N m).
    pub fn reference_wrench(vehicle: &Vehicle) -> [f64; 4] {
        let [_, roll, pitch, yaw] = vehicle.wrench_limits();
        [vehicle.hover_thrust(), roll, pitch, yaw]
    }

    /// True when every scale is exactly 1 (the game is in SI units).
    pub fn is_si(&self) -> bool {
        self.0 == [1.0; 4]
    }

    /// The physical wrench `S ũ` of a game input `ũ`.
    #[inline]
    pub fn to_wrench(&self, u: &[f64; 4]) -> [f64; 4] {
        core::array::from_fn(|j| self.0[j] * u[j])
    }

    /// The game input `S⁻¹ u` of a physical wrench `u`.
    #[inline]
    pub fn from_wrench(&self, u: &[f64; 4]) -> [f64; 4] {
        core::array::from_fn(|j| u[j] / self.0[j])
    }

    /// `M S`: the first four columns of an input map (`B`, `g`, a matched `D`) times the
    /// scales, so it takes game inputs `ũ`. Untouched in SI units, so the SI game is
    /// bit-identical to the unscaled one.
    pub fn scale_columns<R: Dim, C: Dim, St: StorageMut<f64, R, C>>(
        &self,
        m: &mut Matrix<f64, R, C, St>,
    ) {
        if self.is_si() {
            return;
        }
        for (j, s) in self.0.iter().enumerate() {
            m.column_mut(j).scale_mut(*s);
        }
    }

    /// Checks that every scale is positive and finite (errors name `field[j]`).
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        for (j, s) in self.0.iter().enumerate() {
            positive(&alloc::format!("{field}[{j}]"), *s)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_vehicle_is_in_si_units_exactly() {
        assert!(InputScale::of_vehicle(&Vehicle::bebop2()).is_si());
        assert_eq!(InputScale::default(), InputScale::SI);
    }

    #[test]
    fn the_crazyflie_is_measured_against_its_weight_and_its_torque_range() {
        let cf = Vehicle::crazyflie();
        let bb = Vehicle::bebop2();
        let s = InputScale::of_vehicle(&cf).0;
        // Thrust: the ratio of the weights (0.03 kg against 0.5 kg, same gravity), to
        // rounding of one division.
        assert!((s[0] - 0.06).abs() < 1e-15, "{}", s[0]);
        // Roll torque: 2 l T_max of each, l = L/√2 (eq. 8).
        let roll =
            |v: &Vehicle| 2.0 * v.arm / 2f64.sqrt() * v.thrust_coeff * v.max_rotor_speed.powi(2);
        assert!((s[1] / (roll(&cf) / roll(&bb)) - 1.0).abs() < 1e-14);
        assert_eq!(s[1], s[2]);
        let w = InputScale(s).to_wrench(&[1.0, -2.0, 3.0, 0.5]);
        let back = InputScale(s).from_wrench(&w);
        for (a, b) in back.iter().zip([1.0, -2.0, 3.0, 0.5]) {
            assert!((a - b).abs() <= 1e-15 * b.abs(), "{a} {b}");
        }
    }

    #[test]
    fn scales_must_be_positive() {
        let e = InputScale([1.0, 0.0, 1.0, 1.0])
            .validate("input_scale")
            .unwrap_err();
        assert_eq!(e.field, "input_scale[1]");
        assert!(InputScale([1.0, 1.0, f64::NAN, 1.0]).validate("s").is_err());
    }
}
