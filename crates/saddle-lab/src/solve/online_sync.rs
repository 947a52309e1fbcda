//! `--method online-sync`: the synchronous actor-critic of Vamvoudakis & Lewis (Automatica
//! 2010, Theorem 2; zero-sum games with the disturbance network of IJRNC 2012), run by
//! [`saddle_core::synchronous`] with its default settings ([`SyncSettings::default`]) and
//! the problem's `x0` (1 in every state without one). It has no problem-file keys: its gains,
//! probe, integrator and horizon are the core's defaults, the same for every problem.

use super::{Divergence, Method, Raw, SolveError, SolveStatus};
use crate::problem::Problem;
use saddle_core::synchronous::{
    SyncIntegrator, SyncLearner, SyncProblem, SyncSettings, SyncStatus,
};
use std::collections::BTreeMap;

/// Why `online-sync` does not apply to `problem`, if it does not: the papers' laws assume
/// the quadratic input cost `uᵀRu` (no saturation).
pub(super) fn not_applicable(problem: &Problem) -> Option<&'static str> {
    problem.bounds().map(|_| {
        "the synchronous actor-critic (Vamvoudakis-Lewis 2010) assumes unbounded inputs with \
         cost uᵀRu; this problem has input bounds"
    })
}

/// The settings of one seed.
pub fn settings(seed: u64) -> SyncSettings {
    SyncSettings {
        seed,
        ..SyncSettings::default()
    }
}

pub(super) fn online_sync(problem: &Problem, seed: u64) -> Result<Raw, SolveError> {
    let method = Method::OnlineSync;
    let basis = problem.basis();
    let q = |x: &[f64]| problem.state_cost(x);
    let r = problem.r();
    let r = (r + r.transpose()) * 0.5;
    let pb = SyncProblem {
        system: problem.system(),
        basis: &*basis,
        state_cost: &q,
        r: &r,
        gamma: problem.gamma().unwrap_or(1.0),
    };
    let x0: Vec<f64> = problem
        .x0()
        .map_or_else(|| vec![1.0; problem.n()], |x| x.iter().copied().collect());
    let s = settings(seed);
    let learner = SyncLearner::new(pb, s.clone(), &x0)
        .map_err(|source| SolveError::Sync { method, source })?;
    let rep = learner.run();
    let status = match rep.status {
        SyncStatus::Converged => SolveStatus::Converged,
        SyncStatus::NotConverged => SolveStatus::SyncNotConverged {
            critic_change: rep.weight_change,
            window: s.window,
            actor_gap: rep.actor_gap,
        },
        SyncStatus::Diverged { t, reason } => SolveStatus::Diverged {
            t,
            reason: Divergence::Sync(reason),
        },
    };
    let state_norm = rep.state.iter().map(|v| v * v).sum::<f64>().sqrt();
    Ok(Raw {
        diagnostics: BTreeMap::from([
            ("t_end", rep.t_end),
            ("weight_change", rep.weight_change),
            ("actor_gap", rep.actor_gap),
            ("final_state_norm", state_norm),
        ]),
        residual: rep.actor_gap,
        weights: rep.critic,
        status,
        iterations: None,
        gamma_star: None,
        initial_weights: Some(rep.initial_critic),
        integrator: Some(match s.integrator {
            SyncIntegrator::Rk4 => "rk4",
            SyncIntegrator::Dopri5 { .. } => "dopri5",
        }),
        stop: Some("horizon"),
        initial_policy: None,
    })
}
