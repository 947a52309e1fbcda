//! The rigid body as a control-affine game system (eq. 13 form), `s' = f(s) + g(s) u + k(s) δ`
//! with the wrench `u = [T, τ_φ, τ_θ, τ_ψ]` as operator input and `δ = [δ1; δ2]` as adversary.
//!
//! `f` holds gravity, the Euler kinematics, `-Ω × 𝕀Ω` and the drag terms that are on;
//! `g = [0; 0; -R e3 / m, 0; 0, 𝕀⁻¹]`; `k = [0; 0; I, 0; 0, 𝕀⁻¹]`. The gyroscopic torque is
//! omitted here: it is not affine in `u` (rotor speeds are `sqrt` of thrusts), it vanishes when
//! the rotors' speeds pair up (`ω1 + ω3 = ω2 + ω4`, e.g. at hover or under pure roll or pitch
//! torque) and is `O(J_r ω Ω)` otherwise. [`Plant::rigid_model`] keeps it.

use saddle_core::math::{SMatrix, SVector, Vector3};
use saddle_core::system::ControlAffine;

use super::state::{self, RigidState};
use super::{Disturbance, Plant};
use crate::kinematics::EulerTrig;

impl ControlAffine<12, 4, 6> for Plant {
    fn f(&self, x: &SVector<f64, 12>) -> SVector<f64, 12> {
        self.rigid_body(
            x,
            &saddle_core::math::Vector4::zeros(),
            0.0,
            &Disturbance::none(),
        )
    }

    fn g(&self, x: &SVector<f64, 12>) -> SMatrix<f64, 12, 4> {
        let mut g = SMatrix::<f64, 12, 4>::zeros();
        let bz = EulerTrig::new(&state::euler(x)).body_z();
        g.fixed_view_mut::<3, 1>(state::VEL, 0)
            .copy_from(&(bz * (-1.0 / self.vehicle().mass)));
        for i in 0..3 {
            g[(state::OMEGA + i, 1 + i)] = self.inv_inertia[i];
        }
        g
    }

    fn k(&self, _x: &SVector<f64, 12>) -> SMatrix<f64, 12, 6> {
        let mut k = SMatrix::<f64, 12, 6>::zeros();
        k.fixed_view_mut::<3, 3>(state::VEL, 0)
            .copy_from(&saddle_core::math::Matrix3::identity());
        for i in 0..3 {
            k[(state::OMEGA + i, 3 + i)] = self.inv_inertia[i];
        }
        k
    }
}

impl Plant {
    /// `k(s) δ` of the control-affine view for a [`Disturbance`] (a helper for callers that
    /// keep `δ` as two 3-vectors).
    pub fn disturbance_input(&self, s: &RigidState, dist: &Disturbance) -> RigidState {
        let d =
            SVector::<f64, 6>::from_iterator(dist.accel.iter().chain(dist.torque.iter()).copied());
        ControlAffine::<12, 4, 6>::k(self, s) * d
    }

    /// `𝕀⁻¹` as a vector (the body-rate rows of `g` and `k`).
    pub fn inverse_inertia(&self) -> Vector3<f64> {
        self.inv_inertia
    }
}
