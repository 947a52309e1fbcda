//! Algorithm 1 for a nonlinear control-affine game (eq. 13) with the value approximated by a
//! critic basis, `C(x) ≈ Wᵀφ(x)` (eq. 26).
//!
//! Each policy evaluation (23) is linear in `W`: at a state `x`,
//!
//! ```text
//!   Wᵀ ∇φ(x) (f + g u_o + k u_a) = -(Q(x) + R_s(u_o) - γ² |u_a|²)
//! ```
//!
//! so stacking the equation over sampled states (seeded uniform samples in a box, or a user
//! grid) gives a least-squares problem, solved by SVD with a rank check. The operator policy
//! is the saturated greedy policy (25) of the previous outer critic, the adversary the greedy
//! policy (24) of the previous inner critic, starting from `u_a = 0`.
//!
//! **Stabilizing start (checked two ways).** Before iterating, the closed loop
//! `x' = f + g u_o⁽⁰⁾(x)` is integrated (RK4 at a fixed step, or Dopri5 with error control: [`HorizonIntegrator`]) from a subset of the samples over a horizon;
//! every trajectory must shrink by the factor [`StabilityCheck::max_ratio`], else
//! [`PiError::InitialPolicyNotStabilizing`] (or, for a gain of the linearised game,
//! [`PiError::LinearisedGainNotStabilizing`], which names the candidate). This is the direct
//! test of the property Algorithm 1 needs; it is a finite-horizon check on the samples, not a
//! proof. During the iteration, [`NonlinearPiOptions::policy_check`] says how each policy pair
//! is checked: by the sign of its evaluated value ([`PolicyCheck::PositiveValue`]) or by the
//! same horizon test on the pair's closed loop `x' = f + g u_o + k u_a`
//! ([`PolicyCheck::Horizon`]); a violation ends the run with [`PiStatus::LostStability`] and
//! the last good weights.

use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use saddle_core::basis::Basis;
use saddle_core::integrate::{Dopri5, Dopri5Settings, Dopri5Status, Rk4};
use saddle_core::saturation::SaturatedCost;
use saddle_core::system::DynSystem;

use super::{InitialGain, PiError, PiStatus};
use crate::riccati::validate::check_tolerance;
use crate::riccati::InputError;

/// The game to solve: system (eq. 13), critic basis, state cost `Q(x)`, input cost `R_s`
/// (eq. 16, with its saturation) and attenuation γ.
#[derive(Clone, Copy)]
pub struct NonlinearPiProblem<'a> {
    /// The control-affine system `x' = f + g u + k d` (column-major `g`, `k`).
    pub system: &'a (dyn DynSystem + Sync),
    /// Critic basis `φ` (dimension `n` of the system).
    pub basis: &'a (dyn Basis + Sync),
    /// State cost `Q(x) >= 0`.
    pub q: &'a (dyn Fn(&[f64]) -> f64 + Sync),
    /// Input cost `R_s` and saturation of the operator (`m` channels).
    pub cost: &'a SaturatedCost,
    /// Attenuation level γ (unused when the system has no adversary, `p = 0`).
    pub gamma: f64,
    /// The adversary's admissible box `|u_a,i| ≤ d̄_i` (`p` positive bounds, `+∞` allowed);
    /// `None`: unbounded. Its greedy policy (24) is then clamped into the box, the exact
    /// maximiser of the Hamiltonian, which is separable and concave in `u_a`: the bounded
    /// game the learned controller flies (DESIGN.md §10).
    pub adversary_bound: Option<&'a [f64]>,
}

/// The stabilizing operator policy `u_o⁽⁰⁾` that starts Algorithm 1.
#[derive(Clone, Copy)]
pub enum InitialPolicy<'a> {
    /// The greedy policy (25) of these critic weights (length `L`).
    Weights(&'a [f64]),
    /// Any state feedback `u = π(x)`, written into the `m`-slice; it must respect the
    /// saturation bounds (where `R_s` is finite).
    Feedback(&'a (dyn Fn(&[f64], &mut [f64]) + Sync)),
    /// The linear feedback `u = -K₀x` of a gain found for the game linearised at the origin
    /// ([`admissible_initial_gain`](super::admissible_initial_gain) on
    /// [`linearise`](super::linearise)), passed through the game's saturation
    /// `ū tanh(v/ū)` on bounded channels: the same map as the greedy policy (25), so the
    /// start has the gain `K₀` at the origin and stays inside the bounds. A horizon-test
    /// failure is [`PiError::LinearisedGainNotStabilizing`] and names `source`.
    Gain {
        /// `K₀` (`m x n`).
        k: &'a DMatrix<f64>,
        /// Which candidate it is.
        source: InitialGain,
    },
}

/// Where the Bellman equation (23) is enforced.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    /// `count` states uniform in the box `[lower, upper]` from `ChaCha8Rng::seed_from_u64(seed)`.
    Box {
        /// Lower corner (length `n`).
        lower: Vec<f64>,
        /// Upper corner (length `n`).
        upper: Vec<f64>,
        /// Number of samples (at least the basis length `L`).
        count: usize,
        /// RNG seed.
        seed: u64,
    },
    /// User-given states, each of length `n`.
    Points(Vec<Vec<f64>>),
}

