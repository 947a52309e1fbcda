//! Dormand-Prince 5(4): accuracy on known solutions, settings validation, status values and
//! the work accounting.

use saddle_core::check::Problem;
use saddle_core::integrate::{Dopri5, Dopri5Settings, Dopri5Status, OdeState};
use saddle_core::math::{DVector, Real, SVector};

fn exp_sin(t: Real, y: &[Real; 1], dy: &mut [Real; 1]) {
    dy[0] = y[0] * libm::cos(t);
}

/// Global error of y' = y cos t from 0 to 10 at rtol = atol = tol.
fn exp_sin_error(tol: Real) -> (Real, saddle_core::integrate::Dopri5Report) {
    let mut y = [1.0];
    let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(tol, tol)).unwrap();
    let rep = dp.integrate(exp_sin, 0.0, &mut y, 10.0);
    ((y[0] - libm::exp(libm::sin(10.0))).abs(), rep)
}

#[test]
fn dopri5_meets_tolerance_on_known_solutions() {
    let mut prev = Real::INFINITY;
    for k in 3..=11 {
        let tol = libm::pow(10.0, -(k as Real));
        let (err, rep) = exp_sin_error(tol);
        assert!(rep.is_success());
        assert_eq!(rep.t, 10.0);
        // The controller bounds the *local* error per step by tol (scaled by 1 + |y| <= 3.7
        // here); the global error is their propagated sum. DOPRI5 propagates the 5th-order
        // solution, so in practice the global error stays near tol: 10·tol is the bound.
        assert!(err <= 10.0 * tol, "tol {tol}: error {err}");
        // Tighter tolerance, smaller error (tolerance proportionality), allowing a factor 3
        // of noise between neighbouring tolerances.
        assert!(err <= 3.0 * prev, "tol {tol}: {err} vs previous {prev}");
        prev = err;
    }

    // Nonlinear: y' = -2 t y², y(0) = 1, solution 1/(1+t²), on [0, 20] at tol 1e-9.
    let mut y = SVector::<Real, 1>::new(1.0);
    let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(1e-9, 1e-9)).unwrap();
    let rep = dp.integrate(
        |t, y: &SVector<Real, 1>, dy: &mut SVector<Real, 1>| dy[0] = -2.0 * t * y[0] * y[0],
        0.0,
        &mut y,
        20.0,
    );
    assert!(rep.is_success());
    assert!((y[0] - 1.0 / 401.0).abs() <= 1e-8, "{}", y[0]);
}

#[test]
fn dopri5_backward_and_dynamic_state() {
    // Harmonic oscillator run forward 0 -> 7 then backward 7 -> 0 returns to the start
    // within the tolerance of the two legs; a DVector state gives the same as SVector.
    let f_d = |_t: Real, y: &DVector<Real>, dy: &mut DVector<Real>| {
        dy[0] = y[1];
        dy[1] = -y[0];
    };
    let f_s = |_t: Real, y: &SVector<Real, 2>, dy: &mut SVector<Real, 2>| {
        dy[0] = y[1];
        dy[1] = -y[0];
    };
    let set = Dopri5Settings::with_tolerances(1e-10, 1e-10);
    let mut yd = DVector::from_vec(vec![1.0, 0.0]);
    let mut ys = SVector::<Real, 2>::new(1.0, 0.0);
    let mut dd = Dopri5::new(&yd, set).unwrap();
    let mut ds = Dopri5::new(&ys, set).unwrap();
    let rd = dd.integrate(f_d, 0.0, &mut yd, 7.0);
    let rs = ds.integrate(f_s, 0.0, &mut ys, 7.0);
    assert_eq!(rd, rs);
    assert_eq!(yd.as_slice(), ys.as_slice());
    // Known solution (cos t, -sin t): 10·tol as in the test above.
    assert!((yd[0] - libm::cos(7.0)).abs() < 1e-9 && (yd[1] + libm::sin(7.0)).abs() < 1e-9);
    let back = dd.integrate(f_d, 7.0, &mut yd, 0.0);
    assert!(back.is_success());
    assert_eq!(back.t, 0.0);
    assert!((yd[0] - 1.0).abs() < 2e-9 && yd[1].abs() < 2e-9, "{yd:?}");
}

