//! Dormand-Prince 5(4) with PI step-size control (Hairer & Wanner's DOPRI5).
//!
//! The embedded pair: a 5th-order solution (propagated, "local extrapolation") and a
//! 4th-order one whose difference estimates the local error. Seven stages, the last one
//! evaluated at the new point and reused as the first stage of the next step (FSAL), so an
//! accepted step costs six right-hand-side evaluations.
//!
//! Step control (Hairer, Nørsett & Wanner I, §II.4; Hairer & Wanner II, §IV.2, the
//! Gustafsson/Söderlind PI controller): with the scaled RMS error `err` of the step,
//!
//! ```text
//!   h_new = h · clamp(safety · err^(-α) · err_prev^β, fac_min, fac_max),  α = 1/5 - 0.75 β
//! ```
//!
//! A step is accepted when `err <= 1`. After a rejection the next step may not grow, and a
//! rejected step is retried with the plain (I-controller) factor `safety · err^(-α)`, at
//! least `fac_min`.
//!
//! Allocation: all ten stage and work buffers are cloned from a template at
//! construction; [`Dopri5::integrate`] never allocates.

use super::OdeState;
use crate::check::{self, FieldError, Problem};
use crate::math::Real;

/// Butcher tableau of Dormand & Prince (1980), as in Hairer's `dopri5.f`.
mod tableau {
    use crate::math::Real;
    pub const C2: Real = 1.0 / 5.0;
    pub const C3: Real = 3.0 / 10.0;
    pub const C4: Real = 4.0 / 5.0;
    pub const C5: Real = 8.0 / 9.0;
    pub const A21: Real = 1.0 / 5.0;
    pub const A31: Real = 3.0 / 40.0;
    pub const A32: Real = 9.0 / 40.0;
    pub const A41: Real = 44.0 / 45.0;
    pub const A42: Real = -56.0 / 15.0;
    pub const A43: Real = 32.0 / 9.0;
    pub const A51: Real = 19372.0 / 6561.0;
    pub const A52: Real = -25360.0 / 2187.0;
    pub const A53: Real = 64448.0 / 6561.0;
    pub const A54: Real = -212.0 / 729.0;
    pub const A61: Real = 9017.0 / 3168.0;
    pub const A62: Real = -355.0 / 33.0;
    pub const A63: Real = 46732.0 / 5247.0;
    pub const A64: Real = 49.0 / 176.0;
    pub const A65: Real = -5103.0 / 18656.0;
    // 5th-order weights (row 7 of A: the FSAL stage is evaluated at the new solution).
    pub const A71: Real = 35.0 / 384.0;
    pub const A73: Real = 500.0 / 1113.0;
    pub const A74: Real = 125.0 / 192.0;
    pub const A75: Real = -2187.0 / 6784.0;
    pub const A76: Real = 11.0 / 84.0;
    // Error weights b - b̂ (5th minus 4th order).
    pub const E1: Real = 71.0 / 57600.0;
    pub const E3: Real = -71.0 / 16695.0;
    pub const E4: Real = 71.0 / 1920.0;
    pub const E5: Real = -17253.0 / 339200.0;
    pub const E6: Real = 22.0 / 525.0;
    pub const E7: Real = -1.0 / 40.0;
}

/// Tolerances and step-control parameters of [`Dopri5`].
///
/// Defaults follow Hairer's `dopri5.f` with its PI controller switched on (`beta = 0.04`).
/// With the `serde` feature, missing fields take their defaults and unknown fields are
/// rejected; call [`validate`](Dopri5Settings::validate) after deserialising.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Dopri5Settings {
    /// Relative tolerance (default `1e-6`). Finite, `> 0`; below about `1e-14` rounding
    /// dominates the error estimate and the step size may collapse.
    pub rtol: Real,
    /// Absolute tolerance (default `1e-9`). Finite, `> 0`.
    pub atol: Real,
    /// First step size; `0` (default) selects it automatically (Hairer's `hinit`, one extra
    /// evaluation). Finite, `>= 0`.
    pub h_init: Real,
    /// Largest step size (default `+inf`: only the interval length limits it). `> 0`.
    pub h_max: Real,
    /// Safety factor on the optimal step (default `0.9`). In `(0, 1]`.
    pub safety: Real,
    /// Smallest step-size ratio per step (default `0.2`). In `(0, 1)`.
    pub fac_min: Real,
    /// Largest step-size ratio per step (default `10`). Finite, `> 1`.
    pub fac_max: Real,
    /// PI controller exponent `β` on the previous error (default `0.04`; `0` is the classic
    /// I controller). In `[0, 0.2)`, so that `α = 0.2 - 0.75 β > 0`.
    pub beta: Real,
    /// Largest number of attempted steps per [`Dopri5::integrate`] call (default `100_000`).
    /// `>= 1`.
    pub max_steps: usize,
    /// Start each call with the step proposed at the end of the previous call instead of the
    /// automatic initial step (default `false`). Useful in a control loop that integrates one
    /// period at a time. `h_init > 0` takes precedence.
    pub warm_start: bool,
}

