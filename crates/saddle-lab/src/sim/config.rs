//! [`SimConfig`]: everything about one run that is not the vehicle, the reference or the
//! controller (those are objects handed to [`crate::sim::Sim::new`] and
//! [`crate::sim::Sim::run`]). Serde with `deny_unknown_fields`; every default is documented on
//! its field and [`SimConfig::validate`] names the field at fault.

use serde::{Deserialize, Serialize};

use saddle_core::check::{
    finite, finite_all, non_negative, positive, positive_bound as bound, FieldError,
};

use crate::perturb::PerturbConfig;

/// Most control periods one run may ask for: 5e7 is 100 000 s (28 h) at the default 2 ms,
/// and half an hour of wall time at the learned controller's speed. A duration of `1e308`
/// would otherwise loop until killed.
pub const MAX_PERIODS: usize = 50_000_000;

/// Why a configuration or a setup cannot be run (misuse, never a numerical outcome).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A configuration field is out of range (its dotted path, e.g.
    /// `perturb.signals[2].frequency_hz`, and the problem).
    #[error("sim config {0}")]
    Config(#[from] FieldError),
    /// The plant could not be built or refuses the initial state.
    #[error("plant: {0}")]
    Plant(#[from] saddle_quad::dynamics::PlantError),
    /// The reference is infeasible (tilt limit, free fall) somewhere in `[0, duration]`.
    #[error("reference infeasible at t = {t} s: {source}")]
    Reference {
        /// First infeasible time on the control grid.
        t: f64,
        /// Why.
        #[source]
        source: saddle_quad::flatness::FlatnessError,
    },
    /// The reference passes below the ground plane: a mission into the ground (with NED,
    /// a positive `z` is below the origin's altitude; altitude `h` is `z = -h`).
    #[error(
        "reference below the ground at t = {t} s: altitude {altitude} m under the ground at {ground} m \
         (NED: altitude h is z = -h)"
    )]
    ReferenceBelowGround {
        /// First time on the control grid below the ground.
        t: f64,
        /// The reference's altitude there (m, `-z_d`).
        altitude: f64,
        /// The ground's altitude (m).
        ground: f64,
    },
}

impl SimError {
    /// A [`SimError::Config`] for `field`.
    pub fn config(field: impl Into<String>, problem: impl Into<String>) -> Self {
        SimError::Config(FieldError::invalid(field.into(), problem.into()))
    }
}

/// The initial rigid state. Rotor speeds start at the hover command (the motor lag, if on, is
/// in equilibrium for hover). Default: the paper's start, at the origin, level, at rest.
///
/// With `on_reference = true` the fields are offsets from the reference's desired state at
/// `t = 0` instead (all zero: `e(0) = 0`, the start of the attenuation test). With `spread`,
/// a uniform draw from the run's seed is added to them: seeded random starts, one per seed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// Start on the reference, the fields below being offsets from `[X_d(0); V_d(0)]`.
    /// Default false.
    pub on_reference: bool,
    /// Position `ξ(0)` (m, NED). Default `[0, 0, 0]`.
    pub position: [f64; 3],
    /// Euler angles `[ψ, θ, φ]` (rad, paper order). Default `[0, 0, 0]`.
    pub euler: [f64; 3],
    /// Inertial velocity (m/s). Default 0.
    pub velocity: [f64; 3],
    /// Body rates `Ω` (rad/s). Default 0.
    pub body_rates: [f64; 3],
    /// Half-widths of a uniform draw added to the start, in the error's order
    /// `[x, y, z, ψ, θ, φ, v, Ω]` (m, rad, m/s, rad/s; each `≥ 0`, finite), drawn once per
    /// flight from the run's seed on its own stream ([`crate::perturb::stream::INITIAL`]), so
    /// the same seed gives the same start and another seed another. Default none.
    pub spread: Option<[f64; 12]>,
}

impl Default for InitialState {
    fn default() -> Self {
        Self {
            on_reference: false,
            position: [0.0; 3],
            euler: [0.0; 3],
            velocity: [0.0; 3],
            body_rates: [0.0; 3],
            spread: None,
        }
    }
}

impl InitialState {
    /// The offsets of the draw of `spread` for `seed` (zero without a spread), in the
    /// error's order; the loop adds them to the start.
    pub fn drawn_offset(&self, seed: u64) -> [f64; 12] {
        use rand::RngExt;
        match &self.spread {
            None => [0.0; 12],
            Some(hw) => {
                let mut rng = crate::perturb::stream_rng(seed, crate::perturb::stream::INITIAL);
                core::array::from_fn(|i| hw[i] * rng.random_range(-1.0..1.0))
            }
        }
    }
}

