//! `saddle sweep FILE [--out DIR] [--shard I/N] [--threads T] [--format csv|parquet|both]`
//! and `saddle merge DIR...`.

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use saddle_lab::sweep::{self, FlightRunner, RunContext, RunOne, RunStatus, Shard, TableFormat};

use crate::Failure;

/// Arguments of `saddle sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The scenario file with a `[sweep]` table (or a shipped scenario's name).
    pub file: String,
    /// Output folder (default `./out/<name>`, or `./out/<name>/shard-I-of-N` for a shard).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only part I of N (0-based): the runs whose index is I modulo N.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Results table: `results.csv`, `results.parquet` (needs a build with the `parquet`
    /// feature) or both.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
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
    /// Results folders of the shards (any order).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder (default `./out/merged`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `saddle sweep`.
pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    let format = TableFormat::from(args.format);
    // Refused before any run flies: a night's sweep must not end in an unwritable table.
    if format.parquet() && !sweep::PARQUET_SUPPORTED {
        return Err(Failure::Input(anyhow!(
            "--format {}: this binary was built without the `parquet` feature; {}",
            if format.csv() { "both" } else { "parquet" },
            sweep::PARQUET_BUILD_HINT
        )));
    }
    let s = crate::run::load(&args.file)?;
    let all = sweep::expand(&s).map_err(|e| Failure::Input(anyhow!(e)))?;
    let total = all.len();
    let shard = args.shard.unwrap_or(Shard::ALL);
    let runs: Vec<_> = all
        .into_iter()
        .filter(|r| shard.contains(r.index))
        .collect();
    let out = args.out.clone().unwrap_or_else(|| {
        let base = PathBuf::from("out").join(&s.name);
        match args.shard {
            Some(sh) => base.join(format!("shard-{}-of-{}", sh.index, sh.count)),
            None => base,
        }
    });
    crate::run::writable_out(&out)?;
    let ctx = RunContext {
        log_dir: Some(out.join("logs")),
    };
    // A progress bar with ETA on a terminal; hidden (drawing nothing) when stderr is not one.
    let bar = ProgressBar::with_draw_target(Some(runs.len() as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let diverged = Mutex::new(0usize);
    let runner = FlightRunner;
    let records = sweep::run_all(&runs, &runner, &ctx, args.threads, &|r| {
        if r.outcome.status != RunStatus::Completed {
            let mut d = diverged.lock().unwrap_or_else(|p| p.into_inner());
            *d += 1;
            bar.set_message(format!("({} not completed)", *d));
        }
        bar.inc(1);
    })
    .map_err(|e| Failure::Runtime(anyhow!("thread pool: {e}")))?;
    bar.finish_and_clear();
    let spec = s.sweep.clone().unwrap_or_default();
    let manifest = sweep::write_sweep_outputs(
        &out,
        &s.origin,
        &sweep::fingerprint(&s.document),
        total,
        args.shard,
        &spec,
        &runner.metric_names(),
        &records,
        format,
    )
    .map_err(|e| Failure::Runtime(anyhow!(e)))?;
    let wall: f64 = records.iter().map(|r| r.wall_time_s).sum();
    outln!(
        "{}: {} of {} runs{} ({:?}), {:.1} s of run time; wrote {}",
        s.name,
        records.len(),
        total,
        args.shard
            .map(|s| format!(" (shard {s})"))
            .unwrap_or_default(),
        manifest.status_counts,
        wall,
        out.display()
    );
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

/// `saddle merge`.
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
    let report = sweep::merge(&args.dirs, &out).map_err(|e| match e {
        sweep::SweepError::Io { .. } => Failure::Runtime(anyhow!(e)),
        other => Failure::Input(anyhow!(other)),
    })?;
    outln!(
        "merged {} of {} runs ({:?}) into {} ({})",
        report.manifest.indices.len(),
        report.manifest.total_runs,
        report.manifest.status_counts,
        out.display(),
        report.tables.join(", ")
    );
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    if !report.missing.is_empty() {
        let shown: Vec<String> = report
            .missing
            .iter()
            .take(20)
            .map(|i| i.to_string())
            .collect();
        return Err(Failure::Input(anyhow!(
            "incomplete: {} run(s) missing (indices {}{})",
            report.missing.len(),
            shown.join(", "),
            if report.missing.len() > 20 {
                ", ..."
            } else {
                ""
            }
        )));
    }
    Ok(())
}
