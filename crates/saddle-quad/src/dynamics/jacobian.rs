//! Analytic Jacobians of the 12-state rigid-body model `F(s, u, δ)` of
//! [`Plant::rigid_model`] (eqs 1, 3, 6, 7) w.r.t. the state `s = [X; V]`, the wrench
//! `u = [T, τ_φ, τ_θ, τ_ψ]` and the disturbance `δ = [δ1; δ2]`.
//!
//! They give the hover linearization `e' = A e + B u + D δ` used by the LQR / H-infinity
//! baselines and the reference GARE weights. Drag and gyroscopic terms are differentiated when
//! they are on. The RotorPy-form aerodynamics (`rotor_drag`, `translational_lift`,
//! `body_drag`) and the spin-up torque are not part of the rigid model and so not of these
//! Jacobians: the spin-up torque needs the rotor speeds as states, lift and parasitic drag are
//! quadratic in the airspeed (zero Jacobian at hover), and the rotor drag's hover Jacobian is
//! the linear `D1` (tested in `tests/plant_aero.rs`). Derivations:
//! - `∂(R e3)/∂[ψ θ φ]` and the Euler-rate map: [`crate::kinematics::EulerTrig`];
//! - `∂(-Ω × 𝕀Ω)/∂Ω = sk(𝕀Ω) - sk(Ω) 𝕀`;
//! - `G_a = J_r σ sk(e3) Ω` with `σ = ω1 - ω2 + ω3 - ω4`, so `∂G_a/∂Ω = J_r σ sk(e3)` and
//!   `∂G_a/∂u = J_r sk(e3) Ω ∂σ/∂u`, `∂σ/∂u_j = Σ_i s_i / (2 sqrt(k_f T_i)) ∂T_i/∂u_j`
//!   (0 for a rotor at `T_i <= 0`, where the model's `ω_i = 0`);
//! - `∂(|x| x)/∂x = 2 |x|`.

use saddle_core::math::{Matrix3, SMatrix, Vector3, Vector4};

use super::state::{self, RigidState};
use super::Plant;
use crate::kinematics::{skew, EulerTrig};
use crate::mixer::{PITCH_SIGNS, ROLL_SIGNS, SPIN, YAW_SIGNS};

/// `∂F/∂s` (12x12), `∂F/∂u` (12x4) and `∂F/∂δ` (12x6) of the rigid-body model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidJacobians {
    /// `A = ∂F/∂s`.
    pub a: SMatrix<f64, 12, 12>,
    /// `B = ∂F/∂u`.
    pub b: SMatrix<f64, 12, 4>,
    /// `D = ∂F/∂δ`, `δ = [δ1 (accel); δ2 (torque)]`: `[0; I; 0; 𝕀⁻¹]` in row blocks.
    pub d: SMatrix<f64, 12, 6>,
}

impl Plant {
    /// Analytic Jacobians of [`Plant::rigid_model`] at state `s` and wrench `u` (they do not
    /// depend on the additive disturbance).
    pub fn rigid_jacobians(&self, s: &RigidState, u: &Vector4<f64>) -> RigidJacobians {
        use state::{EULER, OMEGA, POS, VEL};
        let veh = self.vehicle();
        let cfg = self.config();
        let trig = EulerTrig::new(&state::euler(s));
        let v = state::velocity(s);
        let om = state::body_rates(s);
        let inv_i = self.inv_inertia;
        let inertia = Matrix3::from_diagonal(&Vector3::from(veh.inertia));

        let mut a = SMatrix::<f64, 12, 12>::zeros();
        let mut d = SMatrix::<f64, 12, 6>::zeros();

        // ξ' = v
        a.fixed_view_mut::<3, 3>(POS, VEL)
            .copy_from(&Matrix3::identity());
        // Euler rates
        a.fixed_view_mut::<3, 3>(EULER, EULER)
            .copy_from(&trig.euler_rates_angle_jacobian(&om));
        a.fixed_view_mut::<3, 3>(EULER, OMEGA)
            .copy_from(&trig.rate_map());
        // eq. (6)
        let inv_m = 1.0 / veh.mass;
        a.fixed_view_mut::<3, 3>(VEL, EULER)
            .copy_from(&(trig.body_z_jacobian() * (-u[0] * inv_m)));
        for i in 0..3 {
            let mut dd = 0.0;
            if cfg.linear_drag {
                dd += veh.drag.linear[i];
            }
            if cfg.quadratic_drag {
                dd += 2.0 * veh.drag.quadratic[i] * v[i].abs();
            }
            a[(VEL + i, VEL + i)] = -dd * inv_m;
        }
        d.fixed_view_mut::<3, 3>(VEL, 0)
            .copy_from(&Matrix3::identity());

        // eq. (7), torque Jacobian then scaled by 𝕀⁻¹ row-wise.
        let i_om = inertia * om;
        let mut dtau = skew(&i_om) - skew(&om) * inertia;
        if cfg.gyroscopic {
            let thrusts = self.mixer().thrusts(u);
            let speeds = thrusts.map(|t| self.rotor_speed_unbounded(t));
            let sigma = super::spin_sum(&speeds);
            let e3 = Vector3::z();
            dtau += skew(&e3) * (veh.rotor_inertia * sigma);
        }
        for i in 0..3 {
            let mut dd = 0.0;
            if cfg.linear_drag {
                dd += veh.drag.angular_linear[i];
            }
            if cfg.quadratic_drag {
                dd += 2.0 * veh.drag.angular_quadratic[i] * om[i].abs();
            }
            dtau[(i, i)] -= dd;
        }
        for i in 0..3 {
            for j in 0..3 {
                a[(OMEGA + i, OMEGA + j)] = inv_i[i] * dtau[(i, j)];
            }
            d[(OMEGA + i, 3 + i)] = inv_i[i];
        }
        let dsigma = if cfg.gyroscopic {
            self.spin_sensitivity(u)
        } else {
            Vector4::zeros()
        };
        let b = self.input_jacobian_with(&trig, &om, &dsigma);
        RigidJacobians { a, b, d }
    }

