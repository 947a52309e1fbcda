//! The flatness map (eq. 11's V_d and u_d): known answers, hand-written derivatives against
//! finite differences of the lower-order quantities, and typed errors.

mod reference_util;

use nalgebra::{Matrix3, Vector1, Vector3};
use proptest::prelude::*;
use reference_util::{assert_fd, fd_with_bound, FdEstimate};
use saddle_core::check::Problem;
use saddle_quad::flatness::{
    desired, Desired, FeedForward, FlatnessError, FlatnessParams, DEFAULT_MAX_TILT,
};
use saddle_quad::kinematics::rotation;
use saddle_quad::reference::{
    Circle, FigureEight, FlatOutput, FlatReference, Helix, Hover, PolynomialTrajectory, Smoothness,
    Waypoint, YawProfile,
};
use saddle_quad::vehicle::Drag;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_8, PI};

const G: f64 = 9.81;

/// Parrot Bebop 2 (DESIGN.md section 6), 40° tilt limit.
fn bebop() -> FlatnessParams {
    let inertia = Matrix3::from_diagonal(&Vector3::new(0.00389, 0.00389, 0.0078));
    FlatnessParams::new(0.5, &inertia, G, DEFAULT_MAX_TILT).unwrap()
}

/// A full (non-diagonal) inertia so that the gyroscopic torque Ω x IΩ is exercised too.
fn skewed_vehicle() -> FlatnessParams {
    let inertia = Matrix3::new(
        0.01, 0.001, -0.0005, 0.001, 0.012, 0.0008, -0.0005, 0.0008, 0.02,
    );
    FlatnessParams::new(1.2, &inertia, G, 1.3).unwrap()
}

/// A constant-acceleration (parabolic) flat output: a known-answer input.
struct ConstAccel {
    a: Vector3<f64>,
    yaw: f64,
}

impl FlatReference for ConstAccel {
    fn flat(&self, t: f64) -> FlatOutput {
        FlatOutput {
            position: self.a * (0.5 * t * t),
            velocity: self.a * t,
            acceleration: self.a,
            yaw: self.yaw,
            ..FlatOutput::default()
        }
    }
}

/// ZYX Euler-rate kinematics (DESIGN.md section 2), the forward map from body rates:
/// φ' = p + sφ tθ q + cφ tθ r; θ' = cφ q - sφ r; ψ' = (sφ q + cφ r)/cθ. Returns (ψ', θ', φ').
fn euler_rates(theta: f64, phi: f64, w: &Vector3<f64>) -> Vector3<f64> {
    let (sp, cp, tt, ct) = (phi.sin(), phi.cos(), theta.tan(), theta.cos());
    Vector3::new(
        (sp * w.y + cp * w.z) / ct,
        cp * w.y - sp * w.z,
        w.x + sp * tt * w.y + cp * tt * w.z,
    )
}

/// `N1(v) = -(D1 v + D1q |v|∘v)/m` of eq. (6) and its rate `-(D1 a + 2 D1q |v|∘a)/m`.
fn drag_accel(
    p: &FlatnessParams,
    v: &Vector3<f64>,
    a: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let d = p.drag();
    let n = Vector3::from_fn(|i, _| -(d.linear[i] * v[i] + d.quadratic[i] * v[i].abs() * v[i]));
    let nd =
        Vector3::from_fn(|i, _| -(d.linear[i] * a[i] + 2.0 * d.quadratic[i] * v[i].abs() * a[i]));
    (n / p.mass(), nd / p.mass())
}

/// A heavily damped vehicle (about 5x the Bebop 2's drag, all four terms), so that drag
/// compensation is visible in every output.
fn draggy_vehicle() -> FlatnessParams {
    let drag = Drag {
        linear: [0.6, 0.6, 0.3],
        quadratic: [0.05, 0.05, 0.1],
        angular_linear: [4e-3, 4e-3, 8e-3],
        angular_quadratic: [1e-3, 1e-3, 2e-3],
    };
    skewed_vehicle().with_drag(&drag).unwrap()
}

