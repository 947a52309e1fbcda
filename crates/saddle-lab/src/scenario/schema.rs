//! The sections of a scenario file as typed structs, with their defaults and value checks.
//!
//! Every struct denies unknown fields and documents its default (the value used when the key
//! is absent); `validate` methods return an error naming the dotted path of the first bad
//! field. Defaults are the paper's main mission (Section VI) where the paper gives a value.

use core::f64::consts::FRAC_PI_8;

use serde::{Deserialize, Serialize};

use saddle_core::check;
use saddle_quad::input_scale::InputScale;

use super::error::{join, ScenarioError};

/// Checks that `v` is finite, naming `field`.
pub(crate) fn finite(origin: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    check::finite(field, v)
        .map(drop)
        .map_err(|e| ScenarioError::field(origin, e))
}

/// Checks that `v` is finite and `> 0`, naming `field`.
pub(crate) fn positive(origin: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    check::positive(field, v)
        .map(drop)
        .map_err(|e| ScenarioError::field(origin, e))
}

/// Checks that `v > 0`, `+inf` included (a channel left unbounded), naming `field`.
fn positive_bound(origin: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    check::positive_bound(field, v)
        .map(drop)
        .map_err(|e| ScenarioError::field(origin, e))
}

fn finite_all(origin: &str, field: &str, v: &[f64]) -> Result<(), ScenarioError> {
    check::finite_all(field, v).map_err(|e| ScenarioError::field(origin, e))
}

// ---------------------------------------------------------------------------------------------
// [reference]

/// The reference kinds a `[reference]` table may name with `kind`.
pub const REFERENCE_KINDS: [&str; 5] = ["circle", "hover", "figure8", "helix", "waypoints"];

/// `[reference]`: the flat trajectory to track (NED, so altitude `h` is `z = -h`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ReferenceSpec {
    /// `kind = "circle"` (the default): the paper's circle unless overridden.
    Circle(CircleSpec),
    /// `kind = "hover"`: a fixed point.
    Hover(HoverSpec),
    /// `kind = "figure8"`: a lemniscate of Gerono.
    #[serde(rename = "figure8")]
    Figure8(Figure8Spec),
    /// `kind = "helix"`: a circle with a constant vertical speed.
    Helix(HelixSpec),
    /// `kind = "waypoints"`: a minimum-snap or minimum-jerk polynomial through waypoints.
    Waypoints(WaypointsSpec),
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec::Circle(CircleSpec::default())
    }
}

/// A circle `center + radius (cos(ω t + phase), sin(ω t + phase), 0)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CircleSpec {
    /// Centre (m, NED). Default `[0, 0, -24]` (24 m up).
    pub center: [f64; 3],
    /// Radius (m), `> 0`. Default 5.
    pub radius: f64,
    /// Angular rate ω (rad/s). Default 0.1 (the paper's `t/10`).
    pub angular_rate: f64,
    /// Phase at `t = 0` (rad). Default 0.
    pub phase: f64,
    /// Heading at `t = 0` (rad). Default π/8.
    pub yaw: f64,
    /// Constant yaw rate (rad/s). Default 0.
    pub yaw_rate: f64,
}

impl Default for CircleSpec {
    fn default() -> Self {
        Self {
            center: [0.0, 0.0, -24.0],
            radius: 5.0,
            angular_rate: 0.1,
            phase: 0.0,
            yaw: FRAC_PI_8,
            yaw_rate: 0.0,
        }
    }
}

/// A fixed point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HoverSpec {
    /// Position (m, NED). Default `[0, 0, -24]`.
    pub position: [f64; 3],
    /// Heading (rad). Default π/8.
    pub yaw: f64,
}

impl Default for HoverSpec {
    fn default() -> Self {
        Self {
            position: [0.0, 0.0, -24.0],
            yaw: FRAC_PI_8,
        }
    }
}

/// A lemniscate of Gerono `center + (a_x sin(ω t + φ), a_y sin(ω t + φ) cos(ω t + φ), 0)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Figure8Spec {
    /// Centre (m, NED). Default `[0, 0, -24]`.
    pub center: [f64; 3],
    /// Half-width along x (m), `> 0`. Default 5.
    pub amplitude_x: f64,
    /// Half-width along y (m), `> 0`. Default 5.
    pub amplitude_y: f64,
    /// Angular rate ω (rad/s). Default 0.1.
    pub angular_rate: f64,
    /// Phase at `t = 0` (rad). Default 0.
    pub phase: f64,
    /// Heading at `t = 0` (rad). Default π/8.
    pub yaw: f64,
    /// Constant yaw rate (rad/s). Default 0.
    pub yaw_rate: f64,
}

impl Default for Figure8Spec {
    fn default() -> Self {
        Self {
            center: [0.0, 0.0, -24.0],
            amplitude_x: 5.0,
            amplitude_y: 5.0,
            angular_rate: 0.1,
            phase: 0.0,
            yaw: FRAC_PI_8,
            yaw_rate: 0.0,
        }
    }
}