/// Runaway bounds: crossing any of them stops the run as [`crate::sim::SimStatus::Diverged`].
/// Each is `> 0`; `inf` switches a check off. Non-finite states and commands, and the plant's
/// pitch singularity guard ([`saddle_quad::dynamics::PlantConfig::pitch_limit`]), always stop
/// the run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DivergenceBounds {
    /// Largest position error `‖ξ - ξ_d‖` (m). Default 100 m (twenty circle radii).
    pub position_error: f64,
    /// Largest speed `‖v‖` (m/s). Default 50 m/s (far above any Bebop 2 flight).
    pub speed: f64,
    /// Largest body rate `‖Ω‖∞` (rad/s). Default 35 rad/s (2000 °/s, a common gyro range).
    pub body_rate: f64,
    /// Largest tilt `acos(cos θ cos φ)` (rad). Default 80° (a vehicle past it is falling; the
    /// 40° mission limit is a metric, not a stop).
    pub tilt: f64,
}

impl Default for DivergenceBounds {
    fn default() -> Self {
        Self {
            position_error: 100.0,
            speed: 50.0,
            body_rate: 35.0,
            tilt: 80.0_f64.to_radians(),
        }
    }
}

impl DivergenceBounds {
    /// Every bound `> 0` (`inf` allowed).
    pub fn validate(&self) -> Result<(), SimError> {
        bound("divergence.position_error", self.position_error)?;
        bound("divergence.speed", self.speed)?;
        bound("divergence.body_rate", self.body_rate)?;
        bound("divergence.tilt", self.tilt)?;
        if self.tilt.is_finite() && self.tilt > core::f64::consts::PI {
            // A tilt (the angle of the body z axis from the vertical) is at most π: a larger
            // bound can never fire, which is `inf` spelled by mistake (degrees for radians).
            return Err(FieldError::invalid(
                "divergence.tilt",
                format!(
                    "{} rad is more than π (tilt is in radians; inf switches the check off)",
                    self.tilt
                ),
            )
            .into());
        }
        Ok(())
    }
}

/// The ground: a horizontal plane at an altitude (m, up; NED `z = -altitude`), or none for
/// free flight. The loop has no contact model: the plane is a stop, not a force. Below it while
/// descending faster than [`SimConfig::touchdown_speed`] the run ends as
/// [`crate::sim::SimStatus::Crashed`]; slower, the vehicle is taken as resting on the plane or
/// leaving it (the paper's mission starts on the ground at rest and takes off).
///
/// In a file: a number (the altitude) or `"none"`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ground {
    /// A plane at this altitude (m, up from the inertial origin).
    Altitude(f64),
    /// No ground: free flight (an airborne start, or a study of the controller alone).
    None,
}

impl Default for Ground {
    /// The plane through the origin, where the paper's vehicle starts at rest.
    fn default() -> Self {
        Ground::Altitude(0.0)
    }
}

impl Ground {
    /// The string that names [`Ground::None`].
    pub const NONE: &'static str = "none";

    /// The altitude of the plane, `None` for free flight.
    pub fn altitude(self) -> Option<f64> {
        match self {
            Ground::Altitude(a) => Some(a),
            Ground::None => None,
        }
    }

    /// True when NED position `z` is strictly below the plane (altitude `-z` under it).
    #[inline]
    pub fn below(self, z: f64) -> bool {
        match self {
            Ground::Altitude(a) => -z < a,
            Ground::None => false,
        }
    }
}

impl Serialize for Ground {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Ground::Altitude(a) => s.serialize_f64(*a),
            Ground::None => s.serialize_str(Self::NONE),
        }
    }
}

impl<'de> Deserialize<'de> for Ground {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = number_or_word(d, "an altitude in m", Ground::NONE, |_| String::new())?;
        Ok(v.map_or(Ground::None, Ground::Altitude))
    }
}

/// Reads a value that is a number or the string `word` (`None`), for keys such as
/// `sim.ground = 0.0 | "none"`. Another string is an error saying what was expected, with
/// `hint(found)` appended (a "did you mean", or nothing).
pub(crate) fn number_or_word<'de, D: serde::Deserializer<'de>>(
    d: D,
    number: &'static str,
    word: &'static str,
    hint: fn(&str) -> String,
) -> Result<Option<f64>, D::Error> {
    struct V {
        number: &'static str,
        word: &'static str,
        hint: fn(&str) -> String,
    }
    impl serde::de::Visitor<'_> for V {
        type Value = Option<f64>;
        fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
            write!(f, "{} or \"{}\"", self.number, self.word)
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Option<f64>, E> {
            Ok(Some(v))
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Option<f64>, E> {
            Ok(Some(v as f64))
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Option<f64>, E> {
            Ok(Some(v as f64))
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Option<f64>, E> {
            if v == self.word {
                return Ok(None);
            }
            Err(E::custom(format!(
                "expected {} or \"{}\", found \"{v}\"{}",
                self.number,
                self.word,
                (self.hint)(v)
            )))
        }
    }
    d.deserialize_any(V { number, word, hint })
}

/// What the log records and how often.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    /// Sample rate (Hz), at least 100 and such that the control period divides the sample
    /// interval. Default 100 Hz, a tenth of the plant step's rate and fine enough for the figures.
    pub rate_hz: f64,
    /// Record the measured (possibly attacked) state the controller saw. Default `None`: only
    /// when a measurement attack or a sensor dropout is configured.
    pub measured: Option<bool>,
}

impl Default for LogConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            measured: None,
        }
    }
}

