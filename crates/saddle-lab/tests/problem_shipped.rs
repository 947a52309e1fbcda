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
    assert_eq!(checked, 3);
}

fn shipped_file(stem: &str) -> Problem {
    Problem::from_file(root().join(format!("{stem}.toml"))).unwrap_or_else(|e| panic!("{e}"))
}

/// Each shipped file states the problem and the answer of its model in
/// `saddle_core::test_models`, the one copy the core's learner tests and the Riccati tests
/// use: the same matrices, γ and start exactly (they are the same decimal literals), the
/// same published answer exactly; for the nonlinear files the same dynamics, cost and basis
/// at sample states (to 1e-12 relative: the expression evaluator and the Rust code round
/// differently, by a few ulps).
#[test]
fn shipped_files_are_the_test_models() {
    use saddle_core::system::DynSystem;
    use saddle_core::test_models;
    let mut seen = Vec::new();
    for (model, answer) in test_models::linear() {
        let p = shipped_file(model.file);
        let ProblemKind::Linear(lp) = &p.kind else {
            panic!("{} is not linear", model.file)
        };
        assert_eq!(lp.system.a, model.system.a, "{} A", model.file);
        assert_eq!(lp.system.b, model.system.b, "{} B", model.file);
        assert_eq!(lp.system.d, model.system.d, "{} D", model.file);
        assert_eq!(lp.q, model.q, "{} Q", model.file);
        assert_eq!(lp.r, model.r, "{} R", model.file);
        assert_eq!(lp.gamma, model.gamma, "{} gamma", model.file);
        assert_eq!(lp.x0.as_ref().unwrap().as_slice(), &model.x0[..]);
        let a = p.answer.as_ref().unwrap();
        assert_eq!(a.p, answer.p, "{} answer.P", model.file);
        assert_eq!(a.weights.as_slice(), &answer.weights[..], "{}", model.file);
        assert_eq!(a.gamma_star, answer.gamma_star, "{}", model.file);
        assert_eq!(a.source.as_deref(), Some(answer.source));
        seen.push(model.file);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for (model, answer) in test_models::nonlinear() {
        let p = shipped_file(model.file());
        let ProblemKind::Nonlinear(np) = &p.kind else {
            panic!("{} is not nonlinear", model.file())
        };
        assert_eq!(np.gamma, model.gamma());
        assert_eq!(np.r, model.r());
        assert_eq!((p.n(), p.m(), p.p()), (model.n(), model.m(), model.p()));
        let names: Vec<String> = model
            .basis()
            .iter()
            .map(|&(i, j)| match (i, j) {
                (i, 0) => mono("x1", i),
                (0, j) => mono("x2", j),
                (i, j) => format!("{}*{}", mono("x1", i), mono("x2", j)),
            })
            .collect();
        assert_eq!(p.basis_names(), names, "{}", model.file());
        let a = p.answer.as_ref().unwrap();
        assert_eq!(
            a.weights.as_slice(),
            &answer.weights[..],
            "{}",
            model.file()
        );
        assert_eq!(a.source.as_deref(), Some(answer.source));
        let (n, m, q) = (2, 1, model.p());
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1.0);
        for _ in 0..64 {
            let x = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
            let (mut f1, mut g1, mut k1) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; n * q]);
            let (mut f2, mut g2, mut k2) = (f1.clone(), g1.clone(), k1.clone());
            p.system().eval(&x, &mut f1, &mut g1, &mut k1);
            model.eval(&x, &mut f2, &mut g2, &mut k2);
            for (u, v) in f1
                .iter()
                .chain(&g1)
                .chain(&k1)
                .zip(f2.iter().chain(&g2).chain(&k2))
            {
                assert!(close(*u, *v), "{} at {x:?}: {u} vs {v}", model.file());
            }
            assert!(close(p.state_cost(&x), model.state_cost(&x)));
        }
        seen.push(model.file());
    }
    // Every shipped file is one of the models.
    assert_eq!(seen.len(), shipped().len());
}

fn mono(var: &str, power: u32) -> String {
    if power == 1 {
        var.to_string()
    } else {
        format!("{var}^{power}")
    }
}
