//! A small expression language for problem files: `f`, `g`, `k`, the state cost `Q` and the
//! critic basis of a nonlinear problem are written as text over the state variables.
//!
//! Why our own (about 1,400 lines with docs) rather than an expression crate: no such crate
//! is in the build environment's vendored set, and the requirements are specific. The learner
//! evaluates `f`, `g`, `k` at every RK4 stage and every history-stack point, so evaluation
//! must be allocation-free, `Sync` (rayon runs seeds in parallel over one problem) and fast;
//! the critic basis needs exact Jacobians, so the language differentiates symbolically; and
//! error messages carry the column of the problem. A tree is parsed ([`parser`]), simplified
//! and differentiated symbolically ([`ast`]), then compiled to a flat stack-machine program
//! ([`program`]) with fused constant/variable operands and, for several outputs at once
//! (`f`, `g`, `k`; a Jacobian), common-subexpression elimination.
//!
//! Language: `+ - * / ^` (`**` too), unary minus, parentheses, decimal and scientific
//! constants, the constant `pi`, and the functions
//! `sin cos tan exp ln sqrt sinh cosh tanh abs sign`. `^` is right-associative and binds
//! tighter than unary minus: `-x^2 = -(x^2)`, `2^3^2 = 2^9`.
//!
//! ```
//! use saddle_lab::expr::Expr;
//! let e = Expr::parse("-0.5*x2*(1 - (cos(2*x1) + 2)^2)", &["x1", "x2"]).unwrap();
//! let d = e.diff(1); // ∂/∂x2
//! let x = [0.3f64, -1.2];
//! let c = (2.0 * x[0]).cos() + 2.0;
//! assert!((e.eval(&x) - (-0.5 * x[1] * (1.0 - c * c))).abs() < 1e-15);
//! assert!((d.eval(&x) - (-0.5 * (1.0 - c * c))).abs() < 1e-15);
//! ```

pub mod ast;
mod basis;
mod error;
pub mod parser;
pub mod program;

pub use ast::{BinOp, Func, Node};
pub use basis::ExprBasis;
pub use error::{ExprError, ExprErrorKind};
pub use program::Program;

/// Deepest expression tree accepted (bounds recursion in every pass and the evaluation stack).
pub const MAX_DEPTH: usize = 256;

/// A parsed and compiled expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    source: String,
    tree: Node,
    program: Program,
    names: Vec<String>,
}

impl Expr {
    /// Parses `source` over the variables `vars` (variable `i` is `vars[i]`).
    pub fn parse(source: &str, vars: &[&str]) -> Result<Expr, ExprError> {
        let tree = parser::parse(source, vars)?;
        Ok(Self::from_tree(
            source.trim().to_string(),
            tree,
            vars.iter().map(|s| (*s).to_string()).collect(),
        ))
    }

    fn from_tree(source: String, tree: Node, names: Vec<String>) -> Expr {
        let program = Program::compile(&tree);
        Expr {
            source,
            tree,
            program,
            names,
        }
    }

    /// The text the expression was parsed from (trimmed), or the printed tree for a
    /// derivative.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The expression tree.
    pub fn tree(&self) -> &Node {
        &self.tree
    }

    /// The compiled program.
    pub fn program(&self) -> &Program {
        &self.program
    }

    /// Variable names, in index order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Evaluates at `x` (allocation-free).
    #[inline]
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.program.eval(x)
    }

    /// True when the expression does not depend on any variable.
    pub fn is_constant(&self) -> bool {
        self.tree.is_constant()
    }

    /// The symbolic partial derivative with respect to variable `var`.
    pub fn diff(&self, var: usize) -> Expr {
        let tree = self.tree.diff(var);
        let source = tree.display(&self.names).to_string();
        Self::from_tree(source, tree, self.names.clone())
    }
}

impl core::fmt::Display for Expr {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.source)
    }
}
