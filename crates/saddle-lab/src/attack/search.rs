//! The nonlinear attack search: the finite-energy `u_a` that maximises
//! `∫(Q + R_s) dt / ∫|u_a|² dt` on the full closed loop (saturations, tilt limit, the plant of
//! eqs 1-8), flown through the one simulation loop.
//!
//! The attacked flight ([`attacked_scenario`]) is the scenario's plant, reference, controller
//! and cost, started on the reference (`e(0) = 0`, as the attenuation test of eq. 62 without
//! its initial-state term), with no game adversary, no other perturbation, and the attack as
//! its one exogenous signal ([`Signal::PiecewiseConstant`], one row per control period), over
//! the attack window and a tail in which the attack is 0 and the response decays. A learned
//! controller continues its scenario (`controller.after`) frozen. The search is a scan of
//! rectangular pulses ([`pulses`]), then CMA-ES ([`super::cmaes`]) over [`Parametrisation`]
//! from the linear bound's worst sinusoid; the best of both is reported. The ratio it finds
//! is a lower bound on the loop's true L2 gain² (a finite search, a finite horizon, one
//! energy level).
//!
//! Why the pulses: smooth sums of sinusoids stay inside the rotors' authority, where a loop
//! without an input bound (the learned controller's default) cancels the attack and is
//! nearly linear, so its hover sinusoid is already within 1 % of the linear bound. A short
//! pulse of the same energy asks for more torque than the rotors can give (`√(E/d)`: 2.4 N m
//! in 0.05 s at `E = 0.3`), a regime the windowed sinusoids reach only with envelope widths
//! `e⁻⁶` below their start, out of a short search's reach.

use rayon::prelude::*;
use serde::Serialize;

use saddle_core::check::{positive, FieldError};

use super::cmaes::{minimize, CmaesOptions};
use super::linear::HinfNorm;
use super::param::Parametrisation;
use crate::perturb::Signal;
use crate::scenario::fly::{FlyError, Prepared};
use crate::scenario::{ControllerKind, Scenario, ScenarioError};

/// Settings of the search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AttackConfig {
    /// Flights the search may fly (the start included), `>= 1`.
    pub budget: usize,
    /// Seed of the search's sampling.
    pub seed: u64,
    /// Energy `∫|u_a|² dt` of every attack, `> 0` (N² s and N² m² s in the matched channels).
    pub energy: f64,
    /// Attack window `T_a` (s, > 0).
    pub window: f64,
    /// Tail after the window in which the attack is 0 (s, >= 0).
    pub tail: f64,
    /// Windowed sinusoids in the parametrisation, `>= 1`.
    pub components: usize,
    /// CMA-ES initial step σ₀ in the parametrisation's coordinates, `> 0`.
    pub sigma0: f64,
    /// CMA-ES population; `None`: its default `4 + ⌊3 ln n⌋`.
    pub population: Option<usize>,
    /// Fly the pulse scan ([`pulses`]) before CMA-ES (its flights count in the budget).
    pub pulse_scan: bool,
}

impl Default for AttackConfig {
    /// 200 flights of 20 s attack and 10 s tail at `E = 0.3`, three components, σ₀ = 0.5,
    /// the pulse scan on.
    /// The window holds about 2.6 periods of the hover loops' 0.82 rad/s peak; the energy is
    /// about that of the attenuation test's decaying sinusoid (0.31), so the two compare.
    fn default() -> Self {
        Self {
            budget: 200,
            seed: 0,
            energy: 0.3,
            window: 20.0,
            tail: 10.0,
            components: 3,
            sigma0: 0.5,
            population: None,
            pulse_scan: true,
        }
    }
}

impl AttackConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.budget == 0 {
            return Err(FieldError::invalid("budget", "must be at least 1"));
        }
        positive("energy", self.energy)?;
        positive("window", self.window)?;
        saddle_core::check::non_negative("tail", self.tail)?;
        if self.components == 0 {
            return Err(FieldError::invalid("components", "must be at least 1"));
        }
        positive("sigma0", self.sigma0)?;
        if self.population.is_some_and(|p| p < 2) {
            return Err(FieldError::invalid("population", "must be at least 2"));
        }
        Ok(())
    }
}

