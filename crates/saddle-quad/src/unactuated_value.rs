//! A value term in the directions the quadrotor's inputs do not reach: one feature that
//! changes `V̂` far from the reference and leaves the critic's greedy pair as it is.
//!
//! The greedy operator (eq. 25) and adversary (eq. 24) read the critic only through `gᵀ∇V̂`
//! and `kᵀ∇V̂` (matched adversary, `k = g`). In the tracking-error system (eq. 13) the rows
//! of `g` for the position and attitude errors are zero (`ξ̇ = v`, `η̇ = W(η)Ω`), and in the
//! velocity rows only the thrust column is non-zero, `-R(η) e3 / m` (eq. 6): the thrust
//! accelerates along the body `z` axis `b = R(η) e3` alone. So a term
//!
//! ```text
//!   ψ(e) = ψ(e_ξ, e_η, u),      u = (I - b bᵀ) e_v,      b = R(η_ref + e_η) e3,
//! ```
//!
//! which reads the velocity error only across the thrust axis, has `∂ψ/∂e_v = (I - b bᵀ)
//! ∂ψ/∂u ⟂ b` and adds nothing to `gᵀ∇V̂`: `V̂ + ψ` has the same saddle pair as `V̂`. This
//! is exact about a reference of attitude `η_ref = (ψ_ref, 0, 0)` (hover, the game the
//! pre-training solves); about a tilted reference `b` is off by the reference's tilt (0.3°
//! on the paper's circle) and the pair moves by that much. It reaches further than
//! `saddle_core::basis::KinematicValue`, which reads the position and attitude alone: the
//! horizontal velocity is where a transfer is going.
//!
//! The form is a return model, linear in its coefficients and gated off about the reference:
//!
//! ```text
//!   ψ(e) = γ(s) Σ_k c_k f_k(e),   s = Σ_{i<6} (e_i/ℓ_i)² / δ²,   γ(s) = s²/(1 + s²),
//! ```
//!
//! with the [`UNACTUATED_FEATURES`] functions `f_k` of [`UnactuatedValue::regressors`]: per
//! axis `a(x)`, `x²`, `x² a(x)/L`, `x u`, `u²`, `x u a(x)/L`, `u a(u)`, `a(x) u²/L` (`x` the
//! axis's position error, `u` its velocity across the thrust, `a(x) = √(1 + x²) - 1`, smooth
//! and like `|x|` far out, `L` a length); in the attitude `1 - cos e_ψ`, its square, `e_θ²`,
//! `e_φ²`, `e_θ⁴`, `e_φ⁴`; and `a(ρ)`, `a(ρ) τ`, `τ |u|²` (`ρ = |e_ξ|`, `τ = e_θ² + e_φ²`),
//! after the constant. The sums over axes carry the additive structure of a return
//! (each axis is brought back on its own), which an exponential of a quadratic does not.
//! `γ = O(|e_ξ, e_η|⁴)` makes `ψ` flat to third order at the reference, so the Hessian of
//! `V̂ + ψ` there is `V̂`'s; far out `γ → 1`.
//!
//! Everything here is `no_std` and allocation-free; the gradient is analytic (tested against
//! central differences).

use saddle_core::basis::{is_kept_part, kept_part, mark_part, Basis, BasisError};
use saddle_core::math::{Real, Vector3};

use crate::dynamics::state;
use crate::kinematics::EulerTrig;

/// Number of features `f_k` (and coefficients): the constant, eight per axis, six in the
/// attitude and three joint ones.
pub const UNACTUATED_FEATURES: usize = 34;

/// A stored point's kept part: the mark, whether the rest is current, the 12-state key and
/// `∇ψ` there.
const KEPT_LEN: usize = 2 + 12 + 12;

/// The inputs of the features: the position errors, the velocity across the thrust, the
/// yaw, pitch and roll errors.
const INPUTS: usize = 9;
const X: usize = 0;
const U: usize = 3;
const YAW: usize = 6;
const PITCH: usize = 7;
const ROLL: usize = 8;

/// The one-feature basis `ψ(e)` of the module docs, on the 12-state error.
#[derive(Clone, Debug, PartialEq)]
pub struct UnactuatedValue {
    yaw: Real,
    scales: [Real; 6],
    gate: Real,
    length: Real,
    coefficients: [Real; UNACTUATED_FEATURES],
}

