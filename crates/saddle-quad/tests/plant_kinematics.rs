//! ZYX kinematics: eq. (5) against an independent construction, and the Euler-rate map against
//! `Ṙ = R sk(Ω)` (eq. 3).

use nalgebra::Rotation3;
use proptest::prelude::*;
use saddle_core::math::{Matrix3, Vector3};
use saddle_quad::kinematics::{euler_rates, rotation, skew, EulerTrig};

fn euler() -> impl Strategy<Value = Vector3<f64>> {
    (-3.1f64..3.1, -1.4f64..1.4, -3.1f64..3.1).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

proptest! {
    /// eq. (5) equals `R_z(ψ) R_y(θ) R_x(φ)` as nalgebra builds it, is orthonormal with
    /// determinant 1; tolerance 1e-15 is a few ulps of entries of size <= 1.
    #[test]
    fn rotation_is_zyx_and_orthonormal(e in euler()) {
        let r = rotation(&e);
        let nal = Rotation3::from_euler_angles(e[2], e[1], e[0]);
        prop_assert!((r - nal.matrix()).amax() < 1e-15);
        prop_assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-15);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-15);
        let t = EulerTrig::new(&e);
        prop_assert_eq!(t.body_z(), r.column(2).into_owned());
    }

    /// Moving the angles at the rates of `euler_rates` moves `R` as `Ṙ = R sk(Ω)` (eq. 3).
    /// Central difference with h = 1e-6 on entries of size <= 1: truncation ~h² |R'''| ~ 1e-11
    /// times the rates cubed (<= 27), rounding ~eps/h ~ 2e-10; tolerance 1e-8.
    #[test]
    fn euler_rates_reproduce_the_rotation_kinematics(
        e in euler(),
        om in prop::array::uniform3(-3.0f64..3.0),
    ) {
        let om = Vector3::from(om);
        let rates = euler_rates(&e, &om);
        let h = 1e-6;
        let rdot = (rotation(&(e + rates * h)) - rotation(&(e - rates * h))) / (2.0 * h);
        let expect = rotation(&e) * skew(&om);
        prop_assert!((rdot - expect).amax() < 1e-8 * (1.0 + rates.amax()), "{} vs {}", rdot, expect);
        // The matrix form agrees with the vector form to rounding.
        let t = EulerTrig::new(&e);
        prop_assert!((t.rate_map() * om - rates).amax() < 1e-12 * (1.0 + rates.amax()));
    }
}

#[test]
fn skew_is_the_cross_product() {
    let a = Vector3::new(1.0, -2.0, 0.5);
    let b = Vector3::new(0.3, 0.7, -1.1);
    assert_eq!(skew(&a) * b, a.cross(&b));
}
