//! Unit tests of the learner's parts that the public API does not reach: the held critic,
//! the value-sign guard, the fused RK4 stage and the stack model against re-evaluation.

use super::run::relative_change;
use super::stack_model::StackModel;
use super::*;
use crate::basis::{Basis, QuadraticBasis};
use crate::integrate::Dopri5Settings;
use crate::learner::config::{OffTrajectory, RunConfig};
use crate::learner::problem::{QuadraticInput, QuadraticState};
use crate::learner::CriticLaw;
use crate::math::DMatrix;
use crate::system::{DynSystem, LinearSystem};
use alloc::vec::Vec;

/// Least-squares policy iteration on a stable 2-state game (`L = 3`) from a warm start
/// that is not the answer, with the stack rules of the default.
fn run(critic: CriticLaw, capacity: usize, off: usize) -> (RunReport, Vec<Real>) {
    let sys = LinearSystem {
        a: DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, 0.0, -2.0]),
        b: DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
        d: DMatrix::from_column_slice(2, 1, &[1.0, 0.0]),
    };
    let basis = QuadraticBasis::new(2);
    let q = QuadraticState(DMatrix::identity(2, 2));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 5.0,
        adversary_bound: None,
    };
    let mut cfg = LearnerConfig {
        critic,
        init: InitialWeights::WarmStart {
            w0: vec![1.0, 0.0, 1.0],
            perturbation: 0.0,
        },
        run: RunConfig {
            step: 0.01,
            duration: 1.0,
        },
        ..LearnerConfig::default()
    };
    cfg.stack.capacity = Some(capacity);
    cfg.stack.off_trajectory = Some(OffTrajectory {
        count: Some(off),
        half_width: vec![1.0],
    });
    let run = OnlineRun::new(pb, cfg, &[1.0, -1.0]).unwrap();
    let w0 = run.driver.initial_critic().to_vec();
    (run.run(), w0)
}

#[test]
fn rank_deficient_stack_holds_the_critic() {
    for critic in [
        CriticLaw::LeastSquares { period: 0.1 },
        CriticLaw::ValueIteration,
    ] {
        // Two slots for L = 3: the stack can never reach full rank.
        let (rep, w0) = run(critic.clone(), 2, 10);
        assert!(rep.diagnostics.stack_rank < 3);
        assert!(rep.diagnostics.critic_held, "{critic:?}");
        assert!(rep.diagnostics.held_updates > 0);
        // Held exactly: the critic rate is identically zero, so RK4 adds nothing.
        assert_eq!(rep.critic, w0, "{critic:?}");
    }
}

#[test]
fn full_rank_stack_starts_learning() {
    for critic in [
        CriticLaw::LeastSquares { period: 0.1 },
        CriticLaw::ValueIteration,
    ] {
        // Ten off-trajectory samples in a unit box: full rank 3 from the start.
        let (rep, w0) = run(critic.clone(), 10, 10);
        assert_eq!(rep.diagnostics.stack_rank, 3);
        assert!(!rep.diagnostics.critic_held, "{critic:?}");
        assert_eq!(rep.diagnostics.held_updates, 0);
        // The warm start (identity) is not the game's value: the weights must move by
        // far more than rounding.
        let d: Real = rep.critic.iter().zip(&w0).map(|(a, b)| (a - b).abs()).sum();
        assert!(d > 1e-2, "{critic:?}: moved {d}");
    }
}

/// Least-squares policy iteration on the unstable scalar plant `ẋ = x + u` (`Q = R = 1`,
/// basis `x²`, no adversary), whose Riccati equation `2p - p² + 1 = 0` has the
/// stabilising root `1 + √2` and the non-stabilising `1 - √2`. Returns the final weight
/// and the rejected-target count.
fn scalar_pi(w0: Real, guard: bool) -> (Real, usize) {
    scalar_pi_with(1.0, 1.0, w0, guard)
}

/// [`scalar_pi`] for `ẋ = a x + u` with state cost `q x²`.
fn scalar_pi_with(a: Real, q: Real, w0: Real, guard: bool) -> (Real, usize) {
    scalar_pi_on(&QuadraticBasis::new(1), a, q, w0, guard, true)
}

