//! The Euler-kinematics singularity at |θ| = 90° is refused with a typed error before it is
//! reached, never a panic or a NaN.

use saddle_core::integrate::Rk4;
use saddle_core::math::Vector3;
use saddle_quad::dynamics::state;
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig, PlantError};
use saddle_quad::vehicle::Vehicle;

fn plant(cfg: PlantConfig) -> Plant {
    Plant::new(Vehicle::bebop2(), cfg).unwrap()
}

#[test]
fn a_state_past_the_pitch_limit_is_refused_and_left_unchanged() {
    let p = plant(PlantConfig::default());
    let mut rk4 = Rk4::new(&p.hover_state(&Vector3::zeros(), 0.0));
    for deg in [86.0f64, -86.0, 89.99, 90.0, 120.0] {
        let mut s = p.hover_state(&Vector3::zeros(), 0.0);
        s[state::THETA] = deg.to_radians();
        let before = s;
        let r = p.step_rk4(
            &mut rk4,
            0.0,
            &mut s,
            &p.hover_input(),
            &Disturbance::none(),
            1e-3,
        );
        match r {
            Err(PlantError::NearSingularity { theta, limit }) => {
                assert_eq!(theta, deg.to_radians());
                assert_eq!(limit, 85f64.to_radians());
            }
            other => panic!("{deg} deg: {other:?}"),
        }
        assert_eq!(s, before);
    }
    let mut s = p.hover_state(&Vector3::zeros(), 0.0);
    s[state::THETA] = 84f64.to_radians();
    assert!(p
        .step_rk4(
            &mut rk4,
            0.0,
            &mut s,
            &p.hover_input(),
            &Disturbance::none(),
            1e-3
        )
        .is_ok());
}

/// Pitching up at a constant rate q = 2 rad/s (no torque, no gyroscopic term) drives θ
/// linearly towards 90°; the step refuses the first step that would end past the limit, so the
/// last accepted state is finite and within it.
#[test]
fn the_error_fires_before_ninety_degrees_along_a_trajectory() {
    for limit_deg in [85.0f64, 60.0, 89.0] {
        let p = plant(PlantConfig {
            pitch_limit: limit_deg.to_radians(),
            ..PlantConfig::ideal()
        });
        let mut s = p.hover_state(&Vector3::zeros(), 0.3);
        s[state::OMEGA + 1] = 2.0;
        let mut rk4 = Rk4::new(&s);
        let h = 1e-3;
        let mut refused = None;
        for k in 0..2000 {
            let before = s;
            match p.step_rk4(
                &mut rk4,
                k as f64 * h,
                &mut s,
                &p.hover_input(),
                &Disturbance::none(),
                h,
            ) {
                Ok(_) => assert!(s.iter().all(|x| x.is_finite())),
                Err(e) => {
                    assert_eq!(s, before);
                    refused = Some((k, e));
                    break;
                }
            }
        }
        let (k, e) = refused.expect("the limit must be hit within 2 s");
        let PlantError::NearSingularity { theta, limit } = e else {
            panic!("{e:?}")
        };
        assert!(theta > limit && theta < core::f64::consts::FRAC_PI_2);
        assert!(s[state::THETA] <= limit);
        // θ = q t exactly along this motion (θ' = cφ q with φ = 0, q constant): the refused
        // step is the one that crosses the limit.
        let crossing = (limit / (2.0 * h)).ceil() as usize;
        assert_eq!(k + 1, crossing, "limit {limit_deg}");
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let p = plant(PlantConfig::default());
    let s0 = p.hover_state(&Vector3::zeros(), 0.0);
    let mut rk4 = Rk4::new(&s0);
    let u = p.hover_input();
    let none = Disturbance::none();
    let mut s = s0;
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            p.step_rk4(&mut rk4, 0.0, &mut s, &u, &none, h),
            Err(PlantError::InvalidStep { .. })
        ));
    }
    s[state::VEL] = f64::NAN;
    assert_eq!(
        p.step_rk4(&mut rk4, 0.0, &mut s, &u, &none, 1e-3),
        Err(PlantError::NonFinite { what: "state" })
    );
    let mut s = s0;
    let mut bad_u = u;
    bad_u[2] = f64::INFINITY;
    assert_eq!(
        p.step_rk4(&mut rk4, 0.0, &mut s, &bad_u, &none, 1e-3),
        Err(PlantError::NonFinite { what: "command" })
    );
    let mut d = none;
    d.torque[1] = f64::NAN;
    assert_eq!(
        p.step_rk4(&mut rk4, 0.0, &mut s, &u, &d, 1e-3),
        Err(PlantError::NonFinite {
            what: "disturbance"
        })
    );
    assert_eq!(s, s0);
}

#[test]
fn invalid_configs_name_the_field() {
    for lim in [0.0, -0.1, core::f64::consts::FRAC_PI_2, f64::NAN] {
        let cfg = PlantConfig {
            pitch_limit: lim,
            ..PlantConfig::default()
        };
        assert!(matches!(
            Plant::new(Vehicle::bebop2(), cfg),
            Err(PlantError::Config(ref e)) if e.field == "pitch_limit"
        ));
    }
    let cfg = PlantConfig {
        disturbance_bound: Some(-1.0),
        ..PlantConfig::default()
    };
    let e = Plant::new(Vehicle::bebop2(), cfg).unwrap_err();
    assert!(e.to_string().contains("disturbance_bound"), "{e}");
}
