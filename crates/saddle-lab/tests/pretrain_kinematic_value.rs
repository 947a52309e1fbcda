//! The kinematic value term (`pretrain::kinematic`, `controller.critic_kinematic_value`): the
//! fit recovers a known exponent, the input maps have no kinematic rows at any reference (so
//! the term cannot move the greedy pair), the pair's closed loop is the same to the bit with
//! and without the term, the scenario keys are checked with the field named, and with the
//! term the global study's main mission keeps the dissipation inequality from t = 0.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::{
    kinematic_coefficients, Basis, KinematicValue, SaturatedCoordinates, Stacked,
};
use saddle_core::system::DynSystem;
use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::kinematic::{fit_to_returns, KINEMATIC_STATES, RADIAL_STATES};
use saddle_lab::pretrain::measure::{flow, GameCosts, Rollout};
use saddle_lab::pretrain::Envelope;
use saddle_lab::scenario;
use saddle_quad::dynamics::Plant;

fn psi(t: &KinematicValue, e: &[f64; 12]) -> f64 {
    let mut p = [0.0];
    t.eval(e, &mut p);
    p[0]
}

/// Returns that are exactly `V̂ + ψ*` for a known exponent are fitted back to that exponent:
/// the coefficients to 1e-6 (absolute, on coefficients of order 0.1-1: the ridge of 1e-10
/// of the mean diagonal, times the normal equations' condition on 400 points, about 1e5,
/// bounds the bias near 1e-5 of the scale; measured 4e-9) and every return to 1e-6
/// relative. Rollouts that did not return and returns below the critic's value are left out.
#[test]
fn the_fit_recovers_a_known_exponent() {
    let env = Envelope::mission();
    let hw = env.half_widths();
    let nc = kinematic_coefficients(KINEMATIC_STATES);
    let truth: Vec<f64> = (0..nc)
        .map(|i| match i {
            0 => 5.0,
            i if i == nc - 1 => 0.8,
            i => 0.3 * (((i * 7) % 5) as f64 - 2.0) / 2.0,
        })
        .collect();
    let exact = KinematicValue::new(12, &hw[..6], RADIAL_STATES, 0.04, &truth).unwrap();
    let template = KinematicValue::new(12, &hw[..6], RADIAL_STATES, 0.04, &vec![0.0; nc]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let points: Vec<[f64; 12]> = (0..400).map(|_| env.sample(1.0, &mut rng)).collect();
    let mut rollouts: Vec<Rollout> = points
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let predicted = 1.0 + (i % 3) as f64;
            Rollout {
                predicted,
                actual: predicted + psi(&exact, e),
            }
        })
        .collect();
    rollouts[3].actual = f64::INFINITY;
    rollouts[5].actual = 0.5 * rollouts[5].predicted;
    let (fit, stats) = fit_to_returns(&template, &points, &rollouts).unwrap();
    assert_eq!((stats.rows, stats.diverged), (398, 1));
    for (a, b) in fit.coefficients().iter().zip(&truth) {
        assert!((a - b).abs() < 1e-6, "{a} against {b}");
    }
    for (e, r) in points
        .iter()
        .zip(&rollouts)
        .filter(|(_, r)| r.actual.is_finite())
    {
        if r.actual > r.predicted {
            let v = r.predicted + psi(&fit, e);
            assert!((v - r.actual).abs() <= 1e-6 * r.actual, "{v} {}", r.actual);
        }
    }
    // Too few usable returns is a typed error.
    let few = fit_to_returns(&template, &points[..10], &rollouts[..10]);
    assert!(few.is_err());
}

/// `g` and `k` have exactly zero position and attitude rows at a reference that is neither
/// hover nor level (tilted, turning, accelerating), at envelope points: the kinematics `ξ̇ =
/// v`, `η̇ = W(η)Ω` carry no input.
#[test]
fn the_input_maps_have_no_kinematic_rows() {
    let plant = Plant::bebop2();
    let file = CriticFile::shipped().unwrap();
    let sys = file.pretrain_game().system(&plant);
    let mut x = nalgebra::SVector::<f64, 12>::zeros();
    x.as_mut_slice()[..9].copy_from_slice(&[3.0, -2.0, -10.0, 0.7, 0.2, -0.15, 1.0, 0.5, 0.2]);
    let mut xdot = nalgebra::SVector::<f64, 12>::zeros();
    xdot.as_mut_slice()[6..9].copy_from_slice(&[0.4, -0.3, 0.1]);
    sys.tracking_error()
        .set_desired(&saddle_quad::flatness::Desired {
            x,
            xdot,
            u: nalgebra::Vector4::new(5.2, 0.01, -0.02, 0.003),
            rotation: nalgebra::Matrix3::identity(),
        });
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut f, mut g, mut k) = (vec![0.0; 12], vec![0.0; 48], vec![0.0; 48]);
    for _ in 0..50 {
        let e = file.training.envelope.sample(1.0, &mut rng);
        sys.eval(&e, &mut f, &mut g, &mut k);
        for c in 0..4 {
            assert!(g[c * 12..c * 12 + 6].iter().all(|v| *v == 0.0), "g col {c}");
            assert!(k[c * 12..c * 12 + 6].iter().all(|v| *v == 0.0), "k col {c}");
        }
    }
}

