//! The hover H∞ bound of a closed loop identified from its impulse responses: for the
//! controllers with no linear model here (SE(3), PID, whose dynamic states the `Controller`
//! trait does not expose), and as an independent check of the analytic bounds.
//!
//! The loop is flown as the attacked flight of [`mod@super::search`] (its plant, controller and
//! cost, no game adversary, no other perturbation) on a hover reference at the mission's
//! heading, started on it: an equilibrium. One control period of `±a` on input channel `j`
//! (in the game's units `ũ = S⁻¹ u`) at `t = 0`, held as the loop holds every input, and the
//! central difference of the two responses
//!
//! ```text
//!   h_j[k] = (z⁺_k − z⁻_k) / (2a),   z = [Q^{1/2} e; R^{1/2} ũ_o],  sampled every period T
//! ```
//!
//! is column `j` of the impulse response of the loop linearised at hover (the odd part of the
//! response: even-order terms cancel, so the error is `O(a²)`). Its transform
//! `H(ω) = Σ_k h[k] e^{−jωkT}` is the frequency response of the sampled-data loop from a
//! held input to the sampled output, the loop `saddle` flies, and `sup_ω σ_max(H(ω))` its
//! H∞ norm: found on a log grid and refined by golden section, so it is a lower bound that
//! the refinement makes tight when the peak is resolved. The analytic bounds idealise the
//! control as continuous; the two differ by the zero-order hold's phase lag (`ωT/2` at the
//! loops' frequencies): 1.7e-4 relative on the LQR and H∞ hover loops of the paper's
//! comparison, with a 2 ms period (`tests/attack_identified.rs`).
//!
//! What it assumes: the response has decayed by the end of the flight (checked: the last
//! tenth of `h` must stay below [`IdentifyConfig::tail_tolerance`] of its peak, else
//! [`IdentifyError::NotDecayed`]); the loop is smooth at hover (the rotor clamp and the tilt
//! limit do not act at amplitude `a`).

use nalgebra::{Complex, DMatrix};
use rayon::prelude::*;

use super::linear::{largest_singular, polar, refine_peak, HinfNorm};
use crate::perturb::Signal;
use crate::scenario::fly::{FlyError, Prepared};
use crate::scenario::{ControllerKind, Scenario, ScenarioError};

/// Settings of the identification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdentifyConfig {
    /// Length of each impulse-response flight (s).
    pub duration: f64,
    /// Pulse amplitude `a` in the game's input units.
    pub amplitude: f64,
    /// Largest `|h|` allowed over the response's last tenth, relative to its peak.
    pub tail_tolerance: f64,
    /// Frequency grid: points between `0.01` rad/s and a tenth of the Nyquist frequency.
    pub grid_points: usize,
}

impl Default for IdentifyConfig {
    /// 60 s flights (the hover loops' slowest poles are under 1 rad/s), `a = 1e-3`, tail
    /// below 1e-3 of the peak, 120 grid points.
    fn default() -> Self {
        Self {
            duration: 60.0,
            amplitude: 1e-3,
            tail_tolerance: 1e-3,
            grid_points: 120,
        }
    }
}

/// Why a bound could not be identified.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The hover flight could not be built.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Building or flying failed.
    #[error(transparent)]
    Fly(#[from] FlyError),
    /// A pulse flight stopped (diverged or crashed): the loop is not stable at hover.
    #[error(
        "the loop is not stable at hover: the pulse flight on channel {channel} stopped at {t} s"
    )]
    Unstable {
        /// Input channel (1-based).
        channel: usize,
        /// When it stopped (s).
        t: f64,
    },
    /// The impulse response has not decayed within the flight.
    #[error(
        "the impulse response has not decayed in {duration} s (last tenth at {tail:e} of its \
         peak): the loop is unstable or slower than the flight"
    )]
    NotDecayed {
        /// Flight length (s).
        duration: f64,
        /// Largest `|h|` over the last tenth, relative to the peak.
        tail: f64,
    },
}

/// The hover flight of `s` (module docs): [`super::attacked_scenario`] on a hover reference
/// at heading `yaw`, `duration` long, logged every control period.
pub fn hover_scenario(
    s: &Scenario,
    yaw: f64,
    duration: f64,
    source: &str,
) -> Result<Scenario, ScenarioError> {
    let cfg = super::AttackConfig {
        window: duration,
        tail: 0.0,
        ..super::AttackConfig::default()
    };
    let a = super::attacked_scenario(s, &cfg, source)?;
    let mut doc = a.document.clone();
    let mut reference = toml::Table::new();
    reference.insert("kind".into(), "hover".into());
    reference.insert("yaw".into(), yaw.into());
    doc.insert("reference".into(), toml::Value::Table(reference));
    let rate = 1.0 / a.sim.control_period;
    crate::scenario::set_path(&mut doc, "output.rate_hz", rate.into())
        .map_err(|r| ScenarioError::invalid(&s.origin, "output.rate_hz", r.to_string()))?;
    crate::scenario::from_table(doc, &s.origin, &format!("{}_hover", s.name))
}

