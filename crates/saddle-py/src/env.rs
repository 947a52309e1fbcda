//! The tracking environment ([`saddle_lab::environment`]) for the Gymnasium classes of
//! `saddle.envs`: one vehicle, or `n` stepped in one call. Observations and actions cross as
//! float64 numpy arrays; the GIL is released while the loop runs.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};

use saddle_lab::environment::{EnvError, EnvOptions, TrackingEnv, VecStepOut, VecTrackingEnv};
use saddle_lab::scenario::Scenario;
use saddle_lab::sim::SimStatus;

use crate::document;

/// Adds the environment classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    Ok(())
}

fn env_error(e: EnvError) -> PyErr {
    match e {
        EnvError::NeedsReset => PyRuntimeError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn options(
    observe_reference: bool,
    residual: bool,
    agent_adversary: bool,
    initial_spread: (f64, f64),
) -> EnvOptions {
    EnvOptions {
        observe_reference,
        residual,
        agent_adversary,
        initial_spread: [initial_spread.0, initial_spread.1],
    }
}

/// The scenario with another adversary kind (`adversary.kind`) and duration (`sim.duration`,
/// the episode's horizon), checked as the file's own keys are.
fn adjusted(s: Scenario, adversary: Option<String>, duration: Option<f64>) -> PyResult<Scenario> {
    let bad = |e: saddle_lab::scenario::ScenarioError| PyValueError::new_err(e.to_string());
    let s = match adversary {
        Some(kind) => s
            .with_overrides(&[("adversary.kind", toml::Value::String(kind))])
            .map_err(bad)?,
        None => s,
    };
    match duration {
        Some(d) => s.with_duration(d).map_err(bad),
        None => Ok(s),
    }
}

fn status_name(env: &TrackingEnv) -> &'static str {
    if env.over_tilt_limit() {
        return "tilt_limit";
    }
    match env.status() {
        None => "running",
        Some(SimStatus::Completed) => "completed",
        Some(SimStatus::Diverged { .. }) => "diverged",
        Some(SimStatus::Crashed { .. }) => "crashed",
    }
}

/// One vehicle's tracking game, a control period per step (`saddle.envs.QuadTrackEnv`
/// wraps it).
#[pyclass(name = "_Env", module = "saddle._saddle")]
pub struct Env {
    /// Behind a lock so the object can be shared with Python threads (a step takes it once,
    /// uncontended).
    inner: Mutex<EnvState>,
}

struct EnvState {
    env: TrackingEnv,
    obs: Vec<f64>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A panic inside a step would poison the lock; the state is still the last consistent
    // one, so go on with it.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (scenario, observe_reference=false, residual=false, agent_adversary=false, initial_spread=(0.0, 0.0), adversary=None, duration=None))]
    fn new(
        scenario: &Bound<'_, PyAny>,
        observe_reference: bool,
        residual: bool,
        agent_adversary: bool,
        initial_spread: (f64, f64),
        adversary: Option<String>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let s = adjusted(document::scenario(scenario)?, adversary, duration)?;
        let opts = options(observe_reference, residual, agent_adversary, initial_spread);
        let env = scenario
            .py()
            .detach(|| TrackingEnv::new(&s, opts))
            .map_err(env_error)?;
        let obs = vec![0.0; env.observation_len()];
        Ok(Self {
            inner: Mutex::new(EnvState { env, obs }),
        })
    }

    /// Length of the observation (12, or 24 with the reference).
    #[getter]
    fn observation_len(&self) -> usize {
        lock(&self.inner).env.observation_len()
    }

    /// Channels of the agent adversary (4 or 6).
    #[getter]
    fn adversary_len(&self) -> usize {
        lock(&self.inner).env.adversary_len()
    }

    /// The bounds ū (N, N m) an action of 1 stands for.
    #[getter]
    fn input_bound(&self) -> [f64; 4] {
        lock(&self.inner).env.input_bound()
    }

    /// γ of the game.
    #[getter]
    fn gamma(&self) -> f64 {
        lock(&self.inner).env.gamma()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        lock(&self.inner).env.control_period()
    }

    /// The scenario's duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        lock(&self.inner).env.duration()
    }

    /// Starts an episode; returns its first observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut st = lock(&self.inner);
        let EnvState { env, obs } = &mut *st;
        py.detach(|| env.reset(seed, obs)).map_err(env_error)?;
        Ok(PyArray1::from_slice(py, &st.obs))
    }

    /// Flies one period: `(obs, reward, terminated, truncated)`.
    #[pyo3(signature = (action, adversary=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
        adversary: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        // Copied out of the numpy buffers, which Python may change once the GIL is released.
        let a = action.as_slice()?.to_vec();
        let ua = match &adversary {
            Some(x) => Some(x.as_slice()?.to_vec()),
            None => None,
        };
        let mut st = lock(&self.inner);
        let EnvState { env, obs } = &mut *st;
        let out = py
            .detach(|| env.step(a.as_slice(), ua.as_deref(), obs))
            .map_err(env_error)?;
        Ok((
            PyArray1::from_slice(py, obs),
            out.reward,
            out.terminated,
            out.truncated,
        ))
    }

    /// Flies up to `n` periods with the same action, in Rust, the GIL released; returns the
    /// summed reward and the periods flown (the episode may end first). It measures the
    /// loop's own cost per step, for the overhead of [`step`] from Python.
    fn repeat(&self, py: Python<'_>, action: [f64; 4], n: usize) -> PyResult<(f64, usize)> {
        let mut st = lock(&self.inner);
        let EnvState { env, obs } = &mut *st;
        py.detach(|| {
            let mut total = 0.0;
            for k in 0..n {
                let out = env.step(&action, None, obs)?;
                total += out.reward;
                if out.terminated || out.truncated {
                    return Ok((total, k + 1));
                }
            }
            Ok((total, n))
        })
        .map_err(env_error)
    }

    /// What the episode has done: time `t` (s), `tilt` (rad), `status` ("running",
    /// "completed", "tilt_limit", "diverged", "crashed"), the episode's `seed`, the integrals
    /// `cost_integral` and `ua_energy` and `periods` flown, and the last command `u`
    /// (N, N m) and adversary input `u_a`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let st = lock(&self.inner);
        let env = &st.env;
        let d = PyDict::new(py);
        d.set_item("t", env.time())?;
        d.set_item("tilt", env.tilt())?;
        d.set_item("status", status_name(env))?;
        d.set_item("seed", env.episode_seed())?;
        if let Some(s) = env.stats() {
            d.set_item("cost_integral", s.cost_integral)?;
            d.set_item("ua_energy", s.ua_energy)?;
            d.set_item("periods", s.periods)?;
        }
        if let Some((u, ua)) = env.last_inputs() {
            d.set_item("u", PyArray1::from_slice(py, &u))?;
            d.set_item("u_a", PyArray1::from_slice(py, &ua[..env.adversary_len()]))?;
        }
        Ok(d)
    }
}

