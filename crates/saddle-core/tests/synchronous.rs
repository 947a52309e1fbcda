//! The synchronous actor-critic (`saddle_core::synchronous`) against independently known
//! answers: its right-hand side against a dense re-implementation of the laws, the critic
//! law against finite differences of the squared residual, the fixed point at the known
//! value functions, convergence on the 2010 nonlinear example, and determinism.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::{Basis, MonomialBasis, QuadraticBasis};
use saddle_core::learner::QuadraticState;
use saddle_core::math::{DMatrix, DVector, Real, SMatrix, SVector};
use saddle_core::synchronous::{
    ActorLaw, SyncIntegrator, SyncLearner, SyncProbeForm, SyncProblem, SyncSettings, SyncStatus,
};
use saddle_core::system::{AsDyn, ControlAffine, DynSystem, LinearSystem};

/// Vamvoudakis & Lewis (2010), nonlinear example (converse HJB): `V* = ½x1² + x2²`.
struct Vl2010;

impl ControlAffine<2, 1, 0> for Vl2010 {
    fn f(&self, x: &SVector<Real, 2>) -> SVector<Real, 2> {
        let c = (2.0 * x[0]).cos() + 2.0;
        SVector::<Real, 2>::new(-x[0] + x[1], -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c))
    }
    fn g(&self, x: &SVector<Real, 2>) -> SMatrix<Real, 2, 1> {
        SMatrix::<Real, 2, 1>::new(0.0, (2.0 * x[0]).cos() + 2.0)
    }
    fn k(&self, _x: &SVector<Real, 2>) -> SMatrix<Real, 2, 0> {
        SMatrix::<Real, 2, 0>::zeros()
    }
}

fn nonlinear_basis() -> MonomialBasis {
    MonomialBasis::new(2, vec![vec![2, 0], vec![1, 1], vec![0, 2]], None).unwrap()
}

/// The F-16 short-period model of the 2010 paper, with the 2012 paper's disturbance
/// `D = [1, 0, 0]ᵀ` when `zero_sum`.
fn f16(zero_sum: bool) -> LinearSystem {
    LinearSystem {
        a: DMatrix::from_row_slice(
            3,
            3,
            &[
                -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
            ],
        ),
        b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
        d: if zero_sum {
            DMatrix::from_column_slice(3, 1, &[1.0, 0.0, 0.0])
        } else {
            DMatrix::zeros(3, 0)
        },
    }
}

/// The laws of the module docs written out with dense matrices, term by term (no identity
/// such as `D1 W2 = -2 ∇φ g u` used).
fn reference_rhs(
    sys: &dyn DynSystem,
    basis: &dyn Basis,
    q: &dyn Fn(&[Real]) -> Real,
    r: &DMatrix<Real>,
    gamma: Real,
    s: &SyncSettings,
    y: &[Real],
) -> Vec<Real> {
    let (n, m, p, l) = (sys.n(), sys.m(), sys.p(), basis.len());
    let x = &y[..n];
    let w1 = DVector::from_column_slice(&y[n..n + l]);
    let w2 = DVector::from_column_slice(&y[n + l..n + 2 * l]);
    let w3 = if p > 0 {
        DVector::from_column_slice(&y[n + 2 * l..n + 3 * l])
    } else {
        DVector::zeros(l)
    };
    let (mut f, mut g, mut k) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; n * p]);
    sys.eval(x, &mut f, &mut g, &mut k);
    let f = DVector::from_column_slice(&f);
    let g = DMatrix::from_column_slice(n, m, &g);
    let k = DMatrix::from_column_slice(n, p, &k);
    let mut jac = vec![0.0; l * n];
    basis.jacobian(x, &mut jac);
    let dphi = DMatrix::from_row_slice(l, n, &jac);
    let rinv = r.clone().try_inverse().unwrap();
    let u = -0.5 * &rinv * g.transpose() * dphi.transpose() * &w2;
    let d = if p > 0 {
        0.5 / (gamma * gamma) * k.transpose() * dphi.transpose() * &w3
    } else {
        DVector::zeros(0)
    };
    let xdot = &f + &g * &u + &k * &d;
    let sigma = &dphi * &xdot;
    let ms = sigma.dot(&sigma) + 1.0;
    let sbar = &sigma / ms;
    let mut rr = q(x) + (u.transpose() * r * &u)[0];
    if p > 0 {
        rr -= gamma * gamma * d.dot(&d);
    }
    let e = sigma.dot(&w1) + rr;
    let w1dot = -s.a1 * &sigma / (ms * ms) * e;
    let d1 = &dphi * &g * &rinv * g.transpose() * dphi.transpose();
    let ones = DVector::from_element(l, 1.0);
    let robust2 = match s.actor {
        ActorLaw::Printed => s.f2 * &w2 - s.f1 * &ones * sbar.dot(&w1),
        ActorLaw::Tracking => s.f2 * &w2 - s.f1 * &w1,
    };
    let w2dot = -s.a2 * (robust2 - 0.25 * &d1 * &w2 * (sbar.dot(&w1) / ms));
    let mut out: Vec<Real> = (&f + &g * &u + &k * &d).iter().copied().collect();
    out.extend(w1dot.iter());
    out.extend(w2dot.iter());
    if p > 0 {
        let e1 = &dphi * &k * k.transpose() * dphi.transpose();
        let robust3 = match s.actor {
            ActorLaw::Printed => s.f4 * &w3 - s.f3 * &ones * sbar.dot(&w1),
            ActorLaw::Tracking => s.f4 * &w3 - s.f3 * &w1,
        };
        let w3dot = -s.a3 * (robust3 + 0.25 / (gamma * gamma) * &e1 * &w3 * (sbar.dot(&w1) / ms));
        out.extend(w3dot.iter());
    }
    out
}

