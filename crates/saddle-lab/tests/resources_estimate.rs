//! Resource estimates at load time (`saddle_lab::resources`): requests out of reach are
//! refused naming the key that drives them, the shipped problems and scenarios pass the
//! default limits, and the estimates scale as the counts they come from.

use saddle_core::learner::{footprint, Sizes};
use saddle_lab::problem::Problem;
use saddle_lab::resources::{
    self, parse_bytes, parse_duration, Limits, ResourceError, DEFAULT_MAX_MEMORY,
};
use saddle_lab::scenario;
use saddle_lab::sim::{Log, LogRow};
use saddle_lab::solve::{learner_config, Method};
use saddle_lab::suite::builtin_problems;

/// A stable `n`-state linear problem with two inputs, as problem-file text.
fn linear_problem(n: usize, extra: &str) -> Problem {
    let row = |i: usize, f: &dyn Fn(usize, usize) -> f64, cols: usize| {
        let v: Vec<String> = (0..cols).map(|j| format!("{:?}", f(i, j))).collect();
        format!("[{}]", v.join(","))
    };
    let mat = |f: &dyn Fn(usize, usize) -> f64, cols: usize| {
        let rows: Vec<String> = (0..n).map(|i| row(i, f, cols)).collect();
        format!("[{}]", rows.join(","))
    };
    let eye = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    let a = |i: usize, j: usize| if i == j { -2.0 } else { 0.0 };
    let text = format!(
        "[problem]\nkind = \"linear\"\nR = [[1.0, 0.0], [0.0, 1.0]]\nA = {}\nB = {}\nQ = {}\n{extra}",
        mat(&a, n),
        mat(&|i, j| eye(i % 2, j), 2),
        mat(&eye, n),
    );
    Problem::from_toml(&text, "big.toml").expect("valid problem")
}

#[test]
fn a_200_state_problem_is_refused_for_the_online_learner_naming_its_states() {
    let p = linear_problem(200, "");
    let est = resources::solve(&p, Method::Online).unwrap();
    // L = 20100 weights and a stack of 3L points: the stack's regressors alone are
    // 60300 * 20100 * 8 B = 9.7 GB, several of them more.
    assert!(est.memory.amount > 40 << 30, "{}", est.memory.amount);
    let err = est.check(&Limits::default()).unwrap_err();
    let ResourceError::Memory { field, .. } = &err else {
        panic!("{err}")
    };
    assert_eq!(field, "problem.A");
    let msg = err.to_string();
    assert!(
        msg.contains("--max-memory") && msg.contains("60300"),
        "{msg}"
    );
    // The Riccati solution of the same problem is small: 48 dense 400 x 400 matrices.
    let ric = resources::solve(&p, Method::Riccati).unwrap();
    assert!(ric.memory.amount < 100 << 20, "{}", ric.memory.amount);
    ric.check(&Limits::default()).unwrap();
}

#[test]
fn the_online_estimate_is_the_core_footprint_and_names_a_capacity_it_comes_from() {
    let p = linear_problem(10, "[online.stack]\ncapacity = 5000\n");
    let est = resources::solve(&p, Method::Online).unwrap();
    let cfg = learner_config(&p, Method::Online, 0).unwrap();
    let l = 55;
    let print = footprint(
        Sizes {
            n: 10,
            m: 2,
            p: 0,
            l,
            basis_scratch: 0,
            basis_keeps_pass: false,
            autonomous: true,
            quadratic_cost: true,
            quadratic_basis: true,
        },
        &cfg,
    );
    // The estimate adds the dense workspaces (48 matrices of 20 x 20) to the footprint.
    assert_eq!(est.memory.amount, print.total() as u64 + 48 * 400 * 8);
    assert_eq!(est.memory.field, "online.stack.capacity");
    let tight = Limits {
        memory: est.memory.amount - 1,
        ..Limits::default()
    };
    assert!(matches!(
        est.check(&tight),
        Err(ResourceError::Memory { .. })
    ));
}