/// Why the search could not run.
#[derive(Debug, thiserror::Error)]
pub enum AttackError {
    /// A bad setting (exit code 2).
    #[error("attack.{0}")]
    Config(#[from] FieldError),
    /// The scenario cannot be attacked as asked (exit code 2).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Building or flying failed.
    #[error(transparent)]
    Fly(#[from] FlyError),
}

/// The attacked flight of `s` (module docs). `source` is the path a learned controller's
/// `controller.after` names (the file of `s`, as the attack file will be read from disk).
pub fn attacked_scenario(
    s: &Scenario,
    cfg: &AttackConfig,
    source: &str,
) -> Result<Scenario, ScenarioError> {
    let mut doc = s.document.clone();
    let mut adv = toml::Table::new();
    adv.insert("kind".into(), "none".into());
    if let Some(m) = s
        .document
        .get("adversary")
        .and_then(|a| a.get("map"))
        .cloned()
    {
        adv.insert("map".into(), m);
    }
    doc.insert("adversary".into(), toml::Value::Table(adv));
    doc.remove("perturbations");
    doc.remove("sweep");
    let duration = cfg.window + cfg.tail;
    let mut sim = doc
        .get("sim")
        .and_then(|v| v.as_table())
        .cloned()
        .unwrap_or_default();
    let mut initial = toml::Table::new();
    initial.insert("on_reference".into(), true.into());
    sim.insert("initial".into(), toml::Value::Table(initial));
    sim.insert("duration".into(), duration.into());
    sim.insert("metrics_window".into(), duration.into());
    doc.insert("sim".into(), toml::Value::Table(sim));
    if s.controller.kind == ControllerKind::Learned {
        crate::scenario::set_path(&mut doc, "controller.after", source.into())
            .map_err(|r| ScenarioError::invalid(&s.origin, "controller.after", r.to_string()))?;
        crate::scenario::set_path(&mut doc, "controller.freeze", true.into())
            .map_err(|r| ScenarioError::invalid(&s.origin, "controller.freeze", r.to_string()))?;
    }
    crate::scenario::from_table(doc, &s.origin, &format!("{}_attack", s.name))
}

/// One attacked flight.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// `∫(Q + R_s) dt` over the flight.
    pub cost: f64,
    /// `∫|u_a|² dt` applied.
    pub energy: f64,
    /// `cost / energy`.
    pub ratio: f64,
    /// `sqrt(ratio)`: the empirical gain.
    pub gain: f64,
    /// Largest tilt (degrees).
    pub max_tilt_deg: f64,
    /// Time (s) at which the flight diverged or crashed, if it did: the attack broke the loop.
    pub diverged_at_s: Option<f64>,
}

/// Clamps each sample of an attack into the game's admissible box
/// ([`Prepared::adversary_bound`]): the rows as the loop applies them (it clamps every
/// `u_a` into the same box, `PerturbConfig::channel_bound`), for reporting the attack
/// flown. The attenuation claim (eq. 62) is made for the adversaries the game admits, so the
/// search looks for the worst among them, and the energy that counts is the applied one.
/// Channels beyond the box's four (the force/torque map, unbounded) are left as they are.
pub fn admissible(prepared: &Prepared, rows: &mut [Vec<f64>]) {
    let bound = prepared.adversary_bound();
    for row in rows {
        for (v, b) in row.iter_mut().zip(bound) {
            *v = v.clamp(-b, b);
        }
    }
}

/// Flies the attack `rows` (one per control period from `t = 0`) on `prepared`; the loop
/// clamps them into the game's box ([`admissible`] gives them as applied).
pub fn evaluate(prepared: &Prepared, rows: Vec<Vec<f64>>) -> Result<Evaluation, FlyError> {
    let period = prepared.sim().config().control_period;
    let r = prepared.fly(vec![Signal::PiecewiseConstant {
        period,
        start: 0.0,
        values: rows,
    }])?;
    let ratio = r.stats.cost_integral / r.stats.ua_energy;
    Ok(Evaluation {
        cost: r.stats.cost_integral,
        energy: r.stats.ua_energy,
        ratio,
        gain: ratio.sqrt(),
        max_tilt_deg: r.stats.max_tilt.to_degrees(),
        // A crash ends the flight as a divergence does: the attack broke the loop.
        diverged_at_s: r.status.stopped_at(),
    })
}

/// What the search found for one controller.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AttackOutcome {
    /// The search's settings.
    pub config: AttackConfig,
    /// The hover bound the search started from (`None`: no bound for this loop, analytic or
    /// identified; the start is then `start_frequency` on the thrust channel).
    pub linear: Option<LinearBound>,
    /// Frequency of the starting sinusoid (rad/s).
    pub start_frequency: f64,
    /// The starting sinusoid's flight.
    pub start: Evaluation,
    /// The pulse scan's best pulse and flight (`None`: the scan was off).
    pub pulse: Option<(Pulse, Evaluation)>,
    /// The best flight of CMA-ES over the sinusoids (the start included).
    pub sinusoid_best: Evaluation,
    /// The best flight found, pulses and sinusoids together.
    pub best: Evaluation,
    /// Flights flown.
    pub evaluations: usize,
    /// Best gain of the sinusoids after each CMA-ES generation (the start first).
    pub history: Vec<f64>,
    /// The best attack, one row per control period (the replayable signal's values).
    #[serde(skip)]
    pub best_rows: Vec<Vec<f64>>,
}

