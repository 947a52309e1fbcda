//! Adversaries and perturbations of a run.
//!
//! Everything that acts on a run besides the controller, each a [`PerturbConfig`] option:
//!
//! - the **adversary** `u_a` of the game (eq. 13), in the channels of an [`AdversaryMap`]:
//!   the controller's own learned worst case (eqs 45, 52), the fixed worst case of the hover
//!   GARE `u_a = γ⁻² kᵀ P e` (eq. 21 with `C = eᵀPe`), or none ([`adversary`]);
//! - **exogenous signals** added to `u_a` in the same channels: sinusoids, steps, a decaying
//!   sinusoid (finite energy, for the attenuation test), band-limited noise ([`signals`]);
//!   `u_a` is then clipped to [`PerturbConfig::max_norm`] and into
//!   [`PerturbConfig::channel_bound`];
//! - **Dryden turbulence** gusts acting as forces through the vehicle's drag ([`dryden`]);
//! - **measurement attacks** on what the controller sees: noise per state group, bias,
//!   spoofing ramps, dropouts that hold the last value ([`measurement`]);
//! - **faults**: a rotor losing part of its thrust, a stuck rotor, a sensor dropout window
//!   ([`faults`]);
//! - a **constant disturbance** `δ1`, `δ2` (eqs 6-7) acting throughout whatever the map: a
//!   steady push that the game's adversary, which vanishes at `e = 0`, never exerts
//!   ([`ConstantDisturbance`]).
//!
//! All randomness comes from ChaCha8 streams seeded by the run's seed, one stream per source
//! (so switching one source on does not change another's samples).

pub mod adversary;
pub mod dryden;
pub mod faults;
pub mod measurement;
pub mod signals;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use saddle_core::check::FieldError;

pub use adversary::{AdversaryKind, AdversaryMap, AdversaryVector};
pub use dryden::{DrydenConfig, Turbulence};
pub use faults::Fault;
pub use measurement::{GroupLevels, MeasurementConfig, Ramp, Window};
pub use signals::{Signal, SignalGenerator};

/// The perturbations of one run. Default: no adversary, no signals, no gusts, no attacks,
/// no faults (a nominal flight).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerturbConfig {
    /// Where `u_a` enters the plant. Default actuator-matched (`k = g`, DESIGN.md §3).
    pub map: AdversaryMap,
    /// The game adversary. Default none.
    pub adversary: AdversaryKind,
    /// Exogenous signals added to `u_a`. Default none.
    pub signals: Vec<Signal>,
    /// Overall bound on `‖u_a‖` (adversary plus signals); a larger one is scaled down to it.
    /// Default `None` (unbounded).
    pub max_norm: Option<f64>,
    /// The game's admissible box on the actuator map's `u_a` (adversary plus signals),
    /// `|u_a,j| <= b_j` on `[T, τ_φ, τ_θ, τ_ψ]` (N, N m), applied after
    /// [`PerturbConfig::max_norm`]: an attack through the rotors cannot exceed their
    /// authority, and the attenuation claim (eq. 62) is made for the adversaries the game
    /// admits. Default `None` (unbounded); not with the force/torque map.
    pub channel_bound: Option<[f64; 4]>,
    /// Dryden turbulence. Default none.
    pub gust: Option<DrydenConfig>,
    /// Attacks on the measured state. Default none.
    pub measurement: MeasurementConfig,
    /// Faults. Default none.
    pub faults: Vec<Fault>,
    /// A constant disturbance on the plant. Default none.
    pub disturbance: Option<ConstantDisturbance>,
}

/// A constant exogenous disturbance: `δ1` (m/s², inertial) and `δ2` (N m, body) of eqs
/// (6)-(7), added to the plant over the whole run in any adversary map.
///
/// It is not an input of the game: it is not part of `u_a`, so it is neither clipped by
/// [`PerturbConfig::max_norm`] nor counted in `∫‖u_a‖²` (a constant has no finite energy
/// over an unbounded run). What it shows is the steady offset a controller without
/// integral action keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstantDisturbance {
    /// `δ1`, inertial acceleration (m/s², NED).
    pub accel: [f64; 3],
    /// `δ2`, body torque (N m).
    pub torque: [f64; 3],
}

