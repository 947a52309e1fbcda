//! The expression system and bases against hand-written code and saddle-core's bases.

use proptest::prelude::*;
use saddle_core::basis::{Basis, QuadraticBasis};
use saddle_core::system::DynSystem;
use saddle_lab::problem::{linear, ProblemKind};
use saddle_lab::suite::builtin_problems;

fn eval(sys: &dyn DynSystem, x: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (n, m, p) = (sys.n(), sys.m(), sys.p());
    let (mut f, mut g, mut k) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; n * p]);
    sys.eval(x, &mut f, &mut g, &mut k);
    (f, g, k)
}

proptest! {
    /// Problem 3 and problem 5 as files equal the same systems written in Rust (same
    /// operations, possibly reassociated: a few ulps, 1e-13 relative).
    #[test]
    fn expression_systems_match_closed_forms(x1 in -3.0f64..3.0, x2 in -3.0f64..3.0) {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * (1.0 + b.abs());
        let ps = builtin_problems();
        let p3 = ps.iter().find(|p| p.name == "vl2010-nonlinear").unwrap();
        let (f, g, k) = eval(p3.system(), &[x1, x2]);
        let c = (2.0 * x1).cos() + 2.0;
        prop_assert!(close(f[0], -x1 + x2));
        prop_assert!(close(f[1], -0.5 * x1 - 0.5 * x2 * (1.0 - c * c)));
        prop_assert!(g == vec![0.0, c] && k.is_empty());
        let p5 = ps.iter().find(|p| p.name == "vl2012-nonlinear-zero-sum").unwrap();
        let (f, g, k) = eval(p5.system(), &[x1, x2]);
        let s = (4.0 * x1 * x1).sin() + 2.0;
        let want = -x1.powi(3) - 0.5 * x2 + 0.25 * c * c * x2 - 0.25 * s * s * x2 / 64.0;
        prop_assert!(close(f[1], want), "{} vs {want}", f[1]);
        prop_assert!(g == vec![0.0, c] && k == vec![0.0, s]);
    }

    /// Expression basis Jacobians (row-major L x n) match central differences.
    #[test]
    fn expression_basis_jacobian_matches_finite_differences(
        x in proptest::collection::vec(-2.0f64..2.0, 2),
    ) {
        for p in builtin_problems() {
            let ProblemKind::Nonlinear(np) = &p.kind else { continue };
            let b = &np.basis;
            let (n, l) = (b.dim(), b.len());
            let mut jac = vec![0.0; l * n];
            b.jacobian(&x, &mut jac);
            let h = 1e-5;
            for j in 0..n {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[j] += h;
                xm[j] -= h;
                let (mut fp, mut fm) = (vec![0.0; l], vec![0.0; l]);
                b.eval(&xp, &mut fp);
                b.eval(&xm, &mut fm);
                for i in 0..l {
                    let fd = (fp[i] - fm[i]) / (2.0 * h);
                    // Polynomial terms up to degree 4 on |x| <= 2: truncation h² |φ'''|/6
                    // <= 1e-10 · 8, round-off eps |φ|/h ~ 1e-10; 1e-7 is a safe bound.
                    prop_assert!((jac[i * n + j] - fd).abs() < 1e-7, "{} d/dx{j}", p.name);
                }
            }
        }
    }

    /// The linear problems' expression basis, QuadraticBasis and the weight mapping agree.
    #[test]
    fn quadratic_bases_agree(x in proptest::collection::vec(-2.0f64..2.0, 3)) {
        let p = builtin_problems().into_iter().find(|p| p.name == "vl2012-zero-sum").unwrap();
        let ProblemKind::Linear(lp) = &p.kind else { unreachable!() };
        let (eb, qb) = (lp.expr_basis(), QuadraticBasis::new(3));
        let (mut a, mut b) = (vec![0.0; 6], vec![0.0; 6]);
        eb.eval(&x, &mut a);
        qb.eval(&x, &mut b);
        prop_assert_eq!(&a, &b);
        let (mut ja, mut jb) = (vec![0.0; 18], vec![0.0; 18]);
        eb.jacobian(&x, &mut ja);
        qb.jacobian(&x, &mut jb);
        prop_assert_eq!(&ja, &jb);
        let pm = p.answer.as_ref().unwrap().p.clone().unwrap();
        let w = linear::weights_from_p(&pm);
        prop_assert_eq!(&w, &qb.weights_from_p(&pm).unwrap());
        // V = Wᵀφ(x) = xᵀPx.
        let xv = nalgebra::DVector::from_column_slice(&x);
        let v: f64 = w.iter().zip(&a).map(|(w, f)| w * f).sum();
        prop_assert!((v - (xv.transpose() * &pm * &xv)[0]).abs() < 1e-12 * (1.0 + v.abs()));
    }
}