/// [`scalar_pi_with`] on `basis` (of the one state), with the far-field test of the guard
/// on or off ([`LearnerConfig::value_sign_far_field`]).
fn scalar_pi_on(
    basis: &(dyn Basis + Sync),
    a: Real,
    q: Real,
    w0: Real,
    guard: bool,
    far_field: bool,
) -> (Real, usize) {
    let sys = LinearSystem {
        a: DMatrix::from_row_slice(1, 1, &[a]),
        b: DMatrix::from_row_slice(1, 1, &[1.0]),
        d: DMatrix::zeros(1, 0),
    };
    let q = QuadraticState(DMatrix::from_row_slice(1, 1, &[q]));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 5.0,
        adversary_bound: None,
    };
    let cfg = LearnerConfig {
        critic: CriticLaw::LeastSquares { period: 0.1 },
        init: InitialWeights::WarmStart {
            w0: vec![w0],
            perturbation: 0.0,
        },
        run: RunConfig {
            step: 0.01,
            duration: 4.0,
        },
        reject_negative_targets: guard,
        value_sign_far_field: far_field,
        ..LearnerConfig::default()
    };
    let rep = OnlineRun::new(pb, cfg, &[0.1]).unwrap().run();
    (rep.critic[0], rep.diagnostics.rejected_targets)
}

#[test]
fn value_sign_guard_rejects_the_evaluation_of_a_destabilising_policy() {
    let root = 1.0 + libm::sqrt(2.0);
    // u = 0 is not stabilising: its policy evaluation 2p + 1 = 0 gives p = -1/2, and
    // policy iteration from there converges to the wrong root 1 - √2 (the greedy policy
    // u = -p x of a negative p pushes the state away).
    let (w, rejected) = scalar_pi(0.0, false);
    assert_eq!(rejected, 0);
    assert!((w - (1.0 - libm::sqrt(2.0))).abs() < 1e-3, "unguarded: {w}");
    // Guarded, every such target is rejected and the critic keeps its weight exactly.
    let (w, rejected) = scalar_pi(0.0, true);
    assert!(rejected > 30, "{rejected}");
    assert_eq!(w, 0.0);
    // From a stabilising start (u = -3x, target (1 + 9)/4 = 2.5 > 0) nothing is rejected
    // and the stabilising root is reached.
    let (w, rejected) = scalar_pi(3.0, true);
    assert_eq!(rejected, 0);
    assert!(
        (w - root).abs() < 1e-3,
        "guarded from a stabilising start: {w}"
    );
}

/// A two-player linear game with `k = g` (`B = D`), reporting the matched adversary
/// when `matched` (the default `false` is always correct).
struct MatchedLinear {
    sys: LinearSystem,
    matched: bool,
}

impl DynSystem for MatchedLinear {
    fn n(&self) -> usize {
        self.sys.n()
    }
    fn m(&self) -> usize {
        self.sys.m()
    }
    fn p(&self) -> usize {
        self.sys.p()
    }
    fn autonomous(&self) -> bool {
        true
    }
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
        self.sys.eval(x, f, g, k);
    }
    fn adversary_matched(&self) -> bool {
        self.matched
    }
}

fn matched_linear(matched: bool) -> MatchedLinear {
    let b = DMatrix::from_row_slice(3, 2, &[0.0, 1.0, 1.0, 0.0, 0.5, -1.0]);
    MatchedLinear {
        sys: LinearSystem {
            a: DMatrix::from_row_slice(3, 3, &[-1.0, 1.0, 0.0, 0.0, -2.0, 1.0, 0.3, 0.0, -1.5]),
            b: b.clone(),
            d: b,
        },
        matched,
    }
}

/// Least squares with exploration on (so the probe enters every stage), warm start
/// identity-like, 3 states.
fn explored_config() -> LearnerConfig {
    LearnerConfig {
        critic: CriticLaw::LeastSquares { period: 0.1 },
        init: InitialWeights::WarmStart {
            w0: vec![1.0, 0.0, 0.0, 1.0, 0.0, 1.0],
            perturbation: 0.1,
        },
        exploration: super::super::config::Exploration {
            amplitude: 0.2,
            terms: 3,
            freq_min: 1.0,
            freq_max: 9.0,
            until: 10.0,
        },
        ..LearnerConfig::default()
    }
}

