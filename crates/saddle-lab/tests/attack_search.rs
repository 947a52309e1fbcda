//! The attack search on the paper's comparison files, short: the attack enters as a
//! replayable signal, the learned controller flies frozen from its scenario's weights
//! exactly as `saddle run` flies the continuation, and the search is deterministic.

use saddle_lab::attack::{
    attacked_scenario, evaluate, linear_bound, pulses, quadratic_form, search, AttackConfig,
    PULSE_DURATIONS,
};
use saddle_lab::perturb::Signal;
use saddle_lab::scenario::{self, fly::Prepared};

fn short() -> AttackConfig {
    // A small energy keeps the loop in its linear range (at E = 1 a roll-torque burst tips the
    // vehicle over: the nonlinear gain is then far above the linear one).
    AttackConfig {
        // The 48 pulses of the scan, the start and four CMA-ES generations.
        budget: 73,
        window: 8.0,
        tail: 4.0,
        population: Some(6),
        energy: 1e-3,
        ..AttackConfig::default()
    }
}

fn paper(file: &str) -> scenario::Scenario {
    let path = scenario::shipped_dir().join("paper").join(file);
    scenario::load(&path).unwrap()
}

/// A paper file on the lag-free plant, whose loop the rigid model's analytic bound describes
/// (with the motor lag `linear_bound` offers none).
fn lag_free(file: &str) -> scenario::Scenario {
    paper(file)
        .with_overrides(&[("plant.motor_lag", toml::Value::Boolean(false))])
        .unwrap()
}

#[test]
fn quadratic_form_inverts_the_critic_weights() {
    let p0 = nalgebra::DMatrix::<f64>::from_fn(12, 12, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
    let w = saddle_lab::quad_game::weights(&p0);
    let p = quadratic_form(w.as_slice());
    assert!((p - p0).amax() < 1e-15);
}

#[test]
fn lqr_search_is_deterministic_and_never_worse_than_its_start() {
    let s = lag_free("cmp_lqr.toml");
    let cfg = short();
    let a = attacked_scenario(&s, &cfg, &s.origin).unwrap();
    let prep = Prepared::new(&a).unwrap();
    let lin = linear_bound(&a, &prep).unwrap().unwrap();
    assert!((lin.gain - 1.50).abs() < 0.005, "{}", lin.gain);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| search(&prep, Some(&lin), 1.0, &cfg, &|_, _| {}).unwrap())
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two, "independent of the thread count");
    assert!(one.sinusoid_best.ratio >= one.start.ratio);
    assert!(one.best.ratio >= one.sinusoid_best.ratio);
    assert!(one.evaluations <= cfg.budget);
    // Every attack has the budgeted energy (to the loop's summation rounding).
    assert!(
        (one.best.energy - cfg.energy).abs() < 1e-12,
        "{}",
        one.best.energy
    );
    // Near hover with small smooth signals the loop is nearly linear: a finite window's gain
    // stays below the H-infinity norm of the linearised loop (plus 2 % for the trajectory's
    // curvature and the sampling, which the linear model leaves out). The pulses are not
    // small: even at this energy a 0.01 s yaw pulse asks for 0.32 N m, eight times the
    // saturated LQR's yaw bound, and the gain leaves the linear regime.
    assert!(
        one.sinusoid_best.gain < 1.02 * lin.gain,
        "{} vs {}",
        one.sinusoid_best.gain,
        lin.gain
    );
    assert!(one.best.gain > lin.gain);

    // Replayed from a scenario file's signal, the best attack gives the same flight.
    let mut replay = a.clone();
    replay.sim.perturb.signals = vec![Signal::PiecewiseConstant {
        period: a.sim.control_period,
        start: 0.0,
        values: one.best_rows.clone(),
    }];
    let f = scenario::fly::fly(&replay, None).unwrap();
    assert_eq!(f.result.stats.cost_integral, one.best.cost);
    assert_eq!(f.result.stats.ua_energy, one.best.energy);
}

#[test]
fn frozen_learned_controller_flies_as_the_continuation_does() {
    // The attenuation file continues main.toml frozen; Prepared rebuilds the frozen
    // controller from main's final weights. A short main so the test is quick.
    let main = paper("main.toml").with_duration(6.0).unwrap();
    let att = paper("attenuation.toml").with_duration(5.0).unwrap();
    let flights = scenario::fly::fly_chain(&[main.clone(), att.clone()], None).unwrap();
    let direct = &flights[1].result.stats;
    let prep = Prepared::with_chain(&att, &[main]).unwrap();
    let again = prep.fly(att.sim.perturb.signals.clone()).unwrap();
    assert_eq!(again.stats.cost_integral, direct.cost_integral);
    assert_eq!(again.stats.ua_energy, direct.ua_energy);
    let ev = evaluate(&prep, vec![vec![0.1, 0.0, 0.0, 0.0]; 100]).unwrap();
    assert!(ev.ratio.is_finite() && ev.diverged_at_s.is_none());
}

