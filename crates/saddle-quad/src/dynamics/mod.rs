//! The quadrotor plant of paper Section II, eqs (1)-(8):
//!
//! ```text
//!   ξ'          = v                                                        (1)
//!   [ψ' θ' φ']  = E(θ, φ) Ω                     (ZYX Euler rates, from (3))
//!   v'          = ḡ e3 - (T/m) R e3 + N1(v) + δ1                           (6)
//!   𝕀 Ω'        = -Ω × 𝕀Ω + τ + G_a + N2(Ω) + δ2                            (7)
//!   ω_i'        = (ω_i,cmd - ω_i) / τ_m          (motor lag, optional)
//! ```
//!
//! NED inertial frame (z down), gravity along `+e3`, thrust along body `-e3`. The input path:
//! commanded wrench `u = [T, τ_φ, τ_θ, τ_ψ]` -> inverse mixer (eq. 8) -> clamp to
//! `[0, T_max]` -> (optional motor lag on rotor speed, `T_i = k_f ω_i²`) -> mixer -> actual
//! wrench. Without the lag the thrusts follow the command instantly and the rotor-speed
//! entries of the state stay constant (derivative 0).
//!
//! Terms (each switchable in [`PlantConfig`]):
//! - drag `N1(v) = -(D1 v + D1q |v|∘v)/m`, `N2(Ω) = -(D2 Ω + D2q |Ω|∘Ω)`;
//! - gyroscopic torque `G_a = -J_r Ω × e3 (ω1 - ω2 + ω3 - ω4)`: rotors 1 and 3 spin about
//!   `+e3` (the `-C_M` entries of eq. 8 are their reaction torques), so the rotors' angular
//!   momentum is `J_r (ω1 - ω2 + ω3 - ω4) e3` and Euler's equation with it adds `-Ω × h`
//!   (the paper leaves `G_a` open; the reaction `-h'` of accelerating rotors is the separate
//!   `spin_up_torque` switch below);
//! - bounded disturbances `δ1` (acceleration) and `δ2` (torque), optionally clipped to
//!   `‖δ_i‖ <= δ_M`;
//! - RotorPy's rotor and airframe aerodynamics ([`aero`], off by default): rotor drag
//!   `H_i = -ω_i diag(k_d, k_d, k_z) v_i` at each hub, translational lift
//!   `k_h (v_ix² + v_iy²)` on each rotor's thrust, and the body-frame parasitic drag
//!   `-‖v_b‖ C_D v_b` (an alternative to the inertial `D1q |v|∘v`), entering eq. (6) as
//!   `R F_b / m` and eq. (7) as `τ_b`;
//! - the rotors' spin-up reaction torque `-J_r σ' e3` (off by default), the `-h'` part of
//!   Euler's equation for body plus rotors (`h = J_r σ e3`), which with `G_a = -Ω × h` keeps
//!   the total angular momentum `R (𝕀Ω + h)` constant when no external torque acts. It needs
//!   the motor lag: without it the rotor speeds jump with the command, `σ'` is an impulse the
//!   step cannot represent, and [`PlantConfig::validate`] refuses the combination rather than
//!   drop the torque silently.
//!
//! The 12-state rigid-body model ([`Plant::rigid_model`]), its Jacobians and so the hover
//! linearization and the tracking-error system omit the RotorPy-form terms and the spin-up
//! torque: the spin-up torque needs the rotor speeds as states; lift and parasitic drag are
//! quadratic in the airspeed, so their Jacobian vanishes at the hover point; and the rotor
//! drag's hover Jacobian, `-4 ω_h diag(k_d, k_d, k_z)` on the velocity, is what the linear
//! `D1` of the presets already is (rotor drag folded in at the hover rotor speed).
//!
//! ```
//! use saddle_core::integrate::Rk4;
//! use saddle_core::math::Vector3;
//! use saddle_quad::dynamics::{state, Disturbance, Plant};
//!
//! let plant = Plant::bebop2();
//! let mut s = plant.hover_state(&Vector3::new(0.0, 0.0, -24.0), 0.0);
//! let mut rk4 = Rk4::new(&s);
//! // 10 % more thrust than hover for 0.1 s: the vehicle climbs (z decreases in NED).
//! let u = plant.hover_input() * 1.1;
//! for k in 0..100 {
//!     let info = plant
//!         .step_rk4(&mut rk4, k as f64 * 1e-3, &mut s, &u, &Disturbance::none(), 1e-3)
//!         .unwrap();
//!     assert!(!info.actuation.clamp.any());
//! }
//! assert!(state::position(&s)[2] < -24.0);
//! ```

