//! The rotor mixer of eq. (8): rotor thrusts `T1..T4` to the wrench `u = [T, τ_φ, τ_θ, τ_ψ]`,
//! its exact inverse, per-rotor thrust limits `[0, T_max]`, and a controller-side allocation
//! that keeps a wrench within them with attitude priority ([`Mixer::prioritize_attitude`]).
//!
//! ```text
//!   T   =      T1 +    T2 +    T3 +    T4
//!   τ_φ = l (-T1 +    T2 +    T3 -    T4)
//!   τ_θ = l (-T1 -    T2 +    T3 +    T4)        (eq. 8)
//!   τ_ψ = C_M (-T1 +  T2 -    T3 +    T4)
//! ```
//!
//! Geometry implied by the signs (body x forward, y right, z down; thrust along `-z`, so rotor
//! `i` at `(x_i, y_i)` produces `τ = (-y_i T_i, x_i T_i, ·)`): rotor 1 rear-right `(-l, +l)`,
//! rotor 2 rear-left `(-l, -l)`, rotor 3 front-left `(+l, -l)`, rotor 4 front-right `(+l, +l)`.
//! The yaw signs say rotors 1 and 3 push the body with `-C_M T_i e3`, i.e. they spin about
//! `+e3` (clockwise seen from above); rotors 2 and 4 spin about `-e3`. The gyroscopic torque of
//! [`crate::dynamics`] uses the same spin directions.
//!
//! The four sign rows are mutually orthogonal (a Hadamard matrix), so the inverse is the
//! transpose scaled by 1/4 and costs a handful of flops.

use saddle_core::math::Vector4;

use crate::vehicle::Vehicle;

/// Rows 2-4 of eq. (8) as signs: roll, pitch, yaw.
pub const ROLL_SIGNS: [f64; 4] = [-1.0, 1.0, 1.0, -1.0];
/// Pitch row signs of eq. (8).
pub const PITCH_SIGNS: [f64; 4] = [-1.0, -1.0, 1.0, 1.0];
/// Yaw row signs of eq. (8); also the rotor spin directions about body `+z` (`+1`: spins
/// about `+e3`).
pub const YAW_SIGNS: [f64; 4] = [-1.0, 1.0, -1.0, 1.0];
/// Spin direction of each rotor about body `+e3`, consistent with [`YAW_SIGNS`]: a rotor
/// spinning about `+e3` feels a drag torque along `-e3`.
pub const SPIN: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// The mixer of eq. (8) for one vehicle: moment arm, moment constant and thrust limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    /// Moment arm `l` (m).
    pub arm: f64,
    /// Moment constant `C_M` (m).
    pub moment_coeff: f64,
    /// Per-rotor thrust limit `T_max` (N).
    pub max_thrust: f64,
}

/// Which per-rotor thrust limits bound after clamping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RotorClamp {
    /// Rotor `i` was asked for negative thrust and clamped to 0.
    pub at_zero: [bool; 4],
    /// Rotor `i` was asked for more than `T_max` and clamped to it.
    pub at_max: [bool; 4],
}

impl RotorClamp {
    /// True when any limit bound.
    #[inline]
    pub fn any(&self) -> bool {
        self.at_zero.iter().chain(self.at_max.iter()).any(|&b| b)
    }

    /// Number of rotors whose thrust was clamped.
    #[inline]
    pub fn count(&self) -> usize {
        (0..4)
            .filter(|&i| self.at_zero[i] || self.at_max[i])
            .count()
    }

    /// Union of two reports (a limit bound in either).
    #[inline]
    pub fn merge(&self, other: &RotorClamp) -> RotorClamp {
        let mut out = *self;
        for i in 0..4 {
            out.at_zero[i] |= other.at_zero[i];
            out.at_max[i] |= other.at_max[i];
        }
        out
    }
}

