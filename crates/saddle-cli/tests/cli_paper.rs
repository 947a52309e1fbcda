//! `saddle paper` argument and output errors exit with code 2 and say why.

use std::process::Command;

fn saddle(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(args)
        .output()
        .expect("run saddle")
}

/// An empty folder of this process under the temporary directory.
fn fresh_dir(stem: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("{stem}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `saddle args` run in `dir`, with the repository's shipped scenarios.
fn saddle_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(args)
        .current_dir(dir)
        .env("SADDLE_SCENARIOS", repo.join("scenarios"))
        .output()
        .expect("run saddle")
}

#[test]
fn unwritable_out_is_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("saddle_cli_paper_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("plain_file");
    std::fs::write(&file, b"x").unwrap();
    let out = file.join("out");
    let o = saddle(&["paper", "--out", out.to_str().unwrap(), "--duration", "1"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not writable") && err.contains("plain_file"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_duration_is_exit_code_2() {
    let o = saddle(&["paper", "--duration=-3"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--duration"));
}

/// `saddle run` on the shipped main file (by name, short) writes the bytes of the paper's main
/// run log: they are one code path. `saddle scenarios` lists every paper file.
#[test]
fn run_of_the_shipped_main_file_equals_the_paper_main_log() {
    let dir = fresh_dir("saddle_cli_paper_main");
    let run = |args: &[&str]| saddle_in(&dir, args);
    let o = run(&["paper", "--out", "p", "--duration", "1"]);
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let o = run(&["run", "paper/main", "--out", "r", "--duration", "1"]);
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let paper = std::fs::read(dir.join("p/logs/main.csv")).unwrap();
    assert!(!paper.is_empty());
    assert_eq!(paper, std::fs::read(dir.join("r/logs/main.csv")).unwrap());
    let o = run(&["scenarios"]);
    let listing = String::from_utf8_lossy(&o.stdout);
    for r in saddle_lab::paper::RUNS {
        let name = format!("paper/{}", r.file.trim_end_matches(".toml"));
        assert!(listing.contains(&name), "{name} not listed:\n{listing}");
    }
    assert!(listing.contains("learned after main"), "{listing}");
    assert!(!listing.contains("INVALID"), "{listing}");
    let o = run(&["run", "paper/main", "--duration", "0"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `saddle run --timing` flies the baseline too, with the same logs as plain runs, and its
/// budget adds up: every budget line's share is printed, and the learned run's calls are
/// split into policy periods and least-squares target periods (one every 0.1 s).
#[test]
fn run_timing_flies_both_and_prints_the_budget() {
    let dir = fresh_dir("saddle_cli_timing");
    let run = |args: &[&str]| saddle_in(&dir, args);
    let o = run(&[
        "run",
        "paper/main",
        "--out",
        "t",
        "--duration",
        "1",
        "--timing",
    ]);
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let text = String::from_utf8_lossy(&o.stdout);
    for line in [
        "plant (RK4 steps)",
        "controller: least-squares targets",
        "logging",
        "loop total",
        "main / cmp_lqr wall time:",
    ] {
        assert!(text.contains(line), "{line} missing:\n{text}");
    }
    // 1 s at 500 Hz: 500 calls, a target update at t = 0, 0.1, ..., 0.9.
    assert!(text.contains("490 / 0 / 10"), "{text}");
    assert!(text.contains("500 / 0 / 0"), "{text}");
    let o = run(&["run", "paper/cmp_lqr", "--out", "plain", "--duration", "1"]);
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    assert_eq!(
        std::fs::read(dir.join("t/logs/cmp_lqr.csv")).unwrap(),
        std::fs::read(dir.join("plain/logs/cmp_lqr.csv")).unwrap()
    );
    // --baseline without --timing is a usage error.
    let o = run(&["run", "paper/main", "--baseline", "paper/cmp_hinf"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--repeat N` flies N alternating pairs and summarises them in one line; the logs are the
/// single pair's bits. Out of range, or without `--timing`, it exits 2 naming the flag.
#[test]
fn run_timing_repeats_alternating_pairs() {
    let dir = fresh_dir("saddle_cli_timing_repeat");
    let run = |args: &[&str]| saddle_in(&dir, args);
    let timed = |out: &str, repeat: &str| {
        run(&[
            "run",
            "paper/main",
            "--out",
            out,
            "--duration",
            "0.5",
            "--timing",
            "--repeat",
            repeat,
        ])
    };
    let o = timed("three", "3");
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("over 3 alternating pairs: main "))
        .unwrap_or_else(|| panic!("no summary line:\n{text}"));
    assert!(
        line.contains("x real time (median; best ") && line.contains("main / cmp_lqr wall time"),
        "{line}"
    );
    let o = timed("one", "1");
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    assert!(!String::from_utf8_lossy(&o.stdout).contains("alternating pairs"));
    for log in ["main.csv", "cmp_lqr.csv"] {
        assert_eq!(
            std::fs::read(dir.join("three/logs").join(log)).unwrap(),
            std::fs::read(dir.join("one/logs").join(log)).unwrap(),
            "{log}"
        );
    }
    for bad in ["0", "1001"] {
        let o = timed("bad", bad);
        assert_eq!(o.status.code(), Some(2), "{o:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--repeat"),
            "{o:?}"
        );
    }
    let o = run(&["run", "paper/main", "--repeat", "2"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    // The repeats count against --max-time: one timed pair of the 60 s mission fits in
    // 60 s, a thousand do not (the estimate is refused before anything flies).
    let limited = |repeat: &str| {
        run(&[
            "run",
            "paper/main",
            "--out",
            "limited",
            "--timing",
            "--repeat",
            repeat,
            "--max-time",
            "60s",
        ])
    };
    let o = limited("1000");
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("sim.duration")
            && err.contains("1000 timed pairs")
            && !err.contains("--shard"),
        "{err}"
    );
    assert!(!dir.join("limited").exists(), "wrote before refusing");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A reader that goes away (`saddle suite | head -1`) is not a failure: no panic, exit 0.
#[test]
fn closed_standard_output_is_not_a_panic() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(["suite", "--seeds", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run saddle");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(0), "{err}");
}

/// `run` and `sweep` refuse an unwritable `--out` before anything flies: exit 2, naming it.
#[test]
fn run_and_sweep_check_out_before_flying() {
    let dir = fresh_dir("saddle_cli_out_check");
    std::fs::write(dir.join("plain_file"), b"x").unwrap();
    for args in [
        ["run", "hover-hinf", "--out", "plain_file/o"],
        ["sweep", "faults", "--out", "plain_file/o"],
    ] {
        let o = saddle_in(&dir, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--out plain_file/o") && err.contains("nothing was flown"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
