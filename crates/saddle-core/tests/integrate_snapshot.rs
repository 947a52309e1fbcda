//! Snapshot of Dopri5's step counts on a fixed problem: any change to step control, error
//! norm or initial-step selection shows up here in review. Update the numbers deliberately.
//!
//! The first test is also an independent check of the implementation: with the same first
//! step and tolerances, Hairer's reference Fortran code `dopri5.f` (PI control, β = 0.04)
//! takes 217 accepted and 21 rejected steps (1429 evaluations) on the Arenstorf orbit and
//! ends at the state pinned below (figures as reproduced by russell_ode's comparison test).

use saddle_core::integrate::{Dopri5, Dopri5Settings, Dopri5Status};
use saddle_core::math::{Real, SVector};

/// The Arenstorf orbit (restricted three-body problem), Hairer-Nørsett-Wanner I §II.0:
/// periodic with period T, so after one period the state returns to its start.
fn arenstorf(_t: Real, y: &SVector<Real, 4>, dy: &mut SVector<Real, 4>) {
    const MU: Real = 0.012277471;
    const MUP: Real = 1.0 - MU;
    let d1 = libm::pow((y[0] + MU).powi(2) + y[1].powi(2), 1.5);
    let d2 = libm::pow((y[0] - MUP).powi(2) + y[1].powi(2), 1.5);
    dy[0] = y[2];
    dy[1] = y[3];
    dy[2] = y[0] + 2.0 * y[3] - MUP * (y[0] + MU) / d1 - MU * (y[0] - MUP) / d2;
    dy[3] = y[1] - 2.0 * y[2] - MUP * y[1] / d1 - MU * y[1] / d2;
}

// Digits as published (beyond f64 precision on purpose: they round to the nearest double).
#[allow(clippy::excessive_precision)]
const T_ARENSTORF: Real = 17.065_216_560_157_962_558_891_720_624_9;

#[allow(clippy::excessive_precision)]
fn y0() -> SVector<Real, 4> {
    SVector::<Real, 4>::new(0.994, 0.0, 0.0, -2.001_585_106_379_082_522_405_378_622_24)
}

#[test]
fn arenstorf_matches_reference_dopri5f() {
    let mut y = y0();
    let set = Dopri5Settings {
        h_init: 1e-4,
        ..Dopri5Settings::with_tolerances(1e-7, 1e-7)
    };
    let mut dp = Dopri5::new(&y, set).unwrap();
    let rep = dp.integrate(arenstorf, 0.0, &mut y, T_ARENSTORF);
    assert_eq!(rep.status, Dopri5Status::Success);
    let s = rep.stats;
    assert_eq!((s.accepted, s.rejected, s.fevals), (217, 21, 1429));
    // dopri5.f's final state. Identical step sequences, so the states differ only by
    // rounding (operation order, libm vs Fortran pow); the orbit's sensitivity amplifies it
    // to ~2e-10 on the velocities. 1e-9 is the bound.
    let reference = [
        9.940021704030663e-01,
        9.040891036151961e-06,
        1.459758305600828e-03,
        -2.001245515834718e+00,
    ];
    for (a, b) in y.iter().zip(reference) {
        assert!((a - b).abs() <= 1e-9, "{a} vs {b}");
    }
    // dopri5.f's proposed next step, 5.258587607e-4 (same rounding argument).
    assert!(
        (s.h_next - 5.258_587_607e-4).abs() <= 1e-9 * 1e3 * s.h_next,
        "{}",
        s.h_next
    );
}

#[test]
fn arenstorf_step_counts_automatic_first_step() {
    // (tol, accepted, rejected, fevals, closing-error bound). The orbit is sensitive
    // (nearby orbits diverge fast after the close lunar approach), so the closing error
    // |y(T) - y(0)| is far above tol at loose tolerances; the bounds are 2x the measured
    // errors, there to catch accuracy regressions, the counts to catch any change at all.
    let expected: [(Real, usize, usize, usize, Real); 3] = [
        (1e-6, 139, 25, 986, 8.4e-2),
        (1e-9, 530, 5, 3212, 4.0e-5),
        (1e-12, 2113, 2, 12692, 7.0e-8),
    ];
    for (tol, acc, rej, nfe, close) in expected {
        let mut y = y0();
        let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(tol, tol)).unwrap();
        let rep = dp.integrate(arenstorf, 0.0, &mut y, T_ARENSTORF);
        assert_eq!(rep.status, Dopri5Status::Success);
        let closing = (y - y0()).norm();
        eprintln!("tol {tol}: {:?} closing {closing:e}", rep.stats);
        let s = rep.stats;
        assert_eq!(
            (s.accepted, s.rejected, s.fevals),
            (acc, rej, nfe),
            "tol {tol}"
        );
        assert!(closing <= close, "tol {tol}: closing error {closing}");
    }
}
