//! Nonlinear problems given by expressions: `x' = f(x) + g(x) u + k(x) d` (eq. 13), cost
//! `Q(x) + R_s(u) - γ²|d|²` (eqs 14, 16) with optional tanh saturation bounds.

use super::error::{field_error, FieldError, Reason};
use super::matrix;
use super::schema::{RawCost, RawProblem};
use crate::expr::{Expr, ExprBasis, Program};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use saddle_core::basis::{Basis, MonomialBasis};
use saddle_core::system::DynSystem;

/// A model value that is not finite at a finite state: where the problem's expressions leave
/// their domain (`sqrt` of a negative, `log` of 0, a division by 0) on a state a method
/// visited. Reported instead of what the NaN would otherwise become downstream (a
/// divergence, an "unstable" policy, a residual of NaN).
#[derive(Clone, Debug, PartialEq)]
pub struct NonFiniteModel {
    /// Which entry: `f[i]`, `g[i][j]`, `k[i][j]` (1-based row and column) or `Q`.
    pub entry: String,
    /// Its expression as written in the problem file.
    pub expression: String,
    /// The state it was evaluated at.
    pub x: Vec<f64>,
    /// The value (NaN or ±∞).
    pub value: f64,
}

impl core::fmt::Display for NonFiniteModel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "the model evaluated to {} at x = {:?}: {} = `{}`",
            self.value, self.x, self.entry, self.expression
        )
    }
}

/// Records the non-finite model values seen at finite states, keeping the one at the
/// lexicographically smallest state (by `f64::total_cmp`), so evaluations in any order and on
/// any number of threads report the same one. Only a non-finite value takes the lock.
#[derive(Debug, Default)]
pub struct NonFiniteWatch(std::sync::Mutex<Option<NonFiniteModel>>);

impl NonFiniteWatch {
    fn record(&self, entry: impl FnOnce() -> (String, String), x: &[f64], value: f64) {
        if !x.iter().all(|v| v.is_finite()) {
            // A diverged state: the method reports the divergence itself.
            return;
        }
        let mut slot = self
            .0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let earlier = slot.as_ref().is_some_and(|old| {
            old.x
                .iter()
                .zip(x)
                .map(|(a, b)| a.total_cmp(b))
                .find(|o| o.is_ne())
                .is_none_or(|o| o.is_lt())
        });
        if !earlier {
            let (entry, expression) = entry();
            *slot = Some(NonFiniteModel {
                entry,
                expression,
                x: x.to_vec(),
                value,
            });
        }
    }

    /// The recorded value, clearing the record.
    pub fn take(&self) -> Option<NonFiniteModel> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
    }
}

impl Clone for NonFiniteWatch {
    /// A new, empty record: a copy of a model watches its own evaluations.
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl PartialEq for NonFiniteWatch {
    /// Records are not part of a model's value.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// A control-affine system whose `f`, `g`, `k` are compiled expressions.
///
/// Evaluation is allocation-free and the type is `Sync`, so one system serves parallel runs.
/// A non-finite output at a finite state is recorded ([`ExprSystem::non_finite`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ExprSystem {
    n: usize,
    m: usize,
    p: usize,
    f: Vec<Expr>,
    /// Column-major `n x m`.
    g: Vec<Expr>,
    /// Column-major `n x p`.
    k: Vec<Expr>,
    /// All of `f`, `g`, `k` (in that order) as one program with shared subexpressions.
    program: Program,
    watch: NonFiniteWatch,
}

impl ExprSystem {
    /// Builds from `f` (length `n`) and row-major rows of `g` (`n x m`) and `k` (`n x p`).
    ///
    /// # Panics
    /// If the shapes disagree (problem validation checks them first).
    pub fn new(f: Vec<Expr>, g_rows: Vec<Vec<Expr>>, k_rows: Vec<Vec<Expr>>) -> Self {
        let n = f.len();
        assert_eq!(g_rows.len(), n, "g needs n rows");
        let m = g_rows.first().map_or(0, Vec::len);
        let p = k_rows.first().map_or(0, Vec::len);
        assert!(k_rows.is_empty() || k_rows.len() == n, "k needs n rows");
        let col_major = |rows: &[Vec<Expr>], cols: usize| {
            (0..cols)
                .flat_map(|j| rows.iter().map(move |r| r[j].clone()))
                .collect::<Vec<_>>()
        };
        let g = col_major(&g_rows, m);
        let k = col_major(&k_rows, p);
        let trees: Vec<_> = f
            .iter()
            .chain(&g)
            .chain(&k)
            .map(|e| e.tree().clone())
            .collect();
        Self {
            n,
            m,
            p,
            program: Program::compile_many(&trees),
            g,
            k,
            f,
            watch: NonFiniteWatch::default(),
        }
    }

