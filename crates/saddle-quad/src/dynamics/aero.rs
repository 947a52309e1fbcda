//! Rotor and airframe aerodynamics in the form of RotorPy's `Multirotor.compute_body_wrench`
//! (`rotorpy/vehicles/multirotor.py`, RotorPy 3.0.0, `aero = True` branch), written in saddle's
//! body frame (x forward, y right, z down) for the rotor order and positions of eq. (8).
//!
//! With the body airspeed `v_b = Rᵀ v` (no wind) and hub `i` at `r_i = (x_i, y_i, 0)`
//! ([`hub_positions`]), the local airspeed is `v_i = v_b + Ω × r_i` and
//!
//! ```text
//!   H_i = -ω_i diag(k_d, k_d, k_z) v_i                 rotor drag ("H force") at hub i
//!   ΔT_i = k_h (v_ix² + v_iy²)                          translational lift, along -e3 at hub i
//!   D   = -‖v_b‖ diag(C_D) v_b                          parasitic drag at the centre of mass
//!   F_b = Σ (H_i - ΔT_i e3) + D,   τ_b = Σ r_i × (H_i - ΔT_i e3)
//! ```
//!
//! RotorPy adds the lift to the rotor thrust vector before it takes `r_i × (T_i + H_i)`, so the
//! lift carries a moment arm but no yaw reaction (RotorPy's yaw torque is `k_m ω_i²`). Every
//! coefficient matrix is diagonal with equal x and y entries, so these expressions are the same
//! in RotorPy's z-up body frame and in saddle's z-down one (the frames differ by a rotation of
//! π about x). RotorPy's flapping moment (`k_flap`) is zero in its Hummingbird and Crazyflie
//! sets and is not modelled.

use saddle_core::math::{Vector3, Vector4};

use crate::mixer::{PITCH_SIGNS, ROLL_SIGNS};
use crate::vehicle::Aero;

/// Hub positions `r_i` in the body frame for moment arm `l` (eq. 8): rotor `i` produces the
/// torque `(-y_i T_i, x_i T_i)` from thrust `T_i` along `-e3`, so `x_i = l PITCH_SIGNS[i]`
/// and `y_i = -l ROLL_SIGNS[i]` (rotor 1 rear-right, 2 rear-left, 3 front-left, 4
/// front-right).
#[inline]
pub fn hub_positions(arm: f64) -> [Vector3<f64>; 4] {
    core::array::from_fn(|i| Vector3::new(arm * PITCH_SIGNS[i], -arm * ROLL_SIGNS[i], 0.0))
}

/// Which of the three aerodynamic loads to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AeroTerms {
    /// Rotor drag `H_i`.
    pub rotor_drag: bool,
    /// Translational lift `ΔT_i`.
    pub translational_lift: bool,
    /// Parasitic drag `D`.
    pub body_drag: bool,
}

/// Body-frame force `F_b` (N) and torque `τ_b` (N m) of the switched-on terms at body airspeed
/// `vb`, body rates `om` and rotor speeds `speeds`.
#[inline]
pub fn body_loads(
    aero: &Aero,
    terms: AeroTerms,
    hubs: &[Vector3<f64>; 4],
    vb: &Vector3<f64>,
    om: &Vector3<f64>,
    speeds: &Vector4<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut force = Vector3::zeros();
    let mut torque = Vector3::zeros();
    if terms.rotor_drag || terms.translational_lift {
        let k = Vector3::from(aero.rotor_drag);
        for (i, r) in hubs.iter().enumerate() {
            let vi = vb + om.cross(r);
            let mut f = Vector3::zeros();
            if terms.rotor_drag {
                f -= k.component_mul(&vi) * speeds[i];
            }
            if terms.translational_lift {
                f[2] -= aero.translational_lift * (vi[0] * vi[0] + vi[1] * vi[1]);
            }
            force += f;
            torque += r.cross(&f);
        }
    }
    if terms.body_drag {
        force -= Vector3::from(aero.body_drag).component_mul(vb) * vb.norm();
    }
    (force, torque)
}
