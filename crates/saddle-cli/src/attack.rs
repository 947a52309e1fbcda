//! `saddle attack FILE [--budget N] [--seed S] [--energy E] [--out DIR]`: the linear bound
//! and the nonlinear attack search on one scenario (`saddle_lab::attack`).

use std::path::PathBuf;

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use saddle_lab::attack::{self, AttackConfig, AttackError};
use saddle_lab::perturb::Signal;
use saddle_lab::scenario::fly::{FlyError, Prepared};

use crate::Failure;

/// Arguments of `saddle attack`.
#[derive(Debug, clap::Args)]
pub struct AttackArgs {
    /// The scenario file (TOML), or the name of a shipped one (see `saddle scenarios`).
    pub file: String,
    /// Flights the search may fly, the start included.
    #[arg(long, default_value_t = AttackConfig::default().budget)]
    pub budget: usize,
    /// Seed of the search.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Energy ∫|u_a|² dt of every attack.
    #[arg(long, default_value_t = AttackConfig::default().energy)]
    pub energy: f64,
    /// Attack window, s (the flight adds a tail of half as long, attack 0).
    #[arg(long, default_value_t = AttackConfig::default().window)]
    pub window: f64,
    /// Threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Output folder (default `./out/<name>_attack`): `attack.toml` (the best attack as a
    /// scenario, `saddle run` replays it) and `attack.json`.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn input(e: impl Into<anyhow::Error>) -> Failure {
    Failure::Input(e.into())
}

fn fly_failure(e: FlyError) -> Failure {
    match e {
        FlyError::Input(e) => input(e),
        other => Failure::Runtime(anyhow!(other)),
    }
}

/// Runs `saddle attack`.
pub fn run(args: &AttackArgs) -> Result<(), Failure> {
    let path = saddle_lab::scenario::resolve(&args.file);
    let s = crate::run::load(&args.file)?;
    let cfg = AttackConfig {
        budget: args.budget,
        seed: args.seed,
        energy: args.energy,
        window: args.window,
        tail: 0.5 * args.window,
        ..AttackConfig::default()
    };
    // The fields are the flags' names (`--budget`, `--energy`, `--window`).
    cfg.validate()
        .map_err(|e| input(anyhow!("--{}: {}", e.field, e.problem)))?;
    let source = std::fs::canonicalize(&path)
        .unwrap_or(path.clone())
        .display()
        .to_string();
    let a = attack::attacked_scenario(&s, &cfg, &source).map_err(input)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&a.name));
    let _lock = crate::run::writable_out(&out)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
        .map_err(|e| Failure::Runtime(anyhow!("thread pool: {e}")))?;
    let prepared = Prepared::new(&a).map_err(fly_failure)?;
    let bound = pool.install(|| attack::hover_bound(&s, &a, &prepared, &source));
    let (linear, how) = match bound {
        Ok((h, how)) => (Some(h), Some(how)),
        Err(e) => {
            eprintln!("warning: no linear bound: {e}");
            (None, None)
        }
    };
    let bar = ProgressBar::with_draw_target(Some(cfg.budget as u64), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} flights, {elapsed} elapsed, ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // The hover loops' peak (0.82 rad/s on the Bebop 2) when this loop has no bound.
    let fallback = 0.82;
    let result = pool.install(|| {
        attack::search(&prepared, linear.as_ref(), fallback, &cfg, &|d, _| {
            bar.set_position(d as u64)
        })
    });
    bar.finish_and_clear();
    let outcome = result.map_err(|e| match e {
        AttackError::Config(e) => input(anyhow!("{e}")),
        AttackError::Scenario(e) => input(e),
        AttackError::Fly(e) => fly_failure(e),
    })?;

    // The best attack as a scenario: the attacked flight with the attack as its signal.
    let mut doc = a.document.clone();
    let signal = Signal::PiecewiseConstant {
        period: a.sim.control_period,
        start: 0.0,
        values: outcome.best_rows.clone(),
    };
    let sig = toml::Value::try_from(&signal).map_err(|e| Failure::Runtime(anyhow!(e)))?;
    saddle_lab::scenario::set_path(&mut doc, "adversary.signals", toml::Value::Array(vec![sig]))
        .map_err(|e| Failure::Runtime(anyhow!(e)))?;
    let text = format!(
        "# The worst attack `saddle attack` found on {} (budget {}, seed {}, energy {}).\n{}",
        s.origin,
        cfg.budget,
        cfg.seed,
        cfg.energy,
        toml::to_string(&doc).map_err(|e| Failure::Runtime(anyhow!(e)))?
    );
    let write = |name: &str, bytes: &[u8]| {
        saddle_lab::output::write_atomic(&out.join(name), bytes)
            .map_err(|e| Failure::Runtime(anyhow!("{}: {e}", out.join(name).display())))
    };
    write("attack.toml", text.as_bytes())?;
    let record = attack::AttackRecord {
        scenario: &s.origin,
        controller: saddle_lab::paper::controller_name(&s.controller),
        gamma: s.controller.gamma,
        linear_bound_source: how,
        outcome: &outcome,
    };
    write(
        "attack.json",
        record
            .to_json()
            .map_err(|e| Failure::Runtime(anyhow!(e)))?
            .as_bytes(),
    )?;
    match (&outcome.linear, how) {
        (Some(l), Some(how)) => outln!(
            "linear bound ({}): {:.4} at {:.3} rad/s, direction {:?}",
            how.as_str(),
            l.gain,
            l.frequency,
            l.direction
        ),
        _ => outln!("linear bound: none for this loop (see the warning above)"),
    }
    if let Some((p, e)) = &outcome.pulse {
        outln!(
            "best pulse: {:+.4} on channel {} for {} s, gain {:.4}{}",
            p.amplitude,
            p.channel + 1,
            p.duration,
            e.gain,
            match e.diverged_at_s {
                Some(t) => format!(" (diverged at {t} s)"),
                None => String::new(),
            }
        );
    }
    outln!(
        "empirical gain (lower bound, {} flights): sinusoids start {:.4} -> best {:.4}; overall best {:.4}{}; γ = {}",
        outcome.evaluations,
        outcome.start.gain,
        outcome.sinusoid_best.gain,
        outcome.best.gain,
        match outcome.best.diverged_at_s {
            Some(t) => format!(" (the loop diverged at {t} s)"),
            None => String::new(),
        },
        s.controller.gamma
    );
    outln!("wrote {}/attack.toml and attack.json", out.display());
    Ok(())
}
