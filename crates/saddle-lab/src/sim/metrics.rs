//! Metrics of a run: position error over a final window, tilt, the
//! attenuation ratio of eq. (62) and the L2-gain slack, and timing.
//!
//! - `rms_position_error_m`, `max_position_error_m`: of `‖ξ - ξ_d‖` over the logged samples in
//!   the last `window` seconds of the run (the whole run if shorter);
//! - `max_tilt_deg`: over every control period;
//! - `attenuation_ratio = ∫ (Q(e) + R_s(u_o)) / ∫ ‖u_a‖²` (eq. 62 reads
//!   `∫ Q + R_s <= γ² ∫ ‖u_a‖²` from `e(0) = 0`), `None` without adversary energy;
//! - `l2_gain_slack = γ² ∫ ‖u_a‖² + V̂(e(0)) - ∫ (Q + R_s)` (the inequality with its
//!   initial-state term, eq. 60), `>= 0` where the controller is the saddle-point policy of
//!   its `V̂` (`crate::report::dissipation` checks it from the entry into that region);
//!   `None` when the controller reports no value;
//! - `sim_time_s`, `wall_time_s`, `real_time_factor = sim / wall`;
//! - for a run with faults, `fault_time_s` (the earliest onset) and `rms_after_fault_m`,
//!   `max_after_fault_m` over the samples from it to the end: a final window that starts
//!   before the fault dilutes it with the flight before, and one that ends before a divergence
//!   or crash cannot exist, so the fault's effect gets a figure of its own ([`Metrics::after_fault`]).

use serde::{Deserialize, Serialize};

use super::log::Log;
use super::SimResult;

/// The metrics of one run (the per-run fields of `summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// The run was stopped by a divergence check.
    pub diverged: bool,
    /// RMS position error over the window (m).
    pub rms_position_error_m: f64,
    /// Largest position error over the window (m).
    pub max_position_error_m: f64,
    /// The window actually used (s).
    pub window_s: f64,
    /// Largest tilt over the run (deg).
    pub max_tilt_deg: f64,
    /// `∫ Q(e) + R_s(u_o) dt`.
    pub cost_integral: f64,
    /// `∫ ‖u_a‖² dt`.
    pub ua_energy: f64,
    /// `cost_integral / ua_energy`.
    pub attenuation_ratio: Option<f64>,
    /// γ used for the slack.
    pub gamma: f64,
    /// `γ² ua_energy + V̂(e(0)) - cost_integral`.
    pub l2_gain_slack: Option<f64>,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Wall time of the loop (s).
    pub wall_time_s: f64,
    /// `sim_time_s / wall_time_s`.
    pub real_time_factor: f64,
    /// Earliest fault onset (s); absent for a run without faults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_time_s: Option<f64>,
    /// RMS position error from the fault onset to the end of the run (m); absent without
    /// faults or when the run stopped before the fault.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_after_fault_m: Option<f64>,
    /// Largest position error over the same samples (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_after_fault_m: Option<f64>,
}

/// `(rms, max, first t)` of the position error over the samples with `t >= from` (less 1e-9 s
/// for the rounding of `k Δ`), `None` when there is none.
fn position_error_from(log: &Log, from: f64) -> Option<(f64, f64, f64)> {
    let mut n = 0usize;
    let mut sum = 0.0;
    let mut max = 0.0_f64;
    let mut first = f64::INFINITY;
    for r in log.rows.iter().filter(|r| r.t >= from - 1e-9) {
        let e2 = r.error[0] * r.error[0] + r.error[1] * r.error[1] + r.error[2] * r.error[2];
        sum += e2;
        max = max.max(e2.sqrt());
        n += 1;
        first = first.min(r.t);
    }
    (n > 0).then(|| ((sum / n as f64).sqrt(), max, first))
}

/// `(rms, max, window used)` of the position error over the samples with
/// `t >= t_end - window`; NaNs for an empty log.
pub fn position_error(log: &Log, window: f64) -> (f64, f64, f64) {
    let Some(last) = log.rows.last() else {
        return (f64::NAN, f64::NAN, 0.0);
    };
    match position_error_from(log, last.t - window) {
        Some((rms, max, first)) => (rms, max, last.t - first),
        None => (f64::NAN, f64::NAN, 0.0),
    }
}

/// `cost / energy`, `None` when `energy` is not positive.
pub fn attenuation_ratio(cost: f64, energy: f64) -> Option<f64> {
    (energy > 0.0).then(|| cost / energy)
}

/// `γ² energy + v0 - cost`.
pub fn l2_gain_slack(gamma: f64, energy: f64, v0: f64, cost: f64) -> f64 {
    gamma * gamma * energy + v0 - cost
}

/// The running attenuation ratio `(t, ∫₀ᵗ Q + R_s / ∫₀ᵗ ‖u_a‖²)` at every sample with some
/// adversary energy (Fig. 14).
pub fn running_attenuation(log: &Log) -> Vec<(f64, f64)> {
    log.rows
        .iter()
        .filter_map(|r| attenuation_ratio(r.cost_integral, r.ua_energy).map(|a| (r.t, a)))
        .collect()
}

impl Metrics {
    /// The metrics of `result` over the last `window` seconds with attenuation level `gamma`.
    pub fn of(result: &SimResult, window: f64, gamma: f64) -> Self {
        let st = &result.stats;
        let (rms, max, w) = position_error(&result.log, window);
        Self {
            diverged: result.status.diverged(),
            rms_position_error_m: rms,
            max_position_error_m: max,
            window_s: w,
            max_tilt_deg: st.max_tilt.to_degrees(),
            cost_integral: st.cost_integral,
            ua_energy: st.ua_energy,
            attenuation_ratio: attenuation_ratio(st.cost_integral, st.ua_energy),
            gamma,
            l2_gain_slack: st
                .initial_value
                .map(|v0| l2_gain_slack(gamma, st.ua_energy, v0, st.cost_integral)),
            sim_time_s: st.sim_time,
            wall_time_s: st.wall_time,
            real_time_factor: if st.wall_time > 0.0 {
                st.sim_time / st.wall_time
            } else {
                f64::INFINITY
            },
            fault_time_s: None,
            rms_after_fault_m: None,
            max_after_fault_m: None,
        }
    }

    /// These metrics with the position error from the fault onset `onset` (s) to the end of
    /// `log`'s run: the fault's effect, undiluted by the flight before it.
    pub fn after_fault(mut self, log: &Log, onset: f64) -> Self {
        let after = position_error_from(log, onset);
        self.fault_time_s = Some(onset);
        self.rms_after_fault_m = after.map(|a| a.0);
        self.max_after_fault_m = after.map(|a| a.1);
        self
    }
}
