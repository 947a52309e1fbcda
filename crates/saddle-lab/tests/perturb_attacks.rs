//! Measurement attacks and faults do what they say.

mod common;

use common::{hover_sim, hover_sim_with, Pd};
use saddle_lab::perturb::{Fault, GroupLevels, MeasurementConfig, PerturbConfig, Ramp, Window};
use saddle_lab::sim::{SimConfig, SimStatus};
use saddle_quad::dynamics::PlantConfig;

fn run(duration: f64, perturb: PerturbConfig, offset: bool) -> saddle_lab::sim::SimResult {
    let mut cfg = SimConfig {
        duration,
        perturb,
        ..SimConfig::default()
    };
    if offset {
        // Move, so held and live measurements differ.
        cfg.initial.position = [1.0, -1.0, 0.5];
    }
    let sim = hover_sim(cfg);
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    r
}

#[test]
fn bias_and_ramps_offset_the_measurement_exactly() {
    let mut bias = [0.0; 12];
    bias[0] = 0.2;
    bias[10] = -0.01;
    let mut rate = [0.0; 12];
    rate[1] = 0.1;
    rate[6] = -0.05;
    let p = PerturbConfig {
        measurement: MeasurementConfig {
            bias,
            ramps: vec![Ramp {
                start: 1.0,
                end: Some(2.0),
                rate,
            }],
            ..Default::default()
        },
        ..Default::default()
    };
    let r = run(3.0, p, true);
    assert!(r.log.with_measured);
    // meas - truth = bias + rate (min(t, 2) - 1)⁺; two roundings per entry: 1e-15 on O(1).
    for row in &r.log.rows[..r.log.rows.len() - 1] {
        let m = row.measured.unwrap();
        let s = (row.t.min(2.0) - 1.0).max(0.0);
        for i in 0..12 {
            let want = bias[i] + rate[i] * s;
            assert!(
                (m[i] - row.state[i] - want).abs() < 1e-14,
                "t {} entry {i}",
                row.t
            );
        }
    }
}

#[test]
fn noise_has_the_set_level_per_group() {
    // 10 s at 100 Hz: 1000 samples x 3 entries per group; the sample std of 3000 Gaussian
    // draws has relative std 1/sqrt(2 · 3000) = 1.3 %; tolerance 6 % (> 4σ).
    let levels = GroupLevels {
        position: 0.02,
        attitude: 0.002,
        velocity: 0.05,
        body_rates: 0.01,
    };
    let p = PerturbConfig {
        measurement: MeasurementConfig {
            noise: levels,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = run(10.0, p, false);
    let rows = &r.log.rows[..r.log.rows.len() - 1];
    for g in 0..4 {
        let mut sum2 = 0.0;
        let mut n = 0.0;
        for row in rows {
            let m = row.measured.unwrap();
            for (mi, si) in m.iter().zip(&row.state).skip(3 * g).take(3) {
                sum2 += (mi - si).powi(2);
                n += 1.0;
            }
        }
        let std = (sum2 / n).sqrt();
        let want = levels.of(3 * g);
        assert!(
            (std / want - 1.0).abs() < 0.06,
            "group {g}: std {std} vs {want}"
        );
    }
}

#[test]
fn dropouts_hold_the_last_measurement() {
    // A measurement-attack window [1, 1.5) and a sensor-dropout fault [2, 2.25): inside each
    // the controller sees the last measurement before it, which is exactly the true state at
    // the last control instant before the window (no noise configured).
    let p = PerturbConfig {
        measurement: MeasurementConfig {
            dropouts: vec![Window {
                start: 1.0,
                end: 1.5,
            }],
            ..Default::default()
        },
        faults: vec![Fault::SensorDropout {
            start: 2.0,
            end: 2.25,
        }],
        ..Default::default()
    };
    let cfg = SimConfig {
        duration: 3.0,
        perturb: p.clone(),
        log: saddle_lab::sim::LogConfig {
            rate_hz: 500.0, // every control period, to see the value just before the window
            measured: None,
        },
        initial: saddle_lab::sim::InitialState {
            position: [1.0, -1.0, 0.5],
            ..Default::default()
        },
        ..SimConfig::default()
    };
    let sim = hover_sim(cfg);
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    let rows = &r.log.rows;
    let at = |t: f64| {
        rows.iter()
            .position(|row| (row.t - t).abs() < 1e-9)
            .unwrap()
    };
    for (start, end) in [(1.0, 1.5), (2.0, 2.25)] {
        let before = &rows[at(start) - 1];
        for row in &rows[at(start)..at(end)] {
            assert_eq!(row.measured.unwrap(), before.state, "t {}", row.t);
        }
        assert_eq!(rows[at(end)].measured.unwrap(), rows[at(end)].state);
        assert_ne!(
            rows[at(end) - 1].state,
            before.state,
            "the vehicle moved meanwhile"
        );
    }
    assert_eq!(r.stats.dropped_measurements, 250 + 125);
}

#[test]
fn rotor_loss_and_stuck_rotor_change_exactly_their_rotor() {
    // Without motor lag the logged thrusts are the command's thrusts after the fault: the
    // mixer's exact inverse of the command, with rotor 2 scaled by 0.6 from t = 1 s and rotor
    // 4 frozen from t = 2 s. Mixer round trips are a few roundings: 1e-12 N on ~1.2 N.
    let p = PerturbConfig {
        faults: vec![
            Fault::RotorLoss {
                rotor: 2,
                fraction: 0.4,
                time: 1.0,
            },
            Fault::StuckRotor {
                rotor: 4,
                time: 2.0,
            },
        ],
        ..Default::default()
    };
    let lag_free = PlantConfig {
        motor_lag: false,
        ..PlantConfig::default()
    };
    let sim = hover_sim_with(
        lag_free,
        SimConfig {
            duration: 3.0,
            perturb: p,
            ..SimConfig::default()
        },
    );
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    let mixer = *sim.plant().mixer();
    let mut frozen = None;
    for row in &r.log.rows[..r.log.rows.len() - 1] {
        let mut want = mixer.thrusts(&nalgebra::Vector4::from(row.u));
        for x in want.iter_mut() {
            *x = x.max(0.0);
        }
        if row.t >= 1.0 {
            want[1] *= 0.6;
        }
        if row.t >= 2.0 {
            let f = *frozen.get_or_insert(want[3]);
            want[3] = f;
        }
        for i in 0..4 {
            assert!(
                (row.thrusts[i] - want[i]).abs() < 1e-12,
                "t {} rotor {}",
                row.t,
                i + 1
            );
        }
    }
    // The fault disturbs the hover: the PD now has work to do.
    assert!(r.log.rows.last().unwrap().state.iter().any(|x| *x != 0.0));
}
