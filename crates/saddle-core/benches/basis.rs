//! Quadratic critic basis with n = 12 (78 terms, the quadrotor's error state): the three
//! operations in the learner's inner loop, plus the Jacobian-forming generic path for
//! comparison. Run: `cargo bench -p saddle-core --bench basis`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use saddle_core::basis::{Basis, QuadraticBasis};
use saddle_core::math::Real;

fn bench_quadratic(c: &mut Criterion) {
    let b = QuadraticBasis::new(12);
    let (n, l) = (b.dim(), b.len());
    let x: Vec<Real> = (0..n).map(|i| 0.1 * (i as Real + 1.0).sin()).collect();
    let v: Vec<Real> = (0..n).map(|i| 0.3 * (i as Real + 2.0).cos()).collect();
    let w: Vec<Real> = (0..l).map(|k| 1.0 / (k as Real + 1.0)).collect();
    let mut phi = vec![0.0; l];
    let mut grad = vec![0.0; n];
    let mut rho = vec![0.0; l];
    let mut jac = vec![0.0; l * n];

    let mut g = c.benchmark_group("quadratic_n12");
    g.bench_function("eval", |bch| {
        bch.iter(|| b.eval(black_box(&x), black_box(&mut phi)))
    });
    g.bench_function("grad_phi_t_w", |bch| {
        bch.iter(|| b.jacobian_tr_mul(black_box(&x), black_box(&w), black_box(&mut grad), &mut []))
    });
    g.bench_function("grad_phi_v", |bch| {
        bch.iter(|| b.jacobian_mul(black_box(&x), black_box(&v), black_box(&mut rho), &mut []))
    });
    g.bench_function("jacobian_full", |bch| {
        bch.iter(|| b.jacobian(black_box(&x), black_box(&mut jac)))
    });
    g.finish();
}

criterion_group!(benches, bench_quadratic);
criterion_main!(benches);