#[test]
fn dopri5_work_accounting() {
    let (_, rep) = exp_sin_error(1e-8);
    let s = rep.stats;
    // 1 evaluation at t0, 1 for the automatic initial step, 6 per attempted step (FSAL).
    assert_eq!(s.fevals, 2 + 6 * (s.accepted + s.rejected));
    assert!(s.last_h > 0.0 && s.h_next > 0.0);

    // Fixed first step: no initial-step evaluation.
    let mut y = [1.0];
    let set = Dopri5Settings {
        h_init: 1e-3,
        ..Dopri5Settings::with_tolerances(1e-8, 1e-8)
    };
    let mut dp = Dopri5::new(&y, set).unwrap();
    let rep = dp.integrate(exp_sin, 0.0, &mut y, 1.0);
    assert_eq!(
        rep.stats.fevals,
        1 + 6 * (rep.stats.accepted + rep.stats.rejected)
    );

    // Warm start: consecutive periods reuse the proposed step, so no initial-step
    // evaluation after the first call and fewer steps than a cold start.
    let warm = Dopri5Settings {
        warm_start: true,
        ..Dopri5Settings::with_tolerances(1e-8, 1e-8)
    };
    let (mut yw, mut yc) = ([1.0], [1.0]);
    let mut dw = Dopri5::new(&yw, warm).unwrap();
    let mut dc = Dopri5::new(&yc, Dopri5Settings::with_tolerances(1e-8, 1e-8)).unwrap();
    let (mut fw, mut fc) = (0, 0);
    for i in 0..100 {
        let (a, b) = (i as Real * 0.05, (i + 1) as Real * 0.05);
        let rw = dw.integrate(exp_sin, a, &mut yw, b);
        let rc = dc.integrate(exp_sin, a, &mut yc, b);
        assert!(rw.is_success() && rc.is_success());
        if i > 0 {
            assert_eq!(
                rw.stats.fevals,
                1 + 6 * (rw.stats.accepted + rw.stats.rejected)
            );
        }
        fw += rw.stats.fevals;
        fc += rc.stats.fevals;
    }
    assert!(fw < fc, "warm {fw} cold {fc}");
    // Both are accurate to the tolerance (10·tol, see above).
    let exact = libm::exp(libm::sin(5.0));
    assert!((yw[0] - exact).abs() < 1e-7 && (yc[0] - exact).abs() < 1e-7);

    // After reset, a warm-started integrator selects its first step afresh again.
    dw.reset();
    let rep = dw.integrate(exp_sin, 5.0, &mut yw, 5.05);
    assert_eq!(
        rep.stats.fevals,
        2 + 6 * (rep.stats.accepted + rep.stats.rejected)
    );

    // Empty interval: nothing evaluated.
    let rep = dc.integrate(exp_sin, 1.0, &mut yc, 1.0);
    assert_eq!((rep.status, rep.stats.fevals), (Dopri5Status::Success, 0));
}

#[test]
fn dopri5_statuses_instead_of_panics() {
    // Step budget exhausted: the state is left consistently at the reported time.
    let mut y = [1.0];
    let set = Dopri5Settings {
        max_steps: 5,
        ..Dopri5Settings::with_tolerances(1e-10, 1e-10)
    };
    let mut dp = Dopri5::new(&y, set).unwrap();
    let rep = dp.integrate(exp_sin, 0.0, &mut y, 100.0);
    assert_eq!(rep.status, Dopri5Status::MaxSteps);
    assert!(rep.t > 0.0 && rep.t < 100.0);
    assert_eq!(rep.stats.accepted + rep.stats.rejected, 5);
    assert!((y[0] - libm::exp(libm::sin(rep.t))).abs() < 1e-8);

    // Finite-time blow-up y' = y², y(0) = 1 (pole at t = 1): the step collapses.
    let mut y = [1.0];
    let mut dp = Dopri5::new(&y, Dopri5Settings::default()).unwrap();
    let rep = dp.integrate(
        |_t, y: &[Real; 1], dy: &mut [Real; 1]| dy[0] = y[0] * y[0],
        0.0,
        &mut y,
        2.0,
    );
    assert!(
        matches!(
            rep.status,
            Dopri5Status::StepTooSmall | Dopri5Status::NonFinite
        ),
        "{rep:?}"
    );
    // The numerical pole sits within the tolerance-induced shift of the true one (rtol 1e-6
    // perturbs 1/(1 - t) by a relative O(1e-6), moving the pole by about that much).
    assert!((rep.t - 1.0).abs() < 1e-4, "{rep:?}");

    // A right-hand side that turns NaN past t = 0.5.
    let mut y = [1.0];
    let rep = dp.integrate(
        |t, y: &[Real; 1], dy: &mut [Real; 1]| dy[0] = if t > 0.5 { Real::NAN } else { -y[0] },
        0.0,
        &mut y,
        1.0,
    );
    assert_eq!(rep.status, Dopri5Status::NonFinite, "{rep:?}");
    assert!(rep.t <= 0.5 && y.all_finite());

    // NaN at the start, and a non-finite end time.
    let mut y = [Real::NAN];
    assert_eq!(
        dp.integrate(exp_sin, 0.0, &mut y, 1.0).status,
        Dopri5Status::NonFinite
    );
    let mut y = [1.0];
    assert_eq!(
        dp.integrate(exp_sin, 0.0, &mut y, Real::INFINITY).status,
        Dopri5Status::NonFinite
    );
}

