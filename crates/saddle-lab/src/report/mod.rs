//! Outputs of the paper's experiments: figures (Figs 2-14 and the baseline comparison),
//! `summary.json`, `report.md`, and CSV logs, all drawn from a plain data model ([`Trace`],
//! [`RunSummary`]) so they can be tested on synthetic runs and fed from any simulation.

pub mod dissipation;
pub mod figures;
pub mod log_csv;
pub mod markdown;
pub mod study;
pub mod summary;
pub mod trace;

pub use figures::{write_paper_figures, PaperFigures, ValueFigure, Written};
pub use markdown::{write_report, StudyInfo};
pub use study::Study;
pub use summary::{AttackRow, AttackStudy, RunFacts, RunSummary, Settings, Summary, ValueCheckRow};
pub use trace::Trace;

use std::path::PathBuf;

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or directory could not be created or written.
    #[error("cannot write `{path}`: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A trace is inconsistent (column lengths, times).
    #[error("run `{run}`: {source}")]
    Trace {
        /// Run name.
        run: String,
        /// What is wrong.
        #[source]
        source: TraceProblem,
    },
    /// plotters failed on a figure.
    #[error("figure `{path}`: {source}")]
    Figure {
        /// The file being drawn.
        path: PathBuf,
        /// What plotters reported.
        #[source]
        source: figures::PlotError,
    },
    /// JSON serialisation failed.
    #[error("summary.json: {0}")]
    Json(#[source] serde_json::Error),
}

/// What is wrong with a trace, or with the runs given to a figure.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TraceProblem {
    /// A column's length differs from the time column's.
    #[error("column `{field}` has {len} samples, `t` has {n}")]
    ColumnLength {
        /// The column.
        field: &'static str,
        /// Its length.
        len: usize,
        /// Length of `t`.
        n: usize,
    },
    /// The times are not strictly increasing.
    #[error("`t` does not increase at sample {0}")]
    TimeNotIncreasing(usize),
    /// A figure was given no run.
    #[error("a figure needs at least one run")]
    NoRuns,
    /// A run has no samples.
    #[error("no samples")]
    NoSamples,
}
