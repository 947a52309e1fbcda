//! Exogenous signals added to the adversary `u_a`, in the channels of the run's
//! [`AdversaryMap`](super::AdversaryMap) (4 or 6). Each is evaluated at the start of a control
//! period and held over it (zero-order hold), so the energy `∫‖u_a‖²` of the run is exact
//! for the signal the plant received.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::AdversaryVector;
use saddle_core::check::{finite_all, non_negative, positive, FieldError};

/// One exogenous signal; `amplitude`/`std` lists one entry per adversary channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Signal {
    /// `a sin(2π f t + φ)` per channel (a sum of sinusoids is a list of these).
    Sinusoid {
        /// Amplitude per channel.
        amplitude: Vec<f64>,
        /// Frequency `f` (Hz, >= 0).
        frequency_hz: f64,
        /// Phase `φ` (rad). Default 0.
        #[serde(default)]
        phase: f64,
    },
    /// `a` for `t >= time`, 0 before.
    Step {
        /// Level per channel.
        amplitude: Vec<f64>,
        /// Switch-on time (s, >= 0).
        time: f64,
    },
    /// `a e^{-λ s} sin(2π f s)`, `s = t - start >= 0`: finite energy
    /// `a² ω² / (4 λ (λ² + ω²))` per channel (`ω = 2π f`), for the attenuation test.
    DecayingSinusoid {
        /// Amplitude per channel.
        amplitude: Vec<f64>,
        /// Frequency `f` (Hz, > 0).
        frequency_hz: f64,
        /// Decay rate `λ` (1/s, > 0).
        decay_rate: f64,
        /// Start time (s, >= 0). Default 0.
        #[serde(default)]
        start: f64,
    },
    /// Band-limited white noise: Gaussian white noise through the first-order low pass
    /// `1/(1 + s/ω_c)`, discretised exactly at the control period (an Ornstein-Uhlenbeck
    /// process), stationary from `t = 0` with standard deviation `std` per channel. Seeded.
    BandLimitedNoise {
        /// Stationary standard deviation per channel.
        std: Vec<f64>,
        /// Corner frequency `f_c = ω_c / 2π` (Hz, > 0).
        cutoff_hz: f64,
    },
    /// A recorded signal: row `k` of `values` for `t` in `[start + k T, start + (k + 1) T)`,
    /// 0 before and after. The attack search saves the attacks it finds in this form, so
    /// a scenario replays them exactly (with `period` the control period, one row a period).
    PiecewiseConstant {
        /// Length `T` of a piece (s, > 0).
        period: f64,
        /// Time the first piece starts (s, >= 0). Default 0.
        #[serde(default)]
        start: f64,
        /// One row per piece, one entry per adversary channel.
        values: Vec<Vec<f64>>,
    },
}

impl Signal {
    /// Checks the signal's times against a run of `duration` s and its noise cutoff against
    /// the Nyquist frequency `1/(2Δ)` of the control period `Δ` at which it is sampled.
    pub fn validate_timing(
        &self,
        field: &str,
        duration: f64,
        control_period: f64,
    ) -> Result<(), FieldError> {
        let after_end = |key: &str, t: f64| {
            if t < duration {
                Ok(())
            } else {
                Err(FieldError::invalid(
                    format!("{field}.{key}"),
                    format!("{t} s is not before the end of the run ({duration} s)"),
                ))
            }
        };
        match self {
            Signal::Step { time, .. } => after_end("time", *time),
            Signal::DecayingSinusoid { start, .. } => after_end("start", *start),
            Signal::BandLimitedNoise { cutoff_hz, .. } => {
                let nyquist = 0.5 / control_period;
                if *cutoff_hz > nyquist {
                    Err(FieldError::invalid(
                        format!("{field}.cutoff_hz"),
                        format!(
                            "{cutoff_hz} Hz is above the Nyquist frequency {nyquist} Hz of the \
                             {control_period} s control period the noise is sampled at"
                        ),
                    ))
                } else {
                    Ok(())
                }
            }
            Signal::PiecewiseConstant { start, .. } => after_end("start", *start),
            Signal::Sinusoid { .. } => Ok(()),
        }
    }

    /// Checks the lengths against `channels` and the ranges.
    pub fn validate(&self, field: &str, channels: usize) -> Result<(), FieldError> {
        let len = |name: &str, v: &Vec<f64>| -> Result<(), FieldError> {
            let f = format!("{field}.{name}");
            if v.len() != channels {
                return Err(FieldError::invalid(
                    f,
                    format!(
                        "needs one entry per adversary channel ({channels}), got {}",
                        v.len()
                    ),
                ));
            }
            finite_all(&f, v)
        };
        match self {
            Signal::Sinusoid {
                amplitude,
                frequency_hz,
                phase,
            } => {
                len("amplitude", amplitude)?;
                non_negative(&format!("{field}.frequency_hz"), *frequency_hz)?;
                finite_all(&format!("{field}.phase"), &[*phase])
            }
            Signal::Step { amplitude, time } => {
                len("amplitude", amplitude)?;
                non_negative(&format!("{field}.time"), *time).map(drop)
            }
            Signal::DecayingSinusoid {
                amplitude,
                frequency_hz,
                decay_rate,
                start,
            } => {
                len("amplitude", amplitude)?;
                positive(&format!("{field}.frequency_hz"), *frequency_hz)?;
                positive(&format!("{field}.decay_rate"), *decay_rate)?;
                non_negative(&format!("{field}.start"), *start).map(drop)
            }
            Signal::BandLimitedNoise { std, cutoff_hz } => {
                len("std", std)?;
                for (i, s) in std.iter().enumerate() {
                    non_negative(&format!("{field}.std[{i}]"), *s)?;
                }
                positive(&format!("{field}.cutoff_hz"), *cutoff_hz).map(drop)
            }
            Signal::PiecewiseConstant {
                period,
                start,
                values,
            } => {
                positive(&format!("{field}.period"), *period)?;
                non_negative(&format!("{field}.start"), *start)?;
                for (k, row) in values.iter().enumerate() {
                    len(&format!("values[{k}]"), row)?;
                }
                Ok(())
            }
        }
    }
}

