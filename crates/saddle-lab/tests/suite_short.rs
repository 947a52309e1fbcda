//! A short suite (2 seeds) end to end through the library API.

use saddle_lab::solve::Method;
use saddle_lab::suite::{builtin_problems, run_suite, SuiteOptions};

#[test]
fn short_suite_runs_every_applicable_method() {
    let problems = builtin_problems();
    let opts = SuiteOptions {
        seeds: 2,
        ..SuiteOptions::default()
    };
    let rows = run_suite(&problems, &opts);
    // 3 linear problems x 5 methods + 3 nonlinear x 4 (no riccati).
    assert_eq!(rows.len(), 3 * 5 + 3 * 4);
    for r in &rows {
        let expect = if r.method.is_seeded() { 2 } else { 1 };
        assert_eq!(r.seeds, expect, "{} {}", r.problem, r.method);
        assert!(r.errors.is_empty() || r.method == Method::Pi, "{r:?}");
        assert!((0.0..=1.0).contains(&r.success_rate));
        match r.method {
            // Exact solvers on problems whose answers they reach: all succeed (PI on the
            // nonlinear games without initial weights too, tests/nlpi.rs).
            Method::Riccati | Method::Pi => assert_eq!(r.success_rate, 1.0, "{r:?}"),
            // The default learner is measured to converge from every seed (learner tests).
            Method::Online => {
                assert_eq!(r.success_rate, 1.0, "{r:?}");
                assert!(
                    r.max_initial_rel_error.unwrap() > 0.05,
                    "started at the answer? {r:?}"
                );
            }
            _ => {}
        }
        if r.success_rate == 1.0 {
            assert!(r.max_rel_error.unwrap() <= opts.tolerance);
        }
    }
    let json = serde_json::to_value(&rows).unwrap();
    for key in [
        "problem",
        "method",
        "seeds",
        "success_rate",
        "max_rel_error",
        "median_rel_error",
    ] {
        assert!(json[0].get(key).is_some(), "missing {key}");
    }
}

#[test]
fn rows_are_reproducible() {
    let p: Vec<_> = builtin_problems()
        .into_iter()
        .filter(|p| p.name == "matlab-care")
        .collect();
    let opts = SuiteOptions {
        seeds: 3,
        methods: vec![Method::Online, Method::OnlinePaper],
        ..SuiteOptions::default()
    };
    let a = run_suite(&p, &opts);
    let b = run_suite(&p, &opts);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.max_rel_error, y.max_rel_error);
        assert_eq!(x.successes, y.successes);
    }
}

/// The random-games row runs every seeded method on the games as generated: online-sync,
/// which refuses `[online]` keys, gets each game without the horizon keys the online
/// learners' rows add, so every run ends with a status, not a refusal.
#[test]
fn random_games_row_runs_online_sync() {
    let games = saddle_lab::suite::random_games(3);
    let row = saddle_lab::suite::run_family_row(
        "random-games",
        &games,
        Method::OnlineSync,
        &SuiteOptions::default(),
    );
    assert_eq!(row.seeds, games.len() as u64);
    assert!(row.errors.is_empty(), "{:?}", row.errors);
}
