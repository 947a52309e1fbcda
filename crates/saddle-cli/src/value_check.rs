//! `saddle value-check`: how well a critic file's value predicts the return of its own greedy
//! pair, at held-out points of the mission envelope (`saddle_lab::pretrain::measure`), with a
//! distribution-free interval for the median error over the envelope and the points from
//! which the dissipation inequality from `t = 0` fails; optionally every rollout as CSV.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::anyhow;
use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::measure::{
    check_critics, rollouts, CheckedCritic, FileCheck, RolloutSettings, ValueErrors,
};
use saddle_lab::report::markdown::GLOBAL_DISSIPATION_TOLERANCE;

use crate::Failure;

/// The critics of a file, as `--critic` names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CriticArg {
    /// The file's critic on the plain errors.
    Plain,
    /// In the kinematic value term's saturated coordinates, with the term.
    Kinematic,
    /// In the same coordinates, with the unactuated value term in its place.
    Unactuated,
}

impl From<CriticArg> for CheckedCritic {
    fn from(c: CriticArg) -> Self {
        match c {
            CriticArg::Plain => CheckedCritic::Plain,
            CriticArg::Kinematic => CheckedCritic::Kinematic,
            CriticArg::Unactuated => CheckedCritic::Unactuated,
        }
    }
}

/// Arguments of `saddle value-check`.
#[derive(Debug, clap::Args)]
pub struct ValueCheckArgs {
    /// The critic file: a path, or a shipped file's keyword (`shipped`, `shipped-huber`).
    critic_file: String,
    /// Held-out points (the file's seed, the held-out stream: the first 100 are the points
    /// `saddle paper` and `saddle pretrain` check).
    #[arg(long, default_value_t = 100)]
    points: usize,
    /// Envelope fraction the points are drawn from, in (0, 1].
    #[arg(long, default_value_t = 1.0)]
    fraction: f64,
    /// Which of the file's critics to check (comma-separated; default: every one it holds).
    #[arg(long, value_enum, value_delimiter = ',')]
    critic: Vec<CriticArg>,
    /// Level of the interval for the median error over the envelope, in (0, 1).
    #[arg(long, default_value_t = saddle_lab::paper::flight::VALUE_CHECK_LEVEL)]
    level: f64,
    /// Stop a rollout once the remaining value, estimated by the GARE form, is below this
    /// fraction of its return so far (`saddle pretrain`'s check: 1e-6; `saddle paper`'s
    /// study, for speed: 1e-4).
    #[arg(long, default_value_t = RolloutSettings::default().tail_tolerance)]
    tail_tolerance: f64,
    #[command(flatten)]
    limits: crate::limits::LimitArgs,
    /// Also write every rollout (point, critic, V̂(e₀), return) to this CSV file.
    #[arg(long)]
    csv: Option<PathBuf>,
}

fn check_args(args: &ValueCheckArgs) -> Result<(), Failure> {
    let input = |m: String| Err(Failure::Input(anyhow!(m)));
    if args.points == 0 {
        return input("--points must be at least 1".into());
    }
    if !(args.fraction > 0.0 && args.fraction <= 1.0) {
        return input(format!(
            "--fraction must be in (0, 1], got {}",
            args.fraction
        ));
    }
    if !(args.level > 0.0 && args.level < 1.0) {
        return input(format!("--level must be in (0, 1), got {}", args.level));
    }
    if !(args.tail_tolerance > 0.0 && args.tail_tolerance < 1.0) {
        return input(format!(
            "--tail-tolerance must be in (0, 1), got {}",
            args.tail_tolerance
        ));
    }
    if let Some(p) = args.csv.as_ref().filter(|p| p.is_dir()) {
        return input(format!("--csv: {} is a folder, not a file", p.display()));
    }
    if let Some(d) = args.csv.as_ref().and_then(|p| p.parent()) {
        if !d.as_os_str().is_empty() && !d.is_dir() {
            return input(format!("--csv: folder {} does not exist", d.display()));
        }
    }
    Ok(())
}

