//! A position cost that saturates far from the reference: the `q e_ξᵀe_ξ` part of the
//! state cost `Q(e)` (eq. 14) replaced, per axis, by the pseudo-Huber function
//!
//! ```text
//!   h_c(x) = 2c² (√(1 + (x/c)²) - 1) = 2x² / (√(1 + (x/c)²) + 1)
//! ```
//!
//! (Charbonnier et al., ICIP 1994; Hartley and Zisserman, *Multiple View Geometry*, 2nd ed.,
//! App. 6.8), which is `x² - x⁴/(4c²) + O(x⁶)` near 0 and `2c|x| - 2c² + O(1/|x|)` far out.
//!
//! **Why.** With the paper's quadratic position cost a 25 m error costs 625 per second, so
//! a transfer flown at a bounded speed `v` from `d` m away costs about `q d³/(3v)`, and the
//! game's saddle point in the large asks for inputs that grow with the distance: the value
//! there is mostly how fast the transfer is flown, which a critic whose gradient is bounded
//! far out (saturated coordinates, `saddle_core::basis::SaturatedCoordinates`) does not
//! represent (DESIGN.md §13). With `h_c` the cost rate is linear in the distance beyond `c`
//! and the same transfer costs about `q c d²/v`: an order lower in the distance, so that a
//! bounded-gradient value and its greedy pair can agree. The second-order term is unchanged
//! (`h_c''(0) = 2`), so the hover GARE `P` of `Q = q I` is still the value's Hessian at
//! `e = 0` divided by two.
//!
//! `c = ∞` is the quadratic `x²` (the second form of `h_c` evaluates it exactly). Everything
//! here is `no_std` and allocation-free.

use alloc::format;

use saddle_core::check::{self, FieldError};
use saddle_core::math::Real;

/// Per-axis pseudo-Huber widths `c` (m) of the position error `[x, y, z]`; `∞` leaves an axis
/// quadratic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionCost {
    /// Widths `c > 0` of `h_c` on `e_x`, `e_y`, `e_z` (m); `∞`: `x²`.
    pub widths: [Real; 3],
}

impl PositionCost {
    /// The paper's quadratic position cost (every width infinite).
    pub const QUADRATIC: Self = Self {
        widths: [Real::INFINITY; 3],
    };

    /// The widths `c`; each must be `> 0` and normal, or `∞`, or the error names `widths[i]`.
    pub fn new(widths: [Real; 3]) -> Result<Self, FieldError> {
        Self::named(widths, "widths")
    }

    /// [`Self::new`] with the error naming `key[i]`, for a reader that knows where the widths
    /// were set (`controller.position_cost`, `game.position_cost`, …).
    pub fn named(widths: [Real; 3], key: &str) -> Result<Self, FieldError> {
        for (i, &c) in widths.iter().enumerate() {
            let entry = format!("{key}[{i}]");
            check::positive_bound(&entry, c)?;
            if c.is_finite() {
                check::positive(&entry, c)?;
            }
        }
        Ok(Self { widths })
    }

    /// Whether every axis is quadratic.
    pub fn is_quadratic(&self) -> bool {
        self.widths.iter().all(|c| c.is_infinite())
    }

    /// `h_{c_i}'(e_i)` for the three position entries, into `out[..3]`.
    pub fn gradient(&self, e: &[Real], out: &mut [Real]) {
        for i in 0..3 {
            out[i] = pseudo_huber_derivative(e[i], self.widths[i]);
        }
    }
}

/// `h_c(x) = 2x² / (√(1 + (x/c)²) + 1)` (module docs): exact at `c = ∞` (`x²`) and free of
/// the cancellation of `√(1 + s²) - 1` for small `|x/c|`.
pub fn pseudo_huber(x: Real, c: Real) -> Real {
    let s = x / c;
    2.0 * x * x / (libm::sqrt(1.0 + s * s) + 1.0)
}

/// `h_c'(x) = 2x / √(1 + (x/c)²)`; `2x` at `c = ∞`, bounded by `2c` in `|x|`.
pub fn pseudo_huber_derivative(x: Real, c: Real) -> Real {
    let s = x / c;
    2.0 * x / libm::sqrt(1.0 + s * s)
}
