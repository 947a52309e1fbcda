//! Scalar and matrix aliases: the one place the float type is named.
//!
//! Hot-loop code uses nalgebra's static sizes; code whose dimensions come from a file at run
//! time (problem files, the learner's basis length) uses column-major `f64` slices or
//! nalgebra's dynamic matrices sized once at construction.

/// The floating-point type used throughout saddle.
pub type Real = f64;

pub use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};

/// `Σ aᵢ bᵢ` over the common length, as four interleaved partial sums `s_r = Σ a_{4i+r}
/// b_{4i+r}` combined as `(s0 + s1) + (s2 + s3)`, then the tail in order.
///
/// One serial sum waits a full add latency per term; four independent chains hide it, which
/// matters for the 78-term regressors of law (35) evaluated at every integrator stage. The
/// order is fixed, so results are the same on every platform.
#[inline]
pub fn dot(a: &[Real], b: &[Real]) -> Real {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ta, tb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for r in 0..4 {
            s[r] += x[r] * y[r];
        }
    }
    let mut total = (s[0] + s[1]) + (s[2] + s[3]);
    for (x, y) in ta.iter().zip(tb) {
        total += x * y;
    }
    total
}

/// `a` and `b` equal bit for bit, entry by entry over the shorter (a cache's key: `-0.0` is
/// not `0.0`, and a NaN equals itself only with the same payload).
#[inline]
pub fn same_bits(a: &[Real], b: &[Real]) -> bool {
    a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exact on integers (every partial sum is representable), for every tail length.
    #[test]
    fn dot_sums_every_term_once() {
        for n in 0usize..13 {
            let a: alloc::vec::Vec<Real> = (0..n).map(|i| (i + 1) as Real).collect();
            let b: alloc::vec::Vec<Real> = (0..n).map(|i| (2 * i) as Real - 3.0).collect();
            let want: Real = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert_eq!(dot(&a, &b), want, "n = {n}");
            assert_eq!(
                dot(&a, &b[..n.saturating_sub(1)]),
                dot(&a[..n.saturating_sub(1)], &b)
            );
        }
    }

    /// Bits, not values: `-0.0` differs from `0.0`, a NaN matches only its own payload, and
    /// only the shorter slice's length is compared.
    #[test]
    fn same_bits_compares_bits_over_the_shorter() {
        let nan = Real::from_bits(0x7ff8_0000_0000_0001);
        assert!(same_bits(&[1.0, nan], &[1.0, nan]));
        assert!(!same_bits(&[0.0], &[-0.0]));
        assert!(!same_bits(&[nan], &[Real::NAN]));
        assert!(same_bits(&[1.0, 2.0], &[1.0]));
        assert!(!same_bits(&[1.0, 2.0], &[1.0, 2.0000000000000004]));
    }
}