impl Samples {
    /// A full tensor grid with `per_axis` points per coordinate from `lower` to `upper`
    /// (inclusive), as [`Samples::Points`]: `per_axis^n` states. Returns `None` when the
    /// corners differ in length, `per_axis < 2`, or the grid would exceed 10⁶ points.
    pub fn grid(lower: &[f64], upper: &[f64], per_axis: usize) -> Option<Samples> {
        let n = lower.len();
        if upper.len() != n || per_axis < 2 {
            return None;
        }
        let total = (0..n).try_fold(1usize, |acc, _| acc.checked_mul(per_axis))?;
        if total > 1_000_000 {
            return None;
        }
        let step = |i: usize, k: usize| {
            lower[i] + (upper[i] - lower[i]) * k as f64 / (per_axis - 1) as f64
        };
        let points = (0..total)
            .map(|mut idx| {
                (0..n)
                    .map(|i| {
                        let k = idx % per_axis;
                        idx /= per_axis;
                        step(i, k)
                    })
                    .collect()
            })
            .collect();
        Some(Samples::Points(points))
    }
}

/// How each policy pair is checked during the iteration (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PolicyCheck {
    /// Each evaluated value must be positive on the samples, `C(x)/|x|² > 0`: the value of
    /// a stabilizing pair is positive away from the origin. Cheap (no simulation), and
    /// sound when that value is positive definite to second order, e.g. `Q > 0` near the
    /// origin. A state cost that is only semidefinite there (`x1⁴ + x2²/2`) gives values
    /// that grow like `x1⁴` along an axis, and a least-squares fit of a value outside the
    /// basis crosses zero there although the pair is stable.
    PositiveValue,
    /// Before each evaluation (23) the pair's closed loop `x' = f + g u_o + k u_a` must pass
    /// this horizon test from the samples: the nonlinear analogue of the linear PI's
    /// Hurwitz test of `A - BK + DL`, at one simulation per inner iteration. The diagnostic
    /// of a failure is the failing trajectory's `|x(T)| / |x(0)|`.
    Horizon(StabilityCheck),
}

/// Finite-horizon check that the initial policy stabilizes (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityCheck {
    /// Simulated time (default 20).
    pub horizon: f64,
    /// How the trajectories are integrated (default Dopri5 at a relative tolerance of
    /// 1e-6).
    pub integrator: HorizonIntegrator,
    /// Required `|x(T)| / |x(0)|` at most this (default 0.5).
    pub max_ratio: f64,
    /// Trajectories simulated, from the first samples (default 32).
    pub max_trajectories: usize,
}

impl Default for StabilityCheck {
    fn default() -> Self {
        Self {
            horizon: 20.0,
            integrator: HorizonIntegrator::Dopri5 { rtol: 1e-6 },
            max_ratio: 0.5,
            max_trajectories: 32,
        }
    }
}

/// The integrator of a horizon test. The test asks only whether `|x(T)|` ends below
/// `max_ratio |x(0)|`, so it needs the trajectory's size, not its digits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HorizonIntegrator {
    /// Classic RK4 at a fixed step (s), the divergence bound checked after every step: for
    /// a stiff loop (the quadrotor's rate poles near -257 s⁻¹) whose fastest pole an
    /// explicit error-controlled step would have to resolve anyway.
    Rk4 {
        /// The step (s).
        step: f64,
    },
    /// Dormand-Prince 5(4) with error control (`rtol`, and an absolute tolerance of
    /// `1e-8 |x(0)|`), the divergence bound checked every second: a smooth loop that
    /// settles in a few seconds takes tens of steps where RK4 at 10 ms takes 2000.
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
    },
}

/// Which form of the Bellman equation (23) each policy evaluation fits at the samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum BellmanForm {
    /// The differential form at each sample `x`: `Wᵀ∇φ(x)(f + g u_o + k u_a) = -r(x)`
    /// (eq. 23), one evaluation of the system per sample.
    #[default]
    Pointwise,
    /// The integral (interval) form along the pair's closed-loop trajectory from each
    /// sample: `Wᵀ(φ(x(0)) − φ(x(T))) = ∫₀ᵀ r dt`, the interval Bellman equation of
    /// integral reinforcement learning (Vrabie & Lewis, Neural Networks 22 (2009)),
    /// integrated by RK4 at `step` over `horizon`. Where the closed loop mixes fast and slow
    /// modes the differential form's rows barely see the slow directions of `W` (the
    /// Lyapunov operator of `A_cl` has condition about `|λ_fast / λ_slow|`); an interval as
    /// long as the slow modes makes the rows the value's own increments, well conditioned in
    /// every direction, at the cost of `horizon / step` RK4 steps per sample.
    Interval {
        /// `T` (s, > 0).
        horizon: f64,
        /// RK4 step (s, > 0, at most `horizon`).
        step: f64,
    },
    /// Both in one least squares: each sample's differential row and its interval row,
    /// the latter divided by `T` (an average rate, in the differential row's units) and
    /// multiplied by `weight`. The differential rows fix `∇V` along the flow, which the greedy
    /// policy needs, and the interval rows the value's slow directions, which the
    /// differential rows leave loose (DESIGN.md §13 has the measurements).
    Joint {
        /// `T` (s, > 0).
        horizon: f64,
        /// RK4 step (s, > 0, at most `horizon`).
        step: f64,
        /// Weight of the interval rows (> 0).
        weight: f64,
    },
}

impl BellmanForm {
    /// The interval `(T, step)` of the interval rows, if the form has them.
    fn interval(&self) -> Option<(f64, f64)> {
        match *self {
            BellmanForm::Pointwise => None,
            BellmanForm::Interval { horizon, step } | BellmanForm::Joint { horizon, step, .. } => {
                Some((horizon, step))
            }
        }
    }
}

