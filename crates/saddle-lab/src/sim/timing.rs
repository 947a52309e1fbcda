//! Where a flight's wall time goes: the loop's parts timed by laps of one monotonic clock.
//!
//! The loop calls its stopwatch's `lap` after each part of a control period; the time since
//! the previous lap is charged to that part. In a default run every lap is a no-op: no clock
//! is read and the controller is not asked what it did; a timed run ([`crate::sim::Sim::set_timing`]) reads `Instant` once per lap,
//! six times per period.
//!
//! A control call is charged by what it did, from the controller's [`WorkDone`] counts
//! before and after it: a *policy period* (policy, learner step), a period that also offered
//! a point to the history stack, or one that also recomputed the least-squares target (with
//! or without an offer). The cost of an offer or a target update is reported as the extra
//! over the mean policy period, so the budget adds up to the loop's wall time.

use std::time::Instant;

use saddle_quad::control::{Controller, WorkDone};
use serde::{Deserialize, Serialize};

/// A part of the control period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The reference and its feed-forward (eq. 11), the error, divergence checks, cost.
    Reference,
    /// The adversary, exogenous signals, the adversary map, wind and faults, the mixer.
    Perturbation,
    /// Log rows and the observer (CSV writing).
    Logging,
    /// The plant's RK4 steps.
    Plant,
}

/// Wall time of a flight by part (s) and the controller's calls by kind.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LoopTiming {
    /// Reference, feed-forward, error and checks.
    pub reference: f64,
    /// Controller calls that only evaluated the policy and advanced the learner.
    pub policy: f64,
    /// Their number.
    pub policy_calls: usize,
    /// Controller calls that also offered a stack point (no target update).
    pub offer: f64,
    /// Their number.
    pub offer_calls: usize,
    /// Controller calls that also recomputed the least-squares target.
    pub target: f64,
    /// Their number.
    pub target_calls: usize,
    /// Adversary, signals, map, wind, faults, mixer.
    pub perturbation: f64,
    /// Log rows and observer.
    pub logging: f64,
    /// Plant integration.
    pub plant: f64,
}

impl LoopTiming {
    /// The sum of the parts (s).
    pub fn total(&self) -> f64 {
        self.reference
            + self.policy
            + self.offer
            + self.target
            + self.perturbation
            + self.logging
            + self.plant
    }

    /// Mean wall time of a policy period (s); 0 with none.
    pub fn policy_mean(&self) -> f64 {
        if self.policy_calls == 0 {
            0.0
        } else {
            self.policy / self.policy_calls as f64
        }
    }

    /// The budget: `(line, seconds)`, adding up to [`total`](Self::total). Offers and
    /// targets are their extra over the mean policy period; the policy line holds every
    /// call's policy share.
    pub fn budget(&self) -> [(&'static str, f64); 7] {
        let mean = self.policy_mean();
        let offer_extra = self.offer - mean * self.offer_calls as f64;
        let target_extra = self.target - mean * self.target_calls as f64;
        let calls = (self.policy_calls + self.offer_calls + self.target_calls) as f64;
        [
            ("plant (RK4 steps)", self.plant),
            ("reference, feed-forward, error", self.reference),
            (
                "controller: error system, actors, learner step",
                mean * calls,
            ),
            ("controller: stack offers alone (extra)", offer_extra),
            (
                "controller: least-squares targets, with offers (extra)",
                target_extra,
            ),
            ("adversary, perturbations, mixer", self.perturbation),
            ("logging", self.logging),
        ]
    }
}

/// Charges the time since the last lap to a part of the loop.
pub(crate) trait Stopwatch {
    /// Starts the clock (the loop's first period begins).
    fn start(&mut self);
    /// Ends the current part.
    fn lap(&mut self, part: Part);
    /// Notes what `controller` has done so far, just before its call.
    fn before_controller(&mut self, controller: &dyn Controller);
    /// Ends `controller`'s call, charged by what it did during it.
    fn after_controller(&mut self, controller: &dyn Controller);
    /// The timing so far, if this stopwatch keeps one.
    fn timing(&self) -> Option<LoopTiming>;
}

/// Reads no clock and asks the controller nothing.
pub(crate) struct NoStopwatch;

impl Stopwatch for NoStopwatch {
    #[inline(always)]
    fn start(&mut self) {}
    #[inline(always)]
    fn lap(&mut self, _: Part) {}
    #[inline(always)]
    fn before_controller(&mut self, _: &dyn Controller) {}
    #[inline(always)]
    fn after_controller(&mut self, _: &dyn Controller) {}
    fn timing(&self) -> Option<LoopTiming> {
        None
    }
}

/// Laps of `Instant`.
pub(crate) struct WallStopwatch {
    last: Instant,
    work: WorkDone,
    timing: LoopTiming,
}

impl WallStopwatch {
    pub(crate) fn new() -> Self {
        Self {
            last: Instant::now(),
            work: WorkDone::default(),
            timing: LoopTiming::default(),
        }
    }

