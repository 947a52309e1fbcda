//! Every class of bad input is a typed error naming the file, the field and the reason.

use saddle_lab::problem::{Problem, ProblemError, Reason};

const LINEAR: &str = r#"
[problem]
kind = "linear"
A = [[-1.0, 0.5], [0.0, -2.0]]
B = [[0.0], [1.0]]
D = [[1.0], [0.0]]
Q = [[1.0, 0.0], [0.0, 1.0]]
R = [[1.0]]
gamma = 5.0
"#;

const NONLINEAR: &str = r#"
[problem]
kind = "nonlinear"
states = ["x1", "x2"]
f = ["-x1 + x2", "-0.5*x1 - 0.5*x2*(1 - (cos(2*x1) + 2)^2)"]
g = [["0"], ["cos(2*x1) + 2"]]
k = [["0"], ["sin(4*x1) + 2"]]
Q = "x1^2 + x2^2"
R = [[1.0]]
gamma = 4.0
bounds = [1.0]
basis = ["x1^2", "x1*x2", "x2^2"]
x0 = [1.0, -1.0]
"#;

/// Replaces the line starting with `key =` (or appends `line` when `key` is absent).
fn edit(base: &str, key: &str, line: &str) -> String {
    let prefix = format!("{key} =");
    let mut found = false;
    let mut out: Vec<String> = base
        .lines()
        .filter_map(|l| {
            if l.starts_with(&prefix) {
                found = true;
                (!line.is_empty()).then(|| line.to_string())
            } else {
                Some(l.to_string())
            }
        })
        .collect();
    if !found {
        out.push(line.to_string());
    }
    out.join("\n")
}

fn fails(text: &str) -> ProblemError {
    match Problem::from_toml(text, "test.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.starts_with("test.toml: "), "no file in `{msg}`");
            e
        }
    }
}

/// Asserts the error is about `field` and its message names it.
fn field_error(text: &str, field: &str) -> Reason {
    let e = fails(text);
    assert_eq!(e.field(), Some(field), "{e}");
    assert!(e.to_string().contains(&format!("`{field}`")), "{e}");
    e.reason().unwrap().clone()
}

