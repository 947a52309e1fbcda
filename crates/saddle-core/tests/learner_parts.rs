//! The learner's parts against independent answers: the stack rules, the tuning laws
//! against finite differences and closed forms, configuration errors, saturated inputs.

// Tests read best as "the default, with this one change".
#![allow(clippy::field_reassign_with_default)]

use proptest::prelude::*;
use saddle_core::basis::QuadraticBasis;
use saddle_core::check::{FieldError, Problem as FieldProblem};
use saddle_core::learner::critic::StackSums;
use saddle_core::learner::stack::EIGEN_RESOLUTION;
use saddle_core::learner::{
    ActorKind, Admission, CriticLaw, HistoryStack, InitialWeights, LearnerConfig, OnlineLearner,
    OnlineRun, Problem, QuadraticInput, QuadraticState, Replay, Robustify, RunStatus,
    MAX_STACK_POINTS,
};
use saddle_core::math::{DMatrix, Real};
use saddle_core::saturation::{SaturatedCost, Saturation};
use saddle_core::system::{DynSystem, LinearSystem};

fn zero_sum() -> LinearSystem {
    LinearSystem {
        a: DMatrix::from_row_slice(
            3,
            3,
            &[
                -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
            ],
        ),
        b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
        d: DMatrix::from_column_slice(3, 1, &[1.0, 0.0, 0.0]),
    }
}

const GAMMA: Real = 5.0;

/// `vec(X)` solving `Aᵀ X + X A + C = 0` (Kronecker form; small n only).
fn lyapunov(a: &DMatrix<Real>, c: &DMatrix<Real>) -> DMatrix<Real> {
    let n = a.nrows();
    let id = DMatrix::<Real>::identity(n, n);
    let op = id.kronecker(&a.transpose()) + a.transpose().kronecker(&id);
    let v = op
        .lu()
        .solve(&DMatrix::from_column_slice(n * n, 1, (-c).as_slice()))
        .unwrap();
    let x = DMatrix::from_column_slice(n, n, v.as_slice());
    (&x + x.transpose()) * 0.5
}

fn quiet(mut cfg: LearnerConfig) -> LearnerConfig {
    cfg.exploration.amplitude = 0.0;
    cfg
}

