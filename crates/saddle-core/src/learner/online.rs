//! The online learner: the derivative of the augmented state `[x; W_c; W_u; W_d]`
//! (Algorithm 2 lines 3-7), the stack bookkeeping (lines 8-11), and the [`OnlineRun`]
//! driver that integrates it with RK4 and reports a status.

use alloc::vec;
use alloc::vec::Vec;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::actor::{actor_rates, actor_sizes, greedy, policy};
use super::config::{ConfigError, CriticLaw, InitialWeights, LearnerConfig, Replay};
use super::critic::{
    bellman_point, bellman_point_with_q, eval_point, state_rate, weight, StackSums,
};
use super::driver::LearnerDriver;
use super::exploration::Probe;
use super::least_squares::{LsCounts, LsSolve, SequentialLeastSquares};
use super::linalg::{cholesky_in_place, FactorInfo, SpdSolver};
use super::point_cache::PointCache;
use super::problem::{Layout, PointScratch, Problem};
use super::robust;
use super::stack::{Admission, HistoryStack};
use crate::basis::Basis;
use crate::integrate::Rk4;
use crate::math::{dot, DVector, Real};

/// Relative ridge of the least-squares and value-iteration solves (on the unit-diagonal
/// equilibrated Gram): far below any weight accuracy we test (1e-3 .. 1e-2), large enough to
/// make a rank-deficient Gram factorable.
const RIDGE_REL: Real = 1e-12;

/// Largest condition number `σ_max / σ_min` of the stack matrix `[ψ_1 … ψ_k]` at which the
/// critic counts as identified. Its Gram `Σ ψψᵀ` then has condition `κ² ≤ 1/ε` (ε the `f64`
/// machine epsilon): beyond it the Gram is numerically singular and the least-squares /
/// value-iteration solve returns a ridge-dominated minimum-norm fit, not an estimate.
pub const MAX_STACK_CONDITION: Real = 6.7e7;

/// Relative tolerance of the value-sign guard on least-squares targets
/// ([`LearnerConfig::reject_negative_targets`]; `OnlineLearner::target_is_nonnegative`):
/// far above rounding (about `L ε ≈ 2e-14` of the terms), far below the O(1) negativity of
/// the fits it exists to catch (the 78-point stack's first target: `P` eigenvalues down to
/// -12 against a largest of 10), and below the smallest eigenvalue the quadrotor's hover
/// game has relative to its largest (0.0039 / 6.05 = 6.4e-4).
pub const VALUE_SIGN_TOL: Real = 1e-6;

/// The online zero-sum-game learner for one problem and configuration.
///
/// All buffers are sized in [`OnlineLearner::new`]; [`OnlineLearner::derivative`],
/// [`OnlineLearner::sample`] and [`OnlineLearner::update_targets`] never allocate.
pub struct OnlineLearner<'a> {
    pb: Problem<'a>,
    cfg: LearnerConfig,
    lay: Layout,
    stack: HistoryStack,
    sums: StackSums,
    stack_changed: bool,
    probe: Probe,
    sc: PointScratch,
    sp: PointScratch,
    /// `f, g, k, Q` at the stored states, for re-evaluated replay.
    cache: PointCache,
    /// Weighted regressors `√w_i ρ_iᵀ`, row-major `(capacity + 1) x L`.
    rows: Vec<Real>,
    rhs: Vec<Real>,
    /// The least-squares target's solver (lagged-preconditioned conjugate gradients).
    ls: SequentialLeastSquares,
    /// The value-iteration law's factored `Σ φφᵀ`.
    solver: SpdSolver,
    w_ls: Vec<Real>,
    vi_rhs: Vec<Real>,
    ui: Vec<Real>,
    di: Vec<Real>,
    ua: Vec<Real>,
    da: Vec<Real>,
    rng: ChaCha8Rng,
    factor_info: FactorInfo,
    /// The critic cannot be identified from the stack (see [`OnlineLearner::critic_held`]).
    held: bool,
    /// Number of least-squares / value-iteration updates skipped because `held`.
    held_updates: usize,
    /// Least-squares targets rejected by the value-sign guard ([`Self::rejected_targets`]).
    rejected_targets: usize,
    /// Least-squares targets computed, held and rejected ones included.
    targets: usize,
    /// The last least-squares target was rejected.
    target_rejected: bool,
    /// `n x n` scratch for the guard's quadratic form.
    pform: Vec<Real>,
}

impl<'a> OnlineLearner<'a> {
    /// Validates the problem and configuration and sizes every buffer.
    pub fn new(pb: Problem<'a>, cfg: LearnerConfig) -> Result<Self, ConfigError> {
        pb.validate()?;
        cfg.validate()?;
        let (n, m, p, l) = (pb.system.n(), pb.system.m(), pb.system.p(), pb.basis.len());
        if let InitialWeights::WarmStart { w0, .. } = &cfg.init {
            if w0.len() != l {
                return Err(ConfigError::Dimension {
                    field: "init.w0",
                    expected: l,
                    got: w0.len(),
                });
            }
        }
        if let Some(o) = &cfg.stack.off_trajectory {
            if o.half_width.len() != 1 && o.half_width.len() != n {
                return Err(ConfigError::Dimension {
                    field: "stack.off_trajectory.half_width",
                    expected: n,
                    got: o.half_width.len(),
                });
            }
        }
        let (nu, nd) = actor_sizes(cfg.actor, n, m, p, l);
        let lay = Layout { n, m, p, l, nu, nd };
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let probe = Probe::new(&cfg.exploration, m, &mut rng);
        let cap = cfg.stack.capacity.unwrap_or((3 * l).max(60));
        Ok(Self {
            stack: HistoryStack::new(n, l, cap, cfg.stack.rank_tol)
                .with_rules(cfg.stack.fill_after_full_rank, cfg.stack.replace_when_full),
            sums: StackSums::new(l),
            stack_changed: true,
            probe,
            sc: PointScratch::new(n, m, p, l, pb.basis.scratch_len()),
            sp: PointScratch::new(n, m, p, l, pb.basis.scratch_len()),
            cache: PointCache::new(
                if cfg.replay == Replay::Reevaluated && pb.system.autonomous() {
                    cap
                } else {
                    0
                },
                n,
                m,
                p,
            ),
            rows: vec![0.0; (cap + 1) * l],
            rhs: vec![0.0; cap + 1],
            ls: SequentialLeastSquares::new(l, cap + 1, RIDGE_REL),
            solver: SpdSolver::new(l, RIDGE_REL),
            w_ls: vec![0.0; l],
            vi_rhs: vec![0.0; l],
            ui: vec![0.0; m],
            di: vec![0.0; p],
            ua: vec![0.0; m],
            da: vec![0.0; p],
            rng,
            factor_info: FactorInfo {
                ridge: 0.0,
                null_columns: 0,
            },
            held: true,
            held_updates: 0,
            rejected_targets: 0,
            targets: 0,
            target_rejected: false,
            pform: vec![0.0; n * n],
            pb,
            cfg,
            lay,
        })
    }

    /// Layout of the augmented state.
    pub fn layout(&self) -> Layout {
        self.lay
    }

    /// The configuration in use.
    pub fn config(&self) -> &LearnerConfig {
        &self.cfg
    }

