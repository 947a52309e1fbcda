//! Is the value the value? `V̂(e₀)` against the rollout return of the critic's own saddle
//! pair, and the Hessian of `V̂` at the reference against the hover GARE.
//!
//! For a critic `V̂` the greedy operator (eq. 25) and the greedy adversary (eq. 24) define a
//! closed loop; if `V̂` solves the HJI equation (eq. 22) on the region the loop visits, then
//! `V̂(e₀) = ∫₀^∞ (Q + R_s(u_o) - γ²|u_a|²) dt` along it (the Bellman equation (23)
//! integrated in time). The relative gap between the two is therefore a direct, basis-free
//! measure of how well the critic solves the game from `e₀`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use saddle_core::basis::{Basis, QuadraticNetworkBasis};
use saddle_core::integrate::Rk4;
use saddle_core::learner::StateCost;
use saddle_core::saturation::SaturatedCost;
use saddle_core::system::DynSystem;

use super::{greedy_operator, median, stream_seed, Envelope};
use crate::policy_iteration::nonlinear::adversary_of_gradient;

/// Stream tag of the held-out points (distinct from the training streams).
const HELD_OUT_STREAM: u64 = 10_000;

/// `count` held-out points uniform in the envelope (scaled by `fraction`), from the seed's
/// held-out stream (never used for training).
pub fn held_out_points(
    envelope: &Envelope,
    fraction: f64,
    count: usize,
    seed: u64,
) -> Vec<[f64; 12]> {
    let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(seed, HELD_OUT_STREAM));
    (0..count)
        .map(|_| envelope.sample(fraction, &mut rng))
        .collect()
}

/// Settings of the rollouts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutSettings {
    /// RK4 step (s); the rate loop's pole near -257 s⁻¹ needs it well below 2.8/257.
    pub step: f64,
    /// Longest simulated time (s).
    pub horizon: f64,
    /// Stop once the remaining value, estimated by the GARE form `eᵀPe`, is below this
    /// fraction of the return so far (and add that estimate as the tail).
    pub tail_tolerance: f64,
}

impl Default for RolloutSettings {
    /// 4 ms, 60 s, `1e-6`.
    fn default() -> Self {
        Self {
            step: 0.004,
            horizon: 60.0,
            tail_tolerance: 1e-6,
        }
    }
}

/// The rollout from one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rollout {
    /// `V̂(e₀)`.
    pub predicted: f64,
    /// The integrated return (`+∞` when the loop left the game's domain: a tilt at the
    /// barrier's limit, a non-finite state, or no return to the reference in the horizon).
    pub actual: f64,
}

impl Rollout {
    /// `|V̂(e₀) - J| / J` (`+∞` for a diverged rollout).
    pub fn relative_error(&self) -> f64 {
        if self.actual.is_finite() && self.actual > 0.0 {
            (self.predicted - self.actual).abs() / self.actual
        } else {
            f64::INFINITY
        }
    }
}

/// Median and worst relative error over the points, and how many rollouts diverged.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueErrors {
    /// Median of [`Rollout::relative_error`] (diverged rollouts count as `+∞`).
    pub median: f64,
    /// Largest [`Rollout::relative_error`].
    pub worst: f64,
    /// Rollouts whose return is not finite.
    pub diverged: usize,
    /// Every rollout, in the order of the points.
    pub rollouts: Vec<Rollout>,
}

/// The game a critic is rolled out in: system, state cost, `R_s`, γ, and the GARE `P`
/// (column-major 12 x 12) for the tail estimate.
#[derive(Clone, Copy)]
pub struct RolloutGame<'a> {
    /// The error system (matched adversary).
    pub system: &'a dyn DynSystem,
    /// `Q(e)`.
    pub q: &'a dyn StateCost,
    /// `R_s` and the saturation.
    pub cost: &'a SaturatedCost,
    /// Attenuation level γ.
    pub gamma: f64,
    /// The adversary's box (`None`: unbounded); its greedy policy is clamped into it.
    pub adversary_bound: Option<&'a [f64]>,
    /// The hover GARE `P` (column-major).
    pub gare_p: &'a [f64],
}

/// What a rollout in a pre-training game borrows besides its error system, built once: the
/// state cost `Q(e)`, `R_s` with its bounds, the hover GARE (for the tail), γ and the
/// adversary's box. Each parallel task keeps its own error system
/// ([`super::PretrainGame::system`]) and borrows these.
pub struct GameCosts {
    /// `Q(e)` ([`super::PretrainGame::state_cost`]).
    pub q: saddle_quad::controllers::tilt_barrier::TiltBarrierCost,
    /// `R_s` ([`super::PretrainGame::input_cost`]).
    pub cost: SaturatedCost,
    /// The hover game's GARE.
    pub hover: crate::quad_game::HoverGame,
    gamma: f64,
    adversary_bound: Option<[f64; 4]>,
}

