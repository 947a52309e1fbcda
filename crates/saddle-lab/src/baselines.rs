//! The baseline controllers of the comparison, built for a plant: saturated LQR and H∞
//! state feedback from the hover linearization, the SE(3) geometric controller and a
//! cascaded PID (the controllers themselves are `no_std`, in
//! [`saddle_quad::controllers`]).
//!
//! The linear gains need dense Riccati solves, hence live here: the hover linearization
//! `(A, B)` of the plant's rigid-body model at the mission heading ([`Plant::hover_linearization`],
//! drag and gyroscopic terms included when on), then
//! - LQR: `K = R⁻¹ Bᵀ P`, `P` the CARE solution (eq. 22 with one player);
//! - H∞: `K = R⁻¹ Bᵀ P`, `P` the GARE solution at `γ` with the actuator-matched adversary
//!   `D = B` (DESIGN.md §3), the unsaturated saddle-point operator of eq. (20).
//!
//! ```no_run
//! use saddle_lab::baselines::{build, BaselineKind, GainOptions};
//! use saddle_quad::dynamics::Plant;
//!
//! let plant = Plant::bebop2();
//! let opts = GainOptions::paper();
//! let lqr = build(BaselineKind::Lqr, &plant, &opts)?;
//! # Ok::<(), saddle_lab::baselines::BaselineError>(())
//! ```

use nalgebra::{DMatrix, SMatrix};
use saddle_core::check::{self, FieldError};
use saddle_quad::control::{ControlInput, ControlOutput, Controller};
use saddle_quad::controllers::linear::{LinearConfig, LinearFeedback};
use saddle_quad::controllers::pid::{PidController, PidGains};
use saddle_quad::controllers::se3::{Se3Controller, Se3Gains};
use saddle_quad::dynamics::Plant;
use saddle_quad::input_scale::InputScale;

use crate::riccati::{self, RiccatiError, RiccatiSolution};

/// Why a baseline could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// The Riccati equation of the gain has no (computable) stabilizing solution.
    #[error("{which} gain: {source}")]
    Riccati {
        /// `"lqr"` or `"hinf"`.
        which: &'static str,
        /// The solver's error.
        #[source]
        source: RiccatiError,
    },
    /// A controller parameter is invalid (named by its field, `k_p[0]`, `gain[(1, 3)]`).
    #[error("baseline {0}")]
    Parameter(#[from] FieldError),
    /// A [`GainOptions`] field is invalid, or the kind does not fit the builder.
    #[error("baseline option {0}")]
    Option(FieldError),
}

/// The four baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BaselineKind {
    /// Saturated LQR state feedback.
    Lqr,
    /// Saturated H∞ state feedback.
    Hinf,
    /// SE(3) geometric controller (Lee, Leok and McClamroch 2010).
    Se3,
    /// Cascaded PID.
    Pid,
}

impl BaselineKind {
    /// All four, in report order.
    pub const ALL: [BaselineKind; 4] = [Self::Lqr, Self::Hinf, Self::Se3, Self::Pid];

    /// Short name (`"lqr"`, `"hinf"`, `"se3"`, `"pid"`), also the controller's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lqr => "lqr",
            Self::Hinf => "hinf",
            Self::Se3 => "se3",
            Self::Pid => "pid",
        }
    }

    /// Parses a short name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Weights and linearization point of the linear gains.
#[derive(Clone, Debug, PartialEq)]
pub struct GainOptions {
    /// State weight `Q` (12x12).
    pub q: DMatrix<f64>,
    /// Input weight `R` (4x4).
    pub r: DMatrix<f64>,
    /// Attenuation level `γ` of the H∞ gain.
    pub gamma: f64,
    /// Heading `ψ` of the hover linearization (rad): the mission's `ψ_d`.
    pub yaw: f64,
    /// The units of the inputs `R` weighs (`saddle_quad::input_scale`): the gains are
    /// designed on `(A, B S)` (H∞: `D = B S` too) and applied as `u_o = -S K̃ e`, which for
    /// LQR is the physical design with `R_SI = S⁻¹ R S⁻¹`.
    pub input_scale: InputScale,
}

