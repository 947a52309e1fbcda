//! The optimal attenuation level γ*: the smallest γ for which the GARE has a stabilizing
//! solution `P ⪰ 0` (the H∞ gain of the paper's §III, below eq. 14).
//!
//! Feasibility is monotone in γ (a larger γ weakens the adversary), so γ* is found by
//! bisection on "[`gare_with`] succeeds": first a bracket by doubling/halving from
//! [`GammaOptions::initial_gamma`], then halving the bracket until its width is at most
//! `relative_tolerance * γ_hi`. The reported γ* is the feasible end of the bracket.
//!
//! "Feasible" is what [`gare_with`] accepts, including its residual acceptance level
//! ([`RiccatiOptions::max_relative_residual`]); on a badly conditioned problem where the
//! solution just above γ* cannot be computed to that level, γ* comes out slightly high (the
//! conservative side). On the benchmark problems the bracket is the only error.

use nalgebra::DMatrix;

use super::gare::{check_game, gare_with};
use super::validate::{check_tolerance, InputError};
use super::{care_with, RiccatiError, RiccatiOptions, RiccatiSolution};

/// Tuning of [`gamma_star_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GammaOptions {
    /// Bisection stops when `γ_hi - γ_lo <= relative_tolerance * γ_hi` (default `1e-7`).
    pub relative_tolerance: f64,
    /// First γ tried when bracketing (default 1).
    pub initial_gamma: f64,
    /// Cap on GARE solves, bracketing included (default 400).
    pub max_evaluations: usize,
    /// Options of every GARE solve.
    pub riccati: RiccatiOptions,
}

impl Default for GammaOptions {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-7,
            initial_gamma: 1.0,
            max_evaluations: 400,
            riccati: RiccatiOptions::default(),
        }
    }
}

/// Result of the γ* search.
#[derive(Clone, Debug, PartialEq)]
pub struct GammaStar {
    /// γ*: the smallest feasible γ found (upper end of the final bracket).
    pub gamma: f64,
    /// Largest infeasible γ found (lower end of the final bracket; 0 when γ* = 0).
    pub lower: f64,
    /// Bisection steps (bracket halvings) taken.
    pub iterations: usize,
    /// GARE solves, bracketing included.
    pub evaluations: usize,
    /// The GARE solution at [`Self::gamma`] (the CARE solution when γ* = 0).
    pub solution: RiccatiSolution,
}

/// Below this γ (relative to the initial γ) the bracket search gives up looking for an
/// infeasible point and reports γ* = 0 up to that resolution.
const GAMMA_FLOOR: f64 = 1e-12;
/// Above this γ (relative to the initial γ) no feasible point means no solution at all.
const GAMMA_CEILING: f64 = 1e12;

/// γ* with default options; see [`gamma_star_with`].
pub fn gamma_star(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<GammaStar, RiccatiError> {
    gamma_star_with(a, b, d, q, r, &GammaOptions::default())
}

/// Finds γ*, the smallest γ with a stabilizing `P ⪰ 0` of the GARE, by bisection.
///
/// With no adversary (`D` empty or zero) γ* = 0 and the CARE solution is returned. Errors:
/// bad input, or no γ up to `1e12 · initial_gamma` is feasible (the CARE itself has no
/// stabilizing solution: the last solver error is returned), or `max_evaluations` reached.
pub fn gamma_star_with(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opts: &GammaOptions,
) -> Result<GammaStar, RiccatiError> {
    check_game(a, b, d, q, r)?;
    check_tolerance("relative_tolerance", opts.relative_tolerance)?;
    check_tolerance("initial_gamma", opts.initial_gamma)?;
    opts.riccati.validate()?;
    if d.iter().all(|v| *v == 0.0) {
        let solution = care_with(a, b, q, r, &opts.riccati)?;
        return Ok(GammaStar {
            gamma: 0.0,
            lower: 0.0,
            iterations: 0,
            evaluations: 1,
            solution,
        });
    }
    let mut evaluations = 0usize;
    let mut solve = |gamma: f64| -> Result<Result<RiccatiSolution, RiccatiError>, RiccatiError> {
        if evaluations >= opts.max_evaluations {
            return Err(InputError::InvalidOption {
                name: "max_evaluations",
                problem: "reached before the bisection met its tolerance",
            }
            .into());
        }
        evaluations += 1;
        match gare_with(a, b, d, q, r, gamma, &opts.riccati) {
            Ok(s) => Ok(Ok(s)),
            Err(RiccatiError::Input(e)) => Err(e.into()),
            Err(e) => Ok(Err(e)),
        }
    };

    // Bracket [lo, hi] with hi feasible and lo infeasible (or lo = 0).
    let g0 = opts.initial_gamma;
    let (mut lo, mut hi, mut best) = match solve(g0)? {
        Ok(sol) => {
            let (mut hi, mut best) = (g0, sol);
            loop {
                let g = hi * 0.5;
                if g < GAMMA_FLOOR * g0 {
                    break (0.0, hi, best);
                }
                match solve(g)? {
                    Ok(sol) => {
                        hi = g;
                        best = sol;
                    }
                    Err(_) => break (g, hi, best),
                }
            }
        }
        Err(mut last) => {
            let mut lo = g0;
            loop {
                let g = lo * 2.0;
                if g > GAMMA_CEILING * g0 {
                    return Err(last);
                }
                match solve(g)? {
                    Ok(sol) => break (lo, g, sol),
                    Err(e) => {
                        last = e;
                        lo = g;
                    }
                }
            }
        }
    };
    let mut iterations = 0;
    if lo == 0.0 {
        // Feasible down to the floor: γ* is 0 to the resolution searched.
        return Ok(GammaStar {
            gamma: hi,
            lower: 0.0,
            iterations,
            evaluations,
            solution: best,
        });
    }
    while hi - lo > opts.relative_tolerance * hi {
        let mid = 0.5 * (lo + hi);
        iterations += 1;
        match solve(mid)? {
            Ok(sol) => {
                hi = mid;
                best = sol;
            }
            Err(_) => lo = mid,
        }
    }
    Ok(GammaStar {
        gamma: hi,
        lower: lo,
        iterations,
        evaluations,
        solution: best,
    })
}
