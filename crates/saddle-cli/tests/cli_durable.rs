//! Sweeps survive interruption: a sweep killed (SIGKILL) or stopped (SIGINT, SIGTERM) at any
//! point resumes to exactly the tables and logs of an uninterrupted sweep; a folder of
//! another sweep is refused unless `--force`, and a folder another process is writing into
//! is refused outright; a merge of unfinished shards names the missing runs. Kill points are chosen by watching the journal fill, never by sleeping.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// 12 LQR hover runs of 10 s with logs (about 0.1 s each in a test build), two noise levels
/// so that seeds matter.
const SWEEP: &str = r#"
schema_version = 1
name = "dur"
[reference]
kind = "hover"
position = [0.0, 0.0, -1.0]
[controller]
kind = "lqr"
[sim]
duration = 10.0
metrics_window = 5.0
[sweep]
seeds = 6
grid = { "perturbations.measurement.noise.position" = [0.0, 0.02] }
"#;

const RUNS: usize = 12;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_saddle"));
    c.env_remove("SADDLE_SCENARIOS");
    c
}

fn saddle(args: &[&str], cwd: &Path) -> Output {
    bin().args(args).current_dir(cwd).output().unwrap()
}

fn spawn(args: &[&str], cwd: &Path) -> Child {
    bin()
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// A fresh folder holding the sweep file `dur.toml`.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-durable-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("dur.toml"), SWEEP).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert_eq!(o.status.code(), Some(0), "{}", stderr(o));
}

/// Whole lines in the journal of `out`.
fn journal_rows(out: &Path) -> usize {
    std::fs::read(out.join("runs.jsonl"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

/// Waits until the sweep writing `out` has its manifest and at least `k` finished runs in its
/// journal. Panics if the process ends first or a minute passes.
fn wait_for(child: &mut Child, out: &Path, k: usize) {
    let start = Instant::now();
    loop {
        if out.join("sweep.json").is_file()
            && out.join("runs.jsonl").is_file()
            && journal_rows(out) >= k
        {
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the sweep ended ({status}) before {k} runs were in its journal");
        }
        assert!(start.elapsed() < Duration::from_secs(60), "timed out");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Sends `signal` (`INT`, `TERM`, `STOP`, ...) to the child.
fn signal(child: &Child, signal: &str) {
    let s = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(s.success());
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every file of `dir/logs`, sorted by name.
fn logs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir.join("logs"))
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                read(&e.path()),
            )
        })
        .collect();
    v.sort();
    v
}

/// The folders hold the same tables, manifest and logs, byte for byte, and `b` no temporary
/// file.
fn assert_same_sweep(a: &Path, b: &Path) {
    for f in ["results.csv", "sweep.json"] {
        assert!(read(&a.join(f)) == read(&b.join(f)), "{f} differs");
    }
    assert_eq!(logs(a), logs(b));
    let timings = String::from_utf8(read(&b.join("timings.csv"))).unwrap();
    assert_eq!(timings.lines().count(), 1 + RUNS);
    for e in std::fs::read_dir(b).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(".saddle-tmp-"),
            "temporary file left: {name}"
        );
    }
}

/// The uninterrupted sweep, into `dir/ref`.
fn reference(dir: &Path) -> PathBuf {
    ok(&saddle(
        &["sweep", "dur.toml", "--out", "ref", "--threads", "2"],
        dir,
    ));
    dir.join("ref")
}

#[test]
fn a_sweep_killed_at_any_point_resumes_to_the_uninterrupted_tables() {
    let d = tmp("kill");
    let reference = reference(&d);
    // After 0, some and most runs finished; the middle one is killed a second time while
    // resuming.
    for k in [0, 4, 9] {
        let name = format!("k{k}");
        let out = d.join(&name);
        let args = ["sweep", "dur.toml", "--out", &name, "--threads", "2"];
        let mut child = spawn(&args, &d);
        wait_for(&mut child, &out, k);
        child.kill().unwrap();
        child.wait().unwrap();
        let held = journal_rows(&out);
        assert!(held >= k);
        if held < RUNS {
            // Without --resume an unfinished folder is refused, naming both ways on.
            let o = saddle(&args, &d);
            assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
            let e = stderr(&o);
            assert!(
                e.contains(&name) && e.contains("--resume") && e.contains("--force"),
                "{e}"
            );
        }
        let resume = [&args[..], &["--resume"]].concat();
        if k == 4 {
            let mut child = spawn(&resume, &d);
            wait_for(&mut child, &out, (held + 3).min(RUNS));
            child.kill().unwrap();
            child.wait().unwrap();
        }
        let o = saddle(&resume, &d);
        ok(&o);
        assert_same_sweep(&reference, &out);
    }
}

