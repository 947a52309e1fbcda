//! History-stack offers into a full quadrotor-sized stack: 234 points, 78-term quadratic
//! critic on 12 states, selection vectors `ψ = ρ/(1 + ρᵀρ)` with `ρ = ∇φ(x) ẋ` of a random
//! stable linear system, states drawn from a box.
//!
//! - `offer_full_rejected`: an offer that no replacement can improve on (the common case:
//!   every one of the 432 full-stack offers of the paper's main mission);
//! - `offer_full_replaced`: an offer that replaces a point (scan, confirming decomposition,
//!   coordinates of the stored points in the new eigenbasis), into the stack as it was
//!   when it had just filled;
//! - `eigen_decomposition_78`: one dense `78 x 78` decomposition of the stack's Gram, the
//!   `O(L³)` unit that a scan without the kept decomposition pays per candidate;
//! - `eigenvalues_78`: the eigenvalues alone, what a σ_min query costs after the stack
//!   changed.
//!
//! Run: `cargo bench -p saddle-core --bench stack_offer`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::{Basis, QuadraticBasis};
use saddle_core::learner::linalg::{symmetric_eigen, symmetric_eigenvalues};
use saddle_core::learner::{Admission, HistoryStack};
use saddle_core::math::Real;
use std::hint::black_box;

const N: usize = 12;
const L: usize = 78;
const CAP: usize = 234;

/// A selection vector of the 12-state quadratic critic at a random point.
fn selection(rng: &mut ChaCha8Rng, basis: &QuadraticBasis, a: &[Real]) -> Vec<Real> {
    let x: Vec<Real> = (0..N).map(|_| rng.random_range(-0.5..0.5)).collect();
    let xdot: Vec<Real> = (0..N)
        .map(|i| (0..N).map(|j| a[i * N + j] * x[j]).sum::<Real>() + rng.random_range(-0.1..0.1))
        .collect();
    let mut rho = vec![0.0; L];
    let mut scratch = vec![0.0; basis.scratch_len()];
    basis.jacobian_mul(&x, &xdot, &mut rho, &mut scratch);
    let s = 1.0 + rho.iter().map(|v| v * v).sum::<Real>();
    rho.iter().map(|v| v / s).collect()
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let basis = QuadraticBasis::new(N);
    let a: Vec<Real> = (0..N * N)
        .map(|k| {
            if k % (N + 1) == 0 {
                -2.0
            } else {
                0.3 * rng.random_range(-1.0..1.0)
            }
        })
        .collect();
    let mut stack = HistoryStack::new(N, L, CAP, 1e-6);
    let x = [0.0; N];
    while stack.len() < CAP {
        let psi = selection(&mut rng, &basis, &a);
        stack.offer(&x, &psi, 0.0, &psi);
    }
    // One rejected offer leaves the decomposition and the coordinates computed, as they are
    // in a stack that has taken offers since its last change.
    let mut filled = stack.clone();
    let mut probe = selection(&mut rng, &basis, &a);
    while filled.clone().offer(&x, &probe, 0.0, &probe) != Admission::Rejected {
        probe = selection(&mut rng, &basis, &a);
    }
    filled.offer(&x, &probe, 0.0, &probe);
    // Let the stack settle: offers until 200 in a row are rejected.
    let mut quiet = 0;
    while quiet < 200 {
        let psi = selection(&mut rng, &basis, &a);
        match stack.offer(&x, &psi, 0.0, &psi) {
            Admission::Rejected => quiet += 1,
            _ => quiet = 0,
        }
    }
    let (lo, hi) = stack.eigen_extremes();
    println!(
        "full stack: λ_min {lo:.3e}, λ_max {hi:.3e}, condition {:.3e}",
        hi / lo
    );
    // Rejected offers, as they come from the same distribution.
    let mut offers = Vec::new();
    while offers.len() < 64 {
        let p = selection(&mut rng, &basis, &a);
        if stack.clone().offer(&x, &p, 0.0, &p) == Admission::Rejected {
            offers.push(p);
        }
    }
    // Offers that replace a point of the stack as it was when it had just filled.
    let mut replacing = Vec::new();
    while replacing.len() < 64 {
        let p = selection(&mut rng, &basis, &a);
        if matches!(
            filled.clone().offer(&x, &p, 0.0, &p),
            Admission::Replaced(_)
        ) {
            replacing.push(p);
        }
    }
    let (mut vals, mut off) = (vec![0.0; L], vec![0.0; L]);
    let mut group = c.benchmark_group("stack_offer");
    let mut k = 0;
    group.bench_function("offer_full_rejected", |b| {
        b.iter(|| {
            k = (k + 1) % offers.len();
            black_box(stack.offer(&x, black_box(&offers[k]), 0.0, &offers[k]))
        })
    });
    group.bench_function("offer_full_replaced", |b| {
        let mut k = 0;
        b.iter_batched_ref(
            || {
                k = (k + 1) % replacing.len();
                (filled.clone(), &replacing[k])
            },
            |(s, p)| black_box(s.offer(&x, black_box(p), 0.0, p)),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("eigen_decomposition_78", |b| {
        b.iter_batched_ref(
            || stack.gram().to_vec(),
            |g| symmetric_eigen(black_box(g), L, &mut vals, &mut off),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("eigenvalues_78", |b| {
        b.iter_batched_ref(
            || stack.gram().to_vec(),
            |g| symmetric_eigenvalues(black_box(g), L, &mut vals, &mut off),
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
