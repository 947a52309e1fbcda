//! Expression language: values, precedence, errors with positions, symbolic derivatives.

use saddle_lab::expr::{Expr, ExprErrorKind};

const V: [&str; 2] = ["x1", "x2"];

fn ev(src: &str, x: &[f64]) -> f64 {
    Expr::parse(src, &V)
        .unwrap_or_else(|e| panic!("{src}: {e}"))
        .eval(x)
}

#[test]
fn precedence_and_associativity() {
    let x = [2.0, 3.0];
    // Exact arithmetic on small integers: equality is exact.
    assert_eq!(ev("1 + 2 * 3", &x), 7.0);
    assert_eq!(ev("(1 + 2) * 3", &x), 9.0);
    assert_eq!(ev("2 ^ 3 ^ 2", &x), 512.0);
    assert_eq!(ev("-x1^2", &x), -4.0);
    assert_eq!(ev("(-x1)^2", &x), 4.0);
    assert_eq!(ev("2^-1", &x), 0.5);
    assert_eq!(ev("x1 ** 3", &x), 8.0);
    assert_eq!(ev("8 / 4 / 2", &x), 1.0);
    assert_eq!(ev("8 - 4 - 2", &x), 2.0);
    assert_eq!(ev("- - x2", &x), 3.0);
    assert_eq!(ev("+x2", &x), 3.0);
    assert_eq!(ev("x1*x2 - x2/x1", &x), 6.0 - 1.5);
    assert_eq!(ev("1.5e2 + 2E-1 + .5", &x), 150.7);
    assert_eq!(ev("(-2)^3", &x), -8.0);
}

#[test]
fn functions_match_std() {
    let x: [f64; 2] = [0.37, -1.3];
    let cases: [(&str, f64); 12] = [
        ("sin(x1)", x[0].sin()),
        ("cos(x1)", x[0].cos()),
        ("tan(x1)", x[0].tan()),
        ("exp(x2)", x[1].exp()),
        ("ln(x1)", x[0].ln()),
        ("sqrt(x1)", x[0].sqrt()),
        ("sinh(x2)", x[1].sinh()),
        ("cosh(x2)", x[1].cosh()),
        ("tanh(x2)", x[1].tanh()),
        ("abs(x2)", 1.3),
        ("sign(x2)", -1.0),
        ("2*pi", 2.0 * std::f64::consts::PI),
    ];
    for (src, want) in cases {
        assert_eq!(ev(src, &x), want, "{src}");
    }
}

#[test]
fn paper_drift_evaluates() {
    // DESIGN.md §5 problem 3, second drift component, against a hand-written closure.
    let src = "-0.5*x1 - 0.5*x2*(1 - (cos(2*x1) + 2)^2)";
    for &x in &[[0.0f64, 0.0], [1.0, -1.0], [0.3, 2.5]] {
        let c = (2.0 * x[0]).cos() + 2.0;
        let want = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
        // Same operations in a possibly different order: a few ulps.
        assert!((ev(src, &x) - want).abs() <= 1e-14 * (1.0 + want.abs()));
    }
}

fn err(src: &str) -> (usize, ExprErrorKind, String) {
    let e = Expr::parse(src, &V).expect_err(src);
    (e.pos, e.kind.clone(), e.to_string())
}

