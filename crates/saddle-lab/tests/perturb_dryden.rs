//! Dryden turbulence: stationary statistics of the discretised shaping filters against the
//! model, the MIL-F-8785C low-altitude parameters, and the gust acting through drag.

mod common;

use common::{hover_sim, Pd};
use saddle_lab::perturb::dryden::{wind_acceleration, DrydenGust};
use saddle_lab::perturb::{stream, stream_rng, DrydenConfig, PerturbConfig, Turbulence};
use saddle_lab::sim::{SimConfig, SimStatus};
use saddle_quad::dynamics::{Plant, PlantConfig};
use saddle_quad::vehicle::Vehicle;

use nalgebra::Vector3;

/// `(variance, autocovariance at lag `lag` samples)` of a series.
fn stats(x: &[f64], lag: usize) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let cov = x
        .windows(lag + 1)
        .map(|w| (w[0] - mean) * (w[lag] - mean))
        .sum::<f64>()
        / (x.len() - lag) as f64;
    (var, cov)
}

#[test]
fn gust_variances_and_correlations_match_the_dryden_model() {
    // Scale lengths 1 m at V = 10 m/s: correlation time T = L/V = 0.1 s. The discretisation
    // is exact, so any dt works; dt = T/2 keeps consecutive samples usefully decorrelated.
    // Model autocorrelations (MIL-F-8785C): R_u(τ) = σ² e^{-τ/T},
    // R_v(τ) = σ² e^{-τ/T} (1 - τ/(2T)) (same for w); at τ = T: e^{-1} and e^{-1}/2.
    // N = 1e6 samples: the variance estimate's relative std is about
    // sqrt(2 Σ ρ_k² / N) <= sqrt(2 · 2.2 / 1e6) = 0.0021 and the normalised lag-T covariance's
    // about 0.002; tolerances 2 % and 0.015 are > 7σ and still catch a factor-of-√2 mistake in
    // any gain (a 41 % or 100 % error) or a wrong corner (a 0.1 change in ρ(T)).
    let sigma = [1.5, 1.0, 0.5];
    let config = DrydenConfig {
        airspeed: 10.0,
        sigma: Some(sigma),
        length: Some([1.0, 1.0, 1.0]),
        ..Default::default()
    };
    let t_corr = 0.1;
    let dt = t_corr / 2.0;
    let mut g = DrydenGust::new(&config, dt, stream_rng(11, stream::GUST));
    let n = 1_000_000;
    let mut xs = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for _ in 0..n {
        let w = g.sample();
        for i in 0..3 {
            xs[i].push(w[i]);
        }
    }
    let rho_t = [
        (-1.0f64).exp(),
        0.5 * (-1.0f64).exp(),
        0.5 * (-1.0f64).exp(),
    ];
    for i in 0..3 {
        let (var, cov) = stats(&xs[i], 2);
        println!(
            "axis {i}: var/σ² = {:.4}, ρ(T) = {:.4} (model {:.4})",
            var / sigma[i].powi(2),
            cov / var,
            rho_t[i]
        );
        assert!(
            (var / sigma[i].powi(2) - 1.0).abs() < 0.02,
            "axis {i}: variance {var}"
        );
        assert!(
            (cov / var - rho_t[i]).abs() < 0.015,
            "axis {i}: ρ(T) = {}",
            cov / var
        );
    }
}

#[test]
fn low_altitude_parameters_follow_mil_f_8785c() {
    // h = 24 m = 78.74 ft: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
    // σ_w = 0.1 W20, σ_u = σ_w / (0.177 + 0.000823 h)^0.4; light W20 = 15 kt.
    let c = DrydenConfig::default();
    let (s, l) = c.intensities_and_lengths();
    let h = 24.0 / 0.3048;
    let den: f64 = 0.177 + 0.000823 * h;
    let sw = 0.1 * 15.0 * 0.514444;
    assert!((s[2] - sw).abs() < 1e-12);
    assert!((s[0] - sw / den.powf(0.4)).abs() < 1e-12 && s[1] == s[0]);
    assert!((l[2] - 24.0).abs() < 1e-9);
    assert!((l[0] - h / den.powf(1.2) * 0.3048).abs() < 1e-9 && l[1] == l[0]);
    assert!(Turbulence::Severe.w20() > Turbulence::Moderate.w20());
}

#[test]
fn wind_acts_through_the_vehicle_drag() {
    // At rest in a steady 2 m/s wind along x: δ1 = -N1(-W) = (D1 W + D1q W²)/m along x.
    let plant = Plant::bebop2();
    let v = Vehicle::bebop2();
    let a = wind_acceleration(&plant, &Vector3::zeros(), &Vector3::new(2.0, 0.0, 0.0));
    let want = (v.drag.linear[0] * 2.0 + v.drag.quadratic[0] * 4.0) / v.mass;
    assert!((a.x - want).abs() < 1e-15 && a.y == 0.0 && a.z == 0.0);
    // Moving with the wind: δ1 cancels the plant's own drag N1(v), leaving no drag at all.
    let w = Vector3::new(1.0, -0.5, 0.2);
    let n1 = |x: &Vector3<f64>| {
        Vector3::from_fn(|i, _| {
            -(v.drag.linear[i] * x[i] + v.drag.quadratic[i] * x[i].abs() * x[i]) / v.mass
        })
    };
    assert!((wind_acceleration(&plant, &w, &w) + n1(&w)).norm() < 1e-15);
    // Without drag in the plant the wind has nothing to act through.
    let ideal = Plant::new(v, PlantConfig::ideal()).unwrap();
    assert_eq!(
        wind_acceleration(&ideal, &w, &Vector3::new(5.0, 0.0, 0.0)),
        Vector3::zeros()
    );
}

#[test]
fn gusts_push_a_hovering_vehicle_and_the_seed_decides_how() {
    let run = |seed: u64, gust: bool| {
        let sim = hover_sim(SimConfig {
            duration: 5.0,
            seed,
            perturb: PerturbConfig {
                gust: gust.then(|| DrydenConfig {
                    intensity: Turbulence::Moderate,
                    mean_wind: [3.0, 0.0, 0.0],
                    ..Default::default()
                }),
                ..Default::default()
            },
            ..SimConfig::default()
        });
        let mut pd = Pd::for_vehicle(sim.plant().vehicle());
        let r = sim.run(&mut pd);
        assert_eq!(r.status, SimStatus::Completed);
        r.log.rows.last().unwrap().state
    };
    let calm = run(1, false);
    assert!(calm.iter().all(|x| *x == 0.0));
    let a = run(1, true);
    let b = run(2, true);
    // The mean wind pushes downwind (+x) against the PD; the gusts differ by seed.
    assert!(a[0] > 1e-3, "x = {}", a[0]);
    assert_ne!(a, b);
}
