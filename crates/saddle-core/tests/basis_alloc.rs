//! The learner's inner-loop operations never allocate: basis evaluation and Jacobian
//! products (also of the saturation-scale features stacked after the quadratic basis), the
//! saturated cost, its gradient and the greedy policy. A counting global allocator watches
//! them.

use saddle_core::basis::{Basis, MonomialBasis, QuadraticBasis, SaturationFeatures, Stacked};
use saddle_core::math::Real;
use saddle_core::saturation::{SaturatedCost, Saturation};
mod counting_alloc;
use counting_alloc::allocations;

fn inner_loop_does_not_allocate() {
    let q = QuadraticBasis::new(12);
    let m = MonomialBasis::new(
        2,
        vec![vec![2, 0], vec![1, 1], vec![0, 2], vec![4, 0]],
        None,
    )
    .unwrap();
    let cost = SaturatedCost::diagonal(
        Saturation::new(&[2.0, 0.5, 0.5, Real::INFINITY]).unwrap(),
        &[1.0, 1.0, 1.0, 1.0],
    )
    .unwrap();
    let x: Vec<Real> = (0..12).map(|i| 0.1 * i as Real).collect();
    let w = vec![0.5; 78];
    let (mut phi, mut rho, mut grad) = (vec![0.0; 78], vec![0.0; 78], vec![0.0; 12]);
    let mut jac = vec![0.0; 78 * 12];
    let mut scratch = vec![0.0; 78 * 12];
    let (mut u, mut g) = ([0.0; 4], [0.0; 4]);
    let gain: Vec<Real> = (0..48).map(|i| 0.05 * i as Real - 1.0).collect();
    let sat = SaturationFeatures::new(12, &gain, &[2.0, 0.5, 0.5, 0.1]).unwrap();
    let stacked = Stacked::new(&q, &sat).unwrap();
    let ws = vec![0.5; 82];
    let (mut phis, mut rhos, mut jacs) = (vec![0.0; 82], vec![0.0; 82], vec![0.0; 82 * 12]);
    let mut scratch_s = vec![0.0; stacked.scratch_len()];
    let mut hess = vec![0.0; 144];

    let mut c = 0.0;
    let info = allocations(|| {
        q.eval(&x, &mut phi);
        q.jacobian(&x, &mut jac);
        q.jacobian_tr_mul(&x, &w, &mut grad, &mut []);
        q.jacobian_mul(&x, &x, &mut rho, &mut []);
        m.eval(&x[..2], &mut phi[..4]);
        m.jacobian_tr_mul(&x[..2], &w[..4], &mut grad[..2], &mut []);
        m.jacobian_mul(&x[..2], &x[..2], &mut rho[..4], &mut []);
        // The Jacobian-forming defaults use the caller's scratch, not the heap.
        struct Plain<'a>(&'a QuadraticBasis);
        impl Basis for Plain<'_> {
            fn dim(&self) -> usize {
                self.0.dim()
            }
            fn len(&self) -> usize {
                self.0.len()
            }
            fn eval(&self, x: &[Real], p: &mut [Real]) {
                self.0.eval(x, p)
            }
            fn jacobian(&self, x: &[Real], j: &mut [Real]) {
                self.0.jacobian(x, j)
            }
            fn write_name(&self, i: usize, o: &mut dyn core::fmt::Write) -> core::fmt::Result {
                self.0.write_name(i, o)
            }
        }
        Plain(&q).jacobian_tr_mul(&x, &w, &mut grad, &mut scratch);
        Plain(&q).jacobian_mul(&x, &x, &mut rho, &mut scratch);
        stacked.eval(&x, &mut phis);
        stacked.jacobian(&x, &mut jacs);
        stacked.jacobian_tr_mul(&x, &ws, &mut grad, &mut scratch_s);
        stacked.jacobian_mul(&x, &x, &mut rhos, &mut scratch_s);
        sat.hessian_add(&x, &ws[78..], &mut hess);
        c = cost.cost(&[0.3, -0.2, 0.1, 4.0]);
        cost.gradient(&[0.3, -0.2, 0.1, 4.0], &mut g);
        cost.greedy(&[1.0, -3.0, 0.2, 5.0], &mut u);
    });
    assert_eq!(info, 0, "inner loop allocated");
    assert!(c > 0.0 && u[1] < 0.5 && g[0] > 0.0);
    // The counter is live in this binary (so the zero above means something).
    let probe = allocations(|| {
        std::hint::black_box(vec![1.0_f64; 8]);
    });
    assert!(probe >= 1);
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    inner_loop_does_not_allocate();
    println!("basis_alloc: inner_loop_does_not_allocate ok");
}
