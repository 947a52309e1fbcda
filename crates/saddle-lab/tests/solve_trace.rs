//! `solve_traced`: the online run's time history beside the solution `solve` returns.

use saddle_lab::solve::{solve, solve_traced, Method, SolveOptions};
use saddle_lab::suite::builtin_problems;

fn problem(name: &str) -> saddle_lab::problem::Problem {
    builtin_problems()
        .into_iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no problem {name}"))
}

#[test]
fn the_trace_changes_nothing_and_ends_at_the_weights() {
    let p = problem("vl2012-zero-sum");
    let opts = SolveOptions { seed: 5 };
    let plain = solve(&p, Method::Online, &opts).unwrap();
    let (traced, trace) = solve_traced(&p, Method::Online, &opts).unwrap();
    // The observer only reads the run: the same weights and diagnostics, bit for bit.
    assert_eq!(plain.weights, traced.weights);
    assert_eq!(plain.diagnostics, traced.diagnostics);
    let n = trace.t.len();
    assert!(n > 2);
    assert_eq!(trace.t[0], 0.0);
    assert!(trace.t.windows(2).all(|w| w[1] > w[0]));
    assert_eq!(trace.t[n - 1], traced.diagnostics["t_end"]);
    assert_eq!(trace.critic[n - 1], traced.weights);
    assert_eq!(Some(&trace.critic[0]), traced.initial_weights.as_ref());
    // The problem's x0.
    assert_eq!(trace.state[0], vec![1.0, -1.0, 1.0]);
    assert!(trace.state.iter().all(|x| x.len() == 3));
    // Greedy actors: no actor weights in the augmented state.
    assert!(trace.operator.iter().all(Vec::is_empty));
}

#[test]
fn other_methods_have_an_empty_trace() {
    let p = problem("vl2012-zero-sum");
    let (s, trace) = solve_traced(&p, Method::Riccati, &SolveOptions::default()).unwrap();
    assert!(s.converged);
    assert!(trace.t.is_empty() && trace.critic.is_empty());
}
