//! `saddle solve` and `saddle suite` through the binary: output shape and exit codes
//! (0 success, 1 run-time failure, 2 usage/input error).

use std::path::PathBuf;
use std::process::{Command, Output};

fn saddle(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(args)
        .output()
        .expect("run saddle")
}

fn problem(file: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../problems")
        .join(file);
    p.to_string_lossy().into_owned()
}

fn temp_file(name: &str, text: &str) -> String {
    let p = std::env::temp_dir().join(format!("saddle-cli-test-{}-{name}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn solve_json_is_one_object_with_the_documented_keys() {
    let out = saddle(&[
        "solve",
        &problem("vl2012_zero_sum.toml"),
        "--method",
        "riccati",
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "method",
        "basis",
        "weights",
        "P",
        "gamma_star",
        "residual",
        "converged",
        "wall_time_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["converged"], true);
    // DESIGN.md §5 problem 2, P11 = 1.657267 (6 digits).
    assert!((v["P"][0][0].as_f64().unwrap() - 1.657267).abs() < 1e-6);
}

#[test]
fn solve_summary_is_human_readable() {
    let out = saddle(&["solve", &problem("vl2010_nonlinear.toml"), "-m", "pi"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("vl2010-nonlinear / pi: converged"), "{text}");
    assert!(text.contains("x1*x2"), "{text}");
}

#[test]
fn input_errors_exit_2() {
    // Method that does not apply.
    let out = saddle(&[
        "solve",
        &problem("vl2010_nonlinear.toml"),
        "--method",
        "riccati",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("linear problems only"));
    // Unknown method, missing file, invalid file.
    assert_eq!(
        saddle(&["solve", &problem("matlab_care.toml"), "-m", "newton"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        saddle(&["solve", "/nonexistent.toml", "-m", "pi"])
            .status
            .code(),
        Some(2)
    );
    let bad = temp_file(
        "bad.toml",
        "[problem]\nkind = \"linear\"\nA = [[1.0, 2.0]]\n",
    );
    let out = saddle(&["solve", &bad, "-m", "riccati"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("problem.A") && err.contains("bad.toml"),
        "{err}"
    );
    // Missing --method, zero seeds.
    assert_eq!(
        saddle(&["solve", &problem("matlab_care.toml")])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(saddle(&["suite", "--seeds", "0"]).status.code(), Some(2));
}

#[test]
fn solver_failure_exits_1() {
    let text = std::fs::read_to_string(problem("vl2012_zero_sum.toml"))
        .unwrap()
        .replace("gamma = 5.0", "gamma = 2.0");
    let f = temp_file("low-gamma.toml", &text);
    let out = saddle(&["solve", &f, "-m", "riccati"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A model undefined on states the method visits is the input's defect: exit 2, naming the
/// file, the entry, its expression and the state.
#[test]
fn a_model_outside_its_domain_exits_2_naming_file_entry_and_state() {
    let text = std::fs::read_to_string(problem("vl2010_nonlinear.toml"))
        .unwrap()
        .replace(r#"["cos(2*x1) + 2"]]"#, r#"["sqrt(x1 + 0.5)"]]"#);
    let f = temp_file("undefined-g.toml", &text);
    let out = saddle(&["solve", &f, "-m", "online"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with(&format!("error: {f}: method `online`: ")),
        "{err}"
    );
    assert!(
        err.contains("the model evaluated to NaN at x = [")
            && err.contains("g[2][1] = `sqrt(x1 + 0.5)`"),
        "{err}"
    );
}

#[test]
fn suite_json_rows() {
    let out = saddle(&[
        "suite",
        "--json",
        "--seeds",
        "2",
        "--problem",
        "matlab",
        "--method",
        "riccati",
        "--method",
        "online",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        for key in [
            "problem",
            "method",
            "seeds",
            "success_rate",
            "max_rel_error",
        ] {
            assert!(r.get(key).is_some(), "missing {key}");
        }
    }
    assert_eq!(rows[1]["seeds"], 2);
}

/// A 200-state linear problem: the online learner's stack would be tens of gigabytes.
fn big_problem() -> String {
    let n = 200;
    let rows = |f: &dyn Fn(usize, usize) -> f64, cols: usize| {
        let r: Vec<String> = (0..n)
            .map(|i| {
                let v: Vec<String> = (0..cols).map(|j| format!("{:?}", f(i, j))).collect();
                format!("[{}]", v.join(","))
            })
            .collect();
        format!("[{}]", r.join(","))
    };
    let eye = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
    temp_file(
        "big200.toml",
        &format!(
            "[problem]\nkind = \"linear\"\nR = [[1.0]]\nA = {}\nB = {}\nQ = {}\n",
            rows(&|i, j| -2.0 * eye(i, j), n),
            rows(&|i, _| eye(i, 0), 1),
            rows(&eye, n)
        ),
    )
}

#[test]
fn a_request_beyond_the_memory_or_time_limit_exits_2_before_it_starts() {
    let big = big_problem();
    let out = saddle(&["solve", &big, "--method", "online"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("big200.toml: field `problem.A`: needs an estimated memory of")
            && err.contains("--max-memory"),
        "{err}"
    );
    // The limit is the user's to raise or lower.
    let small = problem("vl2010_nonlinear.toml");
    let out = saddle(&[
        "solve",
        &small,
        "--method",
        "online",
        "--max-memory",
        "1KiB",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = saddle(&["solve", &small, "--method", "online", "--max-time", "1e-9s"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("wall time") && err.contains("--max-time"),
        "{err}"
    );
    let out = saddle(&[
        "solve",
        &small,
        "--method",
        "online",
        "--max-memory",
        "lots",
    ]);
    assert_eq!(out.status.code(), Some(2));
}
