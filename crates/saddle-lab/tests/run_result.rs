//! `saddle run`'s result: a typed value whose JSON keeps every object's keys sorted (the
//! order `result.json` has always had) and whose status is the flight's.

use saddle_lab::scenario::{self, fly};

#[test]
fn run_result_is_typed_and_its_json_keys_are_sorted() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/hover-hinf.toml");
    let s = scenario::load(&path).unwrap();
    let flight = fly::fly(&s, None).unwrap();
    let r = fly::RunResult::new(&s, &flight);
    assert_eq!(r.status, fly::FlightStatus::Completed);
    assert_eq!(r.controller, "hinf");
    assert!(r.learner.is_none() && r.log.is_none() && r.diagnostic.is_empty());
    let v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    let keys =
        |o: &serde_json::Value| -> Vec<String> { o.as_object().unwrap().keys().cloned().collect() };
    let top = keys(&v);
    let mut sorted = top.clone();
    sorted.sort();
    assert_eq!(top, sorted);
    assert_eq!(top.len(), 9);
    let m = keys(&v["metrics"]);
    let mut ms = m.clone();
    ms.sort();
    assert_eq!(m, ms);
    assert_eq!(v["status"], "completed");
    assert!(r.to_json().ends_with("}\n"));
}

#[test]
fn a_failed_build_keeps_its_typed_source() {
    // γ = 0.5 is below the hover game's γ* (about 1.0): the GARE has no stabilizing
    // solution, which is a build failure (exit 1) whose source is the hover game's own error.
    let s = scenario::parse(
        "schema_version = 1\n[controller]\nkind = \"learned\"\ngamma = 0.5\n[sim]\nduration = 1.0\nmetrics_window = 1.0\n",
        "low_gamma.toml",
    )
    .unwrap();
    let e = fly::fly(&s, None).unwrap_err();
    let fly::FlyError::Failed { what, source, .. } = &e else {
        panic!("expected a build failure, got {e}");
    };
    assert_eq!(*what, "hover game");
    assert!(
        source
            .downcast_ref::<saddle_lab::quad_game::QuadGameError>()
            .is_some_and(|g| matches!(g, saddle_lab::quad_game::QuadGameError::Riccati { .. })),
        "{source:?}"
    );
    assert!(std::error::Error::source(&e).is_some());
    assert!(
        e.to_string().starts_with("low_gamma.toml: hover game: "),
        "{e}"
    );
}

#[test]
fn metric_columns_name_the_metric_values() {
    // Names and values come from one table: as many values as names, in the same order.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/hover-hinf.toml");
    let flight = fly::fly(&scenario::load(&path).unwrap(), None).unwrap();
    let values = flight.metric_values();
    assert_eq!(values.len(), fly::METRIC_COLUMNS.len());
    let at = |name: &str| values[fly::METRIC_COLUMNS.iter().position(|c| *c == name).unwrap()];
    assert_eq!(
        at("rms_position_error_m"),
        flight.metrics.rms_position_error_m
    );
    assert_eq!(at("max_tilt_deg"), flight.metrics.max_tilt_deg);
    assert!(at("diverged_at_s").is_nan() && at("critic_held_updates").is_nan());
}