    /// The non-finite output at the smallest finite state evaluated since the last call
    /// ([`NonFiniteWatch`]), clearing it.
    pub fn non_finite(&self) -> Option<NonFiniteModel> {
        self.watch.take()
    }

    /// The entry name and expression of output `j` of the program (`f`, then `g` and `k`
    /// column-major).
    fn entry(&self, j: usize) -> (String, String) {
        let (n, ng) = (self.n, self.n * self.m);
        let (name, e, i) = if j < n {
            return (format!("f[{}]", j + 1), self.f[j].source().to_string());
        } else if j < n + ng {
            ("g", &self.g[j - n], j - n)
        } else {
            ("k", &self.k[j - n - ng], j - n - ng)
        };
        (
            format!("{name}[{}][{}]", i % n + 1, i / n + 1),
            e.source().to_string(),
        )
    }

    /// The drift expressions.
    pub fn f_exprs(&self) -> &[Expr] {
        &self.f
    }
}

impl DynSystem for ExprSystem {
    fn n(&self) -> usize {
        self.n
    }
    fn m(&self) -> usize {
        self.m
    }
    fn p(&self) -> usize {
        self.p
    }
    fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], k: &mut [f64]) {
        let (n, ng) = (self.n, self.n * self.m);
        self.program.eval_into(x, &mut |j, v| {
            if !v.is_finite() {
                self.watch.record(|| self.entry(j), x, v);
            }
            if j < n {
                f[j] = v;
            } else if j < n + ng {
                g[j - n] = v;
            } else {
                k[j - n - ng] = v;
            }
        });
    }
    /// The expressions read the state only.
    fn autonomous(&self) -> bool {
        true
    }
}

/// The state cost `Q(x)`: a quadratic form or an expression.
#[derive(Clone, Debug, PartialEq)]
pub enum StateCost {
    /// `xᵀ Q x`
    Quadratic(DMatrix<f64>),
    /// An expression, checked nonnegative on samples at load time; its non-finite values at
    /// finite states are recorded ([`StateCost::non_finite`]).
    Expr(Expr, NonFiniteWatch),
}

impl StateCost {
    /// Evaluates `Q(x)`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        match self {
            Self::Quadratic(q) => {
                let n = q.nrows();
                let mut s = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        s += x[i] * q[(i, j)] * x[j];
                    }
                }
                s
            }
            Self::Expr(e, watch) => {
                let v = e.eval(x);
                if !v.is_finite() {
                    watch.record(|| ("Q".into(), e.source().to_string()), x, v);
                }
                v
            }
        }
    }

    /// The non-finite value at the smallest finite state evaluated since the last call,
    /// clearing it (always `None` for a quadratic form).
    pub fn non_finite(&self) -> Option<NonFiniteModel> {
        match self {
            Self::Quadratic(_) => None,
            Self::Expr(_, watch) => watch.take(),
        }
    }
}

/// A validated nonlinear problem.
#[derive(Clone, Debug, PartialEq)]
pub struct NonlinearProblem {
    /// State names.
    pub states: Vec<String>,
    /// The system.
    pub system: ExprSystem,
    /// State cost `Q(x) >= 0`.
    pub q: StateCost,
    /// Input weight `R = Rᵀ > 0` (diagonal when `bounds` is given).
    pub r: DMatrix<f64>,
    /// Attenuation level `γ > 0`, present exactly when `k` is.
    pub gamma: Option<f64>,
    /// Saturation bounds `ū_i > 0` per operator channel (tanh saturation, eq. 16).
    pub bounds: Option<Vec<f64>>,
    /// Critic basis (eq. 26), as expressions.
    pub basis: ExprBasis,
    /// The same basis as saddle-core's [`MonomialBasis`] when every term is a plain
    /// monomial (`x1^2*x2`, no coefficient): its Jacobian products cost `O(L)` without
    /// forming the `L x n` Jacobian, which the learner uses in its inner loop.
    pub monomial: Option<MonomialBasis>,
    /// Start for online runs.
    pub x0: Option<DVector<f64>>,
}

impl NonlinearProblem {
    /// Names of the basis terms, as written in the file.
    pub fn basis_names(&self) -> Vec<String> {
        self.basis
            .terms()
            .iter()
            .map(|t| t.source().to_string())
            .collect()
    }
}

/// Half-width of the box in which the cost and the basis are checked by sampling.
fn sample_box(x0: Option<&DVector<f64>>) -> f64 {
    x0.map_or(1.0, |x| x.amax().max(1.0))
}

fn parse_expr(field: &str, src: &str, vars: &[&str]) -> Result<Expr, FieldError> {
    Expr::parse(src, vars).map_err(|error| {
        field_error(
            field,
            Reason::Expression {
                source_text: src.to_string(),
                error,
            },
        )
    })
}