impl GameCosts {
    /// The costs of `game` on `plant`.
    pub fn new(
        game: &super::PretrainGame,
        plant: &saddle_quad::dynamics::Plant,
    ) -> Result<Self, super::PretrainError> {
        Ok(Self {
            q: game.state_cost()?,
            cost: game.input_cost()?,
            hover: game.hover_game(plant)?,
            gamma: game.gamma,
            adversary_bound: game.adversary_bound,
        })
    }

    /// The rollout game on `system` with these costs.
    pub fn rollout_game<'a>(&'a self, system: &'a dyn DynSystem) -> RolloutGame<'a> {
        RolloutGame {
            system,
            q: &self.q,
            cost: &self.cost,
            gamma: self.gamma,
            adversary_bound: self.adversary_bound.as_ref().map(|b| &b[..]),
            gare_p: self.hover.p().as_slice(),
        }
    }
}

fn quad_form(p: &[f64], e: &[f64]) -> f64 {
    let n = e.len();
    let mut s = 0.0;
    for j in 0..n {
        let col: f64 = (0..n).map(|i| p[j * n + i] * e[i]).sum();
        s += col * e[j];
    }
    s
}

/// The closed loop of a critic's greedy pair (eqs 24-25) with its workspace.
struct PairLoop<'a> {
    game: &'a RolloutGame<'a>,
    basis: &'a dyn Basis,
    w: &'a [f64],
    f: Vec<f64>,
    g: Vec<f64>,
    k: Vec<f64>,
    grad: Vec<f64>,
    scratch: Vec<f64>,
    u: Vec<f64>,
    ua: Vec<f64>,
}

impl<'a> PairLoop<'a> {
    fn new(game: &'a RolloutGame<'a>, basis: &'a dyn Basis, w: &'a [f64]) -> Self {
        let sys = game.system;
        let (n, m, p) = (sys.n(), sys.m(), sys.p());
        Self {
            game,
            basis,
            w,
            f: vec![0.0; n],
            g: vec![0.0; n * m],
            k: vec![0.0; n * p],
            grad: vec![0.0; n],
            scratch: vec![0.0; basis.scratch_len()],
            u: vec![0.0; m],
            ua: vec![0.0; p],
        }
    }

    /// Writes `ẋ` at `x` into `dx` and returns the running cost `Q + R_s(u_o) - γ²|u_a|²`.
    fn rate(&mut self, x: &[f64], dx: &mut [f64]) -> f64 {
        let game = self.game;
        let n = x.len();
        let g2 = game.gamma * game.gamma;
        game.system.eval(x, &mut self.f, &mut self.g, &mut self.k);
        greedy_operator(
            self.basis,
            game.cost,
            self.w,
            x,
            &self.g,
            &mut self.grad,
            &mut self.scratch,
            &mut self.u,
        );
        adversary_of_gradient(&self.k, &self.grad, g2, game.adversary_bound, &mut self.ua);
        dx.copy_from_slice(&self.f);
        for (c, uc) in self.u.iter().enumerate() {
            for (o, a) in dx.iter_mut().zip(&self.g[c * n..(c + 1) * n]) {
                *o += a * uc;
            }
        }
        for (c, uc) in self.ua.iter().enumerate() {
            for (o, a) in dx.iter_mut().zip(&self.k[c * n..(c + 1) * n]) {
                *o += a * uc;
            }
        }
        let ua2: f64 = self.ua.iter().map(|v| v * v).sum();
        game.q.q(x) + game.cost.cost(&self.u) - g2 * ua2
    }
}

/// Whether a rollout state has left the game's domain (non-finite, or `|e|² > 1e8`).
fn left(y: &[f64]) -> bool {
    !y.iter().all(|v| v.is_finite()) || y[..12].iter().map(|v| v * v).sum::<f64>() > 1e8
}

/// Rolls the greedy pair of `V̂ = wᵀφ` out from `e0` (module docs).
pub fn rollout(
    game: &RolloutGame<'_>,
    basis: &dyn Basis,
    w: &[f64],
    e0: &[f64; 12],
    settings: &RolloutSettings,
) -> Rollout {
    let mut phi = vec![0.0; basis.len()];
    basis.eval(e0, &mut phi);
    let predicted: f64 = phi.iter().zip(w).map(|(a, b)| a * b).sum();
    let mut lp = PairLoop::new(game, basis, w);
    let mut y = [0.0; 13];
    y[..12].copy_from_slice(e0);
    let mut rhs = |_t: f64, y: &[f64; 13], dy: &mut [f64; 13]| {
        dy[12] = lp.rate(&y[..12], &mut dy[..12]);
    };
    let mut rk4 = Rk4::new(&y);
    let steps = (settings.horizon / settings.step).ceil() as usize;
    for s in 0..steps {
        rk4.step(&mut rhs, s as f64 * settings.step, &mut y, settings.step);
        if left(&y) {
            return Rollout {
                predicted,
                actual: f64::INFINITY,
            };
        }
        let tail = quad_form(game.gare_p, &y[..12]);
        if y[12] > 0.0 && tail <= settings.tail_tolerance * y[12] {
            return Rollout {
                predicted,
                actual: y[12] + tail,
            };
        }
    }
    Rollout {
        predicted,
        actual: f64::INFINITY,
    }
}

