//! Typed construction errors of the references.

use saddle_core::check::FieldError;
use saddle_core::math::Real;

/// Why a reference could not be built from the given parameters.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A parameter is NaN or infinite, or not positive where it must be; for a waypoint the
    /// path names it, `waypoints[2].position[1]`.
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