/// `inputs_and_step` (the first RK4 stage shares the inputs' evaluation) gives exactly
/// what `inputs` followed by `rk4.step` over `derivative` gives, with stack offers and
/// least-squares updates in between, for the matched shortcut on and off.
#[test]
fn inputs_and_step_is_bit_identical_to_separate_calls() {
    for matched in [false, true] {
        let sys = matched_linear(matched);
        let basis = QuadraticBasis::new(3);
        let q = QuadraticState(DMatrix::identity(3, 3));
        let r = QuadraticInput::scalar(2, 1.0).unwrap();
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: &r,
            gamma: 3.0,
            adversary_bound: None,
        };
        let x0 = [0.4, -0.3, 0.2];
        let mut a = OnlineLearner::new(pb, explored_config()).unwrap();
        let mut b = OnlineLearner::new(pb, explored_config()).unwrap();
        let (mut ya, mut yb) = (a.initial_state(&x0).unwrap(), b.initial_state(&x0).unwrap());
        let (mut rka, mut rkb) = (Rk4::new(&ya), Rk4::new(&yb));
        let w0 = ya.as_slice()[3..].to_vec();
        let h = 0.01;
        for step in 0..60 {
            let t = step as Real * h;
            if step % 10 == 0 {
                a.sample(t, ya.as_slice());
                b.sample(t, yb.as_slice());
                a.update_targets(t, ya.as_slice());
                b.update_targets(t, yb.as_slice());
            }
            let (mut ua, mut da) = ([0.0; 2], [0.0; 2]);
            a.inputs(t, ya.as_slice(), &mut ua, &mut da);
            rka.step(
                |tt, y: &DVector<Real>, dy: &mut DVector<Real>| {
                    a.derivative(tt, y.as_slice(), dy.as_mut_slice())
                },
                t,
                &mut ya,
                h,
            );
            let (mut ub, mut db) = ([0.0; 2], [0.0; 2]);
            b.inputs_and_step(&mut rkb, t, &mut yb, h, &mut ub, &mut db);
            assert_eq!(
                ua.map(Real::to_bits),
                ub.map(Real::to_bits),
                "u at step {step}"
            );
            assert_eq!(
                da.map(Real::to_bits),
                db.map(Real::to_bits),
                "d at step {step}"
            );
            let bits = |y: &DVector<Real>| y.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&ya), bits(&yb), "y after step {step}");
        }
        // The weights moved: the comparison is not between two frozen states.
        let moved: Real = ya.as_slice()[3..]
            .iter()
            .zip(&w0)
            .map(|(a, b)| (a - b).abs())
            .sum();
        assert!(moved > 1e-3, "weights moved by {moved}");
    }
}