/// A system, its basis and its state cost.
type Case<'a> = (
    &'a (dyn DynSystem + Sync),
    &'a (dyn Basis + Sync),
    &'a (dyn Fn(&[Real]) -> Real + Sync),
);

fn no_probe(mut s: SyncSettings) -> SyncSettings {
    s.probe.amplitude = 0.0;
    s
}

/// Settings with every gain distinct, so a swapped gain shows.
fn distinct_gains(actor: ActorLaw) -> SyncSettings {
    no_probe(SyncSettings {
        a1: 3.0,
        a2: 0.7,
        a3: 1.3,
        f1: 2.0,
        f2: 5.0,
        f3: 0.4,
        f4: 1.7,
        actor,
        ..SyncSettings::default()
    })
}

/// The right-hand side equals the dense reference at random states and weights, for the
/// 2010 single-player and the 2012 zero-sum forms and both actor laws. Tolerance 1e-12
/// relative: the two evaluate the same sums in another order.
#[test]
fn derivative_matches_dense_reference() {
    let nl = AsDyn::<_, 2, 1, 0>(Vl2010);
    let nl_basis = nonlinear_basis();
    let q2 = |x: &[Real]| x[0] * x[0] + x[1] * x[1];
    let q3 = |x: &[Real]| x.iter().map(|v| v * v).sum::<Real>();
    let zs = f16(true);
    let lin_basis = QuadraticBasis::new(3);
    let qm = QuadraticState(DMatrix::identity(3, 3));
    let r = DMatrix::from_element(1, 1, 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for actor in [ActorLaw::Printed, ActorLaw::Tracking] {
        let s = distinct_gains(actor);
        let cases: [Case; 2] = [(&nl, &nl_basis, &q2), (&zs, &lin_basis, &q3)];
        for (sys, basis, q) in cases {
            let gamma = 5.0;
            let cost = |x: &[Real]| q(x);
            let pb = SyncProblem {
                system: sys,
                basis,
                state_cost: if sys.p() > 0 { &qm } else { &cost },
                r: &r,
                gamma,
            };
            let n = sys.n();
            let mut learner = SyncLearner::new(pb, s.clone(), &vec![0.5; n]).unwrap();
            let len = learner.initial_state().len();
            for _ in 0..20 {
                let y: Vec<Real> = (0..len).map(|_| rng.random_range(-1.5..1.5)).collect();
                let mut dy = vec![0.0; len];
                learner.derivative(0.0, &y, &mut dy);
                let want = reference_rhs(sys, basis, q, &r, gamma, &s, &y);
                for (i, (a, b)) in dy.iter().zip(&want).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                        "{actor:?} n = {n}, component {i}: {a} vs {b}"
                    );
                }
            }
        }
    }
}

