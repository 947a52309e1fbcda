//! Minimum-snap / minimum-jerk polynomial trajectories: waypoints, continuity, rest at the
//! ends, the analytic single-segment profiles, optimality, FD derivatives, validation.

mod reference_util;

use nalgebra::{Vector1, Vector3};
use proptest::prelude::*;
use reference_util::{assert_fd, fd_with_bound, integrate};
use saddle_core::check::Problem;
use saddle_quad::reference::{
    FlatReference, PolynomialTrajectory, ReferenceError, Smoothness, Waypoint,
};

const BOTH: [Smoothness; 2] = [Smoothness::MinimumSnap, Smoothness::MinimumJerk];

fn wp(t: f64, x: f64, y: f64, z: f64, yaw: f64) -> Waypoint {
    Waypoint::new(t, Vector3::new(x, y, z), yaw)
}

/// Uneven segments, a 3-D path and a turning heading.
fn sample_waypoints() -> Vec<Waypoint> {
    vec![
        wp(0.0, 0.0, 0.0, -1.0, 0.0),
        wp(2.0, 3.0, 1.0, -2.5, 0.5),
        wp(3.5, 4.0, 4.0, -3.0, 1.2),
        wp(6.0, 0.0, 5.0, -2.0, 0.8),
        wp(7.0, -1.0, 3.0, -2.0, 0.0),
    ]
}

fn value(w: &Waypoint, axis: usize) -> f64 {
    [w.position.x, w.position.y, w.position.z, w.yaw][axis]
}

/// Largest magnitude of derivative `order` on segment `seg`, sampled (for relative tolerances).
fn derivative_scale(p: &PolynomialTrajectory, seg: usize, axis: usize, order: usize) -> f64 {
    (0..=20)
        .map(|i| {
            p.segment_derivative(seg, axis, order, i as f64 / 20.0)
                .unwrap()
                .abs()
        })
        .fold(0.0, f64::max)
}

/// Checks the waypoint, continuity and rest conditions of `p` built from `w`.
///
/// Tolerances: the coefficients solve a dense system whose residual the constructor checks to
/// 1e-9 relative; in practice the LU solve is accurate to ~1e-13 of the data scale. Values are
/// compared to 1e-9 of (1 + data scale); the r-th derivative jump at a knot to 1e-8 of that
/// derivative's own magnitude on the adjacent segments (its coefficients carry the solve's
/// relative error, amplified by the falling factorials ~ r! and the 1/h^r scaling, which is
/// exactly what the magnitude normalises away).
fn check_conditions(p: &PolynomialTrajectory, w: &[Waypoint], smooth: Smoothness) {
    let n = w.len() - 1;
    let data_scale = w
        .iter()
        .flat_map(|w| (0..4).map(move |a| value(w, a).abs()))
        .fold(0.0, f64::max);
    let tol0 = 1e-9 * (1.0 + data_scale);
    for axis in 0..4 {
        // Through every waypoint, from both sides.
        for (i, wi) in w.iter().enumerate() {
            let expected = value(wi, axis);
            assert!((p.derivative(axis, 0, wi.time) - expected).abs() <= tol0);
            if i < n {
                let v = p.segment_derivative(i, axis, 0, 0.0).unwrap();
                assert!(
                    (v - expected).abs() <= tol0,
                    "axis {axis} start of segment {i}"
                );
            }
            if i > 0 {
                let v = p.segment_derivative(i - 1, axis, 0, 1.0).unwrap();
                assert!(
                    (v - expected).abs() <= tol0,
                    "axis {axis} end of segment {}",
                    i - 1
                );
            }
        }
        // C^(2k-2) at interior knots.
        for i in 1..n {
            for r in 1..=smooth.continuity() {
                let left = p.segment_derivative(i - 1, axis, r, 1.0).unwrap();
                let right = p.segment_derivative(i, axis, r, 0.0).unwrap();
                let scale = derivative_scale(p, i - 1, axis, r)
                    .max(derivative_scale(p, i, axis, r))
                    .max(1e-300);
                assert!(
                    (left - right).abs() <= 1e-8 * scale,
                    "axis {axis}, knot {i}, derivative {r}: {left} vs {right}"
                );
            }
        }
        // Rest at both ends: derivatives 1 .. k-1 vanish.
        for r in 1..smooth.minimised_derivative() {
            for (seg, tau) in [(0, 0.0), (n - 1, 1.0)] {
                let d = p.segment_derivative(seg, axis, r, tau).unwrap();
                let scale = derivative_scale(p, seg, axis, r).max(1e-300);
                assert!(
                    d.abs() <= 1e-9 * scale,
                    "axis {axis}, end derivative {r} = {d}"
                );
            }
        }
    }
}

