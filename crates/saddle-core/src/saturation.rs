//! Input saturation `sat(·)` and the non-quadratic input cost `R_s` of eq. (16).
//!
//! Each operator channel `i` has a symmetric bound `ūᵢ > 0` (or none):
//!
//! ```text
//!   sat(v)ᵢ   = ūᵢ tanh(vᵢ / ūᵢ)              maps ℝ onto (-ūᵢ, ūᵢ)
//!   sat⁻¹(u)ᵢ = ūᵢ artanh(uᵢ / ūᵢ)            defined on |uᵢ| < ūᵢ
//!   R_s(u)    = 2 ∫₀ᵘ sat⁻¹(v)ᵀ R dv           eq. (16)
//! ```
//!
//! For a bounded channel with weight `r = R_ii` the integral has the closed form
//!
//! ```text
//!   2 r ū [ u artanh(u/ū) + (ū/2) ln(1 - u²/ū²) ] = r ū² [ (1+z) ln(1+z) + (1-z) ln(1-z) ],  z = u/ū
//! ```
//!
//! and an unbounded channel (`ū = ∞`, `sat = id`) contributes the quadratic `r u²`.
//!
//! **Why `R` must be diagonal across bounded channels.** Eq. (16) is a line integral of the
//! vector field `F(v) = 2 R sat⁻¹(v)`. It is path-independent (so that `R_s` is a function of
//! `u` at all) only if the Jacobian `2 R diag(sat⁻¹'(v))` is symmetric for every `v`, i.e.
//! `R_ij sat⁻¹'_j(v_j) = R_ji sat⁻¹'_i(v_i)`. With a nonlinear `sat⁻¹` this forces
//! `R_ij = 0` whenever `i ≠ j` and at least one of the two channels is bounded; couplings among
//! unbounded channels are fine (there `sat⁻¹' = 1`). [`SaturatedCost::new`] enforces exactly
//! this rule and reports a typed error otherwise.
//!
//! The minimiser of `gᵀ∇V · u + R_s(u)` is the greedy policy of eq. (20),
//! `u* = -sat(½ R⁻¹ gᵀ∇V)`, because `∂R_s/∂u = 2 R sat⁻¹(u)` ([`SaturatedCost::greedy`]).

use alloc::vec::Vec;

use crate::math::{DMatrix, Real};

/// Misuse of the saturation or cost constructors (bad input, never a numerical outcome).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SaturationError {
    /// A bound `ūᵢ` is not strictly positive (or is NaN). Use `Real::INFINITY` for "unbounded".
    #[error("saturation bound ubar[{channel}] = {value} must be > 0 (use +inf for an unbounded channel)")]
    BadBound {
        /// Channel index.
        channel: usize,
        /// The offending value.
        value: Real,
    },
    /// `R` has the wrong shape.
    #[error("input weight R is {rows}x{cols}, expected {m}x{m} (one row per saturation channel)")]
    Shape {
        /// Rows of `R`.
        rows: usize,
        /// Columns of `R`.
        cols: usize,
        /// Number of channels.
        m: usize,
    },
    /// `R` contains a non-finite entry.
    #[error("input weight R[({row}, {col})] = {value} is not finite")]
    NonFinite {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The offending value.
        value: Real,
    },
    /// `R` is not symmetric.
    #[error("input weight R is not symmetric: R[({row}, {col})] != R[({col}, {row})]")]
    NotSymmetric {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
    },
    /// `R` is not positive definite.
    #[error("input weight R is not positive definite (Cholesky failed)")]
    NotPositiveDefinite,
    /// `R` couples a bounded channel with another channel: eq. (16) would be path-dependent.
    #[error(
        "input weight R[({row}, {col})] = {value} couples a bounded channel; eq. (16) is only \
         path-independent when R is diagonal across bounded channels"
    )]
    CouplesBoundedChannel {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The offending value.
        value: Real,
    },
    /// A value passed to [`Saturation::inverse`] lies outside the open box `|uᵢ| < ūᵢ`.
    #[error("u[{channel}] = {value} is outside the open saturation interval (-{bound}, {bound})")]
    OutOfRange {
        /// Channel index.
        channel: usize,
        /// The offending value.
        value: Real,
        /// The channel's bound.
        bound: Real,
    },
}

