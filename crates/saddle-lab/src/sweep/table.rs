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
//! - `sweep.json`: the manifest (sweep fingerprint, total runs, shard, table formats, indices
//!   the tables hold), written before the first run and again with the tables;
//! - `runs.jsonl`: the journal of finished runs ([`super::journal`]), the tables' source.
//!
//! Every file is written atomically ([`crate::output::write_atomic`]). [`merge`] joins shard
//! folders, finished or not, into one folder whose `results.csv` (and `results.parquet`)
//! equals the unsharded sweep's byte for byte.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use super::columns::{
    FormatProblem, JournalProblem, LineError, MergeMismatch, ParamKind, PartIdentity, SweepError,
    PARQUET_BUILD_HINT,
};
use super::journal::{self, Entry};
use super::{PlannedRun, RunRecord, Scenario, Shard, SweepSpec};
use crate::output::{write_atomic, AtomicFile};

/// Whether this build can write and read `results.parquet` (cargo feature `parquet`).
pub const PARQUET_SUPPORTED: bool = cfg!(feature = "parquet");

/// Which files hold a sweep's results table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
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

    /// `csv`, `parquet` or `both`, as `--format` and the manifest spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            TableFormat::Csv => "csv",
            TableFormat::Parquet => "parquet",
            TableFormat::Both => "both",
        }
    }

    /// The inverse of [`TableFormat::as_str`].
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "csv" => Some(TableFormat::Csv),
            "parquet" => Some(TableFormat::Parquet),
            "both" => Some(TableFormat::Both),
            _ => None,
        }
    }

    /// The format holding the tables of `csv` and `parquet`; `None` for neither.
    pub fn of(csv: bool, parquet: bool) -> Option<Self> {
        match (csv, parquet) {
            (true, true) => Some(TableFormat::Both),
            (true, false) => Some(TableFormat::Csv),
            (false, true) => Some(TableFormat::Parquet),
            (false, false) => None,
        }
    }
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

/// The manifest `sweep.json` of a results folder. Written before the first run (with no
/// indices) and rewritten with the tables, so a folder is recognisable as a sweep's, and as
/// which sweep's, from the start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The scenario file the sweep was read from.
    pub scenario: String,
    /// The scenario's name: run `i` is [`super::run_id`]`(name, i, total_runs)`.
    pub name: String,
    /// [`super::fingerprint`] of the sweep.
    pub fingerprint: String,
    /// The saddle version that wrote the folder.
    pub saddle_version: String,
    /// Runs in the full sweep.
    pub total_runs: usize,
    /// The shard (written `"I/N"`), `None` for a whole or merged sweep.
    pub shard: Option<Shard>,
    /// The tables the folder holds (written `csv`, `parquet` or `both`).
    pub format: TableFormat,
    /// Indices of the runs the tables hold, ascending (the journal may hold more, if the
    /// sweep was killed before it wrote them).
    pub indices: Vec<usize>,
    /// Header of `results.csv`.
    pub columns: Vec<String>,
    /// Runs per status in the tables.
    pub status_counts: BTreeMap<String, usize>,
}

impl Manifest {
    /// The shard the folder holds (the whole sweep for `None`).
    pub fn shard(&self) -> Shard {
        self.shard.unwrap_or(Shard::ALL)
    }

    /// Which sweep the folder `dir` holding this manifest belongs to.
    pub fn identity(&self, dir: &Path) -> PartIdentity {
        PartIdentity {
            dir: dir.to_path_buf(),
            fingerprint: self.fingerprint.clone(),
            total_runs: self.total_runs,
            saddle_version: self.saddle_version.clone(),
        }
    }

    /// The indices of the runs the folder is meant to hold: its shard's, ascending.
    pub fn planned(&self) -> Vec<usize> {
        let shard = self.shard();
        (0..self.total_runs)
            .filter(|&i| shard.contains(i))
            .collect()
    }

    /// The identifier of run `index`.
    pub fn run_id(&self, index: usize) -> String {
        super::run_id(&self.name, index, self.total_runs)
    }

