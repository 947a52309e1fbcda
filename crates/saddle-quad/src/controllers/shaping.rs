//! The shared tilt-limit mechanism (DESIGN.md §3: tilt limited to 40° for every controller).
//!
//! A quadrotor's horizontal acceleration comes from tilting its thrust (eq. 6:
//! `v' = ḡ e3 - (T/m) R e3 + …`), so bounding the tilt bounds what any position controller
//! can ask of it. Two families of controllers need it in two forms:
//!
//! - **Thrust-vector controllers** (SE(3), cascaded PID) compute a desired specific thrust
//!   `t = (T/m) b3_d = ḡ e3 - a_cmd + N1` and take the attitude from its direction.
//!   [`TiltLimit::limit_thrust_vector`] caps the angle between `t` and `e3` with *vertical
//!   priority*: the vertical component (altitude) is kept and the horizontal part is scaled
//!   down to `|t_h| <= t_z tan(limit)`.
//! - **State-feedback controllers** `u = u_d - K e` (LQR, H∞, a linear actor) have no explicit
//!   attitude command: the torque rows of `K` drive the angles to where the torques vanish.
//!   [`StateFeedbackShaping`] first saturates the horizontal position and velocity errors
//!   fed to the feedback ([`ErrorBounds`], bounding the cruise speed a large step produces),
//!   then a final guard ([`TiltGuard`]) computes the attitude the commanded torques drive
//!   towards, `e_ang* = -K_τa⁻¹ K_τT e_T` (torque rows `τ`, angle columns `a`, translational
//!   columns `T`, at zero rate error), and scales the horizontal errors down until that target
//!   attitude `X_d,ang + e_ang*` is within the limit. A nonlinear actor (the learned
//!   controller's tanh policy) can use the same rule with the `K` of its linearization at
//!   `e = 0` (e.g. the hover GARE gain) as the guard's model.
//!
//! Tilt of a ZYX attitude `(ψ, θ, φ)` (eq. 5): `acos(R₃₃) = acos(cos θ cos φ)`, independent of
//! yaw. Everything here is allocation-free except the construction of a [`TiltGuard`] (a 3x3
//! inverse, on the stack).

use crate::dynamics::state::{self, RigidState};
use nalgebra::{Matrix3, SMatrix, Vector3};
use saddle_core::check::{self, FieldError};

/// The error of a tilt limit outside `(0, π/2)`, naming `field`.
pub(crate) fn tilt_out_of_range(field: &'static str, max_tilt: f64) -> FieldError {
    FieldError::invalid(
        field,
        alloc::format!("must lie in (0, π/2) rad, got {max_tilt}"),
    )
}

/// Tilt `acos(cos θ cos φ)` (rad) of a ZYX attitude with pitch `theta` and roll `phi`: the
/// angle between the body z axis `R e3` and the inertial `e3` (eq. 5).
#[inline]
pub fn tilt(theta: f64, phi: f64) -> f64 {
    libm::acos((libm::cos(theta) * libm::cos(phi)).clamp(-1.0, 1.0))
}

/// Tilt of the attitude of a rigid state `[X; V]`.
#[inline]
pub fn state_tilt(s: &RigidState) -> f64 {
    tilt(s[state::THETA], s[state::PHI])
}

/// A validated tilt limit in `(0, π/2)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltLimit {
    max_tilt: f64,
    tan_max: f64,
    cos_max: f64,
}

impl Default for TiltLimit {
    /// 40° ([`crate::flatness::DEFAULT_MAX_TILT`]).
    fn default() -> Self {
        Self::new(crate::flatness::DEFAULT_MAX_TILT).expect("40° is a valid tilt limit")
    }
}

impl TiltLimit {
    /// A limit `max_tilt` (rad) in `(0, π/2)`.
    pub fn new(max_tilt: f64) -> Result<Self, FieldError> {
        if !(max_tilt > 0.0 && max_tilt < core::f64::consts::FRAC_PI_2) {
            return Err(tilt_out_of_range("max_tilt", max_tilt));
        }
        Ok(Self {
            max_tilt,
            tan_max: libm::tan(max_tilt),
            cos_max: libm::cos(max_tilt),
        })
    }

    /// The limit (rad).
    pub fn max_tilt(&self) -> f64 {
        self.max_tilt
    }

