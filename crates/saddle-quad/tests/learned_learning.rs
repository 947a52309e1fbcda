//! The "not learned" rule of `StackDiagnostics::learning`: more than
//! `NOT_LEARNED_FRACTION` of the least-squares targets held or rejected, or the critic
//! still held at the end, and nothing else.

use saddle_core::learner::LsCounts;
use saddle_quad::controllers::learned::{Learning, StackDiagnostics, NOT_LEARNED_FRACTION};

fn diagnostics(
    held: usize,
    rejected: usize,
    targets: usize,
    critic_held: bool,
) -> StackDiagnostics {
    StackDiagnostics {
        len: 234,
        capacity: 234,
        rank: 78,
        sigma_min: 1.0,
        condition: 10.0,
        trajectory_admitted: 0,
        trajectory_offered: 0,
        held_updates: held,
        rejected_targets: rejected,
        ls: LsCounts::default(),
        target_updates: targets,
        critic_held,
    }
}

#[test]
fn half_skipped_is_learned_more_is_not() {
    assert_eq!(NOT_LEARNED_FRACTION, 0.5);
    assert_eq!(diagnostics(0, 0, 601, false).learning(), Learning::Learned);
    // Exactly half: the critic followed its data half the time, still "learned".
    assert_eq!(
        diagnostics(150, 150, 600, false).learning(),
        Learning::Learned
    );
    // One more: not learned, whichever way the targets were skipped.
    for (held, rejected) in [(301, 0), (0, 301), (151, 150)] {
        assert_eq!(
            diagnostics(held, rejected, 600, false).learning(),
            Learning::NotLearned {
                held,
                rejected,
                targets: 600,
                held_at_end: false
            },
            "{held} held, {rejected} rejected"
        );
    }
}

#[test]
fn a_critic_held_at_the_end_did_not_learn_whatever_the_counts() {
    // Value iteration computes no targets; a critic held at the end never left its start.
    assert_eq!(
        diagnostics(3, 0, 0, true).learning(),
        Learning::NotLearned {
            held: 3,
            rejected: 0,
            targets: 0,
            held_at_end: true
        }
    );
    assert_eq!(diagnostics(3, 0, 0, false).learning(), Learning::Learned);
    assert_eq!(Learning::Learned.as_str(), "learned");
    assert_eq!(
        diagnostics(0, 0, 10, true).learning().as_str(),
        "not learned"
    );
}