/// A circle climbing (or sinking) at a constant vertical speed; the circle's fields and
/// defaults are those of `kind = "circle"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HelixSpec {
    /// Centre at `t = 0` (m, NED). Default `[0, 0, -24]`.
    pub center: [f64; 3],
    /// Radius (m), `> 0`. Default 5.
    pub radius: f64,
    /// Angular rate ω (rad/s). Default 0.1.
    pub angular_rate: f64,
    /// Phase at `t = 0` (rad). Default 0.
    pub phase: f64,
    /// Heading at `t = 0` (rad). Default π/8.
    pub yaw: f64,
    /// Constant yaw rate (rad/s). Default 0.
    pub yaw_rate: f64,
    /// Vertical speed `ż` (m/s, NED: negative climbs). Default -0.1.
    pub vertical_speed: f64,
}

impl HelixSpec {
    fn circle(&self) -> CircleSpec {
        CircleSpec {
            center: self.center,
            radius: self.radius,
            angular_rate: self.angular_rate,
            phase: self.phase,
            yaw: self.yaw,
            yaw_rate: self.yaw_rate,
        }
    }
}

impl Default for HelixSpec {
    fn default() -> Self {
        let c = CircleSpec::default();
        Self {
            center: c.center,
            radius: c.radius,
            angular_rate: c.angular_rate,
            phase: c.phase,
            yaw: c.yaw,
            yaw_rate: c.yaw_rate,
            vertical_speed: -0.1,
        }
    }
}

/// One waypoint of a polynomial reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    /// Time (s); strictly increasing along the list. Required.
    pub time: f64,
    /// Position (m, NED). Required.
    pub position: [f64; 3],
    /// Heading (rad). Default 0.
    #[serde(default)]
    pub yaw: f64,
}

/// Which derivative's energy a waypoint polynomial minimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmoothnessSpec {
    /// Minimum snap (degree 7). The default.
    #[default]
    Snap,
    /// Minimum jerk (degree 5).
    Jerk,
}

/// A polynomial through waypoints, at rest at both ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointsSpec {
    /// `"snap"` (default) or `"jerk"`.
    #[serde(default)]
    pub smoothness: SmoothnessSpec,
    /// At least two waypoints. Required.
    pub points: Vec<WaypointSpec>,
}

