//! Riccati solvers on the 12-state quadrotor hover linearization (DESIGN.md §2, §4): stiff
//! (torque-to-rate gains ~120), four chains of integrators, the size the learner targets.
//!
//! With an actuator-matched adversary (`D = B`) and `R = r I` the GARE is a CARE in
//! disguise: `S = (1/r - 1/γ²) B B'`, so γ* = √r exactly (at γ <= √r, `S ⪯ 0` and
//! `tr(A - SP) = c·tr(B'PB) >= 0` because `tr A = 0`, so no `P ⪰ 0` stabilizes), and for
//! γ > √r the GARE solution equals the CARE solution with `R_eff = (1/r - 1/γ²)⁻¹ I`.

use nalgebra::DMatrix;
use saddle_lab::riccati::{care, gamma_star, gare, is_hurwitz};

/// `e = [x, y, z, ψ, θ, φ, vx, vy, vz, p, q, r]`, `u = [T, τφ, τθ, τψ]` (NED, ZYX), hover of
/// a 1 kg vehicle with J = diag(0.0082, 0.0082, 0.0149) (DESIGN.md §4).
fn hover() -> (DMatrix<f64>, DMatrix<f64>) {
    let (m, g) = (1.0, 9.81);
    let (jx, jy, jz) = (0.0082, 0.0082, 0.0149);
    let mut a = DMatrix::zeros(12, 12);
    for i in 0..3 {
        a[(i, 6 + i)] = 1.0; // position rates = velocity
    }
    a[(3, 11)] = 1.0; // ψ' = r
    a[(4, 10)] = 1.0; // θ' = q
    a[(5, 9)] = 1.0; // φ' = p
    a[(6, 4)] = -g; // vx' = -g θ
    a[(7, 5)] = g; // vy' = g φ
    let mut b = DMatrix::zeros(12, 4);
    b[(8, 0)] = -1.0 / m; // vz' = -T/m
    b[(9, 1)] = 1.0 / jx;
    b[(10, 2)] = 1.0 / jy;
    b[(11, 3)] = 1.0 / jz;
    (a, b)
}

#[test]
fn hover_care_and_matched_gare() {
    let (a, b) = hover();
    let q = DMatrix::identity(12, 12);
    let r = DMatrix::identity(4, 4);
    let lqr = care(&a, &b, &q, &r).unwrap();
    // Stiff 12-state problem: still rounding-level backward error (1e-12 allows ‖P‖·κ ~ 1e3).
    assert!(lqr.relative_residual < 1e-12, "{}", lqr.relative_residual);
    assert!(is_hurwitz(&lqr.closed_loop));

    let gamma = 4.0;
    let game = gare(&a, &b, &b, &q, &r, gamma).unwrap();
    assert!(game.relative_residual < 1e-12, "{}", game.relative_residual);
    let c = 1.0 - 1.0 / (gamma * gamma);
    let equiv = care(&a, &b, &q, &(DMatrix::identity(4, 4) / c)).unwrap();
    let rel = (&game.p - &equiv.p).amax() / equiv.p.amax();
    // Two solves of the same equation by different S scalings: both at residual ~1e-15,
    // P's condition ~1e3, hence 1e-10 relative.
    assert!(rel < 1e-10, "relative difference {rel:e}");
    println!(
        "hover: CARE residual {:e}, GARE(γ=4) residual {:e}, sign iterations {}/{}, Newton {}/{}",
        lqr.relative_residual,
        game.relative_residual,
        lqr.sign_iterations,
        game.sign_iterations,
        lqr.newton_steps,
        game.newton_steps
    );
}

/// γ* = √r for the matched adversary; the bisection bracket is 1e-7 relative, so |γ* - √r|
/// <= 1e-6 has an order of magnitude of margin for the feasibility test's fuzziness at the
/// boundary.
#[test]
fn hover_matched_gamma_star_is_sqrt_r() {
    let (a, b) = hover();
    let q = DMatrix::identity(12, 12);
    for r in [1.0, 4.0] {
        let g = gamma_star(&a, &b, &b, &q, &(DMatrix::identity(4, 4) * r)).unwrap();
        assert!(
            (g.gamma - r.sqrt()).abs() <= 1e-6,
            "r = {r}: γ* = {}",
            g.gamma
        );
        println!(
            "hover r = {r}: γ* = {} in {} bisection steps",
            g.gamma, g.iterations
        );
    }
}
