//! Where the pre-training game's saturation begins (`pretrain::measure::saturation_onset`),
//! the figures DESIGN.md §13 quotes for the default configuration.

use saddle_lab::pretrain::measure::saturation_onset;
use saddle_lab::pretrain::PretrainConfig;
use saddle_quad::dynamics::Plant;

/// At the worst corner of the box of fraction `F_j`, the linear policy `-R⁻¹BᵀP e`, formed
/// here from `B`, `R` and `P` rather than the solver's gain, asks for exactly the bound `ū_j`
/// (1e-9 relative: the solver's gain and this product round differently). On the default
/// configuration (the rotors' authority about hover) roll and pitch saturate first, at
/// 0.91 % of the envelope (0.0091 to 2 digits, as DESIGN.md §13 says), yaw at 1.23 % and
/// thrust at 14.8 %.
#[test]
fn gare_policy_meets_the_bounds_where_documented() {
    let plant = Plant::bebop2();
    let cfg = PretrainConfig::default_for(&plant);
    let hover = cfg.game.hover_game(&plant).unwrap();
    let onset = saturation_onset(&hover, &cfg.game.input_bound, &cfg.envelope);
    let k = hover.r.clone().try_inverse().unwrap() * hover.b.transpose() * hover.p();
    let hw = cfg.envelope.half_widths();
    for (j, f) in onset.iter().enumerate() {
        let corner: Vec<f64> = (0..12).map(|i| f * hw[i] * k[(j, i)].signum()).collect();
        let u: f64 = (0..12).map(|i| k[(j, i)] * corner[i]).sum();
        let bound = cfg.game.input_bound[j];
        assert!(
            ((u - bound) / bound).abs() < 1e-9,
            "channel {j}: {u} at the corner, bound {bound}"
        );
    }
    let round = |x: f64, digits: i32| (x * 10f64.powi(digits)).round() / 10f64.powi(digits);
    assert_eq!(round(onset[1], 4), 0.0091, "roll torque {}", onset[1]);
    assert_eq!(round(onset[2], 4), 0.0091, "pitch torque {}", onset[2]);
    assert_eq!(round(onset[3], 4), 0.0123, "yaw torque {}", onset[3]);
    assert_eq!(round(onset[0], 3), 0.148, "thrust {}", onset[0]);
}
