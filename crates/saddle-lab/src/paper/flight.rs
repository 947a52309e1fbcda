//! The [`Backend`] that flies the studies: each run's scenario file through
//! [`crate::scenario::fly::fly_chain`], the path `saddle run` takes, so a paper run and
//! `saddle run scenarios/paper/<run>.toml` give the same log bytes.

use super::{Backend, Flown, RunSpec, ValueCheck};
use crate::pretrain::measure::{
    check_file, check_file_saturated, check_file_unactuated, FileCheck, RolloutSettings,
};
use crate::report::{Settings, Study, Trace, ValueCheckRow, ValueFigure};
use crate::scenario::fly::{self, FlyError};
use crate::scenario::learner::preset_settings;
use crate::scenario::{ControllerKind, LearnedPreset, Scenario};
use crate::sim::{Log, SimStatus};
use rayon::prelude::*;
use saddle_quad::controllers::learned::{Learning, ERROR_CLIP};
use std::path::Path;

/// Flies every run as its scenario file says (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct ScenarioBackend;

/// The sim's log as a report trace (the first four adversary channels: the matched map).
pub fn trace_of(log: &Log, name: &str, label: &str) -> Trace {
    let mut tr = Trace::new(name, label);
    for r in &log.rows {
        let ua = [r.u_a[0], r.u_a[1], r.u_a[2], r.u_a[3]];
        tr.push(
            r.t,
            r.state,
            r.desired,
            r.u_o,
            ua,
            r.cost_integral,
            r.ua_energy,
        );
    }
    if log.rows.iter().any(|r| r.value.is_some()) {
        tr.value = log
            .rows
            .iter()
            .map(|r| r.value.unwrap_or(f64::NAN))
            .collect();
    }
    tr
}

fn divergence(status: &SimStatus) -> Option<String> {
    match status {
        SimStatus::Diverged { t, check, .. } => Some(format!("t = {t:.2} s: {check:?}")),
        SimStatus::Completed | SimStatus::Crashed { .. } => None,
    }
}

fn crash(status: &SimStatus) -> Option<String> {
    match status {
        SimStatus::Crashed {
            t, contact_speed, ..
        } => Some(format!("t = {t:.2} s at {contact_speed:.2} m/s")),
        SimStatus::Completed | SimStatus::Diverged { .. } => None,
    }
}

impl Backend for ScenarioBackend {
    /// The report's settings table, from the main run's file (the first run if there is no
    /// `main`).
    fn settings(&self, runs: &[RunSpec]) -> Settings {
        let main = runs
            .iter()
            .find(|r| r.study == Study::Main)
            .or(runs.first());
        let (c, sim, output) = match main {
            Some(r) => (
                r.scenario.controller.clone(),
                r.scenario.sim.clone(),
                r.scenario.output.clone(),
            ),
            None => Default::default(),
        };
        let learner = preset_settings(LearnedPreset::PolicyIteration, None).learner;
        let bounds = main.map(|r| crate::scenario::fly::resolved_bounds(&r.scenario));
        Settings {
            vehicle: "Parrot Bebop 2 (BebopS parameters), drag and motor lag on".into(),
            tilt_limit_deg: c.tilt_limit_deg,
            u_bar: bounds.map(|b| b.0),
            adversary_bound: bounds.map(|b| b.1),
            tilt_mechanism: format!(
                "learned: error fed to the policy clipped to {:?} (horizontal position, vertical, \
                 horizontal velocity, vertical velocity); baselines: thrust-vector cap at the tilt limit",
                [ERROR_CLIP[0], ERROR_CLIP[2], ERROR_CLIP[6], ERROR_CLIP[8]]
            ),
            gamma: c.gamma,
            learning_rates: [learner.alpha, learner.alpha_uo, learner.alpha_ua],
            exploration_s: learner.exploration.until,
            control_rate_hz: 1.0 / sim.control_period,
            plant_step_s: sim.plant_step,
            log_rate_hz: output.rate_hz,
            duration_s: sim.duration,
            window_s: sim.metrics_window,
            adversary: "learned worst case (eqs 45, 52), actuator-matched k = g, acting throughout; \
                 baselines study: the hover-GARE worst case γ⁻² kᵀPe for every controller"
                .into(),
            reference: "circle r = 5 m at 24 m (z_d = −24, NED), x_d = 5 cos(t/10), y_d = 5 sin(t/10), \
                 ψ_d = π/8; start at the origin at rest"
                .into(),
        }
    }

