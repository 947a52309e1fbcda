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
