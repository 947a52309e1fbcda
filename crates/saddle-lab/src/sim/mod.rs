//! The one simulation loop: a plant, a flat
//! reference with its feed-forward, one [`Controller`], an adversary and perturbations, at a
//! fixed control period with the plant integrated by RK4 inside each period under a
//! zero-order hold. It serves every controller, learned or baseline.
//!
//! ```text
//! for each control period [t_k, t_k + Δ):
//!   X_d, V_d, u_d      <- FeedForward::desired(t_k)                     (eq. 11)
//!   e                  <- [X - X_d; V - V_d] of the true state           (eq. 12)
//!   stop if diverged   (non-finite, position error, speed, rate, tilt)
//!   stop if crashed    (below the ground, descending faster than the touchdown speed)
//!   y                  <- measurement attacks / dropouts of the true state
//!   u, û_a, V̂          <- controller.control(t_k, Δ, y, desired)
//!   u_a                <- adversary (learned û_a / GARE γ⁻² kᵀPe / none) + signals, clipped
//!   command, δ         <- u_a through the adversary map; Dryden wind through drag; a
//!                         constant δ; faults
//!   plant              <- Δ/h RK4 steps of h, command and δ held
//!   ∫ Q(e) + R_s(u_o), ∫ ‖u_a‖²  (Q by the trapezoid rule, u_o and u_a exact under the hold)
//! ```
//!
//! Deterministic: no wall clock or thread enters the numbers, randomness comes from ChaCha8
//! streams of [`SimConfig::seed`]; the same plant, reference, controller, configuration and
//! seed give bit-identical logs. A run never panics on a numerical outcome: divergence is
//! [`SimStatus::Diverged`] with the time, the check and the state, and everything logged up
//! to it is kept (and flushed by the observers).
//!
//! The controller is not reset by the loop (a frozen learned controller can be flown again
//! from where it stopped); call [`Controller::reset`] before a fresh run.
//!
//! ```
//! use saddle_lab::sim::{Sim, SimConfig, SimStatus};
//! use saddle_quad::control::{ControlInput, ControlOutput, Controller};
//! use saddle_quad::dynamics::Plant;
//! use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
//! use saddle_quad::reference::Hover;
//!
//! /// Feed-forward only.
//! struct Open;
//! impl Controller for Open {
//!     fn name(&self) -> &str { "open" }
//!     fn reset(&mut self) {}
//!     fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
//!         ControlOutput { u: input.desired.u, ..Default::default() }
//!     }
//! }
//!
//! let plant = Plant::bebop2();
//! let params = FlatnessParams::from_vehicle(plant.vehicle(), DEFAULT_MAX_TILT).unwrap();
//! let ff = FeedForward::new(Hover::new([0.0, 0.0, 0.0].into(), 0.0).unwrap(), params);
//! let config = SimConfig { duration: 1.0, ..SimConfig::default() };
//! let sim = Sim::new(plant, ff, config).unwrap();
//! let result = sim.run(&mut Open);
//! assert_eq!(result.status, SimStatus::Completed);
//! assert_eq!(result.log.rows.len(), 101); // 100 Hz, both ends
//! ```

pub mod config;
pub mod divergence;
pub mod float_text;
pub mod log;
pub mod metrics;
mod run;
pub mod timing;

use serde::{Deserialize, Serialize};

use saddle_quad::control::Controller;
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::FeedForward;
use saddle_quad::reference::FlatReference;

pub use config::{
    CostConfig, DivergenceBounds, Ground, InitialState, LogConfig, SimConfig, SimError, MAX_PERIODS,
};
pub use divergence::DivergenceCheck;
pub use log::{CsvWriter, Fanout, Log, LogRow, Observer};
pub use metrics::Metrics;
pub use run::Observation;
pub use timing::LoopTiming;

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum SimStatus {
    /// The run reached its duration.
    Completed,
    /// A divergence check stopped the run.
    Diverged {
        /// Time of detection (s).
        t: f64,
        /// Which check fired.
        check: DivergenceCheck,
        /// The 16-state plant vector `[X; V; ω]` at `t` (the last finite state for a refused
        /// step).
        state: [f64; 16],
    },
    /// The vehicle went below the ground ([`SimConfig::ground`]) descending faster than
    /// [`SimConfig::touchdown_speed`]: a flight no vehicle survives, whatever the loop's
    /// runaway bounds say.
    Crashed {
        /// The first control instant below the ground (s).
        t: f64,
        /// The descent speed `ż` there (m/s, NED: positive down).
        contact_speed: f64,
        /// The 16-state plant vector `[X; V; ω]` at `t`.
        state: [f64; 16],
    },
}