/// Stops a sweep with `sig` once two runs are in its journal and checks the clean stop: exit
/// code `code`, a message naming the signal and `--resume`, tables holding exactly the
/// finished runs as the whole sweep has them; then `--resume` ends in the uninterrupted
/// sweep's bytes.
fn stopped_by_signal_resumes(sig: &str, code: i32, named: &str) {
    let d = tmp(&format!("sig{sig}"));
    let reference = reference(&d);
    let out = d.join("int");
    let args = ["sweep", "dur.toml", "--out", "int", "--threads", "2"];
    let mut child = spawn(&args, &d);
    wait_for(&mut child, &out, 2);
    signal(&child, sig);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(named) && e.contains("interrupted") && e.contains("--resume"),
        "{e}"
    );
    // The tables hold exactly the finished runs, in index order, each as the whole sweep has
    // it; every one has its whole log.
    let held = journal_rows(&out);
    assert!((2..RUNS).contains(&held), "{held} runs");
    let table = String::from_utf8(read(&out.join("results.csv"))).unwrap();
    let whole = String::from_utf8(read(&reference.join("results.csv"))).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    let all: Vec<&str> = whole.lines().collect();
    assert_eq!(rows.len(), 1 + held);
    assert_eq!(rows[0], all[0]);
    let mut last = None;
    for row in &rows[1..] {
        let i: usize = row.split(',').next().unwrap().parse().unwrap();
        assert!(last < Some(i), "index order");
        last = Some(i);
        assert_eq!(*row, all[1 + i]);
        let log = format!("logs/dur-{i:02}.csv");
        assert_eq!(read(&out.join(&log)), read(&reference.join(&log)));
    }
    let m: serde_json::Value = serde_json::from_slice(&read(&out.join("sweep.json"))).unwrap();
    assert_eq!(m["indices"].as_array().unwrap().len(), held);
    let o = saddle(&[&args[..], &["--resume"]].concat(), &d);
    ok(&o);
    assert_same_sweep(&reference, &out);
}

#[test]
fn ctrl_c_finishes_the_runs_in_flight_writes_the_tables_and_exits_130() {
    stopped_by_signal_resumes("INT", 130, "SIGINT");
}

/// What `scancel`, a job's time limit or a Kubernetes eviction sends before SIGKILL.
#[test]
fn sigterm_finishes_the_runs_in_flight_writes_the_tables_and_exits_143() {
    stopped_by_signal_resumes("TERM", 143, "SIGTERM");
}

/// A second writer into a folder being written is refused before it changes anything, naming
/// the folder and the holder's pid; the lock dies with a SIGKILLed holder, so `--resume`
/// then finishes the sweep to the uninterrupted bytes.
#[test]
fn a_second_writer_is_refused_and_a_killed_writer_does_not_block_the_resume() {
    let d = tmp("lock");
    let reference = reference(&d);
    let out = d.join("busy");
    let args = ["sweep", "dur.toml", "--out", "busy", "--threads", "1"];
    let mut first = spawn(&args, &d);
    wait_for(&mut first, &out, 1);
    // Stopped (SIGSTOP), the first writer holds the folder for as long as the checks take.
    signal(&first, "STOP");
    let held = journal_rows(&out);
    let pid = format!("pid {}", first.id());
    for second in [
        &args[..],
        &[&args[..], &["--resume"]].concat(),
        &[&args[..], &["--force"]].concat(),
        &["run", "dur.toml", "--out", "busy"],
        &["paper", "--out", "busy"],
        &["merge", "ref", "--out", "busy"],
    ] {
        let o = saddle(second, &d);
        assert_eq!(o.status.code(), Some(2), "{second:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("another saddle process is writing into busy")
                && e.contains(&pid)
                && e.contains("saddle sweep dur.toml --out busy"),
            "{second:?}: {e}"
        );
    }
    // Nothing of the refused writers reached the folder.
    assert_eq!(journal_rows(&out), held);
    assert!(!out.join("result.json").exists() && !out.join("summary.json").exists());
    first.kill().unwrap();
    first.wait().unwrap();
    let o = saddle(&[&args[..], &["--resume"]].concat(), &d);
    ok(&o);
    assert_same_sweep(&reference, &out);
}