/// The critic law is normalised gradient descent: `Ẇ1 = -a1/m_s² ∂(½e²)/∂W1` with `m_s`
/// held (the papers' normalisation). Central differences of `½e²`, step 1e-6: truncation
/// O(h²) and rounding O(ε/h) give about 1e-9 absolute on these O(1) values; 1e-7 leaves room.
#[test]
fn critic_law_is_the_residual_gradient() {
    let sys = AsDyn::<_, 2, 1, 0>(Vl2010);
    let basis = nonlinear_basis();
    let q = |x: &[Real]| x[0] * x[0] + x[1] * x[1];
    let r = DMatrix::from_element(1, 1, 1.0);
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        r: &r,
        gamma: 1.0,
    };
    let s = no_probe(SyncSettings::default());
    let mut learner = SyncLearner::new(pb, s.clone(), &[0.3, -0.2]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..10 {
        let y: Vec<Real> = (0..8).map(|_| rng.random_range(-1.0..1.0)).collect();
        let x = &y[..2];
        // e(W1) at fixed x and W2, from the dense reference's pieces.
        let residual = |w1: &[Real]| {
            let mut jac = [0.0; 6];
            basis.jacobian(x, &mut jac);
            let c = (2.0 * x[0]).cos() + 2.0;
            let grad2 = [
                y[5] * jac[0] + y[6] * jac[2] + y[7] * jac[4],
                y[5] * jac[1] + y[6] * jac[3] + y[7] * jac[5],
            ];
            let u = -0.5 * c * grad2[1];
            let xdot = [
                -x[0] + x[1],
                -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c) + c * u,
            ];
            let sigma: Vec<Real> = (0..3)
                .map(|i| jac[2 * i] * xdot[0] + jac[2 * i + 1] * xdot[1])
                .collect();
            let e = (0..3).map(|i| sigma[i] * w1[i]).sum::<Real>() + q(x) + u * u;
            let ms = 1.0 + sigma.iter().map(|v| v * v).sum::<Real>();
            (e, ms)
        };
        let mut dy = [0.0; 8];
        learner.derivative(0.0, &y, &mut dy);
        let (_, ms) = residual(&y[2..5]);
        let h = 1e-6;
        for i in 0..3 {
            let mut wp = y[2..5].to_vec();
            let mut wm = wp.clone();
            wp[i] += h;
            wm[i] -= h;
            let fd = (0.5 * residual(&wp).0.powi(2) - 0.5 * residual(&wm).0.powi(2)) / (2.0 * h);
            let want = -s.a1 / (ms * ms) * fd;
            assert!(
                (dy[2 + i] - want).abs() <= 1e-7 * want.abs().max(1.0),
                "weight {i}: {} vs {want}",
                dy[2 + i]
            );
        }
    }
}

/// At `W1 = W2 = W*` the critic does not move: the residual of the optimal value under its
/// own greedy policy is zero at every state. Nonlinear example: `W* = [½, 0, 1]` exactly,
/// so the critic rate is rounding (1e-12 per unit `a1`). Linear example: the CARE `P`
/// printed to 6 digits, so the rate is about the rounding of `P` times the regressor.
#[test]
fn the_known_values_are_fixed_points_of_the_critic() {
    let r = DMatrix::from_element(1, 1, 1.0);
    let s = no_probe(SyncSettings::default());
    let a1 = s.a1;
    let mut rng = ChaCha8Rng::seed_from_u64(3);

    let sys = AsDyn::<_, 2, 1, 0>(Vl2010);
    let basis = nonlinear_basis();
    let q = |x: &[Real]| x[0] * x[0] + x[1] * x[1];
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        r: &r,
        gamma: 1.0,
    };
    let mut learner = SyncLearner::new(pb, s.clone(), &[0.0, 0.0]).unwrap();
    for _ in 0..50 {
        let x = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
        let y = [x[0], x[1], 0.5, 0.0, 1.0, 0.5, 0.0, 1.0];
        let mut dy = [0.0; 8];
        learner.derivative(0.0, &y, &mut dy);
        for (i, v) in dy[2..5].iter().enumerate() {
            assert!(
                v.abs() / a1 <= 1e-12,
                "nonlinear, critic rate {i} = {v} at {x:?}"
            );
        }
    }

    let sys = f16(false);
    let basis = QuadraticBasis::new(3);
    let qm = QuadraticState(DMatrix::identity(3, 3));
    let p = DMatrix::from_row_slice(
        3,
        3,
        &[
            1.424522, 1.168193, -0.135232, 1.168193, 1.434940, -0.150103, -0.135232, -0.150103,
            0.432928,
        ],
    );
    let w = basis.weights_from_p(&p).unwrap();
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &qm,
        r: &r,
        gamma: 1.0,
    };
    let mut learner = SyncLearner::new(pb, s, &[0.0; 3]).unwrap();
    let mut wrong: Real = 0.0;
    for _ in 0..50 {
        let mut y: Vec<Real> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
        y.extend(w.iter());
        y.extend(w.iter());
        let mut dy = vec![0.0; y.len()];
        learner.derivative(0.0, &y, &mut dy);
        // Per unit gain a1: the residual is P's rounding (5e-7) times |x|² (< 3).
        for (i, v) in dy[3..9].iter().enumerate() {
            assert!(v.abs() / a1 <= 3e-6, "linear, critic rate {i} = {v}");
        }
        // A wrong P (0.1 on P11) is not a fixed point (the test can fail).
        let mut y2 = y.clone();
        y2[3] += 0.1;
        learner.derivative(0.0, &y2, &mut dy);
        wrong = dy[3..9].iter().fold(wrong, |m, v| m.max(v.abs() / a1));
    }
    assert!(
        wrong > 1e-3,
        "a wrong P moves the critic by {wrong} per unit a1"
    );
}

