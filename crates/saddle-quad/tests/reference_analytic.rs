//! The analytic references (circle, hover, figure eight, helix): known values, derivatives
//! against finite differences, input validation.

mod reference_util;

use nalgebra::{Vector1, Vector3};
use proptest::prelude::*;
use reference_util::{assert_fd, fd_with_bound};
use saddle_quad::reference::{
    AnyReference, Circle, FigureEight, FlatReference, Helix, Hover, ReferenceError, YawProfile,
};
use std::f64::consts::{FRAC_PI_8, PI};

/// Checks every derivative a reference reports against a finite difference of the one
/// below it (position up to snap, yaw up to its acceleration), with the FD error bound of
/// `reference_util::fd_with_bound` (Richardson truncation estimate + round-off).
///
/// Round-off scale: `cond = 1 + |ω t + φ|` is the condition of a sinusoid's sample at a
/// rounded time; the magnitude floor is the sinusoid's amplitude, bounded by
/// `|f| + T |f'|` with `T = 1/ω` the slowest time scale (since `A² = f² + (f'/ω)²`), so a
/// component that happens to cross zero on the stencil is not given a zero round-off bound.
fn check_derivatives(r: &impl FlatReference, t: f64, h: f64, cond: f64, time_scale: f64) {
    let here = r.flat(t);
    for k in 1..=4 {
        let lower = |s: f64| r.flat(s).position_derivative(k - 1);
        let floor = here.position_derivative(k - 1).amax()
            + time_scale * here.position_derivative(k).amax();
        let est = fd_with_bound(&lower, t, h, cond, floor);
        assert_fd(
            &format!("position derivative {k}"),
            t,
            &here.position_derivative(k),
            &est,
        );
    }
    for k in 1..=2 {
        let lower = |s: f64| Vector1::new(r.flat(s).yaw_derivative(k - 1).unwrap());
        // ψ = ψ₀ + ψ' t: the terms summed are of size |ψ| + |ψ'| (1 + |t|).
        let floor = here.yaw.abs() + here.yaw_rate.abs() * (1.0 + t.abs());
        let est = fd_with_bound(&lower, t, h, cond, floor);
        let analytic = Vector1::new(here.yaw_derivative(k).unwrap());
        assert_fd(&format!("yaw derivative {k}"), t, &analytic, &est);
    }
}

#[test]
fn paper_circle_matches_the_papers_formulas() {
    // Section VI: x = 5 cos(t/10), y = 5 sin(t/10), z_d = 24 m up (NED: -24), ψ = π/8.
    // Same formula evaluated two ways; 1e-12 covers the rounding of 5 cos(·) (a few ulp of 5).
    let c = Circle::paper();
    for t in [0.0, 1.0, 7.5, 31.4, 62.8, 100.0] {
        let f = c.flat(t);
        assert!((f.position.x - 5.0 * (t / 10.0).cos()).abs() < 1e-12);
        assert!((f.position.y - 5.0 * (t / 10.0).sin()).abs() < 1e-12);
        assert_eq!(f.position.z, -24.0);
        assert_eq!(f.yaw, FRAC_PI_8);
        assert_eq!(f.yaw_rate, 0.0);
        // Speed r ω = 0.5 m/s, centripetal acceleration r ω² = 0.05 m/s² towards the centre.
        assert!((f.velocity.norm() - 0.5).abs() < 1e-12);
        let radial = Vector3::new(f.position.x, f.position.y, 0.0);
        assert!((f.acceleration + radial * 0.01).norm() < 1e-12);
    }
    assert_eq!(c.speed(), 0.5);
    assert!((c.centripetal_acceleration() - 0.05).abs() < 1e-15);
}

#[test]
fn paper_circle_derivatives_match_finite_differences() {
    let c = Circle::paper();
    for t in [0.0, 3.0, 17.0, 45.0, 60.0] {
        check_derivatives(&c, t, 1e-2, 1.0 + 0.1 * t, 10.0);
    }
}