pub mod aero;
mod affine;
mod jacobian;
pub mod state;

use saddle_core::check::{self, FieldError};
use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};

use crate::kinematics::EulerTrig;
use crate::mixer::{Mixer, RotorClamp, SPIN};
use crate::motor::Motors;
use crate::vehicle::{Vehicle, VehicleError};

pub use jacobian::RigidJacobians;
pub use state::{PlantState, RigidState};

/// Which terms of eqs (6)-(7) and of the actuator path are on.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct PlantConfig {
    /// Linear drag `D1 v`, `D2 Ω`.
    pub linear_drag: bool,
    /// Quadratic drag `D1q |v|∘v`, `D2q |Ω|∘Ω`.
    pub quadratic_drag: bool,
    /// Gyroscopic torque `G_a` of the spinning rotors.
    pub gyroscopic: bool,
    /// First-order motor lag on rotor speed, `ω̇_i = (ω_c,i − ω_i) / τ_m` with the vehicle's
    /// [`Vehicle::motor_time_constant`] (on by default: every real rotor has it; off, thrust
    /// follows the command instantly).
    pub motor_lag: bool,
    /// Rotor drag ("H force") `H_i = -ω_i diag(k_d, k_d, k_z) v_i` at each hub, with the
    /// local airspeed `v_i = v_b + Ω × r_i` and each rotor's own speed (RotorPy's
    /// `Multirotor.compute_body_wrench`, `multirotor.py`); coefficients [`Vehicle::aero`].
    /// With it on, `D1` of the presets counts the same drag a second time: switch
    /// `linear_drag` off to fly RotorPy's model.
    pub rotor_drag: bool,
    /// Translational lift `k_h (v_ix² + v_iy²)` added to each rotor's thrust at its hub
    /// (RotorPy's `compute_body_wrench`).
    pub translational_lift: bool,
    /// Parasitic drag `-‖v_b‖ C_D v_b` in the body frame at the centre of mass (RotorPy's
    /// `compute_body_wrench`), an alternative to `quadratic_drag`'s inertial per-axis
    /// `D1q |v|∘v`: switch that off to fly RotorPy's model.
    pub body_drag: bool,
    /// Spin-up reaction torque `-J_r σ' e3`, `σ = ω1 - ω2 + ω3 - ω4`: the body's share of the
    /// rotors' angular momentum change. Requires `motor_lag` ([`PlantConfig::validate`]).
    pub spin_up_torque: bool,
    /// Per-rotor thrust limits `[0, T_max]`. Off gives an ideal actuator (commanded wrench =
    /// actual wrench) when the motor lag is also off; with the lag on the rotor speeds are
    /// always kept in `[0, ω_max]`.
    pub rotor_limits: bool,
    /// Norm bound `δ_M` applied to each of `δ1`, `δ2` (a larger one is scaled down to it);
    /// `None` leaves them as given.
    pub disturbance_bound: Option<f64>,
    /// Largest `|θ|` (rad) the step accepts before the Euler singularity at 90°.
    pub pitch_limit: f64,
}

impl Default for PlantConfig {
    /// Drag, gyroscopic torque and the motor lag on, rotor limits on, the RotorPy-form
    /// aerodynamics and the spin-up torque off, no disturbance bound, pitch limit 85°.
    fn default() -> Self {
        Self {
            linear_drag: true,
            quadratic_drag: true,
            gyroscopic: true,
            motor_lag: true,
            rotor_drag: false,
            translational_lift: false,
            body_drag: false,
            spin_up_torque: false,
            rotor_limits: true,
            disturbance_bound: None,
            pitch_limit: 85.0_f64.to_radians(),
        }
    }
}

