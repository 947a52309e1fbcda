//! `saddle run FILE [--out DIR]` and `saddle scenarios [--defaults]`.

use std::path::PathBuf;

use anyhow::anyhow;
use saddle_lab::scenario::fly::{fly_with, Flight, FlightStatus, FlyError, FlyOptions, RunResult};
use saddle_lab::scenario::{self};
use saddle_lab::sweep::{FolderLock, LockError};
use saddle_quad::controllers::learned::Learning;

use crate::Failure;

/// Arguments of `saddle run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The scenario file (TOML), or the name of a shipped one (see `saddle scenarios`).
    pub file: String,
    /// Output folder (default `./out/<name>`): `logs/<name>.csv` and `result.json`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Simulated time, s, instead of the file's `sim.duration` (the metrics window becomes
    /// min(file's window, duration / 2), as `saddle paper --duration` does). A file that
    /// continues another (`controller.after`) gets it alone; the earlier one flies as written.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Also fly `--baseline` the same way, both timing the loop's parts, and print where the
    /// wall time went, with the ratio of the two wall times.
    #[arg(long)]
    pub timing: bool,
    /// The scenario `--timing` compares with (file or shipped name).
    #[arg(long, default_value = "paper/cmp_lqr", requires = "timing")]
    pub baseline: String,
    /// With `--timing`: fly the pair this many times (1-1000), alternating, and print the
    /// median and the best of each one's real-time factor and of the ratio, so that a
    /// shared, noisy machine still gives a figure (the budget table is the first pair's;
    /// every pair writes its logs, the same bits, since the logging is part of the loop).
    #[arg(long, default_value_t = 1, requires = "timing")]
    pub repeat: usize,
    #[command(flatten)]
    pub limits: crate::limits::LimitArgs,
}

/// Most timed pairs `--repeat` flies.
const MAX_REPEAT: usize = 1000;

/// Arguments of `saddle scenarios`.
#[derive(Debug, clap::Args)]
pub struct ScenariosArgs {
    /// Print every scenario key with its default and meaning instead.
    #[arg(long)]
    pub defaults: bool,
}

pub(crate) fn load(file: &str) -> Result<scenario::Scenario, Failure> {
    scenario::load(scenario::resolve(file)).map_err(|e| Failure::Input(anyhow!(e)))
}

/// Loads `file` with the `--duration` override.
fn load_for_run(file: &str, duration: Option<f64>) -> Result<scenario::Scenario, Failure> {
    let mut s = load(file)?;
    if let Some(d) = duration {
        crate::limits::positive("--duration", d)?;
        s = s.with_duration(d).map_err(|e| Failure::Input(anyhow!(e)))?;
    }
    Ok(s)
}

/// Claims `--out` for this process and checks that it is usable, before anything flies
/// (exit 2 otherwise; `saddle_lab::sweep::command::writable_out`). The lock lasts as long as
/// the value returned.
pub(crate) fn writable_out(out: &std::path::Path) -> Result<FolderLock, Failure> {
    saddle_lab::sweep::command::writable_out(out, &crate::sweep::Stderr)
        .map_err(crate::sweep::failure)
}

/// Takes the lock of `out` in this process's name (its pid and command line), warning when
/// the file system has no locks.
pub(crate) fn claim_out(out: &std::path::Path) -> Result<FolderLock, LockError> {
    let lock = saddle_lab::sweep::command::claim(out)?;
    if let Some(e) = lock.unsupported() {
        eprintln!(
            "warning: {}: cannot lock the folder ({e}); another writer into it would not be \
             refused",
            out.display()
        );
    }
    Ok(lock)
}

fn fly_failure(e: FlyError) -> Failure {
    match e {
        FlyError::Input(e) => Failure::Input(anyhow!(e)),
        other => Failure::Runtime(anyhow!(other)),
    }
}

