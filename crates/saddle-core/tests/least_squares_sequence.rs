//! The lagged-preconditioner least-squares sequence against a fresh direct solve of every
//! problem in it.
//!
//! The reference is a Cholesky solve of the normal equations of each problem on its own
//! ([`SpdSolver`]), on matrices with condition of at most about 1e3, so the reference is
//! accurate to about 1e-13. The sequence accepts a conjugate-gradient answer once its
//! *estimated* relative error is below `PCG_REL_TOL = 1e-10`; the estimate is the error to
//! within the drift since the last factorisation (below 10 % here), so 1e-9 bounds the
//! true error with a margin of 10.

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use saddle_core::learner::least_squares::{LsSolve, SequentialLeastSquares};
use saddle_core::learner::linalg::{gram_of_rows, SpdSolver};
use saddle_core::math::Real;

/// Relative accuracy every answer of the sequence must have (module docs).
const TOL: Real = 1e-9;

fn direct(rows: &[Real], k: usize, l: usize, rhs: &[Real]) -> Vec<Real> {
    let mut g = vec![0.0; l * l];
    gram_of_rows(rows, k, l, &mut g);
    let mut w = vec![0.0; l];
    for (row, c) in rows.chunks_exact(l).zip(rhs) {
        for (b, v) in w.iter_mut().zip(row) {
            *b += c * v;
        }
    }
    let mut s = SpdSolver::new(l, 1e-12);
    s.factor(&g);
    s.solve(&mut w);
    w
}

