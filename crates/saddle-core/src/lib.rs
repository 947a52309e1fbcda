//! # saddle-core
//!
//! The `no_std` heart of saddle: everything that runs inside a real-time control step.
//!
//! A zero-sum differential game (paper eq. 13)
//!
//! ```text
//!   x' = f(x) + g(x) u + k(x) d        u: operator (minimiser), d: adversary (maximiser)
//!   J  = ∫ Q(x) + R_s(u) - γ² |d|² dt   (eqs 14, 16)
//! ```
//!
//! is solved online by a critic `V(x) = Wᵀ φ(x)` (eq. 30) and two actors (eqs 39, 45) trained
//! on the Hamilton-Jacobi-Isaacs residual (eqs 31-35) over an experience-replay history stack.
//!
//! Modules:
//! - [`math`]: scalar and small-matrix aliases, the one place the float type is named;
//! - [`system`]: the control-affine game system trait (eq. 13), static and runtime-sized;
//! - [`basis`]: critic activation functions with analytic Jacobians (eqs 26-27);
//! - [`check`]: input checks that name the field, the one error type of every validator;
//! - [`saturation`]: tanh saturation and the non-quadratic input cost `R_s` (eq. 16);
//! - [`integrate`]: fixed-step RK4 and adaptive Dormand-Prince 5(4), allocation-free;
//! - [`learner`]: the online critic / operator / adversary learner (Algorithm 2, eqs 26-55);
//! - [`synchronous`]: the synchronous actor-critic of Vamvoudakis & Lewis (2010, 2012), the
//!   authors' own online algorithm, kept beside the learner for comparison.
//!
//! Allocation: constructors may allocate (the `alloc` crate) to size buffers once; the
//! control step and every learner update never touch the heap.
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(docsrs, feature(doc_cfg))]
#![warn(clippy::std_instead_of_core, clippy::std_instead_of_alloc)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub mod basis;
pub mod check;
pub mod integrate;
pub mod learner;
pub mod math;
pub mod saturation;
pub mod synchronous;
pub mod system;
pub mod test_models;
