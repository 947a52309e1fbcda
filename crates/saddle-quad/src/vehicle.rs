//! Vehicle parameters of the quadrotor of paper Section II, eqs (6)-(8), with published presets.
//!
//! All quantities are SI. The moment arm `l` of the mixer (eq. 8) is derived from the physical
//! arm length (centre of mass to rotor hub) of an X frame: every rotor sits at `(±L/√2, ±L/√2)`,
//! so its moment arm about each body axis is `l = L/√2` (the convention of RotorPy, whose rotor
//! positions are `d·[±0.7071, ±0.7071, 0]`).
//!
//! Parameters not in `DESIGN.md` section 6 (rotor inertia, drag coefficients) are documented
//! *assumptions* at each preset; change them in a vehicle TOML file when better data exist.

use saddle_core::check::FieldError;

/// Drag coefficients of `N1(v) = -(D1 v + D1q |v|∘v)/m` (eq. 6) and
/// `N2(Ω) = -(D2 Ω + D2q |Ω|∘Ω)` (eq. 7); diagonal matrices stored as their diagonals.
///
/// Translational drag acts on the inertial velocity (the paper's `N1(v)` depends on `v` only).
/// In a vehicle file an omitted coefficient group is zero.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct Drag {
    /// `D1`, linear translational drag (N/(m/s)).
    pub linear: [f64; 3],
    /// `D1q`, quadratic translational drag (N/(m/s)²).
    pub quadratic: [f64; 3],
    /// `D2`, linear rotational drag (N m/(rad/s)).
    pub angular_linear: [f64; 3],
    /// `D2q`, quadratic rotational drag (N m/(rad/s)²).
    pub angular_quadratic: [f64; 3],
}

impl Default for Drag {
    /// No drag.
    fn default() -> Self {
        Self::ZERO
    }
}

impl Drag {
    /// No drag at all.
    pub const ZERO: Drag = Drag {
        linear: [0.0; 3],
        quadratic: [0.0; 3],
        angular_linear: [0.0; 3],
        angular_quadratic: [0.0; 3],
    };
}

/// Rotor and airframe aerodynamics beyond eqs (6)-(7), in the form of RotorPy's
/// `Multirotor.compute_body_wrench` (`rotorpy/vehicles/multirotor.py`, RotorPy 3.0.0), used by
/// the plant switches `rotor_drag`, `translational_lift` and `body_drag` of
/// [`crate::dynamics::PlantConfig`]. All act on the airspeed in the body frame; with no wind
/// that is `v_b = Rᵀ v`, and at hub `i` (position `r_i` in the body frame) it is
/// `v_i = v_b + Ω × r_i`.
///
/// In a vehicle file an omitted coefficient is zero.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct Aero {
    /// Diagonal `(k_d, k_d, k_z)` of RotorPy's rotor drag matrix (N/(m/s)/(rad/s)): rotor `i`
    /// at speed `ω_i` feels the hub force ("H force") `H_i = -ω_i diag(k_d, k_d, k_z) v_i`
    /// (`k_d` in the rotor plane, `k_z` the induced-inflow term along the rotor axis).
    pub rotor_drag: [f64; 3],
    /// Translational lift coefficient `k_h` (N/(m/s)²): each rotor's thrust grows by
    /// `k_h (v_ix² + v_iy²)` with the in-plane airspeed at its hub.
    pub translational_lift: f64,
    /// Diagonal `C_D` of RotorPy's parasitic drag (N/(m/s)²), the force
    /// `-‖v_b‖ C_D v_b` at the centre of mass, in the body frame.
    pub body_drag: [f64; 3],
}

impl Default for Aero {
    /// No rotor or airframe aerodynamics.
    fn default() -> Self {
        Self::ZERO
    }
}

impl Aero {
    /// All coefficients zero.
    pub const ZERO: Aero = Aero {
        rotor_drag: [0.0; 3],
        translational_lift: 0.0,
        body_drag: [0.0; 3],
    };
}