    /// Whether pitch `theta` and roll `phi` are within the limit.
    #[inline]
    pub fn admits(&self, theta: f64, phi: f64) -> bool {
        libm::cos(theta) * libm::cos(phi) >= self.cos_max
    }

    /// Caps the angle between a desired specific thrust `t = (T/m) b3_d` (NED: `≈ ḡ e3` at
    /// hover) and `e3` with vertical priority: `t_z` is kept and the horizontal part scaled to
    /// `|t_h| <= max(t_z, 0) tan(limit)`. A `t_z <= 0` (a downward acceleration beyond free
    /// fall) gives the zero vector: no thrust, and callers keep `b3_d = e3`. Returns the
    /// limited vector and whether it was changed.
    #[inline]
    pub fn limit_thrust_vector(&self, t: &Vector3<f64>) -> (Vector3<f64>, bool) {
        if t.z <= 0.0 {
            return (Vector3::zeros(), true);
        }
        let h = libm::hypot(t.x, t.y);
        let cap = t.z * self.tan_max;
        if h <= cap {
            (*t, false)
        } else {
            let s = cap / h;
            (Vector3::new(t.x * s, t.y * s, t.z), true)
        }
    }
}

/// Pitch and roll `(θ, φ)` whose body z axis is along the specific thrust `t` (NED, `t_z > 0`)
/// at heading `psi`: `w = R_z(ψ)ᵀ t`, `θ = atan2(w_x, w_z)`, `φ = atan2(-w_y, √(w_x² + w_z²))`
/// (the flatness map of eq. 11 / [`crate::flatness`]): the attitude SE(3) and PID command.
#[inline]
pub fn attitude_from_thrust(t: &Vector3<f64>, psi: f64) -> (f64, f64) {
    let (s, c) = libm::sincos(psi);
    let wx = c * t.x + s * t.y;
    let wy = -s * t.x + c * t.y;
    let wz = t.z;
    (
        libm::atan2(wx, wz),
        libm::atan2(-wy, libm::sqrt(wx * wx + wz * wz)),
    )
}

/// Scales the 2-vector `(a, b)` down to Euclidean norm `max` if it is longer; returns whether
/// it did.
#[inline]
pub fn saturate_pair(a: &mut f64, b: &mut f64, max: f64) -> bool {
    let n = libm::hypot(*a, *b);
    if n > max {
        let s = max / n;
        *a *= s;
        *b *= s;
        true
    } else {
        false
    }
}

/// Bounds on the tracking-error entries fed to a feedback law (`None`: unbounded).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ErrorBounds {
    /// Bound on the horizontal position error norm `|(e_x, e_y)|` (m).
    pub horizontal_position: Option<f64>,
    /// Bound on the horizontal velocity error norm `|(e_vx, e_vy)|` (m/s).
    pub horizontal_velocity: Option<f64>,
    /// Bound on `|e_z|` (m).
    pub vertical_position: Option<f64>,
    /// Bound on `|e_vz|` (m/s).
    pub vertical_velocity: Option<f64>,
}

/// Which bounds of [`ErrorBounds`] bound in one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct ErrorClip {
    /// The horizontal position error was scaled down.
    pub horizontal_position: bool,
    /// The horizontal velocity error was scaled down.
    pub horizontal_velocity: bool,
    /// `e_z` was clamped.
    pub vertical_position: bool,
    /// `e_vz` was clamped.
    pub vertical_velocity: bool,
}

impl ErrorClip {
    /// Any bound was active.
    pub fn any(&self) -> bool {
        self.horizontal_position
            || self.horizontal_velocity
            || self.vertical_position
            || self.vertical_velocity
    }
}

impl ErrorBounds {
    /// No bounds.
    pub const NONE: ErrorBounds = ErrorBounds {
        horizontal_position: None,
        horizontal_velocity: None,
        vertical_position: None,
        vertical_velocity: None,
    };

    /// Checks every bound present is finite and positive.
    pub fn validate(&self) -> Result<(), FieldError> {
        let fields = [
            ("horizontal_position", self.horizontal_position),
            ("horizontal_velocity", self.horizontal_velocity),
            ("vertical_position", self.vertical_position),
            ("vertical_velocity", self.vertical_velocity),
        ];
        for (field, v) in fields {
            if let Some(v) = v {
                check::positive(field, v)?;
            }
        }
        Ok(())
    }

