//! ZYX Euler-angle kinematics: the rotation `R` of eq. (5) and the Euler-rate map of eq. (3).
//!
//! Angles are passed in the paper's order `[ψ, θ, φ]` (yaw, pitch, roll). `R` maps body vectors
//! to the inertial NED frame, `R = R_z(ψ) R_y(θ) R_x(φ)`. With `Ω = (p, q, r)` in the body
//! frame, the Euler rates are (standard ZYX; they follow from `Ṙ = R sk(Ω)`, eq. 3):
//!
//! ```text
//!   φ' = p + sφ tθ q + cφ tθ r
//!   θ' = cφ q - sφ r
//!   ψ' = (sφ q + cφ r) / cθ
//! ```
//!
//! singular at `|θ| = 90°`; the paper restricts `|θ|, |φ| < 90°` (Section II).

use saddle_core::math::{Matrix3, Vector3};

/// Sines and cosines of `[ψ, θ, φ]`, computed once and shared by `R`, the Euler-rate map and
/// their derivatives (the plant's right-hand side needs all of them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerTrig {
    /// `sin ψ`, `cos ψ`.
    pub spsi: f64,
    /// `cos ψ`.
    pub cpsi: f64,
    /// `sin θ`.
    pub sth: f64,
    /// `cos θ`.
    pub cth: f64,
    /// `sin φ`.
    pub sphi: f64,
    /// `cos φ`.
    pub cphi: f64,
}

impl EulerTrig {
    /// From `[ψ, θ, φ]`.
    #[inline]
    pub fn new(euler: &Vector3<f64>) -> Self {
        let (spsi, cpsi) = libm::sincos(euler[0]);
        let (sth, cth) = libm::sincos(euler[1]);
        let (sphi, cphi) = libm::sincos(euler[2]);
        Self {
            spsi,
            cpsi,
            sth,
            cth,
            sphi,
            cphi,
        }
    }

    /// The rotation matrix of eq. (5), body to inertial.
    #[inline]
    pub fn rotation(&self) -> Matrix3<f64> {
        let Self {
            spsi,
            cpsi,
            sth,
            cth,
            sphi,
            cphi,
        } = *self;
        Matrix3::new(
            cth * cpsi,
            sphi * sth * cpsi - cphi * spsi,
            cphi * sth * cpsi + sphi * spsi,
            cth * spsi,
            sphi * sth * spsi + cphi * cpsi,
            cphi * sth * spsi - sphi * cpsi,
            -sth,
            sphi * cth,
            cphi * cth,
        )
    }

    /// Third column of `R`, `R e3`: the inertial direction of the body z axis (thrust acts
    /// along `-R e3`, eq. 6).
    #[inline]
    pub fn body_z(&self) -> Vector3<f64> {
        Vector3::new(
            self.cphi * self.sth * self.cpsi + self.sphi * self.spsi,
            self.cphi * self.sth * self.spsi - self.sphi * self.cpsi,
            self.cphi * self.cth,
        )
    }

    /// Partial derivatives of `R e3` w.r.t. `ψ`, `θ`, `φ`, as the columns of a 3x3 matrix.
    #[inline]
    pub fn body_z_jacobian(&self) -> Matrix3<f64> {
        let Self {
            spsi,
            cpsi,
            sth,
            cth,
            sphi,
            cphi,
        } = *self;
        Matrix3::new(
            -cphi * sth * spsi + sphi * cpsi,
            cphi * cth * cpsi,
            -sphi * sth * cpsi + cphi * spsi,
            cphi * sth * cpsi + sphi * spsi,
            cphi * cth * spsi,
            -sphi * sth * spsi - cphi * cpsi,
            0.0,
            -cphi * sth,
            -sphi * cth,
        )
    }

    /// The Euler-rate map `E` with `[ψ', θ', φ'] = E Ω` (rows in the paper's angle order).
    #[inline]
    pub fn rate_map(&self) -> Matrix3<f64> {
        let inv_c = 1.0 / self.cth;
        let t = self.sth * inv_c;
        Matrix3::new(
            0.0,
            self.sphi * inv_c,
            self.cphi * inv_c,
            0.0,
            self.cphi,
            -self.sphi,
            1.0,
            self.sphi * t,
            self.cphi * t,
        )
    }

    /// Euler rates `[ψ', θ', φ']` for body rates `Ω = (p, q, r)`.
    #[inline]
    pub fn euler_rates(&self, omega: &Vector3<f64>) -> Vector3<f64> {
        let (p, q, r) = (omega[0], omega[1], omega[2]);
        let a = self.sphi * q + self.cphi * r;
        let inv_c = 1.0 / self.cth;
        Vector3::new(
            a * inv_c,
            self.cphi * q - self.sphi * r,
            p + a * self.sth * inv_c,
        )
    }

    /// Partial derivatives of the Euler rates w.r.t. `[ψ, θ, φ]` at fixed `Ω` (columns in that
    /// order).
    #[inline]
    pub fn euler_rates_angle_jacobian(&self, omega: &Vector3<f64>) -> Matrix3<f64> {
        let (q, r) = (omega[1], omega[2]);
        let a = self.sphi * q + self.cphi * r; // sφ q + cφ r
        let b = self.cphi * q - self.sphi * r; // ∂a/∂φ
        let inv_c = 1.0 / self.cth;
        let t = self.sth * inv_c;
        Matrix3::new(
            0.0,
            a * t * inv_c,
            b * inv_c,
            0.0,
            0.0,
            -a,
            0.0,
            a * inv_c * inv_c,
            b * t,
        )
    }
}

/// The rotation matrix `R` of eq. (5) for `[ψ, θ, φ]`, body to inertial (NED).
#[inline]
pub fn rotation(euler: &Vector3<f64>) -> Matrix3<f64> {
    EulerTrig::new(euler).rotation()
}

/// Euler rates `[ψ', θ', φ']` from `[ψ, θ, φ]` and body rates `Ω = (p, q, r)`.
///
/// Unbounded as `|θ| → 90°`: the plant's step checks the pitch limit before integrating
/// ([`crate::dynamics::PlantError::NearSingularity`]).
#[inline]
pub fn euler_rates(euler: &Vector3<f64>, omega: &Vector3<f64>) -> Vector3<f64> {
    EulerTrig::new(euler).euler_rates(omega)
}

/// The skew-symmetric matrix `sk(a)` with `sk(a) b = a × b` (eq. 3).
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}