/// The game's cost for the metrics: `Q(e) = eᵀ diag(q) e`, `R_s(ũ_o)` of eq. (16) with
/// `R = diag(r)` and bounds `ubar` (or the quadratic `ũ_oᵀ R ũ_o` without bounds), and γ,
/// on the game's inputs `ũ = S⁻¹ u` (`saddle_quad::input_scale`; the actuator-matched
/// adversary's energy is `|S⁻¹ u_a|²`). These are the sim's own bookkeeping, the same for
/// every controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostConfig {
    /// Diagonal of `Q` (12). Default ones (`Q = I12`, Section VI).
    pub q: [f64; 12],
    /// Diagonal of `R` (4). Default ones (`R = I4`).
    pub r: [f64; 4],
    /// Saturation bounds `ū` of `u_o` in `R_s` (eq. 16). Default `None` (quadratic cost).
    /// With bounds, a deviation at or beyond a bound costs `R_s` at the bound or `+inf`:
    /// set them to the controller's own bounds.
    pub ubar: Option<[f64; 4]>,
    /// Attenuation level γ of the L2-gain inequality (eq. 62). Default 4 (Section VI).
    pub gamma: f64,
    /// The input scales `S` of `[T, τ_φ, τ_θ, τ_ψ]` (`ubar` stays in N and N m). Default
    /// ones (SI).
    #[serde(skip_serializing_if = "is_si")]
    pub input_scale: [f64; 4],
    /// Pseudo-Huber widths `c` (m) of the position error's cost: `q_i h_c(e_i)` in place of
    /// `q_i e_i²` for `x, y, z` (`saddle_quad::controllers::position_cost`; `inf`: that
    /// axis quadratic). Default `None`: `eᵀQe`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_cost: Option<[f64; 3]>,
}

fn is_si(s: &[f64; 4]) -> bool {
    *s == [1.0; 4]
}

impl Default for CostConfig {
    fn default() -> Self {
        Self {
            q: [1.0; 12],
            r: [1.0; 4],
            ubar: None,
            gamma: 4.0,
            input_scale: [1.0; 4],
            position_cost: None,
        }
    }
}

impl CostConfig {
    /// `q >= 0`, `r > 0`, `ubar > 0` (inf allowed), `γ > 0`, position widths `> 0` (inf
    /// allowed).
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(w) = &self.position_cost {
            saddle_quad::controllers::position_cost::PositionCost::named(*w, "cost.position_cost")?;
        }
        for (i, &q) in self.q.iter().enumerate() {
            non_negative(&format!("cost.q[{i}]"), q)?;
        }
        for (i, &r) in self.r.iter().enumerate() {
            positive(&format!("cost.r[{i}]"), r)?;
        }
        if let Some(ub) = &self.ubar {
            for (i, &b) in ub.iter().enumerate() {
                bound(&format!("cost.ubar[{i}]"), b)?;
            }
        }
        positive("cost.gamma", self.gamma)?;
        for (i, &s) in self.input_scale.iter().enumerate() {
            positive(&format!("cost.input_scale[{i}]"), s)?;
        }
        Ok(())
    }
}