/// `n` vehicles stepped in one call, with next-step autoreset
/// (`saddle.envs.QuadTrackVectorEnv` wraps it).
#[pyclass(name = "_VecEnv", module = "saddle._saddle")]
pub struct VecEnv {
    inner: Mutex<VecTrackingEnv>,
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (scenario, num_envs, observe_reference=false, residual=false, agent_adversary=false, initial_spread=(0.0, 0.0), adversary=None, duration=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        scenario: &Bound<'_, PyAny>,
        num_envs: usize,
        observe_reference: bool,
        residual: bool,
        agent_adversary: bool,
        initial_spread: (f64, f64),
        adversary: Option<String>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let s = adjusted(document::scenario(scenario)?, adversary, duration)?;
        let opts = options(observe_reference, residual, agent_adversary, initial_spread);
        let inner = scenario
            .py()
            .detach(|| VecTrackingEnv::new(&s, opts, num_envs))
            .map_err(env_error)?;
        Ok(Self {
            inner: Mutex::new(inner),
        })
    }

    /// Number of vehicles.
    #[getter]
    fn num_envs(&self) -> usize {
        lock(&self.inner).envs().len()
    }

    /// Length of one observation.
    #[getter]
    fn observation_len(&self) -> usize {
        lock(&self.inner).envs()[0].observation_len()
    }

    /// Channels of the agent adversary.
    #[getter]
    fn adversary_len(&self) -> usize {
        lock(&self.inner).envs()[0].adversary_len()
    }

    /// The bounds ū (N, N m) an action of 1 stands for.
    #[getter]
    fn input_bound(&self) -> [f64; 4] {
        lock(&self.inner).envs()[0].input_bound()
    }

    /// γ of the game.
    #[getter]
    fn gamma(&self) -> f64 {
        lock(&self.inner).envs()[0].gamma()
    }

    /// The control period (s).
    #[getter]
    fn dt(&self) -> f64 {
        lock(&self.inner).envs()[0].control_period()
    }

    /// Resets every vehicle (vehicle `i` with `seed + i`); returns the `n x d` observations.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut inner = lock(&self.inner);
        let (n, d) = (inner.envs().len(), inner.envs()[0].observation_len());
        let mut obs = vec![0.0; n * d];
        let v: &mut VecTrackingEnv = &mut inner;
        py.detach(|| v.reset(seed, &mut obs)).map_err(env_error)?;
        PyArray1::from_vec(py, obs).reshape([n, d])
    }

    /// Steps every vehicle: `(obs, rewards, terminated, truncated)`; `actions` is `n x 4`,
    /// `adversary` `n x adversary_len` in the two-agent form.
    #[pyo3(signature = (actions, adversary=None))]
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        adversary: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        // Copied out of the numpy buffers, which Python may change once the GIL is released.
        let a = actions.as_slice()?.to_vec();
        let ua = match &adversary {
            Some(x) => Some(x.as_slice()?.to_vec()),
            None => None,
        };
        let mut inner = lock(&self.inner);
        let (n, d) = (inner.envs().len(), inner.envs()[0].observation_len());
        let mut obs = vec![0.0; n * d];
        let (mut rewards, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
        let v: &mut VecTrackingEnv = &mut inner;
        py.detach(|| {
            v.step(
                &a,
                ua.as_deref(),
                VecStepOut {
                    obs: &mut obs,
                    rewards: &mut rewards,
                    terminated: &mut term,
                    truncated: &mut trunc,
                },
            )
        })
        .map_err(env_error)?;
        Ok((
            PyArray1::from_vec(py, obs).reshape([n, d])?,
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, term),
            PyArray1::from_vec(py, trunc),
        ))
    }
}
