//! # saddle-quad
//!
//! The `no_std` quadrotor of saddle (paper Section II): vehicle parameters, 6-DOF dynamics
//! (eqs 1-8) with the rotor mixer (eq. 8), drag, gyroscopic torque and motor lag; flat
//! reference trajectories and the feed-forward input `u_d` (eq. 11); and the 12-state
//! tracking-error game system (eq. 13).
//!
//! Conventions (pinned in `DESIGN.md` section 2): inertial frame NED (z down), ZYX Euler
//! angles, configuration `X = [x, y, z, ψ, θ, φ]`, velocities `V = [v (inertial), Ω (body)]`,
//! input `u = [T, τ_φ, τ_θ, τ_ψ]`, SI units, radians.
#![no_std]
#![deny(missing_docs)]
#![warn(clippy::std_instead_of_core, clippy::std_instead_of_alloc)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod control;
pub mod controllers;
pub mod dynamics;
pub mod error_system;
pub mod flatness;
pub mod input_scale;
pub mod kinematics;
pub mod mixer;
pub mod motor;
pub mod reference;
pub mod unactuated_value;
pub mod vehicle;