fn rel(a: &[Real], b: &[Real]) -> Real {
    let d: Real = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let n: Real = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

/// Value iteration with greedy actors on a linear game is the forward game Riccati flow:
/// `Ẇ = α w(AᵀP + PA + Q - P B R⁻¹ Bᵀ P + γ⁻² P D Dᵀ P)`, exactly (quadratic basis).
#[test]
fn value_iteration_rate_is_the_riccati_flow() {
    let sys = zero_sum();
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    let cfg = quiet(LearnerConfig::default());
    let alpha = cfg.alpha;
    let mut l = OnlineLearner::new(pb, cfg).unwrap();
    let y = l.initial_state(&[0.3, -0.2, 0.1]).unwrap();
    let lay = l.layout();
    let mut dy = y.clone();
    l.derivative(0.0, y.as_slice(), dy.as_mut_slice());
    let w = lay.split(y.as_slice()).wc;
    let p = basis.p_from_weights(w).unwrap();
    let (a, b, d) = (&sys.a, &sys.b, &sys.d);
    let ric = a.transpose() * &p + &p * a + DMatrix::identity(3, 3) - &p * b * b.transpose() * &p
        + &p * d * d.transpose() * &p / (GAMMA * GAMMA);
    let want = basis.weights_from_p(&(ric * alpha)).unwrap();
    let got = lay.split(dy.as_slice()).wc;
    // Exact Galerkin projection solved by an equilibrated Cholesky of a Gram with condition
    // ~20 (diagnostics): rounding-level agreement.
    assert!(rel(got, want.as_slice()) < 1e-11, "{got:?} vs {want:?}");
}

/// The least-squares target with re-evaluated replay and greedy actors is the value of the
/// current greedy pair: the Lyapunov solution `A_cᵀX + XA_c + Q + KᵀRK - γ² LᵀL = 0`
/// (one policy-iteration step, Algorithm 1).
#[test]
fn least_squares_target_is_policy_evaluation() {
    let sys = zero_sum();
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    let mut cfg = quiet(LearnerConfig::default());
    cfg.critic = CriticLaw::LeastSquares { period: 0.1 };
    let mut l = OnlineLearner::new(pb, cfg).unwrap();
    let y = l.initial_state(&[0.3, -0.2, 0.1]).unwrap();
    l.update_targets(0.0, y.as_slice());
    let lay = l.layout();
    let p = basis.p_from_weights(lay.split(y.as_slice()).wc).unwrap();
    let k = sys.b.transpose() * &p; // R = 1: u = -K x
    let lg = sys.d.transpose() * &p / (GAMMA * GAMMA); // d = L x
    let ac = &sys.a - &sys.b * &k + &sys.d * &lg;
    let c = DMatrix::identity(3, 3) + k.transpose() * &k - lg.transpose() * &lg * (GAMMA * GAMMA);
    let x = lyapunov(&ac, &c);
    let want = basis.weights_from_p(&x).unwrap();
    // Exact data, well-conditioned LS: rounding-level agreement.
    assert!(rel(l.ls_target(), want.as_slice()) < 1e-10);
}

/// The caller's gate on the current point ([`OnlineLearner::update_targets_gated`]): without
/// it the target is the stack's fit alone, the same whatever the current state, and on
/// an exact basis still the policy evaluation; with it a far current point moves the fit of
/// a basis with model error (the diagonal monomials cannot represent the Lyapunov solution's
/// cross terms), which is what the gate keeps out.
#[test]
fn the_gated_target_is_the_stack_fit_alone() {
    let sys = zero_sum();
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let mut cfg = quiet(LearnerConfig::default());
    cfg.critic = CriticLaw::LeastSquares { period: 0.1 };
    let target =
        |basis: &(dyn saddle_core::basis::Basis + Sync), w0: &[Real], x0: &[Real], gate: bool| {
            let pb = Problem {
                system: &sys,
                basis,
                state_cost: &q,
                input_cost: &r,
                gamma: GAMMA,
                adversary_bound: None,
            };
            let mut cfg = cfg.clone();
            cfg.init = InitialWeights::WarmStart {
                w0: w0.to_vec(),
                perturbation: 0.0,
            };
            let mut l = OnlineLearner::new(pb, cfg).unwrap();
            let y = l.initial_state(x0).unwrap();
            l.update_targets_gated(0.0, y.as_slice(), gate);
            l.ls_target().to_vec()
        };
    let (near, far) = ([0.3, -0.2, 0.1], [30.0, -20.0, 10.0]);
    let diagonal = saddle_core::basis::MonomialBasis::new(
        3,
        vec![vec![2, 0, 0], vec![0, 2, 0], vec![0, 0, 2]],
        None,
    )
    .unwrap();
    let w0 = [1.0, 1.0, 1.0];
    // Each solve starts its conjugate gradients from `initial_state`'s own (ungated) target,
    // so the two agree to rounding, not bit for bit (measured: one ulp).
    let (g_near, g_far) = (
        target(&diagonal, &w0, &near, false),
        target(&diagonal, &w0, &far, false),
    );
    assert!(
        rel(&g_near, &g_far) < 1e-12,
        "gated off, the current state is not in the fit: {g_near:?} vs {g_far:?}"
    );
    let (a, b) = (
        target(&diagonal, &w0, &near, true),
        target(&diagonal, &w0, &far, true),
    );
    assert!(
        rel(&a, &b) > 1e-3,
        "a far current point moves the fit: {a:?} vs {b:?}"
    );
    // On the exact basis the stack alone is still one policy-iteration step (the test above).
    let quad = QuadraticBasis::new(3);
    let w = [0.3, -0.2, 0.1, 0.5, 0.05, 0.4];
    let got = target(&quad, &w, &far, false);
    let p = quad.p_from_weights(&w).unwrap();
    let k = sys.b.transpose() * &p;
    let lg = sys.d.transpose() * &p / (GAMMA * GAMMA);
    let ac = &sys.a - &sys.b * &k + &sys.d * &lg;
    let c = DMatrix::identity(3, 3) + k.transpose() * &k - lg.transpose() * &lg * (GAMMA * GAMMA);
    let want = quad.weights_from_p(&lyapunov(&ac, &c)).unwrap();
    assert!(rel(&got, want.as_slice()) < 1e-10, "{got:?} vs {want:?}");
}

/// The prior (`LearnerConfig::prior_weight`) at its two limits, each known independently:
/// a weight far above the stack's Gram (its eigenvalues are below `k/4` for `k` rows of
/// norm `<= 1/2`) returns the prior itself, to `k / (4 λ)` relative; a weight far below its
/// smallest eigenvalue returns the unregularised fit, the policy evaluation. In between
/// the target lies between the two.
#[test]
fn the_prior_weight_moves_the_target_from_the_fit_to_the_prior() {
    let sys = zero_sum();
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    let w0 = vec![0.3, -0.2, 0.1, 0.5, 0.05, 0.4];
    let target = |lambda: Real| {
        let mut cfg = quiet(LearnerConfig::default());
        cfg.critic = CriticLaw::LeastSquares { period: 0.1 };
        cfg.init = InitialWeights::WarmStart {
            w0: w0.clone(),
            perturbation: 0.0,
        };
        cfg.prior_weight = lambda;
        let mut l = OnlineLearner::new(pb, cfg).unwrap();
        let y = l.initial_state(&[0.3, -0.2, 0.1]).unwrap();
        l.update_targets(0.0, y.as_slice());
        (l.ls_target().to_vec(), l.stack().len())
    };
    let (plain, k) = target(0.0);
    let (strong, _) = target(1e9);
    assert!(
        rel(&strong, &w0) < k as Real / (4.0 * 1e9),
        "{strong:?} against the prior {w0:?}"
    );
    let (weak, _) = target(1e-12);
    assert!(rel(&weak, &plain) < 1e-8, "{weak:?} against {plain:?}");
    let (mid, _) = target(1.0);
    let (to_fit, to_prior) = (rel(&mid, &plain), rel(&mid, &w0));
    assert!(
        to_fit > 1e-6 && to_prior < rel(&plain, &w0),
        "between the two: {to_fit:.2e} from the fit, {to_prior:.2e} from the prior"
    );
}

/// Law (35) over recorded data is `-α ∂E/∂W` of eq. (34): central differences of the
/// quadratic `E` are exact up to rounding.
#[test]
fn gradient_law_matches_finite_differences() {
    // L = 6: one 4-row block of the blocked mat-vec plus a 2-row remainder.
    let l = 6;
    let mut sums = StackSums::new(l);
    let data: Vec<(Vec<Real>, Real)> = (0..7)
        .map(|i| {
            let s = i as Real;
            (
                vec![
                    (s * 0.7).sin(),
                    (s * 1.3).cos(),
                    0.5 * s - 1.0,
                    (s * 0.2).sin() * 3.0,
                    (s * 2.1).cos() - 0.2,
                    0.1 * s * s,
                ],
                s.cos(),
            )
        })
        .collect();
    sums.rebuild(data.iter().map(|(r, u)| (r.as_slice(), *u)));
    let energy = |w: &[Real]| -> Real {
        data.iter()
            .map(|(rho, r)| {
                let n = 1.0 + rho.iter().map(|v| v * v).sum::<Real>();
                let e = rho.iter().zip(w).map(|(a, b)| a * b).sum::<Real>() + r;
                0.5 * e * e / (n * n)
            })
            .sum()
    };
    let w = [0.3, -1.1, 0.7, 2.0, -0.4, 0.9];
    let mut rate = [0.0; 6];
    sums.gradient_rate(1.0, &w, &mut rate);
    let h = 1e-5;
    for i in 0..l {
        let (mut wp, mut wm) = (w, w);
        wp[i] += h;
        wm[i] -= h;
        let fd = -(energy(&wp) - energy(&wm)) / (2.0 * h);
        // E is quadratic: the central difference is exact but for rounding ~ eps |E| / h.
        assert!((fd - rate[i]).abs() < 1e-9, "{i}: {fd} vs {}", rate[i]);
    }
}

/// Paper actor laws (41)/(47) are `-α ∂E_u/∂W_u` with `E_u = ½|W_uᵀx - u*(x)|²`.
#[test]
fn paper_actor_laws_match_finite_differences() {
    let sys = zero_sum();
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    let cfg = quiet(LearnerConfig::paper());
    let (auo, aua) = (cfg.alpha_uo, cfg.alpha_ua);
    let mut l = OnlineLearner::new(pb, cfg).unwrap();
    let x = [0.4, -0.7, 0.2];
    let y = l.initial_state(&x).unwrap();
    let lay = l.layout();
    let mut dy = y.clone();
    l.derivative(0.0, y.as_slice(), dy.as_mut_slice());
    let ys = y.as_slice();
    let p = basis.p_from_weights(lay.split(ys).wc).unwrap();
    let xv = DMatrix::from_column_slice(3, 1, &x);
    let grad_v = &p * &xv * 2.0;
    let u_star = -(sys.b.transpose() * &grad_v)[0] * 0.5;
    let d_star = (sys.d.transpose() * &grad_v)[0] / (2.0 * GAMMA * GAMMA);
    let e_u = |w: &[Real], target: Real| -> Real {
        let o: Real = w.iter().zip(&x).map(|(a, b)| a * b).sum();
        0.5 * (o - target).powi(2)
    };
    let h = 1e-6;
    let (s, ds) = (lay.split(ys), lay.split(dy.as_slice()));
    for (w, dw, alpha, target) in [(s.wu, ds.wu, auo, u_star), (s.wd, ds.wd, aua, d_star)] {
        for i in 0..3 {
            let (mut wp, mut wm) = (w.to_vec(), w.to_vec());
            wp[i] += h;
            wm[i] -= h;
            let fd = -alpha * (e_u(&wp, target) - e_u(&wm, target)) / (2.0 * h);
            // Quadratic E_u: central difference exact to rounding.
            assert!((fd - dw[i]).abs() < 1e-8, "{fd} vs {}", dw[i]);
        }
    }
}

#[test]
fn stack_admits_by_rank_then_replaces() {
    let mut s = HistoryStack::new(1, 3, 3, 1e-6);
    let x = [0.0];
    assert_eq!(
        s.offer(&x, &[0.0; 3], 0.0, &[1.0, 0.0, 0.0]),
        Admission::Added(0)
    );
    // In the span: rejected while the rank is incomplete.
    assert_eq!(
        s.offer(&x, &[0.0; 3], 0.0, &[-3.0, 0.0, 0.0]),
        Admission::Rejected
    );
    assert_eq!(
        s.offer(&x, &[0.0; 3], 0.0, &[1.0, 1e-9, 0.0]),
        Admission::Rejected
    );
    assert_eq!(
        s.offer(&x, &[0.0; 3], 0.0, &[1.0, 1.0, 0.0]),
        Admission::Added(1)
    );
    assert_eq!(
        s.offer(&x, &[0.0; 3], 0.0, &[0.0, 1.0, 1.0]),
        Admission::Added(2)
    );
    assert_eq!(s.rank(), 3);
    let before = s.sigma_min();
    // Full: a point that cannot raise σ_min is rejected ...
    assert_eq!(
        s.offer(&x, &[0.0; 3], 0.0, &[1e-3, 0.0, 0.0]),
        Admission::Rejected
    );
    // ... one along the weakest direction replaces a point and raises it.
    assert!(matches!(
        s.offer(&x, &[0.0; 3], 0.0, &[0.0, 0.0, 2.0]),
        Admission::Replaced(_)
    ));
    assert!(s.sigma_min() > before);
    // Algorithm 2 as printed: stop at full rank, never replace.
    let mut p = HistoryStack::new(1, 2, 5, 1e-6).with_rules(false, false);
    assert_eq!(
        p.offer(&x, &[0.0; 2], 0.0, &[1.0, 0.0]),
        Admission::Added(0)
    );
    assert_eq!(
        p.offer(&x, &[0.0; 2], 0.0, &[1.0, 1.0]),
        Admission::Added(1)
    );
    assert_eq!(
        p.offer(&x, &[0.0; 2], 0.0, &[0.0, 5.0]),
        Admission::Rejected
    );
    assert_eq!(p.len(), 2);
    // Non-finite data never enters.
    assert_eq!(
        s.offer(&[Real::NAN], &[0.0; 3], 0.0, &[1.0, 2.0, 3.0]),
        Admission::Rejected
    );
}

/// A seeded uniform draw in [-1, 1) (the tests' own LCG: no dependency on rand's streams).
fn lcg(seed: u64) -> impl FnMut() -> Real {
    let mut v = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    move || {
        v = v
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((v >> 11) as Real / (1u64 << 53) as Real) * 2.0 - 1.0
    }
}

/// `λ_min(Σ_{i≠j} ψ_iψ_iᵀ + ψψᵀ)` by nalgebra's symmetric eigen-solver.
fn lambda_min_replacing(s: &HistoryStack, l: usize, j: usize, psi: &[Real]) -> Real {
    let mut g = DMatrix::from_row_slice(l, l, s.gram());
    for a in 0..l {
        for b in 0..l {
            g[(a, b)] += psi[a] * psi[b] - s.psi(j)[a] * s.psi(j)[b];
        }
    }
    g.symmetric_eigenvalues().min()
}

proptest! {
    /// Against an independent SVD: σ_min of the stored stack matrix never decreases once
    /// the stack is full, and the reported σ_min and rank are the SVD's.
    #[test]
    fn stack_sigma_min_never_decreases(seed in 0u64..1000, cap in 3usize..8) {
        let l = 3;
        let mut s = HistoryStack::new(1, l, cap, 1e-6);
        let mut next = lcg(seed);
        let mut prev = 0.0;
        for _ in 0..40 {
            let psi = [next(), next(), 0.3 * next()];
            let full = s.len() == cap;
            s.offer(&[0.0], &psi, 0.0, &psi);
            let m = DMatrix::from_fn(s.len(), l, |i, j| s.psi(i)[j]);
            let sv = m.clone().svd(false, false).singular_values;
            let smin = if s.len() >= l { sv.min() } else { 0.0 };
            // Eigenvalues of the Gram to ~1e-15 ‖G‖; square roots amplify near zero.
            prop_assert!((s.sigma_min() - smin).abs() < 1e-7 * (1.0 + sv.max()));
            prop_assert_eq!(s.rank(), m.rank(1e-9));
            if full {
                prop_assert!(s.sigma_min() >= prev * (1.0 - 1e-12));
            }
            prev = s.sigma_min();
        }
    }

    /// The `O(kL)` scan against the brute-force Chowdhary-Johnson rule (one dense eigenvalue
    /// problem per stored point): it replaces iff some replacement raises `λ_min` beyond the
    /// resolution, and the replacement it picks is the best one to within that resolution.
    #[test]
    fn stack_scan_equals_the_brute_force_rule(
        seed in 0u64..10_000,
        l in 1usize..7,
        extra in 0usize..6,
        spread in 0.0f64..6.0,
    ) {
        let cap = l + extra;
        let mut s = HistoryStack::new(1, l, cap, 1e-6);
        let mut next = lcg(seed);
        // Graded components (up to 10^spread apart) make the Gram ill conditioned, as the
        // quadratic basis's are.
        let scale: Vec<Real> = (0..l).map(|i| 10f64.powf(-spread * i as Real / l as Real)).collect();
        let mut draw = || -> Vec<Real> { scale.iter().map(|c| c * next()).collect() };
        let mut offers = 0;
        while s.len() < cap && offers < 200 {
            let p = draw();
            s.offer(&[0.0], &p, 0.0, &p);
            offers += 1;
        }
        prop_assume!(s.len() == cap);
        for _ in 0..10 {
            let psi = draw();
            let (lo, hi) = s.eigen_extremes();
            let delta = (1e-12 * lo.abs()).max(EIGEN_RESOLUTION * Real::EPSILON * hi);
            let brute: Vec<Real> = (0..cap).map(|j| lambda_min_replacing(&s, l, j, &psi)).collect();
            let best = brute.iter().cloned().fold(Real::NEG_INFINITY, Real::max);
            // Both sides carry eigenvalue errors of a few ε λ_max; decisions within 4δ of the
            // threshold may go either way.
            let band = 4.0 * delta;
            match s.offer(&[0.0], &psi, 0.0, &psi) {
                Admission::Replaced(j) => {
                    prop_assert!(brute[j] > lo, "replaced {j}: {} <= {lo}", brute[j]);
                    prop_assert!(brute[j] >= best - band, "picked {} of best {best}", brute[j]);
                    prop_assert!(s.eigen_extremes().0 > lo);
                }
                Admission::Rejected => {
                    prop_assert!(best <= lo + band, "missed a rise {lo} -> {best}");
                }
                Admission::Added(_) => prop_assert!(false, "full stack added"),
            }
        }
    }
}

#[test]
fn config_errors_name_the_field() {
    let fails = |edit: &dyn Fn(&mut LearnerConfig)| {
        let mut c = LearnerConfig::default();
        edit(&mut c);
        c.validate().unwrap_err()
    };
    assert_eq!(
        fails(&|c| c.alpha = -1.0),
        FieldError::new("alpha", FieldProblem::NotPositive(-1.0))
    );
    assert_eq!(
        fails(&|c| c.exploration.freq_max = 0.1),
        FieldError::new(
            "exploration.freq_max",
            FieldProblem::BelowLower {
                lower: 0.5,
                value: 0.1
            }
        )
    );
    assert_eq!(
        fails(&|c| c.stack.capacity = Some(0)),
        FieldError::new("stack.capacity", FieldProblem::Zero)
    );
    assert_eq!(
        fails(&|c| c.stack.capacity = Some(MAX_STACK_POINTS + 1)).problem,
        FieldProblem::TooLarge {
            value: MAX_STACK_POINTS + 1,
            limit: MAX_STACK_POINTS
        }
    );
    let e = fails(&|c| c.critic = CriticLaw::LeastSquares { period: Real::NAN });
    assert_eq!(e.field, "critic.least_squares.period");
    assert!(matches!(e.problem, FieldProblem::NotPositive(_)));
    let e = fails(&|c| c.stack.rank_tol = 1.0);
    assert_eq!(e.field, "stack.rank_tol");
    assert_eq!(
        e.to_string(),
        "field `stack.rank_tol`: must be in the open interval (0, 1), got 1"
    );
    let e = fails(&|c| {
        c.init = InitialWeights::WarmStart {
            w0: vec![0.0, Real::NAN],
            perturbation: 0.0,
        }
    });
    assert_eq!(e.field, "init.warm_start.w0[1]");
    let e = fails(&|c| c.prior_weight = -1.0);
    assert_eq!(e.field, "prior_weight");
    // A prior needs the law that fits targets and a warm start to be the prior.
    let e = fails(&|c| c.prior_weight = 1e-3);
    assert_eq!(e.field, "prior_weight");
    assert!(e.to_string().contains("least-squares"), "{e}");
    let e = fails(&|c| {
        c.prior_weight = 1e-3;
        c.critic = CriticLaw::LeastSquares { period: 0.1 };
    });
    assert_eq!(e.field, "prior_weight");
    assert!(e.to_string().contains("warm start"), "{e}");
    assert!(LearnerConfig::default().validate().is_ok());
    assert!(LearnerConfig::paper().validate().is_ok());

    let sys = zero_sum();
    let basis = QuadraticBasis::new(2);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    assert!(matches!(
        OnlineLearner::new(pb, LearnerConfig::default()).err(),
        Some(FieldError {
            field,
            problem: FieldProblem::Dimension {
                expected: 3,
                got: 2
            }
        }) if field == "basis.dim"
    ));
    let basis = QuadraticBasis::new(3);
    let pb = Problem {
        basis: &basis,
        gamma: 0.0,
        ..pb
    };
    assert!(matches!(
        OnlineLearner::new(pb, LearnerConfig::default()).err(),
        Some(FieldError {
            field,
            problem: FieldProblem::NotPositive(_)
        }) if field == "gamma"
    ));
    let pb = Problem { gamma: GAMMA, ..pb };
    let mut c = LearnerConfig::default();
    c.init = InitialWeights::WarmStart {
        w0: vec![1.0; 5],
        perturbation: 0.1,
    };
    assert!(matches!(
        OnlineLearner::new(pb, c).err(),
        Some(FieldError {
            field,
            problem: FieldProblem::Dimension {
                expected: 6,
                got: 5
            }
        }) if field == "init.warm_start.w0"
    ));
    let mut l = OnlineLearner::new(pb, LearnerConfig::default()).unwrap();
    assert!(matches!(
        l.initial_state(&[1.0]),
        Err(FieldError { field, problem: FieldProblem::Dimension { .. } }) if field == "x0"
    ));
    assert!(matches!(
        QuadraticInput::new(DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0])),
        Err(FieldError {
            field,
            problem: FieldProblem::NotPositiveDefinite
        }) if field == "R"
    ));
}

