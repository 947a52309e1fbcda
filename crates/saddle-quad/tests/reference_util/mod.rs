//! Shared helpers of the reference and flatness tests: finite differences with an error
//! bound, Gauss-Legendre quadrature.
#![allow(dead_code)]

use nalgebra::SMatrix;

/// Five-point central difference `(f(t-2h) - 8 f(t-h) + 8 f(t+h) - f(t+2h)) / 12h`.
///
/// Truncation error `h⁴/30 |f^(5)|`; round-off at most `(1+8+8+1)/12 ε M / h = 1.5 ε M / h`
/// for exactly rounded samples of magnitude `M`.
pub fn fd5<const R: usize, const C: usize>(
    f: &impl Fn(f64) -> SMatrix<f64, R, C>,
    t: f64,
    h: f64,
) -> SMatrix<f64, R, C> {
    (f(t - 2.0 * h) - f(t - h) * 8.0 + f(t + h) * 8.0 - f(t + 2.0 * h)) / (12.0 * h)
}

/// A finite-difference derivative with a justified error bound.
pub struct FdEstimate<const R: usize, const C: usize> {
    /// The derivative estimate at step `h`.
    pub value: SMatrix<f64, R, C>,
    /// Bound on its error, per component.
    pub bound: SMatrix<f64, R, C>,
}

/// `fd5` at steps `h` and `2h`, with a per-component error bound:
///
/// - truncation: the stencil's error scales as `h⁴`, so `FD(2h)` carries 16 times the
///   truncation error of `FD(h)` and `|FD(h) - FD(2h)| ≈ 15 e(h)`: using the whole difference
///   as the bound leaves a 15x margin (Richardson). A wrong analytic derivative is not hidden
///   by this: both FD values agree with the *true* derivative, not with the wrong formula;
/// - round-off: `1.5 ε M / h` per estimate with exactly rounded samples of magnitude `M`; the
///   samples here come out of a few libm calls and products (a few ulps each), so
///   `20 ε M / h` bounds it with a margin of about 3. `M` is the largest magnitude over the
///   stencil and over all components (a component crossing zero still carries the rounding
///   of the terms that cancelled in it), at least `floor`; times `cond`, the relative
///   condition of a sample at a rounded time: the sample times `t ± h` are themselves rounded
///   (error `ε |t|`), and a sinusoid's argument `s = ω t + φ` carries an absolute error
///   `ε |s|`, so pass `cond = 1 + |s|` (or `1 + |t| / time scale`), `1` when `t` is small.
pub fn fd_with_bound<const R: usize, const C: usize>(
    f: &impl Fn(f64) -> SMatrix<f64, R, C>,
    t: f64,
    h: f64,
    cond: f64,
    floor: f64,
) -> FdEstimate<R, C> {
    let a = fd5(f, t, h);
    let b = fd5(f, t, 2.0 * h);
    let mut m = floor;
    for k in [-4.0, -2.0, -1.0, 0.0, 1.0, 2.0, 4.0] {
        m = m.max(f(t + k * h).amax());
    }
    let round = 20.0 * cond * f64::EPSILON * m / h;
    let bound = (a - b).abs().add_scalar(round);
    FdEstimate { value: a, bound }
}

/// Asserts `|analytic - FD| <= bound` per component, naming the quantity on failure.
pub fn assert_fd<const R: usize, const C: usize>(
    what: &str,
    t: f64,
    analytic: &SMatrix<f64, R, C>,
    est: &FdEstimate<R, C>,
) {
    for i in 0..R {
        for j in 0..C {
            let err = (analytic[(i, j)] - est.value[(i, j)]).abs();
            assert!(
                err <= est.bound[(i, j)],
                "{what} at t = {t}, component ({i},{j}): analytic {} vs FD {}, error {err:e} > bound {:e}",
                analytic[(i, j)],
                est.value[(i, j)],
                est.bound[(i, j)]
            );
        }
    }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]`, by Newton iteration on `P_n`.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        // Chebyshev-like initial guess of the i-th root.
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            // p1 = P_n(z), p0 = P_{n-1}(z); P_n' = n (z P_n - P_{n-1}) / (z² - 1).
            dp = n as f64 * (z * p1 - p0) / (z * z - 1.0);
            let dz = p1 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}

/// `∫_a^b f` by `n`-point Gauss-Legendre (exact for polynomials of degree `2n - 1`).
pub fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let (x, w) = gauss_legendre(n);
    let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
    x.iter()
        .zip(&w)
        .map(|(xi, wi)| wi * f(mid + half * xi))
        .sum::<f64>()
        * half
}