/// The state the greedy pair of `V̂ = wᵀφ` reaches from `e0` after `duration` (RK4 at
/// `step`, the last step shortened), and the largest roll or pitch error `max(|e_θ|, |e_φ|)`
/// on the way; `None` if the loop left the game's domain (as in [`rollout`]).
pub fn flow(
    game: &RolloutGame<'_>,
    basis: &dyn Basis,
    w: &[f64],
    e0: &[f64; 12],
    duration: f64,
    step: f64,
) -> Option<([f64; 12], f64)> {
    let mut lp = PairLoop::new(game, basis, w);
    let mut y = [0.0; 13];
    y[..12].copy_from_slice(e0);
    let mut rhs = |_t: f64, y: &[f64; 13], dy: &mut [f64; 13]| {
        dy[12] = lp.rate(&y[..12], &mut dy[..12]);
    };
    let mut rk4 = Rk4::new(&y);
    let tilt = |y: &[f64]| y[4].abs().max(y[5].abs());
    let mut max_tilt = tilt(&y);
    let steps = (duration / step).ceil() as usize;
    for s in 0..steps {
        let h = step.min(duration - s as f64 * step);
        rk4.step(&mut rhs, s as f64 * step, &mut y, h);
        if left(&y) {
            return None;
        }
        max_tilt = max_tilt.max(tilt(&y));
    }
    Some((core::array::from_fn(|i| y[i]), max_tilt))
}

/// [`rollout`] from every point, summarised.
pub fn value_errors(
    game: &RolloutGame<'_>,
    basis: &dyn Basis,
    w: &[f64],
    points: &[[f64; 12]],
    settings: &RolloutSettings,
    progress: &mut dyn FnMut(usize),
) -> ValueErrors {
    let rollouts: Vec<Rollout> = points
        .iter()
        .enumerate()
        .map(|(i, e0)| {
            let r = rollout(game, basis, w, e0, settings);
            progress(i);
            r
        })
        .collect();
    ValueErrors::of(rollouts)
}

impl ValueErrors {
    /// The summary of `rollouts` (in the order of their points).
    pub fn of(rollouts: Vec<Rollout>) -> Self {
        let mut rel: Vec<f64> = rollouts.iter().map(Rollout::relative_error).collect();
        let worst = rel.iter().copied().fold(0.0, f64::max);
        ValueErrors {
            median: median(&mut rel),
            worst,
            diverged: rollouts.iter().filter(|r| !r.actual.is_finite()).count(),
            rollouts,
        }
    }

    /// A distribution-free confidence interval for the median relative error over the
    /// envelope the points sample, of level at least `level` (the order-statistic interval):
    /// with `n` points and the errors sorted, `[x₍ₖ₎, x₍ₙ₊₁₋ₖ₎]` for the largest rank `k` with
    /// `P(B ≤ k − 1) ≤ (1 − level)/2`, `B ~ Binomial(n, ½)`, since the number of points
    /// below the true median is such a `B` whatever the errors' distribution. It says how far
    /// the check's median may be from the envelope's: with 100 points the 95 % interval is
    /// from the 40th to the 61st error. `None` with too few points for that level
    /// (fewer than 6 at 95 %); a diverged rollout's error is `+∞`.
    pub fn median_interval(&self, level: f64) -> Option<[f64; 2]> {
        let mut rel: Vec<f64> = self.rollouts.iter().map(Rollout::relative_error).collect();
        rel.sort_by(|a, b| a.total_cmp(b));
        let k = median_rank(rel.len(), level)?;
        Some([rel[k - 1], rel[rel.len() - k]])
    }

    /// Points with a finite return `J` and `(1 + tolerance) V̂(e₀) < J`: from each of them
    /// the dissipation inequality from `t = 0` along the critic's own pair,
    /// `V̂(e₀) − ∫₀ᵗ(Q + R_s − γ²|u_a|²) ≥ −tolerance V̂(e₀)` for every `t`, fails, since the
    /// integral over the whole rollout is `J`.
    pub fn under(&self, tolerance: f64) -> usize {
        self.rollouts
            .iter()
            .filter(|r| r.actual.is_finite() && (1.0 + tolerance) * r.predicted < r.actual)
            .count()
    }
}

/// The lower rank `k` (1-based) of [`ValueErrors::median_interval`] for `n` points: the
/// largest `k ≤ n/2` with `P(B ≤ k − 1) ≤ (1 − level)/2` for `B ~ Binomial(n, ½)` (`None`
/// if not even `k = 1` is). The binomial terms are summed in logarithms, so any `n` works.
pub fn median_rank(n: usize, level: f64) -> Option<usize> {
    let tail = 0.5 * (1.0 - level);
    let nf = n as f64;
    // ln P(B = 0) = −n ln 2, then the ratio P(B = j)/P(B = j − 1) = (n − j + 1)/j.
    let (mut ln_pmf, mut cdf) = (-nf * core::f64::consts::LN_2, 0.0);
    let mut k = None;
    for j in 0..n / 2 {
        if j > 0 {
            ln_pmf += ((nf - j as f64 + 1.0) / j as f64).ln();
        }
        cdf += ln_pmf.exp();
        // cdf = P(B ≤ j), the tail below rank j + 1.
        if cdf > tail {
            break;
        }
        k = Some(j + 1);
    }
    k
}

