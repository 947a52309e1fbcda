//! Attacks on the measured state the controller sees: additive Gaussian
//! noise per state group, a constant bias, spoofing ramps, and dropouts during which the
//! controller keeps receiving the last value it got. The plant, the metrics and the game
//! adversary always use the true state.
//!
//! Order per control period: dropout (hold) or else `truth + bias + Σ ramps + noise`.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use saddle_quad::dynamics::RigidState;

use saddle_core::check::{finite_all, non_negative, FieldError};

/// One level per state group of `[X; V]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroupLevels {
    /// Position `ξ` (m). Default 0.
    pub position: f64,
    /// Euler angles (rad). Default 0.
    pub attitude: f64,
    /// Inertial velocity (m/s). Default 0.
    pub velocity: f64,
    /// Body rates (rad/s). Default 0.
    pub body_rates: f64,
}

impl GroupLevels {
    /// The level of state entry `i` (0..12).
    pub fn of(&self, i: usize) -> f64 {
        match i / 3 {
            0 => self.position,
            1 => self.attitude,
            2 => self.velocity,
            _ => self.body_rates,
        }
    }

    /// True when every level is 0.
    pub fn is_zero(&self) -> bool {
        (0..12).all(|i| self.of(i) == 0.0)
    }
}

/// A spoofing ramp: offset `rate (t - start)` for `start <= t`, frozen at `end` if given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ramp {
    /// Start time (s).
    pub start: f64,
    /// End time (s); the offset stays at its final value afterwards. Default `None`.
    #[serde(default)]
    pub end: Option<f64>,
    /// Offset rate per state entry (units of the entry per second).
    pub rate: [f64; 12],
}

/// A time window `[start, end)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Start (s).
    pub start: f64,
    /// End (s), after `start`.
    pub end: f64,
}

impl Window {
    /// `start <= t < end`.
    #[inline]
    pub fn contains(&self, t: f64) -> bool {
        self.start <= t && t < self.end
    }

    /// Checks `0 <= start < end`, finite.
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        non_negative(&format!("{field}.start"), self.start)?;
        if !(self.end.is_finite() && self.end > self.start) {
            return Err(FieldError::invalid(
                format!("{field}.end"),
                format!(
                    "must be finite and after start = {} (got {})",
                    self.start, self.end
                ),
            ));
        }
        Ok(())
    }
}

/// The measurement attacks of a run. Default: none (the controller sees the true state).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasurementConfig {
    /// Standard deviation of white Gaussian noise per group, drawn once per control period.
    pub noise: GroupLevels,
    /// Constant bias per state entry (from `t = 0`). Default 0.
    pub bias: [f64; 12],
    /// Spoofing ramps. Default none.
    pub ramps: Vec<Ramp>,
    /// Dropout windows (hold the last measurement). Default none.
    pub dropouts: Vec<Window>,
    /// Probability that a control period's measurement is dropped (held), in `[0, 1)`.
    /// Default 0.
    pub dropout_probability: f64,
}

impl MeasurementConfig {
    /// Checks ranges.
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        for (name, x) in [
            ("position", self.noise.position),
            ("attitude", self.noise.attitude),
            ("velocity", self.noise.velocity),
            ("body_rates", self.noise.body_rates),
        ] {
            non_negative(&format!("{field}.noise.{name}"), x)?;
        }
        finite_all(&format!("{field}.bias"), &self.bias)?;
        for (i, r) in self.ramps.iter().enumerate() {
            let f = format!("{field}.ramps[{i}]");
            non_negative(&format!("{f}.start"), r.start)?;
            if let Some(e) = r.end {
                if !(e.is_finite() && e > r.start) {
                    return Err(FieldError::invalid(
                        format!("{f}.end"),
                        format!("must be finite and after start = {} (got {e})", r.start),
                    ));
                }
            }
            finite_all(&format!("{f}.rate"), &r.rate)?;
        }
        for (i, w) in self.dropouts.iter().enumerate() {
            w.validate(&format!("{field}.dropouts[{i}]"))?;
        }
        let p = self.dropout_probability;
        if !(0.0..1.0).contains(&p) {
            return Err(FieldError::invalid(
                format!("{field}.dropout_probability"),
                format!("must lie in [0, 1) (got {p})"),
            ));
        }
        Ok(())
    }

    /// True when any attack is configured.
    pub fn is_active(&self) -> bool {
        !self.noise.is_zero()
            || self.bias.iter().any(|b| *b != 0.0)
            || !self.ramps.is_empty()
            || !self.dropouts.is_empty()
            || self.dropout_probability > 0.0
    }
}

/// Run-time measurement attack.
#[derive(Clone, Debug)]
pub struct MeasurementAttack {
    config: MeasurementConfig,
    /// Extra dropout windows (sensor-dropout faults).
    fault_windows: Vec<Window>,
    sigma: [f64; 12],
    last: Option<RigidState>,
    rng: ChaCha8Rng,
}

impl MeasurementAttack {
    /// The attack of `config` plus the dropout windows of sensor faults; `rng` is its stream.
    pub fn new(config: &MeasurementConfig, fault_windows: Vec<Window>, rng: ChaCha8Rng) -> Self {
        Self {
            config: config.clone(),
            fault_windows,
            sigma: core::array::from_fn(|i| config.noise.of(i)),
            last: None,
            rng,
        }
    }

    /// What the controller sees at `t` for the true state `truth`; the flag is true when the
    /// measurement was dropped (the last one is held; at `t = 0` there is none to hold, so the
    /// first measurement always goes through).
    #[inline]
    pub fn measure(&mut self, t: f64, truth: &RigidState) -> (RigidState, bool) {
        let c = &self.config;
        let mut dropped = c.dropouts.iter().any(|w| w.contains(t))
            || self.fault_windows.iter().any(|w| w.contains(t));
        if c.dropout_probability > 0.0 {
            use rand::RngExt;
            // Drawn every period whatever the windows say, so the stream stays aligned.
            let u: f64 = self.rng.random::<f64>();
            dropped |= u < c.dropout_probability;
        }
        if dropped {
            if let Some(last) = self.last {
                return (last, true);
            }
        }
        let mut m = *truth;
        for i in 0..12 {
            m[i] += c.bias[i];
        }
        for r in &c.ramps {
            if t >= r.start {
                let s = r.end.map_or(t, |e| t.min(e)) - r.start;
                for i in 0..12 {
                    m[i] += r.rate[i] * s;
                }
            }
        }
        for i in 0..12 {
            if self.sigma[i] > 0.0 {
                m[i] += self.sigma[i] * super::normal(&mut self.rng);
            }
        }
        self.last = Some(m);
        (m, false)
    }
}