    /// Applies the bounds to a tracking error `e = [X - X_d; V - V_d]` in place.
    #[inline]
    pub fn apply(&self, e: &mut RigidState) -> ErrorClip {
        let mut clip = ErrorClip::default();
        let (x, y, z) = (state::POS, state::POS + 1, state::POS + 2);
        let (vx, vy, vz) = (state::VEL, state::VEL + 1, state::VEL + 2);
        if let Some(m) = self.horizontal_position {
            let (mut a, mut b) = (e[x], e[y]);
            clip.horizontal_position = saturate_pair(&mut a, &mut b, m);
            e[x] = a;
            e[y] = b;
        }
        if let Some(m) = self.horizontal_velocity {
            let (mut a, mut b) = (e[vx], e[vy]);
            clip.horizontal_velocity = saturate_pair(&mut a, &mut b, m);
            e[vx] = a;
            e[vy] = b;
        }
        if let Some(m) = self.vertical_position {
            clip.vertical_position = e[z].abs() > m;
            e[z] = e[z].clamp(-m, m);
        }
        if let Some(m) = self.vertical_velocity {
            clip.vertical_velocity = e[vz].abs() > m;
            e[vz] = e[vz].clamp(-m, m);
        }
        clip
    }
}

/// Horizontal translational error entries `[x, y, v_x, v_y]` (the ones the guard scales).
const HORIZONTAL: [usize; 4] = [state::POS, state::POS + 1, state::VEL, state::VEL + 1];
/// Vertical translational entries `[z, v_z]` (kept, but their coupling is accounted for).
const VERTICAL: [usize; 2] = [state::POS + 2, state::VEL + 2];

/// The final guard of a state-feedback law `u = u_d - K e`: keeps the attitude its torque rows
/// drive towards within the tilt limit (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltGuard {
    /// `∂e_ang*/∂[e_x, e_y, e_vx, e_vy]` (3x4, rows ψ, θ, φ).
    horizontal: SMatrix<f64, 3, 4>,
    /// `∂e_ang*/∂[e_z, e_vz]` (3x2).
    vertical: SMatrix<f64, 3, 2>,
    limit: TiltLimit,
}

impl TiltGuard {
    /// From the feedback gain `K` (4x12, `u = u_d - K e`, rows `[T, τ_φ, τ_θ, τ_ψ]`, columns
    /// in the error order of eq. 12) and the limit the target attitude must respect. Fails if
    /// the torque-by-angle block `K_τa` (rows 1-3, columns `ψ, θ, φ`) is singular or `K` is
    /// not finite.
    pub fn from_gain(k: &SMatrix<f64, 4, 12>, limit: TiltLimit) -> Result<Self, FieldError> {
        check::finite_matrix("gain", 4, k.as_slice())?;
        let kta = Matrix3::from_fn(|i, j| k[(1 + i, state::EULER + j)]);
        let inv = kta.try_inverse().ok_or_else(|| {
            FieldError::invalid(
                "gain",
                alloc::format!(
                    "torque-by-angle block K[1..4, 3..6] must be invertible, its determinant is {:e}",
                    kta.determinant()
                ),
            )
        })?;
        let kh = SMatrix::<f64, 3, 4>::from_fn(|i, j| k[(1 + i, HORIZONTAL[j])]);
        let kv = SMatrix::<f64, 3, 2>::from_fn(|i, j| k[(1 + i, VERTICAL[j])]);
        Ok(Self {
            horizontal: -(inv * kh),
            vertical: -(inv * kv),
            limit,
        })
    }

    /// The limit.
    pub fn limit(&self) -> &TiltLimit {
        &self.limit
    }

    /// Angle error `e_ang* = [e_ψ, e_θ, e_φ]*` at which the torque rows vanish (zero rate
    /// error) for the translational errors in `e`.
    #[inline]
    pub fn target_angle_error(&self, e: &RigidState) -> Vector3<f64> {
        let h = nalgebra::Vector4::new(
            e[HORIZONTAL[0]],
            e[HORIZONTAL[1]],
            e[HORIZONTAL[2]],
            e[HORIZONTAL[3]],
        );
        let v = nalgebra::Vector2::new(e[VERTICAL[0]], e[VERTICAL[1]]);
        self.horizontal * h + self.vertical * v
    }

