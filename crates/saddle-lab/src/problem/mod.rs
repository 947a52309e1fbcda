//! Problem files: a zero-sum game (or a single-player optimal control problem) written in
//! TOML, linear by matrices or nonlinear by expressions, validated once at load time.
//!
//! ```toml
//! [problem]
//! kind = "nonlinear"
//! states = ["x1", "x2"]
//! f = ["-x1 + x2", "-0.5*x1 - 0.5*x2*(1 - (cos(2*x1) + 2)^2)"]
//! g = [["0"], ["cos(2*x1) + 2"]]
//! Q = "x1^2 + x2^2"
//! R = [[1.0]]
//! basis = ["x1^2", "x1*x2", "x2^2"]
//! ```
//!
//! Keys of `[problem]`: `kind` (`"linear"` | `"nonlinear"`), `name`, `description`,
//! `states`, `x0`, `R`, `gamma` (required exactly when there is an adversary);
//! linear: `A`, `B`, `D` (optional adversary), `Q` (matrix); nonlinear: `f`, `g`, `k`
//! (optional adversary), `Q` (expression or matrix), `bounds` (optional tanh saturation
//! bound per operator channel), `basis`. Optional tables `[online]`, `[pi]`, `[answer]`
//! (see [`settings`]). Unknown keys are errors.
//!
//! Every error names the file, the field and the reason ([`ProblemError`]).

mod error;
pub mod linear;
mod matrix;
pub mod nonlinear;
mod schema;
pub mod settings;

pub use error::{ProblemError, Reason};
pub use linear::LinearProblem;
pub use nonlinear::{ExprSystem, NonFiniteModel, NonFiniteWatch, NonlinearProblem, StateCost};
pub use settings::{Answer, OnlineIntegrator, OnlineSettings, OnlineStop, PiSettings};

use error::{field_error, FieldError, InFile};
use nalgebra::DVector;
use saddle_core::basis::Basis;
use saddle_core::system::DynSystem;
use std::path::Path;

/// A validated problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Name (`problem.name`, else the file stem).
    pub name: String,
    /// The file it was read from (or the label given to [`Problem::from_toml`]).
    pub file: String,
    /// Free text.
    pub description: Option<String>,
    /// The game itself.
    pub kind: ProblemKind,
    /// `[online]`.
    pub online: OnlineSettings,
    /// `[pi]`.
    pub pi: PiSettings,
    /// `[answer]`.
    pub answer: Option<Answer>,
}

/// Linear or nonlinear.
// Built once per file and passed by reference: the variants' size difference is irrelevant.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum ProblemKind {
    /// Matrices.
    Linear(LinearProblem),
    /// Expressions.
    Nonlinear(NonlinearProblem),
}