fn parse_rows(
    name: &str,
    rows: &[Vec<String>],
    n: usize,
    vars: &[&str],
) -> Result<Vec<Vec<Expr>>, FieldError> {
    let field = format!("problem.{name}");
    if rows.len() != n {
        return Err(field_error(
            field,
            Reason::Dimension(format!(
                "has {} rows but must have {n} (one per state)",
                rows.len()
            )),
        ));
    }
    let cols = rows[0].len();
    if cols == 0 {
        return Err(field_error(
            field,
            Reason::Dimension("rows are empty (need at least one input channel)".into()),
        ));
    }
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            if row.len() != cols {
                return Err(field_error(
                    field.clone(),
                    Reason::Dimension(format!(
                        "row {} has {} entries but row 1 has {cols}",
                        i + 1,
                        row.len()
                    )),
                ));
            }
            row.iter()
                .enumerate()
                .map(|(j, s)| parse_expr(&format!("{field}[{i}][{j}]"), s, vars))
                .collect()
        })
        .collect()
}

pub(super) fn validate(raw: &RawProblem) -> Result<NonlinearProblem, FieldError> {
    const KIND: &str = "nonlinear";
    for (set, field, hint) in [
        (raw.A.is_some(), "A", "; a nonlinear problem gives f"),
        (raw.B.is_some(), "B", "; a nonlinear problem gives g"),
        (raw.D.is_some(), "D", "; a nonlinear problem gives k"),
    ] {
        if set {
            return Err(field_error(
                format!("problem.{field}"),
                Reason::NotApplicable { kind: KIND, hint },
            ));
        }
    }
    let missing = |f: &str| {
        field_error(
            format!("problem.{f}"),
            Reason::Missing("for kind = \"nonlinear\""),
        )
    };
    let states =
        super::validate_states(raw.states.as_ref().ok_or_else(|| missing("states"))?, None)?;
    let n = states.len();
    let vars: Vec<&str> = states.iter().map(String::as_str).collect();
    let x0 = raw
        .x0
        .as_ref()
        .map(|v| matrix::vector("problem.x0", v, n, "one entry per state"))
        .transpose()?;

    let f_src = raw.f.as_ref().ok_or_else(|| missing("f"))?;
    if f_src.len() != n {
        return Err(field_error(
            "problem.f",
            Reason::Dimension(format!(
                "has {} entries but must have {n} (one per state)",
                f_src.len()
            )),
        ));
    }
    let f = f_src
        .iter()
        .enumerate()
        .map(|(i, s)| parse_expr(&format!("problem.f[{i}]"), s, &vars))
        .collect::<Result<Vec<_>, _>>()?;
    let g = parse_rows("g", raw.g.as_ref().ok_or_else(|| missing("g"))?, n, &vars)?;
    let m = g[0].len();
    let k = match &raw.k {
        Some(rows) => parse_rows("k", rows, n, &vars)?,
        None => Vec::new(),
    };
    let p = k.first().map_or(0, Vec::len);

    let r = matrix::from_rows("problem.R", raw.R.as_ref().ok_or_else(|| missing("R"))?)?;
    matrix::shape(
        "problem.R",
        &r,
        m,
        Some(m),
        "R is m x m with m the columns of g",
    )?;
    matrix::positive_definite("problem.R", &r)?;
    let bounds = match &raw.bounds {
        Some(b) => {
            if b.len() != m {
                return Err(field_error(
                    "problem.bounds",
                    Reason::Dimension(format!(
                        "has {} entries but must have {m} (one per column of g)",
                        b.len()
                    )),
                ));
            }
            for (i, &v) in b.iter().enumerate() {
                matrix::positive(&format!("problem.bounds[{i}]"), v)?;
            }
            // R_s (eq. 16) in closed form is path-independent only for diagonal R.
            let off = (0..m)
                .flat_map(|i| (0..m).map(move |j| (i, j)))
                .any(|(i, j)| i != j && r[(i, j)] != 0.0);
            if off {
                return Err(field_error(
                    "problem.R",
                    Reason::NotDiagonal(
                        "when bounds are given (the saturated cost R_s of eq. 16 needs diagonal R)",
                    ),
                ));
            }
            Some(b.clone())
        }
        None => None,
    };
    let gamma = super::validate_gamma(raw.gamma, p > 0, "k")?;

    let q = match raw.Q.as_ref().ok_or_else(|| missing("Q"))? {
        RawCost::Matrix(rows) => {
            let q = matrix::from_rows("problem.Q", rows)?;
            matrix::shape("problem.Q", &q, n, Some(n), "Q is n x n, one row per state")?;
            matrix::positive_semidefinite("problem.Q", &q)?;
            StateCost::Quadratic(q)
        }
        RawCost::Expr(src) => {
            let e = parse_expr("problem.Q", src, &vars)?;
            check_nonnegative(&e, &vars, sample_box(x0.as_ref()))?;
            StateCost::Expr(e, NonFiniteWatch::default())
        }
    };

    let basis_src = raw.basis.as_ref().ok_or_else(|| missing("basis"))?;
    if basis_src.is_empty() {
        return Err(field_error(
            "problem.basis",
            Reason::Dimension("is empty (need at least one term)".into()),
        ));
    }
    let terms = basis_src
        .iter()
        .enumerate()
        .map(|(i, s)| parse_expr(&format!("problem.basis[{i}]"), s, &vars))
        .collect::<Result<Vec<_>, _>>()?;
    let monomial = terms
        .iter()
        .map(|t| monomial_exponents(t.tree(), n))
        .collect::<Option<Vec<_>>>()
        .and_then(|exps| MonomialBasis::new(n, exps, Some(basis_src.clone())).ok());
    let basis = ExprBasis::from_exprs(n, terms);
    check_independent(&basis, sample_box(x0.as_ref()))?;

    Ok(NonlinearProblem {
        states,
        system: ExprSystem::new(f, g, k),
        q,
        r,
        gamma,
        bounds,
        basis,
        monomial,
        x0,
    })
}