    fn split(&mut self) -> f64 {
        let now = Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64();
        self.last = now;
        dt
    }

    /// Charges the time since the last lap to a controller call that went from `before` to
    /// `after`.
    fn charge_controller(&mut self, before: WorkDone, after: WorkDone) {
        let dt = self.split();
        let t = &mut self.timing;
        if after.target_updates > before.target_updates {
            t.target += dt;
            t.target_calls += 1;
        } else if after.stack_offers > before.stack_offers {
            t.offer += dt;
            t.offer_calls += 1;
        } else {
            t.policy += dt;
            t.policy_calls += 1;
        }
    }
}

impl Stopwatch for WallStopwatch {
    fn start(&mut self) {
        self.last = Instant::now();
    }

    fn lap(&mut self, part: Part) {
        let dt = self.split();
        let t = &mut self.timing;
        match part {
            Part::Reference => t.reference += dt,
            Part::Perturbation => t.perturbation += dt,
            Part::Logging => t.logging += dt,
            Part::Plant => t.plant += dt,
        }
    }

    fn before_controller(&mut self, controller: &dyn Controller) {
        self.work = controller.work_done();
    }

    fn after_controller(&mut self, controller: &dyn Controller) {
        let before = self.work;
        self.charge_controller(before, controller.work_done());
    }

    fn timing(&self) -> Option<LoopTiming> {
        Some(self.timing.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_adds_up_to_the_total_and_charges_extras() {
        let t = LoopTiming {
            reference: 0.1,
            policy: 2.0,
            policy_calls: 100,
            offer: 0.5,
            offer_calls: 5,
            target: 1.2,
            target_calls: 10,
            perturbation: 0.2,
            logging: 0.3,
            plant: 0.4,
        };
        let sum: f64 = t.budget().iter().map(|(_, s)| s).sum();
        // Sums of a few decimals: exact to rounding.
        assert!((sum - t.total()).abs() < 1e-12);
        // Mean policy period 0.02 s: offers 0.5 - 5·0.02, targets 1.2 - 10·0.02.
        assert!((t.budget()[3].1 - 0.4).abs() < 1e-12);
        assert!((t.budget()[4].1 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn controller_calls_are_charged_by_their_work() {
        let mut w = WallStopwatch::new();
        let none = WorkDone::default();
        let offered = WorkDone {
            stack_offers: 1,
            target_updates: 0,
        };
        let both = WorkDone {
            stack_offers: 2,
            target_updates: 1,
        };
        w.charge_controller(none, none);
        w.charge_controller(none, offered);
        w.charge_controller(offered, both);
        w.lap(Part::Plant);
        let t = w.timing().unwrap();
        assert_eq!((t.policy_calls, t.offer_calls, t.target_calls), (1, 1, 1));
        assert!(NoStopwatch.timing().is_none());
    }
}