/// A critic file's value check ([`check_file`]): the held-out points, and the rollouts of
/// the file's critic and of the hover GARE quadratic `eᵀPe`, each with its own greedy pair.
#[derive(Clone, Debug, PartialEq)]
pub struct FileCheck {
    /// Envelope fraction the points are drawn from.
    pub fraction: f64,
    /// The held-out points ([`held_out_points`] with the file's seed).
    pub points: Vec<[f64; 12]>,
    /// The file's critic.
    pub critic: ValueErrors,
    /// The hover GARE quadratic.
    pub gare: ValueErrors,
    /// Whether the file's critic included a value term after its features (the kinematic
    /// one, or the unactuated one in its place).
    pub kinematic_value: bool,
}

/// Rolls the critic of `file` and the hover GARE quadratic out from `count` held-out points
/// of `fraction` of the file's envelope (the file's seed, the held-out stream), in the game
/// the file records on the Bebop 2 plant the pre-training uses (a scenario that flies the
/// file checks its vehicle is that one). The rollouts run in parallel on rayon's pool, each
/// task on its own copy of the error system; the result does not depend on the thread count.
pub fn check_file(
    file: &crate::critic_file::CriticFile,
    fraction: f64,
    count: usize,
    settings: &RolloutSettings,
) -> Result<FileCheck, super::PretrainError> {
    let draw = Draw::quiet(fraction, count, settings);
    check(file, &draw, None, None)
}

/// What a check draws and how it rolls out: `count` held-out points of `fraction` of the
/// envelope, the rollouts' settings, a call after each rollout, and the GARE quadratic's
/// rollouts from an earlier check of the same points in the same coordinates, if any.
struct Draw<'a> {
    fraction: f64,
    count: usize,
    settings: &'a RolloutSettings,
    progress: &'a (dyn Fn() + Sync),
    baseline: Option<&'a ValueErrors>,
}

impl<'a> Draw<'a> {
    fn quiet(fraction: f64, count: usize, settings: &'a RolloutSettings) -> Self {
        Draw {
            fraction,
            count,
            settings,
            progress: &|| {},
            baseline: None,
        }
    }
}

/// The critics of a file a value check can roll out: the coordinates and value term a
/// scenario flies the file with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckedCritic {
    /// `V̂(e)`, the file's features and weights on the plain errors ([`check_file`]).
    Plain,
    /// `V̂(σ(e)) + ψ_kin(e)`, in the saturated coordinates the kinematic value term was fitted
    /// in ([`check_file_saturated`] with the term).
    Kinematic,
    /// `V̂(σ(e)) + ψ_act(e)`, the unactuated value term in the kinematic one's place
    /// ([`check_file_unactuated`]).
    Unactuated,
}

impl CheckedCritic {
    /// The critics `file` holds, in the order above: every file has the plain one.
    pub fn of_file(file: &crate::critic_file::CriticFile) -> Vec<CheckedCritic> {
        let k = file.kinematic_value.as_ref();
        let mut v = vec![CheckedCritic::Plain];
        if k.is_some() {
            v.push(CheckedCritic::Kinematic);
        }
        if k.is_some_and(|k| k.unactuated.is_some()) {
            v.push(CheckedCritic::Unactuated);
        }
        v
    }

    /// Every kind, in the order above.
    pub const ALL: [CheckedCritic; 3] = [
        CheckedCritic::Plain,
        CheckedCritic::Kinematic,
        CheckedCritic::Unactuated,
    ];

    /// The kind's name: `plain`, `kinematic` or `unactuated`.
    pub fn name(self) -> &'static str {
        match self {
            CheckedCritic::Plain => "plain",
            CheckedCritic::Kinematic => "kinematic",
            CheckedCritic::Unactuated => "unactuated",
        }
    }

    /// The kind [`Self::name`] gives `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// `asked` in order, each once, or every critic `file` holds when `asked` is empty; the
    /// error says which asked critic the file does not hold, and which it does.
    pub fn select(
        file: &crate::critic_file::CriticFile,
        asked: &[CheckedCritic],
    ) -> Result<Vec<CheckedCritic>, String> {
        let held = Self::of_file(file);
        if asked.is_empty() {
            return Ok(held);
        }
        let mut out = Vec::new();
        for &c in asked {
            if !held.contains(&c) {
                let names: Vec<&str> = held.iter().map(|c| c.name()).collect();
                return Err(format!(
                    "has no {} critic (it holds {})",
                    c.name(),
                    names.join(", ")
                ));
            }
            if !out.contains(&c) {
                out.push(c);
            }
        }
        Ok(out)
    }

    /// Whether the critic is flown in the file's saturated coordinates (the kinematic term's
    /// widths, which the unactuated term shares), where the GARE quadratic's rollouts are
    /// the same for both.
    fn saturated(self) -> bool {
        !matches!(self, CheckedCritic::Plain)
    }

    /// The critic and the GARE quadratic it is compared with, for messages.
    pub fn describe(self) -> (&'static str, &'static str) {
        match self {
            CheckedCritic::Plain => ("critic V(e)", "GARE quadratic e'Pe"),
            CheckedCritic::Kinematic => ("V(σ(e)) + kinematic term", "GARE quadratic at σ(e)"),
            CheckedCritic::Unactuated => ("V(σ(e)) + unactuated term", "GARE quadratic at σ(e)"),
        }
    }
}

