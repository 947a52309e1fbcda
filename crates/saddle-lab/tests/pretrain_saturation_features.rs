//! Pre-training with the saturation-scale features (`PretrainConfig::saturation_features`,
//! `saddle pretrain --saturation-features`): what DESIGN.md §13 reports of it, and its
//! critic file.

use saddle_core::basis::{Basis, Stacked};
use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::measure::{held_out_points, value_errors, RolloutGame, RolloutSettings};
use saddle_lab::pretrain::{pretrain, PretrainConfig, StageStatus};
use saddle_quad::dynamics::Plant;

/// With the defaults and no network (`network_from = 2`): the first two stages converge to a
/// last weight change below 1e-6 (2.7e-7 and 3.3e-7 measured), and the growth reaches the
/// 0.0109 box and no further, as DESIGN.md §13 says; but the greedy pair of the reached
/// critic diverges from every one of 100 held-out points at 0.2 % of the envelope, where the
/// GARE critic `eᵀPe` matches its rollouts to 1 % (the check of the rollout itself). The
/// critic file holds the features and gives back the same critic.
#[test]
fn saturation_features_reach_further_with_a_worse_critic() {
    let plant = Plant::bebop2();
    let mut cfg = PretrainConfig::default_for(&plant);
    cfg.saturation_features = true;
    cfg.network_from = 2.0;
    let res = pretrain(&plant, &cfg, &mut |_, _| {}).unwrap();
    let sat = res.saturation.as_ref().expect("features requested");
    assert_eq!(res.weights.len(), 78 + cfg.h2 + 4);
    for r in &res.stages[..2] {
        assert!(r.accepted, "{r:?}");
        assert!(r.last_change.unwrap() < 1e-6, "{r:?}");
    }
    assert!(
        (res.reached_fraction - 0.0109).abs() < 1e-4,
        "reached {}",
        res.reached_fraction
    );
    let rejected = res.stages.last().unwrap();
    assert!(!rejected.accepted);
    assert_eq!(rejected.status, StageStatus::NotStabilizing);

    let qcost = cfg.game.state_cost().unwrap();
    let rcost = cfg.game.input_cost().unwrap();
    let sys = cfg.game.system(&plant);
    let game = RolloutGame {
        system: &sys,
        q: &qcost,
        cost: &rcost,
        gamma: cfg.game.gamma,
        gare_p: res.gare_p.as_slice(),
    };
    let points = held_out_points(&cfg.envelope, 0.002, 100, cfg.seed);
    let s = RolloutSettings::default();
    let critic = Stacked::new(&res.basis, sat).unwrap();
    let deep = value_errors(&game, &critic, &res.weights, &points, &s, &mut |_| {});
    assert_eq!(deep.diverged, 100, "median {}", deep.median);
    let quad = saddle_core::basis::QuadraticBasis::new(12);
    let w_gare = saddle_lab::quad_game::weights(&res.gare_p);
    let gare = value_errors(&game, &quad, w_gare.as_slice(), &points, &s, &mut |_| {});
    assert!(gare.median < 0.01 && gare.diverged == 0, "{}", gare.median);

    let file = CriticFile::from_pretrain(&cfg, &res);
    // serde_json's default parser may return a neighbouring float (the critic file's module
    // docs), so the round trip is checked to one ulp.
    let back = CriticFile::from_json(&file.to_json(), "<test>").unwrap();
    let got = back.saturation_features().unwrap().expect("features kept");
    let ulp = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= 2.3e-16 * x.abs().max(y.abs()))
    };
    assert!(ulp(got.gain(), sat.gain()) && ulp(got.bounds(), sat.bounds()));
    assert!(ulp(back.weights(), &res.weights));
    let mut bad: serde_json::Value = serde_json::from_str(&file.to_json()).unwrap();
    bad["saturation"]["bounds"][2] = (-1.0).into();
    let err = CriticFile::from_json(&bad.to_string(), "<test>")
        .unwrap_err()
        .to_string();
    assert!(err.contains("saturation.bounds[2]"), "{err}");
    // Without the features the basis length is the network's, as in the shipped file.
    let plain = CriticFile::shipped().unwrap();
    assert!(plain.saturation.is_none());
    assert_eq!(plain.weights().len(), plain.basis().unwrap().len());
}

/// Unbounded inputs have no saturation to describe: the features are refused, naming the
/// bound.
#[test]
fn saturation_features_need_finite_bounds() {
    let plant = Plant::bebop2();
    let mut cfg = PretrainConfig::default_for(&plant);
    cfg.saturation_features = true;
    cfg.game.input_bound = [f64::INFINITY; 4];
    let err = pretrain(&plant, &cfg, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("saturation bound"), "{err}");
}