#[test]
fn passes_waypoints_with_stated_continuity_and_rests_at_ends() {
    let w = sample_waypoints();
    for smooth in BOTH {
        let p = PolynomialTrajectory::new(&w, smooth).unwrap();
        assert_eq!(p.segments(), 4);
        assert_eq!(p.knot_times(), &[0.0, 2.0, 3.5, 6.0, 7.0]);
        check_conditions(&p, &w, smooth);
    }
}

#[test]
fn continuity_stops_exactly_at_the_stated_order() {
    // The next derivative (degree 2k-1, piecewise constant) does jump: the continuity test
    // above is not vacuous, and the spline is not secretly a single polynomial.
    let w = sample_waypoints();
    for smooth in BOTH {
        let p = PolynomialTrajectory::new(&w, smooth).unwrap();
        let r = smooth.degree();
        let left = p.segment_derivative(0, 0, r, 1.0).unwrap();
        let right = p.segment_derivative(1, 0, r, 0.0).unwrap();
        let scale = left.abs().max(right.abs());
        assert!(
            (left - right).abs() > 1e-3 * scale,
            "{smooth:?}: {left} vs {right}"
        );
    }
}

#[test]
fn single_segment_reproduces_the_analytic_rest_to_rest_profiles() {
    // Minimum jerk from rest to rest: s(τ) = 10τ³ - 15τ⁴ + 6τ⁵; minimum snap:
    // s(τ) = 35τ⁴ - 84τ⁵ + 70τ⁶ - 20τ⁷ (the unique degree-2k-1 polynomial with the 2k end
    // conditions). p(t) = p0 + (p1 - p0) s(t / T). Both are O(1)-coefficient polynomials of a
    // 2x2-block system: agreement to 1e-12 of the displacement (8 m) is ~100 ulp.
    let (t0, dur) = (1.5, 2.0);
    let p0 = Vector3::new(1.0, -2.0, -3.0);
    let p1 = Vector3::new(5.0, 6.0, -11.0);
    let w = [
        Waypoint::new(t0, p0, 0.2),
        Waypoint::new(t0 + dur, p1, -0.6),
    ];
    type Profile = fn(f64, usize) -> f64;
    let min_jerk: Profile = |x, d| match d {
        0 => 10.0 * x.powi(3) - 15.0 * x.powi(4) + 6.0 * x.powi(5),
        1 => 30.0 * x.powi(2) - 60.0 * x.powi(3) + 30.0 * x.powi(4),
        2 => 60.0 * x - 180.0 * x.powi(2) + 120.0 * x.powi(3),
        3 => 60.0 - 360.0 * x + 360.0 * x.powi(2),
        4 => -360.0 + 720.0 * x,
        _ => unreachable!(),
    };
    let min_snap: Profile = |x, d| match d {
        0 => 35.0 * x.powi(4) - 84.0 * x.powi(5) + 70.0 * x.powi(6) - 20.0 * x.powi(7),
        1 => 140.0 * x.powi(3) - 420.0 * x.powi(4) + 420.0 * x.powi(5) - 140.0 * x.powi(6),
        2 => 420.0 * x.powi(2) - 1680.0 * x.powi(3) + 2100.0 * x.powi(4) - 840.0 * x.powi(5),
        3 => 840.0 * x - 5040.0 * x.powi(2) + 8400.0 * x.powi(3) - 4200.0 * x.powi(4),
        4 => 840.0 - 10080.0 * x + 25200.0 * x.powi(2) - 16800.0 * x.powi(3),
        _ => unreachable!(),
    };
    for (smooth, s) in [
        (Smoothness::MinimumJerk, min_jerk),
        (Smoothness::MinimumSnap, min_snap),
    ] {
        let p = PolynomialTrajectory::new(&w, smooth).unwrap();
        for i in 0..=40 {
            let tau = i as f64 / 40.0;
            let t = t0 + dur * tau;
            let f = p.flat(t);
            for order in 0..=4 {
                let expected = (p1 - p0) * s(tau, order) / dur.powi(order as i32)
                    + if order == 0 { p0 } else { Vector3::zeros() };
                // Scale: the profile's largest |s^(order)| on [0, 1] times the displacement.
                let smax = (0..=40)
                    .map(|j| s(j as f64 / 40.0, order).abs())
                    .fold(0.0, f64::max);
                let scale = 8.0 * smax / dur.powi(order as i32);
                let err = (f.position_derivative(order) - expected).amax();
                assert!(
                    err <= 1e-12 * scale,
                    "{smooth:?} τ={tau} order {order}: {err:e}"
                );
            }
            let yaw = 0.2 + (-0.8) * s(tau, 0);
            assert!((f.yaw - yaw).abs() < 1e-12);
            assert!((f.yaw_rate - (-0.8) * s(tau, 1) / dur).abs() < 1e-12);
            assert!((f.yaw_acceleration - (-0.8) * s(tau, 2) / (dur * dur)).abs() < 1e-11);
        }
    }
}