impl ReferenceSpec {
    /// Checks every value (finite, positive sizes, at least two increasing waypoints).
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let p = "reference";
        let circle = |c: &CircleSpec| -> Result<(), ScenarioError> {
            finite_all(origin, &join(p, "center"), &c.center)?;
            positive(origin, &join(p, "radius"), c.radius)?;
            finite(origin, &join(p, "angular_rate"), c.angular_rate)?;
            finite(origin, &join(p, "phase"), c.phase)?;
            finite(origin, &join(p, "yaw"), c.yaw)?;
            finite(origin, &join(p, "yaw_rate"), c.yaw_rate)
        };
        match self {
            ReferenceSpec::Circle(c) => circle(c),
            ReferenceSpec::Hover(h) => {
                finite_all(origin, &join(p, "position"), &h.position)?;
                finite(origin, &join(p, "yaw"), h.yaw)
            }
            ReferenceSpec::Figure8(f) => {
                finite_all(origin, &join(p, "center"), &f.center)?;
                positive(origin, &join(p, "amplitude_x"), f.amplitude_x)?;
                positive(origin, &join(p, "amplitude_y"), f.amplitude_y)?;
                finite(origin, &join(p, "angular_rate"), f.angular_rate)?;
                finite(origin, &join(p, "phase"), f.phase)?;
                finite(origin, &join(p, "yaw"), f.yaw)?;
                finite(origin, &join(p, "yaw_rate"), f.yaw_rate)
            }
            ReferenceSpec::Helix(h) => {
                circle(&h.circle())?;
                finite(origin, &join(p, "vertical_speed"), h.vertical_speed)
            }
            ReferenceSpec::Waypoints(w) => {
                if w.points.len() < 2 {
                    return Err(ScenarioError::invalid(
                        origin,
                        join(p, "points"),
                        format!("needs at least 2 waypoints, got {}", w.points.len()),
                    ));
                }
                for (i, pt) in w.points.iter().enumerate() {
                    let f = format!("{p}.points[{i}]");
                    finite(origin, &join(&f, "time"), pt.time)?;
                    finite_all(origin, &join(&f, "position"), &pt.position)?;
                    finite(origin, &join(&f, "yaw"), pt.yaw)?;
                    if i > 0 && pt.time <= w.points[i - 1].time {
                        return Err(ScenarioError::invalid(
                            origin,
                            join(&f, "time"),
                            format!(
                                "must be after the previous waypoint's time {}, got {}",
                                w.points[i - 1].time,
                                pt.time
                            ),
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// The reference as a `saddle_quad` trajectory (the values are assumed validated; a
    /// construction error is still reported, naming `reference`).
    pub fn build(
        &self,
        origin: &str,
    ) -> Result<saddle_quad::reference::AnyReference, ScenarioError> {
        use nalgebra::Vector3;
        use saddle_quad::reference::{
            AnyReference, Circle, FigureEight, Helix, Hover, PolynomialTrajectory, Smoothness,
            Waypoint, YawProfile,
        };
        let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let circle = |c: &CircleSpec| Circle {
            center: v(c.center),
            radius: c.radius,
            angular_rate: c.angular_rate,
            phase: c.phase,
            yaw: YawProfile {
                initial: c.yaw,
                rate: c.yaw_rate,
            },
        };
        let err = |e: saddle_quad::reference::ReferenceError| {
            ScenarioError::invalid(origin, "reference", e.to_string())
        };
        let r: AnyReference = match self {
            ReferenceSpec::Circle(c) => circle(c).into(),
            ReferenceSpec::Hover(h) => Hover::new(v(h.position), h.yaw).map_err(err)?.into(),
            ReferenceSpec::Figure8(f) => FigureEight {
                center: v(f.center),
                amplitude_x: f.amplitude_x,
                amplitude_y: f.amplitude_y,
                angular_rate: f.angular_rate,
                phase: f.phase,
                yaw: YawProfile {
                    initial: f.yaw,
                    rate: f.yaw_rate,
                },
            }
            .into(),
            ReferenceSpec::Helix(h) => Helix::new(circle(&h.circle()), h.vertical_speed)
                .map_err(err)?
                .into(),
            ReferenceSpec::Waypoints(w) => {
                let pts: Vec<Waypoint> = w
                    .points
                    .iter()
                    .map(|p| Waypoint::new(p.time, v(p.position), p.yaw))
                    .collect();
                let s = match w.smoothness {
                    SmoothnessSpec::Snap => Smoothness::MinimumSnap,
                    SmoothnessSpec::Jerk => Smoothness::MinimumJerk,
                };
                PolynomialTrajectory::new(&pts, s).map_err(err)?.into()
            }
        };
        Ok(r)
    }
}

// ---------------------------------------------------------------------------------------------
// Weights (Q, R)

/// A symmetric weight matrix written as a scalar (`s I`), a diagonal (list) or a full matrix
/// (list of rows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum WeightSpec {
    /// `s I`.
    Scalar(f64),
    /// `diag(d)`.
    Diagonal(Vec<f64>),
    /// Rows of a full matrix.
    Full(Vec<Vec<f64>>),
}

impl WeightSpec {
    /// The matrix of size `n`, checked symmetric positive definite (Cholesky), naming `field`;
    /// each entry finite and zero or a normal number ([`check::finite_normal`]).
    pub fn matrix(
        &self,
        n: usize,
        origin: &str,
        field: &str,
    ) -> Result<nalgebra::DMatrix<f64>, ScenarioError> {
        let m = match self {
            WeightSpec::Scalar(s) => {
                check::finite_normal(field, *s).map_err(|e| ScenarioError::field(origin, e))?;
                nalgebra::DMatrix::identity(n, n) * *s
            }
            WeightSpec::Diagonal(d) => {
                if d.len() != n {
                    return Err(ScenarioError::invalid(
                        origin,
                        field,
                        format!("a diagonal needs {n} entries, got {}", d.len()),
                    ));
                }
                check::finite_normal_all(field, d).map_err(|e| ScenarioError::field(origin, e))?;
                nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(d))
            }
            WeightSpec::Full(rows) => {
                if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                    return Err(ScenarioError::invalid(
                        origin,
                        field,
                        format!("a full matrix needs {n} rows of {n} entries"),
                    ));
                }
                for (i, r) in rows.iter().enumerate() {
                    check::finite_normal_all(&format!("{field}[{i}]"), r)
                        .map_err(|e| ScenarioError::field(origin, e))?;
                }
                nalgebra::DMatrix::from_fn(n, n, |i, j| rows[i][j])
            }
        };
        let asym = (&m - m.transpose()).abs().max();
        // Symmetry to a relative 1e-12: the matrix is written by hand, so any asymmetry above
        // rounding of decimal literals is a typo.
        if asym > 1e-12 * m.abs().max().max(1.0) {
            return Err(ScenarioError::invalid(
                origin,
                field,
                format!("must be symmetric (largest |M - Mᵀ| entry {asym:e})"),
            ));
        }
        if nalgebra::Cholesky::new(m.clone()).is_none() {
            return Err(ScenarioError::invalid(
                origin,
                field,
                "must be positive definite",
            ));
        }
        Ok(m)
    }
}

// ---------------------------------------------------------------------------------------------
// [controller]

/// The controller kinds a `[controller]` table may name with `kind`.
pub const CONTROLLER_KINDS: [&str; 6] = ["learned", "lqr", "hinf", "se3", "pid", "open_loop"];

/// `[controller]`: which controller flies, and its settings. The weights and the tilt limit
/// are shared by every kind so baselines and the learned controller solve the same problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSpec {
    /// `"learned"` (default), `"lqr"`, `"hinf"`, `"se3"` or `"pid"`.
    pub kind: ControllerKind,
    /// Attenuation level γ (learned, hinf), `> 0`. Default 4.
    pub gamma: f64,
    /// State weight Q (12×12): scalar, diagonal or full, positive definite. Default 1 (I₁₂).
    pub q: WeightSpec,
    /// Input weight R (4×4) on the game's inputs (see `input_scale`): scalar, diagonal or
    /// full, positive definite. Default 1 (I₄).
    pub r: WeightSpec,
    /// The units of the game's inputs, `u = S ũ` for the operator and the matched adversary
    /// (`saddle_quad::input_scale`): `"vehicle"` (default; each channel against the
    /// vehicle's largest wrench relative to the Bebop 2's, exactly SI on the Bebop 2),
    /// `"si"` (N and N m on every vehicle) or four positive scales. R, γ's adversary
    /// penalty, the learned controller, the LQR and H∞ gains, the GARE adversary and the
    /// run's cost integrals all use them.
    #[serde(skip_serializing_if = "InputUnits::is_default")]
    pub input_scale: InputUnits,
    /// Largest commanded tilt |φ|, |θ| (degrees), in (0, 90). Default 40.
    pub tilt_limit_deg: f64,
    /// Saturation bounds ū on the deviation `u_o` per channel `[T, τ_φ, τ_θ, τ_ψ]` (N, N m),
    /// each `> 0` (eq. 16, for the learned controller and, when given, the run's cost `R_s`;
    /// `inf` leaves a channel unbounded, with the quadratic `uᵀRu`). Absent: the learned
    /// controller saturates at the vehicle's own rotor authority about hover
    /// (`saddle_quad::vehicle::Vehicle::hover_authority`, the rotor limits through the
    /// mixer), and the run's cost is the quadratic `uᵀRu` for every controller (DESIGN.md
    /// §10). `[inf, inf, inf, inf]` is the classical unbounded game.
    pub input_bound: Option<[f64; 4]>,
    /// The game's admissible box for the adversary, `|u_a,j| <= b_j` on
    /// `[T, τ_φ, τ_θ, τ_ψ]` (N, N m), each `> 0` (`inf` for an unbounded channel): the
    /// learned worst case (eq. 21) is clamped into it in the game the learner solves, and
    /// everything the actuator map applies (adversary plus `[adversary] signals`) is clamped
    /// into it in the loop, for every controller (`perturb.channel_bound`). Absent: half of
    /// `ū` on the actuator map (`scenario::fly::resolved_bounds`), none on the force/torque
    /// map.
    pub adversary_bound: Option<[f64; 4]>,
    /// Learner settings for `kind = "learned"` (`saddle_core::learner::LearnerOverrides`:
    /// the `LearnerConfig` keys, the same as a problem file's `[online]`), laid over the
    /// preset's.
    pub learner: Option<saddle_core::learner::LearnerOverrides>,
    /// The learned controller's configuration before `learner` is laid over it (`kind =
    /// "learned"`): `"policy_iteration"` (default, converging) or `"paper_literal"`.
    pub preset: LearnedPreset,
    /// A scenario file (relative to this one's folder) to fly first; this run then starts
    /// with the learned controller as that flight left it (`kind = "learned"`, the same
    /// `[controller]` apart from `after` and `freeze`). Absent: a fresh controller.
    pub after: Option<String>,
    /// Freeze the learned controller's weights for this run (no learning, no exploration):
    /// with `after`, the weights it learned; without, its initial ones. Default false.
    pub freeze: bool,
    /// Integral action for the learned controller (the position error's integral as extra
    /// game states, DESIGN.md §10); absent: none.
    pub integral: Option<IntegralSpec>,
    /// A pre-trained critic for the learned controller (`saddle pretrain`'s output, relative
    /// to this file's folder, or a shipped file's keyword: `"shipped"` for the default,
    /// `"shipped-huber"` for the game with a saturating position cost): its critic is
    /// then the file's quadratic terms plus frozen network, warm-started from the file's
    /// weights, in the game with the file's tilt barrier in `Q` (DESIGN.md §13). The file's
    /// game must be this scenario's (vehicle, γ, Q, R, input units, `ū` and the adversary's
    /// box), which is checked when the scenario is read. Absent: the quadratic critic.
    pub critic_file: Option<String>,
    /// The learned controller's error clip, a reference governor outside the game: `true`
    /// (default), `false` (off) or twelve half-widths ([`ErrorClipSpec`]).
    #[serde(skip_serializing_if = "ErrorClipSpec::is_default")]
    pub error_clip: ErrorClipSpec,
    /// The learned controller's critic in saturated coordinates: twelve widths `c` in the
    /// error's order (`inf`: that state as it is), the critic then `V̂(e) = Wᵀφ(σ(e))` with
    /// `σ_i = c_i tanh(e_i / c_i)` (`saddle_core::basis::SaturatedCoordinates`): its gradient,
    /// and the operator's demand, stay bounded in the saturated errors, and its Hessian at
    /// the reference is the plain critic's. Part of the value, unlike the clip. Absent: none.
    pub critic_saturation: Option<[f64; 12]>,
    /// Add the critic file's kinematic value term after its critic (`true`): a term of the
    /// position and attitude errors fitted to the returns of the critic's greedy pair over
    /// the envelope, which changes the value far from the reference and not that pair
    /// (`saddle_core::basis::KinematicValue`, DESIGN.md §13). Needs `critic_file` with such a
    /// term and `critic_saturation` equal to the coordinates it was fitted in. Default false.
    #[serde(skip_serializing_if = "core::ops::Not::not")]
    pub critic_kinematic_value: bool,
    /// Add the critic file's unactuated value term after its critic (`true`), in place of the
    /// kinematic one: a term of the position and attitude errors and of the velocity error
    /// across the thrust axis, fitted to the same returns of the critic's greedy pair, which
    /// in the hover game it leaves unchanged too (`saddle_quad::unactuated_value`, DESIGN.md
    /// §13). Needs a file with such a term, `critic_saturation` equal to the coordinates it
    /// was fitted in, and `critic_kinematic_value` false. Default false.
    #[serde(skip_serializing_if = "core::ops::Not::not")]
    pub critic_unactuated_value: bool,
    /// A position cost that saturates far from the reference: three pseudo-Huber widths `c`
    /// (m) on `[x, y, z]`, each `> 0` (`inf`: that axis quadratic), so that the game's cost
    /// `q h_c(e_i)` grows like the distance beyond `c` and is `q e_i²` to second order
    /// (`saddle_quad::controllers::position_cost`, DESIGN.md §13). It is part of the game
    /// the learned controller solves and of every run's cost integral (the dissipation and
    /// attenuation checks), as `q` is. A critic file trained in such a game must be flown
    /// with its widths. Not with `integral`. Absent: the paper's quadratic cost.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_cost: Option<[f64; 3]>,
    /// SE(3) only: allocate its wrench with attitude priority (roll/pitch torque kept, yaw and
    /// collective give way when the rotors cannot produce it; `Mixer::prioritize_attitude`).
    /// Absent: the controller's default (on); `false`: the plain per-rotor clamp.
    pub attitude_priority: Option<bool>,
    /// `kind = "open_loop"` only, and required there: the command table it plays.
    pub open_loop: Option<OpenLoopSpec>,
}

/// `[controller.open_loop]`: the commands an open-loop run plays
/// (`saddle_quad::controllers::open_loop`), as rows `[t, c₁, c₂, c₃, c₄]` in `table` or in a
/// CSV `file` (relative to the scenario's folder; `#` comments and one header line allowed).
/// A file is read when the scenario is loaded, into `table`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OpenLoopSpec {
    /// `"rotor_speeds"` (rad/s, default) or `"wrench"` (N, N m).
    pub command: OpenLoopCommand,
    /// `"hold"` (default) or `"linear"`.
    pub interpolation: OpenLoopInterpolation,
    /// The rows.
    pub table: Vec<[f64; 5]>,
    /// A CSV file of the rows instead of `table`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

/// `[controller.open_loop] command`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenLoopCommand {
    /// Rotor speeds, rad/s.
    #[default]
    RotorSpeeds,
    /// The wrench `[T, τ_φ, τ_θ, τ_ψ]`.
    Wrench,
}

/// `[controller.open_loop] interpolation`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenLoopInterpolation {
    /// Zero-order hold.
    #[default]
    Hold,
    /// Linear between rows.
    Linear,
}

