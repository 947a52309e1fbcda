//! Horizontal circle at constant speed: the paper's reference (Section VI).

use super::harmonic::{cos_derivatives, sin_derivatives};
use super::{FlatOutput, FlatReference, ReferenceError, YawProfile};
use saddle_core::check::{finite, finite_all, positive};
use saddle_core::math::{Real, Vector3};

/// `ξ_d(t) = c + r [cos(ω t + φ₀), sin(ω t + φ₀), 0]`, `ψ_d(t) = ψ₀ + ψ' t`.
///
/// Positive `angular_rate` turns from +x (north) towards +y (east), i.e. clockwise seen
/// from above in NED. The paper's circle is [`Circle::paper`]: `r = 5 m`, `ω = 0.1 rad/s`
/// (period 20π s), centre `(0, 0, -24)` (24 m up), `ψ = π/8`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre `c` (m, NED); its z is the altitude, negative above ground.
    pub center: Vector3<Real>,
    /// Radius `r` (m), positive.
    pub radius: Real,
    /// Angular rate `ω` (rad/s); any finite value, zero holds still at the start point.
    pub angular_rate: Real,
    /// Phase `φ₀` (rad) at `t = 0`.
    pub phase: Real,
    /// Heading profile.
    pub yaw: YawProfile,
}

impl Default for Circle {
    /// The paper's circle.
    fn default() -> Self {
        Self::paper()
    }
}

impl Circle {
    /// The paper's circle: `x = 5 cos(t/10)`, `y = 5 sin(t/10)`, `z = -24`, `ψ = π/8`.
    pub fn paper() -> Self {
        Self {
            center: Vector3::new(0.0, 0.0, -24.0),
            radius: 5.0,
            angular_rate: 0.1,
            phase: 0.0,
            yaw: YawProfile::constant(core::f64::consts::FRAC_PI_8),
        }
    }

    /// A validated circle with phase zero and constant heading `yaw`.
    pub fn new(
        center: Vector3<Real>,
        radius: Real,
        angular_rate: Real,
        yaw: Real,
    ) -> Result<Self, ReferenceError> {
        let c = Self {
            center,
            radius,
            angular_rate,
            phase: 0.0,
            yaw: YawProfile::constant(yaw),
        };
        c.validate()?;
        Ok(c)
    }

    /// A validated circle flown once every `period` seconds (`ω = 2π / period`).
    pub fn with_period(
        center: Vector3<Real>,
        radius: Real,
        period: Real,
        yaw: Real,
    ) -> Result<Self, ReferenceError> {
        positive("period", period)?;
        Self::new(center, radius, 2.0 * core::f64::consts::PI / period, yaw)
    }

    /// Checks every field: finite, and a positive radius.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        finite_all("center", self.center.as_slice())?;
        positive("radius", self.radius)?;
        finite("angular_rate", self.angular_rate)?;
        finite("phase", self.phase)?;
        self.yaw.validate()
    }

    /// Speed along the circle `|r ω|` (m/s).
    pub fn speed(&self) -> Real {
        (self.radius * self.angular_rate).abs()
    }

    /// Centripetal acceleration `r ω²` (m/s²).
    pub fn centripetal_acceleration(&self) -> Real {
        self.radius * self.angular_rate * self.angular_rate
    }
}

impl FlatReference for Circle {
    fn flat(&self, t: Real) -> FlatOutput {
        let x = cos_derivatives(self.radius, self.angular_rate, self.phase, t);
        let y = sin_derivatives(self.radius, self.angular_rate, self.phase, t);
        let mut out = FlatOutput {
            position: self.center + Vector3::new(x[0], y[0], 0.0),
            velocity: Vector3::new(x[1], y[1], 0.0),
            acceleration: Vector3::new(x[2], y[2], 0.0),
            jerk: Vector3::new(x[3], y[3], 0.0),
            snap: Vector3::new(x[4], y[4], 0.0),
            ..FlatOutput::default()
        };
        self.yaw.write(t, &mut out);
        out
    }
}