/// Quadratic drag is only C^1 in v (N1'' jumps where a velocity component changes sign): an
/// FD stencil of half-width 4h must not straddle such a point.
fn assert_no_velocity_sign_change(r: &impl FlatReference, t: f64, h: f64) {
    let (lo, hi) = (r.flat(t - 4.0 * h).velocity, r.flat(t + 4.0 * h).velocity);
    for i in 0..3 {
        assert!(
            lo[i] * hi[i] > 0.0 || (lo[i] == 0.0 && hi[i] == 0.0),
            "pick another t than {t}"
        );
    }
}

/// `Rᵀ Ṙ` with its FD bound propagated: `|(Rᵀ ΔṘ)_ik| <= Σ_j |R_ji| B_jk <= Σ_j B_jk`.
fn body_rate_matrix(r: &Matrix3<f64>, rdot: &FdEstimate<3, 3>) -> (Matrix3<f64>, Matrix3<f64>) {
    let m = r.transpose() * rdot.value;
    let mut b = Matrix3::zeros();
    for i in 0..3 {
        for k in 0..3 {
            b[(i, k)] = (0..3).map(|j| rdot.bound[(j, k)]).sum::<f64>();
        }
    }
    (m, b)
}

/// Every identity and derivative the flatness map promises, at time `t`.
///
/// `cond` is the relative condition of a sample at a rounded time (`1 + |ω t + φ|` for a
/// sinusoid); the flatness map then chains ~50 flops and a few libm calls (atan2, sin, cos),
/// so its outputs carry ~10x the rounding of a reference sample: the FD round-off bounds use
/// `10 cond`. `h` is the FD step.
fn check_flatness(r: &impl FlatReference, p: &FlatnessParams, t: f64, h: f64, cond: f64) {
    let ff = FeedForward::new(r, *p);
    let d = ff.desired(t).unwrap();
    let flat = r.flat(t);
    let c = 10.0 * cond;
    let (psi, theta, phi) = (d.x[3], d.x[4], d.x[5]);
    let omega = d.body_rates();

    // Exact identities (no truncation): a handful of roundings of O(1) quantities.
    // R is orthonormal and is eq. (5) of the reported angles (the kinematics module's):
    // 1e-14, a few roundings of products of O(1) sines and cosines.
    let rot = d.rotation;
    assert!((rot.transpose() * rot - Matrix3::identity()).amax() < 1e-14);
    assert!((rot - rotation(&Vector3::new(psi, theta, phi))).amax() < 1e-15);
    // Thrust vector: T R e3 = m f, f = g e3 - a + N1(v), eq. (6) with v' = a. Relative 1e-14
    // of m (g + |a| + |N1|).
    let (n1, n1_rate) = drag_accel(p, &flat.velocity, &flat.acceleration);
    let f = Vector3::new(0.0, 0.0, G) - flat.acceleration + n1;
    let thrust_vec = rot.column(2) * d.u[0];
    let scale = p.mass() * (G + flat.acceleration.norm() + n1.norm());
    assert!((thrust_vec - f * p.mass()).amax() <= 1e-14 * scale);
    // Torque balance of eq. (7) with Ω' = xdot[9..12]: τ = I Ω' + Ω x I Ω - N2(Ω).
    // Relative 1e-14 of the terms' magnitude.
    let inertia = p.inertia();
    let wdot = d.body_angular_acceleration();
    let dr = p.drag();
    let n2 = Vector3::from_fn(|i, _| {
        -(dr.angular_linear[i] * omega[i] + dr.angular_quadratic[i] * omega[i].abs() * omega[i])
    });
    let tau = inertia * wdot + omega.cross(&(inertia * omega)) - n2;
    let tscale = (inertia * wdot).amax() + (omega.cross(&(inertia * omega))).amax() + n2.amax();
    assert!((tau - d.u.fixed_rows::<3>(1)).amax() <= 1e-14 * (tscale + 1e-300));
    // xdot's kinematic rows: ξ' = v, v' = a, exactly as given.
    assert_eq!(d.xdot.fixed_rows::<3>(0), d.x.fixed_rows::<3>(6));
    assert_eq!(d.xdot.fixed_rows::<3>(6).into_owned(), flat.acceleration);
    // The Euler rates reported agree with the Euler-rate formula applied to Ω_d. The two are
    // algebraic inverses; error ~ ε (|Ω| + |η'|) / cθ with a few roundings: 1e-13.
    let eta_dot = Vector3::new(d.xdot[3], d.xdot[4], d.xdot[5]);
    let from_formula = euler_rates(theta, phi, &omega);
    let escale = (omega.amax() + eta_dot.amax()) / theta.cos() + 1e-300;
    assert!(
        (from_formula - eta_dot).amax() <= 1e-13 * escale,
        "Euler rates {eta_dot} vs formula {from_formula}"
    );

    // Ω_d against FD of R_d: sk(Ω) = Rᵀ R'.
    let rot_at = |s: f64| ff.desired(s).unwrap().rotation;
    let rdot = fd_with_bound(&rot_at, t, h, c, 1.0);
    let (m, b) = body_rate_matrix(&rot, &rdot);
    let omega_fd = Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
    let omega_bound = Vector3::new(b[(2, 1)], b[(0, 2)], b[(1, 0)]);
    assert_fd(
        "body rates vs Rᵀ R'",
        t,
        &omega,
        &FdEstimate {
            value: omega_fd,
            bound: omega_bound,
        },
    );
    // ... and Rᵀ R' is skew to the same bound (R stays on SO(3)).
    let sym = m + m.transpose();
    for i in 0..3 {
        for k in 0..3 {
            assert!(
                sym[(i, k)].abs() <= b[(i, k)] + b[(k, i)],
                "Rᵀ R' not skew at ({i},{k})"
            );
        }
    }

    // Ω'_d against FD of Ω_d; round-off floor: the terms summed into Ω are O(|Ω| + |η'|).
    let omega_at = |s: f64| ff.desired(s).unwrap().body_rates();
    let floor = omega.amax() + eta_dot.amax();
    let est = fd_with_bound(&omega_at, t, h, c, floor);
    assert_fd("Ω' vs FD of Ω", t, &wdot, &est);

    // The whole xdot against FD of x = [X_d; V_d]: position, Euler angles (so the Euler-rate
    // kinematics), velocity, body rates. Floor 1 + the magnitude of every entry.
    let x_at = |s: f64| ff.desired(s).unwrap().x;
    let est = fd_with_bound(&x_at, t, h, c, 1.0);
    assert_fd("xdot vs FD of x", t, &d.xdot, &est);

    // Thrust rate: d/dt (m |f|) = m (f · f') / |f|, a consequence worth pinning (the
    // motor-lag model downstream differentiates T).
    let thrust_at = |s: f64| Vector1::new(ff.desired(s).unwrap().u[0]);
    let tdot = Vector1::new(p.mass() * f.dot(&(n1_rate - flat.jerk)) / f.norm());
    let est = fd_with_bound(&thrust_at, t, h, c, p.mass() * G);
    assert_fd("thrust rate", t, &tdot, &est);
}

