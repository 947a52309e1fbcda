//! The online learner: the derivative of the augmented state `[x; W_c; W_u; W_d]`
//! (Algorithm 2 lines 3-7) and the stack bookkeeping (lines 8-11), split by role:
//!
//! - [`state`]: the typed split of the augmented state into its four parts;
//! - `workspace`: every scratch buffer, lent by `&mut` to the step that needs it;
//! - `critic_law`: one type per critic tuning law ([`CriticLaw`](super::CriticLaw)) behind
//!   one small trait;
//! - `stack_model`: the value-iteration flow's stack term kept between stack changes;
//! - [`run`]: [`OnlineRun`], the learner integrated to a horizon, and its report.
//!
//! [`OnlineLearner`] itself holds the game, the history stack and the probe (`Context`),
//! the critic law chosen at construction, and the workspace. The split is what the
//! borrow checker needs as much as the reader: a step borrows the state it reads, the law
//! it runs and the scratch it writes as three disjoint parts, so no buffer is ever moved
//! out of the learner and back, and a new critic law is one more type, not one more arm in
//! every match of the derivative.

use alloc::boxed::Box;
use alloc::vec;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::actor::{actor_rates, actor_sizes, greedy, policy};
use super::config::{ActorKind, InitialWeights, LearnerConfig, Replay};
use super::critic::{bellman_point, bellman_point_with_q, eval_point, state_rate};
use super::exploration::Probe;
use super::least_squares::LsCounts;
use super::linalg::FactorInfo;
use super::point_cache::PointCache;
use super::problem::{Layout, Problem};
use super::robust;
use super::stack::{Admission, HistoryStack};
use crate::check::{self, FieldError, Problem as FieldProblem};
use crate::integrate::Rk4;
use crate::math::{dot, DVector, Real};

mod critic_law;
mod footprint;
pub mod run;
mod stack_model;
pub mod state;
#[cfg(test)]
mod tests;
mod workspace;

use critic_law::{CriticTuning, Selection};
pub use footprint::{footprint, is_quadratic_form, Footprint, Sizes};
pub(crate) use run::runaway;
pub use run::{Diagnostics, DivergenceReason, Integration, OnlineRun, RunReport, RunStatus, Stop};
pub use state::{AugmentedState, AugmentedStateMut};
use workspace::Workspace;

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
/// ([`LearnerConfig::reject_negative_targets`]): far above rounding (about `L ε ≈ 2e-14` of
/// the terms), far below the O(1) negativity of the fits it exists to catch (the 78-point
/// stack's first target: `P` eigenvalues down to -12 against a largest of 10), and below the
/// smallest eigenvalue the quadrotor's hover game has relative to its largest
/// (0.0039 / 6.05 = 6.4e-4).
pub const VALUE_SIGN_TOL: Real = 1e-6;

/// What every part of the learner reads: the game, the configuration, the history stack
/// with its cache of model evaluations, and the probing signal. The critic law borrows it
/// beside the workspace.
pub(crate) struct Context<'a> {
    pub pb: Problem<'a>,
    pub cfg: LearnerConfig,
    pub lay: Layout,
    pub stack: HistoryStack,
    /// `f, g, k, Q` at the stored states, for re-evaluated replay.
    pub cache: PointCache,
    pub probe: Probe,
}

