//! The game algebraic Riccati equation (GARE), linear case of the HJI equation (22):
//! `A'P + PA + Q - P (B R⁻¹ B' - γ⁻² D D') P = 0`, and the generic solver for
//! `A'P + PA + Q - PSP = 0` with any symmetric `S` that the CARE shares.

use nalgebra::DMatrix;

use super::lyapunov::lyapunov;
use super::sign::{matrix_sign, norm1};
use super::spectrum::{eigenvalues, min_abs_real_part};
use super::validate::{
    check_positive_definite, check_positive_semidefinite, check_shape, check_symmetric,
    min_symmetric_eigenvalue, InputError,
};
use super::{RiccatiError, RiccatiOptions, RiccatiSolution};

/// Relative residual `‖A'P + PA + Q - PSP‖_F / (2‖PA‖_F + ‖PSP‖_F + ‖Q‖_F)`.
///
/// The denominator is the size of the terms that cancel, so the value is the backward error
/// in units of the data: `~1e-15` means `P` is exact to rounding.
pub fn riccati_residual(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let pa = p * a;
    let psp = p * s * p;
    let r = pa.transpose() + &pa + q - &psp;
    let scale = 2.0 * pa.norm() + psp.norm() + q.norm();
    if scale > 0.0 {
        r.norm() / scale
    } else {
        r.norm()
    }
}