#[cfg(feature = "serde")]
#[test]
fn dopri5_settings_from_toml() {
    let s: Dopri5Settings = toml::from_str("rtol = 1e-8\nbeta = 0.0\n").unwrap();
    assert_eq!(
        s,
        Dopri5Settings {
            rtol: 1e-8,
            beta: 0.0,
            ..Default::default()
        }
    );
    assert!(toml::from_str::<Dopri5Settings>("rtoll = 1e-8").is_err());
    let bad: Dopri5Settings = toml::from_str("atol = -1.0").unwrap();
    assert_eq!(bad.validate().unwrap_err().field, "atol");
}

#[test]
fn dopri5_settings_validation() {
    assert!(Dopri5Settings::default().validate().is_ok());
    let cases: [(&str, Dopri5Settings); 10] = [
        (
            "rtol",
            Dopri5Settings {
                rtol: 0.0,
                ..Default::default()
            },
        ),
        (
            "rtol",
            Dopri5Settings {
                rtol: Real::NAN,
                ..Default::default()
            },
        ),
        (
            "atol",
            Dopri5Settings {
                atol: -1.0,
                ..Default::default()
            },
        ),
        (
            "atol",
            Dopri5Settings {
                atol: Real::INFINITY,
                ..Default::default()
            },
        ),
        (
            "h_init",
            Dopri5Settings {
                h_init: -1.0,
                ..Default::default()
            },
        ),
        (
            "h_max",
            Dopri5Settings {
                h_max: 0.0,
                ..Default::default()
            },
        ),
        (
            "safety",
            Dopri5Settings {
                safety: 1.5,
                ..Default::default()
            },
        ),
        (
            "fac_min",
            Dopri5Settings {
                fac_min: 1.0,
                ..Default::default()
            },
        ),
        (
            "fac_max",
            Dopri5Settings {
                fac_max: 0.5,
                ..Default::default()
            },
        ),
        (
            "beta",
            Dopri5Settings {
                beta: 0.2,
                ..Default::default()
            },
        ),
    ];
    for (field, s) in cases {
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, field);
        assert!(format!("{e}").contains(field));
        assert!(Dopri5::new(&[0.0; 2], s).is_err());
    }
    let s = Dopri5Settings {
        max_steps: 0,
        ..Default::default()
    };
    assert_eq!(s.validate().unwrap_err().field, "max_steps");
    // A subnormal tolerance is refused (the scaled error would overflow), with the shared
    // message shape of `saddle_core::check`.
    let tiny = Dopri5Settings {
        atol: 1e-320,
        ..Default::default()
    };
    let e = tiny.validate().unwrap_err();
    assert!(matches!(e.problem, Problem::Subnormal(_)), "{e:?}");
    assert_eq!(
        Dopri5Settings::with_tolerances(-1.0, 1e-9)
            .validate()
            .unwrap_err()
            .to_string(),
        "field `rtol`: must be finite and positive (> 0), got -1"
    );
}

proptest::proptest! {
    /// Linear systems y' = A y with random A: the solution is exp(A) y0 at t = 1, summed here
    /// as the Taylor series Σ Aᵏ y0 / k! (60 terms: with ‖A‖ <= 3 the tail is below 1e-40 and
    /// the rounding of the sum below 1e-13 relative). On [0, 1] with entries
    /// of A in [-1, 1] the flow grows at most e³ ≈ 20, which bounds how the local errors
    /// (<= tol each, scaled by 1 + |y|) can amplify: 50·tol·max(1, |y(1)|) is the bound.
    #[test]
    fn dopri5_linear_systems_match_matrix_exponential(
        a in proptest::collection::vec(-1.0..1.0f64, 9),
        y0 in proptest::collection::vec(-1.0..1.0f64, 3),
    ) {
        let a = nalgebra::Matrix3::from_row_slice(&a);
        let y0 = SVector::<Real, 3>::from_column_slice(&y0);
        let mut exact = y0;
        let mut term = y0;
        for k in 1..60 {
            term = a * term / k as Real;
            exact += term;
        }
        let tol = 1e-10;
        let mut y = y0;
        let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(tol, tol)).unwrap();
        let rep = dp.integrate(
            |_t, y: &SVector<Real, 3>, dy: &mut SVector<Real, 3>| *dy = a * y,
            0.0,
            &mut y,
            1.0,
        );
        proptest::prop_assert!(rep.is_success());
        let err = (y - exact).amax();
        proptest::prop_assert!(err <= 50.0 * tol * exact.amax().max(1.0), "error {err:e}");
    }
}
