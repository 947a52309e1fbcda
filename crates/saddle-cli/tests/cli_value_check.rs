//! `saddle value-check`: bad values exit 2 naming the flag and write nothing; a check prints
//! the library's numbers and writes every rollout the library computes.

use std::path::PathBuf;
use std::process::Command;

use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::measure::{check_file, RolloutSettings};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-value-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn saddle(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saddle"))
        .arg("value-check")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn bad_values_exit_2_naming_the_flag_and_write_nothing() {
    let d = tmp("bad");
    let csv = d.join("rollouts.csv");
    let csv = csv.to_str().unwrap();
    let missing = d.join("no-such-folder").join("r.csv");
    let missing = missing.to_str().unwrap();
    for (args, want) in [
        (vec!["shipped", "--points", "0"], "--points"),
        (vec!["shipped", "--fraction", "0"], "--fraction"),
        (vec!["shipped", "--fraction", "1.5"], "--fraction"),
        (vec!["shipped", "--level", "1"], "--level"),
        (vec!["shipped", "--level", "nan"], "--level"),
        (vec!["shipped", "--tail-tolerance", "0"], "--tail-tolerance"),
        // The default file has the kinematic term but not the unactuated one.
        (vec!["shipped", "--critic", "unactuated"], "--critic"),
        (vec!["shipped", "--csv", missing], "--csv"),
        (vec!["shipped", "--csv", d.to_str().unwrap()], "is a folder"),
        (vec!["no-such-critic.json"], "no-such-critic.json"),
        // Refused before the points are drawn: a terabyte of them, then a year of rollouts.
        (
            vec!["shipped", "--points", "1000000000"],
            "field `--points`: needs an estimated memory",
        ),
        (
            vec!["shipped", "--points", "1000000"],
            "field `--points`: needs an estimated wall time",
        ),
    ] {
        let mut args = args;
        if !args.contains(&"--csv") {
            args.extend(["--csv", csv]);
        }
        let o = saddle(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!std::path::Path::new(csv).exists(), "{args:?} wrote a file");
    }
}

/// The CSV holds, for each point, the critic's and the GARE quadratic's `V̂(e₀)` and return
/// exactly as the library's check computes them (Rust's `{:e}` prints the shortest text that
/// reads back to the same `f64`), and the printed median is the library's.
#[test]
fn the_check_writes_the_librarys_rollouts() {
    let d = tmp("csv");
    let csv = d.join("rollouts.csv");
    let o = saddle(&[
        "shipped",
        "--points",
        "8",
        "--fraction",
        "0.1",
        "--critic",
        "plain,plain",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let file = CriticFile::shipped().unwrap();
    let want = check_file(&file, 0.1, 8, &RolloutSettings::default()).unwrap();
    assert!(
        out.contains(&format!("median {:.4}", want.critic.median)),
        "{out}"
    );
    // Eight points are enough for a 95 % interval (ranks 1 and 8).
    let [lo, hi] = want.critic.median_interval(0.95).unwrap();
    assert!(out.contains(&format!("[{lo:.4}, {hi:.4}]")), "{out}");

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 3 + 12 + 2);
    assert_eq!(header[..3], ["critic", "value", "point"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * 8);
    for (value, errors) in [("file", &want.critic), ("gare", &want.gare)] {
        let of: Vec<&Vec<&str>> = rows.iter().filter(|r| r[1] == value).collect();
        assert_eq!(of.len(), 8);
        for (i, r) in of.iter().enumerate() {
            assert_eq!(r[0], "plain");
            assert_eq!(r[2], i.to_string());
            let num = |k: usize| r[k].parse::<f64>().unwrap();
            for (k, e) in want.points[i].iter().enumerate() {
                assert_eq!(num(3 + k), *e, "point {i} e{k}");
            }
            assert_eq!(num(15), errors.rollouts[i].predicted);
            assert_eq!(num(16), errors.rollouts[i].actual);
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}