/// The value check of each of `critics` of `file` ([`check_file`], [`check_file_saturated`]
/// with the term, or [`check_file_unactuated`]) at the same held-out points, calling
/// `progress` after each of its [`rollouts`] rollouts (from rayon's threads, in no set
/// order). The GARE quadratic's rollouts in the saturated coordinates are rolled out once
/// and shared by the critics there. Rejects a critic the file does not hold.
pub fn check_critics(
    file: &crate::critic_file::CriticFile,
    critics: &[CheckedCritic],
    fraction: f64,
    count: usize,
    settings: &RolloutSettings,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<(CheckedCritic, FileCheck)>, super::PretrainError> {
    let mut out: Vec<(CheckedCritic, FileCheck)> = Vec::with_capacity(critics.len());
    for &critic in critics {
        let baseline = out
            .iter()
            .find(|(c, _)| c.saturated() && critic.saturated())
            .map(|(_, f)| &f.gare);
        let draw = Draw {
            fraction,
            count,
            settings,
            progress,
            baseline,
        };
        let check = match critic {
            CheckedCritic::Plain => check(file, &draw, None, None),
            CheckedCritic::Kinematic => {
                // A file without the term has no widths; any rejects it alike.
                let widths = file
                    .kinematic_value
                    .as_ref()
                    .map_or([f64::INFINITY; 12], |k| k.widths());
                saturated(file, &draw, &widths, true)
            }
            CheckedCritic::Unactuated => unactuated(file, &draw),
        }?;
        out.push((critic, check));
    }
    Ok(out)
}

/// The rollouts [`check_critics`] runs for `critics` at `count` points: the critic's and the
/// GARE quadratic's for each, but the GARE quadratic's once in the saturated coordinates.
pub fn rollouts(critics: &[CheckedCritic], count: usize) -> usize {
    let saturated = critics.iter().filter(|c| c.saturated()).count();
    count * (critics.len() + (critics.len() - saturated) + usize::from(saturated > 0))
}

/// [`check_file`] with both critics in saturated coordinates of widths `widths`
/// ([`saddle_core::basis::SaturatedCoordinates`]: `V̂(σ(e))`, the critic a scenario flies with
/// `controller.critic_saturation`), each rolled out with its own greedy pair there; with
/// `kinematic_value`, the file's critic with its kinematic value term (`V̂(σ(e)) + ψ(e)`,
/// whose greedy pair is `V̂(σ(e))`'s). Rejects widths that coordinates refuse, and
/// `kinematic_value` when the file has no term fitted in these coordinates.
pub fn check_file_saturated(
    file: &crate::critic_file::CriticFile,
    fraction: f64,
    count: usize,
    settings: &RolloutSettings,
    widths: &[f64; 12],
    kinematic_value: bool,
) -> Result<FileCheck, super::PretrainError> {
    let draw = Draw::quiet(fraction, count, settings);
    saturated(file, &draw, widths, kinematic_value)
}

fn saturated(
    file: &crate::critic_file::CriticFile,
    draw: &Draw<'_>,
    widths: &[f64; 12],
    kinematic_value: bool,
) -> Result<FileCheck, super::PretrainError> {
    let term = match &file.kinematic_value {
        Some(k) if k.widths() == *widths => Some(k.term()?),
        _ => None,
    };
    if kinematic_value && term.is_none() {
        return Err(saddle_core::check::FieldError::invalid(
            "kinematic_value",
            "the critic file has no kinematic value term fitted in these saturated coordinates",
        )
        .into());
    }
    let term = term.filter(|_| kinematic_value);
    check(
        file,
        draw,
        Some(widths),
        term.as_ref().map(|t| t as &(dyn Basis + Sync)),
    )
}

/// [`check_file_saturated`] in the coordinates the file's unactuated value term was fitted
/// in, with that term in place of the kinematic one (`V̂(σ(e)) + ψ_act(e)`, whose greedy pair
/// is `V̂(σ(e))`'s in the hover game). Rejects a file without the term.
pub fn check_file_unactuated(
    file: &crate::critic_file::CriticFile,
    fraction: f64,
    count: usize,
    settings: &RolloutSettings,
) -> Result<FileCheck, super::PretrainError> {
    unactuated(file, &Draw::quiet(fraction, count, settings))
}

fn unactuated(
    file: &crate::critic_file::CriticFile,
    draw: &Draw<'_>,
) -> Result<FileCheck, super::PretrainError> {
    let Some((widths, term)) = file
        .kinematic_value
        .as_ref()
        .and_then(|k| Some((k.widths(), k.unactuated.as_ref()?)))
    else {
        return Err(saddle_core::check::FieldError::invalid(
            "kinematic_value.unactuated",
            "the critic file has no unactuated value term",
        )
        .into());
    };
    let term = term.term()?;
    check(
        file,
        draw,
        Some(&widths),
        Some(&term as &(dyn Basis + Sync)),
    )
}

fn check(
    file: &crate::critic_file::CriticFile,
    draw: &Draw<'_>,
    widths: Option<&[f64; 12]>,
    term: Option<&(dyn Basis + Sync)>,
) -> Result<FileCheck, super::PretrainError> {
    let &Draw {
        fraction,
        count,
        settings,
        progress,
        baseline,
    } = draw;
    use rayon::prelude::*;
    use saddle_core::basis::SaturatedCoordinates;
    let plant = saddle_quad::dynamics::Plant::bebop2();
    let g = file.pretrain_game();
    let costs = GameCosts::new(&g, &plant)?;
    let (basis, features) = (file.basis()?, file.saturation_features()?);
    let stacked = features
        .as_ref()
        .and_then(|f| saddle_core::basis::Stacked::new(&basis, f));
    let critic: &(dyn Basis + Sync) = match &stacked {
        Some(s) => s,
        None => &basis,
    };
    let points = held_out_points(&file.training.envelope, fraction, count, file.training.seed);
    let w_gare = crate::quad_game::weights(costs.hover.p());
    let plain_quad = saddle_core::basis::QuadraticBasis::new(12);
    let saturated = match widths {
        Some(c) => Some((
            SaturatedCoordinates::new(critic, c)?,
            SaturatedCoordinates::new(&plain_quad, c)?,
        )),
        None => None,
    };
    let (critic, quad): (&(dyn Basis + Sync), &(dyn Basis + Sync)) = match &saturated {
        Some((c, q)) => (c, q),
        None => (critic, &plain_quad),
    };
    // The value term after the critic, with its weight 1.
    let with_term = term.and_then(|t| saddle_core::basis::Stacked::new(critic, t));
    let (critic, w_critic): (&(dyn Basis + Sync), Vec<f64>) = match &with_term {
        Some(s) => (s, file.weights().iter().copied().chain([1.0]).collect()),
        None => (critic, file.weights().to_vec()),
    };
    // One task per (critic, point), each on its own copy of the error system.
    let roll = |deep: bool, e0: &[f64; 12]| -> Rollout {
        let sys = g.system(&plant);
        let game = costs.rollout_game(&sys);
        let r = if deep {
            rollout(&game, critic, &w_critic, e0, settings)
        } else {
            rollout(&game, quad, w_gare.as_slice(), e0, settings)
        };
        progress();
        r
    };
    let of = |deep: bool| ValueErrors::of(points.par_iter().map(|e0| roll(deep, e0)).collect());
    Ok(FileCheck {
        fraction,
        critic: of(true),
        gare: baseline.cloned().unwrap_or_else(|| of(false)),
        points,
        kinematic_value: with_term.is_some(),
    })
}

/// `‖∇²V̂(0) - 2P‖_F / ‖2P‖_F` for `V̂ = wᵀφ` and the GARE `P` (column-major; symmetric,
/// so the row-major Hessian compares entry by entry). Saturation-scale features after the
/// network's (`w` longer than the basis) have a zero Hessian at 0 and are left out.
pub fn hessian_error(basis: &QuadraticNetworkBasis, w: &[f64], gare_p: &[f64]) -> f64 {
    let n = basis.dims().n;
    let mut h = vec![0.0; n * n];
    let mut scratch = vec![0.0; basis.hessian_scratch_len()];
    basis.hessian(&vec![0.0; n], w, &mut h, &mut scratch);
    let (mut d, mut r) = (0.0, 0.0);
    for (hi, pi) in h.iter().zip(gare_p) {
        d += (hi - 2.0 * pi) * (hi - 2.0 * pi);
        r += 4.0 * pi * pi;
    }
    (d / r).sqrt()
}

/// Where the hover GARE policy meets the operator's bounds: for each input channel `j`, the
/// envelope fraction `F_j` at whose box the linear policy `u = -Ke` (eq. 20) first asks for
/// `|u_j| = ū_j`, at the box's worst corner, `F_j = ū_j / Σ_i |K_ji| h_i` (`K = R⁻¹BᵀP`,
/// `h` the envelope's half-widths).
///
/// It bounds the region where the value can be the GARE quadratic: beyond `min_j F_j` the
/// saturated greedy policy (eq. 25) differs from the linear one somewhere in the box, and
/// the value of the saturated game (eq. 22 with `R_s`) is no longer quadratic there, so the
/// features other than the 78 quadratic terms must carry it.
pub fn saturation_onset(
    hover: &crate::quad_game::HoverGame,
    bounds: &[f64; 4],
    envelope: &Envelope,
) -> [f64; 4] {
    let k = &hover.solution.k;
    let hw = envelope.half_widths();
    core::array::from_fn(|j| {
        let reach: f64 = (0..12).map(|i| k[(j, i)].abs() * hw[i]).sum();
        bounds[j] / reach
    })
}

/// The linearisation at the reference of a critic's greedy pair (eqs 24-25): with
/// `P̂ = ∇²V̂(0)/2`, the operator's gain `K̂ = R⁻¹BᵀP̂` and the adversary's `L̂ = γ⁻²DᵀP̂`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearisedPair {
    /// `‖K̂ - K‖_F / ‖K‖_F` against the hover GARE gain `K`.
    pub gain_error: f64,
    /// Spectral abscissa (largest real part of an eigenvalue) of `A - BK̂ + DL̂`: negative when
    /// the pair is locally stabilizing (NaN if the Schur iteration failed).
    pub pair_abscissa: f64,
    /// Spectral abscissa of the GARE pair's `A - BK + DL`, for comparison.
    pub gare_abscissa: f64,
}