/// Tuning of [`nonlinear_policy_iteration`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonlinearPiOptions {
    /// ε₀: stop when `max |W_{j+1} - W_j| <= tolerance` between outer iterations (default
    /// `1e-10`).
    pub tolerance: f64,
    /// The inner loop stops when `max |W⁽ⁱ⁾ - W⁽ⁱ⁻¹⁾| <= inner_tolerance` (default `1e-11`).
    pub inner_tolerance: f64,
    /// Cap on outer iterations (default 50).
    pub max_outer: usize,
    /// Cap on inner iterations per outer one (default 100).
    pub max_inner: usize,
    /// The initial-policy check; `None` skips it (the caller vouches for the policy).
    pub stability_check: Option<StabilityCheck>,
    /// The check of each policy pair during the iteration (default
    /// [`PolicyCheck::PositiveValue`]).
    pub policy_check: PolicyCheck,
    /// Least squares with reciprocal condition below this are rejected (default `1e-12`).
    pub min_rcond: f64,
    /// The form of the Bellman equation fitted (default [`BellmanForm::Pointwise`]).
    pub bellman: BellmanForm,
}

impl Default for NonlinearPiOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            inner_tolerance: 1e-11,
            max_outer: 50,
            max_inner: 100,
            stability_check: Some(StabilityCheck::default()),
            policy_check: PolicyCheck::PositiveValue,
            min_rcond: 1e-12,
            bellman: BellmanForm::Pointwise,
        }
    }
}

/// Result of the nonlinear policy iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct NonlinearPiResult {
    /// Final critic weights `W` (`C(x) = Wᵀφ(x)`).
    pub weights: Vec<f64>,
    /// How the iteration ended.
    pub status: PiStatus,
    /// Outer iterations run.
    pub outer_iterations: usize,
    /// Inner iterations in each outer iteration.
    pub inner_iterations: Vec<usize>,
    /// Outer changes `max |W_{j+1} - W_j|`.
    pub changes: Vec<f64>,
    /// RMS over the samples of the residual of eq. (23) in the last evaluation (the
    /// approximation error of the basis for that policy pair).
    pub bellman_rms: f64,
    /// Number of samples used.
    pub samples: usize,
}

/// Per-sample system data, evaluated once (the policies change, the system does not).
struct SampleData {
    n: usize,
    m: usize,
    p: usize,
    x: Vec<f64>,
    f: Vec<f64>,
    g: Vec<f64>,
    k: Vec<f64>,
    q: Vec<f64>,
}

impl SampleData {
    fn count(&self) -> usize {
        self.q.len()
    }
    fn x(&self, s: usize) -> &[f64] {
        &self.x[s * self.n..(s + 1) * self.n]
    }
    fn f(&self, s: usize) -> &[f64] {
        &self.f[s * self.n..(s + 1) * self.n]
    }
    fn g(&self, s: usize) -> &[f64] {
        &self.g[s * self.n * self.m..(s + 1) * self.n * self.m]
    }
    fn k(&self, s: usize) -> &[f64] {
        &self.k[s * self.n * self.p..(s + 1) * self.n * self.p]
    }
}

/// `out = Mᵀ v` for a column-major `n x c` matrix `M`.
fn mat_tr_vec(mat: &[f64], n: usize, v: &[f64], out: &mut [f64]) {
    for (c, o) in out.iter_mut().enumerate() {
        *o = mat[c * n..(c + 1) * n]
            .iter()
            .zip(v)
            .map(|(a, b)| a * b)
            .sum();
    }
}

/// `out += M u` for a column-major `n x c` matrix `M`.
fn mat_vec_add(mat: &[f64], n: usize, u: &[f64], out: &mut [f64]) {
    for (c, &uc) in u.iter().enumerate() {
        for (o, a) in out.iter_mut().zip(&mat[c * n..(c + 1) * n]) {
            *o += a * uc;
        }
    }
}

fn dimension(matrix: &'static str, rows: usize, expected: usize) -> InputError {
    InputError::Dimension {
        matrix,
        expected_rows: expected,
        expected_cols: 1,
        rows,
        cols: 1,
    }
}

fn build_samples(
    prob: &NonlinearPiProblem<'_>,
    samples: &Samples,
) -> Result<SampleData, InputError> {
    let sys = prob.system;
    let (n, m, p) = (sys.n(), sys.m(), sys.p());
    let points: Vec<Vec<f64>> = match samples {
        Samples::Box {
            lower,
            upper,
            count,
            seed,
        } => {
            if lower.len() != n {
                return Err(dimension("samples.lower", lower.len(), n));
            }
            if upper.len() != n {
                return Err(dimension("samples.upper", upper.len(), n));
            }
            if lower
                .iter()
                .zip(upper)
                .any(|(l, u)| !(l.is_finite() && u.is_finite() && l < u))
            {
                return Err(InputError::InvalidOption {
                    name: "samples",
                    problem: "box corners must be finite with lower < upper in every coordinate",
                });
            }
            let mut rng = ChaCha8Rng::seed_from_u64(*seed);
            (0..*count)
                .map(|_| {
                    lower
                        .iter()
                        .zip(upper)
                        .map(|(l, u)| rng.random_range(*l..*u))
                        .collect()
                })
                .collect()
        }
        Samples::Points(pts) => {
            for pt in pts {
                if pt.len() != n {
                    return Err(dimension("samples.points[i]", pt.len(), n));
                }
                if pt.iter().any(|v| !v.is_finite()) {
                    return Err(InputError::InvalidOption {
                        name: "samples.points",
                        problem: "every coordinate must be finite",
                    });
                }
            }
            pts.clone()
        }
    };
    if points.len() < prob.basis.len() {
        return Err(InputError::InvalidOption {
            name: "samples",
            problem: "need at least as many samples as basis terms",
        });
    }
    let count = points.len();
    let mut data = SampleData {
        n,
        m,
        p,
        x: Vec::with_capacity(count * n),
        f: vec![0.0; count * n],
        g: vec![0.0; count * n * m],
        k: vec![0.0; count * n * p],
        q: Vec::with_capacity(count),
    };
    for (s, pt) in points.iter().enumerate() {
        data.x.extend_from_slice(pt);
        sys.eval(
            pt,
            &mut data.f[s * n..(s + 1) * n],
            &mut data.g[s * n * m..(s + 1) * n * m],
            &mut data.k[s * n * p..(s + 1) * n * p],
        );
        data.q.push((prob.q)(pt));
    }
    Ok(data)
}

