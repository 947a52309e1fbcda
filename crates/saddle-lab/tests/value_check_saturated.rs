//! The value check in saturated coordinates (`check_file_saturated`), on the shipped file,
//! without and with its kinematic value term.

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
    let sat = check_file_saturated(&file, 0.02, 3, &settings(), &[INF; 12], false).unwrap();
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
    let c = check_file_saturated(&file, 1.0, 4, &settings(), &widths, false).unwrap();
    for v in [&c.critic, &c.gare] {
        assert_eq!(v.diverged, 0, "{:?}", v.rollouts);
        assert!(v.median > 0.5, "median {}", v.median);
        for r in &v.rollouts {
            assert!(r.predicted > 0.0 && r.predicted < r.actual, "{r:?}");
        }
    }
    let mut bad = widths;
    bad[6] = -1.0;
    let err = check_file_saturated(&file, 1.0, 4, &settings(), &bad, false).unwrap_err();
    assert!(err.to_string().contains("c[6]"), "{err}");
}

/// With the file's kinematic value term the greedy pair is the same (the term reads the
/// position and attitude errors, where the input maps have no rows), so every return is the
/// same to the bit and only the prediction moves, by `ψ(e₀) > 0`, toward the return: on these
/// four points the error falls at each (measured from 96-100 % to 11-57 %) and the median
/// from above 50 % to below it. Asking for the term in coordinates it was not fitted in is
/// refused, naming the key.
#[test]
fn the_kinematic_value_term_moves_the_value_not_the_pair() {
    let file = CriticFile::shipped().unwrap();
    let widths = file.kinematic_value.as_ref().unwrap().widths();
    let without = check_file_saturated(&file, 1.0, 4, &settings(), &widths, false).unwrap();
    let with = check_file_saturated(&file, 1.0, 4, &settings(), &widths, true).unwrap();
    assert!(with.kinematic_value && !without.kinematic_value);
    assert_eq!(with.gare, without.gare);
    for (a, b) in with.critic.rollouts.iter().zip(&without.critic.rollouts) {
        assert_eq!(a.actual.to_bits(), b.actual.to_bits());
        assert!(a.predicted > b.predicted, "{a:?} {b:?}");
        assert!(a.relative_error() < b.relative_error(), "{a:?} {b:?}");
    }
    assert!(with.critic.median < 0.5 && without.critic.median > 0.5);
    let mut other = widths;
    other[0] = 2.0;
    let err = check_file_saturated(&file, 1.0, 4, &settings(), &other, true).unwrap_err();
    assert!(err.to_string().contains("kinematic_value"), "{err}");
}
