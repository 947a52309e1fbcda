//! Cost of evaluating problem-file expressions, against the same functions written in Rust:
//! the learner calls `DynSystem::eval` at every RK4 stage and every stack point.
//!
//! `cargo bench -p saddle-lab --bench expr_eval`

use criterion::{criterion_group, criterion_main, Criterion};
use saddle_core::basis::Basis;
use saddle_lab::problem::ProblemKind;
use saddle_lab::suite::builtin_problems;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let p = builtin_problems()
        .into_iter()
        .find(|p| p.name == "vl2012-nonlinear-zero-sum")
        .unwrap();
    let sys = p.system();
    let x = [0.3, -0.7];
    let (mut f, mut g, mut k) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    c.bench_function("expr system eval (f, g, k; problem 5)", |b| {
        b.iter(|| {
            sys.eval(black_box(&x), &mut f, &mut g, &mut k);
            black_box((&f, &g, &k));
        })
    });
    c.bench_function("hand-written system eval (same functions)", |b| {
        b.iter(|| {
            let x = black_box(&x);
            let cc = (2.0 * x[0]).cos() + 2.0;
            let s = (4.0 * x[0] * x[0]).sin() + 2.0;
            f[0] = -x[0] + x[1];
            f[1] =
                -x[0].powi(3) - x[1].powi(3) + 0.25 * x[1] * cc * cc - 0.25 * x[1] * s * s / 64.0;
            g = [0.0, cc];
            k = [0.0, s];
            black_box((&f, &g, &k));
        })
    });
    let ProblemKind::Nonlinear(np) = &p.kind else {
        unreachable!("problem 5 is nonlinear")
    };
    let mut jac = vec![0.0; np.basis.len() * 2];
    c.bench_function("expr basis jacobian (8 terms, n = 2)", |b| {
        b.iter(|| {
            np.basis.jacobian(black_box(&x), &mut jac);
            black_box(&jac);
        })
    });
    let mono = np.monomial.as_ref().unwrap();
    c.bench_function("monomial basis jacobian (same 8 terms)", |b| {
        b.iter(|| {
            mono.jacobian(black_box(&x), &mut jac);
            black_box(&jac);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