    fn fly(&self, spec: &RunSpec, log_dir: &Path) -> Result<Vec<Flown>, FlyError> {
        let runs = spec.chain();
        let chain: Vec<Scenario> = runs.iter().map(|r| r.scenario.clone()).collect();
        let flights = fly::fly_chain(&chain, Some(log_dir))?;
        Ok(runs
            .iter()
            .zip(flights)
            .map(|(run, f)| Flown {
                trace: trace_of(&f.result.log, &run.name, &run.label),
                divergence: divergence(&f.result.status),
                crash: crash(&f.result.status),
                critic_rel_error: f.critic_rel_error,
                critic_updates_skipped: f.stack.map(|s| (s.held_updates, s.rejected_targets)),
                critic_learned: f.stack.map(|s| s.learning() == Learning::Learned),
                critic_hessian_rel_error: run
                    .scenario
                    .critic
                    .as_ref()
                    .zip(f.critic_weights.as_deref())
                    .and_then(|(file, w)| hessian_at_reference(file, w)),
                value_at_start: f.result.stats.initial_value,
                gare_value_at_start: f.gare_value_at_start,
                max_tilt_deg: Some(f.result.stats.max_tilt.to_degrees()),
                // The learned controller is the game's policy inside its error clip (all of
                // the state without it).
                policy_region: (run.scenario.controller.kind == ControllerKind::Learned)
                    .then(|| run.scenario.controller.error_clip.widths()),
            })
            .collect())
    }

    /// The pre-trained critic of the first global-study run that flies one, checked at
    /// [`VALUE_CHECK_POINTS`] held-out points of each of [`VALUE_CHECK_FRACTIONS`], and over
    /// the whole envelope in the saturated coordinates of the first global-study run that
    /// flies the file in them, there with the file's kinematic value term when a study run
    /// flies it; then the file of the first run that flies an unactuated value term, with
    /// it, in its own game (the checks in parallel); and each figure's values, the critic's
    /// and the hover GARE quadratic's, over the `(e_x, e_z)` slice.
    fn value_check(&self, specs: &[RunSpec]) -> Option<ValueCheck> {
        let global = || specs.iter().filter(|r| r.study == Study::Global);
        let file = global().find_map(|r| r.scenario.critic.as_ref())?;
        let widths = global()
            .filter(|r| r.scenario.critic.is_some())
            .find_map(|r| r.scenario.controller.critic_saturation);
        let settings = RolloutSettings {
            tail_tolerance: VALUE_CHECK_TAIL,
            ..RolloutSettings::default()
        };
        // The terms are checked when a study run flies them (in the coordinates they were
        // fitted in, which reading the scenario checked).
        let kinematic = global().any(|r| r.scenario.controller.critic_kinematic_value);
        let unactuated = global()
            .filter(|r| r.scenario.controller.critic_unactuated_value)
            .find_map(|r| r.scenario.critic.as_ref());
        let cases: Vec<Case<'_>> = VALUE_CHECK_FRACTIONS
            .iter()
            .map(|&f| Case::Plain(file, f))
            .chain(widths.map(|w| Case::Saturated(file, w, kinematic)))
            .chain(unactuated.map(Case::Unactuated))
            .collect();
        let checks: Vec<FileCheck> = cases
            .par_iter()
            .map(|case| match *case {
                Case::Plain(f, fraction) => check_file(f, fraction, VALUE_CHECK_POINTS, &settings),
                Case::Saturated(f, w, k) => {
                    check_file_saturated(f, 1.0, VALUE_CHECK_POINTS, &settings, &w, k)
                }
                Case::Unactuated(f) => check_file_unactuated(f, 1.0, VALUE_CHECK_POINTS, &settings),
            })
            .collect::<Result<_, _>>()
            .ok()?;
        let row = |(case, c): (&Case<'_>, &FileCheck)| {
            let finite = |v: f64| v.is_finite().then_some(v);
            let interval = c.critic.median_interval(VALUE_CHECK_LEVEL);
            ValueCheckRow {
                fraction: c.fraction,
                saturated: !matches!(case, Case::Plain(..)),
                kinematic_value: matches!(case, Case::Saturated(_, _, true)),
                unactuated_value: matches!(case, Case::Unactuated(_)),
                position_cost: case
                    .file()
                    .game
                    .position_cost
                    .as_ref()
                    .map(|p| p.widths().map(|c| c.is_finite().then_some(c))),
                points: c.points.len(),
                critic_median: finite(c.critic.median),
                critic_worst: finite(c.critic.worst),
                critic_diverged: c.critic.diverged,
                critic_under: c
                    .critic
                    .under(crate::report::markdown::GLOBAL_DISSIPATION_TOLERANCE),
                critic_median_low: interval.and_then(|[lo, _]| finite(lo)),
                critic_median_high: interval.and_then(|[_, hi]| finite(hi)),
                gare_median: finite(c.gare.median),
                gare_worst: finite(c.gare.worst),
                gare_diverged: c.gare.diverged,
            }
        };
        // The first (plain) check's figure, then the saturated ones'.
        let mut figures = vec![value_figure(&cases[0], &checks[0])?];
        for (case, check) in cases.iter().zip(&checks) {
            if !matches!(case, Case::Plain(..)) {
                figures.push(value_figure(case, check)?);
            }
        }
        Some(ValueCheck {
            rows: cases.iter().zip(&checks).map(row).collect(),
            figures,
        })
    }
}

