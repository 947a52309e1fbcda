//! The results table of a sweep and the joining of shards.
//!
//! A sweep (or one shard of it) writes into its output folder:
//! - `results.csv`: one row per run, columns `index, run_id, seed, <parameter paths...>,
//!   status, diagnostic, <metrics...>`; parameters are TOML literals (`4.0`, `"lqr"`), floats
//!   are Rust's shortest round-trip decimals, so the file is byte-identical for the same
//!   scenario on any machine and any thread count;
//! - `results.parquet` (cargo feature `parquet`, with [`TableFormat::Parquet`] or
//!   [`TableFormat::Both`]): the same columns, typed (see `sweep::parquet_table`);
//! - `timings.csv`: `index, run_id, wall_time_s` (machine-dependent, hence separate);
//! - `sweep.json`: the manifest (scenario fingerprint, total runs, shard, indices held).
//!
//! [`merge`] joins shard folders into one folder whose `results.csv` (and `results.parquet`)
//! equals the unsharded sweep's byte for byte.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{RunRecord, Shard, SweepSpec};

/// Whether this build can write and read `results.parquet` (cargo feature `parquet`).
pub const PARQUET_SUPPORTED: bool = cfg!(feature = "parquet");

/// How to get a build that can: quoted in every error about a missing `parquet` feature.
pub const PARQUET_BUILD_HINT: &str =
    "rebuild with `cargo build --release -p saddle-cli --features parquet`";

/// Which files hold a sweep's results table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TableFormat {
    /// `results.csv` only (the default: needs no optional dependency).
    #[default]
    Csv,
    /// `results.parquet` only (cargo feature `parquet`).
    Parquet,
    /// Both files.
    Both,
}

impl TableFormat {
    /// Whether `results.csv` is written.
    pub fn csv(self) -> bool {
        matches!(self, TableFormat::Csv | TableFormat::Both)
    }

    /// Whether `results.parquet` is written.
    pub fn parquet(self) -> bool {
        matches!(self, TableFormat::Parquet | TableFormat::Both)
    }
}

/// How a parameter column is typed in `results.parquet`. It is decided from every value the
/// sweep file gives that path (grid and list), not from the runs a shard holds, so all
/// shards of a sweep have the same schema and merge into the unsharded file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// Only integers and floats: `DOUBLE` (integers above 2^53 in magnitude would round).
    Number,
    /// Only booleans: `BOOLEAN`.
    Bool,
    /// Only strings: UTF-8, the string itself (the CSV cell is its TOML literal, quoted).
    Text,
    /// Anything else (arrays, tables, dates, or a mix of kinds): UTF-8 holding the TOML
    /// literal, exactly the CSV cell.
    Literal,
}

/// The [`ParamKind`] of each of `spec.columns()`, in that order.
pub fn param_kinds(spec: &SweepSpec) -> Vec<ParamKind> {
    spec.columns()
        .iter()
        .map(|c| {
            let grid = spec
                .grid
                .iter()
                .filter(|(p, _)| p == c)
                .flat_map(|(_, v)| v);
            let list = spec.list.iter().flatten().filter(|(p, _)| p == c);
            kind_of(grid.chain(list.map(|(_, v)| v)))
        })
        .collect()
}

fn kind_of<'a>(values: impl Iterator<Item = &'a toml::Value>) -> ParamKind {
    let mut kind = None;
    for v in values {
        let k = match v {
            toml::Value::Integer(_) | toml::Value::Float(_) => ParamKind::Number,
            toml::Value::Boolean(_) => ParamKind::Bool,
            toml::Value::String(_) => ParamKind::Text,
            _ => ParamKind::Literal,
        };
        match kind {
            None => kind = Some(k),
            Some(prev) if prev != k => return ParamKind::Literal,
            Some(_) => {}
        }
    }
    kind.unwrap_or(ParamKind::Literal)
}

