//! Critic features at the scale of the operator's saturation: one per input channel, a
//! function of that channel's linear-policy argument `s_j = K_j x / ū_j`.
//!
//! With the saturated input cost `R_s` (eq. 16) the value of the game stops being quadratic
//! where the greedy policy (eq. 25) approaches its bounds, and for a hover GARE gain `K` that
//! happens within centimetres of the reference (DESIGN.md §13). Along a saturated linear
//! policy `u_j = -ū_j tanh s_j` the input cost is a function of `s_j` alone,
//!
//! ```text
//!   R_s(-ū tanh s) = r ū² (2 s tanh s - 2 ln cosh s),
//! ```
//!
//! so features in `ln cosh s_j` carry the curvature that the quadratic terms lack. Each
//! feature is taken with its quadratic part removed,
//!
//! ```text
//!   h_j(x) = ū_j² (ln cosh s_j - s_j²/2) = -ū_j² (s_j⁴/12 - s_j⁶/45 + …),
//! ```
//!
//! so that it is not collinear with the quadratic terms near the reference (an undeflated
//! `ln cosh` is `s²/2` there, and the least squares of policy evaluation could not tell the
//! two apart), and the Hessian of the critic at `x = 0` stays the quadratic part's. For
//! `|s| → ∞`, `h_j ≈ -ū_j² s_j²/2 + ū_j²(|s_j| - ln 2)`: a weight on it bends the value from
//! quadratic to linear growth in the saturated directions, which is the shape of a saturated
//! game's value.

use alloc::vec::Vec;

use super::{Basis, BasisError};
use crate::math::{dot, Real};

/// `ln cosh s - s²/2`, to a small relative error of its own size (it multiplies a weight
/// beside quadratic terms of size `s²`, and a relative error of `s²/2` would swamp it near
/// the reference), by three forms:
/// - `|s| < 1e-2`: the series `-s⁴/12 + s⁶/45 - 17 s⁸/2520`, whose next term
///   (`31 s¹⁰/14175`) is below 3e-14 of the first there;
/// - `|s| < 1`: `ln(1 + 2 sinh²(s/2)) - s²/2` (`cosh s - 1` without cancellation; the
///   subtraction then costs a relative `6ε/s²`, at most 1.3e-11);
/// - otherwise `|s| + ln(1 + e^{-2|s|}) - ln 2 - s²/2`, which does not overflow, with an
///   absolute error of a few `ε s²`, against a value of size at least `0.07 s²`.
fn deflated_ln_cosh(s: Real) -> Real {
    let (a, s2) = (s.abs(), s * s);
    if a < 1e-2 {
        s2 * s2 * (-1.0 / 12.0 + s2 * (1.0 / 45.0 - s2 * 17.0 / 2520.0))
    } else if a < 1.0 {
        let sh = libm::sinh(0.5 * s);
        libm::log1p(2.0 * sh * sh) - 0.5 * s2
    } else {
        a + libm::log1p(libm::exp(-2.0 * a)) - core::f64::consts::LN_2 - 0.5 * s2
    }
}

/// `d/ds (ln cosh s - s²/2) = tanh s - s`: the series `-s³/3 + 2s⁵/15 - 17 s⁷/315` below
/// `|s| = 1e-2` (next term `62 s⁹/2835`, below 7e-14 of the first), else `tanh s - s`,
/// whose cancellation costs a relative `3ε/s²` at most (7e-12).
fn deflated_ln_cosh_d1(s: Real) -> Real {
    let s2 = s * s;
    if s.abs() < 1e-2 {
        s * s2 * (-1.0 / 3.0 + s2 * (2.0 / 15.0 - s2 * 17.0 / 315.0))
    } else {
        libm::tanh(s) - s
    }
}

/// The features `h_j(x) = ū_j² (ln cosh s_j - s_j²/2)`, `s_j = K_j x / ū_j` (module docs), for
/// a gain `K` (`m x n`) and bounds `ū` (length `m`).
#[derive(Clone, Debug, PartialEq)]
pub struct SaturationFeatures {
    n: usize,
    /// `K` row-major `m x n`.
    gain: Vec<Real>,
    /// `ū` (length `m`).
    bounds: Vec<Real>,
}

