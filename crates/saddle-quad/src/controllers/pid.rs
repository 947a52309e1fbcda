//! Cascaded PID, the structure of most flight stacks (PX4, gym-pybullet-drones' DSLPID):
//!
//! ```text
//!   position PID  →  a_fb = -k_p ẽ_x - k_i ∫e_x - k_d e_v          (ẽ_x: bounded position error)
//!   thrust vector →  t = t_d - a_fb,  t_d = T_d R_d e3 / m = ḡ e3 - a_d + N1(v_d)   (eq. 6, 11)
//!                    t capped to the tilt limit with vertical priority; T = m t · R e3
//!   attitude      →  (θ_c, φ_c) from t and ψ_d (ZYX, as in the flatness map of eq. 11);
//!                    Euler-rate command η'_c = η'_d + k_att (η_c - η) + k_att,i ∫(η_c - η)
//!   body rates    →  Ω_c = E⁻¹(η) η'_c (eq. 3 inverted)
//!   rate PID      →  τ = 𝕀 (Ω_d' + k_ω (Ω_c - Ω) + k_ω,i ∫(Ω_c - Ω) - k_ω,d Ω̇_f) + Ω × 𝕀Ω - N2(Ω)
//! ```
//!
//! (`η = [ψ, θ, φ]`, `Ω̇_f` a first-order-filtered backward difference of the measured rates:
//! derivative on measurement, no kick from set-point steps.)
//!
//! Anti-windup on every integrator: a bound on its state and conditional integration (the
//! integrator is frozen while its loop's output is limited — the position loop while the tilt
//! or thrust cap binds — unless the error drives it back).

use super::shaping::{attitude_from_thrust, ErrorBounds, TiltLimit};
use crate::control::{wrap_angle, ControlInput, ControlOutput, Controller};
use crate::dynamics::state::{self, RigidState};
use crate::kinematics::EulerTrig;
use crate::vehicle::Vehicle;
use nalgebra::{Vector3, Vector4};
use saddle_core::check::{self, FieldError};

/// Gains and limits of the cascaded PID (per axis where vectors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// Position proportional gain `k_p` (1/s², x, y, z).
    pub k_p: Vector3<f64>,
    /// Position integral gain `k_i` (1/s³).
    pub k_i: Vector3<f64>,
    /// Position derivative gain `k_d` (1/s), on the velocity error.
    pub k_d: Vector3<f64>,
    /// Bound on each position integrator state `|∫e_x|` (m s).
    pub i_max: f64,
    /// Bounds on the position and velocity errors fed to the position PID.
    pub error_bounds: ErrorBounds,
    /// Attitude proportional gain `k_att` (1/s, ψ, θ, φ).
    pub k_att: Vector3<f64>,
    /// Attitude integral gain `k_att,i` (1/s²).
    pub k_att_i: Vector3<f64>,
    /// Bound on each attitude integrator state (rad s).
    pub att_i_max: f64,
    /// Rate proportional gain `k_ω` (1/s, p, q, r).
    pub k_rate: Vector3<f64>,
    /// Rate integral gain `k_ω,i` (1/s²).
    pub k_rate_i: Vector3<f64>,
    /// Rate derivative gain `k_ω,d` (dimensionless).
    pub k_rate_d: Vector3<f64>,
    /// Bound on each rate integrator state (rad).
    pub rate_i_max: f64,
    /// Time constant of the rate-derivative filter (s).
    pub derivative_filter: f64,
    /// Largest collective thrust (N).
    pub max_thrust: f64,
    /// Largest body-rate command (rad/s).
    pub max_rate: f64,
    /// Tilt limit on the thrust vector.
    pub tilt: TiltLimit,
}

impl PidGains {
    /// Gains for `vehicle`. Position loop per axis `s² + k_d s + k_p` at `ω = 1.5 rad/s`,
    /// `ζ = 0.9` (`k_p = 2.25`, `k_d = 2.7`) with a slow integrator `k_i = 0.3` (its zero at
    /// 0.11 rad/s, below the loop's bandwidth), `|∫e| <= 2 m s`, horizontal position error
    /// bounded to 3 m and velocity error to 5 m/s (the cruise speed of a long step is about
    /// `k_p/k_d · 3 m ≈ 2.5 m/s`); attitude P `k_att = 8 /s` (yaw 4 /s), integral 0.5 /s²;
    /// rate P `k_ω = 40 /s` (yaw 20 /s), integral 5 /s², derivative 0.02 with a 5 ms filter.
    /// Each loop is at least 5x faster than the one around it; `k_ω = 40 /s` is 0.08 rad per
    /// 2 ms control period. Thrust up to `2 m ḡ`, rates to 5 rad/s, thrust vector capped at 36°
    /// (10 % inside the 40° limit, a margin for the attitude loops' overshoot).
    pub fn for_vehicle(vehicle: &Vehicle) -> Self {
        let (w, z) = (1.5, 0.9);
        let kp = w * w;
        let kd = 2.0 * z * w;
        Self {
            k_p: Vector3::repeat(kp),
            k_i: Vector3::repeat(0.3),
            k_d: Vector3::repeat(kd),
            i_max: 2.0,
            error_bounds: ErrorBounds {
                horizontal_position: Some(3.0),
                horizontal_velocity: Some(5.0),
                vertical_position: Some(3.0),
                vertical_velocity: Some(5.0),
            },
            k_att: Vector3::new(4.0, 8.0, 8.0),
            k_att_i: Vector3::repeat(0.5),
            att_i_max: 0.2,
            k_rate: Vector3::new(40.0, 40.0, 20.0),
            k_rate_i: Vector3::repeat(5.0),
            k_rate_d: Vector3::repeat(0.02),
            rate_i_max: 0.5,
            derivative_filter: 0.005,
            max_thrust: 2.0 * vehicle.hover_thrust(),
            max_rate: 5.0,
            tilt: TiltLimit::new(0.9 * crate::flatness::DEFAULT_MAX_TILT)
                .expect("36° is a valid limit"),
        }
    }

