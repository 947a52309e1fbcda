//! The loop: hover, open-loop tracking, determinism, divergence with a kept partial log.

mod common;

use common::{hover_sim, Constant, Open, Pd};
use nalgebra::Vector4;
use saddle_lab::perturb::{DrydenConfig, GroupLevels, MeasurementConfig, PerturbConfig, Signal};
use saddle_lab::sim::{CsvWriter, DivergenceBounds, DivergenceCheck, SimConfig, SimStatus};
use saddle_quad::dynamics::{state, Plant, PlantConfig};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{AnyReference, Circle};
use saddle_quad::vehicle::Vehicle;

fn short(duration: f64) -> SimConfig {
    SimConfig {
        duration,
        ..SimConfig::default()
    }
}

#[test]
fn pd_holds_hover_exactly_from_rest() {
    // At rest at the hover point the PD asks for exactly m g and zero torques; the mixer
    // makes hover an exact floating-point equilibrium, so nothing may move at all.
    let sim = hover_sim(short(5.0));
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    assert_eq!(r.log.rows.len(), 501);
    for row in &r.log.rows {
        assert!(
            row.state.iter().all(|x| *x == 0.0),
            "t {}: {:?}",
            row.t,
            row.state
        );
    }
}

#[test]
fn pd_returns_to_hover_from_an_offset() {
    // Position loop ω = 2 rad/s, ζ = 1: a 1 m offset decays as (1 + ωt) e^{-ωt}, 4e-8 m at
    // 10 s; the attitude loop (ω = 20) and drag change the transient, not the limit. 1e-3 m
    // leaves room for those and is still 1000x below the start.
    let mut cfg = short(10.0);
    cfg.initial.position = [1.0, -0.5, 0.3];
    let sim = hover_sim(cfg);
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    let last = r.log.rows.last().unwrap();
    assert_eq!(last.t, 10.0);
    let err = (last.error[0].powi(2) + last.error[1].powi(2) + last.error[2].powi(2)).sqrt();
    assert!(err < 1e-3, "final error {err}");
    assert!(r.stats.max_tilt.to_degrees() < 40.0);
}

#[test]
fn feed_forward_alone_tracks_the_circle_from_the_reference() {
    // Open loop from the reference state on the rigid body alone (no drag, no gyroscopic
    // torque, no lag, no limits: exactly the model u_d of eq. 11 inverts). What is left is the zero-order hold of u_d
    // over 2 ms, i.e. the input lags by ~1 ms: position error ≈ δ |jerk| t²/2 =
    // 1e-3 · 5e-3 · 25/2 ≈ 6e-5 m over 5 s through the translational chain (the attitude chain
    // adds far less, Ω_d' ~ 5e-5 rad/s²); measured 1.3e-6 m. 2e-4 m (3x the estimate) still
    // catches any error in the hold, the substeps or the initial state (those give
    // centimetres to metres).
    let plant = Plant::new(Vehicle::bebop2(), PlantConfig::ideal()).unwrap();
    let params = FlatnessParams::from_vehicle(plant.vehicle(), DEFAULT_MAX_TILT).unwrap();
    let ff = FeedForward::new(AnyReference::from(Circle::paper()), params);
    let mut sim_cfg = short(5.0);
    sim_cfg.initial.on_reference = true;
    let d0 = ff.desired(0.0).unwrap();
    let sim = saddle_lab::sim::Sim::new(plant, ff, sim_cfg).unwrap();
    let r = sim.run(&mut Open);
    assert_eq!(r.status, SimStatus::Completed);
    assert_eq!(
        r.log.rows[0].state.to_vec(),
        d0.x.as_slice().to_vec(),
        "e(0) = 0 exactly"
    );
    let max_err = r
        .log
        .rows
        .iter()
        .map(|row| (row.error[0].powi(2) + row.error[1].powi(2) + row.error[2].powi(2)).sqrt())
        .fold(0.0, f64::max);
    println!("open-loop circle, 5 s: max position error {max_err:e} m");
    assert!(max_err < 2e-4, "max position error {max_err}");
    // And the vehicle really moved along the circle (0.5 m/s for 5 s).
    let last = r.log.rows.last().unwrap();
    assert!((last.state[1] - 5.0 * (0.5f64).sin()).abs() < 1e-3);
}

