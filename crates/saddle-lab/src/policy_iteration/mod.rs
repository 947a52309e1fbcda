//! Offline nested policy iteration for the zero-sum game, Algorithm 1 (eqs 23-25).
//!
//! ```text
//!   u_o⁽⁰⁾ stabilizing
//!   for j = 0, 1, ...                         outer loop: operator (minimiser)
//!       u_a⁽⁰⁾ = 0
//!       for i = 0, 1, ...                     inner loop: adversary (maximiser)
//!           solve eq. (23) for C_j⁽ⁱ⁾:  0 = Q + ∇Cᵀ(f + g u_o⁽ʲ⁾ + k u_a⁽ⁱ⁾) + R_s(u_o⁽ʲ⁾) - γ²|u_a⁽ⁱ⁾|²
//!           u_a⁽ⁱ⁺¹⁾ = (1/2γ²) kᵀ ∇C_j⁽ⁱ⁾                                    eq. (24)
//!       C_{j+1} = C_j⁽ⁱ⁾ on inner convergence
//!       u_o⁽ʲ⁺¹⁾ = -sat(½ R⁻¹ gᵀ ∇C_{j+1})                                eq. (25)
//!   stop when the value changes by at most ε₀ between outer iterations
//! ```
//!
//! [`linear`]: the LQ case, where each evaluation (23) is a Lyapunov equation and the
//! iteration converges to the GARE solution. [`nonlinear`]: the value approximated by a
//! critic basis, each evaluation a least-squares fit of (23) over sampled states.
//!
//! ```
//! use saddle_core::basis::QuadraticBasis;
//! use saddle_core::saturation::{SaturatedCost, Saturation};
//! use saddle_core::system::DynSystem;
//! use saddle_lab::policy_iteration::*;
//!
//! /// DESIGN.md §5 problem 3: V* = 0.5 x1² + x2².
//! struct Vl2010;
//! impl DynSystem for Vl2010 {
//!     fn n(&self) -> usize { 2 }
//!     fn m(&self) -> usize { 1 }
//!     fn p(&self) -> usize { 0 }
//!     fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], _k: &mut [f64]) {
//!         let c = (2.0 * x[0]).cos() + 2.0;
//!         f[0] = -x[0] + x[1];
//!         f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
//!         g[0] = 0.0;
//!         g[1] = c;
//!     }
//! }
//! let basis = QuadraticBasis::new(2);
//! let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
//! let q = |x: &[f64]| x[0] * x[0] + x[1] * x[1];
//! let prob = NonlinearPiProblem { system: &Vl2010, basis: &basis, q: &q, cost: &cost, gamma: 0.0, adversary_bound: None };
//! let samples = Samples::Box { lower: vec![-1.0; 2], upper: vec![1.0; 2], count: 100, seed: 0 };
//! let res = nonlinear_policy_iteration(
//!     &prob, InitialPolicy::Weights(&[0.0, 0.0, 1.5]), &samples, &NonlinearPiOptions::default())?;
//! assert_eq!(res.status, PiStatus::Converged);
//! assert!((res.weights[0] - 0.5).abs() < 1e-8 && (res.weights[2] - 1.0).abs() < 1e-8);
//! # Ok::<(), PiError>(())
//! ```
//!
//! Not converging is a numerical outcome reported as a [`PiStatus`], not an error; errors
//! are bad input and an initial policy that is not stabilizing.

pub mod admissible;
pub mod linear;
pub mod nonlinear;

pub use admissible::{admissible_initial_gain, is_admissible, linearise, InitialGain};
pub use linear::{linear_policy_iteration, LinearPiOptions, LinearPiResult};
pub use nonlinear::{
    nonlinear_policy_iteration, BellmanForm, HorizonIntegrator, InitialPolicy, NonlinearPiOptions,
    NonlinearPiProblem, NonlinearPiResult, PolicyCheck, Samples, StabilityCheck,
};

use crate::riccati::InputError;

/// How a policy iteration ended.
#[derive(Clone, Debug, PartialEq)]
pub enum PiStatus {
    /// The outer change fell to the tolerance ε₀.
    Converged,
    /// The outer iteration cap was hit, or the outer loop met ε₀ while the last inner
    /// (adversary) loop was stopped by its cap; the result is the last iterate.
    MaxIterations {
        /// Last change of the value (max-abs over `P` entries or weights): the outer change,
        /// or the last inner change when the inner loop was capped.
        last_change: f64,
    },
    /// A policy evaluated along the way was not stabilizing (γ too small for this start,
    /// or a poor basis), so its value (23) is meaningless; the result is the last good
    /// iterate.
    LostStability {
        /// Outer iteration `j` at which it happened.
        outer: usize,
        /// Inner iteration `i` at which it happened.
        inner: usize,
        /// Diagnostic: for the linear PI the closed-loop spectral abscissa; for the nonlinear
        /// PI the smallest value `C(x)/|x|²` over the samples (not positive) under
        /// [`PolicyCheck::PositiveValue`], or the failing trajectory's `|x(T)|/|x(0)|`
        /// (above the test's ratio) under [`PolicyCheck::Horizon`].
        diagnostic: f64,
    },
}

