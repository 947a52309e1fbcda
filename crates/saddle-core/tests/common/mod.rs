//! Benchmark problems with known answers (DESIGN.md §5) shared by the learner tests.
#![allow(dead_code)]

pub mod generic;

use saddle_core::basis::QuadraticBasis;
use saddle_core::learner::{
    LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState, RunReport, RunStatus,
    StateCost,
};
use saddle_core::math::{DMatrix, Real};
use saddle_core::system::{DynSystem, LinearSystem};

/// Vamvoudakis-Lewis 2010/2012 third-order plant.
pub fn vl_a() -> DMatrix<Real> {
    DMatrix::from_row_slice(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    )
}

pub fn sym(n: usize, upper: &[Real]) -> DMatrix<Real> {
    let mut p = DMatrix::zeros(n, n);
    let mut k = 0;
    for i in 0..n {
        for j in i..n {
            p[(i, j)] = upper[k];
            p[(j, i)] = upper[k];
            k += 1;
        }
    }
    p
}

/// Nonlinear problem 3: `f = [-x1 + x2, -x1/2 - x2/2 (1 - (cos 2x1 + 2)²)]`, `g = [0, cos 2x1 + 2]`.
pub struct Nonlinear;

impl DynSystem for Nonlinear {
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

pub fn b_vl() -> DMatrix<Real> {
    DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0])
}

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

pub fn benches() -> Vec<Bench> {
    let b3 = QuadraticBasis::new(3);
    let b2 = QuadraticBasis::new(2);
    let w =
        |b: &QuadraticBasis, p: DMatrix<Real>| b.weights_from_p(&p).unwrap().as_slice().to_vec();
    vec![
        Bench {
            name: "1 linear single player",
            system: Box::new(LinearSystem {
                a: vl_a(),
                b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
                d: DMatrix::zeros(3, 0),
            }),
            basis: b3,
            q: Box::new(QuadraticState(DMatrix::identity(3, 3))),
            r: QuadraticInput::scalar(1, 1.0).unwrap(),
            gamma: 1.0,
            w_star: w(
                &b3,
                sym(
                    3,
                    &[1.424522, 1.168193, -0.135232, 1.434940, -0.150103, 0.432928],
                ),
            ),
            x0: vec![1.0, 1.0, 1.0],
            linear: Some((
                vl_a(),
                b_vl(),
                DMatrix::identity(3, 3),
                1.0,
                DMatrix::zeros(1, 3),
            )),
        },
        Bench {
            name: "2 linear zero-sum",
            system: Box::new(LinearSystem {
                a: vl_a(),
                b: DMatrix::from_column_slice(3, 1, &[0.0, 0.0, 1.0]),
                d: DMatrix::from_column_slice(3, 1, &[1.0, 0.0, 0.0]),
            }),
            basis: b3,
            q: Box::new(QuadraticState(DMatrix::identity(3, 3))),
            r: QuadraticInput::scalar(1, 1.0).unwrap(),
            gamma: 5.0,
            w_star: w(
                &b3,
                sym(
                    3,
                    &[1.657267, 1.395437, -0.166065, 1.657339, -0.180362, 0.437060],
                ),
            ),
            x0: vec![1.0, 1.0, 1.0],
            // Warm start without the adversary (the single-player CARE), as the brief suggests.
            linear: Some((
                vl_a(),
                b_vl(),
                DMatrix::identity(3, 3),
                1.0,
                DMatrix::zeros(1, 3),
            )),
        },
        Bench {
            name: "3 nonlinear",
            system: Box::new(Nonlinear),
            basis: b2,
            q: Box::new(|x: &[Real]| x[0] * x[0] + x[1] * x[1]),
            r: QuadraticInput::scalar(1, 1.0).unwrap(),
            gamma: 1.0,
            w_star: vec![0.5, 0.0, 1.0],
            x0: vec![1.0, 1.0],
            linear: None,
        },
        Bench {
            name: "4 MATLAB care",
            system: Box::new(LinearSystem {
                a: DMatrix::from_row_slice(2, 2, &[-3.0, 2.0, 1.0, 1.0]),
                b: DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
                d: DMatrix::zeros(2, 0),
            }),
            basis: b2,
            q: Box::new(QuadraticState(DMatrix::from_row_slice(
                2,
                2,
                &[1.0, -1.0, -1.0, 1.0],
            ))),
            r: QuadraticInput::scalar(1, 3.0).unwrap(),
            gamma: 1.0,
            w_star: w(&b2, sym(2, &[0.5895, 1.8216, 8.8188])),
            x0: vec![1.0, 1.0],
            // A is unstable: Kleinman needs a stabilising K0 (A - B K0 has trace -7, det 10).
            linear: Some((
                DMatrix::from_row_slice(2, 2, &[-3.0, 2.0, 1.0, 1.0]),
                DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
                DMatrix::from_row_slice(2, 2, &[1.0, -1.0, -1.0, 1.0]),
                3.0,
                DMatrix::from_row_slice(1, 2, &[0.0, 5.0]),
            )),
        },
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
