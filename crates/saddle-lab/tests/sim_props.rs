//! Invariants of the loop over random valid perturbation settings: no panic, a status, log
//! times on the sample grid, running integrals non-negative and non-decreasing, the applied
//! adversary inside its box, and bit-identical reruns.

mod common;

use common::{hover_sim, Pd};
use proptest::prelude::*;
use saddle_lab::perturb::{
    AdversaryKind, AdversaryMap, DrydenConfig, Fault, GroupLevels, MeasurementConfig,
    PerturbConfig, Signal,
};
use saddle_lab::sim::{SimConfig, SimStatus};

fn perturb() -> impl Strategy<Value = (PerturbConfig, u64)> {
    (
        prop::bool::ANY,
        0.0..2.0f64,
        0.0..0.05f64,
        prop::option::of(0.01..5.0f64),
        prop::bool::ANY,
        0.0..0.1f64,
        0.0..0.5f64,
        1usize..=4,
        0.0..1.0f64,
        any::<u64>(),
    )
        .prop_map(
            |(force_torque, amp, noise, max_norm, gust, meas, drop_p, rotor, frac, seed)| {
                let map = if force_torque {
                    AdversaryMap::ForceTorque
                } else {
                    AdversaryMap::Matched
                };
                let ch = map.channels();
                let mut p = vec![vec![0.0; 12]; 12];
                for (i, row) in p.iter_mut().enumerate() {
                    row[i] = 1e-4;
                }
                let cfg = PerturbConfig {
                    map,
                    adversary: AdversaryKind::WorstCaseGare { p, gamma: 4.0 },
                    signals: vec![
                        Signal::Sinusoid {
                            amplitude: vec![amp; ch],
                            frequency_hz: 3.0,
                            phase: 0.0,
                        },
                        Signal::BandLimitedNoise {
                            std: vec![noise; ch],
                            cutoff_hz: 10.0,
                        },
                    ],
                    max_norm,
                    // The box only on the actuator map (the loop refuses it on the other).
                    channel_bound: (!force_torque && amp > 1.0).then_some([
                        0.5 * amp,
                        0.01,
                        0.01,
                        0.005,
                    ]),
                    gust: gust.then(DrydenConfig::default),
                    measurement: MeasurementConfig {
                        noise: GroupLevels {
                            position: meas,
                            attitude: meas * 0.1,
                            velocity: meas,
                            body_rates: meas * 0.1,
                        },
                        dropout_probability: drop_p,
                        ..Default::default()
                    },
                    faults: vec![Fault::RotorLoss {
                        rotor,
                        fraction: frac,
                        time: 0.1,
                    }],
                    disturbance: gust.then_some(saddle_lab::perturb::ConstantDisturbance {
                        accel: [0.05, 0.0, -0.02],
                        torque: [0.0, 1e-4, 0.0],
                    }),
                };
                (cfg, seed)
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn runs_are_well_formed_and_reproducible((p, seed) in perturb()) {
        let p_bound = p.channel_bound;
        let cfg = SimConfig { duration: 0.3, seed, perturb: p, ..SimConfig::default() };
        prop_assert!(cfg.validate().is_ok());
        let sim = hover_sim(cfg);
        let v = *sim.plant().vehicle();
        let r = sim.run(&mut Pd::for_vehicle(&v));
        let rows = &r.log.rows;
        prop_assert!(!rows.is_empty());
        let mut last = (-1.0, 0.0, 0.0);
        for (k, row) in rows.iter().enumerate() {
            if k + 1 < rows.len() || r.status.stopped_at().is_none() {
                // 100 Hz grid; times are k * 2 ms products, exact to an ulp of t.
                prop_assert!((row.t - k as f64 * 0.01).abs() < 1e-12, "t {} at {k}", row.t);
            }
            prop_assert!(row.t > last.0);
            prop_assert!(row.cost_integral >= last.1 && row.ua_energy >= last.2);
            if let Some(b) = &p_bound {
                for (v, bj) in row.u_a.iter().zip(b) {
                    prop_assert!(v.abs() <= *bj, "u_a {v} outside the box {bj}");
                }
            }
            last = (row.t, row.cost_integral, row.ua_energy);
        }
        match &r.status {
            SimStatus::Completed => prop_assert_eq!(rows.last().unwrap().t, 0.3),
            SimStatus::Diverged { t, .. } | SimStatus::Crashed { t, .. } => {
                prop_assert_eq!(rows.last().unwrap().t, *t)
            }
        }
        let again = sim.run(&mut Pd::for_vehicle(&v));
        prop_assert_eq!(&again.log, &r.log);
        prop_assert_eq!(&again.status, &r.status);
    }
}
