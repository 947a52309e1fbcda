//! Differential flatness: from flat outputs `(ξ_d, ψ_d)` and their derivatives to the desired
//! state `[X_d; V_d]`, its time derivative, and the feed-forward input `u_d` of eq. (11).
//!
//! With disturbances and gyroscopic torque off, eqs (6)-(7) read
//! `v' = g e3 - (T/m) R e3 + N1(v)` and `I Ω' = -Ω x IΩ + τ + N2(Ω)`, with the drag terms
//! `N1(v) = -(D1 v + D1q |v|∘v)/m`, `N2(Ω) = -(D2 Ω + D2q |Ω|∘Ω)` (zero unless set with
//! [`FlatnessParams::with_drag`]). A desired motion therefore fixes the thrust vector
//! `T R e3 = m f` with the specific thrust `f = g e3 - a + N1(v)` (`v = ξ_d'`, `a = ξ_d''`):
//!
//! - thrust `T_d = m |f|` and body z axis `b3 = R_d e3 = f / |f|`;
//! - with `ψ_d` given, the ZYX angles (eq. 5) follow from `w = R_z(ψ)ᵀ f`
//!   `= |f| [cφ sθ, -sφ, cφ cθ]`: `θ_d = atan2(w_x, w_z)`,
//!   `φ_d = atan2(-w_y, sqrt(w_x² + w_z²))`;
//! - their rates and accelerations come from differentiating `w` (`f' = -jerk + N1'`,
//!   `f'' = -snap + N1''`, and `ψ', ψ''`), and the body rates from the inverse Euler-rate map
//!   `p = φ' - sθ ψ'`, `q = cφ θ' + sφ cθ ψ'`, `r = -sφ θ' + cφ cθ ψ'`, differentiated once
//!   more for `Ω_d'`;
//! - torques `τ_d = I Ω_d' + Ω_d x I Ω_d - N2(Ω_d)` (eq. 7 solved for τ).
//!
//! The gyroscopic torque `G_a` of the rotors is not compensated (it depends on the rotor
//! speeds, i.e. on the mixer and motor model, and is small).
//!
//! # Example: the feed-forward on the paper's circle
//!
//! ```
//! use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
//! use saddle_quad::reference::Circle;
//! use saddle_quad::vehicle::Vehicle;
//!
//! let bebop = Vehicle::bebop2();
//! let params = FlatnessParams::from_vehicle(&bebop, DEFAULT_MAX_TILT)?;
//! let ff = FeedForward::new(Circle::paper(), params);
//! let d = ff.desired(0.0)?;
//! // Thrust m sqrt(g² + (r ω²)²): the weight plus the centripetal force of 0.05 m/s².
//! let expected = 0.5 * (9.81f64 * 9.81 + 0.05 * 0.05).sqrt();
//! assert!((d.u[0] - expected).abs() < 1e-12);
//! // X_d = [x, y, z, ψ, θ, φ] starts at (5, 0, -24), tilted atan(0.05 / g) ≈ 0.29° inward.
//! assert_eq!(d.x[0], 5.0);
//! let tilt = d.rotation[(2, 2)].acos();
//! assert!((tilt - (0.05f64 / 9.81).atan()).abs() < 1e-12);
//! # Ok::<(), saddle_quad::flatness::FlatnessError>(())
//! ```
//!
//! The result is singular when the thrust vanishes (free fall, `f = 0`) and the Euler
//! angles are singular at `θ = ±90°`; both are rejected as typed errors, as is a tilt
//! `acos(b3 · e3)` beyond the caller's limit (DESIGN.md section 3: 40° by default).

use crate::controllers::shaping::tilt_out_of_range;
use crate::kinematics::EulerTrig;
use crate::reference::{FlatOutput, FlatReference};
use crate::vehicle::{Drag, Vehicle};
use saddle_core::check::{self, FieldError};
use saddle_core::math::{Matrix3, Real, SVector, Vector3, Vector4};

/// Default tilt limit: 40° (DESIGN.md section 3).
pub const DEFAULT_MAX_TILT: Real = 40.0 * core::f64::consts::PI / 180.0;

