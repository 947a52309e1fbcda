//! Learner update costs on a quadrotor-sized problem: 12 states, 78-term quadratic critic,
//! 200-point stack, 4 operator and 4 adversary inputs.
//!
//! - `recorded_gradient_update`: one derivative of the augmented state under the paper's law
//!   (35) with recorded replay (plant, policy with the exploration probe, current-data term,
//!   stack mat-vec), at the times an RK4 step visits;
//! - `recorded_stack_term`: the stack part of (35) alone, `-α (G W + b)`;
//! - `reevaluated_ls_update`: re-evaluate the 200 points under the current policies and
//!   solve the least-squares target (one [`OnlineLearner::update_targets`]), with weights
//!   drifting between calls as in flight, so the solver's conjugate-gradient steps and
//!   occasional refactorisations are averaged in;
//! - `reevaluated_vi_derivative`: one derivative under the default value-iteration law
//!   (re-evaluates the 200 points, one solve with the cached factor);
//! - `ls_gram_201x78`, `ls_factor_78`: the update's Gram matrix of 201 regressors and its
//!   equilibrated Cholesky factorisation, alone;
//! - `dense_gemm_256`: a 256 x 256 nalgebra product, the machine's dense FLOP rate.
//!
//! Run: `cargo bench -p saddle-core --bench learner_update`.
//!
//! Floating-point operation count of one least-squares update (k = 201 rows incl. the
//! current point, L = 78, n = 12, m = p = 4), the floor it is compared with at the gemm rate:
//! re-evaluation ≈ 1.8 kflop per point (A x, ∇V = ∇φᵀW, gᵀ∇V, kᵀ∇V, ẋ, ρ = ∇φẋ, Q(x),
//! weights) → 0.37 Mflop; then either the direct solve, Gram upper triangle k L(L+1) =
//! 1.24 Mflop, right-hand side 2kL = 0.03 Mflop, Cholesky L³/3 = 0.16 Mflop, equilibration and
//! solves 0.04 Mflop (≈ 1.84 Mflop in all), or a conjugate-gradient solve of `s` steps,
//! `2 k L + 2 L²` = 43 kflop each plus one for the initial residual (≈ 0.54 Mflop at `s = 3`).
//! A 256³ gemm is 2·256³ = 33.6 Mflop.

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::critic::StackSums;
use saddle_core::learner::linalg::{gram_of_rows, SpdSolver};
use saddle_core::learner::{
    ActorKind, CriticLaw, LearnerConfig, OffTrajectory, OnlineLearner, Problem, QuadraticInput,
    QuadraticState, Replay,
};
use saddle_core::math::{DMatrix, DVector, Real};
use saddle_core::system::LinearSystem;
use std::hint::black_box;

const N: usize = 12;
const M: usize = 4;
const STACK: usize = 200;

fn system() -> LinearSystem {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mut u = |s: Real| s * rng.random_range(-1.0..1.0);
    let a = DMatrix::from_fn(N, N, |i, j| if i == j { -2.0 } else { 0.0 } + u(0.3));
    let b = DMatrix::from_fn(N, M, |_, _| u(1.0));
    let d = DMatrix::from_fn(N, M, |_, _| u(1.0));
    LinearSystem { a, b, d }
}

fn config(critic: CriticLaw, replay: Replay) -> LearnerConfig {
    let mut cfg = LearnerConfig {
        critic,
        replay,
        actor: ActorKind::Greedy,
        ..LearnerConfig::default()
    };
    cfg.stack.capacity = Some(STACK);
    cfg.stack.off_trajectory = Some(OffTrajectory {
        count: Some(STACK + 20),
        half_width: vec![0.5],
    });
    cfg
}