pub fn run(args: &ValueCheckArgs) -> Result<(), Failure> {
    check_args(args)?;
    let file = CriticFile::named(&args.critic_file).map_err(|e| Failure::Input(anyhow!("{e}")))?;
    let asked: Vec<CheckedCritic> = args.critic.iter().map(|&c| c.into()).collect();
    let critics = CheckedCritic::select(&file, &asked)
        .map_err(|e| Failure::Input(anyhow!("--critic: {} {e}", args.critic_file)))?;
    let need = saddle_lab::resources::value_check(
        args.points,
        critics.len(),
        rayon::current_num_threads(),
        "--points",
    );
    args.limits.check(&args.critic_file, &need)?;
    let settings = RolloutSettings {
        tail_tolerance: args.tail_tolerance,
        ..RolloutSettings::default()
    };
    let checks = check_and_report(
        &file,
        &critics,
        args.fraction,
        args.points,
        args.level,
        &settings,
    )?;
    if let Some(path) = &args.csv {
        saddle_lab::output::write_atomic(path, rollouts_csv(&checks).as_bytes())
            .map_err(|e| Failure::Runtime(anyhow!("--csv {}: {e}", path.display())))?;
        outln!("  wrote {}", path.display());
    }
    Ok(())
}

/// Checks each of `critics` of `file` at `points` held-out points of `fraction` of the
/// envelope and prints each row, with a progress bar over the rollouts: what `saddle
/// value-check` and the end of `saddle pretrain` print.
pub fn check_and_report(
    file: &CriticFile,
    critics: &[CheckedCritic],
    fraction: f64,
    points: usize,
    level: f64,
    settings: &RolloutSettings,
) -> Result<Vec<(CheckedCritic, FileCheck)>, Failure> {
    outln!(
        "value check: {points} held-out points, envelope fraction {fraction}, rollouts of each \
         critic's greedy pair; interval: {} % for the median over the envelope; under: points \
         where (1 + {} %) V(e0) < J",
        100.0 * level,
        100.0 * GLOBAL_DISSIPATION_TOLERANCE
    );
    let started = std::time::Instant::now();
    let total = rollouts(critics, points);
    let pb = crate::pretrain::bar(total, "rollouts");
    let out = check_critics(file, critics, fraction, points, settings, &|| pb.inc(1))
        .map_err(|e| Failure::Input(anyhow!("{e}")))?;
    pb.finish_and_clear();
    for (critic, check) in &out {
        let (name, baseline) = critic.describe();
        report(name, &check.critic, level);
        report(baseline, &check.gare, level);
    }
    outln!(
        "  ({total} rollouts in {:.1} s on {} threads)",
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    Ok(out)
}

fn report(name: &str, e: &ValueErrors, level: f64) {
    let interval = e
        .median_interval(level)
        .map_or_else(String::new, |[lo, hi]| format!(" [{lo:.4}, {hi:.4}]"));
    outln!(
        "  {name:<28} median {:.4}{interval}  worst {:.4}  diverged {}/{}  under {}",
        e.median,
        e.worst,
        e.diverged,
        e.rollouts.len(),
        e.under(GLOBAL_DISSIPATION_TOLERANCE)
    );
}

/// One line per rollout: `critic,value,point,e0..e11,predicted,return` (`value` is `file`
/// or `gare`; a rollout that left the game's domain has the return `inf`).
fn rollouts_csv(checks: &[(CheckedCritic, FileCheck)]) -> String {
    let mut s = String::from("critic,value,point");
    for i in 0..12 {
        let _ = write!(s, ",e{i}");
    }
    s.push_str(",predicted,return\n");
    for (critic, check) in checks {
        let critic = critic.name();
        for (value, errors) in [("file", &check.critic), ("gare", &check.gare)] {
            for (i, (e0, r)) in check.points.iter().zip(&errors.rollouts).enumerate() {
                let _ = write!(s, "{critic},{value},{i}");
                for v in e0 {
                    let _ = write!(s, ",{v:e}");
                }
                let _ = writeln!(s, ",{:e},{:e}", r.predicted, r.actual);
            }
        }
    }
    s
}
