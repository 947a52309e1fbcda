//! The full quadratic basis `{xᵢ xⱼ : i <= j}`: exact for linear-quadratic games.

use alloc::vec::Vec;

use super::{Basis, BasisError};
use crate::math::{DMatrix, DVector, Real};

/// All products `xᵢ xⱼ` with `i <= j`, in row-major order
/// `x1², x1x2, …, x1xn, x2², x2x3, …, xn²` (`L = n(n+1)/2`; `n = 12` gives 78 terms).
///
/// Weight convention (DESIGN.md §2): with `V(x) = xᵀ P x`, the weight of `xᵢ²` is `P_ii`
/// and the weight of `xᵢxⱼ` (`i < j`) is `2 P_ij`, so that `Wᵀ φ(x) = xᵀ P x`;
/// see [`weights_from_p`](QuadraticBasis::weights_from_p) and
/// [`p_from_weights`](QuadraticBasis::p_from_weights).
///
/// Every method is `O(L)`; the Jacobian products never form the `L x n` matrix.
///
/// ```
/// use saddle_core::basis::{Basis, QuadraticBasis};
/// use saddle_core::math::DMatrix;
///
/// let b = QuadraticBasis::new(2); // x1², x1x2, x2²
/// let p = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 3.0]);
/// let w = b.weights_from_p(&p).unwrap();
/// assert_eq!(w.as_slice(), &[1.0, 4.0, 3.0]); // P_11, 2 P_12, P_22
///
/// // ∇V(x) = ∇φ(x)ᵀ W = 2 P x, without forming ∇φ.
/// let mut grad = [0.0; 2];
/// b.jacobian_tr_mul(&[1.0, -1.0], w.as_slice(), &mut grad, &mut []);
/// assert_eq!(grad, [-2.0, -2.0]);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QuadraticBasis {
    n: usize,
}

impl QuadraticBasis {
    /// The quadratic basis of an `n`-dimensional state.
    pub fn new(n: usize) -> Self {
        Self { n }
    }

    /// Index of the term `xᵢ xⱼ` (0-based, any order of `i`, `j`).
    #[inline]
    pub fn index(&self, i: usize, j: usize) -> usize {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        // Row `i` starts after Σ_{r<i} (n - r) = i n - i(i-1)/2 terms.
        i * self.n - i * i.saturating_sub(1) / 2 + (j - i)
    }

    /// Critic weights `W` with `Wᵀφ(x) = xᵀ P x`: `P_ii` for `xᵢ²`, `P_ij + P_ji` for `xᵢxⱼ`.
    ///
    /// For a symmetric `P` the off-diagonal weight is `2 P_ij`; an unsymmetric `P` is
    /// implicitly symmetrised (the quadratic form only sees its symmetric part).
    pub fn weights_from_p(&self, p: &DMatrix<Real>) -> Result<DVector<Real>, BasisError> {
        let n = self.n;
        if p.nrows() != n || p.ncols() != n {
            return Err(BasisError::Dimension {
                what: "P (rows x cols)",
                got: p.nrows() * p.ncols(),
                expected: n * n,
            });
        }
        let mut w = Vec::with_capacity(self.len());
        for i in 0..n {
            w.push(p[(i, i)]);
            for j in (i + 1)..n {
                w.push(p[(i, j)] + p[(j, i)]);
            }
        }
        Ok(DVector::from_vec(w))
    }

    /// The symmetric `P` with `xᵀ P x = Wᵀ φ(x)`: `P_ii = W(xᵢ²)`, `P_ij = P_ji = W(xᵢxⱼ)/2`.
    pub fn p_from_weights(&self, w: &[Real]) -> Result<DMatrix<Real>, BasisError> {
        if w.len() != self.len() {
            return Err(BasisError::Dimension {
                what: "weights W",
                got: w.len(),
                expected: self.len(),
            });
        }
        let n = self.n;
        let mut p = DMatrix::zeros(n, n);
        let mut k = 0;
        for i in 0..n {
            p[(i, i)] = w[k];
            k += 1;
            for j in (i + 1)..n {
                p[(i, j)] = 0.5 * w[k];
                p[(j, i)] = 0.5 * w[k];
                k += 1;
            }
        }
        Ok(p)
    }
}

impl Basis for QuadraticBasis {
    fn dim(&self) -> usize {
        self.n
    }