#[test]
fn errors_carry_positions() {
    let (pos, kind, msg) = err("x1 + y");
    assert_eq!(pos, 5);
    assert!(matches!(kind, ExprErrorKind::UnknownVariable { ref name, .. } if name == "y"));
    assert!(
        msg.contains("column 6") && msg.contains("`y`") && msg.contains("x1, x2"),
        "{msg}"
    );

    let (pos, kind, msg) = err("foo(x1)");
    assert_eq!(pos, 0);
    assert!(matches!(kind, ExprErrorKind::UnknownFunction(ref n) if n == "foo"));
    assert!(msg.contains("sin"), "{msg}");

    let (pos, kind, _) = err("(x1 + 2");
    assert_eq!(pos, 7);
    assert!(matches!(kind, ExprErrorKind::UnexpectedEnd { .. }));

    let (pos, kind, _) = err("x1 + * 2");
    assert_eq!(pos, 5);
    assert!(matches!(kind, ExprErrorKind::UnexpectedToken { .. }));

    let (pos, kind, _) = err("x1 $ 2");
    assert_eq!(pos, 3);
    assert_eq!(kind, ExprErrorKind::UnexpectedChar('$'));

    let (pos, kind, _) = err("x1 x2");
    assert_eq!(pos, 3);
    assert!(matches!(kind, ExprErrorKind::UnexpectedToken { .. }));

    let (_, kind, _) = err("   ");
    assert_eq!(kind, ExprErrorKind::Empty);

    let (pos, kind, _) = err("2 * sin + 1");
    assert_eq!(pos, 4);
    assert!(matches!(kind, ExprErrorKind::MissingArgument(_)));

    let (pos, kind, _) = err("1e999");
    assert_eq!(pos, 0);
    assert!(matches!(kind, ExprErrorKind::BadNumber(_)));

    let (_, kind, _) = err(&format!("{}1{}", "(".repeat(400), ")".repeat(400)));
    assert_eq!(kind, ExprErrorKind::TooDeep);
    let (_, kind, _) = err(&vec!["x1"; 400].join(" + "));
    assert_eq!(kind, ExprErrorKind::TooDeep);
    // Positions count characters, not bytes.
    let (pos, _, _) = err("µ + x1");
    assert_eq!(pos, 0);
}

#[test]
fn derivatives_of_each_function() {
    let x: [f64; 2] = [0.41, 0.77];
    let a = x[0];
    // (expression, analytic d/dx1)
    let cases: Vec<(&str, f64)> = vec![
        ("sin(2*x1)", 2.0 * (2.0 * a).cos()),
        ("cos(x1^2)", -2.0 * a * (a * a).sin()),
        ("tan(x1)", 1.0 + a.tan().powi(2)),
        ("exp(-x1)", -(-a).exp()),
        ("ln(3*x1)", 1.0 / a),
        ("sqrt(x1)", 0.5 / a.sqrt()),
        ("sinh(x1)", a.cosh()),
        ("cosh(x1)", a.sinh()),
        ("tanh(x1)", 1.0 - a.tanh().powi(2)),
        ("abs(x1 - 1)", -1.0),
        ("x1^x2", x[1] * a.powf(x[1] - 1.0)),
        ("x2^x1", x[1].powf(a) * x[1].ln()),
        ("x1/x2", 1.0 / x[1]),
        ("x2/x1", -x[1] / (a * a)),
        ("x1*x2 - 3", x[1]),
        ("x2", 0.0),
    ];
    for (src, want) in cases {
        let d = Expr::parse(src, &V).unwrap().diff(0);
        let got = d.eval(&x);
        // Different but equivalent formulas: agreement to a few ulps of the magnitude.
        assert!(
            (got - want).abs() <= 1e-13 * (1.0 + want.abs()),
            "d/dx1 {src}: got {got} want {want} (derivative `{}`)",
            d.source()
        );
    }
}

#[test]
fn derivative_simplifies_monomials() {
    let d = Expr::parse("x1^2", &V).unwrap().diff(0);
    assert_eq!(d.source(), "(2.0 * x1)");
    let d = Expr::parse("x1*x2", &V).unwrap().diff(1);
    assert_eq!(d.source(), "x1");
    let d = Expr::parse("x2^2", &V).unwrap().diff(0);
    assert!(d.is_constant() && d.eval(&[1.0, 1.0]) == 0.0);
}

#[test]
fn repeated_subexpressions_get_registers() {
    use saddle_lab::expr::Program;
    let e = Expr::parse("(cos(2*x1) + 2)^2 * x2 + (cos(2*x1) + 2)", &V).unwrap();
    let p = Program::compile(e.tree());
    assert!(p.registers() >= 1, "{p:?}");
    let x = [0.3, 0.8];
    let c = (2.0f64 * 0.3).cos() + 2.0;
    assert!((p.eval(&x) - (c * c * 0.8 + c)).abs() < 1e-15);
}
