//! The ground plane: a fall into it ends the run as `crashed` at the free-fall contact speed,
//! a take-off and a landing do not, free flight has no ground, and a reference or a start
//! below it is refused when the simulation is built.

mod common;

use common::{params, Constant, Pd};
use nalgebra::{Vector3, Vector4};
use saddle_lab::sim::{Ground, Sim, SimConfig, SimError, SimStatus};
use saddle_quad::dynamics::{state, Plant, PlantConfig};
use saddle_quad::flatness::FeedForward;
use saddle_quad::reference::{AnyReference, Hover};
use saddle_quad::vehicle::Vehicle;

/// The rigid body alone: no drag, no motor lag, no rotor limits, so zero thrust is an exact
/// free fall `z(t) = z0 + g t² / 2` (RK4 integrates a constant acceleration exactly).
fn rigid() -> PlantConfig {
    PlantConfig {
        linear_drag: false,
        quadratic_drag: false,
        gyroscopic: false,
        motor_lag: false,
        rotor_limits: false,
        ..PlantConfig::default()
    }
}

/// A hover reference at NED `z` (altitude `-z`).
fn hover_at(z: f64, config: SimConfig) -> Result<Sim<AnyReference>, SimError> {
    let plant = Plant::new(Vehicle::bebop2(), rigid()).unwrap();
    let ff = FeedForward::new(
        AnyReference::from(Hover::new(Vector3::new(0.0, 0.0, z), 0.0).unwrap()),
        params(&plant),
    );
    Sim::new(plant, ff, config)
}

fn config(duration: f64) -> SimConfig {
    SimConfig {
        duration,
        metrics_window: duration,
        ..SimConfig::default()
    }
}

#[test]
fn a_free_fall_crashes_at_the_free_fall_speed() {
    // From rest 2 m up with no thrust the vehicle meets the ground at t* = sqrt(2 h / g) at
    // sqrt(2 g h) m/s. The loop looks at control instants, so it sees the contact at the first
    // instant after t*: within one control period (2 ms), descending at exactly g t there.
    let (h, dt) = (2.0, 2e-3);
    let mut cfg = config(3.0);
    cfg.initial.on_reference = true;
    let sim = hover_at(-h, cfg).unwrap();
    let g = sim.plant().vehicle().gravity;
    let r = sim.run(&mut Constant(Vector4::zeros()));
    let SimStatus::Crashed {
        t,
        contact_speed,
        state: s,
    } = r.status
    else {
        panic!("expected a crash, got {:?}", r.status);
    };
    let t_star = (2.0 * h / g).sqrt();
    assert!(
        t >= t_star && t < t_star + dt + 1e-12,
        "t {t} vs t* {t_star}"
    );
    // 1e-9 relative: only the rounding of the RK4 sums of a constant acceleration.
    assert!(
        (contact_speed - g * t).abs() <= 1e-9 * g * t,
        "{contact_speed} vs g t = {}",
        g * t
    );
    assert!((contact_speed - (2.0 * g * h).sqrt()).abs() <= g * dt);
    assert!(
        s[state::POS + 2] > 0.0,
        "below the ground: z {}",
        s[state::POS + 2]
    );
    assert!(r.status.crashed() && !r.status.diverged());
    assert_eq!(r.status.stopped_at(), Some(t));
    // The run stops there and its last sample is the contact.
    assert_eq!(r.log.rows.last().unwrap().t, t);
    assert!(r.status.diagnostic().starts_with(&format!(
        "hit the ground at t = {t} s descending at {contact_speed} m/s"
    )));
}

#[test]
fn a_raised_ground_is_met_earlier_and_free_flight_meets_none() {
    // Ground 1 m up: a fall from 2 m meets it after 1 m, at sqrt(2 g · 1 m).
    let h = 2.0;
    let mut cfg = config(3.0);
    cfg.initial.on_reference = true;
    cfg.ground = Ground::Altitude(1.0);
    let sim = hover_at(-h, cfg.clone()).unwrap();
    let g = sim.plant().vehicle().gravity;
    match sim.run(&mut Constant(Vector4::zeros())).status {
        SimStatus::Crashed { contact_speed, .. } => {
            assert!((contact_speed - (2.0 * g * 1.0).sqrt()).abs() <= g * 2e-3)
        }
        other => panic!("expected a crash, got {other:?}"),
    }
    // Without ground the same fall runs to the end: 3 s of free fall is 44 m, at 29 m/s,
    // inside the default divergence bounds (100 m, 50 m/s).
    cfg.ground = Ground::None;
    let r = hover_at(-h, cfg)
        .unwrap()
        .run(&mut Constant(Vector4::zeros()));
    assert_eq!(r.status, SimStatus::Completed);
    let z = r.log.rows.last().unwrap().state[state::POS + 2];
    assert!((z - (-h + 0.5 * g * 9.0)).abs() < 1e-9, "z {z}");
}

#[test]
fn a_take_off_from_rest_on_the_ground_is_not_a_crash() {
    // The paper's start: at rest at the origin, on the ground, climbing to 2 m.
    let sim = hover_at(-2.0, config(10.0)).unwrap();
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    assert!((r.log.rows.last().unwrap().state[state::POS + 2] + 2.0).abs() < 1e-3);
}

#[test]
fn a_landing_onto_the_ground_is_not_a_crash() {
    // From 2 m up to a hover on the ground: the PD's critically damped height loop descends
    // at most x0 ω / e = 1.47 m/s (ω = 2 rad/s) while still 1.2 m up, and reaches the ground
    // at vanishing speed: a touchdown, below the 1 m/s touchdown speed.
    let mut cfg = config(10.0);
    cfg.initial.position = [0.0, 0.0, -2.0];
    let sim = hover_at(0.0, cfg).unwrap();
    let mut pd = Pd::for_vehicle(sim.plant().vehicle());
    let r = sim.run(&mut pd);
    assert_eq!(r.status, SimStatus::Completed);
    let peak = r
        .log
        .rows
        .iter()
        .map(|row| row.state[state::VEL + 2])
        .fold(0.0_f64, f64::max);
    assert!(
        peak > 1.0,
        "the descent is faster than a touchdown: {peak} m/s"
    );
}

#[test]
fn a_reference_or_a_start_below_the_ground_is_refused() {
    // With z down, `z = +24` is 24 m underground (the sign mistake for 24 m up).
    match hover_at(24.0, config(1.0)) {
        Err(SimError::ReferenceBelowGround {
            t,
            altitude,
            ground,
        }) => {
            assert_eq!((t, altitude, ground), (0.0, -24.0, 0.0));
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let mut cfg = config(1.0);
    cfg.ground = Ground::None;
    assert!(hover_at(24.0, cfg).is_ok(), "free flight has no ground");

    let mut cfg = config(1.0);
    cfg.initial.position = [0.0, 0.0, 0.5];
    match hover_at(-2.0, cfg) {
        Err(SimError::Config(e)) => assert_eq!(e.field, "initial.position[2]"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    // On the ground is not below it.
    assert!(hover_at(0.0, config(1.0)).is_ok());
}
