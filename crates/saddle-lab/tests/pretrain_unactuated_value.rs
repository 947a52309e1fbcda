//! The unactuated value term in place of the kinematic one (`pretrain::unactuated`,
//! `controller.critic_unactuated_value`): the fit recovers known coefficients, the term
//! leaves the greedy pair's closed loop as it was (to rounding), the file records and reads
//! it, a file with it flies with it, and the scenario keys are checked with the field named.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::{Basis, SaturatedCoordinates, Stacked};
use saddle_lab::critic_file::{CriticFile, UnactuatedValueRecord};
use saddle_lab::pretrain::measure::{flow, GameCosts, Rollout};
use saddle_lab::pretrain::unactuated::fit_to_returns;
use saddle_lab::scenario;
use saddle_quad::dynamics::Plant;
use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

fn value(t: &dyn Basis, e: &[f64; 12]) -> f64 {
    let mut p = [0.0];
    t.eval(e, &mut p);
    p[0]
}

fn known() -> (Vec<f64>, UnactuatedValue) {
    let file = CriticFile::shipped().unwrap();
    let hw = file.training.envelope.half_widths();
    let scales: [f64; 6] = core::array::from_fn(|i| hw[i]);
    let truth: Vec<f64> = (0..UNACTUATED_FEATURES)
        .map(|k| 2.0 + 0.5 * ((k * 7) % 5) as f64 - 1.0)
        .collect();
    let term =
        UnactuatedValue::new(std::f64::consts::FRAC_PI_8, &scales, 0.04, 25.0, &truth).unwrap();
    (truth, term)
}

/// Returns that are exactly `V̂ + ψ*` for known coefficients are fitted back to them (the
/// least absolute deviations of exact rows reach the reweighting's floor, where it is least
/// squares): the returns to a median of 1e-7 relative and every one to 1e-6 (measured
/// 1.1e-8 and 2.0e-7), and the
/// coefficients to 3e-3 relative. The features are nearly collinear over the envelope
/// (`a(x) ≈ x²/2` within a metre, the cubic terms against the quadratic ones), so the normal
/// equations' condition is about 1e7 and the ridge of 1e-10 of their mean diagonal biases the
/// coefficients by about 1e-3 of their size along directions the features hardly tell
/// apart, which the returns do not see. A rollout that did not return is left out; one
/// return far off (ten times too large) moves the fit's median by less than 1e-6, as the
/// absolute deviations weigh it once.
#[test]
fn the_fit_recovers_known_coefficients() {
    let file = CriticFile::shipped().unwrap();
    let (truth, exact) = known();
    let template = UnactuatedValue::new(
        exact.yaw(),
        exact.scales(),
        exact.gate(),
        exact.length(),
        &[0.0; UNACTUATED_FEATURES],
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let points: Vec<[f64; 12]> = (0..600)
        .map(|_| file.training.envelope.sample(1.0, &mut rng))
        .collect();
    let mut rollouts: Vec<Rollout> = points
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let predicted = 1.0 + (i % 3) as f64;
            Rollout {
                predicted,
                actual: predicted + value(&exact, e),
            }
        })
        .collect();
    rollouts[4].actual = f64::INFINITY;
    let (fit, stats) = fit_to_returns(&template, &points, &rollouts).unwrap();
    assert_eq!((stats.rows, stats.diverged), (599, 1));
    for (a, b) in fit.coefficients().iter().zip(&truth) {
        assert!((a - b).abs() <= 3e-3 * b.abs(), "{a} against {b}");
    }
    assert!(
        stats.median_error < 1e-7 && stats.worst_error < 1e-6,
        "{stats:?}"
    );
    rollouts[7].actual *= 10.0;
    let (_, outlier) = fit_to_returns(&template, &points, &rollouts).unwrap();
    assert!(outlier.median_error < 1e-6, "{outlier:?}");
    // Too few usable returns is a typed error.
    assert!(fit_to_returns(&template, &points[..10], &rollouts[..10]).is_err());
}

/// The shipped critic in the study's saturated coordinates, and with a (known) unactuated
/// term after it: from envelope points the greedy pair's closed loop in the hover game
/// reaches the same state after 1 s to 1e-9 of the state's size (the term's gradient is
/// orthogonal to `g` to rounding, 1e-16 relative, not exactly as the kinematic term's zeros
/// are), with the same largest tilt to 1e-9.
#[test]
fn the_term_leaves_the_closed_loop_unchanged() {
    let plant = Plant::bebop2();
    let file = CriticFile::shipped().unwrap();
    let record = file.kinematic_value.as_ref().unwrap();
    let (_, term) = known();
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
        assert!(value(&term, &e0).abs() > 1.0);
        let a = flow(&game, &critic, &w, &e0, 1.0, 0.004).unwrap();
        let b = flow(&game, &with, &w_with, &e0, 1.0, 0.004).unwrap();
        let size = a.0.iter().map(|v| v.abs()).fold(1.0, f64::max);
        for (x, y) in a.0.iter().zip(&b.0) {
            assert!((x - y).abs() <= 1e-9 * size, "{x} vs {y}");
        }
        assert!((a.1 - b.1).abs() <= 1e-9 * a.1.abs().max(1.0));
    }
}

