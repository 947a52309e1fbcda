//! `solve` on the shipped problems: every method against the independently known answers,
//! error classes, and the JSON shape.

use saddle_lab::problem::Problem;
use saddle_lab::solve::{
    hji_residual, rel_error, solve, Method, SolveError, SolveOptions, SolveStatus,
};
use saddle_lab::suite::builtin_problems;

fn problem(name: &str) -> Problem {
    builtin_problems()
        .into_iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no problem {name}"))
}

fn run(name: &str, method: Method) -> saddle_lab::solve::Solution {
    solve(&problem(name), method, &SolveOptions { seed: 3 }).unwrap_or_else(|e| panic!("{e}"))
}

/// Answers are given to 6 digits (|P| ~ 1): rounding alone leaves up to ~5e-7 relative
/// error, so 2e-6 accepts a correct solver and rejects any real error; matlab-care has 4
/// digits (5e-5 per entry) hence 1e-4.
fn answer_tol(name: &str) -> f64 {
    if name == "matlab-care" {
        1e-4
    } else {
        2e-6
    }
}

#[test]
fn riccati_matches_the_linear_answers() {
    for name in ["vl2010-linear", "vl2012-zero-sum", "matlab-care"] {
        let s = run(name, Method::Riccati);
        assert!(s.converged, "{name}");
        assert!(
            s.rel_error.unwrap() < answer_tol(name),
            "{name}: {:?}",
            s.rel_error
        );
        // A Riccati solution is exact up to round-off: its own residual and the independent
        // HJI check on samples are both at the 1e-15 level; 1e-12 leaves margin.
        assert!(
            s.residual < 1e-12 && s.hji_residual < 1e-12,
            "{name}: {s:?}"
        );
        assert!(s.p.is_some());
    }
    let s = run("vl2012-zero-sum", Method::Riccati);
    // DESIGN.md §5: gamma* = 3.464686 (7 digits), bisection to 1e-7 relative.
    let published = saddle_core::test_models::vl2012_zero_sum()
        .1
        .gamma_star
        .unwrap();
    assert!(
        (s.gamma_star.unwrap() - published).abs() < 1e-5,
        "{:?}",
        s.gamma_star
    );
    assert!(run("vl2010-linear", Method::Riccati).gamma_star.is_none());
}

#[test]
fn policy_iteration_matches_riccati_and_the_nonlinear_answer() {
    for name in ["vl2010-linear", "vl2012-zero-sum", "matlab-care"] {
        let pi = run(name, Method::Pi);
        let ric = run(name, Method::Riccati);
        assert!(pi.converged, "{name}: {}", pi.status);
        // Newton-Kleinman converges quadratically to the same stabilizing solution: the two
        // agree to round-off; 1e-10 relative.
        let ans = nalgebra::DVector::from_vec(ric.weights.clone());
        assert!(rel_error(&pi.weights, &ans) < 1e-10, "{name}");
    }
    let s = run("vl2010-nonlinear", Method::Pi);
    assert!(s.converged, "{}", s.status);
    // The basis contains V* exactly, so least-squares PI reaches it to round-off.
    assert!(s.rel_error.unwrap() < 1e-8, "{:?}", s.rel_error);
}

#[test]
fn online_default_converges_on_the_nonlinear_problem() {
    let s = run("vl2010-nonlinear", Method::Online);
    assert_eq!(s.seed, Some(3));
    assert!(s.converged, "{}", s.status);
    assert!(s.rel_error.unwrap() <= 0.01, "{:?}", s.rel_error);
    // It did not start at the answer.
    assert!(
        s.initial_rel_error.unwrap() > 0.05,
        "{:?}",
        s.initial_rel_error
    );
}

#[test]
fn paper_literal_returns_a_status() {
    let s = run("vl2010-linear", Method::OnlinePaper);
    // Whatever it is, the status agrees with the converged flag and prints as a line.
    assert_eq!(s.converged, s.status.is_converged());
    assert!(!s.status.to_string().is_empty());
    assert_eq!(s.weights.len(), 6);
}

