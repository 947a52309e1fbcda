//! The L2-gain inequality of eq. (62) with its storage term, checked where it applies.
//!
//! Along any trajectory, with storage (value) `V` and supply `γ²|u_a|² − Q(e) − R_s(u_o)`,
//! the dissipation inequality from a start time `t₀` reads
//!
//! ```text
//!   s(t₀, t) = V(e(t₀)) + γ² ∫_{t₀}^{t} |u_a|² − ∫_{t₀}^{t} (Q + R_s)  ≥  V(e(t))  ≥  0.
//! ```
//!
//! It holds for the game's value and the operator's saddle-point policy (integrate the HJI
//! equation along the trajectory: `s(t₀, t) − V(e(t)) = γ² ∫ |u_a − u_a*|²`), so two things
//! follow that decide how it can be measured:
//! - it is a statement about the region where the controller *is* the saddle-point policy of
//!   its `V̂`. The learned controller clips the error it feeds its policy (the tilt-limit
//!   mechanism); outside the clip box the policy is not the game's and the quadratic `V̂` does
//!   not bound the cost of the constrained transfer (measured on the paper's 24 m start: slack
//!   −1411). So the check starts at the *entry* into the region — the first sample after which
//!   the error stays inside it — with `V̂` there;
//! - against the worst-case adversary itself (`u_a = u_a*`, the paper's "learned adversary
//!   acting throughout") it is an *equality* up to the critic's approximation error: the slack
//!   is then expected near `V̂(e(t))`, not comfortably positive, and its sign at the level of
//!   that error carries no meaning. [`Dissipation::worst_start`] shows that level. A strict
//!   margin appears only against other adversaries (the attenuation test, `e(0) = 0`).

use crate::report::trace::{Trace, N_STATE};

/// The dissipation inequality measured on a trace (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dissipation {
    /// Entry into the region: the first sample time after which the error stays inside, s.
    pub from_s: f64,
    /// `V̂(e(t₀))` at the entry.
    pub storage_at_entry: f64,
    /// `s(t₀, T)` at the end of the trace.
    pub slack: f64,
    /// `min_t s(t₀, t)` over the samples from the entry on: the inequality must *stay* ≥ 0.
    pub min_running_slack: f64,
    /// `min_{t₀' ≥ t₀, t ≥ t₀'} s(t₀', t)`: the worst slack from any start inside the region
    /// (the level of the approximation error when the adversary is the worst case).
    pub worst_start: f64,
}

