//! Derivatives of `A sin(ω t + φ)` and `A cos(ω t + φ)` up to the 4th, the building block of
//! the analytic references: `d^k/dt^k sin(s) = ω^k sin(s + k π/2)`.

use saddle_core::math::Real;

/// `[f, f', f'', f''', f'''']` for `f(t) = amp sin(omega t + phase)`.
#[inline]
pub(crate) fn sin_derivatives(amp: Real, omega: Real, phase: Real, t: Real) -> [Real; 5] {
    let s = omega * t + phase;
    let (sn, cs) = (libm::sin(s), libm::cos(s));
    let w1 = amp * omega;
    let w2 = w1 * omega;
    let w3 = w2 * omega;
    let w4 = w3 * omega;
    [amp * sn, w1 * cs, -w2 * sn, -w3 * cs, w4 * sn]
}

/// `[f, f', f'', f''', f'''']` for `f(t) = amp cos(omega t + phase)`.
#[inline]
pub(crate) fn cos_derivatives(amp: Real, omega: Real, phase: Real, t: Real) -> [Real; 5] {
    let s = omega * t + phase;
    let (sn, cs) = (libm::sin(s), libm::cos(s));
    let w1 = amp * omega;
    let w2 = w1 * omega;
    let w3 = w2 * omega;
    let w4 = w3 * omega;
    [amp * cs, -w1 * sn, -w2 * cs, w3 * sn, w4 * cs]
}
