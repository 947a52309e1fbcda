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
}

/// Arguments of `saddle scenarios`.
#[derive(Debug, clap::Args)]
pub struct ScenariosArgs {
    /// Print every scenario key with its default and meaning instead.
    #[arg(long)]
    pub defaults: bool,
}

/// A file path, or a shipped scenario's name (`paper-main` for `scenarios/paper-main.toml`).
pub(crate) fn resolve(file: &str) -> PathBuf {
    let p = PathBuf::from(file);
    if p.is_file() || file.ends_with(".toml") || file.contains('/') {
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
    let s = load(&args.file)?;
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
        let stem = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        match scenario::load(&f) {
            Ok(s) => {
                let runs = s.sweep.as_ref().map_or(1, |w| w.len());
                let kind = if runs > 1 {
                    format!("sweep of {runs} runs")
                } else {
                    format!("{:?}", s.controller.kind).to_lowercase()
                };
                println!("  {stem:<28} {kind:<18} {}", s.description);
            }
            Err(e) => println!("  {stem:<28} INVALID: {e}"),
        }
    }
    Ok(())
}
