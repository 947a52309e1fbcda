//! The baseline controllers never touch the heap per call: a counting global allocator sees
//! zero allocations across many `control` calls (the tilt guard's bisection, the PID's
//! integrators and filters included). This binary holds a single test so no other test
//! allocates concurrently.

use nalgebra::{SMatrix, Vector3};
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::linear::{LinearConfig, LinearFeedback};
use saddle_quad::controllers::pid::{PidController, PidGains};
use saddle_quad::controllers::se3::{Se3Controller, Se3Gains};
use saddle_quad::dynamics::state;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;
use saddle_quad::vehicle::Vehicle;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn control_does_not_allocate() {
    let v = Vehicle::bebop2();
    // Any gain with an invertible torque-by-angle block will do for the allocation check.
    let mut k = SMatrix::<f64, 4, 12>::zeros();
    k[(0, 2)] = -1.0;
    k[(1, 5)] = 1.0;
    k[(2, 4)] = 1.0;
    k[(3, 3)] = 1.0;
    k[(2, 0)] = -0.5;
    k[(1, 1)] = 0.5;
    let mut lin = LinearFeedback::new("lin", k, &LinearConfig::for_vehicle(&v)).unwrap();
    let mut se3 = Se3Controller::new(&v, Se3Gains::for_vehicle(&v)).unwrap();
    let mut pid = PidController::new(&v, PidGains::for_vehicle(&v)).unwrap();
    let ff = FeedForward::new(
        Circle::paper(),
        FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT).unwrap(),
    );
    let region = Region::new(GLOBAL);
    for i in 0..2_000 {
        let t = i as f64 * 0.01;
        let desired = ff.desired(t).unwrap();
        // Far from the reference (large errors: every limit and guard active) and near it.
        let offset = if i % 2 == 0 { 30.0 } else { 0.01 };
        let measured = state::rigid_state(
            &Vector3::new(offset, -offset, 0.0),
            &Vector3::new(0.1, 0.2, -0.3),
            &Vector3::new(1.0, 0.0, -2.0),
            &Vector3::new(0.5, -0.5, 0.1),
        );
        let input = ControlInput {
            t,
            dt: 2e-3,
            measured: &measured,
            desired: &desired,
        };
        let cs: [&mut dyn Controller; 3] = [&mut lin, &mut se3, &mut pid];
        for c in cs {
            black_box(c.control(black_box(&input)));
        }
    }
    let stats = region.change();
    assert_eq!(stats.allocations, 0, "{stats:?}");
    assert_eq!(stats.reallocations, 0, "{stats:?}");
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    control_does_not_allocate();
    println!("controllers_alloc: control_does_not_allocate ok");
}
