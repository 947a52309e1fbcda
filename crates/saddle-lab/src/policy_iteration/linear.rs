//! Algorithm 1 for a linear game `x' = Ax + Bu + Dd`, `Q(x) = x'Qx`, `R_s(u) = u'Ru`.
//!
//! With `u_o = -K x`, `u_a = L x` and `C(x) = x'Px`, eq. (23) is the Lyapunov equation
//!
//! ```text
//!   (A - BK + DL)' P + P (A - BK + DL) + Q + K'RK - γ² L'L = 0
//! ```
//!
//! and the updates (24)-(25) are `L = γ⁻² D'P`, `K = R⁻¹B'P`. The outer loop is Newton's
//! method on the GARE (Kleinman for `D = 0`), so from a stabilizing `K₀` and γ > γ* it
//! converges quadratically to the stabilizing GARE solution.

use nalgebra::DMatrix;

use super::{PiError, PiStatus};
use crate::riccati::gare::{check_game, input_weights};
use crate::riccati::validate::check_tolerance;
use crate::riccati::{lyapunov, spectral_abscissa, InputError};

/// Tuning of [`linear_policy_iteration`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearPiOptions {
    /// ε₀: stop when `max |P_{j+1} - P_j| <= tolerance · max(1, max |P_{j+1}|)` between
    /// outer iterations (default `1e-10`). Relative above `‖P‖ = 1`, so a game with a large
    /// value is not asked for changes below its rounding level: a random 4-state game with
    /// γ* = 36 and `max |P| = 1.4e4` has its Lyapunov solves' rounding floor at 1e-11
    /// relative. Newton's quadratic convergence makes the loose stop cheap: the iterate after
    /// a change of 1e-10 is at the floor.
    pub tolerance: f64,
    /// The inner loop stops when `max |P⁽ⁱ⁾ - P⁽ⁱ⁻¹⁾| <= inner_tolerance · max(1, max |P⁽ⁱ⁾|)`
    /// (default `1e-10`, for the same reason).
    pub inner_tolerance: f64,
    /// Cap on outer iterations (default 50; Newton needs < 15).
    pub max_outer: usize,
    /// Cap on inner iterations per outer one (default 100).
    pub max_inner: usize,
}

impl Default for LinearPiOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            inner_tolerance: 1e-10,
            max_outer: 50,
            max_inner: 100,
        }
    }
}

/// Result of the linear policy iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearPiResult {
    /// Final value matrix `P` (`C(x) = x'Px`).
    pub p: DMatrix<f64>,
    /// Final operator gain `K = R⁻¹B'P` (`u_o = -Kx`).
    pub k: DMatrix<f64>,
    /// Final adversary gain `L = γ⁻²D'P` (`u_a = Lx`).
    pub l: DMatrix<f64>,
    /// How the iteration ended.
    pub status: PiStatus,
    /// Outer iterations run (policy evaluations of the operator).
    pub outer_iterations: usize,
    /// Inner iterations run in each outer iteration.
    pub inner_iterations: Vec<usize>,
    /// Outer changes `max |P_{j+1} - P_j|`, one per outer iteration.
    pub changes: Vec<f64>,
}

