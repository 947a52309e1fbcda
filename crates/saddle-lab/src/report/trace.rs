//! The plain data model the figures and tables are drawn from: one [`Trace`] per run.
//!
//! A trace holds the time series of one simulation at the log rate (≥ 100 Hz), in the
//! conventions of DESIGN.md §2: rigid state `[X; V]` with `X = [x, y, z, ψ, θ, φ]` (NED, rad)
//! and `V = [v, Ω]`, operator deviation `u_o = u − u_d` (eq. 13) and applied adversary `u_a`,
//! and the running integrals of eq. (62): `∫ Q(e) + R_s(u_o) dt` and `∫ |u_a|² dt`. It knows
//! nothing of the simulation loop, so figures and reports can be tested on synthetic data and
//! fed from any log (the `sim` loop, a CSV file, a flight log).

use crate::report::{ReportError, TraceProblem};

/// Number of rigid-body states `[X; V]`.
pub const N_STATE: usize = 12;
/// Number of operator (and actuator-matched adversary) channels.
pub const N_INPUT: usize = 4;

/// Time series of one run, sample `k` of every column taken at `t[k]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Run name (file stem of its log, key in `summary.json`).
    pub name: String,
    /// Legend label in figures.
    pub label: String,
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// True rigid state `[X; V]` (12).
    pub x: Vec<[f64; N_STATE]>,
    /// Desired rigid state `[X_d; V_d]` (12).
    pub x_d: Vec<[f64; N_STATE]>,
    /// Operator deviation `u_o = u − u_d` (4).
    pub u_o: Vec<[f64; N_INPUT]>,
    /// Adversary input applied to the plant (4; zeros when none).
    pub u_a: Vec<[f64; N_INPUT]>,
    /// Running `∫₀ᵗ Q(e) + R_s(u_o) dτ` (eq. 62, left side).
    pub cost: Vec<f64>,
    /// Running `∫₀ᵗ |u_a|² dτ` (eq. 62, right side without γ²).
    pub adversary_energy: Vec<f64>,
    /// The controller's value estimate `V̂` at each sample (eq. 30; `NaN` where it reported
    /// none), or empty for a controller without one. The storage of the L2-gain inequality
    /// ([`crate::report::dissipation`]).
    pub value: Vec<f64>,
}

impl Trace {
    /// An empty trace named `name`, labelled `label`.
    pub fn new(name: impl Into<String>, label: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            label: label.into(),
            ..Self::default()
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the trace has no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Appends one sample.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        t: f64,
        x: [f64; N_STATE],
        x_d: [f64; N_STATE],
        u_o: [f64; N_INPUT],
        u_a: [f64; N_INPUT],
        cost: f64,
        adversary_energy: f64,
    ) {
        self.t.push(t);
        self.x.push(x);
        self.x_d.push(x_d);
        self.u_o.push(u_o);
        self.u_a.push(u_a);
        self.cost.push(cost);
        self.adversary_energy.push(adversary_energy);
    }

    /// Checks that every column has one entry per time and that times increase, so a figure
    /// never indexes out of range or draws a line backwards.
    pub fn validate(&self) -> Result<(), ReportError> {
        let n = self.t.len();
        let cols = [
            ("x", self.x.len()),
            ("x_d", self.x_d.len()),
            ("u_o", self.u_o.len()),
            ("u_a", self.u_a.len()),
            ("cost", self.cost.len()),
            ("adversary_energy", self.adversary_energy.len()),
        ];
        // `value` is optional (empty for a controller without a value estimate).
        let value = (!self.value.is_empty()).then_some(("value", self.value.len()));
        for (field, len) in cols.into_iter().chain(value) {
            if len != n {
                return Err(ReportError::Trace {
                    run: self.name.clone(),
                    source: TraceProblem::ColumnLength { field, len, n },
                });
            }
        }
        if let Some(k) = self
            .t
            .windows(2)
            .position(|w| w[1].partial_cmp(&w[0]) != Some(core::cmp::Ordering::Greater))
        {
            return Err(ReportError::Trace {
                run: self.name.clone(),
                source: TraceProblem::TimeNotIncreasing(k + 1),
            });
        }
        Ok(())
    }

    /// Tracking error `e = [X − X_d; V − V_d]` at sample `k` (eq. 12), yaw wrapped to (−π, π].
    pub fn error(&self, k: usize) -> [f64; N_STATE] {
        let mut e = [0.0; N_STATE];
        for (i, ei) in e.iter_mut().enumerate() {
            *ei = self.x[k][i] - self.x_d[k][i];
        }
        e[3] = saddle_quad::control::wrap_angle(e[3]);
        e
    }

    /// Tilt at sample `k`, rad: the larger of |θ| and |φ| (the 40° limit applies to each).
    pub fn tilt(&self, k: usize) -> f64 {
        self.x[k][4].abs().max(self.x[k][5].abs())
    }

    /// Euclidean position error `|ξ − ξ_d|` at sample `k`, m.
    pub fn position_error_norm(&self, k: usize) -> f64 {
        let e = self.error(k);
        (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
    }

    /// Running attenuation ratio `∫ Q + R_s / ∫ |u_a|²` at sample `k` (Fig. 14, eq. 62), or
    /// `None` while the adversary has injected no energy yet (the ratio is undefined there).
    pub fn running_attenuation(&self, k: usize) -> Option<f64> {
        let den = self.adversary_energy[k];
        (den > 0.0).then(|| self.cost[k] / den)
    }
}

/// Position-error statistics over a final window of a trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowStats {
    /// RMS of `|ξ − ξ_d|` over the window (trapezoidal in time), m.
    pub rms: f64,
    /// Maximum of `|ξ − ξ_d|` over the window, m.
    pub max: f64,
    /// Start of the window actually used, s (the trace start if it is shorter).
    pub from: f64,
}

/// RMS and maximum position error over the last `window` seconds of `trace`.
///
/// The RMS is `sqrt(∫ |e_ξ|² dt / T)` by the trapezoidal rule, so it does not depend on the log
/// rate; `None` for a trace with fewer than two samples in the window.
pub fn position_error_stats(trace: &Trace, window: f64) -> Option<WindowStats> {
    let end = *trace.t.last()?;
    let from = end - window;
    let first = trace.t.iter().position(|&t| t >= from)?;
    let mut max = 0.0_f64;
    let mut integral = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    for k in first..trace.len() {
        let e = trace.position_error_norm(k);
        max = max.max(e);
        let e2 = e * e;
        if let Some((tp, e2p)) = prev {
            integral += 0.5 * (e2 + e2p) * (trace.t[k] - tp);
        }
        prev = Some((trace.t[k], e2));
    }
    let span = end - trace.t[first];
    (span > 0.0).then(|| WindowStats {
        rms: (integral / span).sqrt(),
        max,
        from: trace.t[first],
    })
}

/// Largest tilt over the whole trace, degrees.
pub fn max_tilt_deg(trace: &Trace) -> f64 {
    (0..trace.len())
        .map(|k| trace.tilt(k))
        .fold(0.0, f64::max)
        .to_degrees()
}

/// Returns at most `max_points` sample indices spread evenly over the trace, always including
/// the last, so figures of long logs stay light without changing their shape at print size.
pub fn decimate(len: usize, max_points: usize) -> Vec<usize> {
    if len == 0 {
        return Vec::new();
    }
    let step = len.div_ceil(max_points.max(2));
    let mut idx: Vec<usize> = (0..len).step_by(step.max(1)).collect();
    if idx.last() != Some(&(len - 1)) {
        idx.push(len - 1);
    }
    idx
}
