//! Motor lag: first-order rotor-speed response, speed limits, and the instant path without lag.

use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::dynamics::state::{self, PlantState};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;

fn lag_plant(veh: Vehicle) -> Plant {
    Plant::new(
        veh,
        PlantConfig {
            motor_lag: true,
            ..PlantConfig::default()
        },
    )
    .unwrap()
}

fn with_rotor_speeds(s: &PlantState, w: Vector4<f64>) -> PlantState {
    state::plant_state(&state::rigid(s), &w)
}

/// From rest, a step command gives `ω(t) = ω_cmd (1 - exp(-t/τ))` on every rotor.
///
/// Tolerance: RK4 on `y' = -y/τ` multiplies by `R(z) = Σ_{k<=4} z^k/k!` per step instead of
/// `e^z`, `z = -h/τ`; the relative error per step is about `|z|^5/120` and after `k` steps the
/// error of `e^{kz}` is about `k |z|^5/120 e^{kz}`, largest at `k = 1/|z|`: `|z|^4/(120 e)`.
/// For the Bebop (`τ` = 12.5 ms, h = 1 ms, z = -0.08) that is 1.3e-7 of `ω_cmd`; for the
/// Hummingbird (`τ` = 5 ms, z = -0.2) 4.9e-6. We allow twice the bound of each vehicle.
#[test]
fn step_response_is_first_order() {
    for veh in [
        Vehicle::bebop2(),
        Vehicle::hummingbird(),
        Vehicle::crazyflie(),
    ] {
        let plant = lag_plant(veh);
        let tau = veh.motor_time_constant;
        let h = 1e-3;
        let z = h / tau;
        let tol = 2.0 * z.powi(4) / (120.0 * core::f64::consts::E);
        let mut s = with_rotor_speeds(
            &plant.hover_state(&Vector3::new(0.0, 0.0, -24.0), 0.0),
            Vector4::zeros(),
        );
        let mut rk4 = Rk4::new(&s);
        let u = plant.hover_input();
        let w_cmd = plant.actuation(&u).speed_cmd;
        let mut t = 0.0;
        let mut worst: f64 = 0.0;
        while t < 6.0 * tau {
            plant
                .step_rk4(&mut rk4, t, &mut s, &u, &Disturbance::none(), h)
                .unwrap();
            t += h;
            let exact = w_cmd * (1.0 - (-t / tau).exp());
            let err = (state::rotor_speeds(&s) - exact).amax() / w_cmd.amax();
            worst = worst.max(err);
        }
        assert!(worst <= tol, "{worst} > {tol} for tau {tau}");
        // Thrust follows k_f ω²: at 6 τ the rotors give (1 - e^-6)² of the hover thrust.
        let info = plant
            .step_rk4(&mut rk4, t, &mut s, &u, &Disturbance::none(), 1e-9)
            .unwrap();
        let frac = (1.0 - (-6.0f64).exp()).powi(2);
        let expect = frac * veh.hover_thrust();
        assert!((info.wrench[0] - expect).abs() <= 1e-3 * expect);
    }
}

/// A command beyond `T_max` saturates the set point at `ω_max`, and the rotor speed converges to
/// it from below without overshoot (RK4's `R(z)` lies in (0, 1) for `0 < h/τ < 1`).
#[test]
fn rotor_speeds_respect_the_limits() {
    let veh = Vehicle::crazyflie();
    let plant = lag_plant(veh);
    let mut s = plant.hover_state(&Vector3::zeros(), 0.0);
    let mut rk4 = Rk4::new(&s);
    let u = Vector4::new(10.0, 0.0, 0.0, 0.0);
    let info = plant
        .step_rk4(&mut rk4, 0.0, &mut s, &u, &Disturbance::none(), 1e-3)
        .unwrap();
    assert_eq!(info.actuation.clamp.at_max, [true; 4]);
    assert_eq!(
        info.actuation.speed_cmd,
        Vector4::repeat(veh.max_rotor_speed)
    );
    for k in 1..2000 {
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
        let w = state::rotor_speeds(&s);
        assert!(
            w.iter().all(|&x| (0.0..=veh.max_rotor_speed).contains(&x)),
            "{w}"
        );
    }
    // 2 s = 28 τ: converged to ω_max within e^-28 of the initial gap.
    let w = state::rotor_speeds(&s);
    assert!((w - Vector4::repeat(veh.max_rotor_speed)).amax() < 1e-6);
}

/// Without lag, the actual wrench is the (clamped) command at once and the rotor-speed entries
/// of the state do not move.
#[test]
fn without_lag_thrust_follows_the_command_instantly() {
    let veh = Vehicle::bebop2();
    let lag_free = PlantConfig {
        motor_lag: false,
        ..PlantConfig::default()
    };
    let plant = Plant::new(veh, lag_free).unwrap();
    let s0 = plant.hover_state(&Vector3::zeros(), 0.0);
    let mut s = s0;
    let mut rk4 = Rk4::new(&s);
    let u = Vector4::new(1.3 * veh.hover_thrust(), 0.01, -0.02, 0.003);
    let info = plant
        .step_rk4(&mut rk4, 0.0, &mut s, &u, &Disturbance::none(), 1e-3)
        .unwrap();
    assert!(!info.actuation.clamp.any());
    // Round trip of the mixer: a few ulps of the thrust (see plant_mixer.rs).
    assert!((info.wrench - u).amax() < 1e-13);
    assert_eq!(state::rotor_speeds(&s), state::rotor_speeds(&s0));
}