    /// The problem learned.
    pub fn problem(&self) -> &Problem<'a> {
        &self.pb
    }

    /// The history stack.
    pub fn stack(&self) -> &HistoryStack {
        &self.stack
    }

    /// Draws the initial weights (seeded), offers the off-trajectory samples to the stack
    /// and returns the augmented initial state `[x0; W_c; W_u; W_d]`.
    pub fn initial_state(&mut self, x0: &[Real]) -> Result<DVector<Real>, ConfigError> {
        let lay = self.lay;
        if x0.len() != lay.n {
            return Err(ConfigError::Dimension {
                field: "x0",
                expected: lay.n,
                got: x0.len(),
            });
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(ConfigError::NonFinite {
                field: "x0",
                index: i,
            });
        }
        let mut y = DVector::zeros(lay.len());
        y.as_mut_slice()[..lay.n].copy_from_slice(x0);
        match self.cfg.init.clone() {
            InitialWeights::Uniform01 => {
                for v in y.as_mut_slice()[lay.n..].iter_mut() {
                    *v = self.rng.random_range(0.0..1.0);
                }
            }
            InitialWeights::WarmStart { w0, perturbation } => {
                for (i, w) in w0.iter().enumerate() {
                    let e: Real = self.rng.random_range(-1.0..1.0);
                    y[lay.wc() + i] = w * (1.0 + perturbation * e);
                }
                self.warm_actors(y.as_mut_slice());
            }
        }
        self.stack.clear();
        self.ls.reset();
        self.cache.clear();
        self.stack_changed = true;
        self.held = true;
        self.held_updates = 0;
        self.rejected_targets = 0;
        self.targets = 0;
        self.target_rejected = false;
        if let Some(o) = self.cfg.stack.off_trajectory.clone() {
            let mut x = vec![0.0; lay.n];
            let count = o.count.unwrap_or((2 * lay.l).max(40));
            for _ in 0..count {
                for (j, xj) in x.iter_mut().enumerate() {
                    let hw = o.half_width[if o.half_width.len() == 1 { 0 } else { j }];
                    *xj = hw * self.rng.random_range(-1.0..1.0);
                }
                self.offer(None, y.as_slice(), &x);
            }
        }
        self.refresh_stack_data();
        if matches!(self.cfg.critic, CriticLaw::LeastSquares { .. }) {
            self.update_targets(0.0, y.as_slice());
        }
        Ok(y)
    }

    /// Actors implied by the critic part of `y`: the same weights for gradient-structured
    /// actors; for the paper's linear actors the Jacobian at the origin of the greedy pair
    /// (20)-(21) (exact for linear systems with a quadratic critic), by central differences.
    fn warm_actors(&mut self, y: &mut [Real]) {
        let lay = self.lay;
        let (n, l) = (lay.n, lay.l);
        match self.cfg.actor {
            super::config::ActorKind::Greedy => {}
            super::config::ActorKind::GradientStructured => {
                for i in 0..lay.nu {
                    y[lay.wu() + i] = y[lay.wc() + i];
                }
                for i in 0..lay.nd {
                    y[lay.wd() + i] = y[lay.wc() + i];
                }
            }
            super::config::ActorKind::Paper => {
                let wc: Vec<Real> = y[lay.wc()..lay.wc() + l].to_vec();
                let s = 1e-4;
                let mut x = vec![0.0; n];
                let (mut up, mut dp) = (vec![0.0; lay.m], vec![0.0; lay.p]);
                let (mut um, mut dm) = (vec![0.0; lay.m], vec![0.0; lay.p]);
                for i in 0..n {
                    x.iter_mut().for_each(|v| *v = 0.0);
                    x[i] = s;
                    eval_point(&self.pb, &x, &mut self.sp);
                    greedy(&self.pb, &lay, &x, &mut self.sp, &wc, &wc, &mut up, &mut dp);
                    x[i] = -s;
                    eval_point(&self.pb, &x, &mut self.sp);
                    greedy(&self.pb, &lay, &x, &mut self.sp, &wc, &wc, &mut um, &mut dm);
                    for a in 0..lay.m {
                        y[lay.wu() + a * n + i] = (up[a] - um[a]) / (2.0 * s);
                    }
                    for b in 0..lay.p {
                        y[lay.wd() + b * n + i] = (dp[b] - dm[b]) / (2.0 * s);
                    }
                }
            }
        }
    }

    /// Evaluates at `x` the inputs applied to the plant into `self.ua`, `self.da`: the
    /// policies, plus the probe when `t` is given, minus the robustifying terms (51)-(52),
    /// projected onto the admissible set. Leaves `f, g, k` at `x` in `self.sc`.
    fn applied(&mut self, t: Option<Real>, y: &[Real], x: &[Real]) {
        eval_point(&self.pb, x, &mut self.sc);
        policy(
            self.cfg.actor,
            &self.pb,
            &self.lay,
            y,
            x,
            &mut self.sc,
            &mut self.ua,
            &mut self.da,
        );
        if let Some(t) = t {
            self.probe.add(t, &mut self.ua);
        }
        if let Some(r) = &self.cfg.robustify {
            robust::apply(r, x, &mut self.ua, &mut self.da);
        }
        self.pb.input_cost.make_admissible(&mut self.ua);
    }

    /// The inputs `(u, d)` applied at time `t` in augmented state `y` (policy + probe -
    /// robustifying terms): what a closed-loop simulation feeds the plant.
    pub fn inputs(&mut self, t: Real, y: &[Real], u: &mut [Real], d: &mut [Real]) {
        let x = &y[..self.lay.n];
        self.applied(Some(t), y, x);
        u[..self.lay.m].copy_from_slice(&self.ua);
        d[..self.lay.p].copy_from_slice(&self.da);
    }

    /// Policy inputs (no probe, no robustifying terms) at stack-like point `x` into
    /// `self.ui`, `self.di`, and its Bellman data into `self.sp`; returns `r`.
    fn reevaluate(&mut self, y: &[Real], x: &[Real]) -> Real {
        eval_point(&self.pb, x, &mut self.sp);
        policy(
            self.cfg.actor,
            &self.pb,
            &self.lay,
            y,
            x,
            &mut self.sp,
            &mut self.ui,
            &mut self.di,
        );
        bellman_point(&self.pb, &self.lay, x, &self.ui, &self.di, &mut self.sp)
    }

    /// [`Self::reevaluate`] at the state stored in stack slot `i`, with its state-only data
    /// from the cache.
    fn reevaluate_stored(&mut self, y: &[Real], i: usize) -> Real {
        let x = self.stack.x(i);
        let q = self.cache.eval(&self.pb, i, x, &mut self.sp);
        policy(
            self.cfg.actor,
            &self.pb,
            &self.lay,
            y,
            x,
            &mut self.sp,
            &mut self.ui,
            &mut self.di,
        );
        bellman_point_with_q(&self.pb, &self.lay, x, &self.ui, &self.di, q, &mut self.sp)
    }

    /// Offers a point to the stack. `t = Some(..)` with recorded replay: the current point
    /// with the applied inputs; otherwise the point with the policy inputs.
    fn offer(&mut self, t: Option<Real>, y: &[Real], x: &[Real]) -> Admission {
        // Re-evaluated replay stores states only; its data are always the policy's.
        let t = if self.cfg.replay == Replay::Reevaluated {
            None
        } else {
            t
        };
        let r = if t.is_some() {
            self.applied(t, y, x);
            let (ua, da) = (core::mem::take(&mut self.ua), core::mem::take(&mut self.da));
            let r = bellman_point(&self.pb, &self.lay, x, &ua, &da, &mut self.sc);
            self.ua = ua;
            self.da = da;
            r
        } else {
            let r = self.reevaluate(y, x);
            core::mem::swap(&mut self.sc, &mut self.sp);
            r
        };
        // Selection vector: φ(x) for value iteration, else the normalised regressor.
        if matches!(self.cfg.critic, CriticLaw::ValueIteration) {
            self.pb.basis.eval(x, &mut self.sc.phi);
        } else {
            let s = 1.0 + dot(&self.sc.rho, &self.sc.rho);
            for (ph, rh) in self.sc.phi.iter_mut().zip(&self.sc.rho) {
                *ph = rh / s;
            }
        }
        let adm = self.stack.offer(x, &self.sc.rho, r, &self.sc.phi);
        if adm != Admission::Rejected {
            self.stack_changed = true;
        }
        adm
    }

    /// Offers the current point (Algorithm 2 lines 8-11); call every stack period.
    pub fn sample(&mut self, t: Real, y: &[Real]) -> Admission {
        let n = self.lay.n;
        let adm = self.offer(Some(t), y, &y[..n]);
        self.refresh_stack_data();
        adm
    }

    /// Recomputes what depends only on the stored data after the stack changed: the
    /// recorded sums of law (35) and the factored `Σ φφᵀ` of value iteration.
    fn refresh_stack_data(&mut self) {
        if !self.stack_changed {
            return;
        }
        self.stack_changed = false;
        if self.cfg.replay == Replay::Recorded {
            let st = &self.stack;
            self.sums
                .rebuild((0..st.len()).map(|i| (st.rho(i), st.r(i))));
        }
        if matches!(self.cfg.critic, CriticLaw::ValueIteration) {
            self.factor_info = self.solver.factor(self.stack.gram());
            self.held = !self.stack_identifies_critic();
            if self.held {
                self.held_updates += 1;
            }
        }
    }

    /// Theorem 1 / Algorithm 2 lines 8-11: the critic is identifiable from the stack only
    /// when its selection vectors have full rank `L` and the stack matrix is not
    /// numerically singular (condition at most [`MAX_STACK_CONDITION`]).
    fn stack_identifies_critic(&self) -> bool {
        let st = &self.stack;
        st.rank() == self.lay.l && st.sigma_max() <= MAX_STACK_CONDITION * st.sigma_min()
    }

    /// True while the least-squares / value-iteration critic holds its weights because the
    /// stack cannot identify it (rank below `L` or condition above [`MAX_STACK_CONDITION`]):
    /// below full rank the least-squares target is an arbitrary minimum-norm fit and the
    /// greedy actors would follow it. A warm start thus keeps its stabilising initial
    /// policy until the stack has `L` independent regressors. Always false for the gradient
    /// law (35), which stays as printed.
    pub fn critic_held(&self) -> bool {
        self.held && !matches!(self.cfg.critic, CriticLaw::Gradient)
    }

    /// Number of least-squares target updates (or, for value iteration, stack changes)
    /// at which the critic was held ([`OnlineLearner::critic_held`]).
    pub fn held_updates(&self) -> usize {
        self.held_updates
    }

    /// Recomputes the least-squares target `W_ls` of [`CriticLaw::LeastSquares`] from the
    /// stack and the current point at time `t`; call every LS period (no-op for other laws).
    ///
    /// The weighted fit `min Σ w (ρᵀW + r)²` is solved by [`SequentialLeastSquares`]:
    /// conjugate gradients on its normal equations, preconditioned by the equilibrated
    /// Cholesky factor of the last Gram `Σ w ρρᵀ` that was formed, and started from the last
    /// target; the Gram is formed and factored afresh (with the ridge safeguard of
    /// [`SpdSolver`]) once a solve costs more than the average since the last factorisation,
    /// or when the steps run out before [`PCG_REL_TOL`](super::least_squares::PCG_REL_TOL).
    /// Re-evaluated regressors drift with the weights, so consecutive Grams differ little
    /// once the critic settles.
    pub fn update_targets(&mut self, t: Real, y: &[Real]) {
        if !matches!(self.cfg.critic, CriticLaw::LeastSquares { .. }) {
            return;
        }
        let (n, l) = (self.lay.n, self.lay.l);
        self.targets += 1;
        self.held = !self.stack_identifies_critic();
        if self.held {
            // Not identifiable: hold the current weights (the relaxation flow is then zero).
            let wc = self.lay.wc();
            self.w_ls.copy_from_slice(&y[wc..wc + l]);
            self.held_updates += 1;
            self.target_rejected = false;
            return;
        }
        let k = self.stack.len();
        for i in 0..k {
            let (sw, r) = match self.cfg.replay {
                Replay::Recorded => {
                    self.sp.rho.copy_from_slice(self.stack.rho(i));
                    (libm::sqrt(weight(&self.sp.rho)), self.stack.r(i))
                }
                Replay::Reevaluated => {
                    let r = self.reevaluate_stored(y, i);
                    (libm::sqrt(weight(&self.sp.rho)), r)
                }
            };
            for (o, rho) in self.rows[i * l..(i + 1) * l].iter_mut().zip(&self.sp.rho) {
                *o = sw * rho;
            }
            self.rhs[i] = -sw * r;
        }
        // The current point (eq. 34's first term): with the inputs actually applied for
        // recorded replay; under the policy for re-evaluated replay, whose Bellman equation
        // the probe would otherwise bias.
        let x = &y[..n];
        let (sw, r) = self.current_point(t, y, x);
        for (o, rho) in self.rows[k * l..(k + 1) * l].iter_mut().zip(&self.sc.rho) {
            *o = sw * rho;
        }
        self.rhs[k] = -sw * r;
        if let LsSolve::Factored(info) = self.ls.solve(&self.rows, k + 1, &self.rhs, &mut self.w_ls)
        {
            self.factor_info = info;
        }
        self.target_rejected = self.cfg.reject_negative_targets && !self.target_is_nonnegative(y);
        if self.target_rejected {
            let wc = self.lay.wc();
            self.w_ls.copy_from_slice(&y[wc..wc + l]);
            self.rejected_targets += 1;
        }
    }

    /// The value-sign guard on a least-squares target `W_ls`: `V̂ = φᵀ W_ls` must be
    /// nonnegative. For a quadratic basis ([`Basis::quadratic_form`]) that is checked
    /// everywhere, as `P + δ I` positive definite (Cholesky) with `δ` = [`VALUE_SIGN_TOL`]
    /// times the largest `|P_ij|` (`P = 0` passes); for other bases at every stack point and the current
    /// state, as `φ(x)ᵀ W_ls >= -`[`VALUE_SIGN_TOL`]` Σ |φ_j w_j|`.
    ///
    /// With `Q, R >= 0` the game's value is nonnegative wherever it exists (the operator's
    /// best reply to `d = 0` already costs `>= 0`, and the adversary can only raise it), so
    /// a negative fit is not a value function: the policy evaluation of a non-stabilising
    /// policy (its Lyapunov solution is indefinite), or an ill-posed fit (an exactly
    /// determined stack fits the basis's model error, DESIGN.md §4). The greedy actors of
    /// such a fit diverge; rejected, the critic keeps its weights. Sampled points alone are
    /// too weak for quadratics: the 78-point stack's first fit is positive at all 78 points
    /// and the current state, with `P` eigenvalues down to -12.
    fn target_is_nonnegative(&mut self, y: &[Real]) -> bool {
        let n = self.lay.n;
        if self.pb.basis.quadratic_form(&self.w_ls, &mut self.pform) {
            let scale = self.pform.iter().fold(0.0, |m: Real, p| m.max(p.abs()));
            if scale == 0.0 {
                return true; // V̂ = 0
            }
            for i in 0..n {
                self.pform[i * n + i] += VALUE_SIGN_TOL * scale;
            }
            return cholesky_in_place(&mut self.pform, n);
        }
        let nonneg = |basis: &(dyn Basis + Sync), x: &[Real], phi: &mut [Real], w: &[Real]| {
            basis.eval(x, phi);
            let (v, mag) = phi
                .iter()
                .zip(w)
                .fold((0.0, 0.0), |(v, m), (p, w)| (v + p * w, m + (p * w).abs()));
            v >= -VALUE_SIGN_TOL * mag
        };
        if !nonneg(self.pb.basis, &y[..n], &mut self.sp.phi, &self.w_ls) {
            return false;
        }
        (0..self.stack.len())
            .all(|i| nonneg(self.pb.basis, self.stack.x(i), &mut self.sp.phi, &self.w_ls))
    }

    /// How the least-squares targets so far were solved: by a fresh factorisation or by
    /// conjugate gradients on the last one ([`SequentialLeastSquares`]).
    pub fn ls_counts(&self) -> LsCounts {
        self.ls.counts()
    }

    /// Least-squares targets computed so far (since [`Self::initial_state`]), the held and
    /// rejected ones included: the denominator of [`Self::held_updates`] and
    /// [`Self::rejected_targets`] for the least-squares law.
    pub fn targets(&self) -> usize {
        self.targets
    }

    /// Least-squares targets rejected so far by the value-sign guard
    /// ([`LearnerConfig::reject_negative_targets`]): the critic kept its weights instead.
    pub fn rejected_targets(&self) -> usize {
        self.rejected_targets
    }

    /// The last least-squares target was rejected by the value-sign guard.
    pub fn target_rejected(&self) -> bool {
        self.target_rejected
    }

    /// Bellman data of the current point into `self.sc.rho` (see [`Self::update_targets`]);
    /// returns `(sqrt(weight), r)`.
    fn current_point(&mut self, t: Real, y: &[Real], x: &[Real]) -> (Real, Real) {
        let r = match self.cfg.replay {
            Replay::Recorded => {
                self.applied(Some(t), y, x);
                let (ua, da) = (core::mem::take(&mut self.ua), core::mem::take(&mut self.da));
                let r = bellman_point(&self.pb, &self.lay, x, &ua, &da, &mut self.sc);
                self.ua = ua;
                self.da = da;
                r
            }
            Replay::Reevaluated => {
                let r = self.reevaluate(y, x);
                self.sc.rho.copy_from_slice(&self.sp.rho);
                r
            }
        };
        (libm::sqrt(weight(&self.sc.rho)), r)
    }

    /// The least-squares target `W_ls` currently in force.
    pub fn ls_target(&self) -> &[Real] {
        &self.w_ls
    }

    /// True when the critic rate reads the regressor and utility of the applied inputs at
    /// the current point: law (35) with recorded replay (its current-data term).
    fn current_data_enters_critic(&self) -> bool {
        matches!(self.cfg.critic, CriticLaw::Gradient) && self.cfg.replay == Replay::Recorded
    }

    /// Writes `dy = d/dt [x; W_c; W_u; W_d]` at time `t` (plant eq. 13 under the applied
    /// inputs, critic law, actor laws (41)/(47) or their substitutes).
    pub fn derivative(&mut self, t: Real, y: &[Real], dy: &mut [Real]) {
        self.applied(Some(t), y, &y[..self.lay.n]);
        self.rates_at_applied(y, dy);
    }

    /// The applied inputs at `(t, y)` into `u`, `d` (as [`Self::inputs`]) and one RK4 step
    /// of the augmented ODE from `t` to `t + h` in `y` (as `rk4.step` over
    /// [`Self::derivative`]), the closed-loop period of a controller that learns while it
    /// flies. RK4's first stage evaluates the right-hand side at the same `(t, y)` as the
    /// inputs, so it reuses their evaluation (`f, g, k`, the policies and the probe): four
    /// evaluations per period instead of five, with results identical to the separate calls.
    #[allow(clippy::too_many_arguments)]
    pub fn inputs_and_step(
        &mut self,
        rk4: &mut Rk4<DVector<Real>>,
        t: Real,
        y: &mut DVector<Real>,
        h: Real,
        u: &mut [Real],
        d: &mut [Real],
    ) {
        self.inputs(t, y.as_slice(), u, d);
        let mut first_stage = true;
        rk4.step(
            |tt, yy: &DVector<Real>, dy: &mut DVector<Real>| {
                if first_stage {
                    // Rk4::step evaluates (t, y) first: the point `inputs` just applied.
                    first_stage = false;
                    self.rates_at_applied(yy.as_slice(), dy.as_mut_slice());
                } else {
                    self.derivative(tt, yy.as_slice(), dy.as_mut_slice());
                }
            },
            t,
            y,
            h,
        );
    }

    /// True when the weight rates do not read the current state `x`: a least-squares or
    /// value-iteration critic (its rate reads the stored target or the stack points) with
    /// greedy or gradient-structured actors. Law (35) reads the current point's regressor
    /// and utility, and the paper's actors (41)/(47) read `x` itself.
    pub fn weight_rates_state_free(&self) -> bool {
        matches!(
            self.cfg.critic,
            CriticLaw::LeastSquares { .. } | CriticLaw::ValueIteration
        ) && matches!(
            self.cfg.actor,
            super::config::ActorKind::Greedy | super::config::ActorKind::GradientStructured
        )
    }

    /// The applied inputs at `(t, y)` into `u`, `d` and one RK4 step of the weights from `t`
    /// to `t + h`, for a controller that measures the state every period and overwrites
    /// `y`'s state part before the next call.
    ///
    /// When the weight rates do not read the state ([`Self::weight_rates_state_free`], the
    /// least-squares default) the state part is held (`dy[..n] = 0`) and only the weight
    /// rates are evaluated at the stages: the model's prediction of `x` over the period
    /// (eq. 13 under the policies and the probe) would only be discarded. The weights, `u`
    /// and `d` are then exactly those of [`Self::inputs_and_step`], at the cost of one
    /// policy evaluation instead of four. Otherwise the state is predicted along with the
    /// weights, as [`Self::inputs_and_step`] does (its value at `t + h` is left in `y`).
    #[allow(clippy::too_many_arguments)]
    pub fn inputs_and_weight_step(
        &mut self,
        rk4: &mut Rk4<DVector<Real>>,
        t: Real,
        y: &mut DVector<Real>,
        h: Real,
        u: &mut [Real],
        d: &mut [Real],
    ) {
        if !self.weight_rates_state_free() {
            self.inputs_and_step(rk4, t, y, h, u, d);
            return;
        }
        self.inputs(t, y.as_slice(), u, d);
        let n = self.lay.n;
        rk4.step(
            |_, yy: &DVector<Real>, dy: &mut DVector<Real>| {
                let dy = dy.as_mut_slice();
                dy[..n].fill(0.0);
                self.weight_rates(yy.as_slice(), Real::NAN, dy);
            },
            t,
            y,
            h,
        );
    }

    /// [`Self::derivative`] at `y` once [`Self::applied`] has evaluated `f, g, k` (into
    /// `self.sc`) and the applied inputs (into `self.ua`, `self.da`) at `y`'s state.
    fn rates_at_applied(&mut self, y: &[Real], dy: &mut [Real]) {
        let lay = self.lay;
        let n = lay.n;
        let x = &y[..n];
        let (ua, da) = (core::mem::take(&mut self.ua), core::mem::take(&mut self.da));
        // The current point's regressor and utility enter only law (35) with recorded
        // replay; the other critic laws read stored targets or re-evaluate under the policy,
        // so they need the state rate alone (eq. 13), not `ρ = ∇φ ẋ` and `r`.
        let r = if self.current_data_enters_critic() {
            bellman_point(&self.pb, &lay, x, &ua, &da, &mut self.sc)
        } else {
            state_rate(&lay, &ua, &da, &mut self.sc);
            Real::NAN
        };
        self.ua = ua;
        self.da = da;
        dy[..n].copy_from_slice(&self.sc.xdot);
        self.weight_rates(y, r, dy);
    }

    /// The weight part of [`Self::derivative`] (critic law, actor laws) into
    /// `dy[n..]`, given the current point's utility `r` (read only by law (35) with recorded
    /// replay, [`Self::current_data_enters_critic`], which also needs `ρ` in `self.sc`;
    /// the paper's actors need `g, k` at `y`'s state in `self.sc`).
    fn weight_rates(&mut self, y: &[Real], r: Real, dy: &mut [Real]) {
        let lay = self.lay;
        let (n, l) = (lay.n, lay.l);
        let x = &y[..n];
        let wc = &y[lay.wc()..lay.wc() + l];
        let alpha = self.cfg.alpha;
        match self.cfg.critic {
            CriticLaw::Gradient => {
                let dwc = &mut dy[lay.wc()..lay.wc() + l];
                match self.cfg.replay {
                    Replay::Recorded => self.sums.gradient_rate(alpha, wc, dwc),
                    Replay::Reevaluated => {
                        dwc.iter_mut().for_each(|v| *v = 0.0);
                        for i in 0..self.stack.len() {
                            let ri = self.reevaluate_stored(y, i);
                            add_gradient_term(alpha, &self.sp.rho, wc, ri, dwc);
                        }
                    }
                }
                // Current-data term of (35) (under the policy for re-evaluated replay).
                match self.cfg.replay {
                    Replay::Recorded => add_gradient_term(alpha, &self.sc.rho, wc, r, dwc),
                    Replay::Reevaluated => {
                        let rp = self.reevaluate(y, x);
                        add_gradient_term(alpha, &self.sp.rho, wc, rp, dwc);
                    }
                }
            }
            CriticLaw::LeastSquares { .. } | CriticLaw::ValueIteration if self.held => {
                dy[lay.wc()..lay.wc() + l].fill(0.0);
            }
            CriticLaw::LeastSquares { .. } => {
                let dwc = &mut dy[lay.wc()..lay.wc() + l];
                for ((d, target), w) in dwc.iter_mut().zip(&self.w_ls).zip(wc) {
                    *d = alpha * (target - w);
                }
            }
            CriticLaw::ValueIteration => {
                self.vi_rhs.iter_mut().for_each(|v| *v = 0.0);
                for i in 0..self.stack.len() {
                    let e = match self.cfg.replay {
                        Replay::Recorded => {
                            let rho = self.stack.rho(i);
                            dot(rho, wc) + self.stack.r(i)
                        }
                        Replay::Reevaluated => {
                            let ri = self.reevaluate_stored(y, i);
                            dot(&self.sp.rho, wc) + ri
                        }
                    };
                    for (v, ph) in self.vi_rhs.iter_mut().zip(self.stack.psi(i)) {
                        *v += ph * e;
                    }
                }
                self.solver.solve(&mut self.vi_rhs);
                for i in 0..l {
                    dy[lay.wc() + i] = alpha * self.vi_rhs[i];
                }
            }
        }
        let x = &y[..n];
        actor_rates(
            self.cfg.actor,
            self.cfg.alpha_uo,
            self.cfg.alpha_ua,
            &self.pb,
            &lay,
            y,
            x,
            &mut self.sc,
            dy,
        );
    }

    /// RMS over the stack of the normalised HJI residual `e_H / (1 + ρᵀρ)` of the greedy
    /// pair (20)-(21) of the critic in `y` (eq. 22 evaluated model-based): zero exactly at a
    /// saddle-point critic that the basis represents.
    pub fn hji_residual(&mut self, y: &[Real]) -> Real {
        let lay = self.lay;
        let l = lay.l;
        let k = self.stack.len();
        if k == 0 {
            return Real::NAN;
        }
        let wc = &y[lay.wc()..lay.wc() + l];
        let mut s = 0.0;
        for i in 0..k {
            let x = self.stack.x(i);
            let q = self.cache.eval(&self.pb, i, x, &mut self.sp);
            greedy(
                &self.pb,
                &lay,
                x,
                &mut self.sp,
                wc,
                wc,
                &mut self.ui,
                &mut self.di,
            );
            let r = bellman_point_with_q(&self.pb, &lay, x, &self.ui, &self.di, q, &mut self.sp);
            let e = dot(&self.sp.rho, wc) + r;
            let nr = 1.0 + dot(&self.sp.rho, &self.sp.rho);
            s += (e / nr) * (e / nr);
        }
        libm::sqrt(s / k as Real)
    }

    /// Ridge used by the last least-squares / value-iteration factorisation.
    pub fn factor_info(&self) -> FactorInfo {
        self.factor_info
    }
}

