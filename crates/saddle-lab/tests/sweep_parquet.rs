//! `results.parquet`: with the `parquet` feature the table reads back with
//! the CSV's column names and values, typed; shards merge to the unsharded file byte for byte.
//! Without the feature, asking for Parquet is an error that says how to build with it.
//!
//! Run the feature's tests with `cargo test -p saddle-lab --features parquet --test
//! sweep_parquet`.

use std::path::{Path, PathBuf};

use saddle_lab::scenario;
use saddle_lab::sweep::{
    self, PlannedRun, RunContext, RunOne, RunOutcome, RunStatus, Shard, SweepSpec, TableFormat,
};

/// Every parameter kind: numbers (integers and floats mixed), booleans, strings, a column
/// that some list entries leave unset (`adversary.kind`: empty in the CSV), and arrays
/// (kept as TOML literals). 2 list entries x 2 x 2 x 2 grid values x 2 seeds = 32 runs.
const SWEEP: &str = r#"
schema_version = 1
name = "pq"
[reference]
kind = "hover"
[controller]
kind = "hinf"
[sweep]
seeds = [3, 9]
grid = { "controller.gamma" = [2, 4.5], "plant.motor_lag" = [false, true], "reference.position" = [[0.0, 0.0, -1.0], [0.5, 0.0, -2.0]] }
list = [
  { "controller.kind" = "lqr" },
  { "controller.kind" = "hinf", "adversary.kind" = "none" },
]
"#;

/// A runner that flies nothing: its metrics are functions of the run, and some runs
/// diverge (a NaN metric) or fail (NaN and infinity), so every cell kind appears.
struct Toy;

impl RunOne for Toy {
    fn metric_names(&self) -> Vec<String> {
        vec!["score".into(), "third".into()]
    }