#[test]
fn hover_needs_weight_and_no_torque() {
    let p = bebop();
    let h = Hover::new(Vector3::new(1.0, 2.0, -3.0), 0.7).unwrap();
    let d = desired(&h.flat(0.0), &p).unwrap();
    assert_eq!(
        d.x.fixed_rows::<3>(0).into_owned(),
        Vector3::new(1.0, 2.0, -3.0)
    );
    assert_eq!((d.x[3], d.x[4], d.x[5]), (0.7, 0.0, 0.0));
    assert_eq!(d.velocities(), nalgebra::SVector::<f64, 6>::zeros());
    assert_eq!(d.xdot, nalgebra::SVector::<f64, 12>::zeros());
    // T = m g exactly (|(0, 0, g)| is exact), torques zero.
    assert_eq!(d.u, nalgebra::Vector4::new(0.5 * G, 0.0, 0.0, 0.0));
    assert!((d.rotation - rotation(&Vector3::new(0.7, 0.0, 0.0))).amax() < 1e-16);
}

#[test]
fn constant_acceleration_tilts_into_the_acceleration() {
    // NED: accelerating north (+x) needs the nose down, θ = atan2(-a_x, g) < 0; accelerating
    // east (+y) needs a right roll, φ = atan2(a_y, g) > 0. T = m sqrt(a² + g²). Closed forms
    // against the map: 1e-14 (a few roundings of O(1) numbers).
    let p = bebop();
    let north = ConstAccel {
        a: Vector3::new(2.0, 0.0, 0.0),
        yaw: 0.0,
    };
    let d = desired(&north.flat(1.0), &p).unwrap();
    assert!((d.x[4] - (-2.0f64).atan2(G)).abs() < 1e-14);
    assert!(d.x[5].abs() < 1e-14);
    assert!((d.u[0] - 0.5 * (4.0 + G * G).sqrt()).abs() < 1e-14);
    assert_eq!(d.body_rates(), Vector3::zeros());
    let east = ConstAccel {
        a: Vector3::new(0.0, 2.0, 0.0),
        yaw: 0.0,
    };
    let d = desired(&east.flat(1.0), &p).unwrap();
    assert!(d.x[4].abs() < 1e-14);
    assert!((d.x[5] - 2.0f64.atan2(G)).abs() < 1e-14);
    // With yaw 90°, accelerating east is "forward": pitch down, no roll.
    let east_facing = ConstAccel {
        a: Vector3::new(0.0, 2.0, 0.0),
        yaw: FRAC_PI_2,
    };
    let d = desired(&east_facing.flat(1.0), &p).unwrap();
    assert!((d.x[4] - (-2.0f64).atan2(G)).abs() < 1e-14);
    assert!(d.x[5].abs() < 1e-14);
    // Climbing at 1 m/s² (NED: a_z = -1) needs T = m (g + 1), level.
    let climb = ConstAccel {
        a: Vector3::new(0.0, 0.0, -1.0),
        yaw: 0.3,
    };
    let d = desired(&climb.flat(0.0), &p).unwrap();
    assert!((d.u[0] - 0.5 * (G + 1.0)).abs() < 1e-14);
    assert_eq!((d.x[4], d.x[5]), (0.0, 0.0));
}

