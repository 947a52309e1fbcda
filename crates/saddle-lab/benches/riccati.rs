//! Timings of the Riccati solvers and offline policy iteration on the benchmark problems.
//!
//! `cargo bench -p saddle-lab --bench riccati`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use saddle_core::basis::QuadraticBasis;
use saddle_core::saturation::{SaturatedCost, Saturation};
use saddle_core::system::DynSystem;
use saddle_lab::policy_iteration::{
    linear_policy_iteration, nonlinear_policy_iteration, InitialPolicy, LinearPiOptions,
    NonlinearPiOptions, NonlinearPiProblem, Samples,
};
use saddle_lab::riccati::{care, gamma_star, gare, lyapunov};

fn vl() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    );
    let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
    let d = DMatrix::from_row_slice(3, 1, &[1.0, 0.0, 0.0]);
    (a, b, d)
}

/// 12-state hover linearization (see tests/riccati_hover.rs).
fn hover() -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(12, 12);
    for i in 0..3 {
        a[(i, 6 + i)] = 1.0;
    }
    a[(3, 11)] = 1.0;
    a[(4, 10)] = 1.0;
    a[(5, 9)] = 1.0;
    a[(6, 4)] = -9.81;
    a[(7, 5)] = 9.81;
    let mut b = DMatrix::zeros(12, 4);
    b[(8, 0)] = -1.0;
    b[(9, 1)] = 1.0 / 0.0082;
    b[(10, 2)] = 1.0 / 0.0082;
    b[(11, 3)] = 1.0 / 0.0149;
    (a, b)
}

struct Vl2010;

impl DynSystem for Vl2010 {
    fn n(&self) -> usize {
        2
    }
    fn m(&self) -> usize {
        1
    }
    fn p(&self) -> usize {
        0
    }
    fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], _k: &mut [f64]) {
        let c = (2.0 * x[0]).cos() + 2.0;
        f[0] = -x[0] + x[1];
        f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
        g[0] = 0.0;
        g[1] = c;
    }
}

fn bench(c: &mut Criterion) {
    let (a, b, d) = vl();
    let q3 = DMatrix::identity(3, 3);
    let r1 = DMatrix::identity(1, 1);
    c.bench_function("care problem 1 (n=3)", |bn| {
        bn.iter(|| care(black_box(&a), &b, &q3, &r1).unwrap())
    });
    c.bench_function("gamma_star problem 2 (n=3)", |bn| {
        bn.iter(|| gamma_star(black_box(&a), &b, &d, &q3, &r1).unwrap())
    });
    let k0 = DMatrix::zeros(1, 3);
    c.bench_function("linear PI problem 2 (n=3)", |bn| {
        bn.iter(|| {
            linear_policy_iteration(
                black_box(&a),
                &b,
                &d,
                &q3,
                &r1,
                5.0,
                &k0,
                &LinearPiOptions::default(),
            )
            .unwrap()
        })
    });

    let (ah, bh) = hover();
    let q12 = DMatrix::identity(12, 12);
    let r4 = DMatrix::identity(4, 4);
    c.bench_function("care hover (n=12)", |bn| {
        bn.iter(|| care(black_box(&ah), &bh, &q12, &r4).unwrap())
    });
    c.bench_function("gare hover k=g gamma=4 (n=12)", |bn| {
        bn.iter(|| gare(black_box(&ah), &bh, &bh, &q12, &r4, 4.0).unwrap())
    });
    let acl = care(&ah, &bh, &q12, &r4).unwrap().closed_loop;
    c.bench_function("lyapunov (n=12)", |bn| {
        bn.iter(|| lyapunov(black_box(&acl), &q12).unwrap())
    });

    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let qf = |x: &[f64]| x[0] * x[0] + x[1] * x[1];
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &qf,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let samples = Samples::Box {
        lower: vec![-1.0; 2],
        upper: vec![1.0; 2],
        count: 100,
        seed: 0,
    };
    c.bench_function(
        "nonlinear PI problem 3 (100 samples, with stability check)",
        |bn| {
            bn.iter(|| {
                nonlinear_policy_iteration(
                    &prob,
                    InitialPolicy::Weights(black_box(&[0.0, 0.0, 1.5])),
                    &samples,
                    &NonlinearPiOptions::default(),
                )
                .unwrap()
            })
        },
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
