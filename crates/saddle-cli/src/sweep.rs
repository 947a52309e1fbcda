//! `saddle sweep FILE [--out DIR] [--shard I/N | N | auto] [--threads T] [--format csv|parquet|both]
//! [--resume | --force]` and `saddle merge DIR...`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use saddle_lab::sweep::{
    self, folder, Cancel, FlightRunner, FolderState, JournalWriter, LockError, Manifest,
    RunContext, RunOne, RunStatus, Shard, ShardRequest, SweepError, SweepInfo, TableFormat,
};

use crate::Failure;

/// Arguments of `saddle sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The scenario file with a `[sweep]` table (or a shipped scenario's name).
    pub file: String,
    /// Output folder (default `./out/<name>`, or `./out/<name>/shard-I-of-N` for a shard).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only part I of N (0-based): the runs whose index is I modulo N. `N` alone takes I
    /// from the scheduler (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, or Kubernetes'
    /// `JOB_COMPLETION_INDEX`); `auto` takes I and N from a SLURM array (with
    /// `SLURM_ARRAY_TASK_COUNT`). The command says which variables it used.
    #[arg(long, value_name = "I/N | N | auto")]
    pub shard: Option<ShardRequest>,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Results table: `results.csv`, `results.parquet` (needs a build with the `parquet`
    /// feature) or both. Default `csv`; when the folder's sweep continues, the format it had.
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Finish the sweep in the output folder: fly only the runs its journal does not hold,
    /// then write the tables of all. Refused if the folder holds another sweep (or another
    /// shard); an empty or missing folder starts the sweep.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Start over in an output folder that holds other outputs: a previous sweep's files
    /// (tables, manifest, journal, its runs' logs) are removed first; files that are no
    /// sweep's are kept.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub limits: crate::limits::LimitArgs,
}

/// The `--format` of `saddle sweep`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// `results.csv`.
    Csv,
    /// `results.parquet`.
    Parquet,
    /// Both.
    Both,
}

impl From<Format> for TableFormat {
    fn from(f: Format) -> Self {
        match f {
            Format::Csv => TableFormat::Csv,
            Format::Parquet => TableFormat::Parquet,
            Format::Both => TableFormat::Both,
        }
    }
}

/// Arguments of `saddle merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Results folders of the shards (any order; unfinished ones too).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder (default `./out/merged`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Refused before any run flies: a night's sweep must not end in an unwritable table.
fn check_format(format: TableFormat) -> Result<(), Failure> {
    if format.parquet() && !sweep::PARQUET_SUPPORTED {
        return Err(Failure::Input(anyhow!(
            "--format {}: this binary was built without the `parquet` feature; {}",
            format.as_str(),
            sweep::PARQUET_BUILD_HINT
        )));
    }
    Ok(())
}

/// The command that finishes the sweep in `out`, for messages.
fn resume_command(args: &SweepArgs, shard: Option<Shard>, out: &Path) -> String {
    format!(
        "saddle sweep {} --out {}{} --resume",
        args.file,
        out.display(),
        shard.map(|s| format!(" --shard {s}")).unwrap_or_default()
    )
}

