//! Alternatives to the default on the benchmark problems, measured for the choice of the
//! default. Each prints its outcome (`--nocapture`) and asserts the success counts (runs
//! within 1 % relative weight error) that the module docs of `saddle_core::learner` publish
//! for 10 seeds of 10 s.
//!
//! The default test run is the fast version: seeds 0-2 of each problem, and a count within
//! one run of the published rate scaled to three seeds (`9/10` allows 2 or 3 of 3). With
//! `SADDLE_FULL_ABLATION=1` every test runs the published 10 seeds and holds each count to
//! within one run of the table. The runs are seeded and bit-reproducible; the margin of one
//! run lets a rounding-level change of a kernel move a run that sits on the 1 % line
//! without rewriting the table.

// Tests read best as "the default, with this one change".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use saddle_core::learner::{ActorKind, CriticLaw, LearnerConfig, Replay, RunStatus};

/// Seeds per problem in the published table.
const PUBLISHED_SEEDS: usize = 10;

/// Seeds per problem of this run: 3 (fast), or the published 10 with `SADDLE_FULL_ABLATION`.
fn seeds() -> usize {
    if std::env::var_os("SADDLE_FULL_ABLATION").is_some_and(|v| v != "0") {
        PUBLISHED_SEEDS
    } else {
        3
    }
}

/// Runs `cfg` for 10 s on the four benchmark problems over [`seeds`] seeds and checks the
/// runs within 1 % against `published` (out of 10 per problem) scaled to the seeds run,
/// to within one run.
fn measure(label: &str, mut cfg: LearnerConfig, published: [usize; 4]) {
    cfg.run.duration = 10.0;
    let n = seeds();
    for (b, want) in benches().iter().zip(published) {
        let (e0, e1, reps) = sweep_n(b, &cfg, n as u64);
        let within = summary(label, b, &e0, &e1, &reps);
        for rep in &reps {
            if let RunStatus::Diverged { t, .. } = rep.status {
                assert!(t > 0.0 && t <= cfg.run.duration + 1e-9);
            }
        }
        let expected = (want * n) as f64 / PUBLISHED_SEEDS as f64;
        assert!(
            (within as f64 - expected).abs() <= 1.0,
            "[{label}] {}: {within}/{n} within 1 %, the docs publish {want}/{PUBLISHED_SEEDS}",
            b.name
        );
    }
}

/// Least squares (policy iteration) from U[0,1]: Newton needs a stabilising start.
#[test]
fn least_squares_from_uniform_starts() {
    let mut c = LearnerConfig::default();
    c.critic = CriticLaw::LeastSquares { period: 0.05 };
    measure("ls-pi U01", c, [10, 10, 9, 0]);
}

/// The same without the value-sign guard: its targets from non-stabilising policies are
/// taken, and problem 4's runs diverge instead of holding.
#[test]
fn least_squares_without_the_value_sign_guard() {
    let mut c = LearnerConfig::default();
    c.critic = CriticLaw::LeastSquares { period: 0.05 };
    c.reject_negative_targets = false;
    measure("ls-pi U01 unguarded", c, [10, 10, 8, 0]);
}

/// Value iteration over recorded data: converges to the recording policy's value.
#[test]
fn value_iteration_recorded() {
    let mut c = LearnerConfig::default();
    c.replay = Replay::Recorded;
    measure("vi recorded", c, [0, 0, 0, 0]);
}

/// The paper's gradient law (35) on the default's data (re-evaluated, off-trajectory).
#[test]
fn gradient_law_on_default_data() {
    let mut c = LearnerConfig::default();
    c.critic = CriticLaw::Gradient;
    c.alpha = 10.0;
    measure("gradient(35) reevaluated+off-traj", c, [10, 10, 7, 0]);
}

/// The default critic with the paper's actors (41)/(47).
#[test]
fn value_iteration_with_paper_actors() {
    let mut c = LearnerConfig::default();
    c.actor = ActorKind::Paper;
    measure("vi paper actors", c, [2, 0, 0, 0]);
}

/// The default critic with the paper's data: trajectory points only, 10 s exploration.
#[test]
fn value_iteration_trajectory_data_only() {
    let mut c = LearnerConfig::default();
    c.stack.off_trajectory = None;
    c.exploration.until = 10.0;
    measure("vi trajectory data only", c, [10, 10, 10, 10]);
}

