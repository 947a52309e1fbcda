//! Checks of command-line values: `--max-memory` and `--max-time`, the resource limits a
//! request is checked against before anything is allocated or flown
//! (`saddle_lab::resources`), and the numeric flags, through the workspace's field checks.

use anyhow::anyhow;
use saddle_lab::resources::{self, Estimate, Limits};

use crate::Failure;

/// The resource limits of a command.
#[derive(Debug, Clone, clap::Args)]
pub struct LimitArgs {
    /// Largest estimated memory the command may take (e.g. 16GiB, 500MB); a file that asks
    /// for more is refused before anything is allocated.
    #[arg(long, value_name = "SIZE", default_value = "8GiB", value_parser = resources::parse_bytes)]
    pub max_memory: u64,
    /// Largest estimated wall time (e.g. 90s, 30min, 48h, 7d, or inf); a file that asks for
    /// more is refused before anything runs.
    #[arg(long, value_name = "DURATION", default_value = "24h", value_parser = resources::parse_duration)]
    pub max_time: f64,
}

impl LimitArgs {
    /// The limits.
    pub fn limits(&self) -> Limits {
        Limits {
            memory: self.max_memory,
            time: self.max_time,
        }
    }

    /// `estimate` within the limits, or an input error (exit 2) naming `origin`'s key.
    pub fn check(&self, origin: &str, estimate: &Estimate) -> Result<(), Failure> {
        estimate
            .check(&self.limits())
            .map_err(|e| Failure::Input(anyhow!("{origin}: {e}")))
    }
}

/// `v` if it is finite and positive (a normal number), else an input error naming `flag`.
pub fn positive(flag: &'static str, v: f64) -> Result<f64, Failure> {
    saddle_core::check::positive(flag, v)
        .map_err(|e| Failure::Input(anyhow!("{flag} {}", e.problem)))
}

/// `v` if it is finite and `>= 0`, else an input error naming `flag`.
pub fn non_negative(flag: &'static str, v: f64) -> Result<f64, Failure> {
    saddle_core::check::non_negative(flag, v)
        .map_err(|e| Failure::Input(anyhow!("{flag} {}", e.problem)))
}