#[test]
fn hover_is_at_rest() {
    let h = Hover::new(Vector3::new(1.0, -2.0, -3.0), 0.4).unwrap();
    for t in [-5.0, 0.0, 12.0] {
        let f = h.flat(t);
        assert_eq!(f.position, Vector3::new(1.0, -2.0, -3.0));
        assert_eq!(f.yaw, 0.4);
        for k in 1..=4 {
            assert_eq!(f.position_derivative(k), Vector3::zeros());
        }
        assert_eq!((f.yaw_rate, f.yaw_acceleration), (0.0, 0.0));
    }
}

#[test]
fn figure_eight_is_a_lemniscate_of_gerono() {
    // With a_y = a_x / 2 the curve (relative to its centre) satisfies Gerono's
    // x⁴ = a² (x² - y²). Both sides are O(a⁴) = 81; 1e-11 is ~100 ulp of that.
    let a = 3.0;
    let f8 = FigureEight::new(Vector3::new(1.0, 2.0, -10.0), a, a / 2.0, 0.7, 0.0).unwrap();
    for i in 0..50 {
        let t = 0.37 * i as f64;
        let p = f8.flat(t).position - Vector3::new(1.0, 2.0, -10.0);
        let lhs = p.x.powi(4);
        let rhs = a * a * (p.x * p.x - p.y * p.y);
        assert!((lhs - rhs).abs() < 1e-11, "t = {t}: {lhs} vs {rhs}");
        assert_eq!(p.z, 0.0);
    }
    // It crosses its centre at s = 0 and s = π.
    assert!((f8.flat(0.0).position - Vector3::new(1.0, 2.0, -10.0)).norm() < 1e-15);
    let half = PI / 0.7;
    assert!((f8.flat(half).position - Vector3::new(1.0, 2.0, -10.0)).norm() < 1e-12);
}

#[test]
fn figure_eight_derivatives_match_finite_differences() {
    let mut f8 = FigureEight::new(Vector3::new(0.0, 0.0, -5.0), 4.0, 2.0, 0.9, 0.3).unwrap();
    f8.phase = 0.4;
    f8.yaw = YawProfile {
        initial: 0.3,
        rate: -0.2,
    };
    for t in [0.0, 1.1, 2.9, 7.0] {
        check_derivatives(&f8, t, 1e-3, 1.0 + 2.0 * (0.9 * t + 0.4), 1.0 / 0.9);
    }
}

#[test]
fn helix_is_a_climbing_circle() {
    let circle = Circle::paper();
    let helix = Helix::new(circle, -0.5).unwrap();
    for t in [0.0, 2.0, 20.0] {
        let (c, h) = (circle.flat(t), helix.flat(t));
        assert_eq!(h.position.x, c.position.x);
        assert_eq!(h.position.y, c.position.y);
        assert!((h.position.z - (-24.0 - 0.5 * t)).abs() < 1e-12);
        assert_eq!(h.velocity.z, -0.5);
        assert_eq!(h.acceleration, c.acceleration);
        check_derivatives(&helix, t, 1e-2, 1.0 + 0.1 * t, 10.0);
    }
}

#[test]
fn constructors_name_the_bad_field() {
    use saddle_core::check::Problem;
    /// The field and the kind of problem of a reference error.
    fn field(r: Result<impl core::fmt::Debug, ReferenceError>) -> (String, &'static str) {
        match r {
            Err(ReferenceError::Field(e)) => (
                e.field.to_string(),
                match e.problem {
                    Problem::NotFinite(_) => "finite",
                    Problem::NotPositive(_) | Problem::Subnormal(_) => "positive",
                    _ => "other",
                },
            ),
            other => panic!("not a field error: {other:?}"),
        }
    }
    let c0 = Vector3::new(0.0, 0.0, -24.0);
    let cases = [
        (field(Circle::new(c0, 0.0, 0.1, 0.0)), "radius", "positive"),
        (
            field(Circle::new(Vector3::new(f64::NAN, 0.0, 0.0), 1.0, 0.1, 0.0)),
            "center[0]",
            "finite",
        ),
        (
            field(Circle::new(c0, 1.0, f64::INFINITY, 0.0)),
            "angular_rate",
            "finite",
        ),
        (
            field(Circle::with_period(c0, 1.0, 0.0, 0.0)),
            "period",
            "positive",
        ),
        (
            field(FigureEight::new(c0, 1.0, -1.0, 0.5, 0.0)),
            "amplitude_y",
            "positive",
        ),
        (
            field(Helix::new(Circle::paper(), f64::NAN)),
            "vertical_speed",
            "finite",
        ),
        (field(Hover::new(c0, f64::NEG_INFINITY)), "yaw", "finite"),
    ];
    for ((got_field, got_kind), want_field, want_kind) in cases {
        assert_eq!((got_field.as_str(), got_kind), (want_field, want_kind));
    }
    let c = Circle::with_period(c0, 5.0, 20.0 * PI, FRAC_PI_8).unwrap();
    assert!((c.angular_rate - 0.1).abs() < 1e-15);
    let mut bad_yaw = Circle::paper();
    bad_yaw.yaw.rate = f64::NAN;
    assert_eq!(field(bad_yaw.validate()), ("yaw.rate".into(), "finite"));
    assert_eq!(
        Circle::new(c0, 0.0, 0.1, 0.0).unwrap_err().to_string(),
        "reference field `radius`: must be finite and positive (> 0), got 0"
    );
}

