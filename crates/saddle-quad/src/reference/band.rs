//! A banded linear system `A X = B` solved by Gaussian elimination with partial pivoting,
//! in `O(N (kl + ku) kl)` work and `O(N (2 kl + ku))` storage.
//!
//! The knot conditions of a piecewise polynomial couple each segment only with its
//! neighbours, so ordered knot by knot their matrix is banded with a bandwidth of a few
//! segments' coefficients, whatever the number of waypoints. A dense LU of it costs `O(N³)`
//! work and `N²` storage (2 GB for 2000 minimum-snap waypoints); this is LAPACK's
//! `gbsv` scheme (Golub and Van Loan, *Matrix Computations*, 4th ed., §4.3.5): row
//! interchanges within the `kl` rows below the pivot widen the upper band to `kl + ku`.

use alloc::vec;
use alloc::vec::Vec;
use saddle_core::math::Real;

/// A square banded matrix, row by row: row `i` holds columns
/// `i - kl ..= i + kl + ku` (the room row interchanges fill), clipped to `0 .. n`.
#[derive(Clone, Debug)]
pub(super) struct Band {
    n: usize,
    kl: usize,
    ku: usize,
    /// Row-major, `width` entries per row; column `j` of row `i` at `i * width + j + kl - i`.
    data: Vec<Real>,
}

