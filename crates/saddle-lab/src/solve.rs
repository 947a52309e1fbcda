//! `saddle solve`: one problem, one method, one JSON-serialisable [`Solution`].
//!
//! Methods: `riccati` (CARE/GARE, linear problems), `pi` (offline policy iteration,
//! Algorithm 1), `online` (the online learner with its default configuration),
//! `online-paper` (the paper-literal configuration) and `online-sync` (the synchronous
//! actor-critic of Vamvoudakis & Lewis 2010, [`saddle_core::synchronous`], in
//! `solve/online_sync.rs`). `online` integrates with adaptive
//! Dormand-Prince 5(4) between the learner's schedule instants and stops at the first stack
//! period at which the learner's convergence criteria hold ([`Stop::Converged`]);
//! `online-paper` runs the paper's fixed-step RK4 to the horizon (its laws never meet the
//! criteria, and their blow-ups are stiff, so an adaptive step would crawl into them).
//! `[online] integrator = "rk4" | "dopri5"` (a `run.step` alone means RK4) and
//! `stop = "converged" | "horizon"` override either default. Every solution carries the same
//! independent check, [`hji_residual`], computed here from the problem's own expressions,
//! whatever the method.

use crate::problem::{OnlineIntegrator, OnlineStop, Problem, ProblemKind};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use saddle_core::learner::online::{Integration, Stop};
use saddle_core::learner::{
    InputCost, LearnerConfig, OnlineRun, Problem as LearnerProblem, QuadraticInput, RunStatus,
};
use saddle_core::saturation::{SaturatedCost, Saturation};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

mod online_sync;

/// A solution method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Riccati equation (CARE without adversary, GARE with one): linear problems only.
    Riccati,
    /// Offline nested policy iteration (Algorithm 1).
    Pi,
    /// The online learner, default configuration.
    Online,
    /// The online learner, the paper's laws as printed.
    OnlinePaper,
    /// The synchronous actor-critic of Vamvoudakis & Lewis (2010; 2012 for zero-sum).
    OnlineSync,
}

impl Method {
    /// Every method, in suite order.
    pub const ALL: [Method; 5] = [
        Method::Riccati,
        Method::Pi,
        Method::Online,
        Method::OnlinePaper,
        Method::OnlineSync,
    ];

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Riccati => "riccati",
            Self::Pi => "pi",
            Self::Online => "online",
            Self::OnlinePaper => "online-paper",
            Self::OnlineSync => "online-sync",
        }
    }

    /// True for the seeded (online) methods.
    pub fn is_seeded(self) -> bool {
        matches!(self, Self::Online | Self::OnlinePaper | Self::OnlineSync)
    }

    /// Why this method does not apply to `problem`, if it does not.
    pub fn not_applicable(self, problem: &Problem) -> Option<&'static str> {
        match (self, &problem.kind) {
            (Self::Riccati, ProblemKind::Nonlinear(_)) => {
                Some("the Riccati equation solves linear problems only; use --method pi or online")
            }
            (Self::OnlineSync, _) => online_sync::not_applicable(problem),
            _ => None,
        }
    }
}

