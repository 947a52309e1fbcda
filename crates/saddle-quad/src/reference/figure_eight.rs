//! Figure eight: a (scaled) lemniscate of Gerono in a horizontal plane.

use super::harmonic::sin_derivatives;
use super::{FlatOutput, FlatReference, ReferenceError, YawProfile};
use saddle_core::check::{finite, finite_all, positive};
use saddle_core::math::{Real, Vector3};

/// `x = c_x + a_x sin s`, `y = c_y + a_y sin 2s`, `z = c_z`, with `s = ω t + φ₀`.
///
/// The lemniscate of Gerono `(cos u, sin u cos u)` up to scaling and a quarter-period shift:
/// with `a_y = a_x / 2` it is Gerono's curve exactly. It passes the centre (its crossing
/// point) at `s = 0` and `s = π`; `x` makes one oscillation and `y` two per period `2π / ω`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FigureEight {
    /// Centre, the crossing point (m, NED).
    pub center: Vector3<Real>,
    /// Half-width `a_x` along x (m), positive.
    pub amplitude_x: Real,
    /// Half-width `a_y` along y (m), positive.
    pub amplitude_y: Real,
    /// Angular rate `ω` of the parameter `s` (rad/s).
    pub angular_rate: Real,
    /// Phase `φ₀` (rad) at `t = 0`.
    pub phase: Real,
    /// Heading profile.
    pub yaw: YawProfile,
}

impl FigureEight {
    /// A validated figure eight with phase zero and constant heading.
    pub fn new(
        center: Vector3<Real>,
        amplitude_x: Real,
        amplitude_y: Real,
        angular_rate: Real,
        yaw: Real,
    ) -> Result<Self, ReferenceError> {
        let f = Self {
            center,
            amplitude_x,
            amplitude_y,
            angular_rate,
            phase: 0.0,
            yaw: YawProfile::constant(yaw),
        };
        f.validate()?;
        Ok(f)
    }

    /// Checks every field: finite, positive amplitudes.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        finite_all("center", self.center.as_slice())?;
        positive("amplitude_x", self.amplitude_x)?;
        positive("amplitude_y", self.amplitude_y)?;
        finite("angular_rate", self.angular_rate)?;
        finite("phase", self.phase)?;
        self.yaw.validate()
    }
}

impl FlatReference for FigureEight {
    fn flat(&self, t: Real) -> FlatOutput {
        let x = sin_derivatives(self.amplitude_x, self.angular_rate, self.phase, t);
        // sin(2s) = sin(2ω t + 2φ₀).
        let y = sin_derivatives(
            self.amplitude_y,
            2.0 * self.angular_rate,
            2.0 * self.phase,
            t,
        );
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
