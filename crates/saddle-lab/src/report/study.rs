//! The studies of `saddle paper`: one name per group of runs, shared by the run list, the
//! figures, `summary.json` and `report.md`.

use serde::{Deserialize, Serialize};

/// A study: a section of `report.md`, a group of figures, the `study` of a run in
/// `summary.json` (written in snake case, e.g. `"paper_literal"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Study {
    /// The paper's mission (Figs 2-7); the default of a run's facts built field by field.
    #[default]
    Main,
    /// The attenuation test (Fig. 14), flown with the main mission's controller.
    Attenuation,
    /// Measurement noise levels (Figs 8-10).
    Noise,
    /// History-stack sizes (Figs 11-13).
    Buffer,
    /// The paper's laws as printed.
    PaperLiteral,
    /// The learned controller beside the baselines under one worst case.
    Baselines,
    /// A constant push with and without integral action.
    Integral,
    /// Every controller on every shipped vehicle, motor lag on.
    Vehicles,
    /// Every controller on a plant that differs from its model.
    Mismatch,
    /// The main mission learned at several γ down towards γ*, each attacked.
    Gamma,
    /// Beyond the paper: the quadratic and the pre-trained critic with and without the
    /// error clip, on the main mission and from seeded random starts over the envelope.
    Global,
}

impl Study {
    /// The name in `summary.json` and the report.
    pub fn as_str(self) -> &'static str {
        match self {
            Study::Main => "main",
            Study::Attenuation => "attenuation",
            Study::Noise => "noise",
            Study::Buffer => "buffer",
            Study::PaperLiteral => "paper_literal",
            Study::Baselines => "baselines",
            Study::Integral => "integral",
            Study::Vehicles => "vehicles",
            Study::Mismatch => "mismatch",
            Study::Gamma => "gamma",
            Study::Global => "global",
        }
    }
}

impl core::fmt::Display for Study {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::Study;

    #[test]
    fn the_name_is_the_serialized_name() {
        for s in [
            Study::Main,
            Study::Attenuation,
            Study::Noise,
            Study::Buffer,
            Study::PaperLiteral,
            Study::Baselines,
            Study::Integral,
            Study::Vehicles,
            Study::Mismatch,
            Study::Gamma,
            Study::Global,
        ] {
            assert_eq!(
                serde_json::to_string(&s).unwrap(),
                format!("\"{}\"", s.as_str())
            );
        }
    }
}