impl core::fmt::Display for Method {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A method name that is not one of [`Method::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown method `{0}` (expected riccati, pi, online, online-paper or online-sync)")]
pub struct UnknownMethod(pub String);

impl core::str::FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, UnknownMethod> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}

/// Options of one solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolveOptions {
    /// Seed of the online methods (initial weights, exploration, samples).
    pub seed: u64,
}

/// The result of one solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Solution {
    /// Problem name.
    pub problem: String,
    /// Method used.
    pub method: Method,
    /// Names of the critic basis terms.
    pub basis: Vec<String>,
    /// Critic weights, one per basis term.
    pub weights: Vec<f64>,
    /// `P` of `V = xᵀPx` (linear problems), rows.
    #[serde(rename = "P")]
    pub p: Option<Vec<Vec<f64>>>,
    /// `γ*` (linear zero-sum problems).
    pub gamma_star: Option<f64>,
    /// The method's own residual: relative Riccati residual (riccati), last value change
    /// (pi), final HJI residual on the stack (online).
    pub residual: f64,
    /// [`hji_residual`] of the returned weights, the same check for every method.
    pub hji_residual: f64,
    /// Whether the method reports convergence.
    pub converged: bool,
    /// How the method ended; written as its status line (`converged`, `not converged: ...`,
    /// `diverged at t = ...: ...`).
    pub status: SolveStatus,
    /// Iterations (riccati: Newton steps; pi: outer iterations), when meaningful.
    pub iterations: Option<usize>,
    /// Seed (online methods).
    pub seed: Option<u64>,
    /// Initial critic weights (online methods).
    pub initial_weights: Option<Vec<f64>>,
    /// `‖W - W*‖ / ‖W*‖` against the file's `[answer]`, when it has one.
    pub rel_error: Option<f64>,
    /// Same for the initial weights (online methods).
    pub initial_rel_error: Option<f64>,
    /// Wall-clock time of the solve (s).
    pub wall_time_s: f64,
    /// Method-specific diagnostics (riccati: sign iterations, Hamiltonian distance from the
    /// imaginary axis, closed-loop spectral abscissa; pi: samples, Bellman RMS; online:
    /// final time, stack size and rank, smallest singular value and condition number of
    /// the stack, last weight change). Non-finite values are written as `null`.
    pub diagnostics: BTreeMap<&'static str, f64>,
    /// Integrator of the online methods (`dopri5` or `rk4`).
    pub integrator: Option<&'static str>,
    /// When the online run was set to end (`converged` or `horizon`); the time it ended is
    /// `diagnostics.t_end`.
    pub stop: Option<&'static str>,
    /// Where policy iteration's initial policy came from (written `given`, `zero`, `lqr`
    /// or `central_hinf`).
    pub initial_policy: Option<InitialPolicySource>,
}

/// Where policy iteration's initial operator policy came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InitialPolicySource {
    /// The problem file's `[pi] initial_gain` (linear) or `initial_weights` (nonlinear).
    Given,
    /// A gain found and checked admissible for the linear game
    /// ([`admissible_initial_gain`](crate::policy_iteration::admissible_initial_gain)).
    Found(crate::policy_iteration::InitialGain),
    /// The same, for the nonlinear game linearised at the origin, used as `u₀ = -K₀x`
    /// (saturated on bounded channels) and checked on the nonlinear system by the horizon
    /// test.
    Linearised(crate::policy_iteration::InitialGain),
}

impl InitialPolicySource {
    /// `"given"`, or the gain's name (`"zero"`, `"lqr"`, `"central_hinf"`), as `--json`
    /// writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Given => "given",
            Self::Found(g) | Self::Linearised(g) => g.as_str(),
        }
    }
}

/// The status line's words: `given`, `lqr`, `lqr gain of the linearisation at the origin`.
impl std::fmt::Display for InitialPolicySource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Given => f.write_str("given"),
            Self::Found(g) => write!(f, "{g}"),
            Self::Linearised(g) => write!(f, "{g} gain of the linearisation at the origin"),
        }
    }
}

impl Serialize for InitialPolicySource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

/// How a solve ended: typed, so a caller matches on it; written (`Display`, and as a string in
/// `--json`) as the status line `saddle solve` prints.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveStatus {
    /// The method's own convergence test passed.
    Converged,
    /// The online learner ran to its horizon without settling.
    NotConverged {
        /// The stack's HJI residual at the end.
        hji_residual: f64,
        /// The relative weight change over the last criteria window.
        weight_change: f64,
    },
    /// The synchronous actor-critic ran to its horizon without settling or agreeing.
    SyncNotConverged {
        /// The relative critic change over the last probing window.
        critic_change: f64,
        /// That window, s.
        window: f64,
        /// The relative gap between the actor's and the critic's weights.
        actor_gap: f64,
    },
    /// Policy iteration reached its iteration limit.
    IterationLimit {
        /// The last change of the value.
        last_change: f64,
    },
    /// Policy iteration lost closed-loop stability.
    LostStability {
        /// Outer iteration.
        outer: usize,
        /// Inner iteration.
        inner: usize,
        /// The diagnostic that failed (the horizon test's value).
        diagnostic: f64,
    },
    /// An online method blew up at time `t`.
    Diverged {
        /// Time, s.
        t: f64,
        /// Why.
        reason: Divergence,
    },
}

/// Why an online method diverged, in its learner's own terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Divergence {
    /// The online learner of Algorithm 2.
    Learner(saddle_core::learner::DivergenceReason),
    /// The synchronous actor-critic.
    Sync(saddle_core::synchronous::SyncDivergence),
}

impl SolveStatus {
    /// Whether the method reports convergence.
    pub fn is_converged(&self) -> bool {
        matches!(self, Self::Converged)
    }
}

impl std::fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Converged => write!(f, "converged"),
            Self::NotConverged {
                hji_residual,
                weight_change,
            } => write!(
                f,
                "not converged: HJI residual {hji_residual:.3e}, weight change \
                 {weight_change:.3e} over the last window"
            ),
            Self::SyncNotConverged {
                critic_change,
                window,
                actor_gap,
            } => write!(
                f,
                "not converged: critic change {critic_change:.3e} over the last {window} s of \
                 probing, actor-critic gap {actor_gap:.3e}"
            ),
            Self::IterationLimit { last_change } => write!(
                f,
                "not converged: iteration limit (last change {last_change:.3e})"
            ),
            Self::LostStability {
                outer,
                inner,
                diagnostic,
            } => write!(
                f,
                "lost stability at outer {outer}, inner {inner} (diagnostic {diagnostic:.3e})"
            ),
            Self::Diverged { t, reason } => match reason {
                Divergence::Learner(r) => write!(f, "diverged at t = {t:.3} s: {r:?}"),
                Divergence::Sync(r) => write!(f, "diverged at t = {t:.3} s: {r:?}"),
            },
        }
    }
}

impl Serialize for SolveStatus {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Why a solve could not run.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    /// The method does not apply to the problem (a usage error).
    #[error("method `{method}` does not apply to problem `{problem}`: {reason}")]
    NotApplicable {
        /// Method.
        method: Method,
        /// Problem name.
        problem: String,
        /// Why.
        reason: &'static str,
    },
    /// The problem's settings are unusable by the method (a usage error).
    #[error("method `{method}`: {message}")]
    BadSettings {
        /// Method.
        method: Method,
        /// What is wrong.
        message: String,
    },
    /// A setting the method checks is out of range; the field error names it (under
    /// `online.` for a problem file's `[online]` key).
    #[error("method `{method}`: {}{source}", context_prefix(.context))]
    Setting {
        /// Method.
        method: Method,
        /// Which part of the method's setup refused it (`learner configuration`,
        /// `integrator`), when the path alone does not say.
        context: Option<&'static str>,
        /// The failed check.
        #[source]
        source: saddle_core::check::FieldError,
    },
    /// Policy iteration refused its input (bad options, an initial policy that does not
    /// stabilize: fix the `[pi]` table) or failed (rank-deficient samples, no admissible
    /// initial gain, or a gain of the linearised game that does not stabilize the nonlinear
    /// system: give `[pi] initial_weights`).
    #[error("method `pi`{}: {source}", if pi_failed(source) { " failed" } else { "" })]
    Pi {
        /// The policy iteration's error.
        #[source]
        source: crate::policy_iteration::PiError,
    },
    /// The synchronous learner refuses its settings or the problem's dimensions.
    #[error("method `{method}`: {source}")]
    Sync {
        /// Method.
        method: Method,
        /// The learner's error.
        #[source]
        source: saddle_core::synchronous::SyncError,
    },
    /// The problem's model is not finite at a state the method visited: its expressions
    /// leave their domain there (an input error: the file's model, box or start).
    #[error(
        "method `{method}`: {model}; the expression is undefined there: extend its domain, \
         or keep the samples and the start inside it ([pi] / [online] sample_box, x0)"
    )]
    ModelNotFinite {
        /// Method.
        method: Method,
        /// Where and what.
        model: crate::problem::NonFiniteModel,
    },
    /// The solver failed (no stabilizing solution, ...): a run-time failure.
    #[error("method `{method}` failed: {message}")]
    Failed {
        /// Method.
        method: Method,
        /// The solver's error.
        message: String,
    },
}

impl SolveError {
    /// True for errors caused by the input (exit code 2), false for run-time failures.
    pub fn is_input_error(&self) -> bool {
        if let Self::Pi { source } = self {
            return !pi_failed(source);
        }
        matches!(
            self,
            Self::NotApplicable { .. }
                | Self::BadSettings { .. }
                | Self::Setting { .. }
                | Self::Sync { .. }
                | Self::ModelNotFinite { .. }
        )
    }
}

/// `"<context>: "`, or nothing.
fn context_prefix(context: &Option<&'static str>) -> String {
    context.map(|c| format!("{c}: ")).unwrap_or_default()
}

/// Relative error `‖w - w*‖ / ‖w*‖` (absolute when `w* = 0`).
pub fn rel_error(w: &[f64], answer: &DVector<f64>) -> f64 {
    let diff: f64 = w
        .iter()
        .zip(answer.iter())
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    let norm = answer.norm();
    if norm > 0.0 {
        diff / norm
    } else {
        diff
    }
}

/// The problem's input cost `R_s` (eq. 16), quadratic on unbounded channels.
pub fn input_cost(
    problem: &Problem,
) -> Result<SaturatedCost, saddle_core::saturation::SaturationError> {
    let sat = match problem.bounds() {
        Some(b) => Saturation::new(b)?,
        None => Saturation::unbounded(problem.m()),
    };
    let r = problem.r();
    SaturatedCost::new(sat, (r + r.transpose()) * 0.5)
}

/// Number of sample states of [`hji_residual`].
pub const HJI_SAMPLES: usize = 256;

/// Half-widths of the box in which [`hji_residual`] samples: `[pi] sample_box`, else
/// `[online] stack.off_trajectory.half_width`, else `max(1, |x0|_∞)` in every direction.
pub fn check_box(problem: &Problem) -> Vec<f64> {
    problem
        .pi
        .sample_box
        .clone()
        .or_else(|| problem.online.sample_box(problem.n()))
        .unwrap_or_else(|| {
            let s = problem.x0().map_or(1.0, |x| x.amax().max(1.0));
            vec![s; problem.n()]
        })
}

/// Normalised HJI residual of the critic `V = Wᵀφ` with its greedy players (eqs 20-22):
///
/// ```text
///   H(x) = Q(x) + R_s(u) + ∇V(x)ᵀ (f + g u + k d) - γ² |d|²,
///   u = -sat(½ R⁻¹ gᵀ ∇V),  d = (1/2γ²) kᵀ ∇V
/// ```
///
/// returned as `sqrt(Σ H(x_i)²) / sqrt(Σ Q(x_i)²)` over [`HJI_SAMPLES`] seeded states in
/// [`check_box`]: 0 for the exact value, scale-free, and independent of how `W` was found.
/// NaN when `Q` vanishes on every sample.
pub fn hji_residual(problem: &Problem, w: &[f64]) -> f64 {
    let Ok(cost) = input_cost(problem) else {
        return f64::NAN;
    };
    let (n, m, p) = (problem.n(), problem.m(), problem.p());
    let basis = problem.basis();
    let l = basis.len();
    let half = check_box(problem);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x41_5e5);
    let (mut f, mut g, mut k) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; n * p]);
    let mut jac = vec![0.0; l * n];
    let (mut grad, mut gtv, mut u, mut d) =
        (vec![0.0; n], vec![0.0; m], vec![0.0; m], vec![0.0; p]);
    let gamma = problem.gamma().unwrap_or(f64::INFINITY);
    let (mut sum_h, mut sum_q) = (0.0, 0.0);
    for _ in 0..HJI_SAMPLES {
        let x: Vec<f64> = half.iter().map(|&h| rng.random_range(-h..=h)).collect();
        problem.system().eval(&x, &mut f, &mut g, &mut k);
        basis.jacobian(&x, &mut jac);
        for (j, gj) in grad.iter_mut().enumerate() {
            *gj = (0..l).map(|i| w[i] * jac[i * n + j]).sum();
        }
        for c in 0..m {
            gtv[c] = (0..n).map(|i| g[i + n * c] * grad[i]).sum();
        }
        cost.greedy(&gtv, &mut u);
        for c in 0..p {
            d[c] = (0..n).map(|i| k[i + n * c] * grad[i]).sum::<f64>() / (2.0 * gamma * gamma);
        }
        let q = problem.state_cost(&x);
        let mut h = q + cost.cost(&u) - gamma * gamma * d.iter().map(|v| v * v).sum::<f64>();
        if p == 0 {
            // γ = ∞ would give ∞ · 0 above.
            h = q + cost.cost(&u);
        }
        for i in 0..n {
            let mut xdot = f[i];
            for c in 0..m {
                xdot += g[i + n * c] * u[c];
            }
            for c in 0..p {
                xdot += k[i + n * c] * d[c];
            }
            h += grad[i] * xdot;
        }
        sum_h += h * h;
        sum_q += q * q;
    }
    (sum_h / sum_q).sqrt()
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Solves `problem` with `method`.
pub fn solve(
    problem: &Problem,
    method: Method,
    opts: &SolveOptions,
) -> Result<Solution, SolveError> {
    solve_observed(problem, method, opts, &mut |_, _| {})
}

