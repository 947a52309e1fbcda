//! The geometric tracking controller on SE(3) of Lee, Leok and McClamroch (2010), "Geometric
//! tracking control of a quadrotor UAV on SE(3)", CDC 2010, in our conventions.
//!
//! Their model is ours: inertial `e3` points down, thrust acts along `-R e3`, `R` maps body to
//! inertial (eq. 5), `m v' = m ḡ e3 - f R e3` (eq. 6 without drag). Their laws (eqs 15-16 of
//! Lee et al.), with `e_x = ξ - ξ_d`, `e_v = v - v_d`:
//!
//! ```text
//!   A    = -k_x e_x - k_v e_v - m t_d            (t_d = ḡ e3 - a_d + N1(v_d) = T_d R_d e3 / m)
//!   b3_d = -A / |A|,   f = -A · R e3
//!   R_d  = [b1_d, b2_d, b3_d] with b1_d × b2_d = b3_d and heading ψ_d (Lee et al.: b2_d ∥ b3_d × b1_c,
//!          b1_c = [cos ψ_d, sin ψ_d, 0]; ours: ZYX heading, see attitude_from_thrust_direction)
//!   e_R  = ½ (R_dᵀ R - Rᵀ R_d)^∨,   e_Ω = Ω - Rᵀ R_d Ω_d
//!   M    = -k_R e_R - k_Ω e_Ω + Ω × 𝕀Ω - 𝕀 (Ω̂ Rᵀ R_d Ω_d - Rᵀ R_d Ω_d') - N2(Ω)
//! ```
//!
//! Lee et al. write `m ḡ e3 - m ẍ_d` where we use the feed-forward thrust vector `T_d R_d e3` of
//! eq. (11), which is the same plus the drag `N1(v_d)` our plant has; likewise `-N2(Ω)` cancels
//! the rotational drag of eq. (7). `Ω_d, Ω_d'` are the flat reference's (eq. 11); Lee et al.
//! differentiate the commanded `R_d` instead, which differs only while the feedback moves `b3_d`
//! (a transient effect; the reference attitude rates of the paper's circle are ~0.01 rad/s).
//!
//! Additions for the tilt limit (DESIGN.md §3, not in Lee et al.): the vertical component of
//! `-A/m` is floored at `f_min/m`, then `-A/m` is capped (36° by default, a margin under the 40°
//! limit) from `e3` with vertical priority ([`TiltLimit::limit_thrust_vector`]) before `b3_d`
//! and `f` are taken from it, and `f` is clamped to `[f_min, f_max]` (`f_max = 2 m ḡ`, the bound
//! the linear baselines use).
//!
//! Why the floor: rotors cannot pull, so at collective `f` the differential thrust gives at
//! most `l f` of roll plus pitch torque (eq. 8). Without a floor a braking position loop drives
//! `f` to 0 while `b3_d` sits on the cap: the attitude loop loses its torques exactly when the
//! vehicle is most tilted, and at `t_z <= 0` `b3_d = -A/|A|` was replaced by a level attitude, a
//! 36° jump of `R_d`. Under the baselines study's bounded GARE adversary (`saddle paper`,
//! `cmp_se3`; `tests/se3_worst_case.rs` in saddle-lab) this took the vehicle to 47.7°: from the
//! paper's start the climb is braked at 1.6-2.1 s, `f` fell from 9.8 N to 0, `b3_d` swung from
//! 6° to the 36° cap, the adversary held ~0.13-0.19 N m against the attitude loop (an error of
//! `τ/k_R` ≈ 0.1 rad), and with 1-2 N of collective the rotor floor clipped the restoring
//! torques to a third of what was commanded. The floor is sized so that the loop can always
//! produce its restoring torque at the edge of the margin on both tilt axes at once:
//! `f_min = 2 k_R (40° - 36°) / l` ([`Se3Gains::for_vehicle`]).
//!
//! Attitude-priority allocation ([`Se3Gains::attitude_priority`], on by default): with the
//! floor alone the peak is 38.6°, because at 1.9-2.1 s the commanded wrench asks rotor 3
//! for negative thrust and the plant's per-rotor clamp distorts the roll/pitch torques. The
//! output therefore passes through [`Mixer::prioritize_attitude`], which raises the collective
//! (and gives up yaw only when the thrust spread cannot hold it) so that the rotors produce
//! the roll/pitch torques exactly: 31.0° under the same adversary, 30.3° without (where it
//! never acts). The cost is a larger altitude overshoot from the paper's start under the
//! adversary (6.2 m to 9.9 m), since the raised collective brakes the climb less.