fn run_nonlinear(seed: u64) -> saddle_core::synchronous::SyncReport {
    let sys = AsDyn::<_, 2, 1, 0>(Vl2010);
    let basis = nonlinear_basis();
    let q = |x: &[Real]| x[0] * x[0] + x[1] * x[1];
    let r = DMatrix::from_element(1, 1, 1.0);
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        r: &r,
        gamma: 1.0,
    };
    let s = SyncSettings {
        seed,
        ..SyncSettings::default()
    };
    SyncLearner::new(pb, s, &[1.0, -1.0]).unwrap().run()
}

/// From `U[0,1]` starts some seeds reach `W* = [½, 0, 1]` within 1 % (the authors' code:
/// 4 of 10), and every converged seed among 0-9 is within 1 %.
#[test]
fn converges_on_the_nonlinear_example_for_some_seeds() {
    let answer = [0.5, 0.0, 1.0];
    let mut within = 0;
    for seed in 0..10 {
        let rep = run_nonlinear(seed);
        let err = rep
            .critic
            .iter()
            .zip(answer)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<Real>()
            .sqrt()
            / 1.25_f64.sqrt();
        if rep.status == SyncStatus::Converged {
            assert!(err <= 0.01, "seed {seed} converged with error {err}");
            within += 1;
        }
    }
    assert!(within >= 1, "no seed converged");
}

/// Same seed, bit-identical report; another seed, another start.
#[test]
fn same_seed_same_bits() {
    let (a, b) = (run_nonlinear(4), run_nonlinear(4));
    assert_eq!(a, b);
    let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.critic), bits(&b.critic));
    assert_ne!(run_nonlinear(5).initial_critic, a.initial_critic);
}

/// A bad setting names its field.
#[test]
fn bad_settings_name_the_field() {
    let sys = AsDyn::<_, 2, 1, 0>(Vl2010);
    let basis = nonlinear_basis();
    let q = |x: &[Real]| x[0] * x[0];
    let r = DMatrix::from_element(1, 1, 1.0);
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        r: &r,
        gamma: 1.0,
    };
    let s = SyncSettings {
        a1: -1.0,
        ..SyncSettings::default()
    };
    let e = SyncLearner::new(pb, s, &[0.0, 0.0]).err().unwrap();
    assert!(e.to_string().contains("`a1`"), "{e}");
    let s = SyncSettings {
        integrator: SyncIntegrator::Dopri5 {
            rtol: 1e-6,
            atol: 0.0,
        },
        ..SyncSettings::default()
    };
    let e = SyncLearner::new(pb, s, &[0.0, 0.0]).err().unwrap();
    assert!(e.to_string().contains("`integrator.atol`"), "{e}");
    let bad_r = DMatrix::from_element(1, 1, -1.0);
    let pb = SyncProblem { r: &bad_r, ..pb };
    assert!(SyncLearner::new(pb, SyncSettings::default(), &[0.0, 0.0]).is_err());
}

/// The Vamvoudakis-Lewis probe: `sin²(1.12t)` is its only term with a mean (½), every other
/// one is a sum of harmonics with zero mean, so its time average over `[0, T]` is ½ up to
/// the slowest line's `O(1/(0.1·T))` (over 5000 s, a few 1e-3; trapezoid at 10 ms is far
/// finer than its fastest line, 9.6 rad/s); and it is bounded by the sum of its terms'
/// bounds, 6. Checked against closed-form values at `t = π/2`.
#[test]
fn power_sines_probe_mean_bound_and_values() {
    let (h, t_end) = (0.01, 5000.0);
    let steps = (t_end / h) as usize;
    let mut sum = 0.0;
    for i in 0..=steps {
        let v = SyncProbeForm::power_sines(i as Real * h);
        assert!(v.abs() <= 6.0);
        sum += if i == 0 || i == steps { 0.5 * v } else { v };
    }
    let mean = sum * h / t_end;
    assert!((mean - 0.5).abs() < 5e-3, "mean {mean}");
    let t = std::f64::consts::FRAC_PI_2;
    let want = (0.6 * std::f64::consts::PI).sin().powi(2) * (std::f64::consts::FRAC_PI_4).cos()
        + 1.0
        + (0.56 * std::f64::consts::PI).sin().powi(2)
        + (1.2 * std::f64::consts::PI).cos() * (1.2 * std::f64::consts::PI).sin().powi(3);
    assert!((SyncProbeForm::power_sines(t) - want).abs() < 1e-14);
}

