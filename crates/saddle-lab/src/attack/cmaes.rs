//! CMA-ES, the covariance matrix adaptation evolution strategy (Hansen, "The CMA Evolution
//! Strategy: A Tutorial", 2016, the (μ/μ_w, λ) form with its default parameters), for the
//! derivative-free attack search.
//!
//! Candidates of a generation are drawn in order from one seeded ChaCha8 stream and handed to
//! the caller as a batch, which may evaluate them in parallel: the result depends on the
//! seed and the values only, never on the thread count.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Settings of [`minimize`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CmaesOptions {
    /// Initial step size σ₀ (in the coordinates of `x0`).
    pub sigma0: f64,
    /// Population λ; `None`: `4 + ⌊3 ln n⌋`.
    pub population: Option<usize>,
    /// Evaluation budget (the start point counts as one).
    pub budget: usize,
    /// Seed of the sampling stream.
    pub seed: u64,
}

/// What [`minimize`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct CmaesResult {
    /// Best point evaluated.
    pub x: Vec<f64>,
    /// Its value.
    pub f: f64,
    /// Evaluations used.
    pub evaluations: usize,
    /// Best value after each generation (the start point first).
    pub history: Vec<f64>,
}

/// Minimises `f` from `x0`; `batch` evaluates a generation (any order of work, results in
/// the order given). `progress(done, budget)` is called after each generation.
pub fn minimize(
    x0: &[f64],
    opts: &CmaesOptions,
    batch: &mut dyn FnMut(&[Vec<f64>]) -> Vec<f64>,
    progress: &mut dyn FnMut(usize, usize),
) -> CmaesResult {
    let n = x0.len();
    let nf = n as f64;
    let lambda = opts
        .population
        .unwrap_or(4 + (3.0 * nf.ln()).floor() as usize)
        .max(2);
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu)
        .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
        .collect();
    let sw: f64 = raw.iter().sum();
    let w: Vec<f64> = raw.iter().map(|x| x / sw).collect();
    let mueff = 1.0 / w.iter().map(|x| x * x).sum::<f64>();
    let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
    let cs = (mueff + 2.0) / (nf + mueff + 5.0);
    let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
    let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
    let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
    let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));

    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut mean = DVector::from_column_slice(x0);
    let mut sigma = opts.sigma0;
    let mut c = DMatrix::<f64>::identity(n, n);
    let mut bm = DMatrix::<f64>::identity(n, n);
    let mut dv = DVector::<f64>::from_element(n, 1.0);
    let mut pc = DVector::<f64>::zeros(n);
    let mut ps = DVector::<f64>::zeros(n);

    let f0 = batch(&[x0.to_vec()])[0];
    let (mut best_x, mut best_f) = (x0.to_vec(), f0);
    let mut evals = 1;
    let mut history = vec![f0];
    let mut generation = 0usize;
    progress(evals, opts.budget);
    while evals + lambda <= opts.budget {
        generation += 1;
        let zs: Vec<DVector<f64>> = (0..lambda)
            .map(|_| DVector::from_fn(n, |_, _| crate::perturb::normal(&mut rng)))
            .collect();
        let ys: Vec<DVector<f64>> = zs.iter().map(|z| &bm * z.component_mul(&dv)).collect();
        let xs: Vec<Vec<f64>> = ys
            .iter()
            .map(|y| (&mean + y * sigma).as_slice().to_vec())
            .collect();
        let fs = batch(&xs);
        evals += lambda;
        let mut order: Vec<usize> = (0..lambda).collect();
        // NaN ranks last; ties keep the draw order (a stable sort), so the result is exact.
        order.sort_by(|&i, &j| {
            let (a, b) = (fs[i], fs[j]);
            a.partial_cmp(&b).unwrap_or(if a.is_nan() {
                core::cmp::Ordering::Greater
            } else {
                core::cmp::Ordering::Less
            })
        });
        if fs[order[0]] < best_f {
            best_f = fs[order[0]];
            best_x.clone_from(&xs[order[0]]);
        }
        history.push(best_f);
        let mut yw = DVector::<f64>::zeros(n);
        for (k, &i) in order.iter().take(mu).enumerate() {
            yw += &ys[i] * w[k];
        }
        mean += &yw * sigma;
        // C^{-1/2} yw = B D^{-1} B' yw.
        let cinv_y = &bm * (bm.transpose() * &yw).component_div(&dv);
        ps = &ps * (1.0 - cs) + cinv_y * (cs * (2.0 - cs) * mueff).sqrt();
        let hsig_lhs = ps.norm() / (1.0 - (1.0 - cs).powi(2 * generation as i32)).sqrt() / chi_n;
        let hsig = if hsig_lhs < 1.4 + 2.0 / (nf + 1.0) {
            1.0
        } else {
            0.0
        };
        pc = &pc * (1.0 - cc) + &yw * (hsig * (cc * (2.0 - cc) * mueff).sqrt());
        let mut rank_mu = DMatrix::<f64>::zeros(n, n);
        for (k, &i) in order.iter().take(mu).enumerate() {
            rank_mu += &ys[i] * ys[i].transpose() * w[k];
        }
        let delta_h = (1.0 - hsig) * cc * (2.0 - cc);
        c = &c * (1.0 - c1 - cmu + c1 * delta_h) + &pc * pc.transpose() * c1 + rank_mu * cmu;
        sigma *= ((cs / damps) * (ps.norm() / chi_n - 1.0)).exp();
        c = (&c + c.transpose()) * 0.5;
        let eig = nalgebra::SymmetricEigen::new(c.clone());
        bm = eig.eigenvectors;
        dv = eig.eigenvalues.map(|l| l.max(1e-300).sqrt());
        progress(evals, opts.budget);
        if !sigma.is_finite() || sigma * dv.max() < 1e-14 * (1.0 + mean.norm()) {
            break;
        }
    }
    CmaesResult {
        x: best_x,
        f: best_f,
        evaluations: evals,
        history,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(f: fn(&[f64]) -> f64, x0: &[f64], budget: usize, seed: u64) -> CmaesResult {
        let opts = CmaesOptions {
            sigma0: 0.5,
            population: None,
            budget,
            seed,
        };
        minimize(
            x0,
            &opts,
            &mut |xs| xs.iter().map(|x| f(x)).collect(),
            &mut |_, _| {},
        )
    }

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|p| 100.0 * (p[1] - p[0] * p[0]).powi(2) + (1.0 - p[0]).powi(2))
            .sum()
    }

    #[test]
    fn sphere_converges_to_its_minimum() {
        let r = run(sphere, &[0.0; 10], 6000, 1);
        // Linear convergence on the sphere: 6000 evaluations take it far below 1e-10.
        assert!(r.f < 1e-10, "{}", r.f);
        assert!(r.x.iter().all(|v| (v - 1.0).abs() < 1e-5));
    }

    #[test]
    fn rosenbrock_finds_the_valley_minimum() {
        // The 6-d Rosenbrock function's global minimum is 0 at (1, ..., 1).
        let r = run(rosenbrock, &[-1.0, 1.0, -1.0, 1.0, -1.0, 1.0], 20000, 3);
        assert!(r.f < 1e-8, "{}", r.f);
        assert!(r.x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{:?}", r.x);
    }

    #[test]
    fn same_seed_same_answer_and_budget_is_kept() {
        let a = run(rosenbrock, &[0.0; 4], 300, 9);
        let b = run(rosenbrock, &[0.0; 4], 300, 9);
        assert_eq!(a, b);
        assert!(a.evaluations <= 300);
        // The history of the best value never increases.
        assert!(a.history.windows(2).all(|h| h[1] <= h[0]));
        let c = run(rosenbrock, &[0.0; 4], 300, 10);
        assert_ne!(a.x, c.x);
    }
}
