//! `saddle sweep FILE [--out DIR] [--shard I/N | N | auto] [--threads T] [--format csv|parquet|both]
//! [--resume | --force]` and `saddle merge DIR...`.

use std::path::PathBuf;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use saddle_lab::sweep::command::{run_sweep, SweepFailure, SweepHooks, SweepRequest};
use saddle_lab::sweep::{
    self, Cancel, LockError, RunStatus, Shard, ShardRequest, SweepError, TableFormat,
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
    let req = SweepRequest {
        file: &args.file,
        scenario: &s,
        out: args.out.clone(),
        shard: chosen,
        threads: args.threads,
        format: args.format.map(TableFormat::from),
        resume: args.resume,
        force: args.force,
    };
    let hooks = Terminal {
        limits: &args.limits,
        bar: ProgressBar::hidden(),
    };
    let outcome = run_sweep(&req, cancel, &hooks).map_err(failure)?;
    outln!("{}", outcome.summary());
    match outcome.failure {
        Some(f) => Err(failure(f)),
        None => Ok(()),
    }
}

/// A refusal or failure of `saddle_lab::sweep::command` with its exit code.
pub(crate) fn failure(f: SweepFailure) -> Failure {
    match f {
        SweepFailure::Input(m) => Failure::Input(anyhow!(m)),
        SweepFailure::Runtime(m) => Failure::Runtime(anyhow!(m)),
        SweepFailure::Interrupted(m) => Failure::Interrupted(anyhow!(m)),
    }
}

/// Notes on standard error, and nothing else: the hooks of a command that claims an output
/// folder without flying a sweep.
pub(crate) struct Stderr;

impl SweepHooks for Stderr {
    fn note(&self, message: &str) {
        eprintln!("{message}");
    }
}

/// The terminal's view of a sweep: `--max-memory` / `--max-time`, notes on standard error,
/// and a progress bar with ETA on a terminal (hidden, drawing nothing, when stderr is not
/// one).
struct Terminal<'a> {
    /// The command's resource limits.
    limits: &'a crate::limits::LimitArgs,
    /// The progress bar (drawn once the runs start).
    bar: ProgressBar,
}

impl SweepHooks for Terminal<'_> {
    fn check_resources(
        &self,
        origin: &str,
        need: &saddle_lab::resources::Estimate,
    ) -> Result<(), SweepFailure> {
        need.check(&self.limits.limits())
            .map_err(|e| SweepFailure::Input(format!("{origin}: {e}")))
    }

    fn note(&self, message: &str) {
        eprintln!("{message}");
    }

    fn started(&self, todo: usize) {
        self.bar.set_length(todo as u64);
        self.bar.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        self.bar.set_draw_target(ProgressDrawTarget::stderr());
        self.bar.reset_elapsed();
    }

    fn finished(&self, record: &saddle_lab::sweep::RunRecord, not_completed: usize) {
        if record.outcome.status != RunStatus::Completed {
            self.bar
                .set_message(format!("({not_completed} not completed)"));
        }
        self.bar.inc(1);
    }

    fn ended(&self) {
        self.bar.finish_and_clear();
    }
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