#[test]
fn references_work_through_trait_objects() {
    let refs: Vec<Box<dyn FlatReference>> = vec![
        Box::new(Circle::paper()),
        Box::new(Hover::default()),
        Box::new(Helix::new(Circle::paper(), 0.1).unwrap()),
    ];
    for r in &refs {
        assert!(r.flat(1.0).position.iter().all(|x| x.is_finite()));
    }
    let by_ref: &dyn FlatReference = &Circle::paper();
    assert_eq!(by_ref.flat(2.0), Circle::paper().flat(2.0));
    // The run-time enum forwards exactly.
    let helix = Helix::new(Circle::paper(), 0.1).unwrap();
    let any: Vec<AnyReference> = vec![
        Circle::paper().into(),
        Hover::default().into(),
        helix.into(),
        FigureEight::new(Vector3::zeros(), 1.0, 1.0, 1.0, 0.0)
            .unwrap()
            .into(),
    ];
    assert_eq!(any[0].flat(3.0), Circle::paper().flat(3.0));
    assert_eq!(any[2].flat(3.0), helix.flat(3.0));
    assert!(matches!(any[1], AnyReference::Hover(_)));
    assert!(matches!(any[3], AnyReference::FigureEight(_)));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any valid circle: derivatives match FD at any time; speed is |r ω|.
    #[test]
    fn circle_derivatives(
        radius in 0.1f64..20.0,
        omega in -3.0f64..3.0,
        phase in -PI..PI,
        cz in -50.0f64..0.0,
        yaw0 in -PI..PI,
        yaw_rate in -1.0f64..1.0,
        t in -100.0f64..100.0,
    ) {
        let mut c = Circle::new(Vector3::new(1.0, -1.0, cz), radius, omega, yaw0).unwrap();
        c.phase = phase;
        c.yaw.rate = yaw_rate;
        // h = 1e-3 of the motion's time scale 1/|ω| keeps the stencil in the h⁴ regime.
        let h = 1e-3 / omega.abs().max(0.1);
        check_derivatives(
            &c,
            t,
            h,
            1.0 + (omega * t).abs() + phase.abs(),
            1.0 / omega.abs().max(0.1),
        );
        let v = c.flat(t).velocity.norm();
        prop_assert!((v - c.speed()).abs() <= 1e-12 * (1.0 + c.speed()));
    }

    /// Any valid figure eight: derivatives match FD.
    #[test]
    fn figure_eight_derivatives(
        ax in 0.1f64..10.0,
        ay in 0.1f64..10.0,
        omega in -2.0f64..2.0,
        phase in -PI..PI,
        t in -50.0f64..50.0,
    ) {
        let mut f = FigureEight::new(Vector3::new(0.0, 0.0, -3.0), ax, ay, omega, 0.1).unwrap();
        f.phase = phase;
        let h = 1e-3 / omega.abs().max(0.1);
        check_derivatives(
            &f,
            t,
            h,
            1.0 + 2.0 * ((omega * t).abs() + phase.abs()),
            1.0 / omega.abs().max(0.1),
        );
    }
}
