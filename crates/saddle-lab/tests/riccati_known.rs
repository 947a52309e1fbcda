//! Riccati, Lyapunov and γ* solvers against independently known answers (DESIGN.md §5).

use nalgebra::{DMatrix, DVector};
use saddle_core::test_models;
use saddle_lab::riccati::{
    care, gamma_star, gare, is_hurwitz, lyapunov, riccati_residual, sign::matrix_sign,
};

/// Row-major matrix literal.
fn mat(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, v)
}

fn vl_a() -> DMatrix<f64> {
    mat(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    )
}

fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax()
}

/// Problem 1 (Vamvoudakis-Lewis 2010, `saddle_core::test_models`). The reference is printed
/// with 6 decimals, so it is exact to ±5e-7; 1e-6 is the tightest tolerance that reference
/// supports.
#[test]
fn care_problem_1_matches_published_p() {
    let (m, answer) = test_models::vl2010_linear();
    assert_eq!(m.system.a, vl_a());
    let b = m.system.b.clone();
    let sol = care(&m.system.a, &b, &m.q, &m.r).unwrap();
    let p_ref = answer.p.unwrap();
    assert!(max_abs_diff(&sol.p, &p_ref) <= 1e-6, "P = {}", sol.p);
    // Backward error at rounding level: a few hundred ulps at most for a 3x3 problem.
    assert!(sol.relative_residual < 1e-13, "{}", sol.relative_residual);
    println!(
        "problem 1: |P - P_ref| = {:e}, residual {:e}, sign its {}, Newton {}",
        max_abs_diff(&sol.p, &p_ref),
        sol.relative_residual,
        sol.sign_iterations,
        sol.newton_steps
    );
    assert!(is_hurwitz(&sol.closed_loop));
    assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
    // K = R⁻¹B'P is the last row of P here.
    assert!(max_abs_diff(&sol.k, &sol.p.rows(2, 1).into_owned()) < 1e-15);
}

