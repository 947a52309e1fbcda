//! Integrator cost on the problems the plant loop sees: one RK4 step of a 12-state
//! system, Dopri5 over one 5 ms control period (warm-started, as in a control loop), and the
//! 20 s torque-free rigid-body run of the conservation test at tolerance 1e-10.
//! Run: `cargo bench -p saddle-core --bench integrate`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use saddle_core::integrate::{Dopri5, Dopri5Settings, Rk4};
use saddle_core::math::{Real, SMatrix, SVector};

type V12 = SVector<Real, 12>;

/// A stable 12-state linear system with fast and slow modes (like the quadrotor's
/// attitude-rate and position blocks).
fn system() -> SMatrix<Real, 12, 12> {
    SMatrix::<Real, 12, 12>::from_fn(|i, j| {
        if i == j {
            -1.0 - 10.0 * (i % 4) as Real
        } else if j == i + 1 {
            1.0
        } else {
            0.0
        }
    })
}

fn bench_integrators(c: &mut Criterion) {
    let a = system();
    let f = |_t: Real, y: &V12, dy: &mut V12| *dy = a * y;
    let y0 = V12::from_fn(|i, _| 0.1 * (i as Real + 1.0));

    let mut g = c.benchmark_group("integrate");
    let mut rk = Rk4::new(&y0);
    g.bench_function("rk4_step_n12", |b| {
        let mut y = y0;
        b.iter(|| rk.step(f, 0.0, black_box(&mut y), 1e-3))
    });

    let warm = Dopri5Settings {
        warm_start: true,
        ..Dopri5Settings::with_tolerances(1e-8, 1e-10)
    };
    let mut dp = Dopri5::new(&y0, warm).unwrap();
    g.bench_function("dopri5_period_5ms_n12", |b| {
        let mut y = y0;
        let mut t = 0.0;
        b.iter(|| {
            // Re-excite so the state does not decay to zero over millions of iterations.
            if y.amax() < 1e-3 {
                y = y0;
            }
            let rep = dp.integrate(f, t, black_box(&mut y), t + 5e-3);
            t += 5e-3;
            rep
        })
    });

    const J: [Real; 3] = [0.0082, 0.0095, 0.0149];
    let euler = |_t: Real, w: &SVector<Real, 3>, dw: &mut SVector<Real, 3>| {
        dw[0] = (J[1] - J[2]) * w[1] * w[2] / J[0];
        dw[1] = (J[2] - J[0]) * w[2] * w[0] / J[1];
        dw[2] = (J[0] - J[1]) * w[0] * w[1] / J[2];
    };
    let w0 = SVector::<Real, 3>::new(0.05, 10.0, 0.05);
    let mut dp3 = Dopri5::new(&w0, Dopri5Settings::with_tolerances(1e-10, 1e-10)).unwrap();
    g.bench_function("dopri5_rigid_body_20s_tol1e-10", |b| {
        b.iter(|| {
            let mut w = w0;
            dp3.integrate(euler, 0.0, black_box(&mut w), 20.0)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_integrators);
criterion_main!(benches);
