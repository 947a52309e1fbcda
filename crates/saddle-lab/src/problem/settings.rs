//! Optional tables: `[online]` (learner settings), `[pi]` (policy iteration settings) and
//! `[answer]` (an independently known solution, used by the suite).
//!
//! Every setting is optional; an absent one means "the solver's documented default", so
//! defaults live in one place (the solvers), not in every file.

use super::error::{field_error, FieldError, Reason};
use super::matrix;
use super::schema::{RawAnswer, RawPi};
use nalgebra::{DMatrix, DVector};
use saddle_core::learner::overrides::InitOverride;
use saddle_core::learner::{LearnerConfig, LearnerOverrides};

/// `[online]`: settings of an online learning run.
///
/// The learner's keys are [`LearnerOverrides`]: the names of
/// [`saddle_core::learner::LearnerConfig`]'s fields (`alpha`, `run.duration`, `run.step`,
/// `stack.capacity`, `exploration.until`, `exploration.amplitude`,
/// `stack.off_trajectory.half_width`, `init.warm_start.w0`, ...), the same keys as a
/// scenario's `[controller.learner]`, laid over the method's configuration. `integrator` and
/// `stop` choose how `saddle solve` integrates and ends the run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OnlineSettings {
    /// The learner keys given.
    pub learner: LearnerOverrides,
    /// Integrator (`"dopri5"` or `"rk4"`); absent: RK4 when `run.step` is given, else Dopri5.
    pub integrator: Option<OnlineIntegrator>,
    /// When the run ends (`"converged"` or `"horizon"`); absent: at convergence.
    pub stop: Option<OnlineStop>,
}

impl OnlineSettings {
    /// The dotted keys given (`online.` omitted), learner keys first.
    pub fn keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = self
            .learner
            .keys()
            .into_iter()
            .map(|k| k.into_owned())
            .collect();
        if self.integrator.is_some() {
            keys.push("integrator".into());
        }
        if self.stop.is_some() {
            keys.push("stop".into());
        }
        keys
    }

    /// `stack.off_trajectory.half_width`, one entry per state (a single value is every
    /// state's).
    pub fn sample_box(&self, n: usize) -> Option<Vec<f64>> {
        let h = self
            .learner
            .stack
            .off_trajectory
            .as_ref()?
            .half_width
            .as_ref()?;
        Some(if h.len() == 1 {
            vec![h[0]; n]
        } else {
            h.clone()
        })
    }
}

/// Flat `[online]` spellings that are not learner keys, with the learner key that sets the
/// same field: a file that uses one gets the right name in the error.
const RENAMED: [(&str, &str); 8] = [
    ("duration", "run.duration"),
    ("step", "run.step"),
    ("stack_capacity", "stack.capacity"),
    ("explore_time", "exploration.until"),
    ("explore_amplitude", "exploration.amplitude"),
    ("sample_box", "stack.off_trajectory.half_width"),
    ("initial_weights", "init.warm_start.w0"),
    ("perturbation", "init.warm_start.perturbation"),
];

/// `online.integrator`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnlineIntegrator {
    /// Adaptive Dormand-Prince 5(4) between the learner's schedule instants.
    Dopri5,
    /// Fixed-step RK4 with `online.step`.
    Rk4,
}

/// `online.stop`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnlineStop {
    /// At the first stack period at which the learner's convergence criteria hold.
    Converged,
    /// At `online.duration` (the criteria are checked there).
    Horizon,
}

/// One of `choices` (`(name, value)`), or an error naming the field and the choices.
fn choice<T: Copy>(
    field: &str,
    v: &Option<String>,
    choices: &[(&str, T)],
) -> Result<Option<T>, FieldError> {
    let Some(v) = v else { return Ok(None) };
    match choices.iter().find(|(name, _)| name == v) {
        Some((_, t)) => Ok(Some(*t)),
        None => {
            let names: Vec<String> = choices.iter().map(|(n, _)| format!("`{n}`")).collect();
            Err(field_error(
                field,
                Reason::Invalid(format!("`{v}` is not one of {}", names.join(", "))),
            ))
        }
    }
}

