//! Checks of input values that name the field they fail on: the one error type that every
//! validator of the workspace returns, wrapped by each crate's own error enum.
//!
//! A user who mistypes a mass, a weight or a bound in any file gets the same message shape,
//! ``field `path`: must be finite and positive (> 0), got -1``, with the dotted path of the key. The
//! checks copy the path only when they fail, so a passing check never allocates.

use alloc::borrow::Cow;
use alloc::string::String;

use crate::math::Real;

/// What is wrong with a value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Problem {
    /// NaN or infinite.
    #[error("must be finite, got {0}")]
    NotFinite(Real),
    /// Not strictly positive (or not finite, for a check that needs both).
    #[error("must be finite and positive (> 0), got {0}")]
    NotPositive(Real),
    /// Positive but subnormal (below `f64::MIN_POSITIVE`, about 2.2e-308): no physical
    /// quantity of a vehicle or a game is that small, and dividing by it overflows.
    #[error("must be at least 2.2e-308 (a normal number), got {0:e}")]
    Subnormal(Real),
    /// Negative (or not finite).
    #[error("must be finite and non-negative (>= 0), got {0}")]
    Negative(Real),
    /// A bound that may be infinite (switched off) but must be > 0.
    #[error("must be > 0, or inf to switch it off, got {0}")]
    NotPositiveBound(Real),
    /// A count of zero (or an empty list) where at least one is needed.
    #[error("must be at least 1")]
    Zero,
    /// A count above the limit buffers are sized for (a typo such as `1e15` would otherwise
    /// abort the process when they are allocated).
    #[error("is {value}, above the limit {limit}")]
    TooLarge {
        /// The count given.
        value: usize,
        /// The largest accepted.
        limit: usize,
    },
    /// A value outside its open interval `(lower, upper)`.
    #[error("must be in the open interval ({lower}, {upper}), got {value}")]
    OutOfRange {
        /// Lower end (excluded).
        lower: Real,
        /// Upper end (excluded).
        upper: Real,
        /// Offending value.
        value: Real,
    },
    /// An upper bound below the lower bound it pairs with.
    #[error("must be at least its lower bound {lower}, got {value}")]
    BelowLower {
        /// The lower bound.
        lower: Real,
        /// Offending value.
        value: Real,
    },
    /// A vector or matrix of the wrong size.
    #[error("has dimension {got}, expected {expected}")]
    Dimension {
        /// Expected dimension.
        expected: usize,
        /// Actual dimension.
        got: usize,
    },
    /// A matrix that must be symmetric positive definite is not.
    #[error("must be symmetric positive definite")]
    NotPositiveDefinite,
    /// Any other requirement, in words.
    #[error("{0}")]
    Invalid(Cow<'static, str>),
}

/// A value that fails a check, with the dotted path of its field.
///
/// `P` is what is wrong with it: the numeric checks' [`Problem`] by default; a reader with
/// reasons of its own (a problem file's missing keys, unparsable expressions) uses the same
/// type with its own reason enum, so every field error of the workspace has one shape.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("field `{field}`: {problem}")]
pub struct FieldError<P = Problem> {
    /// Dotted path of the field (`"mass"`, `"perturb.faults[0].time"`).
    pub field: Cow<'static, str>,
    /// What is wrong with it.
    pub problem: P,
}

impl<P> FieldError<P> {
    /// The error for `field` with `problem`.
    pub fn new(field: impl Into<Cow<'static, str>>, problem: P) -> Self {
        Self {
            field: field.into(),
            problem,
        }
    }

    /// The same error under another path (e.g. the key a file sets it by).
    pub fn renamed(self, field: impl Into<Cow<'static, str>>) -> Self {
        Self {
            field: field.into(),
            problem: self.problem,
        }
    }
}

impl FieldError {
    /// A requirement that is not one of the numeric checks, in words.
    pub fn invalid(
        field: impl Into<Cow<'static, str>>,
        problem: impl Into<Cow<'static, str>>,
    ) -> Self {
        Self::new(field, Problem::Invalid(problem.into()))
    }
}

/// `Ok(v)` if `v` is finite.
pub fn finite(field: &str, v: Real) -> Result<Real, FieldError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(FieldError::new(String::from(field), Problem::NotFinite(v)))
    }
}

/// `Ok(v)` if `v` is finite, `> 0` and a normal number (see [`Problem::Subnormal`]).
pub fn positive(field: &str, v: Real) -> Result<Real, FieldError> {
    if v.is_normal() && v > 0.0 {
        Ok(v)
    } else if v.is_finite() && v > 0.0 {
        Err(FieldError::new(String::from(field), Problem::Subnormal(v)))
    } else {
        Err(FieldError::new(
            String::from(field),
            Problem::NotPositive(v),
        ))
    }
}

/// `Ok(v)` if `v` is finite and either zero or a normal number: for the entries of weights
/// and matrices, where 0 means something but a subnormal (below 2.2e-308) means nothing and
/// stalls what factorises it (an SVD of `1e-320 I` never converges).
pub fn finite_normal(field: &str, v: Real) -> Result<Real, FieldError> {
    if v == 0.0 || v.is_normal() {
        Ok(v)
    } else if v.is_finite() {
        Err(FieldError::new(String::from(field), Problem::Subnormal(v)))
    } else {
        Err(FieldError::new(String::from(field), Problem::NotFinite(v)))
    }
}