impl Problem {
    /// Reads and validates a file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Problem, ProblemError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ProblemError::Io {
            file: file.clone(),
            source,
        })?;
        let stem = path
            .file_stem()
            .map_or_else(|| file.clone(), |s| s.to_string_lossy().into_owned());
        Self::parse(&text, &file, &stem)
    }

    /// Validates TOML text; `file` labels errors and is the default name.
    pub fn from_toml(text: &str, file: &str) -> Result<Problem, ProblemError> {
        Self::parse(text, file, file)
    }

    fn parse(text: &str, file: &str, default_name: &str) -> Result<Problem, ProblemError> {
        let raw: schema::RawFile = toml::from_str(text).map_err(|e| ProblemError::Syntax {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        Self::validate(raw, default_name)
            .map_err(|e| e.in_file(file))
            .map(|mut p| {
                p.file = file.to_string();
                p
            })
    }

    fn validate(raw: schema::RawFile, default_name: &str) -> Result<Problem, FieldError> {
        let kind_str = raw.problem.kind.as_deref().ok_or_else(|| {
            field_error(
                "problem.kind",
                Reason::Missing("(\"linear\" or \"nonlinear\")"),
            )
        })?;
        let kind = match kind_str {
            "linear" => ProblemKind::Linear(linear::validate(&raw.problem)?),
            "nonlinear" => ProblemKind::Nonlinear(nonlinear::validate(&raw.problem)?),
            other => {
                return Err(field_error(
                    "problem.kind",
                    Reason::UnknownKind(other.to_string()),
                ))
            }
        };
        let (n, m, l) = match &kind {
            ProblemKind::Linear(p) => (p.n(), p.system.b.ncols(), p.n() * (p.n() + 1) / 2),
            ProblemKind::Nonlinear(p) => (p.states.len(), p.system.m(), p.basis.len()),
        };
        let linear = matches!(kind, ProblemKind::Linear(_));
        Ok(Problem {
            name: raw
                .problem
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            file: String::new(),
            description: raw.problem.description.clone(),
            online: raw
                .online
                .as_ref()
                .map(|o| settings::online(o, n, l))
                .transpose()?
                .unwrap_or_default(),
            pi: raw
                .pi
                .as_ref()
                .map(|o| settings::pi(o, n, m, l))
                .transpose()?
                .unwrap_or_default(),
            answer: raw
                .answer
                .as_ref()
                .map(|a| settings::answer(a, n, l, linear))
                .transpose()?,
            kind,
        })
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.system().n()
    }

    /// Number of operator inputs.
    pub fn m(&self) -> usize {
        self.system().m()
    }

    /// Number of adversary inputs (0 for a single-player problem).
    pub fn p(&self) -> usize {
        self.system().p()
    }

    /// The dynamics.
    pub fn system(&self) -> &(dyn DynSystem + Sync) {
        match &self.kind {
            ProblemKind::Linear(p) => &p.system,
            ProblemKind::Nonlinear(p) => &p.system,
        }
    }

    /// State names.
    pub fn states(&self) -> &[String] {
        match &self.kind {
            ProblemKind::Linear(p) => &p.states,
            ProblemKind::Nonlinear(p) => &p.states,
        }
    }

    /// Input weight `R`.
    pub fn r(&self) -> &nalgebra::DMatrix<f64> {
        match &self.kind {
            ProblemKind::Linear(p) => &p.r,
            ProblemKind::Nonlinear(p) => &p.r,
        }
    }

    /// Attenuation `γ` (with an adversary).
    pub fn gamma(&self) -> Option<f64> {
        match &self.kind {
            ProblemKind::Linear(p) => p.gamma,
            ProblemKind::Nonlinear(p) => p.gamma,
        }
    }

    /// Saturation bounds (nonlinear problems only).
    pub fn bounds(&self) -> Option<&[f64]> {
        match &self.kind {
            ProblemKind::Linear(_) => None,
            ProblemKind::Nonlinear(p) => p.bounds.as_deref(),
        }
    }

    /// Start state for online runs.
    pub fn x0(&self) -> Option<&DVector<f64>> {
        match &self.kind {
            ProblemKind::Linear(p) => p.x0.as_ref(),
            ProblemKind::Nonlinear(p) => p.x0.as_ref(),
        }
    }

    /// A non-finite value of `f`, `g`, `k` or `Q` at a finite state evaluated since the last
    /// call (the system's first, then the cost's), clearing the records; `None` for a linear
    /// problem, whose model is finite everywhere.
    pub fn non_finite(&self) -> Option<NonFiniteModel> {
        match &self.kind {
            ProblemKind::Linear(_) => None,
            ProblemKind::Nonlinear(p) => {
                let (s, q) = (p.system.non_finite(), p.q.non_finite());
                s.or(q)
            }
        }
    }

    /// State cost `Q(x)`.
    pub fn state_cost(&self, x: &[f64]) -> f64 {
        match &self.kind {
            ProblemKind::Linear(p) => p.state_cost(x),
            ProblemKind::Nonlinear(p) => p.q.eval(x),
        }
    }

    /// Names of the critic basis terms.
    pub fn basis_names(&self) -> Vec<String> {
        match &self.kind {
            ProblemKind::Linear(p) => p.basis_names(),
            ProblemKind::Nonlinear(p) => p.basis_names(),
        }
    }

    /// The critic basis: the full quadratic basis for a linear problem; for a nonlinear one
    /// saddle-core's monomial basis when every term is a plain monomial, else the
    /// expression basis (same terms, same order, exact Jacobians either way).
    pub fn basis(&self) -> Box<dyn Basis + Send + Sync> {
        match &self.kind {
            ProblemKind::Linear(p) => Box::new(p.basis()),
            ProblemKind::Nonlinear(p) => match &p.monomial {
                Some(mb) => Box::new(mb.clone()),
                None => Box::new(p.basis.clone()),
            },
        }
    }
}

/// State names: non-empty, identifiers, unique, not reserved; `n` when the length is known.
pub(crate) fn validate_states(
    names: &[String],
    n: Option<usize>,
) -> Result<Vec<String>, FieldError> {
    let field = "problem.states";
    if names.is_empty() {
        return Err(field_error(field, Reason::Dimension("is empty".into())));
    }
    if let Some(n) = n {
        if names.len() != n {
            return Err(field_error(
                field,
                Reason::Dimension(format!("has {} names but A is {n} x {n}", names.len())),
            ));
        }
    }
    for (i, s) in names.iter().enumerate() {
        if !crate::expr::parser::is_identifier(s) {
            return Err(field_error(
                format!("{field}[{i}]"),
                Reason::BadName(format!(
                    "`{s}` is not a name (letters, digits, `_`; not starting with a digit)"
                )),
            ));
        }
        if crate::expr::parser::is_reserved(s) {
            return Err(field_error(
                format!("{field}[{i}]"),
                Reason::BadName(format!("`{s}` is reserved (a function or constant)")),
            ));
        }
        if names[..i].contains(s) {
            return Err(field_error(
                format!("{field}[{i}]"),
                Reason::BadName(format!("`{s}` appears twice")),
            ));
        }
    }
    Ok(names.to_vec())
}

/// `γ`: required and positive exactly when there is an adversary (`adversary` names its map).
pub(crate) fn validate_gamma(
    gamma: Option<f64>,
    has_adversary: bool,
    adversary: &'static str,
) -> Result<Option<f64>, FieldError> {
    match (gamma, has_adversary) {
        (Some(g), true) => matrix::positive("problem.gamma", g).map(Some),
        (None, true) => Err(field_error(
            "problem.gamma",
            Reason::Missing(if adversary == "D" {
                "when D is given"
            } else {
                "when k is given"
            }),
        )),
        (Some(_), false) => Err(field_error(
            "problem.gamma",
            Reason::Invalid(format!(
                "given but there is no adversary (add {adversary} or remove gamma)"
            )),
        )),
        (None, false) => Ok(None),
    }
}
