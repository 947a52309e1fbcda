//! A basis with only the required methods, shared by the basis tests.

use saddle_core::basis::Basis;
use saddle_core::math::Real;

/// Forwards only the required methods, so the trait's default (Jacobian-forming) products
/// are used: the reference for a basis's overridden products.
pub struct Generic<'a>(pub &'a dyn Basis);

impl Basis for Generic<'_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        self.0.eval(x, phi)
    }
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        self.0.jacobian(x, jac)
    }
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        self.0.write_name(i, out)
    }
}
