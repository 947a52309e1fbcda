//! Shared test fixtures: a cascaded PD controller and set-ups.
#![allow(dead_code)]

pub mod mission;

use saddle_lab::sim::{Sim, SimConfig};
use saddle_quad::control::{ControlInput, ControlOutput, Controller};
use saddle_quad::dynamics::{state, Plant, PlantConfig};
use saddle_quad::flatness::{FeedForward, FlatnessParams, DEFAULT_MAX_TILT};
use saddle_quad::reference::{AnyReference, Circle, Hover};
use saddle_quad::vehicle::Vehicle;

use nalgebra::{Vector3, Vector4};

/// Cascaded PD: position loop (natural frequency `wp`, damping 1) to a desired specific
/// thrust, thrust magnitude and attitude from it (the flatness map), attitude PD (natural
/// frequency `wa`, damping 1) on the Euler angles with the feed-forward torques. Small-angle
/// attitude loop; enough to hold hover and fly gentle paths in tests.
pub struct Pd {
    pub mass: f64,
    pub gravity: f64,
    pub inertia: [f64; 3],
    pub wp: f64,
    pub wa: f64,
}

impl Pd {
    pub fn for_vehicle(v: &Vehicle) -> Self {
        Self {
            mass: v.mass,
            gravity: v.gravity,
            inertia: v.inertia,
            wp: 2.0,
            wa: 20.0,
        }
    }
}

impl Controller for Pd {
    fn name(&self) -> &str {
        "test_pd"
    }
    fn reset(&mut self) {}
    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        let e = input.error();
        let d = input.desired;
        let (kp, kd) = (self.wp * self.wp, 2.0 * self.wp);
        let a_d = Vector3::new(d.xdot[6], d.xdot[7], d.xdot[8]);
        let a = a_d - kp * e.fixed_rows::<3>(0) - kd * e.fixed_rows::<3>(6);
        let f = Vector3::new(0.0, 0.0, self.gravity) - a;
        let yaw = d.x[state::PSI];
        let (s, c) = yaw.sin_cos();
        let w = Vector3::new(c * f.x + s * f.y, -s * f.x + c * f.y, f.z);
        let theta_d = w.x.atan2(w.z);
        let phi_d = (-w.y).atan2((w.x * w.x + w.z * w.z).sqrt());
        let m = input.measured;
        let (ka, kr) = (self.wa * self.wa, 2.0 * self.wa);
        let ang_err = [
            m[state::PHI] - phi_d,
            m[state::THETA] - theta_d,
            saddle_quad::control::wrap_angle(m[state::PSI] - yaw),
        ];
        let mut u = Vector4::new(self.mass * f.norm(), 0.0, 0.0, 0.0);
        for i in 0..3 {
            let rate_err = m[state::OMEGA + i] - d.x[state::OMEGA + i];
            u[1 + i] = d.u[1 + i] + self.inertia[i] * (-ka * ang_err[i] - kr * rate_err);
        }
        ControlOutput {
            u,
            u_o: u - d.u,
            adversary: None,
            value: None,
        }
    }
}

/// Feed-forward only: `u = u_d`.
pub struct Open;

impl Controller for Open {
    fn name(&self) -> &str {
        "open_loop"
    }
    fn reset(&mut self) {}
    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        ControlOutput {
            u: input.desired.u,
            ..Default::default()
        }
    }
}

/// A controller returning a fixed command.
pub struct Constant(pub Vector4<f64>);

impl Controller for Constant {
    fn name(&self) -> &str {
        "constant"
    }
    fn reset(&mut self) {}
    fn control(&mut self, _input: &ControlInput<'_>) -> ControlOutput {
        ControlOutput {
            u: self.0,
            ..Default::default()
        }
    }
}

pub fn params(plant: &Plant) -> FlatnessParams {
    FlatnessParams::from_vehicle(plant.vehicle(), DEFAULT_MAX_TILT)
        .unwrap()
        .with_drag(&plant.vehicle().drag)
        .unwrap()
}

/// Bebop 2 (default switches) holding the origin, in free flight.
pub fn hover_sim(config: SimConfig) -> Sim<AnyReference> {
    hover_sim_with(PlantConfig::default(), config)
}

/// Bebop 2 with `plant_config` holding the origin, in free flight: the origin stands for a
/// point in the air (these tests start below and around it), so the run has no ground.
pub fn hover_sim_with(plant_config: PlantConfig, mut config: SimConfig) -> Sim<AnyReference> {
    config.ground = saddle_lab::sim::Ground::None;
    let plant = Plant::new(Vehicle::bebop2(), plant_config).unwrap();
    let ff = FeedForward::new(
        AnyReference::from(Hover::new(Vector3::zeros(), 0.0).unwrap()),
        params(&plant),
    );
    Sim::new(plant, ff, config).unwrap()
}

/// Bebop 2 with `plant_config` on the paper's circle.
pub fn circle_sim(plant_config: PlantConfig, config: SimConfig) -> Sim<AnyReference> {
    let plant = Plant::new(Vehicle::bebop2(), plant_config).unwrap();
    let ff = FeedForward::new(AnyReference::from(Circle::paper()), params(&plant));
    Sim::new(plant, ff, config).unwrap()
}

/// Feed-forward plus a fixed learned-adversary report.
pub struct WithAdversary(pub Vector4<f64>);

impl Controller for WithAdversary {
    fn name(&self) -> &str {
        "with_adversary"
    }
    fn reset(&mut self) {}
    fn control(&mut self, input: &ControlInput<'_>) -> ControlOutput {
        ControlOutput {
            u: input.desired.u,
            adversary: Some(saddle_quad::control::AdversaryInput::Wrench(self.0)),
            ..Default::default()
        }
    }
}

/// Euclidean norm of the first three entries.
pub fn norm3(v: &[f64]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