    /// Checks gains are finite and non-negative, and limits finite and positive.
    pub fn validate(&self) -> Result<(), FieldError> {
        let vecs = [
            ("k_p", self.k_p),
            ("k_i", self.k_i),
            ("k_d", self.k_d),
            ("k_att", self.k_att),
            ("k_att_i", self.k_att_i),
            ("k_rate", self.k_rate),
            ("k_rate_i", self.k_rate_i),
            ("k_rate_d", self.k_rate_d),
        ];
        for (field, v) in vecs {
            for (i, x) in v.iter().enumerate() {
                // The path is built only when the gain fails.
                check::non_negative("", *x)
                    .map_err(|e| e.renamed(alloc::format!("{field}[{i}]")))?;
            }
        }
        let limits = [
            ("i_max", self.i_max),
            ("att_i_max", self.att_i_max),
            ("rate_i_max", self.rate_i_max),
            ("derivative_filter", self.derivative_filter),
            ("max_thrust", self.max_thrust),
            ("max_rate", self.max_rate),
        ];
        for (field, v) in limits {
            check::positive(field, v)?;
        }
        self.error_bounds.validate()
    }
}

/// Integrator step with anti-windup: integrates `e dt` unless `frozen` and the step would
/// grow `|x|`; then clamps to `[-max, max]`.
#[inline]
fn integrate(x: &mut f64, e: f64, dt: f64, frozen: bool, max: f64) {
    let next = *x + e * dt;
    if !(frozen && next.abs() > x.abs()) {
        *x = next;
    }
    *x = x.clamp(-max, max);
}

/// Loop states and limit flags of the cascade.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PidState {
    /// `∫e_x` (x, y, z).
    pub pos_integral: Vector3<f64>,
    /// `∫(η_c - η)` (ψ, θ, φ).
    pub att_integral: Vector3<f64>,
    /// `∫(Ω_c - Ω)`.
    pub rate_integral: Vector3<f64>,
    /// Filtered rate derivative `Ω̇_f`.
    pub rate_derivative: Vector3<f64>,
    /// Measured rates of the previous call (`None` before the first).
    pub last_rates: Option<Vector3<f64>>,
    /// The tilt cap bound in the last call.
    pub tilt_limited: bool,
    /// The thrust clamp bound in the last call.
    pub thrust_limited: bool,
}

/// The cascaded PID controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidController {
    gains: PidGains,
    mass: f64,
    inertia: Vector3<f64>,
    angular_drag: Vector3<f64>,
    angular_drag_quadratic: Vector3<f64>,
    st: PidState,
}