impl SimStatus {
    /// True for [`SimStatus::Diverged`].
    pub fn diverged(&self) -> bool {
        matches!(self, SimStatus::Diverged { .. })
    }

    /// True for [`SimStatus::Crashed`].
    pub fn crashed(&self) -> bool {
        matches!(self, SimStatus::Crashed { .. })
    }

    /// When the run stopped before its duration (diverged or crashed), `None` if it completed.
    pub fn stopped_at(&self) -> Option<f64> {
        match self {
            SimStatus::Completed => None,
            SimStatus::Diverged { t, .. } | SimStatus::Crashed { t, .. } => Some(*t),
        }
    }

    /// Empty when completed; else what stopped the run, when, and the state.
    pub fn diagnostic(&self) -> String {
        let state = |s: &[f64; 16]| -> String {
            let s: Vec<String> = s.iter().map(|x| format!("{x}")).collect();
            s.join(" ")
        };
        match self {
            SimStatus::Completed => String::new(),
            SimStatus::Diverged { t, check, state: s } => {
                format!("{check:?} at t = {t} s; state [{}]", state(s))
            }
            SimStatus::Crashed {
                t,
                contact_speed,
                state: s,
            } => format!(
                "hit the ground at t = {t} s descending at {contact_speed} m/s; state [{}]",
                state(s)
            ),
        }
    }
}

/// Counters and integrals of a run, over every control period (not only the logged ones).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunStats {
    /// Control periods flown.
    pub periods: usize,
    /// Simulated time reached (s).
    pub sim_time: f64,
    /// Wall-clock time of the loop (s); the only non-deterministic number.
    pub wall_time: f64,
    /// Largest tilt over every control period (rad).
    pub max_tilt: f64,
    /// `∫ Q(e) + R_s(u_o) dt` over the run.
    pub cost_integral: f64,
    /// `∫ ‖u_a‖² dt` over the run.
    pub ua_energy: f64,
    /// The controller's `V̂(e(0))`, if it reports a value.
    pub initial_value: Option<f64>,
    /// Periods in which a learned adversary was asked for and the controller had none.
    pub missing_learned_adversary: usize,
    /// Periods in which the measurement was dropped (held).
    pub dropped_measurements: usize,
    /// Periods in which a rotor limit bound (after faults).
    pub rotor_clamped_periods: usize,
}

/// The outcome of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// Controller name.
    pub controller: String,
    /// How the run ended.
    pub status: SimStatus,
    /// The samples.
    pub log: Log,
    /// Counters and integrals.
    pub stats: RunStats,
    /// The first I/O error of the observer, if any (the run carried on without it).
    pub observer_error: Option<String>,
    /// Where the wall time went, for a run asked to time itself ([`Sim::set_timing`]).
    pub timing: Option<LoopTiming>,
}

impl SimResult {
    /// Writes the log as CSV to `path` (e.g. `<out>/logs/<run>.csv`), creating directories.
    pub fn write_csv(&self, path: impl AsRef<std::path::Path>) -> std::io::Result<()> {
        let mut w = CsvWriter::create(path)?;
        w.begin(self.log.with_measured)?;
        for r in &self.log.rows {
            w.sample(r)?;
        }
        w.end(&self.status)
    }

    /// The metrics of this run over the last `window` seconds, with attenuation level `gamma`.
    pub fn metrics(&self, window: f64, gamma: f64) -> Metrics {
        metrics::Metrics::of(self, window, gamma)
    }
}