/// Why a desired state could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FlatnessError {
    /// A vehicle or limit parameter is unusable (named by its parameter, `mass`,
    /// `inertia[(0, 1)]`, `drag.linear[2]`, ...).
    #[error("flatness parameter {0}")]
    InvalidParameter(#[from] FieldError),
    /// The flat output holds a NaN or infinite value (the entry is named, `jerk[1]`).
    #[error("flat output {0}")]
    NonFiniteFlatOutput(FieldError),
    /// The required specific thrust `f = g e3 - a + N1(v)` vanishes (free fall): attitude
    /// undefined.
    #[error("degenerate thrust direction: |g e3 - a + N1(v)| = {specific_force} m/s² (free fall)")]
    DegenerateThrust {
        /// `|f|` (m/s²).
        specific_force: Real,
    },
    /// The required tilt exceeds the limit.
    #[error("required tilt {tilt} rad exceeds the limit {limit} rad")]
    TiltExceeded {
        /// Required tilt `acos(b3 · e3)` (rad).
        tilt: Real,
        /// The limit (rad).
        limit: Real,
    },
}

/// Vehicle parameters the flatness map needs, validated once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatnessParams {
    mass: Real,
    inertia: Matrix3<Real>,
    gravity: Real,
    cos_max_tilt: Real,
    max_tilt: Real,
    drag: Drag,
}

impl FlatnessParams {
    /// Validates `mass > 0`, `inertia` symmetric positive definite, `gravity` finite and
    /// `>= 0`, and `0 < max_tilt < π/2` (the Euler angles are singular at 90°).
    pub fn new(
        mass: Real,
        inertia: &Matrix3<Real>,
        gravity: Real,
        max_tilt: Real,
    ) -> Result<Self, FlatnessError> {
        check::positive("mass", mass)?;
        check::finite_matrix("inertia", 3, inertia.as_slice())?;
        let asym = (inertia - inertia.transpose()).amax();
        if asym > 1e-12 * inertia.amax() {
            return Err(FieldError::invalid(
                "inertia",
                alloc::format!("must be symmetric, largest |J - Jᵀ| entry {asym:.6e}"),
            )
            .into());
        }
        if inertia.cholesky().is_none() {
            let min = inertia.symmetric_eigenvalues().min();
            return Err(FieldError::invalid(
                "inertia",
                alloc::format!("must be positive definite, smallest eigenvalue {min:.6e}"),
            )
            .into());
        }
        check::non_negative("gravity", gravity)?;
        if !(max_tilt > 0.0 && max_tilt < core::f64::consts::FRAC_PI_2) {
            return Err(tilt_out_of_range("max_tilt", max_tilt).into());
        }
        Ok(Self {
            mass,
            inertia: *inertia,
            gravity,
            cos_max_tilt: libm::cos(max_tilt),
            max_tilt,
            drag: Drag::ZERO,
        })
    }

    /// The same parameters with the drag terms `N1`, `N2` of eqs (6)-(7) compensated (the
    /// plant's model, [`crate::vehicle::Drag`]); every coefficient must be finite and `>= 0`.
    pub fn with_drag(mut self, drag: &Drag) -> Result<Self, FlatnessError> {
        let groups = [
            ("drag.linear", drag.linear),
            ("drag.quadratic", drag.quadratic),
            ("drag.angular_linear", drag.angular_linear),
            ("drag.angular_quadratic", drag.angular_quadratic),
        ];
        for (field, values) in groups {
            for (i, v) in values.iter().enumerate() {
                check::non_negative("", *v)
                    .map_err(|e| e.renamed(alloc::format!("{field}[{i}]")))?;
            }
        }
        self.drag = *drag;
        Ok(self)
    }

    /// Drag coefficients compensated ([`Drag::ZERO`] unless set by
    /// [`with_drag`](Self::with_drag)).
    pub fn drag(&self) -> &Drag {
        &self.drag
    }

