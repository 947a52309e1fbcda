//! The linear bound on the Bebop 2 hover game against an independent computation: the
//! linearised LQR and H∞(γ = 4) loops have H∞ norms 1.50 and 1.47 from the actuator-matched
//! adversary to z = [e; u], both peaking near 0.82 rad/s (computed outside this project), and
//! the game's guarantee: every H∞ loop designed at γ > γ* = 1 has a norm below its γ.

use nalgebra::DMatrix;
use saddle_lab::attack::{hinf_norm, state_feedback_loop};
use saddle_lab::baselines::{hinf_solution, hover_ab, lqr_solution, GainOptions};
use saddle_quad::dynamics::Plant;

fn norm_of(k: &DMatrix<f64>) -> saddle_lab::attack::HinfNorm {
    let plant = Plant::bebop2();
    let (a, b) = hover_ab(&plant, core::f64::consts::FRAC_PI_8);
    let (acl, d, c) = state_feedback_loop(&a, &b, &b, k, &[1.0; 12], &[1.0; 4]);
    hinf_norm(&acl, &d, &c).unwrap()
}

#[test]
fn lqr_and_hinf_hover_loops_match_the_independent_values() {
    let plant = Plant::bebop2();
    let opts = GainOptions::paper();
    let lqr = norm_of(&lqr_solution(&plant, &opts).unwrap().k);
    let hinf = norm_of(&hinf_solution(&plant, &opts).unwrap().k);
    println!("lqr {lqr:?}\nhinf {hinf:?}");
    // The independent values are quoted to two decimals: 0.005 is their rounding.
    assert!((lqr.gain - 1.50).abs() <= 0.005, "{}", lqr.gain);
    assert!((hinf.gain - 1.47).abs() <= 0.005, "{}", hinf.gain);
    // "Near 0.82 rad/s": within 5 % (the peak is flat, its location is less sharp).
    for h in [&lqr, &hinf] {
        assert!((h.frequency - 0.82).abs() < 0.05 * 0.82, "{}", h.frequency);
    }
}

#[test]
fn hinf_designs_attenuate_below_their_gamma() {
    let plant = Plant::bebop2();
    for gamma in [1.05, 1.2, 1.5, 2.0, 4.0] {
        let opts = GainOptions {
            gamma,
            ..GainOptions::paper()
        };
        let sol = hinf_solution(&plant, &opts).unwrap();
        let h = norm_of(&sol.k);
        assert!(h.gain < gamma, "γ = {gamma}: {}", h.gain);
        // γ* = sqrt(r) = 1 on the matched hover game (DESIGN.md §5): nothing attenuates below.
        assert!(h.gain >= 1.0 - 1e-6, "{}", h.gain);
    }
}
