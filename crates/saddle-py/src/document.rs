//! Python documents (dicts of the scenario and problem schemas) as TOML tables, and the one
//! way a scenario or a problem argument is read: a path, a shipped scenario's name, or a dict.
//!
//! A dict goes through the same validation as a file (`scenario::from_table`,
//! `Problem::from_toml`), so a bad value gets the command line's message naming its dotted
//! field; a value that has no TOML form (`None`, a complex number, an object) is a
//! `ValueError` naming its dotted path in the dict.

use std::path::PathBuf;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use saddle_lab::problem::Problem;
use saddle_lab::scenario::{self, Scenario};

/// What a dict document is called in error messages, in place of a file name.
pub const DICT_ORIGIN: &str = "<dict>";

/// `key` appended to the dotted path `path`; a key holding a dot is quoted, as TOML does.
fn join(path: &str, key: &str) -> String {
    let key = if key.contains('.') || key.is_empty() {
        format!("\"{key}\"")
    } else {
        key.to_string()
    };
    if path.is_empty() {
        key
    } else {
        format!("{path}.{key}")
    }
}

/// The error of a value without a TOML form at `path`.
fn unconvertible(path: &str, what: &str) -> PyErr {
    let at = if path.is_empty() { "<root>" } else { path };
    PyValueError::new_err(format!(
        "{DICT_ORIGIN}: field `{at}`: {what} has no TOML form (expected a dict, list, str, \
         int, float or bool)"
    ))
}

/// A Python value as a TOML value; `path` is its dotted path, for errors.
fn value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    // bool before int: a Python bool is an int.
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract::<bool>()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return match obj.extract::<i64>() {
            Ok(i) => Ok(toml::Value::Integer(i)),
            Err(_) => Err(unconvertible(path, "an integer outside the 64-bit range")),
        };
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract::<f64>()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return Ok(toml::Value::Table(dict(d, path)?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            out.push(value(&item?, &format!("{path}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    // numpy scalars and arrays: their Python forms (`tolist`, `item`) are the above.
    if obj.hasattr("tolist")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return value(&plain, path);
        }
    }
    let type_name = obj
        .get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string());
    Err(unconvertible(
        path,
        &format!("a value of type `{type_name}`"),
    ))
}

/// A dict's entries as a TOML table; keys must be strings.
fn dict(d: &Bound<'_, PyDict>, path: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            let shown = k.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
            PyValueError::new_err(format!(
                "{DICT_ORIGIN}: field `{}`: key {shown} is not a string",
                if path.is_empty() { "<root>" } else { path }
            ))
        })?;
        let p = join(path, &key);
        t.insert(key, value(&v, &p)?);
    }
    Ok(t)
}

/// A Python dict (of dicts, lists, strings, numbers and booleans; numpy arrays too) as a
/// TOML table.
pub fn table(obj: &Bound<'_, PyAny>) -> PyResult<toml::Table> {
    let d = obj
        .cast::<PyDict>()
        .map_err(|_| PyTypeError::new_err("expected a dict"))?;
    dict(d, "")
}

/// A path-like argument (`str` or `os.PathLike`) as a string, or `None` for anything else.
fn path_text(obj: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
    if let Ok(s) = obj.extract::<String>() {
        return Ok(Some(s));
    }
    if obj.hasattr("__fspath__")? {
        let p: PathBuf = obj.extract()?;
        return Ok(Some(p.display().to_string()));
    }
    Ok(None)
}

/// A scenario: a file path, a shipped scenario's name (`"paper/main"`), or a dict in the
/// scenario schema (named `<dict>` in errors, its relative paths taken from the working
/// directory). An invalid one is a `ValueError` with the command line's message.
pub fn scenario(obj: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Some(file) = path_text(obj)? {
        let path = scenario::resolve(&file);
        return obj
            .py()
            .detach(|| scenario::load(path))
            .map_err(|e| PyValueError::new_err(e.to_string()));
    }
    if obj.is_instance_of::<PyDict>() {
        let doc = table(obj)?;
        return obj
            .py()
            .detach(|| scenario::from_table(doc, DICT_ORIGIN, "scenario"))
            .map_err(|e| PyValueError::new_err(e.to_string()));
    }
    Err(PyTypeError::new_err(
        "scenario: expected a path, a shipped scenario's name or a dict",
    ))
}

/// A problem: a file path or a dict in the problem-file schema (named `<dict>` in errors).
/// An invalid one is a `ValueError` with the command line's message.
pub fn problem(obj: &Bound<'_, PyAny>) -> PyResult<Problem> {
    if let Some(file) = path_text(obj)? {
        return obj
            .py()
            .detach(|| Problem::from_file(&file))
            .map_err(|e| PyValueError::new_err(e.to_string()));
    }
    if obj.is_instance_of::<PyDict>() {
        let doc = table(obj)?;
        return problem_of_table(obj.py(), doc);
    }
    Err(PyTypeError::new_err(
        "problem: expected a path or a dict in the problem-file schema",
    ))
}

/// A problem from a TOML table (a dict already converted, with keys laid over it).
pub fn problem_of_table(py: Python<'_>, doc: toml::Table) -> PyResult<Problem> {
    let text = toml::to_string(&doc)
        .map_err(|e| PyValueError::new_err(format!("{DICT_ORIGIN}: cannot write as TOML: {e}")))?;
    py.detach(|| Problem::from_toml(&text, DICT_ORIGIN))
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `over` laid onto `base`: tables merged key by key, any other value replaced.
fn lay_over(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => lay_over(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A problem (a path or a dict, as [`problem`]) with `online` laid over its `[online]`
/// table: the learner's keys given as keyword arguments. Errors name the file (or `<dict>`)
/// and the field, as `saddle solve` does.
pub fn problem_with_online(
    obj: &Bound<'_, PyAny>,
    online: Option<&Bound<'_, PyDict>>,
) -> PyResult<Problem> {
    let Some(online) = online.filter(|d| !d.is_empty()) else {
        return problem(obj);
    };
    let over = dict(online, "online")?;
    let (mut doc, origin, stem) = if let Some(file) = path_text(obj)? {
        let text = std::fs::read_to_string(&file)
            .map_err(|e| PyValueError::new_err(format!("{file}: cannot read: {e}")))?;
        let doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            PyValueError::new_err(format!("{file}: {}", e.to_string().trim_end()))
        })?;
        let stem = std::path::Path::new(&file)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
        (doc, file, stem)
    } else if obj.is_instance_of::<PyDict>() {
        (table(obj)?, DICT_ORIGIN.to_string(), None)
    } else {
        return Err(PyTypeError::new_err(
            "problem: expected a path or a dict in the problem-file schema",
        ));
    };
    // A file's name defaults to its stem, as `Problem::from_file` names it.
    if let (Some(stem), Some(toml::Value::Table(p))) = (stem, doc.get_mut("problem")) {
        p.entry("name").or_insert(toml::Value::String(stem));
    }
    let mut online_table = toml::Table::new();
    online_table.insert("online".into(), toml::Value::Table(over));
    lay_over(&mut doc, online_table);
    let text = toml::to_string(&doc)
        .map_err(|e| PyValueError::new_err(format!("{origin}: cannot write as TOML: {e}")))?;
    obj.py()
        .detach(|| Problem::from_toml(&text, &origin))
        .map_err(|e| PyValueError::new_err(e.to_string()))
}
