//! Algorithm 1 (linear) starts itself: on seeded random zero-sum games it never saw (n from 2
//! to 8, open loops that are stable or not, γ from 1.2γ* to 3γ*), policy iteration from
//! `admissible_initial_gain` converges to the GARE solution, and the admissibility test
//! agrees with an independent frequency sweep of the closed loop's gain.

use nalgebra::DMatrix;
use saddle_lab::policy_iteration::{
    admissible_initial_gain, is_admissible, linear_policy_iteration, InitialGain, LinearPiOptions,
    PiStatus,
};
use saddle_lab::problem::ProblemKind;
use saddle_lab::riccati::{gare, spectral_abscissa};
use saddle_lab::solve::Method;
use saddle_lab::suite::{random_games, run_family_row, SuiteOptions};

type Game = (
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    f64,
);

/// The suite's random games (`suite::random_games`: n from 2 to 8, many open loops
/// unstable, γ in [1.2γ*, 3γ*]) as `(A, B, D, Q, R, γ)`.
fn games(count: usize) -> Vec<Game> {
    random_games(count)
        .into_iter()
        .map(|p| match p.kind {
            ProblemKind::Linear(lp) => {
                let s = lp.system;
                (s.a, s.b, s.d, lp.q, lp.r, lp.gamma.unwrap())
            }
            ProblemKind::Nonlinear(_) => unreachable!("random games are linear"),
        })
        .collect()
}

/// 50 of 50 converge to the GARE's P within 1e-8 relative (max entry). The GARE solution is
/// Newton-polished to a residual near 1e-13, and PI stops at a relative change of 1e-10
/// between outer iterations of a quadratically converging Newton iteration (the iterate is
/// then at the Lyapunov solves' rounding floor, 1e-11 relative on the worst draw), so 1e-8
/// leaves room for the conditioning of the draws near 1.2γ*.
#[test]
fn fifty_random_games_converge_from_a_found_initial_gain() {
    let (mut unstable, mut from) = (0, [0usize; 3]);
    let all = games(50);
    assert_eq!(all.len(), 50);
    for (seed, (a, b, d, q, r, gamma)) in all.into_iter().enumerate() {
        unstable += usize::from(spectral_abscissa(&a).is_none_or(|s| s >= 0.0));
        let (k0, source) = admissible_initial_gain(&a, &b, &d, &q, &r, gamma)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        from[match source {
            InitialGain::Zero => 0,
            InitialGain::Lqr => 1,
            InitialGain::CentralHinf { .. } => 2,
        }] += 1;
        let res =
            linear_policy_iteration(&a, &b, &d, &q, &r, gamma, &k0, &LinearPiOptions::default())
                .unwrap();
        assert_eq!(res.status, PiStatus::Converged, "seed {seed} ({source:?})");
        let exact = gare(&a, &b, &d, &q, &r, gamma).unwrap().p;
        let err = (&res.p - &exact).amax() / exact.amax();
        assert!(
            err <= 1e-8,
            "seed {seed} ({source:?}): relative error {err:.2e}"
        );
    }
    println!("open loop unstable: {unstable}/50; initial gain zero / lqr / central: {from:?}");
    // The draws exercise the cases the finder exists for.
    assert!(unstable >= 10, "{unstable}");
    assert!(from[1] > 0 && from[0] + from[1] + from[2] == 50, "{from:?}");
}

