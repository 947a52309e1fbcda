//! The SE(3) baseline keeps the mission's 40° tilt limit (DESIGN.md §3) under the adversary of
//! the baselines study (`saddle paper`, run `cmp_se3`): the hover-GARE worst case
//! `u_a = γ⁻² Dᵀ P e`, actuator-matched, norm-bounded by [`SimBackend::gare_adversary_bound`],
//! on the paper's circle from the paper's start (origin, at rest, 24 m below the circle).
//!
//! Why: without its thrust floor the controller braked the climb with zero collective thrust
//! while `b3_d` sat on its 36° cap, the adversary's torques met rotors that could not push back,
//! and the vehicle reached 47.7° at t = 2.13 s (se3.rs module docs). The limit is a hard bound,
//! so no tolerance: the plant's tilt at every logged sample must be at most 40°.

use saddle_lab::baselines::{build, BaselineKind, GainOptions};
use saddle_lab::paper::{PaperConfig, SimBackend};
use saddle_lab::perturb::AdversaryKind;
use saddle_lab::quad_game::{GameSettings, HoverGame};
use saddle_lab::sim::{Sim, SimConfig, SimStatus};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;

#[test]
fn se3_respects_the_tilt_limit_under_the_bounded_worst_case_adversary() {
    let cfg = PaperConfig::default();
    let plant = Plant::bebop2();
    let settings = GameSettings {
        gamma: cfg.gamma,
        ..Default::default()
    };
    let game = HoverGame::new(&plant, settings).unwrap();
    let p = game.p();
    let v = plant.vehicle();
    let params = FlatnessParams::from_vehicle(v, DEFAULT_MAX_TILT)
        .and_then(|p| p.with_drag(&v.drag))
        .unwrap();
    let mut sc = SimConfig {
        // The tilt peaks while the climb from the start is braked (measured: t ≈ 2.1 s, with a
        // second, smaller swing near 3.5 s when the altitude overshoots); 10 s covers both and
        // the settling onto the circle, and keeps the debug build fast.
        duration: 10.0,
        seed: cfg.seed,
        metrics_window: 5.0,
        ..SimConfig::default()
    };
    sc.cost.gamma = cfg.gamma;
    sc.perturb.adversary = AdversaryKind::WorstCaseGare {
        p: (0..12)
            .map(|i| (0..12).map(|j| p[(i, j)]).collect())
            .collect(),
        gamma: cfg.gamma,
    };
    sc.perturb.max_norm = Some(SimBackend::new(&cfg).unwrap().gare_adversary_bound());
    let sim = Sim::new(plant, FeedForward::new(Circle::paper(), params), sc).unwrap();
    let opts = GainOptions {
        gamma: cfg.gamma,
        ..GainOptions::paper()
    };
    let mut ctl = build(BaselineKind::Se3, &plant, &opts).unwrap();
    let r = sim.run(&mut ctl);
    let peak = r
        .log
        .rows
        .iter()
        .max_by(|a, b| a.tilt.total_cmp(&b.tilt))
        .unwrap();
    println!(
        "se3 under the bounded GARE adversary: max tilt {:.2} deg at t = {:.3} s (u = {:?}, u_a = {:?})",
        r.stats.max_tilt.to_degrees(),
        peak.t,
        peak.u,
        peak.u_a,
    );
    assert!(matches!(r.status, SimStatus::Completed), "{:?}", r.status);
    // The adversary must be active at the peak, or the test would not exercise it.
    assert!(peak.u_a.iter().any(|x| x.abs() > 0.1), "{:?}", peak.u_a);
    assert!(
        r.stats.max_tilt <= DEFAULT_MAX_TILT,
        "max tilt {} deg",
        r.stats.max_tilt.to_degrees()
    );
}
