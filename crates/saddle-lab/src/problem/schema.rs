//! The TOML schema as read, before validation: every table denies unknown keys, so a typo is
//! an error that names the key.

use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

/// Rows of a matrix as written in the file.
pub type Rows = Vec<Vec<f64>>;

/// A whole problem file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFile {
    /// `[problem]`
    pub problem: RawProblem,
    /// `[online]`: read by `settings::online` (learner keys and the solve's own two).
    #[serde(default)]
    pub online: Option<toml::Table>,
    /// `[pi]`
    #[serde(default)]
    pub pi: Option<RawPi>,
    /// `[answer]`
    #[serde(default)]
    pub answer: Option<RawAnswer>,
}

/// `[problem]`: the union of the linear and nonlinear keys; validation rejects the keys a
/// kind does not use.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct RawProblem {
    pub kind: Option<String>,
    pub name: Option<String>,
    pub description: Option<String>,
    pub states: Option<Vec<String>>,
    pub A: Option<Rows>,
    pub B: Option<Rows>,
    pub D: Option<Rows>,
    pub Q: Option<RawCost>,
    pub R: Option<Rows>,
    pub gamma: Option<f64>,
    pub x0: Option<Vec<f64>>,
    pub f: Option<Vec<String>>,
    pub g: Option<Vec<Vec<String>>>,
    pub k: Option<Vec<Vec<String>>>,
    pub bounds: Option<Vec<f64>>,
    pub basis: Option<Vec<String>>,
}

/// `Q`: a matrix (`x' Q x`) or an expression in the states.
#[derive(Clone, Debug, PartialEq)]
pub enum RawCost {
    /// `Q = [[...], ...]`
    Matrix(Rows),
    /// `Q = "x1^2 + x2^2"`
    Expr(String),
}

impl<'de> Deserialize<'de> for RawCost {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawCost;
            fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str("a matrix (array of rows) or an expression string")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawCost, E> {
                Ok(RawCost::Expr(v.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<RawCost, A::Error> {
                Rows::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(RawCost::Matrix)
            }
        }
        d.deserialize_any(V)
    }
}

/// `[pi]`: settings of offline policy iteration.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPi {
    pub samples: Option<usize>,
    pub sample_box: Option<Vec<f64>>,
    pub max_iterations: Option<usize>,
    pub tolerance: Option<f64>,
    pub initial_weights: Option<Vec<f64>>,
    pub initial_gain: Option<Rows>,
}

/// `[answer]`: an independently known solution.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct RawAnswer {
    pub weights: Option<Vec<f64>>,
    pub P: Option<Rows>,
    pub gamma_star: Option<f64>,
    pub source: Option<String>,
}
