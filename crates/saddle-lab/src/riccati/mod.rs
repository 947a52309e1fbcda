//! Riccati and H-infinity solvers (DESIGN.md §8).
//!
//! For a linear game `x' = A x + B u + D d` with cost `∫ x'Qx + u'Ru - γ²|d|² dt` the value
//! is `V(x) = x'Px` (critic weights `P_ii`, `2 P_ij`, DESIGN.md §2) where `P` solves the
//! **game algebraic Riccati equation** (GARE), the linear case of the HJI equation (22):
//!
//! ```text
//!   A'P + PA + Q - P S P = 0,      S = B R⁻¹ B' - γ⁻² D D'
//! ```
//!
//! with the saddle-point policies `u = -R⁻¹B'P x` (eq. 20 unsaturated) and
//! `d = γ⁻² D'P x` (eq. 21). With `D = 0` it is the CARE of LQR.
//!
//! Route: the Hamiltonian `H = [[A, -S], [-Q, -A']]` has the stabilizing solution's closed
//! loop `A - SP` as the restriction to its stable invariant subspace `span [I; P]`; that
//! subspace is the null space of `sign(H) + I`, so `P` comes from a least-squares solve on
//! the blocks of the matrix sign function ([`sign`]) — no ordered Schur form needed. `P` is
//! then symmetrised and polished by Newton's method on the Riccati residual (Kleinman's
//! iteration for the CARE; each step a Lyapunov solve with the closed loop `A - SP`).
//!
//! ```
//! use nalgebra::DMatrix;
//! use saddle_lab::riccati::{gamma_star, gare};
//!
//! // DESIGN.md §5 problem 2 (Vamvoudakis-Lewis 2012).
//! let a = DMatrix::from_row_slice(3, 3, &[-1.01887, 0.90506, -0.00215,
//!                                          0.82225, -1.07741, -0.17555,
//!                                          0.0, 0.0, -1.0]);
//! let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
//! let d = DMatrix::from_row_slice(3, 1, &[1.0, 0.0, 0.0]);
//! let (q, r) = (DMatrix::identity(3, 3), DMatrix::identity(1, 1));
//! let sol = gare(&a, &b, &d, &q, &r, 5.0)?;
//! assert!((sol.p[(0, 0)] - 1.657267).abs() < 1e-6);
//! assert!(sol.relative_residual < 1e-12);
//! let gs = gamma_star(&a, &b, &d, &q, &r)?;
//! assert!((gs.gamma - 3.464686).abs() < 1e-5);
//! # Ok::<(), saddle_lab::riccati::RiccatiError>(())
//! ```
//!
//! Modules: [`lyapunov`](mod@lyapunov) (Lyapunov equation), [`sign`] (matrix sign function), [`spectrum`]
//! (eigenvalues, Hurwitz test), [`care`](mod@care)/[`gare`](mod@gare) (the two Riccati equations), [`gamma`]
//! (the optimal attenuation level γ* by bisection).

pub mod care;
pub mod gamma;
pub mod gare;
pub mod lyapunov;
pub mod sign;
pub mod spectrum;
pub(crate) mod validate;

use nalgebra::{Complex, DMatrix};

pub use care::{care, care_with};
pub use gamma::{gamma_star, gamma_star_with, GammaOptions, GammaStar};
pub use gare::{gare, gare_with, riccati_residual, solve_riccati};
pub use lyapunov::{lyapunov, lyapunov_kronecker, LyapunovError};
pub use spectrum::{eigenvalues, eigenvalues_balanced, is_hurwitz, spectral_abscissa};
pub use validate::InputError;

/// Why a Riccati equation has no (computable) stabilizing solution, or why the input is bad.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// Bad input (dimension, non-finite entry, `R` not positive definite, ...).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The Hamiltonian has eigenvalues on the imaginary axis: no stabilizing solution
    /// (for the GARE: γ is below γ*, or for either: an unstabilizable/undetectable mode).
    #[error("Hamiltonian has eigenvalues on the imaginary axis (min |Re λ| = {min_abs_real:e}, ‖H‖₁ = {norm:e}): no stabilizing solution")]
    ImaginaryAxisEigenvalues {
        /// Smallest `|Re λ(H)|`.
        min_abs_real: f64,
        /// `‖H‖₁`, the scale `min_abs_real` is judged against.
        norm: f64,
    },
    /// The eigenvalues of the closed loop could not be computed.
    #[error("eigenvalue computation did not converge")]
    EigenvalueFailure,
    /// The sign iteration did not converge (eigenvalues too close to the imaginary axis).
    #[error("matrix sign iteration did not converge after {iterations} iterations (last relative change {last_change:e})")]
    SignNotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Last relative change.
        last_change: f64,
    },
    /// The stable invariant subspace is not a graph `[I; P]` (its top block is singular):
    /// no stabilizing solution exists, typically because `(A, B)` is not stabilizable.
    #[error(
        "stable invariant subspace is not of the form [I; P] (reciprocal condition {rcond:e})"
    )]
    SingularSubspace {
        /// Smallest over largest singular value of the least-squares matrix.
        rcond: f64,
    },
    /// The computed `P` does not stabilize: `A - SP` has an eigenvalue with `Re λ >= 0`.
    #[error("closed loop A - SP is not Hurwitz (spectral abscissa {spectral_abscissa:e})")]
    NotStabilizing {
        /// Largest real part of the closed-loop eigenvalues.
        spectral_abscissa: f64,
    },
    /// The stabilizing solution is not positive semidefinite (for the GARE: γ < γ*).
    #[error("stabilizing solution P is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})")]
    SolutionIndefinite {
        /// Smallest eigenvalue of `P`.
        min_eigenvalue: f64,
    },
    /// The polished solution's relative residual exceeds the accepted level.
    #[error("relative Riccati residual {relative_residual:e} exceeds the accepted {accepted:e}")]
    Inaccurate {
        /// Relative residual reached.
        relative_residual: f64,
        /// [`RiccatiOptions::max_relative_residual`].
        accepted: f64,
    },
}

