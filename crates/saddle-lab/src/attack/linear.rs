//! The H∞ norm of a stable linear system `ẋ = A x + B w`, `z = C x`: the largest gain
//! `‖z‖₂/‖w‖₂` over finite-energy inputs, `sup_ω σ_max(C (jωI − A)⁻¹ B)`.
//!
//! It is found by the bounded-real lemma: for Hurwitz `A`, `‖G‖∞ < γ` exactly when
//! `A'P + PA + C'C + γ⁻² P B B' P = 0` has a stabilizing solution `P ⪰ 0` (the GARE of
//! eq. 14's game with no operator). That is [`solve_riccati`] with `S = −γ⁻² B B'`, whose
//! Hamiltonian test decides feasibility, so the norm is the γ* of this game, found by the
//! same bisection as [`crate::riccati::gamma_star`]: the lower end starts at the largest
//! `σ_max` of a frequency grid (a true lower bound), the upper end doubles until feasible.
//! The peak frequency and the worst input direction (the right singular vector) are then
//! refined by golden-section search on `σ_max(G(jω))` around the best grid point.

use nalgebra::{Complex, DMatrix};

use crate::riccati::{solve_riccati, spectral_abscissa, RiccatiError, RiccatiOptions};

/// Why a norm could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NormError {
    /// The matrices do not fit together (`A` n×n, `B` n×m, `C` p×n, all finite).
    #[error("{0}")]
    Shape(String),
    /// `A` is not Hurwitz: the gain is unbounded.
    #[error(
        "the closed loop is not stable (spectral abscissa {spectral_abscissa:e}): unbounded gain"
    )]
    Unstable {
        /// Largest real part of the eigenvalues of `A` (NaN if they were not computable).
        spectral_abscissa: f64,
    },
    /// The relative tolerance of [`hinf_norm_precise`] is not in `[1e-15, 1e-3]`.
    #[error("rtol = {rtol:e}: the relative tolerance must be in [1e-15, 1e-3]")]
    Tolerance {
        /// The tolerance given.
        rtol: f64,
    },
    /// No feasible γ below `1e12` times the grid's lower bound (numerically not bounded).
    #[error("no attenuation level up to {tried:e} is feasible")]
    NoUpperBound {
        /// Largest γ tried.
        tried: f64,
    },
}

/// The H∞ norm with where it is reached.
#[derive(Clone, Debug, PartialEq)]
pub struct HinfNorm {
    /// `‖G‖∞` (upper end of the final bisection bracket).
    pub gain: f64,
    /// Lower end of the bracket (infeasible γ, or the grid's peak when above it).
    pub lower: f64,
    /// Peak frequency ω (rad/s); 0 for a peak at DC.
    pub frequency: f64,
    /// `σ_max(G(jω))` at [`Self::frequency`] (within the bracket up to the search's tolerance).
    pub peak_sigma: f64,
    /// Magnitudes of the worst input direction's entries (unit 2-norm).
    pub direction: Vec<f64>,
    /// Phases (rad) of the worst input direction's entries, the largest entry at phase 0:
    /// the worst sinusoid is `w_i(t) = direction_i sin(ω t + phase_i)`.
    pub phase: Vec<f64>,
}

/// Relative width at which the bisection stops.
const REL_TOL: f64 = 1e-7;

/// `σ_max` and the right singular vector of `C (jωI − A)⁻¹ B`.
pub fn frequency_response(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    omega: f64,
) -> (f64, Vec<Complex<f64>>) {
    let n = a.nrows();
    let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
        let d = if i == j {
            Complex::new(0.0, omega)
        } else {
            Complex::new(0.0, 0.0)
        };
        d - Complex::new(a[(i, j)], 0.0)
    });
    let bc = b.map(|x| Complex::new(x, 0.0));
    let x = m
        .lu()
        .solve(&bc)
        .unwrap_or_else(|| DMatrix::from_element(n, b.ncols(), Complex::new(f64::INFINITY, 0.0)));
    let g = c.map(|x| Complex::new(x, 0.0)) * x;
    largest_singular(&g)
}

/// `σ_max(g)` and its right singular vector (the eigenvector of `gᴴg` with the largest
/// eigenvalue; `gᴴg` is at most m×m).
pub(crate) fn largest_singular(g: &DMatrix<Complex<f64>>) -> (f64, Vec<Complex<f64>>) {
    let svd = g.clone().svd(false, true);
    let vt = svd.v_t.expect("asked for V");
    let (k, s) = svd.singular_values.iter().copied().enumerate().fold(
        (0, f64::NEG_INFINITY),
        |b, (i, s)| if s > b.1 { (i, s) } else { b },
    );
    let v = (0..vt.ncols()).map(|j| vt[(k, j)].conj()).collect();
    (s, v)
}