/// `∫ y_a^(k) y_b^(k) dt` over `[t0, t1]` for two functions given by their k-th derivatives,
/// with breakpoints: Gauss-Legendre with 10 nodes per piece is exact for the polynomial
/// integrands here (degree <= 2k + 2 = 10 < 2·10 - 1).
fn inner(da: &impl Fn(f64) -> f64, db: &impl Fn(f64) -> f64, breaks: &[f64]) -> f64 {
    breaks
        .windows(2)
        .map(|w| integrate(|t| da(t) * db(t), w[0], w[1], 10))
        .sum()
}

#[test]
fn spline_is_the_energy_minimiser() {
    // p minimises J(y) = ∫ (y^(k))² among functions through the waypoints with the end rest
    // conditions iff the first variation vanishes: ∫ p^(k) b^(k) = 0 for every admissible
    // perturbation b (zero at every knot, derivatives 1..k-1 zero at both ends, H^k). Take
    // b_i(t) = (t - t_{i-1})^k (t - t_i) (t_{i+1} - t)^k on [t_{i-1}, t_{i+1}], zero outside:
    // it vanishes at the three knots, is C^(k-1) at the outer ones, and moves the interior
    // derivatives at t_i freely, so it probes exactly the natural knot conditions. Relative
    // tolerance 1e-9 of sqrt(J(p) J(b)) (Cauchy-Schwarz scale): exact quadrature, so only the
    // solve's ~1e-13 and cancellation in the sum remain.
    let w = sample_waypoints();
    let knots: Vec<f64> = w.iter().map(|w| w.time).collect();
    for smooth in BOTH {
        let k = smooth.minimised_derivative();
        let p = PolynomialTrajectory::new(&w, smooth).unwrap();
        // A reference non-optimal admissible competitor: stop at every waypoint (each segment
        // its own rest-to-rest trajectory). It meets every constraint but is not C^(2k-2).
        let stops: Vec<PolynomialTrajectory> = w
            .windows(2)
            .map(|pair| PolynomialTrajectory::new(pair, smooth).unwrap())
            .collect();
        for axis in 0..4 {
            let dp = |t: f64| p.derivative(axis, k, t);
            let jp = inner(&dp, &dp, &knots);
            for i in 1..knots.len() - 1 {
                let (a, c, e) = (knots[i - 1], knots[i], knots[i + 1]);
                let db = |t: f64| bump_derivative(t, a, c, e, k, k);
                let jb = inner(&db, &db, &knots);
                let cross = inner(&dp, &db, &knots);
                let scale = (jp * jb).sqrt();
                assert!(
                    cross.abs() <= 1e-9 * scale,
                    "{smooth:?} axis {axis} knot {i}: first variation {cross:e} (scale {scale:e})"
                );
            }
            // The stop-and-go competitor costs more (strictly, for this non-degenerate data).
            let dstop = |t: f64| {
                let seg = knots[1..knots.len() - 1].partition_point(|&tk| tk <= t);
                stops[seg].derivative(axis, k, t)
            };
            let jstop = inner(&dstop, &dstop, &knots);
            assert!(
                jstop > jp * (1.0 + 1e-6),
                "{smooth:?} axis {axis}: {jstop} vs {jp}"
            );
        }
    }
}

