//! The tilt limit as part of the game: a state cost `Q(e) = q eᵀe + B(e)` (the `Q(e)` of the
//! cost functional, eq. 14, and of the HJI equation, eq. 22) whose barrier `B` grows without
//! bound as the roll or pitch error approaches the tilt limit.
//!
//! **Form and source.** The barrier Lyapunov function of Tee, Ge and Tay ("Barrier Lyapunov
//! Functions for the control of output-constrained nonlinear systems", Automatica 45(4),
//! 2009, eq. 9) is `½ ln(k² / (k² - a²))` for a constrained coordinate `a`, `|a| < k`. Its
//! Taylor series starts with `a² / (2k²)`: used as a state cost it would add `1/k²` to the
//! Hessian of `Q` at the reference and so move the hover value away from the GARE solution
//! with `Q = q I` (the local answer the learner is measured against, eq. 22 linearized).
//! Here the quadratic term is removed: with `s = a² / k²`,
//!
//! ```text
//!   b(a) = ρ (ln(k² / (k² - a²)) - a²/k²) = ρ (-ln(1 - s) - s) = ρ (s²/2 + s³/3 + …)
//! ```
//!
//! which is non-negative, even, increasing in `|a|` (`db/ds = ρ s / (1 - s) >= 0`), flat to
//! fourth order at `a = 0` (so the hover GARE `P` of `Q = q I` is still the Hessian of the
//! value at `e = 0` divided by two) and infinite at `|a| = k`. `B(e) = b(e_θ) + b(e_φ)` acts
//! on the pitch and roll *errors* (state indices 4 and 5); at hover, and to 0.3° on the
//! paper's circle, those are the vehicle's pitch and roll.
//!
//! Outside the limit (`|a| >= k`) the cost is `+∞`: the constrained game has no finite value
//! there.
//!
//! The position part of `q eᵀe` may saturate far out ([`PositionCost`], the pseudo-Huber
//! function per axis, quadratic to second order): `Q(e) = q (Σ_ξ h_c(e_ξ) + Σ_rest e_i²) +
//! B(e)`, the paper's `q eᵀe + B(e)` when every width is infinite (the default). Everything
//! here is allocation-free and `no_std`.

use saddle_core::check::{self, FieldError};
use saddle_core::learner::StateCost;
use saddle_core::math::Real;

use super::position_cost::{pseudo_huber, PositionCost};
use super::shaping::tilt_out_of_range;
use crate::dynamics::state;
use crate::flatness::DEFAULT_MAX_TILT;

/// `Q(e) = q eᵀe + ρ Σ_{a ∈ {e_θ, e_φ}} (-ln(1 - a²/k²) - a²/k²)`, with the position part
/// of `eᵀe` through [`PositionCost`] (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltBarrierCost {
    /// Quadratic weight `q` of `q eᵀe` (the paper's `Q = I` is `q = 1`).
    pub q: Real,
    /// Barrier weight `ρ >= 0` (`0` switches the barrier off).
    pub rho: Real,
    /// Tilt limit `k` (rad) on the roll and pitch errors, in `(0, π/2)`.
    pub limit: Real,
    /// The position part of `eᵀe` ([`PositionCost::QUADRATIC`]: the paper's `e_ξᵀe_ξ`).
    pub position: PositionCost,
}

impl TiltBarrierCost {
    /// Default barrier weight `ρ = 10`: at 36° (90 % of the limit) the barrier adds
    /// `10 (-ln(0.19) - 0.81) = 8.5`, the quadratic cost of a 2.9 m position error, so the
    /// value separates tilts near the limit from the envelope's typical errors; at 20° it
    /// adds 0.38 (negligible, the hover game is unchanged).
    pub const DEFAULT_RHO: Real = 10.0;

    /// `q I` plus the barrier at `limit` with weight `rho`; rejects `q <= 0` (or subnormal),
    /// `rho < 0`, a non-finite value and a limit outside `(0, π/2)`, naming the argument
    /// (`q`, `rho`, `limit`).
    pub fn new(q: Real, rho: Real, limit: Real) -> Result<Self, FieldError> {
        check::positive("q", q)?;
        check::non_negative("rho", rho)?;
        if !(limit > 0.0 && limit < core::f64::consts::FRAC_PI_2) {
            return Err(tilt_out_of_range("limit", limit));
        }
        Ok(Self {
            q,
            rho,
            limit,
            position: PositionCost::QUADRATIC,
        })
    }

    /// The same cost with the position part of `eᵀe` through `position`.
    pub fn with_position(self, position: PositionCost) -> Self {
        Self { position, ..self }
    }

    /// The paper's `Q = I₁₂` with the barrier at the 40° tilt limit
    /// ([`DEFAULT_MAX_TILT`]) and weight [`Self::DEFAULT_RHO`].
    pub fn paper() -> Self {
        Self {
            q: 1.0,
            rho: Self::DEFAULT_RHO,
            limit: DEFAULT_MAX_TILT,
            position: PositionCost::QUADRATIC,
        }
    }

    /// The one-angle barrier `b(a)` (module docs); `+∞` at and beyond the limit.
    pub fn barrier(&self, a: Real) -> Real {
        let s = (a / self.limit) * (a / self.limit);
        if s >= 1.0 {
            return Real::INFINITY;
        }
        // -ln(1 - s) - s by ln_1p for accuracy near 0 (where it is s²/2 + …).
        self.rho * (-libm::log1p(-s) - s)
    }

    /// `db/da = ρ (2a/k²) s / (1 - s)`; `±∞` at and beyond the limit.
    pub fn barrier_derivative(&self, a: Real) -> Real {
        let k2 = self.limit * self.limit;
        let s = a * a / k2;
        if s >= 1.0 {
            return libm::copysign(Real::INFINITY, a);
        }
        self.rho * (2.0 * a / k2) * s / (1.0 - s)
    }

    /// `B(e) = b(e_θ) + b(e_φ)` for the 12-state error (extra states are ignored).
    pub fn barrier_of(&self, e: &[Real]) -> Real {
        self.barrier(e[state::THETA]) + self.barrier(e[state::PHI])
    }

    /// `∇Q(e) = q (h_c'(e_ξ), 2 e_rest) + ∇B(e)` into `out` (length `e.len()`), for
    /// pre-trainings whose loss differentiates the HJI residual (eq. 22) in `e`.
    pub fn gradient(&self, e: &[Real], out: &mut [Real]) {
        for (o, v) in out.iter_mut().zip(e) {
            *o = 2.0 * v;
        }
        self.position.gradient(e, out);
        for o in out.iter_mut() {
            *o *= self.q;
        }
        for i in [state::THETA, state::PHI] {
            out[i] += self.barrier_derivative(e[i]);
        }
    }
}

impl StateCost for TiltBarrierCost {
    /// `q eᵀe + B(e)` (eq. 14's state cost with the tilt constraint), the position part of
    /// `eᵀe` through [`PositionCost`].
    fn q(&self, x: &[Real]) -> Real {
        // One running sum in the states' order (the quadratic case then has the bits of
        // `Σ e_i²`).
        let mut sum = 0.0;
        for (i, v) in x.iter().enumerate() {
            sum += if i < 3 {
                pseudo_huber(*v, self.position.widths[i])
            } else {
                v * v
            };
        }
        self.q * sum + self.barrier_of(x)
    }
}
