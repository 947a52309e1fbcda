//! The online zero-sum-game learner (Algorithm 2, eqs 26-55).
//!
//! The critic `V = W_cᵀ φ(x)` (eq. 30) is tuned on Bellman residuals
//! `e_H = ρᵀW_c + r`, `ρ = ∇φ (f + g u + k d)`, `r = Q + R_s(u) - γ²|d|²` (eq. 31), over the
//! current point and an experience-replay history stack (eqs 34-35); an operator and an
//! adversary approximate (20)-(21). The augmented state `[x; W_c; W_u; W_d]` is integrated
//! as one ODE ([`OnlineLearner::derivative`], driven by [`OnlineRun`]).
//!
//! Every part is selectable in [`LearnerConfig`]:
//! - critic law: the paper's normalised gradient (35), least squares relaxed as
//!   `Ẇ = α (W_ls - W)` (a damped continuous policy iteration), or a value-iteration flow;
//! - replay: recorded (`ρ_i`, `r_i` frozen at admission, eq. 35 literally) or re-evaluated
//!   (`x_i` stored; `ρ_i`, `r_i` recomputed under the current policies);
//! - actors: the paper's (39)/(45) with (41)/(47), gradient-structured, or greedy;
//! - robustifying terms (51)-(52), exploration, initial weights, stack and off-trajectory
//!   samples.
//!
//! # The default, and why
//! [`LearnerConfig::default`] is: value-iteration critic flow, re-evaluated replay, greedy
//! actors, off-trajectory samples, `U[0,1]` initial weights. Reasons (measured in
//! `tests/learner_benchmarks.rs`):
//! - the paper's gradient law is a gradient flow on a Gram matrix whose condition number
//!   reaches 1e7-1e15 on realistic stacks (DESIGN.md §4): it cannot converge in bounded
//!   time while staying stable under RK4;
//! - recorded replay converges to the value of the recording policy, not to the saddle;
//! - least squares with re-evaluated replay is Newton's method on the HJI equation, fast
//!   near the answer but it needs a stabilising initial policy: from a non-stabilising one
//!   (every `U[0,1]` start of benchmark problem 4) it follows the Riccati root on the wrong
//!   side; value iteration (the projected forward Riccati/HJI flow `V̇ = H(x, ∇V)`)
//!   converges from positive semi-definite starts without one.
//!
//! Allocation: [`OnlineLearner::new`] and [`OnlineLearner::initial_state`] size every buffer;
//! the derivative, the stack sampling and the target updates never allocate.

// Index loops mirror the subscripts of the equations they implement.
#![allow(clippy::needless_range_loop)]

mod actor;
pub mod config;
pub mod critic;
pub mod exploration;
pub mod linalg;
pub mod online;
pub mod problem;
pub mod robust;
pub mod stack;

pub use config::{
    ActorKind, ConfigError, Criteria, CriticLaw, Exploration, InitialWeights, LearnerConfig,
    OffTrajectory, Replay, Robustify, RunConfig, StackConfig,
};
pub use online::{Diagnostics, DivergenceReason, OnlineLearner, OnlineRun, RunReport, RunStatus};
pub use problem::{InputCost, Layout, Problem, QuadraticInput, QuadraticState, StateCost};
pub use stack::{Admission, HistoryStack};