/// Derivative `order` of `b(t) = (t - a)^k (t - c) (e - t)^k` on `[a, e]`, zero outside.
fn bump_derivative(t: f64, a: f64, c: f64, e: f64, k: usize, order: usize) -> f64 {
    if t < a || t > e {
        return 0.0;
    }
    // Leibniz over the three factors u = (t-a)^k, v = (t-c), w = (e-t)^k.
    let du = |m: usize| -> f64 {
        if m > k {
            0.0
        } else {
            falling(k, m) * (t - a).powi((k - m) as i32)
        }
    };
    let dv = |m: usize| -> f64 {
        match m {
            0 => t - c,
            1 => 1.0,
            _ => 0.0,
        }
    };
    let dw = |m: usize| -> f64 {
        if m > k {
            0.0
        } else {
            let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
            sign * falling(k, m) * (e - t).powi((k - m) as i32)
        }
    };
    let mut sum = 0.0;
    for i in 0..=order {
        for j in 0..=(order - i) {
            let l = order - i - j;
            let multinomial = factorial(order) / (factorial(i) * factorial(j) * factorial(l));
            sum += multinomial * du(i) * dv(j) * dw(l);
        }
    }
    sum
}

fn falling(j: usize, r: usize) -> f64 {
    (0..r).map(|m| (j - m) as f64).product()
}

fn factorial(n: usize) -> f64 {
    (1..=n).map(|m| m as f64).product()
}

#[test]
fn bump_derivative_matches_finite_differences() {
    // The test's own hand-written derivative, checked like the library's.
    let (a, c, e) = (1.0, 2.5, 3.0);
    let b = |t: f64| (t - a).powi(4) * (t - c) * (e - t).powi(4);
    for t in [1.3, 2.0, 2.7] {
        assert!((bump_derivative(t, a, c, e, 4, 0) - b(t)).abs() < 1e-14);
        for k in 1..=4 {
            let lower = |s: f64| Vector1::new(bump_derivative(s, a, c, e, 4, k - 1));
            let est = fd_with_bound(&lower, t, 1e-3, 1.0, 0.0);
            assert_fd(
                &format!("bump derivative {k}"),
                t,
                &Vector1::new(bump_derivative(t, a, c, e, 4, k)),
                &est,
            );
        }
    }
}

#[test]
fn flat_derivatives_match_finite_differences() {
    let w = sample_waypoints();
    for smooth in BOTH {
        let p = PolynomialTrajectory::new(&w, smooth).unwrap();
        // Interior points of each segment, at least 4h from a knot so the stencil (±4h for
        // the 2h estimate) stays on one polynomial piece.
        for t in [0.3, 1.0, 1.9, 2.7, 3.0, 4.4, 5.8, 6.5] {
            let here = p.flat(t);
            for k in 1..=4 {
                let lower = |s: f64| p.flat(s).position_derivative(k - 1);
                // Polynomial samples: no argument amplification (cond 1 for t <= 7); floor:
                // the Horner sum's terms are bounded by |f| + |f'| h_seg + ..., dominated here
                // by |f| + 2 |f'| (segments <= 2.5 s).
                let floor = here.position_derivative(k - 1).amax()
                    + 2.5 * here.position_derivative(k).amax();
                let est = fd_with_bound(&lower, t, 1e-3, 1.0, floor);
                assert_fd(
                    &format!("{smooth:?} derivative {k}"),
                    t,
                    &here.position_derivative(k),
                    &est,
                );
            }
            for k in 1..=2 {
                let lower = |s: f64| Vector1::new(p.flat(s).yaw_derivative(k - 1).unwrap());
                let est = fd_with_bound(&lower, t, 1e-3, 1.0, 2.0);
                let analytic = Vector1::new(here.yaw_derivative(k).unwrap());
                assert_fd(&format!("{smooth:?} yaw {k}"), t, &analytic, &est);
            }
            // `derivative` agrees with `flat` (same arithmetic: exact).
            for k in 0..=4 {
                let v = here.position_derivative(k);
                for axis in 0..3 {
                    assert_eq!(p.derivative(axis, k, t), v[axis]);
                }
            }
        }
    }
}

