//! The SLURM job array of docs/sweeps.md on a real one-node cluster: `tools/slurm/array_test.sh`
//! brings up munged, slurmctld and slurmd (installing Debian's packages if needed), runs the
//! documented `saddle sweep ... --resume --shard auto` array with this test's binary, cancels
//! one task mid-shard with `scancel`, requeues it, merges, and compares the merge with the
//! unsharded sweep byte for byte.
//!
//! Where no cluster can be had (not root, no apt-get, a daemon that does not start) the script
//! exits 77 with a `SKIPPED: reason` line, and this test prints that line to standard error
//! (`cargo test -- --nocapture` shows it; `.ci/run` prints it after the tests) and passes; with `SADDLE_REQUIRE_SLURM=1` it fails
//! instead, for a machine that must run the cluster.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// The script's exit code for "no cluster here" (the automake convention for a skipped test).
const SKIPPED: i32 = 77;

/// Prints the outcome to standard error and keeps it in `target/tmp/slurm-array-test.txt`,
/// which `.ci/run` prints after the tests: a passing test's output is hidden by the harness,
/// and a skip must be seen.
fn record(line: &str) {
    eprintln!("{line}");
    let _ = std::fs::write(
        Path::new(env!("CARGO_TARGET_TMPDIR")).join("slurm-array-test.txt"),
        format!("{line}\n"),
    );
}

#[test]
fn slurm_array_cancelled_and_requeued_merges_to_the_unsharded_sweep_or_says_skipped() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/slurm/array_test.sh");
    let start = Instant::now();
    let o = Command::new("bash")
        .arg(&script)
        .arg(env!("CARGO_BIN_EXE_saddle"))
        .env_remove("SADDLE_SCENARIOS")
        .output()
        .expect("run bash");
    let secs = start.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    match o.status.code() {
        Some(0) => {
            assert!(stdout.contains("PASSED"), "{stdout}\n{stderr}");
            record(&format!("SLURM array test passed in {secs:.1} s"));
        }
        Some(SKIPPED) => {
            let reason = stdout
                .lines()
                .find(|l| l.starts_with("SKIPPED:"))
                .unwrap_or("SKIPPED: (the script gave no reason)");
            assert!(
                std::env::var("SADDLE_REQUIRE_SLURM").as_deref() != Ok("1"),
                "SADDLE_REQUIRE_SLURM=1, but the SLURM test could not run: {reason}\n{stderr}"
            );
            record(&format!("SLURM array test {reason}"));
        }
        code => {
            panic!("the SLURM array test failed (exit {code:?}, {secs:.1} s):\n{stdout}\n{stderr}")
        }
    }
}
