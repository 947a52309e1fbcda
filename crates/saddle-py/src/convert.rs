//! numpy arrays to and from nalgebra matrices. The Python layer passes float64 arrays of the
//! right rank (`saddle._as_matrix`); strides of any layout are read element by element.

use nalgebra::{Complex, DMatrix};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

/// A 2-D float64 array as a matrix.
pub fn matrix(a: &PyReadonlyArray2<'_, f64>) -> DMatrix<f64> {
    let v = a.as_array();
    let (r, c) = v.dim();
    DMatrix::from_fn(r, c, |i, j| v[[i, j]])
}

/// A matrix as a new C-ordered 2-D float64 array.
pub fn array2<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Complex numbers as a 1-D complex128 array.
pub fn complex1<'py>(py: Python<'py>, z: &[Complex<f64>]) -> Bound<'py, PyArray1<Complex<f64>>> {
    z.to_vec().into_pyarray(py)
}
