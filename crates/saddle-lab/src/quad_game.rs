//! The quadrotor's hover-linearization game: the known answer the learned controller is
//! measured against.
//!
//! At hover with yaw `ψ_d` the tracking-error game (eq. 13,
//! [`saddle_quad::error_system`]) linearizes to `ė = A e + B u_o + D u_a` with `A`, `B` from
//! [`Plant::hover_linearization`] and `D` per [`AdversaryMap`] (`D = B` matched, or
//! `[0; 0; I₃/m; 𝕀⁻¹]` force/torque). With `Q = I₁₂`, `R = I₄`, `γ = 4` (Section VI) its
//! value is `V = eᵀPe` with `P` the stabilizing GARE solution, and the 78 critic weights of
//! the quadratic basis are [`QuadraticBasis::weights_from_p`]`(P)` (DESIGN.md §2).
//!
//! The paper's circle is slow (0.05 m/s² centripetal, 0.29° tilt), so the game about any
//! point of it is within a fraction of a percent of the hover game; the learned critic's
//! relative error against [`HoverGame::critic`] is the convergence measure.
//!
//! Warm starts ([`WarmStart`]) are deliberately *not* the answer: the CARE solution with `R`
//! scaled tenfold (a more timid controller), or the CARE without adversary (the LQR value,
//! which ignores the attack). Both are stabilizing, so policy iteration can start from them.
//!
//! With integral action ([`HoverGame::with_integral`]) the game is the hover linearization
//! of the augmented error system ([`saddle_quad::error_system::IntegralTrackingError`]):
//! `A_aug = [[A, 0], [C, 0]]` with `C = [I_ni 0]` (`ξ̇ = e_pos`), `B_aug = [B; 0]`,
//! `D_aug = [D; 0]`, `Q_aug = diag(q I₁₂, q_i I_ni)`; its GARE weights (120 for `ni = 3`)
//! are what the augmented critic is measured against, and its warm starts are formed the
//! same way (CARE with `R` ×10 of the augmented system).

use nalgebra::{DMatrix, DVector};
use saddle_core::basis::QuadraticBasis;
use saddle_core::check::{finite, positive, FieldError};
use saddle_quad::controllers::learned::IntegralAction;
use saddle_quad::dynamics::Plant;
use saddle_quad::error_system::{AdversaryMap, TrackingError};
use saddle_quad::input_scale::InputScale;

use crate::riccati::{self, RiccatiError, RiccatiSolution};

/// Why the hover game could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum QuadGameError {
    /// A weight, level or angle is unusable.
    #[error("hover game {0}")]
    Field(#[from] FieldError),
    /// A Riccati equation has no stabilizing solution (e.g. γ below γ*).
    #[error("{what}: {source}")]
    Riccati {
        /// Which equation.
        what: &'static str,
        /// The solver's reason.
        source: RiccatiError,
    },
}

/// Settings of the hover game (Section VI defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GameSettings {
    /// Desired yaw `ψ_d` of the linearization point (rad); the paper's `π/8`.
    pub yaw: f64,
    /// Adversary input map.
    pub adversary: AdversaryMap,
    /// Attenuation level `γ`.
    pub gamma: f64,
    /// `Q = q I₁₂`.
    pub q: f64,
    /// `R = r I₄` on the game's inputs.
    pub r: f64,
    /// The units of the game's inputs (`saddle_quad::input_scale`): `B` becomes `B S`, and
    /// the matched `D = B` with it.
    pub input_scale: InputScale,
}

impl Default for GameSettings {
    /// `ψ_d = π/8`, matched adversary, `γ = 4`, `Q = I₁₂`, `R = I₄`, SI inputs.
    fn default() -> Self {
        Self {
            yaw: core::f64::consts::FRAC_PI_8,
            adversary: AdversaryMap::Matched,
            gamma: 4.0,
            q: 1.0,
            r: 1.0,
            input_scale: InputScale::SI,
        }
    }
}

