//! One RK4 step (h = 1 ms) of the 16-state plant, command path included, with the motor lag
//! off and on. Target: under 300 ns. Run with `cargo bench -p saddle-quad --bench plant_step`.

use criterion::{criterion_group, criterion_main, Criterion};
use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("plant_rk4_step_1ms");
    for (name, motor_lag) in [("lag_off", false), ("lag_on", true)] {
        let plant = Plant::new(
            Vehicle::bebop2(),
            PlantConfig {
                motor_lag,
                ..PlantConfig::default()
            },
        )
        .unwrap();
        let s0 = plant.hover_state(&Vector3::new(0.0, 0.0, -24.0), 0.3);
        // A generic flying state: tilted, moving, rotating, so no term is trivially zero.
        let mut s0 = s0;
        s0[4] = 0.1;
        s0[5] = -0.05;
        s0[6] = 1.0;
        s0[9] = 0.2;
        s0[10] = -0.1;
        let mg = plant.vehicle().hover_thrust();
        let u = Vector4::new(1.05 * mg, 1e-3, -2e-3, 5e-4);
        let d = Disturbance {
            accel: Vector3::new(0.1, 0.0, 0.0),
            torque: Vector3::zeros(),
        };
        let mut rk4 = Rk4::new(&s0);
        group.bench_function(name, |b| {
            let mut s = s0;
            b.iter(|| {
                s = s0;
                let info = plant
                    .step_rk4(&mut rk4, 0.0, black_box(&mut s), black_box(&u), &d, 1e-3)
                    .unwrap();
                black_box(info);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
