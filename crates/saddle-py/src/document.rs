//! Scenario arguments: a path or a shipped name (a placeholder until the full converter of
//! dicts lands).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use saddle_lab::scenario::{self, Scenario};

/// A scenario from a path or a shipped name (`"paper/main"`).
pub fn scenario(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    let name: String = obj.extract()?;
    let p = std::path::PathBuf::from(&name);
    let path = if p.is_file() || name.ends_with(".toml") {
        p
    } else {
        scenario::shipped_dir().join(format!("{name}.toml"))
    };
    scenario::load(&path).map_err(|e| PyValueError::new_err(e.to_string()))
}
