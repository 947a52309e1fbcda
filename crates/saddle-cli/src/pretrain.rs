//! `saddle pretrain`: the staged policy iteration of `saddle_lab::pretrain` over the mission
//! envelope, written as a critic file, then checked against rollouts at held-out points.

use std::path::PathBuf;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::kinematic::{fit_kinematic_value, KinematicFitConfig};
use saddle_lab::pretrain::measure::{
    hessian_error, linearised_pair, saturation_onset, CheckedCritic,
};
use saddle_lab::pretrain::{pretrain, PretrainConfig};
use saddle_quad::dynamics::Plant;

use crate::Failure;

/// The long help of `saddle pretrain` (`--help`): what it fits and which settings
/// reproduce the shipped files.
pub const LONG_ABOUT: &str =
    "Pre-train the deep critic (quadratic terms + frozen random tanh-network \
features) over the mission envelope by nested policy iteration (Algorithm 1) on the Bebop 2 \
hover tracking-error game the learned controller flies (the operator saturated at the \
rotors' authority, eq. 16, the adversary in a box of half of it) with the tilt barrier in Q, \
growing the sample box from hover to the full envelope; then fits the kinematic value term, a \
function of the position and attitude errors that leaves the critic's greedy pair unchanged, to \
that pair's returns over the whole envelope with the critic in saturated coordinates. Writes a \
critic file, then compares V(e0) with the rollout return of the critic's own greedy pair at \
held-out points, plainly and, with the term, in its saturated coordinates (saddle value-check repeats that check on any critic file). The defaults \
reproduce crates/saddle-lab/data/critic_default.json; --position-cost 0.5,0.5,2.5 \
--unactuated-value --kinematic-points 2000 reproduces crates/saddle-lab/data/critic_huber.json.";