/// Solves `A'P + PA + Q - PSP = 0` for the stabilizing `P ⪰ 0` (`A - SP` Hurwitz).
///
/// `S` and `Q` must be symmetric and `Q ⪰ 0`. The returned solution has empty gains `k`
/// and `l` (there is no `B`, `D` here); [`gare`](fn@super::gare) and [`care`](fn@super::care) fill
/// them in.
pub fn solve_riccati(
    a: &DMatrix<f64>,
    s: &DMatrix<f64>,
    q: &DMatrix<f64>,
    opts: &RiccatiOptions,
) -> Result<RiccatiSolution, RiccatiError> {
    opts.validate()?;
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    check_shape("S", s, n, n)?;
    check_symmetric("S", s)?;
    check_shape("Q", q, n, n)?;
    check_positive_semidefinite("Q", q)?;
    let s = (s + s.transpose()) * 0.5;
    let q = (q + q.transpose()) * 0.5;

    // Hamiltonian H = [[A, -S], [-Q, -A']].
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&s));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let h_norm = norm1(&h);
    // Early, explicit diagnosis of the imaginary-axis case. If the eigenvalues cannot be
    // computed (NaN), the sign iteration and the closed-loop test below still catch it.
    let min_re = if n == 0 {
        f64::INFINITY
    } else {
        min_abs_real_part(&h).unwrap_or(f64::NAN)
    };
    if min_re <= opts.imaginary_axis_tolerance * h_norm {
        return Err(RiccatiError::ImaginaryAxisEigenvalues {
            min_abs_real: min_re,
            norm: h_norm,
        });
    }

    // W = sign(H); the stable subspace [I; P] satisfies (W + I) [I; P] = 0, i.e.
    // [W12; W22 + I] P = -[W11 + I; W21]   (2n x n least squares, full column rank iff the
    // subspace is a graph).
    let sign = matrix_sign(&h, opts.sign_tolerance, opts.max_sign_iterations).ok_or(
        RiccatiError::SignNotConverged {
            iterations: 0,
            last_change: f64::INFINITY,
        },
    )?;
    if !sign.converged {
        return Err(RiccatiError::SignNotConverged {
            iterations: sign.iterations,
            last_change: sign.last_change,
        });
    }
    let w = &sign.sign;
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&w.view((n, n), (n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-w.view((0, 0), (n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    for i in 0..n {
        lhs[(n + i, i)] += 1.0;
        rhs[(i, i)] -= 1.0;
    }
    let mut p = if n == 0 {
        DMatrix::zeros(0, 0)
    } else {
        let svd = lhs.svd(true, true);
        let smax = svd.singular_values.max();
        let smin = svd.singular_values.min();
        let rcond = if smax > 0.0 { smin / smax } else { 0.0 };
        // Below ~1e3 eps the graph basis has no reliable digits at all.
        if rcond.is_nan() || rcond <= 1e3 * f64::EPSILON {
            return Err(RiccatiError::SingularSubspace { rcond });
        }
        svd.solve(&rhs, 0.0)
            .map_err(|_| RiccatiError::SingularSubspace { rcond })?
    };
    p = (&p + p.transpose()) * 0.5;

    // Newton polishing in defect-correction form: with R(P) = A'P + PA + Q - PSP,
    // (A - SP_k)' Δ + Δ (A - SP_k) + R(P_k) = 0, P_{k+1} = P_k + Δ. Mathematically the same
    // step as Kleinman's (A - SP_k)'P_{k+1} + P_{k+1}(A - SP_k) + Q + P_k S P_k = 0, but the
    // Lyapunov solve's relative error in this form hits the small correction Δ, not all of P,
    // so the residual goes down to rounding level even for ill-conditioned closed loops.
    let mut res = riccati_residual(a, &s, &q, &p);
    let mut newton_steps = 0;
    for _ in 0..opts.max_newton_steps {
        if res <= 4.0 * f64::EPSILON {
            break;
        }
        let acl = a - &s * &p;
        let pa = &p * a;
        let defect = pa.transpose() + &pa + &q - &p * &s * &p;
        let Ok(delta) = lyapunov(&acl, &defect) else {
            break;
        };
        let next = &p + delta;
        let next = (&next + next.transpose()) * 0.5;
        let next_res = riccati_residual(a, &s, &q, &next);
        if next_res.is_nan() || next_res >= res {
            break;
        }
        p = next;
        res = next_res;
        newton_steps += 1;
    }

    if res.is_nan() || res > opts.max_relative_residual {
        return Err(RiccatiError::Inaccurate {
            relative_residual: res,
            accepted: opts.max_relative_residual,
        });
    }
    let closed_loop = a - &s * &p;
    let ev = eigenvalues(&closed_loop).ok_or(RiccatiError::EigenvalueFailure)?;
    let abscissa = ev.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
    if n > 0 && (abscissa.is_nan() || abscissa >= 0.0) {
        return Err(RiccatiError::NotStabilizing {
            spectral_abscissa: abscissa,
        });
    }
    let lmin = min_symmetric_eigenvalue(&p);
    let pnorm = p.iter().map(|v| v.abs()).fold(0.0, f64::max) * n as f64;
    if lmin < -opts.psd_tolerance * pnorm.max(1.0) {
        return Err(RiccatiError::SolutionIndefinite {
            min_eigenvalue: lmin,
        });
    }
    Ok(RiccatiSolution {
        k: DMatrix::zeros(0, n),
        l: DMatrix::zeros(0, n),
        p,
        closed_loop,
        closed_loop_eigenvalues: ev,
        relative_residual: res,
        sign_iterations: sign.iterations,
        newton_steps,
        hamiltonian_min_abs_real: min_re,
    })
}

/// Checks the shapes of a game `(A, B, D, Q, R)` and returns `(n, m, p)`.
pub(crate) fn check_game(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(usize, usize, usize), InputError> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    let m = b.ncols();
    check_shape("B", b, n, m)?;
    let pd = d.ncols();
    check_shape("D", d, n, pd)?;
    check_shape("Q", q, n, n)?;
    check_positive_semidefinite("Q", q)?;
    check_shape("R", r, m, m)?;
    check_positive_definite("R", r)?;
    Ok((n, m, pd))
}

/// `B R⁻¹ B'` and `R⁻¹ B'` for a validated positive definite `R`.
pub(crate) fn input_weights(
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), InputError> {
    let sym = (r + r.transpose()) * 0.5;
    let chol = sym.cholesky().ok_or(InputError::NotPositiveDefinite {
        matrix: "R",
        min_eigenvalue: min_symmetric_eigenvalue(r),
    })?;
    let rinv_bt = chol.solve(&b.transpose());
    let s = b * &rinv_bt;
    Ok(((&s + s.transpose()) * 0.5, rinv_bt))
}

/// The GARE's stabilizing solution with default options; see [`gare_with`].
pub fn gare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
) -> Result<RiccatiSolution, RiccatiError> {
    gare_with(a, b, d, q, r, gamma, &RiccatiOptions::default())
}

/// Solves `A'P + PA + Q - P (B R⁻¹ B' - γ⁻² D D') P = 0` for the stabilizing `P ⪰ 0`.
///
/// Shapes: `A` `n x n`, `B` `n x m`, `D` `n x p` (`p = 0` gives the CARE), `Q` `n x n`
/// symmetric `⪰ 0`, `R` `m x m` symmetric `≻ 0`; `γ > 0`. An error that is not
/// [`RiccatiError::Input`] means no stabilizing `P ⪰ 0` was found: for a stabilizable,
/// detectable problem that is γ below [`gamma_star`](super::gamma_star).
#[allow(clippy::too_many_arguments)]
pub fn gare_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
    opts: &RiccatiOptions,
) -> Result<RiccatiSolution, RiccatiError> {
    check_game(a, b, d, q, r)?;
    if !(gamma.is_finite() && gamma > 0.0) {
        return Err(InputError::InvalidGamma { gamma }.into());
    }
    let (sb, rinv_bt) = input_weights(b, r)?;
    let g2 = 1.0 / (gamma * gamma);
    let s = sb - d * d.transpose() * g2;
    let mut sol = solve_riccati(a, &s, q, opts)?;
    sol.k = &rinv_bt * &sol.p;
    sol.l = d.transpose() * &sol.p * g2;
    Ok(sol)
}
