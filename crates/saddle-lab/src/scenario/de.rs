//! Typed reading of TOML values with the dotted path of the failing field in every error.
//!
//! serde reports *what* is wrong ("invalid type", "unknown field"); `serde_path_to_error`
//! adds *where* (the chain of keys below the value being read). This module joins the two,
//! prefixes the section's own path and adds a "did you mean" to unknown keys and variants.

use serde::de::DeserializeOwned;

use super::error::{join, parse_unknown, with_suggestion, ErrorKind, ScenarioError};

/// Reads `value` (found at dotted `path` of the file `origin`) as a `T`.
pub fn read<T: DeserializeOwned>(
    value: &toml::Value,
    path: &str,
    origin: &str,
) -> Result<T, ScenarioError> {
    serde_path_to_error::deserialize::<_, T>(value.clone())
        .map_err(|e| located(&e.path().to_string(), e.inner().message(), path, origin))
}

/// The error at `inner_path` (serde_path_to_error's form) below `path`, with `message`.
fn located(inner_path: &str, message: &str, path: &str, origin: &str) -> ScenarioError {
    {
        let message = message.to_string();
        // serde_path_to_error writes `.` for "here" and `[i]` for sequence elements.
        let mut field = path.to_string();
        if inner_path != "." {
            for segment in inner_path.split('.') {
                field = match segment.find('[') {
                    Some(0) => format!("{field}{segment}"),
                    Some(i) => format!("{}{}", join(&field, &segment[..i]), &segment[i..]),
                    None => join(&field, segment),
                };
            }
        }
        let kind = if message.starts_with("missing field") {
            ErrorKind::Missing
        } else if message.starts_with("unknown field") {
            ErrorKind::UnknownKey
        } else {
            ErrorKind::Type
        };
        // An unknown field is reported at its parent: name the key itself.
        // (serde_path_to_error names unknown keys itself, but not missing ones).
        let mut name_key = |key: &str| {
            let k = join("", key);
            if field != k && !field.ends_with(&format!(".{k}")) {
                field = join(&field, key);
            }
        };
        if let Some(("field", given, _)) = parse_unknown(&message) {
            name_key(&given);
        }
        if let Some(rest) = message.strip_prefix("missing field `") {
            if let Some(end) = rest.find('`') {
                name_key(&rest[..end]);
            }
        }
        ScenarioError::new(kind, origin, field, with_suggestion(&message))
    }
}

/// Splits a tagged table (`kind = "circle"` plus that kind's fields) into its kind and the
/// remaining fields. `kinds` are the accepted names; `default` is used when `kind` is absent.
pub fn tagged<'a>(
    table: &toml::Table,
    path: &str,
    origin: &str,
    kinds: &[&'a str],
    default: Option<&'a str>,
) -> Result<(&'a str, toml::Value), ScenarioError> {
    let field = join(path, "kind");
    let kind = match table.get("kind") {
        None => default.ok_or_else(|| {
            ScenarioError::new(
                ErrorKind::Missing,
                origin,
                &field,
                format!("missing (one of {})", quoted(kinds)),
            )
        })?,
        Some(toml::Value::String(s)) => {
            kinds.iter().copied().find(|k| k == s).ok_or_else(|| {
                let msg = format!("unknown kind `{s}`, expected one of {}", quoted(kinds));
                let msg = match super::error::did_you_mean(s, kinds.iter().copied()) {
                    Some(k) => format!("{msg}; did you mean `{k}`?"),
                    None => msg,
                };
                ScenarioError::new(ErrorKind::Type, origin, &field, msg)
            })?
        }
        Some(other) => {
            return Err(ScenarioError::new(
                ErrorKind::Type,
                origin,
                &field,
                format!("expected a string, found {}", other.type_str()),
            ))
        }
    };
    let mut rest = table.clone();
    rest.remove("kind");
    Ok((kind, toml::Value::Table(rest)))
}

/// `a`, `b` and `c` as a backticked list.
pub fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The table at `key` of `doc`, or an empty one; an error naming `key` if it is not a table.
pub fn section(doc: &toml::Table, key: &str, origin: &str) -> Result<toml::Table, ScenarioError> {
    match doc.get(key) {
        None => Ok(toml::Table::new()),
        Some(toml::Value::Table(t)) => Ok(t.clone()),
        Some(other) => Err(ScenarioError::new(
            ErrorKind::Type,
            origin,
            key,
            format!("expected a table, found {}", other.type_str()),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        gamma: f64,
        #[serde(default)]
        list: Vec<[f64; 2]>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        inner: Inner,
    }

    fn err(text: &str) -> ScenarioError {
        let v: toml::Table = text.parse().unwrap();
        read::<Outer>(&toml::Value::Table(v), "controller", "f.toml").unwrap_err()
    }

    #[test]
    fn paths_name_the_field() {
        let e = err("[inner]\ngama = 1.0\n");
        assert_eq!(e.field, "controller.inner.gama");
        assert_eq!(e.kind, ErrorKind::UnknownKey);
        assert!(e.reason.contains("did you mean `gamma`"), "{e}");
        let e = err("[inner]\ngamma = \"x\"\n");
        assert_eq!(e.field, "controller.inner.gamma");
        assert_eq!(e.kind, ErrorKind::Type);
        let e = err("[inner]\n");
        assert_eq!(e.field, "controller.inner.gamma", "{e}");
        assert_eq!(e.kind, ErrorKind::Missing);
        let e = err("[inner]\ngamma = 1.0\nlist = [[1.0, 2.0], [1.0, \"a\"]]\n");
        assert_eq!(e.field, "controller.inner.list[1][1]", "{e}");
        assert!(e
            .to_string()
            .starts_with("f.toml: field `controller.inner.list[1][1]`"));
    }
}
