//! A value term in the kinematic states: one feature that changes `V̂` far from the
//! reference and leaves the critic's greedy pair exactly as it is.
//!
//! The greedy operator (eq. 25) and adversary (eq. 24) read the critic only through
//! `gᵀ∇V̂` and `kᵀ∇V̂`. In a mechanical system written as `[position; attitude; velocity;
//! rate]` the first blocks obey kinematics (`ξ̇ = v`, `η̇ = W(η)Ω` for the quadrotor, eq. 4),
//! so the rows of `g` and `k` for them are zero, whatever the state and the reference. A
//! term `ψ(x)` of those leading `k` coordinates therefore adds nothing to `gᵀ∇V̂` or
//! `kᵀ∇V̂`: `V̂ + ψ` has the same saddle pair as `V̂`. Fitted to that pair's returns, it
//! makes `V̂ + ψ` closer to the pair's value, a step of policy evaluation that policy
//! improvement (eqs 24-25) leaves where it is.
//!
//! The form is a log-quadratic return model, gated off about the reference:
//!
//! ```text
//!   ψ(x) = γ(s) exp(c + bᵀz + zᵀAz + a ln(ρ² + δ²)),
//!   zᵢ = xᵢ/ℓᵢ (i < k),   ρ² = Σ_{i<r} zᵢ²,   s = |z|²/δ²,   γ(s) = s²/(1 + s²),
//! ```
//!
//! with `A` symmetric (its upper triangle stored). The power of `ρ` (the first `r`
//! coordinates, the position errors) carries the growth of a return with the distance to
//! come back, the exponential its shape over the box. `γ = O(|x|⁴)` makes `ψ` flat to third
//! order at the reference, so the Hessian of `V̂ + ψ` there, and the linearised game learned
//! there, are `V̂`'s; far out `γ → 1`. `ψ > 0` away from the reference. The exponent is a
//! fitted model of a box: far outside it a positive-definite `A` grows without bound, and
//! `ψ` overflows to `+∞` once the exponent passes about 709.

use super::{is_kept_part, kept_part, mark_part, Basis, BasisError};
use crate::math::Real;

/// Most kinematic coordinates a [`KinematicValue`] reads.
pub const MAX_KINEMATIC: usize = 8;

/// Number of exponent coefficients for `k` kinematic coordinates: `c`, `b` (`k`), the upper
/// triangle of `A` (`k (k + 1) / 2`, row by row) and `a`.
pub const fn kinematic_coefficients(k: usize) -> usize {
    2 + k + k * (k + 1) / 2
}

const MAX_COEFFICIENTS: usize = kinematic_coefficients(MAX_KINEMATIC);

/// The one-feature basis `ψ(x)` of the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicValue {
    n: usize,
    k: usize,
    radial: usize,
    scales: [Real; MAX_KINEMATIC],
    gate: Real,
    coefficients: [Real; MAX_COEFFICIENTS],
}

impl KinematicValue {
    /// `ψ` on states of dimension `n`, reading the first `scales.len()` of them (`k`, at most
    /// [`MAX_KINEMATIC`] and at most `n`), scaled by `scales` (each finite and `> 0`); the
    /// first `radial` (`1 ..= k`) form `ρ`; gate radius `gate` (`δ`, finite and `> 0`, in
    /// scaled units); `coefficients` of length [`kinematic_coefficients`]`(k)`, finite.
    pub fn new(
        n: usize,
        scales: &[Real],
        radial: usize,
        gate: Real,
        coefficients: &[Real],
    ) -> Result<Self, BasisError> {
        let k = scales.len();
        if n == 0 {
            return Err(BasisError::ZeroDim);
        }
        if k == 0 || k > MAX_KINEMATIC.min(n) {
            return Err(BasisError::Dimension {
                what: "the kinematic coordinates",
                got: k,
                expected: MAX_KINEMATIC.min(n),
            });
        }
        if radial == 0 || radial > k {
            return Err(BasisError::Dimension {
                what: "the radial coordinates",
                got: radial,
                expected: k,
            });
        }
        if coefficients.len() != kinematic_coefficients(k) {
            return Err(BasisError::Dimension {
                what: "the exponent coefficients",
                got: coefficients.len(),
                expected: kinematic_coefficients(k),
            });
        }
        let bad = |v: Real| !v.is_finite() || v <= 0.0;
        if let Some(i) = scales.iter().position(|&v| bad(v)) {
            return Err(BasisError::KinematicParameter {
                what: "scale",
                index: i,
            });
        }
        if bad(gate) {
            return Err(BasisError::KinematicParameter {
                what: "gate radius",
                index: 0,
            });
        }
        if let Some(i) = coefficients.iter().position(|v| !v.is_finite()) {
            return Err(BasisError::KinematicParameter {
                what: "exponent coefficient",
                index: i,
            });
        }
        let mut s = [1.0; MAX_KINEMATIC];
        s[..k].copy_from_slice(scales);
        let mut c = [0.0; MAX_COEFFICIENTS];
        c[..coefficients.len()].copy_from_slice(coefficients);
        Ok(Self {
            n,
            k,
            radial,
            scales: s,
            gate,
            coefficients: c,
        })
    }

    /// The scales `ℓ` (length `k`).
    pub fn scales(&self) -> &[Real] {
        &self.scales[..self.k]
    }

    /// The number of radial coordinates `r`.
    pub fn radial(&self) -> usize {
        self.radial
    }

    /// The gate radius `δ`.
    pub fn gate(&self) -> Real {
        self.gate
    }

    /// The exponent coefficients `[c, b, A (upper, by rows), a]`.
    pub fn coefficients(&self) -> &[Real] {
        &self.coefficients[..kinematic_coefficients(self.k)]
    }