/// Physical parameters of a quadrotor in the X configuration of eq. (8).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct Vehicle {
    /// Mass `m` (kg).
    pub mass: f64,
    /// Diagonal of the inertia matrix `𝕀` about the centre of mass, body frame (kg m²).
    pub inertia: [f64; 3],
    /// Arm length `L`, centre of mass to rotor hub (m); the mixer's moment arm is `L/√2`.
    pub arm: f64,
    /// Thrust coefficient `k_f`: rotor thrust `T_i = k_f ω_i²` (N/(rad/s)²).
    pub thrust_coeff: f64,
    /// Moment constant `C_M` of eq. (8): rotor drag torque over rotor thrust (m).
    pub moment_coeff: f64,
    /// First-order motor time constant `τ_m` (s) (rotor speed lag).
    pub motor_time_constant: f64,
    /// Maximum rotor speed `ω_max` (rad/s); the minimum is 0.
    pub max_rotor_speed: f64,
    /// Rotor (propeller + motor bell) inertia about its axis `J_r` (kg m²), gyroscopic torque.
    pub rotor_inertia: f64,
    /// Drag coefficients of `N1`, `N2` (zero when omitted from a vehicle file).
    #[cfg_attr(feature = "serde", serde(default))]
    pub drag: Drag,
    /// Rotor and airframe aerodynamics of the RotorPy-form switches (zero when omitted from a
    /// vehicle file).
    #[cfg_attr(feature = "serde", serde(default))]
    pub aero: Aero,
    /// Gravitational acceleration `ḡ` (m/s²); the paper's 9.81 when omitted from a file.
    #[cfg_attr(feature = "serde", serde(default = "paper_gravity"))]
    pub gravity: f64,
}

impl Default for Vehicle {
    /// The Parrot Bebop 2, the project's default vehicle.
    fn default() -> Self {
        Self::bebop2()
    }
}

/// The paper's `ḡ = 9.81` m/s² (Section II).
#[cfg(feature = "serde")]
fn paper_gravity() -> f64 {
    9.81
}

/// Hover rotor speed `sqrt(m g / (4 k_f))`, used to turn per-rotor drag coefficients into the
/// body drag `D1` of eq. (6) (rotor drag is proportional to rotor speed times velocity).
fn hover_speed(mass: f64, gravity: f64, thrust_coeff: f64) -> f64 {
    libm::sqrt(mass * gravity / (4.0 * thrust_coeff))
}

impl Vehicle {
    /// Parrot Bebop 2, parameters of the BebopS model (Silano et al., "BebopS" Gazebo/RotorS
    /// package; `DESIGN.md` section 6): m 0.5 kg, 𝕀 diag(0.00389, 0.00389, 0.0078) kg m², arm
    /// 0.12905 m, k_f 8.54858e-6 N/(rad/s)², C_M 0.016 m, τ_m 0.0125 s, ω_max 1475 rad/s.
    ///
    /// Drag: BebopS's rotor drag coefficient 8.06428e-5 N/(m/s)/(rad/s) acts perpendicular to
    /// the rotor axes; summed over four rotors at hover speed (≈ 378.7 rad/s) it gives
    /// `D1 = diag(0.1222, 0.1222, 0)` N/(m/s) (0 along the rotor axis, as in RotorS).
    /// Assumptions (not in BebopS): quadratic drag `D1q = diag(0.005, 0.005, 0.01)` N/(m/s)²,
    /// the RotorPy Hummingbird's parasitic drag (a vehicle of the same mass); rotational drag
    /// `D2 = 𝕀 / 10 s` (rates decay in about 10 s without control), `D2q = 0`; rotor inertia
    /// `J_r = 1e-5` kg m² (a 5 g, 75 mm-radius propeller as a thin rod, plus the motor bell).
    ///
    /// Aerodynamics of the RotorPy-form switches ([`Aero`]): in-plane rotor drag
    /// `k_d = 8.06428e-5` (BebopS's coefficient), `k_z = 0` (RotorS applies rotor drag
    /// perpendicular to the rotor axis only). Assumptions: translational lift
    /// `k_h = 1.907e-3` N/(m/s)², the Hummingbird's 3.39e-3 scaled by the disc area ratio
    /// (75 mm / 100 mm rotor radius)²; parasitic drag `C_D = (0.005, 0.005, 0.01)` N/(m/s)²,
    /// the same numbers as `D1q`.
    pub fn bebop2() -> Self {
        let (mass, gravity, thrust_coeff) = (0.5, 9.81, 8.54858e-6);
        let inertia = [0.00389, 0.00389, 0.0078];
        let d1 = 4.0 * 8.06428e-5 * hover_speed(mass, gravity, thrust_coeff);
        Self {
            mass,
            inertia,
            arm: 0.12905,
            thrust_coeff,
            moment_coeff: 0.016,
            motor_time_constant: 0.0125,
            max_rotor_speed: 1475.0,
            rotor_inertia: 1.0e-5,
            drag: Drag {
                linear: [d1, d1, 0.0],
                quadratic: [0.005, 0.005, 0.01],
                angular_linear: [inertia[0] / 10.0, inertia[1] / 10.0, inertia[2] / 10.0],
                angular_quadratic: [0.0; 3],
            },
            aero: Aero {
                rotor_drag: [8.06428e-5, 8.06428e-5, 0.0],
                translational_lift: 1.907e-3,
                body_drag: [0.005, 0.005, 0.01],
            },
            gravity,
        }
    }

