//! A fixed point: the trim condition around which the hover linearisation is taken.

use super::{FlatOutput, FlatReference, ReferenceError};
use saddle_core::check::{finite, finite_all};
use saddle_core::math::{Real, Vector3};

/// Hold `position` with heading `yaw`; every derivative is zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Hover {
    /// Position (m, NED).
    pub position: Vector3<Real>,
    /// Heading (rad).
    pub yaw: Real,
}

impl Hover {
    /// A validated hover point.
    pub fn new(position: Vector3<Real>, yaw: Real) -> Result<Self, ReferenceError> {
        let h = Self { position, yaw };
        h.validate()?;
        Ok(h)
    }

    /// Checks that every field is finite.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        finite_all("position", self.position.as_slice())?;
        finite("yaw", self.yaw)?;
        Ok(())
    }
}

impl FlatReference for Hover {
    fn flat(&self, _t: Real) -> FlatOutput {
        FlatOutput::at_rest(self.position, self.yaw)
    }
}