/// The shipped critic in the study's saturated coordinates, with and without its term: from
/// envelope points the greedy pair's closed loop reaches the same state after 1 s, every
/// bit, with the same largest tilt.
#[test]
fn the_term_leaves_the_closed_loop_unchanged() {
    let plant = Plant::bebop2();
    let file = CriticFile::shipped().unwrap();
    let record = file.kinematic_value.as_ref().unwrap();
    let term = record.term().unwrap();
    let g = file.pretrain_game();
    let basis = file.basis().unwrap();
    let critic = SaturatedCoordinates::new(&basis, &record.widths()).unwrap();
    let with = Stacked::new(&critic, &term).unwrap();
    let w: Vec<f64> = file.weights().to_vec();
    let w_with: Vec<f64> = w.iter().copied().chain([1.0]).collect();
    let sys = g.system(&plant);
    let costs = GameCosts::new(&g, &plant).unwrap();
    let game = costs.rollout_game(&sys);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..4 {
        let e0 = file.training.envelope.sample(1.0, &mut rng);
        assert!(psi(&term, &e0) > 0.0);
        let a = flow(&game, &critic, &w, &e0, 1.0, 0.004).unwrap();
        let b = flow(&game, &with, &w_with, &e0, 1.0, 0.004).unwrap();
        assert_eq!(a.0.map(f64::to_bits), b.0.map(f64::to_bits));
        assert_eq!(a.1.to_bits(), b.1.to_bits());
    }
}

fn parse(controller: &str) -> Result<scenario::Scenario, String> {
    let text = format!(
        "schema_version = 1\nseed = 1\n[controller]\nkind = \"learned\"\nerror_clip = false\n\
         {controller}\n"
    );
    scenario::parse(&text, "kinematic.toml").map_err(|e| e.to_string())
}

const WIDTHS: &str = "[1.0, 1.0, 5.0, inf, inf, inf, 1.0, 1.0, 3.0, inf, inf, inf]";

/// The key needs the file, and the coordinates the term was fitted in; the study's form
/// reads; another kind of controller refuses it.
#[test]
fn the_scenario_key_is_checked() {
    let ok = parse(&format!(
        "critic_file = \"shipped\"\ncritic_saturation = {WIDTHS}\ncritic_kinematic_value = true"
    ));
    assert!(ok.is_ok(), "{ok:?}");
    for (controller, says) in [
        (
            format!("critic_saturation = {WIDTHS}\ncritic_kinematic_value = true"),
            "controller.critic_file is not set",
        ),
        (
            "critic_file = \"shipped\"\ncritic_kinematic_value = true".to_string(),
            "controller.critic_saturation must be those",
        ),
        (
            format!(
                "critic_file = \"shipped\"\ncritic_saturation = {}\ncritic_kinematic_value = true",
                WIDTHS.replacen("5.0", "4.0", 1)
            ),
            "controller.critic_saturation must be those",
        ),
    ] {
        let err = parse(&controller).unwrap_err();
        assert!(
            err.contains("controller.critic_kinematic_value") && err.contains(says),
            "{err}"
        );
    }
    let text = "schema_version = 1\n[controller]\nkind = \"lqr\"\ncritic_kinematic_value = true\n";
    let err = scenario::parse(text, "lqr.toml").unwrap_err().to_string();
    assert!(err.contains("controller.critic_kinematic_value"), "{err}");
}

/// The global study's main mission (`scenarios/paper/global_main.toml`, the pre-trained
/// critic in saturated coordinates without the clip, 60 s against the learned adversary):
/// with the term the dissipation inequality from t = 0 holds within the study's −5 % of
/// `V̂(e(0))` (measured +6.0 %), and without it it fails by far (measured −42.8 `V̂(e(0))`,
/// asserted below −10): the term is the cost of the 24 m transfer that `V̂(σ(e))` leaves out.
#[test]
fn with_the_term_the_main_mission_keeps_the_dissipation_inequality() {
    use saddle_lab::report::dissipation::dissipation;
    let relative = |term: bool| {
        let text = format!(
            "schema_version = 1\nseed = 2026\n[controller]\nkind = \"learned\"\ngamma = 4.0\n\
             tilt_limit_deg = 40.0\nq = 1.0\nr = 1.0\ncritic_file = \"shipped\"\n\
             error_clip = false\ncritic_saturation = {WIDTHS}\ncritic_kinematic_value = {term}\n\
             [adversary]\nkind = \"learned\"\n[sim]\nduration = 60.0\nmetrics_window = 30.0\n"
        );
        let s = scenario::parse(&text, "main.toml").unwrap();
        let flight = saddle_lab::scenario::fly::fly(&s, None).unwrap();
        assert!(!flight.metrics.diverged, "term {term}");
        let trace = saddle_lab::paper::flight::trace_of(&flight.result.log, "main", "main");
        let d = dissipation(&trace, 4.0, &[f64::INFINITY; 12]).unwrap();
        assert_eq!(d.from_s, trace.t[0]);
        d.min_running_slack / d.storage_at_entry
    };
    let (with, without) = (relative(true), relative(false));
    assert!(with >= -0.05, "with the term: {with}");
    assert!(without < -10.0, "without the term: {without}");
}
