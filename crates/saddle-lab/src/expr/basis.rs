//! A critic basis whose terms are expressions, with symbolically differentiated Jacobians.

use super::{Expr, ExprError, Program};
use saddle_core::basis::Basis;

/// Basis `φ(x) = [φ_1(x), ..., φ_L(x)]` of expressions over `n` state variables (eq. 26),
/// with the Jacobian `∂φ_i/∂x_j` (eq. 27) precompiled from symbolic derivatives.
#[derive(Clone, Debug, PartialEq)]
pub struct ExprBasis {
    n: usize,
    terms: Vec<Expr>,
    /// Row-major `L x n`: `jac[i * n + j] = ∂φ_i/∂x_j`.
    jac: Vec<Expr>,
    /// The terms as one program (shared subexpressions computed once).
    eval_program: Program,
    /// The Jacobian entries as one program.
    jac_program: Program,
}

impl ExprBasis {
    /// Parses every term over `vars`; on failure returns the index of the bad term with the
    /// parse error.
    pub fn parse<S: AsRef<str>>(terms: &[S], vars: &[&str]) -> Result<Self, (usize, ExprError)> {
        let terms = terms
            .iter()
            .enumerate()
            .map(|(i, t)| Expr::parse(t.as_ref(), vars).map_err(|e| (i, e)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::from_exprs(vars.len(), terms))
    }

    /// Builds the basis from parsed terms over `n` variables.
    pub fn from_exprs(n: usize, terms: Vec<Expr>) -> Self {
        let jac: Vec<Expr> = terms
            .iter()
            .flat_map(|t| (0..n).map(move |j| t.diff(j)))
            .collect();
        let trees = |v: &[Expr]| v.iter().map(|e| e.tree().clone()).collect::<Vec<_>>();
        Self {
            n,
            eval_program: Program::compile_many(&trees(&terms)),
            jac_program: Program::compile_many(&trees(&jac)),
            terms,
            jac,
        }
    }

    /// The terms.
    pub fn terms(&self) -> &[Expr] {
        &self.terms
    }

    /// The Jacobian entry `∂φ_i/∂x_j` as an expression.
    pub fn derivative(&self, i: usize, j: usize) -> &Expr {
        &self.jac[i * self.n + j]
    }
}

impl Basis for ExprBasis {
    fn dim(&self) -> usize {
        self.n
    }
    fn len(&self) -> usize {
        self.terms.len()
    }
    fn eval(&self, x: &[f64], phi: &mut [f64]) {
        self.eval_program.eval_into(x, &mut |i, v| phi[i] = v);
    }
    fn jacobian(&self, x: &[f64], jac: &mut [f64]) {
        self.jac_program.eval_into(x, &mut |i, v| jac[i] = v);
    }
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        out.write_str(self.terms[i].source())
    }
}
