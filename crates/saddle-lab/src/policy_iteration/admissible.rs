//! An admissible initial operator gain for the linear Algorithm 1, found without the user.
//!
//! The nested iteration needs more of `K₀` than stability. Its inner loop is policy
//! iteration for the adversary against the fixed `u_o = -K₀x`, and that maximisation has a
//! finite value only when the closed loop `A - BK₀` attenuates below `γ`: the H∞ norm from
//! `d` to `z = (Q + K₀ᵀRK₀)^{1/2} x` under `ẋ = (A - BK₀)x + Dd` must be below `γ`. Otherwise
//! the adversary's iterates destabilise the loop ("lost stability at outer 0, inner 2", on an
//! open loop that is stable but whose own gain is above `γ`).
//!
//! The test is exact, by the bounded-real lemma: the norm is below `γ` if and only if
//! `A - BK₀` is Hurwitz and `A_kᵀX + XA_k + Q_k + γ⁻² XDDᵀX = 0` has a stabilizing solution
//! (`A_k + γ⁻²DDᵀX` Hurwitz), which is the inner game's value. Candidates, in order:
//! 1. `K₀ = 0`, when the open loop is already admissible (no design at all);
//! 2. the LQR gain of the CARE with the game's `Q`, `R` (ignores the adversary);
//! 3. the central H∞ gain of the GARE at `γ_c = (γ* + γ)/2`, which attenuates below
//!    `γ_c < γ` by construction, but is not the answer at `γ` (the iteration still works).
//!
//! Every candidate is checked by the same test before it is used.

use nalgebra::DMatrix;

use super::PiError;
use crate::riccati::{care, gamma_star, gare, solve_riccati, spectral_abscissa, RiccatiOptions};

/// Where the initial gain of [`admissible_initial_gain`] came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InitialGain {
    /// The open loop: `K₀ = 0`.
    Zero,
    /// The CARE's LQR gain `R⁻¹BᵀX`.
    Lqr,
    /// The GARE's central gain at `gamma` (between γ* and the game's γ).
    CentralHinf {
        /// The design level `γ_c`.
        gamma: f64,
    },
}

impl InitialGain {
    /// `"zero"`, `"lqr"` or `"central_hinf"`, as `saddle solve` reports it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Zero => "zero",
            Self::Lqr => "lqr",
            Self::CentralHinf { .. } => "central_hinf",
        }
    }
}

/// True when `u = -Kx` is admissible for the game at `gamma`: `A - BK` Hurwitz and its H∞
/// norm from `d` to `(Q + KᵀRK)^{1/2} x` below `gamma` (bounded-real lemma; module docs).
/// Without an adversary (`D` has no columns or is zero) stability alone.
pub fn is_admissible(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
    k: &DMatrix<f64>,
) -> bool {
    let acl = a - b * k;
    if !spectral_abscissa(&acl).is_some_and(|s| s < 0.0) {
        return false;
    }
    if d.ncols() == 0 || d.iter().all(|v| *v == 0.0) {
        return true;
    }
    let qk = q + k.transpose() * r * k;
    let qk = (&qk + qk.transpose()) * 0.5;
    let s = -(d * d.transpose()) / (gamma * gamma);
    solve_riccati(&acl, &s, &qk, &RiccatiOptions::default()).is_ok()
}

/// An admissible initial gain for [`linear_policy_iteration`](super::linear_policy_iteration)
/// (module docs), and where it came from. Errors: no candidate is admissible (γ at or below
/// γ*, or the CARE/GARE have no stabilizing solution).
pub fn admissible_initial_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
) -> Result<(DMatrix<f64>, InitialGain), PiError> {
    let (n, m) = (a.nrows(), b.ncols());
    let zero = DMatrix::zeros(m, n);
    if is_admissible(a, b, d, q, r, gamma, &zero) {
        return Ok((zero, InitialGain::Zero));
    }
    if let Ok(lqr) = care(a, b, q, r) {
        if is_admissible(a, b, d, q, r, gamma, &lqr.k) {
            return Ok((lqr.k, InitialGain::Lqr));
        }
    }
    let star = gamma_star(a, b, d, q, r).map_err(|e| PiError::NoAdmissibleInitialGain {
        reason: format!("γ* not found: {e}"),
    })?;
    if gamma.is_nan() || gamma <= star.gamma {
        return Err(PiError::NoAdmissibleInitialGain {
            reason: format!("γ = {gamma} is not above γ* = {:.6e}", star.gamma),
        });
    }
    let gamma_c = 0.5 * (star.gamma + gamma);
    let central = gare(a, b, d, q, r, gamma_c).map_err(|e| PiError::NoAdmissibleInitialGain {
        reason: format!("GARE at γ_c = {gamma_c:.6e}: {e}"),
    })?;
    if is_admissible(a, b, d, q, r, gamma, &central.k) {
        Ok((central.k, InitialGain::CentralHinf { gamma: gamma_c }))
    } else {
        Err(PiError::NoAdmissibleInitialGain {
            reason: format!(
                "the central H∞ gain at γ_c = {gamma_c:.6e} does not attenuate below γ = {gamma}"
            ),
        })
    }
}