impl RiccatiError {
    /// True when the error says the equation has no stabilizing `P ⪰ 0` (as opposed to bad
    /// input): what γ* bisection treats as "infeasible".
    pub fn is_no_solution(&self) -> bool {
        !matches!(self, RiccatiError::Input(_))
    }
}

/// Tuning of the Riccati solvers; the defaults suit `n <= 16` problems of any scaling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiccatiOptions {
    /// Relative change at which the sign iteration stops (default `1e-12`; quadratic
    /// convergence makes the iterate then accurate to rounding).
    pub sign_tolerance: f64,
    /// Iteration cap of the sign iteration (default 100; scaled Newton needs 5-20).
    pub max_sign_iterations: usize,
    /// Cap on Newton polishing steps (default 20; each is one Lyapunov solve; 1-3 are usual).
    pub max_newton_steps: usize,
    /// Hamiltonian eigenvalues with `|Re λ| <= imaginary_axis_tolerance * ‖H‖₁` count as on
    /// the imaginary axis (default `1e-12`, a few hundred ulps of `‖H‖`).
    pub imaginary_axis_tolerance: f64,
    /// `P` counts as positive semidefinite when `λ_min(P) >= -psd_tolerance * max(1, ‖P‖₂)`
    /// (default `1e-9`: eigenvalues of a computed `P` carry errors of `κ·eps·‖P‖`).
    pub psd_tolerance: f64,
    /// Relative residual above which the solution is rejected as inaccurate (default `1e-6`).
    pub max_relative_residual: f64,
}

impl Default for RiccatiOptions {
    fn default() -> Self {
        Self {
            sign_tolerance: 1e-12,
            max_sign_iterations: 100,
            max_newton_steps: 20,
            imaginary_axis_tolerance: 1e-12,
            psd_tolerance: 1e-9,
            max_relative_residual: 1e-6,
        }
    }
}

impl RiccatiOptions {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), InputError> {
        validate::check_tolerance("sign_tolerance", self.sign_tolerance)?;
        validate::check_tolerance("imaginary_axis_tolerance", self.imaginary_axis_tolerance)?;
        validate::check_tolerance("psd_tolerance", self.psd_tolerance)?;
        validate::check_tolerance("max_relative_residual", self.max_relative_residual)?;
        if self.max_sign_iterations == 0 {
            return Err(InputError::InvalidOption {
                name: "max_sign_iterations",
                problem: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// A stabilizing solution of the CARE or GARE with its diagnostics.
#[derive(Clone, Debug, PartialEq)]
pub struct RiccatiSolution {
    /// The stabilizing solution `P = P' ⪰ 0`; `V(x) = x'Px`.
    pub p: DMatrix<f64>,
    /// Operator gain `K = R⁻¹B'P` (`m x n`): `u = -K x` (eq. 20, unsaturated).
    pub k: DMatrix<f64>,
    /// Adversary gain `L = γ⁻²D'P` (`p x n`, empty for the CARE): `d = L x` (eq. 21).
    pub l: DMatrix<f64>,
    /// Closed loop `A - BK + DL = A - SP`.
    pub closed_loop: DMatrix<f64>,
    /// Eigenvalues of [`Self::closed_loop`] (all with negative real part).
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// `‖A'P + PA + Q - PSP‖_F / (2‖PA‖_F + ‖PSP‖_F + ‖Q‖_F)`.
    pub relative_residual: f64,
    /// Sign-function Newton iterations taken.
    pub sign_iterations: usize,
    /// Newton polishing steps accepted.
    pub newton_steps: usize,
    /// Smallest `|Re λ|` of the Hamiltonian's eigenvalues (distance of the problem from
    /// having no stabilizing solution, in absolute terms); NaN if they were not computable.
    pub hamiltonian_min_abs_real: f64,
}
