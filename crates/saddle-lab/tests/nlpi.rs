//! Nonlinear policy iteration (Algorithm 1) that starts itself: without `[pi]
//! initial_weights`, from the admissible gain of the game linearised at the origin, checked on
//! the nonlinear system by the horizon test; each policy pair checked by simulating its
//! closed loop. Against the analytic values of the converse constructions.

use nalgebra::DMatrix;
use saddle_lab::policy_iteration::{
    self as pi, BellmanForm, InitialGain, InitialPolicy, NonlinearPiOptions, NonlinearPiProblem,
    PiError, PiStatus, PolicyCheck, Samples, StabilityCheck,
};
use saddle_lab::problem::{Problem, ProblemKind};
use saddle_lab::solve::{
    check_box, input_cost, solve, InitialPolicySource, Method, SolveError, SolveOptions,
};
use saddle_lab::suite::builtin_problems;

/// The problem's file text without its `initial_weights` line.
fn without_initial_weights(p: &Problem) -> Problem {
    let (file, text) = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(_, t)| t.contains(&format!("name = \"{}\"", p.name)))
        .unwrap();
    let stripped: String = text
        .lines()
        .filter(|l| !l.starts_with("initial_weights"))
        .map(|l| format!("{l}\n"))
        .collect();
    Problem::from_toml(&stripped, file).unwrap()
}

/// Every nonlinear suite problem, from no initial weights: the start is a gain of the
/// linearisation (the open loops are unstable at the origin, so not `zero`), and PI reaches
/// the analytic value. The requirement is 1 % in `‖W - W*‖₂ / ‖W*‖₂`; each basis contains V*,
/// so V* is a fixed point of the least-squares iteration and is reached to round-off, and
/// 1e-8 (least-squares conditioning ~1e2 times the stop ε₀ = 1e-10) is asserted.
#[test]
fn every_nonlinear_problem_starts_itself_and_reaches_its_value() {
    let mut names = Vec::new();
    for p in builtin_problems() {
        if !matches!(p.kind, ProblemKind::Nonlinear(_)) {
            continue;
        }
        let p = without_initial_weights(&p);
        assert!(p.pi.initial_weights.is_none());
        let s = solve(&p, Method::Pi, &SolveOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            matches!(s.initial_policy, Some(InitialPolicySource::Linearised(g)) if g != InitialGain::Zero),
            "{}: {:?}",
            p.name,
            s.initial_policy
        );
        assert!(s.converged, "{}: {}", p.name, s.status);
        let err = s.rel_error.unwrap();
        assert!(err < 1e-8, "{}: relative weight error {err:e}", p.name);
        // The independent HJI check of solve agrees (the exact value has residual ~1e-15).
        assert!(s.hji_residual < 1e-8, "{}: {}", p.name, s.hji_residual);
        println!(
            "{}: from {}, {} outer iterations, error {err:.3e}",
            p.name,
            s.initial_policy.unwrap(),
            s.iterations.unwrap()
        );
        names.push(p.name.clone());
    }
    assert_eq!(
        names,
        [
            "vl2010-nonlinear",
            "vl2012-nonlinear-zero-sum",
            "converse-hji-oscillator"
        ]
    );
}

/// The 2010 example's file documents a user start (`V0 = x1² + x2²`) and keeps it: both paths
/// reach the same analytic value (1e-8 as above), and the output names each start.
#[test]
fn a_user_start_and_the_self_start_agree() {
    let given = builtin_problems()
        .into_iter()
        .find(|p| p.name == "vl2010-nonlinear")
        .unwrap();
    assert!(given.pi.initial_weights.is_some());
    let a = solve(&given, Method::Pi, &SolveOptions::default()).unwrap();
    let b = solve(
        &without_initial_weights(&given),
        Method::Pi,
        &SolveOptions::default(),
    )
    .unwrap();
    assert_eq!(a.initial_policy, Some(InitialPolicySource::Given));
    assert_eq!(
        b.initial_policy,
        Some(InitialPolicySource::Linearised(InitialGain::Lqr))
    );
    for s in [&a, &b] {
        assert!(s.converged && s.rel_error.unwrap() < 1e-8, "{s:?}");
    }
    let json = serde_json::to_value(&b).unwrap();
    assert_eq!(json["initial_policy"], "lqr");
    assert_eq!(
        b.initial_policy.unwrap().to_string(),
        "lqr gain of the linearisation at the origin"
    );
}

