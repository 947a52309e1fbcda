//! The plant's hot path never touches the heap: a counting global allocator sees zero
//! allocations across many RK4 steps (motor lag on and off, limits binding, disturbances
//! clipped, the RotorPy-form aerodynamics and the spin-up torque on), derivative and Jacobian evaluations.
//!
//! This binary holds a single test so no other test allocates concurrently.

use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::dynamics::{state, Disturbance, Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn plant_steps_do_not_allocate() {
    let plants = [
        Plant::new(
            Vehicle::bebop2(),
            PlantConfig {
                motor_lag: false,
                ..PlantConfig::default()
            },
        )
        .unwrap(),
        Plant::new(
            Vehicle::crazyflie(),
            PlantConfig {
                motor_lag: true,
                disturbance_bound: Some(0.5),
                ..PlantConfig::default()
            },
        )
        .unwrap(),
        Plant::new(
            Vehicle::hummingbird(),
            PlantConfig {
                gyroscopic: true,
                spin_up_torque: true,
                ..PlantConfig::rotorpy()
            },
        )
        .unwrap(),
    ];
    let mut states = [
        plants[0].hover_state(&Vector3::zeros(), 0.1),
        plants[1].hover_state(&Vector3::zeros(), -0.2),
        plants[2].hover_state(&Vector3::zeros(), 0.3),
    ];
    let mut rk4 = Rk4::new(&states[0]);
    let mut clamped = 0usize;
    let mut refused = 0usize;
    let region = Region::new(GLOBAL);
    for k in 0..10_000 {
        let t = k as f64 * 1e-3;
        for (plant, s) in plants.iter().zip(states.iter_mut()) {
            let mg = plant.vehicle().hover_thrust();
            // A wobbling command that sometimes saturates rotors, and a disturbance that is
            // sometimes clipped.
            let u = Vector4::new(
                mg * (1.0 + 1.05 * (7.0 * t).sin()),
                1e-3 * mg * (3.0 * t).sin(),
                -1e-3 * mg * (2.0 * t).cos(),
                1e-4 * mg * (5.0 * t).sin(),
            );
            let d = Disturbance {
                accel: Vector3::new((11.0 * t).sin(), 0.0, 0.2),
                torque: Vector3::new(0.0, 1e-5, 0.0),
            };
            // Open loop, the vehicle eventually tumbles: the refusal path must not allocate
            // either; restart from hover then.
            match plant.step_rk4(&mut rk4, t, s, &u, &d, 1e-3) {
                Ok(info) => clamped += usize::from(info.actuation.clamp.any()),
                Err(_) => {
                    refused += 1;
                    *s = plant.hover_state(&Vector3::zeros(), 0.0);
                }
            }
            black_box(plant.derivative(s, &u, &d));
            black_box(plant.rigid_jacobians(&state::rigid(s), &u));
            if k % 1000 == 0 {
                let mut bad = *s;
                bad[state::THETA] = 1.5;
                refused +=
                    usize::from(plant.step_rk4(&mut rk4, t, &mut bad, &u, &d, 1e-3).is_err());
            }
        }
    }
    let stats = region.change();
    assert_eq!(stats.allocations, 0, "{stats:?}");
    assert_eq!(stats.reallocations, 0, "{stats:?}");
    // The loop really exercised the clamping path (Crazyflie's thrust-to-weight is 1.95).
    assert!(clamped > 0);
    assert!(refused > 0);
    assert!(states.iter().all(|s| s.iter().all(|x| x.is_finite())));
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    plant_steps_do_not_allocate();
    println!("plant_alloc: plant_steps_do_not_allocate ok");
}
