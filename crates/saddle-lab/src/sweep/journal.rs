//! The journal of finished runs: `runs.jsonl` in a sweep's output folder.
//!
//! A sweep appends one JSON line per run as the run finishes (in completion order, so the
//! file's order depends on the threads; the tables written from it do not). Each line is
//! written with one `write` call and flushed to disk (`fdatasync`) before the next run's
//! result is taken, so a crash, a `SIGKILL` or a full disk loses at most the runs that were
//! in flight. A line cut by a crash has no newline; it is dropped (its run counts as
//! missing) and the file is truncated to the last whole line before more are appended.
//!
//! Floats are written as text, not JSON numbers: the shortest round-trip decimal (as in
//! `results.csv`) and, for a NaN other than the canonical one, its bit pattern. JSON has no
//! NaN, and the tables written from the journal (Parquet stores the bits) must equal the
//! tables written from the runs themselves, byte for byte.

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::table::{format_float, SweepError};
use super::{RunOutcome, RunRecord, RunStatus};

/// The journal's file name.
pub const JOURNAL_FILE: &str = "runs.jsonl";

/// One finished run as the journal holds it: a [`RunRecord`] whose parameters are kept as
/// their `results.csv` cells (TOML literals), so that a folder can be turned into a table
/// without the scenario file.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Index in the full sweep.
    pub index: usize,
    /// Run identifier.
    pub id: String,
    /// Seed.
    pub seed: u64,
    /// Parameters the run sets: (path, TOML literal).
    pub params: Vec<(String, String)>,
    /// The outcome, metrics exact.
    pub outcome: RunOutcome,
    /// Wall-clock time of the run (s).
    pub wall_time_s: f64,
}

/// The serialized form of an [`Entry`], one JSON object per line.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    index: usize,
    run_id: String,
    seed: u64,
    params: Vec<(String, String)>,
    status: StatusField,
    diagnostic: String,
    metrics: Vec<String>,
    wall_time_s: String,
}

/// A line's status: a [`RunStatus`] (written as its word), or, read back, a word that is
/// none, kept so that the error names it as this module says it rather than as serde does.
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum StatusField {
    Known(RunStatus),
    Unknown(String),
}

/// Why a whole journal line is not an entry.
#[derive(Debug, thiserror::Error)]
pub enum LineError {
    /// Not a JSON object of a `Line`'s fields.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A status that is no [`RunStatus`].
    #[error("unknown status `{0}`")]
    UnknownStatus(String),
    /// A float field that [`decode_float`] cannot read.
    #[error("`{0}` is not a number")]
    NotANumber(String),
}

/// A float as the journal writes it: [`format_float`], except that a NaN other than
/// `f64::NAN` is `NaN:0x<bits>` so that it reads back with the same bits.
pub fn encode_float(x: f64) -> String {
    if x.is_nan() && x.to_bits() != f64::NAN.to_bits() {
        format!("NaN:0x{:016x}", x.to_bits())
    } else {
        format_float(x)
    }
}

/// The inverse of [`encode_float`] (and of [`format_float`]).
pub fn decode_float(s: &str) -> Option<f64> {
    match s.strip_prefix("NaN:0x") {
        Some(hex) => u64::from_str_radix(hex, 16).ok().map(f64::from_bits),
        None => s.parse().ok(),
    }
}

impl Entry {
    /// The journal entry of a finished run.
    pub fn of(r: &RunRecord) -> Entry {
        Entry {
            index: r.index,
            id: r.id.clone(),
            seed: r.seed,
            params: r
                .params
                .iter()
                .map(|(p, v)| (p.clone(), v.to_string()))
                .collect(),
            outcome: r.outcome.clone(),
            wall_time_s: r.wall_time_s,
        }
    }

