//! The critic tuning laws of [`CriticLaw`], one type each behind [`CriticTuning`].
//!
//! A law is the rate `Ẇ_c` of the critic weights on the Bellman residuals
//! `e_i = ρ_iᵀW_c + r_i` (eq. 31) of the current point and the history stack (eq. 34),
//! plus whatever the law keeps between stack changes or target updates. Each law reads
//! its replay mode (recorded or re-evaluated data) itself, so the choice between the
//! laws is made once, when the learner is built, and never as a match over law x replay
//! in the derivative. As in argmin's `Solver`, the trait has one required method
//! ([`CriticTuning::critic_rate`]); everything else has a default that fits a law without
//! targets or holds (the gradient law (35)).

use alloc::boxed::Box;
use alloc::vec;
use alloc::vec::Vec;

use super::super::config::{ActorKind, CriticLaw, InitialWeights, LearnerConfig, Replay};
use super::super::critic::{weight, StackSums};
use super::super::least_squares::{LsCounts, LsSolve, SequentialLeastSquares};
use super::super::linalg::{cholesky_in_place, FactorInfo, SpdSolver};
use super::stack_model::StackModel;
use super::state::AugmentedState;
use super::workspace::Workspace;
use super::{Context, RIDGE_REL, VALUE_SIGN_TOL};
use crate::math::{dot, Real};

/// What the learner stores for the stack admission test: `ψ_i` of the stack matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Selection {
    /// The normalised regressor `ρ / (1 + ρᵀρ)` (eq. 34's data, Theorem 1's rank condition).
    NormalisedRegressor,
    /// The features `φ(x)`: the value-iteration flow's Galerkin projection is onto them.
    Features,
}

/// The hold and target counts of a law that can hold its weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CriticStatus {
    /// The weights are held: the stack does not identify the critic.
    pub held: bool,
    /// Updates at which the critic was held.
    pub held_updates: usize,
    /// Least-squares targets computed (held and rejected ones included).
    pub targets: usize,
    /// Least-squares targets rejected by the value-sign guard.
    pub rejected_targets: usize,
    /// The last least-squares target was rejected.
    pub target_rejected: bool,
    /// The last factorisation's ridge.
    pub factor: FactorInfo,
}

impl Default for CriticStatus {
    fn default() -> Self {
        Self {
            held: false,
            held_updates: 0,
            targets: 0,
            rejected_targets: 0,
            target_rejected: false,
            factor: FactorInfo {
                ridge: 0.0,
                null_columns: 0,
            },
        }
    }
}

impl CriticStatus {
    /// The status at the start of a run: held until the stack is persistently exciting, no
    /// counts; the last factorisation's ridge is kept.
    fn restarted(&self) -> Self {
        Self {
            held: true,
            factor: self.factor,
            ..Self::default()
        }
    }
}

/// A critic tuning law: the critic weight rate `Ẇ_c`, with the hooks of Algorithm 2's
/// schedule that a law may need.
pub(crate) trait CriticTuning: Send + Sync {
    /// Writes `Ẇ_c` into `dwc` at the augmented state `y`. `r` is the current point's
    /// utility under the applied inputs (with its regressor in `ws.sc.rho`) when
    /// [`uses_applied_point`](Self::uses_applied_point), else NaN; the law may use any
    /// workspace buffer except `ws.sc`'s `f, g, k` (the actors read them afterwards).
    fn critic_rate(
        &mut self,
        cx: &mut Context<'_>,
        ws: &mut Workspace,
        y: AugmentedState<'_>,
        r: Real,
        dwc: &mut [Real],
    );

    /// True when [`critic_rate`](Self::critic_rate) reads the current point's regressor and
    /// utility under the applied inputs (so the derivative must form them).
    fn uses_applied_point(&self) -> bool {
        false
    }

    /// True when the rate reads the current state `x` at all (a measured-state step must
    /// then predict it).
    fn reads_state(&self) -> bool {
        false
    }

    /// What the stack stores as selection vector.
    fn selection(&self) -> Selection {
        Selection::NormalisedRegressor
    }

    /// Forgets targets, holds and counts (a new run from the initial state).
    fn restart(&mut self) {}