/// The linearisation of the new problem's expressions (central differences, step 1e-4:
/// truncation h² |f'''| / 6 ~ 1e-8) against its hand-derived Jacobian:
/// `A = [[-1 - a(0)²/9, w(0)], [-w(0), -1/2 + b(0)²/4]] = [[-10/9, 2], [-2, 7/4]]`,
/// `B = g(0) = [0, 3]`, `D = k(0) = [1, 0]`, `Q = ½ ∇²(x1² + x2²/2) = diag(1, 1/2)`; and its
/// open loop is unstable: a focus `23/72 ± i √(37/18 - (23/72)²) = 0.319 ± 1.398i`.
#[test]
fn the_oscillator_linearises_to_its_hand_derived_jacobian() {
    let p = builtin_problems()
        .into_iter()
        .find(|p| p.name == "converse-hji-oscillator")
        .unwrap();
    let ProblemKind::Nonlinear(np) = &p.kind else {
        panic!("nonlinear expected")
    };
    let (a, b, d, q) = pi::linearise(&np.system, &|x| np.q.eval(x));
    let expect_a = DMatrix::from_row_slice(2, 2, &[-10.0 / 9.0, 2.0, -2.0, 1.75]);
    assert!((&a - &expect_a).amax() < 1e-7, "{a}");
    assert!((&b - DMatrix::from_column_slice(2, 1, &[0.0, 3.0])).amax() < 1e-15);
    assert!((&d - DMatrix::from_column_slice(2, 1, &[1.0, 0.0])).amax() < 1e-15);
    // Q's Hessian by second differences: rounding eps |Q| / h² ~ 1e-8.
    let expect_q = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.5]);
    assert!((&q - &expect_q).amax() < 1e-6, "{q}");
    let eig = a.complex_eigenvalues();
    assert!(
        eig.iter()
            .all(|l| (l.re - 23.0 / 72.0).abs() < 1e-6 && (l.im.abs() - 1.397681).abs() < 1e-6),
        "{eig}"
    );
}

/// A linearised gain that is admissible at the origin but whose region of attraction does
/// not hold the sample box: `x' = x + x³ + u`, `Q = x²`, `R = 1` has the LQR gain
/// `K = 1 + √2`, and `x' = -√2 x + x³` escapes from `|x| > 2^{1/4} ≈ 1.19`. On the box
/// `[-2, 2]` the horizon test fails; the error says the LQR candidate failed, as a run-time
/// failure (exit 1), not an input error.
#[test]
fn a_linearised_gain_that_does_not_stabilize_is_named() {
    let text = r#"
[problem]
kind = "nonlinear"
name = "cubic"
states = ["x"]
f = ["x + x^3"]
g = [["1"]]
Q = "x^2"
R = [[1.0]]
basis = ["x^2", "x^4"]

[pi]
sample_box = [2.0]
"#;
    let p = Problem::from_toml(text, "cubic.toml").unwrap();
    let e = solve(&p, Method::Pi, &SolveOptions::default()).unwrap_err();
    let SolveError::Pi {
        source:
            PiError::LinearisedGainNotStabilizing {
                candidate,
                initial_norm,
                ..
            },
    } = &e
    else {
        panic!("{e}")
    };
    assert_eq!(*candidate, InitialGain::Lqr);
    assert!(*initial_norm > 2f64.powf(0.25), "{initial_norm}");
    assert!(!e.is_input_error());
    assert!(
        e.to_string().contains(
            "the lqr gain of the game linearised at the origin does not stabilize the \
             nonlinear system"
        ),
        "{e}"
    );
    // Inside the region of attraction the same gain starts PI (the box [-1, 1]).
    let inside = Problem::from_toml(&text.replace("[2.0]", "[1.0]"), "cubic.toml").unwrap();
    let s = solve(&inside, Method::Pi, &SolveOptions::default()).unwrap();
    assert_eq!(
        s.initial_policy,
        Some(InitialPolicySource::Linearised(InitialGain::Lqr))
    );
}

