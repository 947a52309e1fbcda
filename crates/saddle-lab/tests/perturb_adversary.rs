//! Adversaries and exogenous signals: what is applied, and where it enters the plant.

mod common;

use common::{hover_sim, hover_sim_with, Open, Pd, WithAdversary};
use nalgebra::{SMatrix, Vector4, Vector6};
use saddle_lab::perturb::{
    stream, stream_rng, AdversaryKind, AdversaryMap, PerturbConfig, Signal, SignalGenerator,
};
use saddle_lab::sim::{SimConfig, SimStatus};
use saddle_quad::dynamics::{Plant, PlantConfig};

fn cfg(duration: f64, perturb: PerturbConfig) -> SimConfig {
    SimConfig {
        duration,
        perturb,
        ..SimConfig::default()
    }
}

#[test]
fn learned_actuator_adversary_adds_thrust_before_the_mixer() {
    // Ideal rigid body, level, feed-forward m g plus an adversary of +0.1 N of thrust:
    // z'' = -0.1 N / 0.5 kg = -0.2 m/s², so z(t) = -0.1 t² (NED, climbing). RK4 integrates a
    // quadratic exactly: only rounding remains (1e-12 m).
    let p = PerturbConfig {
        adversary: AdversaryKind::Learned,
        ..Default::default()
    };
    let sim = hover_sim_with(PlantConfig::ideal(), cfg(1.0, p));
    let r = sim.run(&mut WithAdversary(Vector4::new(0.1, 0.0, 0.0, 0.0)));
    assert_eq!(r.status, SimStatus::Completed);
    for row in &r.log.rows {
        assert!(
            (row.state[2] + 0.1 * row.t * row.t).abs() < 1e-12,
            "t {}",
            row.t
        );
        assert_eq!(row.u_a, [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]);
    }
    // ∫‖u_a‖² = 0.01 · 1 s, a sum of 500 equal terms: 1e-15.
    assert!((r.stats.ua_energy - 0.01).abs() < 1e-15);
    assert_eq!(r.stats.missing_learned_adversary, 0);
    // The feed-forward-only controller reports no adversary: counted, nothing applied.
    let r = sim.run(&mut Open);
    assert_eq!(r.stats.missing_learned_adversary, 500);
    assert!(r.log.rows.iter().all(|row| row.state[2] == 0.0));
}