/// Why a results folder could not be written or merged.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file's content is not what a sweep writes.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The folders hold parts of different sweeps, or overlapping parts.
    #[error("cannot merge: {0}")]
    Mismatch(String),
    /// Parquet was asked for (or is the only table there is) but this build has no Parquet
    /// support.
    #[error("{path}: this binary was built without the `parquet` feature; {hint}", hint = PARQUET_BUILD_HINT)]
    NoParquet {
        /// The Parquet file that would be written or read.
        path: PathBuf,
    },
}

/// The manifest `sweep.json` of a results folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The scenario file the sweep was read from.
    pub scenario: String,
    /// [`super::fingerprint`] of its document.
    pub fingerprint: String,
    /// Runs in the full sweep.
    pub total_runs: usize,
    /// `"I/N"` for a shard, `None` for a whole or merged sweep.
    pub shard: Option<String>,
    /// Indices of the runs this folder holds, ascending.
    pub indices: Vec<usize>,
    /// Header of `results.csv`.
    pub columns: Vec<String>,
    /// Runs per status in this folder.
    pub status_counts: BTreeMap<String, usize>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn csv_err(path: &Path) -> impl FnOnce(csv::Error) -> SweepError + '_ {
    move |e| SweepError::Format {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A float as the table writes it: shortest round-trip decimal, `NaN`, `inf`, `-inf`.
pub fn format_float(x: f64) -> String {
    format!("{x}")
}

/// The header of `results.csv` for the given parameter and metric columns.
pub fn columns(params: &[String], metrics: &[String]) -> Vec<String> {
    let mut c = vec!["index".to_string(), "run_id".into(), "seed".into()];
    c.extend(params.iter().cloned());
    c.push("status".into());
    c.push("diagnostic".into());
    c.extend(metrics.iter().cloned());
    c
}

/// Writes `results.csv`, `timings.csv` and `sweep.json` for `records` (in index order) into
/// `out`, creating it. The same as [`write_sweep_outputs`] with [`TableFormat::Csv`], for
/// callers that have the parameter columns but not the [`SweepSpec`].
#[allow(clippy::too_many_arguments)]
pub fn write_outputs(
    out: &Path,
    scenario: &str,
    fingerprint: &str,
    total_runs: usize,
    shard: Option<Shard>,
    param_columns: &[String],
    metric_names: &[String],
    records: &[RunRecord],
) -> Result<Manifest, SweepError> {
    // The kinds only type Parquet columns; CSV cells are TOML literals whatever the kind.
    let kinds = vec![ParamKind::Literal; param_columns.len()];
    write_impl(
        out,
        scenario,
        fingerprint,
        total_runs,
        shard,
        (param_columns, &kinds),
        metric_names,
        records,
        TableFormat::Csv,
    )
}

/// Writes the results table(s) chosen by `format`, `timings.csv` and `sweep.json` for
/// `records` (in index order) into `out`, creating it. A table file of the format not chosen
/// is removed if an earlier sweep left one there, so a folder never holds two tables that
/// disagree. Asking for Parquet from a build without the `parquet` feature is
/// [`SweepError::NoParquet`], before anything is written.
#[allow(clippy::too_many_arguments)]
pub fn write_sweep_outputs(
    out: &Path,
    scenario: &str,
    fingerprint: &str,
    total_runs: usize,
    shard: Option<Shard>,
    spec: &SweepSpec,
    metric_names: &[String],
    records: &[RunRecord],
    format: TableFormat,
) -> Result<Manifest, SweepError> {
    write_impl(
        out,
        scenario,
        fingerprint,
        total_runs,
        shard,
        (&spec.columns(), &param_kinds(spec)),
        metric_names,
        records,
        format,
    )
}

#[allow(clippy::too_many_arguments)]
fn write_impl(
    out: &Path,
    scenario: &str,
    fingerprint: &str,
    total_runs: usize,
    shard: Option<Shard>,
    (param_columns, param_kinds): (&[String], &[ParamKind]),
    metric_names: &[String],
    records: &[RunRecord],
    format: TableFormat,
) -> Result<Manifest, SweepError> {
    let ppath = out.join("results.parquet");
    if format.parquet() && !PARQUET_SUPPORTED {
        return Err(SweepError::NoParquet { path: ppath });
    }
    std::fs::create_dir_all(out).map_err(io(out))?;
    let header = columns(param_columns, metric_names);
    let path = out.join("results.csv");
    if format.csv() {
        let mut w = csv::Writer::from_path(&path).map_err(csv_err(&path))?;
        w.write_record(&header).map_err(csv_err(&path))?;
        for r in records {
            let mut row = vec![r.index.to_string(), r.id.clone(), r.seed.to_string()];
            for c in param_columns {
                row.push(
                    r.params
                        .iter()
                        .find(|(p, _)| p == c)
                        .map(|(_, v)| v.to_string())
                        .unwrap_or_default(),
                );
            }
            row.push(r.outcome.status.as_str().into());
            row.push(r.outcome.diagnostic.clone());
            row.extend(r.outcome.metrics.iter().map(|x| format_float(*x)));
            w.write_record(&row).map_err(csv_err(&path))?;
        }
        w.flush().map_err(io(&path))?;
    } else {
        remove_stale(&path)?;
    }
    if format.parquet() {
        #[cfg(feature = "parquet")]
        {
            let table = super::parquet_table::table_of(
                param_columns,
                param_kinds,
                metric_names,
                records,
                &ppath,
            )?;
            super::parquet_table::write_parquet(&ppath, &table)?;
        }
    } else {
        remove_stale(&ppath)?;
    }
    // Only the Parquet writer reads the kinds.
    let _ = param_kinds;
    let mut counts = BTreeMap::new();
    for r in records {
        *counts
            .entry(r.outcome.status.as_str().to_string())
            .or_insert(0) += 1;
    }
    let tpath = out.join("timings.csv");
    let mut t = csv::Writer::from_path(&tpath).map_err(csv_err(&tpath))?;
    t.write_record(["index", "run_id", "wall_time_s"])
        .map_err(csv_err(&tpath))?;
    for r in records {
        t.write_record([
            r.index.to_string(),
            r.id.clone(),
            format_float(r.wall_time_s),
        ])
        .map_err(csv_err(&tpath))?;
    }
    t.flush().map_err(io(&tpath))?;
    let manifest = Manifest {
        scenario: scenario.to_string(),
        fingerprint: fingerprint.to_string(),
        total_runs,
        shard: shard.map(|s| s.to_string()),
        indices: records.iter().map(|r| r.index).collect(),
        columns: header,
        status_counts: counts,
    };
    write_manifest(out, &manifest)?;
    Ok(manifest)
}

/// Removes a table file an earlier sweep or merge left in a folder being rewritten.
fn remove_stale(path: &Path) -> Result<(), SweepError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(path)(e)),
        _ => Ok(()),
    }
}

