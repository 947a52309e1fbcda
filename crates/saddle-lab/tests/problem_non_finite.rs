//! A model whose expressions leave their domain on a state a method visits is reported as
//! such, with the entry, its expression and the state, as an input error (exit code 2), by
//! every method; not as the divergence, unstable policy or NaN weights it would become.

use saddle_lab::problem::{NonFiniteWatch, Problem};
use saddle_lab::solve::{solve, Method, SolveError, SolveOptions};

/// The shipped 2010 nonlinear example with `g₂ = sqrt(x1 + 0.5)`: undefined for
/// `x1 < −0.5`, inside the default sample box `[−1, 1]²` and on the way from `x0 = (1, −1)`.
fn undefined_g() -> Problem {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../problems/vl2010_nonlinear.toml"
    ))
    .unwrap();
    let text = text
        .replace(r#"["cos(2*x1) + 2"]]"#, r#"["sqrt(x1 + 0.5)"]]"#)
        .lines()
        .filter(|l| !l.starts_with("initial_weights"))
        .take_while(|l| !l.starts_with("[answer]"))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(text.contains("sqrt(x1 + 0.5)"), "the edit applies");
    Problem::from_toml(&text, "undefined_g.toml").unwrap()
}

#[test]
fn every_method_names_the_entry_the_expression_and_the_state() {
    let p = undefined_g();
    for method in [Method::Pi, Method::Online, Method::OnlinePaper] {
        let err = solve(&p, method, &SolveOptions { seed: 0 }).unwrap_err();
        let SolveError::ModelNotFinite { model, .. } = &err else {
            panic!("{method}: {err}");
        };
        assert!(err.is_input_error(), "{method}");
        assert_eq!(model.entry, "g[2][1]", "{method}");
        assert_eq!(model.expression, "sqrt(x1 + 0.5)", "{method}");
        assert!(model.value.is_nan(), "{method}");
        // The reported state is one where the expression is undefined, and finite.
        assert!(model.x.iter().all(|v| v.is_finite()), "{method}");
        assert!(model.x[0] + 0.5 < 0.0, "{method}: {:?}", model.x);
        let text = err.to_string();
        assert!(
            text.contains("the model evaluated to NaN at x = [")
                && text.contains("g[2][1] = `sqrt(x1 + 0.5)`"),
            "{text}"
        );
        // Deterministic: the same state on a second solve of the same problem.
        let again = solve(&p, method, &SolveOptions { seed: 0 }).unwrap_err();
        let SolveError::ModelNotFinite { model: m2, .. } = again else {
            panic!("{method}: not the same outcome");
        };
        // (NaN values compare unequal: compare where and what.)
        assert_eq!((&m2.entry, &m2.x), (&model.entry, &model.x), "{method}");
    }
}

#[test]
fn a_model_finite_everywhere_records_nothing() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../problems/vl2010_nonlinear.toml"
    ))
    .unwrap();
    let p = Problem::from_toml(&text, "vl2010_nonlinear.toml").unwrap();
    let s = solve(&p, Method::Pi, &SolveOptions { seed: 0 }).unwrap();
    assert!(s.converged);
    assert_eq!(p.non_finite(), None);
}

/// The watch keeps the value at the lexicographically smallest state, whatever the order of
/// the evaluations (so parallel evaluation reports one state), and ignores states that are
/// not finite (a divergence is the method's to report).
#[test]
fn the_record_does_not_depend_on_the_evaluation_order() {
    let p = undefined_g();
    let states = [[-0.9, 0.3], [-0.6, -2.0], [-0.9, -0.1], [-0.7, 0.0]];
    let mut seen = Vec::new();
    for order in [[0, 1, 2, 3], [3, 2, 1, 0], [1, 3, 0, 2]] {
        let (mut f, mut g, mut k) = (vec![0.0; 2], vec![0.0; 2], vec![]);
        p.system().eval(&[f64::NAN, 0.0], &mut f, &mut g, &mut k);
        for i in order {
            p.system().eval(&states[i], &mut f, &mut g, &mut k);
        }
        seen.push(p.non_finite().unwrap());
    }
    assert!(seen.iter().all(|m| m.x == vec![-0.9, -0.1]), "{seen:?}");
    assert_eq!(p.non_finite(), None, "taken");
    // A copy starts with an empty record.
    let w = NonFiniteWatch::default();
    assert_eq!(w.clone().take(), None);
}