use super::shaping::{attitude_from_thrust, TiltLimit};
use crate::control::{ControlInput, ControlOutput, Controller};
use crate::dynamics::state;
use crate::kinematics::{rotation, skew};
use crate::mixer::Mixer;
use crate::vehicle::Vehicle;
use nalgebra::{Matrix3, Vector3, Vector4};
use saddle_core::check::{self, FieldError};

/// Gains and limits of the SE(3) controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3Gains {
    /// Position gain `k_x` (N/m).
    pub k_x: f64,
    /// Velocity gain `k_v` (N s/m).
    pub k_v: f64,
    /// Attitude gain `k_R` (N m).
    pub k_r: f64,
    /// Angular-rate gain `k_Ω` (N m s).
    pub k_omega: f64,
    /// Largest collective thrust (N).
    pub max_thrust: f64,
    /// Smallest collective thrust (N), in `[0, max_thrust)`: floors both the vertical specific
    /// thrust the position loop asks for and `f`, keeping rotor differential authority for the
    /// torques (module docs).
    pub min_thrust: f64,
    /// Tilt limit on `b3_d`.
    pub tilt: TiltLimit,
    /// Allocate the output wrench with attitude priority ([`Mixer::prioritize_attitude`]):
    /// when the rotors cannot produce it, yaw torque and collective give way before the
    /// roll/pitch torques (module docs).
    pub attitude_priority: bool,
}

impl Se3Gains {
    /// Gains for `vehicle` from closed-loop frequencies: translational `ω_x = 2 rad/s`,
    /// `ζ_x = 0.8` (`k_x = m ω_x²`, `k_v = 2 ζ_x ω_x m`), rotational `ω_R = 20 rad/s`,
    /// `ζ_R = 1` on the roll/pitch inertia (`k_R = 𝕀_xx ω_R²`, `k_Ω = 2 ζ_R ω_R 𝕀_xx`);
    /// `f_max = 2 m ḡ`; `b3_d` capped at 36°, 10 % inside the 40° limit, a margin for the
    /// attitude loop's overshoot of a moving `b3_d` and its error under disturbance torques;
    /// `f_min = 2 k_R (40° - 36°) / l` (moment arm `l`, eq. 8), the collective at which the
    /// rotors still give the restoring torque `k_R · 4°` on roll and pitch at once (module docs).
    /// Attitude-priority allocation on. Measured on the paper's start: 30.3° without adversary
    /// (37.0° without the floor), 31.0° under the baselines study's bounded GARE adversary
    /// (38.6° without the allocation, 47.7° without the floor either).
    /// Bebop 2: `k_x = 2.0`, `k_v = 1.6`, `k_R = 1.556`,
    /// `k_Ω = 0.1556`, `f_min = 2.381 N` (0.485 m ḡ). The attitude loop is 10x faster than the position loop (the time-scale
    /// separation Lee et al.'s proof relies on) and its 20 rad/s is 0.04 rad per 2 ms control
    /// period, well inside the sampled-data margin. (Lee et al. used `k_x = 16`, `k_v = 5.6`,
    /// `k_R = 8.81`, `k_Ω = 2.54` for a 4.34 kg vehicle with `𝕀_xx = 0.082`: `ω_x ≈ 1.9`,
    /// `ω_R ≈ 10`.)
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        let m = vehicle.mass;
        let jxx = vehicle.inertia[0];
        let (wx, zx, wr, zr) = (2.0, 0.8, 20.0, 1.0);
        let k_r = jxx * wr * wr;
        let limit = crate::flatness::DEFAULT_MAX_TILT;
        let cap = 0.9 * limit;
        Self {
            k_x: m * wx * wx,
            k_v: 2.0 * zx * wx * m,
            k_r,
            k_omega: 2.0 * zr * wr * jxx,
            max_thrust: 2.0 * vehicle.hover_thrust(),
            min_thrust: 2.0 * k_r * (limit - cap) / vehicle.moment_arm(),
            tilt: TiltLimit::new(cap).expect("36° is a valid limit"),
            attitude_priority: true,
        }
    }

    /// Checks every gain and the thrust bound are finite and positive.
    pub fn validate(&self) -> Result<(), FieldError> {
        let fields = [
            ("k_x", self.k_x),
            ("k_v", self.k_v),
            ("k_r", self.k_r),
            ("k_omega", self.k_omega),
            ("max_thrust", self.max_thrust),
        ];
        for (field, v) in fields {
            check::positive(field, v)?;
        }
        if !(self.min_thrust >= 0.0 && self.min_thrust < self.max_thrust) {
            return Err(FieldError::invalid(
                "min_thrust",
                alloc::format!(
                    "must lie in [0, max_thrust) = [0, {}), got {}",
                    self.max_thrust,
                    self.min_thrust
                ),
            ));
        }
        Ok(())
    }
}