fn validate(
    prob: &NonlinearPiProblem<'_>,
    initial: &InitialPolicy<'_>,
    opts: &NonlinearPiOptions,
) -> Result<(), InputError> {
    let sys = prob.system;
    let (n, m, p) = (sys.n(), sys.m(), sys.p());
    if prob.basis.dim() != n {
        return Err(dimension("basis (state dimension)", prob.basis.dim(), n));
    }
    if prob.basis.is_empty() {
        return Err(InputError::InvalidOption {
            name: "basis",
            problem: "has no terms",
        });
    }
    if prob.cost.len() != m {
        return Err(dimension("cost (input channels)", prob.cost.len(), m));
    }
    if p > 0 && !(prob.gamma.is_finite() && prob.gamma > 0.0) {
        return Err(InputError::InvalidGamma { gamma: prob.gamma });
    }
    if let Some(b) = prob.adversary_bound {
        if b.len() != p {
            return Err(dimension(
                "adversary_bound (adversary channels)",
                b.len(),
                p,
            ));
        }
        if !b.iter().all(|v| *v > 0.0) {
            return Err(InputError::InvalidOption {
                name: "adversary_bound",
                problem: "every bound must be positive (inf: that channel unbounded)",
            });
        }
    }
    match initial {
        InitialPolicy::Weights(w) if w.len() != prob.basis.len() => {
            return Err(dimension("initial weights", w.len(), prob.basis.len()));
        }
        InitialPolicy::Gain { k, .. } => {
            crate::riccati::validate::check_shape("K0", k, m, n)?;
        }
        _ => {}
    }
    check_tolerance("tolerance", opts.tolerance)?;
    check_tolerance("inner_tolerance", opts.inner_tolerance)?;
    check_tolerance("min_rcond", opts.min_rcond)?;
    if let BellmanForm::Joint { weight, .. } = opts.bellman {
        check_tolerance("bellman.weight", weight)?;
    }
    if let Some((horizon, step)) = opts.bellman.interval() {
        check_tolerance("bellman.horizon", horizon)?;
        check_tolerance("bellman.step", step)?;
        if step > horizon {
            return Err(InputError::InvalidOption {
                name: "bellman.step",
                problem: "must be at most bellman.horizon",
            });
        }
    }
    if opts.max_outer == 0 || opts.max_inner == 0 {
        return Err(InputError::InvalidOption {
            name: "max_outer/max_inner",
            problem: "must be at least 1",
        });
    }
    if let Some(c) = &opts.stability_check {
        let names = [
            "stability_check.horizon",
            "stability_check.step",
            "stability_check.rtol",
            "stability_check.max_ratio",
        ];
        check_horizon(c, names)?;
    }
    if let PolicyCheck::Horizon(c) = &opts.policy_check {
        let names = [
            "policy_check.horizon",
            "policy_check.step",
            "policy_check.rtol",
            "policy_check.max_ratio",
        ];
        check_horizon(c, names)?;
    }
    Ok(())
}

/// Evaluates an operator policy at `x`: the greedy policy (25) of critic weights `w`, or
/// the user feedback. `grad` (length `n`), `gtv` (length `m`), `scratch` are workspace.
struct OperatorPolicy<'a> {
    basis: &'a (dyn Basis + Sync),
    cost: &'a SaturatedCost,
    n: usize,
}

impl OperatorPolicy<'_> {
    #[allow(clippy::too_many_arguments)]
    fn eval(
        &self,
        policy: &InitialPolicy<'_>,
        x: &[f64],
        g: &[f64],
        u: &mut [f64],
        grad: &mut [f64],
        gtv: &mut [f64],
        scratch: &mut [f64],
    ) {
        match policy {
            InitialPolicy::Weights(w) => {
                self.basis.jacobian_tr_mul(x, w, grad, scratch);
                mat_tr_vec(g, self.n, grad, gtv);
                self.cost.greedy(gtv, u);
            }
            InitialPolicy::Feedback(fb) => fb(x, u),
            InitialPolicy::Gain { k, .. } => {
                let sat = self.cost.saturation();
                for (c, uc) in u.iter_mut().enumerate() {
                    let v = -(0..self.n).map(|j| k[(c, j)] * x[j]).sum::<f64>();
                    let bound = sat.bounds()[c];
                    // tanh rounds to ±1 for |v| above ~19 ū; the start must stay strictly
                    // inside the box, where R_s (eq. 16) has a finite gradient.
                    let inside = bound * (1.0 - f64::EPSILON);
                    *uc = sat.sat_channel(c, v).clamp(-inside, inside);
                }
            }
        }
    }
}