    /// The parameter columns of the header (between `seed` and `status`).
    pub fn param_columns(&self) -> &[String] {
        let end = self
            .columns
            .iter()
            .position(|c| c == "status")
            .unwrap_or(self.columns.len());
        self.columns.get(3..end).unwrap_or(&[])
    }
}

/// What identifies a sweep (or one shard of it) in its manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepInfo {
    /// The scenario file.
    pub scenario: String,
    /// The scenario's name.
    pub name: String,
    /// [`super::fingerprint`] of the sweep.
    pub fingerprint: String,
    /// Runs in the full sweep.
    pub total_runs: usize,
    /// The shard, `None` for the whole sweep.
    pub shard: Option<Shard>,
}

impl SweepInfo {
    /// The sweep of `base` whose full run list is `all_runs` (as [`super::expand`] gives
    /// it), or its shard `shard`.
    pub fn new(base: &Scenario, all_runs: &[PlannedRun], shard: Option<Shard>) -> Self {
        SweepInfo {
            scenario: base.origin.clone(),
            name: base.name.clone(),
            fingerprint: super::fingerprint(base, all_runs),
            total_runs: all_runs.len(),
            shard,
        }
    }

    /// The manifest of a folder holding `indices` in tables `format`.
    fn manifest(
        &self,
        format: TableFormat,
        columns: Vec<String>,
        indices: Vec<usize>,
        status_counts: BTreeMap<String, usize>,
    ) -> Manifest {
        Manifest {
            scenario: self.scenario.clone(),
            name: self.name.clone(),
            fingerprint: self.fingerprint.clone(),
            saddle_version: super::SADDLE_VERSION.to_string(),
            total_runs: self.total_runs,
            shard: self.shard,
            format,
            indices,
            columns,
            status_counts,
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn csv_err(path: &Path) -> impl FnOnce(csv::Error) -> SweepError + '_ {
    move |e| SweepError::format(path, e)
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

/// Writes `results.csv`, `timings.csv`, the journal and `sweep.json` for `records` (in index
/// order) into `out`, creating it. The same as [`write_sweep_outputs`] with [`TableFormat::Csv`], for
/// callers that have the parameter columns but not the [`SweepSpec`].
pub fn write_outputs(
    out: &Path,
    info: &SweepInfo,
    param_columns: &[String],
    metric_names: &[String],
    records: &[RunRecord],
) -> Result<Manifest, SweepError> {
    // The kinds only type Parquet columns; CSV cells are TOML literals whatever the kind.
    let kinds = vec![ParamKind::Literal; param_columns.len()];
    write_impl(
        out,
        info,
        (param_columns, &kinds),
        metric_names,
        records,
        TableFormat::Csv,
    )
}

/// Writes the results table(s) chosen by `format`, `timings.csv`, the journal (rewritten in
/// index order) and `sweep.json` for `records` (in index order) into `out`, creating it,
/// each file atomically. A table file of
/// the format not chosen is removed if an earlier sweep left one there, so a folder never
/// holds two tables that disagree. Asking for Parquet from a build without the `parquet`
/// feature is [`SweepError::NoParquet`], before anything is written.
pub fn write_sweep_outputs(
    out: &Path,
    info: &SweepInfo,
    spec: &SweepSpec,
    metric_names: &[String],
    records: &[RunRecord],
    format: TableFormat,
) -> Result<Manifest, SweepError> {
    write_impl(
        out,
        info,
        (&spec.columns(), &param_kinds(spec)),
        metric_names,
        records,
        format,
    )
}

/// Writes the manifest of a sweep about to start into `out` (creating it): no run held yet,
/// so that a folder killed before its first run finishes is still known as this sweep's.
pub fn write_manifest(
    out: &Path,
    info: &SweepInfo,
    spec: &SweepSpec,
    metric_names: &[String],
    format: TableFormat,
) -> Result<Manifest, SweepError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let m = info.manifest(
        format,
        columns(&spec.columns(), metric_names),
        Vec::new(),
        BTreeMap::new(),
    );
    store_manifest(out, &m)?;
    Ok(m)
}

fn write_impl(
    out: &Path,
    info: &SweepInfo,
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
    let entries: Vec<Entry> = records.iter().map(Entry::of).collect();
    if format.csv() {
        write_csv(
            &path,
            &header,
            entries.iter().map(|e| e.csv_row(param_columns)),
        )?;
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
    write_timings(out, &entries)?;
    // The journal in index order: the tables' source, as it would be after a resume.
    journal::write(out, &entries)?;
    let manifest = info.manifest(
        format,
        header,
        entries.iter().map(|e| e.index).collect(),
        status_counts(&entries),
    );
    store_manifest(out, &manifest)?;
    Ok(manifest)
}

/// Runs per status.
fn status_counts(entries: &[Entry]) -> BTreeMap<String, usize> {
    let mut counts = BTreeMap::new();
    for e in entries {
        *counts
            .entry(e.outcome.status.as_str().to_string())
            .or_insert(0) += 1;
    }
    counts
}

/// Writes a CSV file (header, rows) atomically.
fn write_csv(
    path: &Path,
    header: &[String],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<(), SweepError> {
    let file = AtomicFile::create(path).map_err(io(path))?;
    let mut w = csv::Writer::from_writer(file);
    w.write_record(header).map_err(csv_err(path))?;
    for row in rows {
        w.write_record(&row).map_err(csv_err(path))?;
    }
    let file = w.into_inner().map_err(|e| io(path)(e.into_error()))?;
    file.commit().map_err(io(path))
}

/// Writes `timings.csv` for `entries` (in index order).
fn write_timings(out: &Path, entries: &[Entry]) -> Result<(), SweepError> {
    let header = ["index", "run_id", "wall_time_s"].map(String::from);
    let rows = entries.iter().map(|e| {
        vec![
            e.index.to_string(),
            e.id.clone(),
            format_float(e.wall_time_s),
        ]
    });
    write_csv(&out.join("timings.csv"), &header, rows)
}

/// Removes a table file an earlier sweep or merge left in a folder being rewritten.
fn remove_stale(path: &Path) -> Result<(), SweepError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io(path)(e)),
        _ => Ok(()),
    }
}

fn store_manifest(out: &Path, m: &Manifest) -> Result<(), SweepError> {
    let path = out.join("sweep.json");
    let text = serde_json::to_string_pretty(m)
        .map_err(|e| SweepError::format(&path, FormatProblem::Json(e)))?;
    write_atomic(&path, (text + "\n").as_bytes()).map_err(io(&path))
}

/// Reads a folder's `sweep.json`.
pub fn read_manifest(dir: &Path) -> Result<Manifest, SweepError> {
    let path = dir.join("sweep.json");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    serde_json::from_str(&text)
        .map_err(|e| SweepError::format(path, FormatProblem::NotAManifest(e)))
}

/// A CSV header and its rows, each with its run index.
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
        let index = fields.first().and_then(|s| s.parse().ok()).ok_or_else(|| {
            SweepError::format(path, FormatProblem::RowWithoutIndex(format!("{fields:?}")))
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

/// What one folder given to [`merge`] held.
#[derive(Clone, Debug, PartialEq)]
pub struct PartReport {
    /// The folder.
    pub dir: PathBuf,
    /// The shard its sweep ran.
    pub shard: Shard,
    /// Runs it holds (its journal's, or its table's without a journal).
    pub held: usize,
    /// Runs its shard has.
    pub planned: usize,
    /// Whether its tables hold every run of its journal (false: the sweep was stopped before
    /// it wrote them, e.g. killed).
    pub tables_current: bool,
}

impl PartReport {
    /// Whether it holds every run of its shard.
    pub fn finished(&self) -> bool {
        self.held == self.planned
    }
}

/// What [`merge`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeReport {
    /// The merged manifest.
    pub manifest: Manifest,
    /// Indices of the full sweep that no folder held (an incomplete merge is written, and
    /// these are listed so the missing runs can be flown).
    pub missing: Vec<usize>,
    /// The table files written: `results.csv` and/or `results.parquet`.
    pub tables: Vec<&'static str>,
    /// Tables present in some folders but not merged, and why.
    pub notes: Vec<String>,
    /// Each folder given, in the order given.
    pub parts: Vec<PartReport>,
}

impl MergeReport {
    /// The missing runs grouped by the folder whose shard should hold them (in the order the
    /// folders were given), and the missing runs of shards no folder holds.
    pub fn missing_by_part(&self) -> (Vec<(&PartReport, Vec<usize>)>, Vec<usize>) {
        let mut by_part: Vec<(&PartReport, Vec<usize>)> =
            self.parts.iter().map(|p| (p, Vec::new())).collect();
        let mut orphans = Vec::new();
        for &i in &self.missing {
            match by_part.iter_mut().find(|(p, _)| p.shard.contains(i)) {
                Some((_, v)) => v.push(i),
                None => orphans.push(i),
            }
        }
        by_part.retain(|(_, v)| !v.is_empty());
        (by_part, orphans)
    }
}

/// A folder's runs, read for [`merge`].
struct Part {
    manifest: Manifest,
    format: TableFormat,
    entries: Vec<Entry>,
    tables_current: bool,
}

/// Reads a folder's manifest and runs: the journal's, or (a folder without a journal) its
/// `results.csv`'s, with their wall times from `timings.csv`.
fn read_part(dir: &Path) -> Result<Part, SweepError> {
    let manifest = read_manifest(dir)?;
    let format = manifest.format;
    if let Some(c) = journal::read(dir)? {
        let tables_current = c.indices() == manifest.indices;
        return Ok(Part {
            manifest,
            format,
            entries: c.entries,
            tables_current,
        });
    }
    let rpath = dir.join("results.csv");
    if !rpath.is_file() {
        return Err(SweepError::format(
            dir,
            FormatProblem::NoRuns {
                journal: journal::JOURNAL_FILE,
            },
        ));
    }
    let (header, rows) = read_rows(&rpath)?;
    if header != manifest.columns {
        return Err(SweepError::format(rpath, FormatProblem::HeaderDiffers));
    }
    let tpath = dir.join("timings.csv");
    let mut wall = BTreeMap::new();
    if tpath.is_file() {
        for (i, row) in read_rows(&tpath)?.1 {
            if let Some(t) = row.get(2).and_then(|t| journal::decode_float(t)) {
                wall.insert(i, t);
            }
        }
    }
    let entries = rows
        .iter()
        .map(|(i, row)| {
            let t = wall.get(i).copied().unwrap_or(f64::NAN);
            Entry::from_csv_row(&header, row, t, &rpath)
        })
        .collect::<Result<_, _>>()?;
    Ok(Part {
        manifest,
        format,
        entries,
        tables_current: true,
    })
}

/// Joins the results folders `dirs` (shards of one sweep, in any order, finished or not)
/// into `out`. Refuses folders of different sweeps (fingerprint, size or columns differ)
/// and a run held twice with different results.
///
/// A folder's runs are its journal's, so a folder whose sweep was stopped (even killed
/// before it wrote its tables) contributes every run that finished; the runs no folder holds
/// are [`MergeReport::missing`]. `out` gets the tables, `timings.csv`, the logs, a journal
/// of the merged runs (so `saddle sweep --resume` can fly the missing ones into it) and the
/// manifest.
///
/// Each table format that every folder's sweep writes is merged: `results.csv` from the
/// runs, `results.parquet` from the folders' Parquet files (cargo feature `parquet`; the
/// parts must have one schema, which [`write_sweep_outputs`] guarantees, and every part's
/// table must hold its journal's runs). A format not merged is named in
/// [`MergeReport::notes`]; no format merged is an error.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeReport, SweepError> {
    if dirs.is_empty() {
        return Err(SweepError::Mismatch(MergeMismatch::NoFolders));
    }
    let parts = dirs
        .iter()
        .map(|d| read_part(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = &parts[0].manifest;
    for (dir, p) in dirs.iter().zip(&parts).skip(1) {
        let m = &p.manifest;
        if first.fingerprint != m.fingerprint || first.total_runs != m.total_runs {
            return Err(SweepError::Mismatch(MergeMismatch::DifferentSweeps {
                first: Box::new(first.identity(&dirs[0])),
                other: Box::new(m.identity(dir)),
            }));
        }
        if first.columns != m.columns {
            return Err(SweepError::Mismatch(MergeMismatch::DifferentColumns {
                first: dirs[0].to_path_buf(),
                other: dir.to_path_buf(),
            }));
        }
    }
    let mut notes = Vec::new();
    let n_csv = parts.iter().filter(|p| p.format.csv()).count();
    let n_parquet = parts.iter().filter(|p| p.format.parquet()).count();
    let csv = n_csv == dirs.len();
    let mut parquet = n_parquet == dirs.len();
    for (file, n) in [("results.csv", n_csv), ("results.parquet", n_parquet)] {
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
    if parquet {
        if let Some((dir, _)) = dirs.iter().zip(&parts).find(|(_, p)| !p.tables_current) {
            let stale = MergeMismatch::StaleParquet {
                dir: dir.to_path_buf(),
            };
            if !csv {
                return Err(SweepError::Mismatch(stale));
            }
            notes.push(stale.to_string());
            parquet = false;
        }
    }
    if !csv && !parquet {
        return Err(SweepError::Mismatch(MergeMismatch::NoSharedTable));
    }
    let param_columns = first.param_columns().to_vec();
    let mut runs: BTreeMap<usize, Entry> = BTreeMap::new();
    for (dir, p) in dirs.iter().zip(&parts) {
        for e in &p.entries {
            if e.index >= first.total_runs {
                return Err(SweepError::format(
                    dir,
                    FormatProblem::RunBeyondSweep {
                        index: e.index,
                        total: first.total_runs,
                    },
                ));
            }
            if let Some(prev) = runs.get(&e.index) {
                if prev.csv_row(&param_columns) != e.csv_row(&param_columns) {
                    return Err(SweepError::Mismatch(MergeMismatch::RunTwice {
                        index: e.index,
                        last: dir.to_path_buf(),
                    }));
                }
            }
            runs.insert(e.index, e.clone());
        }
    }
    let entries: Vec<Entry> = runs.into_values().collect();
    std::fs::create_dir_all(out).map_err(io(out))?;
    // A table of a format not merged now is stale, unless the output is one of the parts.
    let stale_ok = !dirs.iter().any(|d| d == out);
    let mut tables = Vec::new();
    if csv {
        write_csv(
            &out.join("results.csv"),
            &first.columns,
            entries.iter().map(|e| e.csv_row(&param_columns)),
        )?;
        tables.push("results.csv");
    } else if stale_ok {
        remove_stale(&out.join("results.csv"))?;
    }
    if parquet {
        #[cfg(feature = "parquet")]
        {
            let (indices, _) = super::parquet_table::merge(dirs, &first.columns, out)?;
            if indices.len() != entries.len()
                || indices.iter().zip(&entries).any(|(i, e)| *i != e.index)
            {
                return Err(SweepError::Mismatch(
                    MergeMismatch::JournalsAndParquetDiffer,
                ));
            }
            tables.push("results.parquet");
        }
    } else if stale_ok {
        remove_stale(&out.join("results.parquet"))?;
    }
    for dir in dirs {
        copy_logs(dir, out)?;
    }
    write_timings(out, &entries)?;
    journal::write(out, &entries)?;
    let format = TableFormat::of(csv, parquet).unwrap_or_default();
    let manifest = Manifest {
        shard: None,
        format,
        indices: entries.iter().map(|e| e.index).collect(),
        status_counts: status_counts(&entries),
        ..first.clone()
    };
    store_manifest(out, &manifest)?;
    let missing = (0..manifest.total_runs)
        .filter(|i| manifest.indices.binary_search(i).is_err())
        .collect();
    let reports = dirs
        .iter()
        .zip(&parts)
        .map(|(dir, p)| PartReport {
            dir: dir.clone(),
            shard: p.manifest.shard(),
            held: p.entries.len(),
            planned: p.manifest.planned().len(),
            tables_current: p.tables_current,
        })
        .collect();
    Ok(MergeReport {
        manifest,
        missing,
        tables,
        notes,
        parts: reports,
    })
}
