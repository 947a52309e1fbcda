//! The robustifying terms (51)-(52): a bias `eᵀe/(A + eᵀe) · B` subtracted from every
//! operator channel (and `· D` from every adversary channel). As printed, the bias has the
//! same sign on every channel; it is implemented as printed and is off by default.

use super::config::Robustify;
use crate::math::Real;

/// The scalar factor `eᵀe / (A + eᵀe)` in `[0, 1)`.
pub fn factor(a: Real, x: &[Real]) -> Real {
    let e2: Real = x.iter().map(|v| v * v).sum();
    e2 / (a + e2)
}

/// Applies (51) to `u` and (52) to `d` in place.
pub fn apply(cfg: &Robustify, x: &[Real], u: &mut [Real], d: &mut [Real]) {
    let s = factor(cfg.a, x);
    u.iter_mut().for_each(|v| *v -= s * cfg.b);
    d.iter_mut().for_each(|v| *v -= s * cfg.d);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bias_matches_printed_formula() {
        let cfg = Robustify {
            a: 2.0,
            b: 0.5,
            d: 0.25,
        };
        let x = [1.0, 1.0]; // eᵀe = 2, factor = 2/4
        let (mut u, mut d) = ([1.0, -1.0], [0.0]);
        apply(&cfg, &x, &mut u, &mut d);
        assert_eq!(u, [0.75, -1.25]);
        assert_eq!(d, [-0.125]);
        assert_eq!(factor(2.0, &[0.0, 0.0]), 0.0);
    }
}
