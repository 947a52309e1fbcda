//! Scalar and matrix aliases: the one place the float type is named.
//!
//! Hot-loop code uses nalgebra's static sizes; code whose dimensions come from a file at run
//! time (problem files, the learner's basis length) uses column-major `f64` slices or
//! nalgebra's dynamic matrices sized once at construction.

/// The floating-point type used throughout saddle.
pub type Real = f64;

pub use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};
