//! Property tests of the expression language: the parser never panics, printing and
//! re-parsing preserves values, the compiled program agrees with the tree, and symbolic
//! derivatives agree with finite differences.

use proptest::prelude::*;
use saddle_lab::expr::{BinOp, Expr, ExprErrorKind, Func, Node, Program};

const NAMES: [&str; 3] = ["x1", "x2", "x3"];

fn names() -> Vec<String> {
    NAMES.iter().map(|s| s.to_string()).collect()
}

/// Random trees over all operators and functions (values may be non-finite).
fn any_tree() -> impl Strategy<Value = Node> {
    let leaf = prop_oneof![
        (0.0f64..100.0).prop_map(Node::Const),
        (0usize..3).prop_map(Node::Var),
        // Constants that print in scientific notation.
        prop_oneof![Just(1e-7), Just(2.5e21), Just(0.1)].prop_map(Node::Const),
    ];
    leaf.prop_recursive(6, 64, 2, |inner| {
        let op = prop_oneof![
            Just(BinOp::Add),
            Just(BinOp::Sub),
            Just(BinOp::Mul),
            Just(BinOp::Div),
            Just(BinOp::Pow)
        ];
        prop_oneof![
            inner.clone().prop_map(|a| Node::Neg(Box::new(a))),
            (op, inner.clone(), inner.clone()).prop_map(|(op, a, b)| Node::Bin(
                op,
                Box::new(a),
                Box::new(b)
            )),
            (proptest::sample::select(Func::ALL.to_vec()), inner)
                .prop_map(|(f, a)| Node::Call(f, Box::new(a))),
        ]
    })
}

/// Smooth trees on the whole box [-1, 1]^3 with bounded derivatives: polynomials, sin, cos,
/// tanh, exp of bounded arguments, and division by `2 + sin(.)` (never zero).
fn smooth_tree() -> impl Strategy<Value = Node> {
    let leaf = prop_oneof![
        (-2.0f64..2.0).prop_map(Node::Const),
        (0usize..3).prop_map(Node::Var),
    ];
    leaf.prop_recursive(4, 24, 2, |inner| {
        let b = |op, a: Node, c: Node| Node::Bin(op, Box::new(a), Box::new(c));
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| b(BinOp::Add, a, c)),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| b(BinOp::Sub, a, c)),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| b(BinOp::Mul, a, c)),
            (inner.clone(), inner.clone()).prop_map(move |(a, c)| b(
                BinOp::Div,
                a,
                b(
                    BinOp::Add,
                    Node::Const(2.0),
                    Node::Call(Func::Sin, Box::new(c))
                )
            )),
            (inner.clone(), 0u32..4).prop_map(move |(a, k)| b(
                BinOp::Pow,
                a,
                Node::Const(k as f64)
            )),
            (
                proptest::sample::select(vec![Func::Sin, Func::Cos, Func::Tanh]),
                inner.clone()
            )
                .prop_map(|(f, a)| Node::Call(f, Box::new(a))),
            inner
                .clone()
                .prop_map(|a| Node::Call(Func::Exp, Box::new(Node::Call(Func::Sin, Box::new(a))))),
            inner.prop_map(|a| Node::Neg(Box::new(a))),
        ]
    })
}

