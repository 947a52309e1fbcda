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
}

fn fly<R: FlatReference>(
    ctrl: &mut dyn Controller,
    plant: &Plant,
    reference: R,
    start: PlantState,
    t_end: f64,
    window: f64,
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
    ctrl.reset();
    for k in 0..steps {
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
            plant
                .step_rk4(
                    &mut rk4,
                    t + j as f64 * H,
                    &mut s,
                    &out.u,
                    &Disturbance::none(),
                    H,
                )
                .unwrap_or_else(|e| panic!("{} at t = {t}: {e}", ctrl.name()));
            max_tilt = max_tilt.max(state_tilt(&state::rigid(&s)));
        }
    }
    Flight {
        rms_tail: (sum2 / n as f64).sqrt(),
        max_tail,
        max_tilt,
        final_error,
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