fn benches(c: &mut Criterion) {
    let sys = system();
    let basis = QuadraticBasis::new(N);
    let q = QuadraticState(DMatrix::identity(N, N));
    let r = QuadraticInput::scalar(M, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 5.0,
        adversary_bound: None,
    };
    let x0 = [0.1; N];

    let mut rec = OnlineLearner::new(pb, config(CriticLaw::Gradient, Replay::Recorded)).unwrap();
    let y = rec.initial_state(&x0).unwrap();
    assert_eq!(
        rec.stack().len(),
        STACK,
        "stack must be full for the benchmark"
    );
    let mut dy = y.clone();
    // Times as an RK4 step at h = 1 ms asks for them (t, t + h/2 twice, t + h), cycling over
    // 1 s inside the exploration window, so the probe's memo hits as often as in flight.
    let h = 1e-3;
    let stage = [0.0, 0.5 * h, 0.5 * h, h];
    let mut call = 0usize;
    let mut rk4_time = move || {
        let t = 0.5 + ((call / 4) % 1000) as Real * h + stage[call % 4];
        call += 1;
        t
    };
    assert!(rec.config().exploration.until > 1.5, "probe must be on");
    c.bench_function("recorded_gradient_update", |bch| {
        bch.iter(|| {
            rec.derivative(
                black_box(rk4_time()),
                black_box(y.as_slice()),
                dy.as_mut_slice(),
            )
        })
    });

    let l = 78;
    let mut sums = StackSums::new(l);
    let st = rec.stack();
    sums.rebuild((0..st.len()).map(|i| (st.rho(i), st.r(i))));
    let w = &y.as_slice()[N..N + l];
    let mut out = vec![0.0; l];
    c.bench_function("recorded_stack_term", |bch| {
        bch.iter(|| sums.gradient_rate(10.0, black_box(w), &mut out))
    });

    let mut ls = OnlineLearner::new(
        pb,
        config(
            CriticLaw::LeastSquares { period: 0.05 },
            Replay::Reevaluated,
        ),
    )
    .unwrap();
    let y = ls.initial_state(&x0).unwrap();
    assert_eq!(ls.stack().len(), STACK);
    // The weights drift as in flight: `W(j) = W₀ (1 + 0.05 sin(2π j / 200))`, a relative
    // change of at most 1.6e-3 per update (the main mission's consecutive targets differ by
    // about 1e-3), so the lagged-preconditioner solver sees its usual conjugate-gradient
    // steps and refactorisations.
    let drifting: Vec<DVector<Real>> = (0..200)
        .map(|j| {
            let mut yj = y.clone();
            let s = 1.0 + 0.05 * (2.0 * core::f64::consts::PI * j as Real / 200.0).sin();
            for v in &mut yj.as_mut_slice()[N..N + 78] {
                *v *= s;
            }
            yj
        })
        .collect();
    let mut j = 0usize;
    c.bench_function("reevaluated_ls_update", |bch| {
        bch.iter(|| {
            j = (j + 1) % drifting.len();
            ls.update_targets(black_box(0.5), black_box(drifting[j].as_slice()))
        })
    });
    let counts = ls.ls_counts();
    println!(
        "reevaluated_ls_update: {} factorisations, {} conjugate-gradient solves, {:.2} steps each",
        counts.factorisations,
        counts.iterative,
        counts.steps as f64 / counts.iterative.max(1) as f64
    );

    // The two dense parts of the least-squares update on the same stack's regressors.
    let k = STACK + 1;
    let st = rec.stack();
    let rows: Vec<Real> = (0..k).flat_map(|i| st.rho(i % STACK).to_vec()).collect();
    let mut gram = vec![0.0; l * l];
    c.bench_function("ls_gram_201x78", |bch| {
        bch.iter(|| gram_of_rows(black_box(&rows), k, l, &mut gram))
    });
    let mut solver = SpdSolver::new(l, 1e-13);
    assert_eq!(
        solver.factor(&gram).ridge,
        0.0,
        "one factorisation, no ridge retries"
    );
    c.bench_function("ls_factor_78", |bch| {
        bch.iter(|| solver.factor(black_box(&gram)))
    });

    let mut vi =
        OnlineLearner::new(pb, config(CriticLaw::ValueIteration, Replay::Reevaluated)).unwrap();
    let y = vi.initial_state(&x0).unwrap();
    let mut dy = y.clone();
    c.bench_function("reevaluated_vi_derivative", |bch| {
        bch.iter(|| vi.derivative(black_box(0.5), black_box(y.as_slice()), dy.as_mut_slice()))
    });

    let a = DMatrix::<Real>::from_fn(256, 256, |i, j| ((i * 7 + j * 3) % 11) as Real - 5.0);
    let b = DMatrix::<Real>::from_fn(256, 256, |i, j| ((i * 5 + j) % 13) as Real - 6.0);
    let mut cm = DMatrix::<Real>::zeros(256, 256);
    c.bench_function("dense_gemm_256", |bch| {
        bch.iter(|| cm.gemm(1.0, black_box(&a), black_box(&b), 0.0))
    });
}

criterion_group!(learner_update, benches);
criterion_main!(learner_update);
