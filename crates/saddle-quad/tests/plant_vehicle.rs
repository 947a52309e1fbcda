//! Vehicle presets and validation.

use saddle_core::check::{FieldError, Problem};
use saddle_quad::vehicle::{Vehicle, VehicleError};

#[test]
fn presets_validate_and_have_the_published_figures() {
    for name in Vehicle::PRESETS {
        let v = Vehicle::preset(name).unwrap();
        v.validate().unwrap();
    }
    assert!(Vehicle::preset("x500").is_none());
    assert_eq!(Vehicle::default(), Vehicle::bebop2());
    // Thrust-to-weight at ω_max, DESIGN.md section 6: about 15, 10 and 1.95 (2 % covers the
    // rounding of "about").
    for (v, twr) in [
        (Vehicle::bebop2(), 15.17),
        (Vehicle::hummingbird(), 10.22),
        (Vehicle::crazyflie(), 1.954),
    ] {
        assert!(
            (v.thrust_to_weight() / twr - 1.0).abs() < 0.02,
            "{}",
            v.thrust_to_weight()
        );
    }
    // Bebop rotor drag summed at hover speed: 4 · 8.06428e-5 · sqrt(0.5 · 9.81 / (4 · 8.54858e-6)).
    let b = Vehicle::bebop2();
    let wh = (0.5f64 * 9.81 / (4.0 * 8.54858e-6)).sqrt();
    assert!((wh - 378.741).abs() < 1e-3);
    assert!((b.drag.linear[0] - 4.0 * 8.06428e-5 * wh).abs() < 1e-15);
    assert!((b.moment_arm() - 0.12905 * 0.5f64.sqrt()).abs() < 1e-15);
}

#[test]
fn validation_names_the_field() {
    let base = Vehicle::bebop2();
    let mut v = base;
    v.mass = 0.0;
    assert_eq!(
        v.validate(),
        Err(VehicleError::Field(FieldError::new(
            "mass",
            Problem::NotPositive(0.0)
        )))
    );
    v.mass = 1e-320;
    assert!(matches!(
        v.validate(),
        Err(VehicleError::Field(FieldError { ref field, problem: Problem::Subnormal(_) })) if field == "mass"
    ));
    let mut v = base;
    v.inertia[1] = f64::NAN;
    assert!(matches!(
        v.validate(),
        Err(VehicleError::Field(FieldError { ref field, .. })) if field == "inertia[1]"
    ));
    let mut v = base;
    v.drag.angular_quadratic[2] = -1.0;
    assert!(matches!(
        v.validate(),
        Err(VehicleError::Field(FieldError { ref field, problem: Problem::Negative(_) }))
            if field == "drag.angular_quadratic[2]"
    ));
    let mut v = base;
    v.motor_time_constant = f64::INFINITY;
    let e = v.validate().unwrap_err();
    assert!(e.to_string().contains("motor_time_constant"), "{e}");
    let mut v = base;
    v.max_rotor_speed = 100.0;
    assert!(matches!(
        v.validate(),
        Err(VehicleError::CannotHover { .. })
    ));
    let mut v = base;
    v.rotor_inertia = 0.0; // allowed: no gyroscopic torque
    v.drag = saddle_quad::vehicle::Drag::ZERO;
    assert!(v.validate().is_ok());
}