/// [`LinearisedPair`] of `V̂ = wᵀφ` in the hover game `hover` (its `A`, `B`, `D`, `R`, `γ`).
///
/// The Hessian error of [`hessian_error`] weighs `P̂`'s entries by their size, and the large
/// ones are the position terms; the greedy policy multiplies `P̂` by `B`, whose torque rows
/// are the inverse inertias (hundreds), so a small error in the rate terms can be a large
/// error in the gain. This measures the quantity the next policy evaluation depends on.
pub fn linearised_pair(
    basis: &QuadraticNetworkBasis,
    w: &[f64],
    hover: &crate::quad_game::HoverGame,
) -> LinearisedPair {
    let n = basis.dims().n;
    let mut h = vec![0.0; n * n];
    let mut scratch = vec![0.0; basis.hessian_scratch_len()];
    basis.hessian(&vec![0.0; n], w, &mut h, &mut scratch);
    let p_hat = nalgebra::DMatrix::from_row_slice(n, n, &h) * 0.5;
    let g2 = hover.settings.gamma * hover.settings.gamma;
    let r_inv = hover
        .r
        .clone()
        .try_inverse()
        .unwrap_or_else(|| nalgebra::DMatrix::from_element(1, 1, f64::NAN));
    let abscissa = |p: &nalgebra::DMatrix<f64>| {
        let k = &r_inv * hover.b.transpose() * p;
        let l = hover.d.transpose() * p / g2;
        let closed = &hover.a - &hover.b * &k + &hover.d * &l;
        let abscissa = crate::riccati::spectrum::spectral_abscissa(&closed).unwrap_or(f64::NAN);
        (k, abscissa)
    };
    let (k_hat, pair_abscissa) = abscissa(&p_hat);
    let (k, gare_abscissa) = abscissa(hover.p());
    LinearisedPair {
        gain_error: (&k_hat - &k).norm() / k.norm(),
        pair_abscissa,
        gare_abscissa,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ranks from exact binomial sums at 95 %: n = 10, `P(B ≤ 1) = 11/1024 ≤ 2.5 % <
    /// P(B ≤ 2) = 56/1024`, so 2 (and 9); n = 100, `P(B ≤ 39) = 0.0176 ≤ 2.5 % < P(B ≤ 40)
    /// = 0.0284`, so 40 (and 61); n = 6, `P(B = 0) = 1/64`, so 1; none for n = 5, whose
    /// smallest tail `P(B = 0) = 1/32` is over 2.5 %.
    #[test]
    fn median_rank_is_the_binomial_order_statistic() {
        assert_eq!(median_rank(10, 0.95), Some(2));
        assert_eq!(median_rank(100, 0.95), Some(40));
        assert_eq!(median_rank(6, 0.95), Some(1));
        assert_eq!(median_rank(5, 0.95), None);
        assert_eq!(median_rank(0, 0.95), None);
        // Large n by the normal approximation: k ≈ n/2 − 1.96 √n / 2 (n = 10⁴: 4902).
        let k = median_rank(10_000, 0.95).unwrap();
        assert!((4900..=4903).contains(&k), "{k}");
    }

    /// The interval covers the true median at least as often as its level says: 4000
    /// samples of 100 uniform errors (median 0.5), seeded. The exact coverage of ranks 40
    /// and 61 is `1 − 2 P(B ≤ 39) = 0.9648`; the tolerance is four standard errors of a
    /// 4000-trial proportion (0.0029 each).
    #[test]
    fn median_interval_covers_the_median_at_its_level() {
        use rand::RngExt;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let trials = 4000;
        let mut covered = 0;
        for _ in 0..trials {
            let rollouts = (0..100)
                .map(|_| Rollout {
                    predicted: 1.0 + rng.random_range(0.0..1.0),
                    actual: 1.0,
                })
                .collect();
            let [lo, hi] = ValueErrors::of(rollouts).median_interval(0.95).unwrap();
            assert!(lo <= hi);
            covered += usize::from(lo <= 0.5 && 0.5 <= hi);
        }
        let coverage = covered as f64 / trials as f64;
        assert!((coverage - 0.9648).abs() < 4.0 * 0.0029, "{coverage}");
    }

    /// Each shipped file holds the critics its docs say (the default the kinematic term, the
    /// second the unactuated one too), names read back, and a critic a file does not hold is
    /// an error naming the file's key, before any rollout.
    #[test]
    fn the_checked_critics_are_the_files_own() {
        use crate::critic_file::CriticFile;
        use CheckedCritic::*;
        let default = CriticFile::named("shipped").unwrap();
        assert_eq!(CheckedCritic::of_file(&default), [Plain, Kinematic]);
        let huber = CriticFile::named("shipped-huber").unwrap();
        assert_eq!(
            CheckedCritic::of_file(&huber),
            [Plain, Kinematic, Unactuated]
        );
        for c in CheckedCritic::ALL {
            assert_eq!(CheckedCritic::from_name(c.name()), Some(c));
        }
        assert_eq!(CheckedCritic::from_name("deep"), None);
        let called = std::sync::atomic::AtomicUsize::new(0);
        let progress = || {
            called.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let settings = RolloutSettings::default();
        let e = check_critics(&default, &[Unactuated], 1.0, 4, &settings, &progress).unwrap_err();
        assert!(e.to_string().contains("kinematic_value.unactuated"), "{e}");
        let mut bare = default.clone();
        bare.kinematic_value = None;
        let e = check_critics(&bare, &[Kinematic], 1.0, 4, &settings, &progress).unwrap_err();
        assert!(e.to_string().contains("kinematic_value"), "{e}");
        assert_eq!(called.load(std::sync::atomic::Ordering::Relaxed), 0);
        assert_eq!(
            CheckedCritic::select(&default, &[Unactuated]).unwrap_err(),
            "has no unactuated critic (it holds plain, kinematic)"
        );
        assert_eq!(
            CheckedCritic::select(&huber, &[Unactuated, Plain, Unactuated]).unwrap(),
            [Unactuated, Plain]
        );
        assert_eq!(
            CheckedCritic::select(&huber, &[]).unwrap(),
            CheckedCritic::of_file(&huber)
        );
        // A check calls back once a rollout, for the file's critic and the GARE quadratic.
        let c = check_critics(&default, &[Plain], 0.1, 3, &settings, &progress).unwrap();
        assert_eq!(called.load(std::sync::atomic::Ordering::Relaxed), 6);
        assert_eq!(rollouts(&[Plain], 3), 6);
        assert_eq!(
            c,
            [(Plain, check_file(&default, 0.1, 3, &settings).unwrap())]
        );
        // The saturated critics share the GARE quadratic's rollouts: five sets for three
        // critics, the same rows as the checks one by one.
        called.store(0, std::sync::atomic::Ordering::Relaxed);
        let all = check_critics(&huber, &CheckedCritic::ALL, 0.1, 2, &settings, &progress).unwrap();
        assert_eq!(called.load(std::sync::atomic::Ordering::Relaxed), 10);
        assert_eq!(rollouts(&CheckedCritic::ALL, 2), 10);
        assert_eq!(all[0].1, check_file(&huber, 0.1, 2, &settings).unwrap());
        let widths = huber.kinematic_value.as_ref().unwrap().widths();
        let kin = check_file_saturated(&huber, 0.1, 2, &settings, &widths, true).unwrap();
        assert_eq!(all[1].1, kin);
        assert_eq!(
            all[2].1,
            check_file_unactuated(&huber, 0.1, 2, &settings).unwrap()
        );
    }

    /// Diverged rollouts sort last (`+∞`), and the interval brackets the median.
    #[test]
    fn median_interval_brackets_the_median() {
        let r = |predicted: f64| Rollout {
            predicted,
            actual: 1.0,
        };
        let mut rollouts: Vec<Rollout> = (1..=9).map(|i| r(1.0 + 0.01 * i as f64)).collect();
        rollouts.push(Rollout {
            predicted: 1.0,
            actual: f64::INFINITY,
        });
        let e = ValueErrors::of(rollouts);
        let [lo, hi] = e.median_interval(0.95).unwrap();
        assert!(lo <= e.median && e.median <= hi);
        assert!((lo - 0.02).abs() < 1e-12, "{lo}");
        assert!((hi - 0.09).abs() < 1e-12, "{hi}");
        assert!(ValueErrors::of(vec![r(1.5)])
            .median_interval(0.95)
            .is_none());
    }

    /// `under` counts a point exactly when the final slack `V̂ − J` is below `−tol V̂`, and
    /// never a diverged rollout.
    #[test]
    fn under_counts_the_points_whose_final_slack_fails() {
        let r = |predicted: f64, actual: f64| Rollout { predicted, actual };
        let errors = ValueErrors::of(vec![
            r(100.0, 104.0), // slack −4 % of V̂: holds
            r(100.0, 106.0), // −6 %: fails
            r(100.0, 80.0),  // over-predicts: holds
            r(100.0, f64::INFINITY),
            r(1.0, 1.05 + 1e-9), // just past the bound
            r(1.0, 1.05 - 1e-9), // just inside it
        ]);
        assert_eq!(errors.under(0.05), 2);
        assert_eq!(errors.under(0.0), 4);
        assert_eq!(errors.under(f64::INFINITY), 0);
    }
}