impl Default for Dopri5Settings {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: 1e-9,
            h_init: 0.0,
            h_max: Real::INFINITY,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
            max_steps: 100_000,
            warm_start: false,
        }
    }
}

impl Dopri5Settings {
    /// Tolerances `rtol`, `atol` with the other settings at their defaults.
    pub fn with_tolerances(rtol: Real, atol: Real) -> Self {
        Self {
            rtol,
            atol,
            ..Self::default()
        }
    }

    /// Checks every field; the error names the first offending one (by its field name,
    /// `rtol`, `fac_min`, ...).
    pub fn validate(&self) -> Result<(), FieldError> {
        // A subnormal tolerance is refused with the other non-positive ones: the scaled
        // error `|e| / (atol + rtol |y|)` would overflow.
        check::positive("rtol", self.rtol)?;
        check::positive("atol", self.atol)?;
        check::non_negative("h_init", self.h_init)?;
        check::positive_bound("h_max", self.h_max)?;
        // Comparisons are written so that NaN fails them.
        let interval = |field: &'static str, value: Real, ok: bool, interval: &str| {
            if ok {
                Ok(())
            } else {
                Err(FieldError::invalid(
                    field,
                    alloc::format!("must be in {interval}, got {value}"),
                ))
            }
        };
        interval(
            "safety",
            self.safety,
            self.safety > 0.0 && self.safety <= 1.0,
            "(0, 1]",
        )?;
        if !(self.fac_min > 0.0 && self.fac_min < 1.0) {
            return Err(FieldError::new(
                "fac_min",
                Problem::OutOfRange {
                    lower: 0.0,
                    upper: 1.0,
                    value: self.fac_min,
                },
            ));
        }
        interval(
            "fac_max",
            self.fac_max,
            self.fac_max.is_finite() && self.fac_max > 1.0,
            "(1, inf)",
        )?;
        interval(
            "beta",
            self.beta,
            self.beta >= 0.0 && self.beta < 0.2,
            "[0, 0.2) (so that alpha = 0.2 - 0.75 beta > 0)",
        )?;
        if self.max_steps == 0 {
            return Err(FieldError::new("max_steps", Problem::Zero));
        }
        Ok(())
    }
}

/// How an [`Dopri5::integrate`] call ended. Only `Success` reaches `t1`; otherwise the state
/// is left at [`Dopri5Report::t`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dopri5Status {
    /// Reached `t1` within tolerance.
    Success,
    /// [`Dopri5Settings::max_steps`] attempted steps did not reach `t1`.
    MaxSteps,
    /// The step size fell below the rounding level of `t` (`0.1 |h| <= eps |t|`): the
    /// problem is too stiff or singular for the tolerances.
    StepTooSmall,
    /// The right-hand side or the solution became non-finite (NaN or ±inf) and shrinking the
    /// step did not help, or `t0`/`t1` is not finite.
    NonFinite,
}

/// Work counters of one [`Dopri5::integrate`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dopri5Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (error estimate above tolerance or non-finite).
    pub rejected: usize,
    /// Right-hand-side evaluations: 1 (start) + 1 (automatic initial step) + 6 per attempt.
    pub fevals: usize,
    /// Size of the last accepted step (`0` if none); positive whatever the direction.
    pub last_h: Real,
    /// Step size proposed for a continuation (what `warm_start` uses next time).
    pub h_next: Real,
}

/// Outcome of [`Dopri5::integrate`]: a status value with diagnostics, never a panic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dopri5Report {
    /// How the call ended.
    pub status: Dopri5Status,
    /// The time the state was advanced to (`t1` on success).
    pub t: Real,
    /// Work counters.
    pub stats: Dopri5Stats,
}

impl Dopri5Report {
    /// True when `t1` was reached.
    pub fn is_success(&self) -> bool {
        self.status == Dopri5Status::Success
    }
}