/// The quadrotor's hover linearization (DESIGN.md §4: 1 kg, J = diag(0.0082, 0.0082,
/// 0.0149), 12 states, k = g, γ = 4): stiff, with closed-loop modes near -1/J scale. The
/// value-iteration flow's fastest rate is about α · 2|λ_fast(A_cl)|, so RK4 at h = 5 ms needs
/// a small α, and `U[0,1]` weights give torque gains ~ 1/J that make the very first RK4 step
/// unstable. Measured: the default (`U[0,1]`, α = 5), and a zero start (`P0 = 0`, the
/// forward Riccati flow's classical start) with α = 1.
#[test]
fn quadrotor_hover_needs_a_zero_start() {
    use saddle_core::basis::QuadraticBasis;
    use saddle_core::learner::{OnlineRun, Problem, QuadraticInput, QuadraticState};
    use saddle_core::math::{DMatrix, Real};
    use saddle_core::system::LinearSystem;
    let (g0, m, jx, jy, jz) = (9.81, 1.0, 0.0082, 0.0082, 0.0149);
    // x = [x y z ψ θ φ | vx vy vz p q r], u = [T τφ τθ τψ] (deviations from hover).
    let mut a = DMatrix::<Real>::zeros(12, 12);
    for i in 0..6 {
        a[(i, 6 + i)] = 1.0;
    }
    // Kinematics: ψ' = r, θ' = q, φ' = p (small angles); the block above maps index i to
    // 6 + i, so fix the angle rows: ψ (3) <- r (11), θ (4) <- q (10), φ (5) <- p (9).
    for (row, col) in [(3, 9), (4, 10), (5, 11)] {
        a[(row, col)] = 0.0;
    }
    a[(3, 11)] = 1.0;
    a[(4, 10)] = 1.0;
    a[(5, 9)] = 1.0;
    a[(6, 4)] = -g0; // vx' = -g θ (NED, small angles)
    a[(7, 5)] = g0; // vy' = g φ
    let mut b = DMatrix::<Real>::zeros(12, 4);
    b[(8, 0)] = -1.0 / m;
    b[(9, 1)] = 1.0 / jx;
    b[(10, 2)] = 1.0 / jy;
    b[(11, 3)] = 1.0 / jz;
    let sys = LinearSystem {
        a: a.clone(),
        b: b.clone(),
        d: b.clone(),
    };
    let basis = QuadraticBasis::new(12);
    let q = QuadraticState(DMatrix::identity(12, 12));
    let r = QuadraticInput::scalar(4, 1.0).unwrap();
    let gamma = 4.0;
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma,
        adversary_bound: None,
    };
    for (alpha, zero_start) in [(5.0, false), (1.0, true)] {
        let mut cfg = LearnerConfig::default();
        cfg.alpha = alpha;
        if zero_start {
            cfg.init = saddle_core::learner::InitialWeights::WarmStart {
                w0: vec![0.0; 78],
                perturbation: 0.0,
            };
        }
        cfg.run.duration = 20.0;
        cfg.stack.off_trajectory.as_mut().unwrap().half_width = vec![0.05];
        let rep = OnlineRun::new(pb, cfg, &[0.1; 12]).unwrap().run();
        let p = basis.p_from_weights(&rep.critic).unwrap();
        let s = &b * b.transpose() * (1.0 - 1.0 / (gamma * gamma));
        let res = a.transpose() * &p + &p * &a + DMatrix::identity(12, 12) - &p * &s * &p;
        eprintln!(
            "[quad hover] alpha {alpha}, zero start {zero_start}: status {:?}, GARE residual {:.2e}, ‖P‖ {:.2e}, HJI residual {:.2e}",
            rep.status,
            res.norm(),
            p.norm(),
            rep.diagnostics.hji_residual
        );
        if zero_start {
            // The module docs publish a converged run with a GARE residual of 2e-13.
            assert_eq!(rep.status, RunStatus::Converged);
            assert!(res.norm() < 1e-10, "GARE residual {:.2e}", res.norm());
        } else {
            assert!(
                matches!(rep.status, RunStatus::Diverged { .. }),
                "{:?}",
                rep.status
            );
        }
    }
}
