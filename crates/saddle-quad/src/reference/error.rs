//! Typed construction errors of the references.

use saddle_core::check::{self, FieldError};
use saddle_core::math::Real;

/// Why a reference could not be built from the given parameters.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A parameter is NaN or infinite, or not positive where it must be.
    #[error("reference {0}")]
    Field(#[from] FieldError),
    /// A polynomial trajectory needs at least two waypoints.
    #[error("a polynomial trajectory needs at least 2 waypoints, got {count}")]
    TooFewWaypoints {
        /// Number of waypoints given.
        count: usize,
    },
    /// Waypoint times must increase strictly.
    #[error("waypoint {index}: time {time} is not after the previous waypoint's time {previous}")]
    NonIncreasingTime {
        /// Index of the waypoint whose time is out of order.
        index: usize,
        /// Its time.
        time: Real,
        /// The previous waypoint's time.
        previous: Real,
    },
    /// A waypoint holds a NaN or infinite value.
    #[error("waypoint {index}: {field} must be finite, got {value}")]
    NonFiniteWaypoint {
        /// Index of the waypoint.
        index: usize,
        /// Which field (`time`, `position.x`, ..., `yaw`).
        field: &'static str,
        /// The offending value.
        value: Real,
    },
    /// The knot conditions could not be solved accurately: segment durations so uneven
    /// (ratios of ~1e3 to 1e4 and beyond for minimum snap) that the linear system is
    /// numerically singular and the waypoints would be missed.
    #[error("the polynomial's knot conditions are numerically singular (segment durations from {shortest} s to {longest} s)")]
    SingularKnots {
        /// Shortest segment duration (s).
        shortest: Real,
        /// Longest segment duration (s).
        longest: Real,
    },
}

/// `Ok` if `value` is finite, else the field error naming `field`.
pub(crate) fn finite(field: &'static str, value: Real) -> Result<(), ReferenceError> {
    check::finite(field, value)?;
    Ok(())
}

/// `Ok` if `value` is finite and `> 0`.
pub(crate) fn positive(field: &'static str, value: Real) -> Result<(), ReferenceError> {
    check::positive(field, value)?;
    Ok(())
}

/// `Ok` if all three components are finite; `fields` names them.
pub(crate) fn finite3(
    fields: [&'static str; 3],
    v: &saddle_core::math::Vector3<Real>,
) -> Result<(), ReferenceError> {
    for (f, x) in fields.iter().zip(v.iter()) {
        finite(f, *x)?;
    }
    Ok(())
}
