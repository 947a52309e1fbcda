//! The four baselines in closed loop on the Bebop 2 (drag and gyroscopic torque on, no
//! adversary): hover from a small offset, the 25 m step of the tilt-limit rule, and the paper's
//! circle (Section VI) from the paper's start (origin, at rest).
//!
//! The loop is the minimal one of the brief: control period 2 ms, command held, plant
//! `step_rk4` at h = 1 ms inside it; the tilt is checked after every plant step.

use nalgebra::Vector3;
use saddle_core::integrate::Rk4;
use saddle_lab::baselines::{build, hinf_solution, lqr_solution, BaselineKind, GainOptions};
use saddle_quad::control::{ControlInput, Controller};
use saddle_quad::controllers::shaping::state_tilt;
use saddle_quad::dynamics::state::{self, PlantState};
use saddle_quad::dynamics::{Disturbance, Plant};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{Circle, FlatReference, Hover};

const DT: f64 = 2e-3;
const H: f64 = 1e-3;

struct Flight {
    /// RMS position error over the last `window` seconds (m).
    rms_tail: f64,
    /// Largest position error over the same window (m).
    max_tail: f64,
    /// Largest tilt over the whole flight (rad).
    max_tilt: f64,
    /// Position error at the end (m).
    final_error: f64,
    /// The plant refused a step (e.g. near the Euler singularity): the flight ended there.
    failed: Option<String>,
}

fn fly<R: FlatReference>(
    ctrl: &mut dyn Controller,
    plant: &Plant,
    reference: R,
    start: PlantState,
    t_end: f64,
    window: f64,
) -> Flight {
    fly_disturbed(
        ctrl,
        plant,
        reference,
        start,
        t_end,
        window,
        &Disturbance::none(),
    )
}

fn fly_disturbed<R: FlatReference>(
    ctrl: &mut dyn Controller,
    plant: &Plant,
    reference: R,
    start: PlantState,
    t_end: f64,
    window: f64,
    dist: &Disturbance,
) -> Flight {
    let params = FlatnessParams::from_vehicle(plant.vehicle(), DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&plant.vehicle().drag)
        .unwrap();
    let ff = FeedForward::new(reference, params);
    let mut s = start;
    let mut rk4 = Rk4::new(&s);
    let steps = (t_end / DT).round() as usize;
    let tail_from = t_end - window;
    let (mut sum2, mut n, mut max_tail, mut max_tilt) = (0.0, 0usize, 0.0f64, 0.0f64);
    let mut final_error = f64::NAN;
    let mut failed = None;
    ctrl.reset();
    'flight: for k in 0..steps {
        let t = k as f64 * DT;
        let desired = ff.desired(t).unwrap();
        let measured = state::rigid(&s);
        let err = (state::position(&measured) - state::position(&desired.x)).norm();
        if t >= tail_from {
            sum2 += err * err;
            n += 1;
            max_tail = max_tail.max(err);
        }
        final_error = err;
        let out = ctrl.control(&ControlInput {
            t,
            dt: DT,
            measured: &measured,
            desired: &desired,
        });
        for j in 0..2 {
            let step = plant.step_rk4(&mut rk4, t + j as f64 * H, &mut s, &out.u, dist, H);
            if let Err(e) = step {
                failed = Some(format!("{} at t = {t}: {e}", ctrl.name()));
                break 'flight;
            }
            max_tilt = max_tilt.max(state_tilt(&state::rigid(&s)));
        }
    }
    Flight {
        rms_tail: (sum2 / n as f64).sqrt(),
        max_tail,
        max_tilt,
        final_error,
        failed,
    }
}

fn plant() -> Plant {
    Plant::bebop2()
}

#[test]
fn linear_gains_solve_their_riccati_equations() {
    let p = plant();
    let opts = GainOptions::paper();
    let lqr = lqr_solution(&p, &opts).unwrap();
    let hinf = hinf_solution(&p, &opts).unwrap();
    // Backward-stable solves: residual at rounding level (the solver's own acceptance).
    assert!(lqr.relative_residual < 1e-12 && hinf.relative_residual < 1e-12);
    // The worst-case adversary makes the game cost higher: P_hinf ⪰ P_lqr.
    let diff = &hinf.p - &lqr.p;
    let min = diff.symmetric_eigen().eigenvalues.min();
    assert!(min > -1e-9 * lqr.p.amax(), "{min}");
    println!(
        "lqr residual {:e}, hinf residual {:e}",
        lqr.relative_residual, hinf.relative_residual
    );
}