fn rel_err(a: &[Real], b: &[Real]) -> Real {
    let d: Real = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let n: Real = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

/// A drifting sequence: `Φ_t = Φ_0 + drift · t · Δ`, `y_t = y_0 + drift · t · δ`, with
/// columns of `Φ_0` scaled over three decades (the equilibration's job).
struct Sequence {
    rows0: Vec<Real>,
    drows: Vec<Real>,
    rhs0: Vec<Real>,
    drhs: Vec<Real>,
}

impl Sequence {
    fn new(seed: u64, k: usize, l: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let scale: Vec<Real> = (0..l)
            .map(|j| 10f64.powf(3.0 * j as Real / l as Real - 1.5))
            .collect();
        let mut u = |s: Real| s * rng.random_range(-1.0..1.0);
        let rows0 = (0..k * l).map(|i| u(scale[i % l])).collect();
        let drows = (0..k * l).map(|i| u(scale[i % l])).collect();
        let rhs0 = (0..k).map(|_| u(1.0)).collect();
        let drhs = (0..k).map(|_| u(1.0)).collect();
        Self {
            rows0,
            drows,
            rhs0,
            drhs,
        }
    }

    fn at(&self, t: Real) -> (Vec<Real>, Vec<Real>) {
        let rows = self.rows0.iter().zip(&self.drows).map(|(a, b)| a + t * b);
        let rhs = self.rhs0.iter().zip(&self.drhs).map(|(a, b)| a + t * b);
        (rows.collect(), rhs.collect())
    }
}

/// Every answer of a slowly drifting sequence matches the direct solve, and most come from
/// conjugate gradients (the point of the sequence).
#[test]
fn slow_drift_is_answered_iteratively_and_accurately() {
    let (k, l) = (120, 30);
    let seq = Sequence::new(7, k, l);
    let mut ls = SequentialLeastSquares::new(l, k, 1e-12);
    let mut w = vec![0.0; l];
    for step in 0..200 {
        let (rows, rhs) = seq.at(1e-4 * step as Real);
        ls.solve(&rows, k, &rhs, &mut w);
        let e = rel_err(&w, &direct(&rows, k, l, &rhs));
        assert!(e <= TOL, "step {step}: relative error {e:.2e}");
    }
    let c = ls.counts();
    assert_eq!(c.factorisations + c.iterative, 200);
    assert!(c.iterative >= 150, "only {} of 200 iterative", c.iterative);
}

/// A jump (a new problem unrelated to the last) is answered by a fresh factorisation.
#[test]
fn an_unrelated_problem_is_factored_afresh() {
    let (k, l) = (60, 12);
    let (a, b) = (Sequence::new(1, k, l), Sequence::new(2, k, l));
    let mut ls = SequentialLeastSquares::new(l, k, 1e-12);
    let mut w = vec![0.0; l];
    let (rows, rhs) = a.at(0.0);
    assert!(matches!(
        ls.solve(&rows, k, &rhs, &mut w),
        LsSolve::Factored(_)
    ));
    let (rows, rhs) = b.at(0.0);
    assert!(matches!(
        ls.solve(&rows, k, &rhs, &mut w),
        LsSolve::Factored(_)
    ));
    assert!(rel_err(&w, &direct(&rows, k, l, &rhs)) <= TOL);
}

/// The same problem again is answered at once from the warm start, and `reset` forgets it.
#[test]
fn a_repeated_problem_takes_no_steps_until_reset() {
    let (k, l) = (40, 10);
    let seq = Sequence::new(3, k, l);
    let (rows, rhs) = seq.at(0.0);
    let mut ls = SequentialLeastSquares::new(l, k, 1e-12);
    let mut w = vec![0.0; l];
    ls.solve(&rows, k, &rhs, &mut w);
    assert_eq!(
        ls.solve(&rows, k, &rhs, &mut w),
        LsSolve::Iterative { steps: 0 }
    );
    ls.reset();
    assert!(matches!(
        ls.solve(&rows, k, &rhs, &mut w),
        LsSolve::Factored(_)
    ));
}

/// A rank-deficient problem needs the ridge; ridged factorisations are never used as
/// preconditioners, so every such problem is solved directly, as the direct solver would.
#[test]
fn a_ridged_problem_is_always_solved_directly() {
    let (k, l) = (8, 12); // fewer rows than unknowns
    let seq = Sequence::new(4, k, l);
    let mut ls = SequentialLeastSquares::new(l, k, 1e-12);
    let mut w = vec![0.0; l];
    for step in 0..3 {
        let (rows, rhs) = seq.at(1e-6 * step as Real);
        match ls.solve(&rows, k, &rhs, &mut w) {
            LsSolve::Factored(info) => assert!(info.ridge > 0.0),
            other => panic!("step {step}: {other:?}"),
        }
    }
}

/// Non-finite data do not panic and do not poison later problems.
#[test]
fn non_finite_data_are_answered_and_forgotten() {
    let (k, l) = (30, 6);
    let seq = Sequence::new(5, k, l);
    let mut ls = SequentialLeastSquares::new(l, k, 1e-12);
    let mut w = vec![0.0; l];
    let (rows, rhs) = seq.at(0.0);
    ls.solve(&rows, k, &rhs, &mut w);
    let (mut bad, rhs1) = seq.at(1e-4);
    bad[3] = Real::NAN;
    ls.solve(&bad, k, &rhs1, &mut w);
    let (rows, rhs) = seq.at(2e-4);
    ls.solve(&rows, k, &rhs, &mut w);
    assert!(rel_err(&w, &direct(&rows, k, l, &rhs)) <= TOL);
}

/// The problem with `λ |w|²` written as `l` more rows `√λ e_j` with right-hand side 0: an
/// independent construction of the Tikhonov fit for [`direct`].
fn augmented(rows: &[Real], rhs: &[Real], k: usize, l: usize, lambda: Real) -> Vec<Real> {
    let mut r = rows[..k * l].to_vec();
    let mut y = rhs[..k].to_vec();
    for j in 0..l {
        let mut row = vec![0.0; l];
        row[j] = lambda.sqrt();
        r.extend_from_slice(&row);
        y.push(0.0);
    }
    direct(&r, k + l, l, &y)
}

/// With a Tikhonov weight every answer of a drifting sequence, factored or iterative, is
/// the fit of the augmented problem (to [`TOL`]); and a problem with fewer rows than
/// unknowns needs no ridge, so it too is answered iteratively after its first solve.
#[test]
fn the_tikhonov_fit_is_the_augmented_least_squares_fit() {
    for (k, l, lambda) in [(120, 30, 1e-3), (120, 30, 0.5), (8, 12, 1e-2)] {
        let seq = Sequence::new(11, k, l);
        let mut ls = SequentialLeastSquares::new(l, k, 1e-12).with_tikhonov(lambda);
        let mut w = vec![0.0; l];
        for step in 0..60 {
            let (rows, rhs) = seq.at(1e-4 * step as Real);
            if let LsSolve::Factored(info) = ls.solve(&rows, k, &rhs, &mut w) {
                assert_eq!(info.ridge, 0.0, "λ I makes the normal matrix definite");
            }
            let e = rel_err(&w, &augmented(&rows, &rhs, k, l, lambda));
            assert!(
                e <= TOL,
                "k {k}, λ {lambda}, step {step}: relative error {e:.2e}"
            );
        }
        let c = ls.counts();
        assert!(
            c.iterative >= 40,
            "k {k}: only {} of 60 iterative",
            c.iterative
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// For any seed, size and drift rate up to 1e-2 per step, every answer is within
    /// [`TOL`] of the direct solve.
    #[test]
    fn every_answer_matches_the_direct_solve(
        seed in 0u64..1000,
        l in 2usize..20,
        extra in 1usize..40,
        drift in 1e-7..1e-2f64,
    ) {
        let k = l + extra;
        let seq = Sequence::new(seed, k, l);
        let mut ls = SequentialLeastSquares::new(l, k, 1e-12);
        let mut w = vec![0.0; l];
        for step in 0..25 {
            let (rows, rhs) = seq.at(drift * step as Real);
            ls.solve(&rows, k, &rhs, &mut w);
            let e = rel_err(&w, &direct(&rows, k, l, &rhs));
            prop_assert!(e <= TOL, "step {}: relative error {:.2e}", step, e);
        }
    }
}