/// Arguments of `saddle pretrain`.
#[derive(Debug, clap::Args)]
pub struct PretrainArgs {
    /// Seed of the network, the samples and the held-out points.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Width of the first hidden layer (1..=256).
    #[arg(long, default_value_t = 32)]
    h1: usize,
    /// Width of the second hidden layer, the number of network features (1..=256).
    #[arg(long, default_value_t = 32)]
    h2: usize,
    /// Number of stages (boxes from --first-fraction of the envelope to all of it).
    #[arg(long, default_value_t = 12)]
    stages: usize,
    /// Size of the first box as a fraction of the envelope, in (0, 1].
    #[arg(long, default_value_t = 0.002)]
    first_fraction: f64,
    /// Samples per stage (at least 78 + h2).
    #[arg(long, default_value_t = 400)]
    samples: usize,
    /// Outer (operator) iterations per stage.
    #[arg(long, default_value_t = 5)]
    max_outer: usize,
    /// Inner (adversary) iterations per outer iteration.
    #[arg(long, default_value_t = 3)]
    max_inner: usize,
    /// Factor on the network's input scales (the envelope's half-widths, with 0.7 rad of
    /// tilt): the network sees e ⊘ (f c), so its units bend at f of the envelope.
    #[arg(long, default_value_t = 1.0)]
    input_scale: f64,
    /// Stages with a box below this envelope fraction fit the quadratic terms only (> 1:
    /// never use the network).
    #[arg(long, default_value_t = 0.005)]
    network_from: f64,
    /// Factor on the operator bounds of R_s, the rotors' authority about hover (Bebop 2:
    /// [4.905 N, 0.448, 0.448, 0.0785 N m]; inf: unbounded, quadratic input cost).
    #[arg(long, default_value_t = 1.0)]
    bound_scale: f64,
    /// The adversary's box as a share of the operator bounds (the flight's default; inf: an
    /// unbounded adversary).
    #[arg(long, default_value_t = 0.5)]
    adversary_share: f64,
    /// Add one saturation-scale feature per input channel, ū_j²(ln cosh s_j - s_j²/2) with
    /// s_j = K_j e/ū_j (K the hover GARE gain), to every stage's basis (needs finite bounds).
    #[arg(long)]
    saturation_features: bool,
    /// Rollouts of each stage's greedy pair from seeded points of its box before the stage
    /// is accepted (0: no such check).
    #[arg(long, default_value_t = 16)]
    acceptance_rollouts: usize,
    /// Add to each sample's differential Bellman row the integral (interval) one along its
    /// closed-loop trajectory of this length, s (0: the differential rows alone).
    #[arg(long, default_value_t = 5.0)]
    interval: f64,
    /// RK4 step of the interval trajectories, s.
    #[arg(long, default_value_t = 0.004)]
    interval_step: f64,
    /// Weight of the interval rows (each divided by its length) beside the differential ones.
    #[arg(long, default_value_t = 100.0)]
    interval_weight: f64,
    /// From the second stage on, draw half of the samples along the previous critic's closed
    /// loop: the state its greedy pair reaches from the box point after a time uniform in
    /// [0, T], s (0: the box points alone).
    #[arg(long, default_value_t = 2.0)]
    along_trajectories: f64,
    /// Fit the interval rows alone, without the differential ones.
    #[arg(long)]
    interval_only: bool,
    /// After the stages, fit the kinematic value term (position and attitude errors, which
    /// leave the greedy pair unchanged) to the returns of the critic's greedy pair from this
    /// many points of the envelope (0: no term).
    #[arg(long, default_value_t = 1600)]
    kinematic_points: usize,
    /// The saturated coordinates (12 widths, comma-separated; inf: unsaturated) the critic is
    /// rolled out in for that fit, and must fly in for the term to hold.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1,1,5,inf,inf,inf,1,1,3,inf,inf,inf"
    )]
    kinematic_widths: Vec<f64>,
    /// Also fit the unactuated value term to the kinematic term's returns, to be flown in its
    /// place: a function of the position and attitude errors and of the velocity error across
    /// the thrust axis, which in the hover game leaves the greedy pair unchanged too (least
    /// absolute relative deviations; its cubic terms at the envelope's position half-width,
    /// 25 m).
    #[arg(long)]
    unactuated_value: bool,
    /// A position cost that saturates: three pseudo-Huber widths (m) on x, y, z
    /// (comma-separated; inf: that axis quadratic), q 2c²(√(1 + (e/c)²) − 1) in place of
    /// q e², the same to second order at the reference. Absent: the paper's quadratic cost.
    /// A file trained with it is flown with the same controller.position_cost.
    #[arg(long, value_delimiter = ',')]
    position_cost: Option<Vec<f64>>,
    /// The term's gate radius in the envelope's scaled units (it is off within about this of
    /// the reference).
    #[arg(long, default_value_t = 0.04)]
    kinematic_gate: f64,
    /// Where to write the critic file.
    #[arg(long, default_value = "critic.json")]
    out: PathBuf,
    /// Held-out points for the rollout check (0 skips it).
    #[arg(long, default_value_t = 100)]
    check_points: usize,
    /// Envelope fraction the held-out points are drawn from, in (0, 1].
    #[arg(long, default_value_t = 1.0)]
    check_fraction: f64,
}