impl Context<'_> {
    /// Evaluates at `x` the inputs applied to the plant into `ws.ua`, `ws.da`: the
    /// policies, plus the probe when `t` is given, minus the robustifying terms (51)-(52),
    /// projected onto the admissible set. Leaves `f, g, k` at `x` in `ws.sc`.
    fn applied(&mut self, ws: &mut Workspace, t: Option<Real>, y: AugmentedState<'_>, x: &[Real]) {
        eval_point(&self.pb, x, &mut ws.sc);
        policy(
            self.cfg.actor,
            &self.pb,
            &self.lay,
            y,
            x,
            &mut ws.sc,
            &mut ws.ua,
            &mut ws.da,
        );
        if let Some(t) = t {
            self.probe.add(t, &mut ws.ua);
        }
        if let Some(r) = &self.cfg.robustify {
            robust::apply(r, x, &mut ws.ua, &mut ws.da);
        }
        self.pb.input_cost.make_admissible(&mut ws.ua);
    }

    /// The Bellman data of the current point `y.x` at time `t` under the applied inputs:
    /// `ρ` into `ws.sc.rho` (with `ẋ` in `ws.sc.xdot`); returns the utility `r`.
    fn applied_point(&mut self, ws: &mut Workspace, t: Real, y: AugmentedState<'_>) -> Real {
        self.applied(ws, Some(t), y, y.x);
        bellman_point(&self.pb, &self.lay, y.x, &ws.ua, &ws.da, &mut ws.sc)
    }

    /// Policy inputs (no probe, no robustifying terms) at the point `x` into `ws.ui`,
    /// `ws.di`, and its Bellman data into `ws.sp`; returns `r`.
    fn reevaluate(&self, ws: &mut Workspace, y: AugmentedState<'_>, x: &[Real]) -> Real {
        eval_point(&self.pb, x, &mut ws.sp);
        policy(
            self.cfg.actor,
            &self.pb,
            &self.lay,
            y,
            x,
            &mut ws.sp,
            &mut ws.ui,
            &mut ws.di,
        );
        bellman_point(&self.pb, &self.lay, x, &ws.ui, &ws.di, &mut ws.sp)
    }

    /// [`Self::reevaluate`] at the state stored in stack slot `i`, with its state-only data
    /// from the cache.
    fn reevaluate_stored(&mut self, ws: &mut Workspace, y: AugmentedState<'_>, i: usize) -> Real {
        let x = self.stack.x(i);
        let q = self.cache.eval(&self.pb, i, x, &mut ws.sp);
        self.cache.swap_scratch(i, &mut ws.sp.jac);
        policy(
            self.cfg.actor,
            &self.pb,
            &self.lay,
            y,
            x,
            &mut ws.sp,
            &mut ws.ui,
            &mut ws.di,
        );
        let r = bellman_point_with_q(&self.pb, &self.lay, x, &ws.ui, &ws.di, q, &mut ws.sp);
        self.cache.swap_scratch(i, &mut ws.sp.jac);
        r
    }

    /// Persistence of excitation as Theorem 1 / Algorithm 2 lines 8-11 need it: the stack's
    /// selection vectors have full rank `L` (the rank condition) and the stack matrix is
    /// not numerically singular (condition at most [`MAX_STACK_CONDITION`]). Only then is
    /// the critic identifiable from the stack.
    fn persistently_exciting(&self) -> bool {
        let st = &self.stack;
        st.rank() == self.lay.l && st.condition_at_most(MAX_STACK_CONDITION)
    }
}

/// The online zero-sum-game learner for one problem and configuration.
///
/// All buffers are sized in [`OnlineLearner::new`]; [`OnlineLearner::derivative`],
/// [`OnlineLearner::sample`] and [`OnlineLearner::update_targets`] never allocate.
pub struct OnlineLearner<'a> {
    cx: Context<'a>,
    /// The critic tuning law of `cfg.critic`.
    critic: Box<dyn CriticTuning>,
    ws: Workspace,
    rng: ChaCha8Rng,
    stack_changed: bool,
}

