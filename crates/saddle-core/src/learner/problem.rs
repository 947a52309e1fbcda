//! The game the learner solves: system (eq. 13), critic basis (eq. 30), utility (eq. 14).

use alloc::vec;
use alloc::vec::Vec;

use super::linalg;
use crate::basis::Basis;
use crate::check::{self, FieldError, Problem as FieldProblem};
use crate::math::{dot, DMatrix, Real};
use crate::system::DynSystem;

/// The state part `Q(x)` of the utility (eq. 14).
pub trait StateCost {
    /// `Q(x) >= 0`, a function of `x` alone (re-evaluated replay may reuse its value at a
    /// stored state).
    fn q(&self, x: &[Real]) -> Real;
}

impl<F: Fn(&[Real]) -> Real> StateCost for F {
    fn q(&self, x: &[Real]) -> Real {
        self(x)
    }
}

/// `Q(x) = xᵀ Q x` with a symmetric matrix `Q`.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadraticState(pub DMatrix<Real>);

impl StateCost for QuadraticState {
    fn q(&self, x: &[Real]) -> Real {
        let q = &self.0;
        let n = q.nrows();
        let mut s = 0.0;
        // Column j of the column-major storage is contiguous: (Qᵀx)_j as a dot product whose
        // independent partial sums hide the add latency (this is evaluated at every stack
        // point of every re-evaluated update).
        for (col, xj) in q.as_slice().chunks_exact(n).zip(&x[..n]) {
            s += dot(col, &x[..n]) * xj;
        }
        s
    }
}

/// The operator's input cost `R_s(u)` (eq. 16) and its greedy policy (eq. 20).
///
/// `greedy` returns the minimiser of `R_s(u) + cᵀu` for `c = gᵀ ∇V`, i.e.
/// `u = -sat(½ R⁻¹ c)` (identity `sat` for the unconstrained quadratic cost).
pub trait InputCost {
    /// Number of operator inputs `m`.
    fn m(&self) -> usize;
    /// `u = argmin_u R_s(u) + cᵀu` (eq. 20 with `c = gᵀ∇V`).
    fn greedy(&self, c: &[Real], u: &mut [Real]);
    /// `R_s(u)` (eq. 16); only called on admissible inputs.
    fn cost(&self, u: &[Real]) -> Real;
    /// Projects an input onto the admissible set (inside the saturation bounds).
    fn make_admissible(&self, _u: &mut [Real]) {}
    /// `R⁻¹` when the cost is `R_s(u) = uᵀRu` on every channel with the greedy map
    /// `u = -½ R⁻¹ c` (no saturation): the Bellman residual of a greedy pair is then a
    /// quadratic form in the critic weights, which the learner's value-iteration flow sums
    /// over its stack once per stack change. `None` (the default) for any other cost.
    fn quadratic_inverse(&self) -> Option<&DMatrix<Real>> {
        None
    }
}

impl InputCost for crate::saturation::SaturatedCost {
    fn m(&self) -> usize {
        self.len()
    }
    fn greedy(&self, c: &[Real], u: &mut [Real]) {
        crate::saturation::SaturatedCost::greedy(self, c, u);
    }
    fn cost(&self, u: &[Real]) -> Real {
        crate::saturation::SaturatedCost::cost(self, u)
    }
    /// Clips bounded channels to `[-ū, ū]`, where `R_s` is still finite.
    fn make_admissible(&self, u: &mut [Real]) {
        for (ui, ub) in u.iter_mut().zip(self.saturation().bounds()) {
            *ui = ui.clamp(-ub, *ub);
        }
    }
}

/// Unconstrained quadratic input cost `R_s(u) = uᵀ R u`, greedy `u = -½ R⁻¹ c`.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadraticInput {
    r: DMatrix<Real>,
    r_inv: DMatrix<Real>,
}

impl QuadraticInput {
    /// Validates `R` (square, symmetric positive definite) and stores `R⁻¹`.
    pub fn new(r: DMatrix<Real>) -> Result<Self, FieldError> {
        let m = r.nrows();
        check::dimension("R (columns)", r.ncols(), m)?;
        let sym = (0..m).all(|i| {
            (0..m).all(|j| {
                (r[(i, j)] - r[(j, i)]).abs() <= 1e-12 * (r[(i, j)].abs() + r[(j, i)].abs())
            })
        });
        let mut chol = r.as_slice().to_vec();
        let mut r_inv = DMatrix::zeros(m, m);
        if !sym || !linalg::cholesky_in_place(&mut chol, m) {
            return Err(FieldError::new("R", FieldProblem::NotPositiveDefinite));
        }
        let mut col = vec![0.0; m];
        for j in 0..m {
            col.iter_mut().for_each(|c| *c = 0.0);
            col[j] = 1.0;
            linalg::cholesky_solve(&chol, m, &mut col);
            for i in 0..m {
                r_inv[(i, j)] = col[i];
            }
        }
        Ok(Self { r, r_inv })
    }

    /// A scalar `R = r I_m`.
    pub fn scalar(m: usize, r: Real) -> Result<Self, FieldError> {
        Self::new(DMatrix::from_diagonal_element(m, m, r))
    }
}

impl InputCost for QuadraticInput {
    fn m(&self) -> usize {
        self.r.nrows()
    }
    fn greedy(&self, c: &[Real], u: &mut [Real]) {
        let m = self.m();
        for i in 0..m {
            let mut s = 0.0;
            for j in 0..m {
                s += self.r_inv[(i, j)] * c[j];
            }
            u[i] = -0.5 * s;
        }
    }
    fn cost(&self, u: &[Real]) -> Real {
        let m = self.m();
        let mut s = 0.0;
        for j in 0..m {
            let mut c = 0.0;
            for i in 0..m {
                c += self.r[(i, j)] * u[i];
            }
            s += c * u[j];
        }
        s
    }
    fn quadratic_inverse(&self) -> Option<&DMatrix<Real>> {
        Some(&self.r_inv)
    }
}

