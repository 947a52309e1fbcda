//! What a sweep's output folder holds, and clearing a previous sweep's outputs from it.
//!
//! A sweep never mixes its outputs with another's: before the first run, the folder is
//! inspected; a folder holding another sweep, or files that are no sweep's, is refused
//! unless the caller says to resume (the same sweep) or to force (clear the other sweep's
//! files with [`clear`]; files that are no sweep's are never removed).

use std::path::{Path, PathBuf};

use super::journal::{self, Contents};
use super::lock::LOCK_FILE;
use super::table::{read_manifest, Manifest, SweepError};
use crate::output::TEMP_MARKER;

/// The files a sweep writes at the top of its folder (its logs are `logs/<run_id>.csv`).
pub const OUTPUT_FILES: [&str; 5] = [
    "sweep.json",
    journal::JOURNAL_FILE,
    "results.csv",
    "results.parquet",
    "timings.csv",
];

/// What an output folder holds.
#[derive(Debug)]
pub enum FolderState {
    /// Nothing: the folder is missing or empty (a temporary file of a killed writer, and the
    /// folder's lock file, do not count).
    Empty,
    /// A sweep's outputs.
    Sweep {
        /// Its manifest (boxed: it is most of the enum's size).
        manifest: Box<Manifest>,
        /// Its journal (empty if the sweep was stopped before it wrote one).
        journal: Contents,
    },
    /// A `sweep.json` that this saddle cannot read (another version, or damaged).
    Unreadable(SweepError),
    /// Files, but no `sweep.json`: not a sweep's folder.
    Foreign {
        /// Up to five of its entries, sorted, for messages.
        examples: Vec<String>,
    },
}

impl FolderState {
    /// The runs of the folder's shard that have finished and the runs it has, for a sweep's
    /// folder.
    pub fn progress(&self) -> Option<(usize, usize)> {
        match self {
            FolderState::Sweep { manifest, journal } => {
                Some((journal.entries.len(), manifest.planned().len()))
            }
            _ => None,
        }
    }
}

/// Reads what `dir` holds. An error is a folder that cannot be listed, or a sweep's journal
/// that cannot be read (a line that is whole but not an entry).
pub fn inspect(dir: &Path) -> Result<FolderState, SweepError> {
    let io = |source| SweepError::Io {
        path: dir.to_path_buf(),
        source,
    };
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(FolderState::Empty),
        Err(e) => return Err(io(e)),
    };
    let mut names = Vec::new();
    for e in entries {
        let name = e.map_err(io)?.file_name().to_string_lossy().into_owned();
        let temporary = name.starts_with('.') && name.contains(TEMP_MARKER);
        if !temporary && name != LOCK_FILE {
            names.push(name);
        }
    }
    if names.is_empty() {
        return Ok(FolderState::Empty);
    }
    if !names.iter().any(|n| n == "sweep.json") {
        names.sort();
        names.truncate(5);
        return Ok(FolderState::Foreign { examples: names });
    }
    let manifest = match read_manifest(dir) {
        Ok(m) => m,
        Err(e) => return Ok(FolderState::Unreadable(e)),
    };
    let journal = journal::read(dir)?.unwrap_or(Contents {
        entries: Vec::new(),
        valid_len: 0,
    });
    Ok(FolderState::Sweep {
        manifest: Box::new(manifest),
        journal,
    })
}

/// Removes a previous sweep's outputs from `dir`: the files of [`OUTPUT_FILES`], temporary
/// files of a killed writer, and the logs of its runs (`logs/<run_id>.csv` for every run of
/// `manifest`, when it could be read, and every run its journal or `timings.csv` names);
/// `logs/` itself if that leaves it empty. Other files are kept. Returns the paths removed.
pub fn clear(dir: &Path, manifest: Option<&Manifest>) -> Result<Vec<PathBuf>, SweepError> {
    let mut ids: Vec<String> = Vec::new();
    if let Some(m) = manifest {
        ids.extend((0..m.total_runs).map(|i| m.run_id(i)));
    }
    if let Ok(Some(c)) = journal::read(dir) {
        ids.extend(c.entries.into_iter().map(|e| e.id));
    }
    if let Ok(mut r) = csv::Reader::from_path(dir.join("timings.csv")) {
        for rec in r.records().flatten() {
            if let Some(id) = rec.get(1) {
                ids.push(id.to_string());
            }
        }
    }
    ids.sort();
    ids.dedup();
    let mut removed = Vec::new();
    let mut remove = |path: PathBuf| -> Result<(), SweepError> {
        match std::fs::remove_file(&path) {
            Ok(()) => {
                removed.push(path);
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(source) => Err(SweepError::Io { path, source }),
        }
    };
    let logs = dir.join("logs");
    for id in &ids {
        // A run identifier from a damaged file must not reach outside `logs/`.
        if !id.is_empty() && !id.contains(['/', '\\']) && !id.starts_with('.') {
            remove(logs.join(format!("{id}.csv")))?;
        }
    }
    for f in OUTPUT_FILES {
        remove(dir.join(f))?;
    }
    crate::output::remove_stale_temporaries(dir).map_err(|source| SweepError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    if std::fs::read_dir(&logs).is_ok_and(|mut d| d.next().is_none()) {
        let _ = std::fs::remove_dir(&logs);
    }
    Ok(removed)
}
