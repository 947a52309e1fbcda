//! The quadrotor's hover-linearization game (Section VI: Bebop 2, ψ_d = π/8, Q = I₁₂,
//! R = I₄, γ = 4): GARE solution, γ*, the 78 critic weights, and warm starts that are
//! stabilizing but not the answer.

use nalgebra::DVector;
use saddle_core::basis::{Basis, QuadraticBasis};
use saddle_core::check::{FieldError, Problem};
use saddle_lab::quad_game::{rel_error, GameSettings, HoverGame, QuadGameError, WarmStart};
use saddle_lab::riccati::{gare, is_hurwitz};
use saddle_quad::dynamics::Plant;
use saddle_quad::error_system::AdversaryMap;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;

fn games() -> Vec<HoverGame> {
    let plant = Plant::bebop2();
    [AdversaryMap::Matched, AdversaryMap::ForceTorque]
        .into_iter()
        .map(|adversary| {
            HoverGame::new(
                &plant,
                GameSettings {
                    adversary,
                    ..GameSettings::default()
                },
            )
            .unwrap()
        })
        .collect()
}

/// The GARE solution is exact to rounding (relative residual 1e-12: the solver's backward
/// error on this stiff problem, riccati_hover.rs) and the saddle-point closed loop
/// `A - BK + DL` is Hurwitz.
#[test]
fn gare_solution_and_gamma_star() {
    for g in games() {
        let sol = &g.solution;
        assert!(sol.relative_residual < 1e-12, "{}", sol.relative_residual);
        assert!(is_hurwitz(&sol.closed_loop));
        assert_eq!(g.d.ncols(), g.settings.adversary.channels());
        // γ = 4 is above γ*; γ* is a real boundary: 1 % below it the GARE has no solution.
        assert!(g.gamma_star < g.settings.gamma, "γ* = {}", g.gamma_star);
        let below = gare(&g.a, &g.b, &g.d, &g.q, &g.r, 0.99 * g.gamma_star);
        assert!(below.is_err(), "GARE solvable below γ* = {}", g.gamma_star);
        assert!(gare(&g.a, &g.b, &g.d, &g.q, &g.r, 1.01 * g.gamma_star).is_ok());
        eprintln!(
            "{:?}: γ* = {:.6}, GARE residual {:.1e}, ‖W*‖ = {:.3}, slowest closed-loop mode {:.3}",
            g.settings.adversary,
            g.gamma_star,
            sol.relative_residual,
            g.critic.norm(),
            sol.closed_loop_eigenvalues
                .iter()
                .map(|l| l.re)
                .fold(f64::NEG_INFINITY, f64::max)
        );
    }
}

/// The 78 weights represent `V = eᵀPe` exactly: `Wᵀφ(e) = eᵀPe` to rounding (1e-12
/// relative: 78 products of size ‖P‖|e|²).
#[test]
fn critic_weights_are_the_quadratic_form() {
    let g = &games()[0];
    assert_eq!(g.critic.len(), 78);
    let basis = QuadraticBasis::new(12);
    let mut phi = vec![0.0; 78];
    for k in 0..20 {
        let e = DVector::from_fn(12, |i, _| ((i * 7 + k * 3) as f64 * 0.37).sin());
        basis.eval(e.as_slice(), &mut phi);
        let v: f64 = g.critic.iter().zip(&phi).map(|(w, p)| w * p).sum();
        let v_ref = (e.transpose() * g.p() * &e)[(0, 0)];
        assert!(
            (v - v_ref).abs() <= 1e-12 * v_ref.abs().max(1.0),
            "{v} vs {v_ref}"
        );
    }
}