#[test]
fn every_baseline_stabilises_hover_from_a_small_offset() {
    let p = plant();
    let opts = GainOptions::paper();
    let target = Vector3::new(0.0, 0.0, -24.0);
    let reference = Hover::new(target, core::f64::consts::FRAC_PI_8).unwrap();
    let mut start = p.hover_state(&Vector3::new(0.5, -0.3, -23.6), 0.2);
    start[state::VEL] = 0.2;
    for kind in BaselineKind::ALL {
        let mut c = build(kind, &p, &opts).unwrap();
        let f = fly(&mut c, &p, reference, start, 40.0, 5.0);
        assert!(f.failed.is_none(), "{:?}", f.failed);
        println!(
            "{}: hover final error {:.2e} m, max tilt {:.2} deg",
            kind.name(),
            f.final_error,
            f.max_tilt.to_degrees()
        );
        // The slowest closed-loop pole is the PID's integrator, near -k_i/k_p = -0.13 /s:
        // after 40 s it leaves e^-5.3 ≈ 0.5 % of the initial 0.7 m, i.e. ~3.5 mm; the others
        // decay much faster. 1 cm bounds them all with a factor-3 margin.
        assert!(f.final_error < 1e-2, "{}: {}", kind.name(), f.final_error);
        assert!(f.max_tilt < DEFAULT_MAX_TILT, "{}", kind.name());
    }
}

#[test]
fn a_25_m_step_stays_within_the_tilt_limit() {
    let p = plant();
    let opts = GainOptions::paper();
    let reference =
        Hover::new(Vector3::new(25.0, 0.0, -24.0), core::f64::consts::FRAC_PI_8).unwrap();
    let start = p.hover_state(&Vector3::zeros(), 0.0);
    for kind in BaselineKind::ALL {
        let mut c = build(kind, &p, &opts).unwrap();
        let f = fly(&mut c, &p, reference, start, 40.0, 5.0);
        assert!(f.failed.is_none(), "{:?}", f.failed);
        println!(
            "{}: 25 m step max tilt {:.2} deg, error after 40 s {:.2e} m",
            kind.name(),
            f.max_tilt.to_degrees(),
            f.final_error
        );
        assert!(
            f.max_tilt <= DEFAULT_MAX_TILT,
            "{}: {}",
            kind.name(),
            f.max_tilt
        );
        assert!(f.final_error < 0.05, "{}: {}", kind.name(), f.final_error);
    }
}

#[test]
fn every_baseline_tracks_the_paper_circle() {
    let p = plant();
    let opts = GainOptions::paper();
    let start = p.hover_state(&Vector3::zeros(), 0.0);
    for kind in BaselineKind::ALL {
        let mut c = build(kind, &p, &opts).unwrap();
        let f = fly(&mut c, &p, Circle::paper(), start, 90.0, 30.0);
        assert!(f.failed.is_none(), "{:?}", f.failed);
        println!(
            "{}: circle 90 s: RMS position error over the last 30 s {:.3e} m (max {:.3e}), max tilt {:.2} deg",
            kind.name(),
            f.rms_tail,
            f.max_tail,
            f.max_tilt.to_degrees()
        );
        assert!(
            f.max_tilt <= DEFAULT_MAX_TILT,
            "{}: {}",
            kind.name(),
            f.max_tilt
        );
        // The feed-forward (eq. 11, drag included) matches the plant except for the rotors'
        // gyroscopic torque and the 2 ms hold of u_d, both sub-millimetre effects on this slow
        // circle (0.5 m/s); a wrong sign or frame anywhere gives metres. 1 mm separates them.
        assert!(f.rms_tail < 1e-3, "{}: {}", kind.name(), f.rms_tail);
    }
}