impl PlantConfig {
    /// Rigid body only: no drag, no aerodynamics, no gyroscopic or spin-up torque, no lag, no
    /// rotor limits.
    pub fn ideal() -> Self {
        Self {
            linear_drag: false,
            quadratic_drag: false,
            gyroscopic: false,
            motor_lag: false,
            rotor_limits: false,
            ..Self::default()
        }
    }

    /// The RotorPy model (`Multirotor` with `aero = True`): rotor drag, translational lift,
    /// body-frame parasitic drag and the motor lag on; the per-axis drags `D1`, `D1q`, `D2`,
    /// `D2q` and the rotor inertia terms off (RotorPy has neither); rotor limits on.
    pub fn rotorpy() -> Self {
        Self {
            linear_drag: false,
            quadratic_drag: false,
            gyroscopic: false,
            motor_lag: true,
            rotor_drag: true,
            translational_lift: true,
            body_drag: true,
            spin_up_torque: false,
            ..Self::default()
        }
    }

    /// True when a term of the [`aero`] module or the spin-up torque is on (the plant then
    /// adds body-frame loads to the rigid-body derivative).
    #[inline]
    fn extra_loads(&self) -> bool {
        self.rotor_drag || self.translational_lift || self.body_drag || self.spin_up_torque
    }

    /// Checks the pitch limit (in `(0, 90°)`), the disturbance bound (finite, `>= 0`), and
    /// that the spin-up torque comes with the motor lag.
    pub fn validate(&self) -> Result<(), PlantError> {
        if self.spin_up_torque && !self.motor_lag {
            return Err(FieldError::invalid(
                "spin_up_torque",
                "needs motor_lag = true (without the lag the rotor speeds jump with the \
                 command and their rate is undefined)",
            )
            .into());
        }
        let half_pi = core::f64::consts::FRAC_PI_2;
        if !(self.pitch_limit > 0.0 && self.pitch_limit < half_pi) {
            return Err(FieldError::invalid(
                "pitch_limit",
                alloc::format!("must lie in (0, pi/2) rad, got {}", self.pitch_limit),
            )
            .into());
        }
        if let Some(b) = self.disturbance_bound {
            check::non_negative("disturbance_bound", b)?;
        }
        Ok(())
    }
}

/// Disturbances of eqs (6)-(7): `δ1` an inertial acceleration (m/s²), `δ2` a body torque (N m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Disturbance {
    /// `δ1`, added to `v'`.
    pub accel: Vector3<f64>,
    /// `δ2`, added to `𝕀 Ω'`.
    pub torque: Vector3<f64>,
}

impl Disturbance {
    /// No disturbance.
    pub fn none() -> Self {
        Self::default()
    }

    /// Each of `δ1`, `δ2` scaled down to norm `bound` if larger; returns the flags
    /// `(δ1 clipped, δ2 clipped)`.
    pub fn clipped(&self, bound: f64) -> (Self, bool, bool) {
        let clip = |v: &Vector3<f64>| {
            let n = v.norm();
            if n > bound {
                (v * (bound / n), true)
            } else {
                (*v, false)
            }
        };
        let (accel, ca) = clip(&self.accel);
        let (torque, ct) = clip(&self.torque);
        (Self { accel, torque }, ca, ct)
    }
}

/// The command path evaluated once per control period (zero-order hold): rotor thrusts asked
/// of the motors after the inverse mixer and the limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// Commanded rotor thrusts after clamping (N).
    pub thrust_cmd: Vector4<f64>,
    /// Rotor speeds that produce them (rad/s) (the motor-lag set points).
    pub speed_cmd: Vector4<f64>,
    /// `ω1 - ω2 + ω3 - ω4` of the commanded speeds (gyroscopic torque without lag).
    pub spin_sum: f64,
    /// Which thrust limits bound.
    pub clamp: RotorClamp,
}

