//! The update step never allocates: derivative, stack sampling (admission and
//! replacement, the stack's scan) and least-squares target updates, counted by `allocation-counter`.

// Tests read best as "the default, with this one change".
#![allow(clippy::field_reassign_with_default)]

use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    ActorKind, Admission, CriticLaw, HistoryStack, LearnerConfig, OnlineLearner, Problem,
    QuadraticInput, QuadraticState, Replay,
};
use saddle_core::math::{DMatrix, DVector};
use saddle_core::system::LinearSystem;
mod counting_alloc;
use counting_alloc::allocations;
fn update_step_does_not_allocate() {
    let sys = LinearSystem {
        a: DMatrix::from_row_slice(
            3,
            3,
            &[
                -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
            ],
        ),
        b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
        d: DMatrix::from_column_slice(3, 1, &[1.0, 0.0, 0.0]),
    };
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 5.0,
        adversary_bound: None,
    };
    let laws = [
        CriticLaw::ValueIteration,
        CriticLaw::LeastSquares { period: 0.1 },
        CriticLaw::Gradient,
    ];
    for critic in laws {
        for replay in [Replay::Recorded, Replay::Reevaluated] {
            for actor in [
                ActorKind::Paper,
                ActorKind::GradientStructured,
                ActorKind::Greedy,
            ] {
                let mut cfg = LearnerConfig::default();
                cfg.critic = critic.clone();
                cfg.replay = replay;
                cfg.actor = actor;
                // Small capacity so the loop below also exercises replacement.
                cfg.stack.capacity = Some(8);
                let mut l = OnlineLearner::new(pb, cfg).unwrap();
                let mut y = l.initial_state(&[1.0, -1.0, 0.5]).unwrap();
                let mut dy = y.clone();
                let info = allocations(|| {
                    for k in 0..50 {
                        let t = k as f64 * 0.01;
                        l.sample(t, y.as_slice());
                        l.update_targets(t, y.as_slice());
                        l.derivative(t, y.as_slice(), dy.as_mut_slice());
                        y.axpy(0.01, &dy, 1.0);
                        // Move the state around so new points are offered.
                        y[0] = (t * 7.0).sin();
                        y[1] = (t * 3.0).cos();
                    }
                });
                assert_eq!(info, 0, "{critic:?} {replay:?} {actor:?} allocated");
            }
        }
    }
    // The counter is live in this binary (so the zeros above mean something).
    let probe = allocations(|| {
        std::hint::black_box(vec![1.0_f64; 8]);
    });
    assert!(probe >= 1);
}

/// Offers into a full stack (the scan, its bisection, the confirming decomposition and the
/// commit of a replacement) and the σ queries after fills never allocate.
fn stack_offers_do_not_allocate() {
    let (l, cap) = (6, 9);
    let mut s = HistoryStack::new(1, l, cap, 1e-6);
    let mut v: u64 = 17;
    let mut next = move || {
        v = v
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((v >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut points = vec![[0.0; 6]; 400];
    for p in &mut points {
        for c in p.iter_mut() {
            *c = next();
        }
    }
    let mut replaced = 0;
    let info = allocations(|| {
        for p in &points {
            if let Admission::Replaced(_) = s.offer(&[0.0], p, 0.0, p) {
                replaced += 1;
            }
            std::hint::black_box(s.sigma_min());
        }
    });
    assert_eq!(info, 0, "stack offers allocated");
    assert!(replaced > 0, "no replacement exercised");
}

/// The synchronous actor-critic's right-hand side never allocates, probe on, zero-sum form
/// (the most work per call), with either probe form; nor do the Dopri5 steps over it (the
/// default integrator of its run).
fn synchronous_derivative_does_not_allocate() {
    use saddle_core::integrate::{Dopri5, Dopri5Settings};
    use saddle_core::synchronous::{SyncLearner, SyncProbeForm, SyncProblem, SyncSettings};
    let sys = LinearSystem {
        a: DMatrix::from_row_slice(3, 3, &[-1.0, 0.9, 0.0, 0.8, -1.0, -0.2, 0.0, 0.0, -1.0]),
        b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
        d: DMatrix::from_column_slice(3, 1, &[1.0, 0.0, 0.0]),
    };
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = DMatrix::from_element(1, 1, 1.0);
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        r: &r,
        gamma: 5.0,
    };
    for form in [SyncProbeForm::PowerSines, SyncProbeForm::Sines] {
        let s = SyncSettings {
            probe_form: form,
            ..SyncSettings::default()
        };
        let mut l = SyncLearner::new(pb, s, &[1.0, -1.0, 0.5]).unwrap();
        let mut y = l.initial_state().clone();
        let mut dy = y.clone();
        let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(1e-6, 1e-9)).unwrap();
        let info = allocations(|| {
            for k in 0..50 {
                let t = k as f64 * 0.01;
                l.derivative(t, y.as_slice(), dy.as_mut_slice());
                y.axpy(0.01, &dy, 1.0);
            }
            let report = dp.integrate(
                |t, y: &DVector<f64>, dy: &mut DVector<f64>| {
                    l.derivative(t, y.as_slice(), dy.as_mut_slice())
                },
                0.5,
                &mut y,
                1.5,
            );
            assert!(report.is_success());
        });
        assert_eq!(info, 0, "synchronous derivative allocated ({form:?})");
    }
}

/// Runs without the libtest harness (`harness = false` in Cargo.toml): the harness's main
/// thread allocates while a test starts (spawning it, recording it as running), and on a
/// loaded machine that lands inside the process-wide count (seen once: 4 allocations).
fn main() {
    update_step_does_not_allocate();
    println!("learner_alloc: update_step_does_not_allocate ok");
    stack_offers_do_not_allocate();
    println!("learner_alloc: stack_offers_do_not_allocate ok");
    synchronous_derivative_does_not_allocate();
    println!("learner_alloc: synchronous_derivative_does_not_allocate ok");
}