    /// The stack's stored data changed: rebuild what depends on them only.
    fn stack_changed(&mut self, _cx: &mut Context<'_>, _ws: &mut Workspace) {}

    /// Seconds between two target updates, for a law that has targets.
    fn target_period(&self) -> Option<Real> {
        None
    }

    /// Recomputes the law's target at time `t` (Algorithm 2's policy evaluation), with the
    /// current point among its rows when `with_current`.
    fn update_target(
        &mut self,
        _cx: &mut Context<'_>,
        _ws: &mut Workspace,
        _t: Real,
        _y: AugmentedState<'_>,
        _with_current: bool,
    ) {
    }

    /// Holds and counts.
    fn status(&self) -> CriticStatus {
        CriticStatus::default()
    }

    /// The least-squares target in force (empty for a law without one).
    fn target(&self) -> &[Real] {
        &[]
    }

    /// How the least-squares targets were solved.
    fn ls_counts(&self) -> LsCounts {
        LsCounts::default()
    }

    /// True when the law keeps a [`StackModel`] and
    /// [`modelled_critic_rate`](Self::modelled_critic_rate) gives its rate from it.
    fn has_stack_model(&self) -> bool {
        false
    }

    /// [`critic_rate`](Self::critic_rate) from the law's [`StackModel`] (the same rate up to
    /// rounding); only called when [`has_stack_model`](Self::has_stack_model).
    fn modelled_critic_rate(
        &mut self,
        _cx: &mut Context<'_>,
        _ws: &mut Workspace,
        _wc: &[Real],
        _dwc: &mut [Real],
    ) {
        unreachable!("modelled_critic_rate without a stack model")
    }
}

/// The law of `cfg.critic`, sized for a stack of `cap` points.
pub(crate) fn build(cx: &Context<'_>, cap: usize) -> Box<dyn CriticTuning> {
    let cfg: &LearnerConfig = &cx.cfg;
    let l = cx.lay.l;
    match cfg.critic {
        CriticLaw::Gradient => Box::new(GradientLaw {
            alpha: cfg.alpha,
            replay: cfg.replay,
            sums: StackSums::new(l),
        }),
        CriticLaw::LeastSquares { period } => Box::new(LeastSquaresLaw {
            alpha: cfg.alpha,
            replay: cfg.replay,
            period,
            reject_negative: cfg.reject_negative_targets,
            far_field: cfg.value_sign_far_field,
            ls: SequentialLeastSquares::new(l, cap + 1, RIDGE_REL).with_tikhonov(cfg.prior_weight),
            prior: match &cfg.init {
                InitialWeights::WarmStart { w0, .. } if cfg.prior_weight > 0.0 => w0.clone(),
                _ => Vec::new(),
            },
            w_ls: vec![0.0; l],
            status: CriticStatus::default().restarted(),
        }),
        CriticLaw::ValueIteration => {
            // The stack model keeps ∇φ f, ∇φ g, ∇φ k at each stored state: valid for greedy
            // actors over a re-evaluated stack on an autonomous system (a tracking error
            // about a moving reference changes them between updates).
            let model = (cfg.replay == Replay::Reevaluated
                && cfg.actor == ActorKind::Greedy
                && cx.pb.system.autonomous())
            .then(|| StackModel::new(&cx.pb, &cx.lay, cap));
            Box::new(ValueIterationFlow {
                alpha: cfg.alpha,
                replay: cfg.replay,
                solver: SpdSolver::new(l, RIDGE_REL),
                model,
                status: CriticStatus {
                    held: true,
                    ..CriticStatus::default()
                },
            })
        }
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

/// The paper's normalised gradient law (35):
/// `Ẇ_c = -α Σ ρ_i (ρ_iᵀW_c + r_i) / (1 + ρ_iᵀρ_i)²` over the current point and the stack.
/// Recorded replay reads the stack through its sums (one mat-vec); re-evaluated replay
/// recomputes every stored point's data under the current policies, and the current point's
/// too (the probe would otherwise bias its Bellman equation).
struct GradientLaw {
    alpha: Real,
    replay: Replay,
    /// `Σ w ρρᵀ`, `Σ w ρ r` of the recorded stack.
    sums: StackSums,
}

impl CriticTuning for GradientLaw {
    fn critic_rate(
        &mut self,
        cx: &mut Context<'_>,
        ws: &mut Workspace,
        y: AugmentedState<'_>,
        r: Real,
        dwc: &mut [Real],
    ) {
        let (alpha, wc) = (self.alpha, y.wc);
        match self.replay {
            Replay::Recorded => {
                self.sums.gradient_rate(alpha, wc, dwc);
                add_gradient_term(alpha, &ws.sc.rho, wc, r, dwc);
            }
            Replay::Reevaluated => {
                dwc.iter_mut().for_each(|v| *v = 0.0);
                for i in 0..cx.stack.len() {
                    let ri = cx.reevaluate_stored(ws, y, i);
                    add_gradient_term(alpha, &ws.sp.rho, wc, ri, dwc);
                }
                let rp = cx.reevaluate(ws, y, y.x);
                add_gradient_term(alpha, &ws.sp.rho, wc, rp, dwc);
            }
        }
    }

    fn uses_applied_point(&self) -> bool {
        self.replay == Replay::Recorded
    }

    fn reads_state(&self) -> bool {
        true
    }

    fn stack_changed(&mut self, cx: &mut Context<'_>, _ws: &mut Workspace) {
        if self.replay == Replay::Recorded {
            let st = &cx.stack;
            self.sums
                .rebuild((0..st.len()).map(|i| (st.rho(i), st.r(i))));
        }
    }
}

/// Least squares relaxed as `Ẇ_c = α (W_ls - W_c)`, `W_ls` the weighted fit
/// `min Σ (ρ_iᵀW + r_i)² / (1 + ρ_iᵀρ_i)²` recomputed every period: with re-evaluated
/// replay and greedy actors, a damped continuous policy iteration (policy evaluation by
/// least squares, the greedy pair as policy improvement).
struct LeastSquaresLaw {
    alpha: Real,
    replay: Replay,
    period: Real,
    reject_negative: bool,
    /// [`LearnerConfig::value_sign_far_field`].
    far_field: bool,
    /// The target's solver (lagged-preconditioned conjugate gradients).
    ls: SequentialLeastSquares,
    /// The target `W_ls` in force.
    w_ls: Vec<Real>,
    /// The prior `w0` of [`LearnerConfig::prior_weight`](crate::learner::LearnerConfig)
    /// (empty without one): the solver fits `W - w0` with its Tikhonov weight.
    prior: Vec<Real>,
    status: CriticStatus,
}

impl CriticTuning for LeastSquaresLaw {
    fn critic_rate(
        &mut self,
        _cx: &mut Context<'_>,
        _ws: &mut Workspace,
        y: AugmentedState<'_>,
        _r: Real,
        dwc: &mut [Real],
    ) {
        if self.status.held {
            dwc.fill(0.0);
            return;
        }
        for ((d, target), w) in dwc.iter_mut().zip(&self.w_ls).zip(y.wc) {
            *d = self.alpha * (target - w);
        }
    }

    fn restart(&mut self) {
        self.ls.reset();
        self.status = self.status.restarted();
    }

    fn target_period(&self) -> Option<Real> {
        Some(self.period)
    }

    /// The weighted fit over the stack and, when `with_current`, the current point
    /// ([`OnlineLearner::update_targets_gated`](super::OnlineLearner::update_targets_gated)).
    fn update_target(
        &mut self,
        cx: &mut Context<'_>,
        ws: &mut Workspace,
        t: Real,
        y: AugmentedState<'_>,
        with_current: bool,
    ) {
        let l = cx.lay.l;
        self.status.targets += 1;
        self.status.held = !cx.persistently_exciting();
        if self.status.held {
            // Not identifiable: hold the current weights (the relaxation flow is then zero).
            self.w_ls.copy_from_slice(y.wc);
            self.status.held_updates += 1;
            self.status.target_rejected = false;
            return;
        }
        let k = cx.stack.len();
        for i in 0..k {
            let (sw, r) = match self.replay {
                Replay::Recorded => {
                    ws.sp.rho.copy_from_slice(cx.stack.rho(i));
                    (libm::sqrt(weight(&ws.sp.rho)), cx.stack.r(i))
                }
                Replay::Reevaluated => {
                    let r = cx.reevaluate_stored(ws, y, i);
                    (libm::sqrt(weight(&ws.sp.rho)), r)
                }
            };
            for (o, rho) in ws.rows[i * l..(i + 1) * l].iter_mut().zip(&ws.sp.rho) {
                *o = sw * rho;
            }
            ws.rhs[i] = -sw * r;
        }
        // The current point (eq. 34's first term): with the inputs actually applied for
        // recorded replay; under the policy for re-evaluated replay, whose Bellman equation
        // the probe would otherwise bias.
        if !with_current {
            self.solve_target(cx, ws, y, k);
            return;
        }
        let r = match self.replay {
            Replay::Recorded => cx.applied_point(ws, t, y),
            Replay::Reevaluated => {
                let r = cx.reevaluate(ws, y, y.x);
                ws.sc.rho.copy_from_slice(&ws.sp.rho);
                r
            }
        };
        let sw = libm::sqrt(weight(&ws.sc.rho));
        for (o, rho) in ws.rows[k * l..(k + 1) * l].iter_mut().zip(&ws.sc.rho) {
            *o = sw * rho;
        }
        ws.rhs[k] = -sw * r;
        self.solve_target(cx, ws, y, k + 1);
    }

    fn status(&self) -> CriticStatus {
        self.status
    }

    fn target(&self) -> &[Real] {
        &self.w_ls
    }

    fn ls_counts(&self) -> LsCounts {
        self.ls.counts()
    }
}

impl LeastSquaresLaw {
    /// Solves the fit over the first `rows` rows of `ws.rows` and applies the value-sign
    /// guard to it.
    ///
    /// With a prior `w0` the unknown is `δ = W − w0`: the right-hand side becomes
    /// `y − Φ w0`, the solver's Tikhonov term `λ|δ|²` is `λ|W − w0|²`, and `W = w0 + δ`.
    /// The conjugate gradients' warm start stays in `δ`, consistently, since `w0` is fixed.
    fn solve_target(
        &mut self,
        cx: &mut Context<'_>,
        ws: &mut Workspace,
        y: AugmentedState<'_>,
        rows: usize,
    ) {
        let l = self.w_ls.len();
        if !self.prior.is_empty() {
            for (row, b) in ws.rows[..rows * l].chunks_exact(l).zip(&mut ws.rhs[..rows]) {
                *b -= dot(row, &self.prior);
            }
        }
        if let LsSolve::Factored(info) = self.ls.solve(&ws.rows, rows, &ws.rhs, &mut self.w_ls) {
            self.status.factor = info;
        }
        for (w, p) in self.w_ls.iter_mut().zip(&self.prior) {
            *w += p;
        }
        self.status.target_rejected =
            self.reject_negative && !value_is_nonnegative(cx, ws, &self.w_ls, y.x, self.far_field);
        if self.status.target_rejected {
            self.w_ls.copy_from_slice(y.wc);
            self.status.rejected_targets += 1;
        }
    }
}

/// The value-sign guard on a least-squares target `w`: `V̂ = φᵀw` must be nonnegative. For
/// a quadratic basis ([`Basis::quadratic_form`](crate::basis::Basis::quadratic_form)) that is checked everywhere, as `P + δ I`
/// positive definite (Cholesky) with `δ` = [`VALUE_SIGN_TOL`] times the largest `|P_ij|`
/// (`P = 0` passes); for other bases at every stack point and the current state `x`, as
/// `φ(x)ᵀw >= -`[`VALUE_SIGN_TOL`]` Σ |φ_j w_j|`, and, when the basis knows the quadratic
/// form that dominates far out ([`Basis::leading_quadratic_form`](crate::basis::Basis::leading_quadratic_form)) and `far_field`
/// ([`LearnerConfig::value_sign_far_field`]), with that form semidefinite by the same
/// Cholesky test (a necessary condition: `V̂ → -∞` along a direction where it is negative).
///
/// With `Q, R >= 0` the game's value is nonnegative wherever it exists (the operator's
/// best reply to `d = 0` already costs `>= 0`, and the adversary can only raise it), so a
/// negative fit is not a value function: the policy evaluation of a non-stabilising policy
/// (its Lyapunov solution is indefinite), or an ill-posed fit (an exactly determined stack
/// fits the basis's model error, DESIGN.md §4). The greedy actors of such a fit diverge;
/// rejected, the critic keeps its weights. Sampled points alone are too weak for
/// quadratics: the 78-point stack's first fit is positive at all 78 points and the current
/// state, with `P` eigenvalues down to -12.
fn value_is_nonnegative(
    cx: &mut Context<'_>,
    ws: &mut Workspace,
    w: &[Real],
    x: &[Real],
    far_field: bool,
) -> bool {
    let n = cx.lay.n;
    let semidefinite = |p: &mut [Real]| {
        let scale = p.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
        if scale == 0.0 {
            return true; // P = 0
        }
        for i in 0..n {
            p[i * n + i] += VALUE_SIGN_TOL * scale;
        }
        cholesky_in_place(p, n)
    };
    if cx.pb.basis.quadratic_form(w, &mut ws.pform) {
        return semidefinite(&mut ws.pform);
    }
    if far_field
        && cx.pb.basis.leading_quadratic_form(w, &mut ws.pform)
        && !semidefinite(&mut ws.pform)
    {
        return false;
    }
    let nonneg = |phi: &[Real]| {
        let (v, mag) = phi
            .iter()
            .zip(w)
            .fold((0.0, 0.0), |(v, m), (p, w)| (v + p * w, m + (p * w).abs()));
        v >= -VALUE_SIGN_TOL * mag
    };
    cx.pb.basis.eval(x, &mut ws.sp.phi);
    if !nonneg(&ws.sp.phi) {
        return false;
    }
    // The stored points' features from the point cache (a fixed basis: a function of the
    // state alone).
    let Context {
        stack, cache, pb, ..
    } = cx;
    (0..stack.len()).all(|i| {
        cache.phi(pb.basis, i, stack.x(i), &mut ws.sp.phi);
        nonneg(&ws.sp.phi)
    })
}

/// The value-iteration flow `Ẇ_c = α (Σ φ_i φ_iᵀ)⁻¹ Σ φ_i e_i(W_c)`: the Galerkin projection
/// onto the features of the stack points of the forward Riccati/HJI flow `V̇ = H(x, ∇V)`,
/// with `e_i` the Bellman residual (eq. 31) at the stored points, recorded or re-evaluated
/// under the current policies.
struct ValueIterationFlow {
    alpha: Real,
    replay: Replay,
    /// The factored `Σ φφᵀ` of the stack.
    solver: SpdSolver,
    /// The stack's weight-free Bellman data, when this configuration's rates can be read
    /// from them.
    model: Option<StackModel>,
    status: CriticStatus,
}

impl ValueIterationFlow {
    /// `Ẇ_c = α (Σ φφᵀ)⁻¹ ws.vi_rhs`, the projection of the summed residuals onto the
    /// features.
    fn project(&self, ws: &mut Workspace, dwc: &mut [Real]) {
        self.solver.solve(&mut ws.vi_rhs);
        for (d, v) in dwc.iter_mut().zip(&ws.vi_rhs) {
            *d = self.alpha * v;
        }
    }
}

impl CriticTuning for ValueIterationFlow {
    fn critic_rate(
        &mut self,
        cx: &mut Context<'_>,
        ws: &mut Workspace,
        y: AugmentedState<'_>,
        _r: Real,
        dwc: &mut [Real],
    ) {
        if self.status.held {
            dwc.fill(0.0);
            return;
        }
        let wc = y.wc;
        ws.vi_rhs.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..cx.stack.len() {
            let e = match self.replay {
                Replay::Recorded => {
                    let rho = cx.stack.rho(i);
                    dot(rho, wc) + cx.stack.r(i)
                }
                Replay::Reevaluated => {
                    let ri = cx.reevaluate_stored(ws, y, i);
                    dot(&ws.sp.rho, wc) + ri
                }
            };
            for (v, ph) in ws.vi_rhs.iter_mut().zip(cx.stack.psi(i)) {
                *v += ph * e;
            }
        }
        self.project(ws, dwc);
    }

    fn selection(&self) -> Selection {
        Selection::Features
    }

    fn restart(&mut self) {
        self.status = self.status.restarted();
    }

    fn stack_changed(&mut self, cx: &mut Context<'_>, ws: &mut Workspace) {
        self.status.factor = self.solver.factor(cx.stack.gram());
        self.status.held = !cx.persistently_exciting();
        if self.status.held {
            self.status.held_updates += 1;
        }
        if let Some(m) = self.model.as_mut() {
            m.refresh(&cx.pb, &cx.lay, &cx.stack, &mut ws.sp);
        }
    }

    fn status(&self) -> CriticStatus {
        self.status
    }

    fn has_stack_model(&self) -> bool {
        self.model.is_some()
    }

    fn modelled_critic_rate(
        &mut self,
        cx: &mut Context<'_>,
        ws: &mut Workspace,
        wc: &[Real],
        dwc: &mut [Real],
    ) {
        let model = self.model.as_mut().expect("has_stack_model");
        debug_assert_eq!(model.len(), cx.stack.len());
        if self.status.held {
            dwc.fill(0.0);
            return;
        }
        ws.vi_rhs.fill(0.0);
        model.add_residual_sums(&cx.pb, &cx.lay, &cx.stack, wc, &mut ws.vi_rhs);
        self.project(ws, dwc);
    }
}
