//! Metrics with known answers: a synthetic log, and the exact L2 gain of a linear loop.

mod common;

use common::{hover_sim_with, Pd};
use saddle_lab::perturb::{PerturbConfig, Signal};
use saddle_lab::sim::metrics::{
    attenuation_ratio, l2_gain_slack, position_error, running_attenuation,
};
use saddle_lab::sim::{CostConfig, Log, LogRow, SimConfig, SimStatus};
use saddle_quad::dynamics::PlantConfig;

fn row(t: f64, ex: f64, cost: f64, energy: f64) -> LogRow {
    let mut error = [0.0; 12];
    error[0] = ex;
    LogRow {
        t,
        state: [0.0; 12],
        desired: [0.0; 12],
        error,
        u: [0.0; 4],
        u_d: [0.0; 4],
        u_o: [0.0; 4],
        u_a: [0.0; 6],
        thrusts: [0.0; 4],
        tilt: 0.0,
        value: None,
        cost_integral: cost,
        ua_energy: energy,
        measured: None,
    }
}

#[test]
fn position_error_over_the_window_of_a_synthetic_log() {
    // Samples every 0.5 s on [0, 10] with e_x = t: the window [7, 10] holds 7, 7.5, ..., 10:
    // RMS sqrt(mean of squares), max 10, window 3 s.
    let log = Log {
        with_measured: false,
        rows: (0..=20)
            .map(|k| row(k as f64 * 0.5, k as f64 * 0.5, 0.0, 0.0))
            .collect(),
    };
    let (rms, max, w) = position_error(&log, 3.0);
    let xs: Vec<f64> = (14..=20).map(|k| k as f64 * 0.5).collect();
    let want = (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt();
    assert!((rms - want).abs() < 1e-14);
    assert_eq!(max, 10.0);
    assert_eq!(w, 3.0);
    // A window longer than the run uses it all.
    let (_, _, w) = position_error(&log, 100.0);
    assert_eq!(w, 10.0);
}

#[test]
fn attenuation_helpers() {
    assert_eq!(attenuation_ratio(3.0, 0.0), None);
    assert_eq!(attenuation_ratio(3.0, 2.0), Some(1.5));
    assert_eq!(l2_gain_slack(4.0, 2.0, 1.0, 10.0), 23.0);
    let log = Log {
        with_measured: false,
        rows: vec![row(0.0, 0.0, 0.0, 0.0), row(1.0, 0.0, 2.0, 4.0)],
    };
    assert_eq!(running_attenuation(&log), vec![(1.0, 0.5)]);
}

#[test]
fn attenuation_ratio_of_a_linear_vertical_loop_is_its_gain_squared() {
    // Ideal rigid body hovering level with the test PD (position ω_p = 2, ζ = 1, so
    // kp = 4, kd = 4), a sinusoidal thrust adversary u_a = a sin(ωt) (actuator map), Q on z
    // only, R = I with no bounds. Level and torque-free, the vertical axis is exactly linear:
    //   e'' + kd e' + kp e = -u_a / m,   u_o = T - m g = m (kp e + kd e').
    // In steady state ∫ (e² + u_o²) / ∫ u_a² = |G(jω)|² with
    //   |G|² = (1/m² + kp² + kd² ω²) / |kp - ω² + j kd ω|².
    // Increments of the running integrals over whole periods after the transient
    // (e^{-2·20} left) give it without transient terms. What remains is the sampling: the
    // loop is a sampled-data loop (controller and u_a held over dt), whose frequency response
    // differs from the continuous one at first order in dt (a dt/2 delay inside the feedback,
    // relative O(kd dt/2) = 4e-3 at most). So the test checks the order: the relative error at
    // dt = 2 ms (measured 3.2e-4) below 1e-3, and halving dt halves it (ratio in [0.4, 0.6]),
    // i.e. the metric converges to the analytic |G(jω)|².
    let rel_2ms = vertical_loop_ratio_error(2e-3);
    let rel_1ms = vertical_loop_ratio_error(1e-3);
    println!("relative error: {rel_2ms:e} at 2 ms, {rel_1ms:e} at 1 ms");
    assert!(rel_2ms.abs() < 1e-3, "relative error {rel_2ms:e} at 2 ms");
    let order = rel_1ms / rel_2ms;
    assert!(
        (0.4..=0.6).contains(&order),
        "error ratio {order} (first order expected)"
    );
}

/// Relative error of the measured steady-state attenuation ratio of the vertical loop at
/// control period `dt`; also checks the whole-run metrics.
fn vertical_loop_ratio_error(dt: f64) -> f64 {
    let (m, kp, kd, w, amp) = (0.5, 4.0, 4.0, 1.0, 0.05);
    let mut q = [0.0; 12];
    q[2] = 1.0;
    let period = core::f64::consts::TAU / w;
    let t1 = 20.0;
    let n_periods = 8.0;
    let t2 = t1 + n_periods * period;
    let cfg = SimConfig {
        duration: 80.0,
        control_period: dt,
        plant_step: dt / 2.0,
        cost: CostConfig {
            q,
            ..Default::default()
        },
        log: saddle_lab::sim::LogConfig {
            rate_hz: 500.0,
            measured: None,
        },
        perturb: PerturbConfig {
            signals: vec![Signal::Sinusoid {
                amplitude: vec![amp, 0.0, 0.0, 0.0],
                frequency_hz: w / core::f64::consts::TAU,
                phase: 0.0,
            }],
            ..Default::default()
        },
        ..SimConfig::default()
    };
    let sim = hover_sim_with(PlantConfig::ideal(), cfg);
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    // The run must really be vertical only.
    assert!(r
        .log
        .rows
        .iter()
        .all(|row| row.state[0] == 0.0 && row.state[4] == 0.0));
    // Interpolate the running integrals at t1, t2 (500 Hz samples; linear interpolation of a
    // smooth integral: error O(dt²) · |f'|, negligible against the tolerance).
    let interp = |t: f64, f: &dyn Fn(&LogRow) -> f64| {
        let rows = &r.log.rows;
        let k = rows.iter().position(|row| row.t > t).unwrap();
        let (a, b) = (&rows[k - 1], &rows[k]);
        let s = (t - a.t) / (b.t - a.t);
        f(a) + s * (f(b) - f(a))
    };
    let dc = interp(t2, &|r| r.cost_integral) - interp(t1, &|r| r.cost_integral);
    let de = interp(t2, &|r| r.ua_energy) - interp(t1, &|r| r.ua_energy);
    let ratio = dc / de;
    let den = (kp - w * w).powi(2) + (kd * w).powi(2);
    let want = (1.0 / (m * m) + kp * kp + kd * kd * w * w) / den;
    println!("dt {dt}: attenuation ratio {ratio} vs |G(jω)|² = {want}");
    // The whole-run metric includes the start-up transient but stays close.
    let metrics = r.metrics(30.0, 4.0);
    let whole = metrics.attenuation_ratio.unwrap();
    assert!((whole / want - 1.0).abs() < 0.05, "whole-run ratio {whole}");
    assert!(metrics.l2_gain_slack.is_none(), "the PD reports no value");
    assert!(metrics.real_time_factor > 0.0 && metrics.sim_time_s == 80.0);
    ratio / want - 1.0
}

/// The run's cost integral with a saturating position cost (`CostConfig::position_cost`):
/// the same flight (the PD does not read the cost) flown with and without it, the difference
/// of the two integrals is the trapezoid rule of `Σ q_i (e_i² − h_c(e_i))` over the logged
/// errors at every control period (the loop's own rule on the same samples; 1e-9 relative
/// allows the two summation orders), and the saturating cost is the smaller.
#[test]
fn the_cost_integral_takes_the_position_cost() {
    let widths = [0.5, 1.0, f64::INFINITY];
    let fly = |position_cost: Option<[f64; 3]>| {
        let cfg = SimConfig {
            duration: 4.0,
            cost: CostConfig {
                position_cost,
                ..Default::default()
            },
            log: saddle_lab::sim::LogConfig {
                rate_hz: 500.0,
                measured: None,
            },
            initial: saddle_lab::sim::InitialState {
                position: [1.5, -1.0, 0.5],
                ..Default::default()
            },
            ..SimConfig::default()
        };
        let sim = hover_sim_with(PlantConfig::ideal(), cfg);
        let mut pd = Pd::for_vehicle(sim.plant().vehicle());
        let r = sim.run(&mut pd);
        assert_eq!(r.status, SimStatus::Completed);
        r
    };
    let (plain, moderate) = (fly(None), fly(Some(widths)));
    let rows = &plain.log.rows;
    assert_eq!(rows.len(), moderate.log.rows.len());
    let gap = |e: &[f64; 12]| -> f64 {
        (0..3)
            .map(|i| {
                e[i] * e[i] - saddle_quad::controllers::position_cost::pseudo_huber(e[i], widths[i])
            })
            .sum()
    };
    let mut want = 0.0;
    for k in 1..rows.len() {
        assert_eq!(rows[k].error, moderate.log.rows[k].error, "the same flight");
        want += 0.5 * (rows[k].t - rows[k - 1].t) * (gap(&rows[k - 1].error) + gap(&rows[k].error));
    }
    let last = rows.len() - 1;
    let got = rows[last].cost_integral - moderate.log.rows[last].cost_integral;
    assert!(want > 0.1, "the start is far enough out to matter: {want}");
    assert!((got - want).abs() <= 1e-9 * want, "{got} vs {want}");
}

/// A position width that is not positive is named where a scenario's `[controller]` would
/// set it through the simulation's settings (`cost.position_cost[i]`).
#[test]
fn a_bad_position_width_is_named() {
    let cfg = SimConfig {
        cost: CostConfig {
            position_cost: Some([1.0, 0.0, 1.0]),
            ..Default::default()
        },
        ..SimConfig::default()
    };
    let err = cfg.validate().unwrap_err().to_string();
    assert!(err.contains("cost.position_cost[1]"), "{err}");
}