#[test]
fn basis_names_follow_the_state_names() {
    let p = builtin_problems()
        .into_iter()
        .find(|p| p.name == "matlab-care")
        .unwrap();
    assert_eq!(p.basis_names(), ["x1^2", "x1*x2", "x2^2"]);
    let q = QuadraticBasis::new(2);
    for (i, name) in p.basis_names().iter().enumerate() {
        let mut s = String::new();
        q.write_name(i, &mut s).unwrap();
        assert_eq!(&s, name);
    }
    let text = "[problem]\nkind = \"linear\"\nstates = [\"pos\", \"vel\"]\nA = [[0.0, 1.0], [0.0, 0.0]]\nB = [[0.0], [1.0]]\nQ = [[1.0, 0.0], [0.0, 1.0]]\nR = [[1.0]]\n";
    let p = saddle_lab::problem::Problem::from_toml(text, "t").unwrap();
    assert_eq!(p.basis_names(), ["pos^2", "pos*vel", "vel^2"]);
}

#[test]
fn plain_monomials_use_the_monomial_basis_with_identical_values() {
    for p in builtin_problems() {
        let ProblemKind::Nonlinear(np) = &p.kind else {
            continue;
        };
        let mb = np
            .monomial
            .as_ref()
            .unwrap_or_else(|| panic!("{}: not recognised", p.name));
        let (n, l) = (mb.dim(), mb.len());
        assert_eq!(l, np.basis.len());
        for x in [[0.3, -0.7], [1.5, 0.2], [-2.0, 1.1]] {
            let (mut a, mut b) = (vec![0.0; l], vec![0.0; l]);
            mb.eval(&x, &mut a);
            np.basis.eval(&x, &mut b);
            // Integer powers by powi vs repeated products: a few ulps.
            for (u, v) in a.iter().zip(&b) {
                assert!(
                    (u - v).abs() <= 1e-14 * (1.0 + v.abs()),
                    "{}: {u} {v}",
                    p.name
                );
            }
            let (mut ja, mut jb) = (vec![0.0; l * n], vec![0.0; l * n]);
            mb.jacobian(&x, &mut ja);
            np.basis.jacobian(&x, &mut jb);
            for (u, v) in ja.iter().zip(&jb) {
                assert!(
                    (u - v).abs() <= 1e-13 * (1.0 + v.abs()),
                    "{}: {u} {v}",
                    p.name
                );
            }
        }
        let mut name = String::new();
        mb.write_name(1, &mut name).unwrap();
        assert_eq!(name, "x1*x2");
    }
    // A coefficient or a function keeps the expression basis.
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1;
    for basis in [
        r#"["x1^2", "2*x1*x2", "x2^2"]"#,
        r#"["x1^2", "x1*x2", "sin(x2)^2"]"#,
    ] {
        let t = text.replace(r#"["x1^2", "x1*x2", "x2^2"]"#, basis);
        let p = saddle_lab::problem::Problem::from_toml(&t, "b").unwrap();
        let ProblemKind::Nonlinear(np) = &p.kind else {
            unreachable!()
        };
        assert!(np.monomial.is_none(), "{basis}");
    }
}
