//! `saddle sweep` end to end, for every front end (the command line, the Python package):
//! the output folder claimed and inspected (start, continue or refuse), the manifest and
//! journal, the runs the journal does not hold flown in parallel, and the tables written.
//!
//! The front end parses its arguments, resolves the shard and loads the scenario; what it
//! shows while the runs fly (a progress bar, notes on standard error) and the resource
//! limits it applies come in through [`SweepHooks`]. Every refusal is an [`SweepFailure`]
//! of the kind the command line turns into its exit code, with the command line's message.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::{
    folder, FlightRunner, FolderLock, FolderState, JournalWriter, LockError, Manifest, RunContext,
    RunOne, RunRecord, RunStatus, Shard, SweepError, SweepInfo, SweepSpec, TableFormat,
};
use crate::resources::Estimate;
use crate::scenario::Scenario;

/// Why a sweep (or a flight's output folder) was refused or stopped, with the message the
/// command line prints.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SweepFailure {
    /// Bad input or an unusable output folder, found before anything flies (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A failure while flying or writing (exit code 1).
    #[error("{0}")]
    Runtime(String),
    /// Stopped by a cancellation: the finished runs are in the tables (exit code 130).
    #[error("{0}")]
    Interrupted(String),
}

/// What a sweep is asked to do, past argument parsing.
#[derive(Debug, Clone)]
pub struct SweepRequest<'a> {
    /// The scenario argument as given (a file or a shipped name), for the resume command
    /// that messages suggest.
    pub file: &'a str,
    /// The scenario with its `[sweep]`.
    pub scenario: &'a Scenario,
    /// Output folder (`None`: `./out/<name>`, or `./out/<name>/shard-I-of-N` for a shard).
    pub out: Option<PathBuf>,
    /// The part to fly (`None`: all runs).
    pub shard: Option<Shard>,
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// The results table's format (`None`: CSV, or the folder's when its sweep continues).
    pub format: Option<TableFormat>,
    /// Finish the sweep in the folder.
    pub resume: bool,
    /// Start over in a folder that holds other outputs.
    pub force: bool,
}

/// What a front end sees of a sweep while it runs. Every method has a default that does
/// nothing.
pub trait SweepHooks: Sync {
    /// Checks the estimated resources of the shard's runs on its threads against the front
    /// end's limits, before anything is written.
    fn check_resources(&self, _origin: &str, _need: &Estimate) -> Result<(), SweepFailure> {
        Ok(())
    }
    /// A note for the user (the command line prints it on standard error).
    fn note(&self, _message: &str) {}
    /// The runs are about to fly; `todo` of them.
    fn started(&self, _todo: usize) {}
    /// A run finished; `not_completed` runs so far did not complete.
    fn finished(&self, _record: &RunRecord, _not_completed: usize) {}
    /// Every run has finished (or the sweep was cancelled).
    fn ended(&self) {}
}

/// The hooks of a front end that shows nothing and applies no limits.
pub struct Quiet;

impl SweepHooks for Quiet {}

/// A finished sweep: the records of the shard's runs (from the journal and flown now) and
/// where they were written.
#[derive(Debug)]
pub struct SweepOutcome {
    /// The folder written.
    pub out: PathBuf,
    /// The manifest written (`sweep.json`).
    pub manifest: Manifest,
    /// Every finished run of the shard, by index.
    pub records: Vec<RunRecord>,
    /// Runs in the whole sweep.
    pub total: usize,
    /// Runs of the shard.
    pub planned: usize,
    /// Runs flown by this call.
    pub flown: usize,
    /// Runs taken from the journal.
    pub from_journal: usize,
    /// The sweep's name.
    pub name: String,
    /// The shard flown.
    pub shard: Option<Shard>,
    /// What stopped the sweep or failed in it, once the tables were written: a journal that
    /// could not be written, a cancellation, a failed run.
    pub failure: Option<SweepFailure>,
}

impl SweepOutcome {
    /// The line `saddle sweep` prints at the end.
    pub fn summary(&self) -> String {
        let wall: f64 = self.records.iter().map(|r| r.wall_time_s).sum();
        format!(
            "{}: {} of {} runs{} ({:?}), {:.1} s of run time{}; wrote {}",
            self.name,
            self.records.len(),
            self.total,
            self.shard
                .map(|s| format!(" (shard {s})"))
                .unwrap_or_default(),
            self.manifest.status_counts,
            wall,
            if self.from_journal > 0 {
                format!(
                    " ({} flown now, {} from the journal)",
                    self.flown, self.from_journal
                )
            } else {
                String::new()
            },
            self.out.display()
        )
    }
}

