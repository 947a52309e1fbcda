//! The sections of a scenario file as typed structs, with their defaults and value checks.
//!
//! Every struct denies unknown fields and documents its default (the value used when the key
//! is absent); `validate` methods return an error naming the dotted path of the first bad
//! field. Defaults are the paper's main mission (Section VI) where the paper gives a value.

use core::f64::consts::FRAC_PI_8;

use serde::{Deserialize, Serialize};

use super::error::{join, ScenarioError};

/// Checks that `v` is finite, naming `field`.
pub(crate) fn finite(origin: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            origin,
            field,
            format!("must be finite, got {v}"),
        ))
    }
}

/// Checks that `v` is finite and `> 0`, naming `field`.
pub(crate) fn positive(origin: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(origin, field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            origin,
            field,
            format!("must be positive, got {v}"),
        ))
    }
}

/// Checks that `v` is finite and `>= 0`, naming `field`.
pub(crate) fn non_negative(origin: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    finite(origin, field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(ScenarioError::invalid(
            origin,
            field,
            format!("must be non-negative, got {v}"),
        ))
    }
}

fn finite_all(origin: &str, field: &str, v: &[f64]) -> Result<(), ScenarioError> {
    for (i, x) in v.iter().enumerate() {
        finite(origin, &format!("{field}[{i}]"), *x)?;
    }
    Ok(())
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
    /// The matrix of size `n`, checked symmetric positive definite (Cholesky), naming `field`.
    pub fn matrix(
        &self,
        n: usize,
        origin: &str,
        field: &str,
    ) -> Result<nalgebra::DMatrix<f64>, ScenarioError> {
        let m = match self {
            WeightSpec::Scalar(s) => {
                finite(origin, field, *s)?;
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
                finite_all(origin, field, d)?;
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
                    finite_all(origin, &format!("{field}[{i}]"), r)?;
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
pub const CONTROLLER_KINDS: [&str; 5] = ["learned", "lqr", "hinf", "se3", "pid"];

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
    /// Input weight R (4×4): scalar, diagonal or full, positive definite. Default 1 (I₄).
    pub r: WeightSpec,
    /// Largest commanded tilt |φ|, |θ| (degrees), in (0, 90). Default 40.
    pub tilt_limit_deg: f64,
    /// Saturation bounds ū on the deviation `u_o` per channel `[T, τ_φ, τ_θ, τ_ψ]` (N, N m),
    /// each `> 0`; absent: derived from the vehicle's rotor limits by the controller.
    pub input_bound: Option<[f64; 4]>,
    /// Learner settings for `kind = "learned"` (`saddle_core::learner::LearnerConfig`
    /// fields); checked by the learned controller when it is built.
    pub learner: Option<toml::Table>,
    /// Gains for `kind = "se3"` and `"pid"`; checked by the baseline when it is built.
    pub gains: Option<toml::Table>,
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
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Learned,
            gamma: 4.0,
            q: WeightSpec::Scalar(1.0),
            r: WeightSpec::Scalar(1.0),
            tilt_limit_deg: 40.0,
            input_bound: None,
            learner: None,
            gains: None,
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
                positive(origin, &format!("controller.input_bound[{i}]"), *x)?;
            }
        }
        if self.learner.is_some() && self.kind != ControllerKind::Learned {
            return Err(ScenarioError::invalid(
                origin,
                "controller.learner",
                "only for kind = \"learned\"",
            ));
        }
        if self.gains.is_some() && !matches!(self.kind, ControllerKind::Se3 | ControllerKind::Pid) {
            return Err(ScenarioError::invalid(
                origin,
                "controller.gains",
                "only for kind = \"se3\" or \"pid\"",
            ));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// [adversary]

/// `[adversary]`: who attacks the plant's inputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdversarySpec {
    /// `"learned"` (default: the controller's own worst-case model, eqs 45, 52),
    /// `"worst_case_gare"` (`d = γ⁻² kᵀ P e` from the hover GARE, the same for every
    /// controller), `"exogenous"` (only the `signals`) or `"none"`.
    pub kind: AdversaryKind,
    /// How the adversary enters: `"actuator"` (default: added to the wrench command, k = g)
    /// or `"force_torque"` (δ1, δ2 of eqs 6-7).
    pub channels: AdversaryChannels,
    /// Euclidean bound on the applied adversary (`> 0`); absent: unbounded.
    pub bound: Option<f64>,
    /// When the adversary starts acting (s, `>= 0`). Default 0 (throughout).
    pub start: f64,
    /// Exogenous signals added to the adversary input (any `kind`).
    pub signals: Vec<SignalSpec>,
}

/// The adversary kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdversaryKind {
    /// No adversary beyond the exogenous signals.
    None,
    /// The controller's learned worst-case adversary.
    #[default]
    Learned,
    /// The hover-linearization GARE worst case at the controller's γ.
    WorstCaseGare,
    /// Exogenous signals only.
    Exogenous,
}

/// The adversary's input map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdversaryChannels {
    /// Added to the wrench command (4 channels).
    #[default]
    Actuator,
    /// Force and torque disturbances δ1, δ2 (6 channels).
    ForceTorque,
}

