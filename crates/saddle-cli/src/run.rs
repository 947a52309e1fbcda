//! `saddle run FILE [--out DIR]` and `saddle scenarios [--defaults]`.

use std::path::PathBuf;

use anyhow::anyhow;
use saddle_lab::scenario::{self, fly::FlyError};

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
}

/// Arguments of `saddle scenarios`.
#[derive(Debug, clap::Args)]
pub struct ScenariosArgs {
    /// Print every scenario key with its default and meaning instead.
    #[arg(long)]
    pub defaults: bool,
}

/// A file path, or a shipped scenario's name (`hover-hinf` for `scenarios/hover-hinf.toml`,
/// `paper/main` for `scenarios/paper/main.toml`).
pub(crate) fn resolve(file: &str) -> PathBuf {
    let p = PathBuf::from(file);
    if p.is_file() || file.ends_with(".toml") {
        return p;
    }
    let shipped = scenario::shipped_dir().join(format!("{file}.toml"));
    if shipped.is_file() {
        shipped
    } else {
        p
    }
}

pub(crate) fn load(file: &str) -> Result<scenario::Scenario, Failure> {
    scenario::load(resolve(file)).map_err(|e| Failure::Input(anyhow!(e)))
}

/// `saddle run`.
pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let mut s = load(&args.file)?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Failure::Input(anyhow!(
                "--duration must be a positive number of seconds, got {d}"
            )));
        }
        s = s.with_duration(d).map_err(|e| Failure::Input(anyhow!(e)))?;
    }
    if let Some(w) = &s.sweep {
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
    let flight = scenario::fly::fly(&s, Some(&out.join("logs"))).map_err(|e| match e {
        FlyError::Input(e) => Failure::Input(anyhow!(e)),
        other => Failure::Runtime(anyhow!(other)),
    })?;
    let status = if flight.result.status.diverged() {
        "diverged"
    } else {
        "completed"
    };
    let m = &flight.metrics;
    let json = serde_json::json!({
        "name": s.name,
        "scenario": s.origin,
        "controller": flight.result.controller,
        "seed": s.seed,
        "status": status,
        "diagnostic": flight.diagnostic(),
        "metrics": m,
        "learner": flight.stack.map(|st| serde_json::json!({
            "held_updates": st.held_updates,
            "rejected_targets": st.rejected_targets,
            "stack_len": st.len,
            "stack_rank": st.rank,
            "stack_condition": st.condition,
        })),
        "log": flight.log_path.as_ref().map(|p| p.display().to_string()),
    });
    std::fs::create_dir_all(&out)
        .and_then(|_| {
            std::fs::write(
                out.join("result.json"),
                serde_json::to_string_pretty(&json).unwrap_or_default() + "\n",
            )
        })
        .map_err(|e| Failure::Runtime(anyhow!("{}: {e}", out.display())))?;
    println!(
        "{}: {status} ({} s simulated in {:.2} s wall); RMS position error {:.4} m, max tilt {:.2} deg",
        s.name, m.sim_time_s, m.wall_time_s, m.rms_position_error_m, m.max_tilt_deg
    );
    if status == "diverged" {
        println!("  {}", flight.diagnostic());
    }
    println!("  wrote {}", out.display());
    Ok(())
}

/// `saddle scenarios`.
pub fn scenarios(args: &ScenariosArgs) -> Result<(), Failure> {
    if args.defaults {
        print!("{}", scenario::DEFAULTS_TOML);
        return Ok(());
    }
    let dir = scenario::shipped_dir();
    let files =
        scenario::shipped().map_err(|e| Failure::Runtime(anyhow!("{}: {e}", dir.display())))?;
    println!("shipped scenarios in {}:", dir.display());
    for f in files {
        let stem = scenario::shipped_name(&f);
        match scenario::load(&f) {
            Ok(s) => {
                let runs = s.sweep.as_ref().map_or(1, |w| w.len());
                let mut kind = if runs > 1 {
                    format!("sweep of {runs} runs")
                } else {
                    format!("{:?}", s.controller.kind).to_lowercase()
                };
                if let Some(a) = &s.controller.after {
                    kind = format!("{kind} after {}", a.trim_end_matches(".toml"));
                }
                println!("  {stem:<28} {kind:<18} {}", s.description);
            }
            Err(e) => println!("  {stem:<28} INVALID: {e}"),
        }
    }
    Ok(())
}
