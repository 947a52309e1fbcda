//! The learned controller's learner on the error system held at hover (ψ_d = π/8): its
//! fixed point is the hover GARE up to the fit error of the quadratic critic on the
//! nonlinear error system over the off-trajectory box, and that error shrinks with the box.
//!
//! Policy iteration is run to its fixed point directly (`W ← W_ls`, 25 LS targets; from the
//! CARE(10 R) warm start Newton's method settles in < 10): this isolates what the learner
//! converges *to* from how the mission flies.

use saddle_core::learner::OnlineLearner;
use saddle_core::math::Vector3;
use saddle_lab::quad_game::{HoverGame, WarmStart};
use saddle_quad::controllers::learned::{LearnedGame, LearnedSettings, SAMPLE_BOX};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Hover;

fn fixed_point_error(box_scale: f64) -> f64 {
    let plant = Plant::bebop2();
    let game = HoverGame::paper(&plant).unwrap();
    let w0 = game.warm_start(WarmStart::CareScaledR(10.0)).unwrap();
    let mut s = LearnedSettings::policy_iteration(w0.as_slice().to_vec(), 0.0);
    s.learner.stack.off_trajectory.as_mut().unwrap().half_width =
        SAMPLE_BOX.iter().map(|b| b * box_scale).collect();
    let lg = LearnedGame::new(plant, &s).unwrap();
    let v = *plant.vehicle();
    let params = FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&v.drag)
        .unwrap();
    let hover = Hover::new(Vector3::new(0.0, 0.0, -24.0), core::f64::consts::FRAC_PI_8).unwrap();
    let ff = FeedForward::new(hover, params);
    lg.error_system().set_desired(&ff.desired(0.0).unwrap());
    let mut l = OnlineLearner::new(lg.problem(), s.learner.clone()).unwrap();
    let mut y = l.initial_state(&[0.0; 12]).unwrap();
    let lay = l.layout();
    let initial = game.critic_rel_error(lay.split(y.as_slice()).wc);
    let mut prev = f64::INFINITY;
    for _ in 0..25 {
        l.update_targets(0.0, y.as_slice());
        let t = l.ls_target().to_vec();
        prev = game.critic_rel_error(&t);
        lay.split_mut(y.as_mut_slice()).wc.copy_from_slice(&t);
    }
    // Settled: one more Newton step moves the weights by far less than the error left.
    l.update_targets(0.0, y.as_slice());
    let step = saddle_lab::quad_game::rel_error(l.ls_target(), lay.split(y.as_slice()).wc);
    eprintln!(
        "box x{box_scale}: critic rel error vs hover GARE {initial:.4} -> {prev:.3e} (last Newton step {step:.1e})"
    );
    assert!(step < 1e-6, "not settled: {step:e}");
    prev
}

/// Box of DESIGN.md §4 (`SAMPLE_BOX`): within 5 % (measured 1.6 %); a tenfold smaller box:
/// within 0.5 % (measured 0.17 %), and at most 0.3 of the larger box's error. The fit error
/// is first order in the box: with random (not symmetric) samples the cubic part of the
/// Bellman residual (attitude nonlinearities, `f = Ae + O(e²)`) does not cancel in the
/// normal equations.
#[test]
fn learner_fixed_point_is_the_hover_gare_up_to_the_fit_error() {
    let e1 = fixed_point_error(1.0);
    let e01 = fixed_point_error(0.1);
    assert!(e1 < 0.05, "{e1}");
    assert!(e01 < 5e-3, "{e01}");
    assert!(e01 < 0.3 * e1, "{e01} vs {e1}");
}