/// The record round-trips through the file's text, and a bad entry is named.
#[test]
fn the_file_records_the_term() {
    let mut file = CriticFile::shipped().unwrap();
    let (_, term) = known();
    let record = UnactuatedValueRecord {
        yaw: term.yaw(),
        scales: *term.scales(),
        gate: term.gate(),
        length: term.length(),
        coefficients: term.coefficients().to_vec(),
        rows: 10,
        median_error: 0.1,
        worst_error: 0.5,
    };
    file.kinematic_value.as_mut().unwrap().unactuated = Some(record);
    let text = file.to_json();
    let back = CriticFile::from_json(&text, "<test>").unwrap();
    assert_eq!(back, file);
    let read = back
        .kinematic_value
        .unwrap()
        .unactuated
        .unwrap()
        .term()
        .unwrap();
    assert_eq!(read, term);
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["kinematic_value"]["unactuated"]["length"] = (-1.0).into();
    let err = CriticFile::from_json(&v.to_string(), "<test>")
        .unwrap_err()
        .to_string();
    assert!(err.contains("kinematic_value.unactuated.length"), "{err}");
    v["kinematic_value"]["unactuated"]["coefficients"] = serde_json::json!([1.0, 2.0]);
    let err = CriticFile::from_json(&v.to_string(), "<test>")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("kinematic_value.unactuated.coefficients"),
        "{err}"
    );
}

const WIDTHS: &str = "[1.0, 1.0, 5.0, inf, inf, inf, 1.0, 1.0, 3.0, inf, inf, inf]";

/// The key needs a file with the term, in its coordinates, and the kinematic term off;
/// each refusal names it.
#[test]
fn the_scenario_key_is_checked() {
    let parse = |controller: &str| {
        let text = format!(
            "schema_version = 1\nseed = 1\n[controller]\nkind = \"learned\"\nerror_clip = false\n\
             {controller}\n"
        );
        scenario::parse(&text, "unactuated.toml").map_err(|e| e.to_string())
    };
    for (controller, says) in [
        (
            "critic_unactuated_value = true".to_string(),
            "controller.critic_file is not set",
        ),
        (
            format!(
                "critic_file = \"shipped\"\ncritic_saturation = {WIDTHS}\n\
                 critic_kinematic_value = true\ncritic_unactuated_value = true"
            ),
            "set controller.critic_kinematic_value = false",
        ),
        (
            format!(
                "critic_file = \"shipped\"\ncritic_saturation = {WIDTHS}\ncritic_unactuated_value = true"
            ),
            "has no unactuated value term",
        ),
    ] {
        let err = parse(&controller).unwrap_err();
        assert!(
            err.contains("controller.critic_unactuated_value") && err.contains(says),
            "{err}"
        );
    }
}

/// A file with the term flies with it: the learned controller carries its weight after the
/// file's (78 + 32 + 1) and completes 4 s of the main mission without the clip; in other
/// saturated coordinates the scenario is refused, naming the key.
#[test]
fn a_file_with_the_term_flies_with_it() {
    let mut file = CriticFile::shipped().unwrap();
    let (_, term) = known();
    file.kinematic_value.as_mut().unwrap().unactuated = Some(UnactuatedValueRecord {
        yaw: term.yaw(),
        scales: *term.scales(),
        gate: term.gate(),
        length: term.length(),
        coefficients: term.coefficients().iter().map(|c| 0.01 * c).collect(),
        rows: 0,
        median_error: 0.0,
        worst_error: 0.0,
    });
    let dir = std::env::temp_dir().join(format!("saddle-unactuated-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    file.save(&dir.join("with_term.json")).unwrap();
    let text = |widths: &str| {
        format!(
            "schema_version = 1\nseed = 2026\n[controller]\nkind = \"learned\"\nerror_clip = false\n\
             critic_file = \"with_term.json\"\ncritic_saturation = {widths}\n\
             critic_unactuated_value = true\n[sim]\nduration = 4.0\nmetrics_window = 2.0\n"
        )
    };
    let origin = dir.join("s.toml").display().to_string();
    let s = scenario::parse(&text(WIDTHS), &origin).unwrap();
    let f = saddle_lab::scenario::fly::fly(&s, None).unwrap();
    assert!(!f.metrics.diverged, "{:?}", f.result.status);
    assert_eq!(f.critic_weights.map(|w| w.len()), Some(78 + 32 + 1));
    let other = WIDTHS.replacen("5.0", "4.0", 1);
    let err = scenario::parse(&text(&other), &origin)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("controller.critic_unactuated_value")
            && err.contains("controller.critic_saturation must be those"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