/// A stabilizing start for the learner that is not the answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WarmStart {
    /// CARE solution with `R` scaled by the factor (e.g. 10): a timid LQR.
    CareScaledR(f64),
    /// CARE solution without the adversary (`D = 0`): the LQR value.
    CareNoAdversary,
}

/// The hover game and its solution.
#[derive(Clone, Debug)]
pub struct HoverGame {
    /// Settings used.
    pub settings: GameSettings,
    /// `A = ∂f/∂e` at hover (12 x 12).
    pub a: DMatrix<f64>,
    /// `B = ∂f/∂u` at hover (12 x 4), times `S` in scaled inputs
    /// ([`GameSettings::input_scale`]).
    pub b: DMatrix<f64>,
    /// `D` per adversary map (12 x 4 or 12 x 6; the matched `D = B`, scaled with it).
    pub d: DMatrix<f64>,
    /// `Q = q I₁₂` (with integral action `diag(q I₁₂, q_i I_ni)`).
    pub q: DMatrix<f64>,
    /// `R = r I₄`.
    pub r: DMatrix<f64>,
    /// The GARE solution at `γ` (`P`, gains, closed loop, residual).
    pub solution: RiccatiSolution,
    /// The optimal attenuation level γ* (smallest γ with a stabilizing `P ⪰ 0`).
    pub gamma_star: f64,
    /// The critic weights of `P` in the 78-term quadratic basis (120 or 136 with integral
    /// action).
    pub critic: DVector<f64>,
    /// The integral action the game is augmented with (`None`: the 12-state game).
    pub integral: Option<IntegralAction>,
}

/// `(A, B, D)` of the hover linearization of `plant`'s error system at yaw `yaw`.
pub fn hover_matrices(
    plant: &Plant,
    yaw: f64,
    adversary: AdversaryMap,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let jac = plant.hover_linearization(yaw);
    matrices_of(plant, &jac, adversary)
}

/// `(A, B, D)` of the error system linearized at an arbitrary reference point `(s_d, u_d)`
/// (e.g. a point of the circle, to separate the circle's effect from learning error).
pub fn point_matrices(
    plant: &Plant,
    s_d: &saddle_quad::dynamics::RigidState,
    u_d: &saddle_core::math::Vector4<f64>,
    adversary: AdversaryMap,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    matrices_of(plant, &plant.rigid_jacobians(s_d, u_d), adversary)
}

fn matrices_of(
    plant: &Plant,
    jac: &saddle_quad::dynamics::RigidJacobians,
    adversary: AdversaryMap,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_column_slice(12, 12, jac.a.as_slice());
    let b = DMatrix::from_column_slice(12, 4, jac.b.as_slice());
    let d = match adversary {
        AdversaryMap::Matched => b.clone(),
        AdversaryMap::ForceTorque => {
            let k = TrackingError::new(*plant).force_torque_map();
            DMatrix::from_column_slice(12, 6, k.as_slice())
        }
    };
    (a, b, d)
}

/// `(B S, D S)` for the matched map and `(B S, D)` for the force/torque map (whose channels
/// stay in N and N m); unchanged in SI units.
fn scale_inputs(
    mut b: DMatrix<f64>,
    mut d: DMatrix<f64>,
    map: AdversaryMap,
    scale: &InputScale,
) -> (DMatrix<f64>, DMatrix<f64>) {
    scale.scale_columns(&mut b);
    if map == AdversaryMap::Matched {
        scale.scale_columns(&mut d);
    }
    (b, d)
}

impl HoverGame {
    /// Linearizes at hover (yaw `settings.yaw`), solves the GARE at `settings.gamma` and
    /// finds γ*.
    pub fn new(plant: &Plant, settings: GameSettings) -> Result<Self, QuadGameError> {
        let (a, b, d) = hover_matrices(plant, settings.yaw, settings.adversary);
        Self::from_matrices(a, b, d, settings, None)
    }