fn noisy_config(seed: u64) -> SimConfig {
    let mut cfg = short(3.0);
    cfg.seed = seed;
    cfg.perturb = PerturbConfig {
        signals: vec![Signal::BandLimitedNoise {
            std: vec![0.05, 0.001, 0.001, 0.0005],
            cutoff_hz: 5.0,
        }],
        gust: Some(DrydenConfig::default()),
        measurement: MeasurementConfig {
            noise: GroupLevels {
                position: 0.01,
                attitude: 0.001,
                velocity: 0.01,
                body_rates: 0.001,
            },
            dropout_probability: 0.05,
            ..Default::default()
        },
        ..Default::default()
    };
    cfg
}

fn csv_bytes(seed: u64) -> Vec<u8> {
    let sim = hover_sim(noisy_config(seed));
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let mut w = CsvWriter::new(Vec::new(), false);
    let r = sim.run_observed(&mut pd, &mut w);
    assert_eq!(r.status, SimStatus::Completed);
    assert!(r.observer_error.is_none());
    let bytes = w.into_inner().unwrap();
    // The streamed CSV is the in-memory log.
    let mut again = Vec::new();
    r.log.write_csv(&mut again).unwrap();
    assert_eq!(bytes, again);
    bytes
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let a = csv_bytes(7);
    let b = csv_bytes(7);
    assert_eq!(a, b, "same config and seed must give identical logs");
    let c = csv_bytes(8);
    assert_ne!(a, c, "a different seed must change the noise");
    // Header: documented columns, with the measured block (the run is attacked).
    let header = std::str::from_utf8(&a).unwrap().lines().next().unwrap();
    assert!(header.starts_with("t,x,y,z,psi,theta,phi,vx,vy,vz,p,q,r,x_d,"));
    assert!(header.ends_with(",meas_q,meas_r"));
    assert_eq!(header.split(',').count(), 1 + 36 + 12 + 6 + 4 + 4 + 12);
}

#[test]
fn free_fall_diverges_on_speed_and_keeps_the_partial_log() {
    // Zero thrust: free fall with drag along z of D1q = 0.01 N/(m/s)² (terminal speed
    // sqrt(m g / D1q) = 22 m/s), so |v| = 10 m/s is reached a little after g t = 10,
    // i.e. t ∈ (1.019, 1.2) s.
    let mut cfg = short(10.0);
    cfg.divergence = DivergenceBounds {
        speed: 10.0,
        ..Default::default()
    };
    let sim = hover_sim(cfg);
    let dir = std::env::temp_dir().join(format!("saddle-sim-test-{}", std::process::id()));
    let path = dir.join("logs").join("free_fall.csv");
    let mut w = CsvWriter::create(&path).unwrap();
    let r = sim.run_observed(&mut Constant(Vector4::zeros()), &mut w);
    drop(w);
    let SimStatus::Diverged { t, check, state: s } = &r.status else {
        panic!("expected a divergence, got {:?}", r.status);
    };
    assert!(*t > 1.019 && *t < 1.2, "t = {t}");
    assert!(matches!(check, DivergenceCheck::Speed { bound, .. } if *bound == 10.0));
    assert!(s[state::VEL + 2] > 10.0);
    // Samples every 10 ms up to the detection, plus the detection sample itself.
    let n = r.log.rows.len();
    assert_eq!(r.log.rows[n - 1].t, *t);
    assert!(
        (n as f64 - (t * 100.0).floor() - 2.0).abs() <= 1.0,
        "{n} rows for t = {t}"
    );
    // The CSV on disk holds the same rows (flushed at the divergence).
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().count(), n + 1);
    // Writing the kept log afterwards gives the same file.
    let again = dir.join("again.csv");
    r.write_csv(&again).unwrap();
    assert_eq!(std::fs::read_to_string(&again).unwrap(), text);
    std::fs::remove_dir_all(&dir).ok();
    let m = r.metrics(30.0, 4.0);
    assert!(m.diverged);
}