/// One value check of the global study: a file's critic plainly at an envelope fraction, in
/// saturated coordinates over the whole envelope (with the kinematic term or without), or
/// there with its unactuated term in place of the kinematic one.
enum Case<'a> {
    Plain(&'a crate::critic_file::CriticFile, f64),
    Saturated(&'a crate::critic_file::CriticFile, [f64; 12], bool),
    Unactuated(&'a crate::critic_file::CriticFile),
}

impl Case<'_> {
    fn file(&self) -> &crate::critic_file::CriticFile {
        match *self {
            Case::Plain(f, _) | Case::Saturated(f, _, _) | Case::Unactuated(f) => f,
        }
    }
}

/// The figure of a check: its rollouts, and the critic's value (with the term the check
/// included) and the hover GARE quadratic's over the `(e_x, e_z)` slice, both in the
/// check's coordinates. `None` if the file's basis, game or term cannot be built.
fn value_figure(case: &Case<'_>, c: &FileCheck) -> Option<ValueFigure> {
    use saddle_core::basis::{Basis, SaturatedCoordinates};
    let file = case.file();
    let basis = file.basis().ok()?;
    let quad = saddle_core::basis::QuadraticBasis::new(12);
    let hover = file
        .pretrain_game()
        .hover_game(&saddle_quad::dynamics::Plant::bebop2())
        .ok()?;
    let w_gare = crate::quad_game::weights(hover.p());
    let (n, extent) = (SLICE_POINTS, file.training.envelope.position);
    let k = file.kinematic_value.as_ref();
    let (widths, term): (Option<[f64; 12]>, Option<Box<dyn Basis>>) = match *case {
        Case::Plain(..) => (None, None),
        Case::Saturated(_, w, false) => (Some(w), None),
        Case::Saturated(_, w, true) => (Some(w), Some(Box::new(k?.term().ok()?))),
        Case::Unactuated(_) => (
            Some(k?.widths()),
            Some(Box::new(k?.unactuated.as_ref()?.term().ok()?)),
        ),
    };
    let saturated = match &widths {
        Some(w) => Some((
            SaturatedCoordinates::new(&basis, w).ok()?,
            SaturatedCoordinates::new(&quad, w).ok()?,
        )),
        None => None,
    };
    let (critic, gare): (&dyn Basis, &dyn Basis) = match &saturated {
        Some((c, q)) => (c, q),
        None => (&basis, &quad),
    };
    let mut phi = vec![0.0; critic.len().max(gare.len())];
    let mut value = |b: &dyn Basis, w: &[f64], e: &[f64; 12]| {
        let phi = &mut phi[..b.len()];
        b.eval(e, phi);
        phi.iter().zip(w).map(|(p, w)| p * w).sum::<f64>()
    };
    let psi = |e: &[f64; 12]| {
        term.as_ref().map_or(0.0, |t| {
            let mut p = [0.0];
            t.eval(e, &mut p);
            p[0]
        })
    };
    let mut slice_critic = Vec::with_capacity(n * n);
    let mut slice_gare = Vec::with_capacity(n * n);
    let h = 2.0 * extent / (n - 1) as f64;
    for i in 0..n {
        for j in 0..n {
            let mut e = [0.0; 12];
            e[0] = -extent + j as f64 * h;
            e[2] = -extent + i as f64 * h;
            slice_critic.push(value(critic, file.weights(), &e) + psi(&e));
            slice_gare.push(value(gare, w_gare.as_slice(), &e));
        }
    }
    let returned = |v: &crate::pretrain::measure::ValueErrors| {
        v.rollouts
            .iter()
            .filter(|r| r.actual.is_finite())
            .map(|r| (r.actual, r.predicted))
            .collect::<Vec<_>>()
    };
    Some(ValueFigure {
        fraction: c.fraction,
        critic: returned(&c.critic),
        gare: returned(&c.gare),
        diverged: (c.critic.diverged, c.gare.diverged),
        extent,
        n,
        slice_critic,
        slice_gare,
        saturated: widths.is_some(),
        kinematic_value: matches!(case, Case::Saturated(_, _, true)),
        unactuated_value: matches!(case, Case::Unactuated(_)),
        position_cost: file.game.position_cost.as_ref().map(|p| p.widths()),
    })
}

/// `‖∇²V̂(0) − 2P‖_F / ‖2P‖_F` of `file`'s basis with weights `w` against the hover GARE of
/// the file's game on the Bebop 2 (the plant the file's game is checked against); saturated
/// coordinates leave the Hessian at the reference unchanged (`σ(e) = e + O(e³)`), so this is
/// also that critic's. `None` if the basis or the game cannot be built.
fn hessian_at_reference(file: &crate::critic_file::CriticFile, w: &[f64]) -> Option<f64> {
    let basis = file.basis().ok()?;
    let hover = file
        .pretrain_game()
        .hover_game(&saddle_quad::dynamics::Plant::bebop2())
        .ok()?;
    Some(crate::pretrain::measure::hessian_error(
        &basis,
        w,
        hover.p().as_slice(),
    ))
}

/// Held-out points per fraction of the value check.
pub const VALUE_CHECK_POINTS: usize = 100;

/// Envelope fractions of the value check: a tenth of the envelope, where the hover
/// quadratic is still a value (DESIGN.md §13), and all of it.
pub const VALUE_CHECK_FRACTIONS: [f64; 2] = [0.1, 1.0];

/// The rollouts stop once the GARE estimate of the remaining value is below this fraction
/// of the return so far (and add it): the return is then exact to well under this, a
/// hundredth of the 1 % errors the check resolves (the default, 1e-6, gives the same
/// medians and worst errors to the two decimals the report prints, and 48 s instead of
/// 42 s for the whole `saddle paper` on 2 threads, measured).
const VALUE_CHECK_TAIL: f64 = 1e-4;

/// Level of the value check's interval for the median error over the envelope.
pub const VALUE_CHECK_LEVEL: f64 = 0.95;

/// Points per side of the value figure's `(e_x, e_z)` slice.
const SLICE_POINTS: usize = 41;