/// Magnitudes and phases of `v`, rotated so its largest entry has phase 0, as the worst
/// sinusoid's amplitudes and phases (`Re(v e^{jωt})` with `v` rotated by `j`: a sine).
pub(crate) fn polar(v: &[Complex<f64>]) -> (Vec<f64>, Vec<f64>) {
    let big = v.iter().copied().fold(Complex::new(0.0, 0.0), |b, x| {
        if x.norm() > b.norm() {
            x
        } else {
            b
        }
    });
    let rot = if big.norm() > 0.0 {
        big.conj() / big.norm()
    } else {
        Complex::new(1.0, 0.0)
    };
    let w: Vec<Complex<f64>> = v.iter().map(|x| x * rot).collect();
    (
        w.iter().map(|x| x.norm()).collect(),
        w.iter().map(|x| x.arg()).collect(),
    )
}

/// Golden-section maximisation of `f` on `[lo, hi]` (unimodal near the grid's best point).
pub(crate) fn golden_max(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, iters: usize) -> f64 {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..iters {
        if f1 < f2 {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + r * (hi - lo);
            f2 = f(x2);
        } else {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - r * (hi - lo);
            f1 = f(x1);
        }
    }
    if f1 > f2 {
        x1
    } else {
        x2
    }
}

/// Log-spaced frequency grid from `lo` to `hi` rad/s with `n` points, plus DC first.
pub(crate) fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let mut g = vec![0.0];
    let (l0, l1) = (lo.ln(), hi.ln());
    g.extend((0..n).map(|i| (l0 + (l1 - l0) * i as f64 / (n - 1) as f64).exp()));
    g
}

/// Refines the peak of `sigma` over `grid`: the best grid point, then golden section between
/// its neighbours. Returns `(ω, σ(ω))`.
pub(crate) fn refine_peak(sigma: impl Fn(f64) -> f64, grid: &[f64]) -> (f64, f64) {
    let vals: Vec<f64> = grid.iter().map(|w| sigma(*w)).collect();
    let k = (0..vals.len()).fold(0, |b, i| if vals[i] > vals[b] { i } else { b });
    let lo = if k == 0 { 0.0 } else { grid[k - 1] };
    let hi = grid[(k + 1).min(grid.len() - 1)];
    let w = golden_max(&sigma, lo, hi, 60);
    let s = sigma(w);
    if s > vals[k] {
        (w, s)
    } else {
        (grid[k], vals[k])
    }
}