/// Element-wise tanh saturation with per-channel symmetric bounds.
///
/// A bound of `Real::INFINITY` marks an unbounded channel (`sat = id` there).
#[derive(Clone, Debug, PartialEq)]
pub struct Saturation {
    ubar: Vec<Real>,
}

impl Saturation {
    /// Builds a saturation from the per-channel bounds `ūᵢ` (each `> 0`, `+inf` = unbounded).
    pub fn new(ubar: &[Real]) -> Result<Self, SaturationError> {
        for (channel, &value) in ubar.iter().enumerate() {
            // Rejects NaN too.
            if value.is_nan() || value <= 0.0 {
                return Err(SaturationError::BadBound { channel, value });
            }
        }
        Ok(Self {
            ubar: ubar.to_vec(),
        })
    }

    /// `m` unbounded channels: `sat = id` and `R_s(u) = uᵀ R u`.
    pub fn unbounded(m: usize) -> Self {
        Self {
            ubar: alloc::vec![Real::INFINITY; m],
        }
    }

    /// Number of channels `m`.
    pub fn len(&self) -> usize {
        self.ubar.len()
    }

    /// True when there are no channels.
    pub fn is_empty(&self) -> bool {
        self.ubar.is_empty()
    }

    /// The bounds `ūᵢ` (`+inf` for unbounded channels).
    pub fn bounds(&self) -> &[Real] {
        &self.ubar
    }

    /// True when channel `i` is bounded.
    pub fn is_bounded(&self, i: usize) -> bool {
        self.ubar[i].is_finite()
    }

    /// Scalar saturation of channel `i`: `ūᵢ tanh(v/ūᵢ)`.
    #[inline]
    pub fn sat_channel(&self, i: usize, v: Real) -> Real {
        let ub = self.ubar[i];
        if ub.is_finite() {
            ub * libm::tanh(v / ub)
        } else {
            v
        }
    }

    /// Derivative of channel `i`'s saturation, `d sat/dv = 1 - tanh²(v/ūᵢ)` (in `(0, 1]`).
    #[inline]
    pub fn sat_derivative_channel(&self, i: usize, v: Real) -> Real {
        let ub = self.ubar[i];
        if ub.is_finite() {
            let t = libm::tanh(v / ub);
            1.0 - t * t
        } else {
            1.0
        }
    }

    /// Scalar inverse of channel `i`: `ūᵢ artanh(u/ūᵢ)`; `±inf` at `|u| = ūᵢ`, NaN beyond.
    #[inline]
    pub fn inverse_channel(&self, i: usize, u: Real) -> Real {
        let ub = self.ubar[i];
        if ub.is_finite() {
            ub * libm::atanh(u / ub)
        } else {
            u
        }
    }

    /// Writes `sat(v)` into `out` (both of length `m`).
    pub fn apply(&self, v: &[Real], out: &mut [Real]) {
        for (i, (o, &vi)) in out.iter_mut().zip(v).enumerate().take(self.len()) {
            *o = self.sat_channel(i, vi);
        }
    }

    /// Saturates `v` in place.
    pub fn apply_in_place(&self, v: &mut [Real]) {
        for (i, vi) in v.iter_mut().enumerate().take(self.len()) {
            *vi = self.sat_channel(i, *vi);
        }
    }

    /// Writes `sat⁻¹(u)` into `out`; a typed error names the first channel with `|uᵢ| >= ūᵢ`.
    pub fn inverse(&self, u: &[Real], out: &mut [Real]) -> Result<(), SaturationError> {
        for (i, (o, &ui)) in out.iter_mut().zip(u).enumerate().take(self.len()) {
            let bound = self.ubar[i];
            // NaN fails too.
            if ui.is_nan() || ui.abs() >= bound {
                return Err(SaturationError::OutOfRange {
                    channel: i,
                    value: ui,
                    bound,
                });
            }
            *o = self.inverse_channel(i, ui);
        }
        Ok(())
    }
}

