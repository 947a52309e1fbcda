//! Reference evaluation and the flatness map never touch the heap: a counting global
//! allocator sees zero allocations across many `flat` and `desired` calls for every
//! reference (the polynomial included, inside, outside and at its knots), error paths too.
//!
//! This binary holds a single test so no other test allocates concurrently.

use saddle_core::math::Vector3;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{
    Circle, FigureEight, FlatReference, Helix, Hover, PolynomialTrajectory, Smoothness, Waypoint,
};
use saddle_quad::vehicle::Vehicle;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn evaluation_does_not_allocate() {
    // Construction may allocate (the polynomial's LU solve): do it before the region.
    let w = [
        Waypoint::new(0.0, Vector3::new(0.0, 0.0, -1.0), 0.0),
        Waypoint::new(1.0, Vector3::new(1.0, 0.5, -2.0), 0.3),
        Waypoint::new(2.5, Vector3::new(2.0, 2.0, -2.0), 0.5),
    ];
    let snap = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    let jerk = PolynomialTrajectory::new(&w, Smoothness::MinimumJerk).unwrap();
    let refs: [&dyn FlatReference; 6] = [
        &Circle::paper(),
        &Hover::default(),
        &FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap(),
        &Helix::new(Circle::paper(), -0.2).unwrap(),
        &snap,
        &jerk,
    ];
    let params = FlatnessParams::from_vehicle(&Vehicle::bebop2(), DEFAULT_MAX_TILT).unwrap();
    let too_fast = FeedForward::new(
        Circle::new(Vector3::zeros(), 5.0, 3.0, 0.0).unwrap(),
        params,
    );
    let mut ok = 0usize;
    let mut failed = 0usize;
    let region = Region::new(GLOBAL);
    for k in 0..5_000 {
        let t = -1.0 + k as f64 * 1e-3;
        for r in refs {
            let ff = FeedForward::new(r, params);
            black_box(r.flat(t));
            match ff.desired(t) {
                Ok(d) => {
                    black_box(d);
                    ok += 1;
                }
                Err(e) => {
                    black_box(e);
                    failed += 1;
                }
            }
        }
        black_box(snap.derivative(2, 6, t));
        failed += usize::from(too_fast.desired(t).is_err());
    }
    let stats = region.change();
    assert_eq!(stats.allocations, 0, "{stats:?}");
    assert_eq!(stats.reallocations, 0, "{stats:?}");
    assert!(ok > 0 && failed > 0);
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    evaluation_does_not_allocate();
    println!("flatness_alloc: evaluation_does_not_allocate ok");
}
