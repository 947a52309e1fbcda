//! The game adversary `u_a` (eq. 13) and where it enters the plant.

use nalgebra::{SMatrix, Vector3};
use serde::{Deserialize, Serialize};

use saddle_quad::control::AdversaryInput;
use saddle_quad::dynamics::{Plant, RigidState};
use saddle_quad::input_scale::InputScale;

use saddle_core::check::{positive, FieldError};

pub use saddle_quad::error_system::{AdversaryMap, AdversaryVector};

/// The adversary of the game.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum AdversaryKind {
    /// No adversary (`u_a = 0` apart from exogenous signals).
    #[default]
    None,
    /// The controller's own worst-case model, `ControlOutput::adversary` (eqs 45, 52),
    /// applied to the plant: a 4-channel wrench model through [`AdversaryMap::from_wrench`],
    /// a 6-channel force/torque model as it is under [`AdversaryMap::ForceTorque`]. A
    /// controller without one, or with one the map cannot carry, contributes 0 (counted in
    /// the result).
    Learned,
    /// The fixed worst case of a quadratic value `eᵀPe` (the hover GARE solution):
    /// `u_a = γ⁻² kᵀ P e` (eq. 21 with `∇C = 2Pe`), `k` from [`AdversaryMap::hover_k`] and `e`
    /// the true tracking error. The same for every controller. In scaled game inputs (the
    /// run's `cost.input_scale` `S`, actuator map) `P` is the scaled game's and the wrench
    /// applied is `S ũ_a = S² γ⁻² kᵀ P e`.
    WorstCaseGare {
        /// `P` (12 x 12, rows), symmetric.
        p: Vec<Vec<f64>>,
        /// γ (> 0).
        gamma: f64,
    },
}

impl AdversaryKind {
    /// Checks `P` (12 x 12, finite, symmetric to 1e-9 relative) and γ.
    pub fn validate(&self, field: &str, _map: AdversaryMap) -> Result<(), FieldError> {
        if let AdversaryKind::WorstCaseGare { p, gamma } = self {
            positive(&format!("{field}.gamma"), *gamma)?;
            if p.len() != 12 || p.iter().any(|r| r.len() != 12) {
                return Err(FieldError::invalid(
                    format!("{field}.p"),
                    "must be 12 rows of 12 entries",
                ));
            }
            let mut scale = 0.0_f64;
            for (i, row) in p.iter().enumerate() {
                saddle_core::check::finite_all(&format!("{field}.p[{i}]"), row)?;
                scale = row.iter().fold(scale, |m, x| m.max(x.abs()));
            }
            for (i, row) in p.iter().enumerate() {
                for (j, pij) in row.iter().enumerate().take(i) {
                    if (pij - p[j][i]).abs() > 1e-9 * scale {
                        return Err(FieldError::invalid(
                            format!("{field}.p[{i}][{j}]"),
                            format!(
                                "P must be symmetric (p[{i}][{j}] = {}, p[{j}][{i}] = {})",
                                p[i][j], p[j][i]
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The GARE worst case from a solved `P` (e.g. `saddle_lab::riccati` on
    /// [`Plant::hover_linearization`] with `D` = [`AdversaryMap::hover_k`]), validated.
    pub fn worst_case_gare(p: &nalgebra::DMatrix<f64>, gamma: f64) -> Result<Self, FieldError> {
        let kind = AdversaryKind::WorstCaseGare {
            p: (0..p.nrows())
                .map(|i| (0..p.ncols()).map(|j| p[(i, j)]).collect())
                .collect(),
            gamma,
        };
        kind.validate("adversary", AdversaryMap::Matched)?;
        Ok(kind)
    }

    /// `P` as a matrix, if this is [`WorstCaseGare`](Self::WorstCaseGare).
    pub fn p_matrix(&self) -> Option<(SMatrix<f64, 12, 12>, f64)> {
        match self {
            AdversaryKind::WorstCaseGare { p, gamma } => {
                Some((SMatrix::from_fn(|i, j| p[i][j]), *gamma))
            }
            _ => None,
        }
    }
}

/// The run-time adversary: what to do with the controller's output and the true error.
/// (One per run: the size difference between variants costs nothing worth a box.)
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub(crate) enum AdversaryRun {
    None,
    Learned,
    /// `u_a = K e` with `K = γ⁻² kᵀ P` (6 x 12).
    Linear(SMatrix<f64, 6, 12>),
}

impl AdversaryRun {
    pub(crate) fn new(
        kind: &AdversaryKind,
        map: AdversaryMap,
        plant: &Plant,
        yaw: f64,
        scale: &InputScale,
    ) -> Self {
        match kind {
            AdversaryKind::None => AdversaryRun::None,
            AdversaryKind::Learned => AdversaryRun::Learned,
            AdversaryKind::WorstCaseGare { .. } => {
                let (p, gamma) = kind.p_matrix().expect("variant checked");
                let k = map.hover_k(plant, yaw);
                let mut gain = k.transpose() * p / (gamma * gamma);
                if map == AdversaryMap::Matched && !scale.is_si() {
                    for (j, s) in scale.0.iter().enumerate() {
                        gain.row_mut(j).scale_mut(s * s);
                    }
                }
                AdversaryRun::Linear(gain)
            }
        }
    }

    /// `u_a` for the true error `e`; `learned` is the controller's model; `body_z` is `R e3`.
    /// The flag is true when a learned adversary was asked for and the controller had none
    /// that the map can carry (none at all, or a force/torque model under the actuator map,
    /// whose four channels cannot hold an inertial force).
    #[inline]
    pub(crate) fn input(
        &self,
        map: AdversaryMap,
        e: &RigidState,
        learned: Option<&AdversaryInput>,
        body_z: &Vector3<f64>,
    ) -> (AdversaryVector, bool) {
        match self {
            AdversaryRun::None => (AdversaryVector::zeros(), false),
            AdversaryRun::Learned => match (learned, map) {
                (Some(AdversaryInput::Wrench(a)), _) => (map.from_wrench(a, body_z), false),
                (Some(AdversaryInput::ForceTorque(a)), AdversaryMap::ForceTorque) => (*a, false),
                (Some(AdversaryInput::ForceTorque(_)), AdversaryMap::Matched) | (None, _) => {
                    (AdversaryVector::zeros(), true)
                }
            },
            AdversaryRun::Linear(k) => (k * e, false),
        }
    }
}
