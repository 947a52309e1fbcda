//! What the results tables of a sweep share with their writers: the parameter columns' kinds
//! and the errors of writing and merging them. Both the CSV tables ([`super::table`]) and the
//! Parquet writer (`parquet_table`, with the `parquet` feature) depend on this module, not
//! on each other's types, so the table layer calls the Parquet writer in one direction only.

use std::path::PathBuf;

/// How to get a build that can: quoted in every error about a missing `parquet` feature.
pub const PARQUET_BUILD_HINT: &str =
    "rebuild with `cargo build --release -p saddle-cli --features parquet`";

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
    #[error("{path}: {problem}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: FormatProblem,
    },
    /// The folders hold parts of different sweeps, or overlapping parts.
    #[error("cannot merge: {0}")]
    Mismatch(MergeMismatch),
    /// Parquet was asked for (or is the only table there is) but this build has no Parquet
    /// support.
    #[error("{path}: this binary was built without the `parquet` feature; {hint}", hint = PARQUET_BUILD_HINT)]
    NoParquet {
        /// The Parquet file that would be written or read.
        path: PathBuf,
    },
}

impl SweepError {
    /// A [`SweepError::Format`] of the file `path`.
    pub fn format(path: impl Into<PathBuf>, problem: impl Into<FormatProblem>) -> Self {
        SweepError::Format {
            path: path.into(),
            problem: problem.into(),
        }
    }
}