    /// Its `results.csv` row for the parameter columns `param_columns` (an empty cell for a
    /// parameter the run does not set).
    pub fn csv_row(&self, param_columns: &[String]) -> Vec<String> {
        let mut row = vec![
            self.index.to_string(),
            self.id.clone(),
            self.seed.to_string(),
        ];
        for c in param_columns {
            row.push(
                self.params
                    .iter()
                    .find(|(p, _)| p == c)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default(),
            );
        }
        row.push(self.outcome.status.as_str().into());
        row.push(self.outcome.diagnostic.clone());
        row.extend(self.outcome.metrics.iter().map(|x| format_float(*x)));
        row
    }

    /// The entry of a `results.csv` row (header `columns`), for a folder without a journal;
    /// the wall time is `wall_time_s`. `path` is named in errors.
    pub fn from_csv_row(
        columns: &[String],
        row: &[String],
        wall_time_s: f64,
        path: &Path,
    ) -> Result<Entry, SweepError> {
        let bad = |reason: String| SweepError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let status_col = columns
            .iter()
            .position(|c| c == "status")
            .filter(|&s| s >= 3 && s + 1 < columns.len() && columns[s + 1] == "diagnostic")
            .ok_or_else(|| bad("the header has no `status, diagnostic` columns".into()))?;
        if row.len() != columns.len() {
            return Err(bad(format!(
                "a row has {} cells, the header {}",
                row.len(),
                columns.len()
            )));
        }
        let index = row[0]
            .parse()
            .map_err(|_| bad(format!("run index `{}` is not an integer", row[0])))?;
        let seed = row[2]
            .parse()
            .map_err(|_| bad(format!("run {index}: seed `{}` is not an integer", row[2])))?;
        let status = RunStatus::parse(&row[status_col])
            .ok_or_else(|| bad(format!("run {index}: unknown status `{}`", row[status_col])))?;
        let metrics = row[status_col + 2..]
            .iter()
            .map(|s| {
                decode_float(s).ok_or_else(|| bad(format!("run {index}: `{s}` is not a number")))
            })
            .collect::<Result<_, _>>()?;
        Ok(Entry {
            index,
            id: row[1].clone(),
            seed,
            params: columns[3..status_col]
                .iter()
                .zip(&row[3..status_col])
                .filter(|(_, v)| !v.is_empty())
                .map(|(c, v)| (c.clone(), v.clone()))
                .collect(),
            outcome: RunOutcome {
                status,
                diagnostic: row[status_col + 1].clone(),
                metrics,
            },
            wall_time_s,
        })
    }

    /// The run's record, with its parameters as the sweep's plan gives them (exact TOML
    /// values; the journal holds their literals).
    pub fn to_record(&self, params: Vec<(String, toml::Value)>) -> RunRecord {
        RunRecord {
            index: self.index,
            id: self.id.clone(),
            seed: self.seed,
            params,
            outcome: self.outcome.clone(),
            wall_time_s: self.wall_time_s,
        }
    }

    /// One journal line, with its newline.
    fn line(&self) -> String {
        let line = Line {
            index: self.index,
            run_id: self.id.clone(),
            seed: self.seed,
            params: self.params.clone(),
            status: StatusField::Known(self.outcome.status),
            diagnostic: self.outcome.diagnostic.clone(),
            metrics: self
                .outcome
                .metrics
                .iter()
                .map(|x| encode_float(*x))
                .collect(),
            wall_time_s: encode_float(self.wall_time_s),
        };
        // A struct of strings and integers always serializes.
        let mut s = serde_json::to_string(&line).unwrap_or_default();
        s.push('\n');
        s
    }

    fn parse_line(text: &str) -> Result<Entry, LineError> {
        let l: Line = serde_json::from_str(text)?;
        let status = match l.status {
            StatusField::Known(s) => s,
            StatusField::Unknown(word) => return Err(LineError::UnknownStatus(word)),
        };
        let num = |s: &String| decode_float(s).ok_or_else(|| LineError::NotANumber(s.clone()));
        Ok(Entry {
            index: l.index,
            id: l.run_id,
            seed: l.seed,
            params: l.params,
            outcome: RunOutcome {
                status,
                diagnostic: l.diagnostic,
                metrics: l.metrics.iter().map(num).collect::<Result<_, _>>()?,
            },
            wall_time_s: num(&l.wall_time_s)?,
        })
    }
}

