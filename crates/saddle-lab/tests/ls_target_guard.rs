//! The value-sign guard of the least-squares critic (`LearnerConfig::reject_negative_targets`,
//! DESIGN.md §4) on the stack that made it necessary: the paper's mission with a history stack
//! of exactly L = 78 points, all 78 off-trajectory samples (trajectory points are offered only
//! inside the sample box, which the vehicle reaches late, so the stack stays at those 78).
//!
//! The exactly determined fit interpolates the basis's model error: its targets are positive
//! at all 78 points while their `P` is indefinite, so they are not value functions. The guard
//! rejects every such target, the critic keeps its stabilising warm start, and the mission
//! completes. Without the guard the critic follows them: at 6 s its `P` has a negative
//! eigenvalue (measured −0.110, largest 9.2). The vehicle survives that only because the
//! current point, far outside the sample box, is kept out of the fit as the stack's samples
//! are (`LearnerDriver::schedule`'s gate); with it in the fit the same targets tilted the
//! vehicle past 80° within 4 s. Both runs are flown here, so the test fails if the guard
//! stops rejecting or if the unguarded fit stops being the non-value it guards against.

use saddle_lab::scenario;
use saddle_lab::sim::SimStatus;
use saddle_quad::flatness::DEFAULT_MAX_TILT;
use std::path::Path;

/// The shipped small-buffer study with 78 off-trajectory samples instead of 52, flown 6 s
/// (past the unguarded divergence), with `extra` appended to `[controller.learner]`.
fn exactly_determined(extra: &str) -> scenario::Scenario {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/buffer_small.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let edited = text.replace("count = 52", "count = 78");
    assert_ne!(edited, text, "the shipped file changed: update this test");
    let edited = format!("{edited}\n[controller.learner]\n{extra}\n");
    scenario::parse(&edited, "buffer_78_of_78")
        .unwrap()
        .with_duration(6.0)
        .unwrap()
}

#[test]
fn guard_rejects_the_exactly_determined_fit_and_the_mission_completes() {
    let f = scenario::fly::fly(&exactly_determined(""), None).unwrap_or_else(|e| panic!("{e}"));
    let st = f.stack.expect("learned controller");
    println!(
        "guarded: {:?}, max tilt {:.2} deg, stack {}/{} rank {} cond {:.2e}, held {}, rejected {}",
        f.result.status,
        f.result.stats.max_tilt.to_degrees(),
        st.len,
        st.capacity,
        st.rank,
        st.condition,
        st.held_updates,
        st.rejected_targets
    );
    assert!(
        matches!(f.result.status, SimStatus::Completed),
        "{:?}",
        f.result.status
    );
    assert!(f.result.stats.max_tilt <= DEFAULT_MAX_TILT);
    // Full rank (so the hold rule does not apply) and every target rejected: 6 s at 0.1 s.
    assert_eq!((st.len, st.rank, st.held_updates), (78, 78, 0));
    assert!(st.rejected_targets >= 55, "{}", st.rejected_targets);
    let (initial, end) = f.critic_rel_error.unwrap();
    assert_eq!(initial, end, "the critic keeps its warm start");
}

#[test]
fn without_the_guard_the_critic_is_not_a_value() {
    let s = exactly_determined("reject_negative_targets = false");
    let f = scenario::fly::fly(&s, None).unwrap_or_else(|e| panic!("{e}"));
    let st = f.stack.expect("learned controller");
    println!(
        "unguarded: {:?}, max tilt {:.2} deg, rejected {}",
        f.result.status,
        f.result.stats.max_tilt.to_degrees(),
        st.rejected_targets
    );
    let w = f.critic_weights.as_ref().expect("learned controller");
    let p = saddle_core::basis::QuadraticBasis::new(12)
        .p_from_weights(&w[..78])
        .unwrap();
    let eig = p.symmetric_eigenvalues();
    println!(
        "unguarded P eigenvalues in [{:.3}, {:.3}]",
        eig.min(),
        eig.max()
    );
    assert_eq!(st.rejected_targets, 0);
    // Measured −0.110: a tenth of it is far above the rounding of a 12 x 12 eigensolve.
    assert!(eig.min() < -0.01, "P is indefinite: {}", eig.min());
}