impl GainOptions {
    /// The paper's Section VI: `Q = I12`, `R = I4`, `γ = 4`, `ψ = π/8`.
    pub fn paper() -> Self {
        Self {
            q: DMatrix::identity(12, 12),
            r: DMatrix::identity(4, 4),
            gamma: 4.0,
            yaw: core::f64::consts::FRAC_PI_8,
            input_scale: InputScale::SI,
        }
    }

    fn validate(&self) -> Result<(), BaselineError> {
        self.check().map_err(BaselineError::Option)
    }

    fn check(&self) -> Result<(), FieldError> {
        let shape = |field: &'static str, m: &DMatrix<f64>, n: usize| {
            if m.shape() == (n, n) {
                Ok(())
            } else {
                Err(FieldError::invalid(
                    field,
                    format!("must be {n}x{n}, got {}x{}", m.nrows(), m.ncols()),
                ))
            }
        };
        shape("q", &self.q, 12)?;
        shape("r", &self.r, 4)?;
        check::finite("yaw", self.yaw)?;
        self.input_scale.validate("input_scale")
    }
}

/// The hover linearization `(A, B)` of `plant` at heading `yaw`, as dense matrices.
pub fn hover_ab(plant: &Plant, yaw: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let j = plant.hover_linearization(yaw);
    (
        DMatrix::from_column_slice(12, 12, j.a.as_slice()),
        DMatrix::from_column_slice(12, 4, j.b.as_slice()),
    )
}

/// The physical gain `S K̃` (rows scaled; exact in SI units).
fn to_gain(sol: &RiccatiSolution, scale: &InputScale) -> SMatrix<f64, 4, 12> {
    SMatrix::<f64, 4, 12>::from_fn(|i, j| scale.0[i] * sol.k[(i, j)])
}

/// `(A, B S)` of the hover linearization in the options' input units.
fn scaled_ab(plant: &Plant, opts: &GainOptions) -> (DMatrix<f64>, DMatrix<f64>) {
    let (a, mut b) = hover_ab(plant, opts.yaw);
    opts.input_scale.scale_columns(&mut b);
    (a, b)
}

/// The CARE solution of the hover linearization (LQR), in the options' input units (its
/// gain `K̃` acts on `ũ = S⁻¹ u`).
pub fn lqr_solution(plant: &Plant, opts: &GainOptions) -> Result<RiccatiSolution, BaselineError> {
    opts.validate()?;
    let (a, b) = scaled_ab(plant, opts);
    riccati::care(&a, &b, &opts.q, &opts.r).map_err(|source| BaselineError::Riccati {
        which: "lqr",
        source,
    })
}

/// The GARE solution of the hover linearization with `D = B` at `opts.gamma` (H∞), in the
/// options' input units.
pub fn hinf_solution(plant: &Plant, opts: &GainOptions) -> Result<RiccatiSolution, BaselineError> {
    opts.validate()?;
    let (a, b) = scaled_ab(plant, opts);
    riccati::gare(&a, &b, &b, &opts.q, &opts.r, opts.gamma).map_err(|source| {
        BaselineError::Riccati {
            which: "hinf",
            source,
        }
    })
}

/// LQR gain `K = S R⁻¹ (B S)ᵀ P` (4x12, `u_o = -K e`, N and N m).
pub fn lqr_gain(plant: &Plant, opts: &GainOptions) -> Result<SMatrix<f64, 4, 12>, BaselineError> {
    Ok(to_gain(&lqr_solution(plant, opts)?, &opts.input_scale))
}

/// H∞ gain `K = S R⁻¹ (B S)ᵀ P` of the GARE with `D = B S` (4x12, N and N m).
pub fn hinf_gain(plant: &Plant, opts: &GainOptions) -> Result<SMatrix<f64, 4, 12>, BaselineError> {
    Ok(to_gain(&hinf_solution(plant, opts)?, &opts.input_scale))
}