#[test]
fn force_torque_map_applies_inertial_force_and_body_torque() {
    // A 6-channel step: F = [0.1, 0, 0] N (inertial), τ = 0, on the ideal rigid body:
    // x = ½ (0.1/0.5) t² = 0.1 t², exactly as above.
    let p = PerturbConfig {
        map: AdversaryMap::ForceTorque,
        signals: vec![Signal::Step {
            amplitude: vec![0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
            time: 0.0,
        }],
        ..Default::default()
    };
    let sim = hover_sim_with(PlantConfig::ideal(), cfg(1.0, p));
    let r = sim.run(&mut Open);
    for row in &r.log.rows {
        assert!(
            (row.state[0] - 0.1 * row.t * row.t).abs() < 1e-12,
            "t {}",
            row.t
        );
        assert_eq!(row.state[2], 0.0);
    }
    // A learned 4-channel adversary under the force/torque map is the body wrench it stands
    // for: thrust T_a along -R e3 (level: -e3, so F_z = -T_a) and the torques as given.
    let p = PerturbConfig {
        map: AdversaryMap::ForceTorque,
        adversary: AdversaryKind::Learned,
        ..Default::default()
    };
    let sim = hover_sim_with(PlantConfig::ideal(), cfg(0.1, p));
    let r = sim.run(&mut WithAdversary(Vector4::new(0.1, 1e-4, 0.0, 0.0)));
    assert_eq!(r.log.rows[0].u_a, [0.0, 0.0, -0.1, 1e-4, 0.0, 0.0]);
}

#[test]
fn worst_case_gare_is_gamma_minus_two_k_transpose_p_e() {
    // u_a = γ⁻² kᵀ P e with a test P (symmetric, positive definite, not diagonal): compare
    // every logged u_a with the formula on the logged error (same arithmetic up to the order
    // of the sums: 1e-12 relative). P is scaled small: kᵀ has 1/J ≈ 257 in its torque rows,
    // and a strong adversary would tip the test PD over.
    let p = SMatrix::<f64, 12, 12>::from_fn(|i, j| {
        1e-3 * if i == j {
            2.0 + i as f64 * 0.1
        } else {
            0.05 / (1.0 + (i as f64 - j as f64).abs())
        }
    });
    let rows: Vec<Vec<f64>> = (0..12)
        .map(|i| (0..12).map(|j| p[(i, j)]).collect())
        .collect();
    let gamma = 4.0;
    for map in [AdversaryMap::Matched, AdversaryMap::ForceTorque] {
        let mut c = cfg(
            2.0,
            PerturbConfig {
                map,
                adversary: AdversaryKind::WorstCaseGare {
                    p: rows.clone(),
                    gamma,
                },
                ..Default::default()
            },
        );
        c.initial.position = [0.3, -0.2, 0.1];
        let sim = hover_sim(c);
        let k = map.hover_k(&Plant::bebop2(), 0.0);
        let gain = k.transpose() * p / (gamma * gamma);
        let mut pd = Pd::for_vehicle(sim.plant().vehicle());
        let r = sim.run(&mut pd);
        assert_eq!(r.status, SimStatus::Completed);
        let last = r.log.rows.len() - 1;
        for row in &r.log.rows[..last] {
            let e = nalgebra::SVector::<f64, 12>::from_column_slice(&row.error);
            let want: Vector6<f64> = gain * e;
            let got = Vector6::from_column_slice(&row.u_a);
            assert!(
                (got - want).norm() <= 1e-12 * want.norm().max(1e-300),
                "{map:?} t {}",
                row.t
            );
        }
        assert!(r.stats.ua_energy > 0.0);
        if map == AdversaryMap::Matched {
            assert_eq!(&r.log.rows[0].u_a[4..], &[0.0, 0.0]);
        }
    }
}

#[test]
fn signals_sum_and_are_clipped_to_the_overall_bound() {
    let p = PerturbConfig {
        signals: vec![
            Signal::Step {
                amplitude: vec![3.0, 0.0, 0.0, 0.0],
                time: 0.5,
            },
            Signal::Sinusoid {
                amplitude: vec![0.0, 4.0, 0.0, 0.0],
                frequency_hz: 0.0,
                phase: core::f64::consts::FRAC_PI_2,
            },
        ],
        max_norm: Some(1.0),
        ..Default::default()
    };
    let sim = hover_sim(cfg(1.0, p));
    let r = sim.run(&mut Open);
    // Before 0.5 s only the constant 4 (sin(π/2)) on channel 2, clipped to 1; after, (3, 4)
    // clipped to (0.6, 0.8). Scaling by b/‖u‖ is one rounding per entry: 1e-15.
    for row in &r.log.rows[..r.log.rows.len() - 1] {
        let want = if row.t >= 0.5 { [0.6, 0.8] } else { [0.0, 1.0] };
        assert!((row.u_a[0] - want[0]).abs() < 1e-15 && (row.u_a[1] - want[1]).abs() < 1e-15);
    }
}

#[test]
fn decaying_sinusoid_energy_matches_its_closed_form() {
    // a e^{-λt} sin(ωt) has ∫₀^∞ = a² ω² / (4 λ (λ² + ω²)). The loop sums dt · u(t_k)² (the
    // held value, left Riemann sum); with u(0) = 0 and u → 0 the O(dt) endpoint term vanishes
    // and the error is O(dt²) ∫|f''| / 12 ≈ 4e-6 · 40 a² / 12 ≈ 1e-5 a²; the tail beyond 20 s
    // is e^{-40}. Tolerance 1e-4 relative.
    let (a, f, lam) = ([0.2, 0.01, -0.02, 0.005], 0.5, 1.0);
    let p = PerturbConfig {
        signals: vec![Signal::DecayingSinusoid {
            amplitude: a.to_vec(),
            frequency_hz: f,
            decay_rate: lam,
            start: 0.0,
        }],
        ..Default::default()
    };
    let sim = hover_sim(cfg(20.0, p));
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    let w = core::f64::consts::TAU * f;
    let a2: f64 = a.iter().map(|x| x * x).sum();
    let want = a2 * w * w / (4.0 * lam * (lam * lam + w * w));
    let rel = (r.stats.ua_energy - want).abs() / want;
    assert!(
        rel < 1e-4,
        "energy {} vs {want} (rel {rel:e})",
        r.stats.ua_energy
    );
}

#[test]
fn band_limited_noise_has_its_stationary_variance_and_correlation() {
    // First-order low pass, exact discretisation: the samples form an AR(1) with
    // φ = e^{-ω_c dt} and stationary std σ. 2e5 samples at dt = 1/(2 ω_c) (φ = e^{-1/2}):
    // the variance estimate has relative std sqrt(2 (1 + φ²)/(1 - φ²) / N) = 0.0047, the
    // lag-1 autocorrelation std ≈ sqrt((1 - φ²)/N) = 0.0018. Tolerances 3% and 0.01 (> 5σ).
    let wc = 2.0 * core::f64::consts::PI * 2.0;
    let dt = 0.5 / wc;
    let sigma = 0.3;
    let s = Signal::BandLimitedNoise {
        std: vec![sigma, 0.0, 0.0, 0.0],
        cutoff_hz: 2.0,
    };
    let mut g = SignalGenerator::new(&s, dt, stream_rng(3, stream::SIGNAL));
    let n = 200_000;
    let x: Vec<f64> = (0..n).map(|k| g.sample(k as f64 * dt)[0]).collect();
    let mean = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    let lag1 = x
        .windows(2)
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum::<f64>()
        / ((n - 1) as f64 * var);
    assert!((var / (sigma * sigma) - 1.0).abs() < 0.03, "var {var}");
    assert!(
        (lag1 - (-0.5f64).exp()).abs() < 0.01,
        "lag-1 correlation {lag1}"
    );
    assert!(mean.abs() < 0.02, "mean {mean}");
}