/// `a(x) = √(1 + x²) - 1` (written `x²/(√(1 + x²) + 1)`, free of cancellation) and `a'(x)`.
fn soft_abs(x: Real) -> (Real, Real) {
    let r = libm::sqrt(1.0 + x * x);
    (x * x / (r + 1.0), x / r)
}

/// A feature's value and its partials in the nine inputs.
type Feature = [Real; 1 + INPUTS];

impl UnactuatedValue {
    /// `ψ` about a reference of yaw `yaw` (rad, finite), gated by the kinematic scales
    /// `scales` (`ℓ`, each finite and `> 0`) and the radius `gate` (`δ`, finite and `> 0`, in
    /// scaled units), with length `length` (`L`, m, finite and `> 0`) and the
    /// [`UNACTUATED_FEATURES`] `coefficients` (finite).
    pub fn new(
        yaw: Real,
        scales: &[Real; 6],
        gate: Real,
        length: Real,
        coefficients: &[Real],
    ) -> Result<Self, BasisError> {
        if coefficients.len() != UNACTUATED_FEATURES {
            return Err(BasisError::Dimension {
                what: "the unactuated value's coefficients",
                got: coefficients.len(),
                expected: UNACTUATED_FEATURES,
            });
        }
        let bad = |v: Real| !v.is_finite() || v <= 0.0;
        if let Some(i) = scales.iter().position(|&v| bad(v)) {
            return Err(BasisError::KinematicParameter {
                what: "scale",
                index: i,
            });
        }
        for (what, v) in [("gate radius", gate), ("length", length)] {
            if bad(v) {
                return Err(BasisError::KinematicParameter { what, index: 0 });
            }
        }
        if !yaw.is_finite() {
            return Err(BasisError::KinematicParameter {
                what: "reference yaw",
                index: 0,
            });
        }
        if let Some(i) = coefficients.iter().position(|v| !v.is_finite()) {
            return Err(BasisError::KinematicParameter {
                what: "coefficient",
                index: i,
            });
        }
        let mut c = [0.0; UNACTUATED_FEATURES];
        c.copy_from_slice(coefficients);
        Ok(Self {
            yaw,
            scales: *scales,
            gate,
            length,
            coefficients: c,
        })
    }

    /// The reference yaw `ψ_ref` (rad).
    pub fn yaw(&self) -> Real {
        self.yaw
    }

    /// The gate's scales `ℓ` of the position and attitude errors.
    pub fn scales(&self) -> &[Real; 6] {
        &self.scales
    }

    /// The gate radius `δ`.
    pub fn gate(&self) -> Real {
        self.gate
    }

    /// The length `L` (m) of the cubic terms.
    pub fn length(&self) -> Real {
        self.length
    }

    /// The coefficients `c`.
    pub fn coefficients(&self) -> &[Real; UNACTUATED_FEATURES] {
        &self.coefficients
    }

    /// The features `f_k(e)` into `out` ([`UNACTUATED_FEATURES`] entries), so that `ψ` is the
    /// gate times their dot product with the coefficients (a fit of `ψ` is linear in them);
    /// returns the gate `γ(s)`.
    pub fn regressors(&self, e: &[Real], out: &mut [Real]) -> Real {
        let (f, _) = self.features(e);
        for (o, fk) in out[..UNACTUATED_FEATURES].iter_mut().zip(&f) {
            *o = fk[0];
        }
        self.gate_of(e).0
    }

    /// `γ(s)` and `dγ/ds`.
    fn gate_of(&self, e: &[Real]) -> (Real, Real) {
        let s = (0..6)
            .map(|i| (e[i] / self.scales[i]) * (e[i] / self.scales[i]))
            .sum::<Real>()
            / (self.gate * self.gate);
        let d = 1.0 + s * s;
        (s * s / d, 2.0 * s / (d * d))
    }