/// `vee` of a skew-symmetric matrix: `sk(a)^∨ = a`.
#[inline]
fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// The commanded attitude for body z axis along `t` (NED, `t_z > 0`) and ZYX heading `psi`:
/// `R_d = R(ψ, θ, φ)` (eq. 5) with `(θ, φ)` from [`attitude_from_thrust`], so `R_d e3 = t/|t|`.
///
/// Lee et al. instead take `b2_d ∥ b3_d × b1_c` with `b1_c = [cos ψ, sin ψ, 0]`; that frame's
/// ZYX yaw differs from `ψ` by a term of order `θ φ`, so on a tilted reference it would fight the
/// reference heading. With the ZYX construction the controller returns exactly `u_d` on the
/// reference (tested).
#[inline]
pub fn attitude_from_thrust_direction(t: &Vector3<f64>, psi: f64) -> Matrix3<f64> {
    let (theta, phi) = attitude_from_thrust(t, psi);
    rotation(&Vector3::new(psi, theta, phi))
}

/// Diagnostics of the last control period.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Se3Diagnostics {
    /// The tilt cap bound `b3_d`.
    pub tilt_limited: bool,
    /// The thrust was clamped to `[f_min, f_max]`.
    pub thrust_limited: bool,
    /// Attitude error `e_R`.
    pub e_r: Vector3<f64>,
    /// Tilt of the commanded attitude `R_d` (rad).
    pub commanded_tilt: f64,
    /// Collective thrust before the clamp to `[f_min, f_max]` (N).
    pub thrust_raw: f64,
}

/// The SE(3) geometric tracking controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3Controller {
    gains: Se3Gains,
    mass: f64,
    inertia: Vector3<f64>,
    angular_drag: Vector3<f64>,
    angular_drag_quadratic: Vector3<f64>,
    mixer: Mixer,
    last: Se3Diagnostics,
}

impl Se3Controller {
    /// The controller for `vehicle` (mass, inertia, rotational drag) with `gains`.
    pub fn new(vehicle: &Vehicle, gains: Se3Gains) -> Result<Self, FieldError> {
        gains.validate()?;
        Ok(Self {
            gains,
            mass: vehicle.mass,
            inertia: Vector3::from(vehicle.inertia),
            angular_drag: Vector3::from(vehicle.drag.angular_linear),
            angular_drag_quadratic: Vector3::from(vehicle.drag.angular_quadratic),
            mixer: Mixer::new(vehicle),
            last: Se3Diagnostics::default(),
        })
    }

    /// The gains.
    pub fn gains(&self) -> &Se3Gains {
        &self.gains
    }

    /// Diagnostics of the last call.
    pub fn diagnostics(&self) -> &Se3Diagnostics {
        &self.last
    }
}

impl Controller for Se3Controller {
    fn name(&self) -> &str {
        "se3"
    }