/// The warm starts are stabilizing for the game (the greedy pair of `P₀` gives a Hurwitz
/// `A - S P₀`) and are not the answer. The CARE with `R` ×10 is at least 10 % off (35 %
/// measured, matched); the CARE without adversary is only 0.5 % off at γ = 4 (a weak
/// adversary: for the matched map the GARE is the CARE with `R/(1 - γ⁻²)`, 6.7 % larger), so
/// it is no test of learning and only checked to differ (> 1e-3).
#[test]
fn warm_starts_stabilize_but_are_not_the_answer() {
    for g in games() {
        let gamma2 = g.settings.gamma * g.settings.gamma;
        let s = &g.b * g.r.clone().try_inverse().unwrap() * g.b.transpose()
            - &g.d * g.d.transpose() / gamma2;
        for kind in [WarmStart::CareScaledR(10.0), WarmStart::CareNoAdversary] {
            let w0 = g.warm_start(kind).unwrap();
            let p0 = QuadraticBasis::new(12)
                .p_from_weights(w0.as_slice())
                .unwrap();
            let err = g.critic_rel_error(w0.as_slice());
            eprintln!(
                "{:?} {kind:?}: critic rel error {err:.4}",
                g.settings.adversary
            );
            let min = match kind {
                WarmStart::CareScaledR(_) => 0.1,
                WarmStart::CareNoAdversary => 1e-3,
            };
            assert!(err > min, "{kind:?} is too close to the answer: {err}");
            assert!(is_hurwitz(&(&g.a - &s * &p0)), "{kind:?} not stabilizing");
        }
    }
    assert!(matches!(
        games()[0].warm_start(WarmStart::CareScaledR(0.0)),
        Err(QuadGameError::Field(FieldError { ref field, problem: Problem::NotPositive(_) }))
            if field == "warm start R factor"
    ));
}

/// Bad settings are typed errors naming the field.
#[test]
fn bad_settings_are_errors() {
    let plant = Plant::bebop2();
    let bad = HoverGame::new(
        &plant,
        GameSettings {
            gamma: -1.0,
            ..GameSettings::default()
        },
    );
    assert!(matches!(
        bad,
        Err(QuadGameError::Field(FieldError { ref field, .. })) if field == "gamma"
    ));
    let nan_yaw = HoverGame::new(
        &plant,
        GameSettings {
            yaw: f64::NAN,
            ..GameSettings::default()
        },
    );
    assert_eq!(
        nan_yaw.unwrap_err().to_string(),
        "hover game field `yaw`: must be finite, got NaN"
    );
    // Below γ*: no stabilizing solution, reported as a Riccati error.
    let g = HoverGame::paper(&plant).unwrap();
    let low = HoverGame::new(
        &plant,
        GameSettings {
            gamma: 0.5 * g.gamma_star,
            ..GameSettings::default()
        },
    );
    assert!(matches!(low, Err(QuadGameError::Riccati { .. })));
}

/// The paper's circle is close to hover: the game linearized at points of the circle
/// (velocity 0.5 m/s, tilt 0.29°, quadratic drag at that speed) has critic weights within
/// 5 % of the hover weights, so the hover GARE is a fair target for the learned critic.
/// The measured difference is printed (the mission test compares the learner with both).
#[test]
fn circle_games_are_close_to_hover() {
    let plant = Plant::bebop2();
    let v = *plant.vehicle();
    let params = FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&v.drag)
        .unwrap();
    let ff = FeedForward::new(Circle::paper(), params);
    let hover = HoverGame::paper(&plant).unwrap();
    for t in [0.0, 10.0, 30.0] {
        let d = ff.desired(t).unwrap();
        let at = HoverGame::at_point(&plant, &d.x, &d.u, GameSettings::default()).unwrap();
        let err = rel_error(at.critic.as_slice(), hover.critic.as_slice());
        eprintln!("circle t = {t}: critic differs from hover by {err:.4}");
        assert!(err < 0.05, "{err}");
    }
}

/// The LQR gain designed in scaled inputs (`saddle_quad::input_scale`) is the physical LQR
/// with `R_SI = S⁻¹ R S⁻¹`: the same problem written two ways, solved independently. The
/// tolerance, 1e-8 of the largest gain, is far above the CARE solver's relative residual
/// (about 1e-13 on the hover game) and far below any difference a wrong scaling makes
/// (the Crazyflie's scales are 0.003-0.06).
#[test]
fn lqr_in_scaled_inputs_is_the_physical_lqr_with_scaled_r() {
    use saddle_lab::baselines::{lqr_gain, GainOptions};
    use saddle_quad::input_scale::InputScale;
    let plant = Plant::new(
        saddle_quad::vehicle::Vehicle::crazyflie(),
        Default::default(),
    )
    .unwrap();
    let scale = InputScale::of_vehicle(plant.vehicle());
    let scaled = lqr_gain(
        &plant,
        &GainOptions {
            input_scale: scale,
            ..GainOptions::paper()
        },
    )
    .unwrap();
    let r_si = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        4,
        scale.0.iter().map(|s| 1.0 / (s * s)),
    ));
    let physical = lqr_gain(
        &plant,
        &GainOptions {
            r: r_si,
            ..GainOptions::paper()
        },
    )
    .unwrap();
    let top = physical.amax();
    assert!(
        (scaled - physical).amax() <= 1e-8 * top,
        "{}",
        (scaled - physical).amax() / top
    );
}