#[test]
fn inapplicable_and_bad_settings_are_input_errors() {
    let e = solve(
        &problem("vl2010-nonlinear"),
        Method::Riccati,
        &SolveOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, SolveError::NotApplicable { .. }) && e.is_input_error(),
        "{e}"
    );
    assert!(e.to_string().contains("linear problems only"));

    // matlab-care's A is unstable: PI without [pi] initial_gain starts from the LQR gain
    // (K = 0 does not stabilize) and reaches the Riccati answer.
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("matlab"))
        .unwrap()
        .1;
    let cut = text.find("[pi]").unwrap();
    let p = Problem::from_toml(&text[..cut], "m.toml").unwrap();
    let r = solve(&p, Method::Pi, &SolveOptions::default()).unwrap();
    let exact = solve(&p, Method::Riccati, &SolveOptions::default()).unwrap();
    assert_eq!(r.initial_policy.map(|s| s.as_str()), Some("lqr"));
    assert!(r.converged, "{}", r.status);
    let err = r
        .weights
        .iter()
        .zip(&exact.weights)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        err <= 1e-8 * exact.weights.iter().fold(0.0f64, |m, w| m.max(w.abs())),
        "{err}"
    );
    // A non-stabilizing K0 is named as such.
    let bad = format!("{}\n[pi]\ninitial_gain = [[0.0, 0.0]]\n", &text[..cut]);
    let p = Problem::from_toml(&bad, "m.toml").unwrap();
    let e = solve(&p, Method::Pi, &SolveOptions::default()).unwrap_err();
    assert!(
        e.is_input_error() && e.to_string().contains("not stabilizing"),
        "{e}"
    );
}