/// `inputs_and_weight_step` gives exactly the inputs and weights of `inputs_and_step`
/// and holds the state when the weight rates do not read it (least squares, greedy
/// actors); with law (35), whose rate reads the current point, it is `inputs_and_step`.
#[test]
fn weight_step_matches_the_full_step_in_inputs_and_weights() {
    let sys = matched_linear(true);
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(2, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 3.0,
        adversary_bound: None,
    };
    let gradient = LearnerConfig {
        critic: CriticLaw::Gradient,
        ..explored_config()
    };
    for (cfg, state_free) in [(explored_config(), true), (gradient, false)] {
        let x0 = [0.4, -0.3, 0.2];
        let mut a = OnlineLearner::new(pb, cfg.clone()).unwrap();
        let mut b = OnlineLearner::new(pb, cfg).unwrap();
        assert_eq!(b.weight_rates_state_free(), state_free);
        let (mut ya, mut yb) = (a.initial_state(&x0).unwrap(), b.initial_state(&x0).unwrap());
        let (mut rka, mut rkb) = (Rk4::new(&ya), Rk4::new(&yb));
        let w0 = ya.as_slice()[3..].to_vec();
        let bits = |v: &[Real]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let h = 0.01;
        for step in 0..60 {
            let t = step as Real * h;
            // A measured state, as a controller sets it every period.
            let x = [0.4 - 0.005 * t, -0.3 + 0.002 * step as Real, 0.2];
            ya.as_mut_slice()[..3].copy_from_slice(&x);
            yb.as_mut_slice()[..3].copy_from_slice(&x);
            if step % 10 == 0 {
                for (l, y) in [(&mut a, &ya), (&mut b, &yb)] {
                    l.sample(t, y.as_slice());
                    l.update_targets(t, y.as_slice());
                }
            }
            let (mut ua, mut da) = ([0.0; 2], [0.0; 2]);
            a.inputs_and_step(&mut rka, t, &mut ya, h, &mut ua, &mut da);
            let (mut ub, mut db) = ([0.0; 2], [0.0; 2]);
            b.inputs_and_weight_step(&mut rkb, t, &mut yb, h, &mut ub, &mut db);
            assert_eq!(bits(&ua), bits(&ub), "u at step {step}");
            assert_eq!(bits(&da), bits(&db), "d at step {step}");
            assert_eq!(
                bits(&ya.as_slice()[3..]),
                bits(&yb.as_slice()[3..]),
                "W {step}"
            );
            if state_free {
                assert_eq!(bits(&yb.as_slice()[..3]), bits(&x), "state held");
            } else {
                assert_eq!(bits(&ya.as_slice()[..3]), bits(&yb.as_slice()[..3]));
            }
        }
        let moved: Real = ya.as_slice()[3..]
            .iter()
            .zip(&w0)
            .map(|(a, b)| (a - b).abs())
            .sum();
        assert!(moved > 1e-3, "weights moved by {moved}");
    }
}

/// The matched shortcut (`kᵀ∇V` taken from `gᵀ∇V`) changes no bit of the inputs or of
/// the learner's trajectory.
#[test]
fn matched_adversary_shortcut_is_exact() {
    for bound in [None, Some(&[0.05, 0.02][..])] {
        matched_adversary_shortcut_is_exact_with(bound);
    }
}

fn matched_adversary_shortcut_is_exact_with(bound: Option<&[Real]>) {
    let run = |matched: bool| {
        let sys = matched_linear(matched);
        let basis = QuadraticBasis::new(3);
        let q = QuadraticState(DMatrix::identity(3, 3));
        let r = QuadraticInput::scalar(2, 1.0).unwrap();
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: &r,
            gamma: 3.0,
            adversary_bound: bound,
        };
        let mut l = OnlineLearner::new(pb, explored_config()).unwrap();
        let mut y = l.initial_state(&[0.4, -0.3, 0.2]).unwrap();
        let mut rk = Rk4::new(&y);
        let mut out = Vec::new();
        for step in 0..30 {
            let (mut u, mut d) = ([0.0; 2], [0.0; 2]);
            l.inputs_and_step(&mut rk, step as Real * 0.01, &mut y, 0.01, &mut u, &mut d);
            out.extend(u.iter().chain(&d).map(|v| v.to_bits()));
        }
        out.extend(y.iter().map(|v| v.to_bits()));
        out
    };
    assert_eq!(run(true), run(false));
}

/// The scalar plant's `x²` basis, but claiming a value that is negative far out (leading
/// form `-1`) and knowing no exact form, so that only the far-field test can reject.
struct NegativeFarOut(QuadraticBasis);

impl Basis for NegativeFarOut {
    fn dim(&self) -> usize {
        1
    }
    fn len(&self) -> usize {
        1
    }
    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        self.0.eval(x, phi)
    }
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        self.0.jacobian(x, jac)
    }
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        self.0.write_name(i, out)
    }
    fn leading_quadratic_form(&self, _w: &[Real], p: &mut [Real]) -> bool {
        p[0] = -1.0;
        true
    }
}

