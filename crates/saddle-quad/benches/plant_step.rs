//! One RK4 step (h = 1 ms) of the 16-state plant, command path included, with the motor lag
//! off and on. Target: under 300 ns. Run with `cargo bench -p saddle-quad --bench plant_step`.
//!
//! Two groups: `plant_rk4_step_1ms` in wall-clock time (criterion's default) and
//! `plant_rk4_step_1ms_cpu` in this thread's CPU time, which stays meaningful on a machine
//! shared with other jobs (wall time there includes the time the thread waits for a core).

use std::hint::black_box;
use std::time::Duration;

use cpu_time::ThreadTime;
use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use saddle_core::integrate::Rk4;
use saddle_core::math::{Vector3, Vector4};
use saddle_quad::dynamics::{Disturbance, Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;

fn plant_steps<M: Measurement>(group: &mut BenchmarkGroup<'_, M>) {
    for (name, motor_lag) in [("lag_off", false), ("lag_on", true)] {
        let plant = Plant::new(
            Vehicle::bebop2(),
            PlantConfig {
                motor_lag,
                ..PlantConfig::default()
            },
        )
        .unwrap();
        // A generic flying state: tilted, moving, rotating, so no term is trivially zero.
        let mut s0 = plant.hover_state(&Vector3::new(0.0, 0.0, -24.0), 0.3);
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
            b.iter(|| {
                let mut s = s0;
                let info = plant
                    .step_rk4(&mut rk4, 0.0, black_box(&mut s), black_box(&u), &d, 1e-3)
                    .unwrap();
                black_box((s, info));
            })
        });
    }
}

fn wall(c: &mut Criterion) {
    let mut group = c.benchmark_group("plant_rk4_step_1ms");
    plant_steps(&mut group);
    group.finish();
}

fn cpu(c: &mut Criterion<ThreadCpu>) {
    let mut group = c.benchmark_group("plant_rk4_step_1ms_cpu");
    plant_steps(&mut group);
    group.finish();
}

/// CPU time of the benchmarking thread (`CLOCK_THREAD_CPUTIME_ID`).
struct ThreadCpu;

impl Measurement for ThreadCpu {
    type Intermediate = ThreadTime;
    type Value = Duration;
    fn start(&self) -> ThreadTime {
        ThreadTime::now()
    }
    fn end(&self, i: ThreadTime) -> Duration {
        i.elapsed()
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Nanos
    }
}

/// Formats nanosecond values as ns / µs / ms like criterion's wall-time formatter.
struct Nanos;

impl ValueFormatter for Nanos {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (div, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e3, "µs")
        } else {
            (1e6, "ms")
        };
        values.iter_mut().for_each(|v| *v /= div);
        unit
    }
    fn scale_throughputs(&self, _typical: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        let n = match t {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => *n,
            _ => 1,
        } as f64;
        values.iter_mut().for_each(|v| *v = n * 1e9 / *v);
        "elem/s (cpu)"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

criterion_group!(wall_benches, wall);
criterion_group! {
    name = cpu_benches;
    config = Criterion::default().with_measurement(ThreadCpu);
    targets = cpu
}
criterion_main!(wall_benches, cpu_benches);
