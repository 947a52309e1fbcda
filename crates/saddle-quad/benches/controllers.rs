//! One `control` call of each baseline (saturated linear feedback, SE(3), cascaded PID), near
//! the reference and far from it (every bound and the tilt guard's bisection active).
//! Run with `cargo bench -p saddle-quad --bench controllers`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{SMatrix, Vector3};
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::linear::{LinearConfig, LinearFeedback};
use saddle_quad::controllers::pid::{PidController, PidGains};
use saddle_quad::controllers::se3::{Se3Controller, Se3Gains};
use saddle_quad::dynamics::state;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;
use saddle_quad::vehicle::Vehicle;

fn bench(c: &mut Criterion) {
    let v = Vehicle::bebop2();
    // A dense gain with an invertible torque-by-angle block (the LQR's structure).
    let k = SMatrix::<f64, 4, 12>::from_fn(|i, j| {
        let base = ((i * 12 + j) as f64 * 0.37).sin();
        if i > 0 && j == 2 + i {
            base + 5.0
        } else {
            base
        }
    });
    let mut lin = LinearFeedback::new("lin", k, &LinearConfig::for_vehicle(&v)).unwrap();
    let mut se3 = Se3Controller::new(&v, Se3Gains::for_vehicle(&v)).unwrap();
    let mut pid = PidController::new(&v, PidGains::for_vehicle(&v)).unwrap();
    let ff = FeedForward::new(
        Circle::paper(),
        FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT).unwrap(),
    );
    let desired = ff.desired(3.0).unwrap();
    let mut group = c.benchmark_group("controller_step");
    for (case, offset) in [("near", 0.01), ("far", 30.0)] {
        let measured = state::rigid_state(
            &(state::position(&desired.x) + Vector3::new(offset, -offset, 0.5 * offset)),
            &Vector3::new(0.1, 0.05, -0.03),
            &Vector3::new(0.3, 0.0, -0.2),
            &Vector3::new(0.05, -0.05, 0.01),
        );
        let input = ControlInput {
            t: 3.0,
            dt: 2e-3,
            measured: &measured,
            desired: &desired,
        };
        let cs: [&mut dyn Controller; 3] = [&mut lin, &mut se3, &mut pid];
        for ctrl in cs {
            let name = format!("{}_{case}", ctrl.name());
            group.bench_function(name, |b| b.iter(|| ctrl.control(black_box(&input))));
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