/// What one step did, for logs and the controller's saturation bookkeeping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// The command path over the step.
    pub actuation: Actuation,
    /// Actual wrench `[T, τ_φ, τ_θ, τ_ψ]` at the end of the step (differs from the command
    /// when limits bind or the motors lag).
    pub wrench: Vector4<f64>,
    /// `δ1` was clipped to `δ_M`.
    pub accel_disturbance_clipped: bool,
    /// `δ2` was clipped to `δ_M`.
    pub torque_disturbance_clipped: bool,
}

/// Misuse of the plant, or a state it cannot integrate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// `|θ|` is past the configured limit: the Euler kinematics are about to become singular
    /// (`cos θ = 0`). The state is left unchanged.
    #[error("pitch |theta| = {theta} rad exceeds the limit {limit} rad (Euler kinematics are singular at pi/2)")]
    NearSingularity {
        /// The pitch angle that was refused (rad).
        theta: f64,
        /// The configured limit (rad).
        limit: f64,
    },
    /// A state, input or disturbance entry is NaN or infinite.
    #[error("non-finite {what}")]
    NonFinite {
        /// `"state"`, `"command"`, `"disturbance"` or `"state after step"`.
        what: &'static str,
    },
    /// The step size is not a positive finite number.
    #[error("step size h = {h} must be positive and finite")]
    InvalidStep {
        /// The step size given.
        h: f64,
    },
    /// The vehicle parameters are invalid.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
    /// A [`PlantConfig`] field is invalid (named by its field, `pitch_limit`, ...).
    #[error("plant config {0}")]
    Config(#[from] FieldError),
}

/// The quadrotor plant: a validated vehicle, the switches, and derived constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    vehicle: Vehicle,
    config: PlantConfig,
    mixer: Mixer,
    motors: Motors,
    inv_inertia: Vector3<f64>,
    hubs: [Vector3<f64>; 4],
}

impl Plant {
    /// Validates `vehicle` and `config` and precomputes the mixer and `𝕀⁻¹`.
    pub fn new(vehicle: Vehicle, config: PlantConfig) -> Result<Self, PlantError> {
        vehicle.validate()?;
        config.validate()?;
        let i = vehicle.inertia;
        Ok(Self {
            vehicle,
            config,
            mixer: Mixer::new(&vehicle),
            motors: Motors::new(&vehicle),
            inv_inertia: Vector3::new(1.0 / i[0], 1.0 / i[1], 1.0 / i[2]),
            hubs: aero::hub_positions(vehicle.moment_arm()),
        })
    }

    /// The Bebop 2 with the default switches.
    pub fn bebop2() -> Self {
        Self::new(Vehicle::bebop2(), PlantConfig::default())
            .expect("the Bebop 2 preset and the default config are valid")
    }

    /// The vehicle.
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The switches.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The mixer of eq. (8).
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// The motor model.
    pub fn motors(&self) -> &Motors {
        &self.motors
    }

    /// Hover input `[m ḡ, 0, 0, 0]`.
    pub fn hover_input(&self) -> Vector4<f64> {
        Vector4::new(self.vehicle.hover_thrust(), 0.0, 0.0, 0.0)
    }