    /// The Bebop 2 of [`Vehicle::bebop2`] with a rotor speed limit of 600 rad/s instead of
    /// 1475: a thrust-to-weight ratio of 2.51 (`4 k_f ω_max² / (m ḡ)`), where the BebopS set
    /// implies 15, far above what such a vehicle has (a Bebop 2 flies at about 2). With it the
    /// rotor limits bind in the mission's climb and under the adversary, so the saturations
    /// the paper designs for act; everything else is the Bebop 2's.
    pub fn bebop2_limited() -> Self {
        Self {
            max_rotor_speed: 600.0,
            ..Self::bebop2()
        }
    }

    /// Bitcraze Crazyflie 2.x, parameters of RotorPy (`crazyflie_params.py`): m 0.03 kg,
    /// 𝕀 diag(1.43e-5, 1.43e-5, 2.89e-5) kg m², arm 0.043 m, k_η 2.3e-8 N/(rad/s)²,
    /// k_m 7.8e-10 N m/(rad/s)² (so C_M = k_m/k_η ≈ 0.0339 m), τ_m 0.072 s, ω_max 2500 rad/s.
    ///
    /// Drag: RotorPy's rotor drag `k_d = 1.02506e-6` and induced inflow `k_z = 7.553e-7`
    /// (N/(m/s)/(rad/s)) summed over four rotors at hover speed (≈ 1788.6 rad/s) give
    /// `D1 = diag(4 k_d ω_h, 4 k_d ω_h, 4 k_z ω_h)`; RotorPy's parasitic drag is 0, so
    /// `D1q = 0`. Assumptions: `D2 = 𝕀 / 10 s`, `D2q = 0`, `J_r = 4e-8` kg m² (a 0.2 g,
    /// 23 mm-radius propeller plus the coreless motor's rotor).
    ///
    /// Aerodynamics ([`Aero`]), RotorPy's: rotor drag `(k_d, k_d, k_z)`, `k_h = 0`, `C_D = 0`.
    pub fn crazyflie() -> Self {
        let (mass, gravity, thrust_coeff) = (0.03, 9.81, 2.3e-8);
        let inertia = [1.43e-5, 1.43e-5, 2.89e-5];
        let wh = hover_speed(mass, gravity, thrust_coeff);
        Self {
            mass,
            inertia,
            arm: 0.043,
            thrust_coeff,
            moment_coeff: 7.8e-10 / 2.3e-8,
            motor_time_constant: 0.072,
            max_rotor_speed: 2500.0,
            rotor_inertia: 4.0e-8,
            drag: Drag {
                linear: [
                    4.0 * 1.02506e-6 * wh,
                    4.0 * 1.02506e-6 * wh,
                    4.0 * 7.553e-7 * wh,
                ],
                quadratic: [0.0; 3],
                angular_linear: [inertia[0] / 10.0, inertia[1] / 10.0, inertia[2] / 10.0],
                angular_quadratic: [0.0; 3],
            },
            aero: Aero {
                rotor_drag: [1.02506e-6, 1.02506e-6, 7.553e-7],
                translational_lift: 0.0,
                body_drag: [0.0; 3],
            },
            gravity,
        }
    }