/// `dwc -= α ρ (ρᵀW + r) / (1 + ρᵀρ)²`: one term of law (35).
#[inline]
fn add_gradient_term(alpha: Real, rho: &[Real], wc: &[Real], r: Real, dwc: &mut [Real]) {
    let e = dot(rho, wc) + r;
    let s = alpha * weight(rho) * e;
    for (d, rh) in dwc.iter_mut().zip(rho) {
        *d -= s * rh;
    }
}

/// Why a run was stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DivergenceReason {
    /// A state or weight became NaN or infinite.
    NonFinite,
    /// A state exceeded `criteria.state_limit`.
    StateRunaway,
    /// A weight exceeded `criteria.weight_limit`.
    WeightRunaway,
}

/// Numerical outcome of a run (a status, never a panic).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunStatus {
    /// Weights settled and the HJI residual is below tolerance.
    Converged,
    /// Stopped at time `t`.
    Diverged {
        /// Time of detection, s.
        t: Real,
        /// What ran away.
        reason: DivergenceReason,
    },
    /// Ran to the end without meeting the convergence criteria.
    NotConverged,
}

/// Diagnostics at the end of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    /// Final time, s.
    pub t_end: Real,
    /// RMS normalised HJI residual over the stack ([`OnlineLearner::hji_residual`]).
    pub hji_residual: Real,
    /// `‖W(T) - W(T - window)‖ / ‖W(T)‖`.
    pub weight_change: Real,
    /// Points in the stack.
    pub stack_len: usize,
    /// Rank of the stack's selection vectors.
    pub stack_rank: usize,
    /// Smallest singular value of the stack matrix.
    pub sigma_min: Real,
    /// Condition number `σ_max / σ_min` of the stack matrix.
    pub condition: Real,
    /// Ridge of the last least-squares / value-iteration factorisation.
    pub ridge: Real,
    /// The critic was held at the end ([`OnlineLearner::critic_held`]).
    pub critic_held: bool,
    /// Updates at which the critic was held ([`OnlineLearner::held_updates`]).
    pub held_updates: usize,
    /// Least-squares targets rejected by the value-sign guard
    /// ([`OnlineLearner::rejected_targets`]).
    pub rejected_targets: usize,
}

