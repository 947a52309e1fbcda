//! The game adversary `u_a` (eq. 13) and where it enters the plant.

use nalgebra::{SMatrix, SVector, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use saddle_quad::control::AdversaryInput;
use saddle_quad::dynamics::{Disturbance, Plant, RigidState};

use crate::sim::config::{positive, SimError};

/// `u_a` in the channels of an [`AdversaryMap`]: the first 4 entries for
/// [`AdversaryMap::Actuator`], all 6 for [`AdversaryMap::ForceTorque`]; unused entries are 0.
pub type AdversaryVector = SVector<f64, 6>;

/// Where the adversary enters the plant (the map `k(e)` of eq. 13; DESIGN.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdversaryMap {
    /// Actuator-matched, `k = g`: 4 channels `[T, τ_φ, τ_θ, τ_ψ]` added to the wrench command
    /// before the mixer, so rotor limits and faults act on them too.
    #[default]
    Actuator,
    /// Force/torque, `δ1`, `δ2` of eqs (6)-(7): 6 channels `[F (N, inertial); τ (N m, body)]`
    /// with `δ1 = F/m`, `δ2 = τ`, so `k = [0; diag(I/m, 𝕀⁻¹)]` in the error system. A
    /// 4-channel learned adversary `[T_a, τ_a]` is applied as the body wrench it stands for,
    /// `F = -T_a R e3`, `τ = τ_a`, bypassing the mixer and the rotor limits.
    ForceTorque,
}

impl AdversaryMap {
    /// Number of channels of `u_a`.
    pub fn channels(&self) -> usize {
        match self {
            AdversaryMap::Actuator => 4,
            AdversaryMap::ForceTorque => 6,
        }
    }

    /// `k` (12 x 6, unused columns 0) at hover of `plant`: the hover linearization's `B` for
    /// [`Actuator`](Self::Actuator), its `D diag(1/m, 1/m, 1/m, 1, 1, 1)` for
    /// [`ForceTorque`](Self::ForceTorque).
    pub fn hover_k(&self, plant: &Plant, yaw: f64) -> SMatrix<f64, 12, 6> {
        let lin = plant.hover_linearization(yaw);
        let mut k = SMatrix::<f64, 12, 6>::zeros();
        match self {
            AdversaryMap::Actuator => k.fixed_columns_mut::<4>(0).copy_from(&lin.b),
            AdversaryMap::ForceTorque => {
                let inv_m = 1.0 / plant.vehicle().mass;
                for j in 0..6 {
                    let s = if j < 3 { inv_m } else { 1.0 };
                    k.set_column(j, &(lin.d.column(j) * s));
                }
            }
        }
        k
    }

    /// The channels of a 4-entry (learned) adversary `[T_a, τ_a]` given the body z axis
    /// `R e3` (see [`ForceTorque`](Self::ForceTorque)).
    pub fn from_wrench(&self, a: &Vector4<f64>, body_z: &Vector3<f64>) -> AdversaryVector {
        let mut out = AdversaryVector::zeros();
        match self {
            AdversaryMap::Actuator => out.fixed_rows_mut::<4>(0).copy_from(a),
            AdversaryMap::ForceTorque => {
                out.fixed_rows_mut::<3>(0).copy_from(&(body_z * -a[0]));
                out.fixed_rows_mut::<3>(3).copy_from(&a.fixed_rows::<3>(1));
            }
        }
        out
    }

    /// Applies `u_a` to the command `u` and the plant disturbance: returns the wrench command
    /// the mixer receives and `δ`.
    pub fn apply(
        &self,
        ua: &AdversaryVector,
        u: &Vector4<f64>,
        mass: f64,
    ) -> (Vector4<f64>, Disturbance) {
        match self {
            AdversaryMap::Actuator => (u + ua.fixed_rows::<4>(0), Disturbance::none()),
            AdversaryMap::ForceTorque => (
                *u,
                Disturbance {
                    accel: ua.fixed_rows::<3>(0) / mass,
                    torque: ua.fixed_rows::<3>(3).into_owned(),
                },
            ),
        }
    }
}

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
    /// the true tracking error. The same for every controller.
    WorstCaseGare {
        /// `P` (12 x 12, rows), symmetric.
        p: Vec<Vec<f64>>,
        /// γ (> 0).
        gamma: f64,
    },
}

impl AdversaryKind {
    /// Checks `P` (12 x 12, finite, symmetric to 1e-9 relative) and γ.
    pub fn validate(&self, field: &str, _map: AdversaryMap) -> Result<(), SimError> {
        if let AdversaryKind::WorstCaseGare { p, gamma } = self {
            positive(&format!("{field}.gamma"), *gamma)?;
            if p.len() != 12 || p.iter().any(|r| r.len() != 12) {
                return Err(SimError::config(
                    format!("{field}.p"),
                    "must be 12 rows of 12 entries",
                ));
            }
            let mut scale = 0.0_f64;
            for (i, row) in p.iter().enumerate() {
                crate::sim::config::finite_all(&format!("{field}.p[{i}]"), row)?;
                scale = row.iter().fold(scale, |m, x| m.max(x.abs()));
            }
            for (i, row) in p.iter().enumerate() {
                for (j, pij) in row.iter().enumerate().take(i) {
                    if (pij - p[j][i]).abs() > 1e-9 * scale {
                        return Err(SimError::config(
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
    pub fn worst_case_gare(p: &nalgebra::DMatrix<f64>, gamma: f64) -> Result<Self, SimError> {
        let kind = AdversaryKind::WorstCaseGare {
            p: (0..p.nrows())
                .map(|i| (0..p.ncols()).map(|j| p[(i, j)]).collect())
                .collect(),
            gamma,
        };
        kind.validate("adversary", AdversaryMap::Actuator)?;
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
    pub(crate) fn new(kind: &AdversaryKind, map: AdversaryMap, plant: &Plant, yaw: f64) -> Self {
        match kind {
            AdversaryKind::None => AdversaryRun::None,
            AdversaryKind::Learned => AdversaryRun::Learned,
            AdversaryKind::WorstCaseGare { .. } => {
                let (p, gamma) = kind.p_matrix().expect("variant checked");
                let k = map.hover_k(plant, yaw);
                AdversaryRun::Linear(k.transpose() * p / (gamma * gamma))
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
                (Some(AdversaryInput::ForceTorque(_)), AdversaryMap::Actuator) | (None, _) => {
                    (AdversaryVector::zeros(), true)
                }
            },
            AdversaryRun::Linear(k) => (k * e, false),
        }
    }
}
