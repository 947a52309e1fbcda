//! The learned controller flies the paper's mission (Section VI) through the simulation
//! loop: Bebop 2, drag on, circle of radius 5 m at 24 m, start at the origin at rest, its
//! adversary model applied throughout, exploration during the first 10 s. A short flight
//! runs in `cargo test`; the 60 s
//! measurement and the paper-literal configuration are `#[ignore]`d (run with
//! `cargo test --release -p saddle-lab --test quad_game_mission -- --ignored --nocapture`).

mod common;

use common::mission::{fly, Mission, MissionReport};
use saddle_lab::quad_game::{HoverGame, WarmStart};
use saddle_quad::controllers::learned::{LearnedController, LearnedGame, LearnedSettings};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;

/// The paper's circle with the Bebop 2's feed-forward, drag compensated.
fn paper_feed_forward(plant: &Plant) -> FeedForward<Circle> {
    let v = *plant.vehicle();
    let params = FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&v.drag)
        .unwrap();
    FeedForward::new(Circle::paper(), params)
}

/// The default settings on the force/torque game, warm-started from its CARE(10 R).
fn force_torque_settings() -> LearnedSettings {
    let map = saddle_quad::error_system::AdversaryMap::ForceTorque;
    let gs = saddle_lab::quad_game::GameSettings {
        adversary: map,
        ..Default::default()
    };
    let game = HoverGame::new(&Plant::bebop2(), gs).unwrap();
    let w0 = game.warm_start(WarmStart::CareScaledR(10.0)).unwrap();
    let mut settings = LearnedSettings::policy_iteration(w0.as_slice().to_vec(), 0.0);
    settings.adversary = map;
    settings
}

fn mission(settings: LearnedSettings, mission: Mission) -> MissionReport {
    let plant = Plant::bebop2();
    let ff = paper_feed_forward(&plant);
    let gs = saddle_lab::quad_game::GameSettings {
        adversary: settings.adversary,
        ..Default::default()
    };
    let game = HoverGame::new(&plant, gs).unwrap();
    let lg = LearnedGame::new(plant, &settings).unwrap();
    let mut ctl = LearnedController::new(&lg, settings).unwrap();
    let rep = fly(&plant, &ff, &mut ctl, &game, gs.adversary, &mission);
    // The game linearized where the vehicle ended (a point of the circle): the learner
    // learns the game about the current reference point, which differs from hover by ~1.5 %.
    let d = ff.desired(rep.t_end).unwrap();
    let here = HoverGame::at_point(&plant, &d.x, &d.u, gs).unwrap();
    eprintln!(
        "critic rel err vs the GARE linearized at the final reference point: {:.3e}",
        here.critic_rel_error(ctl.weights())
    );
    eprintln!(
        "status {:?} t_end {:.2} s, max |θ| {:.2}°, max |φ| {:.2}°, RMS pos err (last {} s) {:.3e} m, final {:.3e} m",
        rep.result.status, rep.t_end, rep.max_pitch_deg, rep.max_roll_deg, mission.rms_window,
        rep.rms_position_error, rep.final_position_error
    );
    eprintln!(
        "critic rel err vs GARE: initial {:.4}, final {:.3e}; learning {:?}; stack {:?}; max|u_o| {:?}",
        rep.critic_rel_error_vs_gare_initial,
        rep.critic_rel_error_vs_gare_final,
        rep.learning,
        rep.stack,
        rep.max_abs_uo,
    );
    let trace: Vec<String> = rep
        .critic_trace
        .iter()
        .map(|(t, e)| format!("{t:.0}:{e:.2e}"))
        .collect();
    eprintln!("critic trace {}", trace.join(" "));
    rep
}

fn warm() -> Vec<f64> {
    let game = HoverGame::paper(&Plant::bebop2()).unwrap();
    game.warm_start(WarmStart::CareScaledR(10.0))
        .unwrap()
        .as_slice()
        .to_vec()
}

#[test]
fn short_mission_learns_and_respects_tilt() {
    let settings = LearnedSettings::policy_iteration(warm(), 0.0);
    let rep = mission(
        settings,
        Mission {
            duration: 12.0,
            rms_window: 2.0,
            ..Mission::default()
        },
    );
    assert!(rep.completed(), "{:?}", rep.result.status);
    assert!(rep.max_pitch_deg < 40.0 && rep.max_roll_deg < 40.0);
    assert!(rep.critic_rel_error_vs_gare_final < 0.05);
}