    /// Every feature with its partials in the nine inputs, and the map from those inputs'
    /// partials to the error's: `u = (I - b bᵀ) e_v` and the trig of the vehicle's attitude.
    fn features(&self, e: &[Real]) -> ([Feature; UNACTUATED_FEATURES], Across) {
        let across = Across::new(self.yaw, e);
        let u = across.u;
        let inv_l = 1.0 / self.length;
        let mut f = [[0.0; 1 + INPUTS]; UNACTUATED_FEATURES];
        f[0][0] = 1.0;
        let mut k = 1;
        for i in 0..3 {
            let (x, ui) = (e[state::POS + i], u[i]);
            let ((ax, dax), (au, dau)) = (soft_abs(x), soft_abs(ui));
            let (dx, du) = (1 + X + i, 1 + U + i);
            let rows: [(Real, Real, Real); 8] = [
                (ax, dax, 0.0),
                (x * x, 2.0 * x, 0.0),
                (
                    x * x * ax * inv_l,
                    (2.0 * x * ax + x * x * dax) * inv_l,
                    0.0,
                ),
                (x * ui, ui, x),
                (ui * ui, 0.0, 2.0 * ui),
                (
                    x * ui * ax * inv_l,
                    ui * (ax + x * dax) * inv_l,
                    x * ax * inv_l,
                ),
                (ui * au, 0.0, au + ui * dau),
                (
                    ax * ui * ui * inv_l,
                    dax * ui * ui * inv_l,
                    2.0 * ax * ui * inv_l,
                ),
            ];
            for (v, ddx, ddu) in rows {
                f[k][0] = v;
                f[k][dx] = ddx;
                f[k][du] = ddu;
                k += 1;
            }
        }
        let (ey, et, ep) = (e[state::PSI], e[state::THETA], e[state::PHI]);
        let (sy, cy) = libm::sincos(ey);
        let vy = 1.0 - cy;
        let attitude: [(Real, usize, Real); 6] = [
            (vy, YAW, sy),
            (vy * vy, YAW, 2.0 * vy * sy),
            (et * et, PITCH, 2.0 * et),
            (ep * ep, ROLL, 2.0 * ep),
            (et * et * et * et, PITCH, 4.0 * et * et * et),
            (ep * ep * ep * ep, ROLL, 4.0 * ep * ep * ep),
        ];
        for (v, j, d) in attitude {
            f[k][0] = v;
            f[k][1 + j] = d;
            k += 1;
        }
        let rho2: Real = (0..3).map(|i| e[state::POS + i] * e[state::POS + i]).sum();
        let r = libm::sqrt(1.0 + rho2);
        let arho = rho2 / (r + 1.0);
        let tau = et * et + ep * ep;
        let u2 = u.norm_squared();
        // a(ρ): ∂/∂x_i = x_i / √(1 + ρ²), smooth through ρ = 0.
        f[k][0] = arho;
        for i in 0..3 {
            f[k][1 + X + i] = e[state::POS + i] / r;
        }
        k += 1;
        f[k][0] = arho * tau;
        for i in 0..3 {
            f[k][1 + X + i] = tau * e[state::POS + i] / r;
        }
        f[k][1 + PITCH] = 2.0 * et * arho;
        f[k][1 + ROLL] = 2.0 * ep * arho;
        k += 1;
        f[k][0] = tau * u2;
        f[k][1 + PITCH] = 2.0 * et * u2;
        f[k][1 + ROLL] = 2.0 * ep * u2;
        for i in 0..3 {
            f[k][1 + U + i] = 2.0 * tau * u[i];
        }
        debug_assert_eq!(k + 1, UNACTUATED_FEATURES);
        (f, across)
    }

    /// `∇ψ(e)`, from a marked stored point's scratch ([`Basis::mark_kept`]) when it holds the
    /// same `e` (every bit), else computed (and kept, when marked). The kept gradient is the
    /// computed one, so the products agree bit for bit.
    fn gradient_kept(&self, e: &[Real], scratch: &mut [Real]) -> [Real; 12] {
        if !is_kept_part(scratch, KEPT_LEN) {
            return self.value_and_gradient(e).1;
        }
        let (kept, current) = kept_part(scratch, &e[..12], 12);
        if !current {
            kept.copy_from_slice(&self.value_and_gradient(e).1);
        }
        let mut grad = [0.0; 12];
        grad.copy_from_slice(kept);
        grad
    }

