//! The augmented state `[x; W_c; W_u; W_d]` split into its four parts by name.
//!
//! Algorithm 2 integrates the plant state and the three weight vectors as one ODE, so the
//! integrators see one flat vector. Everything that reads or writes one part goes through
//! [`Layout::split`] / [`Layout::split_mut`], so an offset is written once (here), not at
//! every use.

use super::super::problem::Layout;
use crate::math::Real;

/// The parts of an augmented state `[x; W_c; W_u; W_d]`, borrowed.
#[derive(Clone, Copy, Debug)]
pub struct AugmentedState<'y> {
    /// The plant state `x` (`n`).
    pub x: &'y [Real],
    /// The critic weights `W_c` of `V̂ = W_cᵀφ` (eq. 30; `L`).
    pub wc: &'y [Real],
    /// The operator actor weights `W_u` (eq. 39; empty for greedy actors).
    pub wu: &'y [Real],
    /// The adversary actor weights `W_d` (eq. 45; empty for greedy actors or `p = 0`).
    pub wd: &'y [Real],
}

/// The parts of an augmented state (or of its rate), mutably borrowed.
#[derive(Debug)]
pub struct AugmentedStateMut<'y> {
    /// The plant state `x` (or `ẋ`).
    pub x: &'y mut [Real],
    /// The critic weights `W_c` (or `Ẇ_c`).
    pub wc: &'y mut [Real],
    /// The operator actor weights `W_u` (or `Ẇ_u`).
    pub wu: &'y mut [Real],
    /// The adversary actor weights `W_d` (or `Ẇ_d`).
    pub wd: &'y mut [Real],
}

impl Layout {
    /// The four parts of the augmented state `y` (at least [`Layout::len`] long).
    pub fn split<'y>(&self, y: &'y [Real]) -> AugmentedState<'y> {
        let (x, rest) = y[..self.len()].split_at(self.n);
        let (wc, rest) = rest.split_at(self.l);
        let (wu, wd) = rest.split_at(self.nu);
        AugmentedState { x, wc, wu, wd }
    }

    /// The four parts of the augmented state `y` (at least [`Layout::len`] long), mutably.
    pub fn split_mut<'y>(&self, y: &'y mut [Real]) -> AugmentedStateMut<'y> {
        let (x, rest) = y[..self.len()].split_at_mut(self.n);
        let (wc, rest) = rest.split_at_mut(self.l);
        let (wu, wd) = rest.split_at_mut(self.nu);
        AugmentedStateMut { x, wc, wu, wd }
    }
}

impl<'y> AugmentedStateMut<'y> {
    /// A shared view of the same parts.
    pub fn view(&self) -> AugmentedState<'_> {
        AugmentedState {
            x: self.x,
            wc: self.wc,
            wu: self.wu,
            wd: self.wd,
        }
    }
}
