//! The online zero-sum-game learner (Algorithm 2, eqs 26-55).
//!
//! The critic `V = W_cᵀ φ(x)` (eq. 30) is tuned on Bellman residuals
//! `e_H = ρᵀW_c + r`, `ρ = ∇φ (f + g u + k d)`, `r = Q + R_s(u) - γ²|d|²` (eq. 31), over the
//! current point and an experience-replay history stack (eqs 34-35); an operator and an
//! adversary approximate (20)-(21). The augmented state `[x; W_c; W_u; W_d]` is integrated
//! as one ODE ([`OnlineLearner::derivative`]), on the schedule of [`LearnerDriver`].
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
//! [`LearnerConfig::default`] is: value-iteration critic flow (`α = 5`), re-evaluated
//! replay, greedy actors, off-trajectory samples, `U[0,1]` initial weights. Measured on the
//! benchmark problems of DESIGN.md §5 (runs within 1 % relative weight error, over 20 seeds
//! of 15 s in `tests/learner_benchmarks.rs`, 10 seeds of 10 s in `tests/learner_ablation.rs`).
//! Both files assert these counts: the default and paper-literal rows exactly, the others to
//! within one run of 10. `cargo test` runs the ablation's fast version (seeds 0-2, held to
//! within one run of the rate scaled to 3 seeds, 4.6 s); `SADDLE_FULL_ABLATION=1 cargo
//! test -p saddle-core --test learner_ablation` runs the 10 seeds of the table (9.6 s):
//!
//! | configuration                                 | P1    | P2    | P3    | P4    |
//! |-----------------------------------------------|-------|-------|-------|-------|
//! | default                                       | 20/20 | 20/20 | 20/20 | 20/20 |
//! | paper-literal ([`LearnerConfig::paper`])      | 0/20  | 0/20  | 0/20  | 0/20  |
//! | least squares (policy iteration), `U[0,1]`    | 10/10 | 10/10 | 9/10  | 0/10  |
//! | the same without the value-sign guard         | 10/10 | 10/10 | 8/10  | 0/10  |
//! | gradient law (35) on the default's data       | 10/10 | 10/10 | 7/10  | 0/10  |
//! | default, recorded replay                      | 0/10  | 0/10  | 0/10  | 0/10  |
//! | default, paper actors (41)/(47)               | 2/10  | 0/10  | 0/10  | 0/10  |
//! | default, trajectory data only                 | 10/10 | 10/10 | 10/10 | 10/10 |
//!
//! Why:
//! - recorded replay converges to the value of the recording policy, not to the saddle;
//! - least squares with re-evaluated replay (and law (35) on the same data, whose fixed
//!   point is the same) is Newton's method on the HJI equation: fast near the answer but it
//!   needs a stabilising initial policy; from a non-stabilising one (every `U[0,1]` start of
//!   problem 4) it follows the Riccati root on the wrong side and all 10 runs diverged. The
//!   value-sign guard ([`LearnerConfig::reject_negative_targets`]) rejects those targets
//!   (the evaluation of a non-stabilising policy is indefinite): the 10 runs hold their
//!   start instead (not converged, no divergence), and on problem 3 one more seed converges
//!   (9/10 against 8/10). Value iteration, the
//!   projected forward Riccati/HJI flow `V̇ = H(x, ∇V)`, needs no stabilising start;
//! - the paper's actors are tuned at the current state only (no replay), so they lag the
//!   critic and destabilise it; greedy actors are (20)-(21) of the critic exactly;
//! - off-trajectory samples make the stack full rank from the start; with trajectory data
//!   only (and 10 s of exploration) the 10-seed runs converge as well, once the exploration
//!   has filled the stack.
//!
//! # Stiff plants (the quadrotor)
//! The value-iteration flow linearises to `δṖ = α (A_clᵀ δP + δP A_cl)`: its fastest rate is
//! `2α |λ_fast(A_cl)|`, so RK4 with step `h` needs `2α h |λ_fast| < 2.78`. On the quadrotor
//! hover linearization of DESIGN.md §4's 1 kg vehicle (`J = 0.0082 kg m²`, so `1/J ≈ 122`;
//! the Bebop 2's is 257), `h = 5 ms`, `U[0,1]` weights give torque gains ~ `1/J`
//! and the first step diverges; a zero start (`WarmStart` with `W0 = 0`, the classical start
//! of the forward Riccati flow) with `α = 1` converges to the game Riccati solution
//! (residual 2e-13, `tests/learner_ablation.rs`). The least-squares law relaxes at rate `α`
//! whatever the plant, and is the fast choice from a stabilising warm start.
//!
//! # Example
//! Learn the game Riccati solution of a scalar game `ẋ = x + u + d` online:
//! ```
//! use saddle_core::basis::QuadraticBasis;
//! use saddle_core::learner::{
//!     LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState, RunStatus,
//! };
//! use saddle_core::math::DMatrix;
//! use saddle_core::system::LinearSystem;
//!
//! let one = DMatrix::from_element(1, 1, 1.0);
//! let sys = LinearSystem { a: one.clone(), b: one.clone(), d: one.clone() };
//! let basis = QuadraticBasis::new(1);
//! let (q, r) = (QuadraticState(one), QuadraticInput::scalar(1, 1.0).unwrap());
//! let gamma = 2.0;
//! let pb = Problem {
//!     system: &sys, basis: &basis, state_cost: &q, input_cost: &r, gamma, adversary_bound: None,
//! };
//! let report = OnlineRun::new(pb, LearnerConfig::default(), &[1.0]).unwrap().run();
//! // GARE 2p + 1 - p²(1 - 1/γ²) = 0  =>  p = (1 + sqrt(1 + (1 - 1/γ²))) / (1 - 1/γ²).
//! let s = 1.0 - 1.0 / (gamma * gamma);
//! let p = (1.0 + (1.0 + s).sqrt()) / s;
//! assert_eq!(report.status, RunStatus::Converged);
//! assert!((report.critic[0] - p).abs() < 1e-6 * p);
//! ```
//!
//! To learn inside a loop of your own (a vehicle simulation, a flight computer), drive a
//! [`LearnerDriver`]: per period write the measured state, call
//! [`LearnerDriver::schedule`] (stack offers and least-squares targets when due), read
//! [`LearnerDriver::inputs`] and call [`LearnerDriver::step`]. Its module docs learn a
//! nonlinear two-state system that way; [`OnlineRun`] and the quadrotor's learned controller
//! are written on it.
//!
//! Allocation: [`OnlineLearner::new`] and [`OnlineLearner::initial_state`] size every buffer;
//! the derivative, the stack sampling and the target updates never allocate.

// Index loops mirror the subscripts of the equations they implement.
#![allow(clippy::needless_range_loop)]

mod actor;
pub mod config;
pub mod critic;
pub mod driver;
pub mod exploration;
pub mod least_squares;
pub mod linalg;
pub mod online;
pub mod overrides;
mod point_cache;
pub mod problem;
pub mod robust;
pub mod stack;

pub use config::{
    ActorKind, Criteria, CriticLaw, Exploration, InitialWeights, LearnerConfig, OffTrajectory,
    Replay, Robustify, RunConfig, StackConfig, MAX_EXPLORATION_TERMS, MAX_STACK_POINTS,
};
pub use driver::{LearnerDriver, ScheduleCounts, Scheduled};
pub use least_squares::LsCounts;
pub use online::{
    footprint, is_quadratic_form, AugmentedState, AugmentedStateMut, Diagnostics, DivergenceReason,
    Footprint, OnlineLearner, OnlineRun, RunReport, RunStatus, Sizes,
};
pub use overrides::LearnerOverrides;
pub use problem::{
    clamp_adversary, InputCost, Layout, Problem, QuadraticInput, QuadraticState, StateCost,
};
pub use stack::{Admission, HistoryStack};
