//! The unactuated value term ([`UnactuatedValue`], DESIGN.md §13) fitted after the kinematic
//! one, to the same returns of the same greedy pair.
//!
//! In the hover game the term's gradient is orthogonal to every input column (it reads the
//! position and attitude errors and the velocity error across the thrust axis), so, like
//! the kinematic term, it leaves the pair as it is and fitting it to what `V̂ + ψ_kin` still
//! misses of the pair's returns is policy evaluation with policy improvement a fixed point.
//! It is linear in its coefficients: each returning point gives the row
//! `γ(s) f(e₀)ᵀc = J - V̂ - ψ_kin`, weighted by `1/J`, so the least squares minimises the
//! relative errors of `V̂ + ψ_kin + ψ_act`.

use saddle_core::basis::{Basis, KinematicValue};
use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

use super::kinematic::FitStats;
use super::measure::Rollout;
use super::normal_equations::NormalEquations;
use super::{median, PretrainError};

/// The term with the parameters of `template` whose coefficients fit the returns
/// `rollouts` at `points` (the critic's value there as [`Rollout::predicted`]) after the
/// kinematic term `kinematic`. Rollouts that did not return are left out; too few rows, or
/// singular normal equations, are [`PretrainError::KinematicFit`].
pub fn fit_to_residuals(
    template: &UnactuatedValue,
    kinematic: &KinematicValue,
    points: &[[f64; 12]],
    rollouts: &[Rollout],
) -> Result<(UnactuatedValue, FitStats), PretrainError> {
    const NC: usize = UNACTUATED_FEATURES;
    let mut normal = NormalEquations::new(NC);
    let mut r = [0.0; NC];
    let before = |e0: &[f64; 12], ro: &Rollout| {
        let mut psi = [0.0];
        kinematic.eval(e0, &mut psi);
        ro.predicted + psi[0]
    };
    for (e0, ro) in points.iter().zip(rollouts) {
        let j = ro.actual;
        if !(j.is_finite() && j > 0.0) {
            continue;
        }
        let gate = template.regressors(e0, &mut r);
        for v in r.iter_mut() {
            *v *= gate;
        }
        normal.add(&r, j - before(e0, ro), 1.0 / (j * j));
    }
    let rows = normal.rows();
    let diverged = rollouts.iter().filter(|r| !r.actual.is_finite()).count();
    if rows < NC {
        return Err(PretrainError::KinematicFit { rows, diverged });
    }
    let c = normal
        .solve()
        .ok_or(PretrainError::KinematicFit { rows, diverged })?;
    let term = UnactuatedValue::new(
        template.yaw(),
        template.scales(),
        template.gate(),
        template.length(),
        c.as_slice(),
    )?;
    let mut rel: Vec<f64> = points
        .iter()
        .zip(rollouts)
        .filter(|(_, ro)| ro.actual.is_finite() && ro.actual > 0.0)
        .map(|(e0, ro)| {
            let mut psi = [0.0];
            term.eval(e0, &mut psi);
            (before(e0, ro) + psi[0] - ro.actual).abs() / ro.actual
        })
        .collect();
    let worst_error = rel.iter().copied().fold(0.0, f64::max);
    let stats = FitStats {
        rows,
        diverged,
        median_error: median(&mut rel),
        worst_error,
    };
    Ok((term, stats))
}