/// Result of [`OnlineRun::run`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Outcome.
    pub status: RunStatus,
    /// Initial critic weights (as drawn).
    pub initial_critic: Vec<Real>,
    /// Final critic weights `W_c`.
    pub critic: Vec<Real>,
    /// Final operator actor weights (empty for greedy actors).
    pub operator: Vec<Real>,
    /// Final adversary actor weights (empty for greedy actors or `p = 0`).
    pub adversary: Vec<Real>,
    /// Final state.
    pub state: Vec<Real>,
    /// Diagnostics.
    pub diagnostics: Diagnostics,
}

use crate::integrate::Dopri5Settings;

/// How [`OnlineRun`] integrates the augmented state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integration {
    /// Fixed-step RK4 with step `cfg.run.step`.
    Rk4,
    /// Adaptive Dormand-Prince 5(4) with these settings. Each interval between two of the
    /// schedule's instants (stack offers, least-squares targets, the end of exploration,
    /// the start of the final convergence window) is integrated on its own: the
    /// right-hand side jumps at those instants (a new stack point, a new target, the probe
    /// switched off), and a step across a jump would be rejected until it shrinks onto it.
    Dopri5(Dopri5Settings),
}

impl Integration {
    /// [`Integration::Dopri5`] with `rtol = 1e-6`, `atol = 1e-9` (Hairer's defaults) and
    /// the step carried over between intervals. The tolerances bound the error of the
    /// transient only: the weights' limit is the flow's equilibrium (eq. 31 zero over the
    /// stack in the least-squares sense), which no integration error moves, and the
    /// benchmark answers are reached to the same digits as with RK4 at 5 ms.
    pub fn adaptive() -> Self {
        Self::Dopri5(Dopri5Settings {
            warm_start: true,
            ..Dopri5Settings::with_tolerances(1e-10, 1e-12)
        })
    }
}

/// When [`OnlineRun`] ends (before the horizon only on divergence, or on convergence if
/// asked).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// Run to `cfg.run.duration`; the convergence criteria are checked at the end.
    Horizon,
    /// Also stop at the first stack period `t` at which the run has converged: `t` is at
    /// least one criteria window in, the critic is not held
    /// ([`OnlineLearner::critic_held`]), `‖W(t) - W(t - window)‖ <= settle_tol ‖W(t)‖`, and
    /// the stack's HJI residual is at most `residual_tol` ([`Criteria`](super::Criteria)):
    /// the test applied at the horizon, applied every `cfg.stack.period`.
    Converged,
}

/// Integrates the augmented state over `cfg.run.duration` (fixed-step RK4 unless
/// [`with_integration`](Self::with_integration) says otherwise), sampling the stack every
/// `cfg.stack.period` and recomputing LS targets every LS period, on the schedule of the
/// [`LearnerDriver`].
pub struct OnlineRun<'a> {
    driver: LearnerDriver<'a>,
    integration: Integration,
    stop: Stop,
}

/// Weights at past checkpoints, for the settle test of [`Stop::Converged`].
struct SettleHistory {
    points: alloc::collections::VecDeque<(Real, Vec<Real>)>,
}

impl SettleHistory {
    /// Records `w` at `t` and returns the oldest recorded weights at least `window`
    /// before `t` (dropping older ones), if any.
    fn push(&mut self, t: Real, w: &[Real], window: Real, eps: Real) -> Option<&[Real]> {
        let mut v = if self.points.len() > 1 && self.points[1].0 <= t - window + eps {
            self.points.pop_front().map(|(_, v)| v).unwrap_or_default()
        } else {
            Vec::new()
        };
        while self.points.len() > 1 && self.points[1].0 <= t - window + eps {
            self.points.pop_front();
        }
        v.clear();
        v.extend_from_slice(w);
        self.points.push_back((t, v));
        match self.points.front() {
            Some((t0, w0)) if *t0 <= t - window + eps => Some(w0),
            _ => None,
        }
    }
}