/// The 60 s measurement (Section VI): the default learned controller does not diverge, never
/// exceeds 40° tilt, and ends with its critic within 5 % of the hover GARE weights. The RMS
/// position error over the last 30 s is printed (the report quotes it).
#[test]
#[ignore = "60 s mission, ~20 s in the dev profile; run with --ignored --nocapture"]
fn full_mission_sixty_seconds() {
    let settings = LearnedSettings::policy_iteration(warm(), 0.0);
    let rep = mission(settings, Mission::default());
    assert!(rep.completed(), "{:?}", rep.result.status);
    assert!(rep.max_pitch_deg < 40.0 && rep.max_roll_deg < 40.0);
    assert!(rep.critic_rel_error_vs_gare_final < 0.05);
}

/// Learning, then frozen at 20 s: the frozen policy keeps flying (attenuation experiments
/// freeze the weights) and the weights stop moving.
#[test]
#[ignore = "40 s mission; run with --ignored --nocapture"]
fn frozen_after_twenty_seconds() {
    let settings = LearnedSettings::policy_iteration(warm(), 0.0);
    let rep = mission(
        settings,
        Mission {
            duration: 40.0,
            rms_window: 20.0,
            freeze_at: Some(20.0),
            ..Mission::default()
        },
    );
    assert!(rep.completed(), "{:?}", rep.result.status);
    let after: Vec<f64> = rep
        .critic_trace
        .iter()
        .filter(|(t, _)| *t > 20.5)
        .map(|(_, e)| *e)
        .collect();
    assert!(
        after.windows(2).all(|w| w[0] == w[1]),
        "weights moved after freeze"
    );
}

/// The paper-literal configuration (laws (35)/(41)/(47), recorded replay, U[0,1] weights,
/// α = 10): reported, not asserted to succeed (DESIGN.md §4 predicts divergence).
#[test]
#[ignore = "reports what the paper-literal configuration does; run with --ignored --nocapture"]
fn paper_literal_configuration() {
    let rep = mission(
        LearnedSettings::paper(),
        Mission {
            duration: 20.0,
            rms_window: 5.0,
            ..Mission::default()
        },
    );
    eprintln!("paper-literal: {:?}", rep.result.status);
}

/// The force/torque adversary map (6 channels) on the same mission.
#[test]
#[ignore = "20 s mission; run with --ignored --nocapture"]
fn force_torque_adversary_mission() {
    let rep = mission(
        force_torque_settings(),
        Mission {
            duration: 20.0,
            rms_window: 5.0,
            ..Mission::default()
        },
    );
    assert!(rep.completed(), "{:?}", rep.result.status);
    assert!(rep.max_pitch_deg < 40.0 && rep.max_roll_deg < 40.0);
    assert!(rep.critic_rel_error_vs_gare_final < 0.05);
}

/// Value iteration from a zero critic (no warm start): reported with its figures.
#[test]
#[ignore = "20 s mission with value iteration (slow in the dev profile); run with --ignored --nocapture"]
fn value_iteration_from_zero() {
    let rep = mission(
        LearnedSettings::value_iteration(),
        Mission {
            duration: 20.0,
            rms_window: 5.0,
            ..Mission::default()
        },
    );
    eprintln!("value iteration from zero: {:?}", rep.result.status);
}