#[test]
fn holds_the_end_waypoints_outside_the_time_span() {
    let w = sample_waypoints();
    let p = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    let before = p.flat(-3.0);
    assert_eq!(before.position, w[0].position);
    assert_eq!(before.yaw, w[0].yaw);
    assert_eq!(before.velocity, Vector3::zeros());
    assert_eq!(before.snap, Vector3::zeros());
    let after = p.flat(100.0);
    assert!((after.position - w[4].position).amax() < 1e-9 * 5.0);
    assert_eq!(after.velocity, Vector3::zeros());
    assert_eq!(after.yaw_rate, 0.0);
    assert_eq!(p.derivative(0, 1, 100.0), 0.0);
    assert_eq!((p.start_time(), p.end_time()), (0.0, 7.0));
}

#[test]
fn rejects_bad_waypoints_naming_the_problem() {
    let s = Smoothness::MinimumSnap;
    assert_eq!(
        PolynomialTrajectory::new(&[], s),
        Err(ReferenceError::TooFewWaypoints { count: 0 })
    );
    assert_eq!(
        PolynomialTrajectory::new(&[wp(0.0, 0.0, 0.0, 0.0, 0.0)], s),
        Err(ReferenceError::TooFewWaypoints { count: 1 })
    );
    let equal = [wp(0.0, 0.0, 0.0, 0.0, 0.0), wp(0.0, 1.0, 0.0, 0.0, 0.0)];
    assert_eq!(
        PolynomialTrajectory::new(&equal, s),
        Err(ReferenceError::NonIncreasingTime {
            index: 1,
            time: 0.0,
            previous: 0.0
        })
    );
    let back = [
        wp(0.0, 0.0, 0.0, 0.0, 0.0),
        wp(2.0, 1.0, 0.0, 0.0, 0.0),
        wp(1.0, 2.0, 0.0, 0.0, 0.0),
    ];
    assert!(matches!(
        PolynomialTrajectory::new(&back, s),
        Err(ReferenceError::NonIncreasingTime { index: 2, .. })
    ));
    let nan = [
        wp(0.0, 0.0, 0.0, 0.0, 0.0),
        wp(1.0, 0.0, f64::NAN, 0.0, 0.0),
    ];
    assert_eq!(
        non_finite_field(PolynomialTrajectory::new(&nan, s)),
        "waypoints[1].position[1]"
    );
    let inf_t = [
        wp(f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0.0),
        wp(1.0, 0.0, 0.0, 0.0, 0.0),
    ];
    assert_eq!(
        non_finite_field(PolynomialTrajectory::new(&inf_t, s)),
        "waypoints[0].time"
    );
    let inf_yaw = [
        wp(0.0, 0.0, 0.0, 0.0, 0.0),
        wp(1.0, 0.0, 0.0, 0.0, f64::INFINITY),
    ];
    assert_eq!(
        non_finite_field(PolynomialTrajectory::new(&inf_yaw, s)),
        "waypoints[1].yaw"
    );
}

/// The path of a non-finite waypoint entry; panics on any other outcome.
fn non_finite_field(r: Result<PolynomialTrajectory, ReferenceError>) -> String {
    match r {
        Err(ReferenceError::Field(e)) if matches!(e.problem, Problem::NotFinite(_)) => {
            e.field.into_owned()
        }
        other => panic!("expected a non-finite field error, got {other:?}"),
    }
}

/// Waypoints with segment durations log-uniform in `[lo, hi]` (deterministic LCG).
fn uneven_waypoints(n: usize, lo: f64, hi: f64) -> Vec<Waypoint> {
    let mut t = 0.0;
    let mut x: u64 = 12345;
    (0..n)
        .map(|i| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            let w = wp(t, 5.0 * (i as f64).sin(), 3.0 * u, -1.0, 0.1 * i as f64);
            t += lo * (hi / lo).powf(u);
            w
        })
        .collect()
}

