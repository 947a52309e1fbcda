//! # saddle-lab
//!
//! The std laboratory above the `no_std` core: solvers that need dense linear algebra
//! (Riccati, H-infinity, offline policy iteration), problem files, the benchmark suite,
//! simulations, baselines, metrics, logs and figures.

pub mod report;
pub mod vehicle_file;
pub mod paper;