#[test]
fn time_scales_with_the_horizon_and_an_endless_one_is_refused() {
    let short = linear_problem(4, "[online.run]\nduration = 10.0\nstep = 0.01\n");
    let long = linear_problem(4, "[online.run]\nduration = 20.0\nstep = 0.01\n");
    let (a, b) = (
        resources::solve(&short, Method::Online).unwrap(),
        resources::solve(&long, Method::Online).unwrap(),
    );
    // Twice the horizon at the same step: twice the evaluations and targets (to rounding).
    assert!((b.time.amount / a.time.amount - 2.0).abs() < 1e-12);
    let endless = linear_problem(4, "[online.run]\nduration = 1e308\n");
    let err = resources::solve(&endless, Method::Online)
        .unwrap()
        .check(&Limits::default())
        .unwrap_err();
    assert!(
        matches!(&err, ResourceError::Time { field, .. } if field == "online.run.duration"),
        "{err}"
    );
}

#[test]
fn every_shipped_problem_and_method_is_within_the_default_limits() {
    for p in builtin_problems() {
        for method in [
            Method::Riccati,
            Method::Pi,
            Method::Online,
            Method::OnlinePaper,
            Method::OnlineSync,
        ] {
            if method.not_applicable(&p).is_some() {
                continue;
            }
            let est = resources::solve(&p, method).unwrap();
            assert!(
                est.check(&Limits::default()).is_ok(),
                "{} / {method}: {est:?}",
                p.name
            );
            // Each solves in under a second here; the estimates are far below the limits.
            // online-sync's is its integrator's worst case (every check at Dopri5's step cap),
            // about a minute on these problems.
            let time_cap = if method == Method::OnlineSync {
                600.0
            } else {
                60.0
            };
            assert!(
                est.memory.amount < 64 << 20 && est.time.amount < time_cap,
                "{} / {method}: {est:?}",
                p.name
            );
        }
    }
}

#[test]
fn a_flight_needs_its_log_and_its_learner() {
    let main = scenario::load(scenario::shipped_dir().join("paper/main.toml")).unwrap();
    let lqr = scenario::load(scenario::shipped_dir().join("paper/cmp_lqr.toml")).unwrap();
    let (m, q) = (resources::flight(&main), resources::flight(&lqr));
    // The same mission and log: the LQR flight needs the log alone, 6000 samples at 100 Hz
    // over 60 s plus the first and the last.
    let rows = (lqr.sim.duration * lqr.sim.log.rate_hz).round() as u64 + 2;
    assert_eq!(q.memory.amount, rows * std::mem::size_of::<LogRow>() as u64);
    assert_eq!(q.memory.amount, Log::peak_bytes(rows as usize));
    assert!(m.memory.amount > q.memory.amount);
    // The learned flight costs more time (its targets), both well under a minute.
    assert!(
        m.time.amount > q.time.amount && m.time.amount < 60.0,
        "{m:?}"
    );
    m.check(&Limits::default()).unwrap();
}

#[test]
fn a_day_long_run_logged_at_its_control_rate_is_refused_for_its_log() {
    let text = "schema_version = 1\n[controller]\nkind = \"lqr\"\n[sim]\nduration = 90000.0\n\
                [output]\nrate_hz = 500.0\n";
    let s = scenario::parse(text, "long.toml").unwrap();
    let est = resources::flight(&s);
    // 4.5e7 samples grow the log's vector from 65 536 rows to 2^26, the last doubling
    // copying 2^25 of them: 1.5 * 2^26 rows.
    let row = std::mem::size_of::<LogRow>() as u64;
    assert_eq!(est.memory.amount, 3 * (1 << 25) * row);
    assert!(est.memory.amount > DEFAULT_MAX_MEMORY, "{est:?}");
    let err = est.check(&Limits::default()).unwrap_err();
    assert!(
        matches!(&err, ResourceError::Memory { field, .. } if field == "sim.duration"),
        "{err}"
    );
}

