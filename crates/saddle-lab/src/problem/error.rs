//! Problem-file errors: every one names the file, the field and the reason.

use crate::expr::ExprError;

/// Why a field was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Reason {
    /// A required field is absent.
    #[error("missing (required {0})")]
    Missing(&'static str),
    /// A field that this kind of problem does not use.
    #[error("not used by a {kind} problem{hint}")]
    NotApplicable {
        /// The problem kind.
        kind: &'static str,
        /// A suggestion, starting with "; " (or empty).
        hint: &'static str,
    },
    /// The `kind` is not one of the known kinds.
    #[error("unknown kind `{0}` (expected `linear` or `nonlinear`)")]
    UnknownKind(String),
    /// Wrong shape.
    #[error("{0}")]
    Dimension(String),
    /// A NaN or infinite entry.
    #[error("entry {0} is not finite")]
    NotFinite(String),
    /// A matrix that must be symmetric is not.
    #[error("not symmetric (largest |M - Mᵀ| entry {0:.3e})")]
    NotSymmetric(f64),
    /// A matrix that must be positive definite is not.
    #[error("not positive definite (smallest eigenvalue {0:.6e})")]
    NotPositiveDefinite(f64),
    /// A matrix or function that must be positive semidefinite is not.
    #[error("not positive semidefinite ({0})")]
    NotPositiveSemidefinite(String),
    /// A matrix that must be diagonal is not.
    #[error("must be diagonal {0}")]
    NotDiagonal(&'static str),
    /// A scalar fails a value check (finite, positive, non-negative).
    #[error(transparent)]
    Value(saddle_core::check::Problem),
    /// An expression that does not parse.
    #[error("expression `{source_text}` {error}")]
    Expression {
        /// The expression text.
        source_text: String,
        /// The parse error (with its column).
        error: ExprError,
    },
    /// A name that is not a valid state variable name.
    #[error("{0}")]
    BadName(String),
    /// Basis terms that are linearly dependent.
    #[error("{0}")]
    Dependent(String),
    /// Any other invalid value.
    #[error("{0}")]
    Invalid(String),
}

/// A problem file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax error or a key the schema does not know (the message names it).
    #[error("{file}: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A field with an invalid value.
    #[error("{file}: field `{field}`: {reason}")]
    Field {
        /// The file.
        file: String,
        /// The field, e.g. `problem.A` or `problem.g[1][0]`.
        field: String,
        /// What is wrong with it (boxed: keeps `Result<_, ProblemError>` small).
        reason: Box<Reason>,
    },
}

impl ProblemError {
    /// The field the error is about, when it is about one field.
    pub fn field(&self) -> Option<&str> {
        match self {
            Self::Field { field, .. } => Some(field),
            _ => None,
        }
    }

    /// The reason, for field errors.
    pub fn reason(&self) -> Option<&Reason> {
        match self {
            Self::Field { reason, .. } => Some(reason),
            _ => None,
        }
    }
}

/// A field error of a problem file before the file name is attached: the workspace's one
/// field-error type with the problem file's own reasons.
pub(crate) type FieldError = saddle_core::check::FieldError<Reason>;

/// The error for `field` (any string, copied) with `reason`.
pub(crate) fn field_error(field: impl Into<String>, reason: Reason) -> FieldError {
    FieldError::new(field.into(), reason)
}

/// Attaches the file name.
pub(crate) trait InFile {
    /// The error as [`ProblemError::Field`] of `file`.
    fn in_file(self, file: &str) -> ProblemError;
}

impl InFile for FieldError {
    fn in_file(self, file: &str) -> ProblemError {
        ProblemError::Field {
            file: file.to_string(),
            field: self.field.into_owned(),
            reason: Box::new(self.problem),
        }
    }
}
