//! Pre-training with the saturation-scale features (`PretrainConfig::saturation_features`,
//! `saddle pretrain --saturation-features`) and the stage acceptance by rollouts
//! (`PretrainConfig::acceptance_rollouts`): what DESIGN.md §13 reports of them, and the
//! critic file that records the features.

use saddle_core::basis::Stacked;
use saddle_lab::critic_file::CriticFile;
use saddle_lab::policy_iteration::BellmanForm;
use saddle_lab::pretrain::measure::{
    held_out_points, hessian_error, value_errors, GameCosts, RolloutSettings,
};
use saddle_lab::pretrain::{pretrain, PretrainConfig, PretrainResult, StageStatus};
use saddle_quad::dynamics::Plant;

fn config(plant: &Plant, acceptance_rollouts: usize) -> PretrainConfig {
    let mut cfg = PretrainConfig::default_for(plant);
    // The differential rows at the box points, the configuration the figures below were
    // measured in.
    cfg.bellman = BellmanForm::Pointwise;
    cfg.along_trajectories = None;
    cfg.saturation_features = true;
    cfg.network_from = 2.0;
    cfg.acceptance_rollouts = acceptance_rollouts;
    cfg
}

/// The median relative value error and the diverged count of the critic's greedy pair from
/// 20 held-out points at 0.2 % of the envelope.
fn value_check(plant: &Plant, cfg: &PretrainConfig, res: &PretrainResult) -> (f64, usize) {
    let costs = GameCosts::new(&cfg.game, plant).unwrap();
    let sys = cfg.game.system(plant);
    let game = costs.rollout_game(&sys);
    let points = held_out_points(&cfg.envelope, 0.002, 20, cfg.seed);
    let critic = Stacked::new(&res.basis, res.saturation.as_ref().unwrap()).unwrap();
    let s = RolloutSettings::default();
    let v = value_errors(&game, &critic, &res.weights, &points, &s, &mut |_| {});
    (v.median, v.diverged)
}

/// Without the acceptance rollouts the features let the growth reach the 0.0192 box, with
/// a critic whose greedy pair diverges from every held-out point; with them (the default,
/// 16 per stage) the 0.0192 stage is rejected as `greedy_pair_unstable`, the growth stops
/// at 0.0109 (3x the default basis's 0.0035), and that critic's pair returns from every
/// point. The reach costs accuracy near hover: a median value error of 4.7 % (asserted below
/// 6 %) and a Hessian 29 % from `2P` (asserted below 35 %, against the default basis's
/// 9.6 % in the same configuration). The first two stages converge to a last weight change below 1e-6 either way.
#[test]
fn acceptance_rollouts_reject_the_critic_that_does_not_stabilize() {
    let plant = Plant::bebop2();
    let cfg = config(&plant, 0);
    let res = pretrain(&plant, &cfg, &mut |_, _| {}).unwrap();
    for r in &res.stages[..2] {
        assert!(r.accepted && r.last_change.unwrap() < 1e-6, "{r:?}");
    }
    assert!(
        (res.reached_fraction - 0.0192).abs() < 1e-4,
        "{}",
        res.reached_fraction
    );
    let (_, diverged) = value_check(&plant, &cfg, &res);
    assert_eq!(diverged, 20);

    let cfg = config(&plant, 16);
    let res = pretrain(&plant, &cfg, &mut |_, _| {}).unwrap();
    assert!(
        (res.reached_fraction - 0.0109).abs() < 1e-4,
        "{}",
        res.reached_fraction
    );
    let rejected = res.stages.last().unwrap();
    assert_eq!(rejected.status, StageStatus::GreedyPairUnstable);
    assert!(!rejected.accepted);
    let (median, diverged) = value_check(&plant, &cfg, &res);
    assert_eq!(diverged, 0);
    assert!(median < 0.06, "median {median}");
    let h = hessian_error(&res.basis, &res.weights, res.gare_p.as_slice());
    assert!(h < 0.35, "Hessian error {h}");

    // The file keeps the features and the setting; serde_json's default parser may return a
    // neighbouring float (the critic file's module docs), so values are compared to one ulp.
    let file = CriticFile::from_pretrain(&cfg, &res, None);
    let back = CriticFile::from_json(&file.to_json(), "<test>").unwrap();
    let sat = res.saturation.as_ref().unwrap();
    let got = back.saturation_features().unwrap().expect("features kept");
    let ulp = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= 2.3e-16 * x.abs().max(y.abs()))
    };
    assert!(ulp(got.gain(), sat.gain()) && ulp(got.bounds(), sat.bounds()));
    assert!(ulp(back.weights(), &res.weights));
    assert_eq!(back.training.acceptance_rollouts, 16);
    let mut bad: serde_json::Value = serde_json::from_str(&file.to_json()).unwrap();
    bad["saturation"]["bounds"][2] = (-1.0).into();
    let err = CriticFile::from_json(&bad.to_string(), "<test>")
        .unwrap_err()
        .to_string();
    assert!(err.contains("saturation.bounds[2]"), "{err}");
    // Without the features the basis length is the network's, as in the shipped file.
    let plain = CriticFile::shipped().unwrap();
    assert!(plain.saturation.is_none());
    assert_eq!(
        plain.weights().len(),
        saddle_core::basis::Basis::len(&plain.basis().unwrap())
    );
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
