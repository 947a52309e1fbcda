//! Checks on matrices read from a file: shape, finiteness, symmetry, definiteness.

use super::error::{field_error, FieldError, Reason};
use super::schema::Rows;
use nalgebra::DMatrix;

type R<T> = Result<T, FieldError>;

/// Relative tolerance for symmetry: hand-written decimals are symmetric exactly, a computed
/// matrix pasted in carries round-off of order 1e-15; 1e-10 accepts both.
const SYM_TOL: f64 = 1e-10;
/// Relative eigenvalue tolerance below which a matrix is called singular: a few hundred ulps
/// of the matrix norm, the accuracy of the symmetric eigen-solver.
const EIG_TOL: f64 = 1e-13;

/// Converts rows into a matrix: non-empty, rectangular, finite.
pub fn from_rows(field: &str, rows: &Rows) -> R<DMatrix<f64>> {
    let nr = rows.len();
    let nc = rows.first().map_or(0, Vec::len);
    if nr == 0 || nc == 0 {
        return Err(field_error(
            field,
            Reason::Dimension("is empty (need at least one row and one column)".into()),
        ));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != nc {
            return Err(field_error(
                field,
                Reason::Dimension(format!(
                    "row {} has {} entries but row 1 has {nc} (rows must have equal length)",
                    i + 1,
                    row.len()
                )),
            ));
        }
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(field_error(
                field,
                Reason::NotFinite(format!("[{}][{}] = {}", i + 1, j + 1, row[j])),
            ));
        }
    }
    Ok(DMatrix::from_fn(nr, nc, |i, j| rows[i][j]))
}

/// Requires the shape `rows x cols` (`None` = any number of columns).
pub fn shape(field: &str, m: &DMatrix<f64>, rows: usize, cols: Option<usize>, what: &str) -> R<()> {
    let ok = m.nrows() == rows && cols.is_none_or(|c| m.ncols() == c);
    if ok {
        return Ok(());
    }
    let want = match cols {
        Some(c) => format!("{rows} x {c}"),
        None => format!("{rows} rows"),
    };
    Err(field_error(
        field,
        Reason::Dimension(format!(
            "is {} x {} but must be {want} ({what})",
            m.nrows(),
            m.ncols()
        )),
    ))
}

/// Requires a finite vector of length `n`.
pub fn vector(field: &str, v: &[f64], n: usize, what: &str) -> R<nalgebra::DVector<f64>> {
    if v.len() != n {
        return Err(field_error(
            field,
            Reason::Dimension(format!(
                "has {} entries but must have {n} ({what})",
                v.len()
            )),
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(field_error(
            field,
            Reason::NotFinite(format!("[{}] = {}", i + 1, v[i])),
        ));
    }
    Ok(nalgebra::DVector::from_column_slice(v))
}

fn scale(m: &DMatrix<f64>) -> f64 {
    m.amax().max(1.0)
}

/// Requires symmetry, then returns the smallest eigenvalue.
fn min_eigenvalue(field: &str, m: &DMatrix<f64>) -> R<f64> {
    let asym = (m - m.transpose()).amax();
    if asym > SYM_TOL * scale(m) {
        return Err(field_error(field, Reason::NotSymmetric(asym)));
    }
    let sym = (m + m.transpose()) * 0.5;
    Ok(sym.symmetric_eigenvalues().min())
}

/// Requires a symmetric positive definite matrix.
pub fn positive_definite(field: &str, m: &DMatrix<f64>) -> R<()> {
    let min = min_eigenvalue(field, m)?;
    if min <= EIG_TOL * scale(m) {
        return Err(field_error(field, Reason::NotPositiveDefinite(min)));
    }
    Ok(())
}

/// Requires a symmetric positive semidefinite matrix.
pub fn positive_semidefinite(field: &str, m: &DMatrix<f64>) -> R<()> {
    let min = min_eigenvalue(field, m)?;
    if min < -EIG_TOL * scale(m) {
        return Err(field_error(
            field,
            Reason::NotPositiveSemidefinite(format!("smallest eigenvalue {min:.6e}")),
        ));
    }
    Ok(())
}

/// Requires a finite, strictly positive scalar.
pub fn positive(field: &str, v: f64) -> R<f64> {
    use saddle_core::check;
    check::finite(field, v)
        .and_then(|v| check::positive(field, v))
        .map_err(|e| field_error(field, Reason::Value(e.problem)))
}