/// A progress bar on standard error over `len` steps of `what`.
pub(crate) fn bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed, ETA {{eta}} {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

fn check_args(args: &PretrainArgs) -> Result<(), Failure> {
    let input = |m: String| Err(Failure::Input(anyhow!(m)));
    for (flag, v) in [("--h1", args.h1), ("--h2", args.h2)] {
        if v == 0 || v > saddle_core::basis::MAX_WIDTH {
            return input(format!("{flag} must be in 1..=256, got {v}"));
        }
    }
    if args.stages == 0 {
        return input("--stages must be at least 1".into());
    }
    for (flag, v) in [
        ("--first-fraction", args.first_fraction),
        ("--check-fraction", args.check_fraction),
    ] {
        if !(v > 0.0 && v <= 1.0) {
            return input(format!("{flag} must be in (0, 1], got {v}"));
        }
    }
    if args.samples < 78 + args.h2 {
        return input(format!(
            "--samples must be at least the basis length 78 + h2 = {}, got {}",
            78 + args.h2,
            args.samples
        ));
    }
    crate::limits::non_negative("--network-from", args.network_from)?;
    if args.bound_scale.is_nan() || args.bound_scale <= 0.0 {
        return input(format!(
            "--bound-scale must be > 0 (inf: unbounded), got {}",
            args.bound_scale
        ));
    }
    if !(args.input_scale.is_finite() && args.input_scale > 0.0) {
        return input(format!(
            "--input-scale must be finite and > 0, got {}",
            args.input_scale
        ));
    }
    crate::limits::non_negative("--interval", args.interval)?;
    for (flag, v) in [
        ("--interval", args.interval),
        ("--interval-step", args.interval_step),
        ("--interval-weight", args.interval_weight),
        ("--along-trajectories", args.along_trajectories),
    ] {
        if !v.is_finite() {
            return input(format!("{flag} must be finite, got {v}"));
        }
    }
    for (flag, v) in [
        ("--interval-step", args.interval_step),
        ("--interval-weight", args.interval_weight),
    ] {
        if v <= 0.0 {
            return input(format!("{flag} must be > 0, got {v}"));
        }
    }
    if args.interval_only && args.interval == 0.0 {
        return input("--interval-only needs --interval > 0 (the interval rows' length)".into());
    }
    if args.interval > 0.0 && args.interval_step > args.interval {
        return input(format!(
            "--interval-step {} must be at most --interval {}",
            args.interval_step, args.interval
        ));
    }
    crate::limits::non_negative("--along-trajectories", args.along_trajectories)?;
    if args.adversary_share.is_nan() || args.adversary_share <= 0.0 {
        return input(format!(
            "--adversary-share must be > 0 (inf: unbounded), got {}",
            args.adversary_share
        ));
    }
    if args.max_outer == 0 {
        return input("--max-outer must be at least 1".into());
    }
    if args.unactuated_value && args.kinematic_points == 0 {
        return input(
            "--unactuated-value is fitted to the kinematic value term's returns; --kinematic-points must not be 0"
                .into(),
        );
    }
    let least = 4 * saddle_core::basis::kinematic_coefficients(6);
    if args.kinematic_points != 0 && args.kinematic_points < least {
        return input(format!(
            "--kinematic-points must be 0 (no term) or at least {least}, got {}",
            args.kinematic_points
        ));
    }
    if args.kinematic_widths.len() != 12 {
        return input(format!(
            "--kinematic-widths needs 12 widths, got {}",
            args.kinematic_widths.len()
        ));
    }
    if let Some((i, w)) = args
        .kinematic_widths
        .iter()
        .enumerate()
        .find(|(_, w)| w.is_nan() || **w < f64::MIN_POSITIVE)
    {
        return input(format!(
            "--kinematic-widths[{i}] must be > 0 (inf: unsaturated), got {w}"
        ));
    }
    if let Some(w) = &args.position_cost {
        if w.len() != 3 {
            return input(format!(
                "--position-cost needs 3 widths (x, y, z), got {}",
                w.len()
            ));
        }
        if let Some((i, w)) = w
            .iter()
            .enumerate()
            .find(|(_, w)| w.is_nan() || **w < f64::MIN_POSITIVE)
        {
            return input(format!(
                "--position-cost[{i}] must be > 0 (inf: quadratic), got {w}"
            ));
        }
    }
    if !(args.kinematic_gate.is_finite() && args.kinematic_gate > 0.0) {
        return input(format!(
            "--kinematic-gate must be finite and > 0, got {}",
            args.kinematic_gate
        ));
    }
    if args.max_inner == 0 {
        return input("--max-inner must be at least 1".into());
    }
    match args.out.parent() {
        Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => {
            input(format!("--out: folder {} does not exist", d.display()))
        }
        _ => Ok(()),
    }
}

/// The pre-training configuration `args` ask for (checked by [`check_args`]).
fn config(args: &PretrainArgs, plant: &Plant) -> PretrainConfig {
    let mut cfg = PretrainConfig::default_for(plant);
    cfg.seed = args.seed;
    cfg.h1 = args.h1;
    cfg.h2 = args.h2;
    cfg.stages = args.stages;
    cfg.first_fraction = args.first_fraction;
    cfg.samples = args.samples;
    cfg.max_outer = args.max_outer;
    cfg.max_inner = args.max_inner;
    cfg.network_from = args.network_from;
    for c in &mut cfg.input_scales {
        *c *= args.input_scale;
    }
    cfg.saturation_features = args.saturation_features;
    cfg.acceptance_rollouts = args.acceptance_rollouts;
    cfg.along_trajectories = Some(args.along_trajectories).filter(|t| *t > 0.0);
    {
        use saddle_lab::policy_iteration::BellmanForm;
        cfg.bellman = if args.interval == 0.0 {
            BellmanForm::Pointwise
        } else if args.interval_only {
            BellmanForm::Interval {
                horizon: args.interval,
                step: args.interval_step,
            }
        } else {
            BellmanForm::Joint {
                horizon: args.interval,
                step: args.interval_step,
                weight: args.interval_weight,
            }
        };
    }
    for b in &mut cfg.game.input_bound {
        *b *= args.bound_scale;
    }
    cfg.kinematic_value = (args.kinematic_points > 0).then(|| KinematicFitConfig {
        widths: core::array::from_fn(|i| args.kinematic_widths[i]),
        points: args.kinematic_points,
        gate: args.kinematic_gate,
        unactuated_length: args
            .unactuated_value
            .then_some(cfg.envelope.half_widths()[0]),
        ..KinematicFitConfig::default()
    });
    cfg.game.position_cost = args
        .position_cost
        .as_ref()
        .map(|w| [w[0], w[1], w[2]])
        .filter(|w| w.iter().any(|c| c.is_finite()));
    let share = args.adversary_share;
    cfg.game.adversary_bound =
        Some(cfg.game.input_bound.map(|b| share * b)).filter(|d| d.iter().all(|v| v.is_finite()));
    cfg
}

pub fn run(args: &PretrainArgs) -> Result<(), Failure> {
    check_args(args)?;
    let plant = Plant::bebop2();
    let cfg = config(args, &plant);

    let started = std::time::Instant::now();
    let pb = bar(cfg.stages, "stages");
    let res = pretrain(&plant, &cfg, &mut |i, r| {
        pb.set_position(i as u64 + 1);
        pb.set_message(format!("box {:.3}: {}", r.fraction, r.status));
    })
    .map_err(|e| Failure::Input(anyhow!("{e}")))?;
    pb.finish_and_clear();
    let train_secs = started.elapsed().as_secs_f64();
    outln!(
        "pretrain: 12-{}-{} network, seed {}, {} stages, {} samples each ({train_secs:.1} s)",
        cfg.h1,
        cfg.h2,
        cfg.seed,
        cfg.stages,
        cfg.samples
    );
    for r in &res.stages {
        let f = |v: Option<f64>| v.map_or_else(|| "-".into(), |v| format!("{v:.3e}"));
        outln!(
            "  box {:.4}  {:<15} outer {}  change {}  bellman rms {}  hji median {}{}",
            r.fraction,
            r.status,
            r.outer_iterations,
            f(r.last_change),
            f(r.bellman_rms),
            f(r.hji_median),
            if r.accepted { "" } else { "  (rejected)" }
        );
    }
    outln!("  reached envelope fraction {:.4}", res.reached_fraction);
    let hover = cfg
        .game
        .hover_game(&plant)
        .map_err(|e| Failure::Input(anyhow!("{e}")))?;
    let onset = saturation_onset(&hover, &cfg.game.input_bound, &cfg.envelope);
    outln!(
        "  the GARE policy meets the bounds at envelope fraction: T {:.4}, τφ {:.4}, τθ {:.4}, \
         τψ {:.4}",
        onset[0],
        onset[1],
        onset[2],
        onset[3]
    );
    let kinematic = match cfg.kinematic_value {
        None => None,
        Some(k) => {
            let started = std::time::Instant::now();
            let pb = bar(k.points, "rollouts for the kinematic value term");
            let fit = fit_kinematic_value(&plant, &cfg, &res, &|i| pb.set_position(i as u64))
                .map_err(|e| Failure::Input(anyhow!("{e}")))?;
            pb.finish_and_clear();
            if let Some(f) = &fit {
                outln!(
                    "  kinematic value term: {} returns of {} points ({} did not return), \
                     critic in saturated coordinates plus the term against them: median \
                     {:.4}, worst {:.4} ({:.1} s)",
                    f.stats.rows,
                    k.points,
                    f.stats.diverged,
                    f.stats.median_error,
                    f.stats.worst_error,
                    started.elapsed().as_secs_f64()
                );
                if let Some(u) = &f.unactuated {
                    outln!(
                        "  unactuated value term in its place, on the same returns: median {:.4}, \
                         worst {:.4}",
                        u.stats.median_error,
                        u.stats.worst_error
                    );
                }
            }
            fit
        }
    };
    let file = CriticFile::from_pretrain(&cfg, &res, kinematic.as_ref());
    file.save(&args.out)
        .map_err(|e| Failure::Runtime(anyhow!("{e}")))?;
    outln!("  wrote {}", args.out.display());

    let p = res.gare_p.as_slice();
    outln!(
        "  Hessian at 0 vs 2P (GARE): relative error {:.4}",
        hessian_error(&res.basis, &res.weights, p)
    );
    let lin = linearised_pair(&res.basis, &res.weights, &hover);
    outln!(
        "  greedy pair at 0: gain vs GARE K relative error {:.4}, closed-loop abscissa {:.4} \
         (GARE pair {:.4})",
        lin.gain_error,
        lin.pair_abscissa,
        lin.gare_abscissa
    );
    if args.check_points > 0 {
        crate::value_check::check_and_report(
            &file,
            &CheckedCritic::of_file(&file),
            args.check_fraction,
            args.check_points,
            saddle_lab::paper::flight::VALUE_CHECK_LEVEL,
            &saddle_lab::pretrain::measure::RolloutSettings::default(),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{config, PretrainArgs};
    use clap::{Args, FromArgMatches};
    use saddle_lab::pretrain::PretrainConfig;
    use saddle_quad::dynamics::Plant;

    fn parsed(flags: &[&str]) -> PretrainArgs {
        let cmd = PretrainArgs::augment_args(clap::Command::new("pretrain"));
        let m = cmd.try_get_matches_from(flags).unwrap();
        PretrainArgs::from_arg_matches(&m).unwrap()
    }

    /// The commands the shipped files' docs give reproduce them: they ask for the library's
    /// recipes, which the reproduction tests run.
    #[test]
    fn the_documented_commands_ask_for_the_shipped_files_recipes() {
        let plant = Plant::bebop2();
        assert_eq!(
            config(&parsed(&["pretrain"]), &plant),
            PretrainConfig::default_for(&plant)
        );
        let huber = parsed(&[
            "pretrain",
            "--position-cost",
            "0.5,0.5,2.5",
            "--unactuated-value",
            "--kinematic-points",
            "2000",
        ]);
        assert_eq!(config(&huber, &plant), PretrainConfig::huber_for(&plant));
    }
}