/// Runs Algorithm 1 on a nonlinear game with a basis critic (see the module docs).
pub fn nonlinear_policy_iteration(
    prob: &NonlinearPiProblem<'_>,
    initial: InitialPolicy<'_>,
    samples: &Samples,
    opts: &NonlinearPiOptions,
) -> Result<NonlinearPiResult, PiError> {
    validate(prob, &initial, opts)?;
    let data = build_samples(prob, samples)?;
    let (n, m, p) = (data.n, data.m, data.p);
    let l_len = prob.basis.len();
    let ns = data.count();
    let g2 = if p > 0 { prob.gamma * prob.gamma } else { 1.0 };
    let op = OperatorPolicy {
        basis: prob.basis,
        cost: prob.cost,
        n,
    };
    let mut grad = vec![0.0; n];
    let mut gtv = vec![0.0; m];
    let mut scratch = vec![0.0; prob.basis.scratch_len()];
    let mut u = vec![0.0; m];
    let mut ua = vec![0.0; p];

    // The initial policy must respect the saturation box on every sample.
    for s in 0..ns {
        op.eval(
            &initial,
            data.x(s),
            data.g(s),
            &mut u,
            &mut grad,
            &mut gtv,
            &mut scratch,
        );
        if let Some((channel, &value)) = u
            .iter()
            .enumerate()
            .find(|(c, v)| !v.is_finite() || v.abs() >= prob.cost.saturation().bounds()[*c])
        {
            return Err(PiError::InitialPolicyOutOfBounds {
                sample: s,
                channel,
                value,
            });
        }
    }
    if let Some(check) = &opts.stability_check {
        if let Err(e) = horizon_test(prob, &op, &initial, None, &data, check) {
            return Err(match initial {
                InitialPolicy::Gain { source, .. } => PiError::LinearisedGainNotStabilizing {
                    candidate: source,
                    sample: e.sample,
                    initial_norm: e.initial_norm,
                    final_norm: e.final_norm,
                },
                _ => PiError::InitialPolicyNotStabilizing {
                    sample: e.sample,
                    initial_norm: e.initial_norm,
                    final_norm: e.final_norm,
                },
            });
        }
    }

    let mut w_outer: Option<Vec<f64>> = match initial {
        InitialPolicy::Weights(w) => Some(w.to_vec()),
        InitialPolicy::Feedback(_) | InitialPolicy::Gain { .. } => None,
    };
    let mut last_good = w_outer.clone();
    let mut inner_iterations = Vec::new();
    let mut changes = Vec::new();
    let mut bellman_rms = f64::NAN;
    let mut status = PiStatus::MaxIterations {
        last_change: f64::INFINITY,
    };
    // The joint form stacks each sample's interval row below the differential rows.
    let rows = match opts.bellman {
        BellmanForm::Joint { .. } => 2 * ns,
        _ => ns,
    };
    let mut phi_mat = DMatrix::<f64>::zeros(rows, l_len);
    let mut rhs = DVector::<f64>::zeros(rows);
    let mut xdot = vec![0.0; n];
    let mut row = vec![0.0; l_len];
    let mut phi = vec![0.0; l_len];

    'outer: for j in 0..opts.max_outer {
        let policy_w = w_outer.clone();
        let policy = match &policy_w {
            Some(w) => InitialPolicy::Weights(w),
            None => initial,
        };
        let mut w_inner: Option<Vec<f64>> = None;
        let mut inner = 0;
        let mut inner_change = f64::INFINITY;
        for i in 0..opts.max_inner {
            inner = i + 1;
            // The pair (u_o⁽ʲ⁾, u_a⁽ⁱ⁾) must be stabilizing for its value (23) to exist; the
            // first pair is the initial policy with u_a = 0, checked above.
            if let PolicyCheck::Horizon(check) = &opts.policy_check {
                if j > 0 || i > 0 {
                    let (mut agrad, mut ascratch) = (vec![0.0; n], scratch.clone());
                    let mut adversary = |x: &[f64], k: &[f64], ua: &mut [f64]| {
                        let w = w_inner.as_deref();
                        let b = prob.adversary_bound;
                        greedy_adversary(prob.basis, b, w, x, k, g2, ua, &mut agrad, &mut ascratch)
                    };
                    let adversary: &mut AdversaryPolicy<'_> = &mut adversary;
                    if let Err(e) = horizon_test(prob, &op, &policy, Some(adversary), &data, check)
                    {
                        status = PiStatus::LostStability {
                            outer: j,
                            inner: i,
                            diagnostic: e.final_norm / e.initial_norm,
                        };
                        inner_iterations.push(inner);
                        break 'outer;
                    }
                }
            }
            // The interval rows integrate one trajectory per sample, the costly part of an
            // evaluation: they run in parallel, each with its own workspace, and every row
            // is the same arithmetic whatever the thread count.
            let interval_rows: Vec<(Vec<f64>, f64)> = match opts.bellman.interval() {
                None => Vec::new(),
                Some(interval_of) => (0..ns)
                    .into_par_iter()
                    .map_init(
                        || IntervalWork::new(n, m, p, prob.basis.scratch_len(), l_len),
                        |work, s| {
                            let mut r = vec![0.0; l_len];
                            let integral = work.row(
                                prob,
                                &op,
                                &policy,
                                w_inner.as_deref(),
                                data.x(s),
                                interval_of,
                                &mut r,
                            );
                            (r, integral)
                        },
                    )
                    .collect(),
            };
            for s in 0..ns {
                let x = data.x(s);
                op.eval(
                    &policy,
                    x,
                    data.g(s),
                    &mut u,
                    &mut grad,
                    &mut gtv,
                    &mut scratch,
                );
                // eq. (24) from the previous inner critic; u_a⁽⁰⁾ = 0.
                greedy_adversary(
                    prob.basis,
                    prob.adversary_bound,
                    w_inner.as_deref(),
                    x,
                    data.k(s),
                    g2,
                    &mut ua,
                    &mut grad,
                    &mut scratch,
                );
                if !matches!(opts.bellman, BellmanForm::Interval { .. }) {
                    xdot.copy_from_slice(data.f(s));
                    mat_vec_add(data.g(s), n, &u, &mut xdot);
                    mat_vec_add(data.k(s), n, &ua, &mut xdot);
                    prob.basis.jacobian_mul(x, &xdot, &mut row, &mut scratch);
                    let ua2: f64 = ua.iter().map(|v| v * v).sum();
                    rhs[s] = -(data.q[s] + prob.cost.cost(&u) - g2 * ua2);
                    for (c, v) in row.iter().enumerate() {
                        phi_mat[(s, c)] = *v;
                    }
                }
                if let Some((irow, integral)) = interval_rows.get(s) {
                    let (at, scale) = match opts.bellman {
                        BellmanForm::Joint {
                            weight, horizon, ..
                        } => (ns + s, weight / horizon),
                        _ => (s, 1.0),
                    };
                    rhs[at] = scale * integral;
                    for (c, v) in irow.iter().enumerate() {
                        phi_mat[(at, c)] = scale * v;
                    }
                }
            }
            if !(phi_mat.iter().all(|v| v.is_finite()) && rhs.iter().all(|v| v.is_finite())) {
                // An interval trajectory left, or its cost became infinite (a state cost's
                // barrier, such as the tilt barrier of the quadrotor game): the pair is not
                // admissible from that sample.
                status = PiStatus::LostStability {
                    outer: j,
                    inner: i,
                    diagnostic: f64::INFINITY,
                };
                inner_iterations.push(inner);
                break 'outer;
            }
            let svd = phi_mat.clone().svd(true, true);
            let smax = svd.singular_values.max();
            let smin = svd.singular_values.min();
            let rcond = if smax > 0.0 { smin / smax } else { 0.0 };
            if rcond.is_nan() || rcond < opts.min_rcond {
                return Err(PiError::RankDeficient {
                    rcond,
                    samples: ns,
                    terms: l_len,
                });
            }
            let w = svd.solve(&rhs, 0.0).map_err(|_| PiError::RankDeficient {
                rcond,
                samples: ns,
                terms: l_len,
            })?;
            let resid = &phi_mat * &w - &rhs;
            bellman_rms = (resid.norm_squared() / rows as f64).sqrt();
            let w: Vec<f64> = w.iter().copied().collect();
            // The value of a stabilizing policy pair is positive away from the origin.
            if opts.policy_check == PolicyCheck::PositiveValue {
                let mut min_ratio = f64::INFINITY;
                for s in 0..ns {
                    let x = data.x(s);
                    let x2: f64 = x.iter().map(|v| v * v).sum();
                    if x2 > 0.0 {
                        prob.basis.eval(x, &mut phi);
                        let c: f64 = phi.iter().zip(&w).map(|(a, b)| a * b).sum();
                        min_ratio = min_ratio.min(c / x2);
                    }
                }
                if min_ratio.is_nan() || min_ratio <= 0.0 {
                    status = PiStatus::LostStability {
                        outer: j,
                        inner: i,
                        diagnostic: min_ratio,
                    };
                    inner_iterations.push(inner);
                    break 'outer;
                }
            }
            let change = w_inner
                .as_ref()
                .map_or(f64::INFINITY, |prev| max_abs_diff(&w, prev));
            w_inner = Some(w);
            inner_change = change;
            if p == 0 || change <= opts.inner_tolerance {
                break;
            }
        }
        // A capped inner loop: its value is not the evaluated saddle for this operator.
        let inner_capped = p > 0 && inner_change > opts.inner_tolerance;
        inner_iterations.push(inner);
        let wj = w_inner.expect("inner loop runs at least once");
        let change = w_outer
            .as_ref()
            .map_or(f64::INFINITY, |prev| max_abs_diff(&wj, prev));
        changes.push(change);
        last_good = Some(wj.clone());
        w_outer = Some(wj); // eq. (25): the next operator is greedy for this critic
        if change <= opts.tolerance {
            status = if inner_capped {
                PiStatus::MaxIterations {
                    last_change: inner_change,
                }
            } else {
                PiStatus::Converged
            };
            break;
        }
        status = PiStatus::MaxIterations {
            last_change: change,
        };
    }
    Ok(NonlinearPiResult {
        weights: last_good.unwrap_or_else(|| vec![f64::NAN; l_len]),
        status,
        outer_iterations: inner_iterations.len(),
        inner_iterations,
        changes,
        bellman_rms,
        samples: ns,
    })
}

