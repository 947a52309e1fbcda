//! `controller.position_cost`: the saturating position cost in a scenario. It is the game's
//! and every run's cost (as `controller.q` is), bad widths are named, and a critic file
//! trained in such a game is flown only with its widths.

use saddle_lab::critic_file::{CriticFile, PositionCostRecord};
use saddle_lab::scenario;

fn parse(controller: &str) -> Result<scenario::Scenario, String> {
    let text = format!(
        "schema_version = 1\nseed = 2026\n[controller]\n{controller}\n\
         [sim]\nduration = 4.0\nmetrics_window = 2.0\n"
    );
    scenario::parse(&text, "position.toml").map_err(|e| e.to_string())
}

/// The widths reach the run's cost integral, for the learned controller and a baseline
/// alike, and a flight from 2 m away costs less with them than with the quadratic cost.
#[test]
fn the_widths_are_the_run_cost() {
    for kind in ["learned", "lqr"] {
        let s = parse(&format!(
            "kind = \"{kind}\"\nposition_cost = [1.0, 1.0, inf]"
        ))
        .unwrap();
        assert_eq!(s.sim.cost.position_cost, Some([1.0, 1.0, f64::INFINITY]));
    }
    let far = "kind = \"lqr\"\n[sim.initial]\nposition = [2.0, 0.0, 0.0]";
    let cost = |extra: &str| {
        let s = parse(&format!("{extra}\n{far}")).unwrap();
        let f = saddle_lab::scenario::fly::fly(&s, None).unwrap();
        assert!(!f.metrics.diverged);
        f.metrics.cost_integral
    };
    let (quadratic, moderate) = (cost(""), cost("position_cost = [1.0, 1.0, 1.0]"));
    assert!(moderate < quadratic, "{moderate} vs {quadratic}");
}

/// Every bad setting names `controller.position_cost`.
#[test]
fn bad_widths_are_named() {
    for (controller, key) in [
        (
            "position_cost = [1.0, -1.0, 1.0]",
            "controller.position_cost[1]",
        ),
        (
            "position_cost = [1.0, 1.0, 1e-310]",
            "controller.position_cost[2]",
        ),
        (
            "position_cost = [nan, 1.0, 1.0]",
            "controller.position_cost[0]",
        ),
        ("position_cost = [1.0, 1.0]", "controller.position_cost"),
        (
            "position_cost = [1.0, 1.0, 1.0]\n[controller.integral]",
            "controller.position_cost",
        ),
    ] {
        let err = parse(controller).unwrap_err();
        assert!(err.contains(key), "{controller}: {err}");
    }
}

/// A file whose game has the position cost flies only with the same widths (the file's
/// numbers went through JSON, compared as the other game keys are), and says which.
#[test]
fn a_critic_file_of_the_moderate_game_needs_its_widths() {
    let mut file = CriticFile::shipped().unwrap();
    file.game.position_cost = PositionCostRecord::of([1.0, 1.0, 5.0]);
    let dir = std::env::temp_dir().join(format!("saddle-position-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    file.save(&dir.join("moderate.json")).unwrap();
    let text = |extra: &str| {
        format!(
            "schema_version = 1\nseed = 2026\n[controller]\ncritic_file = \"moderate.json\"\n{extra}\n\
             [sim]\nduration = 4.0\nmetrics_window = 2.0\n"
        )
    };
    let origin = dir.join("s.toml").display().to_string();
    let read = |extra: &str| scenario::parse(&text(extra), &origin).map_err(|e| e.to_string());
    let s = read("position_cost = [1.0, 1.0, 5.0]").unwrap();
    assert_eq!(
        s.critic.unwrap().game.position_cost,
        file.game.position_cost
    );
    for extra in [
        "",
        "position_cost = [1.0, 1.0, 4.0]",
        "position_cost = [inf, inf, inf]",
    ] {
        let err = read(extra).unwrap_err();
        assert!(
            err.contains("controller.critic_file")
                && err.contains("controller.position_cost")
                && err.contains("[1.0, 1.0, 5.0]"),
            "{extra}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The shipped file of that game (`"shipped-huber"`) is read with its widths, its
/// unactuated value term flown in its coordinates; without the widths it is refused as any
/// file of another game is.
#[test]
fn the_shipped_huber_file_flies_with_its_widths() {
    let widths = saddle_lab::critic_file::HUBER_POSITION_WIDTHS;
    let text = |extra: &str| {
        format!(
            "schema_version = 1\nseed = 2026\n[controller]\ncritic_file = \"shipped-huber\"\n\
             error_clip = false\n{extra}\n[sim]\nduration = 4.0\nmetrics_window = 2.0\n"
        )
    };
    let flown = format!(
        "position_cost = {widths:?}\ncritic_unactuated_value = true\n\
         critic_saturation = [1.0, 1.0, 5.0, inf, inf, inf, 1.0, 1.0, 3.0, inf, inf, inf]"
    );
    let s = scenario::parse(&text(&flown), "s.toml").unwrap();
    let file = s.critic.as_ref().unwrap();
    assert_eq!(
        file.game.position_cost.as_ref().map(|p| p.widths()),
        Some(widths)
    );
    assert!(file
        .kinematic_value
        .as_ref()
        .is_some_and(|k| k.unactuated.is_some()));
    let f = scenario::fly::fly(&s, None).unwrap();
    assert!(!f.metrics.diverged, "{:?}", f.result.status);
    let err = scenario::parse(&text(""), "s.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("controller.critic_file") && err.contains("controller.position_cost"),
        "{err}"
    );
}