/// The far-field test rejects every target whose leading form is indefinite, however
/// positive the value is at the stack points; without it (`value_sign_far_field = false`)
/// the same stabilising start reaches the Riccati root `1 + √2` with nothing rejected.
#[test]
fn the_far_field_test_is_the_one_the_config_turns_off() {
    let basis = NegativeFarOut(QuadraticBasis::new(1));
    let (w, rejected) = scalar_pi_on(&basis, 1.0, 1.0, 3.0, true, true);
    assert!(rejected > 30, "{rejected}");
    assert_eq!(w, 3.0);
    let (w, rejected) = scalar_pi_on(&basis, 1.0, 1.0, 3.0, true, false);
    assert_eq!(rejected, 0);
    assert!((w - (1.0 + libm::sqrt(2.0))).abs() < 1e-3, "{w}");
}

/// A zero value is nonnegative: with no state cost and `u = 0` on a stable plant every
/// target is exactly `V̂ = 0`, and none is rejected.
#[test]
fn value_sign_guard_accepts_a_zero_value() {
    let (w, rejected) = scalar_pi_with(-1.0, 0.0, 0.0, true);
    assert_eq!((w, rejected), (0.0, 0));
}

/// [`QuadraticInput`] without [`InputCost::quadratic_inverse`]: the stack model must
/// then take its per-point path.
struct OpaqueCost(QuadraticInput);

impl crate::learner::InputCost for OpaqueCost {
    fn m(&self) -> usize {
        self.0.m()
    }
    fn greedy(&self, c: &[Real], u: &mut [Real]) {
        self.0.greedy(c, u);
    }
    fn cost(&self, u: &[Real]) -> Real {
        self.0.cost(u)
    }
}

/// The stack model's rates (its quadratic form, its per-point sum, and the per-point sum
/// with a bounded adversary, which has no quadratic form) equal the re-evaluated rates of
/// `derivative` at random weights and states, after stack changes. Same algebra, other
/// summation order: the terms are O(1) to O(10) over 60 points, so rounding stays below
/// 1e-13 of the rate's scale; 1e-11 leaves margin and still fails on any wrong term (they
/// are O(1)). The box `[0.02, 0.02]` binds at these weights (`d = kᵀ∇V/(2γ²)` is O(0.05)),
/// checked by the rates differing from the unbounded game's.
#[test]
fn stack_model_rates_equal_the_reevaluated_rates() {
    use crate::learner::InputCost;
    let sys = matched_linear(false);
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let quad = QuadraticInput::scalar(2, 1.5).unwrap();
    let opaque = OpaqueCost(QuadraticInput::scalar(2, 1.5).unwrap());
    let bound = [0.02, 0.02];
    for (cost, quadratic, adversary_bound) in [
        (&quad as &(dyn InputCost + Sync), true, None),
        (&opaque as &(dyn InputCost + Sync), false, None),
        (&quad as &(dyn InputCost + Sync), false, Some(&bound[..])),
    ] {
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: cost,
            gamma: 3.0,
            adversary_bound,
        };
        let unbounded = Problem {
            adversary_bound: None,
            ..pb
        };
        let mut free = OnlineLearner::new(unbounded, LearnerConfig::default()).unwrap();
        free.initial_state(&[0.4, -0.3, 0.2]).unwrap();
        let mut d_free = vec![0.0; free.layout().len()];
        let mut clamped = 0;
        let cfg = LearnerConfig::default();
        let mut l = OnlineLearner::new(pb, cfg).unwrap();
        let mut y = l.initial_state(&[0.4, -0.3, 0.2]).unwrap();
        assert!(l.has_stack_model());
        let model = StackModel::new(&pb, &l.layout(), l.stack().capacity());
        assert_eq!(model.quad.is_some(), quadratic);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut d_ref, mut d_mod) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        for k in 0..20 {
            for v in y.as_mut_slice().iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
            let t = 0.1 * k as Real;
            l.sample(t, y.as_slice());
            l.derivative(t, y.as_slice(), &mut d_ref);
            l.derivative_with_model(t, y.as_slice(), &mut d_mod);
            let scale = d_ref.iter().fold(1.0, |m: Real, v| m.max(v.abs()));
            for (a, b) in d_ref.iter().zip(&d_mod) {
                assert!(
                    (a - b).abs() <= 1e-11 * scale,
                    "{a} vs {b} (quadratic {quadratic})"
                );
            }
            assert!(d_ref[3..].iter().any(|v| v.abs() > 1e-3), "weights move");
            free.sample(t, y.as_slice());
            free.derivative(t, y.as_slice(), &mut d_free);
            if d_free
                .iter()
                .zip(&d_ref)
                .any(|(a, b)| (a - b).abs() > 1e-6 * scale)
            {
                clamped += 1;
            }
        }
        match adversary_bound {
            None => assert_eq!(clamped, 0),
            Some(_) => assert!(clamped > 0, "the box never bound"),
        }
    }
}