fn to_vector(v: &[f64]) -> AdversaryVector {
    AdversaryVector::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0))
}

/// Run-time state of one signal (a few per run: the generator inline is not worth a box).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub(crate) enum SignalRun {
    Sinusoid {
        a: AdversaryVector,
        w: f64,
        phase: f64,
    },
    Step {
        a: AdversaryVector,
        time: f64,
    },
    Decaying {
        a: AdversaryVector,
        w: f64,
        lambda: f64,
        start: f64,
    },
    Pieces {
        period: f64,
        start: f64,
        values: Vec<AdversaryVector>,
    },
    Noise {
        std: AdversaryVector,
        /// `e^{-ω_c dt}`.
        phi: f64,
        /// `sqrt(1 - φ²)`.
        drive: f64,
        x: AdversaryVector,
        rng: ChaCha8Rng,
    },
}

impl SignalRun {
    /// The run-time form of `s` for control period `dt`; `rng` is this signal's own stream.
    pub(crate) fn new(s: &Signal, dt: f64, mut rng: ChaCha8Rng) -> Self {
        let tau = core::f64::consts::TAU;
        match s {
            Signal::Sinusoid {
                amplitude,
                frequency_hz,
                phase,
            } => SignalRun::Sinusoid {
                a: to_vector(amplitude),
                w: tau * frequency_hz,
                phase: *phase,
            },
            Signal::Step { amplitude, time } => SignalRun::Step {
                a: to_vector(amplitude),
                time: *time,
            },
            Signal::DecayingSinusoid {
                amplitude,
                frequency_hz,
                decay_rate,
                start,
            } => SignalRun::Decaying {
                a: to_vector(amplitude),
                w: tau * frequency_hz,
                lambda: *decay_rate,
                start: *start,
            },
            Signal::PiecewiseConstant {
                period,
                start,
                values,
            } => SignalRun::Pieces {
                period: *period,
                start: *start,
                values: values.iter().map(|r| to_vector(r)).collect(),
            },
            Signal::BandLimitedNoise { std, cutoff_hz } => {
                let std = to_vector(std);
                let phi = libm::exp(-tau * cutoff_hz * dt);
                // Start in the stationary distribution, so the variance is the same at every t.
                let x = AdversaryVector::from_fn(|i, _| std[i] * super::normal(&mut rng));
                SignalRun::Noise {
                    std,
                    phi,
                    drive: libm::sqrt(1.0 - phi * phi),
                    x,
                    rng,
                }
            }
        }
    }

    /// The value over the period starting at `t`; the noise advances one period per call.
    #[inline]
    pub(crate) fn sample(&mut self, t: f64) -> AdversaryVector {
        match self {
            SignalRun::Sinusoid { a, w, phase } => *a * libm::sin(*w * t + *phase),
            SignalRun::Step { a, time } => {
                if t >= *time {
                    *a
                } else {
                    AdversaryVector::zeros()
                }
            }
            SignalRun::Decaying {
                a,
                w,
                lambda,
                start,
            } => {
                let s = t - *start;
                if s >= 0.0 {
                    *a * (libm::exp(-*lambda * s) * libm::sin(*w * s))
                } else {
                    AdversaryVector::zeros()
                }
            }
            SignalRun::Pieces {
                period,
                start,
                values,
            } => {
                // Sample times are k Δ computed in floating point: a relative 1e-9 keeps an
                // instant that is a piece's start in that piece, not the one before.
                let s = (t - *start) / *period;
                if s < -1e-9 {
                    return AdversaryVector::zeros();
                }
                let k = libm::floor(s + 1e-9) as usize;
                values
                    .get(k)
                    .copied()
                    .unwrap_or_else(AdversaryVector::zeros)
            }
            SignalRun::Noise {
                std,
                phi,
                drive,
                x,
                rng,
            } => {
                let out = *x;
                for i in 0..6 {
                    x[i] = *phi * x[i] + *drive * std[i] * super::normal(rng);
                }
                out
            }
        }
    }
}

/// A signal's generator outside the loop (figures, tests): the same samples the loop applies
/// for the same signal, period and generator.
#[derive(Clone, Debug)]
pub struct SignalGenerator(SignalRun);

impl SignalGenerator {
    /// The generator of `signal` (valid) held over periods of `dt` seconds, with its own
    /// generator `rng` (the loop uses `perturb::stream_rng(seed, SIGNAL_STREAM + i)`).
    pub fn new(signal: &Signal, dt: f64, rng: ChaCha8Rng) -> Self {
        Self(SignalRun::new(signal, dt, rng))
    }

    /// The value over the period starting at `t` (call once per period, in order).
    pub fn sample(&mut self, t: f64) -> AdversaryVector {
        self.0.sample(t)
    }
}
