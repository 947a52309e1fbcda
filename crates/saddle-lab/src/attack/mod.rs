//! Attacks on a closed loop: how large can `∫(Q + R_s) dt / ∫|u_a|² dt` be made?
//!
//! The paper's claim (eq. 62) is that the learned controller attenuates every finite-energy
//! adversary input to `γ`. Two numbers test it per controller:
//! - the **linear bound** ([`linear`]): the H∞ norm from `u_a` to `z = [Q^{1/2} e; R^{1/2} u_o]`
//!   of the closed loop linearised at hover, with the peak frequency and input direction;
//!   it assumes the hover linearisation (no saturation, no tilt limit);
//! - the **empirical gain**: `sqrt` of the largest ratio a finite search finds on the full
//!   nonlinear loop, a lower bound on the true gain.

pub mod linear;

pub use linear::{hinf_norm, state_feedback_loop, HinfNorm, NormError};