impl PidController {
    /// The controller for `vehicle` (mass, inertia, rotational drag) with `gains`.
    pub fn new(vehicle: &Vehicle, gains: PidGains) -> Result<Self, FieldError> {
        gains.validate()?;
        Ok(Self {
            gains,
            mass: vehicle.mass,
            inertia: Vector3::from(vehicle.inertia),
            angular_drag: Vector3::from(vehicle.drag.angular_linear),
            angular_drag_quadratic: Vector3::from(vehicle.drag.angular_quadratic),
            st: PidState::default(),
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PidGains {
        &self.gains
    }

    /// Loop states of the last call.
    pub fn state(&self) -> &PidState {
        &self.st
    }
}

impl Controller for PidController {
    fn name(&self) -> &str {
        "pid"
    }

    fn reset(&mut self) {
        self.st = PidState::default();
    }

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let g = self.gains;
        let dt = input.dt;
        let s = input.measured;
        let d = input.desired;
        let mut e: RigidState = input.error();
        g.error_bounds.apply(&mut e);
        let ex = state::position(&e);
        let ev = state::velocity(&e);

        // Position PID → specific thrust vector.
        let a_fb = -(ex.component_mul(&g.k_p)
            + self.st.pos_integral.component_mul(&g.k_i)
            + ev.component_mul(&g.k_d));
        let t_d = d.rotation.column(2) * (d.u[0] / self.mass);
        let want = t_d - a_fb;
        let (t_cmd, tilt_limited) = g.tilt.limit_thrust_vector(&want);
        let trig = EulerTrig::new(&state::euler(s));
        let f_raw = self.mass * t_cmd.dot(&trig.body_z());
        let thrust = f_raw.clamp(0.0, g.max_thrust);
        let thrust_limited = thrust != f_raw;
        let pos_frozen = tilt_limited || thrust_limited;
        for i in 0..3 {
            integrate(&mut self.st.pos_integral[i], ex[i], dt, pos_frozen, g.i_max);
        }

        // Attitude P(I) on Euler angles → Euler-rate command → body-rate command.
        let psi_c = d.x[state::PSI];
        let (theta_c, phi_c) = if t_cmd.z > 0.0 {
            attitude_from_thrust(&t_cmd, psi_c)
        } else {
            (0.0, 0.0)
        };
        let eta = state::euler(s);
        let e_eta = Vector3::new(wrap_angle(psi_c - eta[0]), theta_c - eta[1], phi_c - eta[2]);
        let eta_d_rate = d.xdot.fixed_rows::<3>(state::EULER).into_owned();
        let eta_rate_c = eta_d_rate
            + e_eta.component_mul(&g.k_att)
            + self.st.att_integral.component_mul(&g.k_att_i);
        // Ω = E⁻¹ η': p = φ' - sθ ψ', q = cφ θ' + sφ cθ ψ', r = -sφ θ' + cφ cθ ψ'.
        let (psi1, th1, ph1) = (eta_rate_c[0], eta_rate_c[1], eta_rate_c[2]);
        let om_raw = Vector3::new(
            ph1 - trig.sth * psi1,
            trig.cphi * th1 + trig.sphi * trig.cth * psi1,
            -trig.sphi * th1 + trig.cphi * trig.cth * psi1,
        );
        let om_c = om_raw.map(|w| w.clamp(-g.max_rate, g.max_rate));
        let rate_frozen = om_c != om_raw;
        for i in 0..3 {
            integrate(
                &mut self.st.att_integral[i],
                e_eta[i],
                dt,
                rate_frozen,
                g.att_i_max,
            );
        }

        // Rate PID → torques.
        let om = state::body_rates(s);
        if let Some(prev) = self.st.last_rates {
            let raw = (om - prev) / dt;
            let a = dt / (g.derivative_filter + dt);
            self.st.rate_derivative += (raw - self.st.rate_derivative) * a;
        }
        self.st.last_rates = Some(om);
        let e_om = om_c - om;
        let ang_acc = d.body_angular_acceleration()
            + e_om.component_mul(&g.k_rate)
            + self.st.rate_integral.component_mul(&g.k_rate_i)
            - self.st.rate_derivative.component_mul(&g.k_rate_d);
        let j = &self.inertia;
        let drag = Vector3::from_fn(|i, _| {
            -(self.angular_drag[i] * om[i] + self.angular_drag_quadratic[i] * om[i].abs() * om[i])
        });
        let tau = ang_acc.component_mul(j) + om.cross(&om.component_mul(j)) - drag;
        for i in 0..3 {
            integrate(
                &mut self.st.rate_integral[i],
                e_om[i],
                dt,
                false,
                g.rate_i_max,
            );
        }
        self.st.tilt_limited = tilt_limited;
        self.st.thrust_limited = thrust_limited;

        let u = Vector4::new(thrust, tau[0], tau[1], tau[2]);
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

    #[test]
    fn integrator_freezes_only_when_growing_and_clamps() {
        let mut x = 0.5;
        integrate(&mut x, 1.0, 0.1, true, 1.0);
        assert_eq!(x, 0.5); // frozen: growing step refused
        integrate(&mut x, -1.0, 0.1, true, 1.0);
        assert!((x - 0.4).abs() < 1e-15); // frozen but shrinking: allowed
        integrate(&mut x, 100.0, 0.1, false, 1.0);
        assert_eq!(x, 1.0); // clamped
    }

    #[test]
    fn bebop_gains_are_valid_and_bad_ones_rejected() {
        let v = Vehicle::bebop2();
        let g = PidGains::for_vehicle(&v);
        assert!(g.validate().is_ok());
        assert!((g.k_p[0] - 2.25).abs() < 1e-12 && (g.k_d[0] - 2.7).abs() < 1e-12);
        let mut bad = g;
        bad.k_rate[1] = f64::INFINITY;
        assert!(PidController::new(&v, bad).is_err());
        let mut bad = g;
        bad.max_rate = 0.0;
        assert!(PidController::new(&v, bad).is_err());
    }
}