fn write_manifest(out: &Path, m: &Manifest) -> Result<(), SweepError> {
    let path = out.join("sweep.json");
    let text = serde_json::to_string_pretty(m).map_err(|e| SweepError::Format {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    std::fs::write(&path, text + "\n").map_err(io(&path))
}

/// Reads a folder's `sweep.json`.
pub fn read_manifest(dir: &Path) -> Result<Manifest, SweepError> {
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    serde_json::from_str(&text).map_err(|e| SweepError::Format {
        path,
        reason: e.to_string(),
    })
}

/// A CSV header and its rows, each with its run index (first column).
type Rows = (Vec<String>, Vec<(usize, Vec<String>)>);

/// Rows of a CSV file keyed by their first column (the run index), with the header.
fn read_rows(path: &Path) -> Result<Rows, SweepError> {
    let mut r = csv::Reader::from_path(path).map_err(csv_err(path))?;
    let header: Vec<String> = r
        .headers()
        .map_err(csv_err(path))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(csv_err(path))?;
        let fields: Vec<String> = rec.iter().map(str::to_string).collect();
        let index =
            fields
                .first()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| SweepError::Format {
                    path: path.to_path_buf(),
                    reason: format!("row without a run index: {fields:?}"),
                })?;
        rows.push((index, fields));
    }
    Ok((header, rows))
}