/// The clamp into the box is the maximiser of the adversary's part of the Hamiltonian,
/// `c d - γ² d²` per channel, over `|d| <= b` (eq. 21 with the box): checked against a
/// grid of 2001 points of each box, which it must match or beat.
#[test]
fn clamped_adversary_maximises_the_hamiltonian_over_the_box() {
    let sys = matched_linear(false);
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(2, 1.0).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..200 {
        let gamma: Real = rng.random_range(0.5..4.0);
        let bound = [rng.random_range(0.01..2.0), Real::INFINITY];
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: &r,
            gamma,
            adversary_bound: Some(&bound),
        };
        let c: Real = rng.random_range(-20.0..20.0);
        let h = |d: Real| c * d - gamma * gamma * d * d;
        let mut d = [c / (2.0 * gamma * gamma), c / (2.0 * gamma * gamma)];
        pb.clamp_adversary(&mut d);
        let b = bound[0];
        let best_grid = (0..=2000)
            .map(|i| -b + 2.0 * b * i as Real / 2000.0)
            .map(h)
            .fold(Real::NEG_INFINITY, Real::max);
        assert!(d[0].abs() <= b);
        assert!(h(d[0]) >= best_grid - 1e-12 * best_grid.abs().max(1.0));
        // The unbounded channel keeps the unconstrained maximiser.
        assert_eq!(d[1], c / (2.0 * gamma * gamma));
    }
}

/// Dopri5 with the convergence stop ends before the horizon with `Converged`, at the
/// weights of the RK4 run to the horizon to within the settle tolerance's reach
/// (`1e-5` relative change over the window leaves at most about that much to go, so
/// `1e-4` relative), and reruns bit-identically.
#[test]
fn adaptive_run_stops_at_convergence() {
    let sys = matched_linear(false);
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(2, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 3.0,
        adversary_bound: None,
    };
    let x0 = [0.4, -0.3, 0.2];
    let cfg = LearnerConfig::default();
    let reference = OnlineRun::new(pb, cfg.clone(), &x0).unwrap().run();
    assert_eq!(reference.status, RunStatus::Converged);
    let fast = || {
        OnlineRun::new(pb, cfg.clone(), &x0)
            .unwrap()
            .with_integration(Integration::adaptive())
            .unwrap()
            .with_stop(Stop::Converged)
            .run()
    };
    let a = fast();
    assert_eq!(a.status, RunStatus::Converged);
    assert!(
        a.diagnostics.t_end < cfg.run.duration - 1.0,
        "{}",
        a.diagnostics.t_end
    );
    assert!(a.diagnostics.weight_change <= cfg.criteria.settle_tol);
    let err = relative_change(&reference.critic, &a.critic);
    assert!(err < 1e-4, "{err}");
    assert_eq!(a, fast());
    // To the horizon, Dopri5 reaches the RK4 run's equilibrium to rounding.
    let full = OnlineRun::new(pb, cfg.clone(), &x0)
        .unwrap()
        .with_integration(Integration::adaptive())
        .unwrap()
        .run();
    assert!(relative_change(&reference.critic, &full.critic) < 1e-9);
    // Invalid settings are an error naming the field.
    let bad = Integration::Dopri5(Dopri5Settings::with_tolerances(-1.0, 1e-9));
    let e = OnlineRun::new(pb, cfg, &x0).unwrap().with_integration(bad);
    assert_eq!(e.err().map(|e| e.field), Some("rtol".into()));
}
