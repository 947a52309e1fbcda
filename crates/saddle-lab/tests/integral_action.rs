//! Integral action for the learned controller (an augmented error state against the steady
//! offset a constant push leaves): the augmented hover game, and the paper's mission under a constant push with
//! and without the integral.
//!
//! The mission figures (`--nocapture` prints them) are quoted in DESIGN.md §10. The 60 s
//! version is `#[ignore]`d: `cargo test --release -p saddle-lab --test integral_action --
//! --ignored --nocapture`.

mod common;

use common::mission::{fly, Mission, MissionReport};
use nalgebra::{DMatrix, DVector};
use saddle_lab::perturb::ConstantDisturbance;
use saddle_lab::quad_game::{GameSettings, HoverGame, WarmStart};
use saddle_lab::riccati::is_hurwitz;
use saddle_quad::controllers::learned::{
    critic_len, IntegralAction, LearnedController, LearnedError, LearnedGame, LearnedSettings,
};
use saddle_quad::dynamics::{state, Plant};
use saddle_quad::error_system::AdversaryMap;
use saddle_quad::flatness::FeedForward;
use saddle_quad::reference::Circle;

/// The constant push of `quad_game_mission.rs::sixty_seconds_with_constant_disturbance`:
/// 0.3 m/s² north-east and 1e-3 N m roll and pitch torques, on top of the learned adversary.
fn push() -> ConstantDisturbance {
    ConstantDisturbance {
        accel: [0.3, 0.3, 0.0],
        torque: [1e-3, 1e-3, 0.0],
    }
}

/// The push as a constant term `w` of the linearized error dynamics `ė = A_cl e + w`
/// (`n` states; the integral rows get nothing).
fn push_vector(plant: &Plant, n: usize) -> DVector<f64> {
    let d = push();
    let inv_i = plant.inverse_inertia();
    let mut w = DVector::zeros(n);
    for i in 0..3 {
        w[state::VEL + i] = d.accel[i];
        w[state::OMEGA + i] = d.torque[i] * inv_i[i];
    }
    w
}