/// Runs Algorithm 1 on a linear game from the stabilizing operator gain `k0` (`m x n`).
///
/// `D` may have zero columns (single player: the inner loop is one evaluation, and this is
/// Kleinman's iteration for the CARE). Errors: bad input, or `A - B K₀` not Hurwitz.
#[allow(clippy::too_many_arguments)]
pub fn linear_policy_iteration(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
    k0: &DMatrix<f64>,
    opts: &LinearPiOptions,
) -> Result<LinearPiResult, PiError> {
    let (n, m, p) = check_game(a, b, d, q, r)?;
    crate::riccati::validate::check_shape("K0", k0, m, n)?;
    check_tolerance("tolerance", opts.tolerance)?;
    check_tolerance("inner_tolerance", opts.inner_tolerance)?;
    if p > 0 && !(gamma.is_finite() && gamma > 0.0) {
        return Err(InputError::InvalidGamma { gamma }.into());
    }
    if opts.max_outer == 0 || opts.max_inner == 0 {
        return Err(InputError::InvalidOption {
            name: if opts.max_outer == 0 {
                "max_outer"
            } else {
                "max_inner"
            },
            problem: "must be at least 1",
        }
        .into());
    }
    let abk = a - b * k0;
    match spectral_abscissa(&abk) {
        Some(s) if s < 0.0 => {}
        s => {
            return Err(PiError::InitialGainNotStabilizing {
                spectral_abscissa: s.unwrap_or(f64::NAN),
            })
        }
    }
    let (_, rinv_bt) = input_weights(b, r)?;
    let g2 = if p > 0 { gamma * gamma } else { 1.0 };

    let mut k = k0.clone();
    let mut l = DMatrix::<f64>::zeros(p, n);
    let mut p_outer: Option<DMatrix<f64>> = None;
    let mut p_last = DMatrix::<f64>::zeros(n, n);
    let mut inner_iterations = Vec::new();
    let mut changes = Vec::new();
    let mut status = PiStatus::MaxIterations {
        last_change: f64::INFINITY,
    };
    'outer: for j in 0..opts.max_outer {
        // Inner loop: adversary from u_a⁽⁰⁾ = 0.
        l.fill(0.0);
        let mut p_inner: Option<DMatrix<f64>> = None;
        let mut inner = 0;
        let mut inner_change = f64::INFINITY;
        for i in 0..opts.max_inner {
            inner = i + 1;
            let acl = a - b * &k + d * &l;
            match spectral_abscissa(&acl) {
                Some(s) if s < 0.0 => {}
                s => {
                    status = PiStatus::LostStability {
                        outer: j,
                        inner: i,
                        diagnostic: s.unwrap_or(f64::NAN),
                    };
                    inner_iterations.push(inner);
                    break 'outer;
                }
            }
            // eq. (23): (A-BK+DL)'P + P(A-BK+DL) + Q + K'RK - γ²L'L = 0.
            let rhs = q + k.transpose() * r * &k - l.transpose() * &l * g2;
            let Ok(pi) = lyapunov(&acl, &rhs) else {
                status = PiStatus::LostStability {
                    outer: j,
                    inner: i,
                    diagnostic: f64::NAN,
                };
                inner_iterations.push(inner);
                break 'outer;
            };
            l = d.transpose() * &pi / g2; // eq. (24)
            let change = p_inner
                .as_ref()
                .map_or(f64::INFINITY, |prev| (&pi - prev).amax());
            p_last = pi.clone();
            p_inner = Some(pi);
            inner_change = change;
            if p == 0 || change <= opts.inner_tolerance * p_last.amax().max(1.0) {
                break;
            }
        }
        // A capped inner loop: its value is not the evaluated saddle for this operator.
        let inner_capped = p > 0 && inner_change > opts.inner_tolerance * p_last.amax().max(1.0);
        inner_iterations.push(inner);
        let pj = p_inner.expect("inner loop runs at least once");
        k = &rinv_bt * &pj; // eq. (25), unsaturated
        let change = p_outer
            .as_ref()
            .map_or(f64::INFINITY, |prev| (&pj - prev).amax());
        changes.push(change);
        let scale = pj.amax().max(1.0);
        p_outer = Some(pj);
        if change <= opts.tolerance * scale {
            status = if inner_capped {
                PiStatus::MaxIterations {
                    last_change: inner_change,
                }
            } else {
                PiStatus::Converged
            };
            break;
        }
        status = PiStatus::MaxIterations {
            last_change: change,
        };
    }
    let p_final = p_outer.unwrap_or(p_last);
    let k_final = &rinv_bt * &p_final;
    let l_final = d.transpose() * &p_final / g2;
    Ok(LinearPiResult {
        p: p_final,
        k: k_final,
        l: l_final,
        status,
        outer_iterations: inner_iterations.len(),
        inner_iterations,
        changes,
    })
}