/// The identified hover bound of `s`'s loop (module docs), flown from `s`'s file (`source`,
/// which a learned controller's `controller.after` names). The pulse flights run on the
/// current rayon pool; the result does not depend on the thread count.
pub fn identified_bound(
    s: &Scenario,
    yaw: f64,
    source: &str,
    cfg: &IdentifyConfig,
) -> Result<HinfNorm, IdentifyError> {
    let h = hover_scenario(s, yaw, cfg.duration, source)?;
    let prepared = if s.controller.kind == ControllerKind::Learned {
        Prepared::with_chain(&h, std::slice::from_ref(s))?
    } else {
        Prepared::new(&h)?
    };
    let o = s.origin.as_str();
    let q = s
        .controller
        .q
        .matrix(12, o, "controller.q")
        .map_err(IdentifyError::Scenario)?;
    let r = s
        .controller
        .r
        .matrix(4, o, "controller.r")
        .map_err(IdentifyError::Scenario)?;
    let scale = s.controller.input_scale.scale(&s.vehicle).0;
    let period = prepared.sim().config().control_period;
    let channels = prepared.sim().config().perturb.map.channels().min(4);
    let qh: Vec<f64> = (0..12).map(|i| q[(i, i)].max(0.0).sqrt()).collect();
    let rh: Vec<f64> = (0..4).map(|i| r[(i, i)].max(0.0).sqrt()).collect();
    // z_k of one pulse flight, one row of 16 per period.
    let respond = |channel: usize, sign: f64| -> Result<Vec<[f64; 16]>, IdentifyError> {
        let mut row = vec![0.0; prepared.sim().config().perturb.map.channels()];
        row[channel] = sign * cfg.amplitude * scale[channel];
        let r = prepared.fly(vec![Signal::PiecewiseConstant {
            period,
            start: 0.0,
            values: vec![row],
        }])?;
        if let Some(t) = r.status.stopped_at() {
            return Err(IdentifyError::Unstable {
                channel: channel + 1,
                t,
            });
        }
        Ok(r.log
            .rows
            .iter()
            .map(|row| {
                let mut z = [0.0; 16];
                for i in 0..12 {
                    z[i] = qh[i] * row.error[i];
                }
                for i in 0..4 {
                    z[12 + i] = rh[i] * row.u_o[i] / scale[i];
                }
                z
            })
            .collect())
    };
    let pulses: Vec<(usize, f64)> = (0..channels).flat_map(|c| [(c, 1.0), (c, -1.0)]).collect();
    let flown: Vec<Vec<[f64; 16]>> = pulses
        .par_iter()
        .map(|&(c, sign)| respond(c, sign))
        .collect::<Result<_, _>>()?;
    // h[j][k][i]: channel j, sample k, output i.
    let h: Vec<Vec<[f64; 16]>> = (0..channels)
        .map(|j| {
            let (p, m) = (&flown[2 * j], &flown[2 * j + 1]);
            p.iter()
                .zip(m)
                .map(|(zp, zm)| {
                    let mut d = [0.0; 16];
                    for i in 0..16 {
                        d[i] = (zp[i] - zm[i]) / (2.0 * cfg.amplitude);
                    }
                    d
                })
                .collect()
        })
        .collect();
    let len = h.iter().map(Vec::len).min().unwrap_or(0);
    let abs_max = |rows: &[[f64; 16]]| {
        rows.iter()
            .flat_map(|z| z.iter())
            .fold(0.0_f64, |m, v| m.max(v.abs()))
    };
    let peak = h.iter().map(|c| abs_max(&c[..len])).fold(0.0, f64::max);
    let tail = h
        .iter()
        .map(|c| abs_max(&c[len - len / 10..len]))
        .fold(0.0, f64::max)
        / peak;
    // NaN (a zero or non-finite response) fails too.
    if tail.is_nan() || tail > cfg.tail_tolerance {
        return Err(IdentifyError::NotDecayed {
            duration: cfg.duration,
            tail,
        });
    }
    // The transform's sum stops where every entry has decayed below 1e-9 of the peak: what
    // it leaves out is below the round-off of the sum's larger terms.
    let len = (0..len)
        .rev()
        .find(|&k| h.iter().any(|c| c[k].iter().any(|v| v.abs() > 1e-9 * peak)))
        .map_or(len, |k| k + 1);
    // Sample-major, one block of `16 · channels` per period, for one pass per frequency.
    let width = 16 * channels;
    let flat: Vec<f64> = (0..len)
        .flat_map(|k| h.iter().flat_map(move |c| c[k]))
        .collect();
    let response = |omega: f64| -> DMatrix<Complex<f64>> {
        let (mut re, mut im) = (vec![0.0; width], vec![0.0; width]);
        let (ds, dc) = (omega * period).sin_cos();
        let (mut c, mut s) = (1.0_f64, 0.0_f64);
        for (k, block) in flat.chunks_exact(width).enumerate() {
            // e^{−jωkT} = c − j s.
            for ((r, i), v) in re.iter_mut().zip(im.iter_mut()).zip(block) {
                *r += c * v;
                *i -= s * v;
            }
            (c, s) = (c * dc - s * ds, s * dc + c * ds);
            // Renormalise against the drift of repeated products.
            if k % 1024 == 1023 {
                let n = c.hypot(s);
                (c, s) = (c / n, s / n);
            }
        }
        DMatrix::from_fn(16, channels, |i, j| {
            Complex::new(re[16 * j + i], im[16 * j + i])
        })
    };
    let nyquist = core::f64::consts::PI / period;
    let grid = super::linear::grid(0.01, 0.1 * nyquist, cfg.grid_points.max(2));
    let (frequency, _) = refine_peak(|w| largest_singular(&response(w)).0, &grid);
    let (peak_sigma, v) = largest_singular(&response(frequency));
    let (direction, phase) = polar(&v);
    Ok(HinfNorm {
        gain: peak_sigma,
        lower: peak_sigma,
        frequency,
        peak_sigma,
        direction,
        phase,
    })
}