/// The guard alone (no error bounds) on the 25 m step: the raw LQR gain asks for far more
/// than 40° (measured without the guard), the guard keeps the flight inside the limit.
#[test]
fn the_tilt_guard_alone_bounds_a_25_m_step() {
    use saddle_lab::baselines::lqr_gain;
    use saddle_quad::controllers::linear::{LinearConfig, LinearFeedback};
    use saddle_quad::controllers::shaping::ErrorBounds;
    let p = plant();
    let k = lqr_gain(&p, &GainOptions::paper()).unwrap();
    let reference =
        Hover::new(Vector3::new(25.0, 0.0, -24.0), core::f64::consts::FRAC_PI_8).unwrap();
    let start = p.hover_state(&Vector3::zeros(), 0.0);
    let mut cfg = LinearConfig::for_vehicle(p.vehicle());
    cfg.error_bounds = ErrorBounds::NONE;
    let mut guarded = LinearFeedback::new("lqr-guard-only", k, &cfg).unwrap();
    let g = fly(&mut guarded, &p, reference, start, 40.0, 5.0);
    assert!(g.failed.is_none(), "{:?}", g.failed);
    cfg.guard = None;
    let mut raw = LinearFeedback::new("lqr-raw", k, &cfg).unwrap();
    let r = fly(&mut raw, &p, reference, start, 40.0, 5.0);
    println!(
        "25 m step, LQR without error bounds: max tilt {:.2} deg with the guard, {:.2} deg without",
        g.max_tilt.to_degrees(),
        r.max_tilt.to_degrees()
    );
    // Without the guard the flight tips over (or the plant refuses the attitude).
    assert!(
        r.failed.is_some() || r.max_tilt > DEFAULT_MAX_TILT,
        "the test must need the guard"
    );
    assert!(g.max_tilt <= DEFAULT_MAX_TILT, "{}", g.max_tilt);
    assert!(g.final_error < 0.05, "{}", g.final_error);
}

/// A constant force disturbance (0.5 m/s² horizontally, 0.2 m/s² down, always on) on the
/// paper's circle: the state-feedback and SE(3) laws have no integral action and keep a steady
/// offset (DESIGN.md §4 saw ~0.39 m with a prototype), the PID's integrator removes it.
#[test]
fn constant_disturbance_offsets_all_but_the_pid() {
    let p = plant();
    let opts = GainOptions::paper();
    let start = p.hover_state(&Vector3::zeros(), 0.0);
    let dist = Disturbance {
        accel: Vector3::new(0.4, -0.3, 0.2),
        torque: Vector3::zeros(),
    };
    let mut rms = Vec::new();
    for kind in BaselineKind::ALL {
        let mut c = build(kind, &p, &opts).unwrap();
        let f = fly_disturbed(&mut c, &p, Circle::paper(), start, 90.0, 30.0, &dist);
        assert!(f.failed.is_none(), "{:?}", f.failed);
        println!(
            "{}: circle with constant disturbance: RMS last 30 s {:.3e} m, max tilt {:.2} deg",
            kind.name(),
            f.rms_tail,
            f.max_tilt.to_degrees()
        );
        assert!(f.max_tilt <= DEFAULT_MAX_TILT, "{}", kind.name());
        rms.push(f.rms_tail);
    }
    // A proportional law leaves e_ss = |δ| / k_p-ish: centimetres to decimetres here; the
    // PID's integral (time constant ~k_p/k_i ≈ 8 s) has converged to well below 1 cm by 60 s.
    let pid = rms[3];
    assert!(pid < 1e-2, "pid {pid}");
    for (kind, r) in BaselineKind::ALL.iter().zip(&rms).take(3) {
        assert!(*r > 10.0 * pid, "{}: {r} vs pid {pid}", kind.name());
    }
}

/// The same circle with the motor lag on (τ_m = 12.5 ms, a first-order lag the gains were not
/// designed for): every baseline still flies it within the tilt limit; the lag costs accuracy
/// only through the transient from the paper's start.
#[test]
fn every_baseline_tolerates_the_motor_lag() {
    use saddle_quad::dynamics::PlantConfig;
    let p = Plant::new(
        saddle_quad::vehicle::Vehicle::bebop2(),
        PlantConfig {
            motor_lag: true,
            ..PlantConfig::default()
        },
    )
    .unwrap();
    let opts = GainOptions::paper();
    let start = p.hover_state(&Vector3::zeros(), 0.0);
    for kind in BaselineKind::ALL {
        let mut c = build(kind, &p, &opts).unwrap();
        let f = fly(&mut c, &p, Circle::paper(), start, 90.0, 30.0);
        assert!(f.failed.is_none(), "{:?}", f.failed);
        println!(
            "{}: circle with motor lag: RMS last 30 s {:.3e} m, max tilt {:.2} deg",
            kind.name(),
            f.rms_tail,
            f.max_tilt.to_degrees()
        );
        assert!(
            f.max_tilt <= DEFAULT_MAX_TILT,
            "{}: {}",
            kind.name(),
            f.max_tilt
        );
        // Same reasoning as the lag-free circle: sub-millimetre once the transient is over.
        assert!(f.rms_tail < 1e-3, "{}: {}", kind.name(), f.rms_tail);
    }
}
