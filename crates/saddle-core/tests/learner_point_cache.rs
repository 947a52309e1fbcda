//! Re-evaluated replay reuses `f, g, k, Q` at the stored states of an autonomous system
//! ([`DynSystem::autonomous`]). The reuse must be invisible: the same run with the same
//! system declared non-autonomous (evaluated afresh every time) gives the same bits, for
//! every critic law that re-evaluates the stack. A basis that keeps its last pass in its
//! scratch gets one scratch per stored point, invisibly too; marked as the point's own, the
//! network basis keeps its Jacobian there, which changes the run by rounding only.

use std::sync::atomic::{AtomicUsize, Ordering};

use saddle_core::basis::{Basis, NetworkDims, QuadraticBasis, QuadraticNetworkBasis};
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
    run_on(system, &QuadraticBasis::new(2), critic)
}

/// [`run`] with the critic basis `basis` (of the two states).
fn run_on(
    system: &(dyn DynSystem + Sync),
    basis: &(dyn Basis + Sync),
    critic: &CriticLaw,
) -> (Vec<Real>, Vec<Real>) {
    // Value iteration with greedy actors on an autonomous system takes the stack model
    // instead (`f, g, k` folded into its sums); gradient-structured actors keep both runs on
    // the per-point re-evaluation that the cache serves.
    let actor = if matches!(critic, CriticLaw::ValueIteration) {
        ActorKind::GradientStructured
    } else {
        ActorKind::Greedy
    };
    let q = QuadraticState(DMatrix::identity(2, 2));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system,
        basis,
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

/// A network basis that keeps its own tag after the network's scratch: `x` and a hit flag,
/// so that the products can tell whether the scratch they were handed still held their
/// pass at this `x` (a hit) and count the misses. `keeps` is what it reports as
/// [`Basis::scratch_keeps_pass`].
struct Tagged<'a> {
    net: &'a QuadraticNetworkBasis,
    keeps: bool,
    misses: AtomicUsize,
}

impl Tagged<'_> {
    fn note(&self, x: &[Real], scratch: &mut [Real]) {
        let (n, s) = (self.net.dim(), self.net.scratch_len());
        let tag = &mut scratch[s..s + n + 1];
        let hit = tag[n] == 1.0
            && tag[..n]
                .iter()
                .zip(x)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        if !hit {
            self.misses.fetch_add(1, Ordering::Relaxed);
            tag[..n].copy_from_slice(&x[..n]);
            tag[n] = 1.0;
        }
    }
}

impl Basis for Tagged<'_> {
    fn dim(&self) -> usize {
        self.net.dim()
    }
    fn len(&self) -> usize {
        self.net.len()
    }
    fn eval(&self, x: &[Real], phi: &mut [Real]) {
        self.net.eval(x, phi)
    }
    fn jacobian(&self, x: &[Real], jac: &mut [Real]) {
        self.net.jacobian(x, jac)
    }
    fn write_name(&self, i: usize, out: &mut dyn core::fmt::Write) -> core::fmt::Result {
        self.net.write_name(i, out)
    }
    fn scratch_len(&self) -> usize {
        self.net.scratch_len() + self.net.dim() + 1
    }
    fn scratch_keeps_pass(&self) -> bool {
        self.keeps
    }
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        self.note(x, scratch);
        self.net.jacobian_tr_mul(x, w, out, scratch)
    }
    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        self.note(x, scratch);
        self.net.jacobian_mul(x, v, out, scratch)
    }
    fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.net.leading_quadratic_form(w, p)
    }
}

/// For a basis that keeps its pass in its scratch, the learner keeps one scratch per stack
/// slot, so a stored point's pass is computed once per stored state, not at every target:
/// with it the products miss at most a third as often as with one scratch for the whole
/// stack (the stack holds its points for many of the 60 targets), and the run's critic and
/// state are the same bits either way.
#[test]
fn a_basis_that_keeps_its_pass_finds_it_in_its_slot_at_every_target() {
    let sys = AsDyn::<Vl2012, 2, 1, 1>(Vl2012);
    let net =
        QuadraticNetworkBasis::random(NetworkDims { n: 2, h1: 8, h2: 4 }, &[1.0, 1.0], 5).unwrap();
    let fly = |keeps: bool| {
        let basis = Tagged {
            net: &net,
            keeps,
            misses: AtomicUsize::new(0),
        };
        let (w, x) = run_on(&sys, &basis, &CriticLaw::LeastSquares { period: 0.05 });
        (w, x, basis.misses.load(Ordering::Relaxed))
    };
    let (wk, xk, kept) = fly(true);
    let (ws, xs, shared) = fly(false);
    let bits = |v: &[Real]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&wk), bits(&ws), "critic weights differ");
    assert_eq!(bits(&xk), bits(&xs), "states differ");
    assert!(wk.iter().all(|w| w.is_finite()), "{wk:?}");
    assert!(
        3 * kept <= shared,
        "misses with a scratch per slot {kept}, with one scratch {shared}"
    );
}

/// The network basis with every product plain: the learner keeps no scratch per slot.
struct Unkept<'a>(&'a QuadraticNetworkBasis);

impl Basis for Unkept<'_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn len(&self) -> usize {
        self.0.len()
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
    fn scratch_len(&self) -> usize {
        self.0.scratch_len()
    }
    fn jacobian_tr_mul(&self, x: &[Real], w: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        self.0.jacobian_tr_mul(x, w, out, scratch)
    }
    fn jacobian_mul(&self, x: &[Real], v: &[Real], out: &mut [Real], scratch: &mut [Real]) {
        self.0.jacobian_mul(x, v, out, scratch)
    }
    fn leading_quadratic_form(&self, w: &[Real], p: &mut [Real]) -> bool {
        self.0.leading_quadratic_form(w, p)
    }
}

/// The slot scratches are marked as the stored points' own, so the network basis answers
/// their products from its kept Jacobian: the run differs from the one without kept
/// scratches by rounding only. Each product differs by a few ulps of its terms' sum
/// (tests/basis_kept_scratch.rs); the least-squares targets amplify that by at most the
/// stack's condition number, which the learner keeps below `MAX_STACK_CONDITION` (6.7e7:
/// about 1e-8 relative), and the critic feeds back into the state over 300 steps; 1e-6
/// relative to the largest weight leaves room for that feedback in this contracting run
/// (measured: 2.4e-14).
#[test]
fn kept_linearisations_change_the_run_by_rounding_only() {
    let sys = AsDyn::<Vl2012, 2, 1, 1>(Vl2012);
    let net =
        QuadraticNetworkBasis::random(NetworkDims { n: 2, h1: 8, h2: 4 }, &[1.0, 1.0], 5).unwrap();
    let critic = CriticLaw::LeastSquares { period: 0.05 };
    let (wk, xk) = run_on(&sys, &net, &critic);
    let (wp, xp) = run_on(&sys, &Unkept(&net), &critic);
    let scale = wp.iter().map(|w| w.abs()).fold(0.0, Real::max);
    let worst = wk
        .iter()
        .zip(&wp)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    assert!(
        worst <= 1e-6 * scale,
        "critic weights {wk:?} against {wp:?}"
    );
    let worst_x = xk
        .iter()
        .zip(&xp)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    assert!(worst_x <= 1e-6, "states {xk:?} against {xp:?}");
    assert!(wk != wp, "the kept Jacobian was not used");
}