impl OpenLoopSpec {
    /// The controller for `vehicle` (errors name `controller.open_loop.table[i][j]`).
    pub fn build(
        &self,
        vehicle: &saddle_quad::vehicle::Vehicle,
        origin: &str,
    ) -> Result<saddle_quad::controllers::open_loop::OpenLoop, ScenarioError> {
        use saddle_quad::controllers::open_loop::{Command, Interpolation, OpenLoop};
        let command = match self.command {
            OpenLoopCommand::RotorSpeeds => Command::RotorSpeeds,
            OpenLoopCommand::Wrench => Command::Wrench,
        };
        let interpolation = match self.interpolation {
            OpenLoopInterpolation::Hold => Interpolation::Hold,
            OpenLoopInterpolation::Linear => Interpolation::Linear,
        };
        OpenLoop::new(vehicle, command, interpolation, &self.table).map_err(|e| {
            let field = format!("controller.open_loop.{}", e.field);
            ScenarioError::field(origin, e.renamed(field))
        })
    }
}

/// Most rows an open-loop table may hold (a million rows is 2000 s at 500 Hz).
pub const MAX_OPEN_LOOP_ROWS: usize = 1_000_000;

/// The rows of an open-loop CSV file's text: five numbers per line, `#` comments and blank
/// lines skipped, and a first line that is not numeric taken as a header. Errors name the
/// line.
pub fn parse_open_loop_csv(text: &str) -> Result<Vec<[f64; 5]>, String> {
    let mut rows = Vec::new();
    let mut first = true;
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Result<Vec<f64>, _> = cells.iter().map(|c| c.parse::<f64>()).collect();
        match parsed {
            Err(_) if first => {}
            Err(_) => return Err(format!("line {}: not five numbers: `{line}`", n + 1)),
            Ok(v) if v.len() != 5 => {
                return Err(format!(
                    "line {}: {} columns, expected 5 (t and four commands)",
                    n + 1,
                    v.len()
                ))
            }
            Ok(v) => {
                if rows.len() == MAX_OPEN_LOOP_ROWS {
                    return Err(format!("more than {MAX_OPEN_LOOP_ROWS} rows"));
                }
                rows.push([v[0], v[1], v[2], v[3], v[4]]);
            }
        }
        first = false;
    }
    Ok(rows)
}

