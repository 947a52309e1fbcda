//! Linear nested policy iteration (Algorithm 1) against the Riccati solvers.

use nalgebra::DMatrix;
use saddle_lab::policy_iteration::{linear_policy_iteration, LinearPiOptions, PiError, PiStatus};
use saddle_lab::riccati::{care, gamma_star, gare};

fn mat(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, v)
}

fn vl() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let a = mat(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    );
    (a, mat(3, 1, &[0.0, 0.0, 1.0]), mat(3, 1, &[1.0, 0.0, 0.0]))
}

/// Problem 2 from K₀ = 0 (A is Hurwitz): PI and the sign-function GARE solver are
/// independent routes, so agreement to 1e-10 checks both; PI stops at ε₀ = 1e-12 and the
/// GARE residual is ~1e-15, so 1e-10 leaves margin for the conditioning of P (~10).
#[test]
fn linear_pi_reaches_gare_solution() {
    let (a, b, d) = vl();
    let q = DMatrix::identity(3, 3);
    let r = mat(1, 1, &[1.0]);
    let k0 = DMatrix::zeros(1, 3);
    let pi =
        linear_policy_iteration(&a, &b, &d, &q, &r, 5.0, &k0, &LinearPiOptions::default()).unwrap();
    assert_eq!(pi.status, PiStatus::Converged);
    let sol = gare(&a, &b, &d, &q, &r, 5.0).unwrap();
    let err = (&pi.p - &sol.p).amax();
    assert!(err <= 1e-10, "max |P_PI - P_GARE| = {err:e}");
    assert!((&pi.k - &sol.k).amax() <= 1e-10);
    assert!((&pi.l - &sol.l).amax() <= 1e-10);
    // Newton on the outer loop: a handful of iterations, not dozens.
    assert!(pi.outer_iterations <= 10, "{}", pi.outer_iterations);
    println!(
        "linear PI problem 2: outer {}, inner {:?}, |P - P_GARE| = {err:e}",
        pi.outer_iterations, pi.inner_iterations
    );
}

/// Single player (D with no columns): Kleinman's iteration to the CARE solution.
#[test]
fn linear_pi_single_player_is_kleinman() {
    let (a, b, _) = vl();
    let q = DMatrix::identity(3, 3);
    let r = mat(1, 1, &[1.0]);
    let d = DMatrix::zeros(3, 0);
    // A stabilizing but poor start.
    let k0 = mat(1, 3, &[0.5, -0.3, 2.0]);
    let pi =
        linear_policy_iteration(&a, &b, &d, &q, &r, 1.0, &k0, &LinearPiOptions::default()).unwrap();
    assert_eq!(pi.status, PiStatus::Converged);
    assert!(pi.inner_iterations.iter().all(|&i| i == 1));
    let sol = care(&a, &b, &q, &r).unwrap();
    assert!((&pi.p - &sol.p).amax() <= 1e-10);
}

/// Unstable open loop: PI from a stabilizing K₀ on a problem whose A is not Hurwitz, with γ
/// well above γ*.
#[test]
fn linear_pi_from_stabilizing_gain_on_unstable_plant() {
    let a = mat(2, 2, &[0.5, 1.0, 0.0, 0.2]);
    let b = mat(2, 1, &[0.0, 1.0]);
    let d = mat(2, 1, &[0.3, 0.1]);
    let q = DMatrix::identity(2, 2);
    let r = mat(1, 1, &[1.0]);
    let gs = gamma_star(&a, &b, &d, &q, &r).unwrap();
    let gamma = 2.0 * gs.gamma;
    // A - BK = [[0.5, 1], [-k1, 0.2 - k2]]: trace 0.7 - k2, det 0.5 (0.2 - k2) + k1.
    // K = [3, 3] gives trace -2.3 and det 1.6, so both eigenvalues are in the left half plane.
    let k0 = mat(1, 2, &[3.0, 3.0]);
    let pi = linear_policy_iteration(&a, &b, &d, &q, &r, gamma, &k0, &LinearPiOptions::default())
        .unwrap();
    assert_eq!(pi.status, PiStatus::Converged);
    let sol = gare(&a, &b, &d, &q, &r, gamma).unwrap();
    assert!((&pi.p - &sol.p).amax() <= 1e-10 * sol.p.amax().max(1.0));
}

#[test]
fn linear_pi_rejects_non_stabilizing_start() {
    let a = mat(2, 2, &[0.5, 1.0, 0.0, 0.2]);
    let b = mat(2, 1, &[0.0, 1.0]);
    let d = mat(2, 1, &[0.3, 0.1]);
    let err = linear_policy_iteration(
        &a,
        &b,
        &d,
        &DMatrix::identity(2, 2),
        &mat(1, 1, &[1.0]),
        5.0,
        &DMatrix::zeros(1, 2),
        &LinearPiOptions::default(),
    )
    .unwrap_err();
    match err {
        PiError::InitialGainNotStabilizing { spectral_abscissa } => {
            assert!((spectral_abscissa - 0.5).abs() < 1e-12)
        }
        e => panic!("unexpected {e}"),
    }
}

/// Below γ* the inner (adversary) loop cannot converge to a stabilizing saddle: the run
/// must not report convergence.
#[test]
fn linear_pi_below_gamma_star_does_not_converge() {
    let (a, b, d) = vl();
    let q = DMatrix::identity(3, 3);
    let r = mat(1, 1, &[1.0]);
    let pi = linear_policy_iteration(
        &a,
        &b,
        &d,
        &q,
        &r,
        2.0,
        &DMatrix::zeros(1, 3),
        &LinearPiOptions::default(),
    )
    .unwrap();
    assert!(
        matches!(pi.status, PiStatus::LostStability { .. }),
        "{:?}",
        pi.status
    );
}

#[test]
fn linear_pi_bad_k0_shape() {
    let (a, b, d) = vl();
    let err = linear_policy_iteration(
        &a,
        &b,
        &d,
        &DMatrix::identity(3, 3),
        &mat(1, 1, &[1.0]),
        5.0,
        &DMatrix::zeros(1, 2),
        &LinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("K0"), "{err}");
}

/// An inner cap of one iteration on a game: the adversary loop cannot converge, and the run
/// must say so (MaxIterations) instead of reporting convergence of a half-evaluated saddle.
#[test]
fn linear_pi_capped_inner_loop_is_not_converged() {
    let (a, b, d) = vl();
    let opts = LinearPiOptions {
        max_inner: 1,
        ..LinearPiOptions::default()
    };
    let pi = linear_policy_iteration(
        &a,
        &b,
        &d,
        &DMatrix::identity(3, 3),
        &mat(1, 1, &[1.0]),
        5.0,
        &DMatrix::zeros(1, 3),
        &opts,
    )
    .unwrap();
    assert!(
        matches!(pi.status, PiStatus::MaxIterations { .. }),
        "{:?}",
        pi.status
    );
}
