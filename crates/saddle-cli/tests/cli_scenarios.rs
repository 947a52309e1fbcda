//! The `run`, `sweep`, `merge` and `scenarios` commands end to end: exit codes (2 for input,
//! 0 for results including divergence), outputs, and sharded CLI sweeps merging to the whole.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn saddle(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_saddle"))
        .args(args)
        .current_dir(cwd)
        .env("SADDLE_SCENARIOS", repo().join("scenarios"))
        .output()
        .unwrap()
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn input_errors_exit_2_naming_file_and_field() {
    let d = tmp("bad");
    let f = d.join("bad.toml");
    std::fs::write(&f, "schema_version = 1\n[controller]\ngamma = -4.0\n").unwrap();
    let o = saddle(&["run", f.to_str().unwrap()], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("bad.toml: field `controller.gamma`"),
        "{}",
        stderr(&o)
    );
    for args in [
        vec!["run", "/nonexistent/x.toml"],
        vec!["sweep", "sweep-noise", "--shard", "4/4"],
        vec!["merge", "/nonexistent"],
        vec!["frobnicate"],
    ] {
        let o = saddle(&args, &d);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
}

#[test]
fn run_writes_log_and_result_and_scenarios_lists_the_shipped_files() {
    let d = tmp("run");
    // A folder named like a shipped scenario does not hide it.
    std::fs::create_dir_all(d.join("hover-hinf")).unwrap();
    let o = saddle(&["run", "hover-hinf", "--out", "o"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(d.join("o/logs/hover-hinf.csv").is_file());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o/result.json")).unwrap()).unwrap();
    assert_eq!(r["status"], "completed");
    assert_eq!(r["controller"], "hinf");
    let o = saddle(&["scenarios"], &d);
    let out = String::from_utf8_lossy(&o.stdout);
    for name in ["defaults", "hover-hinf", "faults", "sweep-noise"] {
        assert!(out.contains(name), "{out}");
    }
    assert!(!out.contains("INVALID"), "{out}");
    let o = saddle(&["scenarios", "--defaults"], &d);
    let text = String::from_utf8_lossy(&o.stdout);
    saddle_lab::scenario::parse(&text, "printed").unwrap();
}

/// A learned flight that completes without learning says so: one second at hover with a
/// 10-slot stack, which never identifies the 78-weight critic, so every target is held.
#[test]
fn a_completed_flight_that_did_not_learn_says_not_learned() {
    let d = tmp("not-learned");
    let f = d.join("held.toml");
    let text = "schema_version = 1\n[reference]\nkind = \"hover\"\nposition = [0.0, 0.0, -1.0]\n\
                [adversary]\nkind = \"none\"\n[sim]\nduration = 1.0\nmetrics_window = 0.5\n\
                [controller.learner.stack]\ncapacity = 10\n";
    std::fs::write(&f, text).unwrap();
    let o = saddle(&["run", f.to_str().unwrap(), "--out", "o"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("held: completed, not learned (11 held and 0 rejected of 11 targets; critic held at the end)"),
        "{out}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o/result.json")).unwrap()).unwrap();
    assert_eq!(r["status"], "completed");
    assert_eq!(r["learner"]["learning"], "not_learned");
    // The default stack identifies the critic from the start: learned.
    std::fs::write(&f, text.replace("capacity = 10", "capacity = 234")).unwrap();
    let o = saddle(&["run", f.to_str().unwrap(), "--out", "o2"], &d);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("held: completed ("), "{out}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o2/result.json")).unwrap()).unwrap();
    assert_eq!(r["learner"]["learning"], "learned");
}