/// The time history of an online run: at every step of the integrator (RK4) or interval
/// between the schedule's instants (Dopri5), and at `t = 0`, the plant state `x` and the
/// critic and actor weights of Algorithm 2's augmented state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OnlineTrace {
    /// Times, s.
    pub t: Vec<f64>,
    /// States `x(t)`, one row per time (`n` entries).
    pub state: Vec<Vec<f64>>,
    /// Critic weights `W_c(t)` (`L` entries).
    pub critic: Vec<Vec<f64>>,
    /// Operator actor weights (empty rows for greedy actors).
    pub operator: Vec<Vec<f64>>,
    /// Adversary actor weights (empty rows for greedy actors or no adversary).
    pub adversary: Vec<Vec<f64>>,
}

/// [`solve`] recording the online run's [`OnlineTrace`] (`online`, `online-paper`); the
/// trace of the other methods is empty. The solution is the one [`solve`] returns, the
/// observer changing nothing of the run.
pub fn solve_traced(
    problem: &Problem,
    method: Method,
    opts: &SolveOptions,
) -> Result<(Solution, OnlineTrace), SolveError> {
    let mut trace = OnlineTrace::default();
    let sol = solve_observed(problem, method, opts, &mut |t, y| {
        trace.t.push(t);
        trace.state.push(y.x.to_vec());
        trace.critic.push(y.wc.to_vec());
        trace.operator.push(y.wu.to_vec());
        trace.adversary.push(y.wd.to_vec());
    })?;
    Ok((sol, trace))
}