    /// AscTec Hummingbird, parameters of RotorPy (`hummingbird_params.py`): m 0.5 kg,
    /// 𝕀 diag(3.65e-3, 3.68e-3, 7.03e-3) kg m², arm 0.17 m, k_η 5.57e-6 N/(rad/s)²,
    /// k_m 1.36e-7 N m/(rad/s)² (C_M ≈ 0.0244 m), τ_m 0.005 s, ω_max 1500 rad/s.
    ///
    /// Drag: RotorPy's `k_d = 1.19e-4`, `k_z = 2.32e-4` at hover speed (≈ 469.2 rad/s) give
    /// `D1` as for the Crazyflie; its parasitic drag `c_D = (0.005, 0.005, 0.01)` N/(m/s)² is
    /// `D1q` (RotorPy applies it in the body frame; here it acts on the inertial velocity).
    /// Assumptions: `D2 = 𝕀 / 10 s`, `D2q = 0`, `J_r = 3e-5` kg m² (a 9 g, 0.1 m-radius rotor
    /// as a thin rod, RotorS's Hummingbird rotor mass and radius).
    ///
    /// Aerodynamics ([`Aero`]), RotorPy's: rotor drag `(k_d, k_d, k_z)`, `k_h = 3.39e-3`
    /// N/(m/s)², `C_D = (0.005, 0.005, 0.01)` N/(m/s)² in the body frame.
    pub fn hummingbird() -> Self {
        let (mass, gravity, thrust_coeff) = (0.5, 9.81, 5.57e-6);
        let inertia = [3.65e-3, 3.68e-3, 7.03e-3];
        let wh = hover_speed(mass, gravity, thrust_coeff);
        Self {
            mass,
            inertia,
            arm: 0.17,
            thrust_coeff,
            moment_coeff: 1.36e-7 / 5.57e-6,
            motor_time_constant: 0.005,
            max_rotor_speed: 1500.0,
            rotor_inertia: 3.0e-5,
            drag: Drag {
                linear: [4.0 * 1.19e-4 * wh, 4.0 * 1.19e-4 * wh, 4.0 * 2.32e-4 * wh],
                quadratic: [0.005, 0.005, 0.01],
                angular_linear: [inertia[0] / 10.0, inertia[1] / 10.0, inertia[2] / 10.0],
                angular_quadratic: [0.0; 3],
            },
            aero: Aero {
                rotor_drag: [1.19e-4, 1.19e-4, 2.32e-4],
                translational_lift: 3.39e-3,
                body_drag: [0.005, 0.005, 0.01],
            },
            gravity,
        }
    }