/// Exponents of a tree that is a product of variables and integer powers of variables.
fn monomial_exponents(node: &crate::expr::Node, n: usize) -> Option<Vec<u32>> {
    use crate::expr::{BinOp, Node};
    fn walk(node: &Node, e: &mut [u32]) -> Option<()> {
        match node {
            Node::Var(i) => {
                e[*i] += 1;
                Some(())
            }
            Node::Bin(BinOp::Pow, a, b) => match (&**a, &**b) {
                (Node::Var(i), Node::Const(c)) if *c >= 1.0 && *c <= 64.0 && *c == c.trunc() => {
                    e[*i] += *c as u32;
                    Some(())
                }
                _ => None,
            },
            Node::Bin(BinOp::Mul, a, b) => {
                walk(a, e)?;
                walk(b, e)
            }
            _ => None,
        }
    }
    let mut e = vec![0; n];
    walk(node, &mut e)?;
    Some(e)
}

const SAMPLES: usize = 512;

fn samples(n: usize, half: f64, count: usize) -> impl Iterator<Item = Vec<f64>> {
    // Fixed seed: validation is deterministic.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5add1e);
    (0..count).map(move |_| (0..n).map(|_| rng.random_range(-half..=half)).collect())
}

/// `Q(x) >= 0` is required (eq. 14); checked at the origin and on seeded samples in a box.
fn check_nonnegative(q: &Expr, vars: &[&str], half: f64) -> Result<(), FieldError> {
    let n = vars.len();
    for x in std::iter::once(vec![0.0; n]).chain(samples(n, half, SAMPLES)) {
        let v = q.eval(&x);
        if v.is_nan() || v < -1e-12 {
            let at: Vec<String> = x.iter().map(|v| format!("{v:.4}")).collect();
            return Err(field_error(
                "problem.Q",
                Reason::NotPositiveSemidefinite(format!(
                    "Q({}) = {v:.6e} < 0 (checked on {SAMPLES} samples in [-{half}, {half}]^{n})",
                    at.join(", ")
                )),
            ));
        }
    }
    Ok(())
}

/// The basis terms must be linearly independent functions (the critic weights are otherwise
/// not unique): the matrix of their values on samples must have full column rank.
fn check_independent(basis: &ExprBasis, half: f64) -> Result<(), FieldError> {
    let (n, l) = (basis.dim(), basis.len());
    let count = (4 * l).max(32);
    let mut m = DMatrix::zeros(count, l);
    let mut phi = vec![0.0; l];
    for (r, x) in samples(n, half, count).enumerate() {
        basis.eval(&x, &mut phi);
        if let Some(i) = phi.iter().position(|v| !v.is_finite()) {
            let at: Vec<String> = x.iter().map(|v| format!("{v:.4}")).collect();
            return Err(field_error(
                format!("problem.basis[{i}]"),
                Reason::NotFinite(format!("value at ({})", at.join(", "))),
            ));
        }
        for (c, v) in phi.iter().enumerate() {
            m[(r, c)] = *v;
        }
    }
    // Column-scale, then a relative singular value test; 1e-9 is far above round-off
    // (1e-15) and far below the independence of any sensible basis.
    for mut c in m.column_iter_mut() {
        let s = c.amax();
        if s > 0.0 {
            c /= s;
        }
    }
    let sv = m.svd(false, false).singular_values;
    let (max, min) = (sv.max(), sv.min());
    if min.is_nan() || min <= 1e-9 * max {
        return Err(field_error(
            "problem.basis",
            Reason::Dependent(format!(
                "terms are linearly dependent (or one is zero): singular value ratio {:.2e} on {count} samples",
                min / max
            )),
        ));
    }
    Ok(())
}