#[test]
fn nan_command_and_pitch_singularity_are_diverged_statuses() {
    let sim = hover_sim(short(1.0));
    let r = sim.run(&mut Constant(Vector4::new(f64::NAN, 0.0, 0.0, 0.0)));
    assert!(matches!(
        r.status,
        SimStatus::Diverged { t, check: DivergenceCheck::NonFiniteCommand, .. } if t == 0.0
    ));
    assert_eq!(r.log.rows.len(), 1);

    // A constant pitch torque with every runaway bound off: only the plant's pitch guard
    // (85°) can stop it.
    let mut cfg = short(5.0);
    cfg.divergence = DivergenceBounds {
        position_error: f64::INFINITY,
        speed: f64::INFINITY,
        body_rate: f64::INFINITY,
        tilt: f64::INFINITY,
    };
    let sim = hover_sim(cfg);
    let mg = sim.plant().vehicle().hover_thrust();
    let r = sim.run(&mut Constant(Vector4::new(mg, 0.0, 1e-3, 0.0)));
    match &r.status {
        SimStatus::Diverged {
            check: DivergenceCheck::PitchSingularity { theta, limit },
            state: s,
            ..
        } => {
            assert!(theta.abs() > *limit);
            assert!(
                s[state::THETA].abs() <= *limit,
                "last kept state is the good one"
            );
        }
        other => panic!("expected a pitch singularity, got {other:?}"),
    }
}

#[test]
fn pd_returns_to_hover_with_motor_lag_and_two_observers_see_the_same_rows() {
    // Same as the offset test with the 12.5 ms motor lag on: the lag is 4x faster than the
    // attitude loop (20 rad/s), so the PD still settles; same 1e-3 m bound at 10 s.
    let mut cfg = short(10.0);
    cfg.initial.position = [1.0, -0.5, 0.3];
    let plant_config = PlantConfig {
        motor_lag: true,
        ..PlantConfig::default()
    };
    let sim = common::hover_sim_with(plant_config, cfg);
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let mut a = CsvWriter::new(Vec::new(), false);
    let mut b = CsvWriter::new(Vec::new(), false);
    let r = sim.run_observed(&mut pd, &mut saddle_lab::sim::Fanout(vec![&mut a, &mut b]));
    assert_eq!(r.status, SimStatus::Completed);
    let last = r.log.rows.last().unwrap();
    let err = common::norm3(&last.error);
    assert!(err < 1e-3, "final error {err}");
    // With the lag the logged thrusts are the rotors' (k_f ω²), not the command's: they
    // differ from the command's thrusts early in the transient.
    let mixer = *sim.plant().mixer();
    let row = &r.log.rows[1];
    let cmd = mixer.thrusts(&nalgebra::Vector4::from(row.u));
    assert!((0..4).any(|i| (cmd[i] - row.thrusts[i]).abs() > 1e-6));
    assert_eq!(a.into_inner().unwrap(), b.into_inner().unwrap());
}

#[test]
fn constant_disturbance_is_the_force_torque_push_outside_the_game() {
    // The constant δ of eqs (6)-(7) and the same push as a force/torque step signal
    // (`F = m δ1`, `τ = δ2`) drive the plant alike. The two paths form δ1 as `c` and as
    // `(m c)/m`, which may differ by one rounding, so the trajectories agree to rounding
    // amplified over 3 s of open-loop drift (1e-9 m is far below the push's 0.45 m); only
    // the signal counts in ∫‖u_a‖², since the constant disturbance is not an input of the
    // game.
    let (accel, torque) = ([0.1, -0.05, 0.02], [1e-4, -2e-4, 5e-5]);
    let constant = SimConfig {
        perturb: PerturbConfig {
            map: saddle_lab::perturb::AdversaryMap::ForceTorque,
            disturbance: Some(saddle_lab::perturb::ConstantDisturbance { accel, torque }),
            ..PerturbConfig::default()
        },
        ..short(3.0)
    };
    let sim = hover_sim(constant);
    let m = sim.plant().vehicle().mass;
    let step = SimConfig {
        perturb: PerturbConfig {
            map: saddle_lab::perturb::AdversaryMap::ForceTorque,
            signals: vec![Signal::Step {
                amplitude: vec![
                    m * accel[0],
                    m * accel[1],
                    m * accel[2],
                    torque[0],
                    torque[1],
                    torque[2],
                ],
                time: 0.0,
            }],
            ..PerturbConfig::default()
        },
        ..short(3.0)
    };
    let a = sim.run(&mut Open);
    let b = hover_sim(step).run(&mut Open);
    assert_eq!(
        (&a.status, &b.status),
        (&SimStatus::Completed, &SimStatus::Completed)
    );
    let (ea, eb) = (a.log.rows.last().unwrap(), b.log.rows.last().unwrap());
    let moved = common::norm3(&ea.state[..3]);
    assert!(moved > 0.3, "the push moved the vehicle {moved} m");
    for i in 0..12 {
        assert!((ea.state[i] - eb.state[i]).abs() < 1e-9, "state {i}");
    }
    assert_eq!(a.stats.ua_energy, 0.0);
    assert!(b.stats.ua_energy > 0.0);
}
