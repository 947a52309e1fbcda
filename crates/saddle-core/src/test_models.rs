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
    /// Converse HJI game with an unstable oscillatory open loop: with `a = 2 - cos x2`,
    /// `b = 3 + sin x1`, `w = 2 + x1²`, `f = [-x1 - a² x1/9 + w x2, -x2/2 + b² x2/4 - w x1]`,
    /// `g = [0, b]`, `k = [a, 0]`, `Q = x1² + x2²/2`, `R = 1`, `γ = 3/2`;
    /// `V* = (x1² + x2²)/2`. The rotation `w (x2, -x1)` is orthogonal to `∇V* = x`, so it
    /// leaves the HJI equation alone and makes the linearisation an unstable focus
    /// (`problems/converse_hji_oscillator.toml` derives it).
    ConverseOscillator,
}

impl NonlinearModel {
    /// Name of the shipped problem file.
    pub fn file(self) -> &'static str {
        match self {
            Self::Vl2010 => "vl2010_nonlinear",
            Self::ConverseHji => "vl2012_nonlinear_zero_sum",
            Self::ConverseOscillator => "converse_hji_oscillator",
        }
    }

    /// Attenuation level, with an adversary.
    pub fn gamma(self) -> Option<Real> {
        match self {
            Self::Vl2010 => None,
            Self::ConverseHji => Some(8.0),
            Self::ConverseOscillator => Some(1.5),
        }
    }

    /// State cost `Q(x)`.
    pub fn state_cost(self, x: &[Real]) -> Real {
        match self {
            Self::Vl2010 => x[0] * x[0] + x[1] * x[1],
            Self::ConverseHji => x[0] * x[0] * x[0] * x[0] + 0.5 * x[1] * x[1],
            Self::ConverseOscillator => x[0] * x[0] + 0.5 * x[1] * x[1],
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
            Self::ConverseHji | Self::ConverseOscillator => vec![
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
            Self::ConverseHji | Self::ConverseOscillator => 1,
        }
    }
    fn autonomous(&self) -> bool {
        true
    }
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
        match self {
            Self::Vl2010 | Self::ConverseHji => {
                let c = libm::cos(2.0 * x[0]) + 2.0;
                f[0] = -x[0] + x[1];
                g[0] = 0.0;
                g[1] = c;
                if *self == Self::Vl2010 {
                    f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
                } else {
                    let s = libm::sin(4.0 * x[0] * x[0]) + 2.0;
                    let gamma = 8.0;
                    f[1] = -x[0] * x[0] * x[0] - 0.5 * x[1] + 0.25 * c * c * x[1]
                        - 0.25 * s * s * x[1] / (gamma * gamma);
                    k[0] = 0.0;
                    k[1] = s;
                }
            }
            Self::ConverseOscillator => {
                let a = 2.0 - libm::cos(x[1]);
                let b = 3.0 + libm::sin(x[0]);
                let w = 2.0 + x[0] * x[0];
                f[0] = -x[0] - a * a * x[0] / 9.0 + w * x[1];
                f[1] = -0.5 * x[1] + 0.25 * b * b * x[1] - w * x[0];
                g[0] = 0.0;
                g[1] = b;
                k[0] = a;
                k[1] = 0.0;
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

/// The converse-HJI game with an unstable oscillatory open loop, exact `V* = (x1² + x2²)/2`.
pub fn converse_oscillator() -> (NonlinearModel, KnownAnswer) {
    (
        NonlinearModel::ConverseOscillator,
        KnownAnswer {
            weights: vec![0.5, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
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

/// The three nonlinear models.
pub fn nonlinear() -> [(NonlinearModel, KnownAnswer); 3] {
    [vl2010_nonlinear(), converse_hji(), converse_oscillator()]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∇V*` of each model's analytic value, by hand: `V* = x1²/2 + x2²`, `x1⁴/4 + x2²/2`,
    /// `(x1² + x2²)/2`.
    fn grad_v(model: NonlinearModel, x: &[Real]) -> [Real; 2] {
        match model {
            NonlinearModel::Vl2010 => [x[0], 2.0 * x[1]],
            NonlinearModel::ConverseHji => [x[0] * x[0] * x[0], x[1]],
            NonlinearModel::ConverseOscillator => [x[0], x[1]],
        }
    }

    /// Every analytic value solves its HJB/HJI equation (22) with its greedy players,
    /// `Q + ∇V'f - |g'∇V|²/4 + |k'∇V|²/(4γ²) = 0` (`R = 1`), on a grid of `[-2, 2]²`, by
    /// the Rust models alone (the shipped files' expressions are checked in saddle-lab).
    /// The terms are at most ~1e2 there, so only rounding (1e-13) remains; the tolerance
    /// 1e-11 · (1 + Q) fails a value off by one part in 1e3 by orders of magnitude.
    #[test]
    fn analytic_values_solve_their_hji_equations() {
        for (model, answer) in nonlinear() {
            assert_eq!(answer.digits, 0.0);
            let mut worst: Real = 0.0;
            for i in 0..=40 {
                for j in 0..=40 {
                    let x = [-2.0 + 0.1 * i as Real, -2.0 + 0.1 * j as Real];
                    let (mut f, mut g, mut k) = ([0.0; 2], [0.0; 2], [0.0; 2]);
                    model.eval(&x, &mut f, &mut g, &mut k);
                    let dv = grad_v(model, &x);
                    let dot = |a: &[Real], b: &[Real]| a[0] * b[0] + a[1] * b[1];
                    let (gv, kv) = (dot(&g, &dv), dot(&k, &dv));
                    let mut h = model.state_cost(&x) + dot(&dv, &f) - gv * gv / 4.0;
                    if let Some(gamma) = model.gamma() {
                        h += kv * kv / (4.0 * gamma * gamma);
                    }
                    worst = worst.max(h.abs() / (1.0 + model.state_cost(&x)));
                }
            }
            assert!(worst < 1e-11, "{}: HJI residual {worst:e}", model.file());
        }
    }

    /// The oscillator's open loop is unstable at the origin: its Jacobian there, by finite
    /// differences of the model, is the hand-derived `A = [[-10/9, 2], [-2, 7/4]]` (to the
    /// O(h²) = 1e-10 truncation of h = 1e-5), whose eigenvalues `0.319 ± 1.398i` have
    /// real part trace/2 = 23/72 > 0.
    #[test]
    fn oscillator_open_loop_is_an_unstable_focus() {
        let model = NonlinearModel::ConverseOscillator;
        let h = 1e-5;
        let mut a = [[0.0; 2]; 2];
        for j in 0..2 {
            let (mut fp, mut fm, mut g, mut k) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
            let mut x = [0.0; 2];
            x[j] = h;
            model.eval(&x, &mut fp, &mut g, &mut k);
            x[j] = -h;
            model.eval(&x, &mut fm, &mut g, &mut k);
            for i in 0..2 {
                a[i][j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        let expect = [[-10.0 / 9.0, 2.0], [-2.0, 1.75]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((a[i][j] - expect[i][j]).abs() < 1e-8, "A = {a:?}");
            }
        }
        let (tr, det) = (a[0][0] + a[1][1], a[0][0] * a[1][1] - a[0][1] * a[1][0]);
        assert!(tr > 0.0 && tr * tr < 4.0 * det, "trace {tr}, det {det}");
        assert!((tr / 2.0 - 23.0 / 72.0).abs() < 1e-8);
        // det = 37/18: imaginary parts ±√(37/18 - (23/72)²) = ±1.397681.
        assert!((libm::sqrt(det - tr * tr / 4.0) - 1.397681).abs() < 1e-6);
    }
}
