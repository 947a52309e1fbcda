//! The learner on the benchmark problems with known answers (DESIGN.md §5).
//!
//! Every run draws its own initial weights, exploration and off-trajectory samples from its
//! seed; none starts at the answer. Initial and final errors are printed (`--nocapture`)
//! because the report quotes them.

// Tests read best as "the default, with this one change".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    CriticLaw, InitialWeights, LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState,
    RunReport, RunStatus,
};
use saddle_core::math::{DMatrix, Real};
use saddle_core::system::LinearSystem;

/// The default must reach 1 % on all 20 seeds (the acceptance test of the learner).
fn default_on(index: usize) -> Vec<RunReport> {
    let b = &benches()[index];
    let (e0, e1, reps) = sweep(b, &LearnerConfig::default());
    summary("default", b, &e0, &e1, &reps);
    for (seed, (&e, rep)) in e1.iter().zip(&reps).enumerate() {
        assert!(
            e0[seed] > 0.05,
            "seed {seed} starts near the answer ({})",
            e0[seed]
        );
        // The requirement: relative weight error within 1 %.
        assert!(
            e <= 1e-2,
            "{}: seed {seed} error {e:.3e}, {:?}",
            b.name,
            rep.status
        );
        assert!(!matches!(rep.status, RunStatus::Diverged { .. }));
    }
    reps
}

#[test]
fn default_problem1_linear_single_player() {
    for rep in default_on(0) {
        assert_eq!(rep.status, RunStatus::Converged, "{:?}", rep.diagnostics);
    }
}

#[test]
fn default_problem2_linear_zero_sum() {
    for rep in default_on(1) {
        assert_eq!(rep.status, RunStatus::Converged, "{:?}", rep.diagnostics);
    }
}

#[test]
fn default_problem3_nonlinear() {
    for rep in default_on(2) {
        // The basis contains V* exactly: the HJI residual vanishes to rounding.
        assert!(
            rep.diagnostics.hji_residual < 1e-10,
            "{:?}",
            rep.diagnostics
        );
        assert_eq!(rep.status, RunStatus::Converged);
    }
}

#[test]
fn default_problem4_matlab_care() {
    let b = &benches()[3];
    let (a, bb, q, r, _) = b.linear.clone().unwrap();
    for rep in default_on(3) {
        // P is published to 4 digits only: a 1e-3 relative check against it, and the CARE
        // residual of the learned P, which does not depend on the published digits.
        assert!(b.rel_err(&rep.critic) < 1e-3);
        let p = b.basis.p_from_weights(&rep.critic).unwrap();
        let res = a.transpose() * &p + &p * &a + &q - &p * &bb * bb.transpose() * &p / r;
        // Converged runs settle to ~1e-6 relative; the residual scales with ‖P‖ ≈ 9.
        assert!(res.norm() < 1e-4, "CARE residual {:.2e}", res.norm());
    }
}

/// The paper-literal configuration on the same problems, as the learner docs and DESIGN.md
/// publish it: no seed within 1 % on any problem, and problems 3 and 4 diverge on every
/// seed (a margin of one seed for the divergence count; none for the 0/20, which is a
/// statement about the laws, not a rate near a threshold). A Diverged status is honest.
#[test]
fn paper_literal_never_converges() {
    for (i, b) in benches().iter().enumerate() {
        let (e0, e1, reps) = sweep(b, &LearnerConfig::paper());
        let within = summary("paper", b, &e0, &e1, &reps);
        assert_eq!(within, 0, "{}: {within}/20 within 1 %", b.name);
        let mut diverged = 0;
        for rep in &reps {
            if let RunStatus::Diverged { t, .. } = rep.status {
                assert!(t > 0.0 && t <= 15.0 + 1e-9);
                diverged += 1;
            }
        }
        if i >= 2 {
            assert!(
                diverged >= reps.len() - 1,
                "{}: {diverged} diverged",
                b.name
            );
        }
    }
}

