//! Nonlinear nested policy iteration (Algorithm 1 with a basis critic) against known answers.

use nalgebra::DMatrix;
use saddle_core::basis::{Basis, MonomialBasis, QuadraticBasis};
use saddle_core::saturation::{SaturatedCost, Saturation};
use saddle_core::system::{DynSystem, LinearSystem};
use saddle_lab::policy_iteration::{
    nonlinear_policy_iteration, InitialPolicy, NonlinearPiOptions, NonlinearPiProblem, PiError,
    PiStatus, Samples,
};
use saddle_lab::riccati::gare;

/// DESIGN.md §5 problem 3 (Vamvoudakis-Lewis 2010): V* = 0.5 x1² + x2², u* = -(cos 2x1 + 2) x2.
struct Vl2010;

impl DynSystem for Vl2010 {
    fn n(&self) -> usize {
        2
    }
    fn m(&self) -> usize {
        1
    }
    fn p(&self) -> usize {
        0
    }
    fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], _k: &mut [f64]) {
        let c = (2.0 * x[0]).cos() + 2.0;
        f[0] = -x[0] + x[1];
        f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
        g[0] = 0.0;
        g[1] = c;
    }
}

fn q_identity(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn unit_box(n: usize, count: usize, seed: u64) -> Samples {
    Samples::Box {
        lower: vec![-1.0; n],
        upper: vec![1.0; n],
        count,
        seed,
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// W* = [0.5, 0, 1] from several stabilizing starts and sample seeds. The basis contains
/// V* exactly, so W* is a fixed point of the least-squares PI and the iteration (Newton-like
/// near it) reaches it to rounding; the brief asks 1e-3, we assert 1e-8, which allows the
/// least-squares conditioning (~1e2) times the ε₀ = 1e-10 stopping change.
#[test]
fn problem_3_reaches_known_weights_from_every_start() {
    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let starts: [[f64; 3]; 4] = [
        [0.0, 0.0, 1.5],
        [1.0, 0.5, 2.0],
        [0.2, 0.0, 0.8],
        [3.0, -1.0, 5.0],
    ];
    let mut worst: f64 = 0.0;
    for (si, w0) in starts.iter().enumerate() {
        for seed in 0..5 {
            let res = nonlinear_policy_iteration(
                &prob,
                InitialPolicy::Weights(w0),
                &unit_box(2, 100, seed),
                &NonlinearPiOptions::default(),
            )
            .unwrap_or_else(|e| panic!("start {si} seed {seed}: {e}"));
            assert_eq!(res.status, PiStatus::Converged, "start {si} seed {seed}");
            let err = max_abs_diff(&res.weights, &[0.5, 0.0, 1.0]);
            assert!(err <= 1e-8, "start {si} seed {seed}: W = {:?}", res.weights);
            // Exact basis: the Bellman equation (23) holds to rounding on every sample.
            assert!(res.bellman_rms < 1e-9, "{}", res.bellman_rms);
            worst = worst.max(err);
        }
    }
    println!("problem 3: worst |W - W*| over 4 starts x 5 seeds = {worst:e}");
}

/// A user grid instead of random samples (11 x 11 on [-1, 1]², origin included: its row
/// of eq. (23) is identically zero and harmless) gives the same W*.
#[test]
fn problem_3_on_a_grid() {
    let grid = Samples::grid(&[-1.0, -1.0], &[1.0, 1.0], 11).unwrap();
    let Samples::Points(pts) = &grid else {
        panic!("grid gives points")
    };
    assert_eq!(pts.len(), 121);
    assert!(pts.iter().any(|p| p[0] == -1.0 && p[1] == 1.0));
    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 1.5]),
        &grid,
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert_eq!(res.status, PiStatus::Converged);
    // Same justification as the random-sample test.
    assert!(
        max_abs_diff(&res.weights, &[0.5, 0.0, 1.0]) <= 1e-8,
        "{:?}",
        res.weights
    );
    assert!(Samples::grid(&[0.0], &[1.0, 2.0], 3).is_none());
    assert!(Samples::grid(&[0.0; 12], &[1.0; 12], 10).is_none());
}

/// A state-feedback start (u = -3 x2) and a richer basis with quartic terms: the extra
/// weights must come out zero.
#[test]
fn problem_3_feedback_start_and_quartic_basis() {
    let mut exps = MonomialBasis::quadratic_exponents(2);
    exps.push(vec![4, 0]);
    exps.push(vec![2, 2]);
    exps.push(vec![0, 4]);
    let basis = MonomialBasis::new(2, exps, None).unwrap();
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let feedback = |x: &[f64], u: &mut [f64]| u[0] = -3.0 * x[1];
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Feedback(&feedback),
        &unit_box(2, 200, 7),
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert_eq!(res.status, PiStatus::Converged);
    let err = max_abs_diff(&res.weights, &[0.5, 0.0, 1.0, 0.0, 0.0, 0.0]);
    // Six terms on [-1, 1]² are less well conditioned (~1e4) than three: 1e-7.
    assert!(err <= 1e-7, "W = {:?}", res.weights);
}

/// The linear problem 2 (DESIGN.md §5), `ẋ = Ax + Bu + Dd`, from its one copy in
/// `saddle_core::test_models`.
fn problem_2_game() -> LinearSystem {
    saddle_core::test_models::vl2012_zero_sum().0.system
}

/// With an adversary on the linear problem 2 the quadratic basis is exact, so the nested PI
/// must return the GARE solution's weights (P_ii, 2 P_ij). Tolerance 1e-8: the PI stops at
/// weight changes of 1e-10 and the least squares over 200 samples in [-1, 1]³ has
/// condition ~1e2.
#[test]
fn nonlinear_pi_with_adversary_matches_gare_weights() {
    let sys = problem_2_game();
    let (a, b, d) = (sys.a.clone(), sys.b.clone(), sys.d.clone());
    let basis = QuadraticBasis::new(3);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &sys,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 5.0,
        adversary_bound: None,
    };
    let w0 = vec![0.0; basis.len()]; // u = 0: A is Hurwitz
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&w0),
        &unit_box(3, 200, 42),
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert_eq!(res.status, PiStatus::Converged);
    let sol = gare(
        &a,
        &b,
        &d,
        &DMatrix::identity(3, 3),
        &DMatrix::identity(1, 1),
        5.0,
    )
    .unwrap();
    let w_ref = basis.weights_from_p(&sol.p).unwrap();
    let err = max_abs_diff(&res.weights, w_ref.as_slice());
    assert!(err <= 1e-8, "W = {:?}, ref = {:?}", res.weights, w_ref);
    assert!(
        res.inner_iterations.iter().all(|&i| i > 1),
        "adversary loop must iterate"
    );
    println!(
        "nonlinear PI with adversary: |W - W_GARE| = {err:e}, outer {}, inner {:?}",
        res.outer_iterations, res.inner_iterations
    );
}

