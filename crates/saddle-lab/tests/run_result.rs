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