/// The horizon, the integrator's step or tolerance and the ratio of a horizon test, each
/// finite and positive; `names` are their keys (`horizon`, `step`, `rtol`, `max_ratio`).
fn check_horizon(c: &StabilityCheck, names: [&'static str; 4]) -> Result<(), InputError> {
    check_tolerance(names[0], c.horizon)?;
    match c.integrator {
        HorizonIntegrator::Rk4 { step } => check_tolerance(names[1], step)?,
        HorizonIntegrator::Dopri5 { rtol } => check_tolerance(names[2], rtol)?,
    }
    check_tolerance(names[3], c.max_ratio)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The greedy adversary (24) of critic weights `w` at `x` (`k` column-major `n x p`),
/// clamped into `bound` if any; zero without weights (`u_a⁽⁰⁾ = 0`). `grad` (length `n`) and
/// `scratch` are workspace.
#[allow(clippy::too_many_arguments)]
fn greedy_adversary(
    basis: &dyn Basis,
    bound: Option<&[f64]>,
    w: Option<&[f64]>,
    x: &[f64],
    k: &[f64],
    g2: f64,
    ua: &mut [f64],
    grad: &mut [f64],
    scratch: &mut [f64],
) {
    let Some(w) = w.filter(|_| !ua.is_empty()) else {
        ua.fill(0.0);
        return;
    };
    basis.jacobian_tr_mul(x, w, grad, scratch);
    adversary_of_gradient(k, grad, g2, bound, ua);
}

/// The greedy adversary (24) given the critic's gradient `∇V̂` at `x`: `u_a = kᵀ∇V̂ / (2γ²)`
/// (`k` column-major `n x p`, `g2 = γ²`), clamped into `bound` if any (the maximiser of the
/// Hamiltonian over the box).
pub(crate) fn adversary_of_gradient(
    k: &[f64],
    grad: &[f64],
    g2: f64,
    bound: Option<&[f64]>,
    ua: &mut [f64],
) {
    mat_tr_vec(k, grad.len(), grad, ua);
    ua.iter_mut().for_each(|v| *v /= 2.0 * g2);
    saddle_core::learner::clamp_adversary(ua, bound);
}

/// Workspace of the interval Bellman rows ([`BellmanForm::Interval`]): the augmented state
/// `[x; J]` with `J' = r = Q(x) + R_s(u_o) − γ²|u_a|²` and its RK4 stages.
struct IntervalWork {
    n: usize,
    f: Vec<f64>,
    g: Vec<f64>,
    k: Vec<f64>,
    u: Vec<f64>,
    ua: Vec<f64>,
    grad: Vec<f64>,
    gtv: Vec<f64>,
    scratch: Vec<f64>,
    y: Vec<f64>,
    stages: [Vec<f64>; 5],
    phi: Vec<f64>,
}

impl IntervalWork {
    fn new(n: usize, m: usize, p: usize, scratch: usize, l: usize) -> Self {
        Self {
            n,
            f: vec![0.0; n],
            g: vec![0.0; n * m],
            k: vec![0.0; n * p],
            u: vec![0.0; m],
            ua: vec![0.0; p],
            grad: vec![0.0; n],
            gtv: vec![0.0; m],
            scratch: vec![0.0; scratch],
            y: vec![0.0; n + 1],
            stages: core::array::from_fn(|_| vec![0.0; n + 1]),
            phi: vec![0.0; l],
        }
    }

    /// `d[x; J]/dt` at `y` under the operator `policy` and the greedy adversary of `w_d`.
    #[allow(clippy::too_many_arguments)]
    fn rate(
        &mut self,
        prob: &NonlinearPiProblem<'_>,
        op: &OperatorPolicy<'_>,
        policy: &InitialPolicy<'_>,
        w_d: Option<&[f64]>,
        g2: f64,
        y: &[f64],
        dy: &mut [f64],
    ) {
        let n = self.n;
        let x = &y[..n];
        prob.system.eval(x, &mut self.f, &mut self.g, &mut self.k);
        op.eval(
            policy,
            x,
            &self.g,
            &mut self.u,
            &mut self.grad,
            &mut self.gtv,
            &mut self.scratch,
        );
        greedy_adversary(
            prob.basis,
            prob.adversary_bound,
            w_d,
            x,
            &self.k,
            g2,
            &mut self.ua,
            &mut self.grad,
            &mut self.scratch,
        );
        dy[..n].copy_from_slice(&self.f);
        mat_vec_add(&self.g, n, &self.u, &mut dy[..n]);
        mat_vec_add(&self.k, n, &self.ua, &mut dy[..n]);
        let ua2: f64 = self.ua.iter().map(|v| v * v).sum();
        dy[n] = (prob.q)(x) + prob.cost.cost(&self.u) - g2 * ua2;
    }

    /// Writes `φ(x0) − φ(x(T))` into `row` and returns `∫₀ᵀ r dt` (RK4 at `step`, the last
    /// step shortened to end at `T`); non-finite if the trajectory left.
    #[allow(clippy::too_many_arguments)]
    fn row(
        &mut self,
        prob: &NonlinearPiProblem<'_>,
        op: &OperatorPolicy<'_>,
        policy: &InitialPolicy<'_>,
        w_d: Option<&[f64]>,
        x0: &[f64],
        (horizon, step): (f64, f64),
        row: &mut [f64],
    ) -> f64 {
        let n = self.n;
        let g2 = if self.ua.is_empty() {
            1.0
        } else {
            prob.gamma * prob.gamma
        };
        let mut y = core::mem::take(&mut self.y);
        let mut st = core::mem::take(&mut self.stages);
        y[..n].copy_from_slice(x0);
        y[n] = 0.0;
        let steps = (horizon / step).ceil() as usize;
        for i in 0..steps {
            let h = step.min(horizon - i as f64 * step);
            let [k1, k2, k3, k4, tmp] = &mut st;
            self.rate(prob, op, policy, w_d, g2, &y, k1);
            for ((t, a), b) in tmp.iter_mut().zip(&y).zip(k1.iter()) {
                *t = a + 0.5 * h * b;
            }
            self.rate(prob, op, policy, w_d, g2, tmp, k2);
            for ((t, a), b) in tmp.iter_mut().zip(&y).zip(k2.iter()) {
                *t = a + 0.5 * h * b;
            }
            self.rate(prob, op, policy, w_d, g2, tmp, k3);
            for ((t, a), b) in tmp.iter_mut().zip(&y).zip(k3.iter()) {
                *t = a + h * b;
            }
            self.rate(prob, op, policy, w_d, g2, tmp, k4);
            for (j, v) in y.iter_mut().enumerate() {
                *v += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            if !y.iter().all(|v| v.is_finite()) {
                break;
            }
        }
        prob.basis.eval(x0, row);
        prob.basis.eval(&y[..n], &mut self.phi);
        for (r, p) in row.iter_mut().zip(&self.phi) {
            *r -= p;
        }
        let integral = y[n];
        self.y = y;
        self.stages = st;
        integral
    }
}

/// The adversary's input `u_a(x)` given `x` and `k(x)`, written into the `p`-slice.
type AdversaryPolicy<'a> = dyn FnMut(&[f64], &[f64], &mut [f64]) + 'a;

/// A trajectory of the horizon test that did not shrink.
struct HorizonFailure {
    sample: usize,
    initial_norm: f64,
    final_norm: f64,
}

/// Integrates `x' = f + g u_o(x) + k u_a(x)` from the first samples and requires each
/// trajectory to shrink by `max_ratio` within the horizon. `adversary(x, k(x), u_a)`
/// writes the adversary's input; `None` for the initial-policy check (no adversary).
fn horizon_test(
    prob: &NonlinearPiProblem<'_>,
    op: &OperatorPolicy<'_>,
    operator: &InitialPolicy<'_>,
    mut adversary: Option<&mut AdversaryPolicy<'_>>,
    data: &SampleData,
    check: &StabilityCheck,
) -> Result<(), HorizonFailure> {
    let (n, m, p) = (data.n, data.m, data.p);
    let sys = prob.system;
    let mut f = vec![0.0; n];
    let mut g = vec![0.0; n * m];
    let mut k = vec![0.0; n * p];
    let mut u = vec![0.0; m];
    let mut ua = vec![0.0; p];
    let mut grad = vec![0.0; n];
    let mut gtv = vec![0.0; m];
    let mut scratch = vec![0.0; prob.basis.scratch_len()];
    let template = DVector::<f64>::zeros(n);
    let mut rk4 = Rk4::new(&template);
    for s in 0..data.count().min(check.max_trajectories) {
        let x0 = data.x(s);
        let n0 = x0.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n0 == 0.0 {
            continue;
        }
        let mut y = DVector::from_column_slice(x0);
        let mut rhs = |_t: f64, y: &DVector<f64>, dy: &mut DVector<f64>| {
            let x = y.as_slice();
            sys.eval(x, &mut f, &mut g, &mut k);
            op.eval(operator, x, &g, &mut u, &mut grad, &mut gtv, &mut scratch);
            dy.as_mut_slice().copy_from_slice(&f);
            mat_vec_add(&g, n, &u, dy.as_mut_slice());
            if let Some(adversary) = adversary.as_mut() {
                adversary(x, &k, &mut ua);
                mat_vec_add(&k, n, &ua, dy.as_mut_slice());
            }
        };
        let mut final_norm = n0;
        match check.integrator {
            HorizonIntegrator::Rk4 { step } => {
                let steps = (check.horizon / step).ceil() as usize;
                for i in 0..steps {
                    rk4.step(&mut rhs, i as f64 * step, &mut y, step);
                    final_norm = y.norm();
                    if !final_norm.is_finite() || final_norm > 1e6 * n0 {
                        break;
                    }
                }
            }
            HorizonIntegrator::Dopri5 { rtol } => {
                let settings = Dopri5Settings {
                    rtol,
                    atol: 1e-8 * n0,
                    warm_start: true,
                    ..Dopri5Settings::default()
                };
                let mut dopri = match Dopri5::new(&template, settings) {
                    Ok(d) => d,
                    // Tolerances out of range (a subnormal |x(0)|): the trajectory is at
                    // the origin already.
                    Err(_) => continue,
                };
                let chunks = check.horizon.ceil().max(1.0) as usize;
                let dt = check.horizon / chunks as f64;
                for i in 0..chunks {
                    let t0 = i as f64 * dt;
                    let report = dopri.integrate(&mut rhs, t0, &mut y, t0 + dt);
                    final_norm = y.norm();
                    if report.status != Dopri5Status::Success {
                        // A non-finite state or the step limit within one second: the loop
                        // is leaving, or too stiff to tell; either fails the test.
                        final_norm = f64::INFINITY;
                        break;
                    }
                    if !final_norm.is_finite() || final_norm > 1e6 * n0 {
                        break;
                    }
                }
            }
        }
        if final_norm.is_nan() || final_norm > check.max_ratio * n0 {
            return Err(HorizonFailure {
                sample: s,
                initial_norm: n0,
                final_norm,
            });
        }
    }
    Ok(())
}