    /// The hover game augmented with integral action `ia` (module docs): 15 states (16 with
    /// yaw), `Q = diag(q I₁₂, q_i I_ni)`; errors name `integral.q_i` if it is unusable.
    pub fn with_integral(
        plant: &Plant,
        settings: GameSettings,
        ia: &IntegralAction,
    ) -> Result<Self, QuadGameError> {
        let (a, b, d) = hover_matrices(plant, settings.yaw, settings.adversary);
        Self::from_matrices(a, b, d, settings, Some(*ia))
    }

    /// The same game linearized at the reference point `(s_d, u_d)` instead of hover
    /// (`settings.yaw` is then unused).
    pub fn at_point(
        plant: &Plant,
        s_d: &saddle_quad::dynamics::RigidState,
        u_d: &saddle_core::math::Vector4<f64>,
        settings: GameSettings,
    ) -> Result<Self, QuadGameError> {
        let (a, b, d) = point_matrices(plant, s_d, u_d, settings.adversary);
        Self::from_matrices(a, b, d, settings, None)
    }

    /// [`Self::at_point`] augmented with integral action `ia`.
    pub fn at_point_with_integral(
        plant: &Plant,
        s_d: &saddle_quad::dynamics::RigidState,
        u_d: &saddle_core::math::Vector4<f64>,
        settings: GameSettings,
        ia: &IntegralAction,
    ) -> Result<Self, QuadGameError> {
        let (a, b, d) = point_matrices(plant, s_d, u_d, settings.adversary);
        Self::from_matrices(a, b, d, settings, Some(*ia))
    }

    fn from_matrices(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        d: DMatrix<f64>,
        settings: GameSettings,
        integral: Option<IntegralAction>,
    ) -> Result<Self, QuadGameError> {
        positive("gamma", settings.gamma)?;
        positive("q", settings.q)?;
        positive("r", settings.r)?;
        finite("yaw", settings.yaw)?;
        settings.input_scale.validate("input_scale")?;
        let (b, d) = scale_inputs(b, d, settings.adversary, &settings.input_scale);
        let (a, b, d, q) = match &integral {
            None => (a, b, d, DMatrix::identity(12, 12) * settings.q),
            Some(ia) => {
                positive("integral.q_i", ia.q_i)?;
                augment(&a, &b, &d, settings.q, ia)
            }
        };
        let r = DMatrix::identity(4, 4) * settings.r;
        let solution = riccati::gare(&a, &b, &d, &q, &r, settings.gamma).map_err(|source| {
            QuadGameError::Riccati {
                what: "GARE at gamma",
                source,
            }
        })?;
        let gamma_star = riccati::gamma_star(&a, &b, &d, &q, &r)
            .map_err(|source| QuadGameError::Riccati {
                what: "gamma* bisection",
                source,
            })?
            .gamma;
        let critic = weights(&solution.p);
        Ok(Self {
            settings,
            a,
            b,
            d,
            q,
            r,
            solution,
            gamma_star,
            critic,
            integral,
        })
    }

    /// The Section VI game (Bebop 2 or any plant): `ψ_d = π/8`, matched, `γ = 4`, `Q = I`,
    /// `R = I`.
    pub fn paper(plant: &Plant) -> Result<Self, QuadGameError> {
        Self::new(plant, GameSettings::default())
    }

    /// `P` of the GARE.
    pub fn p(&self) -> &DMatrix<f64> {
        &self.solution.p
    }

    /// Warm-start critic weights (see [`WarmStart`]); errors if the factor is not positive.
    pub fn warm_start(&self, kind: WarmStart) -> Result<DVector<f64>, QuadGameError> {
        let sol = match kind {
            WarmStart::CareScaledR(f) => {
                positive("warm start R factor", f)?;
                riccati::care(&self.a, &self.b, &self.q, &(&self.r * f))
            }
            WarmStart::CareNoAdversary => riccati::care(&self.a, &self.b, &self.q, &self.r),
        }
        .map_err(|source| QuadGameError::Riccati {
            what: "warm-start CARE",
            source,
        })?;
        Ok(weights(&sol.p))
    }