#[test]
fn paper_circle_known_answers() {
    // Steady turn: constant tilt atan(r ω² / g) towards the centre, constant thrust
    // m sqrt(g² + (r ω²)²), and the thrust axis precesses about e3 at ω, so the body rate
    // perpendicular to b3 has magnitude |b3'| = ω sin(tilt) (b3' = R (Ω x e3)).
    // Closed forms vs the map: relative 1e-12 (Ω ~ 5e-4 rad/s comes out of differences).
    let p = bebop();
    let c = Circle::paper();
    let ac = c.centripetal_acceleration();
    let tilt = (ac / G).atan();
    for t in [0.0, 5.0, 31.0, 60.0] {
        let d = desired(&c.flat(t), &p).unwrap();
        let b3 = d.rotation.column(2);
        assert!((b3[2].acos() - tilt).abs() < 1e-12);
        // Tilted towards the centre: the horizontal part of -b3 (thrust) points inward.
        let inward = -Vector3::new(d.x[0], d.x[1], 0.0).normalize();
        assert!((-b3.xy().normalize() - inward.xy()).norm() < 1e-9);
        assert!((d.u[0] - 0.5 * (G * G + ac * ac).sqrt()).abs() < 1e-14);
        let w = d.body_rates();
        assert!((w.xy().norm() - 0.1 * tilt.sin()).abs() < 1e-12 * 0.1 * tilt.sin() + 1e-17);
        assert_eq!(d.x[3], FRAC_PI_8);
    }
}

