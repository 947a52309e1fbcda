//! The integrators never allocate after construction, even for run-time sized states
//! (`DVector`): a counting global allocator watches the integration calls.

use saddle_core::integrate::{Dopri5, Dopri5Settings, Rk4};
use saddle_core::math::{DVector, Real};
mod counting_alloc;
use counting_alloc::allocations;

fn integration_does_not_allocate() {
    // A 12-state linear oscillator chain, run-time sized.
    let n = 12;
    let f = |_t: Real, y: &DVector<Real>, dy: &mut DVector<Real>| {
        for i in 0..n {
            let left = if i > 0 { y[i - 1] } else { 0.0 };
            let right = if i + 1 < n { y[i + 1] } else { 0.0 };
            dy[i] = left - 2.0 * y[i] + right;
        }
    };
    let mut y = DVector::from_fn(n, |i, _| (i as Real).sin());
    let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(1e-9, 1e-9)).unwrap();
    let mut rk = Rk4::new(&y);

    let mut rep = None;
    let info = allocations(|| {
        rep = Some(dp.integrate(f, 0.0, &mut y, 5.0));
        rk.integrate(f, 5.0, &mut y, 6.0, 200);
    });
    let rep = rep.unwrap();
    assert!(rep.is_success());
    assert!(rep.stats.accepted > 10);
    assert_eq!(info, 0, "integration allocated");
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
    integration_does_not_allocate();
    println!("integrate_alloc: integration_does_not_allocate ok");
}