/// One run's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Simulated time (s). Default 100 s (a circle and a half of the paper's mission; the
    /// metrics window is the last 30 s).
    pub duration: f64,
    /// Control period (s): the controller runs once per period and its command is held
    /// (zero-order hold). Default 2 ms: the rate loop's closed-loop pole sits near
    /// `-1/J ≈ -257 s⁻¹` on the Bebop 2 (`J_xx = 0.00389 kg m²`), and a held command needs
    /// `dt · 257 < 2`; 2 ms gives 0.51 (DESIGN.md §10), a 500 Hz rate loop as flight
    /// controllers run (400-1000 Hz).
    pub control_period: f64,
    /// Plant RK4 step (s), dividing the control period. Default 1 ms: RK4 is stable for
    /// `h |λ| < 2.78`, i.e. `h < 10.8 ms` at `λ ≈ -257`, and the 12.5 ms motor lag of the Bebop 2
    /// is resolved with 12 steps per time constant (error ~(h/τ)⁴ ≈ 4e-5 per step).
    pub plant_step: f64,
    /// Seed of the run's ChaCha8 streams (noise, gusts, attacks). Default 0.
    pub seed: u64,
    /// Initial state. Default the origin at rest.
    pub initial: InitialState,
    /// Runaway bounds.
    pub divergence: DivergenceBounds,
    /// Log rate and columns.
    pub log: LogConfig,
    /// Cost weights and γ for the metrics.
    pub cost: CostConfig,
    /// Window (s) at the end of the run for the RMS and max position error. Default 30 s.
    pub metrics_window: f64,
    /// The ground plane. Default altitude 0, the paper's start.
    pub ground: Ground,
    /// Fastest descent (m/s, `> 0`) at which meeting the ground is a touchdown, not a crash.
    /// Default 1 m/s: the speed of a 5 cm drop, a firm landing for a small quadrotor's legs,
    /// and far below the 20 m/s a vehicle reaches after 2 s without thrust.
    pub touchdown_speed: f64,
    /// Adversary, exogenous signals, gusts, measurement attacks and faults.
    pub perturb: PerturbConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            duration: 100.0,
            control_period: 2e-3,
            plant_step: 1e-3,
            seed: 0,
            initial: InitialState::default(),
            divergence: DivergenceBounds::default(),
            log: LogConfig::default(),
            cost: CostConfig::default(),
            metrics_window: 30.0,
            ground: Ground::default(),
            touchdown_speed: 1.0,
            perturb: PerturbConfig::default(),
        }
    }
}

/// `n` with `n * small == big` to within 1e-9 relative, or `None`.
pub(crate) fn divides(big: f64, small: f64) -> Option<usize> {
    let n = (big / small).round();
    if n >= 1.0 && ((n * small - big).abs() <= 1e-9 * big) {
        Some(n as usize)
    } else {
        None
    }
}

impl SimConfig {
    /// Checks every field; the error names the first field at fault.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("duration", self.duration)?;
        positive("control_period", self.control_period)?;
        positive("plant_step", self.plant_step)?;
        let periods = self.duration / self.control_period;
        if periods > MAX_PERIODS as f64 {
            return Err(SimError::config(
                "duration",
                format!(
                    "{} s is {periods:.3e} control periods of {} s, above the limit of {MAX_PERIODS} \
                     (a run that long is a typo; split it or lengthen the period)",
                    self.duration, self.control_period
                ),
            ));
        }
        if self.control_period > self.duration {
            return Err(SimError::config(
                "control_period",
                "must not exceed the duration",
            ));
        }
        if divides(self.control_period, self.plant_step).is_none() {
            return Err(SimError::config(
                "plant_step",
                format!(
                    "must divide the control period {} s (got {} s)",
                    self.control_period, self.plant_step
                ),
            ));
        }
        finite_all("initial.position", &self.initial.position)?;
        finite_all("initial.euler", &self.initial.euler)?;
        finite_all("initial.velocity", &self.initial.velocity)?;
        finite_all("initial.body_rates", &self.initial.body_rates)?;
        if let Some(hw) = &self.initial.spread {
            for (i, w) in hw.iter().enumerate() {
                if !(w.is_finite() && *w >= 0.0) {
                    return Err(SimError::config(
                        format!("initial.spread[{i}]"),
                        format!("must be finite and >= 0 (got {w})"),
                    ));
                }
            }
        }
        self.divergence.validate()?;
        if !(self.log.rate_hz.is_finite() && self.log.rate_hz >= 100.0) {
            return Err(SimError::config(
                "log.rate_hz",
                format!("must be finite and >= 100 Hz (got {})", self.log.rate_hz),
            ));
        }
        if divides(1.0 / self.log.rate_hz, self.control_period).is_none() {
            return Err(SimError::config(
                "log.rate_hz",
                format!(
                    "the sample interval 1/{} s must be a whole number of control periods ({} s)",
                    self.log.rate_hz, self.control_period
                ),
            ));
        }
        self.cost.validate()?;
        positive("metrics_window", self.metrics_window)?;
        if let Ground::Altitude(a) = self.ground {
            finite("ground", a)?;
        }
        positive("touchdown_speed", self.touchdown_speed)?;
        self.perturb.validate(self.duration, self.control_period)?;
        Ok(())
    }

    /// Number of control periods in the run.
    pub fn periods(&self) -> usize {
        (self.duration / self.control_period).round() as usize
    }

    /// RK4 steps per control period.
    pub fn substeps(&self) -> usize {
        divides(self.control_period, self.plant_step).unwrap_or(1)
    }

    /// Control periods per log sample.
    pub fn log_decimation(&self) -> usize {
        divides(1.0 / self.log.rate_hz, self.control_period).unwrap_or(1)
    }
}