#[test]
fn uneven_segments_meet_the_waypoints_or_fail_typed() {
    // Very uneven durations make the exact minimum-snap coefficients explode (like the
    // duration ratio to the 6th power); the constructor must then refuse with SingularKnots
    // rather than return a trajectory that misses its waypoints. Either way, whatever it
    // returns meets the waypoints to 1e-8 of the data scale (its acceptance test).
    let mut refused = 0;
    for (n, lo, hi) in [
        (30, 0.1, 10.0),
        (30, 0.03, 30.0),
        (30, 0.01, 100.0),
        (10, 1e-4, 1e4),
    ] {
        let w = uneven_waypoints(n, lo, hi);
        let scale = w
            .iter()
            .flat_map(|w| (0..4).map(move |a| value(w, a).abs()))
            .fold(0.0, f64::max);
        for smooth in BOTH {
            match PolynomialTrajectory::new(&w, smooth) {
                Ok(p) => {
                    for wi in &w {
                        for axis in 0..4 {
                            let err = (p.derivative(axis, 0, wi.time) - value(wi, axis)).abs();
                            assert!(
                                err <= 1e-8 * (1.0 + scale),
                                "{smooth:?} [{lo}, {hi}]: {err:e}"
                            );
                        }
                    }
                }
                Err(ReferenceError::SingularKnots { shortest, longest }) => {
                    assert!(
                        longest / shortest > 1e3,
                        "refused a ratio of {}",
                        longest / shortest
                    );
                    refused += 1;
                }
                Err(e) => panic!("unexpected {e}"),
            }
        }
    }
    // Ratios up to ~1e3 are accepted for both smoothness orders (the 0.1..10 and 0.03..30
    // lists), and the extreme 1e4..1e7 ones refused (at least the minimum-snap ones).
    assert!((2..=6).contains(&refused), "refused {refused}");
    let ok = uneven_waypoints(30, 0.03, 30.0);
    assert!(PolynomialTrajectory::new(&ok, Smoothness::MinimumSnap).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random waypoint lists (2-7 points, segment durations 0.3-5 s, positions within 20 m):
    /// the waypoint, continuity and rest conditions hold.
    #[test]
    fn random_waypoints_meet_all_conditions(
        pts in prop::collection::vec(
            (0.3f64..5.0, -20.0f64..20.0, -20.0f64..20.0, -20.0f64..0.0, -3.0f64..3.0),
            2..8,
        ),
        t0 in -10.0f64..10.0,
        jerk in any::<bool>(),
    ) {
        let smooth = if jerk { Smoothness::MinimumJerk } else { Smoothness::MinimumSnap };
        let mut t = t0;
        let w: Vec<Waypoint> = pts
            .iter()
            .map(|&(dt, x, y, z, yaw)| {
                let out = wp(t, x, y, z, yaw);
                t += dt;
                out
            })
            .collect();
        let p = PolynomialTrajectory::new(&w, smooth).unwrap();
        check_conditions(&p, &w, smooth);
    }
}

/// Two thousand waypoints (a long survey path): the knot system of 16 000 unknowns is banded,
/// so it is solved directly instead of by a dense LU of 2 GB. The spline meets every
/// waypoint to 1e-9 of the data scale (the construction accepts 1e-8) and is C⁶ at every
/// knot (the segment derivatives at each knot agree to 1e-6 of their scale).
#[test]
fn thousands_of_waypoints_fit_by_the_banded_solve() {
    let w: Vec<Waypoint> = (0..2000)
        .map(|i| {
            let t = i as f64 * 0.7 + 0.2 * ((i * 7) % 3) as f64;
            let s = i as f64 * 0.37;
            wp(
                t,
                5.0 * s.cos(),
                5.0 * (1.3 * s).sin(),
                -2.0 - 0.5 * s.sin(),
                0.1 * s,
            )
        })
        .collect();
    let p = PolynomialTrajectory::new(&w, Smoothness::MinimumSnap).unwrap();
    assert_eq!(p.segments(), 1999);
    for (i, wi) in w.iter().enumerate() {
        for axis in 0..4 {
            let seg = i.min(1998);
            let local = if i == 1999 { 1.0 } else { 0.0 };
            let got = p.segment_derivative(seg, axis, 0, local).unwrap();
            assert!(
                (got - value(wi, axis)).abs() < 1e-9 * 6.0,
                "waypoint {i} axis {axis}"
            );
        }
    }
    for knot in [1, 500, 1337, 1998] {
        for order in 1..=6 {
            let left = p.segment_derivative(knot - 1, 0, order, 1.0).unwrap();
            let right = p.segment_derivative(knot, 0, order, 0.0).unwrap();
            let scale = left.abs().max(right.abs()).max(1.0);
            assert!(
                (left - right).abs() < 1e-6 * scale,
                "knot {knot}, order {order}: {left} vs {right}"
            );
        }
    }
}