/// How the output folder is used.
enum Start {
    /// A new sweep (after clearing a previous one's files under `--force`).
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
/// refused (exit 2), clearing a previous sweep's outputs under `--force`.
fn decide(args: &SweepArgs, info: &SweepInfo, out: &Path) -> Result<Start, Failure> {
    let d = out.display();
    let state = folder::inspect(out).map_err(|e| match e {
        SweepError::Io { .. } => Failure::Input(anyhow!("--out {d}: {e}")),
        other => Failure::Input(anyhow!(
            "--out {d}: {other}; --force starts the sweep over there"
        )),
    })?;
    let clear = |manifest: Option<&Manifest>| -> Result<Start, Failure> {
        let removed =
            folder::clear(out, manifest).map_err(|e| Failure::Runtime(anyhow!("--force: {e}")))?;
        if !removed.is_empty() {
            eprintln!(
                "--force: removed {} file(s) of the previous sweep in {d}",
                removed.len()
            );
        }
        Ok(Start::Fresh)
    };
    let flag = if args.resume { "--resume" } else { "--out" };
    match state {
        FolderState::Empty => {
            if args.resume {
                eprintln!("--resume: {d} holds no sweep yet; starting it");
            }
            Ok(Start::Fresh)
        }
        FolderState::Foreign { examples } if args.force => {
            eprintln!(
                "--force: {d} holds files that are no sweep's ({}); they are kept",
                examples.join(", ")
            );
            Ok(Start::Fresh)
        }
        FolderState::Foreign { examples } => Err(Failure::Input(anyhow!(
            "{flag} {d}: the folder is not empty ({}{}) and holds no sweep; give another --out, \
             or --force to write this sweep into it (files that are no sweep's are kept)",
            examples.join(", "),
            if examples.len() == 5 { ", ..." } else { "" }
        ))),
        FolderState::Unreadable(_) if args.force => clear(None),
        FolderState::Unreadable(e) => Err(Failure::Input(anyhow!(
            "{flag} {d}: {e}; --force replaces that folder's sweep outputs, or give another --out"
        ))),
        FolderState::Sweep { manifest, .. } if args.force => clear(Some(&*manifest)),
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
                return Err(Failure::Input(anyhow!(
                    "{flag} {d} holds {other}; --force replaces it, or give another --out \
                     (--resume continues only the same sweep and shard)"
                )));
            }
            if !args.resume && held < planned {
                return Err(Failure::Input(anyhow!(
                    "--out {d} holds this sweep, unfinished ({held} of {planned} runs \
                     finished); --resume flies the {} missing, --force starts over",
                    planned - held
                )));
            }
            Ok(Start::Continue(manifest))
        }
    }
}

