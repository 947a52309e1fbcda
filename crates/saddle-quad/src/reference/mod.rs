//! Flat reference trajectories.
//!
//! A quadrotor is differentially flat in `(ξ, ψ)`: position and yaw with enough derivatives
//! fix the whole desired state and the feed-forward input `u_d` of eq. (11) (see
//! [`crate::flatness`]). A [`FlatReference`] therefore returns, at a time `t`, position with
//! its derivatives up to snap (4th) and yaw with its first two: exactly what eq. (11) needs
//! for thrust (acceleration), body rates (jerk, yaw rate) and torques (snap, yaw acceleration).
//!
//! References provided:
//! - [`Circle`]: the paper's (Section VI) and any other horizontal circle;
//! - [`Hover`]: a fixed point;
//! - [`FigureEight`]: a lemniscate of Gerono;
//! - [`Helix`]: a circle with a constant vertical speed;
//! - [`PolynomialTrajectory`]: minimum-snap (degree 7) or minimum-jerk (degree 5) piecewise
//!   polynomial through user waypoints, at rest at both ends;
//! - [`AnyReference`]: any of these, chosen at run time, without boxing.
//!
//! Every `flat` evaluation is allocation-free; only [`PolynomialTrajectory::new`] allocates.
//!
//! Conventions: NED (z down), so an altitude `h` above ground is `z = -h`.
//!
//! # Example: the paper's circle
//!
//! ```
//! use saddle_quad::reference::{Circle, FlatReference};
//!
//! // x = 5 cos(t/10), y = 5 sin(t/10), z = -24 (24 m up, NED), ψ = π/8.
//! let circle = Circle::paper();
//! let f = circle.flat(0.0);
//! assert!((f.position.x - 5.0).abs() < 1e-12);
//! assert!((f.position.z + 24.0).abs() < 1e-12);
//! // Tangential speed r ω = 0.5 m/s along +y at t = 0.
//! assert!((f.velocity.y - 0.5).abs() < 1e-12);
//! // Centripetal acceleration r ω² = 0.05 m/s² towards the centre.
//! assert!((f.acceleration.x + 0.05).abs() < 1e-12);
//! assert_eq!(f.yaw, core::f64::consts::FRAC_PI_8);
//! ```

mod band;
mod circle;
mod error;
mod figure_eight;
mod harmonic;
mod helix;
mod hover;
mod polynomial;

pub use circle::Circle;
pub use error::ReferenceError;
pub use figure_eight::FigureEight;
pub use helix::Helix;
pub use hover::Hover;
pub use polynomial::{PolynomialTrajectory, Smoothness, Waypoint};

use alloc::boxed::Box;
use saddle_core::check;
use saddle_core::math::{Real, Vector3};

/// Flat outputs at one instant: position `ξ_d` with derivatives up to snap, yaw `ψ_d` with
/// its first two derivatives (inertial NED frame, SI units, radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlatOutput {
    /// Position `ξ_d` (m).
    pub position: Vector3<Real>,
    /// Velocity `ξ_d'` (m/s).
    pub velocity: Vector3<Real>,
    /// Acceleration `ξ_d''` (m/s²).
    pub acceleration: Vector3<Real>,
    /// Jerk `ξ_d'''` (m/s³).
    pub jerk: Vector3<Real>,
    /// Snap `ξ_d''''` (m/s⁴).
    pub snap: Vector3<Real>,
    /// Yaw `ψ_d` (rad).
    pub yaw: Real,
    /// Yaw rate `ψ_d'` (rad/s).
    pub yaw_rate: Real,
    /// Yaw acceleration `ψ_d''` (rad/s²).
    pub yaw_acceleration: Real,
}

impl FlatOutput {
    /// At rest at `position` with heading `yaw`: every derivative zero.
    pub fn at_rest(position: Vector3<Real>, yaw: Real) -> Self {
        Self {
            position,
            yaw,
            ..Self::default()
        }
    }