/// `saddle run`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    if !(1..=MAX_REPEAT).contains(&args.repeat) {
        return Err(Failure::Input(anyhow!(
            "--repeat must be 1 to {MAX_REPEAT}, got {}",
            args.repeat
        )));
    }
    let s = load_for_run(&args.file, args.duration)?;
    let baseline = if args.timing {
        Some(load_for_run(&args.baseline, args.duration)?)
    } else {
        None
    };
    // Every pair `--repeat` flies counts against `--max-time`, one at a time.
    let flights: Vec<&scenario::Scenario> = (0..args.repeat)
        .flat_map(|_| std::iter::once(&s).chain(&baseline))
        .collect();
    let mut estimate = saddle_lab::resources::flights(&flights, 1, "sim.duration");
    if flights.len() > 1 {
        // `saddle run` flies them one after another (no --shard here).
        estimate.time.detail = format!(
            "{} timed pair{} of {} and {}, one flight after another",
            args.repeat,
            if args.repeat == 1 { "" } else { "s" },
            s.name,
            baseline.as_ref().map_or("", |b| b.name.as_str())
        );
    }
    args.limits.check(&s.origin, &estimate)?;
    let sweep = saddle_lab::sweep::SweepSpec::of(&s).map_err(|e| Failure::Input(anyhow!(e)))?;
    if let Some(w) = &sweep {
        eprintln!(
            "note: {} has a [sweep] of {} runs; `saddle run` flies the base scenario only (use `saddle sweep`)",
            s.origin,
            w.len()
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&s.name));
    let _lock = writable_out(&out)?;
    let opts = FlyOptions {
        timing: args.timing,
    };
    let flight = fly_with(&s, Some(&out.join("logs")), opts).map_err(fly_failure)?;
    let result = RunResult::new(&s, &flight);
    let status = result.status;
    let m = &result.metrics;
    std::fs::create_dir_all(&out)
        .and_then(|_| {
            saddle_lab::output::write_atomic(&out.join("result.json"), result.to_json().as_bytes())
        })
        .map_err(|e| Failure::Runtime(anyhow!("{}: {e}", out.display())))?;
    // A learned flight that did not learn says so beside its status.
    let learning = match flight.stack.map(|st| st.learning()) {
        Some(Learning::NotLearned {
            held,
            rejected,
            targets,
            held_at_end,
        }) => format!(
            ", not learned ({held} held and {rejected} rejected of {targets} targets{})",
            if held_at_end {
                "; critic held at the end"
            } else {
                ""
            }
        ),
        _ => String::new(),
    };
    outln!(
        "{}: {}{learning} ({} s simulated in {:.2} s wall); RMS position error {:.4} m, max tilt {:.2} deg",
        s.name,
        status.as_str(),
        // Periods times the control period, to the microsecond (7.664, not 7.664000000000001).
        (m.sim_time_s * 1e6).round() / 1e6,
        m.wall_time_s,
        m.rms_position_error_m,
        m.max_tilt_deg
    );
    if let (Some(onset), Some(rms), Some(max)) =
        (m.fault_time_s, m.rms_after_fault_m, m.max_after_fault_m)
    {
        outln!("  after the fault at {onset} s: RMS position error {rms:.4} m, max {max:.4} m");
    }
    if matches!(status, FlightStatus::Diverged | FlightStatus::Crashed) {
        outln!("  {}", result.diagnostic);
    }
    outln!("  wrote {}", out.display());
    if let Some(b) = baseline {
        let other = fly_with(&b, Some(&out.join("logs")), opts).map_err(fly_failure)?;
        print_timing(&[(&s.name, &flight), (&b.name, &other)]);
        if args.repeat > 1 {
            let mut pairs = vec![pair_of(&flight, &other)];
            for _ in 1..args.repeat {
                // Logged like the first pair (the logging is part of the loop timed); the
                // logs are the same bits, so writing them again changes nothing.
                let a = fly_with(&s, Some(&out.join("logs")), opts).map_err(fly_failure)?;
                let c = fly_with(&b, Some(&out.join("logs")), opts).map_err(fly_failure)?;
                pairs.push(pair_of(&a, &c));
            }
            print_repeats(&s.name, &b.name, &pairs);
        }
    }
    Ok(())
}

