//! The resource limits of the command line (`--max-memory`, `--max-time`) as keyword
//! arguments: a request whose estimate (`saddle_lab::resources`) is above them is refused
//! with a `ValueError` naming the key that drives it, before anything is allocated or flown,
//! instead of exhausting the machine (an allocation that fails aborts the interpreter).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt, PyString};

use saddle_lab::resources::{self, Estimate, Limits};
use saddle_lab::sweep::command::{SweepFailure, SweepHooks};

/// `max_memory` (bytes, or a size such as `"16GiB"`) and `max_time` (seconds, or a duration
/// such as `"30min"`, `"inf"`) as limits; `None` for the command line's defaults (8 GiB,
/// 24 h).
pub fn limits(
    max_memory: Option<&Bound<'_, PyAny>>,
    max_time: Option<&Bound<'_, PyAny>>,
) -> PyResult<Limits> {
    let default = Limits::default();
    let memory = match max_memory {
        None => default.memory,
        Some(m) => memory(m)?,
    };
    let time = match max_time {
        None => default.time,
        Some(t) => time(t)?,
    };
    Ok(Limits { memory, time })
}

fn memory(max_memory: &Bound<'_, PyAny>) -> PyResult<u64> {
    Ok(if max_memory.is_instance_of::<PyString>() {
        resources::parse_bytes(&max_memory.extract::<String>()?)
            .map_err(|e| PyValueError::new_err(format!("max_memory: {e}")))?
    } else if max_memory.is_instance_of::<PyInt>() {
        max_memory.extract::<u64>().map_err(|_| {
            PyValueError::new_err("max_memory: expected a byte count >= 0 or a size like \"8GiB\"")
        })?
    } else {
        return Err(PyValueError::new_err(
            "max_memory: expected a byte count (int) or a size like \"8GiB\"",
        ));
    })
}

fn time(max_time: &Bound<'_, PyAny>) -> PyResult<f64> {
    Ok(if max_time.is_instance_of::<PyString>() {
        resources::parse_duration(&max_time.extract::<String>()?)
            .map_err(|e| PyValueError::new_err(format!("max_time: {e}")))?
    } else if max_time.is_instance_of::<PyInt>() || max_time.is_instance_of::<PyFloat>() {
        let t: f64 = max_time.extract()?;
        if t.is_nan() || t < 0.0 {
            return Err(PyValueError::new_err(format!(
                "max_time: {t} is not a duration (seconds >= 0, or \"inf\")"
            )));
        }
        t
    } else {
        return Err(PyValueError::new_err(
            "max_time: expected seconds (a number) or a duration like \"24h\"",
        ));
    })
}

/// The refusal's message with the keyword a Python caller raises the limit by.
fn message(origin: &str, e: &resources::ResourceError) -> String {
    format!("{origin}: {e}")
        .replace("--max-memory", "max_memory=")
        .replace("--max-time", "max_time=")
}

/// `estimate` within `limits`, or a `ValueError` naming `origin`'s key.
pub fn check(origin: &str, estimate: &Estimate, limits: &Limits) -> PyResult<()> {
    estimate
        .check(limits)
        .map_err(|e| PyValueError::new_err(message(origin, &e)))
}

/// A sweep's hooks that apply the limits and show nothing.
pub struct Limited(pub Limits);

impl SweepHooks for Limited {
    fn check_resources(&self, origin: &str, need: &Estimate) -> Result<(), SweepFailure> {
        need.check(&self.0)
            .map_err(|e| SweepFailure::Input(message(origin, &e)))
    }
}
