//! Hover equilibrium, free fall and the NED sign conventions of eqs (5)-(8).

use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::dynamics::state::{self, PlantState};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;

/// The default terms with the motor lag off (thrust follows the command at once).
fn lag_free() -> PlantConfig {
    PlantConfig {
        motor_lag: false,
        ..PlantConfig::default()
    }
}

fn all_configs() -> [PlantConfig; 3] {
    [PlantConfig::default(), PlantConfig::ideal(), lag_free()]
}

/// Hover is an exact equilibrium: for m = 0.5 kg (Bebop 2, Hummingbird) `(m g)/m == g` in
/// floating point (division by a power of two is exact), the mixer pairs its sums so four equal
/// thrusts give exactly `4 T_i` and zero torques, and every other term is a product with a zero.
#[test]
fn hover_derivative_is_exactly_zero_without_lag() {
    for veh in [Vehicle::bebop2(), Vehicle::hummingbird()] {
        for cfg in [lag_free(), PlantConfig::ideal()] {
            let plant = Plant::new(veh, cfg).unwrap();
            for yaw in [0.0, 0.3, -2.0, core::f64::consts::FRAC_PI_8] {
                let s = plant.hover_state(&Vector3::new(1.0, -2.0, -24.0), yaw);
                let ds = plant.derivative(&s, &plant.hover_input(), &Disturbance::none());
                assert!(ds.iter().all(|&x| x == 0.0), "{cfg:?} yaw {yaw}: {ds}");
            }
        }
    }
}

/// Any mass, and with the motor lag on (thrust `k_f (sqrt(T/k_f))²` is `T` only to rounding):
/// the derivative vanishes to a few ulps of `g`, `8 eps g ≈ 1.7e-14` m/s² (each of the sqrt,
/// square, division and subtraction rounds once; 8 leaves a factor 2 of margin).
#[test]
fn hover_derivative_is_zero_to_rounding_for_every_preset_and_config() {
    for veh in [
        Vehicle::bebop2(),
        Vehicle::crazyflie(),
        Vehicle::hummingbird(),
    ] {
        for cfg in all_configs() {
            let plant = Plant::new(veh, cfg).unwrap();
            let s = plant.hover_state(&Vector3::zeros(), 0.7);
            let ds = plant.derivative(&s, &plant.hover_input(), &Disturbance::none());
            let tol = 8.0 * f64::EPSILON * veh.gravity;
            assert!(ds.amax() <= tol, "{veh:?} {cfg:?}: {ds}");
        }
    }
}

/// Hovering for 2 s with RK4 stays put: the derivative is exactly zero, so the state is too.
#[test]
fn hover_is_a_fixed_point_of_rk4() {
    let plant = Plant::new(Vehicle::bebop2(), PlantConfig::default()).unwrap();
    let s0 = plant.hover_state(&Vector3::new(0.0, 0.0, -24.0), 0.4);
    let mut s = s0;
    let mut rk4 = Rk4::new(&s);
    let u = plant.hover_input();
    for k in 0..2000 {
        plant
            .step_rk4(
                &mut rk4,
                k as f64 * 1e-3,
                &mut s,
                &u,
                &Disturbance::none(),
                1e-3,
            )
            .unwrap();
    }
    assert_eq!(s, s0);
}

/// Free fall (T = 0, no drag): z(t) = z0 + ½ g t², x, y constant. RK4 integrates polynomials of
/// degree <= 4 exactly, so the only error is rounding: about one ulp of |z| ≈ 50 m per step
/// over 200 steps, 200 · 50 · 2.2e-16 ≈ 2.2e-12 m; we allow 1e-11 m.
#[test]
fn free_fall_matches_the_analytic_solution() {
    for veh in [Vehicle::bebop2(), Vehicle::crazyflie()] {
        let plant = Plant::new(veh, PlantConfig::ideal()).unwrap();
        let z0 = -24.0;
        let mut s = plant.hover_state(&Vector3::new(3.0, -1.0, z0), 0.2);
        let mut rk4 = Rk4::new(&s);
        let h = 0.01;
        let u = Vector4::zeros();
        for k in 0..200 {
            plant
                .step_rk4(&mut rk4, k as f64 * h, &mut s, &u, &Disturbance::none(), h)
                .unwrap();
        }
        let t = 200.0 * h;
        let z = z0 + 0.5 * veh.gravity * t * t;
        assert!((s[2] - z).abs() < 1e-11, "z {} vs {}", s[2], z);
        assert!((s[state::VEL + 2] - veh.gravity * t).abs() < 1e-11);
        assert_eq!((s[0], s[1]), (3.0, -1.0));
        assert_eq!(state::euler(&s), Vector3::new(0.2, 0.0, 0.0));
    }
}

fn accel(plant: &Plant, s: &PlantState, u: &Vector4<f64>) -> PlantState {
    plant.derivative(s, u, &Disturbance::none())
}

/// NED: z is down, so more thrust than weight accelerates the vehicle up (negative z'').
/// Positive body torques give positive body angular accelerations; a positive roll tilts the
/// thrust towards +y (east), a positive pitch (nose up) towards -x.
#[test]
fn ned_sign_conventions_are_pinned() {
    let plant = Plant::new(Vehicle::bebop2(), PlantConfig::ideal()).unwrap();
    let mg = plant.vehicle().hover_thrust();
    let s = plant.hover_state(&Vector3::zeros(), 0.0);
    let up = accel(&plant, &s, &Vector4::new(1.2 * mg, 0.0, 0.0, 0.0));
    assert!(up[state::VEL + 2] < 0.0);
    let fall = accel(&plant, &s, &Vector4::new(0.8 * mg, 0.0, 0.0, 0.0));
    assert!(fall[state::VEL + 2] > 0.0);
    for axis in 0..3 {
        let mut u = plant.hover_input();
        u[1 + axis] = 0.01;
        let ds = accel(&plant, &s, &u);
        assert!(ds[state::OMEGA + axis] > 0.0, "axis {axis}");
        for other in (0..3).filter(|&o| o != axis) {
            assert_eq!(ds[state::OMEGA + other], 0.0);
        }
    }
    let mut rolled = s;
    rolled[state::PHI] = 0.1;
    let ds = accel(&plant, &rolled, &plant.hover_input());
    assert!(ds[state::VEL + 1] > 0.0 && ds[state::VEL].abs() < 1e-15);
    let mut pitched = s;
    pitched[state::THETA] = 0.1;
    let ds = accel(&plant, &pitched, &plant.hover_input());
    assert!(ds[state::VEL] < 0.0 && ds[state::VEL + 1].abs() < 1e-15);
    // Positive body rates raise the Euler angles they belong to (at level attitude).
    let mut spinning = s;
    spinning[state::OMEGA] = 0.3; // p
    spinning[state::OMEGA + 1] = 0.2; // q
    spinning[state::OMEGA + 2] = 0.1; // r
    let ds = accel(&plant, &spinning, &plant.hover_input());
    assert_eq!(ds[state::PHI], 0.3);
    assert_eq!(ds[state::THETA], 0.2);
    assert_eq!(ds[state::PSI], 0.1);
}