/// The first control instant `t = k Δ` in `[0, duration]` at which `reference` is below
/// `ground`, with its altitude and the ground's, or `None` (always `None` without ground).
/// The control grid is where the loop reads the reference, so it is where a mission into the
/// ground would be flown.
pub fn reference_below_ground<R: FlatReference>(
    reference: &R,
    ground: Ground,
    duration: f64,
    control_period: f64,
) -> Option<(f64, f64, f64)> {
    let g = ground.altitude()?;
    let n = (duration / control_period).round() as usize;
    (0..=n).find_map(|k| {
        let t = k as f64 * control_period;
        let z = reference.flat(t).position.z;
        ground.below(z).then_some((t, -z, g))
    })
}

/// A configured simulation: plant, reference and settings, validated once; run it with any
/// number of controllers.
#[derive(Clone, Debug)]
pub struct Sim<R> {
    plant: Plant,
    reference: FeedForward<R>,
    config: SimConfig,
    timing: bool,
}

impl<R: FlatReference> Sim<R> {
    /// Validates `config`, checks that the reference is feasible (tilt limit, thrust) at every
    /// control instant of the run, and that the initial state is acceptable to the plant.
    pub fn new(
        plant: Plant,
        reference: FeedForward<R>,
        config: SimConfig,
    ) -> Result<Self, SimError> {
        config.validate()?;
        if let Some((t, source)) =
            reference.first_infeasible(0.0, config.duration, config.control_period)
        {
            return Err(SimError::Reference { t, source });
        }
        if let Some((t, altitude, ground)) = reference_below_ground(
            reference.reference(),
            config.ground,
            config.duration,
            config.control_period,
        ) {
            return Err(SimError::ReferenceBelowGround {
                t,
                altitude,
                ground,
            });
        }
        let sim = Self {
            plant,
            reference,
            config,
            timing: false,
        };
        sim.check_start()?;
        Ok(sim)
    }

    /// The 16-state plant vector `[X; V; ω]` a flight starts from: the configured start
    /// (absolute, or offsets from the reference at 0), the rotors at the hover command.
    pub fn initial_state(&self) -> saddle_quad::dynamics::PlantState {
        run::initial_state(self)
    }

    /// The start is above the ground and within the plant's pitch limit.
    fn check_start(&self) -> Result<(), SimError> {
        let sim = self;
        let z0 = sim.initial_state()[saddle_quad::dynamics::state::POS + 2];
        if let Some(g) = sim
            .config
            .ground
            .altitude()
            .filter(|_| sim.config.ground.below(z0))
        {
            return Err(SimError::config(
                "initial.position[2]",
                format!(
                    "the start is at altitude {} m, below the ground at {g} m (NED: altitude h is z = -h)",
                    -z0
                ),
            ));
        }
        let theta = sim.initial_state()[saddle_quad::dynamics::state::THETA];
        let limit = sim.plant.config().pitch_limit;
        if theta.abs() > limit {
            return Err(SimError::config(
                "initial.euler[1]",
                format!("initial pitch {theta} rad is beyond the plant's pitch limit {limit} rad"),
            ));
        }
        Ok(())
    }

    /// This simulation with another seed and start (the reference was checked once; the
    /// start is checked as [`Sim::new`] checks it).
    pub fn with_start(&self, seed: u64, initial: InitialState) -> Result<Self, SimError>
    where
        R: Clone,
    {
        let mut sim = self.clone();
        sim.config.seed = seed;
        sim.config.initial = initial;
        sim.check_start()?;
        Ok(sim)
    }