/// Least squares (policy iteration) from warm starts: the CARE with a tenfold `R` (problems
/// 1, 4) or without the adversary (problem 2), each weight perturbed by up to 20 %.
#[test]
fn least_squares_converges_from_warm_starts() {
    for b in benches().iter().filter(|b| b.linear.is_some()) {
        let (a, bb, q, r, k0) = b.linear.clone().unwrap();
        let r_ws = if b.name.starts_with('2') { r } else { 10.0 * r };
        let p0 = kleinman(&a, &bb, &q, r_ws, &k0);
        let w0 = b.basis.weights_from_p(&p0).unwrap().as_slice().to_vec();
        let mut cfg = LearnerConfig::default();
        cfg.critic = CriticLaw::LeastSquares { period: 0.05 };
        cfg.init = InitialWeights::WarmStart {
            w0,
            perturbation: 0.2,
        };
        cfg.run.duration = 8.0;
        let (e0, e1, reps) = sweep(b, &cfg);
        let within = summary("ls-pi warm", b, &e0, &e1, &reps);
        assert_eq!(within, 20, "{}", b.name);
        // Newton's method: converged to the rounding of the solve, far below 1 %.
        assert!(e1.iter().all(|e| *e < 1e-5), "{e1:?}");
    }
}

/// Starting exactly at the answer with greedy actors, the learner must stay there.
#[test]
fn start_at_answer_stays() {
    for b in &benches()[..3] {
        for critic in [
            CriticLaw::ValueIteration,
            CriticLaw::LeastSquares { period: 0.05 },
        ] {
            let mut cfg = LearnerConfig::default();
            cfg.critic = critic.clone();
            cfg.init = InitialWeights::WarmStart {
                w0: b.w_star.clone(),
                perturbation: 0.0,
            };
            cfg.run.duration = 3.0;
            let rep = run(b, cfg);
            let e = b.rel_err(&rep.critic);
            // Problem 3's W* is exact: drift only at rounding level. Problems 1-2 publish P to
            // 6 digits, so the true answer is up to ~1e-6 away and the learner may move there.
            let tol = if b.name.starts_with('3') { 1e-12 } else { 5e-6 };
            assert!(e < tol, "{} {critic:?}: moved {e:.2e}", b.name);
        }
    }
}

/// Quadrotor scale: a seeded 12-state game with 4 + 4 inputs and the 78-term quadratic
/// critic. No published answer: the learned `P` is checked against the game Riccati equation
/// itself (residual), for positive definiteness and for a stable closed loop.
#[test]
fn default_scales_to_twelve_states() {
    use rand::{RngExt, SeedableRng};
    let (n, m) = (12, 4);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut u = |s: Real| s * rng.random_range(-1.0..1.0);
    let a = DMatrix::from_fn(n, n, |i, j| if i == j { -2.0 } else { 0.0 } + u(0.3));
    let b = DMatrix::from_fn(n, m, |_, _| u(1.0));
    let d = DMatrix::from_fn(n, m, |_, _| u(1.0));
    let sys = LinearSystem {
        a: a.clone(),
        b: b.clone(),
        d: d.clone(),
    };
    let basis = QuadraticBasis::new(n);
    let q = QuadraticState(DMatrix::identity(n, n));
    let r = QuadraticInput::scalar(m, 1.0).unwrap();
    let gamma = 5.0;
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma,
        adversary_bound: None,
    };
    let mut cfg = LearnerConfig::default();
    cfg.run.step = 1e-2;
    cfg.run.duration = 10.0;
    cfg.stack.off_trajectory.as_mut().unwrap().half_width = vec![0.5];
    let rep = OnlineRun::new(pb, cfg, &[0.1; 12]).unwrap().run();
    let p = basis.p_from_weights(&rep.critic).unwrap();
    let s = &b * b.transpose() - &d * d.transpose() / (gamma * gamma);
    let res = a.transpose() * &p + &p * &a + DMatrix::identity(n, n) - &p * &s * &p;
    eprintln!(
        "[default] 12-state game: status {:?}, GARE residual {:.2e} (‖P‖ {:.2e}), {:?}",
        rep.status,
        res.norm(),
        p.norm(),
        rep.diagnostics
    );
    assert_eq!(rep.status, RunStatus::Converged);
    // Converged to the settle tolerance 1e-5: the residual is ~1e-5 ‖P‖-relative or better.
    assert!(res.norm() < 1e-4 * p.norm());
    assert!(p.clone().cholesky().is_some(), "P not positive definite");
    // Stable closed loop: A_clᵀ X + X A_cl = -I has a positive definite solution.
    let acl = &a - &s * &p;
    let id = DMatrix::<Real>::identity(n, n);
    let op = id.kronecker(&acl.transpose()) + acl.transpose().kronecker(&id);
    let v = op
        .lu()
        .solve(&DMatrix::from_column_slice(n * n, 1, (-&id).as_slice()))
        .unwrap();
    let x = DMatrix::from_column_slice(n, n, v.as_slice());
    assert!(
        ((&x + x.transpose()) * 0.5).cholesky().is_some(),
        "closed loop not stable"
    );
}