/// Problem 3 with a saturated operator: the applied input respects the bound, every
/// configuration returns a status, and with an inactive bound the default still finds W*.
#[test]
fn saturated_operator_runs_and_respects_bounds() {
    struct Nl;
    impl DynSystem for Nl {
        fn n(&self) -> usize {
            2
        }
        fn m(&self) -> usize {
            1
        }
        fn p(&self) -> usize {
            0
        }
        fn autonomous(&self) -> bool {
            true
        }
        fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], _k: &mut [Real]) {
            let c = (2.0 * x[0]).cos() + 2.0;
            f[0] = -x[0] + x[1];
            f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
            g[0] = 0.0;
            g[1] = c;
        }
    }
    let basis = QuadraticBasis::new(2);
    let q = |x: &[Real]| x[0] * x[0] + x[1] * x[1];
    for (ubar, expect_answer) in [(0.5, false), (1e4, true)] {
        let cost = SaturatedCost::diagonal(Saturation::new(&[ubar]).unwrap(), &[1.0]).unwrap();
        let pb = Problem {
            system: &Nl,
            basis: &basis,
            state_cost: &q,
            input_cost: &cost,
            gamma: 1.0,
            adversary_bound: None,
        };
        let mut paper = LearnerConfig::paper();
        paper.robustify = Some(Robustify {
            a: 1.0,
            b: 0.1,
            d: 0.1,
        });
        for cfg in [LearnerConfig::default(), paper] {
            let mut l = OnlineLearner::new(pb, cfg.clone()).unwrap();
            let y = l.initial_state(&[2.0, -2.0]).unwrap();
            let (mut u, mut d) = ([0.0], [0.0; 0]);
            for t in [0.0, 0.3, 1.7] {
                l.inputs(t, y.as_slice(), &mut u, &mut d);
                assert!(u[0].abs() <= ubar, "{u:?}");
            }
            let rep = OnlineRun::new(pb, cfg.clone(), &[1.0, 1.0]).unwrap().run();
            if expect_answer && cfg.critic == CriticLaw::ValueIteration {
                assert_eq!(rep.status, RunStatus::Converged);
                // tanh saturation with ū = 1e4 deviates from linear by ~(u/ū)² ~ 1e-8.
                assert!(
                    rel(&rep.critic, &[0.5, 0.0, 1.0]) < 1e-6,
                    "{:?}",
                    rep.critic
                );
            }
        }
    }
}