/// `[controller] input_scale`: the units of the game's inputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum InputUnits {
    /// `"vehicle"`: `saddle_quad::input_scale::InputScale::of_vehicle`.
    #[default]
    Vehicle,
    /// `"si"`: no scaling.
    Si,
    /// Four scales `[s_T, s_φ, s_θ, s_ψ]`, each `> 0`.
    Scale([f64; 4]),
}

impl InputUnits {
    const NAMES: [&'static str; 2] = ["vehicle", "si"];

    fn is_default(&self) -> bool {
        *self == Self::Vehicle
    }

    /// The scales for `vehicle`.
    pub fn scale(&self, vehicle: &saddle_quad::vehicle::Vehicle) -> InputScale {
        match self {
            Self::Vehicle => InputScale::of_vehicle(vehicle),
            Self::Si => InputScale::SI,
            Self::Scale(v) => InputScale(*v),
        }
    }
}

impl Serialize for InputUnits {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Vehicle => s.serialize_str(Self::NAMES[0]),
            Self::Si => s.serialize_str(Self::NAMES[1]),
            Self::Scale(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for InputUnits {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = InputUnits;
            fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                write!(f, "\"vehicle\", \"si\" or four positive scales")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<InputUnits, E> {
                match v {
                    "vehicle" => Ok(InputUnits::Vehicle),
                    "si" => Ok(InputUnits::Si),
                    _ => {
                        let hint = super::error::did_you_mean(v, InputUnits::NAMES)
                            .map(|s| format!("; did you mean `{s}`?"))
                            .unwrap_or_default();
                        Err(E::custom(format!(
                            "expected \"vehicle\", \"si\" or four positive scales, found \"{v}\"{hint}"
                        )))
                    }
                }
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<InputUnits, A::Error> {
                let mut v = [0.0; 4];
                for (i, slot) in v.iter_mut().enumerate() {
                    *slot = a
                        .next_element::<f64>()?
                        .ok_or_else(|| serde::de::Error::invalid_length(i, &"four scales"))?;
                }
                if a.next_element::<f64>()?.is_some() {
                    return Err(serde::de::Error::invalid_length(5, &"four scales"));
                }
                Ok(InputUnits::Scale(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[controller] error_clip`: the learned controller's reference governor, which clips the
/// tracking error it acts on (`saddle_quad::controllers::learned::ERROR_CLIP`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ErrorClipSpec {
    /// `true` (default): `ERROR_CLIP` (1 m horizontally, 5 m vertically, 1.5 and 3 m/s).
    #[default]
    On,
    /// `false`: no clip; the critic sees the whole error (the deep critic's test).
    Off,
    /// Twelve half-widths in the error's order, each `> 0` (`inf`: that state unclipped).
    Widths([f64; 12]),
}

impl ErrorClipSpec {
    fn is_default(&self) -> bool {
        *self == Self::On
    }

    /// The half-widths the controller clips to.
    pub fn widths(&self) -> [f64; 12] {
        match self {
            Self::On => saddle_quad::controllers::learned::ERROR_CLIP,
            Self::Off => [f64::INFINITY; 12],
            Self::Widths(w) => *w,
        }
    }
}

impl Serialize for ErrorClipSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::On => s.serialize_bool(true),
            Self::Off => s.serialize_bool(false),
            Self::Widths(w) => w.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for ErrorClipSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = ErrorClipSpec;
            fn expecting(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
                write!(f, "true, false or twelve positive half-widths")
            }
            fn visit_bool<E: serde::de::Error>(self, v: bool) -> Result<ErrorClipSpec, E> {
                Ok(if v {
                    ErrorClipSpec::On
                } else {
                    ErrorClipSpec::Off
                })
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<ErrorClipSpec, A::Error> {
                let mut w = [0.0; 12];
                for (i, slot) in w.iter_mut().enumerate() {
                    *slot = a.next_element::<f64>()?.ok_or_else(|| {
                        serde::de::Error::invalid_length(i, &"twelve half-widths")
                    })?;
                }
                if a.next_element::<f64>()?.is_some() {
                    return Err(serde::de::Error::invalid_length(13, &"twelve half-widths"));
                }
                Ok(ErrorClipSpec::Widths(w))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[controller.integral]`: integral action of the learned controller
/// (`saddle_quad::controllers::learned::IntegralAction`, whose docs give the defaults' reasons).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntegralSpec {
    /// Weight `q_i` of the integral states in `Q`, `> 0`. Default 0.3.
    pub q_i: f64,
    /// Also integrate the yaw error. Default false.
    pub yaw: bool,
    /// Anti-windup clamp `|ξ_j| <= limit` (m s), `> 0`. Default 2.
    pub limit: f64,
    /// Half-width of the off-trajectory sample box for `ξ` (m s), `> 0`. Default 0.05.
    pub sample_box: f64,
}

impl Default for IntegralSpec {
    fn default() -> Self {
        let d = saddle_quad::controllers::learned::IntegralAction::default();
        Self {
            q_i: d.q_i,
            yaw: d.yaw,
            limit: d.limit,
            sample_box: d.sample_box,
        }
    }
}

impl IntegralSpec {
    /// The controller's setting.
    pub fn action(&self) -> saddle_quad::controllers::learned::IntegralAction {
        saddle_quad::controllers::learned::IntegralAction {
            q_i: self.q_i,
            yaw: self.yaw,
            limit: self.limit,
            sample_box: self.sample_box,
        }
    }
}

/// `[controller] preset`: the learned controller's configuration (`kind = "learned"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LearnedPreset {
    /// Least-squares critic with re-evaluated replay and greedy actors, started from a
    /// stabilizing warm start that is not the answer (the CARE policy with R ×10); the
    /// default (`LearnedSettings::policy_iteration`).
    #[default]
    PolicyIteration,
    /// The laws (35)/(41)/(47) as printed, recorded replay, `U[0,1]` initial weights,
    /// α = 10, α_uo = α_ua = 2 (`LearnedSettings::paper`).
    PaperLiteral,
}

/// The controller kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The online zero-sum-game learner (the paper's method).
    #[default]
    Learned,
    /// Saturated LQR from the hover linearization.
    Lqr,
    /// Saturated H∞ state feedback from the hover linearization (GARE at γ).
    Hinf,
    /// The SE(3) geometric controller of Lee, Leok and McClamroch (2010).
    Se3,
    /// Cascaded PID.
    Pid,
    /// A table of rotor speeds or wrenches played against time (`[controller.open_loop]`).
    OpenLoop,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Learned,
            gamma: 4.0,
            q: WeightSpec::Scalar(1.0),
            r: WeightSpec::Scalar(1.0),
            input_scale: InputUnits::Vehicle,
            tilt_limit_deg: 40.0,
            input_bound: None,
            adversary_bound: None,
            learner: None,
            preset: LearnedPreset::PolicyIteration,
            after: None,
            freeze: false,
            integral: None,
            critic_file: None,
            error_clip: ErrorClipSpec::On,
            critic_saturation: None,
            critic_kinematic_value: false,
            critic_unactuated_value: false,
            position_cost: None,
            attitude_priority: None,
            open_loop: None,
        }
    }
}

impl ControllerSpec {
    /// Checks γ, Q, R, the tilt limit and the bounds.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        positive(origin, "controller.gamma", self.gamma)?;
        self.q.matrix(12, origin, "controller.q")?;
        self.r.matrix(4, origin, "controller.r")?;
        positive(origin, "controller.tilt_limit_deg", self.tilt_limit_deg)?;
        if self.tilt_limit_deg >= 90.0 {
            return Err(ScenarioError::invalid(
                origin,
                "controller.tilt_limit_deg",
                format!("must be below 90, got {}", self.tilt_limit_deg),
            ));
        }
        if let Some(b) = &self.input_bound {
            for (i, x) in b.iter().enumerate() {
                positive_bound(origin, &format!("controller.input_bound[{i}]"), *x)?;
            }
        }
        if let Some(b) = &self.adversary_bound {
            for (i, x) in b.iter().enumerate() {
                positive_bound(origin, &format!("controller.adversary_bound[{i}]"), *x)?;
            }
        }
        if let ErrorClipSpec::Widths(w) = &self.error_clip {
            for (i, x) in w.iter().enumerate() {
                positive_bound(origin, &format!("controller.error_clip[{i}]"), *x)?;
            }
        }
        if let Some(w) = &self.critic_saturation {
            for (i, x) in w.iter().enumerate() {
                positive_bound(origin, &format!("controller.critic_saturation[{i}]"), *x)?;
            }
        }
        if let InputUnits::Scale(v) = &self.input_scale {
            for (i, x) in v.iter().enumerate() {
                positive(origin, &format!("controller.input_scale[{i}]"), *x)?;
            }
        }
        if let Some(w) = &self.position_cost {
            saddle_quad::controllers::position_cost::PositionCost::named(
                *w,
                "controller.position_cost",
            )
            .map_err(|e| ScenarioError::field(origin, e))?;
            if self.integral.is_some() {
                return Err(ScenarioError::invalid(
                    origin,
                    "controller.position_cost",
                    "the saturating position cost is defined on the 12-state game; controller.integral adds states",
                ));
            }
        }
        let learned_only = [
            ("controller.learner", self.learner.is_some()),
            (
                "controller.preset",
                self.preset != LearnedPreset::PolicyIteration,
            ),
            ("controller.after", self.after.is_some()),
            ("controller.freeze", self.freeze),
            ("controller.integral", self.integral.is_some()),
            ("controller.critic_file", self.critic_file.is_some()),
            ("controller.error_clip", !self.error_clip.is_default()),
            (
                "controller.critic_saturation",
                self.critic_saturation.is_some(),
            ),
            (
                "controller.critic_kinematic_value",
                self.critic_kinematic_value,
            ),
            (
                "controller.critic_unactuated_value",
                self.critic_unactuated_value,
            ),
        ];
        if self.kind != ControllerKind::Learned {
            if let Some((field, _)) = learned_only.iter().find(|(_, set)| *set) {
                return Err(ScenarioError::invalid(
                    origin,
                    *field,
                    "only for kind = \"learned\"",
                ));
            }
        }
        match (&self.open_loop, self.kind == ControllerKind::OpenLoop) {
            (Some(_), false) => {
                return Err(ScenarioError::invalid(
                    origin,
                    "controller.open_loop",
                    "only for kind = \"open_loop\"",
                ))
            }
            (None, true) => {
                return Err(ScenarioError::new(
                    super::error::ErrorKind::Missing,
                    origin,
                    "controller.open_loop",
                    "kind = \"open_loop\" needs a table or a file of commands",
                ))
            }
            (Some(ol), true) => {
                if ol.file.is_some() != ol.table.is_empty() {
                    return Err(ScenarioError::invalid(
                        origin,
                        "controller.open_loop",
                        "give exactly one of `table` and `file`",
                    ));
                }
                if ol.table.len() > MAX_OPEN_LOOP_ROWS {
                    return Err(ScenarioError::invalid(
                        origin,
                        "controller.open_loop.table",
                        format!("more than {MAX_OPEN_LOOP_ROWS} rows"),
                    ));
                }
            }
            (None, false) => {}
        }
        if self.kind != ControllerKind::Se3 && self.attitude_priority.is_some() {
            return Err(ScenarioError::invalid(
                origin,
                "controller.attitude_priority",
                "only for kind = \"se3\"",
            ));
        }
        if let Some(i) = &self.integral {
            positive(origin, "controller.integral.q_i", i.q_i)?;
            positive(origin, "controller.integral.limit", i.limit)?;
            positive(origin, "controller.integral.sample_box", i.sample_box)?;
        }
        if let Some(a) = &self.after {
            if a.trim().is_empty() {
                return Err(ScenarioError::invalid(
                    origin,
                    "controller.after",
                    "must name a scenario file (relative to this one's folder)",
                ));
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// [adversary], [perturbations], [sim], [output]: the simulation's own types
//
// These sections are read straight into `saddle_lab::sim::SimConfig` and
// `saddle_lab::perturb::PerturbConfig` (serde, unknown fields denied, validated by them), so a
// scenario offers exactly what the loop implements; see `scenario::sim_config`.

/// `[adversary] kind`: who plays the adversary of the game.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdversaryChoice {
    /// No adversary beyond the exogenous `signals`.
    None,
    /// The controller's learned worst case (eqs 45, 52) applied to the plant; a controller
    /// without one contributes 0 (counted in the run's statistics). The default: the paper's
    /// "adversary acting throughout".
    #[default]
    Learned,
    /// `u_a = γ⁻² kᵀ P e` with `P` the hover GARE solution at the controller's γ, Q, R: the
    /// same adversary for every controller (for comparing baselines with the learned one).
    WorstCaseGare,
}

/// The `[adversary]` table.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdversarySpec {
    /// `"learned"` (default), `"worst_case_gare"` or `"none"`.
    pub kind: AdversaryChoice,
    /// Input map: `"actuator"` (default, k = g) or `"force_torque"` (δ1, δ2 of eqs 6-7).
    pub map: crate::perturb::AdversaryMap,
    /// Exogenous signals added to `u_a` (`saddle_lab::perturb::Signal`). Default none.
    pub signals: Vec<crate::perturb::Signal>,
    /// Norm bound on the applied `u_a`: a number `> 0`, or `"error_clip"` for the hover-GARE
    /// worst case's norm at the corner of the learned controller's error clip
    /// (`scenario::fly::error_clip_bound`); absent: unbounded.
    pub max_norm: Option<NormBound>,
}

/// `[adversary] max_norm`: a number, or a bound the run computes when it is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormBound {
    /// This bound (validated `> 0` by the loop).
    Value(f64),
    /// `"error_clip"`: `‖γ⁻² kᵀ P e‖` at the corner of the learned controller's error clip
    /// (angles and rates 0), `P` the hover GARE at the controller's γ, Q, R.
    ErrorClip,
}

impl NormBound {
    /// The string that names [`NormBound::ErrorClip`].
    pub const ERROR_CLIP: &'static str = "error_clip";
}

impl Serialize for NormBound {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            NormBound::Value(v) => s.serialize_f64(*v),
            NormBound::ErrorClip => s.serialize_str(Self::ERROR_CLIP),
        }
    }
}

impl<'de> Deserialize<'de> for NormBound {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = crate::sim::config::number_or_word(d, "a number", NormBound::ERROR_CLIP, |v| {
            super::error::did_you_mean(v, [NormBound::ERROR_CLIP])
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default()
        })?;
        Ok(v.map_or(NormBound::ErrorClip, NormBound::Value))
    }
}

/// The `[perturbations]` table: what the sensors report and what breaks. All off by default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerturbationSpec {
    /// Measurement attacks: `noise` per group, `bias`, spoofing `ramps`, `dropouts`.
    pub measurement: crate::perturb::MeasurementConfig,
    /// Dryden turbulence gusts; absent: calm air.
    pub gust: Option<crate::perturb::DrydenConfig>,
    /// Faults: `rotor_loss`, `stuck_rotor`, `sensor_dropout`.
    pub faults: Vec<crate::perturb::Fault>,
    /// A constant push `{ accel = [m/s², NED], torque = [N m, body] }` on the plant,
    /// whatever the adversary map; absent: none.
    pub disturbance: Option<crate::perturb::ConstantDisturbance>,
}

/// The `[output]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Write the time-series log `logs/<name>.csv`. Default true.
    pub log: bool,
    /// Log rate (Hz, `>= 100`, a whole number of control periods per sample). Default 100.
    pub rate_hz: f64,
    /// Log the measured state beside the true one; absent: when measurements are attacked.
    pub measured: Option<bool>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            log: true,
            rate_hz: 100.0,
            measured: None,
        }
    }
}