#[test]
fn paper_circle_derivatives() {
    for t in [0.0, 7.0, 33.0, 60.0] {
        check_flatness(&Circle::paper(), &bebop(), t, 1e-2, 1.0 + 0.1 * t);
        check_flatness(&Circle::paper(), &skewed_vehicle(), t, 1e-2, 1.0 + 0.1 * t);
    }
}

#[test]
fn aggressive_figure_eight_derivatives() {
    // Accelerations up to a ω² = 4 · 0.81 ≈ 3.2 m/s² (tilt ≈ 18°) plus a turning heading:
    // every term of the map is exercised, far from the small-angle regime.
    let mut f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap();
    f8.yaw = YawProfile {
        initial: 0.2,
        rate: 0.35,
    };
    for t in [0.0, 0.8, 1.7, 2.9, 4.4, 6.0] {
        check_flatness(&f8, &bebop(), t, 1e-3, 1.0 + 2.0 * 0.9 * t);
        check_flatness(&f8, &skewed_vehicle(), t, 1e-3, 1.0 + 2.0 * 0.9 * t);
    }
}

#[test]
fn drag_compensated_derivatives() {
    // The same identities with N1, N2 compensated; times chosen off the velocity sign
    // changes (quadratic drag is C^1 there).
    let p = draggy_vehicle();
    let mut f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.2).unwrap();
    f8.yaw.rate = 0.35;
    for t in [0.8, 2.9, 4.4, 6.0] {
        assert_no_velocity_sign_change(&f8, t, 1e-3);
        check_flatness(&f8, &p, t, 1e-3, 1.0 + 2.0 * 0.9 * t);
    }
    let helix = Helix::new(Circle::paper(), -0.3).unwrap();
    for t in [3.0, 20.0, 40.0] {
        assert_no_velocity_sign_change(&helix, t, 1e-2);
        check_flatness(&helix, &p, t, 1e-2, 1.0 + 0.1 * t);
    }
    // Drag changes the answer: a steady 1 m/s northward cruise needs a forward tilt
    // atan(D1 v / (m g)) (linear + quadratic drag), nose down.
    let cruise = ConstAccel {
        a: Vector3::zeros(),
        yaw: 0.0,
    };
    let mut f = cruise.flat(0.0);
    f.velocity = Vector3::new(1.0, 0.0, 0.0);
    let d = desired(&f, &p).unwrap();
    let drag_force = 0.6 + 0.05;
    assert!((d.x[4] - (-drag_force / (1.2 * G)).atan()).abs() < 1e-14);
    assert!((d.u[0] - (drag_force * drag_force + (1.2 * G).powi(2)).sqrt()).abs() < 1e-13);
}

#[test]
fn helix_with_yaw_rate_derivatives() {
    let mut circle = Circle::new(Vector3::new(1.0, -1.0, -10.0), 3.0, 0.8, 0.0).unwrap();
    circle.yaw = YawProfile {
        initial: -1.0,
        rate: 0.8,
    };
    let helix = Helix::new(circle, -0.7).unwrap();
    for t in [0.0, 1.3, 4.0] {
        check_flatness(&helix, &skewed_vehicle(), t, 1e-3, 1.0 + 0.8 * t);
    }
}

