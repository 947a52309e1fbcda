//! Small allocation-free dense kernels on caller-owned buffers (row-major `n x n`
//! symmetric matrices): Cholesky, an equilibrated ridge-safeguarded SPD solve, and the
//! symmetric eigen-decomposition. nalgebra's decompositions take their matrix by value,
//! which would allocate a copy in the learner's update step.

use crate::math::{dot, Real};

/// In-place Cholesky `A = L Lᵀ` of a symmetric matrix (lower triangle read and overwritten
/// with `L`, the strict upper triangle zeroed). Returns false if a pivot is not positive.
///
/// Right-looking on the upper triangle (`U = Lᵀ`, whose rows are contiguous): each pivot row
/// is scaled, then subtracted from every later row as one `axpy` over contiguous memory, the
/// loop shape a compiler vectorises; `L` is written back as `Uᵀ` at the end.
pub fn cholesky_in_place(a: &mut [Real], n: usize) -> bool {
    for i in 0..n {
        for j in 0..i {
            a[j * n + i] = a[i * n + j];
        }
    }
    for j in 0..n {
        let (head, tail) = a.split_at_mut((j + 1) * n);
        let row_j = &mut head[j * n..];
        let d = row_j[j];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = libm::sqrt(d);
        row_j[j] = d;
        for v in &mut row_j[j + 1..] {
            *v /= d;
        }
        for (r, row_i) in tail.chunks_exact_mut(n).enumerate() {
            let i = j + 1 + r;
            let c = row_j[i];
            for (x, u) in row_i[i..].iter_mut().zip(&row_j[i..]) {
                *x -= c * u;
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            a[i * n + j] = a[j * n + i];
            a[j * n + i] = 0.0;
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

/// Copies the lower triangle of the row-major `n x n` matrix `a` onto its upper triangle.
fn mirror_lower(a: &mut [Real], n: usize) {
    for i in 0..n {
        for j in 0..i {
            a[j * n + i] = a[i * n + j];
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
                mirror_lower(&mut self.factor, n);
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
    ///
    /// The factor holds `L` below the diagonal and `Lᵀ` above it, so both triangular
    /// sweeps read contiguous rows and sum them with [`dot`]'s independent partial sums:
    /// a solve is then bound by arithmetic rather than by one add latency per entry, which
    /// matters where it preconditions every conjugate-gradient step.
    pub fn solve(&self, b: &mut [Real]) {
        let n = self.n;
        for i in 0..n {
            b[i] *= self.scale[i];
        }
        let f = &self.factor;
        for i in 0..n {
            let row = &f[i * n..i * n + i];
            b[i] = (b[i] - dot(row, &b[..i])) / f[i * n + i];
        }
        for i in (0..n).rev() {
            let row = &f[i * n + i + 1..(i + 1) * n];
            b[i] = (b[i] - dot(row, &b[i + 1..n])) / f[i * n + i];
        }
        for i in 0..n {
            b[i] *= self.scale[i];
        }
    }

    /// Information of the last factorisation.
    pub fn info(&self) -> FactorInfo {
        self.info
    }
}

/// Outcome of [`symmetric_eigen`] that did not give a decomposition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigenFailure {
    /// The matrix has a non-finite entry.
    NonFinite,
    /// The QL iteration did not converge for this eigenvalue index within
    /// [`QL_MAX_ITERATIONS`] sweeps.
    NotConverged(usize),
}

/// Implicit-shift QL sweeps allowed per eigenvalue (two or three are typical).
pub const QL_MAX_ITERATIONS: usize = 64;

/// Eigen-decomposition `A = V Λ Vᵀ` of a symmetric `n x n` matrix: Householder reduction to
/// tridiagonal form, then the implicit-shift QL algorithm (the EISPACK routines tred2 and
/// tql2, Golub & Van Loan §8.3). Backward stable: the result is the exact decomposition of
/// a matrix within a small multiple of `ε ‖A‖` of `A`.
///
/// `a` holds `A` (row-major, symmetric) on entry and the unit eigenvectors as its rows on
/// exit (row `i` belongs to `values[i]`); `values` are ascending. `offdiag` (length `n`) is
/// scratch. `O(n³)` with one pass of Householder reflections and a few QL sweeps per
/// eigenvalue, where cyclic Jacobi needs several full sweeps of rotations.
pub fn symmetric_eigen(
    a: &mut [Real],
    n: usize,
    values: &mut [Real],
    offdiag: &mut [Real],
) -> Result<(), EigenFailure> {
    eigen(a, n, values, offdiag, true)
}

/// The eigenvalues alone (ascending) of the symmetric matrix in `a`, which is destroyed: the
/// reduction of [`symmetric_eigen`] without accumulating the transformation and QL sweeps
/// without rotating vectors, about half its cost.
pub fn symmetric_eigenvalues(
    a: &mut [Real],
    n: usize,
    values: &mut [Real],
    offdiag: &mut [Real],
) -> Result<(), EigenFailure> {
    eigen(a, n, values, offdiag, false)
}

fn eigen(
    a: &mut [Real],
    n: usize,
    values: &mut [Real],
    offdiag: &mut [Real],
    vectors: bool,
) -> Result<(), EigenFailure> {
    if a[..n * n].iter().any(|v| !v.is_finite()) {
        return Err(EigenFailure::NonFinite);
    }
    if n == 0 {
        return Ok(());
    }
    // `v(r, c)` of the algorithm's column-major `V` is `a[c * n + r]`, so eigenvector `c` is
    // row `c` of `a` and the rotations of the QL sweeps run along contiguous memory.
    tridiagonalize(a, n, values, offdiag, vectors);
    let vecs = if vectors { Some(&mut a[..]) } else { None };
    tridiagonal_ql(vecs, n, values, offdiag)?;
    let vecs = if vectors { Some(&mut a[..]) } else { None };
    sort_ascending(vecs, n, values);
    Ok(())
}

/// Householder reduction of the symmetric matrix in `a` to tridiagonal form (diagonal in `d`,
/// sub-diagonal in `e[1..]`), accumulating the orthogonal transformation in `a` if asked.
fn tridiagonalize(a: &mut [Real], n: usize, d: &mut [Real], e: &mut [Real], accumulate: bool) {
    let at = |r: usize, c: usize| c * n + r;
    for j in 0..n {
        d[j] = a[at(n - 1, j)];
    }
    for i in (1..n).rev() {
        let scale: Real = d[..i].iter().map(|v| v.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = a[at(i - 1, j)];
                a[at(i, j)] = 0.0;
                a[at(j, i)] = 0.0;
            }
        } else {
            for dk in &mut d[..i] {
                *dk /= scale;
                h += *dk * *dk;
            }
            let f = d[i - 1];
            let g = if f > 0.0 {
                -libm::sqrt(h)
            } else {
                libm::sqrt(h)
            };
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            e[..i].fill(0.0);
            for j in 0..i {
                let f = d[j];
                a[at(j, i)] = f;
                let col = &a[j * n..j * n + i];
                let mut g = e[j] + col[j] * f;
                for ((vk, dk), ek) in col[j + 1..].iter().zip(&d[j + 1..i]).zip(&mut e[j + 1..i]) {
                    g += vk * dk;
                    *ek += vk * f;
                }
                e[j] = g;
            }
            let mut f = 0.0;
            for j in 0..i {
                e[j] /= h;
                f += e[j] * d[j];
            }
            let hh = f / (h + h);
            for j in 0..i {
                e[j] -= hh * d[j];
            }
            for j in 0..i {
                let (f, g) = (d[j], e[j]);
                let col = &mut a[j * n..j * n + i];
                for ((vk, ek), dk) in col[j..].iter_mut().zip(&e[j..i]).zip(&d[j..i]) {
                    *vk -= f * ek + g * dk;
                }
                d[j] = a[at(i - 1, j)];
                a[at(i, j)] = 0.0;
            }
        }
        d[i] = h;
    }
    if !accumulate {
        // The reduced diagonal is left on the diagonal of `a`.
        for (i, di) in d.iter_mut().enumerate().take(n) {
            *di = a[at(i, i)];
        }
        e[0] = 0.0;
        return;
    }
    for i in 0..n - 1 {
        a[at(n - 1, i)] = a[at(i, i)];
        a[at(i, i)] = 1.0;
        let h = d[i + 1];
        let (head, next) = a.split_at_mut((i + 1) * n);
        let next = &mut next[..i + 1];
        if h != 0.0 {
            for (dk, vk) in d[..i + 1].iter_mut().zip(next.iter()) {
                *dk = vk / h;
            }
            for col in head.chunks_exact_mut(n) {
                let col = &mut col[..i + 1];
                let g = dot(next, col);
                for (vk, dk) in col.iter_mut().zip(&d[..i + 1]) {
                    *vk -= g * dk;
                }
            }
        }
        next.fill(0.0);
    }
    for j in 0..n {
        d[j] = a[at(n - 1, j)];
        a[at(n - 1, j)] = 0.0;
    }
    a[at(n - 1, n - 1)] = 1.0;
    e[0] = 0.0;
}

/// Implicit-shift QL iteration on the tridiagonal matrix (`d`, `e[1..]`), applying every
/// rotation to the eigenvector rows of `a` when given.
fn tridiagonal_ql(
    mut a: Option<&mut [Real]>,
    n: usize,
    d: &mut [Real],
    e: &mut [Real],
) -> Result<(), EigenFailure> {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let mut f = 0.0;
    let mut tst1: Real = 0.0;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        let mut m = l;
        while m < n - 1 && e[m].abs() > Real::EPSILON * tst1 {
            m += 1;
        }
        if m > l {
            let mut iter = 0;
            loop {
                iter += 1;
                if iter > QL_MAX_ITERATIONS {
                    return Err(EigenFailure::NotConverged(l));
                }
                let g = d[l];
                let mut p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = libm::hypot(p, 1.0);
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let h = g - d[l];
                for di in &mut d[l + 2..n] {
                    *di -= h;
                }
                f += h;
                p = d[m];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..m).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    let g = c * e[i];
                    let h = c * p;
                    r = libm::hypot(p, e[i]);
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    if let Some(a) = a.as_deref_mut() {
                        let (lo, hi) = a[i * n..(i + 2) * n].split_at_mut(n);
                        for (vi, vi1) in lo.iter_mut().zip(hi.iter_mut()) {
                            let h = *vi1;
                            *vi1 = s * *vi + c * h;
                            *vi = c * *vi - s * h;
                        }
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                if e[l].abs() <= Real::EPSILON * tst1 {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
    Ok(())
}

/// Selection sort of the eigenvalues, swapping the eigenvector rows along (n is small and
/// this must not allocate).
fn sort_ascending(mut a: Option<&mut [Real]>, n: usize, d: &mut [Real]) {
    for i in 0..n - 1 {
        let mut k = i;
        for j in i + 1..n {
            if d[j] < d[k] {
                k = j;
            }
        }
        if k != i {
            d.swap(i, k);
            if let Some(a) = a.as_deref_mut() {
                let (lo, hi) = a.split_at_mut(k * n);
                lo[i * n..(i + 1) * n].swap_with_slice(&mut hi[..n]);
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
    fn eigen_matches_known_spectrum() {
        // [[2,1,0],[1,2,1],[0,1,2]] has eigenvalues 2 - √2, 2, 2 + √2.
        let m = [2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0];
        let (mut a, mut e, mut w) = (m, [0.0; 3], [0.0; 3]);
        symmetric_eigen(&mut a, 3, &mut e, &mut w).unwrap();
        let s = core::f64::consts::SQRT_2;
        // Backward stable: errors of a few ulps of ‖A‖ ≈ 3.4.
        for (got, want) in e.iter().zip([2.0 - s, 2.0, 2.0 + s]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        // Each row is a unit eigenvector: residual ‖A v - λ v‖ at rounding level.
        for k in 0..3 {
            let v = &a[k * 3..k * 3 + 3];
            for i in 0..3 {
                let mv: Real = (0..3).map(|j| m[i * 3 + j] * v[j]).sum();
                assert!((mv - e[k] * v[i]).abs() < 1e-14);
            }
            let norm: Real = v.iter().map(|x| x * x).sum();
            assert!((norm - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn eigenvalues_alone_equal_those_of_the_decomposition() {
        // A dense 9 x 9 symmetric matrix with integer entries.
        let n = 9;
        let m: alloc::vec::Vec<Real> = (0..n * n)
            .map(|k| {
                let (i, j) = (k / n, k % n);
                ((i * j * 7 + i + j) % 11) as Real - 5.0
            })
            .collect();
        let (mut a, mut b) = (m.clone(), m.clone());
        let (mut e1, mut e2, mut w) = ([0.0; 9], [0.0; 9], [0.0; 9]);
        symmetric_eigen(&mut a, n, &mut e1, &mut w).unwrap();
        symmetric_eigenvalues(&mut b, n, &mut e2, &mut w).unwrap();
        // Both backward stable on ‖A‖ ≈ 45: they agree to a few ulps of it.
        for (x, y) in e1.iter().zip(&e2) {
            assert!((x - y).abs() < 1e-12, "{x} vs {y}");
        }
        let trace: Real = (0..n).map(|i| m[i * n + i]).sum();
        assert!((e1.iter().sum::<Real>() - trace).abs() < 1e-12);
    }

    #[test]
    fn eigen_handles_diagonal_repeated_and_tiny_matrices() {
        // Already diagonal, unsorted, with a repeated eigenvalue: exact.
        let mut a = [3.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let (mut e, mut w) = ([0.0; 3], [0.0; 3]);
        symmetric_eigen(&mut a, 3, &mut e, &mut w).unwrap();
        assert_eq!(e, [1.0, 1.0, 3.0]);
        let mut one = [5.0];
        let (mut e1, mut w1) = ([0.0], [0.0]);
        symmetric_eigen(&mut one, 1, &mut e1, &mut w1).unwrap();
        assert_eq!((e1[0], one[0]), (5.0, 1.0));
        let mut bad = [1.0, Real::NAN, Real::NAN, 1.0];
        assert_eq!(
            symmetric_eigen(&mut bad, 2, &mut [0.0; 2], &mut [0.0; 2]),
            Err(EigenFailure::NonFinite)
        );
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