/// The linear bound as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LinearBound {
    /// `‖G‖∞` of the hover-linearised loop.
    pub gain: f64,
    /// Peak frequency (rad/s).
    pub frequency: f64,
    /// Worst input direction (magnitudes per channel).
    pub direction: Vec<f64>,
    /// Its phases (rad).
    pub phase: Vec<f64>,
}

impl From<&HinfNorm> for LinearBound {
    fn from(h: &HinfNorm) -> Self {
        Self {
            gain: h.gain,
            frequency: h.frequency,
            direction: h.direction.clone(),
            phase: h.phase.clone(),
        }
    }
}

/// Durations (s) of the scanned pulses: a factor of about 2 apart, from 5 control periods at
/// 500 Hz to a quarter of the hover loops' 0.82 rad/s period.
pub const PULSE_DURATIONS: [f64; 6] = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5];

/// One rectangular pulse of the scan: `±√(E/d)` on one channel for `d` seconds from a tenth
/// of the window (the sinusoids' taper edge), 0 elsewhere.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Pulse {
    /// Adversary channel (0-based, the map's order: thrust, roll, pitch, yaw torque).
    pub channel: usize,
    /// `+1` or `−1`.
    pub sign: f64,
    /// Duration `d` (s), a whole number of control periods.
    pub duration: f64,
    /// Its value `±√(E/d)`, or `±b` where the window cut an admissible pulse short.
    pub amplitude: f64,
}

/// The pulse scan of `channels` channels at energy `energy` inside the admissible box
/// `bound` (one entry per channel, `INFINITY` for none; missing entries are unbounded):
/// every channel, both signs, [`PULSE_DURATIONS`] (rounded to whole control periods, at
/// least one), in that order. A duration too short for the box at energy `E` is lengthened
/// to the shortest admissible one, `E / b²` rounded up to whole periods (at most the rest
/// of the window, where the pulse then carries less than `E`), and a duration met twice on
/// a channel and sign is flown once. Each pulse's rows have energy `Σ Δ|u_k|² = E` up to
/// rounding, unless the window cut it.
pub fn pulses(
    channels: usize,
    window: f64,
    period: f64,
    energy: f64,
    bound: &[f64],
) -> Vec<(Pulse, Vec<Vec<f64>>)> {
    let n = (window / period).round() as usize;
    let first = ((0.1 * window) / period).round() as usize;
    let room = n.saturating_sub(first).max(1);
    let mut out = Vec::new();
    for channel in 0..channels {
        let b = bound.get(channel).copied().unwrap_or(f64::INFINITY);
        // The fewest periods whose pulse of energy E stays within |u| <= b.
        let shortest = (energy / (b * b * period)).ceil();
        for sign in [1.0, -1.0] {
            let mut flown: Vec<usize> = Vec::new();
            for d in PULSE_DURATIONS {
                let k = ((d / period).round().max(shortest) as usize).clamp(1, room);
                if flown.contains(&k) {
                    continue;
                }
                flown.push(k);
                let duration = k as f64 * period;
                let amplitude = sign * (energy / duration).sqrt().min(b);
                let mut rows = vec![vec![0.0; channels]; n.max(first + k)];
                for row in &mut rows[first..first + k] {
                    row[channel] = amplitude;
                }
                out.push((
                    Pulse {
                        channel,
                        sign,
                        duration,
                        amplitude,
                    },
                    rows,
                ));
            }
        }
    }
    out
}