/// The holder recorded in a folder's lock for this process: its pid and command line.
pub fn process_holder() -> String {
    let command: Vec<String> = std::env::args().collect();
    format!("pid {}: {}", std::process::id(), command.join(" "))
}

/// Takes the lock of `out` in this process's name ([`process_holder`]).
pub fn claim(out: &Path) -> Result<FolderLock, LockError> {
    FolderLock::acquire(out, &process_holder())
}

/// Claims `out` for this process and checks that it is usable, before anything flies: the
/// folder is created, locked against other writers (whose pid and command line the refusal
/// names) and written to once. The lock lasts as long as the value returned; `hooks` hears
/// of a file system without locks.
pub fn writable_out(out: &Path, hooks: &dyn SweepHooks) -> Result<FolderLock, SweepFailure> {
    let lock = claim(out).map_err(|e| match e {
        LockError::Held { .. } => SweepFailure::Input(format!(
            "--out {}: {e}; nothing was flown: wait for it to end, or give another --out",
            out.display()
        )),
        LockError::Io { .. } => SweepFailure::Input(format!(
            "--out {}: cannot write there ({e}); nothing was flown",
            out.display()
        )),
    })?;
    if let Some(e) = lock.unsupported() {
        hooks.note(&format!(
            "warning: {}: cannot lock the folder ({e}); another writer into it would not be \
             refused",
            out.display()
        ));
    }
    crate::output::ensure_writable_dir(out).map_err(|e| {
        SweepFailure::Input(format!(
            "--out {}: cannot write there ({e}); nothing was flown",
            out.display()
        ))
    })?;
    Ok(lock)
}

/// The command that finishes the sweep in `out`, for messages.
fn resume_command(req: &SweepRequest<'_>, out: &Path) -> String {
    format!(
        "saddle sweep {} --out {}{} --resume",
        req.file,
        out.display(),
        req.shard
            .map(|s| format!(" --shard {s}"))
            .unwrap_or_default()
    )
}

/// How the output folder is used.
enum Start {
    /// A new sweep (after clearing a previous one's files under `force`).
    Fresh,
    /// The same sweep continues: the journal's runs are kept.
    Continue(Box<Manifest>),
}

/// "another sweep (...)" for a folder whose manifest is not this sweep's.
fn another_sweep(m: &Manifest, held: usize, planned: usize, ours: &str) -> String {
    format!(
        "another sweep ({}, fingerprint {} from saddle {}; {held} of {planned} runs finished), \
         not this one (fingerprint {ours})",
        m.scenario, m.fingerprint, m.saddle_version
    )
}

