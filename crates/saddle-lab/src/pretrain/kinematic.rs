//! The kinematic value term fitted to the returns of the pre-trained critic's greedy pair
//! over the whole envelope ([`KinematicValue`], DESIGN.md §13).
//!
//! In saturated coordinates (`SaturatedCoordinates`, the critic a scenario flies with
//! `controller.critic_saturation`) the critic's greedy pair returns from every point of the
//! envelope, but `V̂(σ(e))` is bounded in the saturated errors while the cost of coming back
//! from 25 m is not: the value is about 1 % of the return there. A term `ψ` of the position
//! and attitude errors leaves that pair exactly as it is (the input maps have no rows
//! there), so the pair's returns `J(e₀)` are also the returns of `V̂ + ψ`'s own pair, and
//! fitting `ψ` to `J - V̂` is policy evaluation with policy improvement a fixed point.
//!
//! The fit is a weighted linear least squares in the exponent's coefficients
//! ([`KinematicValue::regressors`]): each returning point with `J > V̂` gives the row
//! `rᵀc = ln((J - V̂)/γ)`, weighted by `(J - V̂)/J`, so that a residual `δ` in the exponent
//! costs the relative error `δ (J - V̂)/J` of `V̂ + ψ` it causes (to first order). What the
//! term cannot see is how the return depends on the velocity and rate errors, which the
//! pair's inputs do see; that spread is the fit's error (DESIGN.md §13).

use std::sync::atomic::{AtomicUsize, Ordering};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use saddle_core::basis::{
    kinematic_coefficients, Basis, KinematicValue, SaturatedCoordinates, Stacked,
};
use saddle_core::check::FieldError;
use saddle_quad::dynamics::Plant;
use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

use super::measure::{rollout, GameCosts, Rollout, RolloutSettings};
use super::normal_equations::NormalEquations;
use super::{median, stream_seed, PretrainConfig, PretrainError, PretrainResult};

/// Stream tag of the fit's points (distinct from the stages' and the held-out points').
const KINEMATIC_STREAM: u64 = 10_001;

/// The kinematic coordinates the term reads: position and attitude errors.
pub const KINEMATIC_STATES: usize = 6;

/// The radial coordinates of the term's power law: the position errors.
pub const RADIAL_STATES: usize = 3;

/// The saturated coordinates the global study flies the pre-trained critic in (position x,
/// y, z 1, 1, 5 m; velocity 1, 1, 3 m/s; attitude and rates unsaturated), chosen by
/// measurement on the study's starts (DESIGN.md §13).
pub const STUDY_SATURATION_WIDTHS: [f64; 12] = {
    let inf = f64::INFINITY;
    [1.0, 1.0, 5.0, inf, inf, inf, 1.0, 1.0, 3.0, inf, inf, inf]
};

/// Settings of [`fit_kinematic_value`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KinematicFitConfig {
    /// The saturated coordinates the critic is rolled out in (and must fly in for the term
    /// to be its value's; `INFINITY`: unsaturated).
    pub widths: [f64; 12],
    /// Points uniform in the envelope, each rolled out once.
    pub points: usize,
    /// Gate radius `δ` in the envelope's scaled units (the term is off within about `δ` of
    /// the reference, where the critic holds the value itself).
    pub gate: f64,
    /// The rollouts' tail tolerance ([`RolloutSettings::tail_tolerance`]).
    pub tail_tolerance: f64,
    /// Fit the unactuated value term too, in place of the kinematic one and on the same
    /// returns, with this length `L` (m) of its cubic terms ([`super::unactuated`]); `None`:
    /// no such term.
    pub unactuated_length: Option<f64>,
}

impl Default for KinematicFitConfig {
    /// The study's coordinates, 1600 points, `δ = 0.04` (1 m of position error), tail 1e-4
    /// (the study's value check's).
    fn default() -> Self {
        Self {
            widths: STUDY_SATURATION_WIDTHS,
            points: 1600,
            gate: 0.04,
            tail_tolerance: 1e-4,
            unactuated_length: None,
        }
    }
}