    fn reset(&mut self) {
        self.last = Se3Diagnostics::default();
    }

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let g = &self.gains;
        let s = input.measured;
        let d = input.desired;
        let ex = state::position(s) - state::position(&d.x);
        let ev = state::velocity(s) - state::velocity(&d.x);
        // m t_d = T_d R_d e3 (eq. 11); -A / m is the specific thrust the position loop asks for.
        let m_t_d = d.rotation.column(2) * d.u[0];
        let mut want = (ex * g.k_x + ev * g.k_v + m_t_d) / self.mass;
        // The thrust floor (module docs): with `t_z >= f_min / m > 0` the capped direction is
        // continuous and the collective keeps differential authority.
        want.z = want.z.max(g.min_thrust / self.mass);
        let (t_cmd, tilt_limited) = g.tilt.limit_thrust_vector(&want);
        let r = rotation(&state::euler(s));
        let b3 = r.column(2).into_owned();
        let f_raw = self.mass * t_cmd.dot(&b3);
        let f = f_raw.clamp(g.min_thrust, g.max_thrust);
        let thrust_limited = f != f_raw;

        let psi_d = d.x[state::PSI];
        // No thrust asked for (t_z <= 0, only possible with `f_min = 0`): keep the vehicle level
        // at the reference heading.
        let r_d = if t_cmd.z > 0.0 {
            attitude_from_thrust_direction(&t_cmd, psi_d)
        } else {
            rotation(&Vector3::new(psi_d, 0.0, 0.0))
        };
        let e_r = vee(&(r_d.transpose() * r - r.transpose() * r_d)) * 0.5;
        let om = state::body_rates(s);
        let rt_rd = r.transpose() * r_d;
        let om_d = rt_rd * d.body_rates();
        let om_d_dot = rt_rd * d.body_angular_acceleration();
        let e_om = om - om_d;
        let j = &self.inertia;
        let j_om = om.component_mul(j);
        let drag = Vector3::from_fn(|i, _| {
            -(self.angular_drag[i] * om[i] + self.angular_drag_quadratic[i] * om[i].abs() * om[i])
        });
        let m = -e_r * g.k_r - e_om * g.k_omega + om.cross(&j_om)
            - (skew(&om) * om_d - om_d_dot).component_mul(j)
            - drag;
        self.last = Se3Diagnostics {
            tilt_limited,
            thrust_limited,
            e_r,
            commanded_tilt: libm::acos(r_d[(2, 2)].clamp(-1.0, 1.0)),
            thrust_raw: f_raw,
        };
        let mut u = Vector4::new(f, m[0], m[1], m[2]);
        if g.attitude_priority {
            u = self.mixer.prioritize_attitude(&u);
        }
        ControlOutput {
            u,
            u_o: u - d.u,
            adversary: None,
            value: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Bebop 2 gains quoted in [`Se3Gains::for_vehicle`]'s docs.
    #[test]
    fn bebop_gains_match_their_docs() {
        let g = Se3Gains::for_vehicle(&Vehicle::bebop2());
        for (got, quoted) in [
            (g.k_x, 2.0),
            (g.k_v, 1.6),
            (g.k_r, 1.556),
            (g.k_omega, 0.1556),
        ] {
            assert!((got - quoted).abs() < 5e-4, "{got} vs {quoted}");
        }
        assert!((g.max_thrust - 9.81).abs() < 1e-12);
        // 2 · 1.556 · (4° = 0.069813 rad) / (0.12905 / √2 m) = 2.3809 N, quoted to 1 mN.
        assert!((g.min_thrust - 2.381).abs() < 5e-4, "{}", g.min_thrust);
        let mut bad = g;
        bad.k_r = -1.0;
        assert!(Se3Controller::new(&Vehicle::bebop2(), bad).is_err());
        let mut bad = g;
        bad.min_thrust = g.max_thrust;
        assert!(Se3Controller::new(&Vehicle::bebop2(), bad).is_err());
    }

    #[test]
    fn vee_inverts_skew() {
        let a = Vector3::new(0.3, -1.2, 2.5);
        assert_eq!(vee(&skew(&a)), a);
    }
}