impl ConstantDisturbance {
    /// Checks that every entry is finite.
    pub fn validate(&self, field: &str) -> Result<(), FieldError> {
        saddle_core::check::finite_all(&format!("{field}.accel"), &self.accel)?;
        saddle_core::check::finite_all(&format!("{field}.torque"), &self.torque)
    }

    /// As the plant's disturbance type.
    pub fn as_disturbance(&self) -> saddle_quad::dynamics::Disturbance {
        saddle_quad::dynamics::Disturbance {
            accel: self.accel.into(),
            torque: self.torque.into(),
        }
    }
}

impl PerturbConfig {
    /// The earliest onset of [`PerturbConfig::faults`] (s), `None` without faults: where a
    /// fault run's after-fault metrics start.
    pub fn first_fault(&self) -> Option<f64> {
        self.faults
            .iter()
            .map(faults::Fault::onset)
            .reduce(f64::min)
    }

    /// Checks every field against the run's `duration` and `control_period` (s): events
    /// after the end of the run, and noise above the Nyquist frequency of the control
    /// period (where it is sampled), are errors rather than silently without effect.
    pub fn validate(&self, duration: f64, control_period: f64) -> Result<(), FieldError> {
        let ch = self.map.channels();
        self.adversary.validate("perturb.adversary", self.map)?;
        for (i, s) in self.signals.iter().enumerate() {
            let field = format!("perturb.signals[{i}]");
            s.validate(&field, ch)?;
            s.validate_timing(&field, duration, control_period)?;
        }
        if let Some(b) = self.max_norm {
            saddle_core::check::positive("perturb.max_norm", b)?;
        }
        if let Some(b) = &self.channel_bound {
            if self.map != AdversaryMap::Matched {
                return Err(FieldError::invalid(
                    "perturb.channel_bound",
                    "bounds the actuator map's channels; the force/torque map acts beside the rotors",
                ));
            }
            for (i, v) in b.iter().enumerate() {
                saddle_core::check::positive_bound(&format!("perturb.channel_bound[{i}]"), *v)?;
            }
        }
        if let Some(g) = &self.gust {
            g.validate("perturb.gust")?;
        }
        self.measurement.validate("perturb.measurement")?;
        for (i, w) in self.measurement.dropouts.iter().enumerate() {
            if w.start >= duration {
                return Err(FieldError::invalid(
                    format!("perturb.measurement.dropouts[{i}].start"),
                    format!(
                        "{} s is not before the end of the run ({duration} s)",
                        w.start
                    ),
                ));
            }
        }
        for (i, f) in self.faults.iter().enumerate() {
            f.validate(&format!("perturb.faults[{i}]"), duration)?;
        }
        if let Some(d) = &self.disturbance {
            d.validate("perturb.disturbance")?;
        }
        Ok(())
    }

    /// True when the controller may see something other than the true state.
    pub fn attacks_measurement(&self) -> bool {
        self.measurement.is_active()
            || self
                .faults
                .iter()
                .any(|f| matches!(f, Fault::SensorDropout { .. }))
    }
}

/// Stream numbers of the run's ChaCha8 generators, one per source.
pub mod stream {
    /// Band-limited noise signal `i` uses `SIGNAL + i`.
    pub const SIGNAL: u64 = 1;
    /// Dryden gusts.
    pub const GUST: u64 = 1 << 32;
    /// Measurement noise and random dropouts.
    pub const MEASUREMENT: u64 = 2 << 32;
    /// A reinforcement-learning environment's start draws and episode seeds
    /// ([`crate::environment`]).
    pub const ENVIRONMENT: u64 = 3 << 32;
    /// The draw of a random start (`sim.initial.spread`).
    pub const INITIAL: u64 = 4 << 32;
}

/// The ChaCha8 generator of a run with `seed` for the source on `stream` (see [`stream`]).
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// One standard normal sample (Box-Muller, one of the pair; `1 - U` keeps the log finite).
#[inline]
pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
}
