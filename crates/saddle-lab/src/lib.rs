//! # saddle-lab
//!
//! The std laboratory above the `no_std` core: solvers that need dense linear algebra
//! (Riccati, H-infinity, offline policy iteration), problem files, the benchmark suite,
//! simulations, baselines, metrics, logs and figures.
#![deny(missing_docs)]

pub mod attack;
pub mod baselines;
pub mod critic_file;
pub mod environment;
pub mod expr;
pub mod output;
pub mod paper;
pub mod perturb;
pub mod policy_iteration;
pub mod pretrain;
pub mod problem;
pub mod quad_game;
pub mod report;
pub mod resources;
pub mod riccati;
pub mod scenario;
pub mod sim;
pub mod solve;
pub mod suite;
pub mod sweep;
pub mod vehicle_file;
