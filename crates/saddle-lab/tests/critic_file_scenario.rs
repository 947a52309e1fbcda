//! A scenario that names a pre-trained critic file (`controller.critic_file`) flies the
//! learned controller with that critic: the file's quadratic terms plus frozen network,
//! warm-started from its weights, in its game (the tilt barrier in `Q`). A file of another
//! game is refused when the scenario is read, naming the key and what differs; and the error
//! clip is a key of its own (`controller.error_clip`).

use saddle_lab::scenario::{self, fly};
use saddle_quad::controllers::learned::Learning;

fn scenario_with(controller: &str, extra: &str) -> Result<scenario::Scenario, String> {
    let text = format!(
        "schema_version = 1\nseed = 2026\n{extra}\n[controller]\nkind = \"learned\"\n{controller}\n\
         [sim]\nduration = 12.0\nmetrics_window = 2.0\n"
    );
    scenario::parse(&text, "critic.toml").map_err(|e| e.to_string())
}

/// The shipped critic on the first 12 s of the main mission, with the error clip: the run
/// completes and learns, with all 78 + 32 weights, and tracks to the 5 cm the vehicle
/// support promises.
#[test]
fn the_shipped_critic_flies_the_mission() {
    let s = scenario_with("critic_file = \"shipped\"", "").unwrap();
    let file = s
        .critic
        .as_ref()
        .expect("the file is read with the scenario");
    assert_eq!(file.weights().len(), 78 + 32);
    let f = fly::fly(&s, None).unwrap();
    assert!(!f.metrics.diverged, "{:?}", f.result.status);
    assert_eq!(f.stack.map(|d| d.learning()), Some(Learning::Learned));
    assert_eq!(f.critic_weights.as_ref().map(Vec::len), Some(78 + 32));
    assert!(f.metrics.rms_position_error_m <= 0.05);
}

/// Every way the scenario's game can differ from the file's is an error naming
/// `controller.critic_file` and the key that differs.
#[test]
fn a_critic_file_of_another_game_is_refused() {
    let file = "critic_file = \"shipped\"";
    let cases = [
        (format!("{file}\ngamma = 2.0"), "", "controller.gamma"),
        (format!("{file}\nr = 2.0"), "", "controller.r"),
        (format!("{file}\nq = 3.0"), "", "controller.q"),
        (
            format!("{file}\ninput_bound = [4.905, 0.2, 0.2, 0.05]"),
            "",
            "controller.input_bound",
        ),
        (
            format!("{file}\nadversary_bound = [1.0, 0.1, 0.1, 0.01]"),
            "",
            "controller.adversary_bound",
        ),
        (
            format!("{file}\npreset = \"paper_literal\""),
            "",
            "controller.preset",
        ),
        (
            format!("{file}\n[controller.integral]"),
            "",
            "controller.integral",
        ),
        (
            file.to_string(),
            "[vehicle]\npreset = \"crazyflie\"",
            "vehicle",
        ),
        (
            "critic_file = \"no_such_critic.json\"".to_string(),
            "",
            "no_such_critic.json",
        ),
        (
            format!("{file}\nposition_cost = [1.0, 1.0, 5.0]"),
            "",
            "controller.position_cost",
        ),
    ];
    for (controller, extra, needle) in cases {
        let err = scenario_with(&controller, extra).unwrap_err();
        assert!(
            err.contains("controller.critic_file") && err.contains(needle),
            "{controller}: {err}"
        );
    }
    let err = scenario::parse(
        "schema_version = 1\n[controller]\nkind = \"lqr\"\ncritic_file = \"shipped\"\n",
        "lqr.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("controller.critic_file") && err.contains("learned"),
        "{err}"
    );
}

/// `error_clip = false` turns the governor off, twelve half-widths set it, and a bad width
/// is named.
#[test]
fn the_error_clip_is_a_key() {
    use saddle_lab::scenario::ErrorClipSpec;
    let s = scenario_with("error_clip = false", "").unwrap();
    assert_eq!(s.controller.error_clip, ErrorClipSpec::Off);
    assert_eq!(s.controller.error_clip.widths(), [f64::INFINITY; 12]);
    let s = scenario_with(
        "error_clip = [2.0, 2.0, 5.0, inf, inf, inf, 1.5, 1.5, 3.0, inf, inf, inf]",
        "",
    )
    .unwrap();
    assert_eq!(s.controller.error_clip.widths()[0], 2.0);
    let err = scenario_with(
        "error_clip = [2.0, 2.0, 5.0, -1.0, inf, inf, 1.5, 1.5, 3.0, inf, inf, inf]",
        "",
    )
    .unwrap_err();
    assert!(err.contains("controller.error_clip[3]"), "{err}");
    assert_eq!(
        scenario_with("", "")
            .unwrap()
            .controller
            .error_clip
            .widths(),
        saddle_quad::controllers::learned::ERROR_CLIP
    );
}

/// The main mission without the reference governor (`error_clip = false`, 60 s from the
/// origin, 24 m below the circle), the learned adversary acting throughout. With the prior
/// on its weights (`CRITIC_FILE_PRIOR_WEIGHT`, the default for a critic file) the shipped
/// critic completes it within the 40° tilt limit and tracks the last 30 s to the quadratic
/// critic's RMS or better (both are at the 1e-8 m of the loop's exact model: measured
/// 9.54e-9 and 9.56e-9 m, so 1 % of slack for rounding), and the value-sign guard rejects
/// none of its targets. Without the prior (`prior_weight = 0`) every target the stack gives
/// is rejected (measured 601 of 601: their leading quadratic form is indefinite), so the
/// critic does not learn and flies the file's weights.
#[test]
fn with_its_prior_the_shipped_critic_flies_the_mission_without_the_clip() {
    let mission = |controller: &str| {
        let text = format!(
            "schema_version = 1\nseed = 2026\n[controller]\nkind = \"learned\"\n\
             error_clip = false\n{controller}\n[sim]\nduration = 60.0\nmetrics_window = 30.0\n"
        );
        let s = scenario::parse(&text, "no-clip.toml").unwrap();
        fly::fly(&s, None).unwrap()
    };
    let deep = mission("critic_file = \"shipped\"");
    assert!(!deep.metrics.diverged, "{:?}", deep.result.status);
    let tilt = deep.result.stats.max_tilt.to_degrees();
    assert!(tilt <= 40.0, "max tilt {tilt}°");
    let quadratic = mission("");
    assert!(!quadratic.metrics.diverged, "{:?}", quadratic.result.status);
    assert!(
        deep.metrics.rms_position_error_m <= 1.01 * quadratic.metrics.rms_position_error_m,
        "RMS {} against the quadratic's {}",
        deep.metrics.rms_position_error_m,
        quadratic.metrics.rms_position_error_m
    );
    let rejected = |f: &fly::Flight| f.stack.map(|s| s.rejected_targets);
    assert_eq!(rejected(&deep), Some(0));
    let without = mission("critic_file = \"shipped\"\n[controller.learner]\nprior_weight = 0.0");
    let st = without.stack.expect("a learned flight's stack diagnostics");
    assert!(
        st.rejected_targets > 0 && st.rejected_targets + st.held_updates == st.target_updates,
        "{st:?}"
    );
}
