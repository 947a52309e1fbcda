//! Cost of one reference evaluation and of the flatness map (eq. 11's `u_d`), the work the
//! control loop does once per RK4 stage when the feed-forward is evaluated at stage times.
//!
//! `cargo bench -p saddle-quad --bench reference`

use criterion::{criterion_group, criterion_main, Criterion};
use saddle_core::math::Vector3;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{
    Circle, FigureEight, FlatReference, PolynomialTrajectory, Smoothness, Waypoint,
};
use saddle_quad::vehicle::Vehicle;
use std::hint::black_box;

fn waypoints(n: usize) -> Vec<Waypoint> {
    (0..n)
        .map(|i| {
            let s = i as f64;
            Waypoint::new(
                1.5 * s,
                Vector3::new(3.0 * (0.7 * s).cos(), 3.0 * (0.9 * s).sin(), -2.0 - 0.1 * s),
                0.2 * s,
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let circle = Circle::paper();
    let f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap();
    let w = waypoints(21);
    let snap = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    let params = FlatnessParams::from_vehicle(&Vehicle::bebop2(), DEFAULT_MAX_TILT).unwrap();

    c.bench_function("circle_flat", |b| b.iter(|| circle.flat(black_box(12.3))));
    c.bench_function("min_snap_20_segments_flat", |b| {
        b.iter(|| snap.flat(black_box(17.1)))
    });
    let ff_circle = FeedForward::new(circle, params);
    c.bench_function("circle_desired", |b| {
        b.iter(|| ff_circle.desired(black_box(12.3)))
    });
    let ff_f8 = FeedForward::new(f8, params);
    c.bench_function("figure_eight_desired", |b| {
        b.iter(|| ff_f8.desired(black_box(2.1)))
    });
    let ff_snap = FeedForward::new(&snap, params);
    c.bench_function("min_snap_20_segments_desired", |b| {
        b.iter(|| ff_snap.desired(black_box(17.1)))
    });
    c.bench_function("min_snap_20_segments_construct", |b| {
        b.iter(|| PolynomialTrajectory::new(black_box(&w), Smoothness::MinimumSnap))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