/// The game: `x' = f + g u + k d`, `r = Q(x) + R_s(u) - γ²|d|²`, critic `V = Wᵀφ(x)`.
///
/// The parts are `Sync` so that one problem can be shared by parallel runs (one learner per
/// thread; [`OnlineLearner`](super::OnlineLearner) is then `Send`).
#[derive(Clone, Copy)]
pub struct Problem<'a> {
    /// The control-affine system (eq. 13).
    pub system: &'a (dyn DynSystem + Sync),
    /// Critic activation functions (eq. 26).
    pub basis: &'a (dyn Basis + Sync),
    /// `Q(x)`.
    pub state_cost: &'a (dyn StateCost + Sync),
    /// `R_s(u)` and the greedy operator.
    pub input_cost: &'a (dyn InputCost + Sync),
    /// Attenuation level `γ` (only used when the system has adversary inputs).
    pub gamma: Real,
    /// The adversary's admissible box `|d_j| <= d̄_j` (`p` entries, each `> 0`, `INFINITY`
    /// for an unbounded channel); `None`: unbounded, the classical game. An attack through
    /// the operator's own actuators cannot exceed their authority, and an unbounded
    /// adversary overpowers a saturated operator, so a game with input bounds `ū` needs
    /// one to stay well posed. The penalty stays `γ²|d|²`; the maximiser of the separable
    /// concave Hamiltonian over the box is the clamp of eq. (21)'s
    /// `(1/2γ²) kᵀ∇V` ([`Problem::clamp_adversary`]).
    pub adversary_bound: Option<&'a [Real]>,
}

impl Problem<'_> {
    /// Checks that the dimensions agree and `γ` is usable.
    pub fn validate(&self) -> Result<(), FieldError> {
        let n = self.system.n();
        check::dimension("basis.dim", self.basis.dim(), n)?;
        if self.basis.is_empty() {
            return Err(FieldError::new("basis.len", FieldProblem::Zero));
        }
        check::dimension("input_cost.m", self.input_cost.m(), self.system.m())?;
        if self.system.p() > 0 {
            check::positive("gamma", self.gamma)?;
        }
        if let Some(b) = self.adversary_bound {
            check::dimension("adversary_bound.len", b.len(), self.system.p())?;
            for (i, v) in b.iter().enumerate() {
                check::positive_bound(&alloc::format!("adversary_bound[{i}]"), *v)?;
            }
        }
        Ok(())
    }

    /// Clamps an adversary input into the admissible box: with `d = (1/2γ²) kᵀ∇V`
    /// unconstrained, `clamp(d, ±d̄)` maximises `(kᵀ∇V)ᵀd - γ²|d|²` over the box, channel
    /// by channel (eq. 21 with the box constraint). No bound: unchanged.
    #[inline]
    pub fn clamp_adversary(&self, d: &mut [Real]) {
        clamp_adversary(d, self.adversary_bound);
    }

    /// `1/(2γ²)` of eq. (21), zero for a single-player problem.
    pub(crate) fn adversary_gain(&self) -> Real {
        if self.system.p() == 0 {
            0.0
        } else {
            0.5 / (self.gamma * self.gamma)
        }
    }

    /// `γ²`, zero for a single-player problem.
    pub(crate) fn gamma2(&self) -> Real {
        if self.system.p() == 0 {
            0.0
        } else {
            self.gamma * self.gamma
        }
    }
}

/// Dimensions of the augmented state `[x; W_c; W_u; W_d]`; [`Layout::split`] names its
/// parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// States `n`.
    pub n: usize,
    /// Operator inputs `m`.
    pub m: usize,
    /// Adversary inputs `p`.
    pub p: usize,
    /// Critic weights `L`.
    pub l: usize,
    /// Operator actor weights.
    pub nu: usize,
    /// Adversary actor weights.
    pub nd: usize,
}

impl Layout {
    /// Total length of the augmented state.
    pub fn len(&self) -> usize {
        self.n + self.l + self.nu + self.nd
    }
    /// Never empty for a validated problem.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Scratch for one evaluation at one state (allocated once).
#[derive(Clone, Debug)]
pub(crate) struct PointScratch {
    pub f: Vec<Real>,
    pub g: Vec<Real>,
    pub k: Vec<Real>,
    pub jac: Vec<Real>,
    pub grad: Vec<Real>,
    pub c: Vec<Real>,
    pub xdot: Vec<Real>,
    pub rho: Vec<Real>,
    pub phi: Vec<Real>,
}

impl PointScratch {
    pub fn new(n: usize, m: usize, p: usize, l: usize, scratch: usize) -> Self {
        Self {
            f: vec![0.0; n],
            g: vec![0.0; n * m],
            k: vec![0.0; n * p],
            jac: vec![0.0; scratch],
            grad: vec![0.0; n],
            c: vec![0.0; m.max(p)],
            xdot: vec![0.0; n],
            rho: vec![0.0; l],
            phi: vec![0.0; l],
        }
    }
}

/// [`Problem::clamp_adversary`] for a box given on its own (`None`: unchanged): the
/// maximiser of the separable concave Hamiltonian over `|d_i| <= d̄_i`, for solvers that
/// state the game without a [`Problem`] (such as the offline policy iteration).
#[inline]
pub fn clamp_adversary(d: &mut [Real], bound: Option<&[Real]>) {
    if let Some(b) = bound {
        for (di, bi) in d.iter_mut().zip(b) {
            *di = di.clamp(-bi, *bi);
        }
    }
}
