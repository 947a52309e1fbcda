//! The shipped problem files load, and their answers are verified independently of every
//! solver: Riccati residuals for the linear ones, HJB/HJI residuals on samples for the
//! nonlinear ones (using the expression system and the symbolic basis Jacobian).

use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use saddle_lab::problem::{linear, Problem, ProblemKind};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../problems")
}

fn shipped() -> Vec<Problem> {
    let mut files: Vec<_> = std::fs::read_dir(root())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "shipped problems: {files:?}");
    files
        .iter()
        .map(|f| Problem::from_file(f).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

#[test]
fn every_shipped_file_loads_with_an_answer() {
    for p in shipped() {
        let a = p
            .answer
            .as_ref()
            .unwrap_or_else(|| panic!("{} has no answer", p.name));
        assert_eq!(a.weights.len(), p.basis_names().len(), "{}", p.name);
        assert_eq!(p.basis().len(), p.basis_names().len());
        assert!(p.x0().is_some());
    }
}

/// Relative Riccati residual of a linear answer: `A'P + PA + Q - P (B R⁻¹ B' - γ⁻² D D') P`.
fn riccati_residual(p: &linear::LinearProblem, pm: &DMatrix<f64>) -> f64 {
    let s = &p.system;
    let rinv = p.r.clone().try_inverse().unwrap();
    let mut sm = &s.b * rinv * s.b.transpose();
    if let Some(g) = p.gamma {
        sm -= &s.d * s.d.transpose() / (g * g);
    }
    let res = s.a.transpose() * pm + pm * &s.a + &p.q - pm * sm * pm;
    res.norm() / (p.q.norm() + pm.norm())
}

#[test]
fn linear_answers_solve_their_riccati_equations() {
    for p in shipped() {
        let ProblemKind::Linear(lp) = &p.kind else {
            continue;
        };
        let pm = p.answer.as_ref().unwrap().p.clone().unwrap();
        let res = riccati_residual(lp, &pm);
        // The answers are printed to 6 digits (4 for matlab-care): entries carry errors up to
        // 5e-7 (5e-5) relative, so the residual is of that order times the Riccati
        // condition; 1e-5 (1e-3) is met with a margin and a wrong sign or entry fails by O(1).
        let tol = if p.name == "matlab-care" { 1e-3 } else { 1e-5 };
        assert!(res < tol, "{}: relative residual {res:.3e}", p.name);
        // The weight mapping of DESIGN.md §2, pinned: W = [P11, 2P12, 2P13, P22, 2P23, P33].
        let w = &p.answer.as_ref().unwrap().weights;
        assert_eq!(w[0], pm[(0, 0)]);
        assert_eq!(w[1], 2.0 * pm[(0, 1)]);
        assert_eq!(linear::p_from_weights(lp.n(), w), pm);
    }
}

/// HJI residual of the critic `V = Wᵀφ` at `x`, with the greedy players of eqs (20)-(21)
/// (no saturation): `Q + ∇V'(f + g u + k d) + u'Ru - γ²|d|²`.
fn hji_residual(p: &Problem, w: &DVector<f64>, x: &[f64]) -> f64 {
    let (n, m, q) = (p.n(), p.m(), p.p());
    let basis = p.basis();
    let l = basis.len();
    let mut jac = vec![0.0; l * n];
    basis.jacobian(x, &mut jac);
    let grad: Vec<f64> = (0..n)
        .map(|j| (0..l).map(|i| w[i] * jac[i * n + j]).sum())
        .collect();
    let (mut f, mut g, mut k) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; n * q]);
    p.system().eval(x, &mut f, &mut g, &mut k);
    let g = DMatrix::from_column_slice(n, m, &g);
    let k = DMatrix::from_column_slice(n, q, &k);
    let grad = DVector::from_vec(grad);
    let u = -0.5 * p.r().clone().try_inverse().unwrap() * g.transpose() * &grad;
    let mut xdot = DVector::from_vec(f) + &g * &u;
    let mut h = p.state_cost(x) + (u.transpose() * p.r() * &u)[0];
    if let Some(gamma) = p.gamma() {
        let d = k.transpose() * &grad / (2.0 * gamma * gamma);
        xdot += &k * &d;
        h -= gamma * gamma * d.norm_squared();
    }
    h + grad.dot(&xdot)
}

#[test]
fn nonlinear_answers_solve_their_hji_equations() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    for p in shipped() {
        let ProblemKind::Nonlinear(_) = &p.kind else {
            continue;
        };
        let w = &p.answer.as_ref().unwrap().weights;
        for _ in 0..200 {
            let x: Vec<f64> = (0..p.n()).map(|_| rng.random_range(-2.0..2.0)).collect();
            let h = hji_residual(&p, w, &x);
            let scale = 1.0 + p.state_cost(&x);
            // Exact answers: only round-off (terms of size ~1e2 on this box) remains.
            assert!(
                h.abs() < 1e-11 * scale,
                "{} at {x:?}: residual {h:.3e}",
                p.name
            );
        }
        let mut wrong = w.clone();
        wrong[p.basis_names().iter().position(|s| s == "x2^2").unwrap()] *= 1.1;
        let h = hji_residual(&p, &wrong, &[0.3, 0.7]);
        assert!(h.abs() > 1e-3, "{}: residual test has no power", p.name);
        checked += 1;
    }
    assert_eq!(checked, 2);
}