impl SaturationFeatures {
    /// Features for the gain `gain` (row-major `m x n`, `m = bounds.len()`) and the bounds
    /// `bounds`. Rejects `n = 0`, no channel, a gain of another size, a non-finite gain entry
    /// and a bound that is not a finite, positive normal number (an unbounded channel has no
    /// saturation to describe: leave it out).
    pub fn new(n: usize, gain: &[Real], bounds: &[Real]) -> Result<Self, BasisError> {
        if n == 0 {
            return Err(BasisError::ZeroDim);
        }
        if bounds.is_empty() {
            return Err(BasisError::NoTerms);
        }
        if gain.len() != n * bounds.len() {
            return Err(BasisError::Dimension {
                what: "saturation gain",
                got: gain.len(),
                expected: n * bounds.len(),
            });
        }
        if let Some(index) = gain.iter().position(|g| !g.is_finite()) {
            return Err(BasisError::NonFiniteParameter {
                what: "saturation gain",
                index,
            });
        }
        if let Some(index) = bounds
            .iter()
            .position(|b| !(b.is_finite() && *b >= Real::MIN_POSITIVE))
        {
            return Err(BasisError::SaturationBound { index });
        }
        Ok(Self {
            n,
            gain: gain.to_vec(),
            bounds: bounds.to_vec(),
        })
    }

    /// The gain `K`, row-major `m x n`.
    pub fn gain(&self) -> &[Real] {
        &self.gain
    }

    /// The bounds `ū`.
    pub fn bounds(&self) -> &[Real] {
        &self.bounds
    }

    /// `s_j = K_j x / ū_j`.
    fn s(&self, j: usize, x: &[Real]) -> Real {
        dot(&self.gain[j * self.n..(j + 1) * self.n], x) / self.bounds[j]
    }

    /// Adds `Σ_j w_j ∇²h_j(x)` to `out` (row-major `n x n`): `∇²h_j = -tanh²(s_j) K_jᵀK_j`,
    /// since `d²/ds² (ln cosh s - s²/2) = -tanh² s` and `∂s_j/∂x = K_j/ū_j`. Each entry adds
    /// `c_j (K_ji K_jl)`, so the result is exactly symmetric.
    pub fn hessian_add(&self, x: &[Real], w: &[Real], out: &mut [Real]) {
        let n = self.n;
        let x = &x[..n];
        for (j, &wj) in w.iter().enumerate().take(self.bounds.len()) {
            let t = libm::tanh(self.s(j, x));
            let c = -wj * t * t;
            let k = &self.gain[j * n..(j + 1) * n];
            for (row, &ki) in out[..n * n].chunks_exact_mut(n).zip(k) {
                for (o, &kl) in row.iter_mut().zip(k) {
                    *o += c * (ki * kl);
                }
            }
        }
    }
}

impl Basis for SaturationFeatures {
    fn dim(&self) -> usize {
        self.n
    }

    fn len(&self) -> usize {
        self.bounds.len()
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let x = &x[..self.n];
        for (j, (p, &ub)) in phi.iter_mut().zip(&self.bounds).enumerate() {
            *p = ub * ub * deflated_ln_cosh(self.s(j, x));
        }
    }

    /// `∇h_j = ū_j (tanh s_j - s_j) K_j`.
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let n = self.n;
        let x = &x[..n];
        for (j, (row, &ub)) in jac.chunks_exact_mut(n).zip(&self.bounds).enumerate() {
            let c = ub * deflated_ln_cosh_d1(self.s(j, x));
            for (o, &k) in row.iter_mut().zip(&self.gain[j * n..(j + 1) * n]) {
                *o = c * k;
            }
        }
    }

    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        if i < self.bounds.len() {
            write!(out, "sat{}", i + 1)
        } else {
            Err(core::fmt::Error)
        }
    }

    fn scratch_len(&self) -> usize {
        0
    }

    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        let n = self.n;
        let (x, out) = (&x[..n], &mut out[..n]);
        out.fill(0.0);
        for (j, (&wj, &ub)) in w.iter().zip(&self.bounds).enumerate() {
            let c = wj * ub * deflated_ln_cosh_d1(self.s(j, x));
            for (o, &k) in out.iter_mut().zip(&self.gain[j * n..(j + 1) * n]) {
                *o += c * k;
            }
        }
    }

    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        let n = self.n;
        let (x, v) = (&x[..n], &v[..n]);
        for (j, (o, &ub)) in out.iter_mut().zip(&self.bounds).enumerate() {
            let k = &self.gain[j * n..(j + 1) * n];
            *o = ub * deflated_ln_cosh_d1(self.s(j, x)) * dot(k, v);
        }
    }
}