    /// The adversary and the exogenous inputs, for the crate's own rewiring of a built
    /// simulation (an environment's agent adversary); validated settings stay valid as long
    /// as only the adversary kind changes.
    pub(crate) fn perturb_mut(&mut self) -> &mut crate::perturb::PerturbConfig {
        &mut self.config.perturb
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The reference with its feed-forward.
    pub fn reference(&self) -> &FeedForward<R> {
        &self.reference
    }

    /// The settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// This simulation with `signals` in place of its exogenous signals (validated against
    /// its adversary channels, duration and control period; the reference was checked once).
    pub fn with_signals(
        &self,
        signals: Vec<crate::perturb::Signal>,
    ) -> Result<Self, saddle_core::check::FieldError>
    where
        R: Clone,
    {
        let ch = self.config.perturb.map.channels();
        for (i, s) in signals.iter().enumerate() {
            let field = format!("perturb.signals[{i}]");
            s.validate(&field, ch)?;
            s.validate_timing(&field, self.config.duration, self.config.control_period)?;
        }
        let mut sim = self.clone();
        sim.config.perturb.signals = signals;
        Ok(sim)
    }

    /// Times the loop's parts in every run ([`SimResult::timing`]); off by default, when
    /// the loop reads no clock but the total.
    pub fn set_timing(&mut self, on: bool) {
        self.timing = on;
    }

    /// Flies `controller` once and returns the log in memory.
    pub fn run(&self, controller: &mut dyn Controller) -> SimResult {
        self.run_with(controller, None)
    }

    fn run_with(
        &self,
        controller: &mut dyn Controller,
        observer: Option<&mut dyn Observer>,
    ) -> SimResult {
        if self.timing {
            run::run(self, controller, observer, timing::WallStopwatch::new())
        } else {
            run::run(self, controller, observer, timing::NoStopwatch)
        }
    }

    /// Flies `controller` once, handing every sample to `observer` as well (e.g. a
    /// [`CsvWriter`]); the observer's `end` is called also after a divergence.
    pub fn run_observed(
        &self,
        controller: &mut dyn Controller,
        observer: &mut dyn Observer,
    ) -> SimResult {
        self.run_with(controller, Some(observer))
    }
}

/// A flight driven from outside, a control period at a time: the loop of [`Sim::run`] split
/// at the controller call, for callers that compute the command themselves between periods
/// (a reinforcement-learning environment, a hardware-in-the-loop bridge). Driving it with
/// [`observe`](Self::observe) and [`act`](Self::act) until `observe` returns `false` flies
/// exactly what [`Sim::run`] flies, bit for bit (the same code runs).
pub struct Stepper<R> {
    sim: Sim<R>,
    flight: run::Flight<'static, timing::NoStopwatch>,
}

impl<R: FlatReference> Stepper<R> {
    /// A fresh flight of `sim` from its initial state. `keep_log` keeps the log rows in
    /// memory for [`finish`](Self::finish); without it a period allocates nothing.
    pub fn new(sim: Sim<R>, keep_log: bool) -> Self {
        let flight = run::Flight::new(&sim, None, timing::NoStopwatch, keep_log);
        Self { sim, flight }
    }

    /// Starts the next control period: reads the reference and the state at `t_k`, books the
    /// cost of the period just flown, and runs the divergence and ground checks. `true` if
    /// the flight goes on and [`act`](Self::act) is to fly the period; `false` once it has
    /// stopped ([`status`](Self::status)).
    pub fn observe(&mut self) -> bool {
        self.flight.observe(&self.sim)
    }

    /// Flies the period [`observe`](Self::observe) opened with `controller`'s command (a
    /// no-op once stopped).
    pub fn act(&mut self, controller: &mut dyn Controller) {
        self.flight.act(&self.sim, controller);
    }

    /// What the last [`observe`](Self::observe) saw (`None` before the first).
    pub fn observation(&self) -> Option<&Observation> {
        self.flight.current()
    }

    /// How the flight stopped, `None` while it goes on.
    pub fn status(&self) -> Option<&SimStatus> {
        self.flight.status()
    }

    /// The counters and integrals so far (`cost_integral`, `ua_energy`, ...).
    pub fn stats(&self) -> &RunStats {
        self.flight.stats()
    }

    /// The command `u` (N, N m) and adversary input `u_a` (the map's channels, zero-padded
    /// to 6) held over the last period flown (`None` before the first).
    pub fn last_held(&self) -> Option<([f64; 4], [f64; 6])> {
        self.flight.last_held()
    }

    /// The 16-state plant vector `[X; V; ω]` now.
    pub fn plant_state(&self) -> &saddle_quad::dynamics::PlantState {
        self.flight.plant_state()
    }

    /// The simulation flown.
    pub fn sim(&self) -> &Sim<R> {
        &self.sim
    }

    /// The result so far (status `Completed` if the flight has not stopped).
    pub fn finish(self, controller: &str) -> SimResult {
        self.flight.finish(controller)
    }
}