impl KinematicFitConfig {
    pub(super) fn validate(&self) -> Result<(), FieldError> {
        for (i, w) in self.widths.iter().enumerate() {
            if w.is_nan() || *w < f64::MIN_POSITIVE {
                return Err(FieldError::invalid(
                    format!("kinematic_value.widths[{i}]"),
                    "must be > 0 (inf: unsaturated)",
                ));
            }
        }
        let least = 4 * kinematic_coefficients(KINEMATIC_STATES);
        if self.points < least {
            return Err(FieldError::invalid(
                "kinematic_value.points",
                format!("must be at least {least} (four per exponent coefficient)"),
            ));
        }
        if !(self.gate.is_finite() && self.gate > 0.0) {
            return Err(FieldError::invalid(
                "kinematic_value.gate",
                "must be finite and > 0",
            ));
        }
        if let Some(l) = self.unactuated_length {
            if !(l.is_finite() && l > 0.0) {
                return Err(FieldError::invalid(
                    "kinematic_value.unactuated_length",
                    "must be finite and > 0",
                ));
            }
        }
        if !(self.tail_tolerance > 0.0 && self.tail_tolerance < 1.0) {
            return Err(FieldError::invalid(
                "kinematic_value.tail_tolerance",
                "must be in (0, 1)",
            ));
        }
        Ok(())
    }
}

/// The fitted term and how well `V̂ + ψ` matches the returns it was fitted to.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicFit {
    /// The term.
    pub term: KinematicValue,
    /// Its settings.
    pub config: KinematicFitConfig,
    /// The fit against the returns.
    pub stats: FitStats,
    /// The unactuated value term fitted to the same returns in its place, if asked for
    /// ([`KinematicFitConfig::unactuated_length`]).
    pub unactuated: Option<UnactuatedFit>,
}

/// The unactuated value term and how well `V̂ + ψ_act` matches the returns.
#[derive(Clone, Debug, PartialEq)]
pub struct UnactuatedFit {
    /// The term.
    pub term: UnactuatedValue,
    /// The fit against the returns.
    pub stats: FitStats,
}

/// Fits the term to the returns of `res`'s critic, in `cfg.kinematic_value`'s saturated
/// coordinates, from its points (the seed's own stream); `None` when the configuration asks
/// for no term. `progress` is called with the number of rollouts done (from rayon's
/// threads). Deterministic: the points are seeded, each rollout is serial, the rows are
/// summed in point order.
pub fn fit_kinematic_value(
    plant: &Plant,
    cfg: &PretrainConfig,
    res: &PretrainResult,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Option<KinematicFit>, PretrainError> {
    let Some(kc) = cfg.kinematic_value else {
        return Ok(None);
    };
    kc.validate()?;
    let hw = cfg.envelope.half_widths();
    let template = KinematicValue::new(
        12,
        &hw[..KINEMATIC_STATES],
        RADIAL_STATES,
        kc.gate,
        &[0.0; kinematic_coefficients(KINEMATIC_STATES)],
    )?;
    let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(cfg.seed, KINEMATIC_STREAM));
    let points: Vec<[f64; 12]> = (0..kc.points)
        .map(|_| cfg.envelope.sample(1.0, &mut rng))
        .collect();
    let stacked = res
        .saturation
        .as_ref()
        .and_then(|f| Stacked::new(&res.basis as &(dyn Basis + Sync), f as &(dyn Basis + Sync)));
    let inner: &(dyn Basis + Sync) = match &stacked {
        Some(s) => s,
        None => &res.basis,
    };
    let critic = SaturatedCoordinates::new(inner, &kc.widths)?;
    let rollouts = returns(plant, cfg, &critic, &res.weights, &points, &kc, progress)?;
    let (term, stats) = fit_to_returns(&template, &points, &rollouts)?;
    let unactuated = match kc.unactuated_length {
        None => None,
        Some(length) => {
            let hw6: [f64; 6] = core::array::from_fn(|i| hw[i]);
            let template = UnactuatedValue::new(
                cfg.game.yaw,
                &hw6,
                kc.gate,
                length,
                &[0.0; UNACTUATED_FEATURES],
            )?;
            let (term, stats) = super::unactuated::fit_to_returns(&template, &points, &rollouts)?;
            Some(UnactuatedFit { term, stats })
        }
    };
    Ok(Some(KinematicFit {
        term,
        config: kc,
        stats,
        unactuated,
    }))
}

