//! Controllers implementing [`crate::control::Controller`]: the learned zero-sum-game
//! controller (Algorithm 2 on the tracking-error game, eq. 13) and the baselines it is
//! compared with (saturated LQR / H∞ state feedback, the SE(3) geometric controller of Lee,
//! Leok and McClamroch (2010), cascaded PID), all `no_std` and allocation-free per step.

pub mod learned;
pub mod linear;
pub mod open_loop;
pub mod pid;
pub mod position_cost;
pub mod se3;
pub mod shaping;
pub mod tilt_barrier;