    /// The `order`-th time derivative of position (0 = position ... 4 = snap); zero beyond.
    pub fn position_derivative(&self, order: usize) -> Vector3<Real> {
        match order {
            0 => self.position,
            1 => self.velocity,
            2 => self.acceleration,
            3 => self.jerk,
            4 => self.snap,
            _ => Vector3::zeros(),
        }
    }

    /// The `order`-th time derivative of yaw (0 = yaw, 1 = rate, 2 = acceleration); `None`
    /// beyond, since a reference does not carry it.
    pub fn yaw_derivative(&self, order: usize) -> Option<Real> {
        match order {
            0 => Some(self.yaw),
            1 => Some(self.yaw_rate),
            2 => Some(self.yaw_acceleration),
            _ => None,
        }
    }
}

/// A flat reference trajectory: `(ξ_d, ψ_d)` and their derivatives as functions of time.
///
/// Implementations must not allocate in [`flat`](FlatReference::flat), and must be defined
/// for every finite `t` (hold the end state outside a finite time span).
pub trait FlatReference {
    /// Flat outputs at time `t` (s).
    fn flat(&self, t: Real) -> FlatOutput;
}

impl<T: FlatReference + ?Sized> FlatReference for &T {
    fn flat(&self, t: Real) -> FlatOutput {
        (**self).flat(t)
    }
}

impl<T: FlatReference + ?Sized> FlatReference for Box<T> {
    fn flat(&self, t: Real) -> FlatOutput {
        (**self).flat(t)
    }
}

/// Any of the provided references, for static dispatch where the kind is chosen at run time
/// (a scenario file): `Clone`, no boxing, and [`FlatReference`] forwards to the variant.
#[derive(Clone, Debug, PartialEq)]
pub enum AnyReference {
    /// A horizontal circle.
    Circle(Circle),
    /// A fixed point.
    Hover(Hover),
    /// A lemniscate of Gerono.
    FigureEight(FigureEight),
    /// A climbing circle.
    Helix(Helix),
    /// A minimum-snap / minimum-jerk polynomial through waypoints.
    Polynomial(PolynomialTrajectory),
}

impl FlatReference for AnyReference {
    #[inline]
    fn flat(&self, t: Real) -> FlatOutput {
        match self {
            AnyReference::Circle(r) => r.flat(t),
            AnyReference::Hover(r) => r.flat(t),
            AnyReference::FigureEight(r) => r.flat(t),
            AnyReference::Helix(r) => r.flat(t),
            AnyReference::Polynomial(r) => r.flat(t),
        }
    }
}

macro_rules! any_from {
    ($($variant:ident),*) => {$(
        impl From<$variant> for AnyReference {
            fn from(r: $variant) -> Self {
                AnyReference::$variant(r)
            }
        }
    )*};
}
any_from!(Circle, Hover, FigureEight, Helix);

impl From<PolynomialTrajectory> for AnyReference {
    fn from(r: PolynomialTrajectory) -> Self {
        AnyReference::Polynomial(r)
    }
}

/// Heading profile `ψ(t) = initial + rate t` shared by the analytic references.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct YawProfile {
    /// Heading at `t = 0` (rad).
    pub initial: Real,
    /// Constant yaw rate (rad/s).
    pub rate: Real,
}

impl YawProfile {
    /// A constant heading.
    pub const fn constant(yaw: Real) -> Self {
        Self {
            initial: yaw,
            rate: 0.0,
        }
    }

    /// Checks that both fields are finite.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        check::finite("yaw.initial", self.initial)?;
        check::finite("yaw.rate", self.rate)?;
        Ok(())
    }

    /// `(ψ, ψ', ψ'')` at time `t`.
    #[inline]
    pub fn eval(&self, t: Real) -> (Real, Real, Real) {
        (self.initial + self.rate * t, self.rate, 0.0)
    }

    #[inline]
    fn write(&self, t: Real, out: &mut FlatOutput) {
        let (y, yd, ydd) = self.eval(t);
        out.yaw = y;
        out.yaw_rate = yd;
        out.yaw_acceleration = ydd;
    }
}