    /// Scales the horizontal errors of `e` (in place) by the largest `s ∈ [0, 1]` for which
    /// the target attitude `(θ_d, φ_d) + (e_θ*, e_φ*)` is within the limit; `desired_theta`
    /// and `desired_phi` are the reference attitude. Returns `s` (1 when inactive).
    ///
    /// The target angles are affine in `s`; the largest admissible `s` is found by bisection
    /// (40 halvings: `s` to 1e-12). If even `s = 0` is inadmissible (the vertical errors alone,
    /// or the reference itself, tilt beyond the limit) the horizontal errors are zeroed.
    pub fn apply(&self, e: &mut RigidState, desired_theta: f64, desired_phi: f64) -> f64 {
        let h = nalgebra::Vector4::new(
            e[HORIZONTAL[0]],
            e[HORIZONTAL[1]],
            e[HORIZONTAL[2]],
            e[HORIZONTAL[3]],
        );
        let v = nalgebra::Vector2::new(e[VERTICAL[0]], e[VERTICAL[1]]);
        let base = self.vertical * v;
        let dir = self.horizontal * h;
        let admits = |s: f64| {
            self.limit.admits(
                desired_theta + base[1] + s * dir[1],
                desired_phi + base[2] + s * dir[2],
            )
        };
        let s = if admits(1.0) {
            return 1.0;
        } else if !admits(0.0) {
            0.0
        } else {
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if admits(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        for &i in &HORIZONTAL {
            e[i] *= s;
        }
        s
    }
}

/// What [`StateFeedbackShaping::shape`] did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ShapingInfo {
    /// Which error bounds were active.
    pub clip: ErrorClip,
    /// The guard's horizontal scale factor (1 when inactive or absent).
    pub guard_scale: f64,
}

/// Error bounds followed by the tilt guard: the tilt-limit mechanism of a state-feedback law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateFeedbackShaping {
    /// Saturation of the errors fed to the feedback.
    pub bounds: ErrorBounds,
    /// The final guard on the target attitude (`None`: off).
    pub guard: Option<TiltGuard>,
}

impl StateFeedbackShaping {
    /// Bounds plus a guard built from `k` at `limit`.
    pub fn new(
        k: &SMatrix<f64, 4, 12>,
        bounds: ErrorBounds,
        limit: TiltLimit,
    ) -> Result<Self, FieldError> {
        bounds.validate()?;
        Ok(Self {
            bounds,
            guard: Some(TiltGuard::from_gain(k, limit)?),
        })
    }