/// How well a fitted term matches the returns ([`fit_to_returns`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitStats {
    /// Returns with `J > V̂` (the rows).
    pub rows: usize,
    /// Rollouts that did not return.
    pub diverged: usize,
    /// Median `|V̂ + ψ - J|/J` over the returning points.
    pub median_error: f64,
    /// The largest.
    pub worst_error: f64,
}

impl FitStats {
    /// The errors `|V̂ + ψ - J|/J` of the critic (the rollouts' [`Rollout::predicted`]) plus
    /// the one-feature term `term` (weight 1) at the returning points, with the fit's row and
    /// divergence counts.
    pub(super) fn of(
        term: &dyn Basis,
        points: &[[f64; 12]],
        rollouts: &[Rollout],
        rows: usize,
        diverged: usize,
    ) -> Self {
        let mut rel: Vec<f64> = points
            .iter()
            .zip(rollouts)
            .filter(|(_, ro)| ro.actual.is_finite() && ro.actual > 0.0)
            .map(|(e0, ro)| {
                let mut psi = [0.0];
                term.eval(e0, &mut psi);
                (ro.predicted + psi[0] - ro.actual).abs() / ro.actual
            })
            .collect();
        let worst_error = rel.iter().copied().fold(0.0, f64::max);
        Self {
            rows,
            diverged,
            median_error: median(&mut rel),
            worst_error,
        }
    }
}

/// The least squares of the module docs: the term with `template`'s scales, radial states
/// and gate whose exponent fits the returns `rollouts` (with the critic's values at the
/// points as [`Rollout::predicted`]) at `points`. Errors when fewer usable returns than
/// coefficients remain, or the normal equations are singular.
pub fn fit_to_returns(
    template: &KinematicValue,
    points: &[[f64; 12]],
    rollouts: &[Rollout],
) -> Result<(KinematicValue, FitStats), PretrainError> {
    let nc = template.coefficients().len();
    let mut normal = NormalEquations::new(nc);
    let mut r = vec![0.0; nc];
    for (e0, ro) in points.iter().zip(rollouts) {
        let (v, j) = (ro.predicted, ro.actual);
        if !(j.is_finite() && j > v) {
            continue;
        }
        let gate = template.regressors(e0, &mut r);
        if gate < 1e-12 {
            continue;
        }
        let (y, w) = (((j - v) / gate).ln(), (j - v) / j);
        normal.add(&r, y, w * w);
    }
    let rows = normal.rows();
    let diverged = rollouts.iter().filter(|r| !r.actual.is_finite()).count();
    if rows < nc {
        return Err(PretrainError::KinematicFit { rows, diverged });
    }
    let c = normal
        .solve()
        .ok_or(PretrainError::KinematicFit { rows, diverged })?;
    let term = KinematicValue::new(
        template.dim(),
        template.scales(),
        template.radial(),
        template.gate(),
        c.as_slice(),
    )?;
    let stats = FitStats::of(&term, points, rollouts, rows, diverged);
    Ok((term, stats))
}

/// The rollouts of the greedy pair of `V̂ = wᵀφ` (in the pre-training's game on `plant`) from
/// every point, in parallel, each task on its own copy of the error system.
fn returns(
    plant: &Plant,
    cfg: &PretrainConfig,
    critic: &(dyn Basis + Sync),
    w: &[f64],
    points: &[[f64; 12]],
    kc: &KinematicFitConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Rollout>, PretrainError> {
    let costs = GameCosts::new(&cfg.game, plant)?;
    let settings = RolloutSettings {
        tail_tolerance: kc.tail_tolerance,
        ..RolloutSettings::default()
    };
    let done = AtomicUsize::new(0);
    Ok(points
        .par_iter()
        .map(|e0| {
            let sys = cfg.game.system(plant);
            let r = rollout(&costs.rollout_game(&sys), critic, w, e0, &settings);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            r
        })
        .collect())
}