/// The budget of each flight side by side, and the ratio of the first wall time to the
/// second.
fn print_timing(flights: &[(&str, &Flight)]) {
    let timings: Vec<_> = flights
        .iter()
        .filter_map(|(name, f)| f.result.timing.as_ref().map(|t| (*name, f, t)))
        .collect();
    let Some((_, _, first)) = timings.first() else {
        return;
    };
    outln!("\nwall time by part (s, share of the loop), one thread:");
    out!("{:<56}", "");
    for (name, _, _) in &timings {
        out!("{name:>24}");
    }
    outln!();
    let budgets: Vec<_> = timings.iter().map(|(_, _, t)| t.budget()).collect();
    for (i, (line, _)) in first.budget().iter().enumerate() {
        out!("{line:<56}");
        for ((_, _, t), budget) in timings.iter().zip(&budgets) {
            let v = budget[i].1;
            out!("{:>14.4} {:>7.1} %", v, 100.0 * v / t.total());
        }
        outln!();
    }
    out!("{:<56}", "loop total");
    for (_, _, t) in &timings {
        out!("{:>14.4} {:>9}", t.total(), "");
    }
    outln!();
    out!("{:<56}", "real-time factor");
    for (_, f, t) in &timings {
        out!("{:>13.0}x {:>9}", f.result.stats.sim_time / t.total(), "");
    }
    outln!();
    out!("{:<56}", "controller calls: policy / offer / target");
    for (_, _, t) in &timings {
        out!(
            "{:>24}",
            format!(
                "{} / {} / {}",
                t.policy_calls, t.offer_calls, t.target_calls
            )
        );
    }
    outln!();
    out!(
        "{:<56}",
        "least-squares targets: factored / by CG (mean steps)"
    );
    for (_, f, _) in &timings {
        let cell = f.stack.map_or_else(
            || "-".to_string(),
            |st| {
                let steps = st.ls.steps as f64 / st.ls.iterative.max(1) as f64;
                format!(
                    "{} / {} ({steps:.1})",
                    st.ls.factorisations, st.ls.iterative
                )
            },
        );
        out!("{cell:>24}");
    }
    outln!();
    if let [(a, _, ta), (b, _, tb), ..] = timings.as_slice() {
        outln!("{a} / {b} wall time: {:.2}", ta.total() / tb.total());
    }
}

/// One timed pair: each flight's real-time factor (simulated over loop wall time) and the
/// ratio of the loop wall times, as [`print_timing`]'s last line.
fn pair_of(a: &Flight, b: &Flight) -> [f64; 3] {
    let total = |f: &Flight| f.result.timing.as_ref().map_or(f64::NAN, |t| t.total());
    let (ta, tb) = (total(a), total(b));
    [
        a.result.stats.sim_time / ta,
        b.result.stats.sim_time / tb,
        ta / tb,
    ]
}

/// `(median, smallest, largest)` of the finite values of `v` (NaN when there are none).
fn summary(v: impl Iterator<Item = f64>) -> (f64, f64, f64) {
    let mut v: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let k = v.len();
    let median = if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    };
    (median, v[0], v[k - 1])
}

/// The repeated pairs: the median and the best of each real-time factor and of the ratio
/// (the best: the largest factor, the smallest ratio; on a shared machine other load only
/// ever slows a flight down).
fn print_repeats(a: &str, b: &str, pairs: &[[f64; 3]]) {
    let (ma, _, ba) = summary(pairs.iter().map(|p| p[0]));
    let (mb, _, bb) = summary(pairs.iter().map(|p| p[1]));
    let (mr, br, wr) = summary(pairs.iter().map(|p| p[2]));
    outln!(
        "over {} alternating pairs: {a} {ma:.0}x real time (median; best {ba:.0}x), {b} {mb:.0}x \
         (best {bb:.0}x); {a} / {b} wall time {mr:.2} (median; {br:.2}-{wr:.2})",
        pairs.len()
    );
}

/// `saddle scenarios`.
pub fn scenarios(args: &ScenariosArgs) -> Result<(), Failure> {
    if args.defaults {
        out!("{}", scenario::DEFAULTS_TOML);
        return Ok(());
    }
    let dir = scenario::shipped_dir();
    let files =
        scenario::shipped().map_err(|e| Failure::Runtime(anyhow!("{}: {e}", dir.display())))?;
    outln!("shipped scenarios in {}:", dir.display());
    for f in files {
        let stem = scenario::shipped_name(&f);
        match scenario::load(&f) {
            Ok(s) => {
                let runs = match saddle_lab::sweep::SweepSpec::of(&s) {
                    Ok(w) => w.map_or(1, |w| w.len()),
                    Err(e) => {
                        outln!("  {stem:<28} INVALID: {e}");
                        continue;
                    }
                };
                let mut kind = if runs > 1 {
                    format!("sweep of {runs} runs")
                } else {
                    format!("{:?}", s.controller.kind).to_lowercase()
                };
                if let Some(a) = &s.controller.after {
                    kind = format!("{kind} after {}", a.trim_end_matches(".toml"));
                }
                outln!("  {stem:<28} {kind:<18} {}", s.description);
            }
            Err(e) => outln!("  {stem:<28} INVALID: {e}"),
        }
    }
    Ok(())
}