/// On a saturated game the start is the gain through the game's saturation, inside the
/// bounds: problem 3 with `|u| < 1` on `[-0.5, 0.5]²` (where the bound can hold the state).
/// Its value is not known in closed form, so the two starts, the documented user weights and
/// the saturated LQR gain, must reach the same fixed point (to 1e-8, the stop ε₀ = 1e-10
/// times the least-squares conditioning); and every input of the start is inside the bound.
#[test]
fn a_saturated_game_starts_from_the_saturated_gain() {
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1
        .replace("R = [[1.0]]", "R = [[1.0]]\nbounds = [1.0]")
        .replace("[pi]", "[pi]\nsample_box = [0.5, 0.5]");
    let given = Problem::from_toml(&text, "sat.toml").unwrap();
    let selfstart = without_initial_weights_text(&text);
    let a = solve(&given, Method::Pi, &SolveOptions::default()).unwrap();
    let b = solve(&selfstart, Method::Pi, &SolveOptions::default()).unwrap();
    assert!(a.converged && b.converged, "{} / {}", a.status, b.status);
    assert_eq!(
        b.initial_policy,
        Some(InitialPolicySource::Linearised(InitialGain::Lqr))
    );
    let diff = a
        .weights
        .iter()
        .zip(&b.weights)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(diff < 1e-8, "{:?} vs {:?}", a.weights, b.weights);
    // The saturated value differs from the unsaturated V* = [0.5, 0, 1].
    assert!((a.weights[2] - 1.0).abs() > 1e-3, "{:?}", a.weights);

    // The start itself, through the library: u = ū tanh(-Kx/ū) strictly inside |u| < 1 even
    // where -Kx is far outside (the box [-5, 5]², |Kx| up to ~40).
    let ProblemKind::Nonlinear(np) = &selfstart.kind else {
        panic!()
    };
    let cost = input_cost(&selfstart).unwrap();
    let q = |x: &[f64]| np.q.eval(x);
    let basis = selfstart.basis();
    let (al, bl, _, ql) = pi::linearise(&np.system, &q);
    let (k, from) =
        pi::admissible_initial_gain(&al, &bl, &DMatrix::zeros(2, 0), &ql, &np.r, 1.0).unwrap();
    let prob = NonlinearPiProblem {
        system: &np.system,
        basis: &*basis,
        q: &q,
        cost: &cost,
        gamma: 1.0,
        adversary_bound: None,
    };
    let far = Samples::Box {
        lower: vec![-5.0; 2],
        upper: vec![5.0; 2],
        count: 200,
        seed: 1,
    };
    let opts = NonlinearPiOptions {
        stability_check: None,
        max_outer: 1,
        max_inner: 1,
        ..Default::default()
    };
    let start = InitialPolicy::Gain {
        k: &k,
        source: from,
    };
    // Out-of-bounds inputs are an error before the first evaluation: the unsaturated -Kx
    // is refused on this box, the saturated start is not.
    let res = pi::nonlinear_policy_iteration(&prob, start, &far, &opts);
    assert!(res.is_ok(), "{res:?}");
    let linear = |x: &[f64], u: &mut [f64]| u[0] = -(k[(0, 0)] * x[0] + k[(0, 1)] * x[1]);
    let res = pi::nonlinear_policy_iteration(&prob, InitialPolicy::Feedback(&linear), &far, &opts);
    assert!(
        matches!(res, Err(PiError::InitialPolicyOutOfBounds { .. })),
        "{res:?}"
    );
}

fn without_initial_weights_text(text: &str) -> Problem {
    let stripped: String = text
        .lines()
        .filter(|l| !l.starts_with("initial_weights"))
        .map(|l| format!("{l}\n"))
        .collect();
    Problem::from_toml(&stripped, "sat.toml").unwrap()
}

