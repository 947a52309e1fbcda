//! Samples along the closed loop (`PretrainConfig::along_trajectories`): the flow they are
//! drawn from against the linearised closed loop, and what they change in the growth.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use saddle_core::basis::QuadraticBasis;
use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::measure::{flow, GameCosts};
use saddle_lab::pretrain::{pretrain, PretrainConfig};
use saddle_quad::dynamics::Plant;

/// Near the reference the greedy pair of the GARE critic is the linear closed loop
/// `ė = (A - BK + DL) e`, so the flow from `e₀` (1e-6 of the envelope) over 1 s is
/// `exp((A - BK + DL) t) e₀`. Tolerance 1e-5 relative (4.5e-7 to 7.6e-7 measured): the error system's nonlinearity is
/// `O(|e|)` relative (1e-6 here) and RK4 at 0.5 ms is far below it on the fastest pole
/// (-257 s⁻¹, `hλ` = 0.13); the adversary's box does not bind at this size.
#[test]
fn the_flow_of_the_gare_pair_is_the_linear_closed_loop_near_hover() {
    let plant = Plant::bebop2();
    let cfg = PretrainConfig::default_for(&plant);
    let costs = GameCosts::new(&cfg.game, &plant).unwrap();
    let hover = &costs.hover;
    let sys = cfg.game.system(&plant);
    let game = costs.rollout_game(&sys);
    let quad = QuadraticBasis::new(12);
    let p = hover.p();
    let g2 = cfg.game.gamma * cfg.game.gamma;
    let r_inv = hover.r.clone().try_inverse().unwrap();
    let closed: DMatrix<f64> = &hover.a - &hover.b * (&r_inv * hover.b.transpose() * p)
        + &hover.d * (hover.d.transpose() * p / g2);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for _ in 0..3 {
        let e0 = cfg.envelope.sample(1e-6, &mut rng);
        let (e1, max_tilt) = flow(&game, &quad, hover.critic.as_slice(), &e0, 1.0, 5e-4).unwrap();
        let expected = (closed.clone() * 1.0).exp() * DVector::from_column_slice(&e0);
        let got = DVector::from_column_slice(&e1);
        let err = (&got - &expected).norm() / expected.norm();
        println!("flow against exp: relative error {err:e}");
        assert!(err < 1e-5, "relative error {err}");
        assert!(max_tilt >= e0[4].abs().max(e0[5].abs()));
    }
    let (e, tilt) = flow(&game, &quad, hover.critic.as_slice(), &[0.0; 12], 0.0, 5e-4).unwrap();
    assert_eq!((e, tilt), ([0.0; 12], 0.0));
}

/// With the differential rows and the quadratic terms alone (no network), samples along the
/// closed loop take the growth past the torque bounds' onset (0.91 % of the envelope): to the
/// 1.09 % box, against 0.35 % from the box points. The first stage is the same either way (it has no previous
/// critic to fly), the later ones are not, the file records the setting, and a bad one is
/// refused, naming it.
#[test]
fn samples_along_the_closed_loop_reach_past_the_saturation_onset() {
    let plant = Plant::bebop2();
    let mut cfg = PretrainConfig::default_for(&plant);
    cfg.bellman = saddle_lab::policy_iteration::BellmanForm::Pointwise;
    cfg.along_trajectories = None;
    cfg.network_from = 2.0;
    let boxed = pretrain(&plant, &cfg, &mut |_, _| {}).unwrap();
    cfg.along_trajectories = Some(2.0);
    let along = pretrain(&plant, &cfg, &mut |_, _| {}).unwrap();
    assert!(
        (boxed.reached_fraction - 0.0035).abs() < 1e-4,
        "{:?}",
        boxed.stages
    );
    assert!(
        (along.reached_fraction - 0.0109).abs() < 1e-4,
        "{:?}",
        along.stages
    );
    assert_eq!(boxed.stages[0], along.stages[0]);
    assert_ne!(boxed.stages[1], along.stages[1]);

    let file = CriticFile::from_pretrain(&cfg, &along, None);
    assert_eq!(file.training.along_trajectories, Some(2.0));
    for bad in [0.0, -1.0, f64::INFINITY] {
        cfg.along_trajectories = Some(bad);
        let err = pretrain(&plant, &cfg, &mut |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(err.contains("along_trajectories"), "{bad}: {err}");
    }
}
