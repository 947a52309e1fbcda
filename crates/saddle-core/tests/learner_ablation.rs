//! Alternatives to the default on the benchmark problems, measured for the choice of the
//! default (module docs of `saddle_core::learner`): each prints its outcome over 20 seeds
//! (`--nocapture`); the tests only require a status, never convergence.

// Tests read best as "the default, with this one change".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use saddle_core::learner::{ActorKind, CriticLaw, LearnerConfig, Replay, RunStatus};

fn measure(label: &str, cfg: LearnerConfig) {
    for b in &benches() {
        let (e0, e1, reps) = sweep(b, &cfg);
        summary(label, b, &e0, &e1, &reps);
        for rep in &reps {
            if let RunStatus::Diverged { t, .. } = rep.status {
                assert!(t > 0.0 && t <= cfg.run.duration + 1e-9);
            }
        }
    }
}

/// Least squares (policy iteration) from U[0,1]: Newton needs a stabilising start.
#[test]
fn least_squares_from_uniform_starts() {
    let mut c = LearnerConfig::default();
    c.critic = CriticLaw::LeastSquares { period: 0.05 };
    measure("ls-pi U01", c);
}

/// Value iteration over recorded data: converges to the recording policy's value.
#[test]
fn value_iteration_recorded() {
    let mut c = LearnerConfig::default();
    c.replay = Replay::Recorded;
    measure("vi recorded", c);
}

/// The paper's gradient law (35) on the default's data (re-evaluated, off-trajectory).
#[test]
fn gradient_law_on_default_data() {
    let mut c = LearnerConfig::default();
    c.critic = CriticLaw::Gradient;
    c.alpha = 10.0;
    measure("gradient(35) reevaluated+off-traj", c);
}

/// The default critic with the paper's actors (41)/(47).
#[test]
fn value_iteration_with_paper_actors() {
    let mut c = LearnerConfig::default();
    c.actor = ActorKind::Paper;
    measure("vi paper actors", c);
}

/// The default critic with the paper's data: trajectory points only, 10 s exploration.
#[test]
fn value_iteration_trajectory_data_only() {
    let mut c = LearnerConfig::default();
    c.stack.off_trajectory = None;
    c.exploration.until = 10.0;
    measure("vi trajectory data only", c);
}
