//! Benchmark problems with known answers (DESIGN.md §5) shared by the learner tests.
#![allow(dead_code)]

pub mod generic;

use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState, RunReport, RunStatus,
    StateCost,
};
use saddle_core::math::{DMatrix, Real};
use saddle_core::system::DynSystem;
use saddle_core::test_models;

/// Kleinman iteration for the CARE `AᵀP + PA + Q - P B R⁻¹ Bᵀ P = 0` (scalar `R`), each
/// Lyapunov equation solved through its Kronecker form. Only used to build warm starts.
pub fn kleinman(
    a: &DMatrix<Real>,
    b: &DMatrix<Real>,
    q: &DMatrix<Real>,
    r: Real,
    k0: &DMatrix<Real>,
) -> DMatrix<Real> {
    let n = a.nrows();
    let id = DMatrix::<Real>::identity(n, n);
    let mut k = k0.clone();
    let mut p = DMatrix::zeros(n, n);
    for _ in 0..30 {
        let ak = a - b * &k;
        let rhs = -(q + k.transpose() * &k * r);
        let lyap = id.kronecker(&ak.transpose()) + ak.transpose().kronecker(&id);
        let vec_p = lyap
            .lu()
            .solve(&DMatrix::from_column_slice(n * n, 1, rhs.as_slice()));
        p = DMatrix::from_column_slice(n, n, vec_p.unwrap().as_slice());
        p = (&p + p.transpose()) * 0.5;
        k = b.transpose() * &p / r;
    }
    p
}

/// `(A, B, Q, R, K0)`: linear data for the warm-start Riccati solve (stabilising `K0`).
pub type LinearData = (
    DMatrix<Real>,
    DMatrix<Real>,
    DMatrix<Real>,
    Real,
    DMatrix<Real>,
);

pub struct Bench {
    pub name: &'static str,
    pub system: Box<dyn DynSystem + Sync>,
    pub basis: QuadraticBasis,
    pub q: Box<dyn StateCost + Sync>,
    pub r: QuadraticInput,
    pub gamma: Real,
    pub w_star: Vec<Real>,
    pub x0: Vec<Real>,
    /// Linear data `(A, B, Q, R)` for the warm-start Riccati solve, if linear.
    pub linear: Option<LinearData>,
}

impl Bench {
    pub fn problem(&self) -> Problem<'_> {
        Problem {
            system: self.system.as_ref(),
            basis: &self.basis,
            state_cost: self.q.as_ref(),
            input_cost: &self.r,
            gamma: self.gamma,
            adversary_bound: None,
        }
    }
    pub fn rel_err(&self, w: &[Real]) -> Real {
        let d: Real = w
            .iter()
            .zip(&self.w_star)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        let n: Real = self.w_star.iter().map(|b| b * b).sum();
        (d / n).sqrt()
    }
}

/// DESIGN.md §5 problems 1-4, built from `saddle_core::test_models` (the one copy of their
/// data and answers), with the start states the learner tests use.
pub fn benches() -> Vec<Bench> {
    let linear = |(m, a): (test_models::LinearModel, test_models::KnownAnswer),
                  name: &'static str,
                  x0: Vec<Real>,
                  warm: LinearData| Bench {
        name,
        basis: QuadraticBasis::new(m.system.a.nrows()),
        q: Box::new(QuadraticState(m.q.clone())),
        r: QuadraticInput::new(m.r.clone()).unwrap(),
        gamma: m.gamma.unwrap_or(1.0),
        w_star: a.weights,
        x0,
        linear: Some(warm),
        system: Box::new(m.system),
    };
    let (p1, _) = test_models::vl2010_linear();
    // Problem 2 warm-starts without the adversary (the single-player CARE of problem 1).
    let care1: LinearData = (
        p1.system.a.clone(),
        p1.system.b.clone(),
        p1.q.clone(),
        p1.r[(0, 0)],
        DMatrix::zeros(1, 3),
    );
    let (p4, _) = test_models::matlab_care();
    // A is unstable: Kleinman needs a stabilising K0 (A - B K0 has trace -7, det 10).
    let care4: LinearData = (
        p4.system.a.clone(),
        p4.system.b.clone(),
        p4.q.clone(),
        p4.r[(0, 0)],
        DMatrix::from_row_slice(1, 2, &[0.0, 5.0]),
    );
    let (nl, nl_answer) = test_models::vl2010_nonlinear();
    vec![
        linear(
            test_models::vl2010_linear(),
            "1 linear single player",
            vec![1.0, 1.0, 1.0],
            care1.clone(),
        ),
        linear(
            test_models::vl2012_zero_sum(),
            "2 linear zero-sum",
            vec![1.0, 1.0, 1.0],
            care1,
        ),
        Bench {
            name: "3 nonlinear",
            system: Box::new(nl),
            basis: QuadraticBasis::new(2),
            q: Box::new(move |x: &[Real]| nl.state_cost(x)),
            r: QuadraticInput::new(nl.r()).unwrap(),
            gamma: 1.0,
            w_star: nl_answer.weights,
            x0: vec![1.0, 1.0],
            linear: None,
        },
        linear(
            test_models::matlab_care(),
            "4 MATLAB care",
            vec![1.0, 1.0],
            care4,
        ),
    ]
}

pub fn run(b: &Bench, cfg: LearnerConfig) -> RunReport {
    OnlineRun::new(b.problem(), cfg, &b.x0).unwrap().run()
}

/// Runs `cfg` on 20 seeds; returns (initial errors, final errors, reports).
pub fn sweep(b: &Bench, cfg: &LearnerConfig) -> (Vec<Real>, Vec<Real>, Vec<RunReport>) {
    sweep_n(b, cfg, 20)
}

/// Runs `cfg` on seeds `0..seeds`.
pub fn sweep_n(
    b: &Bench,
    cfg: &LearnerConfig,
    seeds: u64,
) -> (Vec<Real>, Vec<Real>, Vec<RunReport>) {
    let (mut e0, mut e1, mut reps) = (vec![], vec![], vec![]);
    for seed in 0..seeds {
        let mut c = cfg.clone();
        c.seed = seed;
        let rep = run(b, c);
        e0.push(b.rel_err(&rep.initial_critic));
        e1.push(b.rel_err(&rep.critic));
        reps.push(rep);
    }
    (e0, e1, reps)
}

pub fn summary(label: &str, b: &Bench, e0: &[Real], e1: &[Real], reps: &[RunReport]) -> usize {
    let max = |v: &[Real]| {
        v.iter().cloned().fold(
            0.0,
            |a: Real, x| if x.is_nan() { Real::INFINITY } else { a.max(x) },
        )
    };
    let min = |v: &[Real]| v.iter().cloned().fold(Real::INFINITY, Real::min);
    let within = e1.iter().filter(|e| **e <= 1e-2).count();
    let conv = reps
        .iter()
        .filter(|r| r.status == RunStatus::Converged)
        .count();
    let div = reps
        .iter()
        .filter(|r| matches!(r.status, RunStatus::Diverged { .. }))
        .count();
    eprintln!(
        "[{label}] problem {}: {within}/{} within 1 %; initial error {:.2e}..{:.2e}; final error max {:.2e}; status Converged {conv}, Diverged {div}, NotConverged {}",
        b.name,
        reps.len(),
        min(e0),
        max(e0),
        max(e1),
        reps.len() - conv - div
    );
    within
}