/// The adversary's box, at its two limits on the linear game above. A box that never binds
/// (1e6, on samples in the unit box) leaves every operation as without one, so the weights
/// are bit-identical to the unbounded GARE run's. A box of 1e-9 leaves the adversary nothing
/// (its inputs and `γ²|d|²` are 1e-9 and 1e-18 beside costs of order 1), so the game is the
/// regulator problem and PI reaches the CARE `P` (to 1e-7, 9.3e-9 measured: the GARE test's
/// 1e-8, plus what the adversary's 1e-9 inputs still move). A box of the wrong length, or
/// with a non-positive bound, is refused, naming the field.
#[test]
fn the_adversary_box_spans_the_gare_and_the_regulator() {
    let sys = problem_2_game();
    let (a, b) = (sys.a.clone(), sys.b.clone());
    let basis = QuadraticBasis::new(3);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let solve = |bound: Option<&[f64]>| {
        let prob = NonlinearPiProblem {
            system: &sys,
            basis: &basis,
            q: &q_identity,
            cost: &cost,
            gamma: 5.0,
            adversary_bound: bound,
        };
        let w0 = vec![0.0; basis.len()];
        nonlinear_policy_iteration(
            &prob,
            InitialPolicy::Weights(&w0),
            &unit_box(3, 200, 42),
            &NonlinearPiOptions::default(),
        )
    };
    let unbounded = solve(None).unwrap();
    let wide = solve(Some(&[1e6])).unwrap();
    assert_eq!(wide.weights, unbounded.weights);

    let tight = solve(Some(&[1e-9])).unwrap();
    assert_eq!(tight.status, PiStatus::Converged);
    let lqr = saddle_lab::riccati::care(&a, &b, &DMatrix::identity(3, 3), &DMatrix::identity(1, 1))
        .unwrap();
    let w_lqr = basis.weights_from_p(&lqr.p).unwrap();
    let err = max_abs_diff(&tight.weights, w_lqr.as_slice());
    assert!(err <= 1e-7, "W = {:?}, CARE = {:?}", tight.weights, w_lqr);
    println!("adversary box 1e-9: |W - W_CARE| = {err:e}");
    // The regulator's value is below the game's wherever the adversary can act.
    assert!(max_abs_diff(&unbounded.weights, w_lqr.as_slice()) > 1e-3);

    for (bound, needle) in [
        (&[1.0, 1.0][..], "adversary_bound (adversary channels)"),
        (&[0.0][..], "adversary_bound"),
        (&[f64::NAN][..], "adversary_bound"),
    ] {
        let err = solve(Some(bound)).unwrap_err().to_string();
        assert!(err.contains(needle), "{err}");
    }
}

