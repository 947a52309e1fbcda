//! `sim.initial.spread`: seeded random starts. The loop adds a uniform draw from the run's
//! seed to the start; the first logged error is the draw itself when the start is on the
//! reference, the same seed gives the same start bit for bit, and every draw is checked
//! against the ground when the file is read.

use saddle_lab::pretrain::Envelope;
use saddle_lab::scenario::{self, fly, ErrorKind};

fn doc(seed: u64, spread: &str, altitude: f64) -> String {
    format!(
        "schema_version = 1\nseed = {seed}\n\
         [reference]\nkind = \"hover\"\nposition = [0.0, 0.0, {}]\n\
         [controller]\nkind = \"lqr\"\n[adversary]\nkind = \"none\"\n\
         [sim]\nduration = 0.01\nmetrics_window = 0.01\n\
         [sim.initial]\non_reference = true\nspread = {spread}\n",
        -altitude
    )
}

fn first_error(seed: u64, spread: &str) -> [f64; 12] {
    let s = scenario::parse(&doc(seed, spread, 40.0), "spread.toml").unwrap();
    let f = fly::fly(&s, None).unwrap();
    f.result.log.rows[0].error
}

/// The start is the reference plus the draw, so `e(0)` is the draw: inside the envelope,
/// equal (to rounding of `x_d + d − x_d`, 1e-12 on 40 m) to `InitialState::drawn_offset`,
/// and bit-identical for the same seed.
#[test]
fn the_first_error_is_the_seeded_draw_inside_the_envelope() {
    let hw = Envelope::mission().half_widths();
    let s = scenario::parse(&doc(7, "\"envelope\"", 40.0), "spread.toml").unwrap();
    assert_eq!(s.sim.initial.spread, Some(hw));
    let d = s.sim.initial.drawn_offset(7);
    let e = first_error(7, "\"envelope\"");
    for i in 0..12 {
        assert!(e[i].abs() <= hw[i], "e[{i}] = {} outside {}", e[i], hw[i]);
        assert!(
            (e[i] - d[i]).abs() < 1e-12,
            "e[{i}] = {} against {}",
            e[i],
            d[i]
        );
    }
    assert_eq!(e, first_error(7, "\"envelope\""), "same seed, same start");
    let other = first_error(8, "\"envelope\"");
    assert!(
        (0..12).all(|i| other[i] != e[i]),
        "another seed draws every component anew"
    );
    // A zero half-width leaves its component on the reference.
    let mut only_x = [0.0; 12];
    only_x[0] = 3.0;
    let text = format!("{only_x:?}");
    let e = first_error(7, &text);
    assert!(e[0] != 0.0 && e[0].abs() <= 3.0);
    assert!(e[1..].iter().all(|x| x.abs() < 1e-12), "{e:?}");
}

/// Bad spreads are errors naming the key: an unknown word, a negative or non-finite
/// half-width, and a spread whose lowest draw starts below the ground (25 m down from a hover
/// at 24 m), whatever this seed draws.
#[test]
fn bad_spreads_name_the_key() {
    let err = |text: &str| scenario::parse(text, "spread.toml").unwrap_err();
    let e = err(&doc(0, "\"everywhere\"", 40.0));
    assert_eq!(e.kind, ErrorKind::Invalid);
    assert_eq!(e.field, "sim.initial.spread");
    let mut neg = [0.0; 12];
    neg[4] = -0.1;
    let e = err(&doc(0, &format!("{neg:?}"), 40.0));
    assert!(e.field.ends_with("initial.spread[4]"), "{}", e.field);
    assert!(e.to_string().contains(">= 0"), "{e}");
    let e = err(&doc(0, "\"envelope\"", 24.0));
    assert_eq!(e.field, "sim.initial.spread[2]");
    assert!(e.to_string().contains("below the ground"), "{e}");
}