/// Adaptive Dormand-Prince 5(4) integrator with its buffers owned once.
///
/// ```
/// use saddle_core::integrate::{Dopri5, Dopri5Settings, Dopri5Status};
///
/// // y' = -y from y(0) = 1: y(2) = e⁻².
/// let mut y = [1.0];
/// let mut dp = Dopri5::new(&y, Dopri5Settings::with_tolerances(1e-10, 1e-12)).unwrap();
/// let report = dp.integrate(|_t, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = -y[0], 0.0, &mut y, 2.0);
/// assert_eq!(report.status, Dopri5Status::Success);
/// assert!((y[0] - (-2.0f64).exp()).abs() < 1e-10);
/// ```
#[derive(Clone, Debug)]
pub struct Dopri5<S> {
    settings: Dopri5Settings,
    k1: S,
    k2: S,
    k3: S,
    k4: S,
    k5: S,
    k6: S,
    k7: S,
    stage: S,
    y_new: S,
    err: S,
    /// Step proposed at the end of the last call (0 before the first).
    h_next: Real,
}

impl<S: OdeState> Dopri5<S> {
    /// Validates `settings` and sizes the buffers from `template` (its values are irrelevant).
    pub fn new(template: &S, settings: Dopri5Settings) -> Result<Self, FieldError> {
        settings.validate()?;
        Ok(Self {
            settings,
            k1: template.clone(),
            k2: template.clone(),
            k3: template.clone(),
            k4: template.clone(),
            k5: template.clone(),
            k6: template.clone(),
            k7: template.clone(),
            stage: template.clone(),
            y_new: template.clone(),
            err: template.clone(),
            h_next: 0.0,
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> &Dopri5Settings {
        &self.settings
    }

    /// Forgets the step proposed by the previous call, so the next call with
    /// `warm_start` selects its first step afresh (e.g. after a state reset).
    pub fn reset(&mut self) {
        self.h_next = 0.0;
    }

    /// Initial step size (Hairer, Nørsett & Wanner I, §II.4, "starting step size"): balance
    /// `h^5 · max(‖y'‖, ‖y''‖) = 0.01` using one explicit Euler step to estimate `y''`.
    /// `self.k1` must hold `f(t0, y)`. Costs one evaluation.
    fn initial_step<F>(&mut self, f: &mut F, t0: Real, y: &S, dir: Real, h_cap: Real) -> Real
    where
        F: FnMut(Real, &S, &mut S),
    {
        let (atol, rtol) = (self.settings.atol, self.settings.rtol);
        let d0 = y.scaled_rms_norm(y, y, atol, rtol);
        let d1 = self.k1.scaled_rms_norm(y, y, atol, rtol);
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(h_cap);
        self.stage.assign(y);
        self.stage.axpy(dir * h0, &self.k1);
        f(t0 + dir * h0, &self.stage, &mut self.k2);
        // k2 <- (f(t0 + h0, y + h0 y') - y'(t0)) / h0 ≈ y''.
        self.err.assign(&self.k2);
        self.err.axpy(-1.0, &self.k1);
        let d2 = self.err.scaled_rms_norm(y, y, atol, rtol) / h0;
        let dmax = d1.max(d2);
        let h1 = if dmax <= 1e-15 || !dmax.is_finite() {
            (1e-6 as Real).max(h0 * 1e-3)
        } else {
            libm::pow(0.01 / dmax, 0.2)
        };
        (100.0 * h0).min(h1).min(h_cap)
    }

    /// Integrates `y' = f(t, y)` from `t0` to `t1` (either direction), advancing `y` in place.
    ///
    /// `f(t, y, dy)` writes `dy = y'(t)`. The outcome is a status value with statistics:
    /// on anything but [`Dopri5Status::Success`] `y` holds the solution at the returned `t`.
    pub fn integrate<F>(&mut self, mut f: F, t0: Real, y: &mut S, t1: Real) -> Dopri5Report
    where
        F: FnMut(Real, &S, &mut S),
    {
        use tableau::*;
        let st = self.settings;
        let mut stats = Dopri5Stats::default();
        let report = |status, t, stats| Dopri5Report { status, t, stats };
        if !(t0.is_finite() && t1.is_finite()) {
            return report(Dopri5Status::NonFinite, t0, stats);
        }
        if t0 == t1 {
            stats.h_next = self.h_next;
            return report(Dopri5Status::Success, t0, stats);
        }
        let dir: Real = if t1 > t0 { 1.0 } else { -1.0 };
        let span = (t1 - t0).abs();
        let h_max = st.h_max.min(span);

        f(t0, y, &mut self.k1);
        stats.fevals += 1;
        if !(self.k1.all_finite() && y.all_finite()) {
            return report(Dopri5Status::NonFinite, t0, stats);
        }

        let mut h = if st.h_init > 0.0 {
            st.h_init
        } else if st.warm_start && self.h_next > 0.0 {
            self.h_next
        } else {
            stats.fevals += 1;
            self.initial_step(&mut f, t0, y, dir, h_max)
        }
        .min(h_max);

        let alpha = 0.2 - 0.75 * st.beta;
        let mut err_prev: Real = 1e-4;
        let mut rejected_last = false;
        let mut nonfinite_last = false;
        let mut t = t0;
        let mut attempts = 0usize;

        loop {
            if attempts >= st.max_steps {
                self.h_next = h;
                stats.h_next = h;
                return report(Dopri5Status::MaxSteps, t, stats);
            }
            if 0.1 * h <= Real::EPSILON * t.abs() || h < Real::MIN_POSITIVE {
                self.h_next = h;
                stats.h_next = h;
                let status = if nonfinite_last {
                    Dopri5Status::NonFinite
                } else {
                    Dopri5Status::StepTooSmall
                };
                return report(status, t, stats);
            }
            // Stretch the last step to land exactly on t1 rather than leave a sliver.
            let last = (t + dir * 1.01 * h - t1) * dir >= 0.0;
            if last {
                h = (t1 - t).abs();
            }
            attempts += 1;
            let hs = dir * h;

            // Stages 2-6.
            self.stage.assign(y);
            self.stage.axpy(hs * A21, &self.k1);
            f(t + C2 * hs, &self.stage, &mut self.k2);
            self.stage.assign(y);
            self.stage.axpy(hs * A31, &self.k1);
            self.stage.axpy(hs * A32, &self.k2);
            f(t + C3 * hs, &self.stage, &mut self.k3);
            self.stage.assign(y);
            self.stage.axpy(hs * A41, &self.k1);
            self.stage.axpy(hs * A42, &self.k2);
            self.stage.axpy(hs * A43, &self.k3);
            f(t + C4 * hs, &self.stage, &mut self.k4);
            self.stage.assign(y);
            self.stage.axpy(hs * A51, &self.k1);
            self.stage.axpy(hs * A52, &self.k2);
            self.stage.axpy(hs * A53, &self.k3);
            self.stage.axpy(hs * A54, &self.k4);
            f(t + C5 * hs, &self.stage, &mut self.k5);
            self.stage.assign(y);
            self.stage.axpy(hs * A61, &self.k1);
            self.stage.axpy(hs * A62, &self.k2);
            self.stage.axpy(hs * A63, &self.k3);
            self.stage.axpy(hs * A64, &self.k4);
            self.stage.axpy(hs * A65, &self.k5);
            let t_new = if last { t1 } else { t + hs };
            f(t + hs, &self.stage, &mut self.k6);
            // 5th-order solution and the FSAL stage at it.
            self.y_new.assign(y);
            self.y_new.axpy(hs * A71, &self.k1);
            self.y_new.axpy(hs * A73, &self.k3);
            self.y_new.axpy(hs * A74, &self.k4);
            self.y_new.axpy(hs * A75, &self.k5);
            self.y_new.axpy(hs * A76, &self.k6);
            f(t + hs, &self.y_new, &mut self.k7);
            stats.fevals += 6;
            // Local error estimate h Σ (b - b̂)ᵢ kᵢ = h E1 (k1 + Σ (Eᵢ/E1) kᵢ): the norm is
            // homogeneous, so the tiny factor h E1 is applied to the norm, not the buffer.
            self.err.assign(&self.k1);
            self.err.axpy(E3 / E1, &self.k3);
            self.err.axpy(E4 / E1, &self.k4);
            self.err.axpy(E5 / E1, &self.k5);
            self.err.axpy(E6 / E1, &self.k6);
            self.err.axpy(E7 / E1, &self.k7);
            let err = (h * E1) * self.err.scaled_rms_norm(y, &self.y_new, st.atol, st.rtol);

            if !err.is_finite() || !self.k7.all_finite() {
                // Overflow or NaN inside the step: retreat hard and retry.
                stats.rejected += 1;
                rejected_last = true;
                nonfinite_last = true;
                h *= st.fac_min;
                continue;
            }
            nonfinite_last = false;
            let err_pow = libm::pow(err, alpha);
            if err <= 1.0 {
                // PI factor safety · err^-α · err_prev^β, clamped.
                let fac = (st.safety / err_pow * libm::pow(err_prev, st.beta))
                    .clamp(st.fac_min, if rejected_last { 1.0 } else { st.fac_max });
                err_prev = err.max(1e-4);
                stats.accepted += 1;
                stats.last_h = h;
                core::mem::swap(&mut self.k1, &mut self.k7);
                y.assign(&self.y_new);
                t = t_new;
                rejected_last = false;
                let h_new = (h * fac).min(st.h_max);
                if last {
                    self.h_next = h_new;
                    stats.h_next = h_new;
                    return report(Dopri5Status::Success, t, stats);
                }
                h = h_new.min(h_max);
            } else {
                // I-controller shrink, at most by fac_min.
                let fac = (st.safety / err_pow).max(st.fac_min);
                stats.rejected += 1;
                rejected_last = true;
                h *= fac;
            }
        }
    }
}