/// `f(z) = (1+z) ln(1+z) + (1-z) ln(1-z)` for `|z| <= 1`, so that a bounded channel's
/// `R_s = r ū² f(u/ū)`.
///
/// Near `z = 0` the two logarithms cancel to `O(z²)` (relative error `eps/|z|` if evaluated
/// directly), so small `|z|` uses the series `f(z) = Σ_{k>=1} z^{2k} / (k (2k-1))`. For
/// `|z| < 1/4` the terms shrink by at least `z² < 1/16` and are summed until they stop
/// changing the sum. Near `|z| = 1`, `log1p` keeps `ln(1 ± z)` accurate and the `(1-|z|) ln`
/// factor tends to 0, giving the finite limit `f(±1) = 2 ln 2`.
fn log_cost_shape(z: Real) -> Real {
    let a = z.abs();
    if a < 0.25 {
        let z2 = z * z;
        let mut term = z2; // z^{2k}
        let mut sum = 0.0;
        let mut k = 1.0;
        loop {
            let add = term / (k * (2.0 * k - 1.0));
            let next = sum + add;
            if next == sum {
                break;
            }
            sum = next;
            term *= z2;
            k += 1.0;
        }
        sum
    } else if a < 1.0 {
        (1.0 + a) * libm::log1p(a) + (1.0 - a) * libm::log1p(-a)
    } else if a == 1.0 {
        // (1 - a) ln(1 - a) -> 0.
        2.0 * core::f64::consts::LN_2
    } else {
        // NaN (|z| > 1 is screened by the caller).
        Real::NAN
    }
}

/// The non-quadratic input cost `R_s(u)` of eq. (16) with its gradient and greedy policy (20).
///
/// Construction validates `R` (square, finite, symmetric, positive definite, diagonal across
/// bounded channels) and stores `R⁻¹`, so the evaluation methods never allocate.
///
/// ```
/// use saddle_core::saturation::{SaturatedCost, Saturation};
///
/// // Two channels: |u1| < 2, u2 unbounded; R = diag(1, 3).
/// let sat = Saturation::new(&[2.0, f64::INFINITY]).unwrap();
/// let cost = SaturatedCost::diagonal(sat, &[1.0, 3.0]).unwrap();
/// // Near zero R_s is the quadratic uᵀRu (plus r u⁴ / (6 ū²) on bounded channels).
/// let small = cost.cost(&[1e-3, 1e-3]);
/// assert!((small - 4e-6 - 1e-12 / 24.0).abs() < 1e-18);
/// // The greedy policy (20) respects the bound however large gᵀ∇V is.
/// let mut u = [0.0; 2];
/// cost.greedy(&[1e6, 6.0], &mut u);
/// // (tanh rounds to 1 for arguments above ~19, so u1 lands exactly on the bound.)
/// assert!(u[0] >= -2.0 && u[0] < -1.999);
/// // ... where R_s is still finite: 2 ln 2 · r ū² on that channel.
/// assert!(cost.cost(&u).is_finite());
/// assert!((u[1] + 1.0).abs() < 1e-15); // -½ · 6 / 3
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct SaturatedCost {
    sat: Saturation,
    r: DMatrix<Real>,
    r_inv: DMatrix<Real>,
}

// Index loops mirror the matrix formulas (R_ij, R⁻¹_ij) more clearly than iterator chains.
#[allow(clippy::needless_range_loop)]
impl SaturatedCost {
    /// Validates `R` against the saturation channels (see the module docs for the rule).
    pub fn new(sat: Saturation, r: DMatrix<Real>) -> Result<Self, SaturationError> {
        let m = sat.len();
        if r.nrows() != m || r.ncols() != m {
            return Err(SaturationError::Shape {
                rows: r.nrows(),
                cols: r.ncols(),
                m,
            });
        }
        for col in 0..m {
            for row in 0..m {
                let value = r[(row, col)];
                if !value.is_finite() {
                    return Err(SaturationError::NonFinite { row, col, value });
                }
            }
        }
        for col in 0..m {
            for row in (col + 1)..m {
                let (a, b) = (r[(row, col)], r[(col, row)]);
                // Symmetric up to rounding of the user's input (relative 1e-12).
                if (a - b).abs() > 1e-12 * a.abs().max(b.abs()) {
                    return Err(SaturationError::NotSymmetric { row, col });
                }
                if a != 0.0 && (sat.is_bounded(row) || sat.is_bounded(col)) {
                    return Err(SaturationError::CouplesBoundedChannel { row, col, value: a });
                }
            }
        }
        let r = (&r + r.transpose()) * 0.5;
        let chol = r
            .clone()
            .cholesky()
            .ok_or(SaturationError::NotPositiveDefinite)?;
        let r_inv = chol.inverse();
        Ok(Self { sat, r, r_inv })
    }