    /// A preset by name: `"bebop2"`, `"bebop2_limited"`, `"crazyflie"` or `"hummingbird"`.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "bebop2" => Some(Self::bebop2()),
            "bebop2_limited" => Some(Self::bebop2_limited()),
            "crazyflie" => Some(Self::crazyflie()),
            "hummingbird" => Some(Self::hummingbird()),
            _ => None,
        }
    }

    /// Names accepted by [`Vehicle::preset`].
    pub const PRESETS: [&'static str; 4] = ["bebop2", "bebop2_limited", "crazyflie", "hummingbird"];

    /// Moment arm `l` of eq. (8): `L/√2` for the X frame.
    #[inline]
    pub fn moment_arm(&self) -> f64 {
        self.arm * core::f64::consts::FRAC_1_SQRT_2
    }

    /// Maximum rotor thrust `T_max = k_f ω_max²` (N).
    #[inline]
    pub fn max_rotor_thrust(&self) -> f64 {
        self.thrust_coeff * self.max_rotor_speed * self.max_rotor_speed
    }

    /// The largest magnitude of each wrench channel `[T, τ_φ, τ_θ, τ_ψ]` that the rotors can
    /// give alone, through the mixer of eq. (8) with every rotor in `[0, T_max]`: all four at
    /// `T_max` for `T`, and two rotors at `T_max` and two at 0 for each torque, so
    /// `[4 T_max, 2 l T_max, 2 l T_max, 2 C_M T_max]` (N, N m).
    pub fn wrench_limits(&self) -> [f64; 4] {
        let t = self.max_rotor_thrust();
        let l = self.moment_arm();
        [
            4.0 * t,
            2.0 * l * t,
            2.0 * l * t,
            2.0 * self.moment_coeff * t,
        ]
    }

    /// The largest deviation `ū` of each wrench channel `[T, τ_φ, τ_θ, τ_ψ]` from the hover
    /// wrench `[m ḡ, 0, 0, 0]` that the rotors can give in both directions, one channel at a
    /// time, through the mixer of eq. (8) with every rotor in `[0, T_max]` (N, N m):
    ///
    /// ```text
    ///   a = min(T_h, T_max − T_h),   T_h = m ḡ / 4
    ///   ū = 4 a [1, l, l, C_M]
    /// ```
    ///
    /// A deviation `δ` of one channel moves every rotor by `δ / 4` (thrust) or `δ / (4 l)`,
    /// `δ / (4 C_M)` (torques) from its hover share `T_h` (the inverse mixer,
    /// [`crate::mixer::Mixer::thrusts`]); the rotor moving down reaches 0 after `T_h`, the
    /// one moving up `T_max` after `T_max − T_h`. The saturation of eq. (16) is symmetric
    /// (`ū tanh(·)`), so each channel gets the smaller of the two: on a vehicle with a
    /// thrust-to-weight above 2 that is the hover share (`ū_T = m ḡ`, the rotors cannot
    /// pull), below 2 the headroom to `T_max`. Channels at their bounds together can still
    /// reach the rotor clamp, which the plant applies.
    pub fn hover_authority(&self) -> [f64; 4] {
        let hover_share = 0.25 * self.hover_thrust();
        let a = hover_share.min(self.max_rotor_thrust() - hover_share);
        let l = self.moment_arm();
        [
            4.0 * a,
            4.0 * l * a,
            4.0 * l * a,
            4.0 * self.moment_coeff * a,
        ]
    }

    /// Hover thrust `m ḡ` (N).
    #[inline]
    pub fn hover_thrust(&self) -> f64 {
        self.mass * self.gravity
    }

    /// Thrust-to-weight ratio at maximum rotor speed, `4 T_max / (m ḡ)`.
    pub fn thrust_to_weight(&self) -> f64 {
        4.0 * self.max_rotor_thrust() / self.hover_thrust()
    }

    /// Checks every field: positive where physics requires (mass, inertia, arm, coefficients,
    /// time constant, rotor speed, gravity), non-negative for rotor inertia, drag and aerodynamics, finite
    /// everywhere, and enough thrust to hover. (The triangle inequality of principal moments is
    /// not checked: the published Bebop 2 and Crazyflie sets violate it by 0.3 % and 1 %.)
    pub fn validate(&self) -> Result<(), VehicleError> {
        use saddle_core::check::{non_negative, positive};
        positive("mass", self.mass)?;
        for (name, v) in ["inertia[0]", "inertia[1]", "inertia[2]"]
            .iter()
            .zip(self.inertia)
        {
            positive(name, v)?;
        }
        positive("arm", self.arm)?;
        positive("thrust_coeff", self.thrust_coeff)?;
        positive("moment_coeff", self.moment_coeff)?;
        positive("motor_time_constant", self.motor_time_constant)?;
        positive("max_rotor_speed", self.max_rotor_speed)?;
        non_negative("rotor_inertia", self.rotor_inertia)?;
        let d = &self.drag;
        let groups = [
            ("drag.linear", d.linear),
            ("drag.quadratic", d.quadratic),
            ("drag.angular_linear", d.angular_linear),
            ("drag.angular_quadratic", d.angular_quadratic),
        ];
        for (name, vals) in groups {
            for (i, v) in vals.into_iter().enumerate() {
                non_negative(name, v).map_err(|e| e.renamed(alloc::format!("{name}[{i}]")))?;
            }
        }
        let a = &self.aero;
        for (name, vals) in [
            ("aero.rotor_drag", a.rotor_drag),
            ("aero.body_drag", a.body_drag),
        ] {
            for (i, v) in vals.into_iter().enumerate() {
                non_negative(name, v).map_err(|e| e.renamed(alloc::format!("{name}[{i}]")))?;
            }
        }
        non_negative("aero.translational_lift", a.translational_lift)?;
        positive("gravity", self.gravity)?;
        let twr = self.thrust_to_weight();
        // All inputs are positive and finite here, so `twr` is too.
        if twr <= 1.0 {
            return Err(VehicleError::CannotHover {
                thrust_to_weight: twr,
            });
        }
        Ok(())
    }
}

/// A vehicle parameter that is physically impossible; names the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VehicleError {
    /// A field is NaN, infinite, or out of its physical range (the path as in the TOML
    /// file: `mass`, `inertia[1]`, `drag.quadratic[0]`).
    #[error("vehicle {0}")]
    Field(#[from] FieldError),
    /// Four rotors at full speed cannot lift the vehicle.
    #[error("vehicle fields `thrust_coeff`, `max_rotor_speed`, `mass`: thrust-to-weight {thrust_to_weight} <= 1, the vehicle cannot hover")]
    CannotHover {
        /// `4 k_f ω_max² / (m ḡ)`.
        thrust_to_weight: f64,
    },
}
