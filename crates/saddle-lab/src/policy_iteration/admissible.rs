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

use super::{Inadmissible, PiError};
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

/// The name, and for the central gain its design level: `central_hinf (γ_c = 4.5)`.
impl core::fmt::Display for InitialGain {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::CentralHinf { gamma } => write!(f, "{} (γ_c = {gamma:.6})", self.as_str()),
            _ => f.write_str(self.as_str()),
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
    let none = |reason| PiError::NoAdmissibleInitialGain { reason };
    let star = gamma_star(a, b, d, q, r).map_err(|e| none(Inadmissible::GammaStar(e)))?;
    if gamma.is_nan() || gamma <= star.gamma {
        return Err(none(Inadmissible::GammaNotAboveStar {
            gamma,
            star: star.gamma,
        }));
    }
    let gamma_c = 0.5 * (star.gamma + gamma);
    let central = gare(a, b, d, q, r, gamma_c)
        .map_err(|source| none(Inadmissible::CentralGare { gamma_c, source }))?;
    if is_admissible(a, b, d, q, r, gamma, &central.k) {
        Ok((central.k, InitialGain::CentralHinf { gamma: gamma_c }))
    } else {
        Err(none(Inadmissible::CentralNotAttenuating { gamma_c, gamma }))
    }
}

/// The linearisation at the origin of a nonlinear game `ẋ = f(x) + g(x)u + k(x)d` with state
/// cost `q`: `A = ∂f/∂x(0)` and `Q = ½ ∂²q/∂x²(0)` by central differences (step `1e-4`:
/// truncation `O(h²) ≈ 1e-8` relative, rounding `ε/h² ≈ 2e-8` for the Hessian), `B = g(0)`,
/// `D = k(0)`. The origin must be an equilibrium (`f(0) = 0`, as the games here are posed).
pub fn linearise(
    system: &dyn saddle_core::system::DynSystem,
    q: &dyn Fn(&[f64]) -> f64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (n, m, p) = (system.n(), system.m(), system.p());
    let h = 1e-4;
    let (mut f, mut g, mut k) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; n * p]);
    let mut a = DMatrix::zeros(n, n);
    let mut x = vec![0.0; n];
    for j in 0..n {
        x[j] = h;
        system.eval(&x, &mut f, &mut g, &mut k);
        let plus = f.clone();
        x[j] = -h;
        system.eval(&x, &mut f, &mut g, &mut k);
        for i in 0..n {
            a[(i, j)] = (plus[i] - f[i]) / (2.0 * h);
        }
        x[j] = 0.0;
    }
    system.eval(&x, &mut f, &mut g, &mut k);
    let b = DMatrix::from_column_slice(n, m, &g);
    let d = DMatrix::from_column_slice(n, p, &k);
    let mut qm = DMatrix::zeros(n, n);
    let at = |i: usize, si: f64, j: usize, sj: f64| {
        let mut x = vec![0.0; n];
        x[i] += si * h;
        x[j] += sj * h;
        q(&x)
    };
    for i in 0..n {
        for j in 0..n {
            let second = (at(i, 1.0, j, 1.0) - at(i, 1.0, j, -1.0) - at(i, -1.0, j, 1.0)
                + at(i, -1.0, j, -1.0))
                / (4.0 * h * h);
            qm[(i, j)] = 0.5 * second;
        }
    }
    let qm = (&qm + qm.transpose()) * 0.5;
    (a, b, d, qm)
}