/// `[pi]`: settings of offline policy iteration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PiSettings {
    /// Number of sampled states for each least-squares policy evaluation.
    pub samples: Option<usize>,
    /// Half-widths (one per state) of the sampling box.
    pub sample_box: Option<Vec<f64>>,
    /// Iteration limit.
    pub max_iterations: Option<usize>,
    /// Convergence tolerance `ε0` on the change of the value.
    pub tolerance: Option<f64>,
    /// Initial (stabilizing) critic weights for nonlinear PI.
    pub initial_weights: Option<DVector<f64>>,
    /// Initial stabilizing gain `K0` (`m x n`) for linear PI.
    pub initial_gain: Option<DMatrix<f64>>,
}

/// `[answer]`: a solution known independently of this code.
#[derive(Clone, Debug, PartialEq)]
pub struct Answer {
    /// Critic weights in the problem's basis.
    pub weights: DVector<f64>,
    /// `P` of `V = xᵀPx` (linear problems).
    pub p: Option<DMatrix<f64>>,
    /// `γ*`, the smallest attenuation with a stabilizing solution (linear zero-sum).
    pub gamma_star: Option<f64>,
    /// Where the answer comes from.
    pub source: Option<String>,
}

fn pos_opt(field: &str, v: Option<f64>) -> Result<Option<f64>, FieldError> {
    v.map(|v| matrix::positive(field, v)).transpose()
}

/// Most sampled states one policy evaluation may ask for: each is a row of an
/// `samples x L` least-squares matrix, so ten million rows is already gigabytes.
pub const MAX_PI_SAMPLES: usize = 10_000_000;

/// `v` if it is at most `limit` (a count that would exhaust memory is a typo).
fn at_most(field: &str, v: Option<usize>, limit: usize) -> Result<Option<usize>, FieldError> {
    match v {
        Some(n) if n > limit => Err(field_error(
            field,
            Reason::Invalid(format!("{n} is above the limit of {limit}")),
        )),
        v => Ok(v),
    }
}

fn count_opt(field: &str, v: Option<usize>) -> Result<Option<usize>, FieldError> {
    match v {
        Some(0) => Err(field_error(
            field,
            Reason::Value(saddle_core::check::Problem::NotPositive(0.0)),
        )),
        v => Ok(v),
    }
}

fn box_opt(field: &str, v: &Option<Vec<f64>>, n: usize) -> Result<Option<Vec<f64>>, FieldError> {
    let Some(v) = v else { return Ok(None) };
    matrix::vector(field, v, n, "one half-width per state")?;
    for (i, &x) in v.iter().enumerate() {
        matrix::positive(&format!("{field}[{i}]"), x)?;
    }
    Ok(Some(v.clone()))
}

/// Reads and checks `[online]` for a problem of `n` states and `l` basis terms: key names
/// and types, then every value over the default learner configuration (the method's own
/// base is applied, and the keys it ignores rejected, by `solve`).
pub(super) fn online(
    table: &toml::Table,
    n: usize,
    l: usize,
) -> Result<OnlineSettings, FieldError> {
    let mut table = table.clone();
    for (old, new) in RENAMED {
        if table.contains_key(old) {
            return Err(field_error(
                format!("online.{old}"),
                Reason::Invalid(format!(
                    "is not a key: [online] uses the learner's own names (as a scenario's \
                     [controller.learner] does); write `{new}`"
                )),
            ));
        }
    }
    let text = |v: toml::Value| v.as_str().map(str::to_string).ok_or(v);
    let string = |key: &str, v: Option<toml::Value>| -> Result<Option<String>, FieldError> {
        v.map(text).transpose().map_err(|v| {
            field_error(
                format!("online.{key}"),
                Reason::Invalid(format!("must be a string, got {v}")),
            )
        })
    };
    let integrator = string("integrator", table.remove("integrator"))?;
    let stop = string("stop", table.remove("stop"))?;
    let learner: LearnerOverrides = serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." {
                "online".to_string()
            } else {
                format!("online.{path}")
            };
            field_error(field, Reason::Invalid(e.inner().to_string()))
        })?;
    let under = |e: saddle_core::check::FieldError| {
        field_error(format!("online.{}", e.field), Reason::Value(e.problem))
    };
    let cfg = learner.apply(&LearnerConfig::default()).map_err(under)?;
    cfg.validate().map_err(under)?;
    if let Some(h) = learner
        .stack
        .off_trajectory
        .as_ref()
        .and_then(|o| o.half_width.as_ref())
    {
        if h.len() != 1 {
            matrix::vector(
                "online.stack.off_trajectory.half_width",
                h,
                n,
                "one half-width for every state, or one per state",
            )?;
        }
    }
    if let Some(InitOverride::WarmStart { w0: Some(w), .. }) = &learner.init {
        matrix::vector("online.init.warm_start.w0", w, l, "one per basis term")?;
    }
    let s = OnlineSettings {
        learner,
        integrator: choice(
            "online.integrator",
            &integrator,
            &[
                ("dopri5", OnlineIntegrator::Dopri5),
                ("rk4", OnlineIntegrator::Rk4),
            ],
        )?,
        stop: choice(
            "online.stop",
            &stop,
            &[
                ("converged", OnlineStop::Converged),
                ("horizon", OnlineStop::Horizon),
            ],
        )?,
    };
    let run = s.learner.run;
    if s.integrator == Some(OnlineIntegrator::Dopri5) && run.step.is_some() {
        return Err(field_error(
            "online.run.step",
            Reason::Invalid(
                "is the RK4 step, and online.integrator = \"dopri5\" chooses its own steps; remove one of them"
                    .into(),
            ),
        ));
    }
    if let (Some(d), Some(h)) = (run.duration, run.step) {
        if h > d {
            return Err(field_error(
                "online.run.step",
                Reason::Invalid(format!("step {h} is longer than the duration {d}")),
            ));
        }
    }
    Ok(s)
}