    /// `ψ(e)` and `∇ψ(e)` (12 entries).
    pub fn value_and_gradient(&self, e: &[Real]) -> (Real, [Real; 12]) {
        let (f, across) = self.features(e);
        let (g, dg) = self.gate_of(e);
        // F = Σ c_k f_k and its partials in the nine inputs.
        let mut sum = [0.0; 1 + INPUTS];
        for (c, fk) in self.coefficients.iter().zip(&f) {
            for (s, v) in sum.iter_mut().zip(fk) {
                *s += c * v;
            }
        }
        let big_f = sum[0];
        let d = &sum[1..];
        let mut grad = [0.0; 12];
        grad[state::POS..state::POS + 3].copy_from_slice(&d[X..X + 3]);
        grad[state::PSI] = d[YAW];
        grad[state::THETA] = d[PITCH];
        grad[state::PHI] = d[ROLL];
        // Through u = (I - b bᵀ) e_v: ∂/∂e_v = (I - b bᵀ) ∂F/∂u, and ∂u/∂η_j = -(∂_j b (bᵀ e_v)
        // + b (∂_j bᵀ e_v)).
        let du = Vector3::new(d[U], d[U + 1], d[U + 2]);
        let b = across.b;
        let dv = du - b * b.dot(&du);
        for i in 0..3 {
            grad[state::VEL + i] = dv[i];
        }
        let (bv, bdu) = (b.dot(&across.v), b.dot(&du));
        for (j, idx) in [state::PSI, state::THETA, state::PHI]
            .into_iter()
            .enumerate()
        {
            let db = across.db.column(j);
            grad[idx] -= db.dot(&du) * bv + bdu * db.dot(&across.v);
        }
        // The gate: ∂s/∂e_i = 2 e_i / (ℓ_i² δ²).
        let ds = 2.0 / (self.gate * self.gate);
        for (i, gi) in grad.iter_mut().enumerate() {
            *gi *= g;
            if i < 6 {
                *gi += dg * ds * e[i] / (self.scales[i] * self.scales[i]) * big_f;
            }
        }
        (g * big_f, grad)
    }
}

/// The velocity error across the thrust axis at the vehicle's attitude `η_ref + e_η`.
struct Across {
    /// `e_v`.
    v: Vector3<Real>,
    /// The body `z` axis `b`.
    b: Vector3<Real>,
    /// `∂b/∂(ψ, θ, φ)` as columns.
    db: saddle_core::math::Matrix3<Real>,
    /// `u = (I - b bᵀ) e_v`.
    u: Vector3<Real>,
}

impl Across {
    fn new(yaw: Real, e: &[Real]) -> Self {
        let eta = Vector3::new(yaw + e[state::PSI], e[state::THETA], e[state::PHI]);
        let trig = EulerTrig::new(&eta);
        let b = trig.body_z();
        let v = Vector3::new(e[state::VEL], e[state::VEL + 1], e[state::VEL + 2]);
        Self {
            v,
            b,
            db: trig.body_z_jacobian(),
            u: v - b * b.dot(&v),
        }
    }
}

impl Basis for UnactuatedValue {
    fn dim(&self) -> usize {
        12
    }

    fn len(&self) -> usize {
        1
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let (f, _) = self.features(x);
        let sum: Real = self
            .coefficients
            .iter()
            .zip(&f)
            .map(|(c, fk)| c * fk[0])
            .sum();
        phi[0] = self.gate_of(x).0 * sum;
    }

    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        jac[..12].copy_from_slice(&self.value_and_gradient(x).1);
    }

    fn write_name(&self, _i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        out.write_str("unactuated_value")
    }

    /// None: the products work on stack arrays.
    fn scratch_len(&self) -> usize {
        0
    }

    /// The mark, whether the rest is current, the state and `∇ψ` there: at a stored point
    /// the products then need no features.
    fn kept_scratch_len(&self) -> usize {
        KEPT_LEN
    }

    fn mark_kept(&self, scratch: &mut [Real]) {
        mark_part(scratch);
    }

    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let grad = self.gradient_kept(x, scratch);
        for (o, g) in out[..12].iter_mut().zip(&grad) {
            *o = w[0] * g;
        }
    }

    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        let grad = self.gradient_kept(x, scratch);
        out[0] = grad.iter().zip(&v[..12]).map(|(g, vi)| g * vi).sum();
    }
}