/// Searches the attack on `prepared` (an [`attacked_scenario`]) from the worst sinusoid of
/// `linear` (or, without one, a thrust-channel sinusoid at `fallback_frequency`). The
/// flights of a generation run on the current rayon pool; `progress(done, budget)` follows.
pub fn search(
    prepared: &Prepared,
    linear: Option<&HinfNorm>,
    fallback_frequency: f64,
    cfg: &AttackConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<AttackOutcome, AttackError> {
    cfg.validate()?;
    let channels = prepared.sim().config().perturb.map.channels();
    let (freq, direction, phase) = match linear {
        Some(h) if h.frequency > 0.0 => (h.frequency, h.direction.clone(), h.phase.clone()),
        // A DC peak: the window's lowest full period instead (a sinusoid needs ω > 0).
        Some(h) => (
            core::f64::consts::TAU / cfg.window,
            h.direction.clone(),
            h.phase.clone(),
        ),
        None => {
            let mut d = vec![0.0; channels];
            d[0] = 1.0;
            (fallback_frequency, d, vec![0.0; channels])
        }
    };
    let dmax = direction.iter().copied().fold(0.0, f64::max);
    let scale: Vec<f64> = direction.iter().map(|d| d.max(0.1 * dmax)).collect();
    let par = Parametrisation {
        channels,
        components: cfg.components,
        window: cfg.window,
        period: prepared.sim().config().control_period,
        energy: cfg.energy,
        omega0: freq,
        scale,
    };
    let x0 = par.start(&direction, &phase);
    let fly = |x: &Vec<f64>| -> Result<Option<Evaluation>, FlyError> {
        match par.samples(x) {
            Some(rows) => evaluate(prepared, rows).map(Some),
            None => Ok(None),
        }
    };
    let start = fly(&x0)?.expect("the start has energy");
    // A diverged loop has no finite gain: the best an attack can do.
    let objective = |e: &Option<Evaluation>| match e {
        Some(e) if e.diverged_at_s.is_some() => f64::NEG_INFINITY,
        Some(e) => -e.ratio,
        None => f64::INFINITY,
    };
    let mut scanned = 0;
    let mut pulse: Option<(Pulse, Evaluation, Vec<Vec<f64>>)> = None;
    if cfg.pulse_scan {
        let mut ps = pulses(
            channels,
            cfg.window,
            par.period,
            cfg.energy,
            &prepared.adversary_bound(),
        );
        ps.truncate(cfg.budget.saturating_sub(1));
        let evals: Vec<Result<Evaluation, FlyError>> = ps
            .par_iter()
            .map(|(_, rows)| evaluate(prepared, rows.clone()))
            .collect();
        scanned = ps.len();
        for ((p, rows), e) in ps.into_iter().zip(evals) {
            let e = e?;
            let f = objective(&Some(e.clone()));
            let better = match &pulse {
                None => true,
                Some((_, b, _)) => f < objective(&Some(b.clone())),
            };
            if better {
                pulse = Some((p, e, rows));
            }
        }
    }
    let first_error: std::sync::Mutex<Option<FlyError>> = std::sync::Mutex::new(None);
    let mut best = (objective(&Some(start.clone())), x0.clone(), start.clone());
    let opts = CmaesOptions {
        sigma0: cfg.sigma0,
        population: cfg.population,
        budget: cfg.budget - scanned,
        seed: cfg.seed,
    };
    let mut batch = |xs: &[Vec<f64>]| -> Vec<f64> {
        if xs.len() == 1 && xs[0] == x0 {
            return vec![best.0];
        }
        let evals: Vec<Option<Evaluation>> = xs
            .par_iter()
            .map(|x| {
                fly(x).unwrap_or_else(|e| {
                    first_error.lock().expect("not poisoned").get_or_insert(e);
                    None
                })
            })
            .collect();
        let fs: Vec<f64> = evals.iter().map(objective).collect();
        for (i, e) in evals.into_iter().enumerate() {
            if fs[i] < best.0 {
                best = (
                    fs[i],
                    xs[i].clone(),
                    e.expect("finite objective has a flight"),
                );
            }
        }
        fs
    };
    let r = minimize(&x0, &opts, &mut batch, &mut |d, _| {
        progress(d + scanned, cfg.budget)
    });
    if let Some(e) = first_error.into_inner().expect("not poisoned") {
        return Err(e.into());
    }
    let sinusoid_best = best.2;
    // The pulse wins only if strictly better (ties keep the sinusoid).
    let (best, mut best_rows) = match &pulse {
        Some((_, e, rows)) if objective(&Some(e.clone())) < best.0 => (e.clone(), rows.clone()),
        _ => (
            sinusoid_best.clone(),
            par.samples(&best.1).expect("the best has energy"),
        ),
    };
    admissible(prepared, &mut best_rows);
    Ok(AttackOutcome {
        config: *cfg,
        linear: linear.map(LinearBound::from),
        start_frequency: freq,
        start,
        pulse: pulse.map(|(p, e, _)| (p, e)),
        sinusoid_best,
        best,
        evaluations: scanned + r.evaluations,
        history: r
            .history
            .iter()
            .map(|f| {
                if f.is_finite() {
                    (-f).sqrt()
                } else {
                    f64::INFINITY
                }
            })
            .collect(),
        best_rows,
    })
}