#[test]
fn min_snap_polynomial_derivatives() {
    let w = [
        Waypoint::new(0.0, Vector3::new(0.0, 0.0, -1.0), 0.0),
        Waypoint::new(2.0, Vector3::new(3.0, 1.0, -2.5), 0.5),
        Waypoint::new(3.5, Vector3::new(4.0, 4.0, -3.0), 1.2),
        Waypoint::new(6.0, Vector3::new(0.0, 5.0, -2.0), 0.8),
    ];
    let p = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    let ff = FeedForward::new(&p, bebop());
    assert!(ff.first_infeasible(0.0, 6.0, 0.01).is_none());
    // Away from knots by more than 4h: the FD stencil stays on one polynomial piece.
    for t in [0.4, 1.5, 2.6, 3.2, 4.7, 5.5] {
        check_flatness(&p, &bebop(), t, 1e-3, 1.0);
    }
}

#[test]
fn free_fall_is_degenerate() {
    let p = bebop();
    let fall = ConstAccel {
        a: Vector3::new(0.0, 0.0, G),
        yaw: 0.0,
    };
    assert_eq!(
        desired(&fall.flat(0.3), &p),
        Err(FlatnessError::DegenerateThrust {
            specific_force: 0.0
        })
    );
}

#[test]
fn tilt_beyond_the_limit_is_rejected_with_the_tilt() {
    let p = bebop();
    // r ω² = 5 · 4 = 20 m/s²: tilt atan(20 / g) ≈ 63.9° > 40°.
    let fast = Circle::new(Vector3::new(0.0, 0.0, -24.0), 5.0, 2.0, 0.0).unwrap();
    match desired(&fast.flat(1.0), &p) {
        Err(FlatnessError::TiltExceeded { tilt, limit }) => {
            assert!((tilt - (20.0f64 / G).atan()).abs() < 1e-12);
            assert_eq!(limit, DEFAULT_MAX_TILT);
        }
        other => panic!("expected TiltExceeded, got {other:?}"),
    }
    // Pushing down harder than gravity would need the vehicle upside down (tilt π).
    let dive = ConstAccel {
        a: Vector3::new(0.0, 0.0, 15.0),
        yaw: 0.0,
    };
    assert!(matches!(
        desired(&dive.flat(0.0), &p),
        Err(FlatnessError::TiltExceeded { tilt, .. }) if (tilt - PI).abs() < 1e-12
    ));
    let ff = FeedForward::new(fast, p);
    assert!(matches!(
        ff.first_infeasible(0.0, 10.0, 0.1),
        Some((t, FlatnessError::TiltExceeded { .. })) if t == 0.0
    ));
    let paper = FeedForward::new(Circle::paper(), p);
    assert_eq!(paper.first_infeasible(0.0, 60.0, 0.01), None);
}

#[test]
fn non_finite_flat_output_is_rejected() {
    let mut f = Circle::paper().flat(0.0);
    f.jerk.y = f64::NAN;
    assert_eq!(non_finite(desired(&f, &bebop())), "jerk[1]");
    let mut f = Circle::paper().flat(0.0);
    f.yaw_acceleration = f64::INFINITY;
    assert_eq!(non_finite(desired(&f, &bebop())), "yaw_acceleration");
}