#[test]
fn another_sweep_or_foreign_files_are_refused_and_force_replaces_only_sweep_outputs() {
    let d = tmp("refuse");
    let reference = reference(&d);
    let other = SWEEP.replace("duration = 10.0", "duration = 8.0");
    std::fs::write(d.join("other.toml"), &other).unwrap();
    // A different sweep into a finished folder: refused, with or without --resume.
    for extra in [&[][..], &["--resume"][..]] {
        let args = [&["sweep", "other.toml", "--out", "ref"][..], extra].concat();
        let o = saddle(&args, &d);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("ref holds another sweep") && e.contains("--force"),
            "{e}"
        );
    }
    // Another shard of the same sweep is another sweep's folder too.
    let o = saddle(&["sweep", "dur.toml", "--out", "ref", "--shard", "0/2"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not shard 0/2"), "{}", stderr(&o));
    // The same finished sweep again: nothing to fly, the same bytes.
    let before = read(&reference.join("results.csv"));
    let o = saddle(&["sweep", "dur.toml", "--out", "ref"], &d);
    ok(&o);
    assert!(stderr(&o).contains("nothing to fly"), "{}", stderr(&o));
    assert_eq!(read(&reference.join("results.csv")), before);
    // --force replaces the other sweep's outputs: its logs of runs the new one does not have
    // go too, a user's file stays.
    std::fs::write(d.join("ref/notes.txt"), "mine").unwrap();
    let few = other.replace("seeds = 6", "seeds = 2");
    std::fs::write(d.join("other.toml"), &few).unwrap();
    let o = saddle(&["sweep", "other.toml", "--out", "ref", "--force"], &d);
    ok(&o);
    assert_eq!(read(&d.join("ref/notes.txt")), b"mine");
    let names: Vec<String> = logs(&reference).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["dur-0.csv", "dur-1.csv", "dur-2.csv", "dur-3.csv"]);
    ok(&saddle(&["sweep", "other.toml", "--out", "fresh"], &d));
    assert_eq!(
        read(&d.join("ref/results.csv")),
        read(&d.join("fresh/results.csv"))
    );
    // A folder of files that are no sweep's: refused; --force writes into it and keeps them.
    std::fs::create_dir_all(d.join("mine")).unwrap();
    std::fs::write(d.join("mine/data.txt"), "x").unwrap();
    let o = saddle(&["sweep", "other.toml", "--out", "mine"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("mine") && e.contains("data.txt") && e.contains("--force"),
        "{e}"
    );
    ok(&saddle(
        &["sweep", "other.toml", "--out", "mine", "--force"],
        &d,
    ));
    assert_eq!(read(&d.join("mine/data.txt")), b"x");
    assert_eq!(
        read(&d.join("mine/results.csv")),
        read(&d.join("fresh/results.csv"))
    );
}

#[test]
fn a_merge_of_unfinished_shards_names_the_missing_runs() {
    let d = tmp("merge");
    let reference = reference(&d);
    for i in 0..2 {
        let (shard, out) = (format!("{i}/3"), format!("s{i}"));
        ok(&saddle(
            &["sweep", "dur.toml", "--shard", &shard, "--out", &out],
            &d,
        ));
    }
    // Shard 2/3 (runs 2, 5, 8, 11) is killed after its first run.
    let args = [
        "sweep",
        "dur.toml",
        "--shard",
        "2/3",
        "--out",
        "s2",
        "--threads",
        "1",
    ];
    let mut child = spawn(&args, &d);
    wait_for(&mut child, &d.join("s2"), 1);
    child.kill().unwrap();
    child.wait().unwrap();
    let held = journal_rows(&d.join("s2"));
    let missing: Vec<usize> = [2, 5, 8, 11].into_iter().skip(held).collect();
    let o = saddle(&["merge", "s0", "s1", "s2", "--out", "m"], &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    if !missing.is_empty() {
        let named: Vec<String> = missing
            .iter()
            .map(|i| format!("{i} (dur-{i:02})"))
            .collect();
        assert!(
            e.contains(&format!(
                "{} of 12 runs missing: {}",
                missing.len(),
                named.join(", ")
            )),
            "{e}"
        );
        assert!(
            e.contains("s2 (shard 2/3)") && e.contains("--resume"),
            "{e}"
        );
    }
    // What the merge holds is the whole sweep's rows.
    let merged = String::from_utf8(read(&d.join("m/results.csv"))).unwrap();
    let whole = String::from_utf8(read(&reference.join("results.csv"))).unwrap();
    for row in merged.lines() {
        assert!(whole.lines().any(|l| l == row), "{row}");
    }
    // Without the third folder at all, its shard is named.
    let o = saddle(&["merge", "s0", "s1", "--out", "m2"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no folder given holds 4 of them (shard 2/3)"),
        "{}",
        stderr(&o)
    );
    // Resumed, the shards merge to the whole sweep.
    ok(&saddle(&[&args[..], &["--resume"]].concat(), &d));
    ok(&saddle(&["merge", "s2", "s0", "s1", "--out", "all"], &d));
    assert_eq!(
        read(&d.join("all/results.csv")),
        read(&reference.join("results.csv"))
    );
    assert_eq!(logs(&d.join("all")), logs(&reference));
}