/// One exogenous signal on every adversary channel (amplitudes per channel).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalSpec {
    /// `"sinusoid"`, `"step"`, `"decaying_sinusoid"` or `"noise"`.
    pub kind: SignalKind,
    /// Amplitude per channel (4 or 6 entries, matching `channels`). Required.
    pub amplitude: Vec<f64>,
    /// Frequency (Hz, `> 0`) of sinusoids; cut-off of band-limited noise. Default 0.5.
    #[serde(default = "default_frequency")]
    pub frequency: f64,
    /// Phase (rad). Default 0.
    #[serde(default)]
    pub phase: f64,
    /// Start time (s, `>= 0`) of steps and decaying sinusoids. Default 0.
    #[serde(default)]
    pub start: f64,
    /// Decay rate (1/s, `> 0`) of decaying sinusoids. Default 0.2.
    #[serde(default = "default_decay")]
    pub decay: f64,
}

fn default_frequency() -> f64 {
    0.5
}
fn default_decay() -> f64 {
    0.2
}

/// The kind of an exogenous signal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignalKind {
    /// `a sin(2π f t + φ)`.
    Sinusoid,
    /// `a` from `start` on.
    Step,
    /// `a e^{-decay (t - start)} sin(2π f (t - start) + φ)` (finite energy).
    DecayingSinusoid,
    /// Band-limited white noise of standard deviation `a` (seeded).
    Noise,
}

impl AdversarySpec {
    /// Checks the bound, start and every signal.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        if let Some(b) = self.bound {
            positive(origin, "adversary.bound", b)?;
        }
        non_negative(origin, "adversary.start", self.start)?;
        let n = match self.channels {
            AdversaryChannels::Actuator => 4,
            AdversaryChannels::ForceTorque => 6,
        };
        for (i, s) in self.signals.iter().enumerate() {
            let p = format!("adversary.signals[{i}]");
            if s.amplitude.len() != n {
                return Err(ScenarioError::invalid(
                    origin,
                    join(&p, "amplitude"),
                    format!(
                        "needs {n} entries for channels = {:?}, got {}",
                        self.channels,
                        s.amplitude.len()
                    ),
                ));
            }
            finite_all(origin, &join(&p, "amplitude"), &s.amplitude)?;
            positive(origin, &join(&p, "frequency"), s.frequency)?;
            finite(origin, &join(&p, "phase"), s.phase)?;
            non_negative(origin, &join(&p, "start"), s.start)?;
            positive(origin, &join(&p, "decay"), s.decay)?;
        }
        Ok(())
    }
}

