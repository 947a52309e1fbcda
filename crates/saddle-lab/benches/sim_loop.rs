//! Control periods per second of the one loop with a simple controller (cascaded PD), on the
//! paper's circle with the Bebop 2 (drag, gyroscopic torque, rotor limits), control period
//! 2 ms, plant RK4 at 1 ms (2 substeps), log at 100 Hz in memory. Two cases: nominal, and
//! with every perturbation on (GARE adversary, band-limited noise, Dryden gusts, measurement
//! noise) plus the CSV observer writing to a sink.
//!
//! Run with `cargo bench -p saddle-lab --bench sim_loop`. Throughput is reported per control
//! period (one controller call and two plant steps); DESIGN.md §7 quotes RotorPy at 500-800
//! steps/s.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Vector3, Vector4};
use saddle_lab::perturb::{
    AdversaryKind, DrydenConfig, GroupLevels, MeasurementConfig, PerturbConfig, Signal,
};
use saddle_lab::sim::{CsvWriter, Sim, SimConfig};
use saddle_quad::control::{wrap_angle, ControlInput, ControlOutput, Controller};
use saddle_quad::dynamics::{state, Plant};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;

/// Cascaded PD (position ω 2 rad/s, attitude ω 20 rad/s, damping 1) with feed-forward.
struct Pd {
    mass: f64,
    gravity: f64,
    inertia: [f64; 3],
}

impl Controller for Pd {
    fn name(&self) -> &str {
        "bench_pd"
    }
    fn reset(&mut self) {}
    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let e = input.error();
        let d = input.desired;
        let a_d = Vector3::new(d.xdot[6], d.xdot[7], d.xdot[8]);
        let a = a_d - 4.0 * e.fixed_rows::<3>(0) - 4.0 * e.fixed_rows::<3>(6);
        let f = Vector3::new(0.0, 0.0, self.gravity) - a;
        let yaw = d.x[state::PSI];
        let (s, c) = yaw.sin_cos();
        let w = Vector3::new(c * f.x + s * f.y, -s * f.x + c * f.y, f.z);
        let theta_d = w.x.atan2(w.z);
        let phi_d = (-w.y).atan2((w.x * w.x + w.z * w.z).sqrt());
        let m = input.measured;
        let ang = [
            m[state::PHI] - phi_d,
            m[state::THETA] - theta_d,
            wrap_angle(m[state::PSI] - yaw),
        ];
        let mut u = Vector4::new(self.mass * f.norm(), 0.0, 0.0, 0.0);
        for i in 0..3 {
            let rate = m[state::OMEGA + i] - d.x[state::OMEGA + i];
            u[1 + i] = d.u[1 + i] + self.inertia[i] * (-400.0 * ang[i] - 40.0 * rate);
        }
        ControlOutput {
            u,
            u_o: u - d.u,
            adversary: None,
            value: None,
        }
    }
}

fn sim(perturb: PerturbConfig) -> Sim<Circle> {
    let plant = Plant::bebop2();
    let params = FlatnessParams::from_vehicle(plant.vehicle(), DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&plant.vehicle().drag)
        .unwrap();
    let config = SimConfig {
        duration: 2.0,
        perturb,
        ..SimConfig::default()
    };
    Sim::new(plant, FeedForward::new(Circle::paper(), params), config).unwrap()
}

fn perturbed() -> PerturbConfig {
    let mut p = vec![vec![0.0; 12]; 12];
    for (i, row) in p.iter_mut().enumerate() {
        row[i] = 1e-3;
    }
    PerturbConfig {
        adversary: AdversaryKind::WorstCaseGare { p, gamma: 4.0 },
        signals: vec![Signal::BandLimitedNoise {
            std: vec![0.01; 4],
            cutoff_hz: 2.0,
        }],
        gust: Some(DrydenConfig::default()),
        measurement: MeasurementConfig {
            noise: GroupLevels {
                position: 0.01,
                attitude: 1e-3,
                velocity: 0.01,
                body_rates: 1e-3,
            },
            ..Default::default()
        },
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_loop_2s");
    group.measurement_time(Duration::from_secs(5));
    group.sample_size(20);
    for (name, perturb, csv) in [
        ("nominal", PerturbConfig::default(), false),
        ("perturbed_csv", perturbed(), true),
    ] {
        let s = sim(perturb);
        let periods = s.config().periods() as u64;
        group.throughput(Throughput::Elements(periods));
        let v = *s.plant().vehicle();
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut pd = Pd {
                    mass: v.mass,
                    gravity: v.gravity,
                    inertia: v.inertia,
                };
                if csv {
                    let mut w = CsvWriter::new(std::io::sink(), false);
                    black_box(s.run_observed(&mut pd, &mut w))
                } else {
                    black_box(s.run(&mut pd))
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
