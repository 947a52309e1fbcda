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

    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], _scratch: &mut [Real]) {
        // ∂/∂x_m Σ_{i<=j} w_ij xᵢxⱼ: each term feeds w xⱼ to row i and w xᵢ to row j.
        let n = self.n;
        let out = &mut out[..n];
        out.fill(0.0);
        let mut k = 0;
        for i in 0..n {
            let xi = x[i];
            // Diagonal term: 2 w xᵢ.
            let mut acc = 2.0 * w[k] * xi;
            k += 1;
            for j in (i + 1)..n {
                let wk = w[k];
                acc += wk * x[j];
                out[j] += wk * xi;
                k += 1;
            }
            out[i] += acc;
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