pub(super) fn pi(raw: &RawPi, n: usize, m: usize, l: usize) -> Result<PiSettings, FieldError> {
    Ok(PiSettings {
        samples: at_most(
            "pi.samples",
            count_opt("pi.samples", raw.samples)?,
            MAX_PI_SAMPLES,
        )?,
        sample_box: box_opt("pi.sample_box", &raw.sample_box, n)?,
        max_iterations: count_opt("pi.max_iterations", raw.max_iterations)?,
        tolerance: pos_opt("pi.tolerance", raw.tolerance)?,
        initial_weights: raw
            .initial_weights
            .as_ref()
            .map(|w| matrix::vector("pi.initial_weights", w, l, "one per basis term"))
            .transpose()?,
        initial_gain: raw
            .initial_gain
            .as_ref()
            .map(|rows| {
                let k = matrix::from_rows("pi.initial_gain", rows)?;
                matrix::shape("pi.initial_gain", &k, m, Some(n), "K0 is m x n")?;
                Ok(k)
            })
            .transpose()?,
    })
}

/// Validates `[answer]`; `n` states, `l` basis terms, `linear` allows `P`.
pub(super) fn answer(
    raw: &RawAnswer,
    n: usize,
    l: usize,
    linear: bool,
) -> Result<Answer, FieldError> {
    let p = match &raw.P {
        Some(_) if !linear => {
            return Err(field_error(
                "answer.P",
                Reason::NotApplicable {
                    kind: "nonlinear",
                    hint: "; give answer.weights in the problem's basis",
                },
            ))
        }
        Some(rows) => {
            let p = matrix::from_rows("answer.P", rows)?;
            matrix::shape("answer.P", &p, n, Some(n), "P is n x n")?;
            matrix::positive_semidefinite("answer.P", &p)?;
            Some(p)
        }
        None => None,
    };
    let weights = match (&raw.weights, &p) {
        (Some(w), _) => {
            let w = matrix::vector("answer.weights", w, l, "one per basis term")?;
            if let Some(p) = &p {
                let from_p = super::linear::weights_from_p(p);
                let diff = (&w - &from_p).amax();
                if diff > 1e-9 * from_p.amax().max(1.0) {
                    return Err(field_error(
                        "answer.weights",
                        Reason::Invalid(format!(
                            "disagree with answer.P (largest difference {diff:.3e}; weight of x_i^2 is P_ii, of x_i*x_j is 2 P_ij)"
                        )),
                    ));
                }
            }
            w
        }
        (None, Some(p)) => super::linear::weights_from_p(p),
        (None, None) => {
            return Err(field_error(
                "answer",
                Reason::Missing("key: answer.weights or answer.P"),
            ))
        }
    };
    Ok(Answer {
        weights,
        p,
        gamma_star: pos_opt("answer.gamma_star", raw.gamma_star)?,
        source: raw.source.clone(),
    })
}