impl<'a> OnlineLearner<'a> {
    /// Validates the problem and configuration and sizes every buffer.
    pub fn new(pb: Problem<'a>, cfg: LearnerConfig) -> Result<Self, FieldError> {
        pb.validate()?;
        cfg.validate()?;
        let (n, m, p, l) = (pb.system.n(), pb.system.m(), pb.system.p(), pb.basis.len());
        if let InitialWeights::WarmStart { w0, .. } = &cfg.init {
            check::dimension("init.warm_start.w0", w0.len(), l)?;
        }
        if let Some(o) = &cfg.stack.off_trajectory {
            if o.half_width.len() != 1 && o.half_width.len() != n {
                return Err(FieldError::new(
                    "stack.off_trajectory.half_width",
                    FieldProblem::Invalid(
                        alloc::format!(
                            "has {} entries, expected 1 (every state) or {n} (one per state)",
                            o.half_width.len()
                        )
                        .into(),
                    ),
                ));
            }
        }
        let (nu, nd) = actor_sizes(cfg.actor, n, m, p, l);
        let lay = Layout { n, m, p, l, nu, nd };
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let probe = Probe::new(&cfg.exploration, m, &mut rng);
        let cap = footprint::stack_capacity(&cfg, l);
        let mut cx = Context {
            stack: HistoryStack::new(n, l, cap, cfg.stack.rank_tol)
                .with_rules(cfg.stack.fill_after_full_rank, cfg.stack.replace_when_full),
            cache: PointCache::new(
                if cfg.replay == Replay::Reevaluated {
                    cap
                } else {
                    0
                },
                n,
                m,
                p,
                pb.system.autonomous(),
                if footprint::caches_features(&cfg, footprint::is_quadratic_form(pb.basis)) {
                    l
                } else {
                    0
                },
                footprint::kept_basis_scratch(
                    pb.basis.scratch_keeps_pass(),
                    pb.basis.kept_scratch_len(),
                ),
            ),
            probe,
            pb,
            cfg,
            lay,
        };
        cx.cache.mark_scratches(cx.pb.basis);
        Ok(Self {
            critic: critic_law::build(&cx, cap),
            ws: Workspace::new(&lay, cap, pb.basis.kept_scratch_len()),
            rng,
            stack_changed: true,
            cx,
        })
    }

    /// Layout of the augmented state.
    pub fn layout(&self) -> Layout {
        self.cx.lay
    }

    /// The configuration in use.
    pub fn config(&self) -> &LearnerConfig {
        &self.cx.cfg
    }