    fn len(&self) -> usize {
        self.n * (self.n + 1) / 2
    }

    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        let n = self.n;
        let mut k = 0;
        for i in 0..n {
            let xi = x[i];
            for (p, &xj) in phi[k..k + n - i].iter_mut().zip(&x[i..n]) {
                *p = xi * xj;
            }
            k += n - i;
        }
    }

    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        let n = self.n;
        let jac = &mut jac[..self.len() * n];
        jac.fill(0.0);
        let mut k = 0;
        for i in 0..n {
            for j in i..n {
                let row = &mut jac[k * n..(k + 1) * n];
                // ∂(xᵢxⱼ)/∂xᵢ = xⱼ, ∂(xᵢxⱼ)/∂xⱼ = xᵢ (summing to 2xᵢ when i = j).
                row[i] += x[j];
                row[j] += x[i];
                k += 1;
            }
        }
    }

    fn write_name(&self, k: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        let n = self.n;
        let mut start = 0;
        for i in 0..n {
            if k < start + n - i {
                let j = i + (k - start);
                return if i == j {
                    write!(out, "x{}^2", i + 1)
                } else {
                    write!(out, "x{}*x{}", i + 1, j + 1)
                };
            }
            start += n - i;
        }
        Err(core::fmt::Error)
    }

    fn scratch_len(&self) -> usize {
        0
    }

    fn quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        // The weight convention above: P_ii = w(ii), P_ij = P_ji = w(ij) / 2.
        let n = self.n;
        let mut k = 0;
        for i in 0..n {
            p[i * n + i] = w[k];
            k += 1;
            for j in i + 1..n {
                p[i * n + j] = 0.5 * w[k];
                p[j * n + i] = 0.5 * w[k];
                k += 1;
            }
        }
        true
    }

    /// `(∇φᵀw)_m = Σ_{i<m} w_im xᵢ + (2 w_mm x_m + Σ_{j>m} w_mj xⱼ)`: each term `w_ij xᵢxⱼ`
    /// feeds `w_ij xⱼ` to row `i`'s running sum and `w_ij xᵢ` to component `j`.
    ///
    /// The greedy policies (20)-(21) evaluate this at every RK4 stage, and each row sum is a
    /// serial chain of additions. Rows are therefore taken in pairs `(i, i + 1)`, whose two
    /// chains are independent and advance together; every sum still adds its terms in
    /// ascending index order (row `i` before row `i + 1` into each component), so the
    /// result is the same as one pass over the terms.
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        let n = self.n;
        let (x, out) = (&x[..n], &mut out[..n]);
        let w = &w[..self.len()];
        out.fill(0.0);
        let mut k = 0;
        let mut i = 0;
        while i + 1 < n {
            let (ra, rb) = w[k..].split_at(n - i);
            let rb = &rb[..n - i - 1];
            let (xa, xb) = (x[i], x[i + 1]);
            // Row i's diagonal and its (i, i+1) term, then row i+1's diagonal.
            let mut acc_a = 2.0 * ra[0] * xa;
            acc_a += ra[1] * xb;
            out[i + 1] += ra[1] * xa;
            let mut acc_b = 2.0 * rb[0] * xb;
            for (((wa, wb), xj), oj) in ra[2..]
                .iter()
                .zip(&rb[1..])
                .zip(&x[i + 2..])
                .zip(out[i + 2..].iter_mut())
            {
                acc_a += wa * xj;
                *oj += wa * xa;
                acc_b += wb * xj;
                *oj += wb * xb;
            }
            out[i] += acc_a;
            out[i + 1] += acc_b;
            k += (n - i) + (n - i - 1);
            i += 2;
        }
        if i < n {
            // Odd n: the last row is its diagonal term alone.
            out[i] += 2.0 * w[k] * x[i];
        }
    }

    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        // (∇φ v)_(ij) = xᵢ vⱼ + xⱼ vᵢ.
        let n = self.n;
        let mut k = 0;
        for i in 0..n {
            let (xi, vi) = (x[i], v[i]);
            for (o, (&xj, &vj)) in out[k..k + n - i]
                .iter_mut()
                .zip(x[i..n].iter().zip(&v[i..n]))
            {
                *o = xi * vj + xj * vi;
            }
            k += n - i;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;
    use proptest::prelude::*;

    /// `∇φᵀw` in one pass over the terms in storage order (each term `w_ij xᵢxⱼ` adds
    /// `w_ij xⱼ` to a running row sum and `w_ij xᵢ` to component `j`): the order of
    /// additions that [`QuadraticBasis::jacobian_tr_mul`] keeps per component.
    fn one_pass(n: usize, x: &[Real], w: &[Real]) -> Vec<Real> {
        let mut out = vec![0.0; n];
        let mut k = 0;
        for i in 0..n {
            let mut acc = 2.0 * w[k] * x[i];
            k += 1;
            for j in (i + 1)..n {
                acc += w[k] * x[j];
                out[j] += w[k] * x[i];
                k += 1;
            }
            out[i] += acc;
        }
        out
    }

    proptest! {
        /// The row-paired gradient is bit-identical to the one-pass sum (the same additions
        /// in the same order per component), for even and odd `n`.
        #[test]
        fn paired_gradient_is_bit_identical_to_one_pass(
            n in 1usize..16,
            x in proptest::collection::vec(-3.0f64..3.0, 16),
            w in proptest::collection::vec(-5.0f64..5.0, 136),
        ) {
            let b = QuadraticBasis::new(n);
            let mut out = vec![f64::NAN; n];
            b.jacobian_tr_mul(&x[..n], &w[..b.len()], &mut out, &mut []);
            let want = one_pass(n, &x[..n], &w[..b.len()]);
            for m in 0..n {
                prop_assert_eq!(out[m].to_bits(), want[m].to_bits(), "component {}", m);
            }
        }
    }
}