/// The entry a non-finite flat output is refused for; panics on any other outcome.
fn non_finite(r: Result<Desired, FlatnessError>) -> String {
    match r {
        Err(FlatnessError::NonFiniteFlatOutput(e)) => {
            assert!(matches!(e.problem, Problem::NotFinite(_)), "{e}");
            e.field.into_owned()
        }
        other => panic!("expected a non-finite flat output, got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_named() {
    let i = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.02));
    let field = |r: Result<FlatnessParams, FlatnessError>| match r {
        Err(FlatnessError::InvalidParameter(e)) => e.field.into_owned(),
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    assert_eq!(field(FlatnessParams::new(0.0, &i, G, 0.5)), "mass");
    assert_eq!(field(FlatnessParams::new(f64::NAN, &i, G, 0.5)), "mass");
    assert_eq!(field(FlatnessParams::new(1.0, &i, -1.0, 0.5)), "gravity");
    assert_eq!(field(FlatnessParams::new(1.0, &i, G, 0.0)), "max_tilt");
    assert_eq!(
        field(FlatnessParams::new(1.0, &i, G, FRAC_PI_2)),
        "max_tilt"
    );
    assert_eq!(field(FlatnessParams::new(1.0, &i, G, f64::NAN)), "max_tilt");
    let mut asym = i;
    asym[(0, 1)] = 0.001;
    assert_eq!(field(FlatnessParams::new(1.0, &asym, G, 0.5)), "inertia");
    let indefinite = Matrix3::from_diagonal(&Vector3::new(0.01, -0.01, 0.02));
    match FlatnessParams::new(1.0, &indefinite, G, 0.5) {
        Err(FlatnessError::InvalidParameter(e)) => {
            assert_eq!(e.field, "inertia");
            // The smallest eigenvalue, -0.01, printed to 7 digits.
            assert!(
                e.to_string().contains("smallest eigenvalue -1.000000e-2"),
                "{e}"
            );
        }
        other => panic!("{other:?}"),
    }
    let mut nan = i;
    nan[(2, 2)] = f64::NAN;
    assert_eq!(
        field(FlatnessParams::new(1.0, &nan, G, 0.5)),
        "inertia[(2, 2)]"
    );
    // Accessors return what was validated.
    let p = FlatnessParams::new(1.0, &i, G, 0.5).unwrap();
    assert_eq!((p.mass(), p.gravity(), p.max_tilt()), (1.0, G, 0.5));
    assert_eq!(p.inertia(), &i);
    let mut bad_drag = Drag::ZERO;
    bad_drag.angular_quadratic[1] = -1.0;
    assert_eq!(field(p.with_drag(&bad_drag)), "drag.angular_quadratic[1]");
    assert_eq!(p.drag(), &Drag::ZERO);
    // From a vehicle preset: mass, diagonal inertia and gravity carried over.
    let v = saddle_quad::vehicle::Vehicle::bebop2();
    let p = FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT).unwrap();
    assert_eq!((p.mass(), p.gravity()), (v.mass, v.gravity));
    assert_eq!(
        p.inertia(),
        &Matrix3::from_diagonal(&Vector3::from(v.inertia))
    );
    let mut broken = v;
    broken.mass = -1.0;
    assert_eq!(
        field(FlatnessParams::from_vehicle(&broken, DEFAULT_MAX_TILT)),
        "mass"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Random feasible circles and figure eights with turning headings, on a non-diagonal
    /// inertia: every derivative identity holds.
    #[test]
    fn random_references_satisfy_every_identity(
        radius in 0.5f64..8.0,
        omega in -1.2f64..1.2,
        yaw0 in -PI..PI,
        yaw_rate in -1.0f64..1.0,
        t in -20.0f64..20.0,
        eight in any::<bool>(),
    ) {
        let yaw = YawProfile { initial: yaw0, rate: yaw_rate };
        // Linear drag only: smooth in v, so any t is fine for the FD stencils.
        let linear = Drag { linear: [0.5, 0.4, 0.2], angular_linear: [3e-3, 2e-3, 5e-3], ..Drag::ZERO };
        let p = if eight { skewed_vehicle().with_drag(&linear).unwrap() } else { skewed_vehicle() };
        let h = 1e-3 / omega.abs().max(0.1);
        let cond = 1.0 + 2.0 * (omega * t).abs();
        if eight {
            let mut f = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), radius, radius / 2.0, omega, 0.0).unwrap();
            f.yaw = yaw;
            prop_assume!(desired(&f.flat(t), &p).is_ok());
            check_flatness(&f, &p, t, h, cond);
        } else {
            let mut c = Circle::new(Vector3::new(0.0, 0.0, -5.0), radius, omega, 0.0).unwrap();
            c.yaw = yaw;
            prop_assume!(desired(&c.flat(t), &p).is_ok());
            check_flatness(&c, &p, t, h, cond);
        }
    }
}