/// Why `solve` checks each pair by simulation: on the converse-HJI game (`Q = x1⁴ + x2²/2`,
/// semidefinite to second order) the value of the stabilizing start `u₀ = -c x2` grows like
/// `x1⁴` along the x1 axis, and its least-squares fit is negative near it, so the value-sign
/// test calls it unstable at once; the horizon test on the pairs' closed loops lets the
/// iteration reach V* (to 1e-8 as above). Both from the user start `V0 = x2²`.
#[test]
fn the_value_sign_test_fails_where_the_horizon_test_does_not() {
    let p = builtin_problems()
        .into_iter()
        .find(|p| p.name == "vl2012-nonlinear-zero-sum")
        .unwrap();
    let ProblemKind::Nonlinear(np) = &p.kind else {
        panic!()
    };
    let cost = input_cost(&p).unwrap();
    let q = |x: &[f64]| np.q.eval(x);
    let basis = p.basis();
    let prob = NonlinearPiProblem {
        system: &np.system,
        basis: &*basis,
        q: &q,
        cost: &cost,
        gamma: np.gamma.unwrap(),
        adversary_bound: None,
    };
    let half = check_box(&p);
    let samples = Samples::Box {
        lower: half.iter().map(|h| -h).collect(),
        upper: half.clone(),
        count: 200,
        seed: 0,
    };
    let w0 = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let sign = pi::nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&w0),
        &samples,
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert!(
        matches!(sign.status, PiStatus::LostStability { outer: 0, inner: 0, diagnostic } if diagnostic < 0.0),
        "{:?}",
        sign.status
    );
    let opts = NonlinearPiOptions {
        policy_check: PolicyCheck::Horizon(StabilityCheck::default()),
        ..Default::default()
    };
    let horizon =
        pi::nonlinear_policy_iteration(&prob, InitialPolicy::Weights(&w0), &samples, &opts)
            .unwrap();
    assert_eq!(horizon.status, PiStatus::Converged);
    let answer = p.answer.as_ref().unwrap();
    let err = saddle_lab::solve::rel_error(&horizon.weights, &answer.weights);
    assert!(err < 1e-8, "{err:e}");
}