/// A saturated linear state-feedback baseline with the default [`LinearConfig`].
pub fn linear(
    kind: BaselineKind,
    plant: &Plant,
    opts: &GainOptions,
) -> Result<LinearFeedback, BaselineError> {
    let config = LinearConfig::for_vehicle(plant.vehicle());
    let (name, k) = match kind {
        BaselineKind::Lqr => ("lqr", lqr_gain(plant, opts)?),
        BaselineKind::Hinf => ("hinf", hinf_gain(plant, opts)?),
        BaselineKind::Se3 | BaselineKind::Pid => {
            return Err(BaselineError::Option(FieldError::invalid(
                "kind",
                format!(
                    "must be lqr or hinf for a linear baseline, got {}",
                    kind.name()
                ),
            )))
        }
    };
    Ok(LinearFeedback::new(name, k, &config)?)
}

/// Any baseline, by kind, with its default settings for `plant`'s vehicle.
#[derive(Clone, Debug, PartialEq)]
pub enum Baseline {
    /// LQR or H∞.
    Linear(LinearFeedback),
    /// SE(3).
    Se3(Se3Controller),
    /// Cascaded PID.
    Pid(PidController),
}

/// Builds the baseline `kind` for `plant` (the linear gains from `opts`).
pub fn build(
    kind: BaselineKind,
    plant: &Plant,
    opts: &GainOptions,
) -> Result<Baseline, BaselineError> {
    let v = plant.vehicle();
    Ok(match kind {
        BaselineKind::Lqr | BaselineKind::Hinf => Baseline::Linear(linear(kind, plant, opts)?),
        BaselineKind::Se3 => Baseline::Se3(Se3Controller::new(v, Se3Gains::for_vehicle(v))?),
        BaselineKind::Pid => Baseline::Pid(PidController::new(v, PidGains::for_vehicle(v))?),
    })
}

impl Controller for Baseline {
    fn name(&self) -> &str {
        match self {
            Baseline::Linear(c) => c.name(),
            Baseline::Se3(c) => c.name(),
            Baseline::Pid(c) => c.name(),
        }
    }

    fn reset(&mut self) {
        match self {
            Baseline::Linear(c) => c.reset(),
            Baseline::Se3(c) => c.reset(),
            Baseline::Pid(c) => c.reset(),
        }
    }

    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        match self {
            Baseline::Linear(c) => c.control(input),
            Baseline::Se3(c) => c.control(input),
            Baseline::Pid(c) => c.control(input),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for k in BaselineKind::ALL {
            assert_eq!(BaselineKind::from_name(k.name()), Some(k));
        }
        assert_eq!(BaselineKind::from_name("mpc"), None);
    }

    #[test]
    fn bad_options_are_typed_errors() {
        let p = Plant::bebop2();
        let mut o = GainOptions::paper();
        o.q = DMatrix::identity(6, 6);
        assert!(matches!(
            lqr_gain(&p, &o),
            Err(BaselineError::Option(ref e)) if e.field == "q"
        ));
        let mut o = GainOptions::paper();
        o.input_scale.0[2] = 1e-320;
        assert!(matches!(
            lqr_gain(&p, &o),
            Err(BaselineError::Option(FieldError { ref field, problem: check::Problem::Subnormal(_) }))
                if field == "input_scale[2]"
        ));
        let mut o = GainOptions::paper();
        o.gamma = -1.0;
        assert!(matches!(
            hinf_gain(&p, &o),
            Err(BaselineError::Riccati { which: "hinf", .. })
        ));
        assert!(linear(BaselineKind::Pid, &p, &GainOptions::paper()).is_err());
    }

    /// With the matched adversary γ* = √r = 1 on the drag-free hover model (riccati_hover
    /// test); the Bebop's drag moves it little: 0.9 has no H∞ gain, 1.1 has one.
    #[test]
    fn hinf_below_gamma_star_is_refused() {
        let p = Plant::bebop2();
        let mut o = GainOptions::paper();
        o.gamma = 0.9;
        assert!(hinf_gain(&p, &o).is_err());
        o.gamma = 1.1;
        assert!(hinf_gain(&p, &o).is_ok());
    }

    #[test]
    fn builds_every_kind_with_its_name() {
        let p = Plant::bebop2();
        for k in BaselineKind::ALL {
            let c = build(k, &p, &GainOptions::paper()).unwrap();
            assert_eq!(c.name(), k.name());
        }
    }
}