    /// The exponent's regressors at `x`: `[1, z, zᵢzⱼ (i <= j, by rows), ln(ρ² + δ²)]`, of
    /// length [`kinematic_coefficients`]`(k)`, so that the exponent is their dot product with
    /// the coefficients (a fit of `ln ψ - ln γ` is linear in them); and the gate `γ(s)`.
    pub fn regressors(&self, x: &[Real], out: &mut [Real]) -> Real {
        let z = self.scaled(x);
        let k = self.k;
        out[0] = 1.0;
        out[1..=k].copy_from_slice(&z[..k]);
        let mut o = k + 1;
        for i in 0..k {
            for j in i..k {
                out[o] = z[i] * z[j];
                o += 1;
            }
        }
        out[o] = libm::log(self.rho2(&z) + self.gate * self.gate);
        self.gate_of(&z).0
    }

    fn scaled(&self, x: &[Real]) -> [Real; MAX_KINEMATIC] {
        core::array::from_fn(|i| {
            if i < self.k {
                x[i] / self.scales[i]
            } else {
                0.0
            }
        })
    }

    fn rho2(&self, z: &[Real; MAX_KINEMATIC]) -> Real {
        z[..self.radial].iter().map(|v| v * v).sum()
    }

    /// `γ(s)` and `dγ/ds`.
    fn gate_of(&self, z: &[Real; MAX_KINEMATIC]) -> (Real, Real) {
        let s = z[..self.k].iter().map(|v| v * v).sum::<Real>() / (self.gate * self.gate);
        let d = 1.0 + s * s;
        (s * s / d, 2.0 * s / (d * d))
    }

    /// The exponent `q(z)`.
    fn exponent(&self, z: &[Real; MAX_KINEMATIC]) -> Real {
        let (k, c) = (self.k, &self.coefficients);
        let mut q = c[0];
        for i in 0..k {
            q += c[1 + i] * z[i];
        }
        let mut o = k + 1;
        for i in 0..k {
            for j in i..k {
                q += c[o] * z[i] * z[j];
                o += 1;
            }
        }
        q + c[o] * libm::log(self.rho2(z) + self.gate * self.gate)
    }

    /// `∇ψ(x)`, from a marked stored point's scratch ([`Basis::mark_kept`]) when it holds
    /// the same kinematic coordinates (every bit), else computed (and kept, when marked).
    /// The kept gradient is the computed one, so the products agree bit for bit.
    fn gradient_kept(&self, x: &[Real], scratch: &mut [Real]) -> [Real; MAX_KINEMATIC] {
        let k = self.k;
        if !is_kept_part(scratch, 2 + 2 * k) {
            return self.value_and_gradient(x).1;
        }
        let (gs, current) = kept_part(scratch, &x[..k], k);
        if !current {
            gs.copy_from_slice(&self.value_and_gradient(x).1[..k]);
        }
        let mut grad = [0.0; MAX_KINEMATIC];
        grad[..k].copy_from_slice(gs);
        grad
    }

    /// `ψ(x)` and `∂ψ/∂xᵢ` for the `k` kinematic coordinates (the rest are zero).
    fn value_and_gradient(&self, x: &[Real]) -> (Real, [Real; MAX_KINEMATIC]) {
        let z = self.scaled(x);
        let (k, c) = (self.k, &self.coefficients);
        let (g, dg) = self.gate_of(&z);
        let e = libm::exp(self.exponent(&z));
        // ∂q/∂zᵢ: b, the symmetric quadratic, the radial logarithm.
        let mut dq = [0.0; MAX_KINEMATIC];
        dq[..k].copy_from_slice(&c[1..=k]);
        let mut o = k + 1;
        for i in 0..k {
            for j in i..k {
                dq[i] += c[o] * z[j];
                dq[j] += c[o] * z[i];
                o += 1;
            }
        }
        let a = c[o] * 2.0 / (self.rho2(&z) + self.gate * self.gate);
        for (d, zi) in dq[..self.radial].iter_mut().zip(&z) {
            *d += a * zi;
        }
        let ds = 2.0 / (self.gate * self.gate);
        let grad = core::array::from_fn(|i| {
            if i < k {
                e * (dg * ds * z[i] + g * dq[i]) / self.scales[i]
            } else {
                0.0
            }
        });
        (g * e, grad)
    }
}

impl Basis for KinematicValue {
    fn dim(&self) -> usize {
        self.n
    }

    fn len(&self) -> usize {
        1
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let z = self.scaled(x);
        phi[0] = self.gate_of(&z).0 * libm::exp(self.exponent(&z));
    }

    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let (_, grad) = self.value_and_gradient(x);
        jac[..self.n].fill(0.0);
        jac[..self.k].copy_from_slice(&grad[..self.k]);
    }

    fn write_name(&self, _i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        out.write_str("kinematic_value")
    }

    /// None: the products work on the `k` kinematic coordinates in stack arrays.
    fn scratch_len(&self) -> usize {
        0
    }

    /// The mark, whether the rest is current, the `k` kinematic coordinates and `∇ψ` there:
    /// at a stored point the products then need no `exp` or `log`.
    fn kept_scratch_len(&self) -> usize {
        2 + 2 * self.k
    }

    fn mark_kept(&self, scratch: &mut [Real]) {
        mark_part(scratch);
    }

    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let grad = self.gradient_kept(x, scratch);
        out[..self.n].fill(0.0);
        for (o, g) in out[..self.k].iter_mut().zip(&grad) {
            *o = w[0] * g;
        }
    }

    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let grad = self.gradient_kept(x, scratch);
        out[0] = grad[..self.k].iter().zip(v).map(|(g, vi)| g * vi).sum();
    }
}