/// [`finite_normal`] of every entry; the error names the entry, `field[i]`.
pub fn finite_normal_all(field: &str, xs: &[Real]) -> Result<(), FieldError> {
    for (i, &x) in xs.iter().enumerate() {
        finite_normal("", x).map_err(|e| e.renamed(alloc::format!("{field}[{i}]")))?;
    }
    Ok(())
}

/// `Ok(v)` if `v` is finite and `>= 0`.
pub fn non_negative(field: &str, v: Real) -> Result<Real, FieldError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(FieldError::new(String::from(field), Problem::Negative(v)))
    }
}

/// `Ok(v)` if `v > 0`, `+inf` included (a bound that is switched off); NaN fails.
pub fn positive_bound(field: &str, v: Real) -> Result<Real, FieldError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(FieldError::new(
            String::from(field),
            Problem::NotPositiveBound(v),
        ))
    }
}

/// `Ok(n)` if `n` is at least 1 and at most `limit`.
pub fn count(field: &str, n: usize, limit: usize) -> Result<usize, FieldError> {
    if n == 0 {
        Err(FieldError::new(String::from(field), Problem::Zero))
    } else if n > limit {
        Err(FieldError::new(
            String::from(field),
            Problem::TooLarge { value: n, limit },
        ))
    } else {
        Ok(n)
    }
}

/// `Ok(())` if `got == expected`.
pub fn dimension(field: &str, got: usize, expected: usize) -> Result<(), FieldError> {
    if got == expected {
        Ok(())
    } else {
        Err(FieldError::new(
            String::from(field),
            Problem::Dimension { expected, got },
        ))
    }
}

/// `Ok(())` if every entry is finite; the error names the entry, `field[i]`.
pub fn finite_all(field: &str, xs: &[Real]) -> Result<(), FieldError> {
    match xs.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(FieldError::new(
            alloc::format!("{field}[{i}]"),
            Problem::NotFinite(xs[i]),
        )),
    }
}

/// `Ok(())` if every entry of a matrix with `rows` rows, stored column by column (nalgebra's
/// `as_slice()`), is finite; the error names the entry as `field[(row, column)]`.
pub fn finite_matrix(field: &str, rows: usize, entries: &[Real]) -> Result<(), FieldError> {
    match entries.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(FieldError::new(
            alloc::format!("{field}[({}, {})]", i % rows.max(1), i / rows.max(1)),
            Problem::NotFinite(entries[i]),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_accepts_its_domain_and_names_the_field() {
        assert_eq!(positive("mass", 0.5), Ok(0.5));
        for bad in [0.0, -1.0, Real::NAN, Real::INFINITY] {
            let e = positive("mass", bad).unwrap_err();
            assert_eq!(e.field, "mass");
            assert!(matches!(e.problem, Problem::NotPositive(_)));
        }
        let e = positive("mass", 1e-320).unwrap_err();
        assert!(matches!(e.problem, Problem::Subnormal(_)));
        assert_eq!(positive("mass", Real::MIN_POSITIVE), Ok(Real::MIN_POSITIVE));
        for ok in [0.0, -0.0, -3.0, Real::MIN_POSITIVE, 1e300] {
            assert_eq!(finite_normal("q", ok), Ok(ok));
        }
        let e = finite_normal("q", -1e-320).unwrap_err();
        assert!(matches!(e.problem, Problem::Subnormal(_)));
        assert!(matches!(
            finite_normal("q", Real::NAN).unwrap_err().problem,
            Problem::NotFinite(_)
        ));
        let e = finite_normal_all("r", &[1.0, 0.0, 5e-324]).unwrap_err();
        assert_eq!(e.field, "r[2]");
        assert_eq!(non_negative("drag", 0.0), Ok(0.0));
        assert!(non_negative("drag", -1e-300).is_err());
        assert!(non_negative("drag", Real::INFINITY).is_err());
        assert_eq!(positive_bound("tilt", Real::INFINITY), Ok(Real::INFINITY));
        assert!(positive_bound("tilt", Real::NAN).is_err());
        assert!(positive_bound("tilt", 0.0).is_err());
        assert_eq!(finite("yaw", -3.0), Ok(-3.0));
        assert!(finite("yaw", Real::NAN).is_err());
        let e = finite_all("q", &[1.0, 2.0, Real::NEG_INFINITY]).unwrap_err();
        assert_eq!(e.field, "q[2]");
        assert_eq!(
            alloc::string::ToString::to_string(&e),
            "field `q[2]`: must be finite, got -inf"
        );
        assert_eq!(e.renamed("controller.q[2]").field, "controller.q[2]");
        // Column-major 2x3: entry 3 is row 1, column 1; entry 4 is row 0, column 2.
        let mut m = [0.0; 6];
        assert!(finite_matrix("k", 2, &m).is_ok());
        m[4] = Real::NAN;
        assert_eq!(finite_matrix("k", 2, &m).unwrap_err().field, "k[(0, 2)]");
        m[3] = Real::INFINITY;
        assert_eq!(finite_matrix("k", 2, &m).unwrap_err().field, "k[(1, 1)]");
        assert_eq!(count("terms", 3, 10), Ok(3));
        assert_eq!(count("terms", 0, 10).unwrap_err().problem, Problem::Zero);
        assert_eq!(
            count("terms", 11, 10).unwrap_err().problem,
            Problem::TooLarge {
                value: 11,
                limit: 10
            }
        );
        assert!(dimension("x0", 2, 2).is_ok());
        assert_eq!(
            alloc::string::ToString::to_string(&dimension("x0", 3, 2).unwrap_err()),
            "field `x0`: has dimension 3, expected 2"
        );
    }
}
