//! The learner on the benchmark problems with known answers (DESIGN.md §5).

use saddle_core::basis::{Basis, QuadraticBasis};
use saddle_core::learner::{
    CriticLaw, InputCost, LearnerConfig, OnlineRun, Problem, QuadraticInput, QuadraticState,
    Replay, RunReport, RunStatus, StateCost,
};
use saddle_core::math::{DMatrix, Real};
use saddle_core::system::{DynSystem, LinearSystem};

/// Vamvoudakis-Lewis 2010/2012 third-order plant.
fn vl_a() -> DMatrix<Real> {
    DMatrix::from_row_slice(
        3,
        3,
        &[
            -1.01887, 0.90506, -0.00215, 0.82225, -1.07741, -0.17555, 0.0, 0.0, -1.0,
        ],
    )
}

fn sym(n: usize, upper: &[Real]) -> DMatrix<Real> {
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
struct Nonlinear;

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
    fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], _k: &mut [Real]) {
        let c = (2.0 * x[0]).cos() + 2.0;
        f[0] = -x[0] + x[1];
        f[1] = -0.5 * x[0] - 0.5 * x[1] * (1.0 - c * c);
        g[0] = 0.0;
        g[1] = c;
    }
}

struct Bench {
    name: &'static str,
    system: Box<dyn DynSystem>,
    basis: QuadraticBasis,
    q: Box<dyn StateCost>,
    r: QuadraticInput,
    gamma: Real,
    w_star: Vec<Real>,
    x0: Vec<Real>,
}

impl Bench {
    fn problem(&self) -> Problem<'_> {
        Problem {
            system: self.system.as_ref(),
            basis: &self.basis,
            state_cost: self.q.as_ref(),
            input_cost: &self.r as &dyn InputCost,
            gamma: self.gamma,
        }
    }
    fn rel_err(&self, w: &[Real]) -> Real {
        let d: Real = w.iter().zip(&self.w_star).map(|(a, b)| (a - b).powi(2)).sum();
        let n: Real = self.w_star.iter().map(|b| b * b).sum();
        (d / n).sqrt()
    }
}

fn benches() -> Vec<Bench> {
    let b3 = QuadraticBasis::new(3);
    let b2 = QuadraticBasis::new(2);
    let w = |b: &QuadraticBasis, p: DMatrix<Real>| b.weights_from_p(&p).unwrap().as_slice().to_vec();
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
                sym(3, &[1.424522, 1.168193, -0.135232, 1.434940, -0.150103, 0.432928]),
            ),
            x0: vec![1.0, 1.0, 1.0],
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
                sym(3, &[1.657267, 1.395437, -0.166065, 1.657339, -0.180362, 0.437060]),
            ),
            x0: vec![1.0, 1.0, 1.0],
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
        },
    ]
}

fn run(b: &Bench, cfg: LearnerConfig) -> RunReport {
    OnlineRun::new(b.problem(), cfg, &b.x0).unwrap().run()
}

#[test]
fn explore_configs() {
    let bs = benches();
    let mut cfgs: Vec<(&str, LearnerConfig)> = vec![("default", LearnerConfig::default())];
    let mut ls = LearnerConfig::default();
    ls.critic = CriticLaw::LeastSquares { period: 0.05 };
    cfgs.push(("ls-pi", ls));
    cfgs.push(("paper", LearnerConfig::paper()));
    let mut rec = LearnerConfig::default();
    rec.replay = Replay::Recorded;
    cfgs.push(("vi-recorded", rec));
    for b in &bs {
        for (name, c) in &cfgs {
            let mut worst: Real = 0.0;
            let mut ok = 0;
            for seed in 0..20 {
                let mut c = c.clone();
                c.seed = seed;
                let rep = run(b, c);
                let e = b.rel_err(&rep.critic);
                worst = worst.max(if e.is_finite() { e } else { Real::INFINITY });
                if e < 1e-2 {
                    ok += 1;
                }
                if seed == 0 {
                    eprintln!("{} {name}: status {:?} err {e:.2e} init {:.2e} diag {:?}", b.name, rep.status, b.rel_err(&rep.initial_critic), rep.diagnostics);
                }
            }
            eprintln!("{} {name}: {ok}/20 within 1 %, worst {worst:.2e}", b.name);
        }
    }
    let _ = RunStatus::Converged;
    let _ = bs[0].basis.len();
}