    /// The largest factor `s <= 1` by which the box of half-widths `h` (the first 12 error
    /// states) may be scaled so that the GARE saddle point stays inside both players'
    /// bounds at every point of it: `|(K e)_j| <= ū_j` and `|(L e)_j| <= ā_j` for
    /// `|e_i| <= s h_i` (`K = R⁻¹BᵀP`, `L = γ⁻²DᵀP`, eqs 20-21 at hover). At a box corner
    /// `|(K e)_j| = Σ_i |K_ji| h_i`, so `s = min(1, min_j ū_j / Σ_i |K_ji| h_i, …)`.
    ///
    /// Inside it the linear saddle point is admissible, so the Bellman equation (eq. 31) at
    /// a sample there is the unconstrained game's, which the quadratic critic fits: the
    /// learner's stack samples belong there. Bounds are physical (N, N m) and are put into
    /// game units with the game's input scale; infinite bounds never bind.
    pub fn unsaturated_scale(
        &self,
        h: &[f64; 12],
        input_bound: &[f64; 4],
        adversary_bound: &[f64; 4],
    ) -> f64 {
        let scale = &self.settings.input_scale;
        let reach = |g: &DMatrix<f64>, j: usize| -> f64 {
            (0..12).map(|i| g[(j, i)].abs() * h[i]).sum::<f64>()
        };
        let mut s: f64 = 1.0;
        for (j, ub) in scale.from_wrench(input_bound).iter().enumerate() {
            s = s.min(ub / reach(&self.solution.k, j));
        }
        if self.settings.adversary == AdversaryMap::Matched {
            for (j, ab) in scale.from_wrench(adversary_bound).iter().enumerate() {
                s = s.min(ab / reach(&self.solution.l, j));
            }
        }
        s
    }

    /// Relative error `‖W - W*‖ / ‖W*‖` of critic weights against the GARE weights.
    pub fn critic_rel_error(&self, w: &[f64]) -> f64 {
        rel_error(w, self.critic.as_slice())
    }
}

/// `(A_aug, B_aug, D_aug, Q_aug)` of the 12-state `(A, B, D)` augmented with the integral
/// of the first `ni` error components (module docs).
fn augment(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &DMatrix<f64>,
    q: f64,
    ia: &IntegralAction,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let ni = ia.states();
    let n = 12 + ni;
    let mut aa = DMatrix::zeros(n, n);
    aa.view_mut((0, 0), (12, 12)).copy_from(a);
    for j in 0..ni {
        aa[(12 + j, j)] = 1.0;
    }
    let mut ba = DMatrix::zeros(n, b.ncols());
    ba.view_mut((0, 0), (12, b.ncols())).copy_from(b);
    let mut da = DMatrix::zeros(n, d.ncols());
    da.view_mut((0, 0), (12, d.ncols())).copy_from(d);
    let mut qa = DMatrix::identity(n, n) * q;
    for j in 12..n {
        qa[(j, j)] = ia.q_i;
    }
    (aa, ba, da, qa)
}

/// The 78 quadratic-basis weights of a symmetric `P` (DESIGN.md §2).
pub fn weights(p: &DMatrix<f64>) -> DVector<f64> {
    QuadraticBasis::new(p.nrows())
        .weights_from_p(p)
        .expect("P is square by construction")
}

/// `‖w - w_ref‖₂ / ‖w_ref‖₂`.
pub fn rel_error(w: &[f64], w_ref: &[f64]) -> f64 {
    let d: f64 = w.iter().zip(w_ref).map(|(a, b)| (a - b) * (a - b)).sum();
    let n: f64 = w_ref.iter().map(|b| b * b).sum();
    (d / n).sqrt()
}
