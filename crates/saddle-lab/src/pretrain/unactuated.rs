//! The unactuated value term ([`UnactuatedValue`], DESIGN.md §13), fitted in place of the
//! kinematic one to the same returns of the same greedy pair.
//!
//! In the hover game the term's gradient is orthogonal to every input column (it reads the
//! position and attitude errors and the velocity error across the thrust axis), so, like
//! the kinematic term, it leaves the pair as it is, and fitting it to what `V̂` misses of the
//! pair's returns is policy evaluation with policy improvement a fixed point. It is linear in
//! its coefficients: each returning point gives the row `γ(s) f(e₀)ᵀc = J - V̂` in units of
//! `J`, and the fit is the least absolute deviations of those rows, the loss whose median
//! the value check reports. The returns' errors have a heavy tail (a few points off by half
//! the return), which squares would weigh as much as the bulk. It is solved by iteratively
//! reweighted least squares (each row weighted by `1/max(|r|, 1e-4)` on its square from the
//! previous residual `r`, from the least-squares start, [`LAD_ITERATIONS`] times): each pass
//! minimises a quadratic that majorises the absolute value (smoothed below the floor) at the
//! previous residuals, so the loss does not increase from pass to pass.

use saddle_quad::unactuated_value::{UnactuatedValue, UNACTUATED_FEATURES};

use super::kinematic::FitStats;
use super::measure::Rollout;
use super::normal_equations::NormalEquations;
use super::PretrainError;

/// Reweighted least-squares passes of the least absolute deviations.
pub const LAD_ITERATIONS: usize = 40;

/// The floor of a relative residual in the reweighting (a row fitted to better than this is
/// weighted as if it were this far off, so no weight is unbounded).
const LAD_FLOOR: f64 = 1e-4;

/// The term with the parameters of `template` whose coefficients fit the returns
/// `rollouts` at `points` (the critic's value there as [`Rollout::predicted`]). Rollouts
/// that did not return are left out; too few rows, or singular normal equations, are
/// [`PretrainError::KinematicFit`].
pub fn fit_to_returns(
    template: &UnactuatedValue,
    points: &[[f64; 12]],
    rollouts: &[Rollout],
) -> Result<(UnactuatedValue, FitStats), PretrainError> {
    const NC: usize = UNACTUATED_FEATURES;
    // The rows in units of the return: γ f(e₀)/J and (J - V̂)/J.
    let mut rows: Vec<([f64; NC], f64)> = Vec::new();
    for (e0, ro) in points.iter().zip(rollouts) {
        let j = ro.actual;
        if !(j.is_finite() && j > 0.0) {
            continue;
        }
        let mut r = [0.0; NC];
        let gate = template.regressors(e0, &mut r);
        for v in r.iter_mut() {
            *v *= gate / j;
        }
        rows.push((r, (j - ro.predicted) / j));
    }
    let diverged = rollouts.iter().filter(|r| !r.actual.is_finite()).count();
    let n = rows.len();
    if n < NC {
        return Err(PretrainError::KinematicFit { rows: n, diverged });
    }
    let singular = || PretrainError::KinematicFit { rows: n, diverged };
    let solve = |weight: &dyn Fn(usize) -> f64| {
        let mut normal = NormalEquations::new(NC);
        for (i, (r, y)) in rows.iter().enumerate() {
            normal.add(r, *y, weight(i));
        }
        normal.solve()
    };
    let mut c = solve(&|_| 1.0).ok_or_else(singular)?;
    for _ in 0..LAD_ITERATIONS {
        let residual: Vec<f64> = rows
            .iter()
            .map(|(r, y)| (r.iter().zip(c.iter()).map(|(a, b)| a * b).sum::<f64>() - y).abs())
            .collect();
        c = solve(&|i| 1.0 / residual[i].max(LAD_FLOOR)).ok_or_else(singular)?;
    }
    let term = UnactuatedValue::new(
        template.yaw(),
        template.scales(),
        template.gate(),
        template.length(),
        c.as_slice(),
    )?;
    let stats = FitStats::of(&term, points, rollouts, n, diverged);
    Ok((term, stats))
}