/// `reset` returns to the construction state (same seed: same initial weights and stack),
/// and bad settings are typed errors naming the field.
#[test]
fn reset_and_bad_settings() {
    use saddle_quad::control::{ControlInput, Controller};
    let plant = Plant::bebop2();
    let ff = paper_feed_forward(&plant);
    let settings = LearnedSettings::policy_iteration(warm(), 0.1);
    let lg = LearnedGame::new(plant, &settings).unwrap();
    let mut ctl = LearnedController::new(&lg, settings.clone()).unwrap();
    let w0 = ctl.initial_weights().to_vec();
    let stack0 = ctl.stack_diagnostics();
    let s = saddle_quad::dynamics::state::rigid(&plant.hover_state(&Default::default(), 0.0));
    for k in 0..100 {
        let t = k as f64 * 2e-3;
        let d = ff.desired(t).unwrap();
        let out = ctl.control(&ControlInput {
            t,
            dt: 2e-3,
            measured: &s,
            desired: &d,
        });
        assert!(out.u.iter().all(|x| x.is_finite()));
        assert!(out.adversary.is_some() && out.value.is_some());
        // u = u_d + u_o: one rounding of the addition (1e-12 relative to |u| <= ~20).
        assert!((out.u - d.u - out.u_o).amax() < 1e-12 * out.u.amax().max(1.0));
    }
    assert_ne!(ctl.weights(), &w0[..], "weights did not move");
    ctl.reset();
    assert_eq!(ctl.weights(), &w0[..]);
    // Same points; σ_min differs slightly because the selection vectors ρ/(1+ρᵀρ) are
    // evaluated at the reference point in force (hover at construction, the circle now).
    let st = ctl.stack_diagnostics();
    assert_eq!(
        (st.len, st.rank, st.trajectory_offered),
        (stack0.len, stack0.rank, 0)
    );

    let mut bad = settings.clone();
    bad.gamma = 0.0;
    assert!(matches!(
        LearnedGame::new(plant, &bad),
        Err(saddle_quad::controllers::learned::LearnedError::Setting(ref e)) if e.field == "gamma"
    ));
    let mut bad = settings;
    bad.learner.alpha = -1.0;
    assert!(matches!(
        LearnedController::new(&lg, bad),
        Err(saddle_quad::controllers::learned::LearnedError::Config(_))
    ));
}

/// The 60 s mission with an exogenous constant disturbance on top of the learned adversary
/// (a 0.3 m/s² push north-east and 1e-3 N m roll/pitch torques): the learned adversary alone
/// vanishes at `e = 0`, so without it the tracking error converges to rounding. The default
/// controller has no integral action: a steady offset remains, measured here (the
/// `integral` option removes it: `integral_action.rs`).
#[test]
#[ignore = "60 s mission; run with --ignored --nocapture"]
fn sixty_seconds_with_constant_disturbance() {
    let settings = LearnedSettings::policy_iteration(warm(), 0.0);
    let rep = mission(
        settings,
        Mission {
            disturbance: Some(saddle_lab::perturb::ConstantDisturbance {
                accel: [0.3, 0.3, 0.0],
                torque: [1e-3, 1e-3, 0.0],
            }),
            ..Mission::default()
        },
    );
    assert!(rep.completed(), "{:?}", rep.result.status);
    assert!(rep.max_pitch_deg < 40.0 && rep.max_roll_deg < 40.0);
    assert!(rep.critic_rel_error_vs_gare_final < 0.05);
}

/// Policy iteration from U[0,1] weights (not stabilizing): reported, not asserted.
#[test]
#[ignore = "reports policy iteration from U[0,1]; run with --ignored --nocapture"]
fn policy_iteration_from_uniform() {
    let mut settings = LearnedSettings::policy_iteration(warm(), 0.0);
    settings.learner.init = saddle_core::learner::InitialWeights::Uniform01;
    let rep = mission(
        settings,
        Mission {
            duration: 20.0,
            rms_window: 5.0,
            ..Mission::default()
        },
    );
    eprintln!("policy iteration from U[0,1]: {:?}", rep.result.status);
}

/// The tilt bound comes from the error clip, not from a gentle start: 36 m from the
/// circle's start (30 m south, 20 m west) the clipped controller stays far below 40°,
/// while the same controller without the clip tilts past 40° (or loses the vehicle).
#[test]
fn tilt_bound_is_the_error_clip() {
    let far = Mission {
        duration: 6.0,
        rms_window: 1.0,
        start: [-25.0, -20.0, 0.0],
        ..Mission::default()
    };
    let clipped = mission(LearnedSettings::policy_iteration(warm(), 0.0), far);
    assert!(clipped.completed(), "{:?}", clipped.result.status);
    assert!(clipped.max_pitch_deg < 40.0 && clipped.max_roll_deg < 40.0);
    let mut free = LearnedSettings::policy_iteration(warm(), 0.0);
    free.error_clip = [f64::INFINITY; 12];
    let unclipped = mission(free, far);
    assert!(
        unclipped.max_pitch_deg > 40.0 || unclipped.max_roll_deg > 40.0 || !unclipped.completed(),
        "without the clip the tilt stayed below 40°: the test does not show the mechanism"
    );
}