/// Decides from what `out` holds and the flags whether the sweep starts, continues or is
/// refused, clearing a previous sweep's outputs under `force`.
fn decide(
    req: &SweepRequest<'_>,
    info: &SweepInfo,
    out: &Path,
    hooks: &dyn SweepHooks,
) -> Result<Start, SweepFailure> {
    let d = out.display();
    let state = folder::inspect(out).map_err(|e| match e {
        SweepError::Io { .. } => SweepFailure::Input(format!("--out {d}: {e}")),
        other => SweepFailure::Input(format!(
            "--out {d}: {other}; --force starts the sweep over there"
        )),
    })?;
    let clear = |manifest: Option<&Manifest>| -> Result<Start, SweepFailure> {
        let removed = folder::clear(out, manifest)
            .map_err(|e| SweepFailure::Runtime(format!("--force: {e}")))?;
        if !removed.is_empty() {
            hooks.note(&format!(
                "--force: removed {} file(s) of the previous sweep in {d}",
                removed.len()
            ));
        }
        Ok(Start::Fresh)
    };
    let flag = if req.resume { "--resume" } else { "--out" };
    match state {
        FolderState::Empty => {
            if req.resume {
                hooks.note(&format!("--resume: {d} holds no sweep yet; starting it"));
            }
            Ok(Start::Fresh)
        }
        FolderState::Foreign { examples } if req.force => {
            hooks.note(&format!(
                "--force: {d} holds files that are no sweep's ({}); they are kept",
                examples.join(", ")
            ));
            Ok(Start::Fresh)
        }
        FolderState::Foreign { examples } => Err(SweepFailure::Input(format!(
            "{flag} {d}: the folder is not empty ({}{}) and holds no sweep; give another --out, \
             or --force to write this sweep into it (files that are no sweep's are kept)",
            examples.join(", "),
            if examples.len() == 5 { ", ..." } else { "" }
        ))),
        FolderState::Unreadable(_) if req.force => clear(None),
        FolderState::Unreadable(e) => Err(SweepFailure::Input(format!(
            "{flag} {d}: {e}; --force replaces that folder's sweep outputs, or give another --out"
        ))),
        FolderState::Sweep { manifest, .. } if req.force => clear(Some(&*manifest)),
        FolderState::Sweep { manifest, journal } => {
            let (held, planned) = (journal.entries.len(), manifest.planned().len());
            let part =
                |s: Option<Shard>| s.map_or("the whole sweep".into(), |s| format!("shard {s}"));
            let theirs = part(manifest.shard);
            let ours = part(info.shard);
            let other = if manifest.fingerprint != info.fingerprint {
                Some(another_sweep(&manifest, held, planned, &info.fingerprint))
            } else if theirs != ours {
                Some(format!("{theirs} of this sweep, not {ours}"))
            } else {
                None
            };
            if let Some(other) = other {
                return Err(SweepFailure::Input(format!(
                    "{flag} {d} holds {other}; --force replaces it, or give another --out \
                     (--resume continues only the same sweep and shard)"
                )));
            }
            if !req.resume && held < planned {
                return Err(SweepFailure::Input(format!(
                    "--out {d} holds this sweep, unfinished ({held} of {planned} runs \
                     finished); --resume flies the {} missing, --force starts over",
                    planned - held
                )));
            }
            Ok(Start::Continue(manifest))
        }
    }
}

