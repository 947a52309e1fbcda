//! Benchmark problems with independently known answers (DESIGN.md §5), in one place.
//!
//! Each function returns `(problem, answer)`: the game's data and its solution as published
//! or as constructed analytically, with the source. The learner's tests, the Riccati
//! solvers' tests and the shipped `problems/*.toml` files are all checked against these, so a
//! digit changed in one copy cannot go unnoticed.
//!
//! Quadratic values `V = xᵀPx` are given by `P`, with their weights in
//! [`QuadraticBasis`](crate::basis::QuadraticBasis) order beside it.

use alloc::vec;
use alloc::vec::Vec;

use crate::math::{DMatrix, Real};
use crate::system::{DynSystem, LinearSystem};

/// A linear game `ẋ = Ax + Bu + Dd` with cost `xᵀQx + uᵀRu - γ²dᵀd`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearModel {
    /// Name of the shipped problem file (`problems/<file>.toml`).
    pub file: &'static str,
    /// The plant (`d` has zero columns without an adversary).
    pub system: LinearSystem,
    /// State weight.
    pub q: DMatrix<Real>,
    /// Input weight.
    pub r: DMatrix<Real>,
    /// Attenuation level, with an adversary.
    pub gamma: Option<Real>,
    /// Start of online runs in the shipped file.
    pub x0: Vec<Real>,
}

/// A nonlinear control-affine game with a known value in a monomial basis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NonlinearModel {
    /// Vamvoudakis & Lewis (2010), converse HJB: `f = [-x1 + x2, -x1/2 - x2/2 (1 - c²)]`,
    /// `g = [0, c]`, `c = cos 2x1 + 2`, `Q = x1² + x2²`, `R = 1`; `V* = x1²/2 + x2²`.
    Vl2010,
    /// Converse HJI game: `f = [-x1 + x2, -x1³ - x2/2 + c² x2/4 - s² x2/(4γ²)]`, `g = [0, c]`,
    /// `k = [0, s]`, `s = sin 4x1² + 2`, `Q = x1⁴ + x2²/2`, `R = 1`, `γ = 8`;
    /// `V* = x1⁴/4 + x2²/2` (`problems/vl2012_nonlinear_zero_sum.toml` derives it).
    ConverseHji,
}

impl NonlinearModel {
    /// Name of the shipped problem file.
    pub fn file(self) -> &'static str {
        match self {
            Self::Vl2010 => "vl2010_nonlinear",
            Self::ConverseHji => "vl2012_nonlinear_zero_sum",
        }
    }

    /// Attenuation level, with an adversary.
    pub fn gamma(self) -> Option<Real> {
        match self {
            Self::Vl2010 => None,
            Self::ConverseHji => Some(8.0),
        }
    }

    /// State cost `Q(x)`.
    pub fn state_cost(self, x: &[Real]) -> Real {
        match self {
            Self::Vl2010 => x[0] * x[0] + x[1] * x[1],
            Self::ConverseHji => x[0] * x[0] * x[0] * x[0] + 0.5 * x[1] * x[1],
        }
    }

    /// Input weight `R` (1 x 1).
    pub fn r(self) -> DMatrix<Real> {
        DMatrix::from_element(1, 1, 1.0)
    }

    /// The critic basis of the shipped file, as exponents `(i, j)` of `x1^i x2^j`.
    pub fn basis(self) -> Vec<(u32, u32)> {
        match self {
            Self::Vl2010 => vec![(2, 0), (1, 1), (0, 2)],
            Self::ConverseHji => vec![
                (2, 0),
                (1, 1),
                (0, 2),
                (4, 0),
                (2, 2),
                (0, 4),
                (3, 1),
                (1, 3),
            ],
        }
    }
}

impl DynSystem for NonlinearModel {
    fn n(&self) -> usize {
        2
    }
    fn m(&self) -> usize {
        1
    }
    fn p(&self) -> usize {
        match self {
            Self::Vl2010 => 0,
            Self::ConverseHji => 1,
        }
    }
    fn autonomous(&self) -> bool {
        true
    }
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
        let c = libm::cos(2.0 * x[0]) + 2.0;
        f[0] = -x[0] + x[1];
        g[0] = 0.0;
        g[1] = c;
        match self {
            Self::Vl2010 => f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c),
            Self::ConverseHji => {
                let s = libm::sin(4.0 * x[0] * x[0]) + 2.0;
                let gamma = 8.0;
                f[1] = -x[0] * x[0] * x[0] - 0.5 * x[1] + 0.25 * c * c * x[1]
                    - 0.25 * s * s * x[1] / (gamma * gamma);
                k[0] = 0.0;
                k[1] = s;
            }
        }
    }
}

/// A solution known independently of this code.
#[derive(Clone, Debug, PartialEq)]
pub struct KnownAnswer {
    /// Critic weights: in [`QuadraticBasis`](crate::basis::QuadraticBasis) order for a
    /// quadratic value (`P_ii` for `x_i²`, `2 P_ij` for `x_i x_j`), else in the model's
    /// basis order.
    pub weights: Vec<Real>,
    /// `P` of `V = xᵀPx` (quadratic values).
    pub p: Option<DMatrix<Real>>,
    /// `γ*`, the smallest attenuation with a stabilising solution (linear games).
    pub gamma_star: Option<Real>,
    /// Largest error of the published digits (half a unit of the last printed decimal;
    /// 0 for an exact answer): the tolerance a solver is held to against it.
    pub digits: Real,
    /// Where it comes from.
    pub source: &'static str,
}

