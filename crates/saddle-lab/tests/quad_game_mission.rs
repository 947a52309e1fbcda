//! The learned controller flies the paper's mission (Section VI): Bebop 2, drag on, circle
//! of radius 5 m at 24 m, start at the origin at rest, adversary model applied throughout,
//! exploration during the first 10 s. A short flight runs in `cargo test`; the 60 s
//! measurement and the paper-literal configuration are `#[ignore]`d (run with
//! `cargo test --release -p saddle-lab --test quad_game_mission -- --ignored --nocapture`).

use saddle_lab::quad_game::{fly_mission, HoverGame, MissionReport, MissionSettings, WarmStart};
use saddle_quad::controllers::learned::{LearnedController, LearnedGame, LearnedSettings};
use saddle_quad::dynamics::Plant;
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::Circle;

fn mission(settings: LearnedSettings, mission: MissionSettings) -> MissionReport {
    let plant = Plant::bebop2();
    let v = *plant.vehicle();
    let params = FlatnessParams::from_vehicle(&v, DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&v.drag)
        .unwrap();
    let ff = FeedForward::new(Circle::paper(), params);
    let game = HoverGame::paper(&plant).unwrap();
    let lg = LearnedGame::new(plant, &settings).unwrap();
    let mut ctl = LearnedController::new(&lg, settings).unwrap();
    let rep = fly_mission(&plant, &ff, &mut ctl, &game, &mission);
    eprintln!(
        "status {:?} t_end {:.2} s, max |θ| {:.2}°, max |φ| {:.2}°, RMS pos err (last {} s) {:.4} m, final {:.4} m",
        rep.status, rep.t_end, rep.max_pitch_deg, rep.max_roll_deg, mission.rms_window,
        rep.rms_position_error, rep.final_position_error
    );
    eprintln!(
        "critic rel err vs GARE: initial {:.4}, final {:.3e}; learning {:?}; stack {:?}; max|u_o| {:?}; {:.1} µs/control",
        rep.critic_rel_error_vs_gare_initial,
        rep.critic_rel_error_vs_gare_final,
        rep.learning,
        rep.stack,
        rep.max_abs_uo,
        rep.mean_control_us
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
        MissionSettings {
            duration: 12.0,
            rms_window: 2.0,
            ..MissionSettings::default()
        },
    );
    assert_eq!(rep.status, saddle_lab::quad_game::MissionStatus::Completed);
    assert!(rep.max_pitch_deg < 40.0 && rep.max_roll_deg < 40.0);
    assert!(rep.critic_rel_error_vs_gare_final < 0.05);
}