/// A nonlinear game with a nonlinear adversary map and a known HJI solution, built by the
/// converse method of Vamvoudakis-Lewis (2012): with
/// `f = [-x1 + x2, -x1³ - x2/2 + c²x2/4 - s²x2/(4γ²)]`, `g = [0, c]`, `k = [0, s]`,
/// `c = cos 2x1 + 2`, `s = sin 4x1² + 2`, `Q = x1⁴ + x2²/2`, `R = 1`, `γ = 8`, the HJI
/// equation (22) is solved by `V* = x1⁴/4 + x2²/2` (substitute: every term cancels), with
/// `u* = -c x2/2`, `d* = s x2/(2γ²)`; `V̇* = -x1⁴ - x2²(1/2 + c²/4 - s²/(4γ²)) < 0` under them.
struct Vl2012Game;

impl DynSystem for Vl2012Game {
    fn n(&self) -> usize {
        2
    }
    fn m(&self) -> usize {
        1
    }
    fn p(&self) -> usize {
        1
    }
    fn eval(&self, x: &[f64], f: &mut [f64], g: &mut [f64], k: &mut [f64]) {
        let c = (2.0 * x[0]).cos() + 2.0;
        let s = (4.0 * x[0] * x[0]).sin() + 2.0;
        let g2 = 64.0;
        f[0] = -x[0] + x[1];
        f[1] = -x[0].powi(3) - 0.5 * x[1] + 0.25 * c * c * x[1] - 0.25 * s * s * x[1] / g2;
        g[0] = 0.0;
        g[1] = c;
        k[0] = 0.0;
        k[1] = s;
    }
}

/// Nested PI (both loops active) on that game with all even monomials of degree 2 and 4:
/// W must come out as V*'s [0, 0, 1/2, 1/4, 0, 0, 0, 0]. The basis is exact, so W* is a
/// fixed point; 1e-7 allows the eight-term least squares' conditioning (~1e4 on [-1, 1]²)
/// times the stopping change.
#[test]
fn nonlinear_game_with_known_hji_solution() {
    let exps = vec![
        vec![2, 0],
        vec![1, 1],
        vec![0, 2],
        vec![4, 0],
        vec![2, 2],
        vec![0, 4],
        vec![3, 1],
        vec![1, 3],
    ];
    let basis = MonomialBasis::new(2, exps, None).unwrap();
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let q = |x: &[f64]| x[0].powi(4) + 0.5 * x[1] * x[1];
    let prob = NonlinearPiProblem {
        system: &Vl2012Game,
        basis: &basis,
        q: &q,
        cost: &cost,
        gamma: 8.0,
        adversary_bound: None,
    };
    let mut w0 = vec![0.0; 8];
    w0[2] = 1.0; // u0 = -c x2: stabilizing (the open loop is unstable at the origin)
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&w0),
        &unit_box(2, 300, 5),
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert_eq!(res.status, PiStatus::Converged, "{:?}", res.status);
    let w_star = [0.0, 0.0, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0];
    let err = max_abs_diff(&res.weights, &w_star);
    assert!(err <= 1e-7, "W = {:?}", res.weights);
    assert!(
        res.inner_iterations.iter().any(|&i| i > 1),
        "adversary loop must iterate"
    );
    println!(
        "VL2012-type game: |W - W*| = {err:e}, outer {}, inner {:?}",
        res.outer_iterations, res.inner_iterations
    );
}

/// A very loose bound (ū = 1000, inputs |u| <= ~5 on the box) makes tanh and R_s quadratic
/// to relative 1e-5 (R_s = u²(1 + z²/6 + ...), z = u/ū), so W* must be recovered to 1e-4.
#[test]
fn loose_saturation_recovers_unsaturated_answer() {
    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::new(&[1000.0]).unwrap(), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 1.5]),
        &unit_box(2, 100, 3),
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert_eq!(res.status, PiStatus::Converged);
    assert!(
        max_abs_diff(&res.weights, &[0.5, 0.0, 1.0]) <= 1e-4,
        "{:?}",
        res.weights
    );
}

