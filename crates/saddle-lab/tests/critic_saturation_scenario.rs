//! The learned controller's critic in saturated coordinates (`controller.critic_saturation`)
//! flies without the error clip where the plain critic cannot: the main mission within the
//! tilt limit and as accurately as the clipped critic, and envelope starts from which the
//! plain critic without the clip flips the vehicle. Bad widths are named.

use saddle_lab::scenario::{self, fly};

/// The error clip's own widths (`ERROR_CLIP`), as saturation widths.
const CLIP_WIDTHS: &str = "[1.0, 1.0, 5.0, inf, inf, inf, 1.5, 1.5, 3.0, inf, inf, inf]";

fn scenario_with(seed: u64, controller: &str, extra: &str) -> Result<scenario::Scenario, String> {
    let text = format!(
        "schema_version = 1\nseed = {seed}\n{extra}\n[controller]\nkind = \"learned\"\n{controller}\n"
    );
    scenario::parse(&text, "saturation.toml").map_err(|e| e.to_string())
}

const MAIN: &str = "[sim]\nduration = 60.0\nmetrics_window = 30.0\n";

/// The main mission (60 s) without the clip: the saturated quadratic critic completes, its
/// tilt stays near the clipped critic's (measured 7.86° against 7.85°; asserted ≤ 10°, where
/// the plain critic without the clip reaches 32.7°), and its RMS error over the last 30 s is
/// within 1 % of the clipped critic's (measured 9.554e-9 m against 9.57e-9 m; the 1 % is
/// the spread of this metric between critics that track alike, not a rounding tolerance):
/// the saturation does the clip's work.
#[test]
fn the_saturated_critic_flies_the_main_mission_without_the_clip() {
    let clipped = fly::fly(&scenario_with(2026, "", MAIN).unwrap(), None).unwrap();
    let saturated = fly::fly(
        &scenario_with(
            2026,
            &format!("error_clip = false\ncritic_saturation = {CLIP_WIDTHS}"),
            MAIN,
        )
        .unwrap(),
        None,
    )
    .unwrap();
    assert!(!clipped.metrics.diverged && !saturated.metrics.diverged);
    assert!(
        saturated.metrics.max_tilt_deg <= 10.0,
        "{}",
        saturated.metrics.max_tilt_deg
    );
    assert!(
        saturated.metrics.rms_position_error_m <= 1.01 * clipped.metrics.rms_position_error_m,
        "{} against {}",
        saturated.metrics.rms_position_error_m,
        clipped.metrics.rms_position_error_m
    );
}

/// Three envelope starts (`sim.initial.spread = "envelope"`, the global study's seeds 0, 3
/// and 12: 9-25 m away) on the circle 40 m up, 30 s against the learned adversary. Without
/// the clip the plain quadratic critic passes 80° of tilt within 0.3 s on each; in saturated
/// coordinates it completes every one within 40° (measured 38.3°, 21.5°, 38.8°).
#[test]
fn the_saturated_critic_flies_envelope_starts_the_plain_one_cannot() {
    for seed in [0, 3, 12] {
        let extra = "[reference]\nkind = \"circle\"\ncenter = [0.0, 0.0, -40.0]\n[adversary]\n\
                     kind = \"learned\"\n[sim]\nduration = 30.0\nmetrics_window = 10.0\n\
                     [sim.initial]\non_reference = true\nspread = \"envelope\"\n";
        let run = |controller: &str| {
            let s = scenario_with(seed, controller, extra).unwrap();
            fly::fly(&s, None).unwrap()
        };
        let plain = run("error_clip = false");
        assert!(
            plain.metrics.diverged,
            "seed {seed}: the plain critic completed"
        );
        let saturated = run(&format!(
            "error_clip = false\ncritic_saturation = {CLIP_WIDTHS}"
        ));
        assert!(
            !saturated.metrics.diverged,
            "seed {seed}: {:?}",
            saturated.result.status
        );
        assert!(
            saturated.metrics.max_tilt_deg <= 40.0,
            "seed {seed}: {}",
            saturated.metrics.max_tilt_deg
        );
    }
}

#[test]
fn bad_saturation_widths_are_named() {
    let cases = [
        (
            "critic_saturation = [1.0, 1.0, 5.0, 0.0, inf, inf, 1.5, 1.5, 3.0, inf, inf, inf]",
            "controller.critic_saturation[3]",
        ),
        (
            "critic_saturation = [1.0, 1.0, 5.0, inf, inf, inf, 1.5, 1.5, 3.0, inf, inf, nan]",
            "controller.critic_saturation[11]",
        ),
        (
            "critic_saturation = [1.0, 1.0, 5.0]",
            "controller.critic_saturation",
        ),
    ];
    for (controller, needle) in cases {
        let err = scenario_with(2026, controller, "").unwrap_err();
        assert!(err.contains(needle), "{controller}: {err}");
    }
    assert!(scenario_with(2026, &format!("critic_saturation = {CLIP_WIDTHS}"), "").is_ok());
    let err = scenario::parse(
        &format!(
            "schema_version = 1\n[controller]\nkind = \"lqr\"\ncritic_saturation = {CLIP_WIDTHS}\n"
        ),
        "saturation.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("controller.critic_saturation") && err.contains("only for kind"),
        "{err}"
    );
}