#[test]
fn gamma_below_gamma_star_is_a_runtime_failure() {
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2012_zero_sum"))
        .unwrap()
        .1
        .replace("gamma = 5.0", "gamma = 2.0");
    let p = Problem::from_toml(&text, "z.toml").unwrap();
    let e = solve(&p, Method::Riccati, &SolveOptions::default()).unwrap_err();
    assert!(
        matches!(e, SolveError::Failed { .. }) && !e.is_input_error(),
        "{e}"
    );
    // Policy iteration finds no admissible initial gain there, and says why.
    let e = solve(&p, Method::Pi, &SolveOptions::default()).unwrap_err();
    assert!(!e.is_input_error(), "{e}");
    assert!(
        matches!(
            e,
            SolveError::Pi {
                source: saddle_lab::policy_iteration::PiError::NoAdmissibleInitialGain {
                    reason: saddle_lab::policy_iteration::Inadmissible::GammaNotAboveStar {
                        gamma: 2.0,
                        ..
                    }
                }
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().starts_with(
            "method `pi` failed: no admissible initial gain: γ = 2 is not above γ* = "
        ),
        "{e}"
    );
}

#[test]
fn hji_residual_separates_right_from_wrong() {
    for p in builtin_problems() {
        let w = &p.answer.as_ref().unwrap().weights;
        let exact = hji_residual(&p, w.as_slice());
        // Linear answers carry 6 (4) printed digits: residual ~1e-6 (1e-4); the nonlinear
        // answers are exact: round-off only.
        assert!(exact < 1e-3, "{}: {exact}", p.name);
        let mut wrong = w.clone();
        wrong.iter_mut().for_each(|v| *v *= 1.1);
        let off = hji_residual(&p, wrong.as_slice());
        assert!(
            off > 10.0 * exact && off > 1e-3,
            "{}: {off} vs {exact}",
            p.name
        );
    }
}

#[test]
fn saturation_enters_the_hji_residual() {
    // Problem 3 with a bound far above any input on the check box: the saturated greedy
    // policy and R_s reduce to the quadratic ones up to O((u/ū)²) ~ 1e-8 relative.
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1;
    let loose = Problem::from_toml(
        &text.replace("R = [[1.0]]", "R = [[1.0]]\nbounds = [1e4]"),
        "l",
    )
    .unwrap();
    let tight = Problem::from_toml(
        &text.replace("R = [[1.0]]", "R = [[1.0]]\nbounds = [0.5]"),
        "t",
    )
    .unwrap();
    let w = [0.5, 0.0, 1.0];
    assert!(hji_residual(&loose, &w) < 1e-6);
    // With a tight bound V* of the unconstrained problem no longer solves the HJI equation.
    assert!(hji_residual(&tight, &w) > 1e-2);
}

#[test]
fn json_has_the_documented_keys() {
    let s = run("vl2012-zero-sum", Method::Riccati);
    let v = serde_json::to_value(&s).unwrap();
    for key in [
        "method",
        "basis",
        "weights",
        "P",
        "gamma_star",
        "residual",
        "converged",
        "wall_time_s",
        "hji_residual",
        "rel_error",
        "status",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["method"], "riccati");
    assert_eq!(v["basis"][1], "x1*x2");
    assert_eq!(v["P"].as_array().unwrap().len(), 3);
}

#[test]
fn online_settings_map_onto_the_learner_config() {
    use saddle_core::learner::{CriticLaw, InitialWeights};
    use saddle_lab::solve::learner_config;
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1;
    let with = format!(
        "{text}\n[online]\nalpha = 3.0\nrun = {{ duration = 4.0, step = 0.01 }}\nexploration.until = 1.0\ninit.warm_start = {{ w0 = [0.6, 0.1, 0.9], perturbation = 0.05 }}\n"
    );
    let p = Problem::from_toml(&with, "o.toml").unwrap();
    let c = learner_config(&p, Method::Online, 9).unwrap();
    assert_eq!(
        (c.run.duration, c.run.step, c.alpha, c.seed),
        (4.0, 0.01, 3.0, 9)
    );
    assert_eq!(c.exploration.until, 1.0);
    assert_eq!(
        c.init,
        InitialWeights::WarmStart {
            w0: vec![0.6, 0.1, 0.9],
            perturbation: 0.05
        }
    );
    // The paper-literal method keeps the paper's laws, gain and U[0,1] start: the keys it
    // would ignore are errors naming them, the shared ones apply.
    let e = learner_config(&p, Method::OnlinePaper, 9).unwrap_err();
    assert!(e.is_input_error());
    assert!(e.to_string().contains("`online.alpha`"), "{e}");
    // Policy iteration uses no [online] key at all.
    let e = solve(&p, Method::Pi, &SolveOptions { seed: 0 }).unwrap_err();
    assert!(e.is_input_error());
    assert!(
        e.to_string()
            .contains("`online.alpha` is not used by --method pi"),
        "{e}"
    );
    let shared =
        format!("{text}\n[online]\nrun.duration = 4.0\nrun.step = 0.01\nexploration.until = 1.0\n");
    let p_shared = Problem::from_toml(&shared, "o.toml").unwrap();
    let c = learner_config(&p_shared, Method::OnlinePaper, 9).unwrap();
    assert_eq!(c.critic, CriticLaw::Gradient);
    assert_eq!(c.alpha, 10.0);
    assert_eq!(c.init, InitialWeights::Uniform01);
    assert_eq!(c.run.duration, 4.0);
    // A warm start near (not at) the answer converges, and reports its initial error.
    let s = solve(&p, Method::Online, &SolveOptions { seed: 1 }).unwrap();
    assert!(s.converged && s.rel_error.unwrap() <= 0.01, "{s:?}");
    assert!(s.initial_rel_error.unwrap() > 0.05);
}

/// `solve --method online` stops at convergence by default, well before the 15 s horizon,
/// within the settle tolerance's reach of the answer (the criteria's `1e-5` relative
/// change over a 1 s window: `1e-4` accepts that and rejects a wrong fixed point), and says
/// how it ran; `stop = "horizon"` runs the whole duration and reaches the exact weights
/// (`V*` is in the basis) to rounding.
#[test]
fn online_solve_stops_at_convergence_by_default() {
    let s = run("vl2010-nonlinear", Method::Online);
    assert!(s.converged, "{}", s.status);
    assert_eq!((s.integrator, s.stop), (Some("dopri5"), Some("converged")));
    let t_end = s.diagnostics["t_end"];
    assert!(t_end < 10.0, "stopped at {t_end}");
    assert!(s.rel_error.unwrap() < 1e-4, "{:?}", s.rel_error);
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1;
    let p = Problem::from_toml(&format!("{text}\n[online]\nstop = \"horizon\"\n"), "h").unwrap();
    let h = solve(&p, Method::Online, &SolveOptions { seed: 3 }).unwrap();
    assert!(h.converged && h.diagnostics["t_end"] > 14.99);
    assert!(h.rel_error.unwrap() < 1e-12, "{:?}", h.rel_error);
    assert_eq!(
        run("vl2010-nonlinear", Method::OnlinePaper).integrator,
        Some("rk4")
    );
}

/// `online-sync` over seeds `0..seeds` of `name`: how many runs are converged and within
/// 1 % of the answer (the suite's success), checking on the way that every run is reported
/// with a status, starts away from the answer, and that a converged run is within 1 % (a
/// run the method calls converged while wrong would be a false report).
fn online_sync_successes(name: &str, seeds: u64) -> u64 {
    let p = problem(name);
    let mut within = 0;
    for seed in 0..seeds {
        let s = solve(&p, Method::OnlineSync, &SolveOptions { seed }).unwrap();
        assert_eq!(s.seed, Some(seed));
        assert_eq!(s.integrator, Some("dopri5"));
        assert!(s.initial_rel_error.unwrap() > 0.05, "started at the answer");
        let e = s.rel_error.unwrap();
        if s.converged {
            assert!(e <= 0.01, "{name} seed {seed}: converged with error {e}");
            within += 1;
        } else {
            assert!(
                matches!(
                    s.status,
                    SolveStatus::Diverged { .. } | SolveStatus::SyncNotConverged { .. }
                ),
                "{}",
                s.status
            );
        }
    }
    within
}

/// The F-16 example (VL 2010, answer the CARE `P`): every seed of 0-19 converges within 1 %
/// (README: 20/20, the authors' Octave runs 10/10). The same seeds as the README row.
#[test]
fn online_sync_reaches_the_f16_care_solution() {
    assert_eq!(online_sync_successes("vl2010-linear", 20), 20);
}

/// The 2012 zero-sum F-16 game (answer the GARE `P`): 20/20 over seeds 0-19, as documented.
#[test]
fn online_sync_reaches_the_f16_game_solution() {
    assert_eq!(online_sync_successes("vl2012-zero-sum", 20), 20);
}

/// The 2010 nonlinear example (`W* = [½, 0, 1]`): 19 of seeds 0-19 (README; seed 18
/// diverges at 2.8 s); the authors' Octave runs: 4 of 10.
#[test]
fn online_sync_reaches_the_nonlinear_value() {
    assert_eq!(online_sync_successes("vl2010-nonlinear", 20), 19);
}

/// Same seed, bit-identical weights; the method refuses bounded inputs by name.
#[test]
fn online_sync_is_deterministic_and_refuses_bounds() {
    let p = problem("vl2010-nonlinear");
    let a = solve(&p, Method::OnlineSync, &SolveOptions { seed: 7 }).unwrap();
    let b = solve(&p, Method::OnlineSync, &SolveOptions { seed: 7 }).unwrap();
    let bits = |w: &[f64]| w.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.weights), bits(&b.weights));
    assert_eq!(a.status, b.status);
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1;
    let bounded = Problem::from_toml(
        &text.replace("R = [[1.0]]", "R = [[1.0]]\nbounds = [1.0]"),
        "b",
    )
    .unwrap();
    let e = solve(&bounded, Method::OnlineSync, &SolveOptions { seed: 0 }).unwrap_err();
    assert!(matches!(e, SolveError::NotApplicable { .. }), "{e}");
    assert!(e.is_input_error());
}
