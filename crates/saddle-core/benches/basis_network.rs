//! The network critic basis on the quadrotor's 12-state error (12 -> 32 -> 32 and
//! 12 -> 64 -> 64): `eval` and the policies' hot path `∇φᵀw`, the regressor's `∇φ v`, both
//! also at a stored point (a marked scratch, from the kept Jacobian), with the quadratic
//! basis's `∇φᵀw` timed in the same process as the reference. Run:
//! `cargo bench -p saddle-core --bench basis_network`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use saddle_core::basis::{
    Basis, NetworkDims, QuadraticBasis, QuadraticNetworkBasis, QUADROTOR_INPUT_SCALES,
};
use saddle_core::math::Real;

/// A point inside the envelope: a third of each state's scale, with varied signs.
fn point() -> Vec<Real> {
    (0..12)
        .map(|i| 0.3 * QUADROTOR_INPUT_SCALES[i] * (i as Real + 1.0).sin())
        .collect()
}

fn bench_network(c: &mut Criterion) {
    let x = point();
    let q = QuadraticBasis::new(12);
    let wq: Vec<Real> = (0..q.len()).map(|k| 1.0 / (k as Real + 1.0)).collect();
    let mut grad = vec![0.0; 12];
    let mut g = c.benchmark_group("network_n12");
    g.bench_function("quadratic/grad_phi_t_w", |bch| {
        bch.iter(|| q.jacobian_tr_mul(black_box(&x), black_box(&wq), black_box(&mut grad), &mut []))
    });
    for width in [32, 64] {
        let dims = NetworkDims {
            n: 12,
            h1: width,
            h2: width,
        };
        let b = QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, 1).unwrap();
        let l = b.len();
        let w: Vec<Real> = (0..l).map(|k| 1.0 / (k as Real + 1.0)).collect();
        let v: Vec<Real> = (0..12).map(|i| 0.3 * (i as Real + 2.0).cos()).collect();
        let mut phi = vec![0.0; l];
        let mut rho = vec![0.0; l];
        let mut scratch = vec![0.0; b.scratch_len()];
        let mut hess = vec![0.0; 144];
        let mut hscratch = vec![0.0; b.hessian_scratch_len()];
        g.bench_function(format!("{width}x{width}/eval"), |bch| {
            bch.iter(|| b.eval(black_box(&x), black_box(&mut phi)))
        });
        g.bench_function(format!("{width}x{width}/grad_phi_t_w"), |bch| {
            bch.iter(|| {
                b.jacobian_tr_mul(
                    black_box(&x),
                    black_box(&w),
                    black_box(&mut grad),
                    &mut scratch,
                )
            })
        });
        g.bench_function(format!("{width}x{width}/grad_phi_v"), |bch| {
            bch.iter(|| {
                b.jacobian_mul(
                    black_box(&x),
                    black_box(&v),
                    black_box(&mut rho),
                    &mut scratch,
                )
            })
        });
        // A stored point's own scratch: the products from the kept features' Jacobian.
        let mut kept = vec![0.0; b.kept_scratch_len()];
        b.mark_kept(&mut kept);
        g.bench_function(format!("{width}x{width}/kept/grad_phi_t_w"), |bch| {
            bch.iter(|| {
                b.jacobian_tr_mul(
                    black_box(&x),
                    black_box(&w),
                    black_box(&mut grad),
                    &mut kept,
                )
            })
        });
        g.bench_function(format!("{width}x{width}/kept/grad_phi_v"), |bch| {
            bch.iter(|| {
                b.jacobian_mul(black_box(&x), black_box(&v), black_box(&mut rho), &mut kept)
            })
        });
        g.bench_function(format!("{width}x{width}/hessian"), |bch| {
            bch.iter(|| {
                b.hessian(
                    black_box(&x),
                    black_box(&w),
                    black_box(&mut hess),
                    &mut hscratch,
                )
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench_network);
criterion_main!(benches);