impl Mixer {
    /// The mixer of `vehicle`: `l = L/√2`, `C_M`, `T_max = k_f ω_max²`.
    pub fn new(vehicle: &Vehicle) -> Self {
        Self {
            arm: vehicle.moment_arm(),
            moment_coeff: vehicle.moment_coeff,
            max_thrust: vehicle.max_rotor_thrust(),
        }
    }

    /// Rotor thrusts to the wrench `[T, τ_φ, τ_θ, τ_ψ]`, eq. (8).
    ///
    /// Sums are paired, `(T1 + T2) + (T3 + T4)`, so four equal thrusts `a` give exactly `4a`
    /// and zero torques: hover is an exact equilibrium in floating point.
    #[inline]
    pub fn wrench(&self, thrusts: &Vector4<f64>) -> Vector4<f64> {
        let t = thrusts;
        Vector4::new(
            (t[0] + t[1]) + (t[2] + t[3]),
            self.arm * ((t[1] - t[0]) + (t[2] - t[3])),
            self.arm * ((t[2] - t[0]) + (t[3] - t[1])),
            self.moment_coeff * ((t[1] - t[0]) + (t[3] - t[2])),
        )
    }

    /// The exact inverse of [`Mixer::wrench`]: rotor thrusts producing `wrench`, no limits.
    #[inline]
    pub fn thrusts(&self, wrench: &Vector4<f64>) -> Vector4<f64> {
        let t = wrench[0];
        let r = wrench[1] / self.arm;
        let p = wrench[2] / self.arm;
        let y = wrench[3] / self.moment_coeff;
        let mut out = Vector4::zeros();
        for i in 0..4 {
            out[i] = 0.25 * (t + ROLL_SIGNS[i] * r + PITCH_SIGNS[i] * p + YAW_SIGNS[i] * y);
        }
        out
    }

    /// Clamps rotor thrusts to `[0, T_max]` in place and reports which limits bound.
    #[inline]
    pub fn clamp(&self, thrusts: &mut Vector4<f64>) -> RotorClamp {
        let mut rep = RotorClamp::default();
        for i in 0..4 {
            if thrusts[i] < 0.0 {
                thrusts[i] = 0.0;
                rep.at_zero[i] = true;
            } else if thrusts[i] > self.max_thrust {
                thrusts[i] = self.max_thrust;
                rep.at_max[i] = true;
            }
        }
        rep
    }

    /// Commanded wrench -> inverse mixer -> clamp: the rotor thrusts actually requested.
    #[inline]
    pub fn allocate(&self, wrench: &Vector4<f64>) -> (Vector4<f64>, RotorClamp) {
        let mut t = self.thrusts(wrench);
        let rep = self.clamp(&mut t);
        (t, rep)
    }

