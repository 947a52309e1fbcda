//! The network critic basis never allocates after construction: evaluation, the dense
//! Jacobian, both Jacobian products and the Hessian use stack arrays and caller-owned
//! scratch only. A counting global allocator watches them.

use saddle_core::basis::{Basis, NetworkDims, QuadraticNetworkBasis, QUADROTOR_INPUT_SCALES};
use saddle_core::math::Real;
mod counting_alloc;
use counting_alloc::allocations;

fn network_basis_does_not_allocate() {
    let dims = NetworkDims {
        n: 12,
        h1: 64,
        h2: 64,
    };
    let b = QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, 3).unwrap();
    let (n, l) = (b.dim(), b.len());
    let x: Vec<Real> = (0..n)
        .map(|i| 0.3 * QUADROTOR_INPUT_SCALES[i] * (i as Real).sin())
        .collect();
    let w: Vec<Real> = (0..l).map(|k| 1.0 / (k as Real + 1.0)).collect();
    let (mut phi, mut rho, mut grad) = (vec![0.0; l], vec![0.0; l], vec![0.0; n]);
    let mut jac = vec![0.0; l * n];
    let mut hess = vec![0.0; n * n];
    let mut scratch = vec![0.0; b.scratch_len()];
    let mut hscratch = vec![0.0; b.hessian_scratch_len()];
    let mut p = vec![0.0; n * n];
    let mut quadratic = true;

    let info = allocations(|| {
        b.eval(&x, &mut phi);
        b.jacobian(&x, &mut jac);
        b.jacobian_tr_mul(&x, &w, &mut grad, &mut scratch);
        b.jacobian_mul(&x, &x, &mut rho, &mut scratch);
        b.hessian(&x, &w, &mut hess, &mut hscratch);
        quadratic = b.quadratic_form(&w, &mut p);
        // Through a trait object, as the learner holds its basis.
        let dynb: &dyn Basis = &b;
        dynb.jacobian_tr_mul(&x, &w, &mut grad, &mut scratch);
    });
    assert_eq!(info, 0, "network basis allocated");
    assert!(!quadratic);
    assert!(phi[l - 1] != 0.0 && grad.iter().any(|g| *g != 0.0) && hess[0].is_finite());
    // The counter is live in this binary (so the zero above means something).
    let probe = allocations(|| {
        std::hint::black_box(vec![1.0_f64; 8]);
    });
    assert!(probe >= 1);
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml), like the other
/// allocation tests: the harness's own threads would allocate inside the count.
fn main() {
    network_basis_does_not_allocate();
    println!("basis_network_alloc: network_basis_does_not_allocate ok");
}