#[test]
fn a_sweep_shares_time_across_threads_and_holds_one_run_per_thread_in_memory() {
    let text = "schema_version = 1\n[controller]\nkind = \"lqr\"\n[sim]\nduration = 5.0\nmetrics_window = 2.0\n\
                [sweep]\nseeds = 8\n";
    let s = scenario::parse(text, "sweep.toml").unwrap();
    let runs = saddle_lab::sweep::expand(&s).unwrap();
    let planned: Vec<&scenario::Scenario> = runs.iter().map(|r| &r.scenario).collect();
    let one = resources::flight(planned[0]);
    let (t1, t4) = (
        resources::flights(&planned, 1, "sweep"),
        resources::flights(&planned, 4, "sweep"),
    );
    assert_eq!(t1.memory.amount, one.memory.amount);
    assert_eq!(t4.memory.amount, 4 * one.memory.amount);
    assert!((t1.time.amount - 8.0 * one.time.amount).abs() < 1e-9 * t1.time.amount);
    assert!((t4.time.amount - 2.0 * one.time.amount).abs() < 1e-9 * t1.time.amount);
    assert_eq!(t4.time.field, "sweep");
    // More threads than runs hold only the runs there are.
    assert_eq!(
        resources::flights(&planned, 64, "sweep").memory.amount,
        8 * one.memory.amount
    );
    let err = t1
        .check(&Limits {
            time: t1.time.amount / 2.0,
            ..Limits::default()
        })
        .unwrap_err();
    assert!(err.to_string().contains("--shard"), "{err}");
}

#[test]
fn limits_read_from_the_command_line() {
    assert_eq!(parse_bytes("16GiB").unwrap(), 16 << 30);
    assert_eq!(parse_bytes("500MB").unwrap(), 500_000_000);
    assert_eq!(parse_bytes("1e9").unwrap(), 1_000_000_000);
    assert_eq!(parse_bytes(" 2 KiB ").unwrap(), 2048);
    for bad in ["", "0", "-1GB", "12x", "nan", "inf", "1e30GiB", "0.5"] {
        assert!(parse_bytes(bad).is_err(), "{bad}");
    }
    assert_eq!(parse_duration("90s").unwrap(), 90.0);
    assert_eq!(parse_duration("30min").unwrap(), 1800.0);
    assert_eq!(parse_duration("48h").unwrap(), 172_800.0);
    assert_eq!(parse_duration("7d").unwrap(), 604_800.0);
    assert_eq!(parse_duration("inf").unwrap(), f64::INFINITY);
    for bad in ["", "0s", "-3h", "3 weeks", "nan"] {
        assert!(parse_duration(bad).is_err(), "{bad}");
    }
}

/// A value check's estimate: the study's check (100 points, the flown file's critic) is well
/// within the defaults, its time is shared by the threads, and an absurd point count is
/// refused for its memory without overflowing.
#[test]
fn a_value_check_needs_its_rollouts_and_its_points() {
    let defaults = Limits::default();
    let study = resources::value_check(100, 1, 2, "--points");
    study.check(&defaults).unwrap();
    // The 8000-point check of one critic measured 413 s on 2 threads: the estimate is of
    // that order.
    let big = resources::value_check(8000, 1, 2, "--points");
    assert!((200.0..2000.0).contains(&big.time.amount), "{:?}", big.time);
    let one = resources::value_check(8000, 1, 1, "--points");
    assert!((one.time.amount - 2.0 * big.time.amount).abs() < 1e-9);
    let huge = resources::value_check(usize::MAX, 3, 2, "--points");
    assert_eq!(huge.memory.amount, u64::MAX);
    match huge.check(&defaults) {
        Err(ResourceError::Memory { field, .. }) => assert_eq!(field, "--points"),
        other => panic!("{other:?}"),
    }
}