/// A tight bound (ū = 1 where the unsaturated u* reaches 1.5 on the box [-0.5, 0.5]²): the
/// saturated policy costs more, so the learned value lies above V* (W3 > 1; measured 1.28),
/// and the run converges although the quadratic basis is only approximate here (the Bellman
/// residual is reported, ~0.08 RMS, not zero).
#[test]
fn tight_saturation_raises_the_value() {
    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::new(&[1.0]).unwrap(), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let half_box = Samples::Box {
        lower: vec![-0.5; 2],
        upper: vec![0.5; 2],
        count: 200,
        seed: 11,
    };
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 1.5]),
        &half_box,
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert_eq!(res.status, PiStatus::Converged, "{:?}", res.status);
    assert!(res.weights[2] > 1.1, "{:?}", res.weights);
    assert!(
        res.bellman_rms > 1e-3 && res.bellman_rms < 0.5,
        "{}",
        res.bellman_rms
    );
    println!(
        "problem 3 with ubar = 1 on [-0.5, 0.5]^2: W = {:?}, Bellman RMS {:e}, outer {}",
        res.weights, res.bellman_rms, res.outer_iterations
    );

    // On [-1, 1]² the bound cannot hold the state (at x = (0, 1), ẋ2 = 4 + 3u >= 1 for every
    // |u| <= 1), the greedy policy of the first fit is not stabilizing there, and its
    // evaluated value turns negative: an honest LostStability, not a bogus convergence.
    let res = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 1.5]),
        &unit_box(2, 200, 11),
        &NonlinearPiOptions::default(),
    )
    .unwrap();
    assert!(
        matches!(res.status, PiStatus::LostStability { diagnostic, .. } if diagnostic <= 0.0),
        "{:?}",
        res.status
    );
}

#[test]
fn non_stabilizing_start_is_rejected() {
    // u = 0: the open loop of problem 3 is unstable at the origin (Jacobian trace +3).
    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 0.0]),
        &unit_box(2, 50, 0),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, PiError::InitialPolicyNotStabilizing { sample: 0, .. }),
        "{err}"
    );
}

#[test]
fn degenerate_samples_are_rank_deficient() {
    // All samples on x2 = 0: the x2² term never enters the regression.
    let basis = QuadraticBasis::new(2);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let sys = LinearSystem {
        a: DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]),
        b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        d: DMatrix::zeros(2, 0),
    };
    let prob = NonlinearPiProblem {
        system: &sys,
        basis: &basis,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let pts: Vec<Vec<f64>> = (1..=10).map(|i| vec![0.1 * i as f64, 0.0]).collect();
    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 0.0]),
        &Samples::Points(pts),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, PiError::RankDeficient { terms: 3, .. }),
        "{err}"
    );
}

#[test]
fn bad_inputs_are_named() {
    let basis3 = QuadraticBasis::new(3);
    let cost = SaturatedCost::diagonal(Saturation::unbounded(1), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        system: &Vl2010,
        basis: &basis3,
        q: &q_identity,
        cost: &cost,
        gamma: 0.0,
        adversary_bound: None,
    };
    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0; 6]),
        &unit_box(2, 50, 0),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("basis"), "{err}");

    let basis = QuadraticBasis::new(2);
    let prob = NonlinearPiProblem {
        basis: &basis,
        ..prob
    };
    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0]),
        &unit_box(2, 50, 0),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("initial weights"), "{err}");

    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 1.5]),
        &unit_box(3, 50, 0),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("samples.lower"), "{err}");

    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Weights(&[0.0, 0.0, 1.5]),
        &unit_box(2, 2, 0),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("samples"), "{err}");

    // A feedback start outside the saturation bound.
    let tight = SaturatedCost::diagonal(Saturation::new(&[0.1]).unwrap(), &[1.0]).unwrap();
    let prob = NonlinearPiProblem {
        cost: &tight,
        ..prob
    };
    let fb = |x: &[f64], u: &mut [f64]| u[0] = -3.0 * x[1];
    let err = nonlinear_policy_iteration(
        &prob,
        InitialPolicy::Feedback(&fb),
        &unit_box(2, 50, 0),
        &NonlinearPiOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, PiError::InitialPolicyOutOfBounds { channel: 0, .. }),
        "{err}"
    );
}
