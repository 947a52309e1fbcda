//! The one error type of scenario files: which file, which field (dotted path), why.

use std::fmt;

/// What went wrong with a scenario file. Every variant is an input error (exit code 2 in the
/// command line); run-time outcomes such as divergence are statuses, not errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file could not be read.
    Io,
    /// The text is not TOML (the reason carries the line and column).
    Syntax,
    /// A key the schema does not know (the reason carries a "did you mean").
    UnknownKey,
    /// A required key is absent.
    Missing,
    /// A value has the wrong type or an unknown variant.
    Type,
    /// A value is out of range, non-finite or inconsistent with another.
    Invalid,
}

/// A scenario-file error naming the file, the field and the reason.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioError {
    /// The file, or `<string>` for text given directly.
    pub origin: String,
    /// Dotted path of the offending field (`controller.gamma`, `sweep.grid."plant.x"`);
    /// empty only for I/O and syntax errors, whose reason names the line instead.
    pub field: String,
    /// What is wrong.
    pub reason: String,
    /// The class of error.
    pub kind: ErrorKind,
}

impl ScenarioError {
    /// An error of `kind` at `field`.
    pub fn new(
        kind: ErrorKind,
        origin: &str,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            origin: origin.to_string(),
            field: field.into(),
            reason: reason.into(),
            kind,
        }
    }

    /// A value at `field` is out of range.
    pub fn invalid(origin: &str, field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::new(ErrorKind::Invalid, origin, field, reason)
    }

    /// A failed value check ([`saddle_core::check`]) in the file `origin`.
    pub fn field(origin: &str, e: saddle_core::check::FieldError) -> Self {
        Self::invalid(origin, e.field, e.problem.to_string())
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.origin, self.reason)
        } else {
            write!(
                f,
                "{}: field `{}`: {}",
                self.origin, self.field, self.reason
            )
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Joins a dotted path prefix and a key; keys holding a dot are quoted as in TOML.
pub fn join(prefix: &str, key: &str) -> String {
    let key = if key.contains('.') || key.is_empty() {
        format!("\"{key}\"")
    } else {
        key.to_string()
    };
    if prefix.is_empty() {
        key
    } else {
        format!("{prefix}.{key}")
    }
}

/// Edit distance between two short strings (names of keys), by characters: insertions,
/// deletions, substitutions and transpositions of neighbours each cost 1 (optimal string
/// alignment), so `alpah` is one edit from `alpha`.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, x) in d[0].iter_mut().enumerate() {
        *x = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[n][m]
}

/// The known name closest to `given`, if it is close enough to be a plausible typo: within
/// a third of the longer name's length (at least 1, and a shared prefix also counts), the
/// rule most "did you mean" implementations use.
pub fn did_you_mean<'a>(given: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for k in known {
        let d = edit_distance(given, k);
        let limit = (given.chars().count().max(k.chars().count()) / 3).max(1);
        let prefix = given.len() >= 3 && (k.starts_with(given) || given.starts_with(k));
        if (d <= limit || prefix) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, k));
        }
    }
    best.map(|(_, k)| k)
}

/// The text of a serde "unknown field"/"unknown variant" message, with the given name and the
/// names the message lists as expected: ``unknown field `gama`, expected one of `gamma`, ...``.
pub fn parse_unknown(message: &str) -> Option<(&'static str, String, Vec<String>)> {
    let (what, rest) = if let Some(r) = message.strip_prefix("unknown field `") {
        ("field", r)
    } else if let Some(r) = message.strip_prefix("unknown variant `") {
        ("variant", r)
    } else {
        return None;
    };
    let end = rest.find('`')?;
    let given = rest[..end].to_string();
    let tail = &rest[end + 1..];
    let expected = tail
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    Some((what, given, expected))
}

/// Appends "did you mean `x`?" to an unknown-field or unknown-variant message when one of the
/// expected names is close.
pub fn with_suggestion(message: &str) -> String {
    if let Some((_, given, expected)) = parse_unknown(message) {
        if let Some(s) = did_you_mean(&given, expected.iter().map(String::as_str)) {
            return format!("{message}; did you mean `{s}`?");
        }
    }
    message.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_known_values() {
        assert_eq!(edit_distance("", ""), 0);
        assert_eq!(edit_distance("gama", "gamma"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("abc", ""), 3);
        assert_eq!(edit_distance("ab", "ba"), 1);
        assert_eq!(edit_distance("alpah", "alpha"), 1);
    }

    #[test]
    fn suggestions_only_for_near_names() {
        let known = ["gamma", "alpha", "alpha_uo", "kind"];
        assert_eq!(did_you_mean("gama", known), Some("gamma"));
        assert_eq!(did_you_mean("alpha_u", known), Some("alpha_uo"));
        assert_eq!(did_you_mean("zzzzzz", known), None);
        let m = with_suggestion("unknown field `gama`, expected one of `gamma`, `alpha`");
        assert!(m.ends_with("did you mean `gamma`?"), "{m}");
        let m = with_suggestion("unknown variant `lqrr`, expected `lqr` or `pid`");
        assert!(m.ends_with("did you mean `lqr`?"), "{m}");
        assert_eq!(with_suggestion("invalid type"), "invalid type");
    }

    #[test]
    fn dotted_keys_are_quoted() {
        assert_eq!(join("", "a"), "a");
        assert_eq!(join("sweep.grid", "plant.x"), "sweep.grid.\"plant.x\"");
    }
}