#[test]
fn pulses_cover_every_channel_and_sign_at_the_budgeted_energy() {
    let (period, energy) = (0.002, 0.3);
    let ps = pulses(4, 20.0, period, energy, &[f64::INFINITY; 4]);
    assert_eq!(ps.len(), 4 * 2 * PULSE_DURATIONS.len());
    for (p, rows) in &ps {
        assert_eq!(rows.len(), 10_000);
        let e: f64 = rows.iter().flatten().map(|v| v * v).sum::<f64>() * period;
        // Σ of k equal squares times the period: rounding of k additions only.
        assert!((e - energy).abs() < 1e-12, "{e}");
        let on: Vec<usize> = (0..rows.len())
            .filter(|&k| rows[k][p.channel] != 0.0)
            .collect();
        assert_eq!(on[0], 1000, "starts at a tenth of the window");
        assert_eq!(on.len(), (p.duration / period).round() as usize);
        assert!(rows
            .iter()
            .all(|r| (0..4).filter(|&i| i != p.channel).all(|i| r[i] == 0.0)));
        assert_eq!(rows[on[0]][p.channel].signum(), p.sign);
    }
}

/// A paper file in the classical unbounded game (`controller.input_bound = inf`), written
/// to a file of its own: the attacked flight continues the file it names on disk, whose
/// `[controller]` must be the same.
fn unbounded_game(file: &str) -> scenario::Scenario {
    let inf = toml::Value::Array(vec![toml::Value::Float(f64::INFINITY); 4]);
    let s = lag_free(file)
        .with_overrides(&[("controller.input_bound", inf)])
        .unwrap();
    let dir = std::env::temp_dir().join(format!("saddle-unbounded-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, toml::to_string(&s.document).unwrap()).unwrap();
    scenario::load(&path).unwrap()
}

#[test]
fn pulse_scan_finds_what_the_sinusoids_miss_on_the_learned_controller() {
    // In the classical unbounded game (`input_bound = inf`, so no adversary box either) the
    // learned controller has no bound on u_o: within the rotors' authority it cancels a
    // smooth attack and its loop is nearly linear, so no sinusoid beats the hover one (gain
    // within 1 % of the linear bound, below γ). A short torque pulse of the same energy
    // exceeds the rotor authority and is not cancelled.
    let s = unbounded_game("cmp_learned.toml");
    let cfg = AttackConfig {
        budget: 1 + 4 * 2 * PULSE_DURATIONS.len(),
        ..AttackConfig::default()
    };
    let a = attacked_scenario(&s, &cfg, &s.origin).unwrap();
    let prep = Prepared::new(&a).unwrap();
    let lin = linear_bound(&a, &prep).unwrap().unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| search(&prep, Some(&lin), 1.0, &cfg, &|_, _| {}).unwrap())
    };
    let out = run(2);
    // Flights in parallel do not share the learned controller's game (its reference point).
    assert_eq!(out, run(1), "independent of the thread count");
    let gamma = s.controller.gamma;
    assert!(out.start.gain < lin.gain && out.start.gain > 0.99 * lin.gain);
    assert!(out.start.gain < gamma);
    let (p, e) = out.pulse.clone().unwrap();
    assert!(
        e.gain > gamma,
        "{} on channel {}: {}",
        p.amplitude,
        p.channel,
        e.gain
    );
    assert_eq!(out.best, e);
    assert_eq!(out.evaluations, cfg.budget);
    // The reported rows are the pulse's, and fly to the same flight.
    let again = evaluate(&prep, out.best_rows.clone()).unwrap();
    assert_eq!(again, e);
    if let Some(dir) = std::path::Path::new(&s.origin).parent() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn attacks_stay_in_the_games_box_and_count_the_energy_applied() {
    // With the default bounds the box is half the Bebop 2's authority about hover; every
    // attack the search flies is clamped into it, the pulses are lengthened to stay in it,
    // and the applied energy is what the gain divides by.
    let s = lag_free("cmp_lqr.toml");
    let cfg = AttackConfig {
        budget: 1 + 4 * 2 * PULSE_DURATIONS.len(),
        ..AttackConfig::default()
    };
    let a = attacked_scenario(&s, &cfg, &s.origin).unwrap();
    let prep = Prepared::new(&a).unwrap();
    let bound = prep.adversary_bound();
    let authority = s.vehicle.hover_authority();
    for (b, u) in bound.iter().zip(authority) {
        assert_eq!(*b, 0.5 * u);
    }
    let period = prep.sim().config().control_period;
    let ps = pulses(4, cfg.window, period, cfg.energy, &bound);
    for (p, rows) in &ps {
        assert!(p.amplitude.abs() <= bound[p.channel], "{p:?}");
        let e: f64 = rows.iter().flatten().map(|v| v * v).sum::<f64>() * period;
        // Energy E exactly unless the window cut the pulse (then amplitude = the bound).
        let cut = p.amplitude.abs() == bound[p.channel];
        assert!(
            (e - cfg.energy).abs() < 1e-9 || (cut && e < cfg.energy),
            "{p:?}: {e}"
        );
    }
    // Roll torque: 0.3 / 0.2238² s is 5.99 s, longer than every scanned duration, so one
    // pulse per sign remains.
    assert_eq!(ps.iter().filter(|(p, _)| p.channel == 1).count(), 2);
    // A constant attack far outside the box flies as the box.
    let outside = evaluate(&prep, vec![vec![10.0, 10.0, -10.0, 10.0]; 500]).unwrap();
    let inside = evaluate(
        &prep,
        vec![vec![bound[0], bound[1], -bound[2], bound[3]]; 500],
    )
    .unwrap();
    assert_eq!(outside, inside);
    let applied: f64 = bound.iter().map(|b| b * b).sum::<f64>() * 500.0 * period;
    assert!(
        (inside.energy - applied).abs() < 1e-9 * applied,
        "{} {applied}",
        inside.energy
    );
}