impl Band {
    /// A zero `n x n` matrix with `kl` sub- and `ku` super-diagonals.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        let width = 2 * kl + ku + 1;
        Self {
            n,
            kl,
            ku,
            data: vec![0.0; n * width],
        }
    }

    fn width(&self) -> usize {
        2 * self.kl + self.ku + 1
    }

    /// Offset of `(i, j)` in `data`; `None` outside the stored band.
    fn at(&self, i: usize, j: usize) -> Option<usize> {
        (j + self.kl >= i && j <= i + self.kl + self.ku && i < self.n && j < self.n)
            .then(|| i * self.width() + j + self.kl - i)
    }

    /// Entry `(i, j)` (zero outside the band).
    pub fn get(&self, i: usize, j: usize) -> Real {
        self.at(i, j).map_or(0.0, |k| self.data[k])
    }

    /// Sets entry `(i, j)`, which must lie within `kl` below and `ku` above the diagonal.
    pub fn set(&mut self, i: usize, j: usize, v: Real) {
        debug_assert!(
            j + self.kl >= i && j <= i + self.ku,
            "({i}, {j}) outside the band"
        );
        if let Some(k) = self.at(i, j) {
            self.data[k] = v;
        }
    }

    /// Columns of row `i` that may be non-zero in the matrix as built.
    fn columns(&self, i: usize) -> core::ops::Range<usize> {
        i.saturating_sub(self.kl)..(i + self.ku + 1).min(self.n)
    }

    /// Infinity norm `max_i Σ_j |a_ij|`.
    pub fn norm_inf(&self) -> Real {
        (0..self.n)
            .map(|i| self.columns(i).map(|j| self.get(i, j).abs()).sum::<Real>())
            .fold(0.0, Real::max)
    }

    /// `A x - b` for `m` right-hand sides stored row-major (`n x m`).
    pub fn residual(&self, x: &[Real], b: &[Real], m: usize) -> Vec<Real> {
        let mut r = b.iter().map(|v| -v).collect::<Vec<_>>();
        for i in 0..self.n {
            for j in self.columns(i) {
                let a = self.get(i, j);
                if a != 0.0 {
                    for c in 0..m {
                        r[i * m + c] += a * x[j * m + c];
                    }
                }
            }
        }
        r
    }

    /// Solves `A X = B` for `m` right-hand sides (row-major `n x m`), consuming a copy of
    /// the matrix; `None` when a pivot is exactly zero (a singular matrix).
    pub fn solve(&self, b: &[Real], m: usize) -> Option<Vec<Real>> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let mut a = self.clone();
        let mut x = b.to_vec();
        for i in 0..n {
            let last_row = (i + kl + 1).min(n);
            let last_col = (i + kl + ku + 1).min(n);
            // The first row of largest magnitude (LAPACK's idamax): ties keep the order the
            // rows were given in.
            let mut p = i;
            for r in i + 1..last_row {
                if a.get(r, i).abs() > a.get(p, i).abs() {
                    p = r;
                }
            }
            if a.get(p, i) == 0.0 {
                return None;
            }
            if p != i {
                for j in i..last_col {
                    let (u, v) = (a.get(i, j), a.get(p, j));
                    a.put(i, j, v);
                    a.put(p, j, u);
                }
                for c in 0..m {
                    x.swap(i * m + c, p * m + c);
                }
            }
            let pivot = a.get(i, i);
            for r in i + 1..last_row {
                let l = a.get(r, i) / pivot;
                if l == 0.0 {
                    continue;
                }
                a.put(r, i, 0.0);
                for j in i + 1..last_col {
                    let v = a.get(r, j) - l * a.get(i, j);
                    a.put(r, j, v);
                }
                for c in 0..m {
                    x[r * m + c] -= l * x[i * m + c];
                }
            }
        }
        for i in (0..n).rev() {
            let last_col = (i + kl + ku + 1).min(n);
            for c in 0..m {
                let mut s = x[i * m + c];
                for j in i + 1..last_col {
                    s -= a.get(i, j) * x[j * m + c];
                }
                x[i * m + c] = s / a.get(i, i);
            }
        }
        Some(x)
    }

    /// Writes `(i, j)` anywhere in the stored band (the fill of row interchanges included).
    fn put(&mut self, i: usize, j: usize, v: Real) {
        if let Some(k) = self.at(i, j) {
            self.data[k] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use saddle_core::math::DMatrix;

    /// A seeded banded matrix with small diagonals (so pivoting is needed) against the dense
    /// LU of the same matrix: the solutions agree to rounding (1e-10 relative, both are
    /// backward stable on these well-conditioned systems).
    #[test]
    fn agrees_with_the_dense_solve_and_pivots() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as Real / (1u64 << 53) as Real - 0.5
        };
        for (n, kl, ku) in [(1, 0, 0), (7, 2, 3), (40, 5, 9), (64, 9, 4)] {
            let mut band = Band::zeros(n, kl, ku);
            let mut dense = DMatrix::<Real>::zeros(n, n);
            for i in 0..n {
                for j in i.saturating_sub(kl)..(i + ku + 1).min(n) {
                    // A weak diagonal: partial pivoting picks rows below it.
                    let v = if i == j { 1e-3 * next() } else { next() };
                    band.set(i, j, v);
                    dense[(i, j)] = v;
                }
            }
            let m = 3;
            let b: Vec<Real> = (0..n * m).map(|_| next()).collect();
            let x = band.solve(&b, m).expect("non-singular");
            let bd = DMatrix::from_row_slice(n, m, &b);
            let xd = dense.clone().lu().solve(&bd).expect("non-singular");
            let scale = xd.amax().max(1.0);
            for i in 0..n {
                for c in 0..m {
                    assert!(
                        (x[i * m + c] - xd[(i, c)]).abs() <= 1e-10 * scale,
                        "n {n}: x[{i}][{c}] {} vs {}",
                        x[i * m + c],
                        xd[(i, c)]
                    );
                }
            }
            let r = band.residual(&x, &b, m);
            let rmax = r.iter().fold(0.0, |a: Real, v| a.max(v.abs()));
            assert!(rmax <= 1e-12 * (band.norm_inf() * scale + 1.0), "{rmax}");
        }
    }

    #[test]
    fn a_zero_column_is_singular() {
        let mut band = Band::zeros(3, 1, 1);
        band.set(0, 0, 1.0);
        band.set(2, 2, 1.0);
        band.set(0, 1, 0.0);
        assert!(band.solve(&[1.0, 1.0, 1.0], 1).is_none());
    }
}