/// `‖w - w0‖ / ‖w‖`.
fn relative_change(w0: &[Real], w: &[Real]) -> Real {
    let d: Real = w0.iter().zip(w).map(|(a, b)| (a - b) * (a - b)).sum();
    let nw: Real = w.iter().map(|v| v * v).sum();
    libm::sqrt(d / nw)
}

impl<'a> OnlineRun<'a> {
    /// Builds the learner, draws the initial weights and fills the off-trajectory stack.
    /// Fixed-step RK4 to the horizon; see [`with_integration`](Self::with_integration) and
    /// [`with_stop`](Self::with_stop).
    pub fn new(pb: Problem<'a>, cfg: LearnerConfig, x0: &[Real]) -> Result<Self, ConfigError> {
        Ok(Self {
            driver: LearnerDriver::new(pb, cfg, x0)?,
            integration: Integration::Rk4,
            stop: Stop::Horizon,
        })
    }

    /// Chooses the integrator; an invalid [`Dopri5Settings`] is an error naming its field.
    pub fn with_integration(
        mut self,
        integration: Integration,
    ) -> Result<Self, crate::integrate::SettingsError> {
        if let Integration::Dopri5(s) = &integration {
            s.validate()?;
        }
        self.integration = integration;
        Ok(self)
    }

    /// Chooses when the run ends.
    pub fn with_stop(mut self, stop: Stop) -> Self {
        self.stop = stop;
        self
    }

    /// The learner (e.g. to inspect the stack).
    pub fn learner(&self) -> &OnlineLearner<'a> {
        self.driver.learner()
    }

    /// Runs to the end (or to divergence, or to convergence with [`Stop::Converged`]) and
    /// reports.
    pub fn run(self) -> RunReport {
        self.run_observed(|_, _| {})
    }

    /// The [`Stop::Converged`] test at a checkpoint `t`: `Some((weight change, HJI
    /// residual))` when it passes.
    fn converged_at(
        &mut self,
        history: &mut SettleHistory,
        t: Real,
        eps: Real,
    ) -> Option<(Real, Real)> {
        let crit = self.driver.learner().config().criteria;
        let w0 = history.push(t, self.driver.critic(), crit.window, eps)?;
        if self.driver.learner().critic_held() {
            return None;
        }
        let change = relative_change(w0, self.driver.critic());
        // A NaN change (non-finite weights) fails the test too.
        if change.is_nan() || change > crit.settle_tol {
            return None;
        }
        let hji = {
            let (learner, y) = self.driver.learner_and_state();
            learner.hji_residual(y)
        };
        (hji <= crit.residual_tol).then_some((change, hji))
    }

    /// As [`OnlineRun::run`], calling `observe(t, y)` with the augmented state after every
    /// step (RK4) or interval (Dopri5), and once at `t = 0`: the hook for logs and metrics.
    pub fn run_observed(mut self, mut observe: impl FnMut(Real, &[Real])) -> RunReport {
        let cfg = self.driver.learner().config().clone();
        let lay = self.driver.learner().layout();
        let duration = cfg.run.duration;
        let period = cfg.stack.period;
        let window_start = duration - cfg.criteria.window;
        let mut w_window: Option<Vec<Real>> = None;
        let mut history = SettleHistory {
            points: alloc::collections::VecDeque::new(),
        };
        let mut early: Option<(Real, Real)> = None;
        let mut status = RunStatus::NotConverged;
        let mut t = 0.0;
        observe(0.0, self.driver.state());
        match self.integration {
            Integration::Rk4 => {
                let h = cfg.run.step;
                let steps = libm::ceil(duration / h - 1e-9) as usize;
                let eps = 1e-9 * h;
                let mut next_check = 0.0;
                for k in 0..steps {
                    t = k as Real * h;
                    if w_window.is_none() && t >= window_start - eps {
                        w_window = Some(self.driver.critic().to_vec());
                    }
                    if self.stop == Stop::Converged && t >= next_check - eps {
                        while next_check <= t + eps {
                            next_check += period;
                        }
                        early = self.converged_at(&mut history, t, eps);
                        if early.is_some() {
                            break;
                        }
                    }
                    self.driver.advance(t, h);
                    t = (k + 1) as Real * h;
                    observe(t, self.driver.state());
                    if let Some(reason) = self.driver.runaway() {
                        status = RunStatus::Diverged { t, reason };
                        break;
                    }
                }
            }
            Integration::Dopri5(settings) => {
                let mut dp = crate::integrate::Dopri5::new(
                    &DVector::from_column_slice(self.driver.state()),
                    settings,
                )
                .expect("settings validated by with_integration");
                let eps = 1e-9 * period;
                let explore_end = cfg.exploration.until;
                let mut next_check = 0.0;
                while t < duration - eps {
                    if w_window.is_none() && t >= window_start - eps {
                        w_window = Some(self.driver.critic().to_vec());
                    }
                    self.driver.schedule(t, period, true);
                    if self.stop == Stop::Converged && t >= next_check - eps {
                        while next_check <= t + eps {
                            next_check += period;
                        }
                        early = self.converged_at(&mut history, t, eps);
                        if early.is_some() {
                            break;
                        }
                    }
                    let mut t1 = self.driver.next_due().min(duration);
                    for edge in [explore_end, window_start] {
                        if edge > t + eps && edge < t1 {
                            t1 = edge;
                        }
                    }
                    let rep = self.driver.integrate(&mut dp, t, t1);
                    if !rep.is_success() {
                        // The step size collapsed or the solution overflowed: the run
                        // blew up inside the interval.
                        t = rep.t;
                        let reason = self.driver.runaway().unwrap_or(DivergenceReason::NonFinite);
                        status = RunStatus::Diverged { t, reason };
                        break;
                    }
                    t = t1;
                    observe(t, self.driver.state());
                    if let Some(reason) = self.driver.runaway() {
                        status = RunStatus::Diverged { t, reason };
                        break;
                    }
                }
            }
        }
        let critic = self.driver.critic().to_vec();
        let (hji, weight_change) = match early {
            Some((change, hji)) => {
                status = RunStatus::Converged;
                (hji, change)
            }
            None => {
                let hji = {
                    let (learner, y) = self.driver.learner_and_state();
                    learner.hji_residual(y)
                };
                let change = match &w_window {
                    Some(w0) => relative_change(w0, &critic),
                    None => Real::INFINITY,
                };
                (hji, change)
            }
        };
        if status == RunStatus::NotConverged
            && weight_change <= cfg.criteria.settle_tol
            && hji <= cfg.criteria.residual_tol
        {
            status = RunStatus::Converged;
        }
        let learner = self.driver.learner();
        let st = learner.stack();
        let y = self.driver.state();
        let diagnostics = Diagnostics {
            t_end: t,
            hji_residual: hji,
            weight_change,
            stack_len: st.len(),
            stack_rank: st.rank(),
            sigma_min: st.sigma_min(),
            condition: st.sigma_max() / st.sigma_min(),
            ridge: learner.factor_info().ridge,
            critic_held: learner.critic_held(),
            held_updates: learner.held_updates(),
            rejected_targets: learner.rejected_targets(),
        };
        RunReport {
            status,
            initial_critic: self.driver.initial_critic().to_vec(),
            critic,
            operator: y[lay.wu()..lay.wu() + lay.nu].to_vec(),
            adversary: y[lay.wd()..lay.wd() + lay.nd].to_vec(),
            state: y[..lay.n].to_vec(),
            diagnostics,
        }
    }
}

pub(super) fn runaway(y: &[Real], n: usize, cfg: &LearnerConfig) -> Option<DivergenceReason> {
    if y.iter().any(|v| !v.is_finite()) {
        return Some(DivergenceReason::NonFinite);
    }
    if y[..n].iter().any(|v| v.abs() > cfg.criteria.state_limit) {
        return Some(DivergenceReason::StateRunaway);
    }
    if y[n..].iter().any(|v| v.abs() > cfg.criteria.weight_limit) {
        return Some(DivergenceReason::WeightRunaway);
    }
    None
}

/// The weight-free parts of the re-evaluated Bellman residual at every stack point, kept
/// between stack changes so that the value-iteration flow reads no model function at the
/// stack points.
///
/// With greedy actors the residual (eq. 31) at a stored `x_i` under weights `W` is
///
/// ```text
///   e_i(W) = ρ_iᵀW + r_i,  ρ_i = ∇φ(f + g u + k d),  r_i = Q + R_s(u) - γ²|d|²,
///   u = argmin R_s(u) + c_iᵀu,  c_i = (∇φ g)ᵀW,  d = (1/2γ²)(∇φ k)ᵀW        (eqs 20-21)
/// ```
///
/// so `ρ_iᵀW = a_iᵀW + c_iᵀu + c_d,iᵀd` with `a_i = ∇φ f`, and `∇φ g`, `∇φ k` the only
/// other data of `x_i` it reads. They are `L (1 + m + p)` numbers per point, computed once
/// when the point enters the stack; the residual is then `L (1 + m + p)` multiplies and the
/// input cost's own greedy map and cost (any `R_s`, saturated or not), where re-evaluating
/// `f, g, k, ∇φ` and `Q` costs tens of times more on an expression-defined problem.
///
/// With a quadratic input cost ([`InputCost::quadratic_inverse`](super::InputCost)),
/// `c_iᵀu + R_s(u) = -¼ c_iᵀR⁻¹c_i` and `c_d,iᵀd - γ²|d|² = |c_d,i|²/(4γ²)`, so
/// `e_i(W) = Q_i + a_iᵀW + WᵀM_iW` with `M_i = -¼ (∇φ g) R⁻¹ (∇φ g)ᵀ + (∇φ k)(∇φ k)ᵀ/(4γ²)`,
/// and the flow's right-hand side `Σ ψ_i e_i(W)` is `c + A W + T(W, W)` with
/// `c = Σ ψ_i Q_i`, `A = Σ ψ_i a_iᵀ` and `T_j = Σ ψ_ij M_i`: `L² (L + 3)/2` multiplies per
/// evaluation whatever the stack's size, used when that is less than the per-point sum.
///
/// The algebra is exact: only the rounding differs from [`OnlineLearner::derivative`].
pub(crate) struct StackModel {
    /// States the rows were computed at, row-major `capacity x n` (a changed slot is found
    /// by comparing bits).
    x: Vec<Real>,
    /// Per point, `L (1 + m + p)` numbers: `a = ∇φ f`, then `∇φ g` and `∇φ k` column by
    /// column.
    rows: Vec<Real>,
    /// `Q(x_i)`.
    q: Vec<Real>,
    /// Valid points (the stack's length at the last refresh).
    len: usize,
    c: Vec<Real>,
    u: Vec<Real>,
    d: Vec<Real>,
    /// The stack sums of a quadratic input cost, when they are the cheaper evaluation.
    quad: Option<QuadraticSums>,
}

