//! Helix: the circle with a constant vertical speed.

use super::{Circle, FlatOutput, FlatReference, ReferenceError};
use saddle_core::check::finite;
use saddle_core::math::Real;

/// `ξ_d(t) = circle(t) + [0, 0, v_z t]`.
///
/// NED: a negative `vertical_speed` climbs. The circle's centre gives the altitude at `t = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Helix {
    /// The horizontal motion (and heading).
    pub circle: Circle,
    /// Vertical speed `v_z` (m/s, NED: negative climbs).
    pub vertical_speed: Real,
}

impl Helix {
    /// A validated helix.
    pub fn new(circle: Circle, vertical_speed: Real) -> Result<Self, ReferenceError> {
        let h = Self {
            circle,
            vertical_speed,
        };
        h.validate()?;
        Ok(h)
    }

    /// Checks the circle and the vertical speed.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        self.circle.validate()?;
        finite("vertical_speed", self.vertical_speed)?;
        Ok(())
    }
}

impl FlatReference for Helix {
    fn flat(&self, t: Real) -> FlatOutput {
        let mut out = self.circle.flat(t);
        out.position.z += self.vertical_speed * t;
        out.velocity.z += self.vertical_speed;
        out
    }
}