/// What a journal file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Contents {
    /// The entries, one per run, in the order they were written (a run written twice with
    /// the same result counts once).
    pub entries: Vec<Entry>,
    /// Length in bytes of the whole lines; anything after it is a line cut by a crash.
    pub valid_len: u64,
}

impl Contents {
    /// The indices held, ascending.
    pub fn indices(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.entries.iter().map(|e| e.index).collect();
        v.sort_unstable();
        v
    }
}

/// Reads `dir`'s journal; `None` if the folder has none. A line that is whole but not an
/// entry, or a run written twice with different results, is an error naming the line.
pub fn read(dir: &Path) -> Result<Option<Contents>, SweepError> {
    let path = dir.join(JOURNAL_FILE);
    let mut bytes = Vec::new();
    match File::open(&path) {
        Ok(mut f) => f.read_to_end(&mut bytes).map_err(|source| SweepError::Io {
            path: path.clone(),
            source,
        })?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SweepError::Io { path, source }),
    };
    let valid_len = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    let mut entries: Vec<Entry> = Vec::new();
    let mut seen = std::collections::BTreeMap::new();
    for (n, line) in bytes[..valid_len].split(|&b| b == b'\n').enumerate() {
        if line.is_empty() {
            continue;
        }
        let bad = |reason: String| SweepError::Format {
            path: path.clone(),
            reason: format!("line {}: {reason}", n + 1),
        };
        let text = std::str::from_utf8(line).map_err(|e| bad(e.to_string()))?;
        let e = Entry::parse_line(text).map_err(|e| bad(e.to_string()))?;
        match seen.get(&e.index) {
            Some(&k) => {
                let prev: &Entry = &entries[k];
                if prev.csv_row(&[]) != e.csv_row(&[]) || prev.params != e.params {
                    return Err(bad(format!(
                        "run {} is written twice with different results",
                        e.index
                    )));
                }
            }
            None => {
                seen.insert(e.index, entries.len());
                entries.push(e);
            }
        }
    }
    Ok(Some(Contents {
        entries,
        valid_len: valid_len as u64,
    }))
}

/// Appends runs to a folder's journal as they finish; shared by the worker threads.
#[derive(Debug)]
pub struct JournalWriter {
    file: Mutex<File>,
    path: PathBuf,
}

impl JournalWriter {
    /// Opens `dir`'s journal for appending (creating it), first reading what it holds and
    /// truncating a line cut by a crash, so new lines start on a line of their own.
    pub fn open(dir: &Path) -> Result<(JournalWriter, Contents), SweepError> {
        let path = dir.join(JOURNAL_FILE);
        let io = |source| SweepError::Io {
            path: path.clone(),
            source,
        };
        let contents = read(dir)?.unwrap_or(Contents {
            entries: Vec::new(),
            valid_len: 0,
        });
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        if len != contents.valid_len {
            file.set_len(contents.valid_len).map_err(io)?;
            file.sync_data().map_err(io)?;
        }
        Ok((
            JournalWriter {
                file: Mutex::new(file),
                path,
            },
            contents,
        ))
    }

    /// Appends `r` and flushes it to disk before returning.
    pub fn append(&self, r: &RunRecord) -> Result<(), SweepError> {
        let line = Entry::of(r).line();
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(line.as_bytes())
            .and_then(|_| f.sync_data())
            .map_err(|source| SweepError::Io {
                path: self.path.clone(),
                source,
            })
    }
}