/// Problem 4 (MATLAB `care` documentation). The published P has 4 decimals, so it is checked
/// to 5e-5; the 1e-6 (in fact 1e-10) check is against the exact solution obtained by
/// eliminating p11 and p22 analytically and solving the remaining scalar equation for p12 by
/// bisection to 1e-15.
#[test]
fn care_problem_4_matches_matlab_and_closed_form() {
    let (m, answer) = test_models::matlab_care();
    let c = mat(1, 2, &[1.0, -1.0]);
    assert_eq!(m.q, c.transpose() * &c);
    let sol = care(&m.system.a, &m.system.b, &m.q, &m.r).unwrap();
    let p_matlab = answer.p.unwrap();
    assert!(max_abs_diff(&sol.p, &p_matlab) <= 5e-5, "P = {}", sol.p);

    // (2,2): p22²/3 - 2 p22 - 4 p12 - 1 = 0  ->  p22 = 3 + sqrt(12 + 12 p12)   (p22 > 0)
    // (1,1): -6 p11 + 2 p12 - p12²/3 + 1 = 0 ->  p11 = (2 p12 - p12²/3 + 1) / 6
    // (1,2): 2 p11 - 2 p12 + p22 - p12 p22 / 3 - 1 = 0     (solve for p12)
    let p22 = |p12: f64| 3.0 + (12.0 + 12.0 * p12).sqrt();
    let p11 = |p12: f64| (2.0 * p12 - p12 * p12 / 3.0 + 1.0) / 6.0;
    let f = |p12: f64| 2.0 * p11(p12) - 2.0 * p12 + p22(p12) - p12 * p22(p12) / 3.0 - 1.0;
    let (mut lo, mut hi) = (1.0, 3.0);
    assert!(f(lo) * f(hi) < 0.0);
    while hi - lo > 1e-15 {
        let mid = 0.5 * (lo + hi);
        if f(mid) * f(lo) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let x = 0.5 * (lo + hi);
    let p_exact = mat(2, 2, &[p11(x), x, x, p22(x)]);
    // Conditioning of this 2x2 problem is O(10), so 1e-10 leaves four orders of margin
    // over rounding while being far inside the brief's 1e-6.
    assert!(
        max_abs_diff(&sol.p, &p_exact) <= 1e-10,
        "{} vs {}",
        sol.p,
        p_exact
    );
    println!(
        "problem 4: |P - P_exact| = {:e}",
        max_abs_diff(&sol.p, &p_exact)
    );
}

/// Problem 2 (Vamvoudakis-Lewis 2012), γ = 5; reference to 6 decimals -> 1e-6.
#[test]
fn gare_problem_2_matches_published_p() {
    let (m, answer) = test_models::vl2012_zero_sum();
    let (b, d) = (&m.system.b, &m.system.d);
    let sol = gare(&m.system.a, b, d, &m.q, &m.r, m.gamma.unwrap()).unwrap();
    let p_ref = answer.p.unwrap();
    assert!(max_abs_diff(&sol.p, &p_ref) <= 1e-6, "P = {}", sol.p);
    assert!(sol.relative_residual < 1e-13, "{}", sol.relative_residual);
    assert!(is_hurwitz(&sol.closed_loop));
    println!(
        "problem 2: |P - P_ref| = {:e}, residual {:e}",
        max_abs_diff(&sol.p, &p_ref),
        sol.relative_residual
    );
    // L = γ⁻² D'P is the first row of P over 25.
    let l_ref = sol.p.rows(0, 1) / 25.0;
    assert!(max_abs_diff(&sol.l, &l_ref.into_owned()) < 1e-15);
}

/// γ* of problem 2: the reference 3.464686 has 6 decimals (±5e-7) and the bisection stops at
/// a bracket of 1e-7 relative (3.5e-7), so 1e-5 holds with more than a decade to spare.
#[test]
fn gamma_star_problem_2() {
    let (m, answer) = test_models::vl2012_zero_sum();
    let (b, d, q, r) = (m.system.b, m.system.d, m.q, m.r);
    let g = gamma_star(&vl_a(), &b, &d, &q, &r).unwrap();
    let published = answer.gamma_star.unwrap();
    assert!((g.gamma - published).abs() <= 1e-5, "γ* = {}", g.gamma);
    assert!(g.gamma - g.lower <= 1e-7 * g.gamma);
    assert!(g.iterations > 10 && g.iterations < 60, "{}", g.iterations);
    println!(
        "problem 2: γ* = {:.9} (bracket [{:.9}, {:.9}]), {} bisection steps, {} GARE solves",
        g.gamma, g.lower, g.gamma, g.iterations, g.evaluations
    );
    // Feasible just above, infeasible just below (1e-4 relative, far outside the bracket).
    assert!(gare(&vl_a(), &b, &d, &q, &r, g.gamma * (1.0 + 1e-4)).is_ok());
    assert!(gare(&vl_a(), &b, &d, &q, &r, g.gamma * (1.0 - 1e-4)).is_err());
}

/// No adversary: γ* = 0 and the CARE solution comes back.
#[test]
fn gamma_star_without_adversary_is_zero() {
    let b = mat(3, 1, &[0.0, 0.0, 1.0]);
    let d = DMatrix::zeros(3, 1);
    let g = gamma_star(
        &vl_a(),
        &b,
        &d,
        &DMatrix::identity(3, 3),
        &mat(1, 1, &[1.0]),
    )
    .unwrap();
    assert_eq!(g.gamma, 0.0);
    let p1 = test_models::vl2010_linear().1.p.unwrap();
    assert!((g.solution.p[(0, 0)] - p1[(0, 0)]).abs() <= 1e-6);
}

/// Lyapunov with diagonal A has the closed form X_ij = -Q_ij / (a_i + a_j).
#[test]
fn lyapunov_diagonal_closed_form() {
    let a = DMatrix::from_diagonal(&DVector::from_vec(vec![-1.0, -2.0, -0.5]));
    let q = mat(3, 3, &[2.0, 1.0, 0.3, 1.0, 3.0, -0.2, 0.3, -0.2, 1.0]);
    let x = lyapunov(&a, &q).unwrap();
    for i in 0..3 {
        for j in 0..3 {
            let exact = -q[(i, j)] / (a[(i, i)] + a[(j, j)]);
            // Exact arithmetic up to a few roundings per entry.
            assert!((x[(i, j)] - exact).abs() <= 1e-14, "({i},{j})");
        }
    }
}

/// Lyapunov on a non-normal A: the residual is at rounding level.
#[test]
fn lyapunov_residual_non_normal() {
    let a = mat(3, 3, &[-1.0, 50.0, 0.0, 0.0, -2.0, 30.0, 0.0, 0.0, -0.3]);
    let q = DMatrix::identity(3, 3);
    let x = lyapunov(&a, &q).unwrap();
    let r = a.transpose() * &x + &x * &a + &q;
    let scale = 2.0 * (&x * &a).norm() + q.norm();
    assert!(r.norm() / scale < 1e-13, "{}", r.norm() / scale);
    assert!(
        x.clone().cholesky().is_some(),
        "X must be positive definite"
    );
}

/// Sign of V diag(λ) V⁻¹ is V diag(sign Re λ) V⁻¹.
#[test]
fn matrix_sign_of_diagonalisable_matrix() {
    let v = mat(
        4,
        4,
        &[
            1.0, 2.0, 0.0, 1.0, 0.0, 1.0, 3.0, 0.0, 1.0, 0.0, 1.0, 2.0, 0.0, 1.0, 1.0, 1.0,
        ],
    );
    let vinv = v.clone().try_inverse().unwrap();
    let lam = DMatrix::from_diagonal(&DVector::from_vec(vec![-3.0, -0.01, 0.2, 40.0]));
    let sgn = DMatrix::from_diagonal(&DVector::from_vec(vec![-1.0, -1.0, 1.0, 1.0]));
    let z = &v * lam * &vinv;
    let exact = &v * sgn * &vinv;
    let s = matrix_sign(&z, 1e-12, 100).unwrap();
    assert!(s.converged);
    // κ(V) ~ 20 and eigenvalues spread over 4 decades: 1e-11 allows κ² eps-level error.
    assert!((&s.sign - &exact).amax() <= 1e-11, "{}", s.sign);
    assert!(s.iterations <= 15, "{}", s.iterations);
}

/// The residual helper is zero at an exact solution: scalar CARE 2ap - p²/r·b² + q = 0.
#[test]
fn scalar_care_closed_form() {
    let (a, b, q, r) = (0.7_f64, 2.0_f64, 3.0_f64, 0.5_f64);
    // p = r (a + sqrt(a² + b² q / r)) / b²
    let p = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
    let sol = care(
        &mat(1, 1, &[a]),
        &mat(1, 1, &[b]),
        &mat(1, 1, &[q]),
        &mat(1, 1, &[r]),
    )
    .unwrap();
    assert!((sol.p[(0, 0)] - p).abs() <= 1e-14 * p);
    let s = mat(1, 1, &[b * b / r]);
    assert!(riccati_residual(&mat(1, 1, &[a]), &s, &mat(1, 1, &[q]), &sol.p) < 1e-15);
}

/// Regression (found by `riccati_props`): nalgebra's Schur QR cycles forever on this 6x6
/// Hamiltonian for every tolerance and iteration cap; `eigenvalues` must recover through
/// its perturbed retry and the GARE must solve. Checks: Hamiltonian eigenvalues come in
/// `±λ` pairs (1e-12 absolute on |λ| ~ 1-2.5, rounding of the retry shift), trace 0.
#[test]
fn regression_schur_cycle_on_hamiltonian() {
    let a = DMatrix::from_vec(
        3,
        3,
        vec![
            -0.945360339332774,
            0.761576074098815,
            -0.2868401817243081,
            0.7339375459560323,
            0.6200107708771393,
            0.0,
            0.0,
            0.18928858031548704,
            0.6518776573781162,
        ],
    );
    let b = mat(3, 1, &[0.3, -0.5, 1.0]);
    let d = mat(3, 1, &[1.0, 0.2, 0.0]);
    let alpha = 0.4573411334250354;
    let gamma = 20.0 * f64::sqrt(alpha);
    let s = &b * b.transpose() / alpha - &d * d.transpose() / (gamma * gamma);
    let q = DMatrix::<f64>::identity(3, 3) * alpha;
    let mut h = DMatrix::<f64>::zeros(6, 6);
    h.view_mut((0, 0), (3, 3)).copy_from(&a);
    h.view_mut((0, 3), (3, 3)).copy_from(&(-&s));
    h.view_mut((3, 0), (3, 3)).copy_from(&(-&q));
    h.view_mut((3, 3), (3, 3)).copy_from(&(-a.transpose()));
    assert!(nalgebra::Schur::try_new(h.clone(), f64::EPSILON, 10_000).is_none());
    let ev = saddle_lab::riccati::eigenvalues(&h).expect("retry must succeed");
    assert_eq!(ev.len(), 6);
    let trace: f64 = ev.iter().map(|l| l.re).sum();
    assert!(trace.abs() < 1e-12, "{trace}");
    for l in &ev {
        let mirrored = ev
            .iter()
            .map(|m| ((m.re + l.re).powi(2) + (m.im - l.im).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(mirrored < 1e-12, "no -conj partner for {l}");
    }
    let sol = gare(&a, &b, &d, &q, &(DMatrix::identity(1, 1) * alpha), gamma).unwrap();
    assert!(sol.relative_residual < 1e-12);
}