/// Runs the sweep `req` asks for (module docs). `cancel` stops it between runs: the runs in
/// flight finish and the tables of every finished run are written.
pub fn run_sweep(
    req: &SweepRequest<'_>,
    cancel: &super::Cancel,
    hooks: &dyn SweepHooks,
) -> Result<SweepOutcome, SweepFailure> {
    let s = req.scenario;
    let input = |e: &dyn std::fmt::Display| SweepFailure::Input(e.to_string());
    let all = super::expand(s).map_err(|e| input(&e))?;
    let total = all.len();
    let info = SweepInfo::new(s, &all, req.shard);
    let shard = req.shard.unwrap_or(Shard::ALL);
    let runs: Vec<_> = all
        .into_iter()
        .filter(|r| shard.contains(r.index))
        .collect();
    // The shard's runs on the threads that will fly them, checked before anything is written.
    let threads = match req.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    };
    let planned: Vec<&Scenario> = runs.iter().map(|r| &r.scenario).collect();
    let need = crate::resources::flights(&planned, threads, "sweep");
    hooks.check_resources(&s.origin, &need)?;
    let out = req.out.clone().unwrap_or_else(|| {
        let base = PathBuf::from("out").join(&s.name);
        match req.shard {
            Some(sh) => base.join(format!("shard-{}-of-{}", sh.index, sh.count)),
            None => base,
        }
    });
    let _lock = writable_out(&out, hooks)?;
    let spec = SweepSpec::of(s).map_err(|e| input(&e))?.unwrap_or_default();
    let runner = FlightRunner;
    let metric_names = runner.metric_names();
    let runtime = |e: SweepError| SweepFailure::Runtime(e.to_string());
    let format = match decide(req, &info, &out, hooks)? {
        Start::Fresh => {
            let format = req.format.unwrap_or(TableFormat::Csv);
            super::write_manifest(&out, &info, &spec, &metric_names, format).map_err(runtime)?;
            format
        }
        Start::Continue(m) => {
            let format = req.format.unwrap_or(m.format);
            if format.parquet() && !super::PARQUET_SUPPORTED {
                return Err(SweepFailure::Input(format!(
                    "{}: its sweep writes --format {}, but this binary was built without the \
                     `parquet` feature; {}, or give --format csv",
                    out.display(),
                    format.as_str(),
                    super::PARQUET_BUILD_HINT
                )));
            }
            format
        }
    };
    crate::output::remove_stale_temporaries(&out)
        .map_err(|e| SweepFailure::Runtime(format!("{}: {e}", out.display())))?;
    let (journal, held) = JournalWriter::open(&out).map_err(|e| match e {
        SweepError::Io { .. } => SweepFailure::Runtime(e.to_string()),
        other => SweepFailure::Input(format!("{other}; --force starts the sweep over")),
    })?;
    // The journal's runs, checked against this sweep's plan (the fingerprint makes a mismatch
    // a damaged journal, not another sweep).
    let plan: BTreeMap<usize, &super::PlannedRun> = runs.iter().map(|r| (r.index, r)).collect();
    let mut records = Vec::with_capacity(runs.len());
    for e in &held.entries {
        match plan.get(&e.index) {
            Some(p) if p.id == e.id && p.seed == e.seed => {
                records.push(e.to_record(p.params.clone()))
            }
            _ => {
                return Err(SweepFailure::Input(format!(
                    "{}: run {} ({}) is not a run of this sweep's shard {shard}; --force starts \
                     the sweep over",
                    out.join(super::JOURNAL_FILE).display(),
                    e.index,
                    e.id
                )))
            }
        }
    }
    let from_journal = records.len();
    let done: BTreeSet<usize> = held.entries.iter().map(|e| e.index).collect();
    let todo: Vec<_> = runs
        .iter()
        .filter(|r| !done.contains(&r.index))
        .cloned()
        .collect();
    if todo.is_empty() {
        hooks.note(&format!(
            "{}: all {} runs had finished; nothing to fly, the tables are written again",
            out.display(),
            runs.len()
        ));
    } else if from_journal > 0 {
        hooks.note(&format!(
            "{}: {from_journal} of {} runs had finished; flying the {} missing",
            out.display(),
            runs.len(),
            todo.len()
        ));
    }
    let ctx = RunContext {
        log_dir: Some(out.join("logs")),
    };
    hooks.started(todo.len());
    let not_completed = Mutex::new(0usize);
    let journal_error: Mutex<Option<SweepError>> = Mutex::new(None);
    let flown = super::run_until(&todo, &runner, &ctx, req.threads, cancel, &|r| {
        if let Err(e) = journal.append(r) {
            // Without its journal a sweep cannot be resumed: stop starting runs.
            journal_error
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get_or_insert(e);
            cancel.cancel();
        }
        let mut d = not_completed.lock().unwrap_or_else(|p| p.into_inner());
        if r.outcome.status != RunStatus::Completed {
            *d += 1;
        }
        hooks.finished(r, *d);
    })
    .map_err(|e| SweepFailure::Runtime(format!("thread pool: {e}")))?;
    hooks.ended();
    let n_flown = flown.len();
    records.extend(flown);
    records.sort_by_key(|r| r.index);
    let manifest = super::write_sweep_outputs(&out, &info, &spec, &metric_names, &records, format)
        .map_err(runtime)?;
    let mut outcome = SweepOutcome {
        out,
        manifest,
        records,
        total,
        planned: runs.len(),
        flown: n_flown,
        from_journal,
        name: s.name.clone(),
        shard: req.shard,
        failure: None,
    };
    let finished = outcome.records.len();
    outcome.failure = if let Some(e) = journal_error
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        Some(SweepFailure::Runtime(format!(
            "{e}: stopped the sweep; the tables hold the {finished} runs that finished; once \
             the journal can be written, `{}` flies the rest",
            resume_command(req, &outcome.out)
        )))
    } else if finished < outcome.planned {
        Some(SweepFailure::Interrupted(format!(
            "interrupted: {finished} of {} runs finished, and the tables in {} hold them; `{}` \
             flies the {} missing",
            outcome.planned,
            outcome.out.display(),
            resume_command(req, &outcome.out),
            outcome.planned - finished
        )))
    } else {
        let failed: Vec<_> = outcome
            .records
            .iter()
            .filter(|r| r.outcome.status == RunStatus::Failed)
            .collect();
        failed.first().map(|f| {
            SweepFailure::Runtime(format!(
                "{} run(s) failed; first: {}: {}",
                failed.len(),
                f.id,
                f.outcome.diagnostic
            ))
        })
    };
    Ok(outcome)
}
