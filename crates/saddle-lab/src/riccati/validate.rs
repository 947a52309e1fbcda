//! Input checks shared by the solvers: dimensions, finiteness, symmetry, definiteness.
//!
//! Every check names the offending matrix, so a problem file with a wrong `R` says so.

use nalgebra::DMatrix;

/// Bad input to a solver: the message names the matrix (or option) and the problem.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A matrix has the wrong shape.
    #[error("matrix {matrix}: expected {expected_rows}x{expected_cols}, found {rows}x{cols}")]
    Dimension {
        /// Name of the matrix (`"A"`, `"B"`, ...).
        matrix: &'static str,
        /// Rows required.
        expected_rows: usize,
        /// Columns required.
        expected_cols: usize,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
    },
    /// A matrix has a NaN or infinite entry.
    #[error("matrix {matrix} has a non-finite entry at ({row}, {col})")]
    NotFinite {
        /// Name of the matrix.
        matrix: &'static str,
        /// Row of the first bad entry.
        row: usize,
        /// Column of the first bad entry.
        col: usize,
    },
    /// A matrix that must be symmetric is not (relative asymmetry above `1e-10`).
    #[error("matrix {matrix} is not symmetric (max |M - M'| = {asymmetry:e})")]
    NotSymmetric {
        /// Name of the matrix.
        matrix: &'static str,
        /// Largest `|M_ij - M_ji|`.
        asymmetry: f64,
    },
    /// A matrix that must be positive definite is not.
    #[error("matrix {matrix} is not positive definite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveDefinite {
        /// Name of the matrix.
        matrix: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// A matrix that must be positive semidefinite is not.
    #[error(
        "matrix {matrix} is not positive semidefinite (smallest eigenvalue {min_eigenvalue:e})"
    )]
    NotPositiveSemidefinite {
        /// Name of the matrix.
        matrix: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
    },
    /// The attenuation level γ must be positive and finite.
    #[error("gamma must be positive and finite, got {gamma}")]
    InvalidGamma {
        /// The value given.
        gamma: f64,
    },
    /// An option (tolerance, iteration limit, sample count, ...) is out of range.
    #[error("option {name}: {problem}")]
    InvalidOption {
        /// Name of the option field.
        name: &'static str,
        /// What is wrong with it.
        problem: &'static str,
    },
}

/// Relative tolerance for symmetry of `Q` and `R`: entries are user data typed with ~16
/// digits, so anything beyond rounding noise (1e-10 of the largest entry) is a real error.
const SYMMETRY_TOL: f64 = 1e-10;

/// Tolerance for "semidefinite": eigenvalues above `-PSD_TOL * max|λ|` count as zero, since a
/// symmetric eigensolver is backward stable to a few ulps of the norm.
const PSD_TOL: f64 = 1e-12;

/// Checks that `m` is `rows x cols` and finite.
pub(crate) fn check_shape(
    matrix: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), InputError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(InputError::Dimension {
            matrix,
            expected_rows: rows,
            expected_cols: cols,
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    check_finite(matrix, m)
}

/// Checks that every entry of `m` is finite.
pub(crate) fn check_finite(matrix: &'static str, m: &DMatrix<f64>) -> Result<(), InputError> {
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            if !m[(r, c)].is_finite() {
                return Err(InputError::NotFinite {
                    matrix,
                    row: r,
                    col: c,
                });
            }
        }
    }
    Ok(())
}

/// Checks that the square matrix `m` is symmetric to rounding.
pub(crate) fn check_symmetric(matrix: &'static str, m: &DMatrix<f64>) -> Result<(), InputError> {
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let asymmetry = (m - m.transpose()).amax();
    if asymmetry > SYMMETRY_TOL * scale {
        return Err(InputError::NotSymmetric { matrix, asymmetry });
    }
    Ok(())
}

/// Smallest eigenvalue of the symmetric part of `m`.
pub(crate) fn min_symmetric_eigenvalue(m: &DMatrix<f64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    let sym = (m + m.transpose()) * 0.5;
    sym.symmetric_eigenvalues().min()
}

/// Checks `m = m' ≻ 0`.
pub(crate) fn check_positive_definite(
    matrix: &'static str,
    m: &DMatrix<f64>,
) -> Result<(), InputError> {
    check_symmetric(matrix, m)?;
    let sym = (m + m.transpose()) * 0.5;
    if sym.clone().cholesky().is_none() {
        return Err(InputError::NotPositiveDefinite {
            matrix,
            min_eigenvalue: min_symmetric_eigenvalue(m),
        });
    }
    Ok(())
}

/// Checks `m = m' ⪰ 0` (to rounding, see [`PSD_TOL`]).
pub(crate) fn check_positive_semidefinite(
    matrix: &'static str,
    m: &DMatrix<f64>,
) -> Result<(), InputError> {
    check_symmetric(matrix, m)?;
    let lmin = min_symmetric_eigenvalue(m);
    if lmin < -PSD_TOL * m.amax().max(f64::MIN_POSITIVE) {
        return Err(InputError::NotPositiveSemidefinite {
            matrix,
            min_eigenvalue: lmin,
        });
    }
    Ok(())
}

/// Checks a tolerance option: positive and finite.
pub(crate) fn check_tolerance(name: &'static str, tol: f64) -> Result<(), InputError> {
    if tol.is_finite() && tol > 0.0 {
        Ok(())
    } else {
        Err(InputError::InvalidOption {
            name,
            problem: "must be positive and finite",
        })
    }
}
