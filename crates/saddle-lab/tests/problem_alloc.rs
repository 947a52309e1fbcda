//! Evaluating a problem file's system and basis (what the learner does at every RK4 stage
//! and stack point) never allocates.
//!
//! This binary holds a single test so no other test allocates concurrently.

use saddle_core::basis::Basis;
use saddle_lab::problem::ProblemKind;
use saddle_lab::suite::builtin_problems;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn expression_system_and_basis_do_not_allocate() {
    let ps = builtin_problems();
    let p = ps
        .iter()
        .find(|p| p.name == "vl2012-nonlinear-zero-sum")
        .unwrap();
    let ProblemKind::Nonlinear(np) = &p.kind else {
        unreachable!()
    };
    let sys = p.system();
    let basis = p.basis();
    let l = np.basis.len();
    let x = [0.3, -0.7];
    let (mut f, mut g, mut k) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let (mut phi, mut jac, mut grad) = (vec![0.0; l], vec![0.0; 2 * l], [0.0; 2]);
    let w = vec![0.5; l];
    let mut scratch = vec![0.0; np.basis.scratch_len().max(basis.scratch_len())];
    let region = Region::new(GLOBAL);
    sys.eval(&x, &mut f, &mut g, &mut k);
    np.basis.eval(&x, &mut phi);
    np.basis.jacobian(&x, &mut jac);
    np.basis.jacobian_tr_mul(&x, &w, &mut grad, &mut scratch);
    basis.jacobian_tr_mul(&x, &w, &mut grad, &mut scratch);
    std::hint::black_box(p.state_cost(&x));
    let stats = region.change();
    assert_eq!(
        stats.allocations + stats.reallocations,
        0,
        "evaluation allocated"
    );
    assert!(f
        .iter()
        .chain(&g)
        .chain(&k)
        .chain(&jac)
        .all(|v| v.is_finite()));
    // The counter is live in this binary.
    let probe = Region::new(GLOBAL);
    std::hint::black_box(vec![1.0_f64; 8]);
    assert!(probe.change().allocations >= 1);
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    expression_system_and_basis_do_not_allocate();
    println!("problem_alloc: expression_system_and_basis_do_not_allocate ok");
}