/// `c`, `A`, `T` of [`StackModel`]'s quadratic form, and `R⁻¹` (symmetrised, row-major).
struct QuadraticSums {
    r_inv: Vec<Real>,
    c: Vec<Real>,
    /// Row-major `L x L`.
    a: Vec<Real>,
    /// Row `j`: the upper triangle of `T_j` in pair order `(a, b)`, `a <= b`, off-diagonal
    /// entries doubled (so that `Σ T_j[ab] W_a W_b = WᵀT_jW`).
    t: Vec<Real>,
    /// `W_a W_b` in pair order.
    ww: Vec<Real>,
    /// Scratch `M_i`, row-major `L x L`.
    mi: Vec<Real>,
}

impl StackModel {
    /// Floats per stored point.
    fn stride(lay: &Layout) -> usize {
        lay.l * (1 + lay.m + lay.p)
    }
}

impl OnlineLearner<'_> {
    /// True when [`StackModel`] gives this configuration's weight rates: the
    /// value-iteration flow over a re-evaluated stack with greedy actors (the default), on
    /// an [`autonomous`](crate::system::DynSystem::autonomous) system, since the model keeps
    /// `∇φ f`, `∇φ g`, `∇φ k` at each stored state (a tracking error about a moving
    /// reference changes them between updates).
    pub(crate) fn stack_model_applies(&self) -> bool {
        matches!(self.cfg.critic, CriticLaw::ValueIteration)
            && self.cfg.replay == Replay::Reevaluated
            && self.cfg.actor == super::config::ActorKind::Greedy
            && self.pb.system.autonomous()
    }

    /// An empty model sized for this learner's stack.
    pub(crate) fn new_stack_model(&self) -> StackModel {
        let lay = self.lay;
        let cap = self.stack.capacity();
        StackModel {
            x: vec![Real::NAN; cap * lay.n],
            rows: vec![0.0; cap * StackModel::stride(&lay)],
            q: vec![0.0; cap],
            len: 0,
            c: vec![0.0; lay.m],
            u: vec![0.0; lay.m],
            d: vec![0.0; lay.p],
            quad: self.quadratic_sums(cap),
        }
    }

    /// [`QuadraticSums`] for a quadratic input cost when their evaluation,
    /// `L (L (L + 1)/2 + L)` multiplies, is below the per-point sum's `k L (2 + m + p)` at
    /// full capacity `k`.
    fn quadratic_sums(&self, cap: usize) -> Option<QuadraticSums> {
        let lay = self.lay;
        let (m, l) = (lay.m, lay.l);
        let r_inv = self.pb.input_cost.quadratic_inverse()?;
        let pairs = l * (l + 1) / 2;
        if pairs + l > cap * (2 + m + lay.p) || r_inv.nrows() != m || r_inv.ncols() != m {
            return None;
        }
        let mut sym = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                sym[i * m + j] = 0.5 * (r_inv[(i, j)] + r_inv[(j, i)]);
            }
        }
        Some(QuadraticSums {
            r_inv: sym,
            c: vec![0.0; l],
            a: vec![0.0; l * l],
            t: vec![0.0; l * pairs],
            ww: vec![0.0; pairs],
            mi: vec![0.0; l * l],
        })
    }

    /// Brings `model` up to date with the stack: recomputes the slots whose state changed
    /// (bitwise) since the last refresh. Allocation-free.
    pub(crate) fn refresh_stack_model(&mut self, model: &mut StackModel) {
        let lay = self.lay;
        let (n, m, p, l) = (lay.n, lay.m, lay.p, lay.l);
        let stride = StackModel::stride(&lay);
        let k = self.stack.len();
        for i in 0..k {
            let xi = self.stack.x(i);
            let slot = &mut model.x[i * n..(i + 1) * n];
            if i < model.len && slot.iter().zip(xi).all(|(a, b)| a.to_bits() == b.to_bits()) {
                continue;
            }
            slot.copy_from_slice(xi);
            eval_point(&self.pb, xi, &mut self.sp);
            let row = &mut model.rows[i * stride..(i + 1) * stride];
            let (a, rest) = row.split_at_mut(l);
            self.pb
                .basis
                .jacobian_mul(xi, &self.sp.f, a, &mut self.sp.jac);
            let columns = self.sp.g[..n * m]
                .chunks_exact(n)
                .chain(self.sp.k[..n * p].chunks_exact(n));
            for (out, col) in rest.chunks_exact_mut(l).zip(columns) {
                self.pb.basis.jacobian_mul(xi, col, out, &mut self.sp.jac);
            }
            model.q[i] = self.pb.state_cost.q(xi);
        }
        model.len = k;
        if let Some(qs) = model.quad.as_mut() {
            let kg = self.pb.adversary_gain();
            qs.c.fill(0.0);
            qs.a.fill(0.0);
            qs.t.fill(0.0);
            for i in 0..k {
                let row = &model.rows[i * stride..(i + 1) * stride];
                let (a, rest) = row.split_at(l);
                let (bg, bk) = rest.split_at(l * m);
                // M_i = -¼ B R⁻¹ Bᵀ + (kg / 2) K Kᵀ, B[a][c] = bg[c l + a].
                for r in 0..l {
                    for s in r..l {
                        let mut v = 0.0;
                        for c in 0..m {
                            for d in 0..m {
                                v += bg[c * l + r] * qs.r_inv[c * m + d] * bg[d * l + s];
                            }
                        }
                        let mut w = 0.0;
                        for e in 0..p {
                            w += bk[e * l + r] * bk[e * l + s];
                        }
                        qs.mi[r * l + s] = -0.25 * v + 0.5 * kg * w;
                    }
                }
                let pairs = l * (l + 1) / 2;
                for (j, &psi) in self.stack.psi(i).iter().enumerate() {
                    qs.c[j] += psi * model.q[i];
                    for (o, av) in qs.a[j * l..(j + 1) * l].iter_mut().zip(a) {
                        *o += psi * av;
                    }
                    let tj = &mut qs.t[j * pairs..(j + 1) * pairs];
                    let mut idx = 0;
                    for r in 0..l {
                        for s in r..l {
                            let f = if r == s { 1.0 } else { 2.0 };
                            tj[idx] += psi * f * qs.mi[r * l + s];
                            idx += 1;
                        }
                    }
                }
            }
        }
    }

    /// [`OnlineLearner::derivative`] with the value-iteration rate read from `model`
    /// (refreshed since the last stack change; [`Self::stack_model_applies`] must hold).
    pub(crate) fn derivative_with_model(
        &mut self,
        model: &mut StackModel,
        t: Real,
        y: &[Real],
        dy: &mut [Real],
    ) {
        debug_assert!(self.stack_model_applies() && model.len == self.stack.len());
        let lay = self.lay;
        let (n, m, l) = (lay.n, lay.m, lay.l);
        self.applied(Some(t), y, &y[..n]);
        state_rate(&lay, &self.ua, &self.da, &mut self.sc);
        dy[..n].copy_from_slice(&self.sc.xdot);
        let dwc = &mut dy[lay.wc()..lay.wc() + l];
        if self.held {
            dwc.fill(0.0);
            return;
        }
        let w = &y[lay.wc()..lay.wc() + l];
        let stride = StackModel::stride(&lay);
        let (kg, g2) = (self.pb.adversary_gain(), self.pb.gamma2());
        self.vi_rhs.fill(0.0);
        if let Some(qs) = model.quad.as_mut() {
            let mut idx = 0;
            for r in 0..l {
                for s in r..l {
                    qs.ww[idx] = w[r] * w[s];
                    idx += 1;
                }
            }
            let pairs = qs.ww.len();
            for (j, v) in self.vi_rhs.iter_mut().enumerate() {
                *v = qs.c[j]
                    + dot(&qs.a[j * l..(j + 1) * l], w)
                    + dot(&qs.t[j * pairs..(j + 1) * pairs], &qs.ww);
            }
        } else {
            for i in 0..model.len {
                let row = &model.rows[i * stride..(i + 1) * stride];
                let (a, rest) = row.split_at(l);
                let (bg, bk) = rest.split_at(l * m);
                for (c, col) in model.c.iter_mut().zip(bg.chunks_exact(l)) {
                    *c = dot(col, w);
                }
                self.pb.input_cost.greedy(&model.c, &mut model.u);
                let mut e = dot(a, w) + model.q[i] + self.pb.input_cost.cost(&model.u);
                e += dot(&model.c, &model.u);
                for (d, col) in model.d.iter_mut().zip(bk.chunks_exact(l)) {
                    let cd = dot(col, w);
                    *d = kg * cd;
                    // ρ's adversary part c_dᵀd and r's -γ²|d|².
                    e += cd * *d - g2 * *d * *d;
                }
                for (v, ph) in self.vi_rhs.iter_mut().zip(self.stack.psi(i)) {
                    *v += ph * e;
                }
            }
        }
        self.solver.solve(&mut self.vi_rhs);
        for (d, v) in dwc.iter_mut().zip(&self.vi_rhs) {
            *d = self.cfg.alpha * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::QuadraticBasis;
    use crate::learner::config::{OffTrajectory, RunConfig};
    use crate::learner::problem::{QuadraticInput, QuadraticState};
    use crate::math::DMatrix;
    use crate::system::{DynSystem, LinearSystem};

    /// Least-squares policy iteration on a stable 2-state game (`L = 3`) from a warm start
    /// that is not the answer, with the stack rules of the default.
    fn run(critic: CriticLaw, capacity: usize, off: usize) -> (RunReport, Vec<Real>) {
        let sys = LinearSystem {
            a: DMatrix::from_row_slice(2, 2, &[-1.0, 1.0, 0.0, -2.0]),
            b: DMatrix::from_column_slice(2, 1, &[0.0, 1.0]),
            d: DMatrix::from_column_slice(2, 1, &[1.0, 0.0]),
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
        };
        let mut cfg = LearnerConfig {
            critic,
            init: InitialWeights::WarmStart {
                w0: vec![1.0, 0.0, 1.0],
                perturbation: 0.0,
            },
            run: RunConfig {
                step: 0.01,
                duration: 1.0,
            },
            ..LearnerConfig::default()
        };
        cfg.stack.capacity = Some(capacity);
        cfg.stack.off_trajectory = Some(OffTrajectory {
            count: Some(off),
            half_width: vec![1.0],
        });
        let run = OnlineRun::new(pb, cfg, &[1.0, -1.0]).unwrap();
        let w0 = run.driver.initial_critic().to_vec();
        (run.run(), w0)
    }

    #[test]
    fn rank_deficient_stack_holds_the_critic() {
        for critic in [
            CriticLaw::LeastSquares { period: 0.1 },
            CriticLaw::ValueIteration,
        ] {
            // Two slots for L = 3: the stack can never reach full rank.
            let (rep, w0) = run(critic.clone(), 2, 10);
            assert!(rep.diagnostics.stack_rank < 3);
            assert!(rep.diagnostics.critic_held, "{critic:?}");
            assert!(rep.diagnostics.held_updates > 0);
            // Held exactly: the critic rate is identically zero, so RK4 adds nothing.
            assert_eq!(rep.critic, w0, "{critic:?}");
        }
    }

    #[test]
    fn full_rank_stack_starts_learning() {
        for critic in [
            CriticLaw::LeastSquares { period: 0.1 },
            CriticLaw::ValueIteration,
        ] {
            // Ten off-trajectory samples in a unit box: full rank 3 from the start.
            let (rep, w0) = run(critic.clone(), 10, 10);
            assert_eq!(rep.diagnostics.stack_rank, 3);
            assert!(!rep.diagnostics.critic_held, "{critic:?}");
            assert_eq!(rep.diagnostics.held_updates, 0);
            // The warm start (identity) is not the game's value: the weights must move by
            // far more than rounding.
            let d: Real = rep.critic.iter().zip(&w0).map(|(a, b)| (a - b).abs()).sum();
            assert!(d > 1e-2, "{critic:?}: moved {d}");
        }
    }

    /// Least-squares policy iteration on the unstable scalar plant `ẋ = x + u` (`Q = R = 1`,
    /// basis `x²`, no adversary), whose Riccati equation `2p - p² + 1 = 0` has the
    /// stabilising root `1 + √2` and the non-stabilising `1 - √2`. Returns the final weight
    /// and the rejected-target count.
    fn scalar_pi(w0: Real, guard: bool) -> (Real, usize) {
        scalar_pi_with(1.0, 1.0, w0, guard)
    }

    /// [`scalar_pi`] for `ẋ = a x + u` with state cost `q x²`.
    fn scalar_pi_with(a: Real, q: Real, w0: Real, guard: bool) -> (Real, usize) {
        let sys = LinearSystem {
            a: DMatrix::from_row_slice(1, 1, &[a]),
            b: DMatrix::from_row_slice(1, 1, &[1.0]),
            d: DMatrix::zeros(1, 0),
        };
        let basis = QuadraticBasis::new(1);
        let q = QuadraticState(DMatrix::from_row_slice(1, 1, &[q]));
        let r = QuadraticInput::scalar(1, 1.0).unwrap();
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: &r,
            gamma: 5.0,
        };
        let cfg = LearnerConfig {
            critic: CriticLaw::LeastSquares { period: 0.1 },
            init: InitialWeights::WarmStart {
                w0: vec![w0],
                perturbation: 0.0,
            },
            run: RunConfig {
                step: 0.01,
                duration: 4.0,
            },
            reject_negative_targets: guard,
            ..LearnerConfig::default()
        };
        let rep = OnlineRun::new(pb, cfg, &[0.1]).unwrap().run();
        (rep.critic[0], rep.diagnostics.rejected_targets)
    }

    #[test]
    fn value_sign_guard_rejects_the_evaluation_of_a_destabilising_policy() {
        let root = 1.0 + libm::sqrt(2.0);
        // u = 0 is not stabilising: its policy evaluation 2p + 1 = 0 gives p = -1/2, and
        // policy iteration from there converges to the wrong root 1 - √2 (the greedy policy
        // u = -p x of a negative p pushes the state away).
        let (w, rejected) = scalar_pi(0.0, false);
        assert_eq!(rejected, 0);
        assert!((w - (1.0 - libm::sqrt(2.0))).abs() < 1e-3, "unguarded: {w}");
        // Guarded, every such target is rejected and the critic keeps its weight exactly.
        let (w, rejected) = scalar_pi(0.0, true);
        assert!(rejected > 30, "{rejected}");
        assert_eq!(w, 0.0);
        // From a stabilising start (u = -3x, target (1 + 9)/4 = 2.5 > 0) nothing is rejected
        // and the stabilising root is reached.
        let (w, rejected) = scalar_pi(3.0, true);
        assert_eq!(rejected, 0);
        assert!(
            (w - root).abs() < 1e-3,
            "guarded from a stabilising start: {w}"
        );
    }

    /// A two-player linear game with `k = g` (`B = D`), reporting the matched adversary
    /// when `matched` (the default `false` is always correct).
    struct MatchedLinear {
        sys: LinearSystem,
        matched: bool,
    }

    impl DynSystem for MatchedLinear {
        fn n(&self) -> usize {
            self.sys.n()
        }
        fn m(&self) -> usize {
            self.sys.m()
        }
        fn p(&self) -> usize {
            self.sys.p()
        }
        fn autonomous(&self) -> bool {
            true
        }
        fn eval(&self, x: &[Real], f: &mut [Real], g: &mut [Real], k: &mut [Real]) {
            self.sys.eval(x, f, g, k);
        }
        fn adversary_matched(&self) -> bool {
            self.matched
        }
    }

    fn matched_linear(matched: bool) -> MatchedLinear {
        let b = DMatrix::from_row_slice(3, 2, &[0.0, 1.0, 1.0, 0.0, 0.5, -1.0]);
        MatchedLinear {
            sys: LinearSystem {
                a: DMatrix::from_row_slice(3, 3, &[-1.0, 1.0, 0.0, 0.0, -2.0, 1.0, 0.3, 0.0, -1.5]),
                b: b.clone(),
                d: b,
            },
            matched,
        }
    }

    /// Least squares with exploration on (so the probe enters every stage), warm start
    /// identity-like, 3 states.
    fn explored_config() -> LearnerConfig {
        LearnerConfig {
            critic: CriticLaw::LeastSquares { period: 0.1 },
            init: InitialWeights::WarmStart {
                w0: vec![1.0, 0.0, 0.0, 1.0, 0.0, 1.0],
                perturbation: 0.1,
            },
            exploration: super::super::config::Exploration {
                amplitude: 0.2,
                terms: 3,
                freq_min: 1.0,
                freq_max: 9.0,
                until: 10.0,
            },
            ..LearnerConfig::default()
        }
    }

    /// `inputs_and_step` (the first RK4 stage shares the inputs' evaluation) gives exactly
    /// what `inputs` followed by `rk4.step` over `derivative` gives, with stack offers and
    /// least-squares updates in between, for the matched shortcut on and off.
    #[test]
    fn inputs_and_step_is_bit_identical_to_separate_calls() {
        for matched in [false, true] {
            let sys = matched_linear(matched);
            let basis = QuadraticBasis::new(3);
            let q = QuadraticState(DMatrix::identity(3, 3));
            let r = QuadraticInput::scalar(2, 1.0).unwrap();
            let pb = Problem {
                system: &sys,
                basis: &basis,
                state_cost: &q,
                input_cost: &r,
                gamma: 3.0,
            };
            let x0 = [0.4, -0.3, 0.2];
            let mut a = OnlineLearner::new(pb, explored_config()).unwrap();
            let mut b = OnlineLearner::new(pb, explored_config()).unwrap();
            let (mut ya, mut yb) = (a.initial_state(&x0).unwrap(), b.initial_state(&x0).unwrap());
            let (mut rka, mut rkb) = (Rk4::new(&ya), Rk4::new(&yb));
            let w0 = ya.as_slice()[3..].to_vec();
            let h = 0.01;
            for step in 0..60 {
                let t = step as Real * h;
                if step % 10 == 0 {
                    a.sample(t, ya.as_slice());
                    b.sample(t, yb.as_slice());
                    a.update_targets(t, ya.as_slice());
                    b.update_targets(t, yb.as_slice());
                }
                let (mut ua, mut da) = ([0.0; 2], [0.0; 2]);
                a.inputs(t, ya.as_slice(), &mut ua, &mut da);
                rka.step(
                    |tt, y: &DVector<Real>, dy: &mut DVector<Real>| {
                        a.derivative(tt, y.as_slice(), dy.as_mut_slice())
                    },
                    t,
                    &mut ya,
                    h,
                );
                let (mut ub, mut db) = ([0.0; 2], [0.0; 2]);
                b.inputs_and_step(&mut rkb, t, &mut yb, h, &mut ub, &mut db);
                assert_eq!(
                    ua.map(Real::to_bits),
                    ub.map(Real::to_bits),
                    "u at step {step}"
                );
                assert_eq!(
                    da.map(Real::to_bits),
                    db.map(Real::to_bits),
                    "d at step {step}"
                );
                let bits = |y: &DVector<Real>| y.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&ya), bits(&yb), "y after step {step}");
            }
            // The weights moved: the comparison is not between two frozen states.
            let moved: Real = ya.as_slice()[3..]
                .iter()
                .zip(&w0)
                .map(|(a, b)| (a - b).abs())
                .sum();
            assert!(moved > 1e-3, "weights moved by {moved}");
        }
    }

    /// `inputs_and_weight_step` gives exactly the inputs and weights of `inputs_and_step`
    /// and holds the state when the weight rates do not read it (least squares, greedy
    /// actors); with law (35), whose rate reads the current point, it is `inputs_and_step`.
    #[test]
    fn weight_step_matches_the_full_step_in_inputs_and_weights() {
        let sys = matched_linear(true);
        let basis = QuadraticBasis::new(3);
        let q = QuadraticState(DMatrix::identity(3, 3));
        let r = QuadraticInput::scalar(2, 1.0).unwrap();
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: &r,
            gamma: 3.0,
        };
        let gradient = LearnerConfig {
            critic: CriticLaw::Gradient,
            ..explored_config()
        };
        for (cfg, state_free) in [(explored_config(), true), (gradient, false)] {
            let x0 = [0.4, -0.3, 0.2];
            let mut a = OnlineLearner::new(pb, cfg.clone()).unwrap();
            let mut b = OnlineLearner::new(pb, cfg).unwrap();
            assert_eq!(b.weight_rates_state_free(), state_free);
            let (mut ya, mut yb) = (a.initial_state(&x0).unwrap(), b.initial_state(&x0).unwrap());
            let (mut rka, mut rkb) = (Rk4::new(&ya), Rk4::new(&yb));
            let w0 = ya.as_slice()[3..].to_vec();
            let bits = |v: &[Real]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            let h = 0.01;
            for step in 0..60 {
                let t = step as Real * h;
                // A measured state, as a controller sets it every period.
                let x = [0.4 - 0.005 * t, -0.3 + 0.002 * step as Real, 0.2];
                ya.as_mut_slice()[..3].copy_from_slice(&x);
                yb.as_mut_slice()[..3].copy_from_slice(&x);
                if step % 10 == 0 {
                    for (l, y) in [(&mut a, &ya), (&mut b, &yb)] {
                        l.sample(t, y.as_slice());
                        l.update_targets(t, y.as_slice());
                    }
                }
                let (mut ua, mut da) = ([0.0; 2], [0.0; 2]);
                a.inputs_and_step(&mut rka, t, &mut ya, h, &mut ua, &mut da);
                let (mut ub, mut db) = ([0.0; 2], [0.0; 2]);
                b.inputs_and_weight_step(&mut rkb, t, &mut yb, h, &mut ub, &mut db);
                assert_eq!(bits(&ua), bits(&ub), "u at step {step}");
                assert_eq!(bits(&da), bits(&db), "d at step {step}");
                assert_eq!(
                    bits(&ya.as_slice()[3..]),
                    bits(&yb.as_slice()[3..]),
                    "W {step}"
                );
                if state_free {
                    assert_eq!(bits(&yb.as_slice()[..3]), bits(&x), "state held");
                } else {
                    assert_eq!(bits(&ya.as_slice()[..3]), bits(&yb.as_slice()[..3]));
                }
            }
            let moved: Real = ya.as_slice()[3..]
                .iter()
                .zip(&w0)
                .map(|(a, b)| (a - b).abs())
                .sum();
            assert!(moved > 1e-3, "weights moved by {moved}");
        }
    }

    /// The matched shortcut (`kᵀ∇V` taken from `gᵀ∇V`) changes no bit of the inputs or of
    /// the learner's trajectory.
    #[test]
    fn matched_adversary_shortcut_is_exact() {
        let run = |matched: bool| {
            let sys = matched_linear(matched);
            let basis = QuadraticBasis::new(3);
            let q = QuadraticState(DMatrix::identity(3, 3));
            let r = QuadraticInput::scalar(2, 1.0).unwrap();
            let pb = Problem {
                system: &sys,
                basis: &basis,
                state_cost: &q,
                input_cost: &r,
                gamma: 3.0,
            };
            let mut l = OnlineLearner::new(pb, explored_config()).unwrap();
            let mut y = l.initial_state(&[0.4, -0.3, 0.2]).unwrap();
            let mut rk = Rk4::new(&y);
            let mut out = Vec::new();
            for step in 0..30 {
                let (mut u, mut d) = ([0.0; 2], [0.0; 2]);
                l.inputs_and_step(&mut rk, step as Real * 0.01, &mut y, 0.01, &mut u, &mut d);
                out.extend(u.iter().chain(&d).map(|v| v.to_bits()));
            }
            out.extend(y.iter().map(|v| v.to_bits()));
            out
        };
        assert_eq!(run(true), run(false));
    }

    /// A zero value is nonnegative: with no state cost and `u = 0` on a stable plant every
    /// target is exactly `V̂ = 0`, and none is rejected.
    #[test]
    fn value_sign_guard_accepts_a_zero_value() {
        let (w, rejected) = scalar_pi_with(-1.0, 0.0, 0.0, true);
        assert_eq!((w, rejected), (0.0, 0));
    }

    /// [`QuadraticInput`] without [`InputCost::quadratic_inverse`]: the stack model must
    /// then take its per-point path.
    struct OpaqueCost(QuadraticInput);

    impl crate::learner::InputCost for OpaqueCost {
        fn m(&self) -> usize {
            self.0.m()
        }
        fn greedy(&self, c: &[Real], u: &mut [Real]) {
            self.0.greedy(c, u);
        }
        fn cost(&self, u: &[Real]) -> Real {
            self.0.cost(u)
        }
    }

    /// The stack model's rates (both its quadratic form and its per-point sum) equal the
    /// re-evaluated rates of `derivative` at random weights and states, after stack
    /// changes. Same algebra, other summation order: the terms are O(1) to O(10) over 60
    /// points, so rounding stays below 1e-13 of the rate's scale; 1e-11 leaves margin and
    /// still fails on any wrong term (they are O(1)).
    #[test]
    fn stack_model_rates_equal_the_reevaluated_rates() {
        use crate::learner::InputCost;
        let sys = matched_linear(false);
        let basis = QuadraticBasis::new(3);
        let q = QuadraticState(DMatrix::identity(3, 3));
        let quad = QuadraticInput::scalar(2, 1.5).unwrap();
        let opaque = OpaqueCost(QuadraticInput::scalar(2, 1.5).unwrap());
        for (cost, quadratic) in [
            (&quad as &(dyn InputCost + Sync), true),
            (&opaque as &(dyn InputCost + Sync), false),
        ] {
            let pb = Problem {
                system: &sys,
                basis: &basis,
                state_cost: &q,
                input_cost: cost,
                gamma: 3.0,
            };
            let cfg = LearnerConfig::default();
            let mut l = OnlineLearner::new(pb, cfg).unwrap();
            let mut y = l.initial_state(&[0.4, -0.3, 0.2]).unwrap();
            assert!(l.stack_model_applies());
            let mut model = l.new_stack_model();
            assert_eq!(model.quad.is_some(), quadratic);
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let (mut d_ref, mut d_mod) = (vec![0.0; y.len()], vec![0.0; y.len()]);
            for k in 0..20 {
                for v in y.as_mut_slice().iter_mut() {
                    *v = rng.random_range(-1.0..1.0);
                }
                let t = 0.1 * k as Real;
                l.sample(t, y.as_slice());
                l.refresh_stack_model(&mut model);
                l.derivative(t, y.as_slice(), &mut d_ref);
                l.derivative_with_model(&mut model, t, y.as_slice(), &mut d_mod);
                let scale = d_ref.iter().fold(1.0, |m: Real, v| m.max(v.abs()));
                for (a, b) in d_ref.iter().zip(&d_mod) {
                    assert!(
                        (a - b).abs() <= 1e-11 * scale,
                        "{a} vs {b} (quadratic {quadratic})"
                    );
                }
                assert!(d_ref[3..].iter().any(|v| v.abs() > 1e-3), "weights move");
            }
        }
    }

    /// Dopri5 with the convergence stop ends before the horizon with `Converged`, at the
    /// weights of the RK4 run to the horizon to within the settle tolerance's reach
    /// (`1e-5` relative change over the window leaves at most about that much to go, so
    /// `1e-4` relative), and reruns bit-identically.
    #[test]
    fn adaptive_run_stops_at_convergence() {
        let sys = matched_linear(false);
        let basis = QuadraticBasis::new(3);
        let q = QuadraticState(DMatrix::identity(3, 3));
        let r = QuadraticInput::scalar(2, 1.0).unwrap();
        let pb = Problem {
            system: &sys,
            basis: &basis,
            state_cost: &q,
            input_cost: &r,
            gamma: 3.0,
        };
        let x0 = [0.4, -0.3, 0.2];
        let cfg = LearnerConfig::default();
        let reference = OnlineRun::new(pb, cfg.clone(), &x0).unwrap().run();
        assert_eq!(reference.status, RunStatus::Converged);
        let fast = || {
            OnlineRun::new(pb, cfg.clone(), &x0)
                .unwrap()
                .with_integration(Integration::adaptive())
                .unwrap()
                .with_stop(Stop::Converged)
                .run()
        };
        let a = fast();
        assert_eq!(a.status, RunStatus::Converged);
        assert!(
            a.diagnostics.t_end < cfg.run.duration - 1.0,
            "{}",
            a.diagnostics.t_end
        );
        assert!(a.diagnostics.weight_change <= cfg.criteria.settle_tol);
        let err = relative_change(&reference.critic, &a.critic);
        assert!(err < 1e-4, "{err}");
        assert_eq!(a, fast());
        // To the horizon, Dopri5 reaches the RK4 run's equilibrium to rounding.
        let full = OnlineRun::new(pb, cfg.clone(), &x0)
            .unwrap()
            .with_integration(Integration::adaptive())
            .unwrap()
            .run();
        assert!(relative_change(&reference.critic, &full.critic) < 1e-9);
        // Invalid settings are an error naming the field.
        let bad = Integration::Dopri5(Dopri5Settings::with_tolerances(-1.0, 1e-9));
        let e = OnlineRun::new(pb, cfg, &x0).unwrap().with_integration(bad);
        assert_eq!(e.err().map(|e| e.field), Some("rtol"));
    }
}