impl Default for AdversarySpec {
    fn default() -> Self {
        Self {
            kind: AdversaryKind::Learned,
            channels: AdversaryChannels::Actuator,
            bound: None,
            start: 0.0,
            signals: Vec::new(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// [perturbations]

/// `[perturbations]`: what the sensors report and what breaks. All off by default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerturbationSpec {
    /// Additive Gaussian measurement noise, standard deviation per state group.
    pub noise: NoiseSpec,
    /// Constant measurement bias on the 12 rigid states `[X; V]` (paper order).
    pub bias: Option<[f64; 12]>,
    /// Spoofing ramp: from `start` (s) the measurement drifts at `rate` (per state, unit/s).
    pub spoof: Option<SpoofSpec>,
    /// Dryden turbulence gusts as force disturbances.
    pub gusts: Option<GustSpec>,
    /// Faults injected at set times.
    pub faults: Vec<FaultSpec>,
}

/// Measurement noise standard deviations per state group (all `>= 0`, default 0).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseSpec {
    /// Position (m).
    pub position: f64,
    /// Euler angles (rad).
    pub attitude: f64,
    /// Inertial velocity (m/s).
    pub velocity: f64,
    /// Body rates (rad/s).
    pub rate: f64,
}

/// A spoofing ramp on the measurements.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpoofSpec {
    /// Start (s, `>= 0`). Required.
    pub start: f64,
    /// Drift rate per rigid state (unit/s). Required.
    pub rate: [f64; 12],
}

/// Dryden turbulence (MIL-HDBK-1797 forms).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GustSpec {
    /// Mean wind speed at the vehicle (m/s, `>= 0`). Default 5.
    pub wind_speed: f64,
    /// Turbulence intensity σ (m/s, `>= 0`). Default 1.
    pub intensity: f64,
    /// Altitude for the scale lengths (m, `> 0`). Default 24.
    pub altitude: f64,
}

impl Default for GustSpec {
    fn default() -> Self {
        Self {
            wind_speed: 5.0,
            intensity: 1.0,
            altitude: 24.0,
        }
    }
}

/// One injected fault.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    /// `kind = "rotor_loss"`: rotor `rotor` (0-3) keeps `1 - fraction` of its thrust from `time`.
    RotorLoss {
        /// Rotor index 0..=3.
        rotor: usize,
        /// Fraction of thrust lost, in (0, 1].
        fraction: f64,
        /// Onset (s, `>= 0`).
        time: f64,
    },
    /// `kind = "stuck_actuator"`: rotor `rotor` freezes at its thrust at `time`.
    StuckActuator {
        /// Rotor index 0..=3.
        rotor: usize,
        /// Onset (s, `>= 0`).
        time: f64,
    },
    /// `kind = "sensor_dropout"`: the controller sees the last measurement before `start` for
    /// `duration` seconds.
    SensorDropout {
        /// Start (s, `>= 0`).
        start: f64,
        /// Length (s, `> 0`).
        duration: f64,
    },
}

