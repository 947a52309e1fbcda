//! Small allocation-free dense kernels on caller-owned buffers (row-major `n x n`
//! symmetric matrices): Cholesky, an equilibrated ridge-safeguarded SPD solve, and cyclic
//! Jacobi eigenvalues. nalgebra's decompositions take their matrix by value, which would
//! allocate a copy in the learner's update step.

use crate::math::Real;

/// In-place Cholesky `A = L Lᵀ` of a symmetric matrix (lower triangle read and overwritten
/// with `L`, the strict upper triangle zeroed). Returns false if a pivot is not positive.
pub fn cholesky_in_place(a: &mut [Real], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = libm::sqrt(d);
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
        for i in 0..j {
            a[i * n + j] = 0.0;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place given the factor of [`cholesky_in_place`].
pub fn cholesky_solve(l: &[Real], n: usize, b: &mut [Real]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// `G = Σ_i v_i v_iᵀ` over the `k` rows of the row-major `k x l` matrix `rows` (a symmetric
/// rank-k update, "syrk"), written in full to `g` (row-major `l x l`).
///
/// Only the upper triangle is computed (half the flops of a general product), four rows per
/// pass so each pass over `G` does four multiply-adds per load and store of `G`; the
/// lower triangle is mirrored at the end.
pub fn gram_of_rows(rows: &[Real], k: usize, l: usize, g: &mut [Real]) {
    let g = &mut g[..l * l];
    g.fill(0.0);
    let mut blocks = rows[..k * l].chunks_exact(4 * l);
    for blk in &mut blocks {
        let (v0, rest) = blk.split_at(l);
        let (v1, rest) = rest.split_at(l);
        let (v2, v3) = rest.split_at(l);
        for a in 0..l {
            let (c0, c1, c2, c3) = (v0[a], v1[a], v2[a], v3[a]);
            let row = &mut g[a * l + a..(a + 1) * l];
            let it = row
                .iter_mut()
                .zip(&v0[a..])
                .zip(&v1[a..])
                .zip(&v2[a..])
                .zip(&v3[a..]);
            for ((((gg, x0), x1), x2), x3) in it {
                *gg += c0 * x0 + c1 * x1 + c2 * x2 + c3 * x3;
            }
        }
    }
    for v in blocks.remainder().chunks_exact(l) {
        for a in 0..l {
            let c = v[a];
            for (gg, x) in g[a * l + a..(a + 1) * l].iter_mut().zip(&v[a..]) {
                *gg += c * x;
            }
        }
    }
    for a in 0..l {
        for b in 0..a {
            g[a * l + b] = g[b * l + a];
        }
    }
}

/// Outcome of [`SpdSolver::factor`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FactorInfo {
    /// Ridge added to the equilibrated matrix (0 when it was numerically positive definite).
    pub ridge: Real,
    /// Number of columns with a zero diagonal (their solution entries are set to zero).
    pub null_columns: usize,
}

/// Solves `G x = b` for a symmetric positive semi-definite Gram matrix `G`.
///
/// Why equilibrate: the quadratic-basis Gram matrices mix monomials of very different sizes;
/// scaling to unit diagonal (`D⁻¹ G D⁻¹`) removes that part of the condition number exactly.
/// Why the ridge: a rank-deficient stack gives a singular Gram; a relative ridge of
/// `ridge_rel` (on the unit diagonal) yields the (scaled) minimum-norm solution in the limit
/// and keeps the solve finite instead of failing.
#[derive(Clone, Debug)]
pub struct SpdSolver {
    n: usize,
    factor: alloc::vec::Vec<Real>,
    scale: alloc::vec::Vec<Real>,
    ridge_rel: Real,
    info: FactorInfo,
}

impl SpdSolver {
    /// Buffers for an `n x n` system.
    pub fn new(n: usize, ridge_rel: Real) -> Self {
        Self {
            n,
            factor: alloc::vec![0.0; n * n],
            scale: alloc::vec![0.0; n],
            ridge_rel,
            info: FactorInfo {
                ridge: 0.0,
                null_columns: 0,
            },
        }
    }

    /// Factors `g` (row-major, symmetric). Always succeeds: falls back to growing ridges.
    pub fn factor(&mut self, g: &[Real]) -> FactorInfo {
        let n = self.n;
        let mut null = 0;
        for i in 0..n {
            let d = g[i * n + i];
            self.scale[i] = if d > 0.0 && d.is_finite() {
                1.0 / libm::sqrt(d)
            } else {
                null += 1;
                0.0
            };
        }
        let mut ridge = 0.0;
        loop {
            for i in 0..n {
                for j in 0..n {
                    self.factor[i * n + j] = g[i * n + j] * self.scale[i] * self.scale[j];
                }
                // Null columns get a unit pivot: their scaled right-hand side is zero.
                self.factor[i * n + i] = if self.scale[i] == 0.0 {
                    1.0
                } else {
                    1.0 + ridge
                };
            }
            if cholesky_in_place(&mut self.factor, n) {
                break;
            }
            ridge = if ridge == 0.0 {
                self.ridge_rel
            } else {
                ridge * 100.0
            };
            if ridge > 1.0 {
                // Non-finite input: leave a factor of the identity (solution zero-safe).
                for i in 0..n {
                    for j in 0..n {
                        self.factor[i * n + j] = if i == j { 1.0 } else { 0.0 };
                    }
                }
                break;
            }
        }
        self.info = FactorInfo {
            ridge,
            null_columns: null,
        };
        self.info
    }

    /// Solves in place with the last factorisation.
    pub fn solve(&self, b: &mut [Real]) {
        let n = self.n;
        for i in 0..n {
            b[i] *= self.scale[i];
        }
        cholesky_solve(&self.factor, n, b);
        for i in 0..n {
            b[i] *= self.scale[i];
        }
    }

    /// Information of the last factorisation.
    pub fn info(&self) -> FactorInfo {
        self.info
    }
}

/// Eigenvalues of a symmetric `n x n` row-major matrix by cyclic Jacobi rotations,
/// destroying `a`; written to `eig` in ascending order. Accurate to a few ulps of `‖A‖`,
/// which is what the stack's smallest-singular-value comparisons need.
pub fn symmetric_eigenvalues(a: &mut [Real], n: usize, eig: &mut [Real]) {
    jacobi(a, n, None);
    for i in 0..n {
        eig[i] = a[i * n + i];
    }
    // Insertion sort: n is small and this must not allocate.
    for i in 1..n {
        let mut j = i;
        while j > 0 && eig[j - 1] > eig[j] {
            eig.swap(j - 1, j);
            j -= 1;
        }
    }
}

/// Smallest eigenvalue of a symmetric `n x n` row-major matrix and a unit eigenvector for it
/// (written to `v`), by Jacobi rotations accumulated in `work` (`n x n`); destroys `a`.
pub fn symmetric_min_eigenpair(
    a: &mut [Real],
    n: usize,
    v: &mut [Real],
    work: &mut [Real],
) -> Real {
    let q = &mut work[..n * n];
    q.fill(0.0);
    for i in 0..n {
        q[i * n + i] = 1.0;
    }
    jacobi(a, n, Some(q));
    let mut k = 0;
    for i in 1..n {
        if a[i * n + i] < a[k * n + k] {
            k = i;
        }
    }
    for i in 0..n {
        v[i] = q[i * n + k];
    }
    a[k * n + k]
}

/// Cyclic Jacobi sweeps until the off-diagonal mass is negligible; with `q`, accumulates
/// the rotations so that the columns of `q` are the eigenvectors.
fn jacobi(a: &mut [Real], n: usize, mut q: Option<&mut [Real]>) {
    for _sweep in 0..60 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for i in 0..n {
            diag += a[i * n + i] * a[i * n + i];
            for j in i + 1..n {
                off += a[i * n + j] * a[i * n + j];
            }
        }
        if off <= 1e-30 * diag || off == 0.0 || !off.is_finite() {
            break;
        }
        for p in 0..n {
            for r in p + 1..n {
                let apq = a[p * n + r];
                if apq == 0.0 {
                    continue;
                }
                let app = a[p * n + p];
                let aqq = a[r * n + r];
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + libm::sqrt(theta * theta + 1.0));
                let c = 1.0 / libm::sqrt(t * t + 1.0);
                let s = t * c;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akq = a[k * n + r];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + r] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let aqk = a[r * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[r * n + k] = s * apk + c * aqk;
                }
                if let Some(q) = q.as_deref_mut() {
                    for k in 0..n {
                        let qkp = q[k * n + p];
                        let qkq = q[k * n + r];
                        q[k * n + p] = c * qkp - s * qkq;
                        q[k * n + r] = s * qkp + c * qkq;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gram_of_rows_matches_naive_product() {
        // 7 rows: one 4-row block plus a 3-row remainder.
        let (k, l) = (7, 5);
        let rows: alloc::vec::Vec<Real> =
            (0..k * l).map(|i| ((i * 37 % 11) as Real) - 5.0).collect();
        let mut g = [0.0; 25];
        gram_of_rows(&rows, k, l, &mut g);
        for a in 0..l {
            for b in 0..l {
                let want: Real = (0..k).map(|i| rows[i * l + a] * rows[i * l + b]).sum();
                // Small integers: exact in floating point.
                assert_eq!(g[a * l + b], want);
            }
        }
    }

    #[test]
    fn jacobi_matches_known_spectrum() {
        // [[2,1,0],[1,2,1],[0,1,2]] has eigenvalues 2 - √2, 2, 2 + √2.
        let mut a = [2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0];
        let mut e = [0.0; 3];
        symmetric_eigenvalues(&mut a, 3, &mut e);
        let s = core::f64::consts::SQRT_2;
        // Jacobi is backward stable: errors of a few ulps of ‖A‖ ≈ 3.4.
        for (got, want) in e.iter().zip([2.0 - s, 2.0, 2.0 + s]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
    }

    #[test]
    fn min_eigenpair_satisfies_the_eigen_equation() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let (mut a, mut v, mut w) = (m, [0.0; 3], [0.0; 9]);
        let lam = symmetric_min_eigenpair(&mut a, 3, &mut v, &mut w);
        let (mut b, mut e) = (m, [0.0; 3]);
        symmetric_eigenvalues(&mut b, 3, &mut e);
        // Same rotations, same rounding: equal to a few ulps of ‖A‖ ≈ 5.
        assert!((lam - e[0]).abs() < 1e-14);
        for i in 0..3 {
            let mv: Real = (0..3).map(|j| m[i * 3 + j] * v[j]).sum();
            assert!(
                (mv - lam * v[i]).abs() < 1e-13,
                "residual {}",
                mv - lam * v[i]
            );
        }
    }

    #[test]
    fn spd_solver_recovers_solution_and_handles_singular() {
        let g = [4.0, 2.0, 2.0, 3.0];
        let mut s = SpdSolver::new(2, 1e-13);
        assert_eq!(s.factor(&g).ridge, 0.0);
        let mut b = [2.0, 1.0]; // x = [0.5, 0]
        s.solve(&mut b);
        // Condition number ~ 4: residual at rounding level.
        assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15);
        // Rank one: [[1,1],[1,1]] x = [2,2]; minimum-norm solution [1,1].
        let g = [1.0, 1.0, 1.0, 1.0];
        let info = s.factor(&g);
        assert!(info.ridge > 0.0);
        let mut b = [2.0, 2.0];
        s.solve(&mut b);
        // Ridge solution (G + εI)⁻¹ b = 2/(2+ε) [1,1]: off by ~ε.
        assert!((b[0] - 1.0).abs() < 1e-10 && (b[1] - 1.0).abs() < 1e-10);
    }
}