/// Whether some subtree without variables evaluates to a non-finite value (leaves here are
/// finite, so only operations can).
fn non_finite_constant(n: &Node) -> bool {
    let children = match n {
        Node::Const(_) | Node::Var(_) => return false,
        Node::Neg(a) | Node::Call(_, a) => non_finite_constant(a),
        Node::Bin(_, a, b) => non_finite_constant(a) || non_finite_constant(b),
    };
    children || (n.is_constant() && !n.eval(&[]).is_finite())
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Arbitrary strings over the token alphabet (and some junk) never panic.
    #[test]
    fn random_token_strings_never_panic(toks in proptest::collection::vec(
        prop_oneof![
            Just("x1"), Just("x2"), Just("y"), Just("sin"), Just("ln"), Just("pi"), Just("("),
            Just(")"), Just("+"), Just("-"), Just("*"), Just("/"), Just("^"), Just("**"),
            Just("1"), Just("2.5"), Just("1e3"), Just("1e"), Just(".5"), Just("."), Just(" "),
            Just("$"), Just("é"), Just("1e999"), Just(","),
        ], 0..40)) {
        let src: String = toks.concat();
        if let Ok(e) = Expr::parse(&src, &["x1", "x2"]) {
            let _ = e.eval(&[0.5, -0.5]);
            let _ = e.diff(0).eval(&[0.5, -0.5]);
        }
    }

    /// Arbitrary unicode never panics either.
    #[test]
    fn random_text_never_panics(src in "\\PC{0,60}") {
        let _ = Expr::parse(&src, &["x1", "x2"]);
    }

    /// Printing a tree and parsing the text gives an expression with the same value
    /// (bit-for-bit: the printer parenthesises fully and prints constants exactly), unless a
    /// constant subexpression of it is non-finite: then the parse refuses it, naming that.
    #[test]
    fn print_parse_round_trip(tree in any_tree(), x in proptest::array::uniform3(-3.0f64..3.0)) {
        let text = tree.display(&names()).to_string();
        match Expr::parse(&text, &NAMES) {
            Ok(parsed) => {
                prop_assert!(!non_finite_constant(&tree), "{text} accepted");
                prop_assert!(same(parsed.tree().eval(&x), tree.eval(&x)), "{text}");
            }
            Err(e) => {
                prop_assert!(non_finite_constant(&tree), "{text}: {e}");
                prop_assert!(matches!(e.kind, ExprErrorKind::NonFiniteConstant(_)), "{e}");
            }
        }
    }

    /// The compiled stack program computes exactly what the tree walk computes.
    #[test]
    fn compiled_matches_tree(tree in any_tree(), x in proptest::array::uniform3(-3.0f64..3.0)) {
        let prog = Program::compile(&tree);
        prop_assert!(same(prog.eval(&x), tree.eval(&x)));
    }

    /// Several trees compiled into one program with shared subexpressions give, output by
    /// output, exactly what the trees give (CSE keeps the order of every operation).
    #[test]
    fn multi_output_program_matches_trees(
        pool in proptest::collection::vec(any_tree(), 1..4),
        x in proptest::array::uniform3(-3.0f64..3.0),
    ) {
        // Force repeats: every pool tree, every pairwise product, and their sines.
        let mut trees = pool.clone();
        for a in &pool {
            for b in &pool {
                let ab = Node::Bin(BinOp::Mul, Box::new(a.clone()), Box::new(b.clone()));
                trees.push(Node::Call(Func::Sin, Box::new(ab.clone())));
                trees.push(ab);
            }
        }
        let prog = Program::compile_many(&trees);
        prop_assert_eq!(prog.outputs(), trees.len());
        let mut out = vec![f64::NAN; trees.len()];
        prog.eval_into(&x, &mut |j, v| out[j] = v);
        for (t, o) in trees.iter().zip(&out) {
            prop_assert!(same(*o, t.eval(&x)));
        }
        // The single-output path with CSE inside one tree agrees too.
        let one = Node::Bin(BinOp::Add, Box::new(trees[0].clone()), Box::new(trees[0].clone()));
        prop_assert!(same(Program::compile(&one).eval(&x), one.eval(&x)));
    }

    /// Symbolic derivatives match central differences with Richardson extrapolation.
    #[test]
    fn derivative_matches_finite_differences(
        tree in smooth_tree(),
        x in proptest::array::uniform3(-1.0f64..1.0),
        var in 0usize..3,
    ) {
        let e = Expr::parse(&tree.display(&names()).to_string(), &NAMES).unwrap();
        let d = e.diff(var).eval(&x);
        let h = 1e-3;
        let fd = |h: f64| {
            let (mut p, mut m) = (x, x);
            p[var] += h;
            m[var] -= h;
            (e.eval(&p) - e.eval(&m)) / (2.0 * h)
        };
        // Richardson: error O(h^4 f^(5)) ~ 1e-12 for these bounded smooth trees, plus
        // round-off ~ eps |f| / h ~ 1e-13 |f|; 1e-7 relative leaves a wide margin while
        // still catching any wrong rule (which errs at O(1)).
        let rich = (4.0 * fd(h / 2.0) - fd(h)) / 3.0;
        let scale = 1.0 + d.abs() + e.eval(&x).abs();
        prop_assert!((d - rich).abs() <= 1e-7 * scale, "{} d={d} fd={rich}", e.source());
    }
}