/// Why [`admissible_initial_gain`] found no gain.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Inadmissible {
    /// The smallest attainable attenuation `γ*` could not be computed.
    #[error("γ* not found: {0}")]
    GammaStar(#[source] crate::riccati::RiccatiError),
    /// `γ` does not exceed `γ*`: no gain attenuates below it.
    #[error("γ = {gamma} is not above γ* = {star:.6e}")]
    GammaNotAboveStar {
        /// The requested level.
        gamma: f64,
        /// The smallest attainable one.
        star: f64,
    },
    /// The central H∞ gain's GARE at `γ_c = (γ* + γ)/2` has no stabilizing solution.
    #[error("GARE at γ_c = {gamma_c:.6e}: {source}")]
    CentralGare {
        /// The level it was solved at.
        gamma_c: f64,
        /// The solver's error.
        #[source]
        source: crate::riccati::RiccatiError,
    },
    /// The central H∞ gain does not attenuate below `γ`.
    #[error("the central H∞ gain at γ_c = {gamma_c:.6e} does not attenuate below γ = {gamma}")]
    CentralNotAttenuating {
        /// The level the gain was computed at.
        gamma_c: f64,
        /// The requested level.
        gamma: f64,
    },
}

/// Misuse of a policy iteration, or an initial policy that does not stabilize.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PiError {
    /// Bad input (dimensions, options, `R`, γ, ...).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The initial operator gain `K₀` does not stabilize: `A - B K₀` is not Hurwitz.
    #[error("initial gain K0 is not stabilizing: A - B K0 has spectral abscissa {spectral_abscissa:e} >= 0")]
    InitialGainNotStabilizing {
        /// Largest real part of the eigenvalues of `A - B K₀` (NaN if not computable).
        spectral_abscissa: f64,
    },
    /// No initial gain could be found that stabilizes and attenuates below γ
    /// ([`admissible_initial_gain`]).
    #[error("no admissible initial gain: {reason}")]
    NoAdmissibleInitialGain {
        /// Why (γ not above γ*, or a Riccati solver's error).
        #[source]
        reason: Inadmissible,
    },
    /// The initial policy does not stabilize: a closed-loop trajectory from a sample did not
    /// decay (see [`StabilityCheck`]).
    #[error("initial policy is not stabilizing: from sample {sample} the state norm went from {initial_norm:e} to {final_norm:e} over the check horizon")]
    InitialPolicyNotStabilizing {
        /// Index of the sample whose trajectory failed.
        sample: usize,
        /// `|x(0)|`.
        initial_norm: f64,
        /// `|x(T)|` (infinite or NaN if the trajectory blew up).
        final_norm: f64,
    },
    /// The gain found for the game linearised at the origin ([`InitialPolicy::Gain`]) is
    /// admissible there but does not stabilize the nonlinear system on the samples: its
    /// region of attraction does not hold the sample box.
    #[error("the {candidate} gain of the game linearised at the origin does not stabilize the nonlinear system: from sample {sample} the state norm went from {initial_norm:e} to {final_norm:e} over the check horizon")]
    LinearisedGainNotStabilizing {
        /// The candidate (`zero`, `lqr` or `central_hinf`).
        candidate: InitialGain,
        /// Index of the sample whose trajectory failed.
        sample: usize,
        /// `|x(0)|`.
        initial_norm: f64,
        /// `|x(T)|` (infinite or NaN if the trajectory blew up).
        final_norm: f64,
    },
    /// The initial policy leaves the saturation box, where `R_s` (eq. 16) is infinite.
    #[error("initial policy gives u[{channel}] = {value} at sample {sample}, outside the saturation bound")]
    InitialPolicyOutOfBounds {
        /// Sample index.
        sample: usize,
        /// Channel.
        channel: usize,
        /// The offending input.
        value: f64,
    },
    /// The least-squares policy evaluation is rank-deficient: too few or poorly spread
    /// samples for the basis, or basis terms that the dynamics cannot distinguish.
    #[error("policy evaluation least squares is rank-deficient (reciprocal condition {rcond:e}, {samples} samples, {terms} basis terms)")]
    RankDeficient {
        /// Smallest over largest singular value of the regression matrix.
        rcond: f64,
        /// Number of samples.
        samples: usize,
        /// Number of basis terms.
        terms: usize,
    },
}