    fn run(&self, run: &PlannedRun, _ctx: &RunContext) -> RunOutcome {
        let x = run.index as f64 * 0.1 + run.seed as f64 / 7.0;
        match run.index % 5 {
            0 => RunOutcome {
                status: RunStatus::Diverged,
                diagnostic: format!("position bound at t = {x} s, \"quoted\", comma"),
                metrics: vec![x, f64::NAN],
            },
            3 => RunOutcome {
                status: RunStatus::Failed,
                diagnostic: "could not build".into(),
                metrics: vec![f64::NAN, f64::INFINITY],
            },
            _ => RunOutcome {
                status: RunStatus::Completed,
                diagnostic: String::new(),
                metrics: vec![x, 1.0 / 3.0],
            },
        }
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("saddle-pq-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Flies `runs` with [`Toy`] and writes the tables in `format`, as `saddle sweep` does.
fn write(
    s: &scenario::Scenario,
    runs: &[PlannedRun],
    out: &Path,
    shard: Option<Shard>,
    format: TableFormat,
) -> Result<sweep::Manifest, sweep::SweepError> {
    let info = sweep::SweepInfo::new(s, &sweep::expand(s).unwrap(), shard);
    let ctx = RunContext { log_dir: None };
    let records = sweep::run_all(runs, &Toy, &ctx, 1, &|_| {}).unwrap();
    sweep::write_sweep_outputs(
        out,
        &info,
        &SweepSpec::of(s).unwrap().unwrap(),
        &Toy.metric_names(),
        &records,
        format,
    )
}

#[cfg(feature = "parquet")]
mod with_feature {
    use super::*;
    use saddle_lab::sweep::parquet_table::{read_parquet, ColumnType, Value};
    use saddle_lab::sweep::table::format_float;

    fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
        let mut r = csv::Reader::from_path(path).unwrap();
        let header = r.headers().unwrap().iter().map(str::to_string).collect();
        let rows = r
            .records()
            .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
            .collect();
        (header, rows)
    }

    #[test]
    fn parquet_reads_back_with_the_csv_columns_and_values() {
        let s = scenario::parse(SWEEP, "pq.toml").unwrap();
        let runs = sweep::expand(&s).unwrap();
        assert_eq!(runs.len(), 32);
        let out = tmp("both");
        write(&s, &runs, &out, None, TableFormat::Both).unwrap();
        let (header, csv) = csv_rows(&out.join("results.csv"));
        let t = read_parquet(&out.join("results.parquet")).unwrap();
        assert_eq!(t.names(), header);
        assert_eq!(t.rows.len(), csv.len());

        // The types chosen (DESIGN.md section 11 and `sweep::parquet_table`'s docs).
        let ty = |name: &str| {
            let c = t.columns.iter().find(|c| c.name == name).unwrap();
            (c.ty, c.nullable)
        };
        assert_eq!(ty("index"), (ColumnType::Int, false));
        assert_eq!(ty("seed"), (ColumnType::Int, false));
        assert_eq!(ty("run_id"), (ColumnType::Text, false));
        assert_eq!(ty("controller.kind"), (ColumnType::Text, true));
        assert_eq!(ty("adversary.kind"), (ColumnType::Text, true));
        assert_eq!(ty("controller.gamma"), (ColumnType::Number, true));
        assert_eq!(ty("plant.motor_lag"), (ColumnType::Bool, true));
        assert_eq!(ty("reference.position"), (ColumnType::Text, true));
        assert_eq!(ty("status"), (ColumnType::Text, false));
        assert_eq!(ty("score"), (ColumnType::Number, false));

        // Every cell equals the CSV's. All comparisons are exact: CSV floats are shortest
        // round-trip decimals, so text <-> f64 is a bijection and no tolerance is needed.
        let metrics = ["score", "third"];
        let (mut nulls, mut nans) = (0, 0);
        for (prow, crow) in t.rows.iter().zip(&csv) {
            for ((col, p), c) in t.columns.iter().zip(prow).zip(crow) {
                let ok = match p {
                    Value::Int(i) => *c == i.to_string(),
                    Value::Number(x) if metrics.contains(&col.name.as_str()) => {
                        nans += usize::from(x.is_nan());
                        *c == format_float(*x)
                    }
                    // A parameter's TOML literal: `2` or `4.5`.
                    Value::Number(x) => c.parse::<f64>().ok() == Some(*x),
                    Value::Bool(b) => *c == b.to_string(),
                    Value::Text(s) if col.name.ends_with(".kind") => {
                        *c == toml::Value::String(s.clone()).to_string()
                    }
                    Value::Text(s) => c == s,
                    Value::Null => {
                        nulls += 1;
                        c.is_empty()
                    }
                };
                assert!(ok, "column {}: parquet {p:?}, csv {c:?}", col.name);
            }
        }
        // Half the runs (the `lqr` list entry) leave adversary.kind unset; runs 0 mod 5
        // diverge with one NaN, runs 3 mod 5 fail with one NaN (7 + 6 of 32).
        assert_eq!(nulls, 16);
        assert_eq!(nans, 13);
        assert_eq!(
            t.rows[0][header.iter().position(|h| h == "status").unwrap()],
            Value::Text("diverged".into())
        );
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn parquet_shards_merge_to_the_unsharded_file() {
        let s = scenario::parse(SWEEP, "pq.toml").unwrap();
        let runs = sweep::expand(&s).unwrap();
        let whole = tmp("whole");
        write(&s, &runs, &whole, None, TableFormat::Parquet).unwrap();
        assert!(!whole.join("results.csv").exists());
        let mut parts = Vec::new();
        for i in [1, 0, 2] {
            let shard = Shard { index: i, count: 3 };
            let part: Vec<PlannedRun> = runs
                .iter()
                .filter(|r| shard.contains(r.index))
                .cloned()
                .collect();
            let dir = tmp(&format!("part{i}"));
            write(&s, &part, &dir, Some(shard), TableFormat::Parquet).unwrap();
            parts.push(dir);
        }
        let merged = tmp("merged");
        let report = sweep::merge(&parts, &merged).unwrap();
        assert!(report.missing.is_empty());
        assert_eq!(report.tables, vec!["results.parquet"]);
        let read = |p: &Path| std::fs::read(p).unwrap();
        assert_eq!(
            read(&merged.join("results.parquet")),
            read(&whole.join("results.parquet"))
        );
        assert_eq!(
            read(&merged.join("sweep.json")),
            read(&whole.join("sweep.json"))
        );

        // Rewriting a folder as CSV removes its now stale Parquet table; a merge of parts
        // that share no format is refused.
        write(&s, &runs[..0], &parts[0], None, TableFormat::Csv).unwrap();
        assert!(!parts[0].join("results.parquet").exists());
        let e = sweep::merge(&parts, &tmp("none")).unwrap_err();
        assert!(e.to_string().contains("share no results table"), "{e}");
        for d in [whole, merged].iter().chain(&parts) {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

#[cfg(not(feature = "parquet"))]
#[test]
fn parquet_without_the_feature_is_an_error_naming_the_feature() {
    let s = scenario::parse(SWEEP, "pq.toml").unwrap();
    let runs = sweep::expand(&s).unwrap();
    let out = tmp("nofeature");
    for format in [TableFormat::Parquet, TableFormat::Both] {
        let e = write(&s, &runs[..2], &out, None, format).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, sweep::SweepError::NoParquet { .. }), "{msg}");
        assert!(msg.contains("--features parquet"), "{msg}");
        assert!(!out.exists(), "nothing is written before the error");
    }
    write(&s, &runs[..2], &out, None, TableFormat::Csv).unwrap();
    assert!(out.join("results.csv").is_file());
    let _ = std::fs::remove_dir_all(&out);
}