    /// Shapes the tracking error `e` in place; `desired` is the reference state `[X_d; V_d]`.
    #[inline]
    pub fn shape(&self, e: &mut RigidState, desired: &RigidState) -> ShapingInfo {
        let clip = self.bounds.apply(e);
        let guard_scale = match &self.guard {
            Some(g) => g.apply(e, desired[state::THETA], desired[state::PHI]),
            None => 1.0,
        };
        ShapingInfo { clip, guard_scale }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A decoupled PD-like gain: thrust on z, τ_φ on (y, φ, v_y, p), τ_θ on (x, θ, v_x, q),
    /// τ_ψ on (ψ, r), with the hover signs of NED (a positive θ accelerates towards -x).
    fn pd_gain() -> SMatrix<f64, 4, 12> {
        let mut k = SMatrix::<f64, 4, 12>::zeros();
        k[(0, 2)] = -1.0;
        k[(0, 8)] = -1.5;
        // τ_θ: θ* = -x/... : x > 0 (ahead of the reference) needs θ > 0 (accelerate to -x).
        k[(2, 0)] = -0.5;
        k[(2, 6)] = -0.7;
        k[(2, 4)] = 2.0;
        k[(2, 10)] = 0.2;
        // τ_φ: y > 0 needs φ < 0.
        k[(1, 1)] = 0.5;
        k[(1, 7)] = 0.7;
        k[(1, 5)] = 2.0;
        k[(1, 9)] = 0.2;
        k[(3, 3)] = 1.0;
        k[(3, 11)] = 0.3;
        k
    }

    #[test]
    fn limit_rejects_out_of_range() {
        for bad in [0.0, -0.1, core::f64::consts::FRAC_PI_2, f64::NAN] {
            assert!(TiltLimit::new(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn thrust_vector_limit_keeps_vertical_and_caps_angle() {
        let lim = TiltLimit::default();
        let (t, changed) = lim.limit_thrust_vector(&Vector3::new(30.0, -40.0, 9.81));
        assert!(changed);
        assert_eq!(t.z, 9.81);
        let angle = libm::acos(t.z / t.norm());
        // The scaled vector sits on the cone: exact to rounding (a few ulps of 0.7 rad).
        assert!((angle - lim.max_tilt()).abs() < 1e-12, "{angle}");
        let (t2, changed2) = lim.limit_thrust_vector(&Vector3::new(1.0, 1.0, 9.81));
        assert!(!changed2);
        assert_eq!(t2, Vector3::new(1.0, 1.0, 9.81));
        assert_eq!(
            lim.limit_thrust_vector(&Vector3::new(1.0, 0.0, -1.0)).0,
            Vector3::zeros()
        );
    }

    #[test]
    fn guard_target_is_where_torques_vanish() {
        let k = pd_gain();
        let guard = TiltGuard::from_gain(&k, TiltLimit::default()).unwrap();
        let mut e = RigidState::zeros();
        e[0] = 0.3;
        e[1] = -0.2;
        e[6] = 0.1;
        e[8] = 0.4;
        let star = guard.target_angle_error(&e);
        let mut at = e;
        at.fixed_rows_mut::<3>(state::EULER).copy_from(&star);
        let u = k * at;
        // The torque rows vanish at the target: a 3x3 solve, exact to ~1e-15.
        for i in 1..4 {
            assert!(u[i].abs() < 1e-14, "{u}");
        }
    }

    #[test]
    fn guard_scales_to_the_limit_and_only_when_needed() {
        let k = pd_gain();
        let lim = TiltLimit::default();
        let guard = TiltGuard::from_gain(&k, lim).unwrap();
        let mut small = RigidState::zeros();
        small[0] = 0.5; // θ* = 0.125 rad: within 40°
        let before = small;
        assert_eq!(guard.apply(&mut small, 0.0, 0.0), 1.0);
        assert_eq!(small, before);

        let mut big = RigidState::zeros();
        big[0] = 25.0;
        big[1] = 10.0;
        big[2] = 24.0;
        let s = guard.apply(&mut big, 0.05, 0.0);
        assert!(s > 0.0 && s < 1.0, "{s}");
        // z is left alone, x and y scaled alike (direction kept).
        assert_eq!(big[2], 24.0);
        assert!((big[1] / big[0] - 0.4).abs() < 1e-12);
        let star = guard.target_angle_error(&big);
        let t = tilt(0.05 + star[1], star[2]);
        // Bisection to 1e-12 in s: the target tilt sits on the limit from below, within
        // |dtilt/ds| · 1e-12 (|dir| is ~7 rad here), far below 1e-9.
        assert!(t <= lim.max_tilt() && t > lim.max_tilt() - 1e-9, "{t}");
    }

    #[test]
    fn singular_gain_is_an_error() {
        let mut k = pd_gain();
        k[(3, 3)] = 0.0;
        assert!(TiltGuard::from_gain(&k, TiltLimit::default()).is_err());
    }

    #[test]
    fn error_bounds_saturate_norms() {
        let b = ErrorBounds {
            horizontal_position: Some(2.0),
            horizontal_velocity: Some(1.0),
            vertical_position: Some(3.0),
            vertical_velocity: None,
        };
        assert!(b.validate().is_ok());
        let mut e = RigidState::zeros();
        e[0] = 3.0;
        e[1] = 4.0;
        e[2] = -24.0;
        e[6] = 0.5;
        e[8] = 9.0;
        let c = b.apply(&mut e);
        assert!(c.horizontal_position && !c.horizontal_velocity && c.vertical_position);
        assert!((e[0] - 1.2).abs() < 1e-15 && (e[1] - 1.6).abs() < 1e-15);
        assert_eq!((e[2], e[6], e[8]), (-3.0, 0.5, 9.0));
        let neg = ErrorBounds {
            horizontal_position: Some(-1.0),
            ..ErrorBounds::NONE
        };
        assert!(neg.validate().is_err());
    }
}