#[test]
fn cli_shards_merge_to_the_unsharded_sweep() {
    let d = tmp("shards");
    let o = saddle(&["sweep", "faults", "--out", "all", "--threads", "2"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = format!("s{i}");
        let o = saddle(
            &[
                "sweep",
                "faults",
                "--shard",
                &shard,
                "--out",
                &out,
                "--threads",
                "1",
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let o = saddle(&["merge", "s1", "s0", "--out", "merged"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let read = |p: &str| std::fs::read(d.join(p)).unwrap();
    assert_eq!(read("all/results.csv"), read("merged/results.csv"));
    assert_eq!(
        read("all/logs/faults-1.csv"),
        read("merged/logs/faults-1.csv")
    );
    // An incomplete merge writes what it has and exits 2 naming the missing runs.
    let o = saddle(&["merge", "s0", "--out", "part"], &d);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("1 of 3 runs missing: 1 (faults-1)"), "{e}");
    assert!(
        e.contains("no folder given holds 1 of them (shard 1/2)"),
        "{e}"
    );
}

#[cfg(not(feature = "parquet"))]
#[test]
fn sweep_format_parquet_without_the_feature_is_a_usage_error() {
    let d = tmp("noparquet");
    for format in ["parquet", "both"] {
        let o = saddle(&["sweep", "faults", "--format", format, "--out", "pq"], &d);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("built without the `parquet` feature"), "{e}");
        assert!(e.contains("--features parquet"), "{e}");
        assert!(!d.join("pq").exists(), "refused before any run flies");
    }
}

#[cfg(feature = "parquet")]
#[test]
fn cli_parquet_shards_merge_to_the_unsharded_table() {
    let d = tmp("parquet");
    let o = saddle(&["sweep", "faults", "--out", "all", "--format", "both"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(d.join("all/results.csv").is_file());
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = format!("s{i}");
        let args = ["sweep", "faults", "--shard", &shard, "--out", &out];
        let o = saddle(&[&args[..], &["--format", "parquet"]].concat(), &d);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(!d.join(&out).join("results.csv").exists());
    }
    let o = saddle(&["merge", "s1", "s0", "--out", "merged"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(results.parquet)"));
    let read = |p: &str| std::fs::read(d.join(p)).unwrap();
    assert_eq!(read("all/results.parquet"), read("merged/results.parquet"));
}

#[test]
fn a_megabyte_input_is_not_echoed_whole() {
    // A 1 MB unknown controller kind: the message names the file and the field and says
    // how much of the echoed value it cut, in well under a kilobyte.
    let d = tmp("huge");
    let f = d.join("huge.toml");
    let kind = "k".repeat(1 << 20);
    std::fs::write(
        &f,
        format!("schema_version = 1\n[controller]\nkind = \"{kind}\"\n"),
    )
    .unwrap();
    let o = saddle(&["run", f.to_str().unwrap()], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.len() < 2048, "{} bytes of message", e.len());
    assert!(
        e.contains("huge.toml") && e.contains("controller.kind"),
        "{e}"
    );
    assert!(e.contains("more characters)"), "{e}");
}

/// All four rotors off at 1 s in a hover 2 m up: the vehicle falls 2 m from rest and meets
/// the ground at sqrt(2 g h) = 6.26 m/s (less the little the H-inf loop slowed it in the
/// first instant of the fault). `run` and `sweep` report it as `crashed`, exit 0 (a result),
/// and a mission into the ground is refused at load time (exit 2).
#[test]
fn a_flight_into_the_ground_is_crashed_and_a_reference_below_it_is_refused() {
    let d = tmp("ground");
    let f = d.join("off.toml");
    let mut text = String::from(
        "schema_version = 1\n[reference]\nkind = \"hover\"\nposition = [0.0, 0.0, -2.0]\n\
         [controller]\nkind = \"hinf\"\n[adversary]\nkind = \"none\"\n\
         [sim]\nduration = 5.0\nmetrics_window = 4.0\ninitial = { on_reference = true }\n",
    );
    for rotor in 1..=4 {
        text += &format!(
            "[[perturbations.faults]]\nkind = \"rotor_loss\"\nrotor = {rotor}\nfraction = 1.0\ntime = 1.0\n"
        );
    }
    text += "[sweep]\nlist = [{ \"sim.ground\" = 0.0 }, { \"sim.ground\" = \"none\" }]\n";
    std::fs::write(&f, &text).unwrap();
    let o = saddle(&["run", f.to_str().unwrap(), "--out", "o"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("off: crashed ("), "{out}");
    assert!(out.contains("hit the ground at t = "), "{out}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("o/result.json")).unwrap()).unwrap();
    assert_eq!(r["status"], "crashed");
    // Free fall from 2 m takes 0.64 s after the fault at 1 s.
    let t = r["metrics"]["sim_time_s"].as_f64().unwrap();
    assert!((1.6..1.7).contains(&t), "crashed at {t} s");

    let o = saddle(&["sweep", f.to_str().unwrap(), "--out", "s"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("s/results.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    assert!(rows[0].contains(",crashed,"), "{csv}");
    // Free flight: the same fall is no crash (it falls 78 m in the 4 s left).
    assert!(!rows[1].contains(",crashed,"), "{csv}");

    let bad = d.join("under.toml");
    std::fs::write(
        &bad,
        "schema_version = 1\n[reference]\ncenter = [0.0, 0.0, 24.0]\n",
    )
    .unwrap();
    let o = saddle(&["run", bad.to_str().unwrap()], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("under.toml: field `reference.center[2]`"),
        "{}",
        stderr(&o)
    );
}

/// `saddle` with extra environment variables (the scheduler's), none inherited of theirs.
fn saddle_env(args: &[&str], cwd: &Path, vars: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_saddle"));
    c.args(args)
        .current_dir(cwd)
        .env("SADDLE_SCENARIOS", repo().join("scenarios"));
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(v);
    }
    c.envs(vars.iter().copied()).output().unwrap()
}

/// A SLURM array `--array=3-5` (three tasks) and a Kubernetes indexed Job of three completions
/// shard the sweep from their environment alone, say which variables they used, and merge to
/// the unsharded sweep; a missing or inconsistent environment is a usage error (exit 2).
#[test]
fn shards_come_from_the_scheduler_environment() {
    let d = tmp("sched");
    let o = saddle(&["sweep", "faults", "--out", "all", "--threads", "1"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for (task, shard) in [("3", "0"), ("4", "1"), ("5", "2")] {
        let out = format!("slurm{task}");
        let o = saddle_env(
            &[
                "sweep",
                "faults",
                "--shard",
                "auto",
                "--out",
                &out,
                "--threads",
                "1",
            ],
            &d,
            &[
                ("SLURM_ARRAY_TASK_ID", task),
                ("SLURM_ARRAY_TASK_MIN", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!(
                "note: shard {shard}/3 from SLURM_ARRAY_TASK_ID={task} - SLURM_ARRAY_TASK_MIN=3, SLURM_ARRAY_TASK_COUNT=3"
            )),
            "{}",
            stderr(&o)
        );
        let out = format!("k8s{shard}");
        let o = saddle_env(
            &[
                "sweep",
                "faults",
                "--shard",
                "3",
                "--out",
                &out,
                "--threads",
                "1",
            ],
            &d,
            &[("JOB_COMPLETION_INDEX", shard)],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!(
                "note: shard {shard}/3 from JOB_COMPLETION_INDEX={shard}"
            )),
            "{}",
            stderr(&o)
        );
    }
    let read = |p: &str| std::fs::read(d.join(p)).unwrap();
    for parts in [["slurm3", "slurm4", "slurm5"], ["k8s0", "k8s1", "k8s2"]] {
        let merged = format!("merged-{}", parts[0]);
        let mut args = vec!["merge"];
        args.extend(parts);
        args.extend(["--out", &merged]);
        let o = saddle(&args, &d);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        assert_eq!(
            read("all/results.csv"),
            read(&format!("{merged}/results.csv"))
        );
    }
    for (args, vars, says) in [
        (vec!["--shard", "auto"], vec![], "none is set"),
        (
            vec!["--shard", "auto"],
            vec![("JOB_COMPLETION_INDEX", "1")],
            "--shard N",
        ),
        (vec!["--shard", "2"], vec![], "neither is set"),
        (
            vec!["--shard", "2"],
            vec![
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
            ],
            "SLURM_ARRAY_TASK_COUNT=3",
        ),
    ] {
        let mut a = vec!["sweep", "faults", "--out", "bad"];
        a.extend(args);
        let o = saddle_env(&a, &d, &vars);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{a:?}: {}", stderr(&o));
    }
}

#[test]
fn a_sweep_beyond_the_time_limit_exits_2_and_writes_nothing() {
    let d = tmp("over-time");
    std::fs::write(
        d.join("many.toml"),
        "schema_version = 1\n[controller]\nkind = \"lqr\"\n[sim]\nduration = 60.0\n\
         [sweep]\nseeds = 64\n",
    )
    .unwrap();
    let o = saddle(
        &[
            "sweep",
            "many.toml",
            "--out",
            "res",
            "--threads",
            "2",
            "--max-time",
            "1s",
        ],
        &d,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("many.toml: field `sweep`: needs an estimated wall time of")
            && err.contains("64 runs on 2 threads")
            && err.contains("--shard"),
        "{err}"
    );
    assert!(
        !d.join("res").exists(),
        "the refused sweep wrote its folder"
    );
    // The same request within the limit flies (one shard of 16 keeps it short).
    let o = saddle(
        &[
            "sweep",
            "many.toml",
            "--out",
            "res",
            "--shard",
            "0/16",
            "--max-time",
            "1h",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}