/// Copies the files of `dir/logs` (each run's log) into `out/logs`.
fn copy_logs(dir: &Path, out: &Path) -> Result<(), SweepError> {
    let src = dir.join("logs");
    if !src.is_dir() || dir == out {
        return Ok(());
    }
    let dst = out.join("logs");
    std::fs::create_dir_all(&dst).map_err(io(&dst))?;
    for entry in std::fs::read_dir(&src).map_err(io(&src))? {
        let entry = entry.map_err(io(&src))?;
        let to = dst.join(entry.file_name());
        std::fs::copy(entry.path(), &to).map_err(io(&to))?;
    }
    Ok(())
}

/// What [`merge`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// The merged manifest.
    pub manifest: Manifest,
    /// Indices of the full sweep that no folder held (an incomplete merge is written, and
    /// these are listed so the missing shards can be rerun).
    pub missing: Vec<usize>,
    /// The table files written: `results.csv` and/or `results.parquet`.
    pub tables: Vec<&'static str>,
    /// Tables present in some folders but not merged, and why.
    pub notes: Vec<String>,
}

/// Runs held (ascending) and runs per status, of a merged table.
type Held = (Vec<usize>, BTreeMap<String, usize>);

/// Joins the results folders `dirs` (shards of one sweep, in any order) into `out`. Refuses
/// folders of different sweeps (fingerprint, size or columns differ) and a run held twice
/// with different results.
///
/// Each table format that every folder holds is merged: `results.csv` as text rows,
/// `results.parquet` as typed rows (cargo feature `parquet`; the parts must have one schema,
/// which [`write_sweep_outputs`] guarantees). A format only some folders hold is not merged
/// and is named in [`MergeReport::notes`]; no format common to all is an error.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport, SweepError> {
    if dirs.is_empty() {
        return Err(SweepError::Mismatch("no folders given".into()));
    }
    let count = |f: &str| dirs.iter().filter(|d| d.join(f).is_file()).count();
    let mut notes = Vec::new();
    let mut csv = false;
    let mut parquet = false;
    for (file, flag) in [("results.csv", &mut csv), ("results.parquet", &mut parquet)] {
        let n = count(file);
        *flag = n == dirs.len();
        if n > 0 && n < dirs.len() {
            notes.push(format!(
                "{file} not merged: only {n} of {} folders hold one",
                dirs.len()
            ));
        }
    }
    if parquet && !PARQUET_SUPPORTED {
        if !csv {
            return Err(SweepError::NoParquet {
                path: dirs[0].join("results.parquet"),
            });
        }
        notes.push(format!(
            "results.parquet not merged: this binary was built without the `parquet` feature; \
             {PARQUET_BUILD_HINT}"
        ));
        parquet = false;
    }
    if !csv && !parquet {
        return Err(SweepError::Mismatch(
            "the folders share no results table (every one needs a results.csv, or every one a \
             results.parquet)"
                .into(),
        ));
    }
    let mut first: Option<Manifest> = None;
    let mut timings: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for dir in dirs {
        let m = read_manifest(dir)?;
        if let Some(f) = &first {
            if f.fingerprint != m.fingerprint || f.total_runs != m.total_runs {
                return Err(SweepError::Mismatch(format!(
                    "{} holds sweep {} ({} runs) but {} holds sweep {} ({} runs)",
                    dirs[0].display(),
                    f.fingerprint,
                    f.total_runs,
                    dir.display(),
                    m.fingerprint,
                    m.total_runs
                )));
            }
            if f.columns != m.columns {
                return Err(SweepError::Mismatch(format!(
                    "{} and {} have different columns",
                    dirs[0].display(),
                    dir.display()
                )));
            }
        }
        let tpath = dir.join("timings.csv");
        if tpath.exists() {
            for (i, row) in read_rows(&tpath)?.1 {
                timings.insert(i, row);
            }
        }
        first.get_or_insert(m);
    }
    let first = first.expect("dirs is non-empty");
    std::fs::create_dir_all(out).map_err(io(out))?;
    // A table of a format not merged now is stale, unless the output is one of the parts.
    let stale_ok = !dirs.iter().any(|d| d == out);
    let mut held: Option<Held> = None;
    let mut tables = Vec::new();
    if csv {
        held = Some(merge_csv(dirs, &first.columns, out)?);
        tables.push("results.csv");
    } else if stale_ok {
        remove_stale(&out.join("results.csv"))?;
    }
    if parquet {
        #[cfg(feature = "parquet")]
        {
            let h = super::parquet_table::merge(dirs, &first.columns, out)?;
            if let Some((indices, _)) = &held {
                if *indices != h.0 {
                    return Err(SweepError::Mismatch(
                        "the folders' results.csv and results.parquet hold different runs".into(),
                    ));
                }
            }
            held.get_or_insert(h);
            tables.push("results.parquet");
        }
    } else if stale_ok {
        remove_stale(&out.join("results.parquet"))?;
    }
    let (indices, counts) = held.unwrap_or_default();
    for dir in dirs {
        copy_logs(dir, out)?;
    }
    let tpath = out.join("timings.csv");
    let mut t = csv::Writer::from_path(&tpath).map_err(csv_err(&tpath))?;
    t.write_record(["index", "run_id", "wall_time_s"])
        .map_err(csv_err(&tpath))?;
    for row in timings.values() {
        t.write_record(row).map_err(csv_err(&tpath))?;
    }
    t.flush().map_err(io(&tpath))?;
    let manifest = Manifest {
        shard: None,
        indices,
        status_counts: counts,
        ..first
    };
    write_manifest(out, &manifest)?;
    let missing = (0..manifest.total_runs)
        .filter(|i| manifest.indices.binary_search(i).is_err())
        .collect();
    Ok(MergeReport {
        manifest,
        missing,
        tables,
        notes,
    })
}

