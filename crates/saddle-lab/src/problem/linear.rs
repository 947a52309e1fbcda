//! Linear problems `x' = A x + B u + D d`, cost `x'Qx + u'Ru - γ²|d|²`.

use super::error::{field_error, FieldError, Reason};
use super::matrix;
use super::schema::RawProblem;
use crate::expr::ExprBasis;
use nalgebra::{DMatrix, DVector};
use saddle_core::basis::QuadraticBasis;
use saddle_core::system::LinearSystem;

/// A validated linear (zero-sum or single-player) problem.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearProblem {
    /// State names (default `x1..xn`).
    pub states: Vec<String>,
    /// The system; `system.d` has zero columns for a single-player problem.
    pub system: LinearSystem,
    /// State weight `Q = Qᵀ >= 0` (`n x n`).
    pub q: DMatrix<f64>,
    /// Input weight `R = Rᵀ > 0` (`m x m`).
    pub r: DMatrix<f64>,
    /// Attenuation level `γ > 0`, present exactly when `D` is.
    pub gamma: Option<f64>,
    /// Start for online runs.
    pub x0: Option<DVector<f64>>,
}

impl LinearProblem {
    /// Number of states.
    pub fn n(&self) -> usize {
        self.system.a.nrows()
    }

    /// Names of the quadratic basis terms `x_i x_j`, `i <= j`, row-major (DESIGN.md §2).
    pub fn basis_names(&self) -> Vec<String> {
        quadratic_names(&self.states)
    }

    /// The quadratic critic basis (saddle-core's, with O(L) Jacobian products); its term
    /// order is that of [`LinearProblem::basis_names`].
    pub fn basis(&self) -> QuadraticBasis {
        QuadraticBasis::new(self.n())
    }

    /// The same basis written as expressions (a cross-check of [`LinearProblem::basis`]).
    pub fn expr_basis(&self) -> ExprBasis {
        let vars: Vec<&str> = self.states.iter().map(String::as_str).collect();
        ExprBasis::parse(&self.basis_names(), &vars)
            .unwrap_or_else(|(i, e)| unreachable!("generated basis term {i} must parse: {e}"))
    }

    /// State cost `xᵀ Q x`.
    pub fn state_cost(&self, x: &[f64]) -> f64 {
        let n = self.n();
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                s += x[i] * self.q[(i, j)] * x[j];
            }
        }
        s
    }
}

/// Names `x_i^2` and `x_i*x_j` (i < j) in row-major order.
pub fn quadratic_names(states: &[String]) -> Vec<String> {
    let n = states.len();
    let mut out = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in i..n {
            out.push(if i == j {
                format!("{}^2", states[i])
            } else {
                format!("{}*{}", states[i], states[j])
            });
        }
    }
    out
}

/// Critic weights of `V = xᵀ P x` in the quadratic basis: `P_ii` for `x_i²`, `2 P_ij` for
/// `x_i x_j` (DESIGN.md §2).
pub fn weights_from_p(p: &DMatrix<f64>) -> DVector<f64> {
    let n = p.nrows();
    let mut w = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in i..n {
            w.push(if i == j {
                p[(i, i)]
            } else {
                p[(i, j)] + p[(j, i)]
            });
        }
    }
    DVector::from_vec(w)
}

/// The symmetric `P` whose quadratic form has weights `w` (inverse of [`weights_from_p`]).
pub fn p_from_weights(n: usize, w: &DVector<f64>) -> DMatrix<f64> {
    let mut p = DMatrix::zeros(n, n);
    let mut k = 0;
    for i in 0..n {
        for j in i..n {
            if i == j {
                p[(i, i)] = w[k];
            } else {
                p[(i, j)] = 0.5 * w[k];
                p[(j, i)] = 0.5 * w[k];
            }
            k += 1;
        }
    }
    p
}

pub(super) fn validate(raw: &RawProblem) -> Result<LinearProblem, FieldError> {
    const KIND: &str = "linear";
    let not_here = |field: &str, hint: &'static str| {
        field_error(
            format!("problem.{field}"),
            Reason::NotApplicable { kind: KIND, hint },
        )
    };
    let nl_hint = "; write the system as kind = \"nonlinear\"";
    if raw.f.is_some() {
        return Err(not_here("f", "; a linear problem gives A"));
    }
    if raw.g.is_some() {
        return Err(not_here("g", "; a linear problem gives B"));
    }
    if raw.k.is_some() {
        return Err(not_here("k", "; a linear problem gives D"));
    }
    if raw.bounds.is_some() {
        return Err(not_here("bounds", nl_hint));
    }
    if raw.basis.is_some() {
        return Err(not_here(
            "basis",
            "; linear problems use the full quadratic basis",
        ));
    }

    let a = matrix::from_rows(
        "problem.A",
        raw.A
            .as_ref()
            .ok_or_else(|| field_error("problem.A", Reason::Missing("for kind = \"linear\"")))?,
    )?;
    let n = a.nrows();
    matrix::shape("problem.A", &a, n, Some(n), "A must be square")?;
    let states = match &raw.states {
        Some(s) => super::validate_states(s, Some(n))?,
        None => (1..=n).map(|i| format!("x{i}")).collect(),
    };
    let b = matrix::from_rows(
        "problem.B",
        raw.B
            .as_ref()
            .ok_or_else(|| field_error("problem.B", Reason::Missing("for kind = \"linear\"")))?,
    )?;
    matrix::shape("problem.B", &b, n, None, "B needs one row per state, as A")?;
    let m = b.ncols();
    let d = match &raw.D {
        Some(rows) => {
            let d = matrix::from_rows("problem.D", rows)?;
            matrix::shape("problem.D", &d, n, None, "D needs one row per state, as A")?;
            d
        }
        None => DMatrix::zeros(n, 0),
    };
    let q = match &raw.Q {
        Some(super::schema::RawCost::Matrix(rows)) => matrix::from_rows("problem.Q", rows)?,
        Some(super::schema::RawCost::Expr(_)) => {
            return Err(field_error(
                "problem.Q",
                Reason::Invalid(
                    "a linear problem needs Q as an n x n matrix (an expression needs kind = \"nonlinear\")"
                        .into(),
                ),
            ))
        }
        None => return Err(field_error("problem.Q", Reason::Missing("for kind = \"linear\""))),
    };
    matrix::shape(
        "problem.Q",
        &q,
        n,
        Some(n),
        "Q is n x n with n the size of A",
    )?;
    matrix::positive_semidefinite("problem.Q", &q)?;
    let r = matrix::from_rows(
        "problem.R",
        raw.R
            .as_ref()
            .ok_or_else(|| field_error("problem.R", Reason::Missing("for kind = \"linear\"")))?,
    )?;
    matrix::shape(
        "problem.R",
        &r,
        m,
        Some(m),
        "R is m x m with m the columns of B",
    )?;
    matrix::positive_definite("problem.R", &r)?;
    let gamma = super::validate_gamma(raw.gamma, d.ncols() > 0, "D")?;
    let x0 = raw
        .x0
        .as_ref()
        .map(|v| matrix::vector("problem.x0", v, n, "one entry per state"))
        .transpose()?;
    Ok(LinearProblem {
        states,
        system: LinearSystem { a, b, d },
        q,
        r,
        gamma,
        x0,
    })
}