fn slowest(g: &HoverGame) -> f64 {
    g.solution
        .closed_loop_eigenvalues
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The augmented hover game: 15 states, 120 GARE weights, a stabilizing saddle-point closed
/// loop whose steady state under the constant push has zero position error (exactly, on the
/// linear model: `ξ̇ = e_pos = 0` at equilibrium), while the 12-state game's closed loop
/// keeps an offset. The warm start (CARE, R x10) is stabilizing and not the answer.
#[test]
fn augmented_hover_game() {
    let plant = Plant::bebop2();
    let ia = IntegralAction::default();
    let plain = HoverGame::paper(&plant).unwrap();
    let aug = HoverGame::with_integral(&plant, GameSettings::default(), &ia).unwrap();
    assert_eq!(aug.a.nrows(), 15);
    assert_eq!(aug.critic.len(), critic_len(15));
    assert_eq!(critic_len(15), 120);
    // Same residual bound as the 12-state game (quad_game_hover.rs: the solver's backward
    // error on this stiff problem is ~1e-13).
    assert!(aug.solution.relative_residual < 1e-12);
    assert!(is_hurwitz(&aug.solution.closed_loop));
    assert!(aug.gamma_star < aug.settings.gamma);

    let w12 = push_vector(&plant, 12);
    let w15 = push_vector(&plant, 15);
    let z12 = -plain.solution.closed_loop.clone().lu().solve(&w12).unwrap();
    let z15 = -aug.solution.closed_loop.clone().lu().solve(&w15).unwrap();
    let pos = |z: &DVector<f64>| z.rows(0, 3).norm();
    eprintln!(
        "linear steady state under the push: position offset {:.4} m without integral, {:.2e} m with; ξ_ss = {:?} m s; tilt {:.3}°/{:.3}°",
        pos(&z12),
        pos(&z15),
        z15.rows(12, 3).as_slice(),
        z15[state::THETA].to_degrees(),
        z15[state::PHI].to_degrees()
    );
    eprintln!(
        "slowest closed-loop mode: {:.4} s⁻¹ without integral, {:.4} s⁻¹ with (q_i = {}); γ* {:.6}",
        slowest(&plain),
        slowest(&aug),
        ia.q_i,
        aug.gamma_star
    );
    // The 12-state offset is the one the nonlinear mission shows (0.1-0.5 m), the augmented
    // one is rounding: ‖A_cl⁻¹‖ ~ 1e2 times ‖w‖ ~ 0.4 times ε.
    assert!(pos(&z12) > 0.05, "{}", pos(&z12));
    assert!(pos(&z15) < 1e-10, "{}", pos(&z15));
    // The integral needed to cancel the push is inside the default clamp.
    assert!(z15.rows(12, 3).amax() < ia.limit);

    // The command the integral alone gives at the clamp: ξ = limit along x. Its horizontal
    // effect is the thrust-tilt it commands at steady state, reported in the docs.
    let mut unit = DVector::zeros(15);
    unit[12] = 1.0;
    let mut wx = DVector::zeros(15);
    wx[state::VEL] = 1.0;
    let zx = -aug.solution.closed_loop.clone().lu().solve(&wx).unwrap();
    eprintln!(
        "a 1 m/s² push along x needs ξ_x = {:.3} m s (tilt {:.2}°): the clamp {} m s cancels pushes up to {:.2} m/s²",
        zx[12],
        zx[state::THETA].abs().max(zx[state::PHI].abs()).to_degrees(),
        ia.limit,
        ia.limit / zx.rows(12, 3).amax()
    );

    let w0 = aug.warm_start(WarmStart::CareScaledR(10.0)).unwrap();
    assert_eq!(w0.len(), 120);
    let rel0 = aug.critic_rel_error(w0.as_slice());
    eprintln!("warm start (CARE, R x10) is {rel0:.3} from the augmented GARE weights");
    // "Not the answer": the default 12-state warm start is 35 % off; anything above 10 %
    // leaves learning to be shown.
    assert!(rel0 > 0.1, "{rel0}");

    // The augmented P's leading 12 x 12 block is not the 12-state P (the integral changes
    // the game), so the 12-state weights are no substitute.
    let p12 = aug.p().view((0, 0), (12, 12)).into_owned();
    let d = (&p12 - plain.p()).norm() / plain.p().norm();
    assert!(d > 1e-3, "{d}");
    let _: &DMatrix<f64> = aug.p();
}

/// Settings errors name the field; a game built without the integral refuses settings with
/// it (the critic sizes differ).
#[test]
fn integral_settings_are_validated() {
    let plant = Plant::bebop2();
    let base = LearnedSettings::policy_iteration(vec![0.0; 120], 0.0);
    let cases: [(IntegralAction, &str); 4] = [
        (
            IntegralAction {
                q_i: 0.0,
                ..Default::default()
            },
            "integral.q_i",
        ),
        (
            IntegralAction {
                q_i: f64::NAN,
                ..Default::default()
            },
            "integral.q_i",
        ),
        (
            IntegralAction {
                limit: -1.0,
                ..Default::default()
            },
            "integral.limit",
        ),
        (
            IntegralAction {
                sample_box: f64::INFINITY,
                ..Default::default()
            },
            "integral.sample_box",
        ),
    ];
    for (ia, name) in cases {
        let s = base.clone().with_integral(ia);
        match LearnedGame::new(plant, &s) {
            Err(LearnedError::Setting(e)) => assert_eq!(e.field, name),
            other => panic!("{name}: {:?}", other.map(|_| ())),
        }
    }
    let s = base.clone().with_integral(IntegralAction::default());
    let plain_game = LearnedGame::new(plant, &LearnedSettings::policy_iteration(vec![], 0.0))
        .expect("the game does not check the warm start");
    assert!(matches!(
        LearnedController::new(&plain_game, s.clone()),
        Err(LearnedError::Setting(ref e)) if e.field == "integral"
    ));
    // A 78-weight warm start on the 15-state game: the learner names `init.w0`.
    let game = LearnedGame::new(plant, &s).unwrap();
    assert_eq!(game.states(), 15);
    let wrong = LearnedSettings::policy_iteration(vec![0.0; 78], 0.0)
        .with_integral(IntegralAction::default());
    match LearnedController::new(&game, wrong) {
        Err(LearnedError::Config(e)) => {
            assert!(format!("{e}").contains("init.warm_start.w0"), "{e}")
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
    // Yaw too: 16 states, 136 weights; the game builds and so does the hover game.
    let yaw = IntegralAction {
        yaw: true,
        ..Default::default()
    };
    let hg = HoverGame::with_integral(&plant, GameSettings::default(), &yaw).unwrap();
    assert_eq!(hg.critic.len(), critic_len(16));
    let s16 =
        LearnedSettings::policy_iteration(hg.critic.as_slice().to_vec(), 0.0).with_integral(yaw);
    let g16 = LearnedGame::new(plant, &s16).unwrap();
    let ctl = LearnedController::new(&g16, s16).unwrap();
    assert_eq!(ctl.weights().len(), 136);
    assert_eq!(ctl.integral_state().len(), 4);
}

/// The paper's mission (Section VI, `quad_game_mission.rs`) under the constant push, with
/// `integral` or without.
fn mission(integral: Option<IntegralAction>, duration: f64, window: f64) -> MissionReport {
    let plant = Plant::bebop2();
    let ff = FeedForward::new(Circle::paper(), common::params(&plant));
    let gs = GameSettings::default();
    let game = match &integral {
        Some(ia) => HoverGame::with_integral(&plant, gs, ia).unwrap(),
        None => HoverGame::new(&plant, gs).unwrap(),
    };
    let w0 = game.warm_start(WarmStart::CareScaledR(10.0)).unwrap();
    let mut settings = LearnedSettings::policy_iteration(w0.as_slice().to_vec(), 0.0);
    settings.integral = integral;
    let lg = LearnedGame::new(plant, &settings).unwrap();
    let mut ctl = LearnedController::new(&lg, settings).unwrap();
    let rep = fly(
        &plant,
        &ff,
        &mut ctl,
        &game,
        gs.adversary,
        &Mission {
            duration,
            rms_window: window,
            disturbance: Some(push()),
            ..Mission::default()
        },
    );
    // The learner learns the game about the current reference point (a point of the circle),
    // which differs from hover by ~1.5 % (DESIGN.md §10): printed for comparison.
    let d = ff.desired(rep.t_end).unwrap();
    let here = match &integral {
        Some(ia) => HoverGame::at_point_with_integral(&plant, &d.x, &d.u, gs, ia).unwrap(),
        None => HoverGame::at_point(&plant, &d.x, &d.u, gs).unwrap(),
    };
    eprintln!(
        "critic rel err vs the GARE linearized at the final reference point: {:.4}",
        here.critic_rel_error(ctl.weights())
    );
    let trace: Vec<String> = rep
        .critic_trace
        .iter()
        .step_by(5)
        .map(|(t, e)| format!("{t:.0}:{e:.2e}"))
        .collect();
    eprintln!(
        "integral {}: {:?} t_end {:.1} s; last {window} s: mean |e_pos| {:.3e} m, RMS {:.3e} m, final {:.3e} m; max |θ| {:.2}°, |φ| {:.2}°; critic rel err vs GARE {:.4} -> {:.4} ({}); ξ = {:?}",
        if integral.is_some() { "on" } else { "off" },
        rep.result.status,
        rep.t_end,
        rep.mean_position_error,
        rep.rms_position_error,
        rep.final_position_error,
        rep.max_pitch_deg,
        rep.max_roll_deg,
        rep.critic_rel_error_vs_gare_initial,
        rep.critic_rel_error_vs_gare_final,
        trace.join(" "),
        ctl.integral_state(),
    );
    rep
}

/// Checks shared by the short and the long flight: both complete within the tilt limit,
/// the critic ends within 5 % of its own game's hover GARE (the acceptance level;
/// the 12-state default measures 2.3 %), and the integral shrinks the offset to at most
/// `ratio` of the plain controller's.
fn compare(without: &MissionReport, with: &MissionReport, ratio: f64) {
    for r in [without, with] {
        assert!(r.completed(), "{:?}", r.result.status);
        assert!(r.max_pitch_deg < 40.0 && r.max_roll_deg < 40.0);
        assert!(
            r.critic_rel_error_vs_gare_final < 0.05,
            "{}",
            r.critic_rel_error_vs_gare_final
        );
    }
    assert!(
        with.mean_position_error < ratio * without.mean_position_error,
        "offset {} m with the integral, {} m without",
        with.mean_position_error,
        without.mean_position_error
    );
}

/// 30 s under the push: the last 10 s mean position error with the integral is well below
/// the plain controller's steady offset. Threshold: a quarter. The plain offset is a
/// steady state (0.2244 m at 30 s, 0.2247 m at 60 s; the linear model predicts 0.226 m),
/// the integral's offset decays with its slowest mode (-0.72 s⁻¹ on the augmented hover
/// game) once no error component is clipped (after the ~8 s climb), so over 20-30 s it is
/// a small fraction (measured 1e-4 m, DESIGN.md §10); a quarter leaves a wide margin while
/// still failing if the integral did nothing (ratio 1) or only halved the offset.
#[test]
fn integral_removes_the_steady_offset() {
    let without = mission(None, 30.0, 10.0);
    let with = mission(Some(IntegralAction::default()), 30.0, 10.0);
    compare(&without, &with, 0.25);
}

/// The 60 s version (the mission's length); a tenth, for the same reasons with 30 s more
/// to settle.
#[test]
#[ignore = "two 60 s missions; run with --release --ignored --nocapture"]
fn integral_removes_the_steady_offset_sixty_seconds() {
    let without = mission(None, 60.0, 10.0);
    let with = mission(Some(IntegralAction::default()), 60.0, 10.0);
    compare(&without, &with, 0.1);
}

/// Without the option the controller is the 12-state one: `integral: None` flies the same
/// weights as the plain game (the regression the default figures rely on is the whole of
/// `quad_game_mission.rs`; this pins the adversary map too).
#[test]
fn no_integral_is_the_plain_game() {
    let plant = Plant::bebop2();
    let s = LearnedSettings::policy_iteration(vec![0.5; 78], 0.0);
    let g = LearnedGame::new(plant, &s).unwrap();
    assert_eq!(g.states(), 12);
    let mut ft = s.clone();
    ft.adversary = AdversaryMap::ForceTorque;
    let g = LearnedGame::new(plant, &ft).unwrap();
    assert_eq!((g.states(), g.adversary_channels()), (12, 6));
    let ctl = LearnedController::new(&g, ft).unwrap();
    assert!(ctl.integral_state().is_empty());
}

/// The augmented system as the learner sees it (`IntegralTrackingError`'s `DynSystem`) and
/// the augmented linearization the GARE uses agree: at a point of the circle, the central
/// finite-difference Jacobian of `f_aug` at `e = 0` matches `A_aug` of
/// `HoverGame::at_point_with_integral`, `g_aug = [B; 0]`, `k_aug = [B; 0]` (matched) or
/// `[k_ft; 0]`, and the first 12 rows equal the 12-state system's bit for bit.
#[test]
fn augmented_system_matches_its_linearization() {
    use saddle_core::system::{AsDyn, DynSystem};
    use saddle_quad::error_system::{IntegralTrackingError, TrackingError};
    let plant = Plant::bebop2();
    let ff = FeedForward::new(Circle::paper(), common::params(&plant));
    let d = ff.desired(7.0).unwrap();
    for map in [AdversaryMap::Matched, AdversaryMap::ForceTorque] {
        let sys = IntegralTrackingError::new(plant, map, false);
        sys.tracking_error().set_desired(&d);
        let (n, p) = (sys.n(), sys.p());
        assert_eq!((n, sys.m(), p), (15, 4, map.channels()));
        let gs = GameSettings {
            adversary: map,
            ..GameSettings::default()
        };
        let lin =
            HoverGame::at_point_with_integral(&plant, &d.x, &d.u, gs, &IntegralAction::default())
                .unwrap();
        let (mut f, mut g, mut k) = (vec![0.0; n], vec![0.0; n * 4], vec![0.0; n * p]);
        let mut e = vec![0.0; n];
        for (i, ei) in e.iter_mut().enumerate() {
            *ei = 0.01 * (i as f64 + 1.0).sin();
        }
        sys.eval(&e, &mut f, &mut g, &mut k);
        // First 12 rows: the plain system's, exactly.
        let plain = TrackingError::new(plant);
        plain.set_desired(&d);
        let (mut f12, mut g12, mut k12) = (vec![0.0; 12], vec![0.0; 48], vec![0.0; 12 * p]);
        match map {
            AdversaryMap::Matched => {
                AsDyn::<_, 12, 4, 4>(plain).eval(&e, &mut f12, &mut g12, &mut k12)
            }
            AdversaryMap::ForceTorque => {
                AsDyn::<_, 12, 4, 6>(plain).eval(&e, &mut f12, &mut g12, &mut k12)
            }
        }
        assert_eq!(&f[..12], &f12[..]);
        assert_eq!(&f[12..], &e[..3]);
        for j in 0..4 {
            assert_eq!(&g[j * n..j * n + 12], &g12[j * 12..(j + 1) * 12]);
            assert!(g[j * n + 12..(j + 1) * n].iter().all(|x| *x == 0.0));
        }
        for j in 0..p {
            assert_eq!(&k[j * n..j * n + 12], &k12[j * 12..(j + 1) * 12]);
            assert!(k[j * n + 12..(j + 1) * n].iter().all(|x| *x == 0.0));
        }
        // Central differences at e = 0, step 1e-6: truncation O(h²)·|f'''| ~ 1e-10 and
        // rounding ε|f|/h ~ 1e-9 for |f| ~ 10 (gravity-sized rows), so 1e-6 absolute on
        // entries of size up to ~300 (1/J) is a clear margin that a wrong row still fails.
        let h = 1e-6;
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..n {
            let mut x = vec![0.0; n];
            x[j] = h;
            sys.eval(&x, &mut fp, &mut g, &mut k);
            x[j] = -h;
            sys.eval(&x, &mut fm, &mut g, &mut k);
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let err = (fd - lin.a[(i, j)]).abs();
                assert!(
                    err < 1e-6,
                    "{map:?} A[{i},{j}]: fd {fd} vs {}",
                    lin.a[(i, j)]
                );
            }
        }
        sys.eval(&vec![0.0; n], &mut f, &mut g, &mut k);
        let bmax = lin.b.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for (i, (a, b)) in g.iter().zip(lin.b.iter()).enumerate() {
            // g at e = 0 is the same Jacobian the linearization uses: equal to rounding.
            assert!((a - b).abs() <= 1e-12 * bmax, "B entry {i}: {a} vs {b}");
        }
        for (a, b) in k.iter().zip(lin.d.iter()) {
            assert!((a - b).abs() <= 1e-12 * bmax);
        }
    }
}