    /// The problem learned.
    pub fn problem(&self) -> &Problem<'a> {
        &self.cx.pb
    }

    /// The history stack.
    pub fn stack(&self) -> &HistoryStack {
        &self.cx.stack
    }

    /// Draws the initial weights (seeded), offers the off-trajectory samples to the stack
    /// and returns the augmented initial state `[x0; W_c; W_u; W_d]`.
    pub fn initial_state(&mut self, x0: &[Real]) -> Result<DVector<Real>, FieldError> {
        let lay = self.cx.lay;
        check::dimension("x0", x0.len(), lay.n)?;
        check::finite_all("x0", x0)?;
        let mut y = DVector::zeros(lay.len());
        let s = lay.split_mut(y.as_mut_slice());
        s.x.copy_from_slice(x0);
        match self.cx.cfg.init.clone() {
            InitialWeights::Uniform01 => {
                for v in
                    s.wc.iter_mut()
                        .chain(s.wu.iter_mut())
                        .chain(s.wd.iter_mut())
                {
                    *v = self.rng.random_range(0.0..1.0);
                }
            }
            InitialWeights::WarmStart { w0, perturbation } => {
                for (wc, w) in s.wc.iter_mut().zip(&w0) {
                    let e: Real = self.rng.random_range(-1.0..1.0);
                    *wc = w * (1.0 + perturbation * e);
                }
                self.warm_actors(y.as_mut_slice());
            }
        }
        self.cx.stack.clear();
        self.cx.cache.clear();
        self.critic.restart();
        self.stack_changed = true;
        if let Some(o) = self.cx.cfg.stack.off_trajectory.clone() {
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
        self.update_targets(0.0, y.as_slice());
        Ok(y)
    }

    /// Actors implied by the critic part of `y`: the same weights for gradient-structured
    /// actors; for the paper's linear actors the Jacobian at the origin of the greedy pair
    /// (20)-(21) (exact for linear systems with a quadratic critic), by central differences.
    fn warm_actors(&mut self, y: &mut [Real]) {
        let lay = self.cx.lay;
        let n = lay.n;
        let s = lay.split_mut(y);
        match self.cx.cfg.actor {
            ActorKind::Greedy => {}
            ActorKind::GradientStructured => {
                s.wu.copy_from_slice(&s.wc[..lay.nu]);
                s.wd.copy_from_slice(&s.wc[..lay.nd]);
            }
            ActorKind::Paper => {
                let wc: &[Real] = s.wc;
                let sp = &mut self.ws.sp;
                let step = 1e-4;
                let mut x = vec![0.0; n];
                let (mut up, mut dp) = (vec![0.0; lay.m], vec![0.0; lay.p]);
                let (mut um, mut dm) = (vec![0.0; lay.m], vec![0.0; lay.p]);
                for i in 0..n {
                    x.iter_mut().for_each(|v| *v = 0.0);
                    x[i] = step;
                    eval_point(&self.cx.pb, &x, sp);
                    greedy(&self.cx.pb, &lay, &x, sp, wc, wc, &mut up, &mut dp);
                    x[i] = -step;
                    eval_point(&self.cx.pb, &x, sp);
                    greedy(&self.cx.pb, &lay, &x, sp, wc, wc, &mut um, &mut dm);
                    for a in 0..lay.m {
                        s.wu[a * n + i] = (up[a] - um[a]) / (2.0 * step);
                    }
                    for b in 0..lay.p {
                        s.wd[b * n + i] = (dp[b] - dm[b]) / (2.0 * step);
                    }
                }
            }
        }
    }

    /// The inputs `(u, d)` applied at time `t` in augmented state `y` (policy + probe -
    /// robustifying terms): what a closed-loop simulation feeds the plant.
    pub fn inputs(&mut self, t: Real, y: &[Real], u: &mut [Real], d: &mut [Real]) {
        let s = self.cx.lay.split(y);
        self.cx.applied(&mut self.ws, Some(t), s, s.x);
        u[..self.cx.lay.m].copy_from_slice(&self.ws.ua);
        d[..self.cx.lay.p].copy_from_slice(&self.ws.da);
    }

    /// Offers a point to the stack. `t = Some(..)` with recorded replay: the current point
    /// with the applied inputs; otherwise the point with the policy inputs.
    fn offer(&mut self, t: Option<Real>, y: &[Real], x: &[Real]) -> Admission {
        let (cx, ws) = (&mut self.cx, &mut self.ws);
        let s = cx.lay.split(y);
        // Re-evaluated replay stores states only; its data are always the policy's.
        let (r, pt) = match t {
            Some(t) if cx.cfg.replay == Replay::Recorded => {
                cx.applied(ws, Some(t), s, x);
                let r = bellman_point(&cx.pb, &cx.lay, x, &ws.ua, &ws.da, &mut ws.sc);
                (r, &mut ws.sc)
            }
            _ => (cx.reevaluate(ws, s, x), &mut ws.sp),
        };
        // Selection vector: φ(x) for value iteration, else the normalised regressor.
        match self.critic.selection() {
            Selection::Features => cx.pb.basis.eval(x, &mut pt.phi),
            Selection::NormalisedRegressor => {
                let norm = 1.0 + dot(&pt.rho, &pt.rho);
                for (ph, rh) in pt.phi.iter_mut().zip(&pt.rho) {
                    *ph = rh / norm;
                }
            }
        }
        let adm = cx.stack.offer(x, &pt.rho, r, &pt.phi);
        if adm != Admission::Rejected {
            self.stack_changed = true;
        }
        adm
    }

    /// Offers the current point (Algorithm 2 lines 8-11); call every stack period.
    pub fn sample(&mut self, t: Real, y: &[Real]) -> Admission {
        let x = self.cx.lay.split(y).x;
        let adm = self.offer(Some(t), y, x);
        self.refresh_stack_data();
        adm
    }

    /// Recomputes what depends only on the stored data after the stack changed (the
    /// critic law's sums, factorisations and stack model).
    fn refresh_stack_data(&mut self) {
        if !self.stack_changed {
            return;
        }
        self.stack_changed = false;
        self.critic.stack_changed(&mut self.cx, &mut self.ws);
    }

    /// Persistence of excitation of the history stack (Theorem 1's rank condition, Algorithm 2
    /// lines 8-11): its selection vectors have rank `L` and the stack matrix's condition is
    /// at most [`MAX_STACK_CONDITION`]. The least-squares and value-iteration critics hold
    /// their weights while it fails ([`Self::critic_held`]).
    pub fn persistently_exciting(&self) -> bool {
        self.cx.persistently_exciting()
    }

    /// True while the least-squares / value-iteration critic holds its weights because the
    /// stack is not persistently exciting (rank below `L` or condition above
    /// [`MAX_STACK_CONDITION`]): below full rank the least-squares target is an arbitrary
    /// minimum-norm fit and the greedy actors would follow it. A warm start thus keeps its
    /// stabilising initial policy until the stack has `L` independent regressors. Always
    /// false for the gradient law (35), which stays as printed.
    pub fn critic_held(&self) -> bool {
        self.critic.status().held
    }

    /// Number of least-squares target updates (or, for value iteration, stack changes)
    /// at which the critic was held ([`OnlineLearner::critic_held`]).
    pub fn held_updates(&self) -> usize {
        self.critic.status().held_updates
    }

    /// Recomputes the least-squares target `W_ls` of [`CriticLaw::LeastSquares`] (policy
    /// evaluation by least squares) from the stack and the current point at time `t` (eq. 34's
    /// two terms); call
    /// every target period (no-op for other laws).
    ///
    /// The weighted fit `min Σ w (ρᵀW + r)²` is solved by
    /// [`SequentialLeastSquares`](super::least_squares::SequentialLeastSquares): conjugate
    /// gradients on its normal equations, preconditioned by the equilibrated Cholesky
    /// factor of the last Gram `Σ w ρρᵀ` that was formed, and started from the last target;
    /// the Gram is formed and factored afresh (with the ridge safeguard of
    /// [`SpdSolver`](super::linalg::SpdSolver)) once a solve costs more than the average
    /// since the last factorisation, or when the steps run out before
    /// [`PCG_REL_TOL`](super::least_squares::PCG_REL_TOL). A target whose value is negative
    /// somewhere is rejected when [`LearnerConfig::reject_negative_targets`] (the
    /// value-sign guard, tolerance [`VALUE_SIGN_TOL`]).
    ///
    /// [`CriticLaw::LeastSquares`]: super::CriticLaw::LeastSquares
    pub fn update_targets(&mut self, t: Real, y: &[Real]) {
        self.update_targets_gated(t, y, true);
    }

    /// [`update_targets`](Self::update_targets) with the current point in the fit only when
    /// `with_current`: a caller that gates the stack's samples to a region where the basis
    /// is accurate ([`LearnerDriver::schedule`](crate::learner::LearnerDriver::schedule)'s
    /// `offer`) gates the current point the same way. Outside that region one Bellman row
    /// at a far state can decide the directions that the stack excites only weakly, as the
    /// network features of [`QuadraticNetworkBasis`](crate::basis::QuadraticNetworkBasis)
    /// are near the reference (where they are almost quadratic forms); the fit is then the
    /// stack's alone.
    pub fn update_targets_gated(&mut self, t: Real, y: &[Real], with_current: bool) {
        let s = self.cx.lay.split(y);
        self.critic
            .update_target(&mut self.cx, &mut self.ws, t, s, with_current);
    }

    /// How the least-squares targets so far were solved: by a fresh factorisation or by
    /// conjugate gradients on the last one.
    pub fn ls_counts(&self) -> LsCounts {
        self.critic.ls_counts()
    }

    /// Least-squares targets computed so far (since [`Self::initial_state`]), the held and
    /// rejected ones included: the denominator of [`Self::held_updates`] and
    /// [`Self::rejected_targets`] for the least-squares law.
    pub fn targets(&self) -> usize {
        self.critic.status().targets
    }

    /// Least-squares targets rejected so far by the value-sign guard
    /// ([`LearnerConfig::reject_negative_targets`]): the critic kept its weights instead.
    pub fn rejected_targets(&self) -> usize {
        self.critic.status().rejected_targets
    }

    /// The last least-squares target was rejected by the value-sign guard.
    pub fn target_rejected(&self) -> bool {
        self.critic.status().target_rejected
    }

    /// Seconds between two least-squares targets ([`Self::update_targets`]); `None` for
    /// the laws without targets.
    pub fn target_period(&self) -> Option<Real> {
        self.critic.target_period()
    }

    /// The least-squares target `W_ls` currently in force (empty for the other laws).
    pub fn ls_target(&self) -> &[Real] {
        self.critic.target()
    }

    /// Writes `dy = d/dt [x; W_c; W_u; W_d]` at time `t` (plant eq. 13 under the applied
    /// inputs, critic law, actor laws (41)/(47) or their substitutes).
    pub fn derivative(&mut self, t: Real, y: &[Real], dy: &mut [Real]) {
        let s = self.cx.lay.split(y);
        self.cx.applied(&mut self.ws, Some(t), s, s.x);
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
        !self.critic.reads_state() && self.cx.cfg.actor != ActorKind::Paper
    }

    /// The applied inputs at `(t, y)` into `u`, `d` and one RK4 step of the weights from `t`
    /// to `t + h`, for a controller that measures the state every period and overwrites
    /// `y`'s state part before the next call.
    ///
    /// When the weight rates do not read the state ([`Self::weight_rates_state_free`], the
    /// least-squares default) the state part is held (`ẋ = 0`) and only the weight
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
        let lay = self.cx.lay;
        rk4.step(
            |_, yy: &DVector<Real>, dy: &mut DVector<Real>| {
                let rates = lay.split_mut(dy.as_mut_slice());
                rates.x.fill(0.0);
                self.weight_rates(yy.as_slice(), Real::NAN, rates);
            },
            t,
            y,
            h,
        );
    }

    /// [`Self::derivative`] at `y` once [`Context::applied`] has evaluated `f, g, k` (into
    /// `ws.sc`) and the applied inputs (into `ws.ua`, `ws.da`) at `y`'s state.
    fn rates_at_applied(&mut self, y: &[Real], dy: &mut [Real]) {
        let (cx, ws) = (&self.cx, &mut self.ws);
        let x = cx.lay.split(y).x;
        // The current point's regressor and utility enter only law (35) with recorded
        // replay; the other critic laws read stored targets or re-evaluate under the policy,
        // so they need the state rate alone (eq. 13), not `ρ = ∇φ ẋ` and `r`.
        let r = if self.critic.uses_applied_point() {
            bellman_point(&cx.pb, &cx.lay, x, &ws.ua, &ws.da, &mut ws.sc)
        } else {
            state_rate(&cx.lay, &ws.ua, &ws.da, &mut ws.sc);
            Real::NAN
        };
        let rates = cx.lay.split_mut(dy);
        rates.x.copy_from_slice(&ws.sc.xdot);
        self.weight_rates(y, r, rates);
    }

    /// The weight part of [`Self::derivative`] (critic law, actor laws) into `dy`'s weight
    /// parts, given the current point's utility `r` (read only by law (35) with recorded
    /// replay, which also needs `ρ` in `ws.sc`; the paper's actors need `g, k` at `y`'s
    /// state in `ws.sc`).
    fn weight_rates(&mut self, y: &[Real], r: Real, dy: AugmentedStateMut<'_>) {
        let s = self.cx.lay.split(y);
        self.critic
            .critic_rate(&mut self.cx, &mut self.ws, s, r, dy.wc);
        let (cx, ws) = (&self.cx, &mut self.ws);
        actor_rates(
            cx.cfg.actor,
            cx.cfg.alpha_uo,
            cx.cfg.alpha_ua,
            &cx.pb,
            &cx.lay,
            s,
            &mut ws.sc,
            (&mut ws.ui, &mut ws.di),
            dy,
        );
    }

    /// True when the critic law keeps a stack model and [`Self::derivative_with_model`]
    /// applies: the value-iteration flow over a re-evaluated stack with greedy actors (the
    /// default), on an [`autonomous`](crate::system::DynSystem::autonomous) system.
    pub(crate) fn has_stack_model(&self) -> bool {
        self.critic.has_stack_model()
    }

    /// [`OnlineLearner::derivative`] with the value-iteration rate read from the law's
    /// stack model (the same rates up to rounding; [`Self::has_stack_model`] must hold).
    pub(crate) fn derivative_with_model(&mut self, t: Real, y: &[Real], dy: &mut [Real]) {
        let s = self.cx.lay.split(y);
        let ws = &mut self.ws;
        self.cx.applied(ws, Some(t), s, s.x);
        state_rate(&self.cx.lay, &ws.ua, &ws.da, &mut ws.sc);
        let rates = self.cx.lay.split_mut(dy);
        rates.x.copy_from_slice(&ws.sc.xdot);
        self.critic
            .modelled_critic_rate(&mut self.cx, ws, s.wc, rates.wc);
    }

    /// The critic's value `V̂(x) = W_cᵀφ(x)` at the state of `y`, through the scratch of the
    /// applied inputs: a basis that keeps its pass there leaves it for the greedy pair at the
    /// same state ([`Self::inputs`] next), so that logging the value costs no second pass.
    /// The same bits as `φ(x)ᵀW_c` by [`Basis::eval`](crate::basis::Basis::eval).
    pub fn critic_value(&mut self, y: &[Real]) -> Real {
        let s = self.cx.lay.split(y);
        let sc = &mut self.ws.sc;
        self.cx.pb.basis.eval_reusing(s.x, &mut sc.phi, &mut sc.jac);
        s.wc.iter().zip(&sc.phi).map(|(a, b)| a * b).sum()
    }

    /// RMS over the stack of the normalised Bellman residual `e_H / (1 + ρᵀρ)` of the greedy
    /// pair (20)-(21) of the critic in `y` (eq. 22 evaluated model-based), i.e. of the HJI
    /// equation's residual: zero exactly at a saddle-point critic that the basis represents.
    pub fn hji_residual(&mut self, y: &[Real]) -> Real {
        let (cx, ws) = (&mut self.cx, &mut self.ws);
        let k = cx.stack.len();
        if k == 0 {
            return Real::NAN;
        }
        let wc = cx.lay.split(y).wc;
        let mut s = 0.0;
        for i in 0..k {
            let x = cx.stack.x(i);
            let q = cx.cache.eval(&cx.pb, i, x, &mut ws.sp);
            cx.cache.swap_scratch(i, &mut ws.sp.jac);
            greedy(
                &cx.pb, &cx.lay, x, &mut ws.sp, wc, wc, &mut ws.ui, &mut ws.di,
            );
            let r = bellman_point_with_q(&cx.pb, &cx.lay, x, &ws.ui, &ws.di, q, &mut ws.sp);
            cx.cache.swap_scratch(i, &mut ws.sp.jac);
            let e = dot(&ws.sp.rho, wc) + r;
            let nr = 1.0 + dot(&ws.sp.rho, &ws.sp.rho);
            s += (e / nr) * (e / nr);
        }
        libm::sqrt(s / k as Real)
    }

    /// Ridge used by the last least-squares / value-iteration factorisation.
    pub fn factor_info(&self) -> FactorInfo {
        self.critic.status().factor
    }
}