/// The horizon test of the pairs can fail too, as the linear PI's Hurwitz test does: the
/// game `x' = -x + u + d`, `Q = x²`, `R = 1` at `γ = 0.8` (above `γ* = 1/√2`) from the user
/// start `u₀ = 0` (stable, but its loop's L2 gain 1 is above γ), where the adversary's
/// iterates destabilise the loop at inner iteration 2 (diagnostic `|x(T)|/|x(0)|` far above
/// the test's 0.5). Without the user start, the admissible gain (bounded-real test) starts a
/// run that reaches the GARE value `P = (1 - √(2 - γ⁻²)) / (γ⁻² - 1) = 0.6018883…` (1e-10
/// relative: one exact basis term, the stop at ε₀ = 1e-10).
#[test]
fn the_pair_horizon_test_reports_lost_stability() {
    let text = r#"
[problem]
kind = "nonlinear"
name = "lag"
states = ["x"]
f = ["-x"]
g = [["1"]]
k = [["1"]]
Q = "x^2"
R = [[1.0]]
gamma = 0.8
basis = ["x^2"]

[pi]
initial_weights = [0.0]
"#;
    let p = Problem::from_toml(text, "lag.toml").unwrap();
    let s = solve(&p, Method::Pi, &SolveOptions::default()).unwrap();
    assert!(
        matches!(
            s.status,
            saddle_lab::solve::SolveStatus::LostStability { outer: 0, inner: 2, diagnostic }
                if diagnostic > 1.0
        ),
        "{}",
        s.status
    );
    let s = solve(
        &without_initial_weights_text(text),
        Method::Pi,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(s.converged, "{}", s.status);
    let a = 1.0 / (0.8f64 * 0.8) - 1.0;
    let p_gare = (1.0 - (1.0 - a).sqrt()) / a;
    assert!(
        (s.weights[0] - p_gare).abs() < 1e-10 * p_gare,
        "{} vs {p_gare}",
        s.weights[0]
    );
}

/// The integral (interval) form of the Bellman equation (`BellmanForm::Interval`), alone and
/// beside the differential rows (`BellmanForm::Joint`), reaches the same analytic values as
/// the differential form, on the 2010 nonlinear example
/// (`V* = ½x1² + x2²`, from its file's start) and the 2012 zero-sum game (from `V0 = x2²`),
/// each pair checked by the horizon test. Its rows integrate the closed loop by RK4, so the error is the
/// integrator's: RK4's local error at a 1 ms step is O(h⁵) of these O(1)-rate loops. Measured
/// 6.7e-12 and 1.5e-12 in `‖W - W*‖₂ / ‖W*‖₂` (interval rows alone); 1e-9 is asserted, room for the least
/// squares' conditioning and the stop at ε₀ = 1e-9.
#[test]
fn the_interval_bellman_form_reaches_the_analytic_values() {
    for name in ["vl2010-nonlinear", "vl2012-nonlinear-zero-sum"] {
        let p = builtin_problems()
            .into_iter()
            .find(|p| p.name == name)
            .unwrap();
        let ProblemKind::Nonlinear(np) = &p.kind else {
            panic!()
        };
        let cost = input_cost(&p).unwrap();
        let q = |x: &[f64]| np.q.eval(x);
        let basis = p.basis();
        let prob = NonlinearPiProblem {
            system: &np.system,
            basis: &*basis,
            q: &q,
            cost: &cost,
            gamma: np.gamma.unwrap_or(1.0),
            adversary_bound: None,
        };
        let half = check_box(&p);
        let samples = Samples::Box {
            lower: half.iter().map(|h| -h).collect(),
            upper: half.clone(),
            count: 200,
            seed: 0,
        };
        // The 2010 file's start, and for the 2012 game `V0 = x2²` as above.
        let w0 = p.pi.initial_weights.clone().map_or_else(
            || vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            |w| w.as_slice().to_vec(),
        );
        let forms = [
            BellmanForm::Interval {
                horizon: 0.5,
                step: 1e-3,
            },
            BellmanForm::Joint {
                horizon: 0.5,
                step: 1e-3,
                weight: 100.0,
            },
        ];
        let opts = NonlinearPiOptions {
            policy_check: PolicyCheck::Horizon(StabilityCheck::default()),
            tolerance: 1e-9,
            inner_tolerance: 1e-10,
            ..Default::default()
        };
        for bellman in forms {
            let opts = NonlinearPiOptions { bellman, ..opts };
            let r = pi::nonlinear_policy_iteration(
                &prob,
                InitialPolicy::Weights(w0.as_slice()),
                &samples,
                &opts,
            )
            .unwrap();
            assert_eq!(r.status, PiStatus::Converged, "{name} {bellman:?}");
            let err = saddle_lab::solve::rel_error(&r.weights, &p.answer.as_ref().unwrap().weights);
            assert!(err < 1e-9, "{name} {bellman:?}: {err:e}");
            println!("{name}: {bellman:?}, error {err:.3e}");
            // The interval rows are integrated in parallel: one thread gives the same bits.
            let one = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap()
                .install(|| {
                    pi::nonlinear_policy_iteration(
                        &prob,
                        InitialPolicy::Weights(w0.as_slice()),
                        &samples,
                        &opts,
                    )
                    .unwrap()
                });
            assert_eq!(one, r, "{name} {bellman:?}");
        }
        // A step longer than the interval is named.
        for (bellman, field) in [
            (
                BellmanForm::Interval {
                    horizon: 0.5,
                    step: 1.0,
                },
                "bellman.step",
            ),
            (
                BellmanForm::Joint {
                    horizon: 0.5,
                    step: 0.1,
                    weight: -1.0,
                },
                "bellman.weight",
            ),
        ] {
            let bad = NonlinearPiOptions { bellman, ..opts };
            let e = pi::nonlinear_policy_iteration(
                &prob,
                InitialPolicy::Weights(w0.as_slice()),
                &samples,
                &bad,
            )
            .unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
        }
    }
}
