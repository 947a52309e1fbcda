//! `[truth]`: the simulation flies a plant that differs from the model every controller and
//! the feed-forward are designed on.

use saddle_lab::scenario::{self, fly, ErrorKind};

fn doc(body: &str) -> String {
    format!(
        "schema_version = 1\n[controller]\nkind = \"lqr\"\n[adversary]\nkind = \"none\"\n\
         [sim]\nduration = 40.0\nmetrics_window = 10.0\n{body}\n"
    )
}

#[test]
fn the_truth_is_the_model_with_its_keys_replaced() {
    let s = scenario::parse(
        &doc("[truth.vehicle]\nmass = 0.575\ndrag = { angular_linear = [0.1, 0.1, 0.2] }\n[truth.plant]\nmotor_lag = false"),
        "t.toml",
    )
    .unwrap();
    let t = s.truth.as_ref().unwrap();
    assert_eq!(s.vehicle, saddle_quad::vehicle::Vehicle::bebop2());
    assert_eq!(t.vehicle.mass, 0.575);
    assert_eq!(t.vehicle.inertia, s.vehicle.inertia);
    assert_eq!(t.vehicle.drag.angular_linear, [0.1, 0.1, 0.2]);
    // The nested drag table is merged, not replaced.
    assert_eq!(t.vehicle.drag.linear, s.vehicle.drag.linear);
    assert!(!t.plant.motor_lag && s.plant.motor_lag);
    assert_eq!(t.plant.linear_drag, s.plant.linear_drag);
    assert!(scenario::parse(&doc(""), "t.toml").unwrap().truth.is_none());
}

#[test]
fn truth_errors_name_the_key() {
    let check = |body: &str, field: &str, kind: ErrorKind| {
        let e = scenario::parse(&doc(body), "t.toml").unwrap_err();
        assert_eq!((e.field.as_str(), e.kind), (field, kind), "{e}");
    };
    check(
        "[truth.vehicel]\nmass = 1.0",
        "truth.vehicel",
        ErrorKind::UnknownKey,
    );
    check(
        "[truth.vehicle]\nmas = 1.0",
        "truth.vehicle.mas",
        ErrorKind::UnknownKey,
    );
    check(
        "[truth.vehicle]\nmass = -1.0",
        "truth.vehicle.mass",
        ErrorKind::Invalid,
    );
    check(
        "[truth.plant]\nmotor_lg = true",
        "truth.plant.motor_lg",
        ErrorKind::UnknownKey,
    );
    let e = scenario::parse(&doc("[truth.vehicel]\nmass = 1.0"), "t.toml").unwrap_err();
    assert!(e.reason.contains("did you mean `vehicle`?"), "{e}");
}

#[test]
fn a_truth_equal_to_the_model_flies_bit_identically() {
    let plain = scenario::parse(&doc(""), "t.toml").unwrap();
    let same = scenario::parse(&doc("[truth.vehicle]\nmass = 0.5"), "t.toml").unwrap();
    let a = fly::fly(&plain, None).unwrap();
    let b = fly::fly(&same, None).unwrap();
    assert_eq!(a.result.log.rows, b.result.log.rows);
}

#[test]
fn a_heavier_truth_leaves_the_lqr_an_altitude_offset() {
    // The feed-forward thrust is the model's weight, m ḡ with m = 0.5 kg. A 15 % heavier
    // vehicle then needs 0.15 m ḡ = 0.74 N more thrust from the state feedback, which
    // without integral action holds a steady offset: the error at the end is vertical,
    // of millimetres to centimetres where the exact model tracks to nanometres.
    let nominal = fly::fly(&scenario::parse(&doc(""), "t.toml").unwrap(), None).unwrap();
    let heavy = fly::fly(
        &scenario::parse(&doc("[truth.vehicle]\nmass = 0.575"), "t.toml").unwrap(),
        None,
    )
    .unwrap();
    assert!(nominal.metrics.rms_position_error_m < 1e-6);
    assert!(
        heavy.metrics.rms_position_error_m > 1e-3,
        "{}",
        heavy.metrics.rms_position_error_m
    );
    let last = heavy.result.log.rows.last().unwrap();
    // NED: heavier sags, so z - z_d > 0, and the offset is mostly vertical.
    assert!(
        last.error[2] > 0.0
            && last.error[2].abs() > 10.0 * last.error[0].abs().max(last.error[1].abs()),
        "{:?}",
        &last.error[..3]
    );
}