/// Recorded replay with least squares converges to the value of the recording policy,
/// not to the saddle point (DESIGN.md §4): measured and printed, with the status required.
#[test]
fn recorded_replay_is_measured() {
    let sys = zero_sum();
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    let mut cfg = LearnerConfig::default();
    cfg.critic = CriticLaw::LeastSquares { period: 0.05 };
    cfg.replay = Replay::Recorded;
    cfg.actor = ActorKind::Greedy;
    let mut observed = 0;
    let rep = OnlineRun::new(pb, cfg.clone(), &[1.0, 1.0, 1.0])
        .unwrap()
        .run_observed(|_, y| {
            assert_eq!(y.len(), 3 + 6);
            observed += 1;
        });
    // One call at t = 0 and one per step.
    assert_eq!(
        observed,
        1 + (cfg.run.duration / cfg.run.step).round() as usize
    );
    let p = saddle_core::test_models::vl2012_zero_sum().1.p.unwrap();
    let w_star = basis.weights_from_p(&p).unwrap();
    eprintln!(
        "[ls recorded] zero-sum: status {:?}, error {:.2e}",
        rep.status,
        rel(&rep.critic, w_star.as_slice())
    );
    assert!(!rep.critic.is_empty());
}

/// A scenario file can set any part of the configuration; the rest keeps the defaults, and
/// unknown fields are errors.
#[cfg(feature = "serde")]
#[test]
fn config_reads_from_toml_with_defaults() {
    let text = r#"
        critic = { least_squares = { period = 0.02 } }
        actor = "gradient_structured"
        alpha = 3.0
        [stack]
        capacity = 100
        [init.warm_start]
        w0 = [1.0, 0.0, 2.0]
        perturbation = 0.1
    "#;
    let c: LearnerConfig = toml::from_str(text).unwrap();
    assert_eq!(c.critic, CriticLaw::LeastSquares { period: 0.02 });
    assert_eq!(c.actor, ActorKind::GradientStructured);
    assert_eq!(c.stack.capacity, Some(100));
    assert_eq!(c.stack.period, LearnerConfig::default().stack.period);
    assert_eq!(c.replay, Replay::Reevaluated);
    assert!(matches!(c.init, InitialWeights::WarmStart { .. }));
    assert!(toml::from_str::<LearnerConfig>("alpah = 1.0").is_err());
    let back: LearnerConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

/// One problem shared by parallel runs: the learner can move to another thread.
#[test]
fn learner_is_send() {
    fn assert_send<T: Send>(_: &T) {}
    let sys = zero_sum();
    let basis = QuadraticBasis::new(3);
    let q = QuadraticState(DMatrix::identity(3, 3));
    let r = QuadraticInput::scalar(1, 1.0).unwrap();
    let pb = Problem {
        system: &sys,
        basis: &basis,
        state_cost: &q,
        input_cost: &r,
        gamma: GAMMA,
        adversary_bound: None,
    };
    let l = OnlineLearner::new(pb, LearnerConfig::default()).unwrap();
    assert_send(&l);
    let reports: Vec<_> = std::thread::scope(|s| {
        let hs: Vec<_> = (0..2)
            .map(|seed| {
                s.spawn(move || {
                    let mut c = LearnerConfig::default();
                    c.seed = seed;
                    c.run.duration = 0.5;
                    OnlineRun::new(pb, c, &[1.0, 0.0, 0.0]).unwrap().run()
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_ne!(
        reports[0].initial_critic, reports[1].initial_critic,
        "seeds differ"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// No panic on user input: any finite initial state, gain, step and law returns either a
    /// typed error or a status.
    #[test]
    fn any_input_gives_error_or_status(
        x0 in proptest::collection::vec(-1e4f64..1e4, 3),
        alpha in -1.0f64..1e4,
        step in 1e-4f64..0.2,
        law in 0usize..3,
        seed in 0u64..100,
    ) {
        let sys = zero_sum();
        let basis = QuadraticBasis::new(3);
        let q = QuadraticState(DMatrix::identity(3, 3));
        let r = QuadraticInput::scalar(1, 1.0).unwrap();
        let pb = Problem { system: &sys, basis: &basis, state_cost: &q, input_cost: &r, gamma: GAMMA, adversary_bound: None };
        let mut c = if law == 2 { LearnerConfig::paper() } else { LearnerConfig::default() };
        if law == 1 {
            c.critic = CriticLaw::LeastSquares { period: 0.05 };
        }
        c.alpha = alpha;
        c.run.step = step;
        c.run.duration = 0.5;
        c.seed = seed;
        match OnlineRun::new(pb, c, &x0) {
            Err(e) => prop_assert!(alpha <= 0.0, "unexpected error {e}"),
            Ok(run) => {
                let rep = run.run();
                if rep.status == RunStatus::Converged {
                    prop_assert!(rep.critic.iter().all(|w| w.is_finite()));
                }
            }
        }
    }
}

/// The first least-squares target of policy iteration from the greedy policy of `P0` on a
/// one-player linear problem (`D = 0`, `Q = I`, `R = 1`), with and without the value-sign
/// guard; also `A_cl = A - B Bᵀ P0` and its Lyapunov solution `P` of
/// `A_clᵀ P + P A_cl + Q + P0 B Bᵀ P0 = 0`.
fn first_target(
    a: &DMatrix<Real>,
    b: &DMatrix<Real>,
    p0: &DMatrix<Real>,
    guard: bool,
) -> (bool, Vec<Real>) {
    let sys = LinearSystem {
        a: a.clone(),
        b: b.clone(),
        d: DMatrix::zeros(2, 0),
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
    let mut cfg = LearnerConfig::default();
    cfg.critic = CriticLaw::LeastSquares { period: 0.1 };
    cfg.init = InitialWeights::WarmStart {
        w0: basis.weights_from_p(p0).unwrap().as_slice().to_vec(),
        perturbation: 0.0,
    };
    cfg.stack.capacity = Some(20);
    cfg.reject_negative_targets = guard;
    let mut learner = OnlineLearner::new(pb, quiet(cfg)).unwrap();
    let y = learner.initial_state(&[0.5, -0.5]).unwrap();
    learner.update_targets(0.0, y.as_slice());
    (learner.target_rejected(), learner.ls_target().to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Lyapunov's theorem decides the guard: with `Q + Kᵀ R K ≻ 0` the policy-evaluation
    /// solution is positive definite exactly when `A_cl` is Hurwitz, so the first target is
    /// rejected exactly for the non-stabilising policies. Unguarded, the target is that
    /// Lyapunov solution (exact data: linear plant, quadratic basis), to 1e-8 relative
    /// (a 3-unknown least-squares fit of noise-free data; the cases are kept away from the
    /// stability boundary, |tr A_cl|, |det A_cl| >= 0.1, where the solution blows up).
    #[test]
    fn guard_rejects_exactly_the_non_stabilising_policies(
        a in proptest::collection::vec(-2.0f64..2.0, 4),
        b in proptest::collection::vec(-1.5f64..1.5, 2),
        p in proptest::collection::vec(-2.0f64..2.0, 3),
    ) {
        let a = DMatrix::from_row_slice(2, 2, &a);
        let b = DMatrix::from_column_slice(2, 1, &b);
        let p0 = DMatrix::from_row_slice(2, 2, &[p[0], p[1], p[1], p[2]]);
        let k = b.transpose() * &p0;
        let a_cl = &a - &b * &k;
        let (tr, det) = (a_cl.trace(), a_cl.determinant());
        prop_assume!(tr.abs() >= 0.1 && det.abs() >= 0.1);
        let hurwitz = tr < 0.0 && det > 0.0;
        let p_lyap = lyapunov(&a_cl, &(DMatrix::identity(2, 2) + k.transpose() * &k));
        let basis = QuadraticBasis::new(2);
        let want = basis.weights_from_p(&p_lyap).unwrap();

        let (rejected, unguarded) = first_target(&a, &b, &p0, false);
        prop_assert!(!rejected);
        prop_assert!(rel(&unguarded, want.as_slice()) < 1e-8, "{unguarded:?} vs {want}");
        let pd = p_lyap[(0, 0)] > 0.0 && p_lyap.determinant() > 0.0;
        prop_assert_eq!(pd, hurwitz, "Lyapunov's theorem");

        let (rejected, guarded) = first_target(&a, &b, &p0, true);
        prop_assert_eq!(rejected, !hurwitz, "A_cl = {}", a_cl);
        if rejected {
            // The critic keeps its weights: the target is the warm start.
            let w0 = basis.weights_from_p(&p0).unwrap();
            prop_assert_eq!(guarded.as_slice(), w0.as_slice());
        } else {
            prop_assert_eq!(guarded, unguarded);
        }
    }
}