/// `P`'s weights in quadratic-basis order (rows of the upper triangle).
pub fn quadratic_weights(p: &DMatrix<Real>) -> Vec<Real> {
    let n = p.nrows();
    let mut w = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in i..n {
            w.push(if i == j { p[(i, i)] } else { 2.0 * p[(i, j)] });
        }
    }
    w
}

fn quadratic(
    p: DMatrix<Real>,
    gamma_star: Option<Real>,
    digits: Real,
    source: &'static str,
) -> KnownAnswer {
    KnownAnswer {
        weights: quadratic_weights(&p),
        p: Some(p),
        gamma_star,
        digits,
        source,
    }
}

/// Symmetric matrix from its upper triangle, row by row.
pub fn sym(n: usize, upper: &[Real]) -> DMatrix<Real> {
    let mut p = DMatrix::zeros(n, n);
    let mut k = 0;
    for i in 0..n {
        for j in i..n {
            p[(i, j)] = upper[k];
            p[(j, i)] = upper[k];
            k += 1;
        }
    }
    p
}

/// The F-16 short-period plant of Vamvoudakis & Lewis (2010, 2012).
fn vl_a() -> DMatrix<Real> {
    DMatrix::from_row_slice(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    )
}

/// Problem 1: Vamvoudakis & Lewis (2010) linear single player, `Q = I₃`, `R = 1`; the CARE
/// solution printed to 6 decimals.
pub fn vl2010_linear() -> (LinearModel, KnownAnswer) {
    (
        LinearModel {
            file: "vl2010_linear",
            system: LinearSystem {
                a: vl_a(),
                b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
                d: DMatrix::zeros(3, 0),
            },
            q: DMatrix::identity(3, 3),
            r: DMatrix::from_element(1, 1, 1.0),
            gamma: None,
            x0: vec![1.0, -1.0, 1.0],
        },
        quadratic(
            sym(
                3,
                &[1.424522, 1.168193, -0.135232, 1.434940, -0.150103, 0.432928],
            ),
            None,
            5e-7,
            "Vamvoudakis & Lewis, Automatica 46 (2010), linear example; CARE",
        ),
    )
}

/// Problem 2: problem 1 with an adversary `D = e1` at `γ = 5` (Vamvoudakis & Lewis 2012);
/// the GARE solution and `γ*` printed to 6 decimals.
pub fn vl2012_zero_sum() -> (LinearModel, KnownAnswer) {
    let (mut m, _) = vl2010_linear();
    m.file = "vl2012_zero_sum";
    m.system.d = DMatrix::from_column_slice(3, 1, &[1.0, 0.0, 0.0]);
    m.gamma = Some(5.0);
    (
        m,
        quadratic(
            sym(
                3,
                &[1.657267, 1.395437, -0.166065, 1.657339, -0.180362, 0.437060],
            ),
            Some(3.464686),
            5e-7,
            "Vamvoudakis & Lewis, Int. J. Robust Nonlinear Control 22 (2012), linear example; GARE",
        ),
    )
}

/// Problem 4: the example of MATLAB's `care` documentation, `A = [-3 2; 1 1]`, `B = e2`,
/// `Q = CᵀC` with `C = [1 -1]`, `R = 3`; `P` printed to 4 decimals.
pub fn matlab_care() -> (LinearModel, KnownAnswer) {
    (
        LinearModel {
            file: "matlab_care",
            system: LinearSystem {
                a: DMatrix::from_row_slice(2, 2, &[-3.0, 2.0, 1.0, 1.0]),
                b: DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
                d: DMatrix::zeros(2, 0),
            },
            q: DMatrix::from_row_slice(2, 2, &[1.0, -1.0, -1.0, 1.0]),
            r: DMatrix::from_element(1, 1, 3.0),
            gamma: None,
            x0: vec![1.0, -1.0],
        },
        quadratic(
            sym(2, &[0.5895, 1.8216, 8.8188]),
            None,
            5e-5,
            "MathWorks, care documentation example",
        ),
    )
}

/// Problem 3: Vamvoudakis & Lewis (2010) nonlinear single player, exact `V*`.
pub fn vl2010_nonlinear() -> (NonlinearModel, KnownAnswer) {
    (
        NonlinearModel::Vl2010,
        quadratic(
            sym(2, &[0.5, 0.0, 1.0]),
            None,
            0.0,
            "Vamvoudakis & Lewis, Automatica 46 (2010), nonlinear example (converse HJB)",
        ),
    )
}

/// The converse-HJI nonlinear game, exact `V* = x1⁴/4 + x2²/2`.
pub fn converse_hji() -> (NonlinearModel, KnownAnswer) {
    (
        NonlinearModel::ConverseHji,
        KnownAnswer {
            weights: vec![0.0, 0.0, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0],
            p: None,
            gamma_star: None,
            digits: 0.0,
            source: "converse HJI construction (Vamvoudakis & Lewis 2012 style); exact",
        },
    )
}

/// The three linear models, in DESIGN.md §5 order (problems 1, 2, 4).
pub fn linear() -> [(LinearModel, KnownAnswer); 3] {
    [vl2010_linear(), vl2012_zero_sum(), matlab_care()]
}

/// The two nonlinear models.
pub fn nonlinear() -> [(NonlinearModel, KnownAnswer); 2] {
    [vl2010_nonlinear(), converse_hji()]
}