    /// `∂σ/∂u` of [`Plant::model_spin`] at wrench `u`:
    /// `∂σ/∂u_j = Σ_i s_i / (2 sqrt(k_f T_i)) ∂T_i/∂u_j` through the inverse mixer of eq. (8)
    /// (0 for a rotor at `T_i <= 0`). A function of `u` alone.
    pub fn spin_sensitivity(&self, u: &Vector4<f64>) -> Vector4<f64> {
        let thrusts = self.mixer().thrusts(u);
        let kf = self.vehicle().thrust_coeff;
        let arm = self.mixer().arm;
        let cm = self.mixer().moment_coeff;
        let mut dsigma = Vector4::<f64>::zeros();
        for i in 0..4 {
            if thrusts[i] > 0.0 {
                let dw = SPIN[i] / (2.0 * libm::sqrt(kf * thrusts[i]));
                dsigma[0] += dw * 0.25;
                dsigma[1] += dw * 0.25 * ROLL_SIGNS[i] / arm;
                dsigma[2] += dw * 0.25 * PITCH_SIGNS[i] / arm;
                dsigma[3] += dw * 0.25 * YAW_SIGNS[i] / cm;
            }
        }
        dsigma
    }

    /// `B = ∂F/∂u` (12 x 4) of [`Plant::rigid_model`] at a state with Euler trig `trig` and
    /// body rates `om`, given `dsigma = ∂σ/∂u` ([`Plant::spin_sensitivity`], read only with
    /// the gyroscopic term): the thrust column `-R e3 / m` of eq. (6) and the torque rows
    /// `𝕀⁻¹ (∂τ/∂u + J_r sk(e3) Ω ∂σ/∂u)` of eq. (7). The block of
    /// [`Plant::rigid_jacobians`] without the state Jacobian `A`, for callers (the error
    /// system's `g(e)`) that need only `B`.
    pub fn input_jacobian_with(
        &self,
        trig: &EulerTrig,
        om: &Vector3<f64>,
        dsigma: &Vector4<f64>,
    ) -> SMatrix<f64, 12, 4> {
        use state::{OMEGA, VEL};
        let veh = self.vehicle();
        let inv_i = self.inv_inertia;
        let inv_m = 1.0 / veh.mass;
        let mut b = SMatrix::<f64, 12, 4>::zeros();
        b.fixed_view_mut::<3, 1>(VEL, 0)
            .copy_from(&(trig.body_z() * (-inv_m)));
        let mut dtau_du = SMatrix::<f64, 3, 4>::zeros();
        dtau_du[(0, 1)] = 1.0;
        dtau_du[(1, 2)] = 1.0;
        dtau_du[(2, 3)] = 1.0;
        if self.config().gyroscopic {
            let g_dir = skew(&Vector3::z()) * om * veh.rotor_inertia;
            dtau_du += g_dir * dsigma.transpose();
        }
        for i in 0..3 {
            for j in 0..4 {
                b[(OMEGA + i, j)] = inv_i[i] * dtau_du[(i, j)];
            }
        }
        b
    }

    /// The hover linearization `(A, B, D)` at rest, level, yaw `yaw`, hover thrust.
    pub fn hover_linearization(&self, yaw: f64) -> RigidJacobians {
        let s = state::rigid_state(
            &Vector3::zeros(),
            &Vector3::new(yaw, 0.0, 0.0),
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        self.rigid_jacobians(&s, &self.hover_input())
    }
}