    /// `N1(v)` of eq. (6) and its first two time derivatives along a motion with velocity
    /// `v`, acceleration `a` and jerk `j`: per axis `N1 = -(d v + q |v| v)/m`,
    /// `N1' = -(d a + 2 q |v| a)/m`, `N1'' = -(d j + 2 q (sgn(v) a² + |v| j))/m`.
    ///
    /// Quadratic drag is only C^1 in `v`: `N1''`, hence `Ω_d'` and `τ_d`, jump where a
    /// velocity component changes sign, and a fixed-step integrator loses an order at each
    /// such instant (see the open-loop flight tests).
    fn translational_drag(
        &self,
        v: &Vector3<Real>,
        a: &Vector3<Real>,
        j: &Vector3<Real>,
    ) -> (Vector3<Real>, Vector3<Real>, Vector3<Real>) {
        let inv_m = 1.0 / self.mass;
        let mut n = Vector3::zeros();
        let mut n1 = Vector3::zeros();
        let mut n2 = Vector3::zeros();
        for i in 0..3 {
            let (d, q) = (self.drag.linear[i], self.drag.quadratic[i]);
            let av = v[i].abs();
            // d²/dt² |v| v jumps where v changes sign; at v = 0 take the forward-time
            // one-sided value (v moves to the side of a), so a flight that starts there
            // integrates the right branch.
            let sgn = if v[i] > 0.0 || (v[i] == 0.0 && a[i] > 0.0) {
                1.0
            } else if v[i] < 0.0 || (v[i] == 0.0 && a[i] < 0.0) {
                -1.0
            } else {
                0.0
            };
            n[i] = -(d * v[i] + q * av * v[i]) * inv_m;
            n1[i] = -(d * a[i] + 2.0 * q * av * a[i]) * inv_m;
            n2[i] = -(d * j[i] + 2.0 * q * (sgn * a[i] * a[i] + av * j[i])) * inv_m;
        }
        (n, n1, n2)
    }

    /// `N2(Ω) = -(D2 Ω + D2q |Ω|∘Ω)` of eq. (7).
    fn rotational_drag(&self, w: &Vector3<Real>) -> Vector3<Real> {
        Vector3::from_fn(|i, _| {
            -(self.drag.angular_linear[i] * w[i]
                + self.drag.angular_quadratic[i] * w[i].abs() * w[i])
        })
    }

    /// The parameters of `vehicle` (mass, diagonal inertia, gravity), validated, with the
    /// tilt limit `max_tilt` (rad). Drag is not included: add it with
    /// [`with_drag`](Self::with_drag)`(&vehicle.drag)` when the plant runs with drag on.
    pub fn from_vehicle(vehicle: &Vehicle, max_tilt: Real) -> Result<Self, FlatnessError> {
        let inertia = Matrix3::from_diagonal(&Vector3::from(vehicle.inertia));
        Self::new(vehicle.mass, &inertia, vehicle.gravity, max_tilt)
    }

    /// Mass (kg).
    pub fn mass(&self) -> Real {
        self.mass
    }
    /// Inertia matrix (kg m², body frame).
    pub fn inertia(&self) -> &Matrix3<Real> {
        &self.inertia
    }
    /// Gravity (m/s², along +z NED).
    pub fn gravity(&self) -> Real {
        self.gravity
    }
    /// Tilt limit (rad).
    pub fn max_tilt(&self) -> Real {
        self.max_tilt
    }
}

/// The desired state, its derivative and the feed-forward input at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Desired {
    /// `[X_d; V_d] = [x, y, z, ψ, θ, φ, v_x, v_y, v_z, p, q, r]` (eq. 11's `V_d` and the
    /// configuration it integrates to).
    pub x: SVector<Real, 12>,
    /// `d/dt [X_d; V_d] = [v, ψ', θ', φ', a, Ω']`.
    pub xdot: SVector<Real, 12>,
    /// Feed-forward input `u_d = [T, τ_φ, τ_θ, τ_ψ]` (N, N m).
    pub u: Vector4<Real>,
    /// Desired attitude `R_d` (body to inertial, eq. 5).
    pub rotation: Matrix3<Real>,
}

impl Desired {
    /// Configuration `X_d = [ξ, ψ, θ, φ]`.
    pub fn configuration(&self) -> SVector<Real, 6> {
        self.x.fixed_rows::<6>(0).into_owned()
    }
    /// Velocities `V_d = [v, Ω]`.
    pub fn velocities(&self) -> SVector<Real, 6> {
        self.x.fixed_rows::<6>(6).into_owned()
    }
    /// Body rates `Ω_d`.
    pub fn body_rates(&self) -> Vector3<Real> {
        self.x.fixed_rows::<3>(9).into_owned()
    }
    /// Body angular accelerations `Ω_d'`.
    pub fn body_angular_acceleration(&self) -> Vector3<Real> {
        self.xdot.fixed_rows::<3>(9).into_owned()
    }
}

