//! Sweeps are deterministic: the same scenario gives byte-identical results and logs on any
//! number of threads, and sharded-then-merged equals unsharded.

use std::path::{Path, PathBuf};

use saddle_lab::scenario;
use saddle_lab::sweep::{self, FlightRunner, PlannedRun, RunContext, RunOne, Shard};

/// 12 short runs: H-infinity hover, 3 noise levels x 2 adversaries x 2 seeds. Noise makes
/// the seed matter, so equal bytes mean equal random streams too.
const SWEEP: &str = r#"
schema_version = 1
name = "det"
[reference]
kind = "hover"
position = [0.0, 0.0, -1.0]
[controller]
kind = "hinf"
[sim]
duration = 1.0
metrics_window = 0.5
[sweep]
seeds = [5, 6]
grid = { "perturbations.measurement.noise.position" = [0.0, 0.01, 0.05], "adversary.kind" = ["none", "worst_case_gare"] }
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-sweep-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `runs` into `out` and writes the tables, as `saddle sweep` does.
fn run_into(
    s: &scenario::Scenario,
    runs: &[PlannedRun],
    out: &Path,
    threads: usize,
    shard: Option<Shard>,
) {
    let info = sweep::SweepInfo::new(s, &sweep::expand(s).unwrap(), shard);
    let ctx = RunContext {
        log_dir: Some(out.join("logs")),
    };
    let records = sweep::run_all(runs, &FlightRunner, &ctx, threads, &|_| {}).unwrap();
    sweep::write_outputs(
        out,
        &info,
        &saddle_lab::sweep::SweepSpec::of(s)
            .unwrap()
            .unwrap()
            .columns(),
        &FlightRunner.metric_names(),
        &records,
    )
    .unwrap();
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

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

#[test]
fn threads_do_not_change_a_byte_and_shards_merge_to_the_whole() {
    let s = scenario::parse(SWEEP, "det.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    assert_eq!(runs.len(), 12);
    // Order: grid keys sorted ("adversary.kind" before "perturbations..."), last key fastest,
    // seeds fastest of all.
    assert_eq!(runs[0].params[0].1.as_str(), Some("none"));
    assert_eq!(runs[1].seed, 6);
    assert_eq!(runs[2].params[1].1.as_float(), Some(0.01));
    assert_eq!(runs[6].params[0].1.as_str(), Some("worst_case_gare"));

    let one = tmp("t1");
    let two = tmp("t2");
    run_into(&s, &runs, &one, 1, None);
    run_into(&s, &runs, &two, 2, None);
    assert_eq!(
        read(&one.join("results.csv")),
        read(&two.join("results.csv"))
    );
    assert_eq!(read(&one.join("sweep.json")), read(&two.join("sweep.json")));
    let l1 = logs(&one);
    assert_eq!(l1.len(), 12);
    assert_eq!(l1, logs(&two));
    // Noise and seed matter: the two seeds of a noisy combination differ, of a clean one not.
    let results = String::from_utf8(read(&one.join("results.csv"))).unwrap();
    let rows: Vec<&str> = results.lines().skip(1).collect();
    let metrics = |r: &str| r.split(',').skip(6).collect::<Vec<_>>().join(",");
    assert_eq!(metrics(rows[0]), metrics(rows[1]), "no noise: seeds agree");
    assert_ne!(metrics(rows[2]), metrics(rows[3]), "noise: seeds differ");
    assert!(rows.iter().all(|r| r.contains(",completed,")), "{results}");

    // Three shards, merged in a scrambled order, equal the whole sweep byte for byte.
    let mut parts = Vec::new();
    for i in [2, 0, 1] {
        let shard = Shard { index: i, count: 3 };
        let part: Vec<PlannedRun> = runs
            .iter()
            .filter(|r| shard.contains(r.index))
            .cloned()
            .collect();
        let dir = tmp(&format!("shard{i}"));
        run_into(&s, &part, &dir, 1, Some(shard));
        parts.push(dir);
    }
    let merged = tmp("merged");
    let report = sweep::merge(&parts, &merged).unwrap();
    assert!(report.missing.is_empty());
    assert_eq!(
        read(&merged.join("results.csv")),
        read(&one.join("results.csv"))
    );
    assert_eq!(
        read(&merged.join("sweep.json")),
        read(&one.join("sweep.json"))
    );
    assert_eq!(logs(&merged), l1);

    // A missing shard is reported; a different sweep is refused.
    let partial = tmp("partial");
    let report = sweep::merge(&parts[..2], &partial).unwrap();
    assert_eq!(report.missing, vec![1, 4, 7, 10]);
    let other = scenario::parse(
        &SWEEP.replace("duration = 1.0", "duration = 0.5"),
        "det.toml",
    )
    .unwrap();
    let other_dir = tmp("other");
    let other_runs = sweep::expand(&other).unwrap();
    run_into(
        &other,
        &other_runs[..1],
        &other_dir,
        1,
        Some(Shard {
            index: 0,
            count: 12,
        }),
    );
    let e = sweep::merge(&[parts[0].clone(), other_dir.clone()], &tmp("bad")).unwrap_err();
    assert!(e.to_string().contains("sweep"), "{e}");
    for d in [one, two, merged, partial, other_dir].iter().chain(&parts) {
        let _ = std::fs::remove_dir_all(d);
    }
}