    /// The wrench closest to `wrench` in the order roll/pitch torque, then yaw torque, then
    /// collective, that the rotors can produce within `[0, T_max]` (so [`Mixer::clamp`] never
    /// binds): a controller-side allocation that moves the collective, and if that is not
    /// enough gives up yaw, before it touches the torques that hold the attitude.
    ///
    /// 1. Roll and pitch alone (`τ_ψ = 0`): if their thrust spread `max - min` exceeds `T_max`
    ///    no collective fits them, so both torques are scaled down together to spread `T_max`.
    /// 2. The largest fraction `s` in `[0, 1]` of the yaw torque whose added spread still fits.
    /// 3. The collective is shifted, all four rotors by the same amount, until every rotor is
    ///    inside `[0, T_max]` (raised when a rotor would have to pull).
    ///
    /// Giving up yaw before collective (the other order) let the adversary's yaw torque spin
    /// the SE(3) baseline up to 35 rad/s in the baselines study. A feasible `wrench` is
    /// returned unchanged.
    pub fn prioritize_attitude(&self, wrench: &Vector4<f64>) -> Vector4<f64> {
        let tmax = self.max_thrust;
        if self
            .thrusts(wrench)
            .iter()
            .all(|&t| (0.0..=tmax).contains(&t))
        {
            return *wrench;
        }
        // 1. Roll/pitch only, scaled so that their spread fits.
        let mut out = Vector4::new(wrench[0], wrench[1], wrench[2], 0.0);
        let t = self.thrusts(&out);
        let spread = t.max() - t.min();
        if spread > tmax {
            let k = tmax / spread;
            out[1] *= k;
            out[2] *= k;
        }
        // 2. Yaw: rotor i gets d_i = ±τ_ψ / (4 C_M); the spread of b + s d stays within T_max
        //    while b_i - b_j + s (d_i - d_j) <= T_max for every pair with d_i > d_j.
        let b = self.thrusts(&out);
        let d = self.thrusts(&Vector4::new(0.0, 0.0, 0.0, wrench[3]));
        let mut s: f64 = 1.0;
        for i in 0..4 {
            for j in 0..4 {
                let dd = d[i] - d[j];
                if dd > 0.0 {
                    s = s.min((tmax - (b[i] - b[j])) / dd);
                }
            }
        }
        out[3] = s.clamp(0.0, 1.0) * wrench[3];
        // 3. Shift the collective into range (the spread fits now).
        let t = self.thrusts(&out);
        let (lo, hi) = (t.min(), t.max());
        if lo < 0.0 {
            out[0] -= 4.0 * lo;
        } else if hi > tmax {
            out[0] -= 4.0 * (hi - tmax);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn mixer() -> Mixer {
        Mixer {
            arm: 0.08,
            moment_coeff: 0.016,
            max_thrust: 3.0,
        }
    }

    proptest! {
        /// The allocation is always producible, leaves feasible wrenches alone, keeps the
        /// roll/pitch direction (a common scale in (0, 1]), and keeps roll/pitch exactly when
        /// their spread fits.
        #[test]
        fn prioritized_wrench_is_feasible_and_keeps_the_attitude_torques(
            f in -2.0f64..16.0,
            tr in -0.6f64..0.6,
            tp in -0.6f64..0.6,
            ty in -0.2f64..0.2,
        ) {
            let m = mixer();
            let w = Vector4::new(f, tr, tp, ty);
            let out = m.prioritize_attitude(&w);
            let t = m.thrusts(&out);
            let tol = 1e-12;
            prop_assert!(t.iter().all(|&x| x >= -tol && x <= m.max_thrust + tol), "{t:?}");
            if m.thrusts(&w).iter().all(|&x| (0.0..=m.max_thrust).contains(&x)) {
                prop_assert_eq!(out, w);
            }
            // Roll/pitch: scaled by one factor k in (0, 1], exactly 1 when their spread fits.
            let rp_spread = {
                let t = m.thrusts(&Vector4::new(0.0, tr, tp, 0.0));
                t.max() - t.min()
            };
            let k = if rp_spread > m.max_thrust { m.max_thrust / rp_spread } else { 1.0 };
            prop_assert!((out[1] - k * tr).abs() <= 1e-12 && (out[2] - k * tp).abs() <= 1e-12);
            // Yaw keeps its sign and never grows.
            prop_assert!(out[3] * ty >= 0.0 && out[3].abs() <= ty.abs() + 1e-15);
        }
    }

    #[test]
    fn a_rotor_that_would_pull_raises_the_collective_and_keeps_yaw() {
        let m = mixer();
        // Low collective with a roll/pitch demand: rotor 1 would need negative thrust.
        let w = Vector4::new(1.0, 0.1, 0.1, 0.02);
        assert!(m.thrusts(&w).min() < 0.0);
        let out = m.prioritize_attitude(&w);
        assert_eq!((out[1], out[2]), (0.1, 0.1), "roll/pitch kept");
        assert!(out[0] > 1.0, "collective raised: {}", out[0]);
        let t = m.thrusts(&out);
        assert!(t.min().abs() < 1e-12, "one rotor at zero: {t:?}");
        assert_eq!(out[3], 0.02, "yaw kept: the spread fits");
    }
}