/// `R_z(ψ)ᵀ v` given `(sin ψ, cos ψ)`.
#[inline]
fn unyaw(s: Real, c: Real, v: &Vector3<Real>) -> Vector3<Real> {
    Vector3::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// `S(w) = d/dψ (R_z(ψ)ᵀ) R_z(ψ) w = [w_y, -w_x, 0]`.
#[inline]
fn yaw_swirl(w: &Vector3<Real>) -> Vector3<Real> {
    Vector3::new(w.y, -w.x, 0.0)
}

fn check_finite(flat: &FlatOutput) -> Result<(), FlatnessError> {
    let vectors = [
        ("position", &flat.position),
        ("velocity", &flat.velocity),
        ("acceleration", &flat.acceleration),
        ("jerk", &flat.jerk),
        ("snap", &flat.snap),
    ];
    for (field, v) in vectors {
        check::finite_all(field, v.as_slice()).map_err(FlatnessError::NonFiniteFlatOutput)?;
    }
    let scalars = [
        ("yaw", flat.yaw),
        ("yaw_rate", flat.yaw_rate),
        ("yaw_acceleration", flat.yaw_acceleration),
    ];
    for (field, x) in scalars {
        check::finite(field, x).map_err(FlatnessError::NonFiniteFlatOutput)?;
    }
    Ok(())
}

/// The desired state, its derivative and `u_d` for one flat output (see the module docs).
///
/// Allocation-free when it succeeds (an error names its field). Errors: non-finite input, free fall, tilt beyond `params.max_tilt()`.
pub fn desired(flat: &FlatOutput, params: &FlatnessParams) -> Result<Desired, FlatnessError> {
    check_finite(flat)?;
    let g = params.gravity;
    // Specific thrust vector f = g e3 - a + N1(v) and its derivatives
    // f' = -jerk + N1', f'' = -snap + N1''.
    let (n1, n1_1, n1_2) =
        params.translational_drag(&flat.velocity, &flat.acceleration, &flat.jerk);
    let f = Vector3::new(0.0, 0.0, g) - flat.acceleration + n1;
    let f1 = n1_1 - flat.jerk;
    let f2 = n1_2 - flat.snap;
    let fnorm = f.norm();
    let scale = g + flat.acceleration.norm() + n1.norm();
    if fnorm <= 1e-9 * scale || fnorm == 0.0 {
        return Err(FlatnessError::DegenerateThrust {
            specific_force: fnorm,
        });
    }
    let cos_tilt = f.z / fnorm;
    if cos_tilt < params.cos_max_tilt {
        return Err(FlatnessError::TiltExceeded {
            tilt: libm::acos(cos_tilt.clamp(-1.0, 1.0)),
            limit: params.max_tilt,
        });
    }

    // Yaw-frame thrust vector w = R_z(ψ)ᵀ f and its first two derivatives.
    let (psi, psi1, psi2) = (flat.yaw, flat.yaw_rate, flat.yaw_acceleration);
    let (sps, cps) = libm::sincos(psi);
    let w = unyaw(sps, cps, &f);
    let u1 = unyaw(sps, cps, &f1);
    let u2 = unyaw(sps, cps, &f2);
    let w1 = u1 + yaw_swirl(&w) * psi1;
    let w2 = u2 + yaw_swirl(&u1) * psi1 + yaw_swirl(&w) * psi2 + yaw_swirl(&w1) * psi1;

    // θ = atan2(w_x, w_z); w_z = |f| cos(tilt) > 0 here, so θ ∈ (-π/2, π/2).
    let theta = libm::atan2(w.x, w.z);
    let rho2 = w.x * w.x + w.z * w.z;
    let th_num = w.z * w1.x - w.x * w1.z;
    let th_num1 = w.z * w2.x - w.x * w2.z;
    let rho2_1 = 2.0 * (w.x * w1.x + w.z * w1.z);
    let theta1 = th_num / rho2;
    let theta2 = (th_num1 * rho2 - th_num * rho2_1) / (rho2 * rho2);

    // φ = atan2(-w_y, ρ), ρ = sqrt(w_x² + w_z²) = |f| cφ.
    let rho = libm::sqrt(rho2);
    let rho1 = 0.5 * rho2_1 / rho;
    let rho2nd = (w1.x * w1.x + w.x * w2.x + w1.z * w1.z + w.z * w2.z - rho1 * rho1) / rho;
    let phi = libm::atan2(-w.y, rho);
    let n2 = rho2 + w.y * w.y;
    let n2_1 = 2.0 * w.dot(&w1);
    let ph_num = -rho * w1.y + w.y * rho1;
    let ph_num1 = -rho * w2.y + w.y * rho2nd;
    let phi1 = ph_num / n2;
    let phi2 = (ph_num1 * n2 - ph_num * n2_1) / (n2 * n2);

    // Body rates from Euler rates (inverse of the Euler-rate kinematics), and their rates.
    let (sth, cth) = libm::sincos(theta);
    let (sph, cph) = libm::sincos(phi);
    let omega = Vector3::new(
        phi1 - sth * psi1,
        cph * theta1 + sph * cth * psi1,
        -sph * theta1 + cph * cth * psi1,
    );
    let omega1 = Vector3::new(
        phi2 - cth * theta1 * psi1 - sth * psi2,
        -sph * phi1 * theta1
            + cph * theta2
            + (cph * phi1 * cth - sph * sth * theta1) * psi1
            + sph * cth * psi2,
        -cph * phi1 * theta1 - sph * theta2 - (sph * phi1 * cth + cph * sth * theta1) * psi1
            + cph * cth * psi2,
    );

    let inertia = &params.inertia;
    let torque =
        inertia * omega1 + omega.cross(&(inertia * omega)) - params.rotational_drag(&omega);
    let thrust = params.mass * fnorm;

    let p = &flat.position;
    let v = &flat.velocity;
    let a = &flat.acceleration;
    let x = SVector::<Real, 12>::from_column_slice(&[
        p.x, p.y, p.z, psi, theta, phi, v.x, v.y, v.z, omega.x, omega.y, omega.z,
    ]);
    let xdot = SVector::<Real, 12>::from_column_slice(&[
        v.x, v.y, v.z, psi1, theta1, phi1, a.x, a.y, a.z, omega1.x, omega1.y, omega1.z,
    ]);
    Ok(Desired {
        x,
        xdot,
        u: Vector4::new(thrust, torque.x, torque.y, torque.z),
        rotation: EulerTrig {
            spsi: sps,
            cpsi: cps,
            sth,
            cth,
            sphi: sph,
            cphi: cph,
        }
        .rotation(),
    })
}

/// A reference paired with the vehicle parameters: the feed-forward `u_d(t)` of eq. (11).
#[derive(Clone, Debug, PartialEq)]
pub struct FeedForward<R> {
    reference: R,
    params: FlatnessParams,
}

impl<R: FlatReference> FeedForward<R> {
    /// Pairs `reference` with validated `params`.
    pub fn new(reference: R, params: FlatnessParams) -> Self {
        Self { reference, params }
    }

    /// The reference.
    pub fn reference(&self) -> &R {
        &self.reference
    }

    /// The vehicle parameters.
    pub fn params(&self) -> &FlatnessParams {
        &self.params
    }

    /// Desired state, derivative and input at time `t`. Allocation-free.
    pub fn desired(&self, t: Real) -> Result<Desired, FlatnessError> {
        desired(&self.reference.flat(t), &self.params)
    }

    /// Checks feasibility on the grid `t0, t0 + dt, ...` up to `t1` (inclusive): the first
    /// time at which [`desired`](Self::desired) fails, with the error, or `None`. A
    /// non-positive or non-finite `dt` checks `t0` alone.
    pub fn first_infeasible(&self, t0: Real, t1: Real, dt: Real) -> Option<(Real, FlatnessError)> {
        let steps = if dt.is_finite() && dt > 0.0 && t0.is_finite() && t1.is_finite() && t1 > t0 {
            libm::floor((t1 - t0) / dt) as u64
        } else {
            0
        };
        (0..=steps).find_map(|i| {
            let t = t0 + dt.max(0.0) * i as Real;
            self.desired(t).err().map(|e| (t, e))
        })
    }
}
