//! The value check in saturated coordinates (`check_file_saturated`), on the shipped file.

use saddle_lab::critic_file::CriticFile;
use saddle_lab::pretrain::measure::{check_file, check_file_saturated, RolloutSettings};

const INF: f64 = f64::INFINITY;

fn settings() -> RolloutSettings {
    RolloutSettings {
        tail_tolerance: 1e-4,
        ..RolloutSettings::default()
    }
}

/// With every width infinite the coordinates are the identity (`c tanh(x/c) → x`), so the
/// check is `check_file`'s, rollout for rollout and bit for bit.
#[test]
fn infinite_widths_are_the_plain_check() {
    let file = CriticFile::shipped().unwrap();
    let plain = check_file(&file, 0.02, 3, &settings()).unwrap();
    let sat = check_file_saturated(&file, 0.02, 3, &settings(), &[INF; 12]).unwrap();
    assert_eq!(plain, sat);
}

/// In the global study's coordinates both critics' greedy pairs return from points of the
/// whole envelope, where the plain pairs leave the game's domain (99 of 100 in the study),
/// and the value they predict is far below the return (the study measures 99 % at the
/// median): bounded in the saturated position errors, `V̂` cannot hold the cost of a 25 m
/// return. Four held-out points; a bad width is refused with the field named.
#[test]
fn in_the_study_coordinates_the_pairs_return_from_the_whole_envelope() {
    let file = CriticFile::shipped().unwrap();
    let widths = [1.0, 1.0, 5.0, INF, INF, INF, 1.0, 1.0, 3.0, INF, INF, INF];
    let c = check_file_saturated(&file, 1.0, 4, &settings(), &widths).unwrap();
    for v in [&c.critic, &c.gare] {
        assert_eq!(v.diverged, 0, "{:?}", v.rollouts);
        assert!(v.median > 0.5, "median {}", v.median);
        for r in &v.rollouts {
            assert!(r.predicted > 0.0 && r.predicted < r.actual, "{r:?}");
        }
    }
    let mut bad = widths;
    bad[6] = -1.0;
    let err = check_file_saturated(&file, 1.0, 4, &settings(), &bad).unwrap_err();
    assert!(err.to_string().contains("c[6]"), "{err}");
}