/// `saddle sweep`. `cancel` is set by the first Ctrl-C: no run starts after it, the runs in
/// flight finish and the tables of every finished run are written (exit code 130).
pub fn sweep(args: &SweepArgs, cancel: &Cancel) -> Result<(), Failure> {
    if let Some(f) = args.format {
        check_format(f.into())?;
    }
    let chosen = match args.shard {
        Some(req) => {
            let (shard, note) = req
                .resolve(|k| std::env::var(k).ok())
                .map_err(|e| Failure::Input(anyhow!("--shard: {e}")))?;
            if let Some(note) = note {
                eprintln!("note: shard {shard} from {note}");
            }
            Some(shard)
        }
        None => None,
    };
    let s = crate::run::load(&args.file)?;
    let all = sweep::expand(&s).map_err(|e| Failure::Input(anyhow!(e)))?;
    let total = all.len();
    let info = SweepInfo::new(&s, &all, chosen);
    let shard = chosen.unwrap_or(Shard::ALL);
    let runs: Vec<_> = all
        .into_iter()
        .filter(|r| shard.contains(r.index))
        .collect();
    // The shard's runs on the threads that will fly them, checked before anything is written.
    let threads = match args.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    };
    let planned: Vec<&saddle_lab::scenario::Scenario> = runs.iter().map(|r| &r.scenario).collect();
    let need = saddle_lab::resources::flights(&planned, threads, "sweep");
    args.limits.check(&s.origin, &need)?;
    let out = args.out.clone().unwrap_or_else(|| {
        let base = PathBuf::from("out").join(&s.name);
        match chosen {
            Some(sh) => base.join(format!("shard-{}-of-{}", sh.index, sh.count)),
            None => base,
        }
    });
    let _lock = crate::run::writable_out(&out)?;
    let spec = saddle_lab::sweep::SweepSpec::of(&s)
        .map_err(|e| Failure::Input(anyhow!(e)))?
        .unwrap_or_default();
    let runner = FlightRunner;
    let metric_names = runner.metric_names();
    let runtime = |e: SweepError| Failure::Runtime(anyhow!(e));
    let format = match decide(args, &info, &out)? {
        Start::Fresh => {
            let format = args.format.map_or(TableFormat::Csv, TableFormat::from);
            sweep::write_manifest(&out, &info, &spec, &metric_names, format).map_err(runtime)?;
            format
        }
        Start::Continue(m) => {
            let format = match args.format {
                Some(f) => f.into(),
                None => m.format,
            };
            if format.parquet() && !sweep::PARQUET_SUPPORTED {
                return Err(Failure::Input(anyhow!(
                    "{}: its sweep writes --format {}, but this binary was built without the \
                     `parquet` feature; {}, or give --format csv",
                    out.display(),
                    format.as_str(),
                    sweep::PARQUET_BUILD_HINT
                )));
            }
            format
        }
    };
    saddle_lab::output::remove_stale_temporaries(&out)
        .map_err(|e| Failure::Runtime(anyhow!("{}: {e}", out.display())))?;
    let (journal, held) = JournalWriter::open(&out).map_err(|e| match e {
        SweepError::Io { .. } => Failure::Runtime(anyhow!(e)),
        other => Failure::Input(anyhow!("{other}; --force starts the sweep over")),
    })?;
    // The journal's runs, checked against this sweep's plan (the fingerprint makes a mismatch
    // a damaged journal, not another sweep).
    let plan: BTreeMap<usize, &sweep::PlannedRun> = runs.iter().map(|r| (r.index, r)).collect();
    let mut records = Vec::with_capacity(runs.len());
    for e in &held.entries {
        match plan.get(&e.index) {
            Some(p) if p.id == e.id && p.seed == e.seed => {
                records.push(e.to_record(p.params.clone()))
            }
            _ => {
                return Err(Failure::Input(anyhow!(
                    "{}: run {} ({}) is not a run of this sweep's shard {shard}; --force starts \
                     the sweep over",
                    out.join(sweep::JOURNAL_FILE).display(),
                    e.index,
                    e.id
                )))
            }
        }
    }
    let from_journal = records.len();
    let done: std::collections::BTreeSet<usize> = held.entries.iter().map(|e| e.index).collect();
    let todo: Vec<_> = runs
        .iter()
        .filter(|r| !done.contains(&r.index))
        .cloned()
        .collect();
    if todo.is_empty() {
        eprintln!(
            "{}: all {} runs had finished; nothing to fly, the tables are written again",
            out.display(),
            runs.len()
        );
    } else if from_journal > 0 {
        eprintln!(
            "{}: {from_journal} of {} runs had finished; flying the {} missing",
            out.display(),
            runs.len(),
            todo.len()
        );
    }
    let ctx = RunContext {
        log_dir: Some(out.join("logs")),
    };
    // A progress bar with ETA on a terminal; hidden (drawing nothing) when stderr is not one.
    let bar = ProgressBar::with_draw_target(Some(todo.len() as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let diverged = Mutex::new(0usize);
    let journal_error: Mutex<Option<SweepError>> = Mutex::new(None);
    let flown = sweep::run_until(&todo, &runner, &ctx, args.threads, cancel, &|r| {
        if let Err(e) = journal.append(r) {
            // Without its journal a sweep cannot be resumed: stop starting runs.
            journal_error
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get_or_insert(e);
            cancel.cancel();
        }
        if r.outcome.status != RunStatus::Completed {
            let mut d = diverged.lock().unwrap_or_else(|p| p.into_inner());
            *d += 1;
            bar.set_message(format!("({} not completed)", *d));
        }
        bar.inc(1);
    })
    .map_err(|e| Failure::Runtime(anyhow!("thread pool: {e}")))?;
    bar.finish_and_clear();
    let n_flown = flown.len();
    records.extend(flown);
    records.sort_by_key(|r| r.index);
    let manifest = sweep::write_sweep_outputs(&out, &info, &spec, &metric_names, &records, format)
        .map_err(runtime)?;
    let wall: f64 = records.iter().map(|r| r.wall_time_s).sum();
    outln!(
        "{}: {} of {} runs{} ({:?}), {:.1} s of run time{}; wrote {}",
        s.name,
        records.len(),
        total,
        chosen.map(|s| format!(" (shard {s})")).unwrap_or_default(),
        manifest.status_counts,
        wall,
        if from_journal > 0 {
            format!(" ({n_flown} flown now, {from_journal} from the journal)")
        } else {
            String::new()
        },
        out.display()
    );
    if let Some(e) = journal_error
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        return Err(Failure::Runtime(anyhow!(
            "{e}: stopped the sweep; the tables hold the {} runs that finished; once the \
             journal can be written, `{}` flies the rest",
            records.len(),
            resume_command(args, chosen, &out)
        )));
    }
    if records.len() < runs.len() {
        return Err(Failure::Interrupted(anyhow!(
            "interrupted: {} of {} runs finished, and the tables in {} hold them; `{}` flies \
             the {} missing",
            records.len(),
            runs.len(),
            out.display(),
            resume_command(args, chosen, &out),
            runs.len() - records.len()
        )));
    }
    let failed: Vec<_> = records
        .iter()
        .filter(|r| r.outcome.status == RunStatus::Failed)
        .collect();
    if let Some(f) = failed.first() {
        return Err(Failure::Runtime(anyhow!(
            "{} run(s) failed; first: {}: {}",
            failed.len(),
            f.id,
            f.outcome.diagnostic
        )));
    }
    Ok(())
}