/// The probe enters the plant only: with it on, the state rows of the right-hand side
/// differ from the probe-free ones by exactly `g · amplitude · s(t)` and the weight rows
/// not at all (the residual uses the actor's own input). F-16 example, where `g = e3`.
#[test]
fn the_probe_drives_the_plant_and_not_the_laws() {
    let sys = f16(false);
    let basis = QuadraticBasis::new(3);
    let qm = QuadraticState(DMatrix::identity(3, 3));
    let r = DMatrix::from_element(1, 1, 1.0);
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &qm,
        r: &r,
        gamma: 1.0,
    };
    let on = SyncSettings::default();
    let amplitude = on.probe.amplitude;
    let mut with = SyncLearner::new(pb, on.clone(), &[1.0, -1.0, 1.0]).unwrap();
    let mut without = SyncLearner::new(pb, no_probe(on), &[1.0, -1.0, 1.0]).unwrap();
    let y: Vec<Real> = with.initial_state().iter().copied().collect();
    for t in [0.3, 1.7, 42.0, 499.9] {
        let (mut a, mut b) = (vec![0.0; y.len()], vec![0.0; y.len()]);
        with.derivative(t, &y, &mut a);
        without.derivative(t, &y, &mut b);
        let n = amplitude * SyncProbeForm::power_sines(t);
        let want = [0.0, 0.0, n];
        for i in 0..3 {
            assert!(
                (a[i] - b[i] - want[i]).abs() <= 1e-12 * n.abs().max(1.0),
                "t = {t}, x{i}"
            );
        }
        assert_eq!(a[3..], b[3..], "t = {t}: the probe reached the weight laws");
    }
    // Off from probe.until.
    let (mut a, mut b) = (vec![0.0; y.len()], vec![0.0; y.len()]);
    with.derivative(500.0, &y, &mut a);
    without.derivative(500.0, &y, &mut b);
    assert_eq!(a, b);
}

/// The two integrators solve the same flow: Dopri5 at `rtol = 1e-10` and RK4 at 5 ms (local
/// error O(h⁵) with rates up to `a1/4 = 25` per second: `(25·0.005)⁵ ≈ 3e-5` per unit
/// stiffness, far less on the smooth part) end 30 s of the F-16 run, probe on, within 1e-6
/// relative of each other in every state and weight.
#[test]
fn dopri5_and_rk4_agree() {
    let sys = f16(false);
    let basis = QuadraticBasis::new(3);
    let qm = QuadraticState(DMatrix::identity(3, 3));
    let r = DMatrix::from_element(1, 1, 1.0);
    let pb = SyncProblem {
        system: &sys,
        basis: &basis,
        state_cost: &qm,
        r: &r,
        gamma: 1.0,
    };
    let base = SyncSettings {
        a1: 100.0,
        duration: 30.0,
        seed: 2,
        ..SyncSettings::default()
    };
    let rk4 = SyncSettings {
        integrator: SyncIntegrator::Rk4,
        step: 0.005,
        ..base.clone()
    };
    let dp = SyncSettings {
        integrator: SyncIntegrator::Dopri5 {
            rtol: 1e-10,
            atol: 1e-12,
        },
        ..base
    };
    let a = SyncLearner::new(pb, rk4, &[1.0, -1.0, 1.0]).unwrap().run();
    let b = SyncLearner::new(pb, dp, &[1.0, -1.0, 1.0]).unwrap().run();
    let pairs = a
        .state
        .iter()
        .zip(&b.state)
        .chain(a.critic.iter().zip(&b.critic))
        .chain(a.actor.iter().zip(&b.actor));
    for (u, v) in pairs {
        assert!((u - v).abs() <= 1e-6 * v.abs().max(1.0), "{u} vs {v}");
    }
    // The critic moved (the comparison is not of two starts).
    assert!(a
        .critic
        .iter()
        .zip(&a.initial_critic)
        .any(|(w, w0)| (w - w0).abs() > 1e-2));
}