/// What is wrong with the content of a file that a sweep reads or writes.
#[derive(Debug, thiserror::Error)]
pub enum FormatProblem {
    /// The CSV reader or writer failed.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// The manifest could not be serialized.
    #[error(transparent)]
    Json(serde_json::Error),
    /// `sweep.json` does not parse as a manifest.
    #[error("not a manifest this saddle writes ({0})")]
    NotAManifest(#[source] serde_json::Error),
    /// A folder with neither a journal nor a `results.csv`.
    #[error("no {journal} (the journal of finished runs) and no results.csv")]
    NoRuns {
        /// The journal's file name.
        journal: &'static str,
    },
    /// `results.csv`'s header is not the manifest's column list.
    #[error("header differs from sweep.json's columns")]
    HeaderDiffers,
    /// `results.parquet`'s columns are not the manifest's column list.
    #[error("columns differ from sweep.json's columns")]
    ColumnsDiffer,
    /// A table row whose first cell is no run index (the row, as read).
    #[error("row without a run index: {0}")]
    RowWithoutIndex(String),
    /// A run index at or beyond the sweep's run count.
    #[error("run {index} is beyond the sweep's {total} runs")]
    RunBeyondSweep {
        /// The run index.
        index: usize,
        /// Runs in the sweep.
        total: usize,
    },
    /// A line of the journal (1-based).
    #[error("line {line}: {problem}")]
    JournalLine {
        /// The line number, from 1.
        line: usize,
        /// What is wrong with it.
        problem: JournalProblem,
    },
    /// `results.csv` has no `status, diagnostic` column pair after the parameters.
    #[error("the header has no `status, diagnostic` columns")]
    NoStatusColumns,
    /// A `results.csv` row whose length is not the header's.
    #[error("a row has {cells} cells, the header {header}")]
    RowLength {
        /// Cells in the row.
        cells: usize,
        /// Cells in the header.
        header: usize,
    },
    /// A run-index cell that is no integer.
    #[error("run index `{0}` is not an integer")]
    BadRunIndex(String),
    /// A seed cell that is no integer.
    #[error("run {index}: seed `{seed}` is not an integer")]
    BadSeed {
        /// The run.
        index: usize,
        /// The cell.
        seed: String,
    },
    /// A status cell that is no run status.
    #[error("run {index}: unknown status `{status}`")]
    UnknownStatus {
        /// The run.
        index: usize,
        /// The cell.
        status: String,
    },
    /// A metric cell that is no number.
    #[error("run {index}: `{value}` is not a number")]
    NotANumber {
        /// The run.
        index: usize,
        /// The cell.
        value: String,
    },
    /// The Parquet library failed.
    #[error("parquet: {0}")]
    Parquet(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// An integer that Parquet's signed 64-bit column cannot hold.
    #[error("{what} {value} exceeds INT64")]
    ExceedsInt64 {
        /// Which integer (`run index`, `seed`).
        what: &'static str,
        /// Its value.
        value: u64,
    },
    /// A parameter value of another kind than its column's.
    #[error("run {index}: `{name}` = {value} is not a {kind:?} value")]
    ParamKind {
        /// The run.
        index: usize,
        /// The parameter's dotted path.
        name: String,
        /// The value, as TOML.
        value: String,
        /// The column's kind.
        kind: ParamKind,
    },
    /// A run with more or fewer cells than the table has columns.
    #[error("run {index} has {cells} cells for {columns} columns")]
    CellCount {
        /// The run.
        index: usize,
        /// Its cells.
        cells: usize,
        /// The table's columns.
        columns: usize,
    },
    /// A cell whose value is not of its column's type.
    #[error("row {row}, column `{column}`: {value} is not {expected}")]
    CellType {
        /// The row, from 0.
        row: usize,
        /// The column.
        column: String,
        /// The value, as written.
        value: String,
        /// The column's type.
        expected: String,
    },
    /// A row without a column of the schema.
    #[error("row {row} has no column `{column}`")]
    MissingCell {
        /// The row, from 0.
        row: usize,
        /// The column.
        column: String,
    },
    /// The writer offered more columns than the schema has.
    #[error("more columns than the schema")]
    ExtraColumn,
    /// The writer offered a column writer of another type than the schema's.
    #[error("column {0}: writer of another type")]
    WriterType(usize),
    /// A nested Parquet column.
    #[error("column `{0}` is nested; a results table is flat")]
    Nested(String),
    /// A Parquet column of a physical type that no results table uses.
    #[error("column `{column}` has type {physical}, not one a results table uses")]
    ColumnType {
        /// The column.
        column: String,
        /// Its physical type.
        physical: String,
    },
    /// A value that no results-table column holds.
    #[error("column `{column}`: unexpected value {value}")]
    UnexpectedValue {
        /// The column.
        column: String,
        /// The value, as the reader shows it.
        value: String,
    },
}

/// What is wrong with one line of a sweep's journal.
#[derive(Debug, thiserror::Error)]
pub enum JournalProblem {
    /// Not UTF-8.
    #[error(transparent)]
    NotUtf8(#[from] std::str::Utf8Error),
    /// Not a journal entry.
    #[error(transparent)]
    Line(#[from] LineError),
    /// The run is on an earlier line too, with other results.
    #[error("run {0} is written twice with different results")]
    WrittenTwice(usize),
}

/// Why results folders cannot be merged into one sweep.
#[derive(Debug, thiserror::Error)]
pub enum MergeMismatch {
    /// `merge` was given no folder.
    #[error("no folders given")]
    NoFolders,
    /// Two folders hold parts of different sweeps.
    #[error(
        "{} holds sweep {} ({} runs, saddle {}) but {} holds sweep {} ({} runs, saddle {})",
        first.dir.display(), first.fingerprint, first.total_runs, first.saddle_version,
        other.dir.display(), other.fingerprint, other.total_runs, other.saddle_version
    )]
    DifferentSweeps {
        /// The first folder's sweep.
        first: Box<PartIdentity>,
        /// The folder that differs.
        other: Box<PartIdentity>,
    },
    /// Two folders' manifests list different columns.
    #[error("{} and {} have different columns", first.display(), other.display())]
    DifferentColumns {
        /// The first folder.
        first: PathBuf,
        /// The folder that differs.
        other: PathBuf,
    },
    /// Two folders' `results.parquet` have different schemas.
    #[error("{} and {} have different Parquet schemas", first.display(), other.display())]
    DifferentParquetSchemas {
        /// The first folder's table.
        first: PathBuf,
        /// The table that differs.
        other: PathBuf,
    },
    /// One run appears in two folders with different results.
    #[error("run {index} appears twice with different results (last in {})", last.display())]
    RunTwice {
        /// The run.
        index: usize,
        /// The folder (or table) where it was seen last.
        last: PathBuf,
    },
    /// A folder's `results.parquet` lacks finished runs (its sweep stopped before writing
    /// its tables), and there is no CSV table to merge instead.
    #[error(
        "results.parquet not merged: {}'s table does not hold every finished run (the sweep \
         was stopped before it wrote its tables; `saddle sweep --resume` writes them)",
        dir.display()
    )]
    StaleParquet {
        /// The folder.
        dir: PathBuf,
    },
    /// No table format is held by every folder.
    #[error(
        "the folders share no results table (every one needs a results.csv, or every one a \
         results.parquet)"
    )]
    NoSharedTable,
    /// The journals and the Parquet tables disagree on which runs there are.
    #[error("the folders' journals and results.parquet hold different runs")]
    JournalsAndParquetDiffer,
}

/// Which sweep a folder holds, as its manifest says.
#[derive(Clone, Debug)]
pub struct PartIdentity {
    /// The folder.
    pub dir: PathBuf,
    /// The sweep's fingerprint.
    pub fingerprint: String,
    /// Runs in the sweep.
    pub total_runs: usize,
    /// The saddle version that wrote the folder.
    pub saddle_version: String,
}

/// Why a whole journal line is not an entry.
#[derive(Debug, thiserror::Error)]
pub enum LineError {
    /// Not a JSON object of a journal line's fields.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A status that is no run status.
    #[error("unknown status `{0}`")]
    UnknownStatus(String),
    /// A float field that the journal's float encoding cannot read.
    #[error("`{0}` is not a number")]
    NotANumber(String),
}