/// `saddle merge`. An incomplete merge writes what the folders hold and exits 2, naming the
/// missing runs and, for each folder that should hold some, the command that finishes it.
pub fn merge(args: &MergeArgs) -> Result<(), Failure> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/merged"));
    if let Some(d) = args.dirs.iter().find(|d| !d.join("sweep.json").is_file()) {
        return Err(Failure::Input(anyhow!(
            "{}: not a sweep results folder (no sweep.json)",
            d.display()
        )));
    }
    let _lock = crate::run::claim_out(&out).map_err(|e| match e {
        e @ LockError::Held { .. } => Failure::Input(anyhow!("--out {}: {e}", out.display())),
        e @ LockError::Io { .. } => Failure::Runtime(anyhow!("--out {}: {e}", out.display())),
    })?;
    let report = sweep::merge(&args.dirs, &out).map_err(|e| match e {
        SweepError::Io { .. } => Failure::Runtime(anyhow!(e)),
        other => Failure::Input(anyhow!(other)),
    })?;
    let m = &report.manifest;
    outln!(
        "merged {} of {} runs ({:?}) into {} ({})",
        m.indices.len(),
        m.total_runs,
        m.status_counts,
        out.display(),
        report.tables.join(", ")
    );
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    if report.missing.is_empty() {
        return Ok(());
    }
    let list = |v: &[usize]| {
        let mut s: Vec<String> = v
            .iter()
            .take(20)
            .map(|&i| format!("{i} ({})", m.run_id(i)))
            .collect();
        if v.len() > 20 {
            s.push(format!("... {} more", v.len() - 20));
        }
        s.join(", ")
    };
    let mut msg = format!(
        "incomplete: {} of {} runs missing: {}",
        report.missing.len(),
        m.total_runs,
        list(&report.missing)
    );
    let (by_part, orphans) = report.missing_by_part();
    for (part, _) in &by_part {
        let shard = if part.shard == Shard::ALL {
            String::new()
        } else {
            format!(" --shard {}", part.shard)
        };
        msg.push_str(&format!(
            "\n  {} (shard {}): {} of {} runs finished; `saddle sweep {} --out {}{shard} \
             --resume` flies the rest, then merge again",
            part.dir.display(),
            part.shard,
            part.held,
            part.planned,
            m.scenario,
            part.dir.display()
        ));
    }
    if !orphans.is_empty() {
        let counts: std::collections::BTreeSet<usize> =
            report.parts.iter().map(|p| p.shard.count).collect();
        let shards = match counts.iter().collect::<Vec<_>>()[..] {
            [&n] if n > 1 => {
                let s: std::collections::BTreeSet<usize> = orphans.iter().map(|i| i % n).collect();
                let s: Vec<String> = s.iter().map(|i| format!("{i}/{n}")).collect();
                format!(" (shard {})", s.join(", "))
            }
            _ => String::new(),
        };
        msg.push_str(&format!(
            "\n  no folder given holds {} of them{shards}: {}",
            orphans.len(),
            list(&orphans)
        ));
    }
    Err(Failure::Input(anyhow!(msg)))
}