    /// Hover at `position` with yaw `yaw`, level, at rest, rotors at hover speed (the speeds
    /// the motors are commanded at hover, so the lag is in equilibrium too).
    pub fn hover_state(&self, position: &Vector3<f64>, yaw: f64) -> PlantState {
        let rigid = state::rigid_state(
            position,
            &Vector3::new(yaw, 0.0, 0.0),
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        let act = self.actuation(&self.hover_input());
        state::plant_state(&rigid, &act.speed_cmd)
    }

    /// The command path for `u_cmd` (inverse mixer, limits, motor set points).
    pub fn actuation(&self, u_cmd: &Vector4<f64>) -> Actuation {
        let mut thrust_cmd = self.mixer.thrusts(u_cmd);
        let clamp = if self.config.rotor_limits || self.config.motor_lag {
            self.mixer.clamp(&mut thrust_cmd)
        } else {
            RotorClamp::default()
        };
        let speed_cmd = thrust_cmd.map(|t| self.rotor_speed_unbounded(t));
        Actuation {
            thrust_cmd,
            speed_cmd,
            spin_sum: spin_sum(&speed_cmd),
            clamp,
        }
    }

    /// `sqrt(max(T, 0) / k_f)`, without the `ω_max` clamp (the thrust is already limited when
    /// limits are on; the ideal actuator keeps the gyroscopic term smooth).
    #[inline]
    fn rotor_speed_unbounded(&self, thrust: f64) -> f64 {
        if thrust > 0.0 {
            libm::sqrt(thrust / self.vehicle.thrust_coeff)
        } else {
            0.0
        }
    }

    /// `δ` after the optional `δ_M` clip.
    fn applied_disturbance(&self, dist: &Disturbance) -> (Disturbance, bool, bool) {
        match self.config.disturbance_bound {
            Some(b) => dist.clipped(b),
            None => (*dist, false, false),
        }
    }

    /// Time derivative of the 16-state plant for command `u_cmd` and disturbance `dist`.
    ///
    /// Evaluates the command path every call; [`Plant::step_rk4`] evaluates it once per step.
    pub fn derivative(
        &self,
        s: &PlantState,
        u_cmd: &Vector4<f64>,
        dist: &Disturbance,
    ) -> PlantState {
        let act = self.actuation(u_cmd);
        let (d, _, _) = self.applied_disturbance(dist);
        self.derivative_actuated(s, &act, &d)
    }

    /// Actual wrench `[T, τ_φ, τ_θ, τ_ψ]` of the rotor thrusts `k_f ω_i²` (eq. 8) and
    /// `ω1 - ω2 + ω3 - ω4` at state `s` under `act`. The loads of the [`aero`] terms and the
    /// spin-up torque are not part of it.
    #[inline]
    pub fn actual_wrench(&self, s: &PlantState, act: &Actuation) -> (Vector4<f64>, f64) {
        if self.config.motor_lag {
            let w = state::rotor_speeds(s).map(|w| w.clamp(0.0, self.motors.max_speed));
            let kf = self.motors.thrust_coeff;
            let thrusts = w.map(|wi| kf * wi * wi);
            (self.mixer.wrench(&thrusts), spin_sum(&w))
        } else {
            (self.mixer.wrench(&act.thrust_cmd), act.spin_sum)
        }
    }

    /// Rotor speeds acting at state `s` under `act`: the lagged speeds clamped to
    /// `[0, ω_max]` with the motor lag, the commanded ones without.
    #[inline]
    pub fn actual_speeds(&self, s: &PlantState, act: &Actuation) -> Vector4<f64> {
        if self.config.motor_lag {
            state::rotor_speeds(s).map(|w| w.clamp(0.0, self.motors.max_speed))
        } else {
            act.speed_cmd
        }
    }

    /// The derivative given a precomputed command path and an already clipped disturbance.
    #[inline]
    fn derivative_actuated(
        &self,
        s: &PlantState,
        act: &Actuation,
        dist: &Disturbance,
    ) -> PlantState {
        let (wrench, spin) = self.actual_wrench(s, act);
        let rotor_rates = if self.config.motor_lag {
            self.motors
                .speed_rates(&state::rotor_speeds(s), &act.speed_cmd)
        } else {
            Vector4::zeros()
        };
        let r = state::rigid(s);
        let rigid = if self.config.extra_loads() {
            let trig = EulerTrig::new(&state::euler(&r));
            let loads = self.body_loads(&trig, &r, &self.actual_speeds(s, act), &rotor_rates);
            self.rigid_body_loaded(&trig, &r, &wrench, spin, dist, Some(&loads))
        } else {
            self.rigid_body(&r, &wrench, spin, dist)
        };
        state::plant_state(&rigid, &rotor_rates)
    }

    /// Body-frame force and torque `(F_b, τ_b)` of the [`aero`] terms that are on at rigid
    /// state `r` (Euler trig `trig`) and rotor speeds `speeds`, plus the spin-up torque
    /// `-J_r σ' e3` from the rotor accelerations `rotor_rates`.
    pub fn body_loads(
        &self,
        trig: &EulerTrig,
        r: &RigidState,
        speeds: &Vector4<f64>,
        rotor_rates: &Vector4<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let cfg = &self.config;
        let terms = aero::AeroTerms {
            rotor_drag: cfg.rotor_drag,
            translational_lift: cfg.translational_lift,
            body_drag: cfg.body_drag,
        };
        let om = state::body_rates(r);
        let vb = trig.rotation().transpose() * state::velocity(r);
        let (force, mut torque) =
            aero::body_loads(&self.vehicle.aero, terms, &self.hubs, &vb, &om, speeds);
        if cfg.spin_up_torque {
            torque[2] -= self.vehicle.rotor_inertia * spin_sum(rotor_rates);
        }
        (force, torque)
    }

    /// Rigid-body derivative `[X'; V']` for the actual wrench and `spin = ω1 - ω2 + ω3 - ω4`
    /// (eqs 1, 3, 6, 7).
    #[inline]
    pub fn rigid_body(
        &self,
        s: &RigidState,
        wrench: &Vector4<f64>,
        spin: f64,
        dist: &Disturbance,
    ) -> RigidState {
        self.rigid_body_with(&EulerTrig::new(&state::euler(s)), s, wrench, spin, dist)
    }

    /// [`Plant::rigid_body`] with the sines and cosines of `s`'s Euler angles given, so that
    /// a caller that also needs `R e3` at `s` (the input Jacobian, eq. 6) evaluates them once.
    #[inline]
    pub fn rigid_body_with(
        &self,
        trig: &EulerTrig,
        s: &RigidState,
        wrench: &Vector4<f64>,
        spin: f64,
        dist: &Disturbance,
    ) -> RigidState {
        self.rigid_body_loaded(trig, s, wrench, spin, dist, None)
    }

    /// [`Plant::rigid_body_with`] plus body-frame loads `(F_b, τ_b)` ([`Plant::body_loads`]):
    /// `R F_b / m` in eq. (6), `τ_b` in eq. (7).
    #[inline]
    fn rigid_body_loaded(
        &self,
        trig: &EulerTrig,
        s: &RigidState,
        wrench: &Vector4<f64>,
        spin: f64,
        dist: &Disturbance,
        loads: Option<&(Vector3<f64>, Vector3<f64>)>,
    ) -> RigidState {
        let veh = &self.vehicle;
        let cfg = &self.config;
        let v = state::velocity(s);
        let om = state::body_rates(s);

        // eq. (6)
        let mut vdot = trig.body_z() * (-wrench[0] / veh.mass);
        vdot[2] += veh.gravity;
        let inv_m = 1.0 / veh.mass;
        for i in 0..3 {
            let mut drag = 0.0;
            if cfg.linear_drag {
                drag += veh.drag.linear[i] * v[i];
            }
            if cfg.quadratic_drag {
                drag += veh.drag.quadratic[i] * v[i].abs() * v[i];
            }
            vdot[i] += dist.accel[i] - drag * inv_m;
        }
        if let Some((force, _)) = loads {
            vdot += trig.rotation() * force * inv_m;
        }

        // eq. (7)
        let i_om = Vector3::new(
            veh.inertia[0] * om[0],
            veh.inertia[1] * om[1],
            veh.inertia[2] * om[2],
        );
        let mut torque = Vector3::new(wrench[1], wrench[2], wrench[3]) - om.cross(&i_om);
        if cfg.gyroscopic {
            // -J_r σ Ω × e3 with Ω × e3 = (q, -p, 0).
            let js = veh.rotor_inertia * spin;
            torque[0] -= js * om[1];
            torque[1] += js * om[0];
        }
        for i in 0..3 {
            let mut drag = 0.0;
            if cfg.linear_drag {
                drag += veh.drag.angular_linear[i] * om[i];
            }
            if cfg.quadratic_drag {
                drag += veh.drag.angular_quadratic[i] * om[i].abs() * om[i];
            }
            torque[i] += dist.torque[i] - drag;
        }
        if let Some((_, tau)) = loads {
            torque += tau;
        }
        let omdot = torque.component_mul(&self.inv_inertia);

        let mut out = RigidState::zeros();
        out.fixed_rows_mut::<3>(state::POS).copy_from(&v);
        out.fixed_rows_mut::<3>(state::EULER)
            .copy_from(&trig.euler_rates(&om));
        out.fixed_rows_mut::<3>(state::VEL).copy_from(&vdot);
        out.fixed_rows_mut::<3>(state::OMEGA).copy_from(&omdot);
        out
    }

    /// The 12-state rigid-body model with the wrench as input (ideal actuators: no limits, no
    /// lag), `F(s, u) = [X'; V']`; the rotor speeds of the gyroscopic term follow from `u`
    /// through the inverse mixer, `ω_i = sqrt(max(T_i, 0)/k_f)`. This is the model of the
    /// hover linearization and of [`Plant::rigid_jacobians`].
    pub fn rigid_model(&self, s: &RigidState, u: &Vector4<f64>, dist: &Disturbance) -> RigidState {
        self.rigid_body(s, u, self.model_spin(u), dist)
    }

    /// `σ = ω1 - ω2 + ω3 - ω4` of the ideal actuators of [`Plant::rigid_model`] at wrench `u`
    /// (`ω_i = sqrt(max(T_i, 0)/k_f)`); 0 without the gyroscopic term. A function of `u`
    /// alone: for a held wrench it can be evaluated once.
    #[inline]
    pub fn model_spin(&self, u: &Vector4<f64>) -> f64 {
        if self.config.gyroscopic {
            let t = self.mixer.thrusts(u);
            spin_sum(&t.map(|ti| self.rotor_speed_unbounded(ti)))
        } else {
            0.0
        }
    }

    /// One RK4 step of the 16-state plant from `t` to `t + h`, command and disturbance held
    /// constant over the step (zero-order hold). Allocation-free.
    ///
    /// Refuses (state unchanged) a non-finite input, a bad `h`, a start or end state with
    /// `|θ|` beyond [`PlantConfig::pitch_limit`], or a non-finite result.
    pub fn step_rk4(
        &self,
        rk4: &mut Rk4<PlantState>,
        t: f64,
        s: &mut PlantState,
        u_cmd: &Vector4<f64>,
        dist: &Disturbance,
        h: f64,
    ) -> Result<StepInfo, PlantError> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(PlantError::InvalidStep { h });
        }
        if !s.iter().all(|x| x.is_finite()) {
            return Err(PlantError::NonFinite { what: "state" });
        }
        if !u_cmd.iter().all(|x| x.is_finite()) {
            return Err(PlantError::NonFinite { what: "command" });
        }
        if !(dist.accel.iter().all(|x| x.is_finite()) && dist.torque.iter().all(|x| x.is_finite()))
        {
            return Err(PlantError::NonFinite {
                what: "disturbance",
            });
        }
        self.check_pitch(s[state::THETA])?;
        let act = self.actuation(u_cmd);
        let (d, ca, ct) = self.applied_disturbance(dist);
        let mut next = *s;
        rk4.step(
            |_, y, dy| *dy = self.derivative_actuated(y, &act, &d),
            t,
            &mut next,
            h,
        );
        if !next.iter().all(|x| x.is_finite()) {
            return Err(PlantError::NonFinite {
                what: "state after step",
            });
        }
        self.check_pitch(next[state::THETA])?;
        *s = next;
        let (wrench, _) = self.actual_wrench(s, &act);
        Ok(StepInfo {
            actuation: act,
            wrench,
            accel_disturbance_clipped: ca,
            torque_disturbance_clipped: ct,
        })
    }

    #[inline]
    fn check_pitch(&self, theta: f64) -> Result<(), PlantError> {
        let limit = self.config.pitch_limit;
        if theta.abs() > limit {
            Err(PlantError::NearSingularity { theta, limit })
        } else {
            Ok(())
        }
    }
}

/// `ω1 - ω2 + ω3 - ω4`: signed sum of rotor speeds about body `+e3` (see [`SPIN`]).
#[inline]
pub fn spin_sum(speeds: &Vector4<f64>) -> f64 {
    (SPIN[0] * speeds[0] + SPIN[1] * speeds[1]) + (SPIN[2] * speeds[2] + SPIN[3] * speeds[3])
}