#[test]
fn the_examples_are_valid() {
    for t in [LINEAR, NONLINEAR] {
        Problem::from_toml(t, "test.toml").unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn unknown_keys_are_named() {
    for (base, table) in [(LINEAR, "[problem]"), (NONLINEAR, "[problem]")] {
        let e = fails(&base.replace(table, &format!("{table}\nfrobnicate = 1")));
        assert!(matches!(e, ProblemError::Syntax { .. }));
        assert!(e.to_string().contains("frobnicate"), "{e}");
    }
    let e = fails(&format!("{LINEAR}\n[online]\nstepsize = 0.1\n"));
    assert!(e.to_string().contains("stepsize"), "{e}");
    let e = fails(&format!("{LINEAR}\n[extra]\na = 1\n"));
    assert!(e.to_string().contains("extra"), "{e}");
}

#[test]
fn syntax_errors_have_a_line() {
    let e = fails("[problem\nkind = 1");
    assert!(matches!(e, ProblemError::Syntax { .. }));
    assert!(e.to_string().contains("line 1"), "{e}");
}

#[test]
fn kind_is_required_and_known() {
    assert!(matches!(
        field_error(&edit(LINEAR, "kind", ""), "problem.kind"),
        Reason::Missing(_)
    ));
    assert!(matches!(
        field_error(&edit(LINEAR, "kind", "kind = \"bilinear\""), "problem.kind"),
        Reason::UnknownKind(_)
    ));
}

#[test]
fn dimensions() {
    let dim = |text: String, field: &str| {
        assert!(
            matches!(field_error(&text, field), Reason::Dimension(_)),
            "{field}"
        );
    };
    dim(
        edit(LINEAR, "A", "A = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]"),
        "problem.A",
    );
    dim(edit(LINEAR, "A", "A = [[1.0, 2.0], [4.0]]"), "problem.A");
    dim(edit(LINEAR, "A", "A = []"), "problem.A");
    dim(edit(LINEAR, "B", "B = [[0.0], [1.0], [2.0]]"), "problem.B");
    dim(edit(LINEAR, "D", "D = [[0.0]]"), "problem.D");
    dim(edit(LINEAR, "Q", "Q = [[1.0]]"), "problem.Q");
    dim(
        edit(LINEAR, "R", "R = [[1.0, 0.0], [0.0, 1.0]]"),
        "problem.R",
    );
    dim(edit(LINEAR, "x0", "x0 = [1.0]"), "problem.x0");
    dim(edit(LINEAR, "states", "states = [\"a\"]"), "problem.states");
    dim(edit(NONLINEAR, "f", "f = [\"x1\"]"), "problem.f");
    dim(edit(NONLINEAR, "g", "g = [[\"0\"]]"), "problem.g");
    dim(
        edit(NONLINEAR, "g", "g = [[\"0\"], [\"1\", \"2\"]]"),
        "problem.g",
    );
    dim(
        edit(NONLINEAR, "k", "k = [[\"0\"], [\"1\"], [\"2\"]]"),
        "problem.k",
    );
    dim(
        edit(NONLINEAR, "bounds", "bounds = [1.0, 2.0]"),
        "problem.bounds",
    );
    dim(edit(NONLINEAR, "basis", "basis = []"), "problem.basis");
    dim(edit(NONLINEAR, "Q", "Q = [[1.0]]"), "problem.Q");
    dim(edit(NONLINEAR, "x0", "x0 = [1.0, 2.0, 3.0]"), "problem.x0");
    dim(format!("{LINEAR}\n[answer]\nP = [[1.0]]\n"), "answer.P");
    dim(
        format!("{NONLINEAR}\n[answer]\nweights = [1.0]\n"),
        "answer.weights",
    );
    dim(
        format!("{NONLINEAR}\n[online]\nstack.off_trajectory.half_width = [1.0, 1.0, 1.0]\n"),
        "online.stack.off_trajectory.half_width",
    );
    dim(
        format!("{LINEAR}\n[pi]\ninitial_gain = [[1.0]]\n"),
        "pi.initial_gain",
    );
}

#[test]
fn definiteness_and_symmetry() {
    assert!(matches!(
        field_error(
            &edit(LINEAR, "Q", "Q = [[1.0, 0.5], [0.0, 1.0]]"),
            "problem.Q"
        ),
        Reason::NotSymmetric(_)
    ));
    assert!(matches!(
        field_error(
            &edit(LINEAR, "Q", "Q = [[1.0, 0.0], [0.0, -1.0]]"),
            "problem.Q"
        ),
        Reason::NotPositiveSemidefinite(_)
    ));
    // Q >= 0 suffices (a singular Q is allowed), R must be > 0.
    Problem::from_toml(&edit(LINEAR, "Q", "Q = [[1.0, 0.0], [0.0, 0.0]]"), "t").unwrap();
    assert!(matches!(
        field_error(&edit(LINEAR, "R", "R = [[0.0]]"), "problem.R"),
        Reason::NotPositiveDefinite(_)
    ));
    assert!(matches!(
        field_error(&edit(NONLINEAR, "Q", "Q = \"x1^2 - x2^2\""), "problem.Q"),
        Reason::NotPositiveSemidefinite(_)
    ));
    // Saturated channels need a diagonal R (eq. 16).
    let two = edit(
        &edit(
            &edit(NONLINEAR, "g", "g = [[\"0\", \"1\"], [\"1\", \"0\"]]"),
            "R",
            "R = [[2.0, 0.5], [0.5, 2.0]]",
        ),
        "bounds",
        "bounds = [1.0, 1.0]",
    );
    assert!(matches!(
        field_error(&two, "problem.R"),
        Reason::NotDiagonal(_)
    ));
    Problem::from_toml(&edit(&two, "bounds", ""), "t").unwrap();
}

#[test]
fn gamma_and_bounds() {
    let pos = |text: String, field: &str| {
        assert!(
            matches!(
                field_error(&text, field),
                Reason::Value(saddle_core::check::Problem::NotPositive(_))
            ),
            "{field}"
        );
    };
    pos(edit(LINEAR, "gamma", "gamma = 0.0"), "problem.gamma");
    pos(edit(LINEAR, "gamma", "gamma = -5.0"), "problem.gamma");
    pos(
        edit(NONLINEAR, "bounds", "bounds = [0.0]"),
        "problem.bounds[0]",
    );
    assert!(matches!(
        field_error(&edit(LINEAR, "gamma", ""), "problem.gamma"),
        Reason::Missing(_)
    ));
    assert!(matches!(
        field_error(&edit(NONLINEAR, "gamma", ""), "problem.gamma"),
        Reason::Missing(_)
    ));
    assert!(matches!(
        field_error(&edit(LINEAR, "D", ""), "problem.gamma"),
        Reason::Invalid(_)
    ));
}

#[test]
fn non_finite_entries() {
    let nf = |text: String, field: &str| {
        assert!(
            matches!(
                field_error(&text, field),
                Reason::NotFinite(_) | Reason::Value(saddle_core::check::Problem::NotFinite(_))
            ),
            "{field}"
        );
    };
    nf(
        edit(LINEAR, "A", "A = [[nan, 0.5], [0.0, -2.0]]"),
        "problem.A",
    );
    nf(
        edit(LINEAR, "Q", "Q = [[inf, 0.0], [0.0, 1.0]]"),
        "problem.Q",
    );
    nf(edit(LINEAR, "x0", "x0 = [1.0, -inf]"), "problem.x0");
    nf(edit(LINEAR, "gamma", "gamma = nan"), "problem.gamma");
    nf(
        edit(NONLINEAR, "bounds", "bounds = [inf]"),
        "problem.bounds[0]",
    );
    nf(
        edit(NONLINEAR, "basis", "basis = [\"x1^2\", \"ln(x1)\"]"),
        "problem.basis[1]",
    );
}

#[test]
fn expressions_that_do_not_parse_name_entry_and_column() {
    let expr = |text: String, field: &str, col: &str| {
        let e = fails(&text);
        assert_eq!(e.field(), Some(field), "{e}");
        assert!(matches!(e.reason(), Some(Reason::Expression { .. })), "{e}");
        assert!(e.to_string().contains(col), "{e}");
    };
    expr(
        edit(NONLINEAR, "f", "f = [\"-x1 + \", \"x2\"]"),
        "problem.f[0]",
        "column 7",
    );
    expr(
        edit(NONLINEAR, "f", "f = [\"x1\", \"x2 + y\"]"),
        "problem.f[1]",
        "unknown variable `y`",
    );
    expr(
        edit(NONLINEAR, "g", "g = [[\"0\"], [\"cosine(x1)\"]]"),
        "problem.g[1][0]",
        "unknown function `cosine`",
    );
    expr(
        edit(NONLINEAR, "k", "k = [[\"0\"], [\"(x1\"]]"),
        "problem.k[1][0]",
        "column 4",
    );
    expr(
        edit(NONLINEAR, "Q", "Q = \"x1^2 + x3^2\""),
        "problem.Q",
        "`x3`",
    );
    expr(
        edit(NONLINEAR, "basis", "basis = [\"x1^2\", \"x1*z\"]"),
        "problem.basis[1]",
        "`z`",
    );
}

#[test]
fn names_and_applicability() {
    let bad = |text: String, field: &str| {
        assert!(
            matches!(field_error(&text, field), Reason::BadName(_)),
            "{field}"
        );
    };
    bad(
        edit(NONLINEAR, "states", "states = [\"x1\", \"x1\"]"),
        "problem.states[1]",
    );
    bad(
        edit(NONLINEAR, "states", "states = [\"x1\", \"sin\"]"),
        "problem.states[1]",
    );
    bad(
        edit(NONLINEAR, "states", "states = [\"x1\", \"2x\"]"),
        "problem.states[1]",
    );
    let na = |text: String, field: &str| {
        assert!(
            matches!(field_error(&text, field), Reason::NotApplicable { .. }),
            "{field}"
        );
    };
    na(edit(LINEAR, "f", "f = [\"x1\", \"x2\"]"), "problem.f");
    na(edit(LINEAR, "bounds", "bounds = [1.0]"), "problem.bounds");
    na(edit(NONLINEAR, "A", "A = [[1.0]]"), "problem.A");
    na(
        format!("{NONLINEAR}\n[answer]\nP = [[1.0, 0.0], [0.0, 1.0]]\n"),
        "answer.P",
    );
    let missing = |text: String, field: &str| {
        assert!(
            matches!(field_error(&text, field), Reason::Missing(_)),
            "{field}"
        );
    };
    missing(edit(LINEAR, "B", ""), "problem.B");
    missing(edit(NONLINEAR, "states", ""), "problem.states");
    missing(edit(NONLINEAR, "basis", ""), "problem.basis");
    missing(format!("{LINEAR}\n[answer]\nsource = \"x\"\n"), "answer");
}

#[test]
fn dependent_basis_and_inconsistent_answer() {
    assert!(matches!(
        field_error(
            &edit(
                NONLINEAR,
                "basis",
                "basis = [\"x1^2\", \"x1*x2\", \"2*x1^2\"]"
            ),
            "problem.basis"
        ),
        Reason::Dependent(_)
    ));
    let text =
        format!("{LINEAR}\n[answer]\nP = [[1.0, 0.5], [0.5, 1.0]]\nweights = [1.0, 0.5, 1.0]\n");
    assert!(matches!(
        field_error(&text, "answer.weights"),
        Reason::Invalid(_)
    ));
    let ok =
        format!("{LINEAR}\n[answer]\nP = [[1.0, 0.5], [0.5, 1.0]]\nweights = [1.0, 1.0, 1.0]\n");
    Problem::from_toml(&ok, "t").unwrap();
}

/// The integrator and stop keys name their choices; a fixed step with the adaptive
/// integrator is a contradiction naming `online.step`; without either key `online` runs
/// Dopri5, with a step alone RK4, and `online-paper` RK4.
#[test]
fn integrator_and_stop_keys_are_checked() {
    use saddle_lab::problem::OnlineIntegrator;
    use saddle_lab::solve::{online_integrator, Method};
    for (key, value) in [("integrator", "euler"), ("stop", "never")] {
        let field = format!("online.{key}");
        let e = field_error(
            &format!("{LINEAR}\n[online]\n{key} = \"{value}\"\n"),
            &field,
        );
        assert!(
            matches!(&e, Reason::Invalid(m) if m.contains(value)),
            "{e:?}"
        );
    }
    let e = field_error(
        &format!("{LINEAR}\n[online]\nintegrator = \"dopri5\"\nrun.step = 0.01\n"),
        "online.run.step",
    );
    assert!(matches!(e, Reason::Invalid(_)));
    let plain = Problem::from_toml(LINEAR, "t").unwrap();
    let stepped =
        Problem::from_toml(&format!("{LINEAR}\n[online]\nrun.step = 0.01\n"), "t").unwrap();
    assert_eq!(
        online_integrator(&plain, Method::Online),
        OnlineIntegrator::Dopri5
    );
    assert_eq!(
        online_integrator(&stepped, Method::Online),
        OnlineIntegrator::Rk4
    );
    assert_eq!(
        online_integrator(&plain, Method::OnlinePaper),
        OnlineIntegrator::Rk4
    );
}

#[test]
fn settings_are_checked() {
    let e = field_error(
        &format!("{LINEAR}\n[online]\nrun.step = -0.1\n"),
        "online.run.step",
    );
    assert!(matches!(
        e,
        Reason::Value(saddle_core::check::Problem::NotPositive(_))
    ));
    let e = field_error(
        &format!("{LINEAR}\n[online]\nrun = {{ duration = 1.0, step = 2.0 }}\n"),
        "online.run.step",
    );
    assert!(matches!(e, Reason::Invalid(_)));
    let e = field_error(
        &format!("{LINEAR}\n[pi]\nmax_iterations = 0\n"),
        "pi.max_iterations",
    );
    assert!(matches!(
        e,
        Reason::Value(saddle_core::check::Problem::NotPositive(_))
    ));
}

#[test]
fn missing_file_is_an_io_error() {
    let e = Problem::from_file("/nonexistent/p.toml").unwrap_err();
    assert!(matches!(e, ProblemError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/p.toml"));
}

mod fuzz {
    use super::{LINEAR, NONLINEAR};
    use proptest::prelude::*;
    use saddle_lab::problem::Problem;

    /// Applies `edits` (position fraction, replacement) to `base`.
    fn mutate(base: &str, edits: &[(f64, String)]) -> String {
        let mut chars: Vec<char> = base.chars().collect();
        for (at, rep) in edits {
            let i = ((*at * chars.len() as f64) as usize).min(chars.len().saturating_sub(1));
            let end = (i + 1 + rep.len() % 3).min(chars.len());
            chars.splice(i..end, rep.chars());
        }
        chars.into_iter().collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Randomly corrupted problem files are rejected or accepted, never a panic, and a
        /// rejection names the file.
        #[test]
        fn corrupted_files_never_panic(
            nonlinear in any::<bool>(),
            edits in proptest::collection::vec(
                (0.0f64..1.0, prop_oneof![
                    Just(String::new()), Just("0".to_string()), Just("-".to_string()),
                    Just("]".to_string()), Just("[".to_string()), Just("\"".to_string()),
                    Just("x3".to_string()), Just("nan".to_string()), Just("1e400".to_string()),
                    Just("(".to_string()), Just(",".to_string()), Just("\n".to_string()),
                    "[a-z0-9+*/^() .,-]{1,4}",
                ]),
                1..4,
            ),
        ) {
            let text = mutate(if nonlinear { NONLINEAR } else { LINEAR }, &edits);
            if let Err(e) = Problem::from_toml(&text, "fuzz.toml") {
                prop_assert!(e.to_string().starts_with("fuzz.toml: "));
            }
        }
    }
}

#[test]
fn counts_that_would_exhaust_memory_are_refused() {
    let e = field_error(
        &format!("{LINEAR}\n[pi]\nsamples = 1000000000000000\n"),
        "pi.samples",
    );
    assert!(
        matches!(&e, Reason::Invalid(m) if m.contains("above the limit")),
        "{e:?}"
    );
    let e = field_error(
        &format!("{LINEAR}\n[online]\nstack.capacity = 1000000000000000\n"),
        "online.stack.capacity",
    );
    assert!(
        matches!(
            &e,
            Reason::Value(saddle_core::check::Problem::TooLarge { limit, .. })
                if *limit == saddle_core::learner::MAX_STACK_POINTS
        ),
        "{e:?}"
    );
}

/// A constant subexpression outside the domain of its operation is refused at load time,
/// naming the key and the column of the operation, even where simplification would have
/// folded it away (`0/0`, `0 * (1/0)` are 0 after folding).
#[test]
fn constant_subexpressions_outside_their_domain_are_refused() {
    for (f0, col, value) in [
        ("x1 + 1/0", "column 7", "inf"),
        ("0/0 + x2", "column 2", "NaN"),
        ("x1 * 10^400", "column 8", "inf"),
        ("exp(1000) * x1", "column 1", "inf"),
        ("x1 + ln(-1)", "column 6", "NaN"),
        ("sqrt(-1) * x2", "column 1", "NaN"),
        ("x1 + 0 * (1/0)", "column 12", "inf"),
    ] {
        let text = edit(NONLINEAR, "f", &format!("f = [\"{f0}\", \"x2\"]"));
        let e = fails(&text);
        assert_eq!(e.field(), Some("problem.f[0]"), "{f0}: {e}");
        assert!(matches!(e.reason(), Some(Reason::Expression { .. })), "{e}");
        let msg = e.to_string();
        assert!(msg.contains(col), "{f0}: {msg}");
        assert!(
            msg.contains(&format!("constant subexpression evaluates to {value}")),
            "{f0}: {msg}"
        );
    }
    // In g, k, Q and the basis too.
    let e = fails(&edit(NONLINEAR, "Q", "Q = \"x1^2 + ln(0)\""));
    assert_eq!(e.field(), Some("problem.Q"), "{e}");
    let e = fails(&edit(NONLINEAR, "g", "g = [[\"0\"], [\"1/(1 - 1)\"]]"));
    assert_eq!(e.field(), Some("problem.g[1][0]"), "{e}");
    // Large but finite constants, and non-finite values only at some states, stay accepted.
    let ok = edit(
        NONLINEAR,
        "f",
        "f = [\"-x1 + 1e300 * 1e-300 * x2\", \"x2/(1 + x1^2)\"]",
    );
    Problem::from_toml(&ok, "ok.toml").unwrap();
}

/// `[online]` speaks the learner's own key names (a scenario's `[controller.learner]`
/// vocabulary): a flat key of the other spelling is an error that names the right key, and
/// a key the chosen method does not use is an error at solve time that names it and the
/// method.
#[test]
fn online_keys_are_the_learner_keys_and_each_is_used() {
    use saddle_lab::solve::{solve, Method, SolveOptions};
    for (old, new) in [
        ("duration = 1.0", "run.duration"),
        ("explore_time = 1.0", "exploration.until"),
        ("sample_box = [1.0, 1.0]", "stack.off_trajectory.half_width"),
    ] {
        let key = old.split(' ').next().unwrap();
        let e = field_error(
            &format!("{LINEAR}\n[online]\n{old}\n"),
            &format!("online.{key}"),
        );
        assert!(matches!(&e, Reason::Invalid(m) if m.contains(new)), "{e:?}");
    }
    // Unknown nested keys are named with their path.
    let e = fails(&format!("{LINEAR}\n[online]\nexploration.untill = 1.0\n"));
    assert!(
        e.field()
            .is_some_and(|f| f.starts_with("online.exploration")),
        "{e}"
    );
    assert!(e.to_string().contains("untill"), "{e}");
    // Values are checked at load time, under the learner's own path.
    let e = field_error(
        &format!("{LINEAR}\n[online]\nstack.rank_tol = 2.0\n"),
        "online.stack.rank_tol",
    );
    assert!(
        matches!(
            e,
            Reason::Value(saddle_core::check::Problem::OutOfRange { .. })
        ),
        "{e:?}"
    );
    let solve_err = |online: &str, method: Method| {
        let p = Problem::from_toml(&format!("{LINEAR}\n[online]\n{online}\n"), "t").unwrap();
        let e = solve(&p, method, &SolveOptions::default()).unwrap_err();
        assert!(e.is_input_error(), "{e}");
        e.to_string()
    };
    let e = solve_err("alpha = 3.0", Method::Pi);
    assert!(
        e.contains("`online.alpha` is not used by --method pi"),
        "{e}"
    );
    let e = solve_err("run.duration = 3.0", Method::Riccati);
    assert!(
        e.contains("`online.run.duration` is not used by --method riccati"),
        "{e}"
    );
    let e = solve_err("stack.off_trajectory.count = 3", Method::OnlinePaper);
    assert!(
        e.contains("`online.stack.off_trajectory.count` is not used by online-paper"),
        "{e}"
    );
    // The default method's greedy actors have no actor gains; its value-iteration critic
    // has no least-squares target to guard.
    let e = solve_err("alpha_uo = 1.0", Method::Online);
    assert!(
        e.contains("`online.alpha_uo`") && e.contains("greedy"),
        "{e}"
    );
    // The error keeps the field check as its source, named by the file's key.
    let p = Problem::from_toml(&format!("{LINEAR}\n[online]\nalpha_uo = 1.0\n"), "t").unwrap();
    match solve(&p, Method::Online, &SolveOptions::default()) {
        Err(saddle_lab::solve::SolveError::Setting { source, .. }) => {
            assert_eq!(source.field, "online.alpha_uo")
        }
        other => panic!("expected a setting error, got {other:?}"),
    }
    let e = solve_err("reject_negative_targets = false", Method::Online);
    assert!(e.contains("`online.reject_negative_targets`"), "{e}");
    let e = solve_err("seed = 3", Method::Online);
    assert!(e.contains("--seed"), "{e}");
    // A key the method uses is accepted.
    let p = Problem::from_toml(
        &format!("{LINEAR}\n[online]\nrun.duration = 2.0\nstop = \"horizon\"\n"),
        "t",
    )
    .unwrap();
    assert!(solve(&p, Method::OnlinePaper, &SolveOptions::default()).is_ok());
}
