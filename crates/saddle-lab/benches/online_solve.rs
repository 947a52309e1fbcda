//! `saddle solve --method online` against the authors' MATLAB code of Vamvoudakis & Lewis
//! (2010), run under Octave on this machine kind (external measurements, quoted, not run
//! here): the nonlinear example over 100 s took 1.02 s (ode23, 10.2 ms per simulated
//! second) and the F-16 linear example over 1000 s took 12.8 s (12.8 ms per simulated
//! second).
//!
//! Two figures per example, each the median wall time of `solve` over repeated runs:
//! - per simulated second: the full horizon of the Octave run (100 s, 1000 s) with
//!   `stop = "horizon"`, for the default Dopri5 integration and, for context, RK4 at 5 ms;
//! - time to the answer: the shipped problem file as `saddle solve` runs it (Dopri5,
//!   stopping at convergence), against Octave's whole run.
//!
//! `cargo bench -p saddle-lab --bench online_solve`.

use saddle_lab::problem::Problem;
use saddle_lab::solve::{solve, Method, Solution, SolveOptions};
use std::time::Instant;

/// Octave's wall time for each example's run and its horizon (s).
const OCTAVE: [(&str, &str, f64, f64); 2] = [
    (
        "vl2010_nonlinear",
        include_str!("../../../problems/vl2010_nonlinear.toml"),
        1.02,
        100.0,
    ),
    (
        "vl2010_linear",
        include_str!("../../../problems/vl2010_linear.toml"),
        12.8,
        1000.0,
    ),
];

/// Median wall time (s) of `reps` solves, and the last solution.
fn time_solve(p: &Problem, reps: usize) -> (f64, Solution) {
    let mut times = Vec::with_capacity(reps);
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let s = solve(p, Method::Online, &SolveOptions { seed: 0 }).expect("solve");
        times.push(t0.elapsed().as_secs_f64());
        last = Some(s);
    }
    times.sort_by(f64::total_cmp);
    (times[reps / 2], last.expect("reps >= 1"))
}

fn with_online(text: &str, online: &str) -> String {
    // The shipped files have no [online] table: append one.
    format!("{text}\n[online]\n{online}\n")
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument is a filter we do not support.
    println!("saddle solve --method online against the Octave runs (quoted external figures)");
    println!(
        "{:<18} {:<34} {:>10} {:>12} {:>10}",
        "example", "run", "wall ms", "ms / sim s", "ratio"
    );
    for (name, text, octave_s, horizon) in OCTAVE {
        let octave_per_s = 1e3 * octave_s / horizon;
        for (label, online, reps) in [
            (
                "horizon, dopri5",
                format!("run.duration = {horizon}\nstop = \"horizon\""),
                21,
            ),
            (
                "horizon, rk4 5 ms",
                format!("run.duration = {horizon}\nstop = \"horizon\"\nintegrator = \"rk4\""),
                5,
            ),
        ] {
            let p = Problem::from_toml(&with_online(text, &online), name).expect("problem");
            let (wall, s) = time_solve(&p, reps);
            let per_s = 1e3 * wall / horizon;
            println!(
                "{name:<18} {:<34} {:>10.3} {:>12.5} {:>9.1}x   (Octave {octave_per_s:.1} ms / sim s; rel. error {:.2e})",
                format!("{label} ({horizon} s)"),
                1e3 * wall,
                per_s,
                octave_per_s / per_s,
                s.rel_error.unwrap_or(f64::NAN),
            );
        }
        let p = Problem::from_toml(text, name).expect("problem");
        let (wall, s) = time_solve(&p, 21);
        println!(
            "{name:<18} {:<34} {:>10.3} {:>12} {:>9.1}x   (Octave {octave_s} s for {horizon} s; stopped at {:.1} s, rel. error {:.2e}, {})",
            "to the answer (default)",
            1e3 * wall,
            "-",
            octave_s / wall,
            s.diagnostics.get("t_end").copied().unwrap_or(f64::NAN),
            s.rel_error.unwrap_or(f64::NAN),
            s.status,
        );
    }
}