/// The dissipation inequality of `trace` inside `region` (half-widths of a box on the error
/// `e` of eq. 12; `INFINITY` leaves a component free), storage from `trace.value`.
///
/// `None` when the trace has no value column, ends outside the region, or the storage at
/// the entry is not finite.
pub fn dissipation(trace: &Trace, gamma: f64, region: &[f64; N_STATE]) -> Option<Dissipation> {
    let n = trace.len();
    if n == 0 || trace.value.len() != n {
        return None;
    }
    let inside = |k: usize| {
        trace
            .error(k)
            .iter()
            .zip(region)
            .all(|(e, b)| e.abs() <= *b)
    };
    let entry = (0..n).rev().take_while(|&k| inside(k)).last()?;
    let v0 = trace.value[entry];
    if !v0.is_finite() {
        return None;
    }
    let g2 = gamma * gamma;
    // D(t) = γ² E(t) − C(t): s(t₀, t) = V̂(t₀) − D(t₀) + D(t).
    let d = |k: usize| g2 * trace.adversary_energy[k] - trace.cost[k];
    let slack = v0 - d(entry) + d(n - 1);
    let min_d = (entry..n).map(d).fold(f64::INFINITY, f64::min);
    let min_running_slack = v0 - d(entry) + min_d;
    // Worst start: min over t₀' of V̂(t₀') − D(t₀') + min_{t ≥ t₀'} D(t), by a suffix minimum.
    let mut suffix_min = f64::INFINITY;
    let mut worst_start = f64::INFINITY;
    for k in (entry..n).rev() {
        suffix_min = suffix_min.min(d(k));
        let v = trace.value[k];
        if v.is_finite() {
            worst_start = worst_start.min(v - d(k) + suffix_min);
        }
    }
    Some(Dissipation {
        from_s: trace.t[entry],
        storage_at_entry: v0,
        slack,
        min_running_slack,
        worst_start,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scalar-like trace: position error `x(t) = a e^{−t}` (entering a 1 m box at
    /// `t = ln a`), storage `V = p x²`, cost rate `q x²`, adversary energy rate `w x²`.
    /// Then `s(t₀, t) = p x₀² + (γ² w − q)(x₀² − x²)/2`, known in closed form.
    fn decaying(a: f64, p: f64, q: f64, w: f64) -> (Trace, f64) {
        let mut tr = Trace::new("decay", "decay");
        let dt = 1e-3;
        let (mut cost, mut energy) = (0.0, 0.0);
        let mut prev: Option<f64> = None;
        for k in 0..=8000 {
            let t = k as f64 * dt;
            let x = a * (-t).exp();
            if let Some(xp) = prev {
                // Exact integrals of x² over the step: (xp² − x²)/2.
                cost += q * (xp * xp - x * x) / 2.0;
                energy += w * (xp * xp - x * x) / 2.0;
            }
            prev = Some(x);
            let mut s = [0.0; N_STATE];
            s[0] = x;
            tr.push(t, s, [0.0; N_STATE], [0.0; 4], [0.0; 4], cost, energy);
            tr.value.push(p * x * x);
        }
        (tr, dt)
    }

    #[test]
    fn slack_matches_the_closed_form_from_the_region_entry() {
        // p + (γ² w − q)/2 = 0.33 > 0: the inequality holds from every start.
        let (a, p, q, w, gamma) = (5.0, 0.5, 0.5, 0.01, 4.0);
        let (tr, dt) = decaying(a, p, q, w);
        let mut region = [f64::INFINITY; N_STATE];
        region[0] = 1.0;
        let d = dissipation(&tr, gamma, &region).unwrap();
        // Entry at the first sample with x ≤ 1: t = ln 5 rounded up to the grid.
        let t_in = (a.ln() / dt).ceil() * dt;
        assert!((d.from_s - t_in).abs() < 1e-9, "{}", d.from_s);
        let x0 = a * (-d.from_s).exp();
        let x_end = a * (-8.0_f64).exp();
        let k = gamma * gamma * w - q; // −0.34: the supply is negative, the slack decreases
        let expect = p * x0 * x0 + k * (x0 * x0 - x_end * x_end) / 2.0;
        // Integrals are exact per step (closed form), so only rounding of sums: 1e-12.
        assert!((d.slack - expect).abs() < 1e-12, "{} vs {expect}", d.slack);
        assert!((d.storage_at_entry - p * x0 * x0).abs() < 1e-15);
        // The slack decreases monotonically: its minimum is at the end.
        assert!((d.min_running_slack - d.slack).abs() < 1e-12);
        // From a later start t₀': (p + k/2) x₀'² − k x_end²/2, smallest at the last sample,
        // where it is V(e(T)) = p x_end².
        assert!((d.worst_start - p * x_end * x_end).abs() < 1e-12);
        // With q = 4, p + k/2 = −1.42 < 0: the inequality fails and the check must show it.
        let (tr, _) = decaying(a, 0.5, 4.0, 0.01);
        let bad = dissipation(&tr, gamma, &region).unwrap();
        assert!(bad.slack < 0.0 && bad.min_running_slack < 0.0);
    }

    #[test]
    fn no_entry_no_value_no_result() {
        let (tr, _) = decaying(5.0, 0.5, 0.5, 0.01);
        let mut region = [f64::INFINITY; N_STATE];
        // A box the trace never enters at its end.
        region[0] = 1e-9;
        assert!(dissipation(&tr, 4.0, &region).is_none());
        let mut no_value = tr.clone();
        no_value.value.clear();
        assert!(dissipation(&no_value, 4.0, &[f64::INFINITY; N_STATE]).is_none());
        // An unbounded region is entered at the first sample.
        let d = dissipation(&tr, 4.0, &[f64::INFINITY; N_STATE]).unwrap();
        assert_eq!(d.from_s, 0.0);
    }
}