/// Checks that `(A, B, C)` fit together, are finite, and that `A` is Hurwitz.
fn check_stable_system(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<(), NormError> {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n || c.ncols() != n || n == 0 {
        return Err(NormError::Shape(format!(
            "A is {}x{}, B {}x{}, C {}x{}: need A n x n, B n x m, C p x n, n > 0",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            c.nrows(),
            c.ncols()
        )));
    }
    if a.iter()
        .chain(b.iter())
        .chain(c.iter())
        .any(|x| !x.is_finite())
    {
        return Err(NormError::Shape("A, B and C must be finite".into()));
    }
    let abscissa = spectral_abscissa(a).unwrap_or(f64::NAN);
    if abscissa.is_nan() || abscissa >= 0.0 {
        return Err(NormError::Unstable {
            spectral_abscissa: abscissa,
        });
    }
    Ok(())
}

/// The frequency grid of the norm searches, spanning the system's own time scales: `|λ|`
/// of its modes from the slowest to the fastest, two decades beyond each end.
fn system_grid(a: &DMatrix<f64>) -> Vec<f64> {
    let mags: Vec<f64> = crate::riccati::eigenvalues(a)
        .unwrap_or_default()
        .iter()
        .map(|l| l.norm())
        .filter(|m| *m > 0.0)
        .collect();
    let wmin = mags.iter().copied().fold(f64::INFINITY, f64::min).min(1.0) * 1e-2;
    let wmax = mags.iter().copied().fold(0.0, f64::max).max(1.0) * 1e2;
    grid(wmin, wmax, 400)
}

/// `‖C (sI − A)⁻¹ B‖∞` for Hurwitz `A` (module docs).
pub fn hinf_norm(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<HinfNorm, NormError> {
    check_stable_system(a, b, c)?;
    let g = system_grid(a);
    let sigma = |w: f64| frequency_response(a, b, c, w).0;
    let (w_peak, s_peak) = refine_peak(sigma, &g);
    let q = c.transpose() * c;
    let bbt = b * b.transpose();
    let opts = RiccatiOptions::default();
    let feasible = |gamma: f64| -> bool {
        let s = &bbt * (-1.0 / (gamma * gamma));
        match solve_riccati(a, &s, &q, &opts) {
            Ok(_) => true,
            Err(RiccatiError::Input(_)) => false,
            Err(_) => false,
        }
    };
    let mut lo = s_peak;
    let mut hi = s_peak.max(f64::MIN_POSITIVE) * 1.001;
    let mut tries = 0;
    while !feasible(hi) {
        lo = hi;
        hi *= 2.0;
        tries += 1;
        if tries > 40 {
            return Err(NormError::NoUpperBound { tried: hi });
        }
    }
    while hi - lo > REL_TOL * hi {
        let mid = 0.5 * (lo + hi);
        if feasible(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let (_, v) = frequency_response(a, b, c, w_peak);
    let (direction, phase) = polar(&v);
    Ok(HinfNorm {
        gain: hi,
        lower: lo,
        frequency: w_peak,
        peak_sigma: s_peak,
        direction,
        phase,
    })
}

/// Hamiltonian eigenvalues with `|Re λ| <= IMAGINARY_AXIS · ‖H‖₁` count as on the axis in
/// [`hinf_norm_precise`]. Rounding moves the near-double imaginary pair of `H(γ)` at a γ
/// just below the norm off the axis by about `√eps · ‖H‖` (1.5e-8): the threshold sits
/// above that, and below the `≈ √(2·rtol)` relative distance from the axis of the
/// eigenvalues at `(1 + 2 rtol)` times the norm.
const IMAGINARY_AXIS: f64 = 1e-7;

/// `‖C (sI − A)⁻¹ B‖∞` for Hurwitz `A` to relative accuracy `rtol` (`1e-15 <= rtol <=
/// 1e-3`), by the two-step iteration of Bruinsma and Steinbuch (1990; Boyd, Balakrishnan
/// and Kabamba 1989): `γ` has a singular value of `G(jω)` equal to it exactly at the
/// imaginary-axis eigenvalues `jω` of the Hamiltonian
///
/// ```text
///   H(γ) = [[A, γ⁻² B B'], [−C'C, −A']],
/// ```
///
/// so from a lower bound `γ_lo` (the peak of `σ_max` on the frequency grid, refined by
/// golden section) the test at `γ = (1 + 2 rtol) γ_lo` either finds no imaginary
/// eigenvalue (`γ` is an upper bound: done) or intervals `[ω_i, ω_{i+1}]` on which
/// `σ_max > γ`, whose midpoints give a larger lower bound; the iteration converges
/// quadratically. [`HinfNorm::gain`] is the upper end `γ`, [`HinfNorm::lower`] the peak
/// `σ_max` found (at [`HinfNorm::frequency`]). The bisection of [`hinf_norm`] decides
/// feasibility by a Riccati solve, whose sign iteration stalls 1e-9 to 3e-9 above the
/// norm; the eigenvalue test resolves the bracket to rounding.
pub fn hinf_norm_precise(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    rtol: f64,
) -> Result<HinfNorm, NormError> {
    // Written so that NaN fails too.
    if !((1e-15..=1e-3).contains(&rtol)) {
        return Err(NormError::Tolerance { rtol });
    }
    check_stable_system(a, b, c)?;
    let n = a.nrows();
    let sigma = |w: f64| frequency_response(a, b, c, w).0;
    let (mut w_lo, mut lo) = refine_peak(sigma, &system_grid(a));
    let bbt = b * b.transpose();
    let ctc = c.transpose() * c;
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((n, 0), (n, n)).copy_from(&(-&ctc));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    // Quadratic convergence needs a handful of steps; the cap only bounds a pathological
    // case, whose result is still the bracket [lo, (1 + 2 rtol) lo].
    for _ in 0..100 {
        if lo == 0.0 {
            // G = 0 (B or C zero): the norm is 0.
            break;
        }
        let gamma = (1.0 + 2.0 * rtol) * lo;
        h.view_mut((0, n), (n, n))
            .copy_from(&(&bbt * (1.0 / (gamma * gamma))));
        let scale = crate::riccati::sign::norm1(&h);
        let Some(ev) = crate::riccati::eigenvalues_balanced(&h) else {
            break;
        };
        let mut omegas: Vec<f64> = ev
            .iter()
            .filter(|l| l.re.abs() <= IMAGINARY_AXIS * scale)
            .map(|l| l.im.abs())
            .collect();
        if omegas.is_empty() {
            break;
        }
        omegas.sort_by(f64::total_cmp);
        omegas.dedup_by(|x, y| (*x - *y).abs() <= f64::EPSILON * scale);
        // Midpoints of consecutive crossings, and a lone crossing itself.
        let probes: Vec<f64> = if omegas.len() == 1 {
            omegas.clone()
        } else {
            omegas.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()
        };
        let (w_best, s_best) = probes
            .iter()
            .map(|&w| (w, sigma(w)))
            .fold((w_lo, lo), |b, x| if x.1 > b.1 { x } else { b });
        if s_best <= lo {
            // The crossings are rounding's: no frequency beats the lower bound.
            break;
        }
        (w_lo, lo) = (w_best, s_best);
    }
    let (_, v) = frequency_response(a, b, c, w_lo);
    let (direction, phase) = polar(&v);
    Ok(HinfNorm {
        gain: (1.0 + 2.0 * rtol) * lo,
        lower: lo,
        frequency: w_lo,
        peak_sigma: lo,
        direction,
        phase,
    })
}

/// The closed loop of the state feedback `u = −K x` on `ẋ = A x + B u + D w` with performance
/// output `z = [Q^{1/2} x; R^{1/2} u]` for diagonal `Q`, `R` given as their diagonals:
/// `(A − BK, D, [Q^{1/2}; −R^{1/2} K])`, the linearised hover loop of a linear controller.
pub fn state_feedback_loop(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    k: &DMatrix<f64>,
    q: &[f64],
    r: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let acl = a - b * k;
    let mut c = DMatrix::zeros(n + m, n);
    for i in 0..n {
        c[(i, i)] = q[i].sqrt();
    }
    for i in 0..m {
        for j in 0..n {
            c[(n + i, j)] = -r[i].sqrt() * k[(i, j)];
        }
    }
    (acl, d.clone(), c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    #[test]
    fn first_order_lag_peaks_at_dc() {
        // G = 1/(s + a): ‖G‖∞ = 1/a at ω = 0.
        let a = 2.5;
        let h = hinf_norm(&m(1, 1, &[-a]), &m(1, 1, &[1.0]), &m(1, 1, &[1.0])).unwrap();
        // Bisection to 1e-7 relative: the bracket is the only error.
        assert!((h.gain - 1.0 / a).abs() < 2e-7 / a, "{}", h.gain);
        assert!(h.lower <= 1.0 / a + 1e-15 && h.gain >= 1.0 / a - 1e-15);
        assert_eq!(h.frequency, 0.0);
    }

    #[test]
    fn resonant_second_order_matches_the_closed_form() {
        // G = ωn² / (s² + 2ζωn s + ωn²): peak 1/(2ζ√(1−ζ²)) at ωn√(1−2ζ²) for ζ < 1/√2.
        for (wn, zeta) in [(0.8, 0.1), (3.0, 0.3), (20.0, 0.05)] {
            let a = m(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * zeta * wn]);
            let b = m(2, 1, &[0.0, wn * wn]);
            let c = m(1, 2, &[1.0, 0.0]);
            let h = hinf_norm(&a, &b, &c).unwrap();
            let peak = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
            let wp = wn * (1.0 - 2.0 * zeta * zeta).sqrt();
            assert!((h.gain - peak).abs() < 1e-6 * peak, "{} vs {peak}", h.gain);
            // Golden section to 60 steps: the frequency to 1e-4 relative (σ is flat at the
            // peak, so ω is known to about the square root of the σ tolerance).
            assert!(
                (h.frequency - wp).abs() < 1e-4 * wp,
                "{} vs {wp}",
                h.frequency
            );
            assert!((h.peak_sigma - peak).abs() < 1e-9 * peak);
        }
    }

    #[test]
    fn precise_norm_of_a_resonance_is_the_closed_form() {
        // The closed form of `resonant_second_order_matches_the_closed_form`, to 1e-12: the
        // bracket [lower, gain] is 2e-12 wide and holds the peak up to its rounding.
        for (wn, zeta) in [(0.8, 0.1), (3.0, 0.3), (20.0, 0.05), (5.0, 0.01)] {
            let a = m(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * zeta * wn]);
            let b = m(2, 1, &[0.0, wn * wn]);
            let c = m(1, 2, &[1.0, 0.0]);
            let h = hinf_norm_precise(&a, &b, &c, 1e-12).unwrap();
            let peak = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
            assert!(h.lower <= peak * (1.0 + 1e-14), "{} vs {peak}", h.lower);
            assert!(h.gain >= peak * (1.0 - 1e-14), "{} vs {peak}", h.gain);
            assert!(h.gain - h.lower <= 2.1e-12 * h.lower);
            let wp = wn * (1.0 - 2.0 * zeta * zeta).sqrt();
            // σ is flat at the peak: ω to about the square root of the rounding of σ.
            assert!(
                (h.frequency - wp).abs() < 1e-6 * wp,
                "{} vs {wp}",
                h.frequency
            );
        }
    }

    #[test]
    fn precise_norm_lies_in_the_bisections_bracket() {
        // Two algorithms, one norm: the Riccati bisection's bracket (1e-7 wide, its upper
        // end feasible) holds the eigenvalue iteration's value.
        let a = m(3, 3, &[-1.0, 2.0, 0.0, -2.0, -1.0, 0.5, 0.0, 0.3, -0.2]);
        let b = m(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.5, -0.3]);
        let c = m(2, 3, &[1.0, 0.0, 1.0, 0.0, 2.0, 0.0]);
        let coarse = hinf_norm(&a, &b, &c).unwrap();
        let fine = hinf_norm_precise(&a, &b, &c, 1e-13).unwrap();
        assert!(fine.gain <= coarse.gain * (1.0 + 1e-12));
        assert!(fine.gain >= coarse.lower * (1.0 - 1e-12));
        // And σ_max at the reported frequency is the norm: the peak is attained there.
        let (s, _) = frequency_response(&a, &b, &c, fine.frequency);
        assert!((s - fine.lower).abs() <= 1e-14 * s);
    }

    #[test]
    fn precise_norm_refuses_a_bad_tolerance_and_an_unstable_system() {
        let (a, b, c) = (m(1, 1, &[-1.0]), m(1, 1, &[1.0]), m(1, 1, &[1.0]));
        for rtol in [0.0, 1e-16, 0.1, f64::NAN] {
            let e = hinf_norm_precise(&a, &b, &c, rtol).unwrap_err();
            assert!(matches!(e, NormError::Tolerance { .. }), "{rtol}");
        }
        let e = hinf_norm_precise(&m(1, 1, &[0.1]), &b, &c, 1e-12).unwrap_err();
        assert!(matches!(e, NormError::Unstable { .. }));
        // 1/(s + 1): the norm 1 at DC.
        let h = hinf_norm_precise(&a, &b, &c, 1e-12).unwrap();
        assert!((h.gain - 1.0).abs() <= 3e-12 && h.frequency < 1e-6);
    }

    #[test]
    fn unstable_loops_are_refused() {
        let e = hinf_norm(&m(1, 1, &[0.1]), &m(1, 1, &[1.0]), &m(1, 1, &[1.0])).unwrap_err();
        assert!(matches!(e, NormError::Unstable { .. }));
    }

    #[test]
    fn two_channels_pick_the_stronger_direction() {
        // Diagonal plant 1/(s+1) and 3/(s+1): the worst input is the second channel, gain 3.
        let a = m(2, 2, &[-1.0, 0.0, 0.0, -1.0]);
        let b = m(2, 2, &[1.0, 0.0, 0.0, 3.0]);
        let c = DMatrix::identity(2, 2);
        let h = hinf_norm(&a, &b, &c).unwrap();
        assert!((h.gain - 3.0).abs() < 1e-6);
        assert!(h.direction[0].abs() < 1e-9 && (h.direction[1] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn gare_closed_loop_attenuates_below_gamma() {
        // DESIGN.md §5 problem 2: at γ = 5 > γ* = 3.4647 the saddle-point operator's closed
        // loop has ‖z‖/‖d‖ < γ (the game's guarantee); at γ close to γ* it is near γ.
        let a = m(
            3,
            3,
            &[
                -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
            ],
        );
        let b = m(3, 1, &[0.0, 0.0, 1.0]);
        let d = m(3, 1, &[1.0, 0.0, 0.0]);
        let (q, r) = (DMatrix::identity(3, 3), DMatrix::identity(1, 1));
        for gamma in [3.6, 5.0, 10.0] {
            let sol = crate::riccati::gare(&a, &b, &d, &q, &r, gamma).unwrap();
            let (acl, dd, c) = state_feedback_loop(&a, &b, &d, &sol.k, &[1.0; 3], &[1.0]);
            let h = hinf_norm(&acl, &dd, &c).unwrap();
            assert!(h.gain < gamma, "γ = {gamma}: {}", h.gain);
            // And above γ* itself: no controller does better than γ*.
            assert!(h.gain >= 3.464686 * (1.0 - 1e-6), "{}", h.gain);
        }
    }
}