/// [`solve`], calling `observe(t, y)` with the online run's augmented state split in its
/// parts as [`OnlineRun::run_observed`] sees it.
fn solve_observed(
    problem: &Problem,
    method: Method,
    opts: &SolveOptions,
    observe: &mut dyn FnMut(f64, saddle_core::learner::online::AugmentedState<'_>),
) -> Result<Solution, SolveError> {
    if let Some(reason) = method.not_applicable(problem) {
        return Err(SolveError::NotApplicable {
            method,
            problem: problem.name.clone(),
            reason,
        });
    }
    check_keys(problem, method)?;
    let start = Instant::now();
    // A copy watches this solve's evaluations alone (parallel solves of one problem do not
    // see each other's records). A non-finite model value explains whatever the method then
    // reported (a divergence, an unstable policy, NaN weights), so it takes precedence.
    let problem = &problem.clone();
    let not_finite = |model| SolveError::ModelNotFinite { method, model };
    let raw = match method {
        Method::Riccati => riccati(problem),
        Method::Pi => pi(problem),
        Method::Online | Method::OnlinePaper => online(problem, method, opts.seed, observe),
        Method::OnlineSync => online_sync::online_sync(problem, opts.seed),
    };
    if let Some(model) = problem.non_finite() {
        return Err(not_finite(model));
    }
    let raw = raw?;
    let wall_time_s = start.elapsed().as_secs_f64();
    let answer = problem.answer.as_ref().map(|a| &a.weights);
    let gamma_star = match (&problem.kind, raw.gamma_star) {
        (_, Some(g)) => Some(g),
        (ProblemKind::Linear(lp), None) if lp.gamma.is_some() && method != Method::Riccati => {
            linear_gamma_star(problem)
        }
        _ => None,
    };
    let hji = hji_residual(problem, &raw.weights);
    if let Some(model) = problem.non_finite() {
        return Err(not_finite(model));
    }
    Ok(Solution {
        problem: problem.name.clone(),
        method,
        basis: problem.basis_names(),
        hji_residual: hji,
        rel_error: answer.map(|a| rel_error(&raw.weights, a)),
        initial_rel_error: answer
            .zip(raw.initial_weights.as_ref())
            .map(|(a, w0)| rel_error(w0, a)),
        p: match &problem.kind {
            ProblemKind::Linear(lp) => Some(rows(&crate::problem::linear::p_from_weights(
                lp.n(),
                &DVector::from_column_slice(&raw.weights),
            ))),
            ProblemKind::Nonlinear(_) => None,
        },
        weights: raw.weights,
        gamma_star,
        residual: raw.residual,
        converged: raw.status.is_converged(),
        status: raw.status,
        iterations: raw.iterations,
        seed: method.is_seeded().then_some(opts.seed),
        initial_weights: raw.initial_weights,
        diagnostics: raw.diagnostics,
        integrator: raw.integrator,
        stop: raw.stop,
        initial_policy: raw.initial_policy,
        wall_time_s,
    })
}

/// What a method hands back before the common fields are filled in.
struct Raw {
    diagnostics: BTreeMap<&'static str, f64>,
    weights: Vec<f64>,
    residual: f64,
    status: SolveStatus,
    iterations: Option<usize>,
    gamma_star: Option<f64>,
    initial_weights: Option<Vec<f64>>,
    integrator: Option<&'static str>,
    stop: Option<&'static str>,
    initial_policy: Option<InitialPolicySource>,
}

/// γ* of a linear zero-sum problem (`None` for other problems or when bisection fails).
fn linear_gamma_star(problem: &Problem) -> Option<f64> {
    let ProblemKind::Linear(lp) = &problem.kind else {
        return None;
    };
    let s = &lp.system;
    crate::riccati::gamma_star(&s.a, &s.b, &s.d, &lp.q, &lp.r)
        .ok()
        .map(|g| g.gamma)
}

fn riccati(problem: &Problem) -> Result<Raw, SolveError> {
    let ProblemKind::Linear(lp) = &problem.kind else {
        unreachable!("not_applicable rejects nonlinear problems")
    };
    let s = &lp.system;
    let failed = |e: crate::riccati::RiccatiError| SolveError::Failed {
        method: Method::Riccati,
        message: e.to_string(),
    };
    let (sol, gamma_star) = match lp.gamma {
        Some(gamma) => (
            crate::riccati::gare(&s.a, &s.b, &s.d, &lp.q, &lp.r, gamma).map_err(failed)?,
            // γ* is extra information: a bisection failure does not void the solution.
            linear_gamma_star(problem),
        ),
        None => (
            crate::riccati::care(&s.a, &s.b, &lp.q, &lp.r).map_err(failed)?,
            None,
        ),
    };
    let abscissa = sol
        .closed_loop_eigenvalues
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    Ok(Raw {
        diagnostics: BTreeMap::from([
            ("sign_iterations", sol.sign_iterations as f64),
            ("newton_steps", sol.newton_steps as f64),
            ("hamiltonian_min_abs_real", sol.hamiltonian_min_abs_real),
            ("closed_loop_spectral_abscissa", abscissa),
        ]),
        weights: crate::problem::linear::weights_from_p(&sol.p)
            .iter()
            .copied()
            .collect(),
        residual: sol.relative_residual,
        status: SolveStatus::Converged,
        iterations: Some(sol.newton_steps),
        gamma_star,
        initial_weights: None,
        integrator: None,
        stop: None,
        initial_policy: None,
    })
}

fn pi_error(source: crate::policy_iteration::PiError) -> SolveError {
    SolveError::Pi { source }
}

/// A run-time failure of policy iteration (exit 1), not an input error (exit 2).
fn pi_failed(e: &crate::policy_iteration::PiError) -> bool {
    matches!(
        e,
        crate::policy_iteration::PiError::RankDeficient { .. }
            | crate::policy_iteration::PiError::NoAdmissibleInitialGain { .. }
            | crate::policy_iteration::PiError::LinearisedGainNotStabilizing { .. }
    )
}

fn pi_status(status: &crate::policy_iteration::PiStatus) -> SolveStatus {
    use crate::policy_iteration::PiStatus;
    match *status {
        PiStatus::Converged => SolveStatus::Converged,
        PiStatus::MaxIterations { last_change } => SolveStatus::IterationLimit { last_change },
        PiStatus::LostStability {
            outer,
            inner,
            diagnostic,
        } => SolveStatus::LostStability {
            outer,
            inner,
            diagnostic,
        },
    }
}

/// Default number of PI samples: 20 per basis term, at least 200.
fn pi_samples(problem: &Problem, l: usize) -> usize {
    problem.pi.samples.unwrap_or((20 * l).max(200))
}

fn pi(problem: &Problem) -> Result<Raw, SolveError> {
    use crate::policy_iteration as pi;
    match &problem.kind {
        ProblemKind::Linear(lp) => {
            let s = &lp.system;
            let n = lp.n();
            let gamma = lp.gamma.unwrap_or(1.0);
            // Without a given gain, one that stabilizes and attenuates below γ (the inner
            // loop's value is finite only then): the open loop, the LQR gain or a central
            // H∞ gain, each checked (policy_iteration::admissible).
            let d_game = if lp.gamma.is_some() {
                s.d.clone()
            } else {
                DMatrix::zeros(n, 0)
            };
            let (k0, initial_policy) = match &problem.pi.initial_gain {
                Some(k) => (k.clone(), InitialPolicySource::Given),
                None => {
                    let (k, from) =
                        pi::admissible_initial_gain(&s.a, &s.b, &d_game, &lp.q, &lp.r, gamma)
                            .map_err(pi_error)?;
                    (k, InitialPolicySource::Found(from))
                }
            };
            let mut opts = pi::LinearPiOptions::default();
            if let Some(t) = problem.pi.tolerance {
                opts.tolerance = t;
            }
            if let Some(m) = problem.pi.max_iterations {
                opts.max_outer = m;
            }
            let res =
                pi::linear_policy_iteration(&s.a, &s.b, &s.d, &lp.q, &lp.r, gamma, &k0, &opts)
                    .map_err(pi_error)?;
            let status = pi_status(&res.status);
            let rinv =
                lp.r.clone()
                    .try_inverse()
                    .ok_or_else(|| SolveError::Failed {
                        method: Method::Pi,
                        message: "R is singular".into(),
                    })?;
            let mut sm = &s.b * rinv * s.b.transpose();
            if let Some(g) = lp.gamma {
                sm -= &s.d * s.d.transpose() / (g * g);
            }
            Ok(Raw {
                diagnostics: BTreeMap::from([
                    ("outer_iterations", res.outer_iterations as f64),
                    (
                        "inner_iterations_total",
                        res.inner_iterations.iter().sum::<usize>() as f64,
                    ),
                    (
                        "last_change",
                        res.changes.last().copied().unwrap_or(f64::NAN),
                    ),
                ]),
                weights: crate::problem::linear::weights_from_p(&res.p)
                    .iter()
                    .copied()
                    .collect(),
                residual: crate::riccati::riccati_residual(&s.a, &sm, &lp.q, &res.p),
                status,
                iterations: Some(res.outer_iterations),
                gamma_star: None,
                initial_weights: None,
                integrator: None,
                stop: None,
                initial_policy: Some(initial_policy),
            })
        }
        ProblemKind::Nonlinear(np) => {
            let cost = input_cost(problem).map_err(|e| SolveError::BadSettings {
                method: Method::Pi,
                message: e.to_string(),
            })?;
            let q = |x: &[f64]| np.q.eval(x);
            let gamma = np.gamma.unwrap_or(1.0);
            let basis = problem.basis();
            let prob = pi::NonlinearPiProblem {
                system: &np.system,
                basis: &*basis,
                q: &q,
                cost: &cost,
                gamma,
                adversary_bound: None,
            };
            // Without initial weights: the admissible gain of the game linearised at the
            // origin (policy_iteration::admissible), as u₀ = -K₀x through the game's
            // saturation; PI's horizon test then checks it on the nonlinear system.
            let found: (DMatrix<f64>, pi::InitialGain);
            let (initial, initial_policy) = match &problem.pi.initial_weights {
                Some(w) => (
                    pi::InitialPolicy::Weights(w.as_slice()),
                    InitialPolicySource::Given,
                ),
                None => {
                    let (a, b, d, ql) = pi::linearise(&np.system, &q);
                    let d = if np.gamma.is_some() {
                        d
                    } else {
                        DMatrix::zeros(a.nrows(), 0)
                    };
                    found = pi::admissible_initial_gain(&a, &b, &d, &ql, &np.r, gamma)
                        .map_err(pi_error)?;
                    (
                        pi::InitialPolicy::Gain {
                            k: &found.0,
                            source: found.1,
                        },
                        InitialPolicySource::Linearised(found.1),
                    )
                }
            };
            let half = check_box(problem);
            let samples = pi::Samples::Box {
                lower: half.iter().map(|h| -h).collect(),
                upper: half.clone(),
                count: pi_samples(problem, np.basis.terms().len()),
                seed: 0,
            };
            // Each policy pair is checked by simulating its closed loop: the sign of a fitted
            // value is not a stability test when Q is only semidefinite to second order
            // (the converse-HJI game's x1⁴ + x2²/2; policy_iteration::PolicyCheck).
            let mut opts = pi::NonlinearPiOptions {
                policy_check: pi::PolicyCheck::Horizon(pi::StabilityCheck::default()),
                ..Default::default()
            };
            if let Some(t) = problem.pi.tolerance {
                opts.tolerance = t;
            }
            if let Some(m) = problem.pi.max_iterations {
                opts.max_outer = m;
            }
            let res = pi::nonlinear_policy_iteration(&prob, initial, &samples, &opts)
                .map_err(pi_error)?;
            let status = pi_status(&res.status);
            Ok(Raw {
                diagnostics: BTreeMap::from([
                    ("outer_iterations", res.outer_iterations as f64),
                    (
                        "inner_iterations_total",
                        res.inner_iterations.iter().sum::<usize>() as f64,
                    ),
                    (
                        "last_change",
                        res.changes.last().copied().unwrap_or(f64::NAN),
                    ),
                    ("samples", res.samples as f64),
                    ("bellman_rms", res.bellman_rms),
                ]),
                weights: res.weights,
                residual: res.bellman_rms,
                status,
                iterations: Some(res.outer_iterations),
                gamma_star: None,
                initial_weights: None,
                integrator: None,
                stop: None,
                initial_policy: Some(initial_policy),
            })
        }
    }
}

/// Learner keys that `online-paper` uses: the run's length and step, when it counts as
/// converged or diverged, the probing signal and the stack's size and sampling. The others
/// (laws, gains, actors, start, off-trajectory samples, the stack's fill and replacement
/// rules) are the paper's.
pub const PAPER_KEYS: [&str; 15] = [
    "run.duration",
    "run.step",
    "criteria.window",
    "criteria.settle_tol",
    "criteria.residual_tol",
    "criteria.state_limit",
    "criteria.weight_limit",
    "exploration.amplitude",
    "exploration.terms",
    "exploration.freq_min",
    "exploration.freq_max",
    "exploration.until",
    "stack.capacity",
    "stack.period",
    "stack.rank_tol",
];

/// An error for the first key of the problem file that `method` does not use
/// ([`SolveError::BadSettings`]): a silently ignored key would make a user believe the run
/// used it.
///
/// `riccati` and `pi` use no `[online]` key; `online-paper` uses only [`PAPER_KEYS`] of the
/// learner's; `seed` is `--seed`'s; a key the finished configuration ignores
/// ([`saddle_core::learner::LearnerOverrides::check_used`]) is named too. (`[pi]` sets
/// policy iteration and, with `sample_box`, every method's residual check ([`check_box`]);
/// the shipped files give it for `pi` beside the other methods.)
pub fn check_keys(problem: &Problem, method: Method) -> Result<(), SolveError> {
    let bad = |message: String| Err(SolveError::BadSettings { method, message });
    let online = problem.online.keys();
    match method {
        Method::Riccati | Method::Pi | Method::OnlineSync => {
            if let Some(key) = online.first() {
                return bad(format!(
                    "`online.{key}` is not used by --method {method} (the [online] table \
                     sets the online learner); remove it, or use --method online"
                ));
            }
        }
        Method::OnlinePaper => {
            if let Some(key) = online
                .iter()
                .find(|k| k.as_str() != "integrator" && k.as_str() != "stop")
                .filter(|k| !PAPER_KEYS.contains(&k.as_str()))
            {
                return bad(format!(
                    "`online.{key}` is not used by online-paper (the paper's laws, gains, \
                     stack rule and U[0,1] start); remove it, or use --method online"
                ));
            }
        }
        Method::Online => {}
    }
    if method.is_seeded() && problem.online.learner.seed.is_some() {
        return bad(
            "`online.seed` is not used: the online methods take their seed from --seed".into(),
        );
    }
    Ok(())
}

/// The learner configuration of `method` (`online`: [`LearnerConfig::default`];
/// `online-paper`: [`LearnerConfig::paper`]) with the problem's `[online]` learner keys laid
/// over it, after [`check_keys`].
pub fn learner_config(
    problem: &Problem,
    method: Method,
    seed: u64,
) -> Result<LearnerConfig, SolveError> {
    check_keys(problem, method)?;
    let bad = |e: saddle_core::check::FieldError| {
        let field = format!("online.{}", e.field);
        SolveError::Setting {
            method,
            context: None,
            source: e.renamed(field),
        }
    };
    let mut base = match method {
        Method::OnlinePaper => LearnerConfig::paper(),
        _ => LearnerConfig::default(),
    };
    base.seed = seed;
    let o = &problem.online.learner;
    let c = o.apply(&base).map_err(bad)?;
    o.check_used(&c).map_err(bad)?;
    Ok(c)
}

fn online(
    problem: &Problem,
    method: Method,
    seed: u64,
    observe: &mut dyn FnMut(f64, saddle_core::learner::online::AugmentedState<'_>),
) -> Result<Raw, SolveError> {
    let bad = |message: String| SolveError::BadSettings { method, message };
    // Without bounds R_s(u) = uᵀRu: the quadratic cost tells the learner so
    // (`InputCost::quadratic_inverse`), and its stack sums are then a quadratic form.
    let cost: Box<dyn InputCost + Sync> = match problem.bounds() {
        None => {
            let r = problem.r();
            Box::new(
                QuadraticInput::new((r + r.transpose()) * 0.5).map_err(|e| bad(e.to_string()))?,
            )
        }
        Some(_) => Box::new(input_cost(problem).map_err(|e| bad(e.to_string()))?),
    };
    let basis = problem.basis();
    let q = |x: &[f64]| problem.state_cost(x);
    let pb = LearnerProblem {
        system: problem.system(),
        basis: &*basis,
        state_cost: &q,
        input_cost: &*cost,
        gamma: problem.gamma().unwrap_or(1.0),
        adversary_bound: None,
    };
    // Without x0 the run starts at 1 in every state (off-trajectory samples do the rest).
    let x0: Vec<f64> = problem
        .x0()
        .map_or_else(|| vec![1.0; problem.n()], |x| x.iter().copied().collect());
    let cfg = learner_config(problem, method, seed)?;
    let (integration, integrator) = match online_integrator(problem, method) {
        OnlineIntegrator::Dopri5 => (Integration::adaptive(), "dopri5"),
        OnlineIntegrator::Rk4 => (Integration::Rk4, "rk4"),
    };
    let default_stop = match method {
        Method::OnlinePaper => OnlineStop::Horizon,
        _ => OnlineStop::Converged,
    };
    let (stop, stop_name) = match problem.online.stop.unwrap_or(default_stop) {
        OnlineStop::Converged => (Stop::Converged, "converged"),
        OnlineStop::Horizon => (Stop::Horizon, "horizon"),
    };
    let run = OnlineRun::new(pb, cfg, &x0)
        .map_err(|source| SolveError::Setting {
            method,
            context: Some("learner configuration"),
            source,
        })?
        .with_integration(integration)
        .map_err(|source| SolveError::Setting {
            method,
            context: Some("integrator"),
            source,
        })?
        .with_stop(stop);
    let lay = run.learner().layout();
    let report = run.run_observed(|t, y| observe(t, lay.split(y)));
    let d = &report.diagnostics;
    let status = match report.status {
        RunStatus::Converged => SolveStatus::Converged,
        RunStatus::NotConverged => SolveStatus::NotConverged {
            hji_residual: d.hji_residual,
            weight_change: d.weight_change,
        },
        RunStatus::Diverged { t, reason } => SolveStatus::Diverged {
            t,
            reason: Divergence::Learner(reason),
        },
    };
    Ok(Raw {
        diagnostics: BTreeMap::from([
            ("t_end", d.t_end),
            ("stack_hji_residual", d.hji_residual),
            ("weight_change", d.weight_change),
            ("stack_len", d.stack_len as f64),
            ("stack_rank", d.stack_rank as f64),
            ("stack_sigma_min", d.sigma_min),
            ("stack_condition", d.condition),
            ("ridge", d.ridge),
        ]),
        weights: report.critic,
        residual: d.hji_residual,
        status,
        iterations: None,
        gamma_star: None,
        initial_weights: Some(report.initial_critic),
        integrator: Some(integrator),
        stop: Some(stop_name),
        initial_policy: None,
    })
}

/// `[online] integrator`, else RK4 when the file gives a `run.step` or the method is
/// `online-paper`, else Dopri5.
pub fn online_integrator(problem: &Problem, method: Method) -> OnlineIntegrator {
    match (
        problem.online.integrator,
        problem.online.learner.run.step,
        method,
    ) {
        (Some(i), _, _) => i,
        (None, Some(_), _) | (None, None, Method::OnlinePaper) => OnlineIntegrator::Rk4,
        (None, None, _) => OnlineIntegrator::Dopri5,
    }
}