    /// Diagonal `R = diag(r)`; the common case (the paper's `R = I`).
    pub fn diagonal(sat: Saturation, r: &[Real]) -> Result<Self, SaturationError> {
        let m = r.len();
        let rm = DMatrix::from_fn(m, m, |i, j| if i == j { r[i] } else { 0.0 });
        Self::new(sat, rm)
    }

    /// The saturation.
    pub fn saturation(&self) -> &Saturation {
        &self.sat
    }

    /// The input weight `R` (symmetrised).
    pub fn r(&self) -> &DMatrix<Real> {
        &self.r
    }

    /// Number of channels `m`.
    pub fn len(&self) -> usize {
        self.sat.len()
    }

    /// True when there are no channels.
    pub fn is_empty(&self) -> bool {
        self.sat.is_empty()
    }

    /// `R_s(u)` of eq. (16); `+inf` when some bounded `|uᵢ| > ūᵢ` (outside the domain).
    ///
    /// At `|uᵢ| = ūᵢ` the integral is finite, `2 ln 2 · rᵢ ūᵢ²`, and that value is returned;
    /// the gradient is infinite there. This matters in practice: `ū tanh(v/ū)` rounds to
    /// exactly `±ū` once `|v| > ~19 ū`, so a saturated policy does produce boundary values,
    /// and the running cost (14) must stay finite for them. NaN input propagates.
    pub fn cost(&self, u: &[Real]) -> Real {
        let m = self.len();
        let mut total = 0.0;
        for i in 0..m {
            let ub = self.sat.ubar[i];
            let ui = u[i];
            if ub.is_finite() {
                let z = ui / ub;
                if z.abs() > 1.0 {
                    return Real::INFINITY;
                }
                total += self.r[(i, i)] * ub * ub * log_cost_shape(z);
            } else {
                // Quadratic block over the unbounded channels (R may couple them).
                let mut ri = self.r[(i, i)] * ui;
                for j in 0..m {
                    if j != i && !self.sat.is_bounded(j) {
                        ri += self.r[(i, j)] * u[j];
                    }
                }
                total += ui * ri;
            }
        }
        total
    }

    /// Writes `∂R_s/∂u = 2 R sat⁻¹(u)` into `out`; `±inf` entries at `|uᵢ| = ūᵢ`, NaN beyond.
    pub fn gradient(&self, u: &[Real], out: &mut [Real]) {
        let m = self.len();
        for i in 0..m {
            let s = self.sat.inverse_channel(i, u[i]);
            out[i] = if self.sat.is_bounded(i) {
                2.0 * self.r[(i, i)] * s
            } else {
                let mut acc = 0.0;
                for j in 0..m {
                    if !self.sat.is_bounded(j) {
                        acc += self.r[(i, j)] * u[j];
                    }
                }
                2.0 * acc
            };
        }
    }

    /// Greedy policy of eq. (20): `out = u* = -sat(½ R⁻¹ gtv)` where `gtv = g(x)ᵀ ∇V(x)`.
    ///
    /// It minimises `gtvᵀ u + R_s(u)` (the `u`-dependent part of the Hamiltonian (19)).
    pub fn greedy(&self, gtv: &[Real], out: &mut [Real]) {
        let m = self.len();
        for i in 0..m {
            let mut acc = 0.0;
            for j in 0..m {
                acc += self.r_inv[(i, j)] * gtv[j];
            }
            out[i] = -self.sat.sat_channel(i, 0.5 * acc);
        }
    }
}