/// The bounded-real test against a frequency sweep: for `u = -Kx` with a random stabilizing
/// `K`, `max_ω σ̄(C (jωI - A_k)⁻¹ D)` over a fine grid is a lower bound of the H∞ norm
/// (accurate to the grid), so a γ 5 % above the sweep's peak that the test calls inadmissible,
/// or one 5 % below that it calls admissible, would be wrong.
#[test]
fn admissibility_agrees_with_a_frequency_sweep() {
    for (seed, (a, b, d, q, r, _)) in games(20).into_iter().enumerate() {
        let k = saddle_lab::riccati::care(&a, &b, &q, &r).unwrap().k;
        let acl = &a - &b * &k;
        let qk = &q + k.transpose() * &r * &k;
        let c = qk.cholesky().unwrap().l().transpose();
        let n = a.nrows();
        let mut peak: f64 = 0.0;
        for i in 0..=4000 {
            let w = 10f64.powf(-3.0 + 6.0 * i as f64 / 4000.0);
            // |C (jωI - A)⁻¹ D| from the real 2n x 2n form of the complex solve.
            let mut big = DMatrix::<f64>::zeros(2 * n, 2 * n);
            big.view_mut((0, 0), (n, n)).copy_from(&(-&acl));
            big.view_mut((n, n), (n, n)).copy_from(&(-&acl));
            for j in 0..n {
                big[(j, n + j)] = -w;
                big[(n + j, j)] = w;
            }
            let mut rhs = DMatrix::<f64>::zeros(2 * n, d.ncols());
            rhs.view_mut((0, 0), (n, d.ncols())).copy_from(&d);
            let x = big.lu().solve(&rhs).unwrap();
            let (re, im) = (&c * x.rows(0, n), &c * x.rows(n, n));
            let mut h = DMatrix::<f64>::zeros(2 * n, 2 * d.ncols());
            h.view_mut((0, 0), (n, d.ncols())).copy_from(&re);
            h.view_mut((n, d.ncols()), (n, d.ncols())).copy_from(&re);
            h.view_mut((0, d.ncols()), (n, d.ncols()))
                .copy_from(&(-&im));
            h.view_mut((n, 0), (n, d.ncols())).copy_from(&im);
            peak = peak.max(h.singular_values().max());
        }
        assert!(
            is_admissible(&a, &b, &d, &q, &r, 1.05 * peak, &k),
            "seed {seed}: γ 5 % above the sweep's peak {peak} called inadmissible"
        );
        assert!(
            !is_admissible(&a, &b, &d, &q, &r, 0.95 * peak, &k),
            "seed {seed}: γ 5 % below the sweep's peak {peak} called admissible"
        );
    }
}

/// The suite's random-games row for policy iteration, as `saddle suite` prints it: 50 of 50.
#[test]
fn the_suite_row_solves_every_random_game() {
    let row = run_family_row(
        "random-games",
        &random_games(50),
        Method::Pi,
        &SuiteOptions::default(),
    );
    assert_eq!((row.seeds, row.successes), (50, 50), "{:?}", row.failures);
    assert!(row.errors.is_empty(), "{:?}", row.errors);
}

/// Nonlinear PI starts itself on the Vamvoudakis-Lewis 2010 example, whose open loop is
/// unstable at the origin (`A = [[-1, 1], [-1/2, 4]]`): the linearisation's LQR gain,
/// checked on the nonlinear system by PI's horizon test, reaches the known value
/// `V* = x1²/2 + x2²` to rounding (the shipped file gives initial weights; here they are
/// removed).
#[test]
fn nonlinear_pi_starts_from_the_linearisation() {
    let text = saddle_lab::suite::BUILTIN
        .iter()
        .find(|(f, _)| f.contains("vl2010_nonlinear"))
        .unwrap()
        .1;
    let stripped: String = text
        .lines()
        .filter(|l| !l.starts_with("initial_weights"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p = saddle_lab::problem::Problem::from_toml(&stripped, "vl2010.toml").unwrap();
    let ProblemKind::Nonlinear(np) = &p.kind else {
        panic!("nonlinear problem expected")
    };
    // The linearisation against its closed form; central differences with h = 1e-4 are
    // exact to about 1e-8 here (module docs of policy_iteration::admissible).
    let (a, b, d, q) = saddle_lab::policy_iteration::linearise(&np.system, &|x| np.q.eval(x));
    let expect_a = DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, -0.5, 4.0]);
    assert!((&a - &expect_a).amax() < 1e-7, "{a}");
    assert!(
        (&b - DMatrix::from_column_slice(2, 1, &[0.0, 3.0])).amax() < 1e-12,
        "{b}"
    );
    assert!((&q - DMatrix::<f64>::identity(2, 2)).amax() < 1e-6, "{q}");
    assert_eq!(d.ncols(), 0);
    let r = saddle_lab::solve::solve(&p, Method::Pi, &Default::default()).unwrap();
    assert_eq!(r.initial_policy.map(|s| s.as_str()), Some("lqr"));
    assert!(r.converged, "{}", r.status);
    assert!(r.rel_error.unwrap() < 1e-8, "{:?}", r.rel_error);
}
