//! Re-evaluated replay reuses `f, g, k, Q` at the stored states of an autonomous system
//! ([`DynSystem::autonomous`]). The reuse must be invisible: the same run with the same
//! system declared non-autonomous (evaluated afresh every time) gives the same bits, for
//! every critic law that re-evaluates the stack.

use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    ActorKind, CriticLaw, LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState,
    Replay, RunConfig,
};
use saddle_core::math::{DMatrix, Real, SMatrix, SVector};
use saddle_core::system::{AsDyn, ControlAffine, DynSystem};

/// The Vamvoudakis-Lewis 2012 nonlinear zero-sum example's maps: trigonometric, so a stale
/// cache entry would show.
#[derive(Clone, Copy)]
struct Vl2012;

impl ControlAffine<2, 1, 1> for Vl2012 {
    fn f(&self, x: &SVector<Real, 2>) -> SVector<Real, 2> {
        let c = (2.0 * x[0]).cos() + 2.0;
        let s = (4.0 * x[0] * x[0]).sin() + 2.0;
        SVector::<Real, 2>::new(
            -x[0] + x[1],
            -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c) + 0.5 * x[1] * s * s / 64.0,
        )
    }
    fn g(&self, x: &SVector<Real, 2>) -> SMatrix<Real, 2, 1> {
        SMatrix::<Real, 2, 1>::new(0.0, (2.0 * x[0]).cos() + 2.0)
    }
    fn k(&self, x: &SVector<Real, 2>) -> SMatrix<Real, 2, 1> {
        SMatrix::<Real, 2, 1>::new(0.0, (4.0 * x[0] * x[0]).sin() + 2.0)
    }
}

/// The same maps, declared non-autonomous: the learner evaluates them afresh every time.
struct Fresh<'a>(&'a (dyn DynSystem + Sync));

impl DynSystem for Fresh<'_> {
    fn n(&self) -> usize {
        self.0.n()
    }
    fn m(&self) -> usize {
        self.0.m()
    }
    fn p(&self) -> usize {
        self.0.p()
    }
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
        self.0.eval(x, f, g, k)
    }
}

fn run(system: &(dyn DynSystem + Sync), critic: &CriticLaw) -> (Vec<Real>, Vec<Real>) {
    // Value iteration with greedy actors on an autonomous system takes the stack model
    // instead (`f, g, k` folded into its sums); gradient-structured actors keep both runs on
    // the per-point re-evaluation that the cache serves.
    let actor = if matches!(critic, CriticLaw::ValueIteration) {
        ActorKind::GradientStructured
    } else {
        ActorKind::Greedy
    };
    let basis = QuadraticBasis::new(2);
    let q = QuadraticState(DMatrix::identity(2, 2));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: 8.0,
        adversary_bound: None,
    };
    let cfg = LearnerConfig {
        critic: critic.clone(),
        replay: Replay::Reevaluated,
        actor,
        run: RunConfig {
            step: 0.01,
            duration: 3.0,
        },
        ..LearnerConfig::default()
    };
    let report = OnlineRun::new(pb, cfg, &[0.8, -0.6]).unwrap().run();
    (report.critic, report.state)
}

#[test]
fn cached_and_fresh_evaluations_give_the_same_bits() {
    let sys = AsDyn::<Vl2012, 2, 1, 1>(Vl2012);
    assert!(sys.autonomous());
    let fresh = Fresh(&sys);
    assert!(!fresh.autonomous());
    for critic in [
        CriticLaw::ValueIteration,
        CriticLaw::LeastSquares { period: 0.05 },
        CriticLaw::Gradient,
    ] {
        let (wc, x) = run(&sys, &critic);
        let (wf, xf) = run(&fresh, &critic);
        let bits = |v: &[Real]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&wc), bits(&wf), "{critic:?}: critic weights differ");
        assert_eq!(bits(&x), bits(&xf), "{critic:?}: states differ");
        assert!(wc.iter().all(|w| w.is_finite()), "{critic:?}: {wc:?}");
    }
}