/// Writes a whole journal (a merged folder's, in index order) atomically.
pub fn write(dir: &Path, entries: &[Entry]) -> Result<(), SweepError> {
    let path = dir.join(JOURNAL_FILE);
    let text: String = entries.iter().map(Entry::line).collect();
    crate::output::write_atomic(&path, text.as_bytes())
        .map_err(|source| SweepError::Io { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(index: usize, metrics: Vec<f64>) -> RunRecord {
        RunRecord {
            index,
            id: format!("x-{index}"),
            seed: 7,
            params: vec![
                ("controller.kind".into(), toml::Value::String("lqr".into())),
                ("sim.duration".into(), toml::Value::Float(0.5)),
            ],
            outcome: RunOutcome {
                status: RunStatus::Diverged,
                diagnostic: "tilt, \"quoted\"\nnext line".into(),
                metrics,
            },
            wall_time_s: 0.25,
        }
    }

    #[test]
    fn floats_round_trip_with_their_bits() {
        let odd_nan = f64::from_bits(0xfff8_0000_0000_0001);
        for x in [
            0.1,
            -0.0,
            1e-310,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            odd_nan,
        ] {
            let back = decode_float(&encode_float(x)).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:?} via {}", encode_float(x));
        }
        assert_eq!(encode_float(f64::NAN), "NaN");
    }

    #[test]
    fn a_cut_line_is_dropped_and_truncated_and_a_bad_line_is_an_error() {
        let dir = std::env::temp_dir().join(format!("saddle_journal_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (w, c) = JournalWriter::open(&dir).unwrap();
        assert!(c.entries.is_empty());
        let odd_nan = f64::from_bits(0x7ff8_0000_0000_00ff);
        w.append(&record(3, vec![1.5, f64::NAN, odd_nan])).unwrap();
        w.append(&record(1, vec![2.0, 3.0, 4.0])).unwrap();
        drop(w);
        let path = dir.join(JOURNAL_FILE);
        let whole = std::fs::read(&path).unwrap();
        // A crash in the middle of a third line.
        let mut cut = whole.clone();
        cut.extend_from_slice(br#"{"index":2,"run_id":"x-"#);
        std::fs::write(&path, &cut).unwrap();
        let (w, c) = JournalWriter::open(&dir).unwrap();
        assert_eq!(c.indices(), vec![1, 3]);
        assert_eq!(
            std::fs::read(&path).unwrap(),
            whole,
            "truncated to whole lines"
        );
        let e = &c.entries[0];
        assert_eq!(e.outcome.metrics[2].to_bits(), odd_nan.to_bits());
        assert_eq!(e.outcome.diagnostic, "tilt, \"quoted\"\nnext line");
        assert_eq!(e.params[0], ("controller.kind".into(), "\"lqr\"".into()));
        // The same run again with the same result counts once.
        w.append(&record(1, vec![2.0, 3.0, 4.0])).unwrap();
        assert_eq!(read(&dir).unwrap().unwrap().entries.len(), 2);
        // ... with another, it is an error.
        w.append(&record(1, vec![2.0, 3.0, 5.0])).unwrap();
        let err = read(&dir).unwrap_err().to_string();
        assert!(err.contains("line 4") && err.contains("twice"), "{err}");
        let unknown =
            String::from_utf8(whole.clone())
                .unwrap()
                .replacen("\"diverged\"", "\"finished\"", 1);
        std::fs::write(&path, unknown).unwrap();
        let err = read(&dir).unwrap_err().to_string();
        assert!(
            err.ends_with("runs.jsonl: line 1: unknown status `finished`"),
            "{err}"
        );
        std::fs::write(&path, "not json\n").unwrap();
        let err = read(&dir).unwrap_err().to_string();
        assert!(err.contains("runs.jsonl: line 1"), "{err}");
        // An entry reads back from its CSV row.
        let cols = vec!["controller.kind".to_string(), "sim.duration".into()];
        let e = Entry::of(&record(4, vec![1.0, f64::NAN, 0.5]));
        let mut header = vec!["index".to_string(), "run_id".into(), "seed".into()];
        header.extend(cols.clone());
        header.extend(["status", "diagnostic", "a", "b", "c"].map(String::from));
        let row = e.csv_row(&cols);
        let back = Entry::from_csv_row(&header, &row, 0.25, &path).unwrap();
        assert_eq!(back.csv_row(&cols), row);
        assert_eq!(back.params, e.params);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
