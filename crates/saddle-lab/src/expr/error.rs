//! Typed parse errors carrying the position of the offending character.

use core::fmt;

/// Why an expression was rejected.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprErrorKind {
    /// The input is empty or only whitespace.
    Empty,
    /// A character that starts no token.
    UnexpectedChar(char),
    /// A token where another was expected.
    UnexpectedToken {
        /// The token found.
        found: String,
        /// What the grammar allows here.
        expected: &'static str,
    },
    /// The input ended where more was expected.
    UnexpectedEnd {
        /// What the grammar allows here.
        expected: &'static str,
    },
    /// A numeric literal that does not read as a finite `f64`.
    BadNumber(String),
    /// An identifier that is neither a state variable nor a constant.
    UnknownVariable {
        /// The identifier.
        name: String,
        /// The variables the expression may use.
        known: Vec<String>,
    },
    /// A call of a function the language does not have.
    UnknownFunction(String),
    /// A function name used without an argument in parentheses.
    MissingArgument(String),
    /// The expression tree is deeper than [`crate::expr::MAX_DEPTH`].
    TooDeep,
    /// A subexpression without variables evaluates to this non-finite value (a division by
    /// zero, an overflow, a function outside its domain).
    NonFiniteConstant(f64),
}

/// An expression that does not parse, with the 0-based character position of the problem.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("at column {}: {kind}", self.pos + 1)]
pub struct ExprError {
    /// 0-based character (not byte) offset into the source.
    pub pos: usize,
    /// What went wrong.
    pub kind: ExprErrorKind,
}

impl fmt::Display for ExprErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(f, "empty expression"),
            Self::UnexpectedChar(c) => write!(f, "unexpected character `{c}`"),
            Self::UnexpectedToken { found, expected } => {
                write!(f, "unexpected `{found}`, expected {expected}")
            }
            Self::UnexpectedEnd { expected } => {
                write!(f, "unexpected end of expression, expected {expected}")
            }
            Self::BadNumber(s) => write!(f, "number `{s}` is not a finite value"),
            Self::UnknownVariable { name, known } => {
                write!(f, "unknown variable `{name}` (known: {})", known.join(", "))
            }
            Self::UnknownFunction(name) => write!(
                f,
                "unknown function `{name}` (known: {})",
                super::ast::Func::ALL
                    .iter()
                    .map(|f| f.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Self::MissingArgument(name) => {
                write!(f, "function `{name}` needs an argument in parentheses")
            }
            Self::NonFiniteConstant(v) => write!(
                f,
                "this constant subexpression evaluates to {v} (division by zero, overflow, or a \
                 function outside its domain)"
            ),
            Self::TooDeep => write!(
                f,
                "expression nested deeper than {} levels",
                super::MAX_DEPTH
            ),
        }
    }
}