impl PerturbationSpec {
    /// Checks every level, time and index.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let p = "perturbations";
        non_negative(origin, "perturbations.noise.position", self.noise.position)?;
        non_negative(origin, "perturbations.noise.attitude", self.noise.attitude)?;
        non_negative(origin, "perturbations.noise.velocity", self.noise.velocity)?;
        non_negative(origin, "perturbations.noise.rate", self.noise.rate)?;
        if let Some(b) = &self.bias {
            finite_all(origin, "perturbations.bias", b)?;
        }
        if let Some(s) = &self.spoof {
            non_negative(origin, "perturbations.spoof.start", s.start)?;
            finite_all(origin, "perturbations.spoof.rate", &s.rate)?;
        }
        if let Some(g) = &self.gusts {
            non_negative(origin, "perturbations.gusts.wind_speed", g.wind_speed)?;
            non_negative(origin, "perturbations.gusts.intensity", g.intensity)?;
            positive(origin, "perturbations.gusts.altitude", g.altitude)?;
        }
        for (i, f) in self.faults.iter().enumerate() {
            let fp = format!("{p}.faults[{i}]");
            let rotor = |r: usize| {
                if r < 4 {
                    Ok(())
                } else {
                    Err(ScenarioError::invalid(
                        origin,
                        join(&fp, "rotor"),
                        format!("must be 0, 1, 2 or 3, got {r}"),
                    ))
                }
            };
            match f {
                FaultSpec::RotorLoss {
                    rotor: r,
                    fraction,
                    time,
                } => {
                    rotor(*r)?;
                    positive(origin, &join(&fp, "fraction"), *fraction)?;
                    if *fraction > 1.0 {
                        return Err(ScenarioError::invalid(
                            origin,
                            join(&fp, "fraction"),
                            format!("must be at most 1, got {fraction}"),
                        ));
                    }
                    non_negative(origin, &join(&fp, "time"), *time)?;
                }
                FaultSpec::StuckActuator { rotor: r, time } => {
                    rotor(*r)?;
                    non_negative(origin, &join(&fp, "time"), *time)?;
                }
                FaultSpec::SensorDropout { start, duration } => {
                    non_negative(origin, &join(&fp, "start"), *start)?;
                    positive(origin, &join(&fp, "duration"), *duration)?;
                }
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// [sim]

/// `[sim]`: time, steps, start state and divergence checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSpec {
    /// Simulated time (s, `> 0`). Default 60.
    pub duration: f64,
    /// Control period (s, `> 0`): the command is held over it. Default 0.002.
    pub control_period: f64,
    /// Plant integration step (s, `> 0`, at most the control period, which it must divide).
    /// Default 0.001 (RK4 needs h ≤ 5 ms for the rate modes near -122 s⁻¹, DESIGN.md §4).
    pub step: f64,
    /// Plant integrator: `"rk4"` (default).
    pub integrator: Integrator,
    /// Start position (m, NED). Default the origin.
    pub initial_position: [f64; 3],
    /// Start heading (rad). Default 0.
    pub initial_yaw: f64,
    /// Divergence checks: the run stops with `diverged` when one fires.
    pub divergence: DivergenceSpec,
}

/// The plant integrator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classic fixed-step Runge-Kutta 4.
    #[default]
    Rk4,
}

/// Runaway bounds (all `> 0`); non-finite states always count as divergence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DivergenceSpec {
    /// Largest position error norm (m). Default 50.
    pub position_error: f64,
    /// Largest speed (m/s). Default 50.
    pub velocity: f64,
    /// Largest body rate norm (rad/s). Default 100.
    pub rate: f64,
    /// Largest tilt |φ|, |θ| (degrees, below 90). Default 80.
    pub tilt_deg: f64,
}

impl Default for DivergenceSpec {
    fn default() -> Self {
        Self {
            position_error: 50.0,
            velocity: 50.0,
            rate: 100.0,
            tilt_deg: 80.0,
        }
    }
}

impl Default for SimSpec {
    fn default() -> Self {
        Self {
            duration: 60.0,
            control_period: 0.002,
            step: 0.001,
            integrator: Integrator::Rk4,
            initial_position: [0.0; 3],
            initial_yaw: 0.0,
            divergence: DivergenceSpec::default(),
        }
    }
}

impl SimSpec {
    /// Checks durations, steps (positive, the step dividing the period) and bounds.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        positive(origin, "sim.duration", self.duration)?;
        positive(origin, "sim.control_period", self.control_period)?;
        positive(origin, "sim.step", self.step)?;
        let ratio = self.control_period / self.step;
        // The period must hold a whole number of steps; 1e-9 relative allows decimal
        // literals such as 0.002 / 0.001 that are not exact in binary.
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err(ScenarioError::invalid(
                origin,
                "sim.step",
                format!(
                    "must divide sim.control_period = {} into whole steps, got {}",
                    self.control_period, self.step
                ),
            ));
        }
        finite_all(origin, "sim.initial_position", &self.initial_position)?;
        finite(origin, "sim.initial_yaw", self.initial_yaw)?;
        let d = &self.divergence;
        positive(origin, "sim.divergence.position_error", d.position_error)?;
        positive(origin, "sim.divergence.velocity", d.velocity)?;
        positive(origin, "sim.divergence.rate", d.rate)?;
        positive(origin, "sim.divergence.tilt_deg", d.tilt_deg)?;
        if d.tilt_deg >= 90.0 {
            return Err(ScenarioError::invalid(
                origin,
                "sim.divergence.tilt_deg",
                format!("must be below 90, got {}", d.tilt_deg),
            ));
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// [output]

/// `[output]`: what a run writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSpec {
    /// Write the time-series log `logs/<run>.csv`. Default true.
    pub log: bool,
    /// Log rate (Hz, `> 0`). Default 100.
    pub log_rate: f64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            log: true,
            log_rate: 100.0,
        }
    }
}

impl OutputSpec {
    /// Checks the rate.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        positive(origin, "output.log_rate", self.log_rate)
    }
}