/// Merges the folders' `results.csv` (header `columns`) into `out/results.csv`.
fn merge_csv(dirs: &[PathBuf], columns: &[String], out: &Path) -> Result<Held, SweepError> {
    let mut results: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for dir in dirs {
        let rpath = dir.join("results.csv");
        let (header, rows) = read_rows(&rpath)?;
        if header != columns {
            return Err(SweepError::Format {
                path: rpath,
                reason: "header differs from sweep.json's columns".into(),
            });
        }
        for (i, row) in rows {
            if let Some(prev) = results.get(&i) {
                if *prev != row {
                    return Err(SweepError::Mismatch(format!(
                        "run {i} appears twice with different results (last in {})",
                        dir.display()
                    )));
                }
            }
            results.insert(i, row);
        }
    }
    let path = out.join("results.csv");
    let mut w = csv::Writer::from_path(&path).map_err(csv_err(&path))?;
    w.write_record(columns).map_err(csv_err(&path))?;
    let status_col = columns.iter().position(|c| c == "status");
    let mut counts = BTreeMap::new();
    for row in results.values() {
        w.write_record(row).map_err(csv_err(&path))?;
        if let Some(s) = status_col.and_then(|c| row.get(c)) {
            *counts.entry(s.clone()).or_insert(0) += 1;
        }
    }
    w.flush().map_err(io(&path))?;
    Ok((results.keys().copied().collect(), counts))
}