/// With the force/torque map the learned controller's 6-channel worst case reaches the plant
/// through the loop: the mission helper asserts that no period missed it, and the logged
/// `u_a` uses the force channels (which the matched map does not have) as well as the
/// torques.
#[test]
fn force_torque_adversary_reaches_the_plant() {
    let rep = mission(
        force_torque_settings(),
        Mission {
            duration: 1.0,
            rms_window: 1.0,
            ..Mission::default()
        },
    );
    assert!(rep.completed(), "{:?}", rep.result.status);
    assert!(rep.result.stats.ua_energy > 0.0);
    let peak = |j: usize| {
        rep.result
            .log
            .rows
            .iter()
            .map(|r| r.u_a[j].abs())
            .fold(0.0, f64::max)
    };
    assert!((0..3).all(|j| peak(j) > 0.0) && (3..6).any(|j| peak(j) > 0.0));
}

/// The network critic (quadratic monomials plus the centred units of a seeded, frozen
/// 12-32-32 tanh network) on the short mission, from the same warm start with the feature
/// weights at 0: the least-squares learner fits all 110 weights over the same stack and the
/// flight is as good as the quadratic critic's. Near the reference the value must still be
/// the hover game's: the Hessian at `e = 0` within 5 % of the GARE's `2P`, the bound the
/// quadratic critic meets on the same flight (`short_mission_learns_and_respects_tilt`).
#[test]
fn network_critic_learns_the_short_mission() {
    use saddle_core::basis::{NetworkDims, QuadraticNetworkBasis, QUADROTOR_INPUT_SCALES};
    use saddle_quad::controllers::learned::{CriticBasis, NetworkCritic};
    let dims = NetworkDims {
        n: 12,
        h1: 32,
        h2: 32,
    };
    let net = QuadraticNetworkBasis::random(dims, &QUADROTOR_INPUT_SCALES, 7).unwrap();
    let mut w0 = warm();
    w0.extend(std::iter::repeat_n(0.0, dims.h2));
    let mut settings = LearnedSettings::policy_iteration(w0, 0.0);
    settings.learner.stack.capacity = Some(3 * (78 + dims.h2));
    settings.critic = CriticBasis::Network(NetworkCritic {
        dims,
        input_scales: QUADROTOR_INPUT_SCALES.to_vec(),
        theta: net.params().to_vec(),
    });
    let plant = Plant::bebop2();
    let ff = paper_feed_forward(&plant);
    let game = HoverGame::paper(&plant).unwrap();
    let lg = LearnedGame::new(plant, &settings).unwrap();
    assert_eq!(saddle_core::basis::Basis::len(lg.basis()), 78 + dims.h2);
    let mut ctl = LearnedController::new(&lg, settings).unwrap();
    let short = Mission {
        duration: 12.0,
        rms_window: 2.0,
        ..Mission::default()
    };
    let rep = fly(
        &plant,
        &ff,
        &mut ctl,
        &game,
        saddle_quad::error_system::AdversaryMap::Matched,
        &short,
    );
    assert!(rep.completed(), "{:?}", rep.result.status);
    assert!(rep.max_pitch_deg < 40.0 && rep.max_roll_deg < 40.0);
    let w = ctl.weights();
    assert_eq!(w.len(), 78 + dims.h2);
    let quad = game.critic_rel_error(&w[..78]);
    // The value's Hessian at the reference, 2P + Σ w_k ∇²h̃_k(0), against the GARE's 2P.
    let saddle_quad::controllers::learned::GameBasis::Network(b) = lg.basis() else {
        panic!("the game was built with the network critic");
    };
    let mut hess = vec![0.0; 144];
    let mut scratch = vec![0.0; b.hessian_scratch_len()];
    b.hessian(&[0.0; 12], w, &mut hess, &mut scratch);
    let p = game.p();
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..12 {
        for j in 0..12 {
            num += (0.5 * hess[i * 12 + j] - p[(i, j)]).powi(2);
            den += p[(i, j)].powi(2);
        }
    }
    let hess_err = (num / den).sqrt();
    eprintln!(
        "network critic: quadratic part {quad:.4}, Hessian at 0 {hess_err:.4} from the GARE, |w_net| = {:.3e}, RMS {:.3e} m, stack {:?}",
        w[78..].iter().map(|x| x * x).sum::<f64>().sqrt(),
        rep.rms_position_error,
        rep.stack
    );
    assert!(rep.rms_position_error < 0.05, "{}", rep.rms_position_error);
    assert!(rep.stack.rank == 78 + dims.h2, "{:?}", rep.stack);
    assert!(
        hess_err < 0.05,
        "Hessian at the reference {hess_err} from the GARE's"
    );
}
